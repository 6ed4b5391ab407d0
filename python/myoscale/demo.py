"""The main job: ``myoscale demo`` runs the coupled pipeline of SPEC.md §11 -- the rate-coding study
(stimulus trains every T_int = 5, 10, 15 ms) -- on a bundled small muscle.

The muscle is the §11 standalone component model shrunk to a 0.9 x 7 x 0.9 cm box (4 x 15 x 4
nodes at the §1.5 spacing 0.3 x 0.5 x 0.3 cm, fibres along y), with the junction slab
|y - 6| <= 0.5 cm instead of y = 12. Everything else is the real physics at the real steps: 3D
FitzHugh-Nagumo (S3, RK-Galerkin, lumped mass, forward Euler at dt = 0.003 ms) stimulated with
Is = -20 for 1 ms at t_i = k T_int < 40 ms, run to 60 ms; the §2.1 detector at every node gives
its calcium pulse times; calcium and activation per node (§3.4: s_c = 1e-3, dt_c = 0.003 ms);
the quasi-static mechanics of the Blemker muscle held at y = 0 and y = 7 at every 0.3 ms (201
solves per interval), each from the previous state; F(t) = the reaction at y = 7.

Writes into the output folder (``myoscale-out`` by default) what ``myoscale run`` writes for a
pipeline config (:mod:`myoscale.studies.pipeline`): ``rate_coding.png`` (F(t) for the three
intervals; max F and mean F against T_int: both fall as the interval grows, PIPE-1),
``probes.png``, ``arrival.png``, ``force.csv``/``force.json``, ``probes.csv``, ``timing.json``,
the stage files, VTK series for ParaView, the resolved ``config.toml`` first and
``manifest.json`` last. About 2 minutes on the shared 2-core machine.
"""
from __future__ import annotations

import os
from typing import Dict, Optional

__all__ = ["run_demo", "DEMO_CONFIG", "OUTPUT_FILES"]

#: The bundled config (a pipeline study; ``myoscale run`` reads the same format).
DEMO_CONFIG = """\
[study]
kind = "pipeline"
name = "myoscale demo: rate coding on a small muscle (SPEC.md §11)"

[model]
source = "box"
shape = [4, 15, 4]
spacing = [0.3, 0.5, 0.3]
fibre_direction = [0.0, 1.0, 0.0]

[materials]
muscle = "blemker_muscle"

[stimulation]
junction_y = 6.0
intervals = [5.0, 10.0, 15.0]

[solver]
threads = 1   # 240 nodes: one thread beats two (measured: 1.8x on the shared machine)

[[probes]]
point = [0.3, 3.0, 0.3]
name = "probe"
"""
#: kind -> the main files the demo writes
OUTPUT_FILES = {"png": "rate_coding.png", "json": "force.json", "csv": "force.csv"}


def run_demo(out: str = "myoscale-out", command: Optional[str] = None) -> Dict[str, str]:
    """Run the rate-coding pipeline into the folder `out` (checked first; created with missing
    parents). `command` is recorded in the manifest. Returns {"png": ..., "json": ..., "csv": ...}."""
    from .config import parse_config
    from .output import check_output_folder
    from .runner import run_config

    path = check_output_folder(out, OUTPUT_FILES.values())
    print(f"myoscale demo: the coupled pipeline of SPEC.md §11 (excitation -> calcium -> activation -> "
          f"mechanics -> force) for stimulus trains every 5, 10, 15 ms; results into {path}", flush=True)
    cfg = parse_config(DEMO_CONFIG, source="myoscale demo")
    res = run_config(cfg, path, report=lambda m: print(m, flush=True), command=command)
    s = res["summary"]
    for kind, name in OUTPUT_FILES.items():
        print(f"myoscale demo: wrote {kind.upper()} {os.path.join(path, name)}")
    print("myoscale demo: " + ", ".join(
        f"T_int = {T:g} ms: max F {s['max_force_N'][t]:.3f} N, mean F {s['mean_force_N'][t]:.3f} N"
        for T, t in zip(s["intervals_ms"], s["max_force_N"]))
          + f"; rate coding (both fall with T_int): {s['pipe1_strictly_decreasing']}")
    return {kind: os.path.join(path, name) for kind, name in OUTPUT_FILES.items()}
