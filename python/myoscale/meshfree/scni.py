"""SCNI integration cells and smoothed gradients (SPEC.md §7.3, dissertation eqs 5.13-5.15).

    b~_iI(x_L) = (1/V_L) \\oint_{dOmega_L} Psi_I(x) n_i(x) dGamma

Cells are described by their face quadrature (IntegrationCells): every face
point has an owner cell (outward normal n) and, on interior faces, a
neighbour cell (which sees -n), so neighbouring cells share their face points
and conform. Box cells for pixel/voxel grids are built in C++ (clipped to the
bounding box: half and quarter cells on its boundary). Voronoi cells for
scattered nodes: Qhull (scipy.spatial.Delaunay) gives the Voronoi neighbours,
C++ clips each cell against the convex pieces of the domain (a non-convex
domain such as an L-shape is passed as its decomposition into convex pieces;
no polygon library is needed). The face integration of Psi and the assembly
of b~ are C++.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Sequence, Union

import numpy as np
import scipy.sparse as sp
from scipy.spatial import Delaunay
from scipy.spatial import QhullError

from .. import _core, _validate
from ..errors import InputError
from .rk import (NodeSet, RKApproximation, VoxelGrid, _csr_components, _csr_planes, _uniform, _window_voxels,
                 check_nodes)

__all__ = ["IntegrationCells", "PolytopeDomain", "SmoothedGradients", "box_cells", "smoothed_gradients",
           "voronoi_cells", "voxel_cells"]


@dataclass
class IntegrationCells:
    """Face quadrature of the nodal integration cells.

    points (Q, dim), normals (Q, dim) outward from owner, weights (Q,) =
    Gauss weight x face measure, owner (Q,), neighbour (Q,) (-1 on the domain
    boundary), volumes (n_cells,). node (n_cells,): the node each cell belongs
    to, for sub-cell SCNI (several smoothing cells per node, see
    :func:`box_cells`); None means one cell per node, cell L = node L.
    voxels, n_gauss: the voxel mask and Gauss order of cells made by
    :func:`voxel_cells` (they enable the pattern-cached smoothed gradients).
    """

    points: np.ndarray
    normals: np.ndarray
    weights: np.ndarray
    owner: np.ndarray
    neighbour: np.ndarray
    volumes: np.ndarray
    node: Optional[np.ndarray] = None
    voxels: Optional[VoxelGrid] = None
    n_gauss: Optional[int] = None

    @property
    def cell_node(self) -> np.ndarray:
        """The node of every cell (arange(n_cells) for one cell per node)."""
        return np.arange(self.n_cells) if self.node is None else self.node

    @property
    def dim(self) -> int:
        return self.points.shape[1]

    @property
    def n_cells(self) -> int:
        return self.volumes.shape[0]

    @property
    def boundary(self) -> np.ndarray:
        """Mask of the face points on the domain boundary."""
        return self.neighbour < 0

    @classmethod
    def _from_core(cls, d: dict) -> "IntegrationCells":
        return cls(d["points"], d["normals"], d["weights"], d["owner"], d["neighbour"], d["volumes"])


@dataclass
class SmoothedGradients:
    """grad[i]: sparse n_cells x n_nodes matrix of b~_iI(x_L); volumes V_L."""

    grad: List[sp.csr_matrix]
    volumes: np.ndarray
    #: distinct neighbourhood patterns computed (pattern-cached voxel path), else None
    patterns: Optional[int] = None

    def displacement_gradient(self, u: np.ndarray) -> np.ndarray:
        """Smoothed grad u per cell, (n_cells, ncomp, dim), for nodal values u (N, ncomp)."""
        u = np.asarray(u, dtype=float)
        if u.ndim == 1:
            u = u[:, None]
        return np.stack([g @ u for g in self.grad], axis=2)


def box_cells(nodeset: NodeSet, n_gauss: int = 2, subcells: Union[int, Sequence[int]] = 1) -> IntegrationCells:
    """Box cells [x_L - s/2, x_L + s/2] of a grid NodeSet, clipped to its bounding box.

    subcells (int or one per direction, default 1): split every node's box into
    m_1 x ... x m_dim smoothing sub-cells, each with its own smoothed gradient
    and its own quadrature point (sub-cell SCNI). The sub-cells still satisfy
    the integration constraint (their smoothed gradients are exact divergence
    integrals), and they resolve strain variation inside a node's cell, which
    one-point SCNI averages away: in bending one cell through a thickness H of
    spacing s loses about (s/H)^2 of the stiffness (measured on NL-3 with
    161 x 2 x 9 nodes: 1.4 % too flexible), m sub-cells about (s/(m H))^2.
    """
    if not isinstance(nodeset, NodeSet):
        raise InputError(f"nodeset must be a NodeSet (grid_nodes), got {type(nodeset).__name__}")
    if nodeset.grid is None:
        raise InputError("box cells need grid nodes (made by grid_nodes); use voronoi_cells for scattered nodes")
    g = nodeset.grid
    n_gauss = _validate.positive_int("n_gauss", n_gauss)
    dim = len(g.shape)
    m = [subcells] * dim if np.ndim(subcells) == 0 else list(subcells)
    if len(m) != dim:
        raise InputError(f"subcells must be one integer or {dim} (one per direction), got {subcells!r}")
    m = [_validate.positive_int("subcells entry", k) for k in m]
    # face points x (2 dim + 4) numbers: points, normals, weight, owner, neighbour (x 2: C++ and NumPy)
    n_cells = float(np.prod(np.asarray(g.shape, dtype=float) * np.asarray(m, dtype=float)))
    _validate.memory(f"box cells of {g.shape} nodes", 2.0 * 8.0 * (2 * dim + 4) * n_cells * dim * n_gauss ** (dim - 1))
    if all(k == 1 for k in m):
        d = _core.meshfree_box_cell_faces(list(g.shape), list(g.spacing), list(g.origin), n_gauss)
        return IntegrationCells._from_core(d)
    return _sub_box_cells(g, n_gauss, m)


def voxel_cells(nodeset: NodeSet, n_gauss: int = 2) -> IntegrationCells:
    """SCNI box cells on the voxel mask of a :func:`~myoscale.meshfree.rk.voxel_nodes` node set.

    The cell of a voxel is its box [x - s/2, x + s/2], clipped to the image's box
    of voxel centres (SPEC.md §7.3: half and quarter cells on the image's outer
    slices). A face between two mask voxels is an interior face, shared by both
    cells; a face toward a voxel outside the mask (or the image edge) is a
    boundary face with the cell's outward normal. n_gauss^(dim-1) Gauss points
    per face. A full mask gives :func:`box_cells` exactly. Built in C++.
    """
    if not isinstance(nodeset, NodeSet):
        raise InputError(f"nodeset must be a NodeSet (voxel_nodes), got {type(nodeset).__name__}")
    vox = nodeset.voxels
    if vox is None:
        raise InputError("voxel cells need voxel nodes (made by voxel_nodes); use box_cells for grid nodes")
    n_gauss = _validate.positive_int("n_gauss", n_gauss)
    dim = vox.mask.ndim
    # at most 2 dim faces per node of n_gauss^(dim-1) points, (2 dim + 3) numbers each, C++ and NumPy copies
    _validate.memory(f"voxel cells of {nodeset.n_nodes} nodes",
                     2.0 * 8.0 * (2 * dim + 3) * nodeset.n_nodes * 2 * dim * n_gauss ** (dim - 1))
    d = _core.meshfree_masked_box_cell_faces(vox.mask.view(np.uint8), list(vox.spacing), list(vox.origin), n_gauss)
    cells = IntegrationCells._from_core(d)
    cells.voxels, cells.n_gauss = vox, n_gauss
    return cells


def _sub_box_cells(g, n_gauss: int, m: Sequence[int]) -> IntegrationCells:
    """Faces of the tensor grid of sub-boxes (vectorised over faces; loops over directions only)."""
    dim = len(g.shape)
    breaks, owner_node = [], []
    for a in range(dim):
        x = g.origin[a] + g.spacing[a] * np.arange(g.shape[a])
        lo = np.maximum(x - 0.5 * g.spacing[a], x[0])
        hi = np.minimum(x + 0.5 * g.spacing[a], x[-1])
        t = np.arange(m[a]) / m[a]
        breaks.append(np.r_[(lo[:, None] + (hi - lo)[:, None] * t[None, :]).ravel(), x[-1]])
        owner_node.append(np.repeat(np.arange(g.shape[a]), m[a]))
    ncell = [b.size - 1 for b in breaks]
    stride = [int(np.prod(ncell[a + 1:])) for a in range(dim)]
    widths = [np.diff(b) for b in breaks]
    gp, gw = np.polynomial.legendre.leggauss(n_gauss)
    pts, nrm, wts, own, nbr = [], [], [], [], []
    for a in range(dim):
        others = [b for b in range(dim) if b != a]
        # Gauss points of every face normal to axis a: the other directions' cells x Gauss points.
        coords, weights = [], []
        for b in others:
            mid = 0.5 * (breaks[b][1:] + breaks[b][:-1])
            coords.append((mid[:, None] + 0.5 * widths[b][:, None] * gp[None, :]).ravel())
            weights.append((0.5 * widths[b][:, None] * gw[None, :]).ravel())
        cell_other = [np.repeat(np.arange(ncell[b]), n_gauss) for b in others]
        grids = np.meshgrid(*coords, indexing="ij") if others else []
        wgrid = np.prod(np.meshgrid(*weights, indexing="ij"), axis=0).ravel() if others else np.ones(1)
        cgrid = [c.ravel() for c in np.meshgrid(*cell_other, indexing="ij")] if others else []
        nq = wgrid.size
        # C-order cell index = base (the other directions' cell indices) + i_a * stride[a]
        base = sum(c * stride[b] for c, b in zip(cgrid, others)) if others else np.zeros(1, dtype=np.int64)
        for j in range(ncell[a] + 1):  # face planes x_a = breaks[a][j]
            p = np.empty((nq, dim))
            p[:, a] = breaks[a][j]
            for k, b in enumerate(others):
                p[:, b] = grids[k].ravel()
            n = np.zeros((nq, dim))
            n[:, a] = -1.0 if j == 0 else 1.0  # the first plane's owner is the cell above it
            o = base + max(j - 1, 0) * stride[a]
            nb = base + j * stride[a] if 0 < j < ncell[a] else np.full(nq, -1)
            pts.append(p); nrm.append(n); wts.append(wgrid); own.append(o); nbr.append(nb)
    vol = np.prod(np.meshgrid(*widths, indexing="ij"), axis=0).ravel()
    node = np.ravel_multi_index([c.ravel() for c in np.meshgrid(*owner_node, indexing="ij")], tuple(g.shape))
    return IntegrationCells(np.ascontiguousarray(np.concatenate(pts)), np.ascontiguousarray(np.concatenate(nrm)),
                            np.concatenate(wts), np.concatenate(own).astype(np.int64),
                            np.concatenate(nbr).astype(np.int64), vol, node.astype(np.int64))


@dataclass
class PolytopeDomain:
    """A union of convex pieces {x : n . x <= c}, meeting face to face.

    normals (P, dim), offsets (P,), piece_indptr (pieces + 1): planes of each
    piece. volume: the domain's measure.
    """

    normals: np.ndarray
    offsets: np.ndarray
    piece_indptr: np.ndarray
    volume: float

    @property
    def dim(self) -> int:
        return self.normals.shape[1]

    @staticmethod
    def union_of_boxes(boxes: Sequence) -> "PolytopeDomain":
        """Boxes [(lo, hi), ...] that meet face to face (a conforming decomposition)."""
        normals, offsets, ptr, vol = [], [], [0], 0.0
        for lo, hi in boxes:
            lo = np.asarray(lo, dtype=float)
            hi = np.asarray(hi, dtype=float)
            if lo.shape != hi.shape or lo.ndim != 1 or not np.all(hi > lo):
                raise InputError(f"box ({lo.tolist()}, {hi.tolist()}) must have hi > lo in every direction")
            dim = lo.size
            for i in range(dim):
                e = np.zeros(dim)
                e[i] = 1.0
                normals += [e, -e]
                offsets += [hi[i], -lo[i]]
            ptr.append(len(offsets))
            vol += float(np.prod(hi - lo))
        return PolytopeDomain(np.array(normals), np.array(offsets), np.array(ptr, dtype=np.int64), vol)

    @staticmethod
    def annular_sector(inner: float, outer: float, angles, thickness: float) -> "PolytopeDomain":
        """Ring sector inner <= r <= outer over the polar angles `angles` (increasing, radians)
        extruded over 0 <= z <= thickness, as one convex piece per angle interval: the
        inner and outer arcs are the polygons through the points at `angles` (so polar-grid
        nodes at those angles lie on the boundary)."""
        th = _validate.array("angles", angles)
        if th.ndim != 1 or th.size < 2 or not np.all(np.diff(th) > 0) or th[-1] - th[0] >= np.pi:
            raise InputError("angles must be increasing, at least two, spanning less than pi")
        inner, outer = _validate.positive("inner", inner), _validate.positive("outer", outer)
        if not 0.0 < inner < outer:
            raise InputError(f"need 0 < inner < outer, got inner={inner}, outer={outer}")
        h = _validate.positive("thickness", thickness)
        t0, t1 = th[:-1], th[1:]
        ring = lambda r, t: np.stack([r * np.cos(t), r * np.sin(t)], -1)  # noqa: E731
        corners = np.stack([ring(inner, t0), ring(outer, t0), ring(outer, t1), ring(inner, t1)], axis=1)
        e = np.roll(corners, -1, axis=1) - corners  # counter-clockwise edges -> outward normals
        n2 = np.stack([e[..., 1], -e[..., 0]], -1)
        n2 /= np.linalg.norm(n2, axis=-1, keepdims=True)
        off2 = np.einsum("pki,pki->pk", n2, corners)
        P = corners.shape[0]
        normals = np.concatenate([np.concatenate([n2, np.zeros((P, 4, 1))], -1),
                                  np.broadcast_to([[[0, 0, 1.0], [0, 0, -1.0]]], (P, 2, 3))], axis=1).reshape(-1, 3)
        offsets = np.concatenate([off2, np.broadcast_to([h, 0.0], (P, 2))], axis=1).ravel()
        volume = float(0.5 * (outer ** 2 - inner ** 2) * np.sin(t1 - t0).sum() * h)
        return PolytopeDomain(normals, offsets, np.arange(0, 6 * P + 1, 6, dtype=np.int64), volume)

    @staticmethod
    def box(lo, hi) -> "PolytopeDomain":
        return PolytopeDomain.union_of_boxes([(lo, hi)])

    @staticmethod
    def l_shape_2d(size: float = 1.0) -> "PolytopeDomain":
        """[0, 2s]^2 minus [s, 2s]^2, as three s x s squares."""
        s = float(size)
        return PolytopeDomain.union_of_boxes([((0, 0), (s, s)), ((s, 0), (2 * s, s)), ((0, s), (s, 2 * s))])

    @staticmethod
    def l_shape_3d(size: float = 1.0, depth: float = 1.0) -> "PolytopeDomain":
        """The 2D L-shape extruded over [0, depth], as three boxes."""
        s, t = float(size), float(depth)
        return PolytopeDomain.union_of_boxes([((0, 0, 0), (s, s, t)), ((s, 0, 0), (2 * s, s, t)),
                                              ((0, s, 0), (s, 2 * s, t))])

    def contains(self, points, tol: float = 1e-12) -> np.ndarray:
        """Mask of points inside (or on the boundary of) the domain."""
        p = np.asarray(points, dtype=float)
        inside = np.zeros(p.shape[0], dtype=bool)
        for k in range(len(self.piece_indptr) - 1):
            a, b = self.piece_indptr[k], self.piece_indptr[k + 1]
            nrm = self.normals[a:b]
            scale = np.linalg.norm(nrm, axis=1)
            inside |= np.all(p @ nrm.T - self.offsets[a:b] <= tol * scale * (1 + np.abs(self.offsets[a:b])), axis=1)
        return inside


def voronoi_cells(nodes, domain: PolytopeDomain, n_gauss: int = 2,
                  min_volume_fraction: float = 1e-6) -> IntegrationCells:
    """Voronoi cells of scattered nodes (N, 2 or 3) clipped to the domain.

    Raises InputError for nodes outside the domain, for node sets Qhull cannot
    triangulate (all collinear/coplanar) and for degenerate cells (volume below
    min_volume_fraction x the mean cell volume), naming the node.
    """
    x = check_nodes(nodes.nodes if isinstance(nodes, NodeSet) else nodes)
    dim = x.shape[1]
    if not isinstance(domain, PolytopeDomain):
        raise InputError(f"domain must be a PolytopeDomain, got {type(domain).__name__}")
    min_volume_fraction = _validate.finite("min_volume_fraction", min_volume_fraction)  # range: C++
    if dim not in (2, 3):
        raise InputError(f"Voronoi cells need 2D or 3D nodes, got {dim}D")
    if domain.dim != dim:
        raise InputError(f"the domain is {domain.dim}D but the nodes are {dim}D")
    n_gauss = _validate.positive_int("n_gauss", n_gauss)
    outside = np.flatnonzero(~domain.contains(x, tol=1e-9))
    if outside.size:
        i = int(outside[0])
        raise InputError(f"node {i} at {x[i].tolist()} lies outside the domain: its Voronoi cell would be "
                         "empty; remove the node or enlarge the domain")
    try:
        tri = Delaunay(x)
    except QhullError as exc:
        raise InputError(f"Qhull cannot build the Voronoi diagram of these {x.shape[0]} nodes (all collinear "
                         f"or coplanar?): {str(exc).splitlines()[0]}") from None
    indptr, indices = tri.vertex_neighbor_vertices
    if len(tri.coplanar):
        i = int(tri.coplanar[0, 0])
        raise InputError(f"node {i} at {x[i].tolist()} was left out of the Delaunay triangulation by Qhull "
                         "(nearly coincident with another node): its Voronoi cell is degenerate")
    d = _core.meshfree_voronoi_cell_faces(x, indptr.astype(np.int64), indices.astype(np.int64),
                                          np.ascontiguousarray(domain.normals, dtype=float),
                                          np.ascontiguousarray(domain.offsets, dtype=float),
                                          np.asarray(domain.piece_indptr, dtype=np.int64),
                                          _core.VoronoiOptions(n_gauss=n_gauss,
                                                               min_volume_fraction=min_volume_fraction))
    return IntegrationCells._from_core(d)


def smoothed_gradients(rk: RKApproximation, cells: IntegrationCells, threads: Optional[int] = None,
                       patterns: bool = True) -> SmoothedGradients:
    """SCNI smoothed gradients b~_I(x_L) of every cell (SPEC.md §7.3), computed in C++.

    threads: None for all cores, else >= 1. Ctrl-C stops the loop (myoscale.Interrupted).
    patterns: for :func:`voxel_cells` on the same voxel nodes with one support size per
    direction, compute each distinct neighbourhood pattern once and copy it to the cells
    that share it (``.patterns`` counts them; equal to the per-cell path to round-off,
    tested to 1e-13); False forces the per-cell path."""
    if not isinstance(rk, RKApproximation):
        raise InputError(f"rk must be an RKApproximation, got {type(rk).__name__}")
    if not isinstance(cells, IntegrationCells):
        raise InputError(f"cells must be an IntegrationCells (box_cells, voronoi_cells), got {type(cells).__name__}")
    nthreads = _validate.threads("threads", threads)
    vox = cells.voxels
    if _validate.flag("patterns", patterns) and vox is not None and vox is rk.nodeset.voxels and \
            cells.node is None and _uniform(rk.nodeset.support):
        # rows of at most the window's voxels (offsets within a + s/2): C++ CSR + int32 index copies
        per_cell = min(rk.n_nodes, _window_voxels(rk.nodeset.support[0], vox.spacing, 0.5))
        _validate.memory(f"smoothed gradients of {rk.n_nodes} cells", rk.n_nodes * per_cell * (8.0 * (1 + rk.dim) + 12.0))
        indptr, indices, planes, count = rk._core.voxel_smoothed_gradients(
            vox.mask.view(np.uint8), list(vox.spacing), list(vox.origin), int(cells.n_gauss), nthreads)
        return SmoothedGradients(_csr_planes(indptr, indices, planes, (rk.n_nodes, rk.n_nodes)),
                                 cells.volumes, patterns=int(count))
    points = _validate.array("cells.points", cells.points, ndim=2)
    if points.shape[1] != rk.dim:
        raise InputError(f"the cells are {points.shape[1]}D but the nodes are {rk.dim}D")
    q = points.shape[0]
    normals = _validate.array("cells.normals", cells.normals, shape=(q, rk.dim))
    weights = _validate.array("cells.weights", cells.weights, shape=(q,))
    volumes = _validate.array("cells.volumes", cells.volumes, ndim=1)
    owner, neighbour = (_index_array(f"cells.{name}", getattr(cells, name), q) for name in ("owner", "neighbour"))
    n_cells = volumes.shape[0]
    if cells.node is None and n_cells != rk.n_nodes:
        raise InputError(f"SCNI needs one integration cell per node: {n_cells} cells for {rk.n_nodes} nodes")
    if cells.node is not None:
        nd = _index_array("cells.node", cells.node, n_cells)
        if nd.size == 0 or nd.min() < 0 or nd.max() >= rk.n_nodes or \
                np.bincount(nd, minlength=rk.n_nodes).min() == 0:
            raise InputError("cells.node must give every cell a node in [0, n_nodes) and every node a cell")
    # C++ row buffers and the merged CSR: about (2^dim x the cover of a point) nodes per cell
    per_cell = min(rk.n_nodes, (2 ** rk.dim) * rk.neighbour_estimate())
    _validate.memory(f"smoothed gradients of {n_cells} cells", 3.0 * n_cells * per_cell * 8.0 * (1 + rk.dim))
    indptr, indices, values = rk._core.smoothed_gradients(points, normals, weights, owner, neighbour, volumes,
                                                          nthreads)
    return SmoothedGradients(_csr_components(indptr, indices, values, (n_cells, rk.n_nodes)), volumes)


def _index_array(name: str, value, n: int) -> np.ndarray:
    """An (n,) integer array (float or bool indices are refused, not truncated)."""
    a = np.asarray(value)
    if a.dtype.kind not in "iu" or a.shape != (n,):
        raise InputError(f"{name} must be ({n},) integers, got shape {a.shape}, dtype {a.dtype}")
    return np.ascontiguousarray(a, dtype=np.int64)
