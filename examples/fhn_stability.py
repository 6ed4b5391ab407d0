"""FitzHugh-Nagumo FTCS stability: the naive bound is not the bound (SPEC.md §1.3 (a)).

What it shows
    The explicit FTCS scheme for the frozen-recovery FitzHugh-Nagumo front
    (set S1, W frozen at W_R, domain [0, 50], dx = 0.1) has two candidate step
    limits: the heat-equation bound dx^2/(2 c1) = 0.005 and the refined bound
    2/(4 c1/dx^2 + max|f'|) = 2/403 = 4.9628e-3 that also counts the reaction
    (eq 4.44). A step just below the refined bound (4.96e-3) stays smooth; a
    step just above it (4.97e-3), still below the naive bound, grows an
    odd-even saw-tooth that the cubic saturates (FHN-E2). Far above (0.0055)
    the run blows up (FHN-E3). Below the bound, the front moves at the frozen
    speed 0.96 (FHN-E1). The implicit (BTCS / predictor-corrector) step's
    stability matrix I - dt Lap_N - dt diag f'(V0) has its minimum eigenvalue
    above 1 for every dt (FHN-EIG), so it has no such limit.

Run it (from the repository root, after ``pip install .``, or with
``PYTHONPATH=python`` in a developer build)::

    python examples/fhn_stability.py                        # writes myoscale-out/fhn_stability/
    python examples/fhn_stability.py --small --out /tmp/x   # fast settings (what the test runs)

Output: ``fhn_stability.png`` (final V(x) of the two runs either side of the
bound, with a zoom on the saw-tooth) and ``fhn_stability.json`` (the numbers).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np

from myoscale.excitation import fitzhugh_nagumo as fhn

NAME = "fhn_stability"

# The §1.3 test problem: domain [0, 50], dx = 0.1, V0 = -2 on [0, 10], 1.2 beyond.
LENGTH, DX = 50.0, 0.1
DT_BELOW, DT_ABOVE = 4.96e-3, 4.97e-3          # FHN-E2, either side of 2/403
DT_BLOWUP = 0.0055                             # FHN-E3
DT_SPEED, SPEED_TIMES = 0.0045, (6.75, 9.0)    # FHN-E1
EIG_DTS_FULL = (0.005, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0)   # FHN-EIG
EIG_DTS_SMALL = (0.005, 0.1, 1.0)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true", help="fast settings (the test runs these)")
    return p.parse_args(argv)


def second_difference(v: np.ndarray) -> float:
    """max_m |V_{m+1} - 2 V_m + V_{m-1}|: the saw-tooth amplitude (SPEC.md §1.3, FHN-E2)."""
    return float(np.abs(v[2:] - 2.0 * v[1:-1] + v[:-2]).max())


def frozen_front(x, dt, t_end, scheme="ftcs", **kw):
    """The frozen-W front run of §1.3 (W == W_R, no W equation)."""
    return fhn.solve_cable("S1", length=LENGTH, dx=DX, dt=dt, t_end=t_end, scheme=scheme,
                           v0=fhn.front_test_initial_state(x), frozen_w=True, **kw)


def main(argv=None) -> dict:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    x = np.arange(int(round(LENGTH / DX)) + 1) * DX

    # 1. The two bounds, computed (never hard-coded): naive dx^2/(2 c1), refined 2/(4 c1/dx^2 + max|f'|).
    naive = fhn.heat_equation_dt(DX, "S1")
    refined = fhn.ftcs_stability_bound(DX, "S1")
    max_fprime = fhn.max_abs_reaction_derivative("S1")

    # 2. Run FTCS for floor(10/dt) steps at dt just below and just above the refined bound.
    #    Both are below the naive bound. Above the refined bound solve_cable would raise
    #    StabilityError; allow_unstable=True runs it anyway, to show what happens.
    runs = {}
    for dt in (DT_BELOW, DT_ABOVE):
        steps = math.floor(10.0 / dt)
        r = frozen_front(x, dt, steps * dt, allow_unstable=dt > refined)
        runs[dt] = dict(steps=steps, v_final=r.v_final, diverged=r.diverged_at_step is not None,
                        sawtooth=second_difference(r.v_final))

    # 3. Far above the bound the odd-even mode grows without limit: first time |V| > 5.
    r = frozen_front(x, DT_BLOWUP, 0.5, allow_unstable=True, probe_nodes=np.arange(x.size))
    big = np.flatnonzero(np.abs(r.probe_v).max(axis=1) > 5.0)
    t_blowup = float(r.t[big[0]]) if big.size else float("nan")

    # 4. Below the bound the scheme is accurate: the front speed between t = 6.75 and 9 (FHN-E1),
    #    next to the analytic frozen-W speed sqrt(c1 c3/6)|V1 + V3 - 2 V2| (eq 4.34).
    r = frozen_front(x, DT_SPEED, SPEED_TIMES[1], snapshot_times=SPEED_TIMES)
    speed = r.front_speed(*SPEED_TIMES)
    speed_analytic = fhn.front_speed_frozen("S1")

    # 5. The implicit step has no such limit: min eigenvalue of I - dt Lap_N - dt diag f'(V0) > 1.
    v0 = fhn.front_test_initial_state(x)
    eig_dts = EIG_DTS_SMALL if args.small else EIG_DTS_FULL
    eigs = {dt: fhn.btcs_min_eigenvalue(v0, dt, DX, "S1") for dt in eig_dts}

    result = {
        "naive_bound": naive,
        "refined_bound": refined,
        "max_abs_fprime": max_fprime,
        "dt_below": DT_BELOW,
        "dt_above": DT_ABOVE,
        "steps_below": runs[DT_BELOW]["steps"],
        "steps_above": runs[DT_ABOVE]["steps"],
        "sawtooth_below": runs[DT_BELOW]["sawtooth"],
        "sawtooth_above": runs[DT_ABOVE]["sawtooth"],
        "diverged_above": runs[DT_ABOVE]["diverged"],
        "dt_blowup": DT_BLOWUP,
        "t_abs_v_above_5": t_blowup,
        "front_speed_ftcs": speed,
        "front_speed_analytic": speed_analytic,
        "btcs_min_eigenvalue": {str(dt): lam for dt, lam in eigs.items()},
        "small": bool(args.small),
    }

    # 6. Plot the two final states and write the numbers.
    png = os.path.join(args.out, NAME + ".png")
    _plot(png, x, runs, refined)
    with open(os.path.join(args.out, NAME + ".json"), "w") as fh:
        json.dump({"spec": "SPEC.md §1.3 (a); FHN-B, FHN-E1, FHN-E2, FHN-E3, FHN-EIG", **result}, fh, indent=2)
    result["seconds"] = time.perf_counter() - t0

    print(f"{NAME}: naive bound {naive:.4g}, refined bound 2/(4/dx^2 + {max_fprime:g}) = {refined:.5g}")
    print(f"  dt = {DT_BELOW}: max|d2V| = {result['sawtooth_below']:.3g} after {result['steps_below']} steps;"
          f" dt = {DT_ABOVE}: {result['sawtooth_above']:.3g} after {result['steps_above']} steps (saw-tooth)")
    print(f"  dt = {DT_BLOWUP}: |V| > 5 at t = {t_blowup:.3g}; dt = {DT_SPEED}: front speed {speed:.4f}"
          f" (analytic {speed_analytic:.5f})")
    print("  BTCS min eigenvalue: " + ", ".join(f"{lam:.4f} (dt {dt:g})" for dt, lam in eigs.items()))
    print(f"  wrote {png} and {NAME}.json in {result['seconds']:.2f} s")
    return result


def _plot(path, x, runs, refined):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7))
    fig.subplots_adjust(left=0.1, right=0.97, top=0.95, bottom=0.08, hspace=0.35)  # fixed layout: fast
    for dt, style in ((DT_BELOW, "-"), (DT_ABOVE, "-")):
        lab = f"dt = {dt:g} ({'below' if dt < refined else 'above'} 2/403), max|d2V| = {runs[dt]['sawtooth']:.3g}"
        ax1.plot(x, runs[dt]["v_final"], style, lw=1, label=lab)
    ax1.set(xlabel="x", ylabel="V", title=f"FTCS frozen-W front after floor(10/dt) steps (refined bound {refined:.5g})")
    ax1.legend(loc="lower right", fontsize=8)
    # Zoom where the saw-tooth sits: the largest second difference of the unstable run.
    v = runs[DT_ABOVE]["v_final"]
    m = int(np.argmax(np.abs(v[2:] - 2 * v[1:-1] + v[:-2]))) + 1
    sl = slice(max(0, m - 30), min(x.size, m + 30))
    for dt in (DT_BELOW, DT_ABOVE):
        ax2.plot(x[sl], runs[dt]["v_final"][sl], ".-", lw=0.8, ms=3, label=f"dt = {dt:g}")
    ax2.set(xlabel="x", ylabel="V", title="zoom: the odd-even saw-tooth above the refined bound")
    ax2.legend(loc="upper right", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
