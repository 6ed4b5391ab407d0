"""An isometric twitch: a muscle block whose activation rises and falls in time, solved as a
quasi-static sequence (SPEC.md §8 solver; §11 step 6; issue 12).

What it shows
    A block of active muscle (blemker_muscle set, fibres along z) held at both ends
    (z = 0 and z = L fixed: isometric). The activation is uniform and follows a twitch
    shape alpha(t) = alpha_max sin^2(pi t / T) over T = 30 ms, sampled at the output
    times (every 0.3 ms in the full run). At every output time the mechanics problem is
    solved from the previous state, with the activation going from its previous value to
    the new one (myoscale.mechanics.MechanicsModel.sequence); the discretization (RK
    shape functions, SCNI gradients, sparsity pattern) is built once.

    * The reaction at the held end z = L follows the activation: the fibres pull both
      ends in, so the constraint there pulls the body out (+z); it peaks with alpha.
    * Warm starts against the old way (a model rebuilt with the activation of that time
      and solved from u = 0 with the activation ramped over load steps): the same
      reactions to the Newton tolerance, at a fraction of the Newton iterations and time.
    * Resuming: the run is stopped halfway, its checkpoint written to the output folder,
      read back and resumed on a fresh model: the second half equals the uninterrupted
      run bit for bit.

Run it (from the repository root, after ``pip install .``, or with
``PYTHONPATH=python`` in a developer build)::

    python examples/activation_sequence.py                        # writes myoscale-out/activation_sequence/
    python examples/activation_sequence.py --small --out /tmp/x   # 4 x 4 x 6 nodes, 12 output times (the test)

Output: ``activation_sequence.png`` (alpha, reaction and Newton iterations against t),
``activation_sequence.json`` (the numbers) and ``checkpoint.npz`` (the halfway checkpoint).
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from myoscale import meshfree as mf
from myoscale.mechanics import MechanicsModel, NewtonOptions, SequenceCheckpoint, fixed
from myoscale.plots.mechanics import sequence_figure

NAME = "activation_sequence"
ALPHA_MAX = 0.3          # peak activation
T_TWITCH = 30.0          # ms
SPACING = 0.25           # cm
FULL = dict(shape=(6, 6, 11), n_out=100, compare=5)
SMALL = dict(shape=(4, 4, 6), n_out=12, compare=3)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true", help="4 x 4 x 6 nodes, 12 output times (the test runs this)")
    p.add_argument("--threads", type=int, default=2, help="threads for assembly (default 2)")
    return p.parse_args(argv)


def block(shape, activation=None, threads=2):
    nodes = mf.grid_nodes(shape, SPACING)
    fibres = np.tile([0.0, 0.0, 1.0], (nodes.n_nodes, 1))
    return MechanicsModel(nodes, "blemker_muscle", fibres=fibres, activation=activation, threads=threads)


def conditions(length):
    return [fixed(lambda x: np.isclose(x[:, 2], 0.0), "base"), fixed(lambda x: np.isclose(x[:, 2], length), "top")]


def main(argv=None) -> dict:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    size = SMALL if args.small else FULL
    shape, n_out = size["shape"], size["n_out"]
    length = SPACING * (shape[2] - 1)
    options = NewtonOptions(load_steps=4, threads=args.threads)

    # 1. The block, built once; the output times and the twitch activation at each.
    model = block(shape, threads=args.threads)
    n = model.n_nodes
    times = T_TWITCH * np.arange(1, n_out + 1) / n_out
    alpha = ALPHA_MAX * np.sin(np.pi * times / T_TWITCH) ** 2
    fields = np.repeat(alpha[:, None], n, axis=1)

    # 2. The sequence: each output time from the previous state, alpha_prev -> alpha(t).
    t_seq = time.perf_counter()
    seq = model.sequence(conditions(length), times, fields, options=options, store="all")
    t_seq = time.perf_counter() - t_seq
    if not seq.completed:
        raise RuntimeError(f"{NAME}: the sequence stopped: {seq.message}")
    force = seq.reactions["top"][:, 2]

    # 3. The old way at a few output times: rebuild the model, ramp the activation from zero.
    #    (Not at the last one, where alpha ~ 1e-33: with nothing else loading the body, a plain
    #    solve's reference force is that tiny active force, below the residual's round-off.)
    picks = np.unique(np.linspace(0, n_out - 2, size["compare"]).round().astype(int))
    rebuilt_force, rebuilt_iterations, t_rebuilt = [], [], 0.0
    for k in picks:
        t1 = time.perf_counter()
        ref = block(shape, fields[k], threads=args.threads).solve(conditions(length), options=options)
        t_rebuilt += time.perf_counter() - t1
        if not ref.converged:
            raise RuntimeError(f"{NAME}: the rebuilt solve at t = {times[k]:g} ms failed: {ref.message}")
        rebuilt_force.append(float(ref.reactions["top"][-1, 2]))
        rebuilt_iterations.append(int(ref.step_iterations.sum()))
    rebuilt_force = np.array(rebuilt_force)
    force_diff = float(np.max(np.abs(rebuilt_force - force[picks])) / np.max(np.abs(force)))

    # 4. Stop halfway, write the checkpoint, resume on a fresh model: the same bits.
    half = n_out // 2
    first = model.sequence(conditions(length), times, fields, options=options, store="none",
                           progress=lambda done, total: done < half)
    path = first.checkpoint.save(os.path.join(args.out, "checkpoint.npz"))
    rest = block(shape, threads=args.threads).sequence(conditions(length), times, fields, options=options,
                                                      store="all", checkpoint=SequenceCheckpoint.read(path))
    resumed_identical = bool(np.array_equal(rest.states, seq.states[half:]) and
                             np.array_equal(rest.reactions["top"], seq.reactions["top"][half:]))

    peak = int(np.argmax(np.abs(force)))
    result = {
        "n_nodes": int(n),
        "shape": list(shape),
        "output_times": int(n_out),
        "alpha_max": ALPHA_MAX,
        "twitch_ms": T_TWITCH,
        "peak_force": float(force[peak]),
        "peak_time": float(times[peak]),
        "peak_alpha_time": float(times[int(np.argmax(alpha))]),
        "force_final": float(force[-1]),
        "sequence_iterations_mean": float(seq.iterations.mean()),
        "sequence_cutbacks": int(seq.cutbacks.sum()),
        "sequence_seconds_per_output": float(t_seq / n_out),
        "compared_outputs": picks.tolist(),
        "rebuilt_force": rebuilt_force.tolist(),
        "sequence_force_at_compared": force[picks].tolist(),
        "force_relative_difference": force_diff,
        "rebuilt_iterations_mean": float(np.mean(rebuilt_iterations)),
        "rebuilt_seconds_per_output": float(t_rebuilt / picks.size),
        "resumed_at": int(half),
        "resumed_identical": resumed_identical,
        "small": bool(args.small),
    }

    # 5. Plot and write the numbers.
    fig = sequence_figure(seq, alpha, "top", 2, title=f"isometric twitch, {n} nodes", marks=[times[half - 1]])
    fig.savefig(os.path.join(args.out, NAME + ".png"), dpi=110)
    with open(os.path.join(args.out, NAME + ".json"), "w") as fh:
        json.dump({"spec": "SPEC.md §8, §11 step 6; issue 12 quasi-static sequences",
                   "units": "lengths cm, forces N, times ms", **result}, fh, indent=2)
    result["seconds"] = time.perf_counter() - t0

    print(f"{NAME}: {n} nodes {shape}, alpha = {ALPHA_MAX:g} sin^2(pi t / {T_TWITCH:g} ms), {n_out} output times")
    print(f"  peak reaction at z = L: {force[peak]:.5f} N at t = {times[peak]:g} ms (alpha peaks at "
          f"{result['peak_alpha_time']:g} ms)")
    print(f"  sequence: {seq.iterations.mean():.1f} Newton iterations and {1e3 * t_seq / n_out:.0f} ms per output "
          f"time; rebuilt + ramped from zero: {np.mean(rebuilt_iterations):.1f} iterations and "
          f"{1e3 * t_rebuilt / picks.size:.0f} ms")
    print(f"  reactions of the two ways differ by {force_diff:.1e} of the peak; resumed at output {half}: "
          f"{'bit-identical' if resumed_identical else 'DIFFERENT'}")
    print(f"  wrote {args.out}/{NAME}.png, {NAME}.json, checkpoint.npz ({result['seconds']:.1f} s)")
    return result


if __name__ == "__main__":
    main()
