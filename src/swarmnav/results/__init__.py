"""A run's result: the result object, its report, its files on disk and its tables."""
