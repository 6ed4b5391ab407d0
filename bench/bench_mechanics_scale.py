"""Whole-muscle-scale mechanics (issue 15): the projected (SPD) Newton matrix, Newton-Krylov and
factor reuse, against the exact-tangent direct path IN THE SAME RUN.

mechanics_scale, three parts (spacing 0.1 cm, blemker_muscle, fibres along z):

* ramp: isometric active blocks (both z faces clamped), activation ramped 0 -> 1 in 10 load
  steps; n^3 nodes for n in (15, 21, 31) (29,791 nodes; --quick: 6, 8). method "newton_krylov"
  at every size; "direct" (exact tangent, "auto") at the sizes up to 21^3 (--quick: all).
  Figures N<nodes>_ramp_s, _newton_iterations, _refactorizations, _krylov_iterations,
  _peak_rss_mb (ru_maxrss of the process after that size: sizes run smallest first, so it is
  the largest so far) and the growth exponent of the ramp time in N (least squares in log-log).
* stretched: the descending-limb block (fibres stretched 50 %: the exact tangent is indefinite),
  11^3 nodes (--quick 5^3), 10 load steps: direct vs newton_krylov; iterations, cut-backs, s.
* sequence: the isometric block at 22^3 = 10,648 nodes (the 3D-1 size; --quick 6^3), activation
  rising 5 % per output time from 0.1: seconds per output time, direct vs newton_krylov.

Ratios (> 1: the new path faster): direct / newton_krylov seconds per size and part, and the
max-norm relative difference of u and of the top reaction between the two (same answer).
"""
from __future__ import annotations

import math
import os
import resource
import time

import numpy as np

from myoscale.mechanics import MechanicsModel, NewtonOptions, fixed, prescribed
from myoscale.meshfree.rk import grid_nodes

SPACING = 0.1  # cm
LAW = "blemker_muscle"


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _model(n_side: int, activation=1.0) -> MechanicsModel:
    nodes = grid_nodes((n_side,) * 3, SPACING, dilation=1.5)
    n = nodes.n_nodes
    act = None if activation is None else np.full(n, activation)
    return MechanicsModel(nodes, LAW, fibres=np.tile([0.0, 0.0, 1.0], (n, 1)), activation=act)


def _isometric(n_side: int):
    top = SPACING * (n_side - 1)
    return [fixed(lambda x: np.isclose(x[:, 2], 0.0), "base"), fixed(lambda x: np.isclose(x[:, 2], top), "top")]


def _stretched(n_side: int):
    top = SPACING * (n_side - 1)
    return [fixed(lambda x: np.isclose(x[:, 2], 0.0), "base"),
            prescribed(lambda x: np.isclose(x[:, 2], top), (0.0, 0.0, 0.5 * top), "z", "top")]


def _timed_solve(model, conds, method: str):
    t0 = time.perf_counter()
    r = model.solve(conds, options=NewtonOptions(load_steps=10, method=method, store_states=False))
    return r, time.perf_counter() - t0


def _difference(a, b) -> dict:
    du = float(np.abs(a.u - b.u).max() / max(np.abs(b.u).max(), 1e-300))
    fa, fb = a.reactions["top"][-1], b.reactions["top"][-1]
    return {"u": du, "reaction": float(np.abs(fa - fb).max() / max(np.abs(fb).max(), 1e-300))}


def _exponent(ns, ts) -> float:
    if len(ns) < 2:
        return float("nan")
    return float(np.polyfit(np.log(ns), np.log(ts), 1)[0])


def scale(quick: bool) -> dict:
    sides, direct_max = ((6, 8), 8) if quick else ((15, 21, 31), 21)
    stretched_side = 5 if quick else 11
    seq_side, n_out = (6, 4) if quick else (22, 6)
    figures, ratios, notes = {}, {}, []
    ns, ts = [], []
    for n_side in sides:
        model = _model(n_side)
        N = model.n_nodes
        conds = _isometric(n_side)
        nk, t_nk = _timed_solve(model, conds, "newton_krylov")
        if not nk.converged:
            raise RuntimeError(f"mechanics_scale: newton_krylov failed at N = {N}: {nk.message}")
        key = f"N{N}"
        figures.update({f"{key}_ramp_s": t_nk, f"{key}_newton_iterations": int(nk.step_iterations.sum()),
                        f"{key}_refactorizations": nk.refactorizations,
                        f"{key}_krylov_iterations": nk.krylov_iterations, f"{key}_peak_rss_mb": _rss_mb(),
                        f"{key}_factorize_s": nk.timings["factorize_seconds"],
                        f"{key}_assembly_s": nk.timings["assembly_seconds"],
                        f"{key}_solve_s": nk.timings["solve_seconds"]})
        ns.append(N)
        ts.append(t_nk)
        if n_side <= direct_max:
            ex, t_ex = _timed_solve(model, conds, "direct")
            figures.update({f"{key}_direct_ramp_s": t_ex, f"{key}_direct_newton_iterations":
                            int(ex.step_iterations.sum()), f"{key}_direct_backend": ex.linear_backend})
            ratios[f"{key}_direct_over_newton_krylov_s"] = t_ex / t_nk
            d = _difference(nk, ex)
            ratios[f"{key}_u_relative_difference"] = d["u"]
            ratios[f"{key}_reaction_relative_difference"] = d["reaction"]
        notes.append(f"ramp N = {N}: {t_nk:.1f} s, {int(nk.step_iterations.sum())} Newton iterations, "
                     f"{nk.refactorizations} factorizations, {nk.krylov_iterations} GMRES iterations")
    figures["ramp_time_exponent_in_N"] = _exponent(ns, ts)

    model = _model(stretched_side)
    N = model.n_nodes
    conds = _stretched(stretched_side)
    nk, t_nk = _timed_solve(model, conds, "newton_krylov")
    ex, t_ex = _timed_solve(model, conds, "direct")
    for tag, r, t in (("newton_krylov", nk, t_nk), ("direct", ex, t_ex)):
        figures.update({f"stretched_N{N}_{tag}_s": t, f"stretched_N{N}_{tag}_newton_iterations":
                        int(r.step_iterations.sum()), f"stretched_N{N}_{tag}_cutbacks": r.cutbacks,
                        f"stretched_N{N}_{tag}_converged": bool(r.converged)})
    figures[f"stretched_N{N}_refactorizations"] = nk.refactorizations
    ratios[f"stretched_N{N}_direct_over_newton_krylov_s"] = t_ex / t_nk
    if nk.converged and ex.converged:
        ratios[f"stretched_N{N}_u_relative_difference"] = _difference(nk, ex)["u"]

    model = _model(seq_side, 0.1)
    N = model.n_nodes
    conds = _isometric(seq_side)
    start = model.solve(conds, options=NewtonOptions(load_steps=4, store_states=False))
    alphas = 0.1 * 1.05 ** np.arange(1, n_out + 1)
    fields = np.repeat(alphas[:, None], N, axis=1)
    times = 0.3 * np.arange(1, n_out + 1)
    per = {}
    for method in ("newton_krylov", "direct"):
        t0 = time.perf_counter()
        seq = model.sequence(conds, times, fields, options=NewtonOptions(load_steps=1, method=method),
                             initial=start.u, initial_activation=np.full(N, 0.1), store="last")
        per[method] = (time.perf_counter() - t0) / n_out
        if not seq.completed:
            raise RuntimeError(f"mechanics_scale: the {method} sequence stopped: {seq.message}")
        figures[f"sequence_N{N}_{method}_s_per_output"] = per[method]
        figures[f"sequence_N{N}_{method}_iterations_per_output"] = float(np.mean(seq.iterations))
        if method == "newton_krylov":
            figures[f"sequence_N{N}_refactorizations_per_output"] = float(np.mean(seq.refactorizations))
    ratios[f"sequence_N{N}_direct_over_newton_krylov_s_per_output"] = per["direct"] / per["newton_krylov"]
    figures["load_average_1min_at_end"] = os.getloadavg()[0]
    return {
        "params": {"sides": list(sides), "direct_up_to": direct_max, "stretched_side": stretched_side,
                   "sequence_side": seq_side, "output_times": n_out, "law": LAW, "spacing_cm": SPACING,
                   "load_steps": 10},
        "figures": figures,
        "ratios": ratios,
        "notes": "; ".join(notes) + (". Memory: the exact and the projected tangent (2 x 72 B per coupled node "
                                     "pair) plus the Cholesky factor of the projected one."),
    }


BENCHMARKS = {"mechanics_scale": scale}
