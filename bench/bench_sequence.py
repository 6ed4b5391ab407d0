"""Quasi-static mechanics sequences (issue 12; SPEC.md §11 step 6): per output time.

mechanics_sequence: an isometric block of active muscle (blemker_muscle, fibres along z,
both z faces fixed; voxel spacing 0.1 cm; full run 22^3 = 10,648 nodes, the 3D-1 size;
--quick 6^3 = 216), activation uniform and rising by 5 % per output time from 0.1.

* sequence: MechanicsModel.sequence from the state at alpha = 0.1, each output time from the
  previous state (alpha_prev -> alpha_new, loads at full value); the model (RK shape
  functions, SCNI gradients, sparsity pattern) is built once, outside the timing.
* reference (same run): for some of the same output times, what the pipeline had to do
  before: build the model with that activation and solve from u = 0, the activation ramped
  over load steps (4, the examples' setting).

Figures: seconds (wall and CPU) and Newton iterations per output time of both, GMRES iterations
and refactorizations per output time of the sequence; ratios (> 1: the sequence faster):
reference seconds / sequence seconds per output time, and iterations likewise. With default
options the 3D-1 size runs newton_krylov (NewtonOptions.method "auto"), keeps the projected
tangent's factor across output times (sequence_refactor_every = 0: the Krylov-count policy
alone) and starts each Newton solve from the extrapolation of the last two output states
(mechanics/sequence.hpp): one Newton iteration per output time from the third on.

Measured 2026-12-17 (issue 15, round 4; 22^3 = 10,648 nodes, 8 output times, default options,
shared 2-core machine at load 16-17): 2.02 s CPU per output time over all 8 (the first one holds
the K+ assembly and factorization: 85 s wall of the 197 s), 15.8 s wall per output after the first
at that load; Newton iterations [2, 2, 1, 1, 1, 1, 1, 1], GMRES iterations [3, 5, 2, 3, 3, 3, 3, 3],
one refactorization (output 0); rebuilt model + ramp from u = 0: 225.9 s (9.2x the sequence's
per-output time in the same run); reactions equal to 6.5e-11. The same machine an hour earlier,
main 76b9904 with sequence_refactor_every = 1000 (its best setting; default 1 refactors every
output): 5.43 s CPU per output time over 6, two Newton iterations at every output time.

Measured 2026-12-17 (round 5, main d8a578d, the same block and options over 24 output times, alpha
0.1 x 1.05^k; a script calling this file's helpers; shared machine, load 16-17): 34.9 s CPU over the
24 = 1.45 s CPU per output time including the first (its K+ factorization: 26 s wall of 95 s), ~1.10 s
CPU per output after the first (CPU split by the wall shares); 3.96 s wall per output at that load;
Newton iterations 2, 2, then 1 at every output; GMRES 2-5 per output; one refactorization (output 0).
The <= 1.5 s goal (issue 15) holds in CPU time; the idle wall time was not measured.
"""
from __future__ import annotations

import os
import time

import numpy as np

from myoscale.mechanics import MechanicsModel, NewtonOptions, fixed
from myoscale.meshfree.rk import grid_nodes

SPACING = 0.1  # cm
LAW = "blemker_muscle"
ALPHA0, GROWTH = 0.1, 1.05


def _model(n_side: int, activation=None) -> MechanicsModel:
    nodes = grid_nodes((n_side,) * 3, SPACING, dilation=1.5)
    fib = np.tile([0.0, 0.0, 1.0], (nodes.n_nodes, 1))
    return MechanicsModel(nodes, LAW, fibres=fib, activation=activation, threads=None)


def _conditions(n_side: int):
    top = SPACING * (n_side - 1)
    return [fixed(lambda x: np.isclose(x[:, 2], 0.0), "base"), fixed(lambda x: np.isclose(x[:, 2], top), "top")]


def sequence(quick: bool) -> dict:
    n_side, n_out, n_ref = (6, 6, 2) if quick else (22, 8, 1)
    opts = NewtonOptions(load_steps=4, store_states=False)
    t0 = time.perf_counter()
    model = _model(n_side, np.full(n_side ** 3, ALPHA0))
    t_build = time.perf_counter() - t0
    N = model.n_nodes
    conds = _conditions(n_side)
    start = model.solve(conds, options=opts)  # the state at alpha0 (not timed as part of the sequence)
    if not start.converged:
        raise RuntimeError(f"mechanics_sequence: the start solve failed: {start.message}")
    alphas = ALPHA0 * GROWTH ** np.arange(1, n_out + 1)
    fields = np.repeat(alphas[:, None], N, axis=1)
    times = 0.3 * np.arange(1, n_out + 1)
    t0, c0 = time.perf_counter(), time.process_time()
    seq = model.sequence(conds, times, fields, options=opts, initial=start.u, initial_activation=np.full(N, ALPHA0),
                         store="none")
    t_seq, c_seq = time.perf_counter() - t0, time.process_time() - c0
    if not seq.completed:
        raise RuntimeError(f"mechanics_sequence: the sequence stopped: {seq.message}")
    ref_s, ref_it, diffs = [], [], []
    for k in range(n_ref):
        t0 = time.perf_counter()
        ref = _model(n_side, fields[k]).solve(conds, options=opts)
        ref_s.append(time.perf_counter() - t0)
        ref_it.append(int(ref.step_iterations.sum()))
        f_ref, f_seq = ref.reactions["top"][-1, 2], seq.reactions["top"][k, 2]
        diffs.append(abs(f_ref - f_seq) / abs(f_ref))
    seq_s = float(t_seq / n_out)
    figures = {
        "nodes": N,
        "unknowns": 3 * N,
        "model_build_s": t_build,
        "sequence_s_per_output": seq_s,
        "sequence_cpu_s_per_output": float(c_seq / n_out),
        "sequence_s_per_output_each": seq.seconds.tolist(),
        "sequence_s_per_output_after_the_first": float(np.mean(seq.seconds[1:])) if n_out > 1 else float("nan"),
        "sequence_krylov_iterations_per_output": seq.krylov_iterations.tolist(),
        "sequence_refactorizations_per_output": seq.refactorizations.tolist(),
        "sequence_iterations_per_output": seq.iterations.tolist(),
        "sequence_cutbacks": int(seq.cutbacks.sum()),
        "reference_s_per_output": float(np.mean(ref_s)),
        "reference_iterations_per_output": ref_it,
        "reaction_relative_difference_max": float(max(diffs)),
        "linear_backend": seq.linear_backend,
        "load_average_1min_at_end": os.getloadavg()[0],
    }
    ratios = {
        "reference_over_sequence_s_per_output": float(np.mean(ref_s)) / seq_s,
        "reference_over_sequence_iterations_per_output": float(np.mean(ref_it)) / float(np.mean(seq.iterations)),
    }
    return {
        "params": {"n_side": n_side, "law": LAW, "alpha0": ALPHA0, "growth_per_output": GROWTH,
                   "output_times": n_out, "reference_solves": n_ref, "load_steps_reference": 4,
                   "spacing_cm": SPACING},
        "figures": figures,
        "ratios": ratios,
        "notes": (f"N = {N} nodes: sequence {seq_s:.2f} s and {np.mean(seq.iterations):.1f} Newton iterations per "
                  f"output time ({seq.linear_backend}); rebuilt model + ramp from u = 0: {np.mean(ref_s):.2f} s and "
                  f"{np.mean(ref_it):.0f} iterations. Memory: the model (RK + SCNI rows) and one tangent and factor "
                  f"as for a plain solve; a stored state is 24 N bytes."),
    }


BENCHMARKS = {"mechanics_sequence": sequence}
