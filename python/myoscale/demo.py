"""The main job until the coupled pipeline exists: the FitzHugh-Nagumo
stimulated cable of SPEC.md §1.3 ("Stimulated cable", FHN-ST).

Set S1, domain [0, 20], h = 0.05, k = 0.02, stimulus Is = -800 at x = 0 for
Ts = 0.1 ([A] end-node form, on for the steps n < 5 at t_n), W active,
predictor-corrector scheme with W iterated, run to t = 30 from rest.

Writes into the output folder:

* ``fhn_cable.png``  V(x) snapshots and V(t) at the probes (matplotlib, Agg)
* ``fhn_cable.json`` parameters, settings, arrival times at the probes, wave speed
* ``fhn_cable_probes.csv`` t and V, W at every probe, one row per time level
"""
from __future__ import annotations

import csv
import json
import os
from typing import Dict

import numpy as np

from .excitation import fitzhugh_nagumo as fhn

#: The demo's set-up (SPEC §1.3 "Stimulated cable").
DEMO_SETUP = dict(params="S1", length=20.0, dx=0.05, dt=0.02, t_end=30.0, scheme="pc", stim_current=-800.0,
                  stim_duration=0.1, stim_mode="end_node")
PROBE_X = (0.0, 5.0, 10.0, 15.0, 20.0)
SNAPSHOT_TIMES = (0.0, 2.0, 6.0, 10.0, 14.0, 18.0, 22.0, 26.0, 30.0)


def _wave_speed(probe_x: np.ndarray, arrival: np.ndarray) -> float:
    """Least-squares slope dx/dt of the arrivals at the interior probes (ends excluded: the
    stimulus and the zero-flux end distort the front there); NaN if fewer than two arrived."""
    inner = (probe_x > probe_x.min()) & (probe_x < probe_x.max()) & np.isfinite(arrival)
    if inner.sum() < 2:
        return float("nan")
    return float(np.polyfit(arrival[inner], probe_x[inner], 1)[0])


def run_demo(out: str) -> Dict[str, str]:
    """Run the stimulated FHN cable and write PNG, JSON and CSV into the folder `out` (created).

    Returns {"png": path, "json": path, "csv": path}.
    """
    os.makedirs(out, exist_ok=True)
    setup = dict(DEMO_SETUP)
    params = fhn.parameter_set(setup.pop("params"))
    res = fhn.solve_cable(params, **setup, snapshot_times=SNAPSHOT_TIMES, probe_x=PROBE_X)
    arrival = res.arrival_times()
    speed = _wave_speed(res.probe_x, arrival)
    paths = {k: os.path.join(out, name) for k, name in
             (("png", "fhn_cable.png"), ("json", "fhn_cable.json"), ("csv", "fhn_cable_probes.csv"))}

    _write_csv(paths["csv"], res)
    _write_json(paths["json"], res, params, arrival, speed)
    _write_png(paths["png"], res, arrival, speed)
    for kind, path in paths.items():
        print(f"myoscale demo: wrote {kind.upper()} {path}")
    fired = np.isfinite(arrival)
    print(f"myoscale demo: FHN cable S1, Is = {DEMO_SETUP['stim_current']}: "
          + ", ".join(f"x = {x:g}: {'t = %.2f' % t if f else 'no arrival'}"
                      for x, t, f in zip(res.probe_x, arrival, fired))
          + f"; wave speed {speed:.4f}")
    return paths


def _write_csv(path: str, res: fhn.CableResult) -> None:
    header = ["t"] + [f"V(x={x:g})" for x in res.probe_x] + [f"W(x={x:g})" for x in res.probe_x]
    table = np.column_stack([res.t, res.probe_v, res.probe_w])
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows([[f"{val:.10g}" for val in row] for row in table])


def _write_json(path: str, res: fhn.CableResult, params: fhn.FhnParameters, arrival, speed) -> None:
    vr, wr = fhn.rest_state(params)
    doc = {
        "model": "FitzHugh-Nagumo cable, SPEC.md §1.3 'Stimulated cable' (FHN-ST)",
        "units": "dimensionless V, W; model units for t and x (SPEC.md §0)",
        "parameters": {"set": params.name, "source": params.source,
                       **{k: getattr(params, k) for k in ("c1", "c2", "c3", "c4", "c5", "a", "b")}},
        "rest_state": {"V": vr, "W": wr},
        "setup": {**{k: v for k, v in DEMO_SETUP.items() if k != "params"},
                  "stim_steps": res.settings["stim_steps"], "n_steps": res.n_steps, "n_nodes": int(res.x.size),
                  "w_active": not res.frozen_w, "tol": res.settings["tol"]},
        "probes": [{"x": float(x), "arrival_time": (float(t) if np.isfinite(t) else None)}
                   for x, t in zip(res.probe_x, arrival)],
        "arrival_rule": "t_{n+1} of the first step with V < 0 (SPEC.md §0)",
        "wave_speed": speed if np.isfinite(speed) else None,
        "wave_speed_rule": "least-squares slope of x vs arrival time over the interior probes",
        "corrector_iterations": {"max": int(res.iterations.max()), "mean": float(res.iterations.mean())},
        "snapshot_times": res.snapshot_times.tolist(),
    }
    with open(path, "w") as fh:
        json.dump(doc, fh, indent=2)


def _write_png(path: str, res: fhn.CableResult, arrival, speed) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), constrained_layout=True)
    cmap = plt.get_cmap("viridis")
    for k, (t, V) in enumerate(zip(res.snapshot_times, res.snapshots_v)):
        ax1.plot(res.x, V, color=cmap(k / max(1, len(res.snapshot_times) - 1)), label=f"t = {t:g}")
    ax1.set(xlabel="x (model units)", ylabel="V", title="FitzHugh-Nagumo cable (S1, Is = -800 at x = 0): V(x)")
    ax1.legend(fontsize=7, ncol=3)
    for j, x in enumerate(res.probe_x):
        lab = f"x = {x:g}" + (f" (arrival {arrival[j]:.2f})" if np.isfinite(arrival[j]) else "")
        ax2.plot(res.t, res.probe_v[:, j], label=lab)
    ax2.axhline(0.0, color="0.6", lw=0.8, ls="--")
    ax2.set(xlabel="t (model units)", ylabel="V", title=f"V(t) at the probes; wave speed {speed:.3f}")
    ax2.legend(fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)
