"""Large-deflection cantilever: the NL-3 verification problem of the RKPM/SCNI solver
(SPEC.md §8 NL-3).

What it shows
    A plane-strain Mooney-Rivlin beam (C10 = C01 = 10, K = 26.7; the named set
    "mooney_rivlin_beam") [0, 20] x [0, 0.125] x [0, 1] cm on 161 x 2 x 9 RK
    nodes (spacing 0.125, dilation d = 1.65), clamped at x = 0, u_y = 0 on both
    y faces, under a dead downward traction on the tip face x = 20 ramped in 24
    load steps to k = P L^2/(E I) = 4 (E = 120, I = 1/12 per unit width; k = 1
    is P = 0.025 N/cm). The tip point (L, y, H/2) swings down and back: at
    k = 4 it has dropped 0.75 L and moved 0.44 L towards the clamp.

    * The table u/L (tip shortening) and v/L (deflection) at k = 0.5, 1, 2, 3,
      4 against SPEC's converged finite-element reference, with % errors; SPEC
      allows 2 % on both at every k.
    * ``--subcells`` chooses the SCNI quadrature: the default (1, 1, 2) gives
      every node two smoothing cells through the thickness and meets SPEC's
      2 % everywhere (within 0.7 %); ``--subcells 1 1 1`` is one-point SCNI,
      whose constant smoothed strain per cell loses about (s/H)^2 = 1.4 % of
      the bending stiffness, so u/L ~ (v/L)^2 is 2.6 % / 2.1 % too large at
      k = 0.5 / 1 (the rest within 1.4 %).
    * ``--volumetric`` (auto, on, off): the volumetric treatment of sub-cells
      (issue 16; MechanicsModel(volumetric="auto"), the default, turns it on for
      K/mu >= 10): the dilatation J is taken from the node's whole cell, the
      isochoric part from the sub-cells. Each sub-cell would otherwise add a
      volume constraint: this beam (K/mu = 0.67) does not mind ("auto" leaves
      it off; ``--volumetric on`` gives v/L within 0.64 % of the table instead of 0.5 %),
      but a nearly incompressible one locks;
      the same geometry with C10 = C01 = 10, K = 10^4 (K/mu = 250) comes out
      9 % too stiff in deflection and 17 % in shortening with plain sub-cells,
      within 0.2 % of a Q2 finite-element solution with the treatment, and
      +1.6 % / +3.2 % with one-point SCNI (tests/python/test_mechanics_volumetric.py).
      Advice: for bending with few nodes through the thickness use sub-cells
      and keep volumetric="auto" (on for nearly incompressible laws);
      MechanicsModel warns when sub-cells run without it at K/mu > 100.

Run it (from the repository root, after ``pip install .``, or with
``PYTHONPATH=python`` in a developer build)::

    python examples/cantilever.py                        # writes myoscale-out/cantilever/
    python examples/cantilever.py --subcells 1 1 1       # one-point SCNI (misses SPEC's 2 % at small k)
    python examples/cantilever.py --small --out /tmp/x   # the first 6 of the 24 load steps, to k = 1 (what the test runs)

Output: ``cantilever.png`` (deformed beam at several loads over the reference
outline; u/L and v/L against k with SPEC's points) and ``cantilever.json``
(the numbers).
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from myoscale.mechanics import MechanicsModel, NewtonOptions, Traction, fixed, roller
from myoscale.meshfree import grid_nodes

NAME = "cantilever"

L, H, WIDTH = 20.0, 1.0, 0.125          # cm
SHAPE, SPACING, DILATION = (161, 2, 9), 0.125, 1.65
E, INERTIA = 120.0, H ** 3 / 12.0       # E = 6 (C10 + C01) N/cm^2, I per unit width cm^3
P_PER_K = E * INERTIA / L ** 2          # P = k E I / L^2 = 0.025 k (N/cm, per unit width)
K_MAX, STEPS = 4.0, 24                  # full schedule: k = 1/6, 2/6, ..., 4
SMALL_STEPS = 6                         # --small: its first 6 steps, k up to 1
TABLE_K = (0.5, 1.0, 2.0, 3.0, 4.0)     # SPEC.md §8 NL-3 reference (plane-strain FE, 400 x 20 Q2)
TABLE_U = (0.03397, 0.10805, 0.25498, 0.36097, 0.43591)
TABLE_V = (0.23595, 0.41180, 0.60500, 0.69641, 0.74759)
TOLERANCE = 0.02
SHAPES_K = (0.5, 1.0, 2.0, 3.0, 4.0)    # deformed shapes drawn
TIP = np.array([[L, 0.5 * WIDTH, 0.5 * H]])


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true",
                   help="only the first 6 of the 24 load steps, to k = 1 (the test runs this)")
    p.add_argument("--subcells", type=int, nargs=3, default=(1, 1, 2), metavar=("SX", "SY", "SZ"),
                   help="SCNI smoothing cells per node in x, y, z (default 1 1 2; 1 1 1 = one-point SCNI)")
    p.add_argument("--volumetric", choices=("auto", "on", "off"), default="auto",
                   help="volumetric treatment of the sub-cells (default auto: on for K/mu >= 10)")
    p.add_argument("--threads", type=int, default=2, help="threads for assembly (default 2)")
    return p.parse_args(argv)


def boundary_conditions():
    """Clamp at x = 0; plane strain: u_y = 0 on both y faces."""
    return [fixed(lambda x: np.isclose(x[:, 0], 0.0), "root"),
            roller(lambda x: np.isclose(x[:, 1], 0.0) | np.isclose(x[:, 1], WIDTH), "y", "plane_strain")]


def print_progress(done, total):
    print(f"  load step {done}/{total}", flush=True)
    return True


def main(argv=None) -> dict:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    subcells = tuple(int(s) for s in args.subcells)

    # 1. The discretization: 161 x 2 x 9 grid nodes, d = 1.65, box SCNI cells split into sub-cells.
    nodes = grid_nodes(SHAPE, SPACING, dilation=DILATION)
    volumetric = {"auto": "auto", "on": True, "off": False}[args.volumetric]
    model = MechanicsModel(nodes, "mooney_rivlin_beam", threads=args.threads, subcells=subcells,
                           volumetric=volumetric)

    # 2. The load: a dead traction -P/H e_z on the tip face; the load factor ramps it linearly,
    #    so --small (k_max = 1 in 6 steps) visits exactly the first 6 load factors of the full run.
    steps = SMALL_STEPS if args.small else STEPS
    k_max = K_MAX * steps / STEPS
    tip_load = Traction(lambda x: np.isclose(x[:, 0], L), (0.0, 0.0, -k_max * P_PER_K / H))

    # 3. Newton with load stepping (SPEC.md §8 tolerances), printing each converged step.
    options = NewtonOptions(load_steps=steps, threads=args.threads, progress=print_progress)
    t_solve = time.perf_counter()
    res = model.solve(boundary_conditions(), [tip_load], options=options)
    t_solve = time.perf_counter() - t_solve
    if not res.converged:
        raise RuntimeError(f"{NAME}: Newton failed: {res.message}")

    # 4. The tip point (L, y, H/2) from u^h = sum_I Psi_I u_I at every converged step.
    psi_tip = model.rk.shape_functions(TIP, gradients=False).psi
    k = k_max * np.asarray(res.step_loads)
    d_tip = np.array([(psi_tip @ u)[0] for u in res.states])
    u_over_L, v_over_L = -d_tip[:, 0] / L, -d_tip[:, 2] / L

    # 5. SPEC's table at the k the run reached, and the % errors.
    rows = []
    for kk, ur, vr in zip(TABLE_K, TABLE_U, TABLE_V):
        j = np.flatnonzero(np.isclose(k, kk, atol=1e-9))
        if j.size:
            rows.append(dict(k=kk, u_over_L=float(u_over_L[j[0]]), u_ref=ur, u_error_pct=100 * (u_over_L[j[0]] / ur - 1),
                             v_over_L=float(v_over_L[j[0]]), v_ref=vr, v_error_pct=100 * (v_over_L[j[0]] / vr - 1)))
    max_err_u = max(abs(r["u_error_pct"]) for r in rows)
    max_err_v = max(abs(r["v_error_pct"]) for r in rows)

    # 6. Deformed shapes (the y = 0 layer, u^h at the nodes) at a few load steps.
    layer = np.flatnonzero(np.isclose(nodes.nodes[:, 1], 0.0))
    x_layer = nodes.nodes[layer]
    psi_layer = model.rk.shape_functions(x_layer, gradients=False).psi
    shapes = {}
    for kk in SHAPES_K:
        j = np.flatnonzero(np.isclose(k, kk, atol=1e-9))
        if j.size:
            shapes[kk] = x_layer + psi_layer @ res.states[j[0]]

    result = {
        "n_nodes": int(nodes.n_nodes),
        "subcells": list(subcells),
        "volumetric": bool(model.volumetric),
        "load_steps": int(steps),
        "k_max": float(k_max),
        "k": k.tolist(),
        "u_over_L": u_over_L.tolist(),
        "v_over_L": v_over_L.tolist(),
        "table": rows,
        "max_error_u_pct": float(max_err_u),
        "max_error_v_pct": float(max_err_v),
        "within_spec": bool(max(max_err_u, max_err_v) <= 100 * TOLERANCE),
        "newton_iterations": res.step_iterations.tolist(),
        "cutbacks": int(res.cutbacks),
        "linear_backend": res.linear_backend,
        "solve_seconds": float(t_solve),
        "small": bool(args.small),
    }
    for r in rows:  # the table entries as top-level numbers too
        tag = f"k{r['k']:g}".replace(".", "_")
        result[f"u_over_L_{tag}"] = r["u_over_L"]
        result[f"v_over_L_{tag}"] = r["v_over_L"]

    # 7. Plot and write the numbers.
    png = os.path.join(args.out, NAME + ".png")
    _plot(png, x_layer, shapes, k, u_over_L, v_over_L, subcells)
    with open(os.path.join(args.out, NAME + ".json"), "w") as fh:
        json.dump({"spec": "SPEC.md §8 NL-3", "units": "lengths cm, stresses N/cm^2, k = P L^2/(E I)",
                   **result}, fh, indent=2)
    result["seconds"] = time.perf_counter() - t0

    sc = "one-point SCNI" if subcells == (1, 1, 1) else f"sub-cell SCNI {subcells}"
    print(f"{NAME}: {nodes.n_nodes} nodes, {sc}, {steps} load steps to k = {k_max:g} "
          f"({int(res.step_iterations.sum())} Newton iterations, {res.cutbacks} cut-backs, {t_solve:.1f} s)")
    print("     k    u/L      SPEC    err %    v/L      SPEC    err %")
    for r in rows:
        print(f"  {r['k']:4g}  {r['u_over_L']:.5f}  {r['u_ref']:.5f}  {r['u_error_pct']:+5.2f}   "
              f"{r['v_over_L']:.5f}  {r['v_ref']:.5f}  {r['v_error_pct']:+5.2f}")
    print(f"  max |error|: u/L {max_err_u:.2f} %, v/L {max_err_v:.2f} % (SPEC: {100 * TOLERANCE:g} %)"
          + ("" if result["within_spec"] else "  -- outside SPEC's tolerance"))
    print(f"  wrote {png} and {NAME}.json in {result['seconds']:.2f} s")
    return result


def _outline(xz):
    """Closed outline (bottom, tip, top, root) of a deformed layer given as (161 * 9, 2) x-z points."""
    g = xz.reshape(SHAPE[0], SHAPE[2], 2)  # grid_nodes order: x slowest, then z (one y layer)
    return np.concatenate([g[:, 0], g[-1, :], g[::-1, -1], g[0, ::-1]])


def _plot(path, x_layer, shapes, k, u_over_L, v_over_L, subcells):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw=dict(width_ratios=(1.25, 1)))
    fig.subplots_adjust(left=0.06, right=0.98, top=0.91, bottom=0.11, wspace=0.22)  # fixed layout: fast
    ref = _outline(x_layer[:, [0, 2]])
    ax1.fill(ref[:, 0], ref[:, 1], fc="0.85", ec="k", lw=0.8, label="reference beam")
    colours = plt.cm.viridis(np.linspace(0.0, 0.85, max(len(shapes), 1)))
    for (kk, xs), c in zip(shapes.items(), colours):
        o = _outline(xs[:, [0, 2]])
        ax1.fill(o[:, 0], o[:, 1], fc=c, ec=c, alpha=0.55, lw=0.8, label=f"k = {kk:g}")
        tip = xs.reshape(SHAPE[0], SHAPE[2], 3)[-1, SHAPE[2] // 2]
        ax1.plot(tip[0], tip[2], "o", color=c, ms=4)
    ax1.set_aspect("equal")
    ax1.set(xlabel="x (cm)", ylabel="z (cm)", title="Deformed beam (x + u^h at the nodes, y = 0)")
    ax1.legend(loc="lower left", fontsize=8)
    sc = "one-point SCNI" if tuple(subcells) == (1, 1, 1) else f"sub-cell SCNI {tuple(subcells)}"
    kk = np.r_[0.0, k]
    ax2.plot(kk, np.r_[0.0, v_over_L], "b-", label=f"v/L, RK ({sc})")
    ax2.plot(kk, np.r_[0.0, u_over_L], "r-", label=f"u/L, RK ({sc})")
    ax2.plot(TABLE_K, TABLE_V, "bs", mfc="none", ms=7, label="v/L, SPEC NL-3")
    ax2.plot(TABLE_K, TABLE_U, "rs", mfc="none", ms=7, label="u/L, SPEC NL-3")
    ax2.set(xlabel="k = P L^2 / (E I)", ylabel="tip displacement / L", title="Tip point (L, y, H/2)",
            xlim=(0, 1.04 * K_MAX), ylim=(0, 0.8))
    ax2.grid(alpha=0.3)
    ax2.legend(loc="lower right", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
