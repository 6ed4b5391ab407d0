"""Whole-muscle-scale mechanics (issue 15): the projected (SPD) Newton matrix, Newton-Krylov and
factor reuse, against the exact-tangent direct path IN THE SAME RUN.

Spacing 0.1 cm, blemker_muscle, fibres along z, both z faces clamped, activation ramped 0 -> 1
in 10 load steps, default options (method "auto", linear_solver "auto") unless a method is named.

mechanics_scale (one process):
* ramp: isometric active blocks n^3 for n in (10, 12, 15, 21, 31) (29,791 nodes; --quick: 6, 8).
  method "newton_krylov" at every size; "direct" (exact tangent) up to 21^3 (--quick: all), so
  the direct / newton_krylov ratio per size is the evidence for NewtonOptions.method_auto_nodes.
  Figures N<nodes>_ramp_s, _newton_iterations, _refactorizations, _krylov_iterations,
  _peak_rss_mb (ru_maxrss after that size: sizes run smallest first, so it is that size's),
  _factorize_s, _assembly_s, _solve_s, and "auto"'s choice per size.
* stretched: the descending-limb block (stretched 50 % along the fibres: the exact tangent is
  indefinite at the solution), 11^3 nodes (--quick 5^3): direct vs newton_krylov ("modified"
  cannot converge there: no SPD Newton matrix does, newton.hpp).
* contrast: the Krylov -> direct rule (NewtonOptions.direct_krylov_iterations, newton.hpp): the
  block with its bottom quarter of node layers tendon under the active muscle, 11^3 (--quick 6^3),
  newton_krylov with the rule (default), without it and direct; CPU-time ratios and u vs direct.
* sequence: the isometric block at 22^3 = 10,648 nodes (the 3D-1 size; --quick 6^3), activation
  rising 5 % per output time from 0.1: seconds per output-time solve, direct vs "auto".

mechanics_scale_large (its own process, so its peak memory is its own):
* the 72,900-node block (54 x 54 x 25, the spacing of the dissertation's coarse calf; --quick
  12 x 12 x 6): the "auto" ramp, s per Newton iteration and per refactorization, peak RSS.
* growth in N: CHOLMOD's symbolic analysis (factor nonzeros, predicted bytes, flops) of the
  projected tangent at u = 0 for every size, and one numeric factorization + solve up to 31^3;
  exponents by least squares in log-log. The 294,584-node size (the fine calf model): the node
  graph of a 109 x 108 x 25 block (294,300 nodes), from the interior stencil of the measured
  tangent, analysed as a scalar matrix; nonzeros x 9 and flops x 27 for the 3 dof per node,
  calibrated against the real 3-dof analysis at the measured sizes (the ratio is reported).
* pyamg smoothed aggregation (rigid-body modes as near-null space) on the projected tangent at
  u = 0 with full activation (the ramp's first matrix) of the 21^3 block (--quick 8^3: the largest
  whose setup fits in a few minutes here) as CG's preconditioner on K+ and GMRES's on the exact
  tangent, vs the CHOLMOD factor (setup s, iterations, solve s to 1e-8), when pyamg (the bench
  extra) is installed.
The symbolic analyses run first, so the 294,584-node estimate is out before the big ramp starts;
progress lines go to stderr.

Ratios (> 1: the new path faster): direct / newton_krylov seconds per size and part, and the
max-norm relative difference of u and of the top reaction between the two (same answer).

Measured 2026-12-17 (issue 15, round 4; shared 2-core machine at load 14-17, so wall times are
~5-8x the idle ones; the symbolic figures do not depend on load):
* symbolic analysis of K+ (CHOLMOD supernodal LL^T) and one numeric factorization:
  N = 3,375 / 9,261 / 29,791 / 72,900: factor nonzeros 9.51e6 / 4.34e7 / 2.43e8 / 8.21e8,
  factor 0.10 / 0.44 / 2.40 / 7.82 GB, 1.11e10 / 9.35e10 / 1.07e12 / 5.47e12 flops; factorize
  8.8 / 38.5 / 225.3 s (load 14.5-15.5; 1.3 -> 4.7 GFlop/s, bigger supernodes). Growth exponents in
  N: factor nonzeros 1.45, factor bytes 1.42, flops 2.03, factorize time 1.49 (3 loaded sizes).
  K+ assembly at 72,900 nodes: 67 s wall / 12 s CPU (load 15.9), 7.46e7 nonzeros, 4.5 GB peak RSS
  with the model before factoring.
* stretched block, diagnosed (round 6, H15t; 10 load steps, direct, CPU s of one process, load 9-16
  on the shared 2 cores): the equilibria along the path are SADDLES from s = 0.7 on. Negative
  eigenvalues of the constrained exact tangent at the converged states, s = 0.1 ... 0.6: none;
  s = 0.7 / 0.8 / 0.9 / 1.0: 125 nodes 1 / 4 / 5 / 8 (smallest -4.0e-3 / -0.11 / -0.32 / -0.65),
  343 nodes 1 / 10 / 15 / 20 (-4.5e-3 / -0.087 / -0.26 / -0.58), 1,331 nodes 18 / 25 / 28 / 37
  (-0.025 / -0.089 / -0.23 / -0.55); K+ stays SPD. The count grows with the resolution, and so
  does the largest fibre stretch at s = 1 (1.66 / 1.72 / 1.87 at 125 / 343 / 1,331 nodes, mean
  1.50): strain softening of the active fibres past lambda_ofl = 1.4 localizes the stretch (343
  nodes, s = 0.6 -> 1.0: bottom node layer 1.11 -> 1.15, top 1.35 -> 1.66). Newton's residual
  histories: steps 1-6 converge in 4-9 full steps; the cut-backs are all at s >= 0.7 (1,331
  nodes: one at step 2, then 3 / 2 / 2 / 2 at steps 7-10), where a full 0.1 step leaves the
  basin of the saddle: |R|/F_ref stalls at 1e-3..1e-2 while |du| grows past the node spacing
  (343 nodes: to 5-50 cm), the safeguard line search halving eta to 1/16-1/64, until 25 iterations are used up;
  the halved step then converges in 6-8. 1,331 nodes, this branch (default paths bit-identical
  to main), load 5.3-5.6: "auto" (direct) 228 iterations, 10 cut-backs, 262 s wall / 139 s CPU;
  newton_krylov 210 iterations, 10 cut-backs, 211 direct steps by the rule, 254 s / 129 s CPU
  (round 5's figures again); with one thread (OMP_NUM_THREADS=1) direct takes 211 iterations and
  10 cut-backs (101 s CPU): round-off alone moves the count by 8 % on this path. No descent method converges to a saddle (newton.hpp), so the issue's
  "no cut-backs, ~20-30 iterations" is not reachable by globalizing with K+. Tried: the slope
  test on the direct steps whose K is indefinite (343 nodes 121/3 -> 100/1 iterations/cut-backs;
  1,331 nodes 211/10 -> 267/8, 151 s CPU: not adopted; newton_krylov with it 308/8, 176 s);
  line_search "slope" everywhere (343 nodes 83/1); a secant predictor (NewtonOptions.predictor
  "secant", kept as an option: 343 nodes 109/4, 125 nodes 97/4 against 54/0: not the default).
* stretched 11^3 block (1,331 nodes, 10 load steps; round 5, merged main with the Krylov -> direct
  rule, load ~2): "auto" (direct below method_auto_nodes = 4096) 228 Newton iterations, 10 cut-backs
  (504 s wall / 178 s CPU at load 15: the exact tangent is indefinite there, UMFPACK); newton_krylov
  (method_auto_nodes = 1000) 210 iterations, 10 cut-backs, 211 of them direct steps by the rule
  (83 s wall / 163 s CPU); newton_krylov with the rule off (direct_krylov_iterations = 10^5) did not
  finish in 24 CPU-min and was stopped. The issue's stretched-block goal (no cut-backs, 10x faster)
  is NOT met at 11^3 by any path: the rule should not switch to the exact tangent where that is
  indefinite (Cholesky fails), and GMRES needs a better preconditioner there.
* N = 294,300 (109 x 108 x 25, the fine calf's 294,584 nodes): estimated factor 91.8 GB
  (does not fit this 24 GB machine) and 3.3e14 flops: 69,500 s at the loaded 29,791-node rate,
  ~2.5 h at the ~36 GFlop/s an idle machine reached at 72,900 nodes (round 3: 150 s) -- the
  reference for a distributed or multigrid-preconditioned solver.
* the 72,900-node ramp (round 5, merged main d8a578d, default options, 10 load steps; the lead's
  run of this file's functions, the machine shared with five builds/test runs, load 11-17):
  converged, method "auto" -> newton_krylov, 30 Newton iterations (3 per load step), 0 cut-backs,
  ONE factorization of K+ (163 s wall), 181 GMRES iterations, assembly 214 s wall, solve (triangular
  solves + GMRES) 706 s wall; 1095 s wall, 488 s CPU of the process (all threads), peak RSS
  11.4 GB (ru_maxrss 11.69 GB from /usr/bin/time). The same script again on the idle machine
  (load 1.6-1.9, after the helpers stopped): 276 s wall (4.6 min), 490 s CPU, the same 30 Newton
  iterations / 1 factorization (82 s) / 181 GMRES iterations, assembly 50 s, solve 136 s, 9.2 s per
  Newton iteration, peak RSS 11.4 GB: both goals (<= 10 min, <= 12 GB) hold.
  Round 4 (load ~16): a standalone factorization with a SciPy copy of K+
  beside it passed 12 GB and was stopped; round 3: one factorization ~150 s at 9.4 GB, idle.
* round 5 (the Krylov -> direct rule; load 8-14 on the shared 2 cores, CPU seconds of the process):
  the 1,332-node calf phantom (examples/isometric_calf.toml, 4 load steps) newton_krylov 77.7 s CPU
  / 409 s wall, 127 GMRES iterations, 2 factorizations, every one of its 38 Newton steps direct
  (direct_fallbacks); "direct" 66.9 s CPU / 318 s wall; force 192.5481833038134 N both (round 4,
  without the rule: 303 s against 77 s). Homogeneous isometric ramps with the rule on and off: 512
  nodes 137 GMRES iterations both, u bit-identical; 3,375 nodes 148 both, u bit-identical (9.1 / 8.4 s
  CPU: the same work, the difference is the load). --quick
  contrast N216: the rule does not fire (448 GMRES iterations, no solve reaches 60), rule / no rule
  CPU 1.13 / 1.23 s, direct 1.38 s; stretched N125 u within 6.1e-7 of direct (a reused factor's
  solve passes 60 iterations and is refreshed earlier).
* pyamg smoothed aggregation (round 5, the projected tangent at u = 0, full activation; CG to 1e-8;
  load 12-14): 3,375 nodes (K+ 2.96e6 nonzeros): setup 6.7 s wall / 1.2 s CPU, 2 levels, operator
  complexity 1.009, 186 CG iterations, 51.7 s wall / 17.5 s CPU; CHOLMOD factorize 8.4 s wall / 1.0 s
  CPU, solve 0.21 s / 0.02 s. 9,261 nodes (8.73e6 nonzeros): setup 29.5 s wall / 4.4 s CPU, 2 levels,
  operator complexity 1.028, 195 CG iterations, 92.4 s wall / 40.3 s CPU; CHOLMOD factorize 19.3 s
  wall / 5.1 s CPU, solve 0.50 s / 0.07 s. The hierarchy has 2 levels only (operator complexity ~1.01-1.03: a tiny coarse
  level), so a V-cycle is little more than smoothing and the CG count grows with N; 186 CG
  iterations cost 17 x (3,375 nodes) and 8 x (9,261) the CHOLMOD factorization's CPU: no replacement for
  the factor at these sizes (default pyamg options; tuning the aggregation is left).
* round 7 (H15w; the load-step path: NewtonOptions.predictor "tangent" and load_step_control
  "adaptive", newton.hpp; figures *_new_path_* and stretched_N*_direct_tangent/_adaptive/_new_path;
  direct, OMP_NUM_THREADS=1, CPU s of one process, load 7-11 on the shared 2 cores). Stretched
  block, iterations / converged sub-steps / cut-backs / CPU s:
  125 nodes: none+fixed 54/10/0/0.65; tangent+fixed 67/11/1/0.86; none+adaptive 158/41/0/1.71;
  tangent+adaptive 120/44/0/1.54. 343 nodes: none+fixed 113/13/3/6.3; tangent+fixed 96/14/4/6.1;
  none+adaptive 228/57/0/11.3; tangent+adaptive 155/50/1/8.0.
  1,331 nodes: tangent+fixed 207/34/12/128 s (per load step 3 4 5 6 6 27 54 65 15 22);
  tangent+adaptive 211/69/1/106 s (per load step 3 5 5 6 8 11 72 52 26 23): 1 cut-back instead of
  10 for the same 211 iterations as the default path at one thread (round 6: 101 s CPU);
  none+adaptive 304/73/1/148 s (per load step 4 6 4 8 11 15 80 86 47 43), u within 3.0e-10 of
  tangent+adaptive (the same equilibrium).
  --quick (load 10-11, CPU s ratios default / new path): isometric N216 direct 1.40, newton_krylov
  1.08; N512 direct 1.59 (21 -> 12 iterations), newton_krylov 1.16; contrast N216 newton_krylov 1.02
  (38 -> 31 iterations), direct 1.26; stretched N125 direct 0.47, newton_krylov 0.55; sequence
  N216 "auto" 0.56 (a one-step path has no factor near u_k: the predictor factors K once per output
  time). So the new path is not better on every case: the defaults stay "none" / "fixed".
  Per step: the predictor saves about one iteration on each smooth step (steps 1-6: 3 instead of 4;
  its start's residual is ~5e-4 of |R(u_k; s)| on the isometric ramp); past s = 0.6 it does not keep
  Newton in the saddle's basin: from the predicted start |R|/F_ref drops to ~1e-4 and then rises
  (343 nodes, s = 0.7: 1.1e-2, 1.3e-4, 3.0e-2, 9.4e-3, 1.2 with eta 1/8: the exact tangent there is
  nearly singular, an eigenvalue crossing zero at the bifurcation onto the saddle branch). The
  contraction of Newton's increments |du_k| / |du_k-1| stays near 1 (0.9-4) even in the steps that
  converge there, so the adaptive control (Deuflhard's rule, theta target 0.25) shrinks the steps to
  0.01-0.03 and avoids most failures by taking 3-5x more of them: more iterations, not fewer. With
  the iteration-count rule alone (no contraction term; the first version) 1,331 nodes took 177
  iterations, 27 sub-steps, 10 cut-backs, 91.6 s CPU (per step 3 4 5 6 6 23 68 27 18 17), against
  211 / 10 and 101 s CPU for the default path at one thread (round 6). Same answer: 125 nodes at tol_R
  1e-12, u of tangent+fixed within 1.2e-14 and of tangent+adaptive within 4.3e-15 of the direct
  fixed-step solve (newton_krylov + new path 1.4e-10 of newton_krylov): the same equilibrium. The
  goal (no cut-backs, ~20-40 iterations, 10x faster at 11^3) is NOT met by the predictor or the step
  control; defaults stay "none" / "fixed". Isometric ramps: the adaptive control takes the same
  load steps bit for bit (no step is slow); the tangent predictor takes 2 iterations per step where
  "none" takes 3 (4^3 block, 6 steps: 12 vs 18).
* --quick: stretched N125 newton_krylov u within 8.3e-7 of the direct solve (NewtonOptions.forcing
  0.03; 2.5e-6 with the former fixed 0.1), reactions 3e-10; pyamg at 512 nodes: 130 CG iterations
  on K+ (4.1 s) vs the CHOLMOD factor (0.02 s), 483 GMRES iterations on the exact tangent.
"""
from __future__ import annotations

import os
import resource
import time

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from myoscale.mechanics import MechanicsModel, NewtonOptions, fixed, prescribed
from myoscale.mechanics.linear_solvers import LinearSolver, SolverOptions
from myoscale.meshfree.rk import grid_nodes

SPACING = 0.1  # cm
LAW = "blemker_muscle"
FINE_CALF = (109, 108, 25)  # 294,300 nodes, the nearest block to the fine model's 294,584


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _shape(n) -> tuple:
    return (n,) * 3 if np.isscalar(n) else tuple(n)


def _model(n, activation=1.0) -> MechanicsModel:
    nodes = grid_nodes(_shape(n), SPACING, dilation=1.5)
    N = nodes.n_nodes
    act = None if activation is None else np.full(N, activation)
    return MechanicsModel(nodes, LAW, fibres=np.tile([0.0, 0.0, 1.0], (N, 1)), activation=act)


def _isometric(n):
    top = SPACING * (_shape(n)[2] - 1)
    return [fixed(lambda x: np.isclose(x[:, 2], 0.0), "base"), fixed(lambda x: np.isclose(x[:, 2], top), "top")]


def _stretched(n):
    top = SPACING * (_shape(n)[2] - 1)
    return [fixed(lambda x: np.isclose(x[:, 2], 0.0), "base"),
            prescribed(lambda x: np.isclose(x[:, 2], top), (0.0, 0.0, 0.5 * top), "z", "top")]


def _contrast_model(n) -> MechanicsModel:
    """The active block with its bottom quarter of node layers tendon (Table 3-2, not activated):
    the stiffness contrast of the calf phantom (tendon/aponeurosis/fat/muscle) on a block."""
    nodes = grid_nodes(_shape(n), SPACING, dilation=1.5)
    N = nodes.n_nodes
    labels = (nodes.nodes[:, 2] < SPACING * (0.25 * (_shape(n)[2] - 1) + 0.5)).astype(np.int64)
    return MechanicsModel(nodes, {0: LAW, 1: "tendon"}, labels=labels, fibres=np.tile([0.0, 0.0, 1.0], (N, 1)),
                          activation=np.where(labels == 0, 1.0, 0.0))


def _timed_solve(model, conds, method: str, **options):
    """(result, wall s); the process CPU time (all threads) goes into result.cpu_s: on a shared,
    oversubscribed machine it is the fairer measure of the work."""
    t0, c0 = time.perf_counter(), time.process_time()
    r = model.solve(conds, options=NewtonOptions(load_steps=10, method=method, store_states=False, **options))
    r.cpu_s = time.process_time() - c0
    return r, time.perf_counter() - t0


def _difference(a, b) -> dict:
    du = float(np.abs(a.u - b.u).max() / max(np.abs(b.u).max(), 1e-300))
    fa, fb = a.reactions["top"][-1], b.reactions["top"][-1]
    return {"u": du, "reaction": float(np.abs(fa - fb).max() / max(np.abs(fb).max(), 1e-300))}


def _exponent(ns, ys) -> float:
    ok = [(n, y) for n, y in zip(ns, ys) if y > 0]
    if len(ok) < 2:
        return float("nan")
    return float(np.polyfit(np.log([n for n, _ in ok]), np.log([y for _, y in ok]), 1)[0])


#: the round-7 load-step path (newton.hpp "Predictor", "Load-step control"), run beside each default path
NEW_PATH = {"predictor": "tangent", "load_step_control": "adaptive"}


def _run_figures(key: str, r, t: float) -> dict:
    it = int(r.step_iterations.sum())
    return {f"{key}_ramp_s": t, f"{key}_ramp_cpu_s": r.cpu_s, f"{key}_newton_iterations": it, f"{key}_cutbacks": r.cutbacks,
            f"{key}_steps_taken": r.steps_taken, f"{key}_attempts": r.attempts,
            f"{key}_predictor_factorizations": r.predictor_factorizations,
            f"{key}_refactorizations": r.refactorizations, f"{key}_krylov_iterations": r.krylov_iterations,
            f"{key}_fallback_steps": r.fallback_steps, f"{key}_direct_fallbacks": r.direct_fallbacks,
            f"{key}_method": r.method,
            f"{key}_factorize_s": r.timings["factorize_seconds"], f"{key}_assembly_s": r.timings["assembly_seconds"],
            f"{key}_solve_s": r.timings["solve_seconds"], f"{key}_s_per_newton_iteration": t / max(it, 1),
            f"{key}_s_per_refactorization": r.timings["factorize_seconds"] / max(r.refactorizations, 1)}


def _measured_ramp(n_side, method: str, bench: str):
    """Model, conditions and a timed ramp of one size: (model, conds, result, seconds, figures)."""
    model = _model(n_side)
    conds = _isometric(n_side)
    r, t = _timed_solve(model, conds, method)
    if not r.converged:
        raise RuntimeError(f"{bench}: {method} failed at N = {model.n_nodes}: {r.message}")
    key = f"N{model.n_nodes}"
    return model, conds, r, t, {**_run_figures(key, r, t), f"{key}_peak_rss_mb": _rss_mb()}


def scale(quick: bool) -> dict:
    sides, direct_max = ((6, 8), 8) if quick else ((10, 12, 15, 21, 31), 21)
    stretched_side = 5 if quick else 11
    contrast_side = 6 if quick else 11
    seq_side, n_out = (6, 4) if quick else (22, 6)
    figures, ratios, notes = {"load_average_1min_at_start": os.getloadavg()[0]}, {}, []
    ns, ts = [], []
    for n_side in sides:
        model, conds, nk, t_nk, measured_figures = _measured_ramp(n_side, "newton_krylov", "mechanics_scale")
        N = model.n_nodes
        key = f"N{N}"
        figures.update(measured_figures)
        figures[f"{key}_auto_method"] = "newton_krylov" if N >= NewtonOptions().method_auto_nodes else "direct"
        ns.append(N)
        ts.append(t_nk)
        if n_side <= direct_max:
            ex, t_ex = _timed_solve(model, conds, "direct")
            figures.update({f"{key}_direct_ramp_s": t_ex, f"{key}_direct_ramp_cpu_s": ex.cpu_s,
                            f"{key}_direct_newton_iterations":
                            int(ex.step_iterations.sum()), f"{key}_direct_backend": ex.linear_backend})
            ratios[f"{key}_direct_over_newton_krylov_s"] = t_ex / t_nk
            ratios[f"{key}_direct_over_newton_krylov_cpu_s"] = ex.cpu_s / nk.cpu_s
            d = _difference(nk, ex)
            ratios[f"{key}_u_relative_difference"] = d["u"]
            ratios[f"{key}_reaction_relative_difference"] = d["reaction"]
            for method, base in (("direct", ex), ("newton_krylov", nk)):  # the round-7 path beside each
                r, t = _timed_solve(model, conds, method, **NEW_PATH)
                figures.update(_run_figures(f"{key}_{method}_new_path", r, t))
                ratios[f"{key}_{method}_over_new_path_cpu_s"] = base.cpu_s / r.cpu_s
                ratios[f"{key}_{method}_new_path_u_relative_difference"] = _difference(r, ex)["u"]
        notes.append(f"ramp N = {N}: {t_nk:.1f} s, {int(nk.step_iterations.sum())} Newton iterations, "
                     f"{nk.refactorizations} factorizations, {nk.krylov_iterations} GMRES iterations")
    figures["ramp_time_exponent_in_N"] = _exponent(ns, ts)

    model = _model(stretched_side)
    N = model.n_nodes
    conds = _stretched(stretched_side)
    runs = {m: _timed_solve(model, conds, m) for m in ("newton_krylov", "direct")}
    # the round-7 predictor and step control (newton.hpp), alone and together, on the exact-tangent path
    variants = {"tangent": {"predictor": "tangent"}, "adaptive": {"load_step_control": "adaptive"},
                "new_path": NEW_PATH}
    runs.update({f"direct_{tag}": _timed_solve(model, conds, "direct", **kw) for tag, kw in variants.items()})
    runs["newton_krylov_new_path"] = _timed_solve(model, conds, "newton_krylov", **NEW_PATH)
    for tag, (r, t) in runs.items():
        figures.update({f"stretched_N{N}_{tag}_s": t, f"stretched_N{N}_{tag}_cpu_s": r.cpu_s,
                        f"stretched_N{N}_{tag}_newton_iterations":
                        int(r.step_iterations.sum()), f"stretched_N{N}_{tag}_cutbacks": r.cutbacks,
                        f"stretched_N{N}_{tag}_converged": bool(r.converged),
                        f"stretched_N{N}_{tag}_refactorizations": r.refactorizations,
                        f"stretched_N{N}_{tag}_fallback_steps": r.fallback_steps,
                        f"stretched_N{N}_{tag}_direct_fallbacks": r.direct_fallbacks,
                        f"stretched_N{N}_{tag}_steps_taken": r.steps_taken,
                        f"stretched_N{N}_{tag}_attempts": r.attempts,
                        f"stretched_N{N}_{tag}_step_iterations": r.step_iterations.tolist(),
                        f"stretched_N{N}_{tag}_load": os.getloadavg()[0]})
    (nk, t_nk), (ex, t_ex) = runs["newton_krylov"], runs["direct"]
    ratios[f"stretched_N{N}_direct_over_newton_krylov_s"] = t_ex / t_nk
    ratios[f"stretched_N{N}_direct_over_newton_krylov_cpu_s"] = ex.cpu_s / nk.cpu_s
    if nk.converged and ex.converged:
        ratios[f"stretched_N{N}_newton_krylov_u_relative_difference"] = _difference(nk, ex)["u"]
    for tag, (r, t) in runs.items():
        if tag.endswith(tuple(variants)):
            base = runs["newton_krylov" if tag.startswith("newton_krylov") else "direct"][0]
            ratios[f"stretched_N{N}_{tag}_speedup_cpu_s"] = base.cpu_s / r.cpu_s
            if r.converged and ex.converged:  # the same equilibrium (or another branch: say so)
                ratios[f"stretched_N{N}_{tag}_u_relative_difference"] = _difference(r, ex)["u"]
    if ex.converged:  # the equilibrium is a saddle (newton.hpp, "The descending limb"): K's inertia there
        _, K, _ = model.assemble(ex.u, 1.0)
        w = np.linalg.eigvalsh(K.toarray())
        figures[f"stretched_N{N}_negative_eigenvalues"] = int((w < 0).sum())
        figures[f"stretched_N{N}_smallest_eigenvalue"] = float(w[0])

    # the Krylov -> direct rule (newton.hpp) where the fresh factor preconditions poorly: newton_krylov
    # with the rule (default), without it (direct_krylov_iterations = the GMRES limit) and direct
    model = _contrast_model(contrast_side)
    N = model.n_nodes
    conds = _isometric(contrast_side)
    off = SolverOptions().max_iterations
    runs = {"rule": _timed_solve(model, conds, "newton_krylov"),
            "no_rule": _timed_solve(model, conds, "newton_krylov", direct_krylov_iterations=off),
            "direct": _timed_solve(model, conds, "direct"),
            "new_path": _timed_solve(model, conds, "newton_krylov", **NEW_PATH),
            "direct_new_path": _timed_solve(model, conds, "direct", **NEW_PATH)}
    for tag, (r, t) in runs.items():
        if not r.converged:
            raise RuntimeError(f"mechanics_scale: contrast {tag} failed at N = {N}: {r.message}")
        figures.update({f"contrast_N{N}_{k}": v for k, v in _run_figures(tag, r, t).items()})
    for tag in ("no_rule", "direct", "new_path"):
        ratios[f"contrast_N{N}_{tag}_over_rule_cpu_s"] = runs[tag][0].cpu_s / runs["rule"][0].cpu_s
    ratios[f"contrast_N{N}_direct_over_direct_new_path_cpu_s"] = runs["direct"][0].cpu_s / runs["direct_new_path"][0].cpu_s
    ratios[f"contrast_N{N}_rule_u_relative_difference"] = _difference(runs["rule"][0], runs["direct"][0])["u"]

    model = _model(seq_side, 0.1)
    N = model.n_nodes
    conds = _isometric(seq_side)
    start = model.solve(conds, options=NewtonOptions(load_steps=4, store_states=False))
    alphas = 0.1 * 1.05 ** np.arange(1, n_out + 1)
    fields = np.repeat(alphas[:, None], N, axis=1)
    times = 0.3 * np.arange(1, n_out + 1)
    per, last = {}, {}
    for method in ("auto", "direct", "auto_new_path"):
        kw = {"method": "auto", **NEW_PATH} if method == "auto_new_path" else {"method": method}
        t0, c0 = time.perf_counter(), time.process_time()
        seq = model.sequence(conds, times, fields, options=NewtonOptions(load_steps=1, **kw),
                             initial=start.u, initial_activation=np.full(N, 0.1), store="last")
        per[method] = (time.perf_counter() - t0) / n_out
        figures[f"sequence_N{N}_{method}_cpu_s_per_output"] = (time.process_time() - c0) / n_out
        if not seq.completed:
            raise RuntimeError(f"mechanics_scale: the {method} sequence stopped: {seq.message}")
        last[method] = seq
        figures[f"sequence_N{N}_{method}_s_per_output"] = per[method]
        figures[f"sequence_N{N}_{method}_iterations_per_output"] = float(np.mean(seq.iterations))
        figures[f"sequence_N{N}_{method}_refactorizations_per_output"] = float(np.mean(seq.refactorizations))
    ratios[f"sequence_N{N}_direct_over_auto_s_per_output"] = per["direct"] / per["auto"]
    ratios[f"sequence_N{N}_auto_over_new_path_cpu_s_per_output"] = (figures[f"sequence_N{N}_auto_cpu_s_per_output"] /
                                                                 figures[f"sequence_N{N}_auto_new_path_cpu_s_per_output"])
    ra, rd = last["auto"].reactions["top"][-1], last["direct"].reactions["top"][-1]
    ratios[f"sequence_N{N}_reaction_relative_difference"] = float(np.abs(ra - rd).max() / np.abs(rd).max())
    figures["load_average_1min_at_end"] = os.getloadavg()[0]
    return {
        "params": {"sides": list(sides), "direct_up_to": direct_max, "stretched_side": stretched_side,
                   "sequence_side": seq_side, "output_times": n_out, "law": LAW, "spacing_cm": SPACING,
                   "load_steps": 10, "method_auto_nodes": NewtonOptions().method_auto_nodes},
        "figures": figures,
        "ratios": ratios,
        "notes": "; ".join(notes) + (". Memory: the exact tangent, the projected one while it is assembled "
                                     "(2 x 72 B per coupled node pair) and the Cholesky factor of the projected one."),
    }


# -- mechanics_scale_large ------------------------------------------------------------------------

def _analysis(K) -> dict:
    """CHOLMOD's symbolic analysis of K (supernodal LL^T): predicted factor nonzeros, bytes, flops."""
    s = LinearSolver("cholmod", SolverOptions(symmetry="symmetric")).analyze(K)
    i = s.info
    return {"factor_nnz": float(i.factor_nnz), "factor_bytes": float(i.factor_memory_bytes),
            "flops": float(i.factor_flops), "analyze_s": float(i.analyze_seconds)}


def _node_graph(K) -> sps.csr_matrix:
    """The scalar node graph of K (3 dof per node) for a grid of `shape` nodes, x fastest."""
    n = K.shape[0] // 3
    C = K.tocoo()
    G = sps.csr_matrix((np.ones(C.nnz), (C.row // 3, C.col // 3)), shape=(n, n))
    G.data[:] = 1.0
    return G


def _stencil(G, shape) -> np.ndarray:
    """Grid offsets (di, dj, dk) coupled to the most central node of G."""
    nx, ny, nz = shape
    c = (nx // 2) + nx * ((ny // 2) + ny * (nz // 2))
    cols = G.indices[G.indptr[c]:G.indptr[c + 1]]
    ijk = np.stack([cols % nx, (cols // nx) % ny, cols // (nx * ny)], axis=1)
    return ijk - np.array([nx // 2, ny // 2, nz // 2])


def _graph_from_stencil(shape, offsets) -> sps.csr_matrix:
    """Scalar SPD matrix (diagonally dominant) with the pattern of `offsets` on a grid of `shape`."""
    nx, ny, nz = shape
    idx = np.arange(nx * ny * nz)
    i, j, k = idx % nx, (idx // nx) % ny, idx // (nx * ny)
    rows, cols = [], []
    for di, dj, dk in offsets:
        ok = (i + di >= 0) & (i + di < nx) & (j + dj >= 0) & (j + dj < ny) & (k + dk >= 0) & (k + dk < nz)
        r = idx[ok]
        rows.append(r)
        cols.append(r + di + nx * (dj + ny * dk))
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    A = sps.csr_matrix((-np.ones(rows.size), (rows, cols)), shape=(idx.size, idx.size))
    return A + sps.identity(idx.size, format="csr") * (2.0 * len(offsets))


def _rigid_modes(model) -> np.ndarray:
    x = model.nodeset.nodes
    N = x.shape[0]
    B = np.zeros((3 * N, 6))
    for d in range(3):
        B[d::3, d] = 1.0
    c = x - x.mean(axis=0)
    B[0::3, 3], B[1::3, 3] = -c[:, 1], c[:, 0]
    B[1::3, 4], B[2::3, 4] = -c[:, 2], c[:, 1]
    B[0::3, 5], B[2::3, 5] = c[:, 2], -c[:, 0]
    return B


def _pyamg(model, u) -> dict:
    try:
        import pyamg
    except ImportError:
        return {"pyamg": "not installed (pip install 'myoscale[bench]')"}
    _, K, _ = model.assemble(u, 1.0)
    Kp, _ = model.projected_tangent(u, 1.0)
    b = -model.assemble(np.zeros_like(u), 1.0, tangent=False)[0]  # the ramp's first right-hand side
    b = b if np.abs(b).max() > 0 else np.ones(K.shape[0])
    out = {}
    t0 = time.perf_counter()
    ml = pyamg.smoothed_aggregation_solver(Kp.tocsr(), B=_rigid_modes(model), symmetry="symmetric",
                                           max_coarse=500)
    out["pyamg_setup_s"] = time.perf_counter() - t0
    out["pyamg_levels"] = len(ml.levels)
    out["pyamg_operator_complexity"] = float(ml.operator_complexity())
    M = ml.aspreconditioner(cycle="V")
    for tag, A in (("projected_cg", Kp), ("exact_gmres", K)):
        count = [0]

        def cb(_):
            count[0] += 1
        t0 = time.perf_counter()
        if tag == "projected_cg":
            x, info = spla.cg(A, b, rtol=1e-8, maxiter=2000, M=M, callback=cb)
        else:
            x, info = spla.gmres(A, b, rtol=1e-8, restart=50, maxiter=40, M=M, callback=cb,
                                 callback_type="pr_norm")
        out[f"pyamg_{tag}_s"] = time.perf_counter() - t0
        out[f"pyamg_{tag}_iterations"] = count[0]
        out[f"pyamg_{tag}_relative_residual"] = float(np.linalg.norm(b - A @ x) / np.linalg.norm(b))
        out[f"pyamg_{tag}_converged"] = info == 0
    s = LinearSolver("cholmod", SolverOptions(symmetry="symmetric"))
    t0 = time.perf_counter()
    s.factorize(Kp)
    out["cholmod_factorize_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    s.solve(b)
    out["cholmod_solve_s"] = time.perf_counter() - t0
    return out


def _say(msg: str) -> None:
    """Progress on stderr (the JSON goes to stdout): the long run shows where it is."""
    import sys
    print(f"[mechanics_scale_large {time.strftime('%H:%M:%S')} load {os.getloadavg()[0]:.1f}] {msg}",
          file=sys.stderr, flush=True)


def scale_large(quick: bool) -> dict:
    big = (12, 12, 6) if quick else (54, 54, 25)
    measured = (6, 8, 10) if quick else (15, 21, 31)
    amg_side = 8 if quick else 21  # pyamg: the largest size whose setup fits in a few minutes here
    fine = (24, 24, 10) if quick else FINE_CALF
    figures, ratios = {"load_average_1min_at_start": os.getloadavg()[0]}, {}
    model = _model(big)
    conds = _isometric(big)
    N = model.n_nodes

    # growth in N first (symbolic analysis at every size, factor + solve up to the measured sizes):
    # the 294,584-node estimate does not wait for the big ramp
    ns, rows = [], []
    calib = []
    for shape in [_shape(n) for n in measured] + [big]:
        m = model if shape == big else _model(shape)
        m.problem(_isometric(shape))  # the terms, without a solve
        Kp, _ = m.projected_tangent(np.zeros((m.n_nodes, 3)), 1.0)
        a = _analysis(Kp)
        G = _node_graph(Kp)
        g = _analysis(_graph_from_stencil(shape, _stencil(G, shape)))
        calib.append((a["factor_nnz"] / g["factor_nnz"], a["flops"] / g["flops"]))
        if shape != big:
            s = LinearSolver("cholmod", SolverOptions(symmetry="symmetric"))
            t0 = time.perf_counter()
            s.factorize(Kp)
            a["factorize_s"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            s.solve(np.ones(Kp.shape[0]))
            a["solve_s"] = time.perf_counter() - t0
            del s
        else:
            offsets = _stencil(G, shape)
            a["factorize_s"] = a["solve_s"] = float("nan")  # from the ramp below
        ns.append(m.n_nodes)
        rows.append(a)
        key = f"N{m.n_nodes}"
        figures.update({f"{key}_{k}": v for k, v in a.items()})
        _say(f"{key}: factor nnz {a['factor_nnz']:.3g}, {a['factor_bytes'] / 1e9:.2f} GB, {a['flops']:.3g} flops, "
             f"factorize {a['factorize_s']:.1f} s")
        del Kp, G
    nnz_ratio = float(np.mean([c[0] for c in calib]))
    flop_ratio = float(np.mean([c[1] for c in calib]))
    ratios["dof_block_over_node_graph_factor_nnz"] = nnz_ratio
    ratios["dof_block_over_node_graph_flops"] = flop_ratio
    g = _analysis(_graph_from_stencil(fine, offsets))
    Nf = int(np.prod(fine))
    rate = rows[-2]["flops"] / rows[-2]["factorize_s"]  # flop/s of the largest measured K+ factorization
    figures.update({f"N{Nf}_estimated_factor_nnz": g["factor_nnz"] * nnz_ratio,
                    f"N{Nf}_estimated_factor_gb": g["factor_nnz"] * nnz_ratio * 8.0 / 1e9,
                    f"N{Nf}_estimated_flops": g["flops"] * flop_ratio,
                    f"N{Nf}_estimated_factorize_s": g["flops"] * flop_ratio / rate,
                    f"N{Nf}_node_graph_analyze_s": g["analyze_s"]})
    _say(f"N{Nf} estimate: factor {g['factor_nnz'] * nnz_ratio * 8.0 / 1e9:.1f} GB, factorize "
         f"{g['flops'] * flop_ratio / rate:.0f} s at the measured flop rate")

    # the big ramp with default options
    _say(f"N{N} ramp starts")
    r, t = _timed_solve(model, conds, "auto")
    if not r.converged:
        raise RuntimeError(f"mechanics_scale_large: the ramp failed at N = {N}: {r.message}")
    figures.update({**_run_figures(f"N{N}", r, t), f"N{N}_peak_rss_mb": _rss_mb()})
    rows[-1]["factorize_s"] = figures[f"N{N}_s_per_refactorization"]
    figures[f"N{N}_factorize_s"] = rows[-1]["factorize_s"]
    _say(f"N{N} ramp: {t:.0f} s, {int(r.step_iterations.sum())} Newton iterations, {r.refactorizations} "
         f"factorizations, peak RSS {_rss_mb():.0f} MB")
    for what in ("factor_nnz", "factor_bytes", "flops", "factorize_s", "solve_s"):
        ys = [a[what] for a in rows]
        figures[f"{what}_exponent_in_N"] = _exponent([n for n, y in zip(ns, ys) if np.isfinite(y)],
                                                     [y for y in ys if np.isfinite(y)])
    del r

    # pyamg smoothed aggregation on K+ (at u = 0, full activation: the ramp's first matrix)
    m = _model(amg_side)
    m.problem(_isometric(amg_side))
    figures.update({f"N{m.n_nodes}_{k}": v for k, v in _pyamg(m, np.zeros((m.n_nodes, 3))).items()})
    _say(f"pyamg at N{m.n_nodes} done")
    figures["load_average_1min_at_end"] = os.getloadavg()[0]
    return {
        "params": {"block": list(big), "measured": list(measured), "fine_calf_block": list(fine), "law": LAW,
                   "spacing_cm": SPACING, "load_steps": 10, "pyamg_side": amg_side},
        "figures": figures,
        "ratios": ratios,
        "notes": (f"N{Nf}: estimated from the scalar node graph's symbolic analysis (x the 3-dof calibration "
                  "ratios measured at the smaller sizes; the factorize time at the flop rate of the "
                  f"N{ns[-2]} factorization). pyamg: smoothed aggregation on K+ at u = 0 (full activation) "
                  f"of the {amg_side}^3 block."),
    }


BENCHMARKS = {"mechanics_scale": scale, "mechanics_scale_large": scale_large}
