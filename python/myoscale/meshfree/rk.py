"""Reproducing-kernel shape functions (SPEC.md §7.1-7.2, dissertation eqs 5.1-5.12).

Shape functions and gradients are computed in C++ (``myoscale._core``) and
returned as ``scipy.sparse.csr_matrix`` (rows: evaluation points, columns:
nodes). Python only validates, chooses defaults and builds support sizes.

Support sizes (SPEC.md §7.1): ``a_i = d * s_i``, with ``s_i`` the nodal
spacing in direction ``i`` and ``d`` the dilation (default 1.5; SPEC uses 1.65
for the beam). For scattered nodes ``s`` is the distance from node I to its
k-th nearest neighbour (default ``k = 2 * dim``: on a regular grid that is the
grid spacing, so ``d`` keeps its grid meaning). Random nodes have clusters
and voids, so they need a larger dilation than grids for the moment matrix to
stay well conditioned at every point: ``scattered_nodes`` defaults to
``SCATTERED_DILATION`` = 2.5 (linear basis; the SCNI tests on random nodes
with Voronoi cells use 3.0 because face points in a void at a domain corner
need it; the quadratic basis needs 3.5 in 2D and 5 in 3D for 1e-12 RK-1).
A point whose moment matrix is singular or ill-conditioned raises
InputError naming the point and the remedy.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .. import _core, _validate
from ..errors import InputError

__all__ = ["SCATTERED_DILATION", "GridInfo", "NodeSet", "RKApproximation", "RKParameters", "ShapeFunctions",
           "VoxelGrid", "check_nodes", "grid_nodes", "kernel", "scattered_nodes", "voxel_nodes"]

#: Dilation used for scattered (random) nodes in the tests and benchmarks.
SCATTERED_DILATION = 2.5


#: Reproducing-kernel settings (SPEC.md §7.1-7.2), a C++ options struct:
#: ``RKParameters(kernel="cubic"|"quintic", support="box"|"radial",
#: basis="linear"|"quadratic", rcond_min=1e-10)``. Unknown fields (e.g. the
#: old ``dilation``) and wrong types are InputErrors naming the field; the
#: support sizes (the dilation) belong to the NodeSet (``grid_nodes(...,
#: dilation=)``, ``scattered_nodes(..., dilation=)``).
RKParameters = _core.RKParameters

@dataclass(frozen=True)
class GridInfo:
    """A regular node grid: node (i, j, k) at origin + (i, j, k) * spacing, C order."""

    shape: tuple
    spacing: tuple
    origin: tuple


@dataclass(frozen=True, eq=False)
class VoxelGrid:
    """A voxel mask on an image grid: ``mask`` (shape) bool, C order; ``spacing`` and
    ``origin`` (the centre of voxel (0, 0, 0)) per direction. Its nodes are the mask's
    voxel centres in C order (numpy.argwhere order); see :func:`voxel_nodes`."""

    mask: np.ndarray
    spacing: tuple
    origin: tuple

    @property
    def shape(self) -> tuple:
        return tuple(self.mask.shape)


@dataclass
class NodeSet:
    """Nodes (N, dim) and their support sizes a_Ii (N, dim).

    grid: the regular grid of grid nodes; voxels: the voxel mask of voxel nodes
    (:func:`voxel_nodes`); None for scattered nodes."""

    nodes: np.ndarray
    support: np.ndarray
    grid: Optional[GridInfo] = None
    voxels: Optional[VoxelGrid] = None

    @property
    def dim(self) -> int:
        return self.nodes.shape[1]

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]


@dataclass
class ShapeFunctions:
    """Psi (n_points x n_nodes) and, if requested, grad[i] = dPsi/dx_i (same pattern)."""

    psi: sp.csr_matrix
    grad: List[sp.csr_matrix] = field(default_factory=list)
    #: distinct neighbourhood patterns computed (pattern-cached voxel path), else None
    patterns: Optional[int] = None

    @property
    def pairs(self) -> int:
        """Number of (point, node) pairs with Psi_I(x) != 0 evaluated."""
        return int(self.psi.nnz)


def grid_nodes(shape: Sequence[int], spacing, origin=None, dilation: float = 1.5) -> NodeSet:
    """Nodes of a regular grid (pixel/voxel centres) with box supports a_i = d * s_i."""
    if isinstance(shape, (str, bytes)) or np.ndim(shape) != 1:
        raise InputError(f"shape must be a sequence of 1, 2 or 3 integers, got {shape!r}")
    shape = tuple(_validate.positive_int("shape entry", s, minimum=2) for s in shape)
    dim = len(shape)
    if dim not in (1, 2, 3):
        raise InputError(f"shape must have 1, 2 or 3 entries, got {len(shape)}")
    spacing = _per_direction("spacing", spacing, dim)
    origin = np.zeros(dim) if origin is None else _validate.array("origin", origin, shape=(dim,))
    for s in spacing:
        _validate.positive("spacing", s)
    d = _validate.positive("dilation", dilation)
    # nodes and supports (n x dim each) plus the meshgrid temporaries
    _validate.memory(f"grid_nodes({shape})", 8.0 * 4 * dim * float(np.prod(shape, dtype=float)))
    axes = [origin[i] + spacing[i] * np.arange(shape[i]) for i in range(dim)]
    mesh = np.meshgrid(*axes, indexing="ij")
    nodes = np.ascontiguousarray(np.stack([m.ravel() for m in mesh], axis=1))
    support = np.tile(d * np.asarray(spacing), (nodes.shape[0], 1))
    return NodeSet(nodes, support, GridInfo(shape, tuple(spacing), tuple(float(o) for o in origin)))


def voxel_nodes(mask, spacing, origin=None, dilation: float = 1.5) -> NodeSet:
    """Nodes at the centres of the mask's voxels (C order) with box supports a_i = d * s_i.

    mask: (n_1[, n_2[, n_3]]) bool (or 0/1 integers), at least 2 voxels per direction;
    spacing: one number or one per direction (> 0); origin: the centre of voxel
    (0, ...) (default 0). The node set carries the mask (``voxels``), which
    :func:`~myoscale.meshfree.scni.voxel_cells` and the pattern-cached paths use.
    """
    m = np.asarray(mask)
    if m.dtype.kind not in "biu" or m.ndim not in (1, 2, 3):
        raise InputError(f"mask must be a 1, 2 or 3-dimensional bool array, got shape {m.shape}, dtype {m.dtype}")
    if m.dtype.kind != "b" and not np.isin(m, (0, 1)).all():
        raise InputError("mask must hold only 0 and 1 (or bools)")
    dim = m.ndim
    for i, n in enumerate(m.shape):
        if n < 2:
            raise InputError(f"mask must have at least 2 voxels per direction, got {n} in direction {i}")
    spacing = _per_direction("spacing", spacing, dim)
    for s in spacing:
        _validate.positive("spacing", s)
    origin = np.zeros(dim) if origin is None else _validate.array("origin", origin, shape=(dim,))
    d = _validate.positive("dilation", dilation)
    m = np.ascontiguousarray(m, dtype=bool)
    n = int(np.count_nonzero(m))
    if n == 0:
        raise InputError("mask selects no voxel (it is empty)")
    # nodes, supports and the argwhere indices: (8 + 8 + 8) x dim bytes per node
    _validate.memory(f"voxel_nodes of {n} voxels", 8.0 * 3 * dim * n)
    idx = np.argwhere(m)
    nodes = np.ascontiguousarray(origin[None, :] + idx * spacing[None, :])
    support = np.tile(d * spacing, (n, 1))
    return NodeSet(nodes, support, voxels=VoxelGrid(m, tuple(float(x) for x in spacing),
                                                    tuple(float(x) for x in origin)))


def check_nodes(nodes) -> np.ndarray:
    """(N, dim) finite node coordinates without duplicates (errors name the nodes)."""
    x = np.asarray(nodes)
    if x.ndim != 2 or x.shape[1] not in (1, 2, 3):
        raise InputError(f"nodes must have shape (n, dim) with dim 1, 2 or 3, got {x.shape}")
    if x.dtype.kind in "iuf":
        bad = ~np.isfinite(np.asarray(x, dtype=float))
        if bad.any():
            i = int(np.flatnonzero(bad.any(axis=1))[0])
            raise InputError(f"node {i} has a non-finite coordinate {x[i].tolist()}")
    x = _validate.array("nodes", x, ndim=2)
    if x.shape[0] < x.shape[1] + 1:
        raise InputError(f"at least {x.shape[1] + 1} nodes are needed in {x.shape[1]}D, got {x.shape[0]}")
    dist, idx = cKDTree(x).query(x, k=2)
    dup = np.flatnonzero(dist[:, 1] <= 1e-12 * max(1.0, float(np.abs(x).max())))
    if dup.size:
        i = int(dup[0])
        j = int(idx[i, 1] if idx[i, 0] == i else idx[i, 0])  # the other node (ties come in any order)
        raise InputError(f"nodes {min(i, j)} and {max(i, j)} have the same coordinates {x[i].tolist()}: "
                         "remove duplicate nodes")
    return x


def scattered_nodes(nodes, dilation: float = SCATTERED_DILATION, k: Optional[int] = None) -> NodeSet:
    """Scattered nodes with isotropic supports a_I = d * (distance to the k-th nearest node).

    k defaults to 2 * dim (the grid spacing on a regular grid). The k-nearest
    neighbour query is a k-d tree (scipy.spatial.cKDTree), O(N log N).
    """
    x = check_nodes(nodes)
    dim = x.shape[1]
    k = 2 * dim if k is None else _validate.positive_int("k", k)
    if k >= x.shape[0]:
        raise InputError(f"k ({k}) must be smaller than the number of nodes ({x.shape[0]})")
    d = _validate.positive("dilation", dilation)
    dist, _ = cKDTree(x).query(x, k=k + 1)
    a = d * dist[:, k]
    return NodeSet(x, np.ascontiguousarray(np.repeat(a[:, None], dim, axis=1)))


class RKApproximation:
    """RK shape functions over a NodeSet (SPEC.md §7.2); the C++ neighbour grid is built once.

    params: an :data:`RKParameters` (default: cubic kernel, box supports, linear basis).
    """

    def __init__(self, nodeset: NodeSet, params: Optional[RKParameters] = None):
        if not isinstance(nodeset, NodeSet):
            raise InputError(f"nodeset must be a NodeSet (grid_nodes, scattered_nodes), got {type(nodeset).__name__}")
        params = RKParameters() if params is None else params
        if not isinstance(params, RKParameters):
            raise InputError(f"params must be a myoscale.meshfree.RKParameters, got {type(params).__name__}")
        self.params = params
        self.nodeset = nodeset
        if nodeset.grid is None and nodeset.voxels is None:
            check_nodes(nodeset.nodes)  # grid and voxel nodes are distinct by construction
        nodes = _validate.array("nodeset.nodes", nodeset.nodes, ndim=2)
        sup = _validate.array("support", nodeset.support, shape=nodes.shape)
        self._core = _core.ReproducingKernel(nodes, sup, params)

    @property
    def dim(self) -> int:
        return self.nodeset.dim

    @property
    def n_nodes(self) -> int:
        return self.nodeset.n_nodes

    def neighbour_estimate(self) -> float:
        """About how many nodes cover a point: the node density over the bounding box
        (grown by the mean support) times the support measure (memory estimates)."""
        x, a = self.nodeset.nodes, self.nodeset.support
        extent = np.ptp(x, axis=0) + 2.0 * a.mean(axis=0)
        if self.params.support == "radial":
            r = float(a[:, 0].mean())
            measure = {1: 2 * r, 2: np.pi * r * r, 3: 4.0 / 3.0 * np.pi * r ** 3}[self.dim]
        else:
            measure = float(np.prod(2.0 * a.mean(axis=0)))
        return float(min(self.n_nodes, max(1.0, self.n_nodes * measure / float(np.prod(extent)))))

    def shape_functions(self, points, gradients: bool = True, threads: Optional[int] = None) -> ShapeFunctions:
        """Psi_I(x) (and grad Psi_I) at the points (P, dim): sparse P x N matrices.

        threads: None for all cores, else >= 1. Ctrl-C stops the evaluation (myoscale.Interrupted).
        Memory: the result holds 12 width bytes per (point, covering node) pair (an int32 index and
        a float64 value in each of the width = 1, or 1 + dim with gradients, matrices; about 48
        pairs per point for 3D scattered nodes at d = 2); while it is built, the result (4 + 8
        width bytes per pair) and 4 bytes per pair of search keys exist at a time (the points
        run in Z-curve order: a first pass keeps each row's neighbours and counts them, the
        second evaluates each row into its final place in input order)."""
        p = _points("points", points, self.dim)
        if not isinstance(gradients, (bool, np.bool_)):
            raise InputError(f"gradients must be a bool, got {type(gradients).__name__} {gradients!r}")
        nthreads = _validate.threads("threads", threads)
        width = 1 + self.dim if gradients else 1
        # C++ row buffers + the final arrays + the SciPy index copies, with room to spare
        _validate.memory(f"shape functions at {p.shape[0]} points",
                         3.0 * p.shape[0] * self.neighbour_estimate() * 8.0 * (1 + width))
        indptr, indices, planes = self._core.evaluate(p, bool(gradients), nthreads)
        mats = _csr_planes(indptr, indices, planes, (p.shape[0], self.n_nodes))
        return ShapeFunctions(mats[0], mats[1:])


    def node_shape_functions(self, threads: Optional[int] = None, patterns: bool = True) -> ShapeFunctions:
        """Psi and grad Psi at the nodes themselves (N x N). For voxel nodes with one support
        size per direction, patterns=True computes each distinct neighbourhood pattern once
        (``.patterns`` counts them; equal to the per-node values to round-off)."""
        patterns = _validate.flag("patterns", patterns)
        vox = self.nodeset.voxels
        if not (patterns and vox is not None and _uniform(self.nodeset.support)):
            return self.shape_functions(self.nodeset.nodes, gradients=True, threads=threads)
        nthreads = _validate.threads("threads", threads)
        per_node = min(self.n_nodes, _window_voxels(self.nodeset.support[0], vox.spacing, 0.0))
        _validate.memory(f"shape functions at {self.n_nodes} nodes", self.n_nodes * per_node * (8.0 * (2 + self.dim) + 12.0))
        indptr, indices, planes, count = self._core.voxel_node_shape_functions(
            vox.mask.view(np.uint8), list(vox.spacing), list(vox.origin), nthreads)
        mats = _csr_planes(indptr, indices, planes, (self.n_nodes, self.n_nodes))
        return ShapeFunctions(mats[0], mats[1:], patterns=int(count))


def _window_voxels(support, spacing, extra: float) -> int:
    """Voxels of the pattern window: offsets o with |o_i| s_i < a_i + extra s_i (voxel.cpp window)."""
    w = np.maximum(np.ceil(np.asarray(support) / np.asarray(spacing) + extra - 1e-9) - 1, 0)
    return int(np.prod(2 * w + 1))


def _uniform(support: np.ndarray) -> bool:
    """One support size per direction for every node (the pattern paths' condition)."""
    return bool(support.shape[0] > 0 and np.all(support == support[:1]))


def _csr_components(indptr, indices, values, shape) -> List[sp.csr_matrix]:
    """One csr_matrix per value column of a C++ CSR triplet."""
    return _csr_planes(indptr, indices, [np.ascontiguousarray(values[:, c]) for c in range(values.shape[1])], shape)


def _csr_planes(indptr, indices, planes, shape) -> List[sp.csr_matrix]:
    """One csr_matrix per component array (the pattern paths' component-major values).

    SciPy narrows int64 indices to int32 when they fit, scanning and converting them once
    per matrix. Narrowing once here (nothing to do for the int32 indices the shape-function
    evaluation writes) and copying the narrow arrays gives the same matrices (each with its
    own index arrays, as before: in-place methods such as eliminate_zeros must not change
    the other components) in a third of the time."""
    i32 = np.iinfo(np.int32).max
    if indptr[-1] <= i32 and max(shape) <= i32:
        indptr, indices = indptr.astype(np.int32, copy=False), indices.astype(np.int32, copy=False)
    return [sp.csr_matrix((p, indices if c == 0 else indices.copy(), indptr if c == 0 else indptr.copy()),
                          shape=shape) for c, p in enumerate(planes)]


def kernel(z, kind: str = "cubic"):
    """B-spline kernel phi(z) and dphi/dz (SPEC.md §7.1) for z >= 0 (array)."""
    _validate.choice("kind", kind, ("cubic", "quintic"))
    zz = _validate.array("z", z)
    if (zz < 0).any():
        raise InputError(f"z must be >= 0, got {zz[zz < 0].ravel()[0]}")
    return _core.meshfree_kernel(zz, kind)


def _points(name: str, points, dim: int) -> np.ndarray:
    p = np.asarray(points)
    if p.ndim == 1 and dim == 1:
        p = p[:, None]
    if p.ndim != 2 or p.shape[1] != dim:
        raise InputError(f"{name} must have shape (n, {dim}), got {p.shape}")
    if p.dtype.kind in "iuf":
        bad = ~np.isfinite(np.asarray(p, dtype=float))
        if bad.any():
            i = int(np.flatnonzero(bad.any(axis=1))[0])
            raise InputError(f"point {i} has a non-finite coordinate {p[i].tolist()}")
    return _validate.array(name, p, ndim=2)


def _per_direction(name: str, value, dim: int) -> np.ndarray:
    v = np.atleast_1d(np.asarray(value))
    if v.dtype.kind not in "iuf":
        raise InputError(f"{name} must be a number or {dim} numbers, got {value!r}")
    v = v.astype(float)
    if v.size == 1:
        v = np.repeat(v, dim)
    if v.shape != (dim,):
        raise InputError(f"{name} must be a number or have {dim} entries, got {np.shape(value)}")
    return v
