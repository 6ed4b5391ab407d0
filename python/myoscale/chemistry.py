"""Calcium kinetics and activation (SPEC.md §3; dissertation §3.1.4, §8.4).

Model (SPEC.md §3.1; [Ca] in umol/mg, t in s)::

    d[Ca]/dt = R0 chi(t) (1 - [Ca]/[Ca]*) - V_m [Ca]/(K_m + [Ca])
    chi(t)   = sum_i pulse(t - t_i),   pulse(t) = H(t)(exp(-t/tau1) - exp(-t/tau2))/(tau1 - tau2)
    alpha    = [Ca]^2/([Ca]^2 + mu^2)

Each node has its own list of arrival (pulse) times t_i, e.g. the downward
threshold crossings of the membrane potential (SPEC.md §2.1, as
:func:`myoscale.detect_crossings` returns them). The integration runs in C++
for all nodes at once (``myoscale._core.integrate_calcium``); this module
validates, names parameter sets and packages results.

Schemes:

* ``"forward_euler"`` -- SPEC.md §3.2 exactly: chi at t_n. Linear-stability
  bound :func:`stability_bound` (0.01493 s for the rat set); it keeps
  0 <= [Ca] <= [Ca]* for any pulse phase only below :func:`positivity_bound`
  (7.48e-3 s).
* ``"exact_release"`` -- SPEC.md §3.3 (CA-1b): over each step the saturating
  release is solved exactly, x <- [Ca]* - ([Ca]* - x) exp(-R0 X/[Ca]*) with X
  the exact integral of chi over the step, then forward-Euler uptake. Converged
  to 1e-3 at dt = 0.01 s.

Pipeline time scale (SPEC.md §3.4): the excitation runs in ms, the calcium ODE
in s; :func:`pipeline_calcium` converts with ``calcium_time_scale`` s_c (1e-3).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Dict, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core
from . import _validate as v
from .errors import InputError

__all__ = [
    "CalciumParameters",
    "CALCIUM_PARAMETER_SETS",
    "CALCIUM_PARAMETER_UNITS",
    "calcium_parameters",
    "ArrivalLists",
    "arrival_lists",
    "pulse",
    "pulse_integral",
    "pulse_peak",
    "pulse_train",
    "pulse_train_times",
    "activation",
    "stability_bound",
    "positivity_bound",
    "CalciumStats",
    "CalciumResult",
    "simulate_calcium",
    "PeriodStudy",
    "stimulation_period_study",
    "pipeline_calcium",
    "DEFAULT_CALCIUM_TIME_SCALE",
]

SCHEMES = ("forward_euler", "exact_release")

#: Units of the :class:`CalciumParameters` fields (SPEC.md §0, §3.1).
CALCIUM_PARAMETER_UNITS: Dict[str, str] = {
    "tau1": "s",
    "tau2": "s",
    "r0": "umol/mg",
    "ca_star": "umol/mg",
    "vm": "umol/mg/s",
    "km": "umol/mg",
    "ca0": "umol/mg",
    "mu": "umol/mg",
}

#: s_c of SPEC.md §3.4: t_calcium[s] = s_c * t_excitation[ms].
DEFAULT_CALCIUM_TIME_SCALE = 1e-3


@dataclass(frozen=True)
class CalciumParameters:
    """Constants of SPEC.md §3.1 (units in :data:`CALCIUM_PARAMETER_UNITS`).

    ``tau1``/``tau2`` pulse decay/rise times, ``r0`` release per pulse at low
    [Ca] (the pulse integrates to 1), ``ca_star`` saturation [Ca]*, ``vm`` and
    ``km`` Michaelis-Menten uptake, ``ca0`` initial [Ca], ``mu`` the
    half-activation concentration of alpha. Validated on construction
    (InputError for negative rates or concentrations, tau1 == tau2,
    ca0 outside [0, ca_star]).
    """

    tau1: float = 0.005
    tau2: float = 0.001
    r0: float = 0.2
    ca_star: float = 0.2
    vm: float = 0.047
    km: float = 0.2
    ca0: float = 0.2
    mu: float = 0.1
    name: str = "custom"
    source: str = ""

    def __post_init__(self):
        for f in CALCIUM_PARAMETER_UNITS:
            object.__setattr__(self, f, v.finite(f, getattr(self, f)))
        _core.calcium_validate_parameters(self.as_dict())

    def as_dict(self) -> Dict[str, float]:
        """The numeric constants by name (what the C++ core receives)."""
        return {f: getattr(self, f) for f in CALCIUM_PARAMETER_UNITS}

    def replace(self, **changes) -> "CalciumParameters":
        """A validated copy with some constants changed (name becomes 'custom' unless given)."""
        unknown = set(changes) - set(CALCIUM_PARAMETER_UNITS) - {"name", "source"}
        if unknown:
            raise InputError(f"unknown calcium parameter(s) {sorted(unknown)}; known: {list(CALCIUM_PARAMETER_UNITS)}")
        changes.setdefault("name", self.name + "*" if self.name != "custom" else "custom")
        return dataclasses.replace(self, **changes)

    def describe(self) -> str:
        """One line per constant with its unit, then the source."""
        lines = [f"{f} = {getattr(self, f)!r} {u}" for f, u in CALCIUM_PARAMETER_UNITS.items()]
        return "\n".join([f"calcium parameters '{self.name}'"] + lines + [f"source: {self.source}"])


#: Named parameter sets (SPEC.md §3.1).
CALCIUM_PARAMETER_SETS: Dict[str, CalciumParameters] = {
    "rat": CalciumParameters(
        name="rat",
        source="SPEC.md §3.1 table (dissertation §8.4, rat); K_m printed as '/s', it is a concentration",
    ),
    "pipeline": CalciumParameters(
        vm=0.05,
        ca0=0.0,
        name="pipeline",
        source="SPEC.md §3.1 '§8.5 set' (dissertation §8.5): V_m = 0.05, K_m = 0.2; [A] [Ca]0 = 0 "
        "(with [Ca]0 = [Ca]* the release term is identically zero)",
    ),
}


def calcium_parameters(name: Union[str, CalciumParameters] = "rat", **overrides) -> CalciumParameters:
    """A named parameter set ('rat' §8.4, 'pipeline' §8.5), optionally with constants overridden."""
    if isinstance(name, CalciumParameters):
        p = name
    else:
        v.choice("parameter set", name, tuple(CALCIUM_PARAMETER_SETS))
        p = CALCIUM_PARAMETER_SETS[name]
    return p.replace(**overrides) if overrides else p


# ---------------------------------------------------------------------------
# pulses and activation


def _pulse_taus(params) -> Tuple[float, float]:
    p = calcium_parameters(params)
    return p.tau1, p.tau2


def pulse(t, params: Union[str, CalciumParameters] = "rat") -> np.ndarray:
    """chi_hat(t) = H(t)(exp(-t/tau1) - exp(-t/tau2))/(tau1 - tau2), elementwise (0 for t <= 0)."""
    tau1, tau2 = _pulse_taus(params)
    t = v.array("t", t)
    return _core.calcium_pulse(t, tau1, tau2)


def pulse_integral(a, b, params: Union[str, CalciumParameters] = "rat") -> np.ndarray:
    """Exact integral of chi_hat over [a, b] (elementwise, broadcast); over [0, inf) it is 1."""
    tau1, tau2 = _pulse_taus(params)
    a = v.array("a", a, finite=False)
    b = v.array("b", b, finite=False)
    a, b = np.broadcast_arrays(a, b)
    if np.any(np.isnan(a)) or np.any(np.isnan(b)) or np.any(np.isneginf(b)):
        raise InputError("pulse_integral: a and b must not be NaN, and b must not be -inf")
    if np.any(a > b):
        raise InputError("pulse_integral: every interval must satisfy a <= b")
    return _core.calcium_pulse_integral(np.ascontiguousarray(a), np.ascontiguousarray(b), tau1, tau2)


def pulse_peak(params: Union[str, CalciumParameters] = "rat") -> Tuple[float, float]:
    """(t*, max chi_hat): t* = tau1 tau2 ln(tau1/tau2)/(tau1 - tau2) (2.0118 ms, 133.748 /s for the rat set)."""
    tau1, tau2 = _pulse_taus(params)
    return float(_core.calcium_pulse_peak_time(tau1, tau2)), float(_core.calcium_pulse_max(tau1, tau2))


def pulse_train_times(period: float, t_end: float, t_first: float = 0.0) -> np.ndarray:
    """Pulse times t_i = t_first + i*period for t_i < t_end (SPEC.md §3.2, §3.4: a pulse at t_end is excluded)."""
    period = v.positive("period", period)
    t_first = v.finite("t_first", t_first)
    t_end = v.finite("t_end", t_end)
    n = int(np.ceil((t_end - t_first) / period - 1e-9)) if t_end > t_first else 0
    return t_first + period * np.arange(max(n, 0), dtype=np.float64)


def activation(ca, mu: float = 0.1) -> np.ndarray:
    """alpha([Ca]) = [Ca]^2/([Ca]^2 + mu^2) elementwise (SPEC.md §3.1); [Ca] must be >= 0."""
    mu = v.positive("mu", mu)
    ca = v.array("ca", ca)
    if ca.size and ca.min() < 0.0:
        raise InputError(f"ca must be a non-negative concentration, got a minimum of {ca.min()!r}")
    return _core.calcium_activation(ca, mu)


def stability_bound(params: Union[str, CalciumParameters] = "rat", scheme: str = "forward_euler") -> float:
    """Linear-stability step bound [s] of a scheme (SPEC.md §3.1, eq 8.16).

    forward_euler: 2/(max chi_hat R0/[Ca]* + V_m/K_m) (0.01493 s, rat);
    exact_release: 2 K_m/V_m (only the forward-Euler uptake is bounded).
    """
    v.choice("scheme", scheme, SCHEMES)
    return float(_core.calcium_stability_bound(calcium_parameters(params).as_dict(), scheme))


def positivity_bound(params: Union[str, CalciumParameters] = "rat") -> float:
    """Forward-Euler positivity bound [Ca]*/(R0 max chi_hat) [s] (7.48e-3 s, rat; SPEC.md §3.1)."""
    return float(_core.calcium_positivity_bound(calcium_parameters(params).as_dict()))


# ---------------------------------------------------------------------------
# arrival lists


@dataclass(frozen=True)
class ArrivalLists:
    """Per-node sorted pulse times in CSR form: node j has ``times[indptr[j]:indptr[j+1]]``."""

    indptr: np.ndarray
    times: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(self.indptr.size - 1)

    def node(self, j: int) -> np.ndarray:
        return self.times[self.indptr[j] : self.indptr[j + 1]]

    @classmethod
    def from_csr(cls, indptr, times) -> "ArrivalLists":
        """Validated lists from (indptr, times), e.g. the 2D result of the crossing detector's core call."""
        ip = np.asarray(indptr)
        if ip.dtype.kind not in "iu" or ip.ndim != 1 or ip.size < 2:
            raise InputError(f"indptr must be a 1D integer array with n_nodes + 1 >= 2 entries, got {ip.dtype} {ip.shape}")
        ip = np.ascontiguousarray(ip, dtype=np.int64)
        t = v.array("arrival times", times, ndim=1)
        if ip[0] != 0 or np.any(np.diff(ip) < 0) or ip[-1] != t.size:
            raise InputError(
                f"indptr must start at 0, be non-decreasing and end at the number of times ({t.size}); got "
                f"start {ip[0]}, end {ip[-1]}"
            )
        _check_sorted(ip, t)
        return cls(ip, t)

    @classmethod
    def from_lists(cls, lists: Sequence) -> "ArrivalLists":
        """Validated lists from one array-like of times per node."""
        arrays = [v.array(f"arrival times of node {j}", a, ndim=1) for j, a in enumerate(lists)]
        if not arrays:
            raise InputError("arrival times are empty: need at least one node (one list of pulse times per node)")
        ip = np.zeros(len(arrays) + 1, dtype=np.int64)
        ip[1:] = np.cumsum([a.size for a in arrays])
        t = np.concatenate(arrays) if ip[-1] else np.zeros(0)
        _check_sorted(ip, t)
        return cls(ip, t)


def _check_sorted(indptr: np.ndarray, times: np.ndarray) -> None:
    """Each node's list sorted (non-decreasing); vectorized over nodes."""
    if times.size < 2:
        return
    d = np.diff(times)
    same_node = np.ones(d.size, dtype=bool)
    starts = indptr[1:-1]
    starts = starts[(starts > 0) & (starts < times.size)]
    same_node[starts - 1] = False  # pairs that straddle two nodes
    bad = np.flatnonzero((d < 0) & same_node)
    if bad.size:
        k = int(bad[0]) + 1
        node = int(np.searchsorted(indptr, k, side="right") - 1)
        raise InputError(f"arrival times of node {node} must be sorted: {times[k]!r} follows {times[k - 1]!r}")


def arrival_lists(arrivals) -> ArrivalLists:
    """Normalize pulse times: an ArrivalLists, a 1D array (one node) or a sequence of 1D arrays (one per node)."""
    if isinstance(arrivals, ArrivalLists):
        return arrivals
    if isinstance(arrivals, np.ndarray) or np.isscalar(arrivals):
        a = np.asarray(arrivals)
        if a.ndim != 1:
            raise InputError(
                f"arrival times must be a 1D array (one node), a list of 1D arrays or ArrivalLists, got shape {a.shape}"
            )
        return ArrivalLists.from_lists([a])
    seq = list(arrivals)
    if seq and all(np.isscalar(x) for x in seq):
        return ArrivalLists.from_lists([np.asarray(seq, dtype=float)])
    return ArrivalLists.from_lists(seq)


def pulse_train(t, arrivals, params: Union[str, CalciumParameters] = "rat") -> np.ndarray:
    """chi(t) = sum_i chi_hat(t - t_i) at sample times t: shape (len(t), n_nodes)."""
    tau1, tau2 = _pulse_taus(params)
    t = v.array("t", t, ndim=1)
    al = arrival_lists(arrivals)
    return _core.calcium_pulse_train(t, al.indptr, al.times, tau1, tau2)


# ---------------------------------------------------------------------------
# integration


@dataclass
class CalciumStats:
    """Per-node statistics over the samples t_n in ``window`` (sample means, SPEC.md §3.2)."""

    window: Tuple[float, float]
    n_samples: int
    mean_ca: np.ndarray
    min_ca: np.ndarray
    max_ca: np.ndarray
    mean_alpha: np.ndarray
    min_alpha: np.ndarray
    max_alpha: np.ndarray


@dataclass
class CalciumResult:
    """Result of :func:`simulate_calcium`.

    ``times`` are the recorded t_n (calcium clock, s); ``calcium`` has shape
    (len(times), n_nodes) or is None when no history was asked for. After an
    allowed unstable run that diverged, ``diverged_step`` is the first step
    with a non-finite state and every output stops at ``steps_done`` (the last
    finite state for all nodes).
    """

    params: CalciumParameters
    scheme: str
    dt: float
    t_start: float
    n_steps: int
    steps_done: int
    diverged_step: Optional[int]
    times: Optional[np.ndarray]
    calcium: Optional[np.ndarray]
    final_ca: np.ndarray
    stats: Optional[CalciumStats]
    time_scale: float = 1.0
    extra: dict = field(default_factory=dict)

    @property
    def diverged(self) -> bool:
        return self.diverged_step is not None

    @property
    def alpha(self) -> Optional[np.ndarray]:
        """alpha at the recorded samples (same shape as ``calcium``)."""
        if self.calcium is None:
            return None
        return _core.calcium_activation(np.ascontiguousarray(self.calcium), self.params.mu)

    @property
    def times_excitation(self) -> Optional[np.ndarray]:
        """Recorded times in the excitation clock (ms in the pipeline): times / time_scale."""
        return None if self.times is None else self.times / self.time_scale


def simulate_calcium(
    arrivals,
    t_end: float,
    dt: float = 0.01,
    params: Union[str, CalciumParameters] = "rat",
    scheme: str = "forward_euler",
    t_start: float = 0.0,
    ca0=None,
    record_every: Optional[int] = None,
    window: Optional[Tuple[float, float]] = None,
    allow_unstable: bool = False,
    allow_empty: bool = False,
    threads: Optional[int] = None,
) -> CalciumResult:
    """Integrate the calcium ODE (SPEC.md §3) for every node at once.

    arrivals: pulse times per node (see :func:`arrival_lists`); a run with no
    pulse at all is refused unless ``allow_empty`` (single nodes may have none).
    The run takes N = round((t_end - t_start)/dt) steps (SPEC.md §0).
    record_every: store [Ca] at every k-th step (including t_start); None stores
    nothing (use ``window`` statistics for large node counts).
    window: (start, end): per-node mean/min/max of [Ca] and alpha over the t_n in it.
    ca0: scalar or one value per node (default params.ca0), in [0, ca_star].
    A step above the scheme's :func:`stability_bound` raises StabilityError
    unless allow_unstable=True.
    """
    p = calcium_parameters(params)
    v.choice("scheme", scheme, SCHEMES)
    al = arrival_lists(arrivals)
    if al.times.size == 0 and not allow_empty:
        raise InputError(
            "arrival times are empty: no node has a pulse (pass allow_empty=True to integrate pure uptake)"
        )
    dt = v.positive("dt", dt)
    t_start = v.finite("t_start", t_start)
    t_end = v.finite("t_end", t_end)
    if not t_end > t_start:
        raise InputError(f"t_end ({t_end}) must be greater than t_start ({t_start})")
    n_steps = int(round((t_end - t_start) / dt))
    if n_steps < 1:
        raise InputError(f"the run [{t_start}, {t_end}] is shorter than half a step dt = {dt}")
    rec = 0 if record_every is None else v.positive_int("record_every", record_every)
    ca0_arr = None
    if ca0 is not None:
        ca0_arr = v.array("ca0", ca0)
        if np.ndim(ca0) == 0:
            ca0_arr = np.full(al.n_nodes, float(ca0_arr[0]))
        if ca0_arr.shape != (al.n_nodes,):
            raise InputError(f"ca0 must be a scalar or have one entry per node ({al.n_nodes}), got shape {ca0_arr.shape}")
        if ca0_arr.size and (ca0_arr.min() < 0.0 or ca0_arr.max() > p.ca_star):
            raise InputError(f"ca0 must lie in [0, ca_star = {p.ca_star}] (a concentration), got [{ca0_arr.min()}, {ca0_arr.max()}]")
    win = None
    if window is not None:
        if len(window) != 2:
            raise InputError(f"window must be (start, end), got {window!r}")
        win = (v.finite("window start", window[0]), v.finite("window end", window[1]))
        if win[0] > win[1]:
            raise InputError(f"window must satisfy start <= end, got {win}")
    nthreads = 0 if threads is None else v.positive_int("threads", threads)
    r = _core.integrate_calcium(
        p.as_dict(), al.indptr, al.times, ca0_arr, t_start, dt, n_steps, scheme, bool(allow_unstable), rec, win, nthreads
    )
    steps_done = int(r["steps_done"])
    history = r["history"]
    times = None if history is None else t_start + dt * rec * np.arange(history.shape[0], dtype=np.float64)
    stats = None
    if r["stats"] is not None:
        s = r["stats"]
        stats = CalciumStats(window=win, n_samples=int(r["window_samples"]), **{k: s[k] for k in s})
    return CalciumResult(
        params=p,
        scheme=scheme,
        dt=dt,
        t_start=t_start,
        n_steps=n_steps,
        steps_done=steps_done,
        diverged_step=None if r["diverged_step"] < 0 else int(r["diverged_step"]),
        times=times,
        calcium=history,
        final_ca=r["final_ca"],
        stats=stats,
    )


# ---------------------------------------------------------------------------
# studies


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
    params: Union[str, CalciumParameters] = "rat",
) -> PeriodStudy:
    """SPEC.md §3.3 (CA-1, Fig 8-8): [Ca] from [Ca]0 over [0, t_end] with pulses every P.

    All periods run as nodes of one call (one ragged arrival list each).
    forward_euler at dt = 0.01 is CA-1a; exact_release at dt = 0.01 is CA-1b.
    """
    per = v.array("periods", periods, ndim=1, min_size=1)
    if per.min() <= 0:
        raise InputError(f"periods must be > 0, got {per.min()!r}")
    lists = [pulse_train_times(P, t_end, t_first) for P in per]  # one list per period, not per node
    res = simulate_calcium(lists, t_end=t_end, dt=dt, params=params, scheme=scheme, window=window)
    s = res.stats
    return PeriodStudy(per, s.mean_ca, s.min_ca, s.max_ca, s.mean_alpha, scheme, dt, tuple(window))


def pipeline_calcium(
    arrivals_ms,
    t_end_ms: float = 60.0,
    dt_ms: float = 0.003,
    calcium_time_scale: float = DEFAULT_CALCIUM_TIME_SCALE,
    params: Union[str, CalciumParameters] = "pipeline",
    scheme: str = "forward_euler",
    record_every: Optional[int] = None,
    window_ms: Optional[Tuple[float, float]] = None,
    **kwargs,
) -> CalciumResult:
    """Calcium for arrival times in the excitation clock (ms), SPEC.md §3.4.

    The calcium solver receives t_s = s_c * t_ms (``calcium_time_scale`` s_c,
    default 1e-3: physically consistent). Its own step is dt_ms (0.003 ms by
    default), independent of the excitation step. ``result.times_excitation``
    gives the recorded times back in ms.
    """
    s_c = v.positive("calcium_time_scale", calcium_time_scale)
    al = arrival_lists(arrivals_ms)
    al_s = ArrivalLists(al.indptr, al.times * s_c)
    win = None if window_ms is None else (v.finite("window start", window_ms[0]) * s_c, v.finite("window end", window_ms[1]) * s_c)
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
