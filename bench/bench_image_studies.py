"""The image-based continuum studies end to end (issue 18, SPEC.md §9.1-9.2).

* ``image_isometric_calf``: ``myoscale run examples/isometric_calf.toml`` (the calf phantom at
  the coarse resolution, 16 x 12 x 12 voxels, 1332 nodes, alpha -> 1 in 4 load steps) through
  the runner: total time, time per load step, peak memory. --quick: the 6 x 6 x 4 phantom
  (88 nodes) in 2 load steps. Ratio (same run): the whole study (model, solve, statistics,
  CSV/JSON, a VTK file per load step, figures) over its Newton solve.
* ``image_tendon_img1``: IMG-1 at the full §9.2 size (``examples/tendon_stretch.toml``: 2964
  nodes, 10 load steps); --quick: a 4 x 4-voxel section, 3 cm long, 4 load steps. Ratios (same
  run): the RK force over the free-lateral homogeneous force, and the whole run over its solve.

Wall and CPU times (the machine may be shared: CPU time is what an idle machine would show
for the single-threaded parts); peak RSS of the benchmark process (bench/_worker.py runs
each benchmark in its own process).
"""
from __future__ import annotations

import os
import pathlib
import tempfile

from myoscale.config import load_config, parse_config
from myoscale.runner import run_config

from .bench_meshfree import _Clock, _rss_mb

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
_QUICK_CALF = {'shape = [16, 12, 12]': 'shape = [6, 6, 4]',
               'spacing = ["6.25 mm", "6.6666667 mm", "2 cm"]': 'spacing = ["1.6666667 cm", "1.3333333 cm", "6 cm"]',
               'load_steps = 4': 'load_steps = 2'}
_QUICK_TENDON = {'length = "19 cm"': 'length = "3 cm"', 'spacing = ["1 mm", "1 mm", "5 mm"]':
                 'spacing = ["2.5 mm", "2.5 mm", "5 mm"]', 'stretch = "2 cm"': 'stretch = "0.3158 cm"',
                 'load_steps = 10': 'load_steps = 4'}


def _config(name: str, quick: bool, replace: dict):
    path = EXAMPLES / f"{name}.toml"
    if not quick:
        return load_config(path)
    text = path.read_text()
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    return parse_config(text, base_dir=str(EXAMPLES), source=str(path))


def _run(cfg):
    rss0 = _rss_mb()
    with tempfile.TemporaryDirectory() as tmp, _Clock() as clk:
        out = run_config(cfg, os.path.join(tmp, "out"), report=None)
        summary = out["summary"]
        files = sorted(os.listdir(out["folder"]))
    return summary, clk, rss0, files


def isometric_calf(quick: bool) -> dict:
    summary, clk, rss0, files = _run(_config("isometric_calf", quick, _QUICK_CALF))
    sec = summary["seconds"]
    figures = {"nodes": summary["n_nodes"], "load_steps": summary["load_steps"],
               "force_at_full_activation_N": summary["force_at_full_activation_N"],
               "median_fibre_stretch_at_full_activation": summary["fibre_stretch_at_full_activation"]["median"],
               "total_wall_s": clk.wall, "total_cpu_s": clk.cpu, "solve_wall_s": sec["solve"],
               "per_load_step_wall_s": sec["per_load_step"], "build_wall_s": sec["build"],
               "peak_rss_mb": _rss_mb(), "rss_mb_before": rss0, "files_written": len(files)}
    return {"figures": figures, "ratios": {"study_total_vs_solve_wall": clk.wall / sec["solve"]},
            "notes": "myoscale run examples/isometric_calf.toml end to end (runner: config, VoxelModel, Newton, "
                     "fibre statistics, CSV/JSON, a VTK file per load step, final VTK with stress, two PNGs, "
                     "manifest); the ratio is the whole run over its Newton solve in the same run"}


def tendon_img1(quick: bool) -> dict:
    summary, clk, rss0, files = _run(_config("tendon_stretch", quick, _QUICK_TENDON))
    its = summary["newton_iterations"]
    figures = {"nodes": summary["n_nodes"], "load_steps": len(its), "newton_iterations": its,
               "force_final_N": summary["force_N"][-1], "homogeneous_force_final_N": summary["homogeneous_force_N"][-1],
               "total_wall_s": clk.wall, "total_cpu_s": clk.cpu, "solve_wall_s": summary["seconds"]["solve"],
               "per_load_step_wall_s": summary["seconds"]["solve"] / len(its), "peak_rss_mb": _rss_mb(),
               "rss_mb_before": rss0}
    return {"figures": figures,
            "ratios": {"force_vs_homogeneous_uniaxial": summary["force_N"][-1] / summary["homogeneous_force_N"][-1],
                       "study_total_vs_solve_wall": clk.wall / summary["seconds"]["solve"]},
            "notes": "IMG-1 tendon cylinder (examples/tendon_stretch.toml; --quick: a reduced cylinder) end to end; "
                     "ratios: the RK force at full stretch over the free-lateral homogeneous force (fixed ends "
                     "stiffen it), and the whole run over its solve, both from the same run"}


BENCHMARKS = {"image_isometric_calf": isometric_calf, "image_tendon_img1": tendon_img1}
