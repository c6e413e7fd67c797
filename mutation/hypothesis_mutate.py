"""A pytest plugin for ``make mutate``: Hypothesis derandomized, without its example
database, so a mutant is judged the same way on every run; and the wrap-around of
:func:`swarmnav.method.selection_compiled.tie_key`'s 64-bit hash kept silent.

With Numba's JIT off that hash runs on NumPy's ``uint64`` scalars, which warn when a product
wraps (compiled, it wraps silently, as SplitMix64 means it to); test modules that turn every
warning into an error (``tests/engine/test_avoidance_runs.py``) would fail on it unmutated.
Only that module's overflow warnings are ignored: any other warning still fails such a test.
"""

import warnings

import pytest
from hypothesis import settings

settings.register_profile("mutate", derandomize=True, database=None, deadline=None)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore",
            message="overflow encountered",
            category=RuntimeWarning,
            module="swarmnav.method.selection_compiled",
        )
        return (yield)
