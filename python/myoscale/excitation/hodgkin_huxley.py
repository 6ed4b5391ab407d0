"""Hodgkin-Huxley cable (SPEC.md §1.2; dissertation §4.2, eqs 4.13-4.30).

Units (SPEC.md §0): V in mV (rest = 0, depolarisation positive), t in ms, x in
cm, C in µF/cm², g in mS/cm² (= mmho/cm²), membrane currents in µA/cm², the
injected stimulus ``Is`` in µA::

    C dV/dt = kappa V_xx - I_ion,          kappa = u a / (2 R)
    I_ion   = g_Na m³h (V - E_Na) + g_K n⁴ (V - E_K) + g_L (V - E_L)
    dy/dt   = alpha_y(V)(1 - y) - beta_y(V) y,   y in {n, m, h}

Scheme: backward Euler in time, central differences in space, a tridiagonal
(Thomas) solve for V per fixed-point iteration on the gates until
``max|V^{nu+1} - V^nu| < tol`` (Mascagni). The stimulus enters at x = 0 through
the ghost node of eq 4.24, which leaves the source ``Is/(pi a dx)`` µA/cm² at
node 0; x = L is zero-flux. The source is on for the steps n < round(Ts/dt) and
is evaluated at t_n (SPEC.md §0). All loops run in C++ (``myoscale._core``).

``scheme="crank_nicolson"`` (an extension, issue #14) is Hines' staggered
method, NEURON's ``secondorder`` scheme: the gates live at the half steps and
take the exact exponential step with the rates frozen at V^{j+1}; V takes a
Crank-Nicolson step with the gates frozen, where I_ion is linear in V, so each
step is one tridiagonal solve without iteration. It is second order in dt
(backward Euler is first): on the §1.2 cable at dx = 0.01 cm it is within
0.2 % of the converged speed from dt = 0.02 ms on, where backward Euler needs
dt <= 0.001 ms (see bench/bench_hh.py for the time to solution against NEURON).

Example (HH-1 (a))::

    from myoscale.excitation.hodgkin_huxley import solve_cable
    r = solve_cable(length=3.0, dx=0.01, dt=0.01, t_end=12.0, arrival_positions=[0, 0.5, 1, 2])
    r.peak_V, r.arrival_times, r.conduction_speed(1.0, 2.0)   # 102.9 mV, [...], 0.2144 cm/ms
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple, Optional, Tuple

import numpy as np

from .. import _core
from .. import _validate as v
from ..errors import InputError, interrupted
from ..parameters import as_struct

#: Leak reversal potential (mV) that gives zero resting current; §4.2 prints 10.5898.
ZERO_REST_E_L: float = _core.hh_zero_rest_E_L()

#: Membrane and cable parameters of the HH cable (SPEC.md §1.2 table), the
#: bound C++ struct: C (uF/cm^2), E_Na, E_K, E_L (mV relative to rest), g_Na,
#: g_K, g_L (mS/cm^2), a (cm), R ("ohm cm" as printed) and cable_unit_factor u
#: in kappa = u a/(2R) (``.kappa``, mS). Named sets: ``"printed"`` (the
#: defaults: E_L = 10.5898 as printed, u = 1, the travelling wave of HH-1),
#: ``"literal_ohm_cm"`` (u = 1000, R in Ohm cm: the stimulus stays far below
#: threshold, HH-2) and ``"zero_rest_current"`` (E_L = 10.5989, :data:`ZERO_REST_E_L`).
#: Units, ranges and sources: ``myoscale.Parameters("hh").table()``.
HhParameters = _core.HhParameters

ParamsLike = object  # None (defaults), a set name, myoscale.Parameters("hh", ...), a mapping or HhParameters


def _params(params) -> HhParameters:
    return as_struct(HhParameters, params)


def _shape_out(flat: np.ndarray, shape: tuple):
    """Restore the caller's shape; a scalar input gives a float."""
    return float(flat[0]) if shape == () else flat.reshape(shape)


# --- rate functions -------------------------------------------------------------


class GateRates(NamedTuple):
    """The six HH rates (1/ms), each with the shape of V."""

    alpha_n: np.ndarray
    beta_n: np.ndarray
    alpha_m: np.ndarray
    beta_m: np.ndarray
    alpha_h: np.ndarray
    beta_h: np.ndarray


def rates(V) -> GateRates:
    """All six rates at V (mV), evaluated in C++ (SPEC.md §1.2).

    alpha_n and alpha_m take their removable-singularity limits 0.1 and 1.0 at
    V = 10 and V = 25, continuously.
    """
    shape = np.shape(V)
    out = _core.hh_rates(v.array("V", V))
    return GateRates(*(_shape_out(out[k], shape) for k in range(6)))


def alpha_n(V):
    """alpha_n = 0.01(10 - V)/(exp((10 - V)/10) - 1), 1/ms; 0.1 at V = 10."""
    return rates(V).alpha_n


def beta_n(V):
    """beta_n = 0.125 exp(-V/80), 1/ms."""
    return rates(V).beta_n


def alpha_m(V):
    """alpha_m = 0.1(25 - V)/(exp((25 - V)/10) - 1), 1/ms; 1.0 at V = 25."""
    return rates(V).alpha_m


def beta_m(V):
    """beta_m = 4 exp(-V/18), 1/ms."""
    return rates(V).beta_m


def alpha_h(V):
    """alpha_h = 0.07 exp(-V/20), 1/ms."""
    return rates(V).alpha_h


def beta_h(V):
    """beta_h = 1/(exp((30 - V)/10) + 1), 1/ms."""
    return rates(V).beta_h


def gate_equilibrium(V):
    """(n, m, h) at equilibrium, y_eq = alpha_y/(alpha_y + beta_y) (eq 4.30).

    At V = 0: n0 = 0.317677, m0 = 0.052932, h0 = 0.596121.
    """
    shape = np.shape(V)
    out = _core.hh_gate_equilibrium(v.array("V", V))
    return tuple(_shape_out(out[k], shape) for k in range(3))


def ionic_current(V, n, m, h, params: ParamsLike = None):
    """I_ion (µA/cm²) at V (mV) and gates n, m, h (arrays of one shape)."""
    p = _params(params)
    shape = np.shape(V)
    arrs = [v.array(name, x) for name, x in (("V", V), ("n", n), ("m", m), ("h", h))]
    for name, x in zip("nmh", (n, m, h)):
        if np.shape(x) != shape:
            raise InputError(f"{name} must have the shape of V {shape}, got {np.shape(x)}")
    return _shape_out(_core.hh_ionic_current(p, *arrs), shape)


def resting_current(params: ParamsLike = None) -> float:
    """I_ion at V = 0 with the gates at rest: 2.7e-3 µA/cm² for the printed E_L."""
    n0, m0, h0 = gate_equilibrium(0.0)
    return ionic_current(0.0, n0, m0, h0, params)


# --- the cable ------------------------------------------------------------------------


class CableState(NamedTuple):
    """V (mV) and gates n, m, h on the nodes x_m = m dx."""

    V: np.ndarray
    n: np.ndarray
    m: np.ndarray
    h: np.ndarray


def resting_state(nodes: int) -> CableState:
    """V = 0 and the gates at their V = 0 equilibria on ``nodes`` nodes."""
    nodes = v.positive_int("nodes", nodes, minimum=2)
    n0, m0, h0 = gate_equilibrium(0.0)
    return CableState(np.zeros(nodes), np.full(nodes, n0), np.full(nodes, m0), np.full(nodes, h0))


def cable_step(
    state: CableState,
    dx: float,
    dt: float,
    params: ParamsLike = None,
    stimulus_current: float = 0.0,
    tol: float = 1e-8,
    max_iterations: int = 100,
    step_index: int = 0,
) -> Tuple[CableState, int]:
    """One backward-Euler step of the cable from ``state`` (SPEC.md §1.2 "Scheme").

    ``stimulus_current`` is Is(t_j) in µA (evaluated at the start of the
    step). Returns the new state and the number of linear solves. Raises
    SolverError (naming ``step_index``) if the fixed-point iteration does not
    reach ``tol`` in ``max_iterations``, NumericalError if V turns non-finite.
    """
    p = _params(params)
    V = v.array("V", state[0], ndim=1, min_size=2)
    gates = []
    for name, g in zip("nmh", state[1:]):
        g = v.array(name, g, ndim=1)
        if g.shape != V.shape:
            raise InputError(f"{name} must have the shape of V {V.shape}, got {g.shape}")
        if np.any((g < 0.0) | (g > 1.0)):
            raise InputError(f"gate {name} must lie in [0, 1]")
        gates.append(g)
    dx, dt = v.positive("dx", dx), v.positive("dt", dt)
    Is = v.finite("stimulus_current", stimulus_current)
    tol = v.positive("tol", tol)
    max_iterations = v.positive_int("max_iterations", max_iterations)
    step_index = v.positive_int("step_index", step_index, minimum=0)
    Vn, nn, mn, hn, it = _core.hh_cable_step(params=p, state=(V, *gates), dx=dx, dt=dt,
                                             stimulus_current=Is, step_index=step_index,
                                             iteration=_core.HhIterationControl(tol=tol, max_iterations=max_iterations))
    return CableState(Vn, nn, mn, hn), int(it)


@dataclass
class HodgkinHuxleyCableResult:
    """Output of :func:`solve_cable`. Times in ms, positions in cm, V in mV.

    * ``x`` (nodes,), ``t`` (levels,) -- node positions and time levels t_n = n dt
    * ``probe_x`` (P,), ``V_probes`` (levels, P) -- V history at the probe nodes
    * ``snapshot_t`` (S,), ``V_snapshots`` (S, nodes) -- V over the cable
    * ``arrival_x`` (A,), ``arrival_times`` (A,) -- first time V >= arrival_level,
      linearly interpolated between time levels; NaN where it never did
    * ``peak_V`` -- max of V over the cable and the run; ``peak_per_node`` (nodes,)
    * ``iterations`` (steps,) -- linear solves per step (fixed-point iterations)
    * ``final_state`` -- V, n, m, h at the last level (to continue a run with
      :func:`cable_step`; for ``scheme="crank_nicolson"`` the staggered gates are
      brought back to that level by the exact half step)
    * ``scheme`` -- the time scheme of the run
    * ``steps_requested``, ``steps_done`` -- differ only if ``progress`` (or Ctrl-C:
      ``interrupted``) stopped the run
    """

    x: np.ndarray
    t: np.ndarray
    probe_x: np.ndarray
    V_probes: np.ndarray
    snapshot_t: np.ndarray
    V_snapshots: np.ndarray
    arrival_x: np.ndarray
    arrival_times: np.ndarray
    arrival_level: float
    peak_V: float
    peak_per_node: np.ndarray
    iterations: np.ndarray
    steps_requested: int
    steps_done: int
    final_state: CableState
    params: HhParameters
    interrupted: bool = False
    scheme: str = "backward_euler"

    @property
    def total_iterations(self) -> int:
        return int(self.iterations.sum())

    @property
    def mean_iterations(self) -> float:
        return float(self.iterations.mean()) if self.iterations.size else 0.0

    @property
    def max_iterations_used(self) -> int:
        return int(self.iterations.max()) if self.iterations.size else 0

    def arrival_time(self, x: float) -> float:
        """Arrival time at a position given in ``arrival_positions`` (nearest node; NaN if none)."""
        x = v.finite("x", x)
        half_dx = 0.5 * (self.x[1] - self.x[0]) * (1 + 1e-9)
        dist = np.abs(self.arrival_x - x)
        if dist.size == 0 or dist.min() > half_dx:
            raise InputError(f"x = {x} cm is not one of the arrival positions {self.arrival_x.tolist()}")
        return float(self.arrival_times[int(np.argmin(dist))])

    def conduction_speed(self, x1: float = 1.0, x2: float = 2.0) -> float:
        """c = (x2 - x1)/(t(x2) - t(x1)) in cm/ms (SPEC.md §1.2: x1 = 1, x2 = 2 cm).

        NaN if the wave did not reach both positions.
        """
        t1, t2 = self.arrival_time(x1), self.arrival_time(x2)
        if not (np.isfinite(t1) and np.isfinite(t2)) or t2 == t1:
            return float("nan")
        return (x2 - x1) / (t2 - t1)


#: The time schemes of :func:`solve_cable`: SPEC.md §1.2's backward Euler
#: (first order, HH-1) and Hines' staggered Crank-Nicolson (second order).
SCHEMES = ("backward_euler", "crank_nicolson")


def _positions(name: str, value, upper: float, what: str) -> np.ndarray:
    a = v.array(name, np.atleast_1d(np.asarray(value)) if np.ndim(value) == 0 else value, ndim=1)
    bad = np.flatnonzero((a < 0.0) | (a > upper))
    if bad.size:
        raise InputError(f"{name} must lie in [0, {what} = {upper}], got {a[bad[0]]}")
    return a


def solve_cable(
    length: float = 3.0,
    dx: float = 0.01,
    dt: float = 0.01,
    t_end: float = 12.0,
    params: ParamsLike = None,
    stimulus_current: float = 10.0,
    stimulus_duration: float = 0.2,
    probes=(),
    snapshot_times=(),
    arrival_positions=(),
    arrival_level: float = 50.0,
    tol: float = 1e-8,
    max_iterations: int = 100,
    progress: Optional[Callable[[int, int], Optional[bool]]] = None,
    scheme: str = "backward_euler",
) -> HodgkinHuxleyCableResult:
    """Run the HH cable on [0, length] cm from rest to t_end ms (SPEC.md §1.2).

    The defaults are HH-1 (a): L = 3 cm, dx = 0.01 cm, dt = 0.01 ms, 12 ms,
    Is = 10 µA for 0 <= t < Ts = 0.2 ms (|Is| <= 1000 µA: 100 times HH-1's,
    beyond membrane breakdown). ``length`` must be an integer multiple of
    ``dx``; the run takes N = round(t_end/dt) steps. ``probes``,
    ``arrival_positions`` (cm) and ``snapshot_times`` (ms) use the nearest node
    and time level. ``tol`` (mV) and ``max_iterations`` control the
    fixed-point iteration on the gates (backward Euler only). ``scheme`` is
    ``"backward_euler"`` (SPEC.md §1.2, the default) or ``"crank_nicolson"``
    (Hines' staggered scheme, second order; one linear solve per step; see
    the module docstring). ``progress(done, total)`` is called
    every 256 steps; returning False stops the run early (the result says so).
    Ctrl-C raises :class:`myoscale.Interrupted` whose ``.result`` holds the run
    up to the last complete step. Runs above the memory budget are refused
    (MemoryBudgetError) before anything is allocated. Memory: about
    8 (19 + S) bytes per node (state, workspace, peak; S snapshots) plus
    8 (1 + P) bytes per time level (P probes) and 4 bytes per step.
    """
    p = _params(params)
    length = v.positive("length", length)
    dx = v.positive("dx", dx)
    dt = v.positive("dt", dt)
    t_end = v.positive("t_end", t_end)
    Is = v.finite("stimulus_current", stimulus_current)
    Ts = v.nonnegative("stimulus_duration", stimulus_duration)
    probe_x = _positions("probes", probes, length, "length")
    arrival_x = _positions("arrival_positions", arrival_positions, length, "length")
    snaps = _positions("snapshot_times", snapshot_times, t_end, "t_end")
    level = v.finite("arrival_level", arrival_level)
    tol = v.positive("tol", tol)
    max_iterations = v.positive_int("max_iterations", max_iterations)
    if progress is not None and not callable(progress):
        raise InputError(f"progress must be callable or None, got {type(progress).__name__}")
    if not isinstance(scheme, str) or scheme not in SCHEMES:
        raise InputError(f"scheme must be one of {', '.join(map(repr, SCHEMES))}, got {scheme!r}")
    opts = _core.HhCableOptions(scheme=scheme,
        length=length, dx=dx, dt=dt, t_end=t_end, stimulus_current=Is, stimulus_duration=Ts,
        iteration=_core.HhIterationControl(tol=tol, max_iterations=max_iterations), probe_x=probe_x.tolist(),
        snapshot_times=snaps.tolist(), arrival_x=arrival_x.tolist(), arrival_level=level)
    d = _core.hh_solve_cable(params=p, options=opts, progress=progress)
    res = HodgkinHuxleyCableResult(
        x=d["x"],
        t=d["t"],
        probe_x=d["x"][d["probe_nodes"]],
        V_probes=d["probe_V"],
        snapshot_t=d["snapshot_steps"] * dt,
        V_snapshots=d["snapshots"],
        arrival_x=d["x"][d["arrival_nodes"]],
        arrival_times=d["arrival_times"],
        arrival_level=level,
        peak_V=float(d["peak_V"]),
        peak_per_node=d["peak_per_node"],
        iterations=d["iterations"],
        steps_requested=int(d["steps_requested"]),
        steps_done=int(d["steps_done"]),
        final_state=CableState(d["final_V"], d["final_n"], d["final_m"], d["final_h"]),
        params=p,
        interrupted=bool(d["interrupted"]),
        scheme=scheme,
    )
    if res.interrupted:
        raise interrupted(f"Hodgkin-Huxley cable interrupted at t = {res.steps_done * dt:g} ms (step "
                          f"{res.steps_done} of {res.steps_requested}); .result holds the last complete state",
                          result=res)
    return res


__all__ = [
    "ZERO_REST_E_L",
    "HhParameters",
    "GateRates",
    "rates",
    "alpha_n",
    "beta_n",
    "alpha_m",
    "beta_m",
    "alpha_h",
    "beta_h",
    "gate_equilibrium",
    "ionic_current",
    "resting_current",
    "CableState",
    "resting_state",
    "cable_step",
    "HodgkinHuxleyCableResult",
    "SCHEMES",
    "solve_cable",
]
