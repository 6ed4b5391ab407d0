"""RVE homogenisation (issue #20, SPEC.md §10).

rve_homogenization: the honeycomb RVE (§9.4, medium walls) of 64 x 64 x 8 grid nodes
(--quick: 16 x 16 x 4) of §6.3: CT eq 6.7 + passive muscle (K = 500), at the F0 of eq 6.10. The stress
P̄ costs one Newton solve of the affine problem (from u = 0, 2 load steps) plus the averages;
the tangent A^h costs one assembly of K_T and G, ONE factorization and nine solves (the nine
chi problems of eqs 6.5-6.6). Goal: tangent / stress <= 1.5 (the factor is reused for the nine
right-hand sides). Peak RSS and bytes per node are listed (the docstring estimate of
myoscale.rve is BYTES_PER_NODE).

rve_sweep: 27 compression cases (eq 6.11: 3 wall classes x 3 honeycomb seeds x 3 stretch
steps) on 9 x 9 x 3 nodes (--quick: 4 cases on 5 x 5 x 3) on a local Dask cluster of 2 workers
(one thread each; cluster start-up included) against the same cases serially in the same run;
the results must agree within 1e-12 relative.
"""
from __future__ import annotations

import time

import numpy as np

from myoscale import rve
from myoscale.studies import rve as studies

from .bench_meshfree import _Clock, _rss_mb


def rve_homogenization(quick: bool) -> dict:
    n, layers = (16, 4) if quick else (64, 8)
    rss0 = _rss_mb()
    with _Clock() as t_build:
        r = rve.RVE.honeycomb(n, layers, "medium", ct="ct_eq67", fibre="muscle_matrix_sec6_3", tol_R=1e-10)
    res = r.response(rve.F0_TEST)
    rss = _rss_mb()
    stress, tangent = res.stress_seconds, res.tangent_seconds
    return {"figures": {"nodes": r.n_nodes, "ct_fraction": r.ct_fraction, "build_wall_s": t_build.wall,
                        "stress_wall_s": stress, "newton_wall_s": res.seconds["newton"],
                        "newton_iterations": res.newton_iterations, "tangent_wall_s": tangent,
                        **{f"tangent_{k}_s": res.seconds[k] for k in ("tangent_assembly", "factorize", "solves")},
                        "linear_backend": res.linear_backend, "peak_rss_mb": rss, "rss_mb_before": rss0,
                        "rss_bytes_per_node": (rss - rss0) * 1024 ** 2 / r.n_nodes,
                        "estimate_bytes_per_node": rve.BYTES_PER_NODE, "goal_tangent_vs_stress": 1.5},
            "ratios": {"tangent_vs_stress_wall": tangent / stress},
            "notes": "honeycomb RVE at F0 of eq 6.10; stress = Newton solve (2 load steps from 0) + averages; "
                     "tangent = K_T and G assembly + one factorization + nine solves; all threads"}


def rve_sweep(quick: bool) -> dict:
    n, layers = (5, 3) if quick else (9, 3)
    walls, seeds, steps = (("thin", "thick"), (0, 1), (0.1,)) if quick else \
        (("thin", "medium", "thick"), (0, 1, 2), (0.05, 0.1, 0.15))
    cases = {f"{w}_s{s}_d{int(d * 100)}": {"n": n, "n_layers": layers, "walls": w, "seed": s, "stretch_min": 0.85,
                                          "stretch_step": d}
             for w in walls for s in seeds for d in steps}
    t0 = time.perf_counter()
    serial = studies.sweep("compression", cases, scheduler="serial")
    t_serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    parallel = studies.sweep("compression", cases, workers=2)
    t_dask = time.perf_counter() - t0
    diff = max(float(np.max(np.abs(np.array(parallel[k]["stress"]) - np.array(serial[k]["stress"])))
                     / np.max(np.abs(serial[k]["stress"]))) for k in cases)
    if diff > 1e-12:
        raise AssertionError(f"Dask sweep differs from the serial one by {diff:.3g} (relative)")
    return {"figures": {"cases": len(cases), "nodes_per_case": n * n * layers, "serial_wall_s": t_serial,
                        "dask_wall_s": t_dask, "workers": 2, "max_rel_difference": diff},
            "ratios": {"serial_vs_dask_wall": t_serial / t_dask},
            "notes": "eq 6.11 compression cases; the Dask time includes starting the local cluster"}


BENCHMARKS = {"rve_homogenization": rve_homogenization, "rve_sweep": rve_sweep}
