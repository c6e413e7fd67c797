"""Running a scenario: the compiled time loop, its driver, frame storage, the NumPy
reference engine."""
