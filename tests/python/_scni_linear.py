"""Small linear SCNI assemblies: Poisson and small-strain linear elasticity (SPEC.md §7.3),
a test helper of tests/python/test_meshfree_linear.py.

It lived in the package as myoscale.meshfree.linear, a second assembler with its own
spsolve that nothing in the package used (issue #11). It stays a test helper rather than
a thin user of the C++ assembly: the C++ layer assembles only the 3D finite-strain
problem with penalty conditions, and a Poisson or Nitsche term there is the "problem of
terms" of the next mechanics issue (#12). Here it checks the SCNI building blocks
(smoothed gradients, boundary face points, the integration constraint) on linear
problems with known convergence rates.

The pattern the nonlinear solver follows: smoothed gradients b~_I(x_L) per
nodal cell (SCNI), nodal integration of the bulk terms with the cell volumes
V_L, boundary terms on the boundary face points of the same cells.

Stiffness (Poisson, conductivity k):   K_IJ = sum_L V_L k b~_I(x_L) . b~_J(x_L)
Elasticity (Lame lambda, mu):          K = sum_L V_L G_L^T C G_L, G_L the smoothed
                                       displacement gradient of cell L
Body load (nodal integration):         f_I = sum_L V_L Psi_I(x_L) b(x_L)

Dirichlet conditions: RK shape functions are not interpolating, so u = g is
imposed weakly by Nitsche's method on the boundary face points x_q (weights
w_q, owner cell L_q), with the flux/traction taken from the owner's smoothed
gradient:

    K += - sum_q w_q [Psi(x_q)^T t(x_q) + t(x_q)^T Psi(x_q)] + sum_q w_q beta_q Psi^T Psi
    f += - sum_q w_q t_w(x_q) g(x_q) + sum_q w_q beta_q Psi(x_q)^T g(x_q)

with beta_q = nitsche_factor * modulus / h_q, h_q = V_{L_q}^(1/dim). Because
SCNI satisfies the integration constraint sum_L V_L b~_I = \\oint Psi_I n
on exactly these face points, a linear solution is reproduced to round-off
(the patch test), and the symmetric form keeps K symmetric positive
definite for nitsche_factor large enough (default 100).

Matrices are assembled with scipy.sparse products (no loops over nodes) and
solved with scipy.sparse.linalg.spsolve; the CHOLMOD interface comes with the
nonlinear solver.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, List, Optional

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from myoscale import _validate
from myoscale.errors import InputError
from myoscale.meshfree import IntegrationCells, RKApproximation, SmoothedGradients, smoothed_gradients

Field = Callable[[np.ndarray], np.ndarray]


@dataclass
class SCNIDiscretization:
    """Everything a linear SCNI assembly needs, computed once (C++ for every loop)."""

    rk: RKApproximation
    cells: IntegrationCells
    gradients: SmoothedGradients
    psi_nodes: sp.csr_matrix      # Psi_I(x_L), rows: cells/nodes L
    boundary_points: np.ndarray   # (Qb, dim)
    boundary_normals: np.ndarray
    boundary_weights: np.ndarray
    boundary_cells: np.ndarray    # owner cell of each boundary point
    psi_boundary: sp.csr_matrix   # Psi_I(x_q), rows: boundary points

    @property
    def dim(self) -> int:
        return self.rk.dim

    @property
    def n_nodes(self) -> int:
        return self.rk.n_nodes

    @property
    def cell_size(self) -> np.ndarray:
        """h_q = V^(1/dim) of each boundary point's owner cell."""
        return self.cells.volumes[self.boundary_cells] ** (1.0 / self.dim)


def scni_discretization(rk: RKApproximation, cells: IntegrationCells, threads: int = 1) -> SCNIDiscretization:
    """Smoothed gradients, Psi at the nodes and Psi at the boundary face points."""
    grads = smoothed_gradients(rk, cells, threads)
    psi_nodes = rk.shape_functions(rk.nodeset.nodes, gradients=False, threads=threads).psi
    b = cells.boundary
    psi_b = rk.shape_functions(cells.points[b], gradients=False, threads=threads).psi
    return SCNIDiscretization(rk, cells, grads, psi_nodes, cells.points[b], cells.normals[b], cells.weights[b],
                              cells.owner[b], psi_b)


@dataclass
class LinearSolution:
    """Nodal coefficients d (N,) or (N, dim); u(x) = sum_I Psi_I(x) d_I."""

    coefficients: np.ndarray
    stiffness: sp.csr_matrix
    load: np.ndarray
    disc: SCNIDiscretization

    def evaluate(self, points) -> np.ndarray:
        """u at arbitrary points."""
        return self.disc.rk.shape_functions(points, gradients=False).psi @ self.coefficients

    def gradient(self, points) -> np.ndarray:
        """grad u at arbitrary points: (P, dim) for Poisson, (P, dim, dim) [i, j] = du_i/dx_j for elasticity."""
        sf = self.disc.rk.shape_functions(points)
        return np.stack([g @ self.coefficients for g in sf.grad], axis=-1)


def _field(name: str, fn: Optional[Field], x: np.ndarray, shape_tail: tuple) -> np.ndarray:
    if fn is None:
        return np.zeros((x.shape[0],) + shape_tail)
    v = np.asarray(fn(x), dtype=float)
    want = (x.shape[0],) + shape_tail
    if v.shape != want:
        v = np.broadcast_to(v, want) if v.size in (1, int(np.prod(shape_tail))) else v
    if v.shape != want:
        raise InputError(f"{name}(x) must return shape {want} for {x.shape[0]} points, got {np.shape(v)}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{name}(x) returned non-finite values")
    return np.array(v)


def _dirichlet_mask(disc: SCNIDiscretization, where: Optional[Callable]) -> np.ndarray:
    if where is None:
        return np.ones(disc.boundary_points.shape[0], dtype=bool)
    m = np.asarray(where(disc.boundary_points), dtype=bool)
    if m.shape != (disc.boundary_points.shape[0],):
        raise InputError("dirichlet_where(x) must return one bool per boundary point")
    return m


def solve_poisson(disc: SCNIDiscretization, source: Optional[Field], dirichlet: Field,
                  conductivity: float = 1.0, dirichlet_where: Optional[Callable] = None,
                  flux: Optional[Field] = None, nitsche_factor: float = 100.0) -> LinearSolution:
    """-div(k grad u) = source in the domain, u = dirichlet on the Dirichlet boundary,
    k grad u . n = flux elsewhere on the boundary (default 0)."""
    k = _validate.positive("conductivity", conductivity)
    beta0 = _validate.positive("nitsche_factor", nitsche_factor)
    V = disc.cells.volumes
    B = disc.gradients.grad
    K = sum(Bi.T @ sp.diags(k * V) @ Bi for Bi in B)
    f = disc.psi_nodes.T @ (V * _field("source", source, disc.rk.nodeset.nodes, ()))
    dmask = _dirichlet_mask(disc, dirichlet_where)
    xq, nq, wq = disc.boundary_points, disc.boundary_normals, disc.boundary_weights
    if (~dmask).any() and flux is not None:
        wn = np.where(dmask, 0.0, wq)
        f = f + disc.psi_boundary.T @ (wn * _field("flux", flux, xq, ()))
    if dmask.any():
        idx = np.flatnonzero(dmask)
        P = disc.psi_boundary[idx]
        owner = disc.boundary_cells[idx]
        F = sum(sp.diags(k * nq[idx, i]) @ B[i][owner] for i in range(disc.dim))  # k grad u . n at x_q
        w = wq[idx]
        beta = beta0 * k / disc.cell_size[idx]
        W = sp.diags(w)
        K = K - (P.T @ W @ F + F.T @ W @ P) + P.T @ sp.diags(w * beta) @ P
        g = _field("dirichlet", dirichlet, xq[idx], ())
        f = f - F.T @ (w * g) + P.T @ (w * beta * g)
    K = sp.csr_matrix(K)
    d = spla.spsolve(K.tocsc(), f)
    return LinearSolution(np.asarray(d), K, np.asarray(f), disc)


def lame_parameters(youngs_modulus: float, poisson_ratio: float) -> tuple:
    """(lambda, mu) from E and nu (3D / plane strain)."""
    E = _validate.positive("youngs_modulus", youngs_modulus)
    nu = _validate.in_range("poisson_ratio", poisson_ratio, -0.999, 0.4999)
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def _component_selectors(n: int, dim: int) -> List[sp.csr_matrix]:
    """P_i: nodal scalar -> interleaved vector dof (dim*I + i)."""
    rows = np.arange(n)
    return [sp.csr_matrix((np.ones(n), (rows, dim * rows + i)), shape=(n, dim * n)) for i in range(dim)]


def solve_elasticity(disc: SCNIDiscretization, body_force: Optional[Field], dirichlet: Field,
                     youngs_modulus: float, poisson_ratio: float, dirichlet_where: Optional[Callable] = None,
                     traction: Optional[Field] = None, nitsche_factor: float = 100.0) -> LinearSolution:
    """Small-strain linear elasticity (plane strain in 2D): -div sigma = body_force,
    u = dirichlet on the Dirichlet boundary, sigma n = traction elsewhere (default 0).
    Units: moduli in N/cm^2, lengths in cm (SPEC.md §0). Coefficients are (N, dim)."""
    lam, mu = lame_parameters(youngs_modulus, poisson_ratio)
    beta0 = _validate.positive("nitsche_factor", nitsche_factor)
    dim, n = disc.dim, disc.n_nodes
    V = disc.cells.volumes
    Psel = _component_selectors(n, dim)
    # G[i][j]: smoothed du_i/dx_j per cell; S[i][j]: stress sigma_ij per cell.
    G = [[disc.gradients.grad[j] @ Psel[i] for j in range(dim)] for i in range(dim)]
    div = sum(G[k][k] for k in range(dim))
    S = [[mu * (G[i][j] + G[j][i]) + (lam * div if i == j else 0 * G[i][j]) for j in range(dim)] for i in range(dim)]
    DV = sp.diags(V)
    K = sum(G[i][j].T @ DV @ S[i][j] for i in range(dim) for j in range(dim))
    b = _field("body_force", body_force, disc.rk.nodeset.nodes, (dim,))
    f = sum(Psel[i].T @ (disc.psi_nodes.T @ (V * b[:, i])) for i in range(dim))
    dmask = _dirichlet_mask(disc, dirichlet_where)
    xq, nq, wq = disc.boundary_points, disc.boundary_normals, disc.boundary_weights
    if (~dmask).any() and traction is not None:
        wn = np.where(dmask, 0.0, wq)
        t = _field("traction", traction, xq, (dim,))
        f = f + sum(Psel[i].T @ (disc.psi_boundary.T @ (wn * t[:, i])) for i in range(dim))
    if dmask.any():
        idx = np.flatnonzero(dmask)
        owner = disc.boundary_cells[idx]
        P = disc.psi_boundary[idx]
        U = [P @ Psel[i] for i in range(dim)]
        T = [sum(sp.diags(nq[idx, j]) @ S[i][j][owner] for j in range(dim)) for i in range(dim)]
        w = wq[idx]
        beta = beta0 * (lam + 2 * mu) / disc.cell_size[idx]
        W, Wb = sp.diags(w), sp.diags(w * beta)
        for i in range(dim):
            K = K - (U[i].T @ W @ T[i] + T[i].T @ W @ U[i]) + U[i].T @ Wb @ U[i]
        g = _field("dirichlet", dirichlet, xq[idx], (dim,))
        for i in range(dim):
            f = f - T[i].T @ (w * g[:, i]) + U[i].T @ (w * beta * g[:, i])
    K = sp.csr_matrix(K)
    d = spla.spsolve(K.tocsc(), f)
    return LinearSolution(np.asarray(d).reshape(n, dim), K, np.asarray(f), disc)


def box_quadrature(lo, hi, cells_per_direction, n_gauss: int = 3):
    """Tensor Gauss points and weights over a box (for error norms), vectorized."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    dim = lo.size
    m = np.broadcast_to(np.asarray(cells_per_direction, dtype=int), (dim,))
    g, w = np.polynomial.legendre.leggauss(int(n_gauss))
    axes, wts = [], []
    for i in range(dim):
        h = (hi[i] - lo[i]) / m[i]
        left = lo[i] + h * np.arange(m[i])
        axes.append((left[:, None] + 0.5 * h * (1 + g)[None, :]).ravel())
        wts.append(np.tile(0.5 * h * w, m[i]))
    P = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
    W = np.prod(np.stack([a.ravel() for a in np.meshgrid(*wts, indexing="ij")], axis=1), axis=1)
    return P, W
