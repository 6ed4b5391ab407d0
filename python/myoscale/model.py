"""Image-based models (SPEC.md §9.1): a voxel label volume -> a ready meshfree model.

    vm = VoxelModel(labels, spacing=(0.1, 0.1, 0.5), tissues={1: "muscle", 2: "aponeurosis", 4: "bone"},
                    fibres=fibre_field)
    mm = vm.mechanics({1: "blemker_muscle", 2: "ct_medium"})
    result = mm.solve(vm.spec_conditions())

Every voxel whose label maps to a node tissue becomes an RK node at the voxel
centre (nodes live in the voxel frame: node (i, j, k) at origin + (i, j, k) *
spacing, cm), carrying its label, tissue name and fibre direction. Labels
mapped to "bone" or "background", and labels not in ``tissues``, are not
nodes; bone voxels give the roller set of SPEC.md §9.1. The SCNI cells are the
voxel boxes on the mask (:func:`myoscale.meshfree.voxel_cells`: faces toward
non-node voxels are boundary faces), and the RK shape functions and smoothed
gradients are computed once per distinct neighbourhood pattern
(``patterns`` counts them; the per-node path gives the same numbers to
round-off).
"""
from __future__ import annotations

import itertools
import warnings
from typing import Dict, Mapping, Optional

import numpy as np

from . import _validate as v
from .errors import InputError
from .meshfree.rk import NodeSet, RKApproximation, RKParameters, ShapeFunctions, voxel_nodes
from .meshfree.scni import IntegrationCells, SmoothedGradients, smoothed_gradients, voxel_cells

__all__ = ["VoxelModel"]

#: Tissues whose voxels are not nodes (SPEC.md §9.1).
NOT_NODES = ("bone", "background")

#: Bytes per node of a ready model (nodes, labels, fibres, cells, shape functions at the
#: nodes and SCNI gradients; d = 2, 2 x 2 Gauss points): 7.8 kB measured by
#: bench/bench_voxel.py (2.1 x 10^5 nodes), with headroom; and per image voxel (the mask
#: and the C++ node numbers).
BYTES_PER_NODE = 10000.0
BYTES_PER_VOXEL = 10.0


class VoxelModel:
    """A meshfree model of a labelled voxel volume (SPEC.md §9.1).

    labels: (nx, ny, nz) integer label volume (voxel-index order, >= 2 voxels per
    direction). spacing: (3,) voxel sizes in cm (or one number). tissues: label ->
    tissue name of the labels that become nodes; labels mapped to "bone" or
    "background" (or absent) are not nodes, "bone" voxels define the ``"bone"`` set.
    fibres: None or (nx, ny, nz, 3) directions in the voxel frame (normalised at the
    nodes; zero vectors mean "no fibre"). origin: centre of voxel (0, 0, 0) in cm.
    rk_parameters: a :class:`myoscale.meshfree.RKParameters` (default cubic, box,
    linear); dilation: support size / spacing (default 2, not SPEC's grid default 1.5:
    a face toward a non-node voxel lies half a voxel beyond the last node layer, where
    with d = 1.5 only that layer covers it and the linear moment matrix is singular;
    one-voxel walls stay singular and are refused naming the face point); n_gauss:
    Gauss points per face direction (default 2); threads: None for all cores.
    pad: where a node tissue's voxels touch the image's box, their SCNI cells are clipped at
    the voxel centres (half cells, SPEC.md §7.3: the image's own box is taken as the tissue's
    surface). pad=True adds one background voxel on every side of the box that node voxels
    touch (full voxel cells there; the nodes keep their coordinates, to round-off: the origin moves by
    one voxel on padded low sides); a string of axes ("xy", "z", ...) pads only the touched
    sides along those axes (e.g. "xy" for a specimen clamped at its end slices, whose fixed
    faces stay at the node layers); False keeps the box. None (default) keeps the box as
    earlier versions did (results unchanged) and warns (UserWarning naming the tissues,
    the sides and their voxel counts) when node voxels touch it.

    Attributes: ``nodes`` (N, 3) cm, ``labels`` (N,), ``tissue`` (N,) names,
    ``fibres`` (N, 3) (zeros where none), ``voxel_index`` (N, 3), ``nodeset``
    (NodeSet with the mask), ``cells`` (IntegrationCells on the mask), ``padding``
    ((lo, hi) voxels added per axis: ``voxel_index``, ``shape`` and ``origin`` refer to
    the padded volume; ``voxel_index - padding[:, 0]`` indexes the given labels),
    ``boundary_sets`` (name -> node indices: ``"top"`` / ``"bottom"`` (the highest /
    lowest z slice holding nodes), ``"bone"`` (nodes with a bone voxel among their
    6 face neighbours), ``"surface"`` (nodes with a boundary face) and
    ``"surface:<tissue>"`` for every node tissue), ``patterns`` (distinct
    neighbourhood patterns of the SCNI gradients). :meth:`where` turns a set into
    the ``where`` callable of the mechanics boundary conditions (its nodes and
    their faces on that boundary).

    Memory: a ready model of N nodes on an image of V voxels (d = 2, 2 x 2 Gauss points)
    holds about 7.8 kB per node (measured, bench/bench_voxel.py, 2.1 x 10^5 nodes: 1.74
    GB peak): SCNI gradients ~118 entries x (8 B index + 3 x 8 B) = 3.8 kB plus scipy's
    index copies, voxel cells ~12 face points x 72 B = 0.9 kB, shape functions at the
    nodes ~26 entries x 40 B = 1 kB, node arrays 0.2 kB; plus ~10 bytes per voxel. The
    estimate ``BYTES_PER_NODE`` = 10 kB x N + 10 B x V is checked against the memory
    budget before anything is allocated (MemoryBudgetError quoting both sizes). A
    MechanicsModel built by :meth:`mechanics` adds its own gradients and tangent (SPEC.md §8).
    """

    def __init__(self, labels, spacing, tissues: Mapping[int, str], fibres=None, *, origin=(0.0, 0.0, 0.0),
                 rk_parameters: Optional[RKParameters] = None, threads: Optional[int] = None,
                 dilation: float = 2.0, n_gauss: int = 2, pad=None):
        lab = _label_volume(labels)
        node_tissue, bone = _tissue_map(tissues)
        spacing = _three("spacing", spacing)
        for s in spacing:
            v.positive("spacing", s)
        origin = v.array("origin", origin, shape=(3,))
        pad_axes = _pad_axes(pad)
        self.threads = threads
        v.threads("threads", threads)
        if rk_parameters is not None and not isinstance(rk_parameters, RKParameters):
            raise InputError(f"rk_parameters must be a myoscale.meshfree.RKParameters, got "
                             f"{type(rk_parameters).__name__}")
        self.rk_parameters = rk_parameters
        node_labels = np.array(sorted(node_tissue), dtype=np.int64)
        mask = np.isin(lab, node_labels)
        n = int(np.count_nonzero(mask))
        if n == 0:
            present = np.unique(lab)[:20].tolist()
            raise InputError(f"tissues: no voxel has a node label (node labels {sorted(node_tissue)}, labels in "
                             f"the volume {present}): the tissue selection is empty")
        v.memory(f"voxel model of {n} nodes on {lab.size} voxels", BYTES_PER_NODE * n + BYTES_PER_VOXEL * lab.size)
        self.padding = np.zeros((3, 2), dtype=np.int64)
        touching = _touching_sides(mask)
        if pad is None and touching:
            _warn_touching(lab, node_tissue, touching)
        for axis, hi in touching:
            if axis in pad_axes:
                self.padding[axis, int(hi)] = 1
        self.fibres = _node_fibres(fibres, lab.shape, mask)  # node order is unchanged by padding
        if self.padding.any():
            # one voxel of a label that is neither a node tissue nor bone beyond each padded side
            fill = next(k for k in itertools.count() if k not in node_tissue and k not in bone)
            lab = np.pad(lab.astype(np.int64), self.padding, constant_values=fill)
            mask = np.pad(mask, self.padding, constant_values=False)
            origin = origin - self.padding[:, 0] * spacing
        self.shape = lab.shape
        self.spacing = tuple(float(s) for s in spacing)
        self.origin = tuple(float(o) for o in origin)
        self.nodeset: NodeSet = voxel_nodes(mask, spacing, origin, dilation=dilation)
        self.nodes = self.nodeset.nodes
        self.voxel_index = np.argwhere(mask)
        self.labels = np.ascontiguousarray(lab[mask], dtype=np.int64)
        names = np.array([node_tissue[k] for k in node_labels.tolist()], dtype=object)
        self.tissue = names[np.searchsorted(node_labels, self.labels)]
        self.cells: IntegrationCells = voxel_cells(self.nodeset, n_gauss)
        self._bone = np.isin(lab, np.array(sorted(bone), dtype=np.int64)) if bone else None
        self.boundary_sets, self._set_faces = self._find_boundary_sets(lab, mask)
        self._rk = self._gradients = self._shape_functions = None
        #: label -> material set name (from a tissue table, :meth:`from_image`), else None
        self.materials: Optional[Dict[int, Optional[str]]] = None

    # -- construction from an image ---------------------------------------------------------
    @classmethod
    def from_image(cls, volume, table, fibres=None, **kw) -> "VoxelModel":
        """A model of an ImageVolume (``volume.data`` labels, ``volume.spacing``) with a tissue
        table: a myoscale.imaging.TissueTable (its node tissues, bone labels and material sets;
        labels it does not know are refused) or a plain mapping label -> tissue. fibres: None,
        an (nx, ny, nz, 3) array or an ImageVolume of them. Other keywords: see VoxelModel."""
        if not hasattr(volume, "data") or not hasattr(volume, "spacing"):
            raise InputError(f"volume must be an ImageVolume (data, spacing), got {type(volume).__name__}")
        materials = None
        if isinstance(table, Mapping):
            labels, tissues = volume.data, dict(table)
        elif hasattr(table, "node_tissues") and hasattr(table, "as_dict"):
            labels = table.check(volume)  # refuses labels the table does not know
            tissues = {k: t for k, (t, _) in table.as_dict().items()}
            materials = table.materials()
        else:
            raise InputError(f"table must be a myoscale.imaging.TissueTable or a mapping label -> tissue, got "
                             f"{type(table).__name__}")
        if fibres is not None and hasattr(fibres, "data") and not isinstance(fibres, np.ndarray):
            fibres = fibres.data
        model = cls(labels, volume.spacing, tissues, fibres, **kw)
        model.materials = materials
        return model

    # -- boundary sets ----------------------------------------------------------------------
    def _find_boundary_sets(self, lab: np.ndarray, mask: np.ndarray):
        """Node sets and, for each, the boundary face points that belong to it."""
        c = self.cells
        b = np.flatnonzero(c.neighbour < 0)
        owner = c.owner[b]
        normal = np.rint(c.normals[b]).astype(np.int64)
        across = self.voxel_index[owner] + normal  # the voxel on the other side of each boundary face
        inside = np.all((across >= 0) & (across < np.array(lab.shape)), axis=1)
        z = self.voxel_index[:, 2]
        sets: Dict[str, np.ndarray] = {}
        faces: Dict[str, np.ndarray] = {}

        def add(name, node_mask, face_mask):
            sets[name] = np.flatnonzero(node_mask)
            faces[name] = b[face_mask]

        top, bottom = z == z.max(), z == z.min()
        add("top", top, top[owner] & (normal[:, 2] == 1))
        add("bottom", bottom, bottom[owner] & (normal[:, 2] == -1))
        if self._bone is not None:
            on_bone = np.zeros(b.size, dtype=bool)
            on_bone[inside] = self._bone[tuple(across[inside].T)]
            add("bone", np.bincount(owner[on_bone], minlength=self.nodes.shape[0]) > 0, on_bone)
        has_face = np.bincount(owner, minlength=self.nodes.shape[0]) > 0
        add("surface", has_face, np.ones(b.size, dtype=bool))
        for t in sorted(set(self.tissue.tolist())):
            of_t = self.tissue == t
            add(f"surface:{t}", has_face & of_t, of_t[owner])
        return sets, faces

    def where(self, name: str):
        """The boundary set ``name`` as a ``where(x) -> bool`` callable for
        myoscale.mechanics conditions and loads: True at the set's nodes and at the
        Gauss points of their faces on that boundary (so the tributary areas are the
        set's faces), False elsewhere."""
        if not isinstance(name, str) or name not in self.boundary_sets:
            raise InputError(f"boundary set {name!r} is not one of {sorted(self.boundary_sets)}")
        keys = _row_keys(np.concatenate([self.nodes[self.boundary_sets[name]],
                                         self.cells.points[self._set_faces[name]]]))
        keys.sort()
        if keys.size == 0:  # an empty set selects nothing
            return lambda x: np.zeros(np.shape(x)[0], dtype=bool)

        def where(x):
            k = _row_keys(np.ascontiguousarray(x, dtype=float))
            i = np.minimum(np.searchsorted(keys, k), keys.size - 1)
            return keys[i] == k

        return where

    def spec_conditions(self):
        """SPEC.md §9.1 boundary conditions: top and bottom slices fully fixed, nodes next
        to bone on a roller with x and y held (z free)."""
        from .mechanics import fixed, prescribed

        out = [fixed(self.where("top"), name="top"), fixed(self.where("bottom"), name="bottom")]
        if self.boundary_sets.get("bone", np.zeros(0)).size:
            out.append(prescribed(self.where("bone"), (0.0, 0.0, 0.0), "xy", name="bone"))
        return out

    # -- the meshfree operators -------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    @property
    def rk(self) -> RKApproximation:
        """The RK approximation over the nodes (neighbour grid built once)."""
        if self._rk is None:
            self._rk = RKApproximation(self.nodeset, self.rk_parameters)
        return self._rk

    @property
    def gradients(self) -> SmoothedGradients:
        """SCNI smoothed gradients on the voxel cells (pattern-cached), computed once."""
        if self._gradients is None:
            self._gradients = smoothed_gradients(self.rk, self.cells, threads=self.threads)
        return self._gradients

    @property
    def shape_functions(self) -> ShapeFunctions:
        """Psi and grad Psi at the nodes (pattern-cached), computed once."""
        if self._shape_functions is None:
            self._shape_functions = self.rk.node_shape_functions(threads=self.threads)
        return self._shape_functions

    @property
    def patterns(self) -> int:
        """Distinct neighbourhood patterns of the SCNI gradients (computes them if needed)."""
        return int(self.gradients.patterns)

    def prepare(self) -> "VoxelModel":
        """Compute the shape functions at the nodes and the SCNI gradients now."""
        _ = self.shape_functions
        _ = self.gradients
        return self

    def mechanics(self, materials=None, **kw):
        """A :class:`myoscale.mechanics.MechanicsModel` on this model's nodes, labels, fibres
        and voxel cells. materials: a {label: material or named set} mapping, one material or
        named set for every label, or None (the tissue table's material sets, for models made
        by :meth:`from_image`); other keywords
        go to MechanicsModel (activation=, threads=, gradient_drop_tol=, ...)."""
        from .mechanics import MechanicsModel

        if materials is None:
            if not self.materials:
                raise InputError("materials: give a {label: material} mapping (this model has no tissue table)")
            missing = sorted(k for k, m in self.materials.items() if m is None and k in set(self.labels.tolist()))
            if missing:
                raise InputError(f"materials: the tissue table gives no material set for labels {missing}")
            materials = {k: m for k, m in self.materials.items() if m is not None}
        elif not isinstance(materials, Mapping) and type(materials).__name__ != "MaterialAssignment":
            materials = {k: materials for k in np.unique(self.labels).tolist()}  # one material everywhere
        for key in ("labels", "fibres", "cells", "nodeset"):
            if key in kw:
                raise InputError(f"{key} is set by the VoxelModel; do not pass it to mechanics()")
        kw.setdefault("threads", self.threads)
        kw.setdefault("rk_parameters", self.rk_parameters)
        fib = self.fibres if np.any(self.fibres) else None
        model = MechanicsModel(self.nodeset, materials, labels=self.labels, fibres=fib, cells=self.cells, **kw)
        # SPEC.md §8: beta = 1e3 E / s with s the nodal spacing (MechanicsModel takes the cube root of
        # the mean cell volume for non-grid nodes; the voxel spacing is known here)
        model.spacing = float(min(self.spacing))
        return model

    def __repr__(self) -> str:
        return (f"VoxelModel({self.n_nodes} nodes on {self.shape} voxels of {self.spacing} cm, tissues "
                f"{sorted(set(self.tissue.tolist()))})")


_SIDES = ("-x", "+x", "-y", "+y", "-z", "+z")


def _pad_axes(pad) -> frozenset:
    """The axes (0, 1, 2) along which touched sides are padded."""
    if pad is None:
        return frozenset()
    if isinstance(pad, (bool, np.bool_)):
        return frozenset((0, 1, 2)) if pad else frozenset()
    if isinstance(pad, str) and pad and set(pad) <= set("xyz") and len(set(pad)) == len(pad):
        return frozenset("xyz".index(c) for c in pad)
    raise InputError(f"pad must be None, True, False or a string of axes such as 'xy', got {pad!r}")


def _touching_sides(mask: np.ndarray):
    """[(axis, high side?)] of the image box's sides that node voxels touch."""
    return [(a, hi) for a in range(3) for hi in (False, True) if mask.take(-1 if hi else 0, axis=a).any()]


def _warn_touching(lab: np.ndarray, node_tissue: Mapping[int, str], touching) -> None:
    """UserWarning naming each node tissue that touches the box, with its sides and voxel counts."""
    parts = []
    for t in sorted(set(node_tissue.values())):
        labels_t = np.array([k for k, name in node_tissue.items() if name == t])
        counts = [(a, hi, int(np.isin(lab.take(-1 if hi else 0, axis=a), labels_t).sum())) for a, hi in touching]
        sides = [f"{_SIDES[2 * a + hi]} ({c} voxels)" for a, hi, c in counts if c]
        if sides:
            parts.append(f"tissue {t!r} on sides {', '.join(sides)}")
    warnings.warn("VoxelModel: node voxels touch the image's box: " + "; ".join(parts) + ". Their SCNI cells are "
                  "clipped there at the voxel centres (half cells, SPEC.md §7.3: the image's box is taken as the "
                  "tissue's surface). Pass pad=True (or pad='xy', ... for some axes) to add one background voxel "
                  "on those sides (node coordinates unchanged), or pad=False if the box is the surface.",
                  UserWarning, stacklevel=3)


def _label_volume(labels) -> np.ndarray:
    a = np.asarray(labels)
    if a.dtype.kind not in "biu":
        raise InputError(f"labels must be an integer volume, got dtype {a.dtype}")
    if a.ndim != 3:
        raise InputError(f"labels must be a (nx, ny, nz) volume, got shape {a.shape}")
    if min(a.shape) < 2:
        raise InputError(f"labels must have at least 2 voxels per direction, got shape {a.shape}")
    return a


def _tissue_map(tissues):
    """(label -> tissue of the node labels, bone labels)."""
    if not isinstance(tissues, Mapping) or not tissues:
        raise InputError(f"tissues must be a non-empty mapping label -> tissue name, got {tissues!r}")
    nodes, bone = {}, []
    for label, name in tissues.items():
        if isinstance(label, (bool, np.bool_)) or not isinstance(label, (int, np.integer)):
            raise InputError(f"tissues: label {label!r} must be an integer")
        if not isinstance(name, str) or not name:
            raise InputError(f"tissues[{label}] must be a tissue name (str), got {name!r}")
        if name == "bone":
            bone.append(int(label))
        elif name not in NOT_NODES:
            nodes[int(label)] = name
    return nodes, bone


def _three(name: str, value) -> np.ndarray:
    a = np.atleast_1d(np.asarray(value))
    if a.dtype.kind not in "iuf" or a.size not in (1, 3) or a.ndim != 1:
        raise InputError(f"{name} must be a number or 3 numbers (cm), got {value!r}")
    return np.repeat(a.astype(float), 3) if a.size == 1 else a.astype(float)


def _node_fibres(fibres, shape, mask) -> np.ndarray:
    n = int(np.count_nonzero(mask))
    if fibres is None:
        return np.zeros((n, 3))
    f = np.asarray(fibres)
    if f.shape != tuple(shape) + (3,) or f.dtype.kind not in "iuf":
        raise InputError(f"fibres must be a {tuple(shape) + (3,)} array of numbers (the labels' shape x 3), got "
                         f"shape {f.shape}, dtype {f.dtype}")
    out = np.ascontiguousarray(f[mask], dtype=float)
    bad = ~np.all(np.isfinite(out), axis=1)
    if bad.any():
        where = np.argwhere(mask)[bad]
        raise InputError(f"fibres: {int(bad.sum())} node voxel(s) have a non-finite direction, the first at voxel "
                         f"{tuple(int(i) for i in where[0])}")
    norm = np.linalg.norm(out, axis=1)
    nz = norm > 0
    out[nz] /= norm[nz, None]
    return out


def _row_keys(x: np.ndarray) -> np.ndarray:
    """One sortable key per row of an (n, 3) float array (exact: equal rows, equal keys)."""
    x = np.ascontiguousarray(x, dtype=float) + 0.0  # -0.0 -> 0.0
    return x.view([("x", "<f8"), ("y", "<f8"), ("z", "<f8")]).ravel()
