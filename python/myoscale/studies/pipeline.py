"""Study kind ``pipeline`` (``myoscale run CONFIG.toml``): the coupled chain of SPEC.md §11 --
stimulation -> 3D excitation -> per-node pulse times -> calcium -> activation -> quasi-static
mechanics -> force -- for every stimulation interval T_int of the config (rate coding, PIPE-1).

Stages (hand-over decided in :mod:`myoscale.coupling`), per interval ``T<interval>``:

0. nerve (``[nerve] kind = "grown"``; §11 steps 1-2): a §2.2 tree grown (once, from ``nerve.seed``)
   to serve every muscle node, resampled at nerve.dx; its root stimulated at t_S1 = 10 t_i (S1
   units; FTCS at min(nerve.dt_max, 0.9 x the tree's bound)); each ending's NMJ events (§2.1)
   become stimulation events at t_S1/10 ms of its junction zone: a ball of r_s around the
   ending's point on the plane y = junction_y (x, z snapped to the nearest node column, see
   ``coupling.junction_zones``). ``kind = "none"`` (default): the standalone slab below.
1. excitation: 3D FHN (S3, lumped mass, forward Euler, dt = min(0.003, 0.9 dt_c)) on the box,
   the slab |y - junction_y| <= r_s stimulated at t_i = k T_int (t_i < stop) with Is for Ts
   (or the junction zones at the nerve's events); the §2.1 detector at every node gives its
   pulse times.
2. calcium: §3 at every node with its pulse times (s_c = 1e-3, dt_c = 0.003 ms), alpha at the
   output times t_k = k * output_interval (0.3 ms).
3. mechanics: ``MechanicsModel.sequence`` at the output times with alpha per node (the Blemker
   muscle, fixed planes y_min and y_max), each from the previous state; F(t) = the y reaction of
   the force plane (N).

Model sources: ``[model] source = "box"`` (the §11 standalone muscle: every node is muscle, one fibre
direction) or ``"phantom"`` / ``"image"`` (myoscale.studies.voxel_mechanics' VoxelModel with its
[tissues], materials per tissue and the fibre field of the model): the excitation, calcium and motor
units live on the muscle nodes only (the other tissues are passive; alpha 0 there), the mechanics on
every node. The §11 axes are the pipeline's own keys: ``[stimulation] junction_axis`` (the fibre axis;
the junction plane is ``<axis> = junction_y``) and ``[mechanics] force_axis`` (the reaction component
that is F), both "y" by default; inconsistent axes are refused (box: fibre_direction along the axis, the
force plane perpendicular to it; voxel models: the muscle fibres' mean |e_f . axis| >= 0.5, checked
with the junction slab, the fixed sets and the probes right after the model is built, before any stage).

Motor units (``[motor_units] count > 0``; SPEC.md §4, Fuglevand 1993; see :func:`_unit_setup`): one
run per drive level instead of per interval; stage 1 is ``motor_units_E<drive>.npz`` (each unit's
spikes, each node's pulses = its unit's spikes + its latency from a one-stimulus excitation run
``excitation_latency``); each unit's force is its activation-weighted share of the one solve with
all units active (:func:`myoscale.coupling.unit_forces`; on the small example the units solved
alone sum to 0.88-0.90 of F: force does not add up linearly, so a share is no solo force;
``python -m bench pipeline_motor_units``), in
``motor_units.csv`` / ``.json`` / ``.png``.

Results folder (the runner adds the resolved ``config.toml`` first and ``manifest.json`` last):
``force.csv`` / ``force.json`` (F(t) per interval, max F over the run, mean F over [0, stop],
PIPE-1's ordering, pulse counts at the probes, which stimuli fired), ``probes.csv`` (V, [Ca],
alpha at the probes), ``timing.json`` (seconds per stage and interval), the stage outputs
``excitation_T5.npz`` (pulse lists ``indptr``/``times`` in ms, V at the output times, V at the
probes every step), with a tree ``nerve_T5.npz`` (per-ending NMJ events in S1 units as CSR
``ending_indptr``/``ending_times_s1``, the zones and the muscle events) and ``nerve.json``, ``calcium_T5.npz`` ([Ca], alpha at the output times) and
``mechanics_T5.npz`` (F, reactions, Newton iterations, states at the VTK frames) -- each stage can
be rerun alone from the previous one's file (e.g. ``coupling.activation_at_outputs(
ArrivalLists(f["indptr"], f["times"]), t_end)``), VTK series ``pipeline_T5.pvd`` (V, [Ca], alpha,
displacement, Cauchy stress per voxel, arrival time and pulse count) and PNG figures
(``rate_coding.png``, ``probes.png``, ``arrival.png``).

Checkpoints (``<folder>/checkpoints/``): every finished stage, the excitation every
``excitation.checkpoint_every`` steps and the mechanics every ``mechanics.checkpoint_every``
output times. ``myoscale run CONFIG --out DIR --resume`` (or ``myoscale run --resume DIR``)
continues an interrupted run from them; the result is bit-identical to an uninterrupted run
(the excitation state is saved exactly; the mechanics is one sequence that saves its checkpoint
every ``mechanics.checkpoint_every`` output times and goes on with its factor; a resumed run
re-makes that factor at the state it was made at, so the resumed and the uninterrupted run make
the same steps; measured on the full box, T5's first 12 outputs, 1 thread: the old chunks of 4
re-made the factor twice, 78.9 s CPU against 56.1 s in one sequence, with F, u, Newton and GMRES
iterations equal bit for bit). Resume granularity: the last excitation checkpoint, or the last mechanics
checkpoint of the interval (at most checkpoint_every output times are solved again). A run without
--resume starts afresh.

Speed (the full §11 box, 10,353 nodes, the method newton_krylov): the mechanics' time goes to the
GMRES solves (~62-68 % on the first 12 outputs of T5: ~11 GMRES iterations per Newton iteration, each
two triangular solves with the projected tangent's factor), then the assembly (~21-24 %) and the
factorizations (~8-12 %); ``[mechanics] blas_threads = 1`` keeps OpenBLAS's pool from spinning
against the OpenMP threads (first 8-12 outputs, 2 threads: at load 15-18 0.69x the CPU and 0.49x the
wall, at load 9 0.80x and 0.83x, forces within 2.9e-13, the same iterations; the default keeps the
library's own setting, bit-identical to earlier runs; ``python -m bench pipeline_full_estimate``
compares the two in one run: on the idle machine blas_threads = 1 was 1.31x SLOWER, so it pays only
when the cores are shared).

Memory (N nodes, T output times; a tree of M grid nodes and E endings, Z <= the node columns
zones): the tree run ~80 B per grid node, the zone loads 8 B N Z; the monodomain ~18 kB per node, the mechanics ~60 kB per node,
the histories (V, [Ca], alpha) 24 B N T per interval, the stored VTK states 24 B N per frame; with U motor
units: labels and latencies 16 B N, the pulses 8 B per node pulse, the unit forces 8 B T U per drive level
(motor_units.csv); a voxel model adds its SCNI cells (~ the node count) and the muscle index (8 B per muscle node).
"""
from __future__ import annotations

import os
import shutil
import time
from typing import Dict, List

import numpy as np

from .. import _validate
from .. import coupling
from ..errors import InputError, SolverError
from ..runner import study

__all__: list = []  # reached through the runner (myoscale run / myoscale.runner.run_config)

_SECTIONS = ("model", "materials", "solver", "nerve", "excitation", "stimulation", "calcium", "mechanics", "probes",
             "recording", "motor_units", "tissues")
_BOX_PLANES = {"x_min": (0, 0), "x_max": (0, 1), "y_min": (1, 0), "y_max": (1, 1), "z_min": (2, 0),
               "z_max": (2, 1), "bottom": (2, 0), "top": (2, 1)}
BYTES_PER_NODE = 80e3  #: monodomain (~18 kB) + mechanics (~60 kB) per node, checked before the model is built
CHECKPOINTS = "checkpoints"
#: test hook: called as _stop_hook(stage, tag, done) right after each checkpoint is saved
_stop_hook = None


def _extent(model: dict):
    h = np.asarray(model["spacing"], dtype=float)
    return np.zeros(3), (np.asarray(model["shape"]) - 1) * h, h


def _check(values: dict, problems: List[str]) -> None:
    """Cross-key checks of a pipeline config (before any work). A phantom / image model's geometry
    (junction plane, fixed sets, fibres, probes, motor-unit territories) is checked by
    :func:`_check_model` right after it is built, before any stage."""
    model = values["model"]
    st = values["stimulation"]
    name = st["junction_axis"]
    ax = "xyz".index(name)
    box = model["source"] == "box"
    if box and "spacing" not in model:
        problems.append("model.spacing is required with source = 'box' (node spacing, cm; §1.5: [0.3, 0.5, 0.3])")
        return
    if box:
        fd = np.asarray(model["fibre_direction"], dtype=float)
        if not (fd[ax] != 0 and np.count_nonzero(fd) == 1):
            problems.append(f"model.fibre_direction = {model['fibre_direction']} must be along {name} "
                            f"({np.eye(3, dtype=int)[ax].tolist()}, stimulation.junction_axis = {name!r}): the §11 "
                            f"set-up has the fibres along that axis, the junction plane {name} = const and F along it")
        if min(model["shape"]) < 2:
            problems.append(f"model.shape = {model['shape']} needs at least 2 nodes per axis")
        from .voxel_mechanics import box_memory_problems

        problems.extend(box_memory_problems(model, "pipeline", BYTES_PER_NODE))
    elif model["source"] == "image" and not model.get("fibres"):
        problems.append("model.fibres is required with source = 'image': the pipeline's excitation and active "
                        "stress follow the muscle fibres")
    tissue = model["tissue"] if box else "muscle"
    if tissue not in values["materials"]:
        problems.append(f"materials.{tissue} is missing: " + ("every node of the box is {tissue} (model.tissue)"
                        .format(tissue=tissue) if box else "the pipeline excites and activates the muscle nodes"))
    else:
        from .voxel_mechanics import _material

        if not _material(values["materials"][tissue]).uses_activation:
            problems.append(f"materials.{tissue} = {values['materials'][tissue]['set']!r} has no activation term: "
                            "the pipeline's force comes from alpha (use blemker_muscle)")
    if box:
        _check_box(values, problems)
    if st["stop"] > st["t_end"]:
        problems.append(f"stimulation.stop = {st['stop']:g} ms is after stimulation.t_end = {st['t_end']:g} ms")
    if len(set(st["intervals"])) != len(st["intervals"]):
        problems.append(f"stimulation.intervals = {st['intervals']} repeats an interval")
    exc = values["excitation"]
    if exc["rearm_level"] <= exc["threshold"]:
        problems.append(f"excitation.rearm_level = {exc['rearm_level']:g} must be above excitation.threshold = "
                        f"{exc['threshold']:g} (§2.1: downward crossings re-arm above V_re)")
    if exc.get("dt") is not None and exc["dt"] > exc["dt_max"]:
        problems.append(f"excitation.dt = {exc['dt']:g} ms is above excitation.dt_max = {exc['dt_max']:g} ms")
    mech, ca = values["mechanics"], values["calcium"]
    oi = mech["output_interval"]
    for what, step in (("calcium.dt", ca["dt"]), ("excitation.dt", exc.get("dt") or exc["dt_max"])):
        k = round(oi / step)
        if k < 1 or abs(k * step - oi) > 1e-9 * oi:
            problems.append(f"mechanics.output_interval = {oi:g} ms must be a multiple of {what} = {step:g} ms")
    k = round(st["t_end"] / oi)
    if abs(k * oi - st["t_end"]) > 1e-9 * st["t_end"]:
        problems.append(f"stimulation.t_end = {st['t_end']:g} ms must be a multiple of mechanics.output_interval = "
                        f"{oi:g} ms")
    if not mech["fixed"]:
        problems.append("mechanics.fixed is empty: the rigid-body modes would be free")
    if mech["force_plane"] not in mech["fixed"]:
        problems.append(f"mechanics.force_plane = {mech['force_plane']!r} is not one of mechanics.fixed "
                        f"{mech['fixed']} (its reaction is F)")
    if mech["force_axis"] != name:
        problems.append(f"mechanics.force_axis = {mech['force_axis']!r} is not the fibre axis "
                        f"stimulation.junction_axis = {name!r}: F is the fibre component of the reaction (§11)")
    nerve = values.get("nerve") or {}
    if nerve.get("kind") == "grown":
        if name != "y" or not box:
            problems.append(f"nerve.kind = 'grown' with stimulation.junction_axis = {name!r} and model.source = "
                            f"{model['source']!r} is not built: the endings are projected onto a plane y = const of "
                            "a box (coupling.junction_zones)")
        if nerve.get("direction") is not None and not np.linalg.norm(nerve["direction"]) > 0:
            problems.append(f"nerve.direction = {nerve['direction']} must be a non-zero vector")
        if nerve.get("dt") is not None and nerve["dt"] > nerve["dt_max"]:
            problems.append(f"nerve.dt = {nerve['dt']:g} is above nerve.dt_max = {nerve['dt_max']:g} (S1 units)")
        if nerve["rearm_level"] <= nerve["threshold"]:
            problems.append(f"nerve.rearm_level = {nerve['rearm_level']:g} must be above nerve.threshold = "
                            f"{nerve['threshold']:g} (§2.1)")
    mu = values.get("motor_units") or {}
    if mu.get("count", 0) > 0:
        if nerve.get("kind") == "grown":
            problems.append("motor_units.count > 0 with nerve.kind = 'grown' is not built: the tree's endings do not "
                            "belong to units yet (use nerve.kind = 'none', the slab junction)")
        if len(set(mu["drive"])) != len(mu["drive"]):
            problems.append(f"motor_units.drive = {mu['drive']} repeats a level")
        if box:
            _check_units(mu, int(np.prod(model["shape"])), problems)


def _check_box(values: dict, problems: List[str]) -> None:
    """The box's geometry: junction plane, slab, fixed planes, force plane, probes."""
    model, st, mech = values["model"], values["stimulation"], values["mechanics"]
    name = st["junction_axis"]
    ax = "xyz".index(name)
    lo, hi, h = _extent(model)
    jy, r = st["junction_y"], st["radius"]
    if not lo[ax] <= jy <= hi[ax]:
        problems.append(f"stimulation.junction_y = {jy:g} cm is outside the muscle ({name} in [{lo[ax]:g}, "
                        f"{hi[ax]:g}] cm)")
    elif not np.any(np.abs(np.arange(model["shape"][ax]) * h[ax] - jy) <= r):
        problems.append(f"stimulation.radius = {r:g} cm: the slab |{name} - {jy:g}| <= {r:g} cm holds no node "
                        f"({name} spacing {h[ax]:g} cm)")
    for s in mech["fixed"]:
        if s not in _BOX_PLANES:
            problems.append(f"mechanics.fixed: {s!r} is not a plane of the box ({', '.join(_BOX_PLANES)})")
    if mech["force_axis"] == name and mech["force_plane"] in _BOX_PLANES and _BOX_PLANES[mech["force_plane"]][0] != ax:
        problems.append(f"mechanics.force_plane = {mech['force_plane']!r} is not perpendicular to mechanics.force_axis "
                        f"= {mech['force_axis']!r} (the fibres end on the force plane)")
    _check_probes(values["probes"], lo, hi, problems)


def _check_probes(probes, lo, hi, problems: List[str]) -> None:
    box = " x ".join(f"[{a:g}, {b:g}]" for a, b in zip(lo, hi))
    tol = 1e-9 * float(np.max(np.abs(hi)) + 1)
    for i, pr in enumerate(probes):
        x = np.asarray(pr["point"])
        if np.any(x < lo - tol) or np.any(x > hi + tol):
            problems.append(f"probes[{i}].point = {pr['point']} cm is outside the muscle {box} cm")


def _check_units(mu: dict, n: int, problems: List[str]) -> None:
    """Every motor unit needs a territory: count <= nodes and no unit without a node."""
    from .. import motor_units as mus

    if mu["count"] > n:
        problems.append(f"motor_units.count = {mu['count']} is more than the {n} nodes of the muscle (every unit "
                        "needs a territory)")
        return
    per_unit = np.bincount(mus.assign_nodes_to_units(n, mus.fibre_counts(n=mu["count"], R=mu["fibre_ratio"]),
                                                     seed=mu["seed"]), minlength=mu["count"])
    if per_unit.min() == 0:
        problems.append(f"motor_units: unit {int(np.argmin(per_unit)) + 1} of {mu['count']} gets none of the "
                        f"{n} nodes (nodes in proportion to the §4 fibre counts, fibre_ratio = "
                        f"{mu['fibre_ratio']:g}): use fewer units, a smaller fibre_ratio or more nodes")


def _check_model(values: dict, built, muscle: np.ndarray) -> None:
    """A phantom / image model, right after it is built (before any stage): the muscle nodes' fibres along
    stimulation.junction_axis (mean |e . axis| >= 0.5), the junction slab holding muscle nodes, the fixed
    sets and the force plane among the model's sets, probes in the muscle's bounding box, motor-unit
    territories. InputError listing every problem."""
    st, mech = values["stimulation"], values["mechanics"]
    name = st["junction_axis"]
    ax = "xyz".index(name)
    x = built.nodeset.nodes[muscle]
    problems: List[str] = []
    if built.fibres is None:
        problems.append("the model has no fibre field (model.fibres)")
    else:
        align = float(np.mean(np.abs(built.fibres[muscle][:, ax])))
        if align < 0.5:
            problems.append(f"the muscle fibres are not along stimulation.junction_axis = {name!r}: mean "
                            f"|e_f . e_{name}| = {align:.3g} < 0.5 (choose the axis the fibres follow)")
    lo, hi = x.min(axis=0), x.max(axis=0)
    jy, r = st["junction_y"], st["radius"]
    if not np.any(np.abs(x[:, ax] - jy) <= r):
        problems.append(f"stimulation.junction_y = {jy:g} cm: the slab |{name} - {jy:g}| <= {r:g} cm holds no muscle "
                        f"node (muscle {name} in [{lo[ax]:g}, {hi[ax]:g}] cm)")
    for s in mech["fixed"]:
        if s not in built.sets:
            problems.append(f"mechanics.fixed: {s!r} is not a node set of this model ({', '.join(built.sets)})")
    _check_probes(values["probes"], lo, hi, problems)
    mu = values.get("motor_units") or {}
    if mu.get("count", 0) > 0:
        _check_units(mu, int(muscle.size), problems)
    if problems:
        from ..config import ConfigError

        raise ConfigError(problems, source="pipeline model")


# --------------------------------------------------------------------------------------- run
@study("pipeline", sections=_SECTIONS, check=_check, resumable=True,
       doc="the coupled chain of SPEC.md §11 (excitation -> calcium -> activation -> mechanics -> force) "
           "for every stimulation interval (rate coding, PIPE-1)")
def run(config, folder, report, resume: bool = False) -> dict:
    from ..excitation import monodomain as md
    from ..mechanics import MechanicsModel, NewtonOptions, fixed
    from ..mechanics.linear_solvers import SolverOptions
    from .voxel_mechanics import _box, _material

    t_start = time.perf_counter()
    values = config.values
    model, exc, st, ca = values["model"], values["excitation"], values["stimulation"], values["calcium"]
    mech_cfg, rec, solver = values["mechanics"], values["recording"], values["solver"]
    threads = solver["threads"] or None
    d11, d22, d33 = exc["conductivity"]
    conductivity = {"d11": d11, "d22": d22, "d33": d33}
    if model["source"] == "box":
        built, muscle = _box(model), None
        n = built.nodeset.n_nodes
        _validate.memory(f"a pipeline model of {n} nodes", BYTES_PER_NODE * n)
        fd = np.asarray(model["fibre_direction"], dtype=float)
        fd = fd / np.linalg.norm(fd)
        mono = md.Monodomain.box(tuple(model["shape"]), built.spacing, fibres=fd, dilation=model["dilation"],
                                 conductivity=conductivity, threads=threads)
    else:  # a phantom / image: the excitation, calcium and motor units live on the muscle nodes only
        from .voxel_mechanics import _voxel

        built = _voxel(values, report)
        n = built.nodeset.n_nodes
        _validate.memory(f"a pipeline model of {n} nodes", BYTES_PER_NODE * n)
        muscle = np.flatnonzero(built.tissue == "muscle")
        _check_model(values, built, muscle)
        mono = md.Monodomain.voxels(built.nodeset.nodes[muscle], built.spacing, fibres=built.fibres[muscle],
                                    dilation=model["dilation"], conductivity=conductivity, threads=threads)
    enodes = mono.nodes  # the excitation's nodes (the muscle nodes; all nodes of a box)
    stab = mono.stability(exc["fhn_set"], dt=exc.get("dt"), dt_max=exc["dt_max"])  # StabilityError before work
    oi = mech_cfg["output_interval"]
    k_out = _validate.step_count(oi, stab.dt, "mechanics.output_interval")
    if abs(k_out * stab.dt - oi) > 1e-9 * oi:
        raise InputError(f"mechanics.output_interval = {oi:g} ms must be a multiple of the excitation step "
                         f"dt = {stab.dt:g} ms (= min(dt_max, 0.9 dt_c), dt_c = {stab.dt_bound:g} ms)")
    mu = values.get("motor_units") or {"count": 0}
    report(f"pipeline: {n} nodes {tuple(model['shape'])}, excitation dt = {stab.dt:g} ms (bound {stab.dt_bound:g}), "
           + (f"intervals {st['intervals']} ms" if mu["count"] == 0 else f"{mu['count']} motor units, drive "
              f"{mu['drive']}"))
    ckdir = os.path.join(folder.path, CHECKPOINTS)
    if not resume and os.path.isdir(ckdir):
        shutil.rmtree(ckdir)
    os.makedirs(ckdir, exist_ok=True)
    mats = {label: _material(values["materials"][tissue]) for label, tissue in built.tissue_of_label.items()}
    mech = MechanicsModel(built.nodeset, mats, labels=built.labels, fibres=built.fibres, cells=built.cells,
                          threads=threads)
    conditions = [fixed(built.sets[s], s) for s in mech_cfg["fixed"]]
    times = coupling.output_times(st["t_end"], oi)
    T = times.size
    frames = sorted(set(range(0, T, rec["vtk_every"])) | {T - 1}) if rec["vtk"] else []
    options = NewtonOptions(max_iterations=solver["max_iterations"], tol_R=solver["tol_R"], tol_u=solver["tol_u"],
                            max_cutbacks=solver["max_cutbacks"], penalty=solver.get("penalty"),
                            linear_solver=solver["linear_solver"], line_search=solver["line_search"], threads=threads,
                            solver_options=SolverOptions(apply_precision=mech_cfg["apply_precision"]))
    probe_pts = np.array([p["point"] for p in values["probes"]], dtype=float).reshape(-1, 3)
    probe_names = [p.get("name") or f"p{i}" for i, p in enumerate(values["probes"])]
    probe_nodes = np.array([int(np.argmin(np.linalg.norm(enodes - x, axis=1))) for x in probe_pts], dtype=np.int64)
    nerve = values.get("nerve") or {"kind": "none"}
    if nerve["kind"] == "grown":
        tree = _grow_nerve(nerve, built.nodeset.nodes, st, mono, report)
        zones = tree["zones"]
    else:
        tree = None
        zones = [md.slab("xyz".index(st["junction_axis"]), st["junction_y"] - st["radius"],
                         st["junction_y"] + st["radius"])]

    def excitation_stage(tag, t_end, event_times, event_zones, sec):
        """Stage 1: the 3D excitation with its stimulation events -> the pulse lists (checkpointed)."""
        t0 = time.perf_counter()
        path = os.path.join(ckdir, f"excitation_{tag}.npz")
        if not os.path.isfile(path):
            bar = _bar(f"{tag} excitation", _validate.step_count(t_end, stab.dt, "t_end"))

            def progress(done, total, _bar=bar, _tag=tag):
                _bar.update(done - _bar.n)
                _stop("excitation", _tag, done)
            try:
                res = coupling.excite(
                    mono, zones, t_end=t_end, event_times=event_times, event_zones=event_zones,
                    params=exc["fhn_set"], dt=exc.get("dt"), dt_max=exc["dt_max"],
                    stimulus_current=exc["stimulus_current"], stimulus_duration=exc["stimulus_duration"],
                    threshold=exc["threshold"], rearm_level=exc["rearm_level"], output_interval=oi,
                    probes=probe_pts if probe_pts.size else None,
                    checkpoint_path=os.path.join(ckdir, f"excitation_{tag}.partial.npz"),
                    checkpoint_every=exc["checkpoint_every"], progress=progress, threads=threads)
            finally:
                bar.close()
            coupling._save_npz(path, dict(indptr=res.pulses.indptr, times=res.pulses.times,
                                          output_times=res.output_times, v_outputs=res.v_outputs,
                                          probe_times=res.probe_times, probe_v=res.probe_v, dt=res.dt,
                                          dt_bound=res.dt_bound, event_times=event_times, fired=res.fired))
            _remove(os.path.join(ckdir, f"excitation_{tag}.partial.npz"))
            _stop("excitation_done", tag, 0)
        sec["excitation"] = time.perf_counter() - t0
        e = coupling._load_npz(path)
        counts = np.diff(e["indptr"])
        report(f"pipeline {tag}: {e['event_times'].size} stimuli ({int(e['fired'].sum())} fired), pulses per node "
               f"{int(counts.min())}..{int(counts.max())} ({sec['excitation']:.1f} s)")
        return e

    runs: Dict[str, dict] = {}
    timing: Dict[str, Dict[str, float]] = {}
    units = _unit_setup(mu, enodes, _nodal_volumes(built, muscle), excitation_stage, timing,
                        report) if mu["count"] > 0 else None
    for level in (st["intervals"] if units is None else mu["drive"]):
        tag = _tag(level) if units is None else _drive_tag(level)
        sec = timing.setdefault(tag, {})
        nv = None
        if units is not None:  # 1. motor units: each node pulses with its unit's train, delayed by its latency
            t0 = time.perf_counter()
            e = _unit_stage(units, level, st, ckdir, tag)
            sec["motor_units"] = time.perf_counter() - t0
            report(f"pipeline {tag}: drive {level:g}: {int(e['recruited'])} of {mu['count']} units recruited, "
                   f"{e['unit_times_ms'].size} spikes")
        else:
            ev = coupling.stimulus_times(level, st["stop"])
            if tree is None:
                event_times, event_zones = ev, np.zeros(ev.size, dtype=np.int64)
            else:  # 0. nerve: the root train -> NMJ events per ending -> muscle stimulation events per zone
                t0 = time.perf_counter()
                nv = _nerve_stage(tree, nerve, ev, st, ckdir, tag)
                event_times, event_zones = nv["event_times"], nv["event_zones"]
                sec["nerve"] = time.perf_counter() - t0
                report(f"pipeline {tag}: nerve {ev.size} root stimuli -> {event_times.size} NMJ events at "
                       f"{int(np.count_nonzero(np.diff(nv['ending_indptr'])))} of {tree['endings']} endings "
                       f"({sec['nerve']:.1f} s)")
            e = excitation_stage(tag, st["t_end"], event_times, event_zones, sec)
        pulses = coupling.ArrivalLists(e["indptr"], e["times"])
        # 2. calcium and activation
        t0 = time.perf_counter()
        path = os.path.join(ckdir, f"calcium_{tag}.npz")
        if not os.path.isfile(path):
            act = coupling.activation_at_outputs(pulses, st["t_end"], output_interval=oi, dt=ca["dt"],
                                                 time_scale=ca["time_scale"], params=ca["set"], threads=threads)
            coupling._save_npz(path, dict(times=act.times, calcium=act.calcium, alpha=act.alpha))
            _stop("calcium_done", tag, 0)
        c = coupling._load_npz(path)
        sec["calcium"] = time.perf_counter() - t0
        # 3. mechanics
        t0 = time.perf_counter()
        path = os.path.join(ckdir, f"mechanics_{tag}.npz")
        if not os.path.isfile(path):
            _mechanics(mech, conditions, times, _all_nodes(c["alpha"], muscle, n), options, frames, mech_cfg, ckdir,
                       tag, path)
            _stop("mechanics_done", tag, 0)
        m = coupling._load_npz(path)
        sec["mechanics"] = time.perf_counter() - t0
        report(f"pipeline {tag}: F max {m['force'].max():.4g} N, mean over [0, {st['stop']:g}] ms "
               f"{_mean_force(times, m['force'], st['stop']):.4g} N ({sec['mechanics']:.1f} s mechanics)")
        if units is None:
            runs[tag] = {"interval": level, "excitation": e, "calcium": c, "mechanics": m}
        else:
            runs[tag] = {"drive": level, "motor_units": e, "calcium": c, "mechanics": m}
        if nv is not None:
            runs[tag]["nerve"] = nv
    # 4. outputs
    t0 = time.perf_counter()
    summary = _write_outputs(folder, runs, times, st, probe_names, probe_nodes, built, mech, frames, rec, stab, timing,
                             enodes, muscle)
    if tree is not None:
        summary["nerve"] = {
            "kind": "grown", "seed": nerve["seed"], "tree_nodes": tree["tree_nodes"], "grid_nodes": tree["grid_nodes"],
            "endings": tree["endings"], "zones": len(zones), "dt_S1": tree["dt"], "dt_bound_S1": tree["dt_bound"],
            "nmj_events": {t: int(r["nerve"]["ending_times_s1"].size) for t, r in runs.items()},
            "endings_fired": {t: int(np.count_nonzero(np.diff(r["nerve"]["ending_indptr"]))) for t, r in runs.items()}}
        folder.write_json("nerve.json", summary["nerve"])
    timing["outputs"] = {"seconds": time.perf_counter() - t0}
    timing["total"] = {"seconds": time.perf_counter() - t_start}
    folder.write_json("timing.json", {"units": "s (wall clock of this run; a resumed run counts only its own "
                                               "work)", "stages": timing})
    shutil.rmtree(ckdir, ignore_errors=True)
    if "pipe1_strictly_decreasing" in summary:
        report(f"pipeline: PIPE-1 (max F and mean F strictly decreasing in T_int): "
               f"{summary['pipe1_strictly_decreasing']}; {timing['total']['seconds']:.1f} s")
    else:
        report(f"pipeline: motor units, max F and mean F increasing with the drive: "
               f"{summary['force_increases_with_drive']}; {timing['total']['seconds']:.1f} s")
    return summary


def _grow_nerve(nerve: dict, nodes: np.ndarray, st: dict, mono, report) -> dict:
    """The §2.2 tree serving every muscle node, resampled at nerve.dx, its endings' junction zones
    (coupling.junction_zones) and the tree step -- all before any long stage (bad junctions, a step
    above the tree's bound and zones without nodes are refused here)."""
    from ..errors import StabilityError
    from ..excitation import cable_tree as ct
    from ..excitation import monodomain as md

    lo, hi = nodes.min(axis=0), nodes.max(axis=0)
    root = nerve.get("root") or [0.5 * (lo[0] + hi[0]), st["junction_y"], hi[2]]
    direction = nerve.get("direction") or [0.0, 0.0, -1.0]
    t = ct.grow_tree(nodes, seed=nerve["seed"], root=root, direction=direction,
                     segment_length=nerve["segment_length"], theta_max=nerve["theta_max"], n_end=nerve["n_end"])
    if nerve["areas"] == "matched":
        t = ct.area_matched(t)
    grid = ct.resample(t, nerve["dx"])
    centers, ending_zone = coupling.junction_zones(t.points[t.endings], nodes, st["junction_y"], st["radius"])
    zones = md.points(centers, st["radius"])
    counts = mono.zone_node_counts(zones)
    if np.any(counts == 0):
        k = int(np.flatnonzero(counts == 0)[0])
        raise InputError(f"the junction zone around {np.round(centers[k], 6).tolist()} cm (radius stimulation.radius "
                         f"= {st['radius']:g} cm) holds no muscle node: increase stimulation.radius")
    bound = ct.stability_bound(grid, "S1", junction_area=nerve["junction_area"])["dt"]
    if nerve.get("dt") is not None and nerve["dt"] > bound:
        raise StabilityError(f"nerve.dt = {nerve['dt']:g} (S1 units) is above the grown tree's FTCS bound "
                             f"{bound:.6g} (cable and junction bounds of §1.4); leave nerve.dt out to use "
                             f"min(nerve.dt_max, 0.9 x bound)")
    dt = nerve.get("dt") or min(nerve["dt_max"], 0.9 * bound)
    report(f"pipeline: nerve tree (seed {nerve['seed']}) {len(t)} nodes, {len(t.endings)} endings -> {len(zones)} "
           f"junction zones, {len(grid)} grid nodes at dx = {nerve['dx']:g} cm, dt = {dt:.4g} (bound {bound:.4g})")
    return {"grid": grid, "zones": zones, "centers": centers, "ending_zone": ending_zone, "dt": float(dt),
            "dt_bound": float(bound), "tree_nodes": len(t), "grid_nodes": len(grid), "endings": len(t.endings),
            "ending_positions": t.points[t.endings]}


def _unit_setup(mu: dict, nodes: np.ndarray, weights: np.ndarray, excitation_stage, timing: dict, report) -> dict:
    """Motor units (SPEC.md §4; Fuglevand 1993 recruitment, myoscale.motor_units): the §4 fibre counts of
    mu.count units (y_n / y_1 = mu.fibre_ratio), the nodes assigned to units in proportion to them
    (randomly interleaved territories, seed mu.seed), and every node's conduction latency: the first
    pulse time of a one-stimulus excitation run (tag ``latency``, the junction slab at t = 0,
    mu.latency_window long). A unit's spike at s stimulates its fibres at their junction; the wave
    reaches node I at s + latency_I (fibres of one unit conduct like the whole slab: homogeneous
    tissue, and the Fuglevand intervals (>= 1/35 Hz = 28 ms) are far above the FHN refractory time,
    so trains do not interact with refractoriness)."""
    from .. import motor_units as mus

    U = int(mu["count"])
    counts = mus.fibre_counts(n=U, R=mu["fibre_ratio"])
    labels = mus.assign_nodes_to_units(nodes.shape[0], counts, seed=mu["seed"])
    params = mus.recruitment_parameters(recruitment_range=mu["recruitment_range"])
    e = excitation_stage("latency", mu["latency_window"], np.zeros(1), np.zeros(1, dtype=np.int64),
                         timing.setdefault("latency", {}))
    latency = _first_pulse(e)
    missing = np.flatnonzero(~np.isfinite(latency))
    if missing.size:
        raise SolverError(f"motor units: {missing.size} of {latency.size} nodes (first at "
                          f"{np.round(nodes[missing[0]], 6).tolist()} cm) did not fire within "
                          f"motor_units.latency_window = {mu['latency_window']:g} ms of a junction stimulus: "
                          "lengthen the window")
    report(f"pipeline: {U} motor units (fibres {counts[0]:.4g}..{counts[-1]:.4g}, nodes per unit "
           f"{int(np.bincount(labels, minlength=U).min())}..{int(np.bincount(labels, minlength=U).max())}), latency "
           f"{np.nanmin(latency):.4g}..{np.nanmax(latency):.4g} ms")
    return {"count": U, "fibres": counts, "labels": labels, "params": params, "latency": latency, "weights": weights,
            "cv": float(mu["cv"]), "seed": int(mu["seed"]),
            "thresholds": mus.recruitment_thresholds(U, params), "peak_rates": mus.peak_firing_rates(U, params)}


def _nodal_volumes(built, muscle) -> np.ndarray:
    """Volume per excitation node (cm^3): a box grid's SCNI cells (h per axis, h/2 at the faces); a voxel
    model's muscle voxels (prod h)."""
    h = np.asarray(built.spacing, dtype=float)
    if muscle is not None:
        return np.full(muscle.size, float(np.prod(h)))
    nodes = built.nodeset.nodes
    lo, hi = nodes.min(axis=0), nodes.max(axis=0)
    tol = 1e-9 * float(np.max(hi - lo) + np.max(h))
    face = (np.abs(nodes - lo) <= tol) | (np.abs(nodes - hi) <= tol)
    return np.prod(np.where(face, 0.5, 1.0) * h, axis=1)


def _all_nodes(values: np.ndarray, muscle, n: int, fill: float = 0.0) -> np.ndarray:
    """Per-excitation-node columns (T, M) -> all n nodes (T, n), `fill` off the muscle; a box: unchanged."""
    if muscle is None:
        return values
    out = np.full(values.shape[:-1] + (n,), fill)
    out[..., muscle] = values
    return out


def _unit_stage(units: dict, drive: float, st: dict, ckdir: str, tag: str) -> dict:
    """One drive level: every unit's Fuglevand train at the constant drive over [0, stop) (ms = 1e3 s of
    myoscale.motor_units' clock), each node's pulses = its unit's spikes + its latency -> motor_units_<tag>.npz."""
    from .. import motor_units as mus

    path = os.path.join(ckdir, f"motor_units_{tag}.npz")
    if not os.path.isfile(path):
        U, stop = units["count"], st["stop"]
        tr = mus.spike_trains(np.array([0.0, stop * 1e-3]), np.array([drive, drive]), n_units=U,
                              params=units["params"], cv=units["cv"], seed=units["seed"])
        keep = tr.times * 1e3 < stop
        unit_of = np.repeat(np.arange(U), tr.counts)[keep]
        indptr = np.zeros(U + 1, dtype=np.int64)
        np.cumsum(np.bincount(unit_of, minlength=U), out=indptr[1:])
        kept = mus.SpikeTrains(indptr, tr.times[keep], tr.cv, tr.seed, tr.params)
        arr = mus.node_arrivals(units["labels"], kept)
        node_times = arr.times * 1e3 + np.repeat(units["latency"], np.diff(arr.indptr))
        coupling._save_npz(path, dict(
            drive=float(drive), unit_indptr=indptr, unit_times_ms=kept.times * 1e3, labels=units["labels"],
            fibres=units["fibres"], thresholds=units["thresholds"], weights=units["weights"],
            rates_hz=mus.firing_rates(float(drive), U, units["params"]),
            recruited=int(mus.active_units(float(drive), U, units["params"])), latency_ms=units["latency"],
            indptr=arr.indptr, times=node_times))
        _stop("motor_units_done", tag, 0)
    return coupling._load_npz(path)


def _nerve_stage(tree: dict, nerve: dict, ev: np.ndarray, st: dict, ckdir: str, tag: str) -> dict:
    """The tree run for one interval (checkpointed as a whole: it is seconds), -> nerve_<tag>.npz."""
    path = os.path.join(ckdir, f"nerve_{tag}.npz")
    if not os.path.isfile(path):
        g = tree["grid"]
        bar = _bar(f"{tag} nerve", _validate.step_count(st["t_end"] * coupling.S1_TIME_PER_MS, tree["dt"], "t_end"))

        def progress(done, total):
            bar.update(done - bar.n)
        try:
            r = coupling.nerve_events(g, ev, st["t_end"], dt=tree["dt"], junction_area=nerve["junction_area"],
                                      stimulus_current=nerve["stimulus_current"],
                                      stimulus_duration=nerve["stimulus_duration"], threshold=nerve["threshold"],
                                      rearm_level=nerve["rearm_level"], progress=progress)
        finally:
            bar.close()
        per = r.ending_events()
        et, ez = coupling.nmj_events_to_zones(per, tree["ending_zone"])
        indptr = np.concatenate([[0], np.cumsum([a.size for a in per])]).astype(np.int64)
        coupling._save_npz(path, dict(
            root_times_ms=ev, ending_indptr=indptr, ending_times_s1=np.concatenate(per) if per else np.zeros(0),
            ending_positions=tree["ending_positions"], ending_zone=tree["ending_zone"], zone_centers=tree["centers"],
            event_times=et, event_zones=ez, dt_s1=tree["dt"], arrival_s1=r.arrival))
        _stop("nerve_done", tag, 0)
    return coupling._load_npz(path)


def _mechanics(mech, conditions, times, alpha, options, frames, cfg, ckdir, tag, path) -> None:
    """The quasi-static sequence in one call, checkpointed every cfg["checkpoint_every"] output times
    (in-run checkpoints: the run keeps its factor; a resumed run re-makes it at the checkpoint's factor
    state, so the two are bit-identical)."""
    from ..mechanics import SequenceCheckpoint

    T = times.size
    partial = os.path.join(ckdir, f"mechanics_{tag}.partial.npz")
    seq_ck = os.path.join(ckdir, f"mechanics_{tag}.sequence.npz")
    names = list(cfg["fixed"])
    done = {"reactions": np.zeros((0, len(names), 3)), "iterations": np.zeros(0, dtype=np.int64),
            "cutbacks": np.zeros(0, dtype=np.int64), "state_index": np.zeros(0, dtype=np.int64),
            "states": np.zeros((0, mech.n_nodes, 3))}
    ck = None
    if os.path.isfile(partial) and os.path.isfile(seq_ck):
        done = coupling._load_npz(partial)
        ck = SequenceCheckpoint.read(seq_ck)
        if ck.next != done["iterations"].size:  # a torn pair (killed between the two saves): start again
            ck, done = None, {k: a[:0] for k, a in done.items()}

    def merged(r) -> dict:  # the earlier runs' output times + this run's so far
        new = {"reactions": np.stack([r.reactions[nm] for nm in names], axis=1), "iterations": r.iterations,
               "cutbacks": r.cutbacks, "state_index": r.state_index, "states": r.states}
        return {k: np.concatenate([done[k], np.asarray(new[k], dtype=done[k].dtype)]) for k in done}
    failed = []

    def on_checkpoint(r) -> bool:  # save the pair (partial first: a torn pair is detected above)
        try:
            coupling._save_npz(partial, merged(r))
            r.checkpoint.save(seq_ck)
            _stop("mechanics", tag, r.checkpoint.next)
        except BaseException as e:  # noqa: B036 -- re-raised below, once the sequence has stopped
            failed.append(e)
            return False
        return True
    bar = _bar(f"{tag} mechanics", T)
    bar.update(done["iterations"].size)

    def progress(d, total):
        bar.update(d - bar.n)
    try:
        r = mech.sequence(conditions, times, alpha, options=options, store=frames or "none", checkpoint=ck,
                          progress=progress, checkpoint_every=cfg["checkpoint_every"], on_checkpoint=on_checkpoint,
                          blas_threads=cfg["blas_threads"] or None)
    finally:
        bar.close()
    if failed:
        raise failed[0]
    if not r.completed:
        raise SolverError(f"pipeline {tag}: the mechanics failed at output time {r.checkpoint.next} "
                          f"(t = {times[min(r.checkpoint.next, T - 1)]:g} ms): {r.message}")
    acc = merged(r)
    j = names.index(cfg["force_plane"])
    force = coupling.reaction_force(acc["reactions"][:, j, :], axis="xyz".index(cfg["force_axis"]))
    coupling._save_npz(path, dict(times=times, force=force, reaction_names=np.array(names), **acc))
    _remove(partial)
    _remove(seq_ck)


def _write_outputs(folder, runs, times, st, probe_names, probe_nodes, built, mech, frames, rec, stab,
                   timing, enodes, muscle) -> dict:
    tags = list(runs)
    units = "motor_units" in runs[tags[0]]
    pulse_stage = "motor_units" if units else "excitation"
    intervals = [runs[t]["drive" if units else "interval"] for t in tags]
    forces = {t: runs[t]["mechanics"]["force"] for t in tags}
    max_f = {t: float(forces[t].max()) for t in tags}
    mean_f = {t: _mean_force(times, forces[t], st["stop"]) for t in tags}
    order = np.argsort(intervals)
    mx = np.array([max_f[tags[i]] for i in order])
    mn = np.array([mean_f[tags[i]] for i in order])
    pipe1 = bool(len(order) > 1 and np.all(np.diff(mx) < 0) and np.all(np.diff(mn) < 0))
    folder.write_csv("force.csv", ["t_ms"] + [f"F_{t}_N" for t in tags],
                     np.column_stack([times] + [forces[t] for t in tags]))
    pulses = {name: {t: int(np.diff(runs[t][pulse_stage]["indptr"])[node]) for t in tags}
              for name, node in zip(probe_names, probe_nodes)}
    rising = bool(len(order) > 1 and np.all(np.diff(mx) > 0) and np.all(np.diff(mn) > 0))
    summary = {
        "kind": "pipeline", "spec": "SPEC.md §11 with §4 motor units" if units else "SPEC.md §11 (PIPE-1)",
        "units": {"time": "ms", "force": "N"},
        "n_nodes": int(built.nodeset.n_nodes), **({} if muscle is None else {"muscle_nodes": int(muscle.size)}),
        "excitation_dt_ms": stab.dt, "excitation_dt_bound_ms": stab.dt_bound,
        ("drive_levels" if units else "intervals_ms"): intervals, "stop_ms": st["stop"], "t_end_ms": st["t_end"],
        "max_force_N": max_f, "mean_force_N": mean_f, "mean_force_window_ms": [0.0, st["stop"]],
        **({"force_increases_with_drive": rising} if units else {
            "pipe1_strictly_decreasing": pipe1,
            "stimuli_fired": {t: runs[t]["excitation"]["fired"].astype(bool).tolist() for t in tags}}),
        "probe_pulses": pulses,
        "probe_nodes": {name: {"node": int(i), "x": enodes[i].tolist()}
                        for name, i in zip(probe_names, probe_nodes)},
        "newton_iterations": {t: int(runs[t]["mechanics"]["iterations"].sum()) for t in tags},
    }
    folder.write_json("force.json", {**summary, "times_ms": times.tolist(),
                                     "force_N": {t: forces[t].tolist() for t in tags}})
    if units:
        summary["motor_units"] = _write_unit_outputs(folder, runs, tags, times, st, forces, rec)
    if len(probe_nodes):
        cols, head = [times], ["t_ms"]
        for t in tags:
            e, c = runs[t][pulse_stage], runs[t]["calcium"]
            for name, node in zip(probe_names, probe_nodes):
                cols += ([] if units else [e["v_outputs"][:, node]]) + [c["calcium"][:, node], c["alpha"][:, node]]
                head += ([] if units else [f"V_{name}_{t}"]) + [f"Ca_{name}_{t}", f"alpha_{name}_{t}"]
        folder.write_csv("probes.csv", head, np.column_stack(cols))
    for t in tags:
        for stage in ("nerve", "excitation", "motor_units", "calcium", "mechanics"):
            if stage not in runs[t]:
                continue
            arrays = runs[t][stage]
            folder.write_with(f"{stage}_{t}.npz", coupling._npz_writer(arrays))
    if rec["vtk"]:
        _write_vtk(folder, runs, times, built, mech, frames, pulse_stage, muscle)
    if rec["figures"]:
        from ..plots import pipeline as plots

        if not units:
            folder.write_figure("rate_coding.png", plots.rate_coding_figure(times, forces, intervals, max_f, mean_f,
                                                                             st["stop"]), dpi=110)
        if len(probe_nodes):
            folder.write_figure("probes.png", plots.probes_figure(
                times, {t: (runs[t]["calcium"]["calcium"][:, probe_nodes[0]], runs[t]["calcium"]["alpha"][:,
                            probe_nodes[0]]) for t in tags}, probe_names[0]), dpi=110)
        first = tags[0]
        folder.write_figure("arrival.png", plots.arrival_figure(
            enodes, _first_pulse(runs[first][pulse_stage]), first), dpi=110)
    return summary


def _write_unit_outputs(folder, runs, tags, times, st, forces, rec) -> dict:
    """motor_units.csv (each unit's force share per drive level, coupling.unit_forces), motor_units.json
    (fibres, nodes, thresholds, rates, spikes, recruited units, max/mean share per unit) and the figure."""
    first = runs[tags[0]]["motor_units"]
    labels, weights = first["labels"], first["weights"]
    U = first["fibres"].size
    cols, head, per_run = [times], ["t_ms"], {}
    shares = {}
    for t in tags:
        mu = runs[t]["motor_units"]
        Fu = coupling.unit_forces(forces[t], runs[t]["calcium"]["alpha"], labels, weights, U)
        shares[t] = Fu
        cols.append(Fu)
        head += [f"F_{t}_u{i + 1}_N" for i in range(U)]
        per_run[t] = {
            "drive": float(mu["drive"]), "recruited": int(mu["recruited"]),
            "spikes": np.diff(mu["unit_indptr"]).astype(int).tolist(),
            "rates_hz": np.asarray(mu["rates_hz"]).tolist(),
            "max_force_N": Fu.max(axis=0).tolist(),
            "mean_force_N": [_mean_force(times, Fu[:, i], st["stop"]) for i in range(U)],
            "sum_minus_total_max_abs_N": float(np.max(np.abs(Fu.sum(axis=1) - forces[t])[
                runs[t]["calcium"]["alpha"].max(axis=1) > 0], initial=0.0)),
        }
    folder.write_csv("motor_units.csv", head, np.column_stack(cols))
    info = {"method": "F_u(t) = F(t) A_u(t)/A(t), A_u = sum over the unit's nodes of w_I alpha_I(t) (one solve per "
                      "output time with all units active; coupling.unit_forces)",
            "n_units": int(U), "fibres": first["fibres"].tolist(),
            "nodes": np.bincount(labels, minlength=U).astype(int).tolist(),
            "thresholds": first["thresholds"].tolist(), "runs": per_run}
    folder.write_json("motor_units.json", info)
    if rec["figures"]:
        from ..plots import pipeline as plots

        folder.write_figure("motor_units.png", plots.motor_units_figure(
            times, shares, [float(runs[t]["motor_units"]["drive"]) for t in tags],
            {t: forces[t] for t in tags}, st["stop"]), dpi=110)
    return {"n_units": int(U), "recruited": {t: per_run[t]["recruited"] for t in tags}}


def _write_vtk(folder, runs, times, built, mech, frames, pulse_stage: str = "excitation", muscle=None) -> None:
    from ..vtk import PvdSeries, write_voxels

    nodes = built.nodeset.nodes
    psi = mech.rk.shape_functions(nodes, gradients=False).psi
    geometry = (nodes, built.spacing)
    for t, r in runs.items():
        e, c, m = r[pulse_stage], r["calcium"], r["mechanics"]
        n = nodes.shape[0]
        # per excitation node -> all nodes (a voxel model: off the muscle V, [Ca] and alpha 0, arrival -1; the
        # field "muscle" marks the excitable nodes)
        static = {"arrival": _all_nodes(np.nan_to_num(_first_pulse(e), nan=-1.0), muscle, n, -1.0),
                  "pulses": _all_nodes(np.diff(e["indptr"]).astype(np.int64), muscle, n, 0).astype(np.int64)}
        if muscle is not None:
            static["muscle"] = _all_nodes(np.ones(muscle.size, dtype=np.int64), muscle, n, 0).astype(np.int64)
        where = {int(k): j for j, k in enumerate(m["state_index"])}
        with PvdSeries(folder, f"pipeline_{t}") as series:
            for k in frames:
                if k not in where:
                    continue
                u = m["states"][where[k]]
                alpha = _all_nodes(c["alpha"][k], muscle, n)
                # the smoothed stress with the wall tractions of the sequence's problem (issue 16)
                sigma = mech.nodal_stress(u, 1.0, activation=alpha)
                name = series.next_name()
                V = ({"V": _all_nodes(e["v_outputs"][k], muscle, n)} if "v_outputs" in e else
                     {"unit": _all_nodes(e["labels"] + 1, muscle, n, 0).astype(np.int64)})
                write_voxels(folder, geometry, {**V, "calcium": _all_nodes(c["calcium"][k], muscle, n),
                                                "alpha": alpha, "displacement": psi @ u,
                                                "cauchy_stress": sigma, **static}, name=name)
                series.add(float(times[k]), name)


def _first_pulse(e) -> np.ndarray:
    ip = e["indptr"]
    c = np.diff(ip)
    out = np.full(c.size, np.nan)
    out[c > 0] = e["times"][ip[:-1][c > 0]]
    return out


def _mean_force(times: np.ndarray, force: np.ndarray, stop: float) -> float:
    """Time average over [0, stop] of F(t) interpolated linearly between the output times."""
    sel = times < stop
    t = np.append(times[sel], stop)
    f = np.append(force[sel], np.interp(stop, times, force))
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)) / (stop - times[0]))


def _tag(interval: float) -> str:
    return "T" + f"{interval:g}".replace(".", "p")


def _drive_tag(drive: float) -> str:
    return "E" + f"{drive:g}".replace(".", "p")


def _remove(path: str) -> None:
    if os.path.exists(path):
        os.remove(path)


def _stop(stage: str, tag: str, done: int) -> None:
    if _stop_hook is not None:
        _stop_hook(stage, tag, done)


def _bar(desc: str, total: int):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=f"pipeline {desc}", unit="step" if "excitation" in desc else "solve",
                leave=False, disable=None, mininterval=0.5)
