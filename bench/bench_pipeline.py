"""The coupled pipeline of SPEC.md §11 (study kind "pipeline", ``myoscale demo``).

pipeline_demo: the demo end to end (``myoscale.demo.DEMO_CONFIG``: 240 nodes, three intervals,
20000 excitation steps and 201 output-time solves each; --quick: a 3 x 5 x 3 box for 3 ms, one
interval) through the runner, with the per-stage seconds of its ``timing.json``. The mechanics
share is measured against the reference the pipeline replaces, IN THE SAME RUN: independent
solves from u = 0 (the model built with that output time's activation field, ramped over 4
load steps) at a few of the same output times; ratio = reference seconds per output time /
sequence seconds per output time (> 1: the sequence is faster), and the reactions agree to the
Newton tolerance.

pipeline_nerve_estimate: the nerve stage (a grown tree serving the muscle) at the 3D-1 size, measured
on 2000 tree steps and extrapolated (see nerve_estimate).

pipeline_motor_units: the motor-unit pipeline example and, in the same run, every unit solved alone at
two output times (how the activation-weighted share of coupling.unit_forces relates to solo forces).

pipeline_mechanics_interval: one interval's whole mechanics (T5, 201 output-time solves) at the 3D-1
size with the defaults and, in the same run, with the excess-iteration refactorization rule off
(newton.hpp, NewtonOptions.refactor_excess; see mechanics_interval).

pipeline_full_estimate: the full §11 standalone case (the 3D-1 box, 21 x 29 x 17 = 10353 nodes;
--quick 4 x 9 x 4) measured on a fraction -- the excitation for 2 ms (one wave across the box) and
the first 40 output-time solves (--quick 8) of the sequence on the pipeline's real T5 activation
(each node's pulses = its measured arrival + t_i, through coupling.activation_at_outputs: the rise
of the twitch, 2-4 Newton iterations per output) -- and extrapolated to the whole run (3 x 20000
steps, 3 x 201 solves with the Newton iterations of the measured full run, FULL_RUN_ITERATIONS):
an estimate, stated as such; the goal is <= 15 min. Since round 8 it leans high: the K+ factor is
refreshed by cost (NewtonOptions.refactor_excess), more often in the twitch's rise than later, and the
estimate carries the window's rate to the whole interval (idle, 08:47 UTC: 8 factorizations in the 40
solves, 1.76 s per solve, ESTIMATED 13.9 min, against the measured full run's 9.7 min). Wall AND CPU seconds (process time, all
threads). Before round 6 it timed a gentle 5 % ramp from alpha = 0.4 and underestimated the
pipeline's mechanics ~2x. The sequence runs with the pipeline's [mechanics] defaults (blas_threads,
apply_precision).

Profile of a GMRES iteration at this size (round 7, loaded machine, load 6-11, CPU seconds; the
3D-1 tangent has 9.78 M nonzeros, its K+ factor 48.2 M, 0.58 GB): the product with K 9.4-10.3 ms;
the factor's application was 69-73 ms through LinearSolver::solve (its backward-error check and
residual record are two more products with K+) and is 47-52 ms through apply_factor (the factor
once: ~27 % less per GMRES iteration); a float32 copy of the factor (apply_precision = "single")
43 ms, but 36 % more GMRES iterations (152 against 112 on the first 6 solves), no faster in total.
Two threads for the product with K took 2.5x the CPU of one there (newton.cpp kGmresThreads = 1).
First 6 solves of T5 (16 Newton, 112 GMRES iterations in both): main 27.1-27.6 s CPU, round 7
24.9-26.3 s (same load); first 12 (37 Newton, 427 GMRES, 2 factorizations in both), one after the
other at load 4.4: main 87.6 s wall / 81.3 s CPU, round 7 84.6 s / 62.3 s (GMRES 62.1 -> 54.2 s wall);
alone at load 2.7: 48.0 s wall / 48.1 s CPU. Forces within 9.0e-14 relative of main's.
"""
from __future__ import annotations

import json
import os
import pathlib
import tempfile
import time

import numpy as np

from myoscale import _validate, coupling
from myoscale.config import parse_config
from myoscale.demo import DEMO_CONFIG
from myoscale.excitation import monodomain as md
from myoscale.mechanics import MechanicsModel, NewtonOptions, fixed, make_material
from myoscale.mechanics.linear_solvers import SolverOptions
from myoscale.meshfree.rk import grid_nodes
from myoscale.runner import run_config

QUICK = (DEMO_CONFIG.replace("intervals = [5.0, 10.0, 15.0]", "intervals = [10.0]\nstop = 3.0\nt_end = 3.0")
         .replace("shape = [4, 15, 4]", "shape = [3, 5, 3]").replace("junction_y = 6.0", "junction_y = 1.0")
         .replace("point = [0.3, 3.0, 0.3]", "point = [0.3, 0.5, 0.3]"))


def _model(shape, spacing, activation=None, threads=1):
    ns = grid_nodes(shape, spacing, dilation=1.5)
    return MechanicsModel(ns, make_material("blemker_muscle", {}), fibres=np.tile([0.0, 1.0, 0.0], (ns.n_nodes, 1)),
                          activation=activation, threads=threads)


def _conditions(model):
    y = model.nodeset.nodes[:, 1]
    lo, hi = y.min(), y.max()
    return [fixed(lambda x: np.isclose(x[:, 1], lo), "y_min"), fixed(lambda x: np.isclose(x[:, 1], hi), "y_max")]


def demo(quick: bool) -> dict:
    text = QUICK if quick else DEMO_CONFIG
    cfg = parse_config(text, source="bench")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = run_config(cfg, os.path.join(tmp, "out"), report=None)
        wall = time.perf_counter() - t0
        out = os.path.join(tmp, "out")
        with open(os.path.join(out, "timing.json")) as fh:
            stages = json.load(fh)["stages"]
        tag = next(iter(res["summary"]["max_force_N"]))
        with np.load(os.path.join(out, f"calcium_{tag}.npz")) as f:
            alpha = np.array(f["alpha"])
        with np.load(os.path.join(out, f"mechanics_{tag}.npz")) as f:
            force, times = np.array(f["force"]), np.array(f["times"])
    T = times.size
    seq_s = stages[tag]["mechanics"] / T
    # reference in the same run: independent solves from u = 0 at some of the same output times
    shape, spacing = tuple(cfg["model"]["shape"]), tuple(cfg["model"]["spacing"])
    picks = sorted({T // 4, T // 2, T - 1})
    ref_s, diffs = [], []
    for k in picks:
        t1 = time.perf_counter()
        model = _model(shape, spacing, activation=alpha[k], threads=cfg["solver"]["threads"] or None)
        r = model.solve(_conditions(model), options=NewtonOptions(load_steps=4, store_states=False,
                                                                   threads=cfg["solver"]["threads"] or None))
        ref_s.append(time.perf_counter() - t1)
        diffs.append(abs(r.reactions["y_max"][-1, 1] - force[k]) / max(abs(force[k]), 1e-300))
    per_stage = {s: float(sum(stages[t][s] for t in stages if s in stages[t])) for s in ("excitation", "calcium",
                                                                                            "mechanics")}
    return {
        "params": {"config": "myoscale.demo.DEMO_CONFIG" + (" (quick: 3 x 5 x 3, 3 ms)" if quick else ""),
                   "nodes": int(np.prod(shape)), "intervals_ms": cfg["stimulation"]["intervals"],
                   "output_times": T, "reference_output_times": picks},
        "figures": {"end_to_end_s": wall, "stage_s": per_stage, "outputs_s": stages["outputs"]["seconds"],
                    "sequence_s_per_output": seq_s, "reference_s_per_output": float(np.mean(ref_s)),
                    "reference_relative_force_difference_max": float(max(diffs)),
                    "pipe1_strictly_decreasing": res["summary"]["pipe1_strictly_decreasing"],
                    "load_average_1min_at_end": os.getloadavg()[0]},
        "ratios": {"reference_over_sequence_s_per_output": float(np.mean(ref_s)) / seq_s,
                   "mechanics_share_of_stages": per_stage["mechanics"] / sum(per_stage.values())},
        "notes": (f"demo end to end {wall:.1f} s: excitation {per_stage['excitation']:.1f} s, calcium "
                  f"{per_stage['calcium']:.2f} s, mechanics {per_stage['mechanics']:.1f} s ({seq_s * 1e3:.0f} ms per "
                  f"output time; an independent solve from u = 0 takes {np.mean(ref_s) * 1e3:.0f} ms)."),
    }


#: Newton iterations per interval of the measured full run (examples/pipeline.toml, idle machine,
#: 2026-12-18: T5 / T10 / T15 over 201 output times each); the extrapolation's iteration counts
FULL_RUN_ITERATIONS = (282, 293, 281)  # the idle full run of 2026-12-18 08:26 UTC (examples/pipeline.toml)
EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "pipeline.toml"


def _t5_activation(mono, jy: float, n_exc_ms: float = 2.0):
    """(excitation result, activation at the 0.3 ms outputs to 60 ms) of the pipeline's T5 interval:
    every node's pulses = its first arrival (one wave from the slab at jy, n_exc_ms of excitation) +
    t_i (in the full run each later pulse follows the first by t_i within 4 us), through the pipeline's
    own calcium stage."""
    ex = coupling.excite(mono, [md.slab(1, jy - 0.5, jy + 0.5)], t_end=n_exc_ms, event_times=[0.0], event_zones=[0])
    first = ex.pulses.times[ex.pulses.indptr[:-1]]
    ev = coupling.stimulus_times(5.0, 40.0)
    n = first.size
    pulses = coupling.ArrivalLists(np.arange(n + 1, dtype=np.int64) * ev.size, (first[:, None] + ev[None, :]).ravel())
    return ex, coupling.activation_at_outputs(pulses, 60.0, output_interval=0.3)


def mechanics_interval(quick: bool) -> dict:
    """One whole interval's mechanics (T5: 201 output-time solves, 0-60 ms) at the 3D-1 size (--quick
    4 x 9 x 4, 40 outputs) on the pipeline's activation (_t5_activation), with the defaults and, IN THE
    SAME RUN, with NewtonOptions.refactor_excess = 0 (the factor refreshed by the 30-iteration
    threshold alone, the policy before issue 19's round 8), and the reference the sequence replaces:
    independent solves from u = 0 at two of the output times. Wall and CPU seconds, Newton and GMRES
    iterations, factorizations, and the forces' largest relative differences. Measured idle
    (2026-12-18 08:40 UTC, 780ec95): the defaults 145.6 s wall / 264 s CPU (282 Newton, 957 GMRES
    iterations, 11 factorizations) against 245.6 s / 467 s with refactor_excess = 0 (285, 4,063, 2):
    1.69x wall; forces within 1.4e-8 relative; an independent solve from u = 0 11.2 s against
    0.72 s per output time of the sequence (15.4x), the same force to 4.3e-12."""
    shape = (4, 9, 4) if quick else (21, 29, 17)
    spacing = (0.3, 0.5, 0.3)
    n_out = 40 if quick else 201
    mono = md.Monodomain.box(shape, spacing, fibres=[0.0, 1.0, 0.0])
    _, act = _t5_activation(mono, min(12.0, (shape[1] - 1) * spacing[1] - 1.0))
    model = _model(shape, spacing, threads=None)
    conds = _conditions(model)
    runs = {}
    # a warm-up (2 output times: thread pools, first-touch memory), so that neither timed run pays it
    model.sequence(conds, act.times[:2], act.alpha[:2], options=NewtonOptions(threads=None, method="newton_krylov"),
                   store="none")
    # newton_krylov: what "auto" picks at the full size (>= 4096 nodes), forced for --quick's box
    for name, opts in (("default", NewtonOptions(threads=None, method="newton_krylov")),
                       ("excess_off", NewtonOptions(threads=None, method="newton_krylov", refactor_excess=0.0))):
        t0, c0 = time.perf_counter(), time.process_time()
        seq = model.sequence(conds, act.times[:n_out], act.alpha[:n_out], options=opts, store="none")
        runs[name] = (seq, time.perf_counter() - t0, time.process_time() - c0)
    fig = {}
    for name, (seq, wall, cpu) in runs.items():
        fig[name] = {"wall_s": wall, "cpu_s": cpu, "newton_iterations": int(seq.iterations.sum()),
                     "krylov_iterations": int(seq.krylov_iterations.sum()),
                     "refactorizations": int(seq.refactorizations.sum()),
                     "assembly_s": float(seq.assembly_seconds.sum()), "factorize_s": float(seq.factorize_seconds.sum()),
                     "solve_s": float(seq.solve_seconds.sum())}
    f0, f1 = (runs[k][0].reactions["y_max"][:, 1] for k in ("default", "excess_off"))
    # the reference the sequence replaces, in the same run: independent solves from u = 0 (the model built
    # with that output time's activation, ramped over 4 load steps) at two of the output times
    picks = [n_out // 10, n_out // 2]
    ref_s, ref_diff = [], []
    for k in picks:
        t1 = time.perf_counter()
        ref_model = _model(shape, spacing, activation=act.alpha[k], threads=None)
        r = ref_model.solve(_conditions(ref_model), options=NewtonOptions(load_steps=4, store_states=False, threads=None))
        ref_s.append(time.perf_counter() - t1)
        ref_diff.append(abs(r.reactions["y_max"][-1, 1] - f0[k]) / abs(f0[k]))
    d, o = fig["default"], fig["excess_off"]
    fig["reference"] = {"output_indices": picks, "s_per_solve": float(np.mean(ref_s)),
                        "max_relative_force_difference": float(max(ref_diff))}
    return {
        "params": {"shape": shape, "nodes": int(np.prod(shape)), "outputs": n_out},
        "figures": {**fig, "max_relative_force_difference": float(np.max(np.abs(f0 - f1)) / np.max(np.abs(f1))),
                    "load_average_1min_at_end": os.getloadavg()[0]},
        "ratios": {"excess_off_over_default_wall": o["wall_s"] / d["wall_s"],
                   "excess_off_over_default_cpu": o["cpu_s"] / d["cpu_s"],
                   "excess_off_over_default_krylov": o["krylov_iterations"] / max(d["krylov_iterations"], 1),
                   "reference_over_sequence_s_per_output": float(np.mean(ref_s)) / (d["wall_s"] / n_out)},
        "notes": (f"T5 mechanics, {n_out} outputs: {d['wall_s']:.0f} s wall with the defaults ({d['refactorizations']} "
                  f"factorizations, {d['krylov_iterations']} GMRES iterations) against {o['wall_s']:.0f} s with "
                  f"refactor_excess = 0 ({o['refactorizations']}, {o['krylov_iterations']}); an independent solve "
                  f"from u = 0 takes {np.mean(ref_s):.1f} s against {d['wall_s'] / n_out:.2f} s per output time."),
    }


def full_estimate(quick: bool) -> dict:
    shape = (4, 9, 4) if quick else (21, 29, 17)
    spacing = (0.3, 0.5, 0.3)
    n_exc_ms = 2.0  # one wave across the box (the full box: the last node fires at 1.42 ms)
    n_solves = 8 if quick else 40  # the first output times of T5: the rise of the twitch (2-4 iterations each)
    t0 = time.perf_counter()
    mono = md.Monodomain.box(shape, spacing, fibres=[0.0, 1.0, 0.0])
    t_mono = time.perf_counter() - t0
    ymax = (shape[1] - 1) * spacing[1]
    jy = min(12.0, ymax - 1.0)
    t0 = time.perf_counter()
    mono.stability("S3")  # lambda_max by power/Lanczos iteration: once per interval, not per step
    t_stab = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    ex, act = _t5_activation(mono, jy, n_exc_ms)
    t_exc = max(time.perf_counter() - t0 - t_stab, 0.0)  # the steps alone
    c_exc = max(time.process_time() - c0 - t_stab, 0.0)  # CPU (all threads); the stability run counted as wall
    n = ex.pulses.indptr.size - 1
    t0 = time.perf_counter()
    model = _model(shape, spacing, threads=None)
    t_mech_build = time.perf_counter() - t0
    conds = _conditions(model)
    mech = parse_config(EXAMPLE.read_text(), source="bench")["mechanics"]  # the pipeline's mechanics defaults
    opts = NewtonOptions(threads=None, solver_options=SolverOptions(apply_precision=mech["apply_precision"]))
    t0, c0 = time.perf_counter(), time.process_time()
    seq = model.sequence(conds, act.times[:n_solves], act.alpha[:n_solves], options=opts, store="none",
                         blas_threads=mech["blas_threads"] or None)
    t_seq, c_seq = time.perf_counter() - t0, time.process_time() - c0
    # the same first output times with the other OpenBLAS pool size (1 thread, or the library's own when
    # the pipeline sets 1), in the same run: SequenceOptions::blas_threads
    n_cmp = min(4 if quick else 12, n_solves)
    other = None if mech["blas_threads"] == 1 else 1
    c1 = time.process_time()
    cmp_seq = model.sequence(conds, act.times[:n_cmp], act.alpha[:n_cmp], options=opts, store="none",
                             blas_threads=other)
    c_cmp = time.process_time() - c1
    same = bool(np.array_equal(cmp_seq.iterations, seq.iterations[:n_cmp]))
    # per output time: seconds = a + b x Newton iterations, outside the factorizations (fitted on the window)
    # (method newton_krylov, >= 4096 nodes: K+ factorizations apart; direct: one per iteration, in b)
    it = seq.iterations.astype(float)
    n_fact = int(seq.refactorizations.sum())
    rest = seq.seconds - seq.factorize_seconds if n_fact else seq.seconds
    a, b = np.linalg.lstsq(np.column_stack([np.ones_like(it), it]), rest, rcond=None)[0]
    t_fact = float(seq.factorize_seconds.sum()) / n_fact if n_fact else 0.0
    cpu_over_wall = c_seq / t_seq
    # the full run: 3 intervals of 201 output times with FULL_RUN_ITERATIONS, one K+ factorization per
    # interval at its start and the policy's refreshes at the window's rate
    fact_full = 3 * (1 + (n_fact - 1) * 201 / n_solves) if n_fact else 0.0
    mech_full = 3 * 201 * a + b * sum(FULL_RUN_ITERATIONS) + fact_full * t_fact
    steps_full, solves_full = 3 * _validate.step_count(60.0, ex.dt, "t_end"), 3 * 201
    est = {"excitation_s": t_exc * steps_full / ex.n_steps, "mechanics_s": mech_full,
           "setup_s": t_mono + t_mech_build + 3 * t_stab}
    total = sum(est.values())
    return {
        "params": {"shape": shape, "nodes": int(np.prod(shape)), "measured_excitation_ms": n_exc_ms,
                   "measured_solves": n_solves, "full_steps": steps_full, "full_solves": solves_full,
                   "full_run_iterations": FULL_RUN_ITERATIONS,
                   "formula": "mechanics = 3 x 201 a + b x (full-run Newton iterations) + factorizations x their "
                              "mean seconds; a, b fitted to the window's per-output seconds without factorizations"},
        "figures": {"excitation_s_per_step": t_exc / ex.n_steps, "mechanics_s_per_solve": t_seq / n_solves,
                    "cpu_mechanics_s_per_solve": c_seq / n_solves, "cpu_over_wall_mechanics": cpu_over_wall,
                    "cpu_excitation_s_per_step": c_exc / ex.n_steps,
                    "monodomain_assembly_s": t_mono, "stability_s": t_stab, "mechanics_build_s": t_mech_build,
                    "newton_iterations": seq.iterations.tolist(), "refactorizations": n_fact,
                    "krylov_iterations": int(seq.krylov_iterations.sum()), "linear_backend": seq.linear_backend,
                    "window_assembly_s": float(seq.assembly_seconds.sum()),
                    "window_factorize_s": float(seq.factorize_seconds.sum()),
                    "window_solve_s": float(seq.solve_seconds.sum()), "window_s": t_seq,
                    "blas_threads": mech["blas_threads"], "compared_blas_threads": other or 0,
                    "compared_outputs": n_cmp, "compared_s": float(cmp_seq.seconds.sum()), "compared_cpu_s": c_cmp,
                    "compared_same_iterations": same,
                    "compared_max_relative_force_difference": float(np.max(np.abs(
                        cmp_seq.reactions["y_max"][:, 1] - seq.reactions["y_max"][:n_cmp, 1]) / np.maximum(
                        np.abs(seq.reactions["y_max"][:n_cmp, 1]), 1e-300))),
                    "fit_s_per_output": float(a), "fit_s_per_iteration": float(b), "factorization_s": t_fact,
                    "estimated_full_run_s": est, "estimated_full_run_total_s": total,
                    "estimated_full_run_cpu_s": {"excitation_s": c_exc * steps_full / ex.n_steps,
                                                 "mechanics_s": mech_full * cpu_over_wall},
                    "load_average_1min_at_end": os.getloadavg()[0]},
        "ratios": {"estimated_total_over_15_min_goal": total / 900.0,
                   "mechanics_share_of_estimate": est["mechanics_s"] / total,
                   "compared_blas_over_pipeline_blas_s": float(cmp_seq.seconds.sum() / seq.seconds[:n_cmp].sum())},
        "notes": (f"{n} nodes: excitation {t_exc / ex.n_steps * 1e3:.2f} ms per step; mechanics on the pipeline's T5 "
                  f"activation, the first {n_solves} output times: {t_seq / n_solves:.2f} s per solve ({a:.2f} s + "
                  f"{b:.2f} s per Newton iteration, {n_fact} factorizations of {t_fact:.1f} s); the full §11 run "
                  f"(60000 steps, 603 solves with the measured run's iterations) is ESTIMATED at {total / 60:.1f} min "
                  f"(goal 15 min)."),
    }


def nerve_estimate(quick: bool) -> dict:
    """The nerve stage ([nerve] kind = "grown") at the 3D-1 size (--quick 4 x 9 x 4): the §2.2 tree
    serving every node (seed 0, root at the top face's middle at y = 12, l = 1 cm), area-matched,
    resampled at dx = 0.1; 2000 tree steps timed (area-matched and, in the same run, unit areas: the
    step cost must not depend on the areas) and extrapolated to the run: 3 intervals x 600 S1 units
    (60 ms) at 0.9 x the tree's bound -- an estimate, stated as such."""
    from myoscale import _core
    from myoscale.excitation import cable_tree as ct
    from myoscale.excitation import fitzhugh_nagumo as fhn

    shape = (4, 9, 4) if quick else (21, 29, 17)
    spacing = np.array([0.3, 0.5, 0.3])
    nodes = np.stack(np.meshgrid(*[np.arange(n) * h for n, h in zip(shape, spacing)], indexing="ij"),
                     -1).reshape(-1, 3)
    top = (np.asarray(shape) - 1) * spacing
    jy = min(12.0, top[1] - 1.0)
    t0 = time.perf_counter()
    tree = ct.grow_tree(nodes, seed=0, root=(top[0] / 2, jy, top[2]), direction=(0, 0, -1), segment_length=1.0)
    t_grow = time.perf_counter() - t0
    matched = ct.area_matched(tree)
    g = ct.resample(matched, 0.1)
    t_setup = time.perf_counter() - t0
    p = fhn.parameter_set("S1")
    dt = 0.9 * ct.stability_bound(g, p)["dt"]
    steps = 200 if quick else 2000
    per_step = {}
    for name, t in (("matched", g), ("unit", ct.resample(tree, 0.1))):
        v, w = np.full(len(t), 1.2), np.full(len(t), -0.625)
        t1, c1 = time.perf_counter(), time.process_time()
        n = _core.tree_fhn_advance(p, t, dt, 0.1, v, w, steps)
        per_step[name] = ((time.perf_counter() - t1) / n, (time.process_time() - c1) / n)
    full_steps = 3 * 600.0 / dt
    est = per_step["matched"][0] * full_steps
    return {
        "params": {"shape": shape, "muscle_nodes": int(nodes.shape[0]), "timed_steps": steps, "dt_S1": dt,
                   "full_steps": full_steps},
        "figures": {"tree_nodes": len(tree), "endings": int(len(tree.endings)), "grid_nodes": len(g),
                    "growth_s": t_grow, "setup_s": t_setup, "s_per_step_wall": per_step["matched"][0],
                    "s_per_step_cpu": per_step["matched"][1], "estimated_nerve_stage_s": est,
                    "estimated_nerve_stage_cpu_s": per_step["matched"][1] * full_steps,
                    "load_average_1min_at_end": os.getloadavg()[0]},
        "ratios": {"estimated_nerve_stage_over_15_min_goal": est / 900.0,
                   "matched_over_unit_areas_s_per_step": per_step["matched"][0] / per_step["unit"][0]},
        "notes": (f"{len(g)} tree grid nodes, dt = {dt:.3g} (0.9 x the bound of the shortest branch): "
                  f"{per_step['matched'][0] * 1e3:.3f} ms per step, the nerve stage of 3 intervals ESTIMATED at "
                  f"{est / 60:.1f} min ({full_steps:.3g} steps)."),
    }


def motor_units(quick: bool) -> dict:
    """examples/pipeline_motor_units_small.toml end to end (--quick: drives 5 and 35, to 6 ms), and IN THE
    SAME RUN the reference its per-unit force replaces: each unit solved ALONE (only its nodes' alpha)
    at two output times of the highest drive, from u = 0 in 4 load steps. Ratios: the units alone
    summed over the total F (force is not additive: < 1 means the whole is more than its parts), each
    unit's alone/share, and the seconds of the U solo solves over the one sequence solve per output."""
    import tomllib

    from myoscale.mechanics import fixed as fixed_bc
    from myoscale.studies.voxel_mechanics import _box, _material

    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples",
                        "pipeline_motor_units_small.toml")
    with open(path, "rb") as fh:
        doc = tomllib.load(fh)
    doc["recording"] = {"vtk": False, "figures": False}
    if quick:
        doc["motor_units"]["drive"] = [5.0, 35.0]
        doc["stimulation"].update(stop=6.0, t_end=6.0)
    cfg = parse_config(doc, base_dir=os.path.dirname(path), source="bench")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "out")
        t0, c0 = time.perf_counter(), time.process_time()
        res = run_config(cfg, out, report=None)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        with open(os.path.join(out, "timing.json")) as fh:
            stages = json.load(fh)["stages"]
        tag = max(res["summary"]["max_force_N"], key=lambda t: float(t[1:].replace("p", ".")))
        with np.load(os.path.join(out, f"calcium_{tag}.npz")) as f:
            alpha = np.array(f["alpha"])
        with np.load(os.path.join(out, f"mechanics_{tag}.npz")) as f:
            force = np.array(f["force"])
        with np.load(os.path.join(out, f"motor_units_{tag}.npz")) as f:
            labels, weights = np.array(f["labels"]), np.array(f["weights"])
    v = cfg.values
    U = int(v["motor_units"]["count"])
    share = coupling.unit_forces(force, alpha, labels, weights, U)
    built = _box(v["model"])
    mech = MechanicsModel(built.nodeset, {1: _material(v["materials"]["muscle"])}, labels=built.labels,
                          fibres=built.fibres, threads=1)
    conds = [fixed_bc(built.sets[s], s) for s in v["mechanics"]["fixed"]]
    T = force.size
    picks = sorted({T // 2, T - 1})
    sums, ratios, solo_s = [], [], []
    for k in picks:
        alone = np.zeros(U)
        for u in range(U):
            a = np.where(labels == u, alpha[k], 0.0)
            t1 = time.perf_counter()
            r = mech.sequence(conds, np.array([0.0, 1.0]), np.vstack([np.zeros_like(a), a]), store="none",
                              options=NewtonOptions(load_steps=4, threads=1))
            solo_s.append(time.perf_counter() - t1)
            alone[u] = r.reactions[v["mechanics"]["force_plane"]][-1, 1]
        sums.append(float(alone.sum() / force[k]))
        on = share[k] > 0
        ratios += (alone[on] / share[k][on]).tolist()
    seq_s = stages[tag]["mechanics"] / T
    return {
        "params": {"config": "examples/pipeline_motor_units_small.toml" + (" (quick: drives 5, 35; 6 ms)" if quick
                                                                          else ""),
                   "units": U, "drives": v["motor_units"]["drive"], "output_times": T, "reference_output_times": picks},
        "figures": {"end_to_end_s": wall, "end_to_end_cpu_s": cpu, "max_force_N": res["summary"]["max_force_N"],
                    "sequence_s_per_output": seq_s, "solo_solve_s": float(np.mean(solo_s)),
                    "alone_sum_over_total": sums, "alone_over_share_range": [min(ratios), max(ratios)],
                    "load_average_1min_at_end": os.getloadavg()[0]},
        "ratios": {"alone_sum_over_total_min": min(sums),
                   "solo_solves_over_sequence_s_per_output": U * float(np.mean(solo_s)) / seq_s},
        "notes": (f"{U} units: the units solved alone sum to {min(sums):.3f}-{max(sums):.3f} of F at the highest "
                  f"drive; a unit alone / its share {min(ratios):.2f}-{max(ratios):.2f}. The share "
                  f"(coupling.unit_forces) costs nothing beyond the one solve; solving every unit alone would cost "
                  f"{U * np.mean(solo_s) / seq_s:.1f}x the sequence's seconds per output time."),
    }


BENCHMARKS = {"pipeline_demo": demo, "pipeline_full_estimate": full_estimate, "pipeline_nerve_estimate": nerve_estimate,
              "pipeline_motor_units": motor_units, "pipeline_mechanics_interval": mechanics_interval}
