"""Calcium kinetics and activation (SPEC.md §3; dissertation §3.1.4, §8.4).

Model (SPEC.md §3.1; [Ca] in umol/mg, t in s)::

    d[Ca]/dt = R0 chi(t) (1 - [Ca]/[Ca]*) - V_m [Ca]/(K_m + [Ca])
    chi(t)   = sum_i pulse(t - t_i),   pulse(t) = H(t)(exp(-t/tau1) - exp(-t/tau2))/(tau1 - tau2)
    alpha    = [Ca]^2/([Ca]^2 + mu^2)

Each node has its own list of arrival (pulse) times t_i, e.g. the downward
threshold crossings of the membrane potential (SPEC.md §2.1, as
:func:`myoscale.detect_crossings` returns them). The integration runs in C++
for all nodes at once (``myoscale._core.integrate_calcium``); this module
checks types and shapes and packages results. The parameters are declared
once, in C++ (model ``"calcium"``, named sets ``"rat"`` §8.4 and
``"pipeline"`` §8.5): see ``myoscale.Parameters("calcium", set="rat")``.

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
in s; :func:`myoscale.studies.calcium.pipeline_calcium` converts with
``calcium_time_scale`` s_c (1e-3). The SPEC studies (the stimulation-period
table) live in :mod:`myoscale.studies.calcium`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence, Tuple

import numpy as np

from . import _core
from . import _validate as v
from .parameters import as_struct
from .errors import InputError, interrupted

__all__ = [
    "CalciumParameters",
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
]

SCHEMES = ("forward_euler", "exact_release")

#: The table-bound struct of SPEC.md §3.1 (C++ declares names, units, ranges, defaults and sets).
CalciumParameters = _core.CalciumParameters


def calcium_parameters(params="rat", **overrides) -> CalciumParameters:
    """The §3.1 constants: a named set ('rat' §8.4, 'pipeline' §8.5), a
    :class:`myoscale.Parameters`, a mapping or a CalciumParameters, with
    constants overridden by keyword. Checked in C++: the table's ranges, then
    tau1 != tau2 and ca0 <= ca_star."""
    p = as_struct(CalciumParameters, params, overrides, default="rat")
    _core.calcium_validate_parameters(p)
    return p


# ---------------------------------------------------------------------------
# pulses and activation


def _pulse_taus(params) -> Tuple[float, float]:
    p = calcium_parameters(params)
    return p.tau1, p.tau2


def pulse(t, params="rat") -> np.ndarray:
    """chi_hat(t) = H(t)(exp(-t/tau1) - exp(-t/tau2))/(tau1 - tau2), elementwise (0 for t <= 0)."""
    tau1, tau2 = _pulse_taus(params)
    t = v.array("t", t)
    return _core.calcium_pulse(t, tau1, tau2)


def pulse_integral(a, b, params="rat") -> np.ndarray:
    """Exact integral of chi_hat over [a, b] (elementwise, broadcast); over [0, inf) it is 1."""
    tau1, tau2 = _pulse_taus(params)
    a = v.array("a", a, finite=False)
    b = v.array("b", b, finite=False)
    try:
        a, b = np.broadcast_arrays(a, b)
    except ValueError:
        raise InputError(f"pulse_integral: a {a.shape} and b {b.shape} must have the same (or broadcastable) shapes") from None
    if np.any(np.isnan(a)) or np.any(np.isnan(b)) or np.any(np.isneginf(b)):
        raise InputError("pulse_integral: a and b must not be NaN, and b must not be -inf")
    if np.any(a > b):
        raise InputError("pulse_integral: every interval must satisfy a <= b")
    return _core.calcium_pulse_integral(np.ascontiguousarray(a), np.ascontiguousarray(b), tau1, tau2)


def pulse_peak(params="rat") -> Tuple[float, float]:
    """(t*, max chi_hat): t* = tau1 tau2 ln(tau1/tau2)/(tau1 - tau2) (2.0118 ms, 133.748 /s for the rat set)."""
    tau1, tau2 = _pulse_taus(params)
    return float(_core.calcium_pulse_peak_time(tau1, tau2)), float(_core.calcium_pulse_max(tau1, tau2))


def pulse_train_times(period: float, t_end: float, t_first: float = 0.0) -> np.ndarray:
    """Pulse times t_i = t_first + i*period for t_i < t_end (SPEC.md §3.2, §3.4: a pulse at t_end is excluded)."""
    period = v.positive("period", period)
    t_first = v.finite("t_first", t_first)
    t_end = v.finite("t_end", t_end)
    n = int(np.ceil((t_end - t_first) / period - 1e-9)) if t_end > t_first else 0
    v.memory(f"{n} pulse times (period {period:g} over [{t_first:g}, {t_end:g}))", 16.0 * n)
    return t_first + period * np.arange(max(n, 0), dtype=np.float64)


def activation(ca, mu: Optional[float] = None, params="rat") -> np.ndarray:
    """alpha([Ca]) = [Ca]^2/([Ca]^2 + mu^2) elementwise (SPEC.md §3.1); [Ca] must be >= 0.
    mu: the half-activation concentration, by default ``params.mu`` (0.1 umol/mg, rat)."""
    mu = calcium_parameters(params).mu if mu is None else v.positive("mu", mu)
    ca = v.array("ca", ca)
    if ca.size and ca.min() < 0.0:
        raise InputError(f"ca must be a non-negative concentration, got a minimum of {ca.min()!r}")
    return _core.calcium_activation(ca, mu)


def stability_bound(params="rat", scheme: str = "forward_euler") -> float:
    """Linear-stability step bound [s] of a scheme (SPEC.md §3.1, eq 8.16).

    forward_euler: 2/(max chi_hat R0/[Ca]* + V_m/K_m) (0.01493 s, rat);
    exact_release: 2 K_m/V_m (only the forward-Euler uptake is bounded).
    """
    v.choice("scheme", scheme, SCHEMES)
    return float(_core.calcium_stability_bound(calcium_parameters(params), scheme))


def positivity_bound(params="rat") -> float:
    """Forward-Euler positivity bound [Ca]*/(R0 max chi_hat) [s] (7.48e-3 s, rat; SPEC.md §3.1)."""
    return float(_core.calcium_positivity_bound(calcium_parameters(params)))


# ---------------------------------------------------------------------------
# arrival lists


@dataclass(frozen=True)
class ArrivalLists:
    """Per-node sorted pulse times in CSR form: node j has ``times[indptr[j]:indptr[j+1]]``.

    Validated on construction (issue #10 item 1): indptr is a 1D integer array
    starting at 0, non-decreasing and ending at ``times.size``; each node's
    times are finite and sorted.
    """

    indptr: np.ndarray
    times: np.ndarray

    def __post_init__(self):
        ip = np.asarray(self.indptr)
        if ip.dtype.kind not in "iu" or ip.ndim != 1 or ip.size < 2:
            raise InputError(f"indptr must be a 1D integer array with n_nodes + 1 >= 2 entries, got {ip.dtype} {ip.shape}")
        ip = np.ascontiguousarray(ip, dtype=np.int64)
        t = v.array("arrival times", self.times, ndim=1)
        if ip[0] != 0 or np.any(np.diff(ip) < 0) or ip[-1] != t.size:
            raise InputError(
                f"indptr must start at 0, be non-decreasing and end at the number of times ({t.size}); got "
                f"start {ip[0]}, end {ip[-1]}"
            )
        _check_sorted(ip, t)
        object.__setattr__(self, "indptr", ip)
        object.__setattr__(self, "times", t)

    @property
    def n_nodes(self) -> int:
        return int(self.indptr.size - 1)

    def node(self, j: int) -> np.ndarray:
        j = v.positive_int("j", j, minimum=0)
        if j >= self.n_nodes:
            raise InputError(f"j must be a node index in [0, {self.n_nodes - 1}], got {j}")
        return self.times[self.indptr[j] : self.indptr[j + 1]]

    @classmethod
    def from_csr(cls, indptr, times) -> "ArrivalLists":
        """Validated lists from (indptr, times), e.g. the 2D result of the crossing detector's core call."""
        return cls(indptr, times)

    @classmethod
    def from_lists(cls, lists: Sequence) -> "ArrivalLists":
        """Validated lists from one array-like of times per node."""
        if isinstance(lists, (str, bytes)):
            raise InputError(f"arrival times must be numbers, got {type(lists).__name__} {lists!r}")
        arrays = [v.array(f"arrival times of node {j}", a, ndim=1) for j, a in enumerate(lists)]
        if not arrays:
            raise InputError("arrival times are empty: need at least one node (one list of pulse times per node)")
        ip = np.zeros(len(arrays) + 1, dtype=np.int64)
        ip[1:] = np.cumsum([a.size for a in arrays])
        t = np.concatenate(arrays) if ip[-1] else np.zeros(0)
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
    if isinstance(arrivals, (str, bytes)):
        raise InputError(f"arrival times must be numbers, got {type(arrivals).__name__} {arrivals!r}")
    if isinstance(arrivals, np.ndarray) or np.isscalar(arrivals):
        a = np.asarray(arrivals)
        if a.ndim != 1:
            raise InputError(
                f"arrival times must be a 1D array (one node), a list of 1D arrays or ArrivalLists, got shape {a.shape}"
            )
        return ArrivalLists.from_lists([a])
    try:
        seq = list(arrivals)
    except TypeError:
        raise InputError(
            f"arrival times must be a 1D array, a list of 1D arrays or ArrivalLists, got {type(arrivals).__name__}"
        ) from None
    if seq and all(np.isscalar(x) for x in seq):
        return ArrivalLists.from_lists([np.asarray(seq, dtype=float)])
    return ArrivalLists.from_lists(seq)


def pulse_train(t, arrivals, params="rat") -> np.ndarray:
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
    allowed unstable run that diverged, ``diverged_at_step`` is the first step
    with a non-finite state and every output stops at ``steps_done`` (the last
    finite state for all nodes). A run stopped by ``progress`` or by an
    interrupt (``interrupted``) also stops at ``steps_done``.
    """

    params: CalciumParameters
    scheme: str
    dt: float
    t_start: float
    n_steps: int
    steps_done: int
    diverged_at_step: Optional[int]
    times: Optional[np.ndarray]
    calcium: Optional[np.ndarray]
    final_ca: np.ndarray
    stats: Optional[CalciumStats]
    time_scale: float = 1.0
    parameter_set: Optional[str] = None
    interrupted: bool = False
    extra: dict = field(default_factory=dict)

    @property
    def diverged(self) -> bool:
        return self.diverged_at_step is not None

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


def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be True or False, got {type(value).__name__} {value!r}")
    return bool(value)


def simulate_calcium(
    arrivals,
    t_end: float,
    dt: float = 0.01,
    params="rat",
    scheme: str = "forward_euler",
    t_start: float = 0.0,
    ca0=None,
    record_every: Optional[int] = None,
    window: Optional[Tuple[float, float]] = None,
    allow_unstable: bool = False,
    allow_empty: bool = False,
    threads: Optional[int] = None,
    progress: Optional[Callable[[int, int], Optional[bool]]] = None,
) -> CalciumResult:
    """Integrate the calcium ODE (SPEC.md §3) for every node at once.

    arrivals: pulse times per node (see :func:`arrival_lists`); a run with no
    pulse at all is refused unless ``allow_empty`` (single nodes may have none).
    params: a set name ('rat', 'pipeline'), a :class:`myoscale.Parameters`, a
    mapping of overrides of the rat set, or a CalciumParameters.
    The run takes N = round((t_end - t_start)/dt) steps (SPEC.md §0).
    record_every: store [Ca] at every k-th step (including t_start); None stores
    nothing (use ``window`` statistics for large node counts). The outputs are
    refused above the memory budget (:func:`myoscale.set_memory_budget`).
    window: (start, end): per-node mean/min/max of [Ca] and alpha over the t_n in it.
    ca0: scalar or one value per node (default params.ca0), in [0, ca_star].
    A step above the scheme's :func:`stability_bound` raises StabilityError
    unless allow_unstable=True. threads: None (all cores) or >= 1 (capped at
    the machine's). progress(done, total) is called every few ten ms of work;
    returning False stops the run at a complete step and returns it
    (``steps_done < n_steps``). Ctrl-C stops it there too and raises
    myoscale.Interrupted with ``.result``, the run up to there.
    """
    set_name = params if isinstance(params, str) else None
    p = calcium_parameters(params)
    v.choice("scheme", scheme, SCHEMES)
    al = arrival_lists(arrivals)
    allow_empty = _flag("allow_empty", allow_empty)
    if al.times.size == 0 and not allow_empty:
        raise InputError(
            "arrival times are empty: no node has a pulse (pass allow_empty=True to integrate pure uptake)"
        )
    dt = v.positive("dt", dt)
    t_start = v.finite("t_start", t_start)
    t_end = v.finite("t_end", t_end)
    if not t_end > t_start:
        raise InputError(f"t_end ({t_end}) must be greater than t_start ({t_start})")
    n_steps = v.step_count(t_end - t_start, dt, "t_end")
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
        if isinstance(window, (str, bytes)) or np.ndim(window) != 1 or len(window) != 2:
            raise InputError(f"window must be (start, end), got {window!r}")
        win = (v.finite("window start", window[0]), v.finite("window end", window[1]))
        if win[0] > win[1]:
            raise InputError(f"window must satisfy start <= end, got {win}")
    if progress is not None and not callable(progress):
        raise InputError(f"progress must be callable or None, got {type(progress).__name__}")
    opts = _core.CalciumRunOptions(
        t_start=t_start, dt=dt, n_steps=n_steps, scheme=scheme, allow_unstable=_flag("allow_unstable", allow_unstable),
        record_every=rec, has_window=win is not None, window_lo=win[0] if win else 0.0,
        window_hi=win[1] if win else 0.0, threads=v.threads("threads", threads),
    )
    r = _core.integrate_calcium(params=p, indptr=al.indptr, times=al.times, ca0=ca0_arr, options=opts,
                                progress=progress)
    steps_done = int(r["steps_done"])
    history = r["history"]
    times = None if history is None else t_start + dt * rec * np.arange(history.shape[0], dtype=np.float64)
    stats = None
    if r["stats"] is not None:
        st = r["stats"]
        stats = CalciumStats(window=win, n_samples=int(r["window_samples"]), **{k: st[k] for k in st})
    res = CalciumResult(
        params=p,
        scheme=scheme,
        dt=dt,
        t_start=t_start,
        n_steps=n_steps,
        steps_done=steps_done,
        diverged_at_step=None if r["diverged_at_step"] < 0 else int(r["diverged_at_step"]),
        times=times,
        calcium=history,
        final_ca=r["final_ca"],
        stats=stats,
        parameter_set=set_name,
        interrupted=bool(r["interrupted"]),
    )
    if res.interrupted:
        raise interrupted(
            f"calcium run interrupted at t = {t_start + steps_done * dt:g} s (step {steps_done} of {n_steps}); "
            ".result holds the last complete state",
            result=res,
        )
    return res
