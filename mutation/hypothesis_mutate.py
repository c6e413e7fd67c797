"""A pytest plugin for ``make mutate``: Hypothesis derandomized, without its example
database, so a mutant is judged the same way on every run."""

from hypothesis import settings

settings.register_profile("mutate", derandomize=True, database=None, deadline=None)
