"""FitzHugh-Nagumo excitation in 1D (SPEC.md §1.3; dissertation §4.3-4.4).

Model (§1.3 [R]), dimensionless V and W, time and length in model units (§0)::

    dV/dt = c1 V_xx + f(V, W) + Is,   f(V, W) = c2 V - c3 V**3/3 + c4 W
    dW/dt = -(V - a + b W) / c5,       a = 0.7, b = 0.8

A *negative* Is excites: rest is V ~ +1.2, the excited state V ~ -2
(FitzHugh's 1961 sign convention). Zero-flux ends by Neumann ghosts
V_{-1} = V_1, V_{M+1} = V_{M-1} (§0). A run to T takes N = round(T/dt) steps;
a stimulus "on for 0 <= t < Ts" is on for the steps n < round(Ts/dt) and is
evaluated at t_n, also in implicit steps (§0).

The numerics are in C++ (``myoscale._core.fhn_*``); this module checks types
and shapes, builds one ``_core.CableOptions`` per run and wraps results in
dataclasses. Parameters (``params``) are a set name (``"S1"``, ``"S2"``,
``"S3"``), a ``myoscale.Parameters("fhn", ...)``, a mapping, or
``FhnParameters``; their defaults, units and ranges live in the C++ table.

Schemes of :func:`solve_cable`:

* ``"ftcs"``  explicit Euler / central differences (eq 4.36); W by forward Euler.
  Refused above :func:`ftcs_stability_bound` (``StabilityError``) unless
  ``allow_unstable=True``.
* ``"pc"``    FTCS predictor + semi-implicit fixed-point corrector
  (I - dt c1 Lap_N) V^(k+1) = V^n + dt (f(V^(k), W^(k)) + src), W iterated with V
  (§1.3 (b)); ``SolverError`` if it does not converge.
* ``"btcs"``  backward Euler + Newton with the tridiagonal Jacobian (§1.3 (c));
  W (if active) by backward Euler after V (the §1.3 "reference scheme").
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence, Tuple

import numpy as np

from .. import _core
from .. import _validate as v
from ..errors import InputError, interrupted
from ..signals import detect_crossings, first_crossing
from ..parameters import as_struct
from .._validate import flag

__all__ = [
    "FhnParameters",
    "parameter_set",
    "reaction",
    "reaction_derivative",
    "rest_state",
    "frozen_roots",
    "front_speed_frozen",
    "heat_equation_dt",
    "max_abs_reaction_derivative",
    "ftcs_stability_bound",
    "btcs_min_eigenvalue",
    "front_test_initial_state",
    "solve_cable",
    "CableResult",
    "front_position",
    "reaction_only",
    "ReactionResult",
    "firing_threshold",
    "SCHEMES",
    "STIMULUS_MODES",
]

SCHEMES = ("ftcs", "pc", "btcs")
STIMULUS_MODES = ("end_node", "node_source")

#: Default V range over which max|f'| is taken for the FTCS bound: the range
#: of the travelling wave, V in [-2, 1.2] (SPEC §1.3 (a): f' in [-3, 1] for S1).
DEFAULT_BOUND_V_RANGE = (-2.0, 1.2)

#: c1..c5, a, b of SPEC §1.3 (the bound C++ struct; ``FhnParameters(c5=10)``,
#: ``FhnParameters.named_set("S1")``, ``.as_dict()``).
FhnParameters = _core.FhnParameters

ParamsLike = object  # a set name, myoscale.Parameters("fhn", ...), a mapping or FhnParameters


def parameter_set(name: str) -> FhnParameters:
    """The named set ``"S1"``, ``"S2"`` or ``"S3"`` (SPEC §1.3)."""
    if not isinstance(name, str):
        raise InputError(f"parameter set name must be a string, got {type(name).__name__} {name!r}")
    return FhnParameters.named_set(name)


def _params(params) -> FhnParameters:
    return as_struct(FhnParameters, params)


def _broadcast(**arrays) -> Tuple[np.ndarray, ...]:
    vals = {k: v.array(k, a) for k, a in arrays.items()}
    try:
        np.broadcast_shapes(*(a.shape for a in vals.values()))
    except ValueError:
        shapes = ", ".join(f"{k} {a.shape}" for k, a in vals.items())
        raise InputError(f"{' and '.join(vals)} must have one shape (or broadcast), got {shapes}") from None
    return tuple(vals.values())


def reaction(v_, w, params: ParamsLike = "S1") -> np.ndarray:
    """f(V, W) = c2 V - c3 V^3/3 + c4 W (elementwise; NumPy, for plotting and checks)."""
    p = _params(params)
    V, W = _broadcast(v=v_, w=w)
    return p.c2 * V - p.c3 * V ** 3 / 3.0 + p.c4 * W


def reaction_derivative(v_, params: ParamsLike = "S1") -> np.ndarray:
    """df/dV = c2 - c3 V^2 (elementwise)."""
    p = _params(params)
    V = v.array("v", v_)
    return p.c2 - p.c3 * V * V


def rest_state(params: ParamsLike = "S1") -> Tuple[float, float]:
    """(V_R, W_R) with f = g = 0: the real root of the cubic (SPEC §1.3; FHN-R)."""
    return tuple(_core.fhn_rest_state(_params(params)))
def frozen_roots(params: ParamsLike = "S1", w_frozen: Optional[float] = None) -> np.ndarray:
    """Roots V1 < V2 < V3 of f(V, w_frozen) = 0 (eq 4.33); w_frozen defaults to W_R (FHN-C)."""
    p = _params(params)
    w = rest_state(p)[1] if w_frozen is None else v.finite("w_frozen", w_frozen)
    return np.array(_core.fhn_frozen_roots(p, w))


def front_speed_frozen(params: ParamsLike = "S1", w_frozen: Optional[float] = None) -> float:
    """Frozen-W front speed sqrt(c1 c3/6)|V1 + V3 - 2 V2| (eq 4.34), length/time (FHN-C)."""
    p = _params(params)
    w = rest_state(p)[1] if w_frozen is None else v.finite("w_frozen", w_frozen)
    return float(_core.fhn_front_speed_frozen(p, w))


def heat_equation_dt(dx: float, params: ParamsLike = "S1") -> float:
    """Naive FTCS bound dx^2/(2 c1) of the heat equation (§1.3 (a); FHN-B)."""
    return float(_core.fhn_heat_equation_dt(v.positive("c1", _params(params).c1), v.positive("dx", dx)))


def _v_range(v_range) -> Tuple[float, float]:
    try:
        lo, hi = v_range
    except (TypeError, ValueError):
        raise InputError(f"v_range must be a pair (v_lo, v_hi), got {v_range!r}") from None
    lo, hi = v.finite("v_range[0]", lo), v.finite("v_range[1]", hi)
    if not lo <= hi:
        raise InputError(f"v_range must have v_lo <= v_hi, got {v_range!r}")
    return lo, hi


def max_abs_reaction_derivative(params: ParamsLike = "S1", v_range=DEFAULT_BOUND_V_RANGE) -> float:
    """max |c2 - c3 V^2| over V in v_range (exact; 3 for S1 on [-2, 1.2])."""
    lo, hi = _v_range(v_range)
    return float(_core.fhn_max_abs_reaction_derivative(_params(params), lo, hi))


def ftcs_stability_bound(dx: float, params: ParamsLike = "S1", v_range=DEFAULT_BOUND_V_RANGE) -> float:
    """Refined FTCS bound 2/(4 c1/dx^2 + max|f'|), max|f'| over v_range (eq 4.44; FHN-B).

    The most negative eigenvalue of I + dt(c1 Lap_N + diag f') must stay >= -1.
    """
    p = _params(params)
    fp = max_abs_reaction_derivative(p, v_range)
    return float(_core.fhn_ftcs_stability_bound(v.nonnegative("c1", p.c1), v.positive("dx", dx), fp))


def btcs_min_eigenvalue(v_nodes, dt: float, dx: float, params: ParamsLike = "S1") -> float:
    """Minimum eigenvalue of I - dt c1 Lap_N - dt diag f'(V) at the nodal state V (FHN-EIG).

    This is the linear stability ("inverse amplification") matrix of the BTCS step
    and of the PC corrector's fixed point (§1.3 (b)).
    """
    V = v.array("v_nodes", v_nodes, ndim=1, min_size=2)
    p = _params(params)
    fprime = np.ascontiguousarray(reaction_derivative(V, p))
    return float(_core.fhn_btcs_min_eigenvalue(v.nonnegative("c1", p.c1), v.positive("dx", dx),
                                               v.positive("dt", dt), fprime))


def front_test_initial_state(x, x_front: float = 10.0, v_excited: float = -2.0, v_rest: float = 1.2) -> np.ndarray:
    """The §1.3 test problem's V0: v_excited on [0, x_front] (node at x_front included), v_rest beyond."""
    X = v.array("x", x, ndim=1)
    return np.where(X <= v.finite("x_front", x_front) * (1 + 1e-12), v.finite("v_excited", v_excited),
                    v.finite("v_rest", v_rest))


def front_position(x, v_nodes, level: float = 0.0) -> float:
    """Rightmost x where V crosses `level` upward, linearly interpolated (§1.3); NaN if none.

    Uses the project's crossing detector over space (myoscale.signals).
    """
    X = v.array("x", x, ndim=1, min_size=2)
    V = v.array("v", v_nodes, shape=(X.shape[0],))
    pos = detect_crossings(X, V, level=v.finite("level", level), direction="up", interpolate=True)
    return float(pos[-1]) if pos.size else float("nan")


@dataclass
class CableResult:
    """Result of :func:`solve_cable`.

    * ``t``: time levels t_n = n dt for n = 0..steps_done (rows of the probe histories).
    * ``snapshots_v``/``snapshots_w``: (len(snapshot_times), n_nodes) at ``snapshot_times``.
    * ``probe_v``/``probe_w``: (len(t), n_probes) at ``probe_x`` (nodes ``probe_nodes``).
    * ``iterations``: corrector / Newton iterations per step (zeros for FTCS).
    * ``diverged_at_step``: with ``allow_unstable=True``, the first step k whose
      state t_k was non-finite (the results stop at t_{k-1}); otherwise None.
    * ``steps_done`` < ``n_steps`` if the run stopped early (divergence,
      ``progress`` returning False, or an interrupt: then ``interrupted``).
    """

    scheme: str
    params: FhnParameters
    dx: float
    dt: float
    x: np.ndarray
    t: np.ndarray
    snapshot_times: np.ndarray
    snapshots_v: np.ndarray
    snapshots_w: np.ndarray
    probe_nodes: np.ndarray
    probe_x: np.ndarray
    probe_v: np.ndarray
    probe_w: np.ndarray
    iterations: np.ndarray
    steps_done: int
    n_steps: int
    diverged_at_step: Optional[int]
    v_final: np.ndarray
    w_final: np.ndarray
    frozen_w: bool
    interrupted: bool = False
    settings: dict = field(default_factory=dict)

    def snapshot(self, time: float) -> np.ndarray:
        """V at the recorded snapshot time nearest to `time` (within dt/2)."""
        time = v.finite("time", time)
        if self.snapshot_times.size == 0:
            raise InputError("no snapshots were recorded; pass snapshot_times to solve_cable")
        k = int(np.argmin(np.abs(self.snapshot_times - time)))
        if abs(self.snapshot_times[k] - time) > 0.5 * self.dt + 1e-12:
            raise InputError(f"no snapshot at t = {time}; recorded: {self.snapshot_times.tolist()}")
        return self.snapshots_v[k]

    def front_position(self, time: float, level: float = 0.0) -> float:
        """Front position (rightmost upward crossing) in the snapshot at `time`."""
        return front_position(self.x, self.snapshot(time), level)

    def front_speed(self, t_a: float, t_b: float, level: float = 0.0) -> float:
        """(x_front(t_b) - x_front(t_a)) / (t_b - t_a) from two snapshots (§1.3)."""
        if not v.finite("t_b", t_b) > v.finite("t_a", t_a):
            raise InputError(f"front_speed needs t_b > t_a, got t_a = {t_a}, t_b = {t_b}")
        return (self.front_position(t_b, level) - self.front_position(t_a, level)) / (t_b - t_a)

    def arrival_times(self, level: float = 0.0) -> np.ndarray:
        """Per probe, the arrival time of SPEC §0: t_{n+1} of the first step that crosses
        `level` downward (V_n > level >= V_{n+1}; no interpolation); NaN if it never does."""
        if self.probe_v.shape[1] == 0:
            return np.zeros(0)
        return np.atleast_1d(first_crossing(self.t, self.probe_v, level=v.finite("level", level), direction="down"))


def _progress(progress):
    if progress is not None and not callable(progress):
        raise InputError(f"progress must be callable (done, total) -> bool or None, got {type(progress).__name__}")
    return progress


def solve_cable(
    params: ParamsLike = "S1",
    *,
    length: float,
    dx: float,
    dt: float,
    t_end: float,
    scheme: str = "pc",
    v0=None,
    w0=None,
    frozen_w: bool = False,
    w_frozen: Optional[float] = None,
    stimulus_current: float = 0.0,
    stimulus_duration: float = 0.0,
    stimulus_mode: str = "end_node",
    snapshot_times: Sequence[float] = (),
    probe_x: Optional[Sequence[float]] = None,
    probe_nodes: Optional[Sequence[int]] = None,
    tol: float = 1e-10,
    max_iterations: Optional[int] = None,
    allow_unstable: bool = False,
    stability_v_range=DEFAULT_BOUND_V_RANGE,
    progress: Optional[Callable[[int, int], Optional[bool]]] = None,
) -> CableResult:
    """FitzHugh-Nagumo cable on [0, length] with zero-flux ends (SPEC §1.3).

    Grid x_m = m dx, m = 0..M with M = length/dx (must be an integer to 1e-9).
    ``v0``/``w0``: scalars or arrays of M+1 nodes (default: the rest state).
    ``frozen_w``: W == ``w_frozen`` (default W_R; eq 4.33) and no W equation.
    Stimulus ``stimulus_current`` (Is; negative excites; |Is| <= 1e6) at node 0
    for the steps n < round(stimulus_duration/dt), evaluated at t_n;
    ``stimulus_mode="end_node"`` (default, [A]) adds Is to node 0's equation,
    dV0/dt = c1(2V1 - 2V0)/dx^2 + f + Is; ``"node_source"`` is the rejected
    ghost-flux form dV/dx(0) = -Is (source 2 c1 Is/dx).
    Snapshots are taken at the steps round(t/dt) of ``snapshot_times``; probe
    histories at every step at ``probe_x`` (nearest node) or ``probe_nodes``.
    ``tol``/``max_iterations`` control the PC corrector and Newton
    (default max_iterations: 50 for PC, 20 for BTCS).
    FTCS above ftcs_stability_bound(dx, params, stability_v_range) raises
    StabilityError unless ``allow_unstable``; then a run that turns non-finite
    stops and reports ``diverged_at_step``. Without it a non-finite state raises
    NumericalError naming step and node. ``progress(done, total)`` is called
    every 256 steps; returning False stops the run early (``steps_done`` says
    where). Ctrl-C raises :class:`myoscale.Interrupted` whose ``.result`` is
    the CableResult up to the last complete step. Runs whose arrays exceed the
    memory budget are refused (MemoryBudgetError) before anything is allocated.
    """
    p = _params(params)
    scheme = v.choice("scheme", scheme, SCHEMES)
    stimulus_mode = v.choice("stimulus_mode", stimulus_mode, STIMULUS_MODES)
    length = v.positive("length", length)
    dx = v.positive("dx", dx)
    dt = v.positive("dt", dt)
    t_end = v.nonnegative("t_end", t_end)
    M = length / dx
    if not M < 9e15:
        raise InputError(f"length/dx = {M:.3g} nodes is more than any cable can have")
    if abs(M - round(M)) > 1e-9 * max(1.0, M) or round(M) < 1:
        raise InputError(f"length/dx must be a positive integer (nodes at x = m dx), got {length}/{dx} = {M}")
    n = int(round(M)) + 1
    v.memory(f"FHN cable of {n} nodes (length/dx = {M:.6g}), its state and grid", 8.0 * 6 * n)
    frozen_w = flag("frozen_w", frozen_w)
    allow_unstable = flag("allow_unstable", allow_unstable)
    stimulus_current = v.finite("stimulus_current", stimulus_current)
    stimulus_duration = v.nonnegative("stimulus_duration", stimulus_duration)
    snap_t = v.array("snapshot_times", np.atleast_1d(snapshot_times), ndim=1)
    if max_iterations is None:
        max_iterations = 50 if scheme == "pc" else 20
    max_iterations = v.positive_int("max_iterations", max_iterations)
    tol = v.positive("tol", tol)
    lo, hi = _v_range(stability_v_range)
    nodes = _probe_nodes(probe_x, probe_nodes, n, dx, length)
    vr, wr = rest_state(p)
    wf = wr if w_frozen is None else v.finite("w_frozen", w_frozen)
    opts = _core.CableOptions(
        scheme=scheme, dx=dx, dt=dt, t_end=t_end, frozen_w=frozen_w, w_frozen=wf,
        stimulus_current=stimulus_current, stimulus_duration=stimulus_duration, stimulus_mode=stimulus_mode,
        implicit=_core.ImplicitSettings(tol=tol, max_iterations=max_iterations), allow_unstable=allow_unstable,
        bound_v_lo=lo, bound_v_hi=hi, snapshot_times=snap_t.tolist(), probe_nodes=nodes.tolist())
    v.memory(f"FHN cable run ({n} nodes, {nodes.size} probes recorded every step)",
             _core.fhn_cable_memory_bytes(opts, n))
    x = np.arange(n) * dx
    V0 = _nodal("v0", vr if v0 is None else v0, n)
    W0 = np.zeros(0) if frozen_w else _nodal("w0", wr if w0 is None else w0, n)
    r = _core.fhn_solve_cable(params=p, options=opts, v0=V0, w0=W0, progress=_progress(progress))
    done = int(r["steps_done"])
    div = int(r["diverged_at_step"])
    res = CableResult(
        scheme=scheme, params=p, dx=dx, dt=dt, x=x, t=np.arange(done + 1) * dt,
        snapshot_times=r["snapshot_steps"] * dt, snapshots_v=r["snapshots_v"], snapshots_w=r["snapshots_w"],
        probe_nodes=nodes, probe_x=nodes * dx, probe_v=r["probe_v"], probe_w=r["probe_w"],
        iterations=r["iterations"], steps_done=done, n_steps=int(r["n_steps"]),
        diverged_at_step=None if div < 0 else div, v_final=r["v_final"], w_final=r["w_final"],
        frozen_w=frozen_w, interrupted=bool(r["interrupted"]),
        settings=dict(length=length, t_end=t_end, stimulus_current=stimulus_current,
                      stimulus_duration=stimulus_duration, stimulus_steps=int(r["stimulus_steps"]),
                      stimulus_mode=stimulus_mode, w_frozen=wf if frozen_w else None, tol=tol,
                      max_iterations=max_iterations, allow_unstable=allow_unstable, stability_v_range=(lo, hi)),
    )
    if res.interrupted:
        raise interrupted(f"FHN cable ({scheme}) interrupted at t = {done * dt:g} (step {done} of {res.n_steps}); "
                          ".result holds the last complete state", result=res)
    return res


def _nodal(name: str, value, n: int) -> np.ndarray:
    if np.ndim(value) == 0 and not isinstance(value, np.ndarray):
        return np.full(n, v.finite(name, value))
    return v.array(name, value, shape=(n,))


def _probe_nodes(probe_x, probe_nodes, n: int, dx: float, length: float) -> np.ndarray:
    if probe_x is not None and probe_nodes is not None:
        raise InputError("give probe_x or probe_nodes, not both")
    if probe_x is not None:
        px = v.array("probe_x", np.atleast_1d(probe_x), ndim=1)
        if np.any(px < 0) or np.any(px > length * (1 + 1e-12)):
            raise InputError(f"probe_x must lie in [0, length = {length}], got {px.tolist()}")
        return np.rint(px / dx).astype(np.int64)
    if probe_nodes is None:
        return np.zeros(0, dtype=np.int64)
    pn = np.atleast_1d(np.asarray(probe_nodes))
    if pn.dtype.kind not in "iu" or pn.ndim != 1:
        raise InputError(f"probe_nodes must be a 1D array of integers, got dtype {pn.dtype} shape {pn.shape}")
    if np.any(pn < 0) or np.any(pn >= n):
        raise InputError(f"probe_nodes must lie in 0..{n - 1}, got {pn.tolist()}")
    return pn.astype(np.int64)


@dataclass
class ReactionResult:
    """Reaction-only trajectory at the integrator's accepted steps."""

    t: np.ndarray
    v: np.ndarray
    w: np.ndarray
    min_v: float
    rejected_steps: int
    fire_level: float = 0.0
    interrupted: bool = False

    @property
    def fires(self) -> bool:
        """SPEC §1.3: fires <=> min V(t) < 0 over the run."""
        return bool(self.min_v < self.fire_level)


def _ode_settings(rtol, atol, max_step):
    return _core.OdeSettings(rtol=v.positive("rtol", rtol), atol=v.positive("atol", atol),
                             max_step=v.in_range("max_step", max_step, 1e-12, 0.01),
                             first_step=min(1e-3, float(max_step)))


def reaction_only(
    v0: float,
    params: ParamsLike = "S2",
    w0: Optional[float] = None,
    t_end: float = 30.0,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    max_step: float = 0.01,
) -> ReactionResult:
    """Reaction-only FHN (no diffusion) from (v0, w0 = W_R) to t_end, Dormand-Prince 5(4).

    A Dirac stimulus Is delta(t) is the initial shift v0 = V_R + Is (§1.3, eq 4.54).
    ``max_step`` <= 0.01 as SPEC requires. Ctrl-C raises myoscale.Interrupted
    with the trajectory so far in ``.result``.
    """
    p = _params(params)
    w = rest_state(p)[1] if w0 is None else v.finite("w0", w0)
    d = _core.fhn_reaction_only(params=p, v0=v.finite("v0", v0), w0=w, t_end=v.positive("t_end", t_end),
                                settings=_ode_settings(rtol, atol, max_step))
    res = ReactionResult(t=d["t"], v=d["v"], w=d["w"], min_v=float(d["min_v"]), rejected_steps=int(d["rejected"]),
                         interrupted=bool(d["interrupted"]))
    if res.interrupted:
        raise interrupted(f"FHN reaction-only run interrupted at t = {res.t[-1]:g}; .result holds the trajectory "
                          "so far", result=res)
    return res


def firing_threshold(
    params: ParamsLike = "S2",
    v_fires: float = 0.6,
    v_silent: float = 0.65,
    w0: Optional[float] = None,
    t_end: float = 30.0,
    tol: float = 1e-6,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    max_step: float = 0.01,
) -> float:
    """Threshold initial V between a firing start ``v_fires`` and a silent start ``v_silent``
    (bisection to ``tol``; fires <=> min V < 0 on [0, t_end]). FHN-PP: 0.6023 for S2."""
    p = _params(params)
    w = rest_state(p)[1] if w0 is None else v.finite("w0", w0)
    return float(_core.fhn_firing_threshold(params=p, w0=w, v_fires=v.finite("v_fires", v_fires),
                                            v_silent=v.finite("v_silent", v_silent),
                                            t_end=v.positive("t_end", t_end), tol=v.positive("tol", tol),
                                            fire_level=0.0, settings=_ode_settings(rtol, atol, max_step)))
