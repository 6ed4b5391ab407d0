"""The main job until the coupled pipeline exists: the FitzHugh-Nagumo
stimulated cable of SPEC.md §1.3 ("Stimulated cable", FHN-ST).

Set S1, domain [0, 20], h = 0.05, k = 0.02, stimulus Is = -800 at x = 0 for
Ts = 0.1 ([A] end-node form, on for the steps n < 5 at t_n), W active,
predictor-corrector scheme with W iterated, run to t = 30 from rest.

Writes into the output folder:

* ``fhn_cable.png``  V(x) snapshots and V(t) at the probes (matplotlib, Agg)
* ``fhn_cable.json`` parameters, settings, arrival times at the probes, wave speed
* ``fhn_cable_probes.csv`` t and V, W at every probe, one row per time level
* ``manifest.json`` written last (sizes, SHA-256, version, command): a folder with a
  manifest is complete (``myoscale.output``)

The folder is checked before the solve (``output.check_output_folder``) and each file
is written atomically; the figure comes from ``myoscale.plots.excitation``.
"""
from __future__ import annotations

from typing import Dict, Optional

import numpy as np

from . import output
from .excitation import fitzhugh_nagumo as fhn

__all__ = ["run_demo", "DEMO_SETUP", "PROBE_X", "SNAPSHOT_TIMES", "OUTPUT_FILES"]

#: The demo's set-up (SPEC §1.3 "Stimulated cable").
DEMO_SETUP = dict(params="S1", length=20.0, dx=0.05, dt=0.02, t_end=30.0, scheme="pc", stimulus_current=-800.0,
                  stimulus_duration=0.1, stimulus_mode="end_node")
PROBE_X = (0.0, 5.0, 10.0, 15.0, 20.0)
#: kind -> file name, in the order they are written (the figure last: it takes longest).
OUTPUT_FILES = {"csv": "fhn_cable_probes.csv", "json": "fhn_cable.json", "png": "fhn_cable.png"}
SNAPSHOT_TIMES = (0.0, 2.0, 6.0, 10.0, 14.0, 18.0, 22.0, 26.0, 30.0)


def _wave_speed(probe_x: np.ndarray, arrival: np.ndarray) -> float:
    """Least-squares slope dx/dt of the arrivals at the interior probes (ends excluded: the
    stimulus and the zero-flux end distort the front there); NaN if fewer than two arrived."""
    inner = (probe_x > probe_x.min()) & (probe_x < probe_x.max()) & np.isfinite(arrival)
    if inner.sum() < 2:
        return float("nan")
    return float(np.polyfit(arrival[inner], probe_x[inner], 1)[0])


def run_demo(out: str, command: Optional[str] = None) -> Dict[str, str]:
    """Run the stimulated FHN cable and write CSV, JSON, PNG and the manifest into the folder `out`.

    The folder is checked first (created with missing parents; output.OutputLocationError
    before any work if it cannot be used). `command` is recorded in the manifest.
    Returns {"png": path, "json": path, "csv": path}.
    """
    folder_path = output.check_output_folder(out, OUTPUT_FILES.values())
    print(f"myoscale demo: solving the FitzHugh-Nagumo stimulated cable (SPEC.md §1.3); results into {folder_path}",
          flush=True)
    setup = dict(DEMO_SETUP)
    params = fhn.parameter_set(setup.pop("params"))
    res = fhn.solve_cable(params, **setup, snapshot_times=SNAPSHOT_TIMES, probe_x=PROBE_X)
    arrival = res.arrival_times()
    speed = _wave_speed(res.probe_x, arrival)

    from .plots.excitation import fhn_cable_figure

    with output.ResultsFolder(out, OUTPUT_FILES.values(), command=command) as folder:
        _write_csv(folder, OUTPUT_FILES["csv"], res)
        _write_json(folder, OUTPUT_FILES["json"], res, params, arrival, speed)
        folder.write_figure(OUTPUT_FILES["png"], fhn_cable_figure(res, arrival, speed), dpi=110)
    paths = {kind: folder.file_path(name) for kind, name in OUTPUT_FILES.items()}
    for kind, path in paths.items():
        print(f"myoscale demo: wrote {kind.upper()} {path}")
    fired = np.isfinite(arrival)
    print(f"myoscale demo: FHN cable S1, Is = {DEMO_SETUP['stimulus_current']}: "
          + ", ".join(f"x = {x:g}: {'t = %.2f' % t if f else 'no arrival'}"
                      for x, t, f in zip(res.probe_x, arrival, fired))
          + f"; wave speed {speed:.4f}")
    return paths


def _write_csv(folder: output.ResultsFolder, name: str, res: fhn.CableResult) -> None:
    header = ["t"] + [f"V(x={x:g})" for x in res.probe_x] + [f"W(x={x:g})" for x in res.probe_x]
    folder.write_csv(name, header, np.column_stack([res.t, res.probe_v, res.probe_w]))


def _write_json(folder: output.ResultsFolder, name: str, res: fhn.CableResult, params: fhn.FhnParameters, arrival, speed) -> None:
    vr, wr = fhn.rest_state(params)
    doc = {
        "model": "FitzHugh-Nagumo cable, SPEC.md §1.3 'Stimulated cable' (FHN-ST)",
        "units": "dimensionless V, W; model units for t and x (SPEC.md §0)",
        "parameters": {"set": DEMO_SETUP["params"], "source": f"SPEC.md §1.3 set {DEMO_SETUP['params']}",
                       **{k: getattr(params, k) for k in ("c1", "c2", "c3", "c4", "c5", "a", "b")}},
        "rest_state": {"V": vr, "W": wr},
        "setup": {**{k: v for k, v in DEMO_SETUP.items() if k != "params"},
                  "stim_steps": res.settings["stimulus_steps"], "n_steps": res.n_steps, "n_nodes": int(res.x.size),
                  "w_active": not res.frozen_w, "tol": res.settings["tol"]},
        "probes": [{"x": float(x), "arrival_time": (float(t) if np.isfinite(t) else None)}
                   for x, t in zip(res.probe_x, arrival)],
        "arrival_rule": "t_{n+1} of the first step with V < 0 (SPEC.md §0)",
        "wave_speed": speed if np.isfinite(speed) else None,
        "wave_speed_rule": "least-squares slope of x vs arrival time over the interior probes",
        "corrector_iterations": {"max": int(res.iterations.max()), "mean": float(res.iterations.mean())},
        "snapshot_times": res.snapshot_times.tolist(),
    }
    folder.write_json(name, doc)
