"""SPEC.md §3 studies on the calcium model (:mod:`myoscale.chemistry`).

* :func:`stimulation_period_study` -- the §3.3 table (CA-1a/b, Fig 8-8):
  mean/min/max [Ca] and mean alpha over a window for pulses every P.
* :func:`pipeline_calcium` -- calcium for arrival times in the excitation
  clock (ms), SPEC.md §3.4 (CA-2), converted with the time scale s_c.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from .. import _validate as v
from ..chemistry import ArrivalLists, CalciumResult, arrival_lists, pulse_train_times, simulate_calcium
from ..errors import InputError

__all__ = ["PeriodStudy", "stimulation_period_study", "pipeline_calcium", "DEFAULT_CALCIUM_TIME_SCALE"]

#: s_c of SPEC.md §3.4: t_calcium[s] = s_c * t_excitation[ms].
DEFAULT_CALCIUM_TIME_SCALE = 1e-3


@dataclass
class PeriodStudy:
    """SPEC.md §3.3 table: one row per stimulation period."""

    period: np.ndarray
    mean_ca: np.ndarray
    min_ca: np.ndarray
    max_ca: np.ndarray
    mean_alpha: np.ndarray
    scheme: str
    dt: float
    window: Tuple[float, float]

    def rows(self):
        """(period, mean [Ca], (min, max), mean alpha) per period."""
        return [
            (float(P), float(m), (float(lo), float(hi)), float(a))
            for P, m, lo, hi, a in zip(self.period, self.mean_ca, self.min_ca, self.max_ca, self.mean_alpha)
        ]


def stimulation_period_study(
    periods: Sequence[float] = (0.5, 1.5, 2.5),
    t_end: float = 10.0,
    window: Tuple[float, float] = (5.0, 10.0),
    dt: float = 0.01,
    scheme: str = "forward_euler",
    t_first: float = 0.0,
    params="rat",
) -> PeriodStudy:
    """SPEC.md §3.3 (CA-1, Fig 8-8): [Ca] from [Ca]0 over [0, t_end] with pulses every P.

    All periods run as nodes of one call (one ragged arrival list each).
    forward_euler at dt = 0.01 is CA-1a; exact_release at dt = 0.01 is CA-1b.
    """
    per = v.array("periods", periods, ndim=1, min_size=1)
    if per.min() <= 0:
        raise InputError(f"periods must be > 0, got {per.min()!r}")
    if window is None:
        raise InputError("window must be (start, end), got None")
    lists = [pulse_train_times(P, t_end, t_first) for P in per]  # one list per period, not per node
    res = simulate_calcium(lists, t_end=t_end, dt=dt, params=params, scheme=scheme, window=window)
    s = res.stats
    return PeriodStudy(per, s.mean_ca, s.min_ca, s.max_ca, s.mean_alpha, scheme, dt, tuple(s.window))


def pipeline_calcium(
    arrivals_ms,
    t_end_ms: float = 60.0,
    dt_ms: float = 0.003,
    calcium_time_scale: float = DEFAULT_CALCIUM_TIME_SCALE,
    params="pipeline",
    scheme: str = "forward_euler",
    record_every: Optional[int] = None,
    window_ms: Optional[Tuple[float, float]] = None,
    **kwargs,
) -> CalciumResult:
    """Calcium for arrival times in the excitation clock (ms), SPEC.md §3.4.

    The calcium solver receives t_s = s_c * t_ms (``calcium_time_scale`` s_c,
    default 1e-3: physically consistent). Its own step is dt_ms (0.003 ms by
    default), independent of the excitation step. ``result.times_excitation``
    gives the recorded times back in ms. Other keywords go to
    :func:`myoscale.chemistry.simulate_calcium`.
    """
    s_c = v.positive("calcium_time_scale", calcium_time_scale)
    al = arrival_lists(arrivals_ms)
    al_s = ArrivalLists(al.indptr, al.times * s_c)
    win = None
    if window_ms is not None:
        if isinstance(window_ms, (str, bytes)) or np.ndim(window_ms) != 1 or len(window_ms) != 2:
            raise InputError(f"window_ms must be (start, end), got {window_ms!r}")
        win = (v.finite("window_ms start", window_ms[0]) * s_c, v.finite("window_ms end", window_ms[1]) * s_c)
    res = simulate_calcium(
        al_s,
        t_end=v.positive("t_end_ms", t_end_ms) * s_c,
        dt=v.positive("dt_ms", dt_ms) * s_c,
        params=params,
        scheme=scheme,
        record_every=record_every,
        window=win,
        **kwargs,
    )
    res.time_scale = s_c
    return res
