"""Nonlinear total-Lagrangian RKPM/SCNI solver (SPEC.md §8, dissertation eqs 5.16-5.21).

    R_iI = sum_L P_iJ(F~_L) b~_JI V_L - f_ext_iI + beta sum_B Psi_I(x_B) m_Bi (u^h_i(x_B) - g_i) A_B
    K_iIkK = sum_L b~_JI A_iJkL b~_LK V_L + beta sum_B Psi_I(x_B) Psi_K(x_B) m_Bi A_B delta_ik

with F~_L = I + sum_I u_I (x) b~_I(x_L) (SPEC.md §7.3). Assembly, penalty terms
and the Newton loop (load stepping, step cut-back, SPEC.md §8 convergence
criteria) are C++ (myoscale._core.MechanicsProblem); this module builds the
discretization, turns boundary conditions and loads into arrays, and wraps the
result.

Boundary conditions are penalty terms on boundary nodes (SPEC.md §8): each
:class:`Dirichlet` selects nodes with ``where(x) -> bool`` and constrains the
components it names; the tributary area A_B of node B is the measure of the
boundary faces of B's SCNI cell on which ``where`` also holds. Loads:
:class:`Traction` (dead load per area on boundary faces), :class:`Pressure`
(follower pressure on boundary faces, with its consistent, non-symmetric
tangent; C++ myoscale/mechanics/pressure.hpp), nodal forces and body forces
(per volume). g, tractions, pressures, nodal and body loads and the activation
ramp linearly with the load factor t = step / load_steps.

Follower pressure, total-Lagrangian nominal form (Nanson: n da = cof(F) N dA0):
the force on the body at a boundary-face quadrature point x_q of the SCNI cells
is f = -t p cof(F(x_q)) N_q dA0_q, with N_q the outward reference normal and
F(x_q) = I + sum_K u_K (x) grad Psi_K(x_q) from the RK shape-function
gradients at x_q; R_iI -= sum_q Psi_I(x_q) f_i. With a pressure the "auto"
linear solver goes straight to UMFPACK (the tangent is not symmetric).

Newton steps use a backtracking line search (NewtonOptions.line_search;
myoscale/mechanics/newton.hpp): by default ("safeguard") a full step that would
invert a cell (det F <= 0) is halved until admissible instead of failing and
cutting the load step; "slope" also backtracks on the slope R.du (Crisfield);
"off" is plain Newton. The step factor of every iteration is the history
column "step_factor".

Units (SPEC.md §0): lengths cm, stresses N/cm^2, forces N.
"""
from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np
import scipy.sparse as sp

from .. import _core
from .. import _validate as v
from ..errors import InputError, interrupted
from ..meshfree.rk import NodeSet, RKApproximation, RKParameters
from ..meshfree.scni import IntegrationCells, box_cells, smoothed_gradients
from .linear_solvers import SolverOptions
from . import _recovery
from .materials import Material, MaterialAssignment

__all__ = ["HISTORY_COLUMNS", "Dirichlet", "MechanicsModel", "NewtonOptions", "Pressure", "SequenceCheckpoint",
           "SequenceResult", "SolveResult", "Spring", "Traction", "fixed", "prescribed", "roller"]

Where = Callable[[np.ndarray], np.ndarray]
_AXES = {"x": 0, "y": 1, "z": 2}
#: volumetric="auto" turns the treatment on for sub-cells from this K/mu up (nearly incompressible).
#: Below it plain sub-cells do not lock and bend slightly better: NL-3 (K/mu = 0.67) v/L within
#: 0.5 % of SPEC's table plain (test_mechanics_nl3.py), 0.64 % with the treatment (issue 16).
_AUTO_VOLUMETRIC_RATIO = 10.0


def _components(components) -> tuple:
    if isinstance(components, str):
        comps = []
        for c in components:
            if c not in _AXES:
                raise InputError(f"components must be letters of 'xyz', got {components!r}")
            comps.append(_AXES[c])
    else:
        if np.ndim(components) != 1 or any(isinstance(c, (bool, np.bool_)) or not isinstance(c, (int, np.integer))
                                           for c in components):
            raise InputError(f"components must be a string of 'xyz' or a sequence of 0, 1, 2, got {components!r}")
        comps = [int(c) for c in components]
    if not comps or any(c not in (0, 1, 2) for c in comps) or len(set(comps)) != len(comps):
        raise InputError(f"components must be a non-empty subset of x, y, z (0, 1, 2), got {components!r}")
    return tuple(sorted(comps))


@dataclass
class Dirichlet:
    """Penalty Dirichlet condition u_i = g_i(x) (full-load value, cm) on the selected components.

    where: x (n, 3) -> (n,) bool selecting boundary nodes (and, through their
    faces, the tributary areas). value: a constant (3,) vector or a callable
    x (n, 3) -> (n, 3). Use :func:`fixed`, :func:`roller`, :func:`prescribed`.
    """

    where: Where
    components: tuple = (0, 1, 2)
    value: Union[Sequence[float], Callable, None] = None
    name: Optional[str] = None


def fixed(where: Where, name: Optional[str] = None) -> Dirichlet:
    """All three components held at zero."""
    return Dirichlet(where, (0, 1, 2), None, name)


def roller(where: Where, normal: Union[str, int], name: Optional[str] = None) -> Dirichlet:
    """Sliding plane: only the normal component (axis 'x', 'y' or 'z') is held at zero."""
    return Dirichlet(where, _components(normal if isinstance(normal, str) else [normal]), None, name)


def prescribed(where: Where, value, components="xyz", name: Optional[str] = None) -> Dirichlet:
    """Prescribed displacement (full-load value) on the given components."""
    return Dirichlet(where, _components(components), value, name)


@dataclass
class Traction:
    """Dead traction t(x) (N/cm^2, full-load value) on the boundary faces where where(x) holds."""

    where: Where
    value: Union[Sequence[float], Callable]


@dataclass
class Pressure:
    """Follower pressure p (N/cm^2, full-load value) on the boundary faces where where(x) holds.

    p > 0 pushes into the body (along -n, n the current outward normal); the
    force follows the deforming face: f = -t p cof(F) N dA0 (total-Lagrangian
    nominal form). value: a number or a callable x (n, 3) -> (n,) of the
    reference face-point coordinates. Pass pressures to
    :meth:`MechanicsModel.solve` as ``pressures=[...]`` (Traction stays the
    dead load).
    """

    where: Where
    value: Union[float, Callable]


@dataclass
class Spring:
    """Linear springs to ground (N/cm per node and component) at the nodes where where(x) holds:
    R_iI += k Psi_I(x_B) u^h_i(x_B) (an elastic support; not scaled by the load factor).
    components: the directions it acts in ('xyz' by default)."""

    where: Where
    stiffness: float
    components: Union[str, Sequence[int]] = "xyz"


#: The C++ NewtonOptions with its defaults: the single source of the dataclass defaults below.
_CORE_NEWTON = _core.NewtonOptions()


@dataclass(frozen=True)
class NewtonOptions:
    """SPEC.md §8 defaults: tol_R 1e-8, tol_u 1e-10, 25 iterations, 5 step halvings.

    penalty: beta in N/cm^3 (default 1e3 E_max / s, SPEC.md §8). linear_solver:
    a kind of myoscale.mechanics.linear_solvers ("auto" by default; with a
    follower pressure "auto" uses UMFPACK, and "cholmod"/"ldlt" are refused).
    progress(done, total) is called after every load step (return False to stop).
    line_search: backtracking, eta in {1, 1/2, ..., 2^-line_search_max} (the full
    step first, at no extra cost). "safeguard" (default) accepts the first trial
    with no inverted cell and a finite residual, so converging Newton runs are
    unchanged; "slope" also requires g(eta)/g(0) >= -0.8 for the slope
    g(eta) = R(u + eta du).du (Crisfield's energy criterion; it slows nearly
    incompressible runs down, hence not the default); "off" is plain Newton.
    predictor: "none" (default: each load step starts at the last converged state), "secant"
    (extrapolated along the last converged increment) or "tangent" (the Euler step along the
    equilibrium path, u_k - K^-1 (R(u_k; s) - R(u_k; s_k)), K the factor the last step left, or GMRES
    on its last tangent preconditioned by K+ for newton_krylov); same exit test. See
    myoscale/mechanics/newton.hpp (also for the descending limb: its equilibria are saddles).
    load_step_control: "fixed" (default: load_steps whole steps, each halved when an attempt fails)
    or "adaptive" (the sub-step size, at most 1/load_steps, follows the last sub-step's Newton
    iterations: times clamp(step_target_iterations / iterations, 1/2, 2); an attempt whose residual
    contracts by less than 1/2 past step_target_iterations is abandoned and halved). Results keep one
    state per load step; SolveResult.steps_taken, attempts and cutbacks count the sub-steps.
    solver_options: a linear_solvers.SolverOptions (Krylov method and preconditioner,
    ordering, indefinite_fallback, ...); with a Krylov backend Newton sets the Krylov
    tolerance per step (inexact Newton), never tighter than max(solver_options.tol, 1e-8).

    Convergence (max-norms; myoscale/mechanics/newton.hpp): |R| <= tol_R F_ref with
    F_ref = max(|t f_ext|, |f_pen|) (SPEC.md §8), plus the predictor residual when the
    activation changes along the step; or, for full Newton steps (direct solves), |du| <=
    tol_u max(|u|, s) with |R| <= 100 tol_R F_ref; for inexact (Krylov) steps the increment
    test uses the contraction estimate rho/(1 - rho) |du| (rho = |du_k| / |du_k-1| < 1), since
    a linearly converging iteration can take small steps far from the solution.

    method: "auto" (default): "newton_krylov" when linear_solver is "auto", the tangent symmetric
    (no follower pressure) and the model has at least method_auto_nodes nodes, else "direct";
    "direct": the exact tangent solved by linear_solver, full Newton (SPEC.md §8);
    "newton_krylov": GMRES on the exact tangent, right-preconditioned by the CHOLMOD factor of
    the projected tangent K+ (each cell's 9x9 material tangent clamped to its positive
    semidefinite part: SPD even on the descending limb, where the exact tangent is indefinite);
    "modified": that factor as the Newton matrix (linear convergence; at most
    max_iterations_modified iterations per step). Both take "inexact" steps for the exit test
    (newton.hpp). The factor is kept across iterations and load steps and refreshed after a GMRES
    solve of more than refactor_krylov_iterations iterations, a GMRES failure, (newton_krylov) once
    its GMRES solves have taken refactor_excess x a factorization's estimated cost in GMRES
    iterations (from its flops and nonzeros: ~50 at 10^4 nodes) beyond the rate the factor reached
    when fresh (0: off), or
    (modified) a residual contraction worse than refactor_contraction; SolveResult.refactorizations
    counts them.
    K+ is assembled only when a factorization is due. Fallbacks (SolveResult.fallback_steps):
    "modified" switches to Krylov steps for the rest of a load step when a fresh factor does not
    reduce the residual (where the exact tangent has negative curvature, e.g. the descending limb,
    no SPD Newton matrix converges: the equilibrium is a saddle of the energy); "newton_krylov"
    takes the descent direction -K+^-1 R when GMRES fails with a fresh factor; a K+ that is not
    positive definite makes the step use the exact tangent. Krylov -> direct rule: a GMRES solve
    stops after direct_krylov_iterations iterations (about the cost of a factorization already); a
    reused factor is then refreshed and GMRES tried again, and where a FRESH factor needs that many
    (a poor preconditioner, e.g. with a high stiffness contrast: tendon, aponeurosis, fat and muscle)
    that step and the later ones, until the factor is next refactored (in a sequence: a forced
    refactorization, sequence_refactor_every), are exact-tangent direct solves (full Newton);
    SolveResult.direct_fallbacks counts them (they are also fallback_steps). The rule counts
    iterations, not seconds, so results do not depend on the machine's load; it is off when
    direct_krylov_iterations >= solver_options.max_iterations. A failed run returns the last
    converged state with the reason (and the fallbacks tried) in its message.
    A sequence keeps the factor across output times (refreshed by the same policy) and also
    refactors at output indices k % sequence_refactor_every == 0 (0: never forced); its checkpoints
    carry the state the factor was made at, so a resumed sequence is bit-identical at any index.
    forcing: inexact Newton's Krylov tolerance, forcing x tol_R F_ref / |R| relative (clamped to
    [max(solver_options.tol, 1e-8), 1e-2]). Defaults: the C++ struct's (newton.hpp).
    Memory (both): the exact and the projected tangent (2 x 9 x 8 B per coupled node pair) plus
    the Cholesky factor (CHOLMOD's estimate: SolveResult.timings / linear_solvers.info); predictor
    "tangent" with newton_krylov / modified keeps one more exact tangent (the last step's, 9 x 8 B per
    coupled node pair) and two residuals (24 N bytes each).
    """

    # defaults: the C++ struct's (myoscale/mechanics/newton.hpp), declared once there
    load_steps: int = _CORE_NEWTON.load_steps
    max_iterations: int = _CORE_NEWTON.max_iterations
    tol_R: float = _CORE_NEWTON.tol_R
    tol_u: float = _CORE_NEWTON.tol_u
    max_cutbacks: int = _CORE_NEWTON.max_cutbacks
    penalty: Optional[float] = None
    linear_solver: str = _CORE_NEWTON.linear_solver
    threads: Optional[int] = None
    store_states: bool = _CORE_NEWTON.store_states
    progress: Optional[Callable[[int, int], bool]] = None
    line_search: str = _CORE_NEWTON.line_search
    line_search_max: int = _CORE_NEWTON.line_search_max
    solver_options: Optional[SolverOptions] = None
    method: str = _CORE_NEWTON.method
    method_auto_nodes: int = _CORE_NEWTON.method_auto_nodes
    refactor_krylov_iterations: int = _CORE_NEWTON.refactor_krylov_iterations
    refactor_excess: float = _CORE_NEWTON.refactor_excess
    direct_krylov_iterations: int = _CORE_NEWTON.direct_krylov_iterations
    refactor_contraction: float = _CORE_NEWTON.refactor_contraction
    max_iterations_modified: int = _CORE_NEWTON.max_iterations_modified
    sequence_refactor_every: int = _CORE_NEWTON.sequence_refactor_every
    forcing: float = _CORE_NEWTON.forcing
    predictor: str = _CORE_NEWTON.predictor
    load_step_control: str = _CORE_NEWTON.load_step_control
    step_target_iterations: int = _CORE_NEWTON.step_target_iterations

    def __post_init__(self):
        for name in ("load_steps", "max_iterations", "max_cutbacks", "line_search_max", "refactor_krylov_iterations",
                     "max_iterations_modified", "method_auto_nodes", "sequence_refactor_every",
                     "direct_krylov_iterations", "step_target_iterations"):
            count = v.positive_int(name, getattr(self, name), minimum=0)
            if count > 2 ** 31 - 1:
                raise InputError(f"{name} must be below 2^31, got {count}")
        v.positive_int("load_steps", self.load_steps)
        v.positive_int("max_iterations", self.max_iterations)
        v.positive("tol_R", self.tol_R)
        v.positive("tol_u", self.tol_u)
        v.positive_int("max_cutbacks", self.max_cutbacks, minimum=0)
        if self.penalty is not None:
            v.positive("penalty", self.penalty)
        v.choice("linear_solver", self.linear_solver, ("auto", "cholmod", "ldlt", "umfpack", "krylov"))
        v.threads("threads", self.threads)
        if not isinstance(self.store_states, (bool, np.bool_)):
            raise InputError(f"store_states must be a bool, got {self.store_states!r}")
        if self.progress is not None and not callable(self.progress):
            raise InputError(f"progress must be a callable (done, total) -> bool or None, got {self.progress!r}")
        v.choice("line_search", self.line_search, LINE_SEARCH_MODES)
        v.choice("method", self.method, NEWTON_METHODS)
        v.choice("predictor", self.predictor, NEWTON_PREDICTORS)
        v.choice("load_step_control", self.load_step_control, LOAD_STEP_CONTROLS)
        v.positive_int("step_target_iterations", self.step_target_iterations)
        v.positive_int("refactor_krylov_iterations", self.refactor_krylov_iterations)
        v.positive_int("direct_krylov_iterations", self.direct_krylov_iterations)
        v.positive_int("max_iterations_modified", self.max_iterations_modified)
        v.positive_int("method_auto_nodes", self.method_auto_nodes)
        v.positive_int("sequence_refactor_every", self.sequence_refactor_every, minimum=0)
        v.nonnegative("refactor_excess", self.refactor_excess)
        v.finite("forcing", self.forcing)
        if not 0.0 < self.forcing <= 1.0:
            raise InputError(f"forcing must be in (0, 1], got {self.forcing!r}")
        v.finite("refactor_contraction", self.refactor_contraction)
        if not 0.0 < self.refactor_contraction < 1.0:
            raise InputError(f"refactor_contraction must be in (0, 1), got {self.refactor_contraction!r}")
        v.positive_int("line_search_max", self.line_search_max, minimum=0)
        if self.solver_options is not None and not isinstance(self.solver_options, SolverOptions):
            raise InputError("solver_options must be a myoscale.mechanics.linear_solvers.SolverOptions, got "
                             f"{type(self.solver_options).__name__}")


    def _core(self, spacing: float):
        """The C++ NewtonOptions (mechanics/newton.hpp) with the model's node spacing s."""
        o = _core.NewtonOptions(load_steps=int(self.load_steps), max_iterations=int(self.max_iterations),
                                tol_R=float(self.tol_R), tol_u=float(self.tol_u),
                                max_cutbacks=int(self.max_cutbacks), spacing=float(spacing),
                                linear_solver=self.linear_solver, threads=v.threads("threads", self.threads),
                                store_states=bool(self.store_states), line_search=self.line_search,
                                line_search_max=int(self.line_search_max), method=self.method,
                                method_auto_nodes=int(self.method_auto_nodes),
                                sequence_refactor_every=int(self.sequence_refactor_every),
                                refactor_krylov_iterations=int(self.refactor_krylov_iterations),
                                refactor_excess=float(self.refactor_excess),
                                direct_krylov_iterations=int(self.direct_krylov_iterations),
                                refactor_contraction=float(self.refactor_contraction),
                                max_iterations_modified=int(self.max_iterations_modified),
                                forcing=float(self.forcing), predictor=self.predictor,
                                load_step_control=self.load_step_control,
                                step_target_iterations=int(self.step_target_iterations))
        if self.solver_options is not None:
            o.solver_options = self.solver_options
        return o


LINE_SEARCH_MODES = ("safeguard", "slope", "off")
NEWTON_METHODS = ("auto", "direct", "newton_krylov", "modified")
NEWTON_PREDICTORS = ("none", "secant", "tangent")
LOAD_STEP_CONTROLS = ("fixed", "adaptive")



HISTORY_COLUMNS = ("step", "load", "iteration", "residual", "f_ref", "increment", "step_factor")


@dataclass
class SolveResult:
    """Outcome of :meth:`MechanicsModel.solve`.

    u: (N, 3) nodal coefficients of the last converged state (u^h = sum Psi_I u_I),
    load: its load factor; step_loads (S,), states (S, N, 3) and reactions
    {condition name: (S, 3) N} at every converged load step; history (H, 7)
    rows (step, load, iteration, |R|_inf, F_ref, |du|_inf, step_factor) of every
    Newton iteration tried (also failed ones; HISTORY_COLUMNS): |du|_inf is the
    full Newton increment, step_factor the line-search eta applied to it (0 when
    no step followed); converged False with message on failure. method: NewtonOptions.method;
    refactorizations: factorizations of the projected tangent and krylov_iterations: GMRES
    iterations (methods newton_krylov / modified; 0 for direct); fallback_steps: Newton steps a
    fallback took instead of the method (modified -> Krylov steps where a fresh factor does not
    reduce the residual; newton_krylov -> the descent direction -K+^-1 R when GMRES fails; either ->
    the exact tangent when K+ is not positive definite; NewtonOptions.method); direct_fallbacks: of
    those, the exact-tangent steps of the Krylov -> direct rule (NewtonOptions.direct_krylov_iterations).
    steps_taken / attempts / cutbacks: converged sub-steps, every attempt, the failed ones
    (NewtonOptions.load_step_control); predictor_factorizations: factorizations of K the tangent
    predictor made for itself (NewtonOptions.predictor).
    """

    converged: bool
    message: str
    u: np.ndarray
    load: float
    step_loads: np.ndarray
    step_iterations: np.ndarray
    states: np.ndarray
    reactions: Dict[str, np.ndarray]
    history: np.ndarray
    cutbacks: int
    linear_backend: str
    timings: Dict[str, float]
    model: "MechanicsModel" = field(repr=False)
    problem: object = field(default=None, repr=False)  #: the C++ problem this run solved
    activation: Optional[np.ndarray] = field(default=None, repr=False)  #: the activation field it used
    method: str = "direct"
    refactorizations: int = 0
    krylov_iterations: int = 0
    fallback_steps: int = 0
    direct_fallbacks: int = 0
    steps_taken: int = 0  #: converged sub-steps (load_steps when no step was cut)
    attempts: int = 0  #: Newton attempts, converged or not (cutbacks of them failed)
    predictor_factorizations: int = 0  #: factorizations the tangent predictor made (no factor near u_k)
    walls: object = field(default=None, repr=False)  #: the wall tractions of its problem (nodal_stress)

    def deformation_gradients(self, state: int = -1) -> np.ndarray:
        """F~_L (n_cells, 3, 3) of a stored state (default: the last converged one)."""
        return self.model.deformation_gradients(self._u(state), problem=self.problem)

    def cauchy_stress(self, state: int = -1) -> np.ndarray:
        """Cauchy stress sigma(F~_L) (n_cells, 3, 3) of a stored state."""
        u = self._u(state)
        load = self.load if self.states.shape[0] == 0 else float(self.step_loads[state])
        return self.model.cauchy_stress(u, load, problem=self.problem,
                                        activation=self.activation)

    def nodal_stress(self, state: int = -1, walls: bool = True) -> np.ndarray:
        """Smoothed nodal Cauchy stress (N, 3, 3) of a stored state (MechanicsModel.nodal_stress;
        walls: impose the known wall traction of this run's loads and conditions)."""
        u = self._u(state)
        load = self.load if self.states.shape[0] == 0 else float(self.step_loads[state])
        return self.model._nodal_stress(u, load, self.problem, self.activation,
                                        self.walls if v.flag("walls", walls) else None)

    def _u(self, state: int) -> np.ndarray:
        if isinstance(state, (bool, np.bool_)) or not isinstance(state, (int, np.integer)):
            raise InputError(f"state must be an integer index of a stored state, got {type(state).__name__} {state!r}")
        n = self.states.shape[0]
        if n == 0:
            if state != -1:
                raise InputError(f"state {state}: no states were stored (store_states=False); only state=-1, "
                                 "the last converged one, is available")
            return self.u
        if not -n <= state < n:
            raise InputError(f"state must lie in [{-n}, {n - 1}] ({n} stored load steps), got {state}")
        return self.states[state]


def _csr(m) -> tuple:
    """A scipy CSR matrix as the (indptr, indices, values) triple the C++ problem takes."""
    return (np.ascontiguousarray(m.indptr, dtype=np.int64), np.ascontiguousarray(m.indices, dtype=np.int64),
            np.ascontiguousarray(m.data, dtype=float))


def _store_mask(store, T: int) -> np.ndarray:
    """Which output times keep their state: "last", "all", "none" or indices."""
    mask = np.zeros(T, dtype=bool)
    if isinstance(store, str):
        v.choice("store", store, ("last", "all", "none"))
        if store == "all":
            mask[:] = True
        elif store == "last":
            mask[-1] = True
        return mask
    idx = np.asarray(store)
    if idx.ndim != 1 or idx.dtype.kind not in "iu":
        raise InputError(f"store must be 'last', 'all', 'none' or a 1D list of output indices, got {store!r}")
    if idx.size and (idx.min() < -T or idx.max() >= T):
        raise InputError(f"store: output indices must lie in [{-T}, {T - 1}] ({T} output times), got {idx.tolist()}")
    mask[idx] = True
    return mask


@dataclass
class SequenceCheckpoint:
    """Where a quasi-static sequence can resume (myoscale/mechanics/sequence.hpp): the problem's
    fingerprint, the index of the next output time, the time of the last completed one (ms),
    the load factor, the converged state u (N, 3) and its activation (N,) or None; for
    NewtonOptions.method newton_krylov / modified also the state the projected tangent's factor
    was made at (factor_u (N, 3), factor_load, factor_alpha per cell or None; factor_u None: no
    factor), its stale flag, factor_direct (the Krylov -> direct rule fired on it: NewtonOptions) and
    factor_rate / factor_excess (the state of NewtonOptions.refactor_excess' rule), so
    that a resumed run re-makes that factor and equals the uninterrupted run bit for bit at any
    output index; and the two output states before u with their times (previous_u, previous2_u
    (N, 3) or None; previous_time, previous2_time), from which the sequence extrapolates its Newton
    predictor (linear, and quadratic: myoscale/mechanics/sequence.hpp). Memory: 24 N bytes per
    state held (up to four)."""

    fingerprint: int
    next: int
    time: float
    load: float
    u: np.ndarray
    activation: Optional[np.ndarray]
    factor_u: Optional[np.ndarray] = None
    factor_load: float = 1.0
    factor_alpha: Optional[np.ndarray] = None
    factor_stale: bool = False
    factor_direct: bool = False
    factor_rate: float = 0.0
    factor_excess: float = 0.0
    previous_u: Optional[np.ndarray] = None
    previous_time: float = 0.0
    previous2_u: Optional[np.ndarray] = None
    previous2_time: float = 0.0

    def save(self, path) -> str:
        """Write the checkpoint to an .npz file atomically (a temporary name, then a rename)."""
        import os
        import tempfile
        path = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(prefix=".checkpoint.", suffix=".npz.part", dir=folder)
        try:
            with os.fdopen(fd, "wb") as fh:
                none = np.zeros(0)
                np.savez(fh, fingerprint=np.array(str(self.fingerprint)), next=self.next, time=self.time,
                         load=self.load, u=self.u,
                         activation=none if self.activation is None else self.activation,
                         factor_u=none if self.factor_u is None else self.factor_u, factor_load=self.factor_load,
                         factor_alpha=none if self.factor_alpha is None else self.factor_alpha,
                         factor_stale=bool(self.factor_stale), factor_direct=bool(self.factor_direct),
                         factor_rate=float(self.factor_rate), factor_excess=float(self.factor_excess),
                         previous_u=none if self.previous_u is None else self.previous_u,
                         previous_time=self.previous_time,
                         previous2_u=none if self.previous2_u is None else self.previous2_u,
                         previous2_time=self.previous2_time)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return path

    @classmethod
    def read(cls, path) -> "SequenceCheckpoint":
        """A checkpoint written by :meth:`save`."""
        try:
            with np.load(path, allow_pickle=False) as d:
                a = d["activation"]
                extra = {}
                if "factor_u" in d.files and d["factor_u"].size:  # older checkpoints have no factor state
                    fa = d["factor_alpha"]
                    extra = dict(factor_u=np.array(d["factor_u"]), factor_load=float(d["factor_load"]),
                                 factor_alpha=None if fa.size == 0 else np.array(fa),
                                 factor_stale=bool(d["factor_stale"]),
                                 factor_direct="factor_direct" in d.files and bool(d["factor_direct"]))
                    if "factor_rate" in d.files:  # older checkpoints: the excess rule starts afresh
                        extra.update(factor_rate=float(d["factor_rate"]), factor_excess=float(d["factor_excess"]))
                for name in ("previous", "previous2"):  # older checkpoints have none or only the first
                    if f"{name}_u" in d.files and d[f"{name}_u"].size:
                        extra.update({f"{name}_u": np.array(d[f"{name}_u"]), f"{name}_time": float(d[f"{name}_time"])})
                return cls(fingerprint=int(str(d["fingerprint"])), next=int(d["next"]), time=float(d["time"]),
                           load=float(d["load"]), u=np.array(d["u"]), activation=None if a.size == 0 else np.array(a),
                           **extra)
        except (OSError, KeyError, ValueError) as e:
            raise InputError(f"{path}: not a sequence checkpoint ({e})") from None

    def _core_dict(self, n_nodes: int) -> dict:
        u = np.asarray(self.u, dtype=float)
        if u.shape != (n_nodes, 3) or not np.all(np.isfinite(u)):
            raise InputError(f"checkpoint: the state must be finite with shape ({n_nodes}, 3), got {u.shape} "
                             "(a checkpoint from another problem?)")
        d = {"fingerprint": int(self.fingerprint), "next": int(self.next), "time": float(self.time),
             "load": float(self.load), "u": np.ascontiguousarray(u.ravel()),
             "activation": None if self.activation is None else np.ascontiguousarray(self.activation, dtype=float)}
        if self.factor_u is not None:
            fu = np.asarray(self.factor_u, dtype=float)
            if fu.shape != (n_nodes, 3):
                raise InputError(f"checkpoint: factor_u must have shape ({n_nodes}, 3), got {fu.shape}")
            d.update(factor_u=np.ascontiguousarray(fu.ravel()), factor_load=float(self.factor_load),
                     factor_alpha=None if self.factor_alpha is None else
                     np.ascontiguousarray(self.factor_alpha, dtype=float), factor_stale=bool(self.factor_stale),
                     factor_direct=bool(self.factor_direct), factor_rate=float(self.factor_rate),
                     factor_excess=float(self.factor_excess))
        for name in ("previous", "previous2"):  # the predictor's earlier output states
            if getattr(self, f"{name}_u") is not None:
                pu = np.asarray(getattr(self, f"{name}_u"), dtype=float)
                if pu.shape != (n_nodes, 3):
                    raise InputError(f"checkpoint: {name}_u must have shape ({n_nodes}, 3), got {pu.shape}")
                d.update({f"{name}_u": np.ascontiguousarray(pu.ravel()),
                          f"{name}_time": float(getattr(self, f"{name}_time"))})
        return d


@dataclass
class SequenceResult:
    """Outcome of :meth:`MechanicsModel.sequence`: the output times completed by this run
    (from index ``first``), reactions {condition: (k, 3) N} at each, states (m, N, 3) at the
    stored output indices ``state_index``, Newton iterations, step halvings and wall seconds per
    output time, the full Newton history (HISTORY_COLUMNS; step = output index + 1), the last
    converged state u (N, 3) and the checkpoint to resume from; refactorizations and
    krylov_iterations and direct_fallbacks (exact-tangent steps of the Krylov -> direct rule)
    per output time (NewtonOptions.method newton_krylov / modified; the factor
    is kept across output times, and the checkpoint carries the state it was made at, so a
    resumed run is bit-identical at any index)."""

    completed: bool
    message: str
    first: int
    times: np.ndarray
    reactions: Dict[str, np.ndarray]
    state_index: np.ndarray
    states: np.ndarray
    iterations: np.ndarray
    cutbacks: np.ndarray
    seconds: np.ndarray
    history: np.ndarray
    linear_backend: str
    u: np.ndarray
    checkpoint: SequenceCheckpoint
    refactorizations: Optional[np.ndarray] = None
    krylov_iterations: Optional[np.ndarray] = None
    direct_fallbacks: Optional[np.ndarray] = None
    #: wall seconds per output time of the assembly (with the predictor's residual checks), the
    #: factorizations and the linear solves (the rest of ``seconds`` is bookkeeping)
    assembly_seconds: Optional[np.ndarray] = None
    factorize_seconds: Optional[np.ndarray] = None
    solve_seconds: Optional[np.ndarray] = None

    @classmethod
    def _from_core(cls, d: dict, n: int, times: np.ndarray) -> "SequenceResult":
        k = d["times"].shape[0]
        names = list(d["reaction_names"])
        reac = np.asarray(d["reactions"]).reshape(k, len(names), 3)
        c = d["checkpoint"]
        ck = SequenceCheckpoint(fingerprint=int(c["fingerprint"]), next=int(c["next"]), time=float(c["time"]),
                                load=float(c["load"]), u=np.asarray(c["u"]).reshape(n, 3),
                                activation=None if c["activation"] is None else np.asarray(c["activation"]),
                                factor_u=None if c["factor_u"] is None else np.asarray(c["factor_u"]).reshape(n, 3),
                                factor_load=float(c["factor_load"]),
                                factor_alpha=None if c["factor_alpha"] is None else np.asarray(c["factor_alpha"]),
                                factor_stale=bool(c["factor_stale"]), factor_direct=bool(c["factor_direct"]),
                                factor_rate=float(c["factor_rate"]), factor_excess=float(c["factor_excess"]),
                                previous_u=None if c["previous_u"] is None else
                                np.asarray(c["previous_u"]).reshape(n, 3),
                                previous_time=float(c["previous_time"]),
                                previous2_u=None if c["previous2_u"] is None else
                                np.asarray(c["previous2_u"]).reshape(n, 3),
                                previous2_time=float(c["previous2_time"]))
        return cls(completed=bool(d["completed"]), message=d["message"], first=int(d["first"]), times=d["times"],
                   reactions={nm: reac[:, j, :] for j, nm in enumerate(names)},
                   state_index=np.asarray(d["state_index"], dtype=int),
                   states=np.asarray(d["states"]).reshape(-1, n, 3), iterations=np.asarray(d["iterations"], dtype=int),
                   cutbacks=np.asarray(d["cutbacks"], dtype=int), seconds=np.asarray(d["seconds"]),
                   history=d["history"], linear_backend=d["linear_backend"], u=ck.u.copy(), checkpoint=ck,
                   refactorizations=np.asarray(d["refactorizations"], dtype=int),
                   krylov_iterations=np.asarray(d["krylov_iterations"], dtype=int),
                   direct_fallbacks=np.asarray(d["direct_fallbacks"], dtype=int),
                   assembly_seconds=np.asarray(d["assembly_seconds"]),
                   factorize_seconds=np.asarray(d["factorize_seconds"]), solve_seconds=np.asarray(d["solve_seconds"]))


def _vector_field(name: str, value, x: np.ndarray) -> np.ndarray:
    if value is None:
        return np.zeros((x.shape[0], 3))
    vals = value(x) if callable(value) else value
    a = np.asarray(vals)
    if a.dtype.kind not in "iuf":
        raise InputError(f"{name} must be numbers (a (3,) vector or a callable returning (n, 3) numbers), "
                         f"got dtype {a.dtype}")
    a = a.astype(float)
    if a.shape == (3,):
        a = np.broadcast_to(a, (x.shape[0], 3))
    if a.shape != (x.shape[0], 3):
        raise InputError(f"{name} must be a (3,) vector or return shape ({x.shape[0]}, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} has non-finite values")
    return np.array(a)


def _listed(name: str, items, cls) -> list:
    """A list of cls instances (one instance alone is accepted as a list of one)."""
    if isinstance(items, cls):
        return [items]
    if items is None or isinstance(items, (str, bytes)) or not hasattr(items, "__iter__"):
        raise InputError(f"{name} must be a list of {cls.__name__}, got {type(items).__name__} {items!r}")
    return list(items)


def _mask(name: str, where: Where, x: np.ndarray) -> np.ndarray:
    if not callable(where):
        raise InputError(f"{name}: where must be a callable x (n, 3) -> (n,) bool, got {type(where).__name__}")
    m = np.asarray(where(x))
    if m.shape != (x.shape[0],) or m.dtype != bool:
        raise InputError(f"{name}: where(x) must return one bool per point, shape ({x.shape[0]},)")
    return m


def _youngs_modulus(m: Material) -> float:
    mu, K = m.shear_modulus, m.bulk_modulus
    return 9.0 * K * mu / (3.0 * K + mu) if K > 0 else 2.0 * mu


class MechanicsModel:
    """A 3D RKPM/SCNI discretization with materials per node (SPEC.md §7-§8).

    nodeset: 3D grid nodes (box SCNI cells) or any NodeSet with ``cells``
    given. materials: a MaterialAssignment, a {label: material} mapping, or a
    single material / named set (label 0 for every node). labels (N,) ints
    (default 0), fibres (N, 3), activation (N,) in [0, 1] at full load.
    subcells (grid nodes, box cells): split each node's cell into smoothing
    sub-cells (int or one per direction; :func:`~myoscale.meshfree.scni.box_cells`),
    for bending-dominated problems with few nodes through the thickness; the
    per-cell outputs (stresses, F) then have one row per sub-cell, and
    ``cell_node`` maps cells to nodes.

    volumetric_patches (N,) ints (optional): patch labels per node; the cells of all the nodes of
    a patch share one dilatation (for one-point SCNI of nearly incompressible solids: pairs of
    neighbouring nodes remove the cell-to-cell pressure oscillation; "auto" then turns the
    treatment on).

    volumetric ("auto", True or False): the volumetric treatment of sub-cells (issue 16;
    C++ myoscale/mechanics/volumetric.hpp): the dilatation J of every sub-cell is replaced
    by the J of its node's whole cell (F averaged over the sub-cells), the isochoric part
    stays on the sub-cells, Pi = sum_L V_L W_iso(F_L) + sum_c V_c U(det F_c). Without it
    sub-cells lock in nearly incompressible bending (each sub-cell adds a volume constraint:
    the NL-3 geometry at K = 10^4 comes out 8-9 % too stiff). "auto" (default) turns it on
    when a node has more than one cell, K/mu >= 10 (below, plain sub-cells do not lock and
    bend slightly better) and every law has the decoupled split
    (:func:`myoscale._core.volumetric_split_laws`); True requires such laws (InputError
    naming them otherwise); False with sub-cells at K/mu > 100 warns (UserWarning: that
    combination locks). With one cell per node the treatment is the identity and is not
    added (results bit for bit as without it).

    Memory of a model of N nodes and C cells (C = N for one-point SCNI): the RK shape
    functions and smoothed gradients (about 4 x 8 x C x n_s bytes for n_s ~ 30-130
    neighbours per cell), the tangent (9 x 8 x N x n_s bytes: 10^4 nodes ~ 340 MB) and its
    factor; the volumetric treatment adds the coarse rows (at most 4 x 8 x C x n_s bytes)
    and, in the tangent, the coupling of the nodes of one node's sub-cells.
    """

    def __init__(self, nodeset: NodeSet, materials, labels=None, fibres=None, activation=None,
                 cells: Optional[IntegrationCells] = None, rk_parameters: Optional[RKParameters] = None,
                 n_gauss: int = 2, threads: Optional[int] = 1, gradient_drop_tol: float = 1e-12, subcells=1,
                 volumetric="auto", volumetric_patches=None):
        if not isinstance(nodeset, NodeSet):
            raise InputError(f"nodeset must be a NodeSet (meshfree.grid_nodes, scattered_nodes), got "
                             f"{type(nodeset).__name__}")
        if cells is not None and not isinstance(cells, IntegrationCells):
            raise InputError(f"cells must be an IntegrationCells (meshfree.voronoi_cells, box_cells), got "
                             f"{type(cells).__name__}")
        v.threads("threads", threads)
        if nodeset.dim != 3:
            raise InputError(f"the mechanics solver is 3D; got {nodeset.dim}D nodes (use one layer of "
                             "nodes with roller planes for plane strain)")
        if isinstance(materials, MaterialAssignment):
            self.materials = materials
        elif isinstance(materials, Mapping):
            self.materials = MaterialAssignment(materials)
        else:
            self.materials = MaterialAssignment({0: materials})
        n = nodeset.n_nodes
        lab = np.zeros(n, dtype=np.int64) if labels is None else np.asarray(labels)
        if lab.dtype.kind not in "iu" or lab.shape != (n,):
            raise InputError(f"labels must be ({n},) integers, got shape {lab.shape}, dtype {lab.dtype}")
        self.labels = np.ascontiguousarray(lab, dtype=np.int64)
        self.fibres = None if fibres is None else v.array("fibres", fibres, shape=(n, 3))
        self.activation = None if activation is None else v.array("activation", activation, shape=(n,))
        # labels known, fibres where a law needs them, activation in [0, 1]: checked once, in C++
        self.materials._core.check_points(self.labels, self.fibres, self.activation)
        self.nodeset = nodeset
        # rk_parameters: kernel, support shape, basis; the supports (dilation) come from the NodeSet
        if rk_parameters is not None and not isinstance(rk_parameters, RKParameters):
            raise InputError(f"rk_parameters must be a myoscale.meshfree.RKParameters (kernel, support, basis; "
                             f"the dilation is set on the NodeSet), got {type(rk_parameters).__name__}")
        self.rk = RKApproximation(nodeset, rk_parameters)
        self.cells = box_cells(nodeset, n_gauss, subcells) if cells is None else cells
        self.cell_node = self.cells.cell_node  # materials, fibres and activation follow the cell's node
        self.gradients = smoothed_gradients(self.rk, self.cells, threads)
        if nodeset.grid is not None:
            self.spacing = float(min(nodeset.grid.spacing))
        else:
            self.spacing = float(np.mean(self.cells.volumes) ** (1.0 / 3.0))
        b = self.cells.boundary
        self._face_points = self.cells.points[b]
        self._face_weights = self.cells.weights[b]
        self._face_owner = self.cell_node[self.cells.owner[b]]
        gradient_drop_tol = v.nonnegative("gradient_drop_tol", gradient_drop_tol)
        g0 = self.gradients.grad[0].tocsr()
        self._g_indptr = np.ascontiguousarray(g0.indptr, dtype=np.int64)
        self._g_indices = np.ascontiguousarray(g0.indices, dtype=np.int64)
        self._g_check()  # the three components share one pattern (one C++ CSR of width 3)
        vals = np.ascontiguousarray(np.stack([g.tocsr().data for g in self.gradients.grad], axis=1))
        # The C++ problem owns the discretization from here on: gradients (round-off entries
        # dropped in C++: problem.hpp drop_small_gradients), volumes, labels, fibres per cell,
        # the materials and the activation field (set_activation changes it, nothing is rebuilt).
        self._core_problem = _core.MechanicsProblem(
            (self._g_indptr, self._g_indices, vals), self.n_nodes, self.cells.volumes,
            self._per_cell(self.labels), self._per_cell(self.fibres), self.activation, self.materials._core,
            cell_node=None if self.cells.node is None else np.ascontiguousarray(self.cell_node, dtype=np.int64),
            gradient_drop_tol=float(gradient_drop_tol))
        self._volumetric_groups = self._volumetric_patches(volumetric_patches)
        self.volumetric = self._volumetric_choice(volumetric, volumetric_patches is not None)
        self._problem = None
        self._walls = None  # the wall tractions of the last built problem (_recovery.Walls)
        self._psi_nodes = None
        self._lock = threading.Lock()  # one solve at a time per model (the GIL is released inside)

    def _volumetric_patches(self, patches) -> np.ndarray:
        """Per cell, the representative node of its dilatation group: the cell's node, or the
        lowest-numbered node of its node's patch (volumetric_patches: one integer label per node)."""
        cn = self._cell_node_array()
        if patches is None:
            return cn
        lab = np.asarray(patches)
        if lab.shape != (self.n_nodes,) or lab.dtype.kind not in "iu":
            raise InputError(f"volumetric_patches must be ({self.n_nodes},) integers (a patch label per node), "
                             f"got shape {lab.shape}, dtype {lab.dtype}")
        _, first, inverse = np.unique(lab, return_index=True, return_inverse=True)
        return np.ascontiguousarray(first[inverse][cn], dtype=np.int64)

    def _volumetric_choice(self, volumetric, patches: bool = False) -> bool:
        """The volumetric keyword -> whether the coarse-cell dilatation term is added."""
        if not (isinstance(volumetric, str) and volumetric == "auto"):
            if isinstance(volumetric, str):
                raise InputError(f"volumetric must be 'auto', True or False, got {volumetric!r}")
            volumetric = v.flag("volumetric", volumetric)
        # more than one cell per dilatation group (sub-cells, or patches of nodes)
        sub = np.unique(self._volumetric_groups).size < self.cells.volumes.shape[0]
        laws = {lb: self.materials[lb] for lb in np.unique(self.labels).tolist()}
        split = set(_core.volumetric_split_laws())
        decoupled = all(m.law in split for m in laws.values())
        if volumetric is True:
            if not decoupled:
                bad = sorted({m.law for m in laws.values() if m.law not in split})
                raise InputError(f"volumetric=True: law(s) {', '.join(bad)} have no volumetric split "
                                 f"W = W_iso(I1b, I2b, I4b) + U(J); the laws that support it: "
                                 f"{', '.join(sorted(split))}")
            return sub  # one cell per node: the treatment is the identity
        ratio = max(m.bulk_modulus / m.shear_modulus for m in laws.values())
        if volumetric == "auto" and sub and decoupled and ratio >= _AUTO_VOLUMETRIC_RATIO:
            return True
        if sub and ratio > 100.0:
            why = ("volumetric=False" if volumetric is False else
                   "the volumetric treatment needs laws with a volumetric split "
                   f"({', '.join(sorted(split))})")
            warnings.warn(f"sub-cells without the volumetric treatment at K/mu = {ratio:.3g} > 100 ({why}): "
                          "each sub-cell adds a volume constraint and nearly incompressible bending locks "
                          "(the NL-3 cantilever at K/mu = 250: 9 % too stiff in deflection, 17 % in shortening); "
                          "use volumetric='auto' with a decoupled law or one-point SCNI (subcells=1)", UserWarning, stacklevel=3)
        return False

    @property
    def n_nodes(self) -> int:
        return self.nodeset.n_nodes

    def set_activation(self, activation) -> None:
        """Set the activation field (N,) in [0, 1] per node (None: none) without rebuilding the
        discretization (RK shape functions, SCNI gradients, sparsity pattern)."""
        a = None if activation is None else v.array("activation", activation, shape=(self.n_nodes,))
        with self._lock:
            self._core_problem.set_activation(a)  # checks finite and in [0, 1], naming the node
            self.activation = a

    @property
    def youngs_modulus_max(self) -> float:
        """E_max = max over materials of 2 mu (1 + nu) (small strain, N/cm^2)."""
        return max(_youngs_modulus(self.materials[lb]) for lb in np.unique(self.labels).tolist())

    def default_penalty(self) -> float:
        """beta = 1e3 E_max / s (SPEC.md §8), N/cm^3."""
        return 1e3 * self.youngs_modulus_max / self.spacing

    # -- boundary conditions and loads -> arrays -------------------------------------------
    def _penalty_points(self, conditions: Sequence[Dirichlet]):
        x = self.nodeset.nodes
        rows, areas, masks, gs, sets, names = [], [], [], [], [], []
        start = 0
        for k, bc in enumerate(_listed("conditions", conditions, Dirichlet)):
            if not isinstance(bc, Dirichlet):
                raise InputError(f"boundary condition {k} must be a Dirichlet (fixed/roller/prescribed)")
            comps = _components(bc.components)
            name = bc.name or f"bc{k}"
            if name in names:
                raise InputError(f"two boundary conditions are named {name!r}")
            on_face = _mask(name, bc.where, self._face_points)
            area = np.bincount(self._face_owner[on_face], weights=self._face_weights[on_face],
                               minlength=self.n_nodes)
            nodes = np.flatnonzero(_mask(name, bc.where, x) & (area > 0))
            if nodes.size == 0:
                raise InputError(f"boundary condition {name!r} selects no boundary node")
            m = np.zeros((nodes.size, 3), dtype=np.uint8)
            m[:, list(comps)] = 1
            rows.append(nodes)
            areas.append(area[nodes])
            masks.append(m)
            gs.append(_vector_field(f"{name} value", bc.value, x[nodes]))
            sets.append(np.arange(start, start + nodes.size, dtype=np.int64))
            names.append(name)
            start += nodes.size
        if not rows:
            raise InputError("no boundary conditions: the rigid-body modes are free")
        nodes = np.concatenate(rows)
        return nodes, np.concatenate(areas), np.concatenate(masks), np.concatenate(gs), sets, names

    def external_forces(self, tractions: Sequence[Traction] = (), nodal_forces=None, body_force=None) -> np.ndarray:
        """f_ext (N, 3) at full load: tractions on faces, nodal forces (N, 3), body force per volume."""
        f = np.zeros((self.n_nodes, 3))
        for k, tr in enumerate(_listed("tractions", tractions, Traction)):
            if not isinstance(tr, Traction):
                raise InputError(f"traction {k} must be a Traction")
            on = _mask(f"traction {k}", tr.where, self._face_points)
            if not on.any():
                raise InputError(f"traction {k} selects no boundary face")
            xq = self._face_points[on]
            t = _vector_field(f"traction {k}", tr.value, xq)
            psi = self.rk.shape_functions(xq, gradients=False).psi.tocsr()
            f += _core.point_loads(_csr(psi), self.n_nodes, self._face_weights[on], t).reshape(-1, 3)
        if nodal_forces is not None:
            f += v.array("nodal_forces", nodal_forces, shape=(self.n_nodes, 3))
        if body_force is not None:
            b = _vector_field("body_force", body_force, self.nodeset.nodes)
            psi = self.rk.shape_functions(self.nodeset.nodes, gradients=False).psi.tocsr()
            f += _core.point_loads(_csr(psi), self.n_nodes, self.cells.volumes, b).reshape(-1, 3)
        return f

    def pressure_points(self, pressures: Sequence[Pressure] = ()):
        """Follower-pressure quadrature: dict of points (Q, 3), normals (Q, 3) (outward,
        reference), weights (Q,) dA0, pressure (Q,) p at full load, and the shape functions
        (CSR Psi with grad Psi) at the points; None when there is no pressure."""
        pressures = _listed("pressures", pressures, Pressure)
        pts, nrm, wts, pv, face = [], [], [], [], []
        normals = self.cells.normals[self.cells.boundary]
        for k, pr in enumerate(pressures):
            if isinstance(pr, Traction):
                raise InputError(f"pressure {k} is a Traction (a dead load): pass it as tractions=[...]")
            if not isinstance(pr, Pressure):
                raise InputError(f"pressure {k} must be a Pressure(where, value)")
            on = _mask(f"pressure {k}", pr.where, self._face_points)
            if not on.any():
                raise InputError(f"pressure {k} selects no boundary face (where(x) is False at every "
                                 "boundary-face point)")
            xq = self._face_points[on]
            if callable(pr.value):
                p = np.asarray(pr.value(xq))
                if p.dtype.kind not in "iuf":
                    raise InputError(f"pressure {k}: value(x) must return numbers, got dtype {p.dtype}")
                p = p.astype(float)
                if p.shape == ():
                    p = np.full(xq.shape[0], float(p))
                if p.shape != (xq.shape[0],):
                    raise InputError(f"pressure {k}: value(x) must return shape ({xq.shape[0]},), got {p.shape}")
            else:
                if isinstance(pr.value, (bool, np.bool_)) or np.ndim(pr.value) != 0 or \
                        np.asarray(pr.value).dtype.kind not in "iuf":
                    raise InputError(f"pressure {k}: value must be a number (N/cm^2) or a callable, "
                                     f"got {pr.value!r}")
                p = np.full(xq.shape[0], float(pr.value))
            if not np.all(np.isfinite(p)):
                raise InputError(f"pressure {k} has non-finite values")
            pts.append(xq)
            face.append(np.flatnonzero(on))
            nrm.append(normals[on])
            wts.append(self._face_weights[on])
            pv.append(p)
        if not pts:
            return None
        x = np.concatenate(pts)
        sf = self.rk.shape_functions(x, gradients=True)
        psi = sf.psi.tocsr()
        vals = np.stack([psi.data] + [g.tocsr().data for g in sf.grad], axis=1)
        return {"points": x, "face": np.concatenate(face), "normals": np.concatenate(nrm), "weights": np.concatenate(wts),
                "pressure": np.concatenate(pv), "indptr": np.ascontiguousarray(psi.indptr, dtype=np.int64),
                "indices": np.ascontiguousarray(psi.indices, dtype=np.int64), "values": np.ascontiguousarray(vals)}

    def problem(self, conditions: Sequence[Dirichlet], tractions: Sequence[Traction] = (), nodal_forces=None,
                body_force=None, penalty: Optional[float] = None, pressures: Sequence[Pressure] = (),
                springs: Sequence["Spring"] = ()):
        """Set the terms of the C++ problem (mechanics/problem.hpp): penalty conditions, dead loads,
        follower pressures, springs; returns (problem, reaction sets, names). The discretization
        is kept; only the terms are replaced."""
        tractions = _listed("tractions", tractions, Traction)
        for k, tr in enumerate(tractions):
            if isinstance(tr, Pressure):
                raise InputError(f"traction {k} is a Pressure (a follower load): pass it as pressures=[...]")
        pq = self.pressure_points(pressures)
        sp_terms = self._spring_points(springs)
        nodes, areas, masks, g, sets, names = self._penalty_points(conditions)
        psi = self.rk.shape_functions(self.nodeset.nodes[nodes], gradients=False).psi.tocsr()
        psi.sort_indices()
        beta = self.default_penalty() if penalty is None else v.positive("penalty", penalty)
        f = self.external_forces(tractions, nodal_forces, body_force)
        prob = self._core_problem
        prob.clear_terms()
        prob.add_penalty(_csr(psi), np.ascontiguousarray(self.nodeset.nodes[nodes]), areas, masks, g, float(beta),
                         names, [list(map(int, s_)) for s_ in sets])
        prob.add_dead_load(np.ascontiguousarray(f.ravel()))
        if pq is not None:
            prob.add_pressure((pq["indptr"], pq["indices"], pq["values"]), np.ascontiguousarray(pq["normals"]),
                              np.ascontiguousarray(pq["weights"]), np.ascontiguousarray(pq["pressure"]))
        for psi_s, pts, k in sp_terms:
            prob.add_springs(psi_s, pts, k)
        if self.volumetric:
            _core.add_volumetric_term(prob, self._volumetric_groups)
        self._problem = prob
        self._walls = self._wall_tractions(conditions, tractions, pq)
        return prob, sets, names

    def _wall_tractions(self, conditions, tractions, pq) -> _recovery.Walls:
        """Where the traction is known for the stress recovery: per boundary face point the
        components no Dirichlet condition holds there, the follower pressure (NaN under a dead
        Traction: not imposed; 0 free)."""
        fp = self._face_points
        known = np.ones((fp.shape[0], 3), dtype=bool)
        for k, bc in enumerate(conditions):
            known[np.ix_(_mask(bc.name or f"bc{k}", bc.where, fp), list(_components(bc.components)))] = False
        p = np.zeros(fp.shape[0])
        if pq is not None:
            np.add.at(p, pq["face"], pq["pressure"])
        for k, tr in enumerate(tractions):
            p[_mask(f"traction {k}", tr.where, fp)] = np.nan
        return _recovery.walls(self._face_owner, self.cells.normals[self.cells.boundary], self._face_weights,
                               known, p)

    def _spring_points(self, springs) -> list:
        out = []
        for k, spr in enumerate(_listed("springs", springs, Spring)):
            if not isinstance(spr, Spring):
                raise InputError(f"spring {k} must be a Spring(where, stiffness, components)")
            comps = _components(spr.components)
            x = self.nodeset.nodes
            nodes = np.flatnonzero(_mask(f"spring {k}", spr.where, x))
            if nodes.size == 0:
                raise InputError(f"spring {k} selects no node")
            stiff = v.nonnegative(f"spring {k} stiffness", spr.stiffness)
            kk = np.zeros((nodes.size, 3))
            kk[:, list(comps)] = stiff
            psi = self.rk.shape_functions(x[nodes], gradients=False).psi.tocsr()
            psi.sort_indices()
            out.append((_csr(psi), np.ascontiguousarray(x[nodes]), kk))
        return out

    def _per_cell(self, a):
        """A nodal array (labels, fibres, activation) at the integration cells."""
        if a is None or self.cells.node is None:
            return a
        return np.ascontiguousarray(a[self.cell_node])

    def _g_check(self):
        for g in self.gradients.grad[1:]:
            g = g.tocsr()
            if not (np.array_equal(g.indptr, self._g_indptr) and np.array_equal(g.indices, self._g_indices)):
                raise InputError("the smoothed-gradient components must share one sparsity pattern")

    # -- solve -------------------------------------------------------------------------------
    def solve(self, conditions: Sequence[Dirichlet], tractions: Sequence[Traction] = (), nodal_forces=None,
              body_force=None, options: NewtonOptions = NewtonOptions(),
              pressures: Sequence[Pressure] = (), springs: Sequence["Spring"] = (), initial=None) -> SolveResult:
        """Newton with load stepping (SPEC.md §8): loads, prescribed displacements and the
        activation ramp from 0 to full over options.load_steps. Raises SolverError before
        factorizing if the conditions leave a rigid-body mode free; a Newton failure returns
        converged=False with the last converged state and the residual history. pressures:
        follower loads (:class:`Pressure`); springs: elastic supports (:class:`Spring`).
        initial: the starting guess u (N, 3) (default zero); the result's ``u`` is the
        converged state. Convergence criteria: myoscale/mechanics/newton.hpp (SPEC.md §8 for
        full Newton; the contraction-corrected increment test for Krylov steps).

        Ctrl-C stops Newton between iterations and raises myoscale.Interrupted whose ``.result``
        is the SolveResult of the last converged load step. Two threads may call solve on one
        model: the calls run one after the other (a lock per model)."""
        if not isinstance(options, NewtonOptions):
            raise InputError(f"options must be a NewtonOptions, got {type(options).__name__}")
        if pressures and options.linear_solver in ("cholmod", "ldlt"):
            raise InputError(f"a follower pressure makes the tangent non-symmetric; linear_solver "
                             f"{options.linear_solver!r} needs a symmetric matrix: use 'auto', 'umfpack' or 'krylov'")
        u0 = None if initial is None else self._u(initial, "initial")
        if options.store_states:
            v.memory(f"{options.load_steps} stored load steps of {self.n_nodes} nodes",
                     2.0 * 8.0 * 3 * self.n_nodes * options.load_steps)
        with self._lock:
            prob, sets, names = self.problem(conditions, tractions, nodal_forces, body_force, options.penalty,
                                             pressures, springs)
            walls = self._walls
            activation = None if self.activation is None else self.activation.copy()
            d = prob.solve(options._core(self.spacing), options.progress, u0)
        S = d["step_loads"].shape[0]
        reac = np.asarray(d["reactions"]).reshape(S, len(names), 3)
        states = np.asarray(d["states"]).reshape(-1, self.n_nodes, 3)
        result = SolveResult(
            converged=bool(d["converged"]), message=d["message"], u=d["u"].reshape(self.n_nodes, 3),
            load=float(d["load"]), step_loads=d["step_loads"], step_iterations=d["step_iterations"].astype(int),
            states=states, reactions={nm: reac[:, k, :] for k, nm in enumerate(names)}, history=d["history"],
            cutbacks=int(d["cutbacks"]), linear_backend=d["linear_backend"],
            timings={k: float(d[k]) for k in ("assembly_seconds", "factorize_seconds", "solve_seconds")},
            model=self, problem=prob, activation=activation, method=d["method"],
            refactorizations=int(d["refactorizations"]), krylov_iterations=int(d["krylov_iterations"]),
            fallback_steps=int(d["fallback_steps"]), direct_fallbacks=int(d["direct_fallbacks"]),
            steps_taken=int(d["steps_taken"]), attempts=int(d["attempts"]),
            predictor_factorizations=int(d["predictor_factorizations"]), walls=walls)
        if d["interrupted"]:
            raise interrupted(f"Newton solve {d['message']}; .result holds the last converged state",
                              result=result)
        return result

    def sequence(self, conditions: Sequence[Dirichlet], times, activation, *, tractions: Sequence[Traction] = (),
                 nodal_forces=None, body_force=None, pressures: Sequence[Pressure] = (),
                 springs: Sequence["Spring"] = (), options: NewtonOptions = NewtonOptions(), initial=None,
                 initial_activation=None, initial_load: float = 1.0, store="last",
                 checkpoint: Optional["SequenceCheckpoint"] = None,
                 progress: Optional[Callable[[int, int], bool]] = None, checkpoint_every: int = 0,
                 on_checkpoint: Optional[Callable[["SequenceResult"], bool]] = None,
                 blas_threads: Optional[int] = None) -> "SequenceResult":
        """Quasi-static sequence (myoscale/mechanics/sequence.hpp; SPEC.md §11 step 6).

        times: output times (ms), strictly increasing. activation: an array (T, N) of per-node
        activations in [0, 1], or a callable t -> (N,) (or None: no activation). At each output
        time Newton solves from the previous state along α_prev -> α(t) with the loads and
        prescribed displacements at full value (initial_load < 1 ramps them in the first output
        time); a step Newton cannot take whole is halved (options.max_cutbacks times).
        options.load_steps, store_states and progress are not used here. initial: the state
        (N, 3) to start from (e.g. ``model.solve(...).u``; default zero) and initial_activation its
        activation (default zero). store: "last", "all", "none", or output indices whose states
        are kept. checkpoint: a :class:`SequenceCheckpoint` (``result.checkpoint``, or
        ``SequenceCheckpoint.read(path)``) to resume from: the resumed run solves the output
        times after it and equals the uninterrupted one bit for bit. progress(done, total) after
        every output time; returning False stops (the result then holds what was completed).
        on_checkpoint(result so far) after every output index k with (k + 1) % checkpoint_every == 0
        (k from the first output time; not after the last): its ``checkpoint`` resumes the run there
        bit for bit, and the run goes on without re-making its factor (save it and continue; returning
        False stops). blas_threads: OpenBLAS threads during the sequence (restored after it; None: the
        library's own setting; see SequenceOptions::blas_threads in sequence.hpp for when 1 pays off;
        process-wide while it runs).

        Ctrl-C raises myoscale.Interrupted whose ``.result`` is the SequenceResult so far; a bad
        activation field raises InputError with ``.result`` likewise. Memory: the model, the
        tangent and its factor, plus 24 N bytes per stored state."""
        if not isinstance(options, NewtonOptions):
            raise InputError(f"options must be a NewtonOptions, got {type(options).__name__}")
        t = v.array("times", times, ndim=1)
        if t.size == 0:
            raise InputError("times: at least one output time is needed")
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            k = int(bad[0]) + 1
            raise InputError(f"times must increase: times[{k}] = {t[k]:g} ms follows times[{k - 1}] = {t[k - 1]:g} ms")
        T = t.size
        if activation is not None and not callable(activation):
            activation = v.array("activation", activation, shape=(T, self.n_nodes))
            out = np.flatnonzero((activation < 0) | (activation > 1))
            if out.size:
                k, i = divmod(int(out[0]), self.n_nodes)
                raise InputError(f"activation[{k}, {i}] = {activation[k, i]:g} is outside [0, 1] "
                                 f"(output time {t[k]:g} ms, node {i})")
        store_mask = _store_mask(store, T)
        v.memory(f"{int(store_mask.sum())} stored sequence states of {self.n_nodes} nodes",
                 24.0 * self.n_nodes * store_mask.sum())
        u0 = None if initial is None else self._u(initial, "initial")
        a0 = None if initial_activation is None else v.array("initial_activation", initial_activation,
                                                              shape=(self.n_nodes,))
        ck = None
        if checkpoint is not None:
            if not isinstance(checkpoint, SequenceCheckpoint):
                raise InputError(f"checkpoint must be a SequenceCheckpoint (result.checkpoint or "
                                 f"SequenceCheckpoint.read(path)), got {type(checkpoint).__name__}")
            ck = checkpoint._core_dict(self.n_nodes)
        if progress is not None and not callable(progress):
            raise InputError(f"progress must be a callable (done, total) -> bool or None, got {progress!r}")
        every = v.positive_int("checkpoint_every", checkpoint_every, minimum=0)
        hook = None
        if on_checkpoint is not None:
            if not callable(on_checkpoint):
                raise InputError(f"on_checkpoint must be a callable (result so far) -> bool or None, got "
                                 f"{on_checkpoint!r}")
            if every < 1:
                raise InputError("on_checkpoint needs checkpoint_every >= 1 (output times between checkpoints)")

            def hook(d):
                return on_checkpoint(SequenceResult._from_core(d, self.n_nodes, t))
        with self._lock:
            prob, sets, names = self.problem(conditions, tractions, nodal_forces, body_force, options.penalty,
                                             pressures, springs)
            d = prob.sequence(t.tolist(), activation, options._core(self.spacing), store_mask.astype(np.uint8), u0,
                              a0, v.finite("initial_load", initial_load), ck, progress, every, hook,
                              v.threads("blas_threads", blas_threads))
        result = SequenceResult._from_core(d, self.n_nodes, t)
        if d["interrupted"]:
            raise interrupted(f"sequence {d['message']}; .result holds the completed output times", result=result)
        if d["input_error"]:
            err = InputError(d["message"])
            err.result = result
            raise err
        return result

    # -- state queries ------------------------------------------------------------------------
    def _prob(self):
        if self._problem is None:
            raise InputError("build the problem first (solve() or problem())")
        return self._problem

    def _u(self, u, name: str = "u") -> np.ndarray:
        return np.ascontiguousarray(v.array(name, u, shape=(self.n_nodes, 3)).ravel())

    def assemble(self, u, load: float = 1.0, tangent: bool = True):
        """(R (3N,), K (3N x 3N CSR) or None, f_pen (3N,)) of the last built problem at state u.

        R includes the follower pressure (and K its non-symmetric tangent) when the
        problem has pressures."""
        d = self._prob().assemble(self._u(u), v.finite("load", load), v.flag("tangent", tangent))
        K = None
        if tangent:
            k = d["K"]
            K = sp.csc_matrix((k["data"], k["indices"], k["indptr"]), shape=k["shape"]).tocsr()
        return d["R"], K, d["f_pen"]

    def projected_tangent(self, u, load: float = 1.0):
        """(K+ (3N x 3N CSR), cells) of the last built problem at state u: the tangent with every
        cell's 9x9 material tangent projected onto its positive semidefinite part (negative
        eigenvalues clamped; the Newton matrix of methods newton_krylov / modified), and the number
        of cells whose material tangent had a negative eigenvalue. Where none has, K+ equals the
        exact tangent bit for bit."""
        d = self._prob().assemble(self._u(u), v.finite("load", load), True, projected=True)
        k = d["K_spd"]
        K = sp.csc_matrix((k["data"], k["indices"], k["indptr"]), shape=k["shape"]).tocsr()
        return K, int(d["projected_cells"])

    def deformation_gradients(self, u, problem=None) -> np.ndarray:
        """F~_L (n_cells, 3, 3) at nodal coefficients u (N, 3)."""
        return (problem or self._core_problem).deformation_gradients(self._u(u)).reshape(-1, 3, 3)

    def cauchy_stress(self, u, load: float = 1.0, problem=None, activation=None) -> np.ndarray:
        """Cauchy stress (n_cells, 3, 3) at u (N, 3) with the activation load x activation
        (per node; default: the model's current field). With the volumetric treatment the mean
        stress of a cell is U'(J) of its node's whole cell (or patch), the stress the solve used.
        Per cell it oscillates in nearly incompressible solids: :meth:`nodal_stress` smooths it."""
        a = None if activation is None else v.array("activation", activation, shape=(self.n_nodes,))
        prob = problem or self._core_problem
        uu = self._u(u)
        sigma = prob.cauchy(uu, v.finite("load", load), activation=a).reshape(-1, 3, 3)
        if self.volumetric:  # the mean stress of the treatment: U'(J of the node's whole cell)
            shift = _core.volumetric_pressure_shift(prob, self._volumetric_groups, uu)
            sigma[:, [0, 1, 2], [0, 1, 2]] += shift[:, None]
        return sigma

    def nodal_stress(self, u, load: float = 1.0, problem=None, activation=None, walls: bool = True) -> np.ndarray:
        """Smoothed Cauchy stress (N, 3, 3) at the nodes: the volume-weighted mean of
        :meth:`cauchy_stress` over each node's cells, then the RK approximation of that nodal
        field evaluated at the nodes, sigma(x_I) = sum_J Psi_J(x_I) sigma_J. The RK functions
        reproduce linear fields (boundaries included), so a linear stress field is kept exactly,
        while the cell-to-cell (ring-to-ring) oscillation of nodal integration in nearly
        incompressible solids is averaged out over the support (issue 16). The stress output
        for plots and field writers (myoscale.vtk).

        walls (default True): at the boundary nodes the known part of the wall traction of the
        last built problem (:meth:`problem` / :meth:`solve`) is imposed, before and after the
        smoothing: sigma n = -p n on follower-pressure faces and 0 on free faces, in the
        components no Dirichlet condition holds there (myoscale/mechanics/_recovery.py; faces
        under a dead Traction are not imposed). Without it the one-sided smoothing at a wall is
        the largest error (thick cylinder, K = 10^4 mu, 8 x 13 nodes: sigma_rr 10 % of p off at
        the inner wall; with it 4.0 %, 1.8 % at 15 x 25 nodes). walls=False (or no problem
        built yet): the plain smoothing, exact for any linear field. Memory: 9 doubles per node
        and cell, the RK functions at the nodes (kept), and with walls the cells' F."""
        return self._nodal_stress(u, load, problem, activation, self._walls if v.flag("walls", walls) else None)

    def _nodal_stress(self, u, load, problem, activation, walls) -> np.ndarray:
        sigma = self.cauchy_stress(u, load, problem=problem, activation=activation).reshape(-1, 9)
        n = self.n_nodes
        per_node = self._per_node_mean(sigma).reshape(n, 3, 3)
        if walls is not None:
            F = self._per_node_mean(self.deformation_gradients(u, problem).reshape(-1, 9)).reshape(n, 3, 3)
            per_node = _recovery.impose(per_node, walls, F, float(load))
        if self._psi_nodes is None:
            self._psi_nodes = self.rk.shape_functions(self.nodeset.nodes, gradients=False).psi.tocsr()
        smooth = np.asarray(self._psi_nodes @ per_node.reshape(n, 9)).reshape(n, 3, 3)
        return smooth if walls is None else _recovery.impose(smooth, walls, F, float(load))

    def _per_node_mean(self, a) -> np.ndarray:
        """The volume-weighted mean over each node's cells of a per-cell array (n_cells, k)."""
        cn = self._cell_node_array()
        vol = self.cells.volumes
        out = np.zeros((self.n_nodes, a.shape[1]))
        np.add.at(out, cn, a * vol[:, None])
        return out / np.bincount(cn, weights=vol, minlength=self.n_nodes)[:, None]

    def _cell_node_array(self) -> np.ndarray:
        if self.cells.node is None:
            return np.arange(self.n_nodes, dtype=np.int64)
        return np.ascontiguousarray(self.cell_node, dtype=np.int64)
