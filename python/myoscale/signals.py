"""Threshold-crossing detection for sampled signals (SPEC.md §0, §1.2, §2.1).

One detector serves front positions (over space), arrival times (over time),
neuromuscular-junction events and calcium pulse times. Crossing rule for the
samples (s[k-1], y[k-1]) -> (s[k], y[k]):

* ``direction="down"``: ``y[k-1] > level >= y[k]``
* ``direction="up"``:   ``y[k-1] < level <= y[k]``

The event is at ``s[k]`` (the end of the crossing step, SPEC.md §0) or, with
``interpolate=True``, at the root of the linear interpolant.

After an event the detector is disarmed until the signal has been back past
``rearm_level`` (default: the threshold itself) and ``refractory`` has passed
since the event (§2.1's re-arm rule). A signal that chatters around the
threshold without reaching the re-arm level gives one event.
"""
from __future__ import annotations

from typing import List, Optional, Union

import numpy as np

from . import _core
from . import _validate as v

__all__ = ["detect_crossings", "first_crossing"]


def detect_crossings(
    s,
    y,
    level: float = 0.0,
    direction: str = "down",
    interpolate: bool = False,
    rearm_level: Optional[float] = None,
    refractory: float = 0.0,
    max_events: Optional[int] = None,
) -> Union[np.ndarray, List[np.ndarray]]:
    """All threshold crossings of ``y`` sampled at the strictly increasing ``s``.

    ``y`` is 1D (one signal, returns a 1D array of event coordinates) or 2D
    with one column per signal (returns a list with one array per column).
    """
    out = _detect(s, y, level, direction, interpolate, rearm_level, refractory, max_events)
    if isinstance(out, np.ndarray):
        return out
    indptr, values = out
    return np.split(values, indptr[1:-1])


def _detect(s, y, level, direction, interpolate, rearm_level, refractory, max_events):
    """Validated call into the core; 2D input gives the ragged (indptr, values)."""
    s = v.increasing("s", v.array("s", s, ndim=1))
    y = v.array("y", y)
    if y.ndim not in (1, 2):
        raise v.InputError(f"y must be 1D or 2D (samples x signals), got shape {y.shape}")
    if y.shape[0] != s.shape[0]:
        raise v.InputError(f"y must have one sample per entry of s ({s.shape[0]}), got shape {y.shape}")
    level = v.finite("level", level)
    v.choice("direction", direction, ("up", "down"))
    refractory = v.nonnegative("refractory", refractory)
    rearm = None if rearm_level is None else v.finite("rearm_level", rearm_level)
    me = -1 if max_events is None else v.positive_int("max_events", max_events)
    return _core.detect_crossings(s, y, level, direction, v.flag("interpolate", interpolate), rearm, refractory, me)


def first_crossing(s, y, level: float = 0.0, direction: str = "down", interpolate: bool = False):
    """The first crossing of each signal (NaN where there is none).

    For a 1D ``y`` returns a float; for a 2D ``y`` an array with one entry per column.
    """
    res = _detect(s, y, level, direction, interpolate, None, 0.0, 1)
    if isinstance(res, np.ndarray):
        return float(res[0]) if res.size else float("nan")
    indptr, values = res
    first = np.full(indptr.size - 1, np.nan)
    has = np.diff(indptr) > 0
    first[has] = values[indptr[:-1][has]]
    return first
