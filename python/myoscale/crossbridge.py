"""Huxley two-state cross-bridge model (SPEC.md §5; dissertation §3.1.5, §4.1).

The bond distribution n(x, t) obeys (eq 4.2, with the two-path rates of
eq 3.19 and the [A] couplings of eqs 3.20–3.21)::

    dn/dt - v(t) dn/dx = a - b n,   F = f + g',  G = f' + g
    strong:  a = alpha p F,  b = alpha F + G
    loose:   a = alpha p F,  b = F + G

with v > 0 shortening, x normalised by r, p = p(l) the overlap factor.

Two explicit solvers (C++ kernels, vectorised over the grid):

* :func:`solve_ftfs` -- forward-time forward-space upwind (eq 4.5) for any
  v(t); the upwind side and the inflow boundary follow the sign of v.
* :func:`solve_characteristic` -- the characteristic-line scheme
  (eqs 4.6–4.9) for constant v, feet at ``x_min + (m + 1/4) dx``.

Both refuse a step above their stability bound (:func:`ftfs_stability_bound`,
:func:`characteristic_stability_bound`) with :class:`myoscale.StabilityError`
unless ``allow_unstable=True``; a run that turns non-finite stops and returns
its history up to the last finite state (``diverged``, ``divergence_step``).

Analytic results: :func:`steady_state` (eq 4.10), :func:`q1_steady`
(eq 4.11), :func:`q0_steady`, :func:`isometric` (eq 4.12),
:func:`max_shortening_velocity`, the force-velocity curve and the Hill fit
(:func:`fit_hill`, eq 4.1).

Example (SPEC.md §5.2 test problem)::

    from myoscale import crossbridge as cb
    run = cb.solve_ftfs(v=10.0, dt=0.001, t_end=0.2)
    run.q1[-1]                 # 0.27860 (first-order upwind; analytic 0.270882)
    cb.q1_steady(10.0)         # 0.270882
    cb.fit_hill().a_h          # 0.743
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Optional, Tuple, Union

import numpy as np

from . import _core
from . import _validate as _v
from .errors import InputError

__all__ = [
    "HuxleyParameters",
    "PARAMETER_INFO",
    "HuxleyRun",
    "Moments",
    "HillFit",
    "rates",
    "overlap_factor",
    "max_total_rate",
    "ftfs_stability_bound",
    "cfl_reference_step",
    "characteristic_stability_bound",
    "step_count",
    "solve_ftfs",
    "solve_characteristic",
    "moments",
    "fibre_force",
    "fibre_stiffness",
    "steady_state",
    "q1_steady",
    "q0_steady",
    "isometric",
    "isometric_fixed_point",
    "isometric_q1_limit",
    "max_shortening_velocity",
    "force_velocity",
    "hill_relation",
    "fit_hill",
    "plot_force_velocity",
]

# name -> (unit, source, meaning)
PARAMETER_INFO: Dict[str, Tuple[str, str, str]] = {
    "f1": ("1/s", "SPEC.md §5.1, eq 4.3", "attachment slope, f = f1 x/r on 0 <= x <= r"),
    "g1": ("1/s", "SPEC.md §5.1, eq 4.4", "detachment slope, g = g1 x/r on 0 <= x <= r"),
    "g2": ("1/s", "SPEC.md §5.1, eq 4.4", "detachment for x < 0"),
    "g3": ("1/s", "SPEC.md §5.1, eq 4.4 [A]", "extra detachment for x > r"),
    "r": ("1 (x normalised)", "SPEC.md §5.1", "attachment range"),
    "f_prime": ("1/s", "SPEC.md §5.1, eq 3.19", "f': reverse rate of path 1 (two-path form), constant"),
    "g_prime": ("1/s", "SPEC.md §5.1, eq 3.19", "g': reverse rate of path 2 (two-path form), constant"),
    "g3_form": ("-", "SPEC.md §5.1 [A]", "'linear': g1 x/r + g3 (x/r - 1); 'proportional': g3 x/r (x > r)"),
    "coupling": ("-", "SPEC.md §5.1 [A], eqs 3.20-3.21", "'strong' or 'loose' coupling of alpha and p(l)"),
    "huxley_C": ("force per unit moment", "SPEC.md §5.1, eq 3.16", "C = m s K/(2L): sigma = C alpha Q1, k = C Q0"),
}


@dataclass(frozen=True)
class HuxleyParameters:
    """Rate constants and model options of SPEC.md §5.1 (see ``PARAMETER_INFO``)."""

    f1: float = 43.3
    g1: float = 4.0
    g2: float = 85.0
    g3: float = 10.0
    r: float = 1.0
    f_prime: float = 0.0
    g_prime: float = 0.0
    g3_form: str = "linear"
    coupling: str = "strong"
    huxley_C: float = 1.0

    def __post_init__(self):
        vals = {}
        for name in ("f1", "g1", "g2", "g3", "f_prime", "g_prime", "huxley_C"):
            vals[name] = _v.nonnegative(name, getattr(self, name))
        vals["r"] = _v.positive("r", self.r)
        _v.choice("g3_form", self.g3_form, ("linear", "proportional"))
        _v.choice("coupling", self.coupling, ("strong", "loose"))
        for name, val in vals.items():
            object.__setattr__(self, name, val)
        core = _core.HuxleyParametersCore(
            f1=vals["f1"], g1=vals["g1"], g2=vals["g2"], g3=vals["g3"], r=vals["r"],
            f_prime=vals["f_prime"], g_prime=vals["g_prime"], g3_form=self.g3_form,
            coupling=self.coupling, huxley_C=vals["huxley_C"])
        # The C++ struct travels with the parameters but is not a dataclass
        # field, so asdict()/replace() see only the documented parameters.
        object.__setattr__(self, "_core_params", core)

    @property
    def plateau(self) -> float:
        """A = f1/(f1 + g1), the attached fraction on [0, r] (eq 4.10)."""
        return self.f1 / (self.f1 + self.g1) if self.f1 + self.g1 > 0 else 0.0

    @staticmethod
    def describe() -> Dict[str, Tuple[str, str, str]]:
        """Units, source and meaning of each parameter."""
        return dict(PARAMETER_INFO)


def _params(params: Optional[HuxleyParameters]) -> HuxleyParameters:
    if params is None:
        return _DEFAULT
    if not isinstance(params, HuxleyParameters):
        raise InputError(f"params must be a HuxleyParameters, got {type(params).__name__}")
    return params


_DEFAULT = HuxleyParameters()


def _unit(name: str, value) -> float:
    return _v.in_range(name, value, 0.0, 1.0)


def _scalar_or_array(values: np.ndarray, like) -> Union[float, np.ndarray]:
    return float(values[0]) if np.ndim(like) == 0 else values.reshape(np.shape(like))


# --------------------------------------------------------------------------- rates


def rates(x, params: Optional[HuxleyParameters] = None) -> Tuple[np.ndarray, np.ndarray]:
    """Attachment f(x) and detachment g(x) (eqs 4.3–4.4) at the points x."""
    p = _params(params)
    xa = _v.array("x", x)
    f, g = _core.huxley_rates(p._core_params, xa.ravel())
    return f.reshape(xa.shape), g.reshape(xa.shape)


def overlap_factor(l):
    """Overlap factor p(l) of eq 3.22 [R], l = l_s/l_opt, clipped to [0, 1]."""
    la = _v.array("l", l)
    return _scalar_or_array(_core.huxley_overlap_factor(la.ravel()), l)


def max_total_rate(params: Optional[HuxleyParameters] = None, alpha: float = 1.0,
                   x_min: float = -5.0, x_max: float = 5.0) -> float:
    """max over [x_min, x_max] of the total rate b (max(f + g) = 85 by default)."""
    p = _params(params)
    lo, hi = _v.finite("x_min", x_min), _v.finite("x_max", x_max)
    if not hi > lo:
        raise InputError(f"x_max ({hi}) must exceed x_min ({lo})")
    return _core.huxley_max_total_rate(p._core_params, _unit("alpha", alpha), lo, hi)


def ftfs_stability_bound(dx: float = 0.02, v: float = 10.0, params: Optional[HuxleyParameters] = None,
                         alpha: float = 1.0, x_min: float = -5.0, x_max: float = 5.0) -> float:
    """FTFS bound 2/(2|v|/dx + max(f + g)) (SPEC.md §5.2; 1.843e-3 for the test problem)."""
    rate = max_total_rate(params, alpha, x_min, x_max)
    return _core.huxley_ftfs_stability_bound(_v.positive("dx", dx), abs(_v.finite("v", v)), rate)


def cfl_reference_step(dx: float = 0.02, v: float = 10.0) -> float:
    """The CFL reference dx/|v| (0.002 for the test problem; inf for v = 0)."""
    return _core.huxley_cfl_reference_step(_v.positive("dx", dx), abs(_v.finite("v", v)))


def characteristic_stability_bound(params: Optional[HuxleyParameters] = None, alpha: float = 1.0,
                                   x_min: float = -5.0, x_max: float = 5.0) -> float:
    """Characteristic-line bound 2/max(f + g) (= 2/85 for the test problem)."""
    return _core.huxley_characteristic_stability_bound(max_total_rate(params, alpha, x_min, x_max))


# --------------------------------------------------------------------------- solvers


def step_count(t_end: float, dt: float) -> int:
    """N = round(T/dt) (SPEC.md §0, halves rounded up); at least one step."""
    t_end = _v.positive("t_end", t_end)
    dt = _v.positive("dt", dt)
    n = int(math.floor(t_end / dt + 0.5))
    if n < 1:
        raise InputError(f"t_end ({t_end}) must be at least half a step dt ({dt})")
    if n > 10_000_000:  # the per-level history costs 64 B per level
        raise InputError(f"t_end/dt = {n} steps is more than 1e7; increase dt")
    return n


@dataclass
class HuxleyRun:
    """History of an FTFS or characteristic-line run.

    Per-level arrays (``t``, ``max_abs_n``, ``max_n``, ``q0``, ``q1``, ``q2``,
    ``force``, ``stiffness``) have ``steps_done + 1`` entries and stop at the
    last finite state. ``x``/``n`` are the nodes and the last finite state
    (FTFS) or the output positions x0 - v t inside the domain (characteristic
    line). ``snapshots`` (FTFS, ``record_every > 0``) holds one row per
    recorded level at times ``snapshot_t``.
    """

    scheme: str
    x: np.ndarray
    n: np.ndarray
    t: np.ndarray
    max_abs_n: np.ndarray
    max_n: np.ndarray
    q0: np.ndarray
    q1: np.ndarray
    q2: np.ndarray
    force: np.ndarray
    stiffness: np.ndarray
    snapshots: np.ndarray
    snapshot_t: np.ndarray
    dt: float
    dx: float
    steps_requested: int
    steps_done: int
    diverged: bool
    divergence_step: Optional[int]
    stability_bound: float
    above_bound: bool

    @property
    def t_end(self) -> float:
        """Time of the last finite level."""
        return float(self.t[-1])

    def level(self, t: float) -> int:
        """Index of the time level round(t/dt); InputError past the last finite level."""
        k = int(math.floor(_v.nonnegative("t", t) / self.dt + 0.5))
        if k > self.steps_done:
            raise InputError(f"t = {t} is past the last finite level t = {self.t_end}"
                             + (f" (the run diverged at step {self.divergence_step})" if self.diverged else ""))
        return k

    def max_abs_at(self, t: float) -> float:
        """max |n| at time t (nearest level)."""
        return float(self.max_abs_n[self.level(t)])

    def plot(self, ax=None, analytic_v: Optional[float] = None, params: Optional[HuxleyParameters] = None):
        """Plot n(x) at the last level (and the analytic steady state for v = analytic_v)."""
        ax = _axes(ax)
        ax.plot(self.x, self.n, label=f"{self.scheme}, t = {self.t_end:g}")
        if analytic_v is not None:
            ax.plot(self.x, steady_state(self.x, analytic_v, params), "k--", label=f"n_s, v = {analytic_v:g}")
        ax.set_xlabel("x (normalised by r)")
        ax.set_ylabel("n")
        ax.legend()
        return ax


def _drive(v, alpha, steps: int, constant_v_only: bool):
    va = _v.array("v", v)
    if va.ndim > 1:
        raise InputError(f"v must be a number or a 1D array of per-step samples, got shape {va.shape}")
    va = va.reshape(-1)
    if constant_v_only and va.size != 1:
        raise InputError(f"the characteristic-line scheme needs a constant v (got {va.size} samples); "
                         "use solve_ftfs for a time-varying v")
    if va.size not in (1, steps):
        raise InputError(f"v must be a number or one sample per step ({steps} = round(t_end/dt)), "
                         f"got {va.size} samples")
    aa = _v.array("alpha", alpha)
    if aa.ndim > 1:
        raise InputError(f"alpha must be a number or a 1D array of per-level samples, got shape {aa.shape}")
    aa = aa.reshape(-1)
    if aa.size not in (1, steps + 1):
        raise InputError(f"alpha must be a number or one sample per time level ({steps + 1} = steps + 1), "
                         f"got {aa.size} samples")
    if np.any((aa < 0.0) | (aa > 1.0)):
        bad = int(np.flatnonzero((aa < 0.0) | (aa > 1.0))[0])
        raise InputError(f"alpha must lie in [0, 1]; entry {bad} is {aa[bad]}")
    return va, aa


def _grid_args(dx, x_min, x_max):
    return _v.positive("dx", dx), _v.finite("x_min", x_min), _v.finite("x_max", x_max)


def _run(scheme: str, d: dict, dt: float, dx: float) -> HuxleyRun:
    return HuxleyRun(
        scheme=scheme, x=d["x"], n=d["n"], t=d["t"], max_abs_n=d["max_abs_n"], max_n=d["max_n"],
        q0=d["q0"], q1=d["q1"], q2=d["q2"], force=d["force"], stiffness=d["stiffness"],
        snapshots=d["snapshots"], snapshot_t=d["snapshot_t"], dt=dt, dx=dx,
        steps_requested=int(d["steps_requested"]), steps_done=int(d["steps_done"]),
        diverged=bool(d["diverged"]),
        divergence_step=int(d["divergence_step"]) if d["diverged"] else None,
        stability_bound=float(d["stability_bound"]), above_bound=bool(d["above_bound"]))


def solve_ftfs(v, dt: float, t_end: float, *, params: Optional[HuxleyParameters] = None, alpha=1.0,
               overlap: float = 1.0, dx: float = 0.02, x_min: float = -5.0, x_max: float = 5.0,
               n0=None, allow_unstable: bool = False, record_every: int = 0) -> HuxleyRun:
    """FTFS upwind run of eq 4.5 on the nodes x_k = k dx in [x_min, x_max].

    ``v``: a number, or one sample per step (step j uses v[j]); its sign picks
    the upwind side and the inflow boundary (n = 0 at x_max for v > 0, at
    x_min for v < 0; v = 0 is node-wise forward Euler). ``alpha``: a number or
    one sample per time level (steps + 1). ``overlap`` = p(l), see
    :func:`overlap_factor`. ``n0``: initial state on the nodes (default 0).
    Raises StabilityError if dt exceeds :func:`ftfs_stability_bound` (over the
    largest |v| and alpha) unless ``allow_unstable``.
    """
    p = _params(params)
    steps = step_count(t_end, dt)
    dx, x_min, x_max = _grid_args(dx, x_min, x_max)
    va, aa = _drive(v, alpha, steps, False)
    ov = _unit("overlap", overlap)
    if n0 is not None:
        n0 = _v.array("n0", n0, ndim=1)
    rec = _v.positive_int("record_every", record_every, minimum=0)
    d = _core.huxley_solve_ftfs(p._core_params, dx, x_min, x_max, va, aa, ov, float(dt), steps,
                                bool(allow_unstable), rec, n0)
    return _run("ftfs", d, float(dt), dx)


def solve_characteristic(v: float, dt: float, t_end: float, *, params: Optional[HuxleyParameters] = None,
                         alpha=1.0, overlap: float = 1.0, dx: float = 0.02, x_min: float = -5.0,
                         x_max: float = 5.0, allow_unstable: bool = False) -> HuxleyRun:
    """Characteristic-line run (eqs 4.6–4.9) for a constant v, initial state 0.

    Feet x0_m = x_lo + (m + 1/4) dx up to x_hi ([x_min, x_max] extended by vT
    on the inflow side), positions x0_m - v (j dt) from the integer j, Z = 0
    until a position has entered the domain. The result's x/n are the
    positions x0_m - v T inside [x_min, x_max] and n there. Raises
    StabilityError above :func:`characteristic_stability_bound` unless
    ``allow_unstable``.
    """
    p = _params(params)
    steps = step_count(t_end, dt)
    dx, x_min, x_max = _grid_args(dx, x_min, x_max)
    va, aa = _drive(v, alpha, steps, True)
    ov = _unit("overlap", overlap)
    d = _core.huxley_solve_characteristic(p._core_params, dx, x_min, x_max, va, aa, ov, float(dt), steps,
                                          bool(allow_unstable))
    return _run("characteristic", d, float(dt), dx)


# --------------------------------------------------------------------------- moments, force


@dataclass(frozen=True)
class Moments:
    """Q_i = integral of x^i n dx (trapezoidal rule)."""

    q0: float
    q1: float
    q2: float


def moments(x, n) -> Moments:
    """Q0, Q1, Q2 of n sampled at the increasing points x (trapezoid, SPEC.md §5.2)."""
    xa = _v.increasing("x", _v.array("x", x, ndim=1, min_size=2))
    na = _v.array("n", n, ndim=1)
    if na.size != xa.size:
        raise InputError(f"n must have one value per x ({xa.size}), got {na.size}")
    return Moments(*_core.huxley_moments(xa, na))


def fibre_force(q1, alpha=1.0, params: Optional[HuxleyParameters] = None):
    """sigma = C alpha Q1 (eq 3.16), C = params.huxley_C."""
    p = _params(params)
    a = _v.array("alpha", alpha)
    if np.any((a < 0) | (a > 1)):
        raise InputError("alpha must lie in [0, 1]")
    out = p.huxley_C * a * _v.array("q1", q1)
    return float(out[0]) if np.ndim(q1) == 0 and np.ndim(alpha) == 0 else out


def fibre_stiffness(q0, params: Optional[HuxleyParameters] = None):
    """k = C Q0 (eq 3.17), C = params.huxley_C."""
    out = _params(params).huxley_C * _v.array("q0", q0)
    return float(out[0]) if np.ndim(q0) == 0 else out


# --------------------------------------------------------------------------- analytic


def steady_state(x, v: float, params: Optional[HuxleyParameters] = None, alpha: float = 1.0,
                 overlap: float = 1.0):
    """Analytic steady state n_s(x).

    v > 0: eq 4.10 (generalised to alpha, p and both couplings). v = 0: the
    isometric fixed point a/b. v < 0 (lengthening, inflow at x_min; derived
    here, not in the dissertation): 0 for x < 0, A'[1 - exp(-phi' x^2/(|v| r^2))]
    on [0, r], then decaying as exp(-integral_r^x g/|v|). Needs f' = g' = 0
    for v != 0.
    """
    p = _params(params)
    xa = _v.array("x", x)
    out = _core.huxley_steady_state(p._core_params, xa.ravel(), _v.finite("v", v), _unit("alpha", alpha),
                                    _unit("overlap", overlap))
    return _scalar_or_array(out, x)


def q1_steady(v, params: Optional[HuxleyParameters] = None, alpha: float = 1.0, overlap: float = 1.0):
    """Q1(v) of eq 4.11 (v >= 0; Q1(0) = A r^2/2 = 0.457717)."""
    return _steady_moment(_core.huxley_q1_steady, v, params, alpha, overlap,
                          "v must be >= 0 (eq 4.11 is the shortening steady state)")


def q0_steady(v, params: Optional[HuxleyParameters] = None, alpha: float = 1.0, overlap: float = 1.0):
    """Q0(v) = integral of n_s dx, analytic (Q0(10) = 0.764503, Q0(0) = A r = 0.915433)."""
    return _steady_moment(_core.huxley_q0_steady, v, params, alpha, overlap,
                          "v must be >= 0 (shortening steady state)")


def _steady_moment(core_fn, v, params, alpha, overlap, negative_message):
    """Validated call of an analytic steady-state moment kernel over v >= 0."""
    p = _params(params)
    va = _v.array("v", v)
    if np.any(va < 0):
        raise InputError(negative_message)
    out = core_fn(p._core_params, va.ravel(), _unit("alpha", alpha), _unit("overlap", overlap))
    return _scalar_or_array(out, v)


def isometric(x, t: float, n0=0.0, params: Optional[HuxleyParameters] = None, alpha: float = 1.0,
              overlap: float = 1.0):
    """Isometric (v = 0) solution, eq 4.12: n = a/b + (n0 - a/b) exp(-b t)."""
    p = _params(params)
    xa = _v.array("x", x)
    n0a = np.broadcast_to(_v.array("n0", n0), xa.shape) if np.ndim(n0) == 0 else _v.array("n0", n0)
    if n0a.shape != xa.shape:
        raise InputError(f"n0 must be a number or have the shape of x {xa.shape}, got {n0a.shape}")
    out = _core.huxley_isometric(p._core_params, xa.ravel(), _v.nonnegative("t", t),
                                 np.ascontiguousarray(n0a, dtype=float).ravel(), _unit("alpha", alpha),
                                 _unit("overlap", overlap))
    return _scalar_or_array(out, x)


def isometric_fixed_point(x, params: Optional[HuxleyParameters] = None, alpha: float = 1.0,
                          overlap: float = 1.0):
    """n = a/b (f/(f + g) for alpha = p = 1), 0 where a + b = 0."""
    return steady_state(x, 0.0, params, alpha, overlap)


def isometric_q1_limit(params: Optional[HuxleyParameters] = None, alpha: float = 1.0,
                       overlap: float = 1.0) -> float:
    """Q1(t -> inf) at v = 0, analytic: A' r^2/2 (= p(l) 0.457717 for alpha = 1, both couplings)."""
    return float(q1_steady(0.0, params, alpha, overlap))


def max_shortening_velocity(params: Optional[HuxleyParameters] = None) -> float:
    """V_max, the root of Q1(v) (44.340 for the default parameters)."""
    return _core.huxley_max_shortening_velocity(_params(params)._core_params)


def force_velocity(v, params: Optional[HuxleyParameters] = None):
    """Q1(v)/Q1(0) (the model's P/P0)."""
    return q1_steady(v, params) / q1_steady(0.0, params)


def hill_relation(v, v_max: float, a_h: float):
    """Hill's P/P0 = (1 - V/V_max)/(1 + V/(a_H V_max)) (eq 4.1)."""
    vm = _v.positive("v_max", v_max)
    a = _v.positive("a_h", a_h)
    va = _v.array("v", v)
    out = (1.0 - va / vm) / (1.0 + va / (a * vm))
    return float(out[0]) if np.ndim(v) == 0 else out.reshape(np.shape(v))


@dataclass
class HillFit:
    """Least-squares Hill fit (eq 4.1) of Q1(v)/Q1(0) with V_max fixed."""

    a_h: float
    v_max: float
    v: np.ndarray
    ratio: np.ndarray       # Q1(v)/Q1(0), the data
    fitted: np.ndarray      # Hill relation at v
    max_residual: float
    rms_residual: float

    def plot(self, ax=None):
        """Data and fitted Hill curve; returns the axes."""
        return plot_force_velocity(self, ax)


def fit_hill(params: Optional[HuxleyParameters] = None, n_samples: int = 200, v_lo: float = 0.5,
             v_hi_fraction: float = 0.99, v=None) -> HillFit:
    """Fit a_H of Hill's relation with V_max fixed to the root of Q1.

    Default sampling (SPEC.md §5.2): ``n_samples`` uniformly spaced v in
    [v_lo, v_hi_fraction V_max]; pass ``v`` to fit at given velocities instead.
    """
    from scipy.optimize import least_squares

    p = _params(params)
    vmax = max_shortening_velocity(p)
    if v is None:
        n = _v.positive_int("n_samples", n_samples, minimum=2)
        lo = _v.positive("v_lo", v_lo)
        hi = _v.in_range("v_hi_fraction", v_hi_fraction, 0.0, 1.0) * vmax
        if not hi > lo:
            raise InputError(f"v_hi_fraction * V_max ({hi}) must exceed v_lo ({lo})")
        vs = np.linspace(lo, hi, n)
    else:
        vs = _v.array("v", v, ndim=1, min_size=1)
        if np.any(vs < 0) or np.any(vs >= vmax):
            raise InputError(f"v must lie in [0, V_max = {vmax:.6g})")
    ratio = force_velocity(vs, p)

    def residual(a):
        return (1.0 - vs / vmax) / (1.0 + vs / (a[0] * vmax)) - ratio

    sol = least_squares(residual, x0=[0.5], bounds=([1e-8], [np.inf]), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    if not sol.success:
        from .errors import SolverError
        raise SolverError(f"Hill fit did not converge: {sol.message}")
    a_h = float(sol.x[0])
    res = residual(sol.x)
    return HillFit(a_h=a_h, v_max=vmax, v=vs, ratio=ratio, fitted=ratio + res,
                   max_residual=float(np.max(np.abs(res))), rms_residual=float(np.sqrt(np.mean(res ** 2))))


def _axes(ax):
    if ax is not None:
        return ax
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg",) and not _has_display():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _, ax = plt.subplots()
    return ax


def _has_display() -> bool:
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def plot_force_velocity(fit: HillFit, ax=None):
    """Plot Q1(v)/Q1(0) and the fitted Hill curve (works headless: Agg)."""
    if not isinstance(fit, HillFit):
        raise InputError(f"fit must be a HillFit, got {type(fit).__name__}")
    ax = _axes(ax)
    ax.plot(fit.v, fit.ratio, "o", ms=2, label="Huxley Q1(v)/Q1(0)")
    ax.plot(fit.v, fit.fitted, "-", label=f"Hill fit, a_H = {fit.a_h:.3f}")
    ax.set_xlabel("shortening velocity v (1/s, x normalised by r)")
    ax.set_ylabel("P/P0")
    ax.set_title(f"force-velocity, V_max = {fit.v_max:.3f}")
    ax.legend()
    return ax
