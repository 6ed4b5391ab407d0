"""The volumetric treatment of SCNI sub-cells (issue 16; myoscale/mechanics/volumetric.hpp).

mechanics_volumetric_assembly: the active muscle block of bench_mechanics (blemker_muscle,
fibres along z, alpha = 1, 5 % stretch along z, bottom fixed, top on z rollers; spacing
0.1 cm, d = 1.5), here with sub-cells (1, 1, 2), full run 22^3 = 10,648 nodes (21,296
cells), --quick 8^3. Timed in the same run (best of 3, CPU time of one thread, and wall
time with all threads): one assembly of R and K without the treatment (volumetric=False)
and with it (volumetric=True), and the projected (SPD) tangent both ways. Reported: the
ratios with / without (issue 16 goal: <= 1.3 for the assembly), the tangent nonzeros both
ways and the CHOLMOD factor nonzeros of the SPD tangent both ways (issue 16: no
change in factor size). The smoothed nodal stress (MechanicsModel.nodal_stress with the
treatment) with the wall traction imposed and without (walls=False), timed in the same run,
over one assembly with the treatment (the RK functions at the nodes are built in a warm-up
call and kept).
"""
from __future__ import annotations

import os
import time
import warnings

import numpy as np

from myoscale.mechanics.linear_solvers import LinearSolver
from myoscale.mechanics.solver import MechanicsModel, fixed, roller
from myoscale.meshfree.rk import grid_nodes

from ._common import best_time

SPACING, STRETCH, LAW = 0.1, 0.05, "blemker_muscle"


def _models(n_side: int, threads: int):
    nodes = grid_nodes((n_side,) * 3, SPACING, dilation=1.5)
    N = nodes.n_nodes
    fib = np.tile([0.0, 0.0, 1.0], (N, 1))
    top = SPACING * (n_side - 1)
    bcs = [fixed(lambda x: np.isclose(x[:, 2], 0.0)), roller(lambda x: np.isclose(x[:, 2], top), "z")]
    out = {}
    for vol in (False, True):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # volumetric=False with sub-cells warns (it locks)
            m = MechanicsModel(nodes, LAW, fibres=fib, activation=np.ones(N), threads=threads, subcells=(1, 1, 2),
                               volumetric=vol)
        m.problem(bcs)
        out[vol] = m
    u = np.zeros((N, 3))
    u[:, 2] = STRETCH * nodes.nodes[:, 2]
    return out, u


def _factor_nnz(K) -> float:
    return float(LinearSolver("cholmod").factorize(K).info.factor_nnz)


def volumetric_assembly(quick: bool) -> dict:
    n_side = 8 if quick else 22
    figures, ratios = {}, {}
    for threads, label, clock in ((1, "1thread_cpu", time.process_time), (0, "all_threads_wall", time.perf_counter)):
        models, u = _models(n_side, threads if threads else None)
        t = {}
        for vol, m in models.items():
            key = "with" if vol else "without"
            m.assemble(u, 1.0)  # warm-up (pattern, first-touch)
            t[key] = best_time(lambda: m.assemble(u, 1.0), 3, clock)
            t[key + "_spd"] = best_time(lambda: m.projected_tangent(u), 2, clock)
            figures[f"assembly_{label}_{key}_s"] = t[key]
            figures[f"spd_assembly_{label}_{key}_s"] = t[key + "_spd"]
        ratios[f"assembly_{label}_with_over_without"] = t["with"] / t["without"]
        m = models[True]
        m.nodal_stress(u)  # warm-up: the RK functions at the nodes
        for key, walls in (("walls", True), ("plain", False)):
            t["stress_" + key] = best_time(lambda: m.nodal_stress(u, walls=walls), 3, clock)
            figures[f"nodal_stress_{label}_{key}_s"] = t["stress_" + key]
        ratios[f"nodal_stress_{label}_walls_over_assembly"] = t["stress_walls"] / t["with"]
        ratios[f"nodal_stress_{label}_walls_over_plain"] = t["stress_walls"] / t["stress_plain"]
        ratios[f"spd_assembly_{label}_with_over_without"] = t["with_spd"] / t["without_spd"]
    for vol, m in models.items():
        key = "with" if vol else "without"
        figures[f"tangent_nnz_{key}"] = int(m._core_problem.tangent_nnz)
        Kp, cells = m.projected_tangent(u)
        figures[f"projected_cells_{key}"] = cells
        figures[f"cholmod_factor_nnz_{key}"] = _factor_nnz(Kp)
    ratios["tangent_nnz_with_over_without"] = figures["tangent_nnz_with"] / figures["tangent_nnz_without"]
    ratios["factor_nnz_with_over_without"] = figures["cholmod_factor_nnz_with"] / figures["cholmod_factor_nnz_without"]
    N = n_side ** 3
    return {
        "params": {"nodes": N, "cells": 2 * N, "subcells": [1, 1, 2], "law": LAW, "alpha": 1.0, "dilation": 1.5,
                   "spacing_cm": SPACING, "stretch": STRETCH},
        "figures": {**figures, "load_average_1min_at_end": os.getloadavg()[0]},
        "ratios": ratios,
        "notes": (f"{N} nodes, {2 * N} sub-cells: assembly with the volumetric treatment / without = "
                  f"{ratios['assembly_1thread_cpu_with_over_without']:.2f} (1 thread, CPU time; issue 16 goal "
                  f"<= 1.3), {ratios['assembly_all_threads_wall_with_over_without']:.2f} (all threads, wall); "
                  f"tangent nnz ratio {ratios['tangent_nnz_with_over_without']:.3f}, CHOLMOD factor nnz ratio "
                  f"{ratios['factor_nnz_with_over_without']:.3f} (the coarse rows couple the nodes of one "
                  f"node's sub-cells; on this block they add no new pairs). Smoothed nodal stress with the "
                  f"wall traction imposed: {ratios['nodal_stress_1thread_cpu_walls_over_assembly']:.2f} x one "
                  f"assembly, {ratios['nodal_stress_1thread_cpu_walls_over_plain']:.2f} x the plain smoothing "
                  f"(1 thread, CPU time)."),
    }


BENCHMARKS = {"mechanics_volumetric_assembly": volumetric_assembly}
