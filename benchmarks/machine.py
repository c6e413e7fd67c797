"""The machine a benchmark ran on, as every benchmark records it beside its numbers."""

from __future__ import annotations

import os
import platform

import numba


def describe(**extra: object) -> dict[str, object]:
    """Architecture, processor, cores, load average, Python and Numba versions and threads,
    then ``extra`` (what the benchmark adds: repeats, the statistic used)."""
    return {
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpus": os.cpu_count(),
        "load_average": os.getloadavg(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numba_threads": numba.get_num_threads(),
        **extra,
    }
