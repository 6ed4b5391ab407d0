"""Argument validation at the Python boundary.

Each helper raises :class:`myoscale.InputError` with a message that names the
argument, what was expected and what was given.
"""
from __future__ import annotations

import math
import numbers
from typing import Optional, Sequence

import numpy as np

from .errors import InputError


def positive(name: str, value) -> float:
    """A finite float > 0."""
    v = _as_float(name, value)
    if not (math.isfinite(v) and v > 0.0):
        raise InputError(f"{name} must be finite and > 0, got {value!r}")
    return v


def nonnegative(name: str, value) -> float:
    """A finite float >= 0."""
    v = _as_float(name, value)
    if not (math.isfinite(v) and v >= 0.0):
        raise InputError(f"{name} must be finite and >= 0, got {value!r}")
    return v


def finite(name: str, value) -> float:
    """A finite float."""
    v = _as_float(name, value)
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, got {value!r}")
    return v


def in_range(name: str, value, lo: float, hi: float) -> float:
    """A finite float in the closed interval [lo, hi]."""
    v = finite(name, value)
    if not (lo <= v <= hi):
        raise InputError(f"{name} must lie in [{lo}, {hi}], got {value!r}")
    return v


def threads(name: str, value) -> int:
    """A thread count: None (all cores, passed to C++ as 0) or an integer >= 1.

    Counts above the machine's are capped in C++ (core/parallel.hpp).
    """
    if value is None:
        return 0
    # capped to the C++ int range here, to the machine's cores in C++ (core/parallel.hpp)
    return min(positive_int(name, value, minimum=1), 2**31 - 1)


def step_count(duration: float, dt: float, what: str = "t_end") -> int:
    """N = round(duration/dt), half away from zero: SPEC.md §0's rule, computed
    by the one implementation in C++ (core/steps.hpp)."""
    from . import _core

    return int(_core.step_count(float(duration), float(dt), what))


def memory(what: str, nbytes: float) -> None:
    """Refuse a size whose estimate exceeds the package-wide memory budget."""
    from . import _core

    _core.require_memory(what, float(nbytes))


def positive_int(name: str, value, minimum: int = 1) -> int:
    """An integer >= minimum (bools are rejected)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    if value < minimum:
        raise InputError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def flag(name: str, value) -> bool:
    """A bool (numpy bools too); strings and numbers are refused, not truth-tested."""
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be True or False, got {type(value).__name__} {value!r}")
    return bool(value)


def choice(name: str, value, options: Sequence[str]) -> str:
    """One of a fixed set of strings."""
    if value not in options:
        raise InputError(f"{name} must be one of {', '.join(map(repr, options))}; got {value!r}")
    return value


def array(
    name: str,
    value,
    ndim: Optional[int] = None,
    shape: Optional[tuple] = None,
    finite: bool = True,
    min_size: int = 0,
) -> np.ndarray:
    """A C-contiguous float64 array, checked for dtype, shape and finiteness.

    ``shape`` may use ``None`` for a free dimension, e.g. ``(None, 3)``.
    Integer and float inputs are accepted; complex, object, string and boolean
    arrays are refused rather than silently converted.
    """
    a = np.asarray(value)
    if a.dtype.kind not in "iuf":
        raise InputError(f"{name} must be a real numeric array, got dtype {a.dtype}")
    a = np.ascontiguousarray(a, dtype=np.float64)
    if ndim is not None and a.ndim != ndim:
        raise InputError(f"{name} must be {ndim}-dimensional, got shape {a.shape}")
    if shape is not None:
        if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise InputError(f"{name} must have shape {want}, got {a.shape}")
    if a.size < min_size:
        raise InputError(f"{name} must have at least {min_size} entries, got {a.size}")
    if finite and a.size and not np.all(np.isfinite(a)):
        bad = np.flatnonzero(~np.isfinite(a.ravel()))[0]
        idx = np.unravel_index(bad, a.shape)
        raise InputError(f"{name} has a non-finite entry at index {tuple(int(i) for i in idx)}: {a[idx]}")
    return a


def increasing(name: str, a: np.ndarray, strict: bool = True) -> np.ndarray:
    """A 1D array sorted in increasing order."""
    d = np.diff(a)
    bad = np.flatnonzero(d <= 0 if strict else d < 0)
    if bad.size:
        i = int(bad[0])
        word = "strictly increasing" if strict else "sorted (non-decreasing)"
        raise InputError(f"{name} must be {word}: entry {i + 1} ({a[i + 1]}) follows {a[i]}")
    return a


def _as_float(name: str, value) -> float:
    # Numbers only: a numeric string ("0.1") is refused rather than converted.
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        if not (isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"):
            raise InputError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {type(value).__name__} {value!r}") from None
