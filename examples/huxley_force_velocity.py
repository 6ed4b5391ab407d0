"""Huxley cross-bridges: two schemes against the analytic steady state, and the force-velocity
curve with its Hill fit (SPEC.md §5).

What it shows
    The bond distribution n(x, t) of Huxley's two-state model, shortening at
    v = 10 from n = 0 (test problem §5.2: x in [-5, 5], dx = 0.02,
    t in [0, 0.2]), computed two ways:

    * FTFS upwind (eq 4.5): stable only below 2/(2v/dx + max(f + g)) = 1.843e-3,
      below the CFL reference dx/v = 0.002; first-order upwind error, so its
      Q1 = 0.27860 sits above the analytic 0.270882 (HX-FTFS).
    * the characteristic-line scheme (eqs 4.6-4.9): no CFL limit, stable below
      2/max(f + g) = 2/85; at dt = 0.001 within 0.032 of n_s (HX-CL).

    The analytic steady state n_s(x) (eq 4.10) gives the first moment Q1(v)
    (eq 4.11), i.e. the force; Q1(v)/Q1(0) is the model's force-velocity
    curve, zero at V_max = 44.340. A least-squares fit of Hill's relation
    P/P0 = (1 - V/V_max)/(1 + V/(a_H V_max)) with V_max fixed gives
    a_H = 0.743 on 200 velocities (0.765 on the seven tabulated ones).

Run it (from the repository root, after ``pip install .``, or with
``PYTHONPATH=python`` in a developer build)::

    python examples/huxley_force_velocity.py                        # writes myoscale-out/huxley_force_velocity/
    python examples/huxley_force_velocity.py --small --out /tmp/x   # fast settings (what the test runs)

Output: ``huxley_force_velocity.png`` (n(x) of both schemes and n_s; force-velocity
points and the Hill curve) and ``huxley_force_velocity.json`` (the numbers).
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from myoscale import crossbridge as cb

NAME = "huxley_force_velocity"

V, T_END = 10.0, 0.2              # shortening velocity (1/s, x normalised by r), end time (s)
DT_FTFS, DT_CL = 0.001, 0.001
# Stability demonstrations (full run only): FTFS to t = 0.4, characteristic line to t = 0.2.
DT_FTFS_UNSTABLE = (0.0018, 0.0019, 0.002)
DT_CL_COARSE = (0.02, 0.03)
TABLE_V = (1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 40.0)   # §5.2 force-velocity table


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true", help="skip the stability demonstrations (the test runs this)")
    return p.parse_args(argv)


def stability_runs():
    """Optional step: what happens near and above each scheme's bound."""
    out = {}
    for dt in DT_FTFS_UNSTABLE:
        r = cb.solve_ftfs(V, dt, 0.4, allow_unstable=True)
        out[f"ftfs_dt_{dt:g}"] = dict(max_abs_n_t0_2=r.max_abs_at(0.2), max_abs_n_t0_4=r.max_abs_at(0.4),
                                      above_bound=r.above_bound)
    for dt in DT_CL_COARSE:
        r = cb.solve_characteristic(V, dt, T_END, allow_unstable=True)
        out[f"characteristic_dt_{dt:g}"] = dict(max_n=float(r.max_n[-1]), max_abs_n=float(r.max_abs_n[-1]),
                                                above_bound=r.above_bound)
    return out


def main(argv=None) -> dict:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()

    # 1. The step limits of both schemes, computed from the rates (f1 = 43.3, g1 = 4, g2 = 85, g3 = 10).
    bound_ftfs = cb.ftfs_stability_bound(dx=0.02, v=V)
    cfl = cb.cfl_reference_step(dx=0.02, v=V)
    bound_cl = cb.characteristic_stability_bound()

    # 2. FTFS from n = 0 to t = 0.2 and its distance to the analytic steady state n_s (eq 4.10).
    ftfs = cb.solve_ftfs(V, DT_FTFS, T_END)
    ftfs_err = float(np.abs(ftfs.n - cb.steady_state(ftfs.x, V)).max())

    # 3. The characteristic-line scheme, compared at its own output positions x0 - vT.
    cl = cb.solve_characteristic(V, DT_CL, T_END)
    cl_err = float(np.abs(cl.n - cb.steady_state(cl.x, V)).max())

    # 4. The analytic moments (eq 4.11) and the force-velocity curve Q1(v)/Q1(0).
    q1_10, q0_10 = cb.q1_steady(V), cb.q0_steady(V)
    vmax = cb.max_shortening_velocity()
    table = cb.force_velocity(np.array(TABLE_V))

    # 5. Hill's relation with V_max fixed: 200 uniform velocities in [0.5, 0.99 V_max], and the seven.
    fit = cb.fit_hill()
    fit7 = cb.fit_hill(v=np.array(TABLE_V))

    result = {
        "ftfs_bound": bound_ftfs,
        "cfl_reference": cfl,
        "characteristic_bound": bound_cl,
        "ftfs_q1": float(ftfs.q1[-1]),
        "ftfs_max_error": ftfs_err,
        "characteristic_q1": float(cb.moments(cl.x, cl.n).q1),
        "characteristic_max_error": cl_err,
        "q1_analytic": q1_10,
        "q0_analytic": q0_10,
        "n_s_at_0": float(cb.steady_state(0.0, V)),
        "q1_isometric": float(cb.q1_steady(0.0)),
        "v_max": vmax,
        "force_velocity_v": list(TABLE_V),
        "force_velocity_ratio": table.tolist(),
        "hill_a_h": fit.a_h,
        "hill_max_residual": fit.max_residual,
        "hill_a_h_seven_points": fit7.a_h,
        "small": bool(args.small),
    }
    # 6. (full run) The stability demonstrations.
    if not args.small:
        result["stability"] = stability_runs()

    # 7. Plot and write the numbers.
    png = os.path.join(args.out, NAME + ".png")
    _plot(png, ftfs, cl, fit)
    with open(os.path.join(args.out, NAME + ".json"), "w") as fh:
        json.dump({"spec": "SPEC.md §5; HX-A, HX-FTFS, HX-CL", "units": "x normalised by r, t s, v 1/s",
                   **result}, fh, indent=2)
    result["seconds"] = time.perf_counter() - t0

    print(f"{NAME}: bounds FTFS {bound_ftfs:.4g} (CFL reference {cfl:g}), characteristic {bound_cl:.5g}")
    print(f"  v = {V:g}, t = {T_END:g}: FTFS Q1 = {result['ftfs_q1']:.5f} (max|n - n_s| {ftfs_err:.3f}),"
          f" characteristic max|n - n_s| = {cl_err:.3f}; analytic Q1 = {q1_10:.6f}, Q0 = {q0_10:.6f}")
    print(f"  V_max = {vmax:.3f}; Q1(v)/Q1(0) at v = {list(TABLE_V)}: " + ", ".join(f"{x:.4f}" for x in table))
    print(f"  Hill fit: a_H = {fit.a_h:.4f} (max residual {fit.max_residual:.3f}); seven points: {fit7.a_h:.3f}")
    for k, s in result.get("stability", {}).items():
        print(f"  {k}: " + ", ".join(f"{n} {x:.4g}" if isinstance(x, float) else f"{n} {x}" for n, x in s.items()))
    print(f"  wrote {png} and {NAME}.json in {result['seconds']:.2f} s")
    return result


def _plot(path, ftfs, cl, fit):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from myoscale.plots.crossbridge import plot_force_velocity

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7))
    fig.subplots_adjust(left=0.1, right=0.97, top=0.95, bottom=0.08, hspace=0.35)  # fixed layout: fast
    xs = np.linspace(-1.0, 1.5, 501)
    ax1.plot(xs, cb.steady_state(xs, V), "k-", lw=1.5, label="analytic n_s (eq 4.10)")
    keep = (ftfs.x >= -1.0) & (ftfs.x <= 1.5)
    ax1.plot(ftfs.x[keep], ftfs.n[keep], "--", label=f"FTFS, dt = {DT_FTFS:g}")
    keep = (cl.x >= -1.0) & (cl.x <= 1.5)
    ax1.plot(cl.x[keep], cl.n[keep], ":", lw=2, label=f"characteristic line, dt = {DT_CL:g}")
    ax1.set(xlabel="x (normalised by r)", ylabel="n", title=f"Huxley bond distribution, v = {V:g}, t = {T_END:g}")
    ax1.legend(loc="upper right", fontsize=8)
    plot_force_velocity(fit, ax2)
    ax2.plot(TABLE_V, cb.force_velocity(np.array(TABLE_V)), "ks", ms=4, label="SPEC §5.2 table velocities")
    ax2.legend(loc="upper right", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
