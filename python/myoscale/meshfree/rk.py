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

#: Dilation used for scattered (random) nodes in the tests and benchmarks.
SCATTERED_DILATION = 2.5


@dataclass(frozen=True)
class RKParameters:
    """Reproducing-kernel settings (SPEC.md §7.1-7.2).

    kernel:    "cubic" (eq 5.11, default) or "quintic" (eq 5.12) B-spline
    support:   "box" (tensor product, default for pixel grids) or "radial"
    basis:     "linear" (default) or "quadratic" (needs d >= 2 on grids)
    dilation:  normalised support d (dimensionless), default 1.5 (SPEC.md §7.1)
    rcond_min: smallest accepted reciprocal condition number of the scaled
               moment matrix; below it evaluation raises InputError
    """

    kernel: str = "cubic"
    support: str = "box"
    basis: str = "linear"
    dilation: float = 1.5
    rcond_min: float = 1e-10

    def validated(self) -> "RKParameters":
        _validate.choice("kernel", self.kernel, ("cubic", "quintic"))
        _validate.choice("support", self.support, ("box", "radial"))
        _validate.choice("basis", self.basis, ("linear", "quadratic"))
        _validate.positive("dilation", self.dilation)
        _validate.in_range("rcond_min", self.rcond_min, 0.0, 0.999)
        return self


@dataclass(frozen=True)
class GridInfo:
    """A regular node grid: node (i, j, k) at origin + (i, j, k) * spacing, C order."""

    shape: tuple
    spacing: tuple
    origin: tuple


@dataclass
class NodeSet:
    """Nodes (N, dim) and their support sizes a_Ii (N, dim)."""

    nodes: np.ndarray
    support: np.ndarray
    grid: Optional[GridInfo] = None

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

    @property
    def pairs(self) -> int:
        """Number of (point, node) pairs with Psi_I(x) != 0 evaluated."""
        return int(self.psi.nnz)


def grid_nodes(shape: Sequence[int], spacing, origin=None, dilation: float = 1.5) -> NodeSet:
    """Nodes of a regular grid (pixel/voxel centres) with box supports a_i = d * s_i."""
    shape = tuple(_validate.positive_int("shape entry", int(s), minimum=2) for s in shape)
    dim = len(shape)
    if dim not in (1, 2, 3):
        raise InputError(f"shape must have 1, 2 or 3 entries, got {len(shape)}")
    spacing = _per_direction("spacing", spacing, dim)
    origin = np.zeros(dim) if origin is None else _validate.array("origin", origin, shape=(dim,))
    for s in spacing:
        _validate.positive("spacing", s)
    d = _validate.positive("dilation", dilation)
    axes = [origin[i] + spacing[i] * np.arange(shape[i]) for i in range(dim)]
    mesh = np.meshgrid(*axes, indexing="ij")
    nodes = np.ascontiguousarray(np.stack([m.ravel() for m in mesh], axis=1))
    support = np.tile(d * np.asarray(spacing), (nodes.shape[0], 1))
    return NodeSet(nodes, support, GridInfo(shape, tuple(spacing), tuple(float(o) for o in origin)))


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
        j = int(idx[i, 1])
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
    """RK shape functions over a NodeSet (SPEC.md §7.2); the C++ neighbour grid is built once."""

    def __init__(self, nodeset: NodeSet, params: RKParameters = RKParameters()):
        self.params = params.validated()
        self.nodeset = nodeset
        if nodeset.grid is None:
            check_nodes(nodeset.nodes)
        sup = _validate.array("support", nodeset.support, shape=nodeset.nodes.shape)
        self._core = _core.ReproducingKernel(nodeset.nodes, sup, params.kernel, params.support,
                                             params.basis, float(params.rcond_min))

    @property
    def dim(self) -> int:
        return self.nodeset.dim

    @property
    def n_nodes(self) -> int:
        return self.nodeset.n_nodes

    def shape_functions(self, points, gradients: bool = True, threads: int = 1) -> ShapeFunctions:
        """Psi_I(x) (and grad Psi_I) at the points (P, dim): sparse P x N matrices."""
        p = _points("points", points, self.dim)
        indptr, indices, values = self._core.evaluate(p, bool(gradients), int(threads))
        shape = (p.shape[0], self.n_nodes)
        mats = [sp.csr_matrix((np.ascontiguousarray(values[:, c]), indices, indptr), shape=shape)
                for c in range(values.shape[1])]
        return ShapeFunctions(mats[0], mats[1:])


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
    v = np.atleast_1d(np.asarray(value, dtype=float))
    if v.size == 1:
        v = np.repeat(v, dim)
    if v.shape != (dim,):
        raise InputError(f"{name} must be a number or have {dim} entries, got {np.shape(value)}")
    return v
