"""Neural trees (SPEC.md §1.4, §2.2): Monte-Carlo growth time against the number
of targets, and FHN on a tree of ~1e5 nodes in node-steps/s against the cable
kernel (fhn_ftcs_advance, same node count, same run).

Growth: uniform targets in a box whose side grows with n^(1/3) (constant
density, spacing ~0.46 l), l = 1, seed 0; time per target and the ratio of the
largest to the smallest size's time per target (1 = linear scaling).
Tree FHN: a grown tree resampled at dx = 0.1 (all branch spacings h in
[dx/1.5, 1.5 dx]); W active; dt = 0.9 x the tree's tightest bound; the cable
runs the same number of nodes at dx = 0.1, dt = 0.004.
"""
from __future__ import annotations

import time

import numpy as np

from myoscale import _core
from myoscale.excitation import cable_tree as ct
from myoscale.excitation import fitzhugh_nagumo as fhn

from ._common import best_time


def _targets(n: int) -> np.ndarray:
    side = 0.46 * n ** (1.0 / 3.0)
    return np.random.default_rng(1).uniform(0.0, side, (n, 3)), side


def growth(quick: bool) -> dict:
    sizes = [1_000, 3_000] if quick else [1_000, 10_000, 100_000]
    rows = []
    for n in sizes:
        P, side = _targets(n)
        t0 = time.perf_counter()
        tree = ct.grow_tree(P, seed=0, root=(side / 2, side / 2, -1.0), direction=(0, 0, 1), segment_length=1.0)
        dt = time.perf_counter() - t0
        rows.append({"targets": n, "seconds": dt, "nodes": len(tree), "us_per_target": 1e6 * dt / n})
    return {
        "figures": {"sizes": rows},
        "ratios": {"per_target_time_largest_over_smallest": rows[-1]["us_per_target"] / rows[0]["us_per_target"]},
        "notes": ("SPEC §2.2 growth in C++ (PCG64 port, hash-grid distance test), uniform targets at constant density; "
                  "ratio 1 = linear in the targets. Growth from the root reaches at most depth x l, so the deep "
                  "levels crowd near the root and the distance test rejects often: superlinear but seconds at 1e5."),
    }


def tree_fhn(quick: bool) -> dict:
    n_targets = 600 if quick else 12_000
    steps = 20 if quick else 50
    P, side = _targets(n_targets)
    tree = ct.grow_tree(P, seed=0, root=(side / 2, side / 2, -1.0), direction=(0, 0, 1), segment_length=1.0)
    g = ct.resample(tree, 0.1)
    p = fhn.parameter_set("S1")
    bound = ct.stability_bound(g, p)
    dt = 0.9 * bound["dt"]
    m = len(g)
    v = np.full(m, 1.2)
    w = np.full(m, -0.625)
    v[: m // 5] = -2.0
    vc, wc = v.copy(), w.copy()
    sv, sw = np.empty_like(vc), np.empty_like(vc)
    _core.tree_fhn_advance(p, g, dt, 0.1, v, w, 2)
    _core.fhn_ftcs_advance(p, 0.004, 0.1, vc, wc, 2, None, sv, sw)
    t_tree = t_cable = float("inf")
    for _ in range(3):  # interleaved, best of 3 each (shared machine)
        t_tree = min(t_tree, best_time(lambda: _core.tree_fhn_advance(p, g, dt, 0.1, v, w, steps), 1))
        t_cable = min(t_cable, best_time(lambda: _core.fhn_ftcs_advance(p, 0.004, 0.1, vc, wc, steps, None, sv, sw), 1))
    tree_rate, cable_rate = m * steps / t_tree, m * steps / t_cable
    # the full run (detectors for arrival and NMJ at every step) on the same tree
    t0 = time.perf_counter()
    ct.solve_tree(g, p, dt=dt, t_end=steps * dt)
    t_solve = time.perf_counter() - t0
    return {
        "figures": {
            "grid_nodes": m,
            "branches": len(g.branches["h"]),
            "mean_branch_intervals": float(np.mean(g.branches["n_intervals"])),
            "dt": dt,
            "tree_node_steps_per_s": tree_rate,
            "cable_node_steps_per_s": cable_rate,
            "solve_tree_node_steps_per_s": m * steps / t_solve,
            "steps": steps,
        },
        "ratios": {"tree_over_cable": tree_rate / cable_rate,
                   "solve_tree_over_cable": (m * steps / t_solve) / cable_rate},
        "notes": ("FHN FTCS, W active, S1: tree kernel (per-branch cable kernel + junction/free-end updates + ghost "
                  "copies) vs the fused cable kernel on the same node count, same run; solve_tree adds the arrival "
                  "detector over all nodes and the NMJ detector at the endings every step."),
    }


BENCHMARKS = {"tree_growth": growth, "tree_fhn": tree_fhn}


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys

    quick = "--quick" in sys.argv
    print(json.dumps({"tree_growth": growth(quick), "tree_fhn": tree_fhn(quick)}, indent=1))
