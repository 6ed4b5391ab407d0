"""Calcium and activation: stimulation period, pipeline time scale, motor-unit rate coding
(SPEC.md §3.3, §3.4 and §4).

What it shows
    1. The stimulation-period study of §3.3 (CA-1): pulses every P = 0.5, 1.5,
       2.5 s into the rat calcium model; the mean [Ca] and mean activation
       alpha over [5, 10] s fall as P grows. The scheme-exact forward Euler at
       dt = 0.01 s (CA-1a) and the converged exact-release scheme (CA-1b) give
       different numbers but the same ordering.
    2. The pipeline time scale of §3.4 (CA-2): excitation in ms, calcium in s
       (s_c = 1e-3); pulses every 5, 10, 15 ms for t < 40 ms. Shorter
       intervals give more activation.
    3. Motor units (§4, Fuglevand et al. 1993): 120 units with fibre counts
       y_i = a exp(ln R (i - 1)/(n - 1)) (MU-1) share the nodes of a muscle in
       proportion to their size; a ramped drive recruits them one by one and
       raises their firing rates; each node receives its unit's spike train as
       calcium pulse times; the node-averaged activation rises with the drive
       (recruitment plus rate coding).

Run it (from the repository root, after ``pip install .``, or with
``PYTHONPATH=python`` in a developer build)::

    python examples/calcium_rate_coding.py                        # writes myoscale-out/calcium_rate_coding/
    python examples/calcium_rate_coding.py --small --out /tmp/x   # fast settings (what the test runs)

Output: ``calcium_rate_coding.png`` ([Ca](t) for the three periods, alpha(t)
for the three pipeline intervals, the drive ramp and the node-averaged
activation) and ``calcium_rate_coding.json`` (the numbers).
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from myoscale import chemistry as ch
from myoscale import motor_units as mu
from myoscale.studies import calcium as studies

NAME = "calcium_rate_coding"

PERIODS = (0.5, 1.5, 2.5)       # s, §3.3
T_END, WINDOW = 10.0, (5.0, 10.0)
INTERVALS_MS = (5.0, 10.0, 15.0)  # §3.4
PULSES_BEFORE_MS, PIPELINE_END_MS = 40.0, 60.0

# Motor-unit ramp: drive E(t) rises linearly from 0 to E_MAX over RAMP_S seconds
# (drive units: the thresholds RTE_i span 1..RR = 30).
E_MAX = 40.0
FULL = dict(n_units=120, n_nodes=5000, ramp_s=10.0, n_windows=8)
SMALL = dict(n_units=120, n_nodes=500, ramp_s=4.0, n_windows=4)
CALCIUM_DT = 1e-3  # s; exact-release scheme (converged, §3.3 CA-1b)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true", help="fewer nodes and a shorter ramp (the test runs this)")
    return p.parse_args(argv)


def period_study():
    """Step 1: the §3.3 table for both schemes, and the [Ca](t) histories for the plot."""
    a = studies.stimulation_period_study(PERIODS, scheme="forward_euler", dt=0.01)   # CA-1a
    b = studies.stimulation_period_study(PERIODS, scheme="exact_release", dt=0.01)   # CA-1b
    trains = [ch.pulse_train_times(P, T_END) for P in PERIODS]  # one 'node' per period
    hist = ch.simulate_calcium(trains, t_end=T_END, dt=0.01, record_every=1)
    return a, b, hist


def pipeline():
    """Step 2: §3.4, pulses every T_int ms for t < 40 ms, calcium clock s = 1e-3 ms."""
    trains = [ch.pulse_train_times(T, PULSES_BEFORE_MS) for T in INTERVALS_MS]
    r = studies.pipeline_calcium(trains, t_end_ms=PIPELINE_END_MS, dt_ms=0.003, record_every=1,
                                 window_ms=(0.0, PIPELINE_END_MS))
    t_ms, alpha = r.times_excitation, r.alpha
    a40 = [float(np.interp(PULSES_BEFORE_MS, t_ms, alpha[:, j])) for j in range(len(INTERVALS_MS))]
    return r, t_ms, alpha, a40


def rate_coding(n_units, n_nodes, ramp_s, n_windows):
    """Step 3: ramped drive -> spike trains -> per-node arrivals -> calcium -> mean activation."""
    # 3a. Fibres per unit (MU-1 convention "n-1": y_n = a R) and the nodes each unit owns.
    counts = mu.fibre_counts(a=10.0, n=n_units, R=100.0)
    labels = mu.assign_nodes_to_units(n_nodes, counts, seed=1)
    # 3b. The drive ramp and the units' spike trains (Fuglevand 1993, CV 0.2, fixed seed).
    t = np.linspace(0.0, ramp_s, int(round(ramp_s * 1000)) + 1)
    drive = E_MAX * t / ramp_s
    trains = mu.spike_trains(t, drive, n_units, cv=0.2, seed=7)
    # 3c. Every node receives its unit's train as calcium pulse times (a vectorised gather).
    arrivals = mu.node_arrivals(labels, trains)
    # 3d. Calcium at all nodes at once (rat set, starting from [Ca] = 0: with [Ca]0 = [Ca]* the
    #     release term is identically zero), recorded every 10 ms.
    params = ch.calcium_parameters("rat", ca0=0.0)
    rec = 10
    r = ch.simulate_calcium(arrivals, t_end=ramp_s, dt=CALCIUM_DT, params=params, scheme="exact_release",
                            record_every=rec, allow_empty=True)
    alpha = r.alpha                     # (recorded times, nodes); a property computed on each access
    mean_alpha_t = alpha.mean(axis=1)   # node average at each recorded time
    # 3e. Averages over equal windows of the ramp: drive, recruited units, mean rate, mean activation.
    #     Also the mean over the nodes whose unit was recruited before the window opened: with the
    #     rat uptake (V_m/K_m = 0.235 /s) their [Ca] sits near [Ca]* at any rate >= 8 Hz, so the rise
    #     of the node average is carried mostly by recruitment.
    rte_node = mu.recruitment_thresholds(n_units)[labels]
    edges = np.linspace(0.0, ramp_s, n_windows + 1)
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (r.times >= lo) & (r.times < hi)
        e_mid = E_MAX * 0.5 * (lo + hi) / ramp_s
        rates = mu.firing_rates(e_mid, n_units)
        rows.append(dict(t=(float(lo), float(hi)), drive_mid=float(e_mid),
                         active_units=int(mu.active_units(e_mid, n_units)),
                         mean_rate_active_hz=float(rates[rates > 0].mean()) if np.any(rates > 0) else 0.0,
                         mean_alpha=float(mean_alpha_t[sel].mean()),
                         mean_alpha_recruited=_recruited_mean(alpha[sel], rte_node <= E_MAX * lo / ramp_s)))
    return dict(counts=counts, trains=trains, t=t, drive=drive, times=r.times, mean_alpha_t=mean_alpha_t,
                rows=rows, n_spikes=int(trains.times.size))


def _recruited_mean(alpha_window: np.ndarray, recruited: np.ndarray) -> float:
    """Mean alpha over the window's samples and the recruited nodes (None if none is recruited)."""
    return float(alpha_window[:, recruited].mean()) if recruited.any() else None


def _fmt(x) -> str:
    return "-" if x is None else f"{x:.3f}"


def main(argv=None) -> dict:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    size = SMALL if args.small else FULL

    # 1. §3.3 period study (CA-1a, CA-1b).
    a, b, hist = period_study()
    # 2. §3.4 pipeline time scale (CA-2).
    rp, t_ms, alpha_p, a40 = pipeline()
    # 3. §4 motor units and rate coding.
    rc = rate_coding(**size)

    result = {
        "periods_s": list(PERIODS),
        "ca1a_mean_ca": a.mean_ca.tolist(),
        "ca1a_min_ca": a.min_ca.tolist(),
        "ca1a_max_ca": a.max_ca.tolist(),
        "ca1a_mean_alpha": a.mean_alpha.tolist(),
        "ca1b_mean_ca": b.mean_ca.tolist(),
        "ca1b_mean_alpha": b.mean_alpha.tolist(),
        "pulse_peak": list(ch.pulse_peak()),
        "stability_bound_s": ch.stability_bound(),
        "intervals_ms": list(INTERVALS_MS),
        "pipeline_alpha_40ms": a40,
        "pipeline_mean_alpha": rp.stats.mean_alpha.tolist(),
        "pipeline_max_alpha": rp.stats.max_alpha.tolist(),
        "mu_fibres_largest": float(rc["counts"][-1]),
        "mu_fibres_total": float(rc["counts"].sum()),
        "rate_coding": rc["rows"],
        "rate_coding_mean_alpha": [row["mean_alpha"] for row in rc["rows"]],
        "rate_coding_active_units": [row["active_units"] for row in rc["rows"]],
        "n_spikes": rc["n_spikes"],
        "size": size,
        "small": bool(args.small),
    }

    # 4. Plot and write the numbers.
    png = os.path.join(args.out, NAME + ".png")
    _plot(png, hist, t_ms, alpha_p, rc)
    with open(os.path.join(args.out, NAME + ".json"), "w") as fh:
        json.dump({"spec": "SPEC.md §3.3 (CA-1a, CA-1b), §3.4 (CA-2), §4 (MU-1)",
                   "units": "[Ca] umol/mg, t s (pipeline: ms), drive dimensionless, rates Hz", **result}, fh,
                  indent=2)
    result["seconds"] = time.perf_counter() - t0

    print(f"{NAME}: period study over [5, 10] s (CA-1a forward Euler dt = 0.01 | CA-1b converged)")
    for P, m, lo, hi, al, mb in zip(PERIODS, a.mean_ca, a.min_ca, a.max_ca, a.mean_alpha, b.mean_ca):
        print(f"  P = {P:.1f} s: mean [Ca] {m:.4f} in [{lo:.4f}, {hi:.4f}], mean alpha {al:.3f} | mean [Ca] {mb:.4f}")
    print("  pipeline (s_c = 1e-3): " + ", ".join(
        f"{T:g} ms: alpha(40) {x:.4f}, mean {m:.3f}" for T, x, m in zip(INTERVALS_MS, a40, rp.stats.mean_alpha)))
    print(f"  motor units: y_n = {rc['counts'][-1]:.2f}, total {rc['counts'].sum():.2f} fibres;"
          f" {rc['n_spikes']} spikes on a 0 -> {E_MAX:g} drive ramp")
    for row in rc["rows"]:
        print(f"    drive {row['drive_mid']:5.1f}: {row['active_units']:3d} units at {row['mean_rate_active_hz']:5.1f} Hz,"
              f" mean alpha {row['mean_alpha']:.3f} (recruited nodes {_fmt(row['mean_alpha_recruited'])})")
    print(f"  wrote {png} and {NAME}.json in {result['seconds']:.2f} s")
    return result


def _plot(path, hist, t_ms, alpha_p, rc):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(3, 1, figsize=(8, 10))
    fig.subplots_adjust(left=0.1, right=0.9, top=0.96, bottom=0.05, hspace=0.45)  # fixed layout: fast
    for j, P in enumerate(PERIODS):
        axs[0].plot(hist.times, hist.calcium[:, j], lw=1, label=f"P = {P:g} s")
    axs[0].axvspan(*WINDOW, color="0.92", zorder=0)
    axs[0].set(xlabel="t (s)", ylabel="[Ca] (umol/mg)",
               title="§3.3: [Ca](t), forward Euler dt = 0.01 s (CA-1a; shaded: averaging window)")
    axs[0].legend(loc="upper right", fontsize=8)
    for j, T in enumerate(INTERVALS_MS):
        axs[1].plot(t_ms, alpha_p[:, j], lw=1, label=f"every {T:g} ms")
    axs[1].axvline(PULSES_BEFORE_MS, color="0.6", lw=0.8, ls="--")
    axs[1].set(xlabel="t (ms)", ylabel="alpha", title="§3.4: activation, pulses for t < 40 ms (s_c = 1e-3)")
    axs[1].legend(loc="lower right", fontsize=8)
    ax = axs[2]
    ax.plot(rc["times"], rc["mean_alpha_t"], color="C3", label="node-averaged alpha")
    ax.set(xlabel="t (s)", ylabel="mean alpha", title="§4: ramped drive -> recruitment and rate coding")
    ax2 = ax.twinx()
    ax2.plot(rc["t"], rc["drive"], color="0.5", ls="--", label="drive E(t)")
    ax2.set_ylabel("drive")
    ax.legend(loc="upper left", fontsize=8)
    ax2.legend(loc="lower right", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
