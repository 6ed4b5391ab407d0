"""Study kind ``voxel_mechanics`` (``myoscale run CONFIG.toml``): quasi-static mechanics of a voxel
model -- a box of grid nodes, the synthetic phantom or a label volume read from image files
(SPEC.md §9.1) -- with materials per tissue, penalty boundary conditions on named node sets, a
uniform activation (ramped with the load factor) and/or a prescribed stretch, solved by Newton
with load stepping (SPEC.md §8).

Node sets: a box has the planes ``bottom``/``top`` (= ``z_min``/``z_max``), ``x_min``, ``x_max``,
``y_min``, ``y_max``; voxel models (phantom, image) have :attr:`myoscale.model.VoxelModel.boundary_sets`
(``top``, ``bottom``, ``bone``, ``surface:<tissue>``). A condition acts on the boundary faces of
its nodes' cells (box: the faces in the plane).

Outputs (myoscale.config section [output]): ``reactions.csv``/``reactions.json`` (the reaction of
every condition after every load step, N), ``final.vtu`` (the final state on the voxels:
displacement u^h at the nodes, Cauchy stress averaged per node, labels, tissue codes, fibres,
activation), optionally ``state.pvd`` with ``state_<step>.vtu``, ``summary.json``; the runner adds
the resolved ``config.toml`` (first) and ``manifest.json`` (last). A Newton failure writes the
reactions of the converged steps and ``summary.json`` and raises SolverError: no manifest.

Memory: the mechanics model of N nodes (RK shape functions, SCNI gradients, the tangent and its
sparse factor) dominates: measured ~ 60 kB per node on boxes of 10^3 nodes (the factor grows
faster than N for large 3D models); the stored load steps add 24 N bytes each.
"""
from __future__ import annotations

import importlib.util
import re
import sys
import time
from typing import Dict, List

import numpy as np

from .. import _validate
from ..config import NON_NODE_TISSUES, TISSUES
from ..errors import InputError, SolverError
from ..runner import study

__all__: list = []  # reached through the runner (myoscale run / myoscale.runner.run_config)

_BOX_SETS = {"bottom": (2, 0), "top": (2, 1), "z_min": (2, 0), "z_max": (2, 1), "x_min": (0, 0), "x_max": (0, 1),
             "y_min": (1, 0), "y_max": (1, 1)}
_VOXEL_SETS = ("top", "bottom", "bone")
_NODE_TISSUES = tuple(t for t in TISSUES if t not in NON_NODE_TISSUES)
BYTES_PER_NODE = 60e3  #: the estimate checked against the memory budget before the model is built


def _check(values: dict, problems: List[str]) -> None:
    """Cross-key checks of a voxel_mechanics config (before any work)."""
    model, materials = values["model"], values["materials"]
    source = model["source"]
    if source == "box":
        if "spacing" not in model:
            problems.append("model.spacing is required with source = 'box' (node spacing, cm)")
        if not np.any(np.asarray(model["fibre_direction"])):
            problems.append(f"model.fibre_direction = {model['fibre_direction']} must not be zero")
        problems.extend(box_memory_problems(model, "mechanics", BYTES_PER_NODE))
        node_tissues = {model["tissue"]}
    else:
        if not (_has_module("myoscale.imaging") and _has_module("myoscale.model")):
            problems.append(f"model.source = {source!r} needs myoscale.imaging and myoscale.model, which this "
                            "installation does not have (use source = 'box')")
        if source == "image" and not values["tissues"]:
            problems.append("[tissues] is required with model.source = 'image': \"<label>\" = \"<tissue>\" for "
                            "every label of the volume")
        node_tissues = {t for t in values["tissues"].values() if t not in NON_NODE_TISSUES}
        if source == "image":
            _check_fibres(model, materials, node_tissues, problems)
    for t in sorted(node_tissues - set(materials)):
        problems.append(f"materials.{t} is missing: the model has {t} nodes (give a material set, e.g. "
                        f"{t} = \"{_suggest(t)}\")")
    act = values["activation"]
    for t in act["tissues"]:
        if t not in _NODE_TISSUES:
            problems.append(f"activation.tissues: {t!r} is not a node tissue ({', '.join(_NODE_TISSUES)})")
        elif act["alpha"] > 0 and t in materials and t in node_tissues and not _material(materials[t]).uses_activation:
            problems.append(f"activation.tissues: the {t} material {materials[t]['set']!r} has no activation term "
                            f"(activation.alpha = {act['alpha']:g} would be ignored)")
    if act["alpha"] > 0 and source == "box" and model["tissue"] not in act["tissues"]:
        problems.append(f"activation.alpha = {act['alpha']:g} activates {act['tissues']}, but every node of the "
                        f"box is {model['tissue']} (model.tissue)")
    bcs = values["boundary"]
    if not bcs:
        problems.append("[[boundary]] is required: at least one condition (e.g. set = \"bottom\", type = \"fixed\"),"
                        " or the rigid-body modes are free")
    names = set()
    for i, bc in enumerate(bcs):
        label = f"boundary[{i}]"
        s = bc["set"]
        if source == "box" and s not in _BOX_SETS:
            problems.append(f"{label}.set = {s!r} is not a node set of a box ({', '.join(_BOX_SETS)})")
        elif source != "box" and not (s in _VOXEL_SETS or re.fullmatch(r"surface:(\w+)", s)
                                      and s.split(":", 1)[1] in TISSUES):
            problems.append(f"{label}.set = {s!r} is not a node set of a voxel model "
                            f"({', '.join(_VOXEL_SETS)}, surface:<tissue>)")
        kind, comps, value = bc["type"], bc.get("components"), bc.get("value")
        if kind == "fixed" and (comps is not None or value is not None):
            problems.append(f"{label}: type = 'fixed' holds all components at zero; components/value do not apply")
        if kind in ("held", "displacement"):
            if comps is None:
                problems.append(f"{label}.components is required with type = {kind!r} (letters of 'xyz')")
            elif not re.fullmatch(r"[xyz]{1,3}", comps) or len(set(comps)) != len(comps):
                problems.append(f"{label}.components = {comps!r} must be distinct letters of 'xyz'")
        if kind == "displacement" and value is None:
            problems.append(f"{label}.value is required with type = 'displacement' (cm, 3 components)")
        if kind != "displacement" and value is not None:
            problems.append(f"{label}.value applies only to type = 'displacement'")
        name = bc.get("name") or s
        if name in names:
            problems.append(f"{label}: two conditions are named {name!r} (give name = ...)")
        names.add(name)


def box_memory_problems(model: dict, what: str, bytes_per_node: float) -> List[str]:
    """The memory-budget check of a box model of model["shape"] (before it is built): [] or the message."""
    n = int(np.prod(model["shape"]))
    try:
        _validate.memory(f"model.shape = {model['shape']}: a {what} model of {n} nodes", bytes_per_node * n)
    except InputError as exc:
        return [str(exc)]
    return []


def _material(entry: dict):
    """The material of a resolved [materials] entry ({"set": name, parameter: value, ...})."""
    from ..mechanics import make_material

    values = dict(entry)
    return make_material(values.pop("set"), values)


def _check_fibres(model: dict, materials: dict, node_tissues, problems: List[str]) -> None:
    """Fibre laws need directions: an image model gets them from model.fibres, at muscle voxels only."""
    for t in sorted(node_tissues & set(materials)):
        if not _material(materials[t]).uses_fibre:
            continue
        if t != "muscle":
            problems.append(f"materials.{t}: {materials[t]['set']!r} needs fibre directions, which only muscle "
                            "voxels get (model.fibres); choose an isotropic material for " + t)
        elif "fibres" not in model:
            problems.append(f"model.fibres is required: materials.muscle = {materials[t]['set']!r} needs a fibre "
                            "direction at every muscle voxel (a vector or DTI tensor volume)")


def _has_module(name: str) -> bool:
    if name in sys.modules:
        return True
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def _suggest(tissue: str) -> str:
    return {"muscle": "blemker_muscle", "tendon": "tendon", "aponeurosis": "ct_medium", "connective": "ct_medium",
            "fat": "ct_soft"}.get(tissue, "ct_medium")


# ----------------------------------------------------------------------------------- the model
class _Built:
    """Nodes, labels, tissue names, fibres, cells, spacing and where-functions of the node sets."""

    def __init__(self, nodeset, labels, tissue_of_label: Dict[int, str], fibres, spacing, cells, sets, patterns=None):
        self.nodeset, self.labels, self.tissue_of_label = nodeset, labels, tissue_of_label
        self.fibres, self.spacing, self.cells, self.sets, self.patterns = fibres, spacing, cells, sets, patterns
        uniq, inverse = np.unique(labels, return_inverse=True)
        self.tissue = np.array([tissue_of_label[int(lb)] for lb in uniq])[inverse]  # per label, not per node


def _box(model: dict) -> _Built:
    from ..meshfree import grid_nodes

    shape, h = tuple(model["shape"]), np.asarray(model["spacing"], dtype=float)
    ns = grid_nodes(shape, h, dilation=model["dilation"])
    n = ns.n_nodes
    d = np.asarray(model["fibre_direction"], dtype=float)
    fibres = np.tile(d / np.linalg.norm(d), (n, 1))
    x = ns.nodes
    lo, hi = x.min(axis=0), x.max(axis=0)
    tol = 1e-9 * float(np.max(hi - lo) + np.max(h))

    def plane(axis, side):
        value = (lo, hi)[side][axis]
        return lambda p: np.abs(p[:, axis] - value) <= tol

    sets = {name: plane(axis, side) for name, (axis, side) in _BOX_SETS.items()}
    return _Built(ns, np.ones(n, dtype=np.int64), {1: model["tissue"]}, fibres, h, None, sets)


def _tissue_rows(table) -> Dict[int, str]:
    """label -> tissue name of a myoscale.imaging.TissueTable (or a plain mapping)."""
    for attr in ("tissues", "tissue_of", "names"):
        rows = getattr(table, attr, None)
        if isinstance(rows, dict):
            return {int(k): (v if isinstance(v, str) else getattr(v, "tissue", str(v))) for k, v in rows.items()}
    if hasattr(table, "items"):
        return {int(k): (v if isinstance(v, str) else getattr(v, "tissue", str(v))) for k, v in table.items()}
    raise InputError(f"cannot read the phantom's tissue table ({type(table).__name__}); give [tissues]")


def volume_inputs(values: dict):
    """(labels (nx, ny, nz), spacing (3,) cm, fibres (nx, ny, nz, 3) or None, tissues {label: tissue}
    of every label, node tissues {label: tissue}) of a resolved phantom / image [model] with its
    [tissues] (SPEC.md §9.1);
    InputError for labels without a tissue, no node tissue, or a node tissue without a material."""
    m, tissues = values["model"], {int(k): v for k, v in values["tissues"].items()}
    if m["source"] == "phantom":
        from ..imaging import phantom

        kw = {"shape": tuple(m["shape"]), "seed": m["seed"]}
        if "spacing" in m:
            kw["spacing"] = tuple(m["spacing"])
        volume, fibres, table = phantom.calf_phantom(**kw)
        tissues = {**_tissue_rows(table), **tissues}
    else:
        from .. import imaging

        volume = imaging.read_volume(m["labels"], spacing=m.get("image_spacing"))
        fibres = None
        if m.get("fibres"):
            # the fibres lie on the label grid: image_spacing overrides (or supplies) both headers' spacing
            fvol = imaging.read_volume(m["fibres"], spacing=m.get("image_spacing"))
            mask = np.isin(volume.data, [k for k, t in tissues.items() if t == "muscle"])
            reader = imaging.fibres_from_vectors if m["fibres_kind"] == "vectors" else imaging.fibres_from_tensor
            frame = None if m.get("fibres_frame", "auto") == "auto" else m["fibres_frame"]
            fibres = reader(fvol, mask, frame=frame)
    labels = np.asarray(volume.data)
    present, counts = np.unique(labels, return_counts=True)
    unknown = [(int(lb), int(c)) for lb, c in zip(present, counts) if int(lb) not in tissues]
    if unknown:
        listed = ", ".join(f"{lb} ({c} voxels)" for lb, c in unknown[:8])
        raise InputError(f"[tissues]: the label volume has labels without a tissue: {listed}; add "
                         "\"<label>\" = \"<tissue>\" entries (\"background\" for labels that are no nodes)")
    node_tissues = {lb: t for lb, t in tissues.items() if t not in NON_NODE_TISSUES and lb in set(present.tolist())}
    if not node_tissues:
        raise InputError("[tissues]: no label of the volume is a node tissue (all are bone/background)")
    missing = sorted({t for t in node_tissues.values()} - set(values["materials"]))
    if missing:
        raise InputError(f"materials.{missing[0]} is missing: the model has {missing[0]} nodes")
    return labels, np.asarray(volume.spacing, dtype=float), fibres, tissues, node_tissues


def _voxel(values: dict, report) -> _Built:
    from .. import model as voxel_model

    labels, spacing, fibres, tissues, node_tissues = volume_inputs(values)
    n = int(np.isin(labels, list(node_tissues)).sum())
    _validate.memory(f"a mechanics model of {n} nodes (the node voxels of {labels.shape})", BYTES_PER_NODE * n)
    report(f"voxel model: {labels.shape} voxels ({n} nodes), spacing {spacing.tolist()} cm")
    # the bone labels go in too: they are no nodes, but they define the "bone" (roller) set of §9.1
    bone = {lb: t for lb, t in tissues.items() if t == "bone" and lb in set(np.unique(labels).tolist())}
    vm = voxel_model.VoxelModel(labels, spacing, {**node_tissues, **bone}, fibres)
    sets = {}
    for name, idx in vm.boundary_sets.items():
        sets[name] = _nearest_node_where(vm.nodes, spacing, np.asarray(idx))
    vm_fibres = np.asarray(vm.fibres)
    return _Built(vm.nodeset, np.asarray(vm.labels, dtype=np.int64), node_tissues,
                  vm_fibres if np.any(vm_fibres) else None, spacing, vm.cells, sets, getattr(vm, "patterns", None))


def _nearest_node_where(nodes: np.ndarray, spacing: np.ndarray, members: np.ndarray):
    """where(x): the point's nearest node (in voxel units) belongs to the set -- selects the set's
    nodes and the faces of their cells."""
    from scipy.spatial import cKDTree

    tree = cKDTree(nodes / spacing)
    inside = np.zeros(len(nodes), dtype=bool)
    inside[members] = True
    return lambda p: inside[tree.query(np.asarray(p) / spacing)[1]]


# ---------------------------------------------------------------------------------------- run
@study("voxel_mechanics", sections=("model", "tissues", "materials", "boundary", "activation", "solver", "output"),
       check=_check, doc="quasi-static mechanics of a box / phantom / image voxel model: reactions and final state")
def run(config, folder, report) -> dict:
    from ..mechanics import MechanicsModel, prescribed
    from ..vtk import PvdSeries, write_voxels

    t0 = time.perf_counter()
    values = config.values
    report(f"voxel_mechanics: building the {values['model']['source']} model")
    built = _box(values["model"]) if values["model"]["source"] == "box" else _voxel(values, report)
    n = built.nodeset.n_nodes
    _validate.memory(f"a mechanics model of {n} nodes", BYTES_PER_NODE * n)
    mats = {label: _material(values["materials"][tissue]) for label, tissue in built.tissue_of_label.items()}
    act = values["activation"]
    activation = np.where(np.isin(built.tissue, act["tissues"]), act["alpha"], 0.0) if act["alpha"] > 0 else None
    if activation is not None and not np.any(activation):
        raise InputError(f"activation.alpha = {act['alpha']:g}: the model has no node of activation.tissues = "
                         f"{act['tissues']}")
    solver = values["solver"]
    threads = solver["threads"] or None
    mech = MechanicsModel(built.nodeset, mats, labels=built.labels, fibres=built.fibres, activation=activation,
                          cells=built.cells, threads=threads)
    conditions = []
    for bc in values["boundary"]:
        if bc["set"] not in built.sets:
            raise InputError(f"boundary: set {bc['set']!r} is not a node set of this model; its sets: "
                             f"{', '.join(built.sets)}")
        comps = "xyz" if bc["type"] == "fixed" else bc["components"]
        value = bc.get("value") or [0.0, 0.0, 0.0]
        conditions.append(prescribed(built.sets[bc["set"]], value, comps, bc.get("name") or bc["set"]))
    report(f"voxel_mechanics: {n} nodes ({time.perf_counter() - t0:.1f} s); solving in {solver['load_steps']} "
           "load steps")

    def progress(done, total):
        report(f"  load step {done}/{total}")
        return True

    options = newton_options(solver, progress)
    res = mech.solve(conditions, options=options)
    out = values["output"]
    names = list(res.reactions)
    S = len(res.step_loads)
    if out["reactions"]:
        table = np.column_stack([np.arange(1, S + 1), res.step_loads]
                                + [res.reactions[nm] for nm in names]) if S else np.zeros((0, 2 + 3 * len(names)))
        header = ["step", "load"] + [f"{nm}_F{c}" for nm in names for c in "xyz"]
        folder.write_csv("reactions.csv", header, table)
        folder.write_json("reactions.json", {"units": "N", "load": res.step_loads.tolist(),
                                             "reactions": {nm: res.reactions[nm].tolist() for nm in names}})
    summary = {"kind": "voxel_mechanics", "name": values["study"].get("name"), "converged": res.converged,
               "message": res.message, "n_nodes": int(n), "patterns": built.patterns,
               "load_steps_done": int(S), "final_load": float(res.load),
               "newton_iterations": res.step_iterations.tolist(), "cutbacks": int(res.cutbacks),
               "linear_backend": res.linear_backend,
               "reactions_at_final_load_N": {nm: res.reactions[nm][-1].tolist() for nm in names} if S else {},
               "seconds": {**res.timings, "total": time.perf_counter() - t0}}
    if not res.converged:
        folder.write_json("summary.json", summary)
        raise SolverError(f"voxel_mechanics: Newton failed at load {res.load:g} ({res.message}); the "
                          f"{S} converged steps are in {folder.path} (no manifest: the run is incomplete)")
    if out["vtk"] or out["series"]:
        psi = mech.rk.shape_functions(built.nodeset.nodes, gradients=False).psi
        geometry = (built.nodeset.nodes, built.spacing)
        codes = np.array([TISSUES.index(t) for t in built.tissue], dtype=np.int64)
        static = {"labels": built.labels, "tissue": codes}
        if built.fibres is not None:
            static["fibres"] = built.fibres
        if activation is not None:
            static["activation"] = activation
        if out["series"]:
            with PvdSeries(folder, "state") as series:
                for k in range(S):
                    name = series.next_name()
                    write_voxels(folder, geometry, {"displacement": psi @ res.states[k], **static}, name=name)
                    series.add(float(res.step_loads[k]), name)
        if out["vtk"]:
            sigma = res.nodal_stress()  # the smoothed stress with the wall tractions (issue 16)
            write_voxels(folder, geometry, {"displacement": psi @ res.u, "cauchy_stress": sigma, **static},
                         name="final.vtu")
    folder.write_json("summary.json", summary)
    report(f"voxel_mechanics: converged in {S} load steps, {int(res.step_iterations.sum())} Newton iterations "
           f"({time.perf_counter() - t0:.1f} s)")
    return summary


def newton_options(solver: dict, progress=None):
    """The myoscale.mechanics.NewtonOptions of a resolved [solver] section."""
    from ..mechanics import NewtonOptions

    return NewtonOptions(load_steps=solver["load_steps"], max_iterations=solver["max_iterations"],
                         tol_R=solver["tol_R"], tol_u=solver["tol_u"], max_cutbacks=solver["max_cutbacks"],
                         penalty=solver.get("penalty"), linear_solver=solver["linear_solver"],
                         line_search=solver["line_search"], threads=solver["threads"] or None, progress=progress)
