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
its history up to the last finite state (``diverged``, ``diverged_at_step``).
Both poll for Ctrl-C (myoscale.Interrupted with ``.result``, the run up to
the last complete step) and take a ``progress(done, total)`` callback.

Parameters: the C++ table ``"huxley"`` (named set ``"spec"``, the SPEC.md
§5.1 rates) plus the two choices ``g3_form`` and ``coupling``; every
function takes ``params`` as a set name, a :class:`myoscale.Parameters`, a
mapping or a :class:`HuxleyParameters` (see :func:`huxley_parameters`).
Figures: :mod:`myoscale.plots.crossbridge`.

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

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Callable, Optional, Tuple, Union

import numpy as np

from . import _core
from . import _validate as _v
from .parameters import as_struct
from .errors import InputError, interrupted

__all__ = [
    "HuxleyParameters",
    "huxley_parameters",
    "plateau",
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
]

#: The table-bound struct of SPEC.md §5.1 rates (C++ declares names, units,
#: ranges, defaults), with the choices ``g3_form`` ('linear', 'proportional')
#: and ``coupling`` ('strong', 'loose') as attributes.
HuxleyParameters = _core.HuxleyParameters

_CHOICES = ("g3_form", "coupling")


def huxley_parameters(params=None, **overrides) -> HuxleyParameters:
    """The rates of SPEC.md §5.1: a named set ('spec', the default), a
    :class:`myoscale.Parameters`, a mapping or a HuxleyParameters, with
    keyword overrides; ``g3_form`` and ``coupling`` may be given in the
    mapping or as keywords. Ranges are checked in C++."""
    if isinstance(params, HuxleyParameters):
        choices = {c: getattr(params, c) for c in _CHOICES}
    else:
        choices = {"g3_form": "linear", "coupling": "strong"}
    if isinstance(params, Mapping) and any(c in params for c in _CHOICES):
        params = dict(params)
        choices.update({c: params.pop(c) for c in _CHOICES if c in params})
    choices.update({c: overrides.pop(c) for c in _CHOICES if c in overrides})
    p = as_struct(HuxleyParameters, params, overrides, default="spec")
    _v.choice("g3_form", choices["g3_form"], ("linear", "proportional"))
    _v.choice("coupling", choices["coupling"], ("strong", "loose"))
    for c in _CHOICES:
        setattr(p, c, choices[c])
    return p


def _params(params) -> HuxleyParameters:
    return _DEFAULT if params is None else huxley_parameters(params)


_DEFAULT = huxley_parameters()


def plateau(params=None) -> float:
    """A = f1/(f1 + g1), the attached fraction on [0, r] (eq 4.10)."""
    p = _params(params)
    return p.f1 / (p.f1 + p.g1) if p.f1 + p.g1 > 0 else 0.0


def _unit(name: str, value) -> float:
    return _v.in_range(name, value, 0.0, 1.0)


def _scalar_or_array(values: np.ndarray, like) -> Union[float, np.ndarray]:
    return float(values[0]) if np.ndim(like) == 0 else values.reshape(np.shape(like))


# --------------------------------------------------------------------------- rates


def rates(x, params=None) -> Tuple[np.ndarray, np.ndarray]:
    """Attachment f(x) and detachment g(x) (eqs 4.3–4.4) at the points x."""
    p = _params(params)
    xa = _v.array("x", x)
    f, g = _core.huxley_rates(p, xa.ravel())
    return f.reshape(xa.shape), g.reshape(xa.shape)


def overlap_factor(l):
    """Overlap factor p(l) of eq 3.22 [R], l = l_s/l_opt, clipped to [0, 1]."""
    la = _v.array("l", l)
    return _scalar_or_array(_core.huxley_overlap_factor(la.ravel()), l)


def max_total_rate(params=None, alpha: float = 1.0,
                   x_min: float = -5.0, x_max: float = 5.0) -> float:
    """max over [x_min, x_max] of the total rate b (max(f + g) = 85 by default)."""
    p = _params(params)
    lo, hi = _v.finite("x_min", x_min), _v.finite("x_max", x_max)
    if not hi > lo:
        raise InputError(f"x_max ({hi}) must exceed x_min ({lo})")
    return _core.huxley_max_total_rate(p, _unit("alpha", alpha), lo, hi)


def ftfs_stability_bound(dx: float = 0.02, v: float = 10.0, params=None,
                         alpha: float = 1.0, x_min: float = -5.0, x_max: float = 5.0) -> float:
    """FTFS bound 2/(2|v|/dx + max(f + g)) (SPEC.md §5.2; 1.843e-3 for the test problem)."""
    rate = max_total_rate(params, alpha, x_min, x_max)
    return _core.huxley_ftfs_stability_bound(_v.positive("dx", dx), abs(_v.finite("v", v)), rate)


def cfl_reference_step(dx: float = 0.02, v: float = 10.0) -> float:
    """The CFL reference dx/|v| (0.002 for the test problem; inf for v = 0)."""
    return _core.huxley_cfl_reference_step(_v.positive("dx", dx), abs(_v.finite("v", v)))


def characteristic_stability_bound(params=None, alpha: float = 1.0,
                                   x_min: float = -5.0, x_max: float = 5.0) -> float:
    """Characteristic-line bound 2/max(f + g) (= 2/85 for the test problem)."""
    return _core.huxley_characteristic_stability_bound(max_total_rate(params, alpha, x_min, x_max))


# --------------------------------------------------------------------------- solvers


def step_count(t_end: float, dt: float) -> int:
    """N = round(T/dt) (SPEC.md §0, halves away from zero); at least one step."""
    t_end = _v.positive("t_end", t_end)
    dt = _v.positive("dt", dt)
    n = _v.step_count(t_end, dt, "t_end")
    if n < 1:
        raise InputError(f"t_end ({t_end}) must be at least half a step dt ({dt})")
    return n


@dataclass
class HuxleyRun:
    """History of an FTFS or characteristic-line run.

    Per-level arrays (``t``, ``max_abs_n``, ``max_n``, ``q0``, ``q1``, ``q2``,
    ``force``, ``stiffness``) have ``steps_done + 1`` entries and stop at the
    last finite state. ``x``/``n`` are the nodes and the last finite state
    (FTFS) or the output positions x0 - v t inside the domain (characteristic
    line). ``snapshots`` (FTFS, ``record_every > 0``) holds one row per
    recorded level at times ``snapshot_t``. A run stopped by ``progress``
    (or by Ctrl-C, ``interrupted``) ends at ``steps_done < steps_requested``.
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
    diverged_at_step: Optional[int]
    stability_bound: float
    above_bound: bool
    interrupted: bool = False

    @property
    def t_end(self) -> float:
        """Time of the last finite level."""
        return float(self.t[-1])

    def level(self, t: float) -> int:
        """Index of the time level round(t/dt); InputError past the last finite level."""
        k = _v.step_count(_v.nonnegative("t", t), self.dt, "t")
        if k > self.steps_done:
            raise InputError(f"t = {t} is past the last finite level t = {self.t_end}"
                             + (f" (the run diverged at step {self.diverged_at_step})" if self.diverged else ""))
        return k

    def max_abs_at(self, t: float) -> float:
        """max |n| at time t (nearest level)."""
        return float(self.max_abs_n[self.level(t)])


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
        diverged_at_step=int(d["diverged_at_step"]) if d["diverged"] else None,
        stability_bound=float(d["stability_bound"]), above_bound=bool(d["above_bound"]),
        interrupted=bool(d["interrupted"]))


def _finish(run: HuxleyRun, what: str) -> HuxleyRun:
    if run.interrupted:
        raise interrupted(f"{what} interrupted at t = {run.t_end:g} (step {run.steps_done} of "
                          f"{run.steps_requested}); .result holds the last complete state", result=run)
    return run


def _progress(progress):
    if progress is not None and not callable(progress):
        raise InputError(f"progress must be callable or None, got {type(progress).__name__}")
    return progress


def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be True or False, got {type(value).__name__} {value!r}")
    return bool(value)


def solve_ftfs(v, dt: float, t_end: float, *, params=None, alpha=1.0,
               overlap: float = 1.0, dx: float = 0.02, x_min: float = -5.0, x_max: float = 5.0,
               n0=None, allow_unstable: bool = False, record_every: int = 0,
               progress: Optional[Callable[[int, int], Optional[bool]]] = None) -> HuxleyRun:
    """FTFS upwind run of eq 4.5 on the nodes x_k = k dx in [x_min, x_max].

    ``v``: a number, or one sample per step (step j uses v[j]); its sign picks
    the upwind side and the inflow boundary (n = 0 at x_max for v > 0, at
    x_min for v < 0; v = 0 is node-wise forward Euler). ``alpha``: a number or
    one sample per time level (steps + 1). ``overlap`` = p(l), see
    :func:`overlap_factor`. ``n0``: initial state on the nodes (default 0).
    Raises StabilityError if dt exceeds :func:`ftfs_stability_bound` (over the
    largest |v| and alpha) unless ``allow_unstable``. The history (and the
    snapshots every ``record_every`` steps) is refused above the memory
    budget. ``progress(done, total)`` every 256 steps; False stops the run.
    """
    p = _params(params)
    steps = step_count(t_end, dt)
    dx, x_min, x_max = _grid_args(dx, x_min, x_max)
    va, aa = _drive(v, alpha, steps, False)
    ov = _unit("overlap", overlap)
    if n0 is not None:
        n0 = _v.array("n0", n0, ndim=1)
    rec = _v.positive_int("record_every", record_every, minimum=0)
    d = _core.huxley_solve_ftfs(
        params=p, grid=_core.HuxleyGrid(dx=dx, x_min=x_min, x_max=x_max),
        drive=_core.HuxleyDrive(v=va, alpha=aa, overlap=ov),
        steps=_core.HuxleyStepOptions(dt=float(dt), steps=steps, allow_unstable=_flag("allow_unstable", allow_unstable),
                                      record_every=rec),
        n0=n0, progress=_progress(progress))
    return _finish(_run("ftfs", d, float(dt), dx), "FTFS run")


def solve_characteristic(v: float, dt: float, t_end: float, *, params=None,
                         alpha=1.0, overlap: float = 1.0, dx: float = 0.02, x_min: float = -5.0,
                         x_max: float = 5.0, allow_unstable: bool = False,
                         progress: Optional[Callable[[int, int], Optional[bool]]] = None) -> HuxleyRun:
    """Characteristic-line run (eqs 4.6–4.9) for a constant v, initial state 0.

    Feet x0_m = x_lo + (m + 1/4) dx up to x_hi ([x_min, x_max] extended by vT
    on the inflow side), positions x0_m - v (j dt) from the integer j, Z = 0
    until a position has entered the domain. The result's x/n are the
    positions x0_m - v T inside [x_min, x_max] and n there. Raises
    StabilityError above :func:`characteristic_stability_bound` unless
    ``allow_unstable``. ``progress`` as for :func:`solve_ftfs`.
    """
    p = _params(params)
    steps = step_count(t_end, dt)
    dx, x_min, x_max = _grid_args(dx, x_min, x_max)
    va, aa = _drive(v, alpha, steps, True)
    ov = _unit("overlap", overlap)
    d = _core.huxley_solve_characteristic(
        params=p, grid=_core.HuxleyGrid(dx=dx, x_min=x_min, x_max=x_max),
        drive=_core.HuxleyDrive(v=va, alpha=aa, overlap=ov),
        steps=_core.HuxleyStepOptions(dt=float(dt), steps=steps, allow_unstable=_flag("allow_unstable", allow_unstable),
                                      record_every=0),
        progress=_progress(progress))
    return _finish(_run("characteristic", d, float(dt), dx), "characteristic-line run")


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


def fibre_force(q1, alpha=1.0, params=None):
    """sigma = C alpha Q1 (eq 3.16), C = params.huxley_C."""
    p = _params(params)
    a = _v.array("alpha", alpha)
    if np.any((a < 0) | (a > 1)):
        raise InputError("alpha must lie in [0, 1]")
    out = p.huxley_C * a * _v.array("q1", q1)
    return float(out[0]) if np.ndim(q1) == 0 and np.ndim(alpha) == 0 else out


def fibre_stiffness(q0, params=None):
    """k = C Q0 (eq 3.17), C = params.huxley_C."""
    out = _params(params).huxley_C * _v.array("q0", q0)
    return float(out[0]) if np.ndim(q0) == 0 else out


# --------------------------------------------------------------------------- analytic


def steady_state(x, v: float, params=None, alpha: float = 1.0,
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
    out = _core.huxley_steady_state(p, xa.ravel(), _v.finite("v", v), _unit("alpha", alpha),
                                    _unit("overlap", overlap))
    return _scalar_or_array(out, x)


def q1_steady(v, params=None, alpha: float = 1.0, overlap: float = 1.0):
    """Q1(v) of eq 4.11 (v >= 0; Q1(0) = A r^2/2 = 0.457717)."""
    return _steady_moment(_core.huxley_q1_steady, v, params, alpha, overlap,
                          "v must be >= 0 (eq 4.11 is the shortening steady state)")


def q0_steady(v, params=None, alpha: float = 1.0, overlap: float = 1.0):
    """Q0(v) = integral of n_s dx, analytic (Q0(10) = 0.764503, Q0(0) = A r = 0.915433)."""
    return _steady_moment(_core.huxley_q0_steady, v, params, alpha, overlap,
                          "v must be >= 0 (shortening steady state)")


def _steady_moment(core_fn, v, params, alpha, overlap, negative_message):
    """Validated call of an analytic steady-state moment kernel over v >= 0."""
    p = _params(params)
    va = _v.array("v", v)
    if np.any(va < 0):
        raise InputError(negative_message)
    out = core_fn(p, va.ravel(), _unit("alpha", alpha), _unit("overlap", overlap))
    return _scalar_or_array(out, v)


def isometric(x, t: float, n0=0.0, params=None, alpha: float = 1.0,
              overlap: float = 1.0):
    """Isometric (v = 0) solution, eq 4.12: n = a/b + (n0 - a/b) exp(-b t)."""
    p = _params(params)
    xa = _v.array("x", x)
    n0a = np.broadcast_to(_v.array("n0", n0), xa.shape) if np.ndim(n0) == 0 else _v.array("n0", n0)
    if n0a.shape != xa.shape:
        raise InputError(f"n0 must be a number or have the shape of x {xa.shape}, got {n0a.shape}")
    out = _core.huxley_isometric(p, xa.ravel(), _v.nonnegative("t", t),
                                 np.ascontiguousarray(n0a, dtype=float).ravel(), _unit("alpha", alpha),
                                 _unit("overlap", overlap))
    return _scalar_or_array(out, x)


def isometric_fixed_point(x, params=None, alpha: float = 1.0,
                          overlap: float = 1.0):
    """n = a/b (f/(f + g) for alpha = p = 1), 0 where a + b = 0."""
    return steady_state(x, 0.0, params, alpha, overlap)


def isometric_q1_limit(params=None, alpha: float = 1.0,
                       overlap: float = 1.0) -> float:
    """Q1(t -> inf) at v = 0, analytic: A' r^2/2 (= p(l) 0.457717 for alpha = 1, both couplings)."""
    return float(q1_steady(0.0, params, alpha, overlap))


def max_shortening_velocity(params=None) -> float:
    """V_max, the root of Q1(v) (44.340 for the default parameters)."""
    return _core.huxley_max_shortening_velocity(_params(params))


def force_velocity(v, params=None):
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


def fit_hill(params=None, n_samples: int = 200, v_lo: float = 0.5,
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
        _v.memory(f"Hill fit of {n} samples", 64.0 * n)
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
