"""Plain-Python validation of static configuration, run before anything is traced."""

from __future__ import annotations

import math
import numbers

import numpy as np


def number(
    field: str, value, lo: float | None = None, hi: float | None = None, lo_open: bool = False, hi_open: bool = False
) -> float:
    """Check a finite real number in [lo, hi] (ends optionally open); ValueError names `field`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{field}: expected a number, got {value!r}")
    value = float(value)
    if math.isnan(value) or math.isinf(value):
        raise ValueError(f"{field}: must be finite, got {value}")
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise ValueError(f"{field}: {value} is below the allowed range ({'>' if lo_open else '>='} {lo})")
    if hi is not None and (value > hi or (hi_open and value == hi)):
        raise ValueError(f"{field}: {value} is above the allowed range ({'<' if hi_open else '<='} {hi})")
    return value


def integer(field: str, value, lo: int | None = None, hi: int | None = None) -> int:
    """Check an integer in [lo, hi]; ValueError names `field`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{field}: expected an integer, got {value!r}")
    value = int(value)
    if lo is not None and value < lo:
        raise ValueError(f"{field}: {value} is below the allowed minimum {lo}")
    if hi is not None and value > hi:
        raise ValueError(f"{field}: {value} is above the allowed maximum {hi}")
    return value


def choice(field: str, value, options) -> str:
    if value not in options:
        raise ValueError(f"{field}: {value!r} is not one of {', '.join(map(repr, options))}")
    return value


def flag(field: str, value) -> bool:
    """Check a bool (a NumPy bool too); ValueError names `field` (a truthy "no" is not True)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{field}: expected True or False, got {value!r}")
    return bool(value)
