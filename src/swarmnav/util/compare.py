"""Value equality for dataclasses that hold NumPy arrays."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np


def dataclass_equal(a: Any, b: Any) -> bool:
    """Field-by-field equality; arrays compare by shape and value, NaN equal to NaN.
    Fields declared with ``compare=False`` (timings) are ignored.

    Use as ``__eq__ = dataclass_equal`` in a ``@dataclass(eq=False)``.
    """
    if type(a) is not type(b):
        return NotImplemented
    for f in fields(a):
        if not f.compare:
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if np.shape(x) != np.shape(y) or not np.array_equal(x, y, equal_nan=True):
                return False
        elif x != y:
            return False
    return True
