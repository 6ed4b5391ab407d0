"""VTK output for ParaView and friends (on meshio): point clouds, polylines (trees), voxel models
and time series (a ``.pvd`` collection).

Every file is written atomically (a temporary ``.part`` name, fsync, ``os.replace``): give a path,
or a :class:`myoscale.output.ResultsFolder` and a ``name`` -- then the file is recorded in the
folder's manifest, which is written last, so a folder with a manifest is complete.

    with ResultsFolder("out") as folder:
        write_points(folder, points, {"u": u, "stress": sigma}, name="final.vtu")
        with PvdSeries(folder, "displacement") as series:      # displacement.pvd, written last
            for t, u in states:
                name = series.next_name()                        # displacement_00000.vtu, ...
                write_points(folder, points, {"u": u}, name=name)
                series.add(t, name)

Fields (``point_data`` / ``cell_data``: name -> array with one row per point / cell): scalars
``(n,)``, vectors ``(n, k)`` (``k = 3`` for ParaView glyphs) and tensors ``(n, 3, 3)`` (written as
9 components, row-major, the VTK tensor layout). Integer and boolean fields are kept as integers;
non-finite values are refused (naming the field and the first bad row), never written silently.
Formats: ``.vtu`` (XML, zlib-compressed binary; the default) or legacy ``.vtk``.

Memory: meshio keeps the arrays and one encoded copy while writing: about 2.5x the bytes of the
points and fields (a point cloud of N points with a vector and a tensor field: ~ 2.5 * 8 * 15 N
= 300 N bytes); a voxel model of N voxels writes up to 8 N corner points and N hexahedra: about
600 N bytes (checked against the memory budget before anything is built). Time: 2x10^5 voxels
with a vector field take ~4 s here, two thirds of it meshio's zlib compression.
"""
from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from typing import Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _validate
from .errors import InputError
from .output import ResultsFolder, _ClosedOnSuccess, write_atomic

__all__ = ["write_points", "write_polylines", "write_voxels", "PvdSeries", "read_pvd", "VTK_FORMATS"]

#: file extension -> meshio format name
VTK_FORMATS = {".vtu": "vtu", ".vtk": "vtk"}

#: VTK hexahedron corner order, as offsets (0/1 per axis) from a voxel's lowest corner
_HEX_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                         [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=np.int64)


def _meshio():
    try:
        import meshio
    except ImportError:  # pragma: no cover - meshio is a runtime dependency
        raise InputError("VTK output needs the meshio package (pip install meshio)") from None
    return meshio


def _format_of(name: str) -> str:
    ext = os.path.splitext(name)[1].lower()
    if ext not in VTK_FORMATS:
        raise InputError(f"VTK file name {name!r} must end in one of {', '.join(VTK_FORMATS)}")
    return VTK_FORMATS[ext]


def _write(target, name: Optional[str], mesh) -> str:
    """Write a meshio mesh to a path or into a ResultsFolder, atomically; return the final path."""
    if isinstance(target, ResultsFolder):
        if not isinstance(name, str):
            raise InputError("name must be given (a file name such as 'state.vtu') when writing into a ResultsFolder")
        fmt = _format_of(name)
        return target.write_with(name, lambda tmp: _meshio().write(tmp, mesh, file_format=fmt))
    if name is not None:
        raise InputError("name is only for a ResultsFolder target; give the file path as the target instead")
    if not isinstance(target, (str, os.PathLike)) or not os.fspath(target):
        raise InputError(f"path must be a file path or a ResultsFolder, got {type(target).__name__} {target!r}")
    path = os.path.abspath(os.fspath(target))
    fmt = _format_of(path)
    if not os.path.isdir(os.path.dirname(path)):
        raise InputError(f"path {path!r}: the folder {os.path.dirname(path)!r} does not exist")
    write_atomic(path, lambda tmp: _meshio().write(tmp, mesh, file_format=fmt))
    return path


def _points(name: str, value) -> np.ndarray:
    p = _validate.array(name, value, ndim=2)
    if p.shape[1] not in (2, 3):
        raise InputError(f"{name} must have shape (n, 3) (or (n, 2): z = 0), got {p.shape}")
    if p.shape[1] == 2:
        p = np.column_stack([p, np.zeros(len(p))])
    return p


def _fields(what: str, data: Optional[Mapping], n: int, rows: str) -> Dict[str, np.ndarray]:
    """Check a name -> array mapping: one row per point/cell, numeric, finite; tensors flattened."""
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise InputError(f"{what} must be a mapping name -> array, got {type(data).__name__}")
    out = {}
    for key, value in data.items():
        if not isinstance(key, str) or not key.strip() or any(c in key for c in '<>&"'):
            raise InputError(f"{what}: field name {key!r} must be a non-empty string without <>&\"")
        label = f"{what}[{key!r}]"
        a = np.asarray(value)
        if a.dtype.kind == "b":
            a = a.astype(np.uint8)
        if a.dtype.kind not in "iuf":
            raise InputError(f"{label} must be a real numeric array (store names as integer codes), "
                             f"got dtype {a.dtype}")
        if a.ndim == 0 or a.shape[0] != n:
            raise InputError(f"{label} must have one row per {rows} ({n}), got shape {a.shape}")
        if a.ndim == 3:
            if a.shape[1:] != (3, 3):
                raise InputError(f"{label}: a tensor field must have shape ({n}, 3, 3), got {a.shape}")
            a = a.reshape(n, 9)
        elif a.ndim > 3:
            raise InputError(f"{label} must be (n,), (n, k) or (n, 3, 3), got shape {a.shape}")
        if a.dtype.kind == "f":
            a = _validate.array(label, a)  # finite, contiguous float64
        out[key] = np.ascontiguousarray(a)
    return out


def write_points(target, points, point_data: Optional[Mapping] = None, *, name: Optional[str] = None) -> str:
    """Write a point cloud (one VTK vertex per point) with its fields; return the file's path.

    Parameters
    ----------
    target : a file path (``.vtu`` or ``.vtk``) or a ResultsFolder (then ``name`` is the file name).
    points : (n, 3) coordinates, cm (or (n, 2): z = 0).
    point_data : name -> (n,), (n, k) or (n, 3, 3) array (see the module docstring).

    Memory: about 2.5x the bytes of points and fields while writing.
    """
    pts = _points("points", points)
    fields = _fields("point_data", point_data, len(pts), "point")
    _validate.memory("VTK point-cloud output", 2.5 * (pts.nbytes + 8 * len(pts) + sum(a.nbytes for a in fields.values())))
    meshio = _meshio()
    cells = [("vertex", np.arange(len(pts), dtype=np.int64).reshape(-1, 1))] if len(pts) else []
    return _write(target, name, meshio.Mesh(pts, cells, point_data=fields))


def _segments(lines, n_points: int) -> np.ndarray:
    """(E, 2) segments from an (E, 2) array or a list of polylines (index arrays of >= 2 points)."""
    if isinstance(lines, np.ndarray) and lines.ndim == 2:
        polylines = None
        seg = lines
    else:
        if not isinstance(lines, (list, tuple)):
            raise InputError(f"lines must be an (E, 2) array of segments or a list of index arrays, "
                             f"got {type(lines).__name__}")
        polylines = lines
        seg = None
    if polylines is not None:
        parts = []
        for i, line in enumerate(polylines):
            a = np.asarray(line)
            if a.dtype.kind not in "iu" or a.ndim != 1 or a.size < 2:
                raise InputError(f"lines[{i}] must be a 1-D integer index array of >= 2 points, "
                                 f"got dtype {a.dtype}, shape {a.shape}")
            parts.append(np.column_stack([a[:-1], a[1:]]))
        seg = np.concatenate(parts) if parts else np.zeros((0, 2), dtype=np.int64)
    seg = np.asarray(seg)
    if seg.dtype.kind not in "iu" or seg.ndim != 2 or seg.shape[1] != 2:
        raise InputError(f"lines must be an (E, 2) integer array of segments, got dtype {seg.dtype}, shape {seg.shape}")
    seg = seg.astype(np.int64)
    if seg.size and (seg.min() < 0 or seg.max() >= n_points):
        bad = int(np.flatnonzero((seg < 0).any(axis=1) | (seg >= n_points).any(axis=1))[0])
        raise InputError(f"lines: segment {bad} {tuple(int(v) for v in seg[bad])} refers to a point outside "
                         f"0..{n_points - 1}")
    return seg


def write_polylines(target, points, lines, point_data: Optional[Mapping] = None, *,
                    cell_data: Optional[Mapping] = None, name: Optional[str] = None) -> str:
    """Write polylines (e.g. a vessel or nerve tree) as VTK line segments; return the file's path.

    Parameters
    ----------
    target : a file path (``.vtu``/``.vtk``) or a ResultsFolder (then ``name`` is the file name).
    points : (n, 3) coordinates, cm.
    lines : an (E, 2) integer array of segments (point indices), or a list of polylines, each a
        1-D index array of >= 2 points (stored as its consecutive segments, in order).
    point_data : per-point fields (e.g. radius, pressure); cell_data : per-segment fields, one
        row per segment in the order above.

    Memory: about 2.5x the bytes of points, segments and fields while writing.
    """
    pts = _points("points", points)
    seg = _segments(lines, len(pts))
    fields = _fields("point_data", point_data, len(pts), "point")
    cfields = _fields("cell_data", cell_data, len(seg), "segment")
    _validate.memory("VTK polyline output", 2.5 * (pts.nbytes + seg.nbytes + sum(a.nbytes for a in fields.values())
                                                   + sum(a.nbytes for a in cfields.values())))
    meshio = _meshio()
    cells = [("line", seg)] if len(seg) else []
    if cfields and not len(seg):
        raise InputError("cell_data given but lines has no segments")
    return _write(target, name, meshio.Mesh(pts, cells, point_data=fields,
                                            cell_data={k: [v] for k, v in cfields.items()}))


def _voxel_input(model) -> Tuple[np.ndarray, np.ndarray, Dict[str, np.ndarray]]:
    """(nodes, spacing, default fields) from a VoxelModel-like object or a (nodes, spacing) pair."""
    defaults: Dict[str, np.ndarray] = {}
    if isinstance(model, tuple):
        if len(model) != 2:
            raise InputError(f"model must be a VoxelModel or a (nodes, spacing) pair, got a tuple of {len(model)}")
        nodes, spacing = model
    elif hasattr(model, "nodes") and (hasattr(model, "spacing") or hasattr(model, "voxel_index")):
        nodes = model.nodes
        spacing = getattr(model, "spacing", None)
        if spacing is None:
            spacing = _spacing_from_index(_validate.array("nodes", nodes, shape=(None, 3)),
                                          np.asarray(model.voxel_index))
        for key in ("labels", "fibres"):
            value = getattr(model, key, None)
            if value is not None:
                defaults[key] = np.asarray(value)
    else:
        raise InputError(f"model must be a VoxelModel or a (nodes, spacing) pair, got {type(model).__name__}")
    nodes = _validate.array("nodes", nodes, shape=(None, 3))
    h = _validate.array("spacing", spacing, shape=(3,))
    if np.any(h <= 0):
        raise InputError(f"spacing must be positive (cm), got {h.tolist()}")
    return nodes, h, defaults


def _spacing_from_index(nodes: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Voxel spacing per axis from node centres and their voxel indices (a model without .spacing)."""
    if index.shape != nodes.shape or index.dtype.kind not in "iu":
        raise InputError(f"model.voxel_index must be ({len(nodes)}, 3) integers, got {index.dtype} {index.shape}")
    span, steps = np.ptp(nodes, axis=0) if len(nodes) else np.zeros(3), np.ptp(index, axis=0) if len(index) else 0
    if np.any(np.asarray(steps) == 0):
        raise InputError("model has no spacing attribute and a single voxel layer along an axis: give "
                         "(nodes, spacing) instead")
    return span / steps


def write_voxels(target, model, point_data: Optional[Mapping] = None, *, name: Optional[str] = None) -> str:
    """Write a voxel model as VTK hexahedra (one per node's voxel, corners shared); return the path.

    Parameters
    ----------
    target : a file path (``.vtu``/``.vtk``) or a ResultsFolder (then ``name`` is the file name).
    model : a :class:`myoscale.model.VoxelModel` (its ``labels`` and ``fibres`` are written too,
        unless ``point_data`` has fields of those names) or a pair ``(nodes, spacing)``: (N, 3)
        voxel centres on a grid of spacing (3,) cm.
    point_data : per-node fields; each becomes the cell data of the node's voxel (cell i = node i),
        so ParaView shows voxel-constant colours and thresholds whole voxels.

    Memory: about 600 bytes per voxel (checked against the memory budget first).
    """
    nodes, h, fields = _voxel_input(model)
    n = len(nodes)
    _validate.memory(f"VTK voxel output of {n} voxels", 600.0 * n)
    if point_data is not None and not isinstance(point_data, Mapping):
        raise InputError(f"point_data must be a mapping name -> array, got {type(point_data).__name__}")
    fields = _fields("point_data", {**fields, **(point_data or {})}, n, "node (voxel)")
    if n == 0:
        raise InputError("model has no nodes: nothing to write")
    lo = nodes.min(axis=0)
    rel = (nodes - lo) / h
    idx = np.rint(rel).astype(np.int64)
    off = np.abs(rel - idx).max(axis=1)
    if off.max() > 1e-6:
        bad = int(np.argmax(off))
        raise InputError(f"nodes are not voxel centres on a grid of spacing {h.tolist()} cm: node {bad} "
                         f"{nodes[bad].tolist()} is {off[bad]:.3g} voxels off the grid")
    dims = idx.max(axis=0) + 2  # corner grid size per axis
    corner = (idx[:, None, :] + _HEX_CORNERS[None, :, :]).reshape(-1, 3)
    key = (corner[:, 0] * dims[1] + corner[:, 1]) * dims[2] + corner[:, 2]
    unique, inverse = np.unique(key, return_inverse=True)
    ijk = np.column_stack([unique // (dims[1] * dims[2]), (unique // dims[2]) % dims[1], unique % dims[2]])
    points = lo - 0.5 * h + ijk * h
    hexes = inverse.reshape(n, 8).astype(np.int64)
    meshio = _meshio()
    return _write(target, name, meshio.Mesh(points, [("hexahedron", hexes)],
                                            cell_data={k: [v] for k, v in fields.items()}))


class PvdSeries(_ClosedOnSuccess):
    """A time series as a ParaView ``.pvd`` collection, written by :meth:`close` -- after its files.

    Parameters
    ----------
    folder : the ResultsFolder (or an existing folder path) the series' files are written into.
    name : the collection's name: the file is ``<name>.pvd``; :meth:`next_name` proposes
        ``<name>_00000.vtu``, ``<name>_00001.vtu``, ...

    ``add(time, filename)`` records a file already written in the folder (times in ms, strictly
    increasing). Used as a context manager, the collection is written only when the block ends
    without an exception, so a ParaView user never opens a half series. Memory: a few bytes per step.
    """

    def __init__(self, folder, name: str):
        if isinstance(folder, ResultsFolder):
            self.folder: Union[ResultsFolder, str] = folder
            self._dir = folder.path
        elif isinstance(folder, (str, os.PathLike)) and os.fspath(folder) and os.path.isdir(folder):
            self.folder = self._dir = os.path.abspath(os.fspath(folder))
        else:
            raise InputError(f"folder must be a ResultsFolder or an existing folder, got {folder!r}")
        if not isinstance(name, str) or not name or os.sep in name or name.startswith(".") \
                or name.endswith(".pvd"):
            raise InputError(f"name must be a plain series name without '.pvd' or folders, got {name!r}")
        self.name = name
        self.filename = name + ".pvd"
        self.steps: List[Tuple[float, str]] = []
        self._closed = False

    def next_name(self, ext: str = ".vtu") -> str:
        """The conventional file name of the next step: ``<name>_<5-digit index><ext>``."""
        _format_of("x" + ext)
        return f"{self.name}_{len(self.steps):05d}{ext}"

    def add(self, time, filename: str) -> None:
        """Record `filename` (a file of the folder, already written) as the state at `time` (ms)."""
        if self._closed:
            raise InputError(f"series {self.filename!r} is closed")
        t = _validate.finite("time", time)
        if self.steps and not t > self.steps[-1][0]:
            raise InputError(f"time must increase: {t} ms follows {self.steps[-1][0]} ms in series {self.filename!r}")
        if not isinstance(filename, str) or os.path.basename(filename) != filename:
            raise InputError(f"filename must be a plain file name in the series' folder, got {filename!r}")
        _format_of(filename)
        if not os.path.isfile(os.path.join(self._dir, filename)):
            raise InputError(f"filename {filename!r} is not (yet) written in {self._dir!r}")
        self.steps.append((t, filename))

    def xml(self) -> str:
        root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
        coll = ET.SubElement(root, "Collection")
        for t, f in self.steps:
            ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0", file=f)
        ET.indent(root)
        return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"

    def close(self) -> str:
        """Write ``<name>.pvd`` (atomically) and return its path; no steps may be added after."""
        if self._closed:
            raise InputError(f"series {self.filename!r} is already closed")
        data = self.xml().encode()

        def writer(tmp):
            with open(tmp, "wb") as fh:
                fh.write(data)
        if isinstance(self.folder, ResultsFolder):
            path = self.folder.write_with(self.filename, writer)
        else:
            path = os.path.join(self._dir, self.filename)
            write_atomic(path, writer)
        self._closed = True
        return path


def read_pvd(path) -> List[Tuple[float, str]]:
    """The (time, file path) pairs of a ``.pvd`` collection, in file order (paths made absolute)."""
    if not isinstance(path, (str, os.PathLike)) or not os.path.isfile(path):
        raise InputError(f"path must be an existing .pvd file, got {path!r}")
    try:
        root = ET.parse(os.fspath(path)).getroot()
    except ET.ParseError as exc:
        raise InputError(f"path {os.fspath(path)!r} is not a readable .pvd file: {exc}") from None
    base = os.path.dirname(os.path.abspath(os.fspath(path)))
    out = []
    for ds in root.iter("DataSet"):
        try:
            t = float(ds.get("timestep", "nan"))
        except ValueError:
            t = math.nan
        out.append((t, os.path.join(base, ds.get("file", ""))))
    return out
