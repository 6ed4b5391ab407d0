"""Hodgkin-Huxley cable: a travelling action potential and its conduction speed (SPEC.md §1.2).

What it shows
    A 10 µA, 0.2 ms current injected at x = 0 of a 3 cm Hodgkin-Huxley cable
    (classic 1952 rates, shifted convention: rest = 0 mV) launches an action
    potential that travels to the far end. The scheme is backward Euler in
    time with a fixed-point iteration on the gates (Mascagni). We measure the
    arrival time t(x) = first time V >= 50 mV (interpolated between time
    levels), the conduction speed c = 1 cm/(t(2) - t(1)) and the peak V
    (HH-1 (a): 0.2144 cm/ms, 102.9 mV). Backward Euler is first order in
    time, so c falls as dt shrinks, towards the converged 0.2104 cm/ms
    (HH-1 (b)). The second-order option scheme="crank_nicolson" (Hines'
    staggered scheme, as in NEURON; an extension) gets within 0.2 % of it
    at dt = 0.02 ms. With R read literally in Ohm cm (u = 1000) no wave
    forms (HH-2).

Run it (from the repository root, after ``pip install .``, or with
``PYTHONPATH=python`` in a developer build)::

    python examples/hh_conduction.py                        # writes myoscale-out/hh_conduction/
    python examples/hh_conduction.py --small --out /tmp/x   # (a) and one refinement (what the test runs)

Output: ``hh_conduction.png`` (V(x) snapshots of set-up (a), and c against dt)
and ``hh_conduction.json`` (the numbers).
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from myoscale.excitation import hodgkin_huxley as hh

NAME = "hh_conduction"

LENGTH, T_END = 3.0, 12.0                     # cm, ms (HH-1)
ARRIVAL_X = (0.0, 0.5, 1.0, 2.0)              # cm
SNAPSHOT_T = (1.0, 3.0, 5.0, 7.0, 9.0, 11.0)  # ms
SETUP_A = (0.01, 0.01)                        # (dx cm, dt ms), HH-1 (a)
# Refinements of SPEC.md §1.2 (b): c = 0.2122, 0.2113, 0.2107 cm/ms.
REFINEMENTS_FULL = ((0.01, 0.005), (0.005, 0.0025), (0.0025, 0.001))
REFINEMENTS_SMALL = ((0.01, 0.005),)
# The second-order scheme at dx = 0.01 (0.2094, 0.2099, 0.2100 cm/ms) and one finer grid.
CN_RUNS_FULL = ((0.01, 0.04), (0.01, 0.02), (0.01, 0.01), (0.005, 0.005))
CN_RUNS_SMALL = ((0.01, 0.02),)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true", help="set-up (a) and one refinement only (the test runs this)")
    return p.parse_args(argv)


def run(dx, dt, params=None, snapshots=(), scheme="backward_euler"):
    """HH-1: [0, 3] cm to 12 ms, Is = 10 µA for 0.2 ms at x = 0 (the solve_cable defaults)."""
    return hh.solve_cable(length=LENGTH, dx=dx, dt=dt, t_end=T_END, params=params,
                          arrival_positions=ARRIVAL_X, snapshot_times=snapshots, scheme=scheme)


def main(argv=None) -> dict:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()

    # 1. The parameters of §1.2 (units, ranges and sources: print(myoscale.Parameters("hh").table())).
    #    u = 1 reads R = 10.2 as kOhm cm: kappa = a/(2R) = 0.0098 mS.
    p = hh.HhParameters()

    # 2. Set-up (a): dx = dt = 0.01. Arrival times at 0, 0.5, 1, 2 cm, speed between 1 and 2 cm, peak V.
    dx, dt = SETUP_A
    ra = run(dx, dt, p, SNAPSHOT_T)
    speed_a = ra.conduction_speed(1.0, 2.0)

    # 3. Refine dx and dt: backward Euler is first order in time, so c falls with dt.
    refinements = REFINEMENTS_SMALL if args.small else REFINEMENTS_FULL
    conv = [dict(dx=dx, dt=dt, speed=speed_a, t_2cm=ra.arrival_time(2.0), peak_V=ra.peak_V, seconds=None)]
    for dx_r, dt_r in refinements:
        s = time.perf_counter()
        rr = run(dx_r, dt_r, p)
        conv.append(dict(dx=dx_r, dt=dt_r, speed=rr.conduction_speed(1.0, 2.0), t_2cm=rr.arrival_time(2.0),
                         peak_V=rr.peak_V, seconds=time.perf_counter() - s))

    # 3b. The second-order scheme (Crank-Nicolson for V, exact exponential gates at the half steps).
    cn = []
    for dx_r, dt_r in CN_RUNS_SMALL if args.small else CN_RUNS_FULL:
        s = time.perf_counter()
        rr = run(dx_r, dt_r, p, scheme="crank_nicolson")
        cn.append(dict(dx=dx_r, dt=dt_r, speed=rr.conduction_speed(1.0, 2.0), t_2cm=rr.arrival_time(2.0),
                       peak_V=rr.peak_V, seconds=time.perf_counter() - s))

    # 4. The literal reading of R in Ohm cm (u = 1000): the same stimulus stays sub-threshold.
    r_lit = hh.solve_cable(length=LENGTH, dx=0.01, dt=0.01, t_end=T_END, params="literal_ohm_cm")

    result = {
        "kappa_mS": p.kappa,
        "peak_V": ra.peak_V,
        "arrival_x": list(ARRIVAL_X),
        "arrival_times": ra.arrival_times.tolist(),
        "speed": speed_a,
        "mean_iterations": ra.mean_iterations,
        "convergence": conv,
        "speed_finest": conv[-1]["speed"],
        "crank_nicolson": cn,
        "literal_ohm_cm_peak_V": r_lit.peak_V,
        "small": bool(args.small),
    }

    # 5. Plot V(x) snapshots and c against dt; write the numbers.
    png = os.path.join(args.out, NAME + ".png")
    _plot(png, ra, conv, cn)
    with open(os.path.join(args.out, NAME + ".json"), "w") as fh:
        json.dump({"spec": "SPEC.md §1.2; HH-1 (a), (b), HH-2", "units": "x cm, t ms, V mV, c cm/ms",
                   **result}, fh, indent=2)
    result["seconds"] = time.perf_counter() - t0

    print(f"{NAME}: (a) dx = dt = 0.01: peak {ra.peak_V:.2f} mV, arrivals "
          + ", ".join(f"{t:.3f}" for t in ra.arrival_times) + f" ms at x = {list(ARRIVAL_X)} cm,"
          f" c = {speed_a:.4f} cm/ms")
    for c in conv[1:]:
        print(f"  dx = {c['dx']:g}, dt = {c['dt']:g}: c = {c['speed']:.4f} cm/ms, t(2 cm) = {c['t_2cm']:.3f} ms"
              f" ({c['seconds']:.2f} s)")
    for c in cn:
        print(f"  Crank-Nicolson dx = {c['dx']:g}, dt = {c['dt']:g}: c = {c['speed']:.4f} cm/ms ({c['seconds']:.2f} s)")
    print(f"  u = 1000 (R in Ohm cm): peak {r_lit.peak_V:.2f} mV, no wave")
    print(f"  wrote {png} and {NAME}.json in {result['seconds']:.2f} s")
    return result


def _plot(path, ra, conv, cn):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7))
    fig.subplots_adjust(left=0.1, right=0.97, top=0.95, bottom=0.08, hspace=0.35)  # fixed layout: fast
    cmap = plt.get_cmap("viridis")
    for k, (t, V) in enumerate(zip(ra.snapshot_t, ra.V_snapshots)):
        ax1.plot(ra.x, V, color=cmap(k / max(1, len(ra.snapshot_t) - 1)), label=f"t = {t:g} ms")
    ax1.axhline(ra.arrival_level, color="0.6", lw=0.8, ls="--")
    ax1.set(xlabel="x (cm)", ylabel="V (mV)",
            title=f"HH cable, dx = dt = 0.01: c = {ra.conduction_speed(1, 2):.4f} cm/ms, peak {ra.peak_V:.1f} mV")
    ax1.legend(loc="upper right", fontsize=8)
    dts = np.array([c["dt"] for c in conv])
    cs = np.array([c["speed"] for c in conv])
    ax2.plot(dts, cs, "o-", label="backward Euler (SPEC.md §1.2)")
    ax2.plot([c["dt"] for c in cn], [c["speed"] for c in cn], "s-", label="Crank-Nicolson (second order)")
    for c in conv + cn:
        ax2.annotate(f"dx {c['dx']:g}", (c["dt"], c["speed"]), fontsize=7, xytext=(4, 4), textcoords="offset points")
    ax2.axhline(0.2104, color="0.5", ls="--", lw=0.8, label="converged 0.2104 (SPEC HH-1 (b))")
    ax2.set(xscale="log", xlabel="dt (ms)", ylabel="c (cm/ms)", title="conduction speed against the step")
    ax2.legend(loc="upper left", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
