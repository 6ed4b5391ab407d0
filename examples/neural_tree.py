"""Neural trees: grow a nerve over muscle points, excite it at the root, fire the endings (SPEC.md §1.4, §2.1, §2.2).

What it shows
    1. TREE-1: the §1.4 Y-tree (three branches of length 5, dx = 0.1, dt = 0.004,
       junction area A = 0.1) stimulated at the root with Is = -100 for 0.5:
       arrival 2.64 at the middle of the root branch, 7.17 at the junction,
       12.60 at both daughter ends; Is = -10 stays silent.
    2. TREEGEN-1: a Monte-Carlo tree (§2.2: 2-means territory splits, cone
       clipping at 60 degrees, the l/4 segment-distance test) grown over
       random "muscle" points; every point is served by exactly one ending, and
       the same seed gives the same tree.
    3. FHN on the grown tree (resampled at dx = 0.1, dt = 0.9 x its tightest
       stability bound) and the NMJ events (§2.1) at the endings the wave
       reaches. With equal radii the wave fails at some junctions (the two
       daughters load the junction), so not every ending fires.

Run it (from the repository root, after ``pip install .``, or with
``PYTHONPATH=python`` in a developer build)::

    python examples/neural_tree.py                        # writes myoscale-out/neural_tree/
    python examples/neural_tree.py --small --out /tmp/x   # fast settings (what the test runs)

Output: ``neural_tree.png`` (the grown tree coloured by arrival time),
``neural_tree_endings.png`` (V(t) at some endings with their NMJ events) and
``neural_tree.json`` (the numbers).
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from myoscale.excitation import cable_tree as ct
from myoscale.plots import trees as tree_plots

NAME = "neural_tree"


def parse(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true", help="fast settings (the test runs these)")
    p.add_argument("--seed", type=int, default=2, help="seed of the tree growth")
    return p.parse_args(argv)


def main(argv=None) -> dict:
    a = parse(argv)
    t0 = time.perf_counter()
    os.makedirs(a.out, exist_ok=True)

    # 1. TREE-1 on the Y-tree.
    y = ct.resample(ct.y_tree(), dx=0.1)
    run = ct.solve_tree(y, "S1")  # the defaults are §1.4's: dt 0.004, Is -100 for 0.5, A = 0.1
    pos = y.positions
    mid = int(np.argmin(np.hypot(pos[:, 0] - 2.5, pos[:, 1])))
    junction = int(np.argmin(np.hypot(pos[:, 0] - 5.0, pos[:, 1])))
    silent = ct.solve_tree(y, "S1", stimulus_current=-10.0)

    # 2. Grow a tree over random muscle points in a box.
    n_points, side, ell = (40, 30.0, 5.0) if a.small else (400, 60.0, 5.0)
    points = np.random.default_rng(102).uniform(0.0, side, (n_points, 3))
    grow = dict(seed=a.seed, root=(side / 2, side / 2, -0.5), direction=(0, 0, 1), segment_length=ell)
    tree = ct.grow_tree(points, **grow)
    again = ct.grow_tree(points, **grow)
    served = np.sort(np.concatenate(ct.served_points(tree)))

    # 3. Excite it at the root and read the NMJ events at the endings.
    g = ct.resample(tree, dx=0.1)
    bound = ct.stability_bound(g, "S1")
    dt = min(0.004, 0.9 * bound["dt"])
    res = ct.solve_tree(g, "S1", dt=dt, t_end=80.0, probe_nodes=g.endings, record_every=10)
    fired = np.isfinite(res.arrival[g.endings])

    fig = tree_plots.tree_arrival_figure(res, projection="3d")
    fig.savefig(os.path.join(a.out, f"{NAME}.png"), dpi=110)
    fig2 = tree_plots.ending_potentials_figure(res, endings=np.flatnonzero(fired)[:6].tolist())
    fig2.savefig(os.path.join(a.out, f"{NAME}_endings.png"), dpi=110)

    result = {
        "tree1_arrival_mid": float(run.arrival[mid]),
        "tree1_arrival_junction": float(run.arrival[junction]),
        "tree1_arrival_ends": [float(run.arrival[e]) for e in y.endings],
        "tree1_silent_at_minus_10": bool(np.all(np.isnan(silent.arrival))),
        "grown_nodes": len(tree),
        "grown_endings": int(len(tree.endings)),
        "every_point_served_once": bool(np.array_equal(served, np.arange(n_points))),
        "same_seed_same_tree": bool(np.array_equal(tree.points, again.points)),
        "grid_nodes": len(g),
        "dt": dt,
        "endings_fired": int(fired.sum()),
        "nmj_events": int(res.nmj_time.size),
        "small": bool(a.small),
    }
    with open(os.path.join(a.out, f"{NAME}.json"), "w") as fh:
        json.dump({"spec": "SPEC.md §1.4, §2.1, §2.2; TREE-1, TREEGEN-1, NMJ-1", **result}, fh, indent=2)
    print(f"TREE-1: arrival {result['tree1_arrival_mid']:.3f} (root mid), {result['tree1_arrival_junction']:.3f} "
          f"(junction), {result['tree1_arrival_ends'][0]:.3f} (ends); Is = -10 silent: {result['tree1_silent_at_minus_10']}")
    print(f"grown tree: {result['grown_nodes']} nodes, {result['grown_endings']} endings; {len(g)} grid nodes at dt = "
          f"{dt:.3g}; {result['endings_fired']} endings fired ({result['nmj_events']} NMJ events); "
          f"{time.perf_counter() - t0:.1f} s -> {a.out}")
    return result


if __name__ == "__main__":  # pragma: no cover
    main()
