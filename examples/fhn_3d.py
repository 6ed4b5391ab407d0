"""3D anisotropic FitzHugh-Nagumo by the RK Galerkin method: the 3D-1 box (SPEC.md §1.5, §12 3D-1).

What it shows
    Muscle excited in 3D with a conductivity that follows the fibres (e1 = e_y,
    D = R diag(1, 0.1, 0.1) R^T, set S3, t in ms, x in cm). On the box
    [0, 6] x [0, 14] x [0, 4.8] cm with node spacing (0.3, 0.5, 0.3) (21 x 29 x 17
    = 10,353 nodes, cubic B-spline RK shape functions, 3 x 3 x 3 Gauss points per
    cell, lumped mass), a slab stimulus |y - 12| <= 0.5 (Is = -20 for 1 ms)
    fires a plane wave that runs along the fibres at c_par = 6 cm/(t(3,2,2.4) -
    t(3,8,2.4)) (SPEC 8.15 cm/ms); a slab x <= 0.3 sends one across them at
    c_perp = 3 cm/(t(4.8,7,2.4) - t(1.8,7,2.4)) (SPEC 2.48); their ratio is about
    sqrt(D11/D22) = 3.16. The step is min(0.003 ms, 0.9 dt_c) with dt_c =
    2/(lambda_max(M^-1 c1 K) + 3 c2) from a power iteration. Stimulus trains every
    5, 10, 15 ms (t_i < 40 ms, run 60 ms) re-excite the node (3, 6, 2.4) 8, 4 and
    3 times. The IMEX option (diffusion implicit, reaction explicit) at dt = 0.004
    reproduces the arrival times within 1 % (at 0.006 the error is 1.4 %: its
    step is limited by the reaction's accuracy, not by a stability bound).

Run it (from the repository root, after ``pip install .``, or with
``PYTHONPATH=python`` in a developer build)::

    python examples/fhn_3d.py                        # writes myoscale-out/fhn_3d/
    python examples/fhn_3d.py --small --out /tmp/x   # fast settings (what the test runs)

--small replaces the box by columns 3 nodes wide across the propagation
direction (the plane front of the full box under zero flux; the test suite's
reduction) and runs one train (15 ms). The full size runs the speeds on the full
box and the trains on a 3 x 21 x 3 column (60 ms at dt = 0.003 is 20,000 steps;
on the full box that would take about an hour per train on the development
machine). Output: ``fhn_3d.png`` (arrival time on the mid planes) and
``fhn_3d.json`` (the numbers; run time in "seconds").
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from myoscale.excitation import monodomain as mono
from myoscale.plots import monodomain as mplots

NAME = "fhn_3d"
SPACING = (0.3, 0.5, 0.3)
FIBRES = (0.0, 1.0, 0.0)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true", help="fast settings (the test runs these)")
    return p.parse_args(argv)


def arrival_at(model, res, point):
    i = int(np.argmin(np.linalg.norm(model.nodes - np.asarray(point, dtype=float), axis=1)))
    return float(res.arrival[i])


def main(argv=None) -> dict:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()

    # 1. The models: the 3D-1 box (or, --small, columns around the probe lines).
    if args.small:
        along = mono.Monodomain.box((3, 29, 3), SPACING, origin=(2.7, 0.0, 2.1), fibres=FIBRES)
        across = mono.Monodomain.box((21, 3, 3), SPACING, origin=(0.0, 6.5, 2.1), fibres=FIBRES)
    else:
        along = mono.Monodomain.box((21, 29, 17), SPACING, fibres=FIBRES)
        across = along

    # 2. The bound: lambda_max by power iteration, dt = min(0.003, 0.9 dt_c).
    st = along.stability("S3")

    # 3. Along the fibres: slab |y - 12| <= 0.5, Is = -20 for 1 ms; arrival per node.
    r_par = along.run("S3", t_end=4.0, zones=mono.slab(1, 11.5, 12.5))
    t8, t2 = arrival_at(along, r_par, (3, 8, 2.4)), arrival_at(along, r_par, (3, 2, 2.4))
    c_par = 6.0 / (t2 - t8)

    # 4. Across: slab x <= 0.3.
    r_perp = across.run("S3", t_end=4.0, zones=mono.slab(0, -1.0, 0.3))
    c_perp = 3.0 / (arrival_at(across, r_perp, (4.8, 7, 2.4)) - arrival_at(across, r_perp, (1.8, 7, 2.4)))

    # 5. IMEX at dt = 0.004 (diffusion implicit, reaction explicit): the same arrival times within 1 %.
    r_imex = along.run("S3", t_end=4.0, zones=mono.slab(1, 11.5, 12.5), scheme="imex", dt=0.004)
    ok = np.isfinite(r_par.arrival) & (along.nodes[:, 1] <= 10.0)
    imex_err = float(np.max(np.abs(r_imex.arrival[ok] - r_par.arrival[ok]) / r_par.arrival[ok]))

    # 6. Trains every T_int (t_i < 40 ms, 60 ms): how often (3, 6, 2.4) fires.
    column = mono.Monodomain.box((3, 21, 3), SPACING, origin=(2.7, 4.0, 2.1), fibres=FIBRES)
    fires = {}
    for t_int in ((15.0,) if args.small else (5.0, 10.0, 15.0)):
        times = np.arange(0.0, 40.0, t_int)
        r = column.run("S3", t_end=60.0, zones=mono.slab(1, 11.5, 12.5), event_times=times,
                       event_zones=np.zeros(times.size, dtype=int))
        i = int(np.argmin(np.linalg.norm(column.nodes - np.array([3.0, 6.0, 2.4]), axis=1)))
        fires[str(t_int)] = int(r.crossings[i])

    result = {
        "nodes": along.n_nodes,
        "lambda_max": st.lambda_max,
        "dt_bound": st.dt_bound,
        "dt": st.dt,
        "c_par": c_par,
        "c_perp": c_perp,
        "ratio": c_par / c_perp,
        "imex_max_rel_arrival_error": imex_err,
        "fires": fires,
        "memory_bytes": along.memory_bytes,
        "small": bool(args.small),
    }

    # 7. Figure: the arrival-time field on the mid plane z = 2.4 (and x = 3) of the along-fibre run.
    fig = mplots.arrival_slices(along, r_par.arrival, axis=2, title="arrival time, slab |y - 12| <= 0.5")
    fig.savefig(os.path.join(args.out, NAME + ".png"), dpi=90)
    result["seconds"] = time.perf_counter() - t0
    with open(os.path.join(args.out, NAME + ".json"), "w") as fh:
        json.dump({"spec": "SPEC.md §1.5; 3D-1", **result}, fh, indent=2)
    print(f"3D-1 ({along.n_nodes} nodes): c_par = {c_par:.3f} cm/ms (SPEC 8.15), c_perp = {c_perp:.3f} (2.48), "
          f"ratio {c_par / c_perp:.2f} (3.29); dt = {st.dt:g} (bound {st.dt_bound:.3g}); fires {fires}; "
          f"IMEX max rel. error {imex_err:.2e}; {result['seconds']:.1f} s")
    return result


if __name__ == "__main__":  # pragma: no cover
    main()
