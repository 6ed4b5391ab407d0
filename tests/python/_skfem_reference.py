"""Independent finite-element reference for the mechanics cross-checks (issue 5, SPEC.md §6.2-6.3, §8;
issue 18, SPEC.md §9.2 IMG-1).

The pieces, both written without myoscale so the cross-check tests the RKPM/SCNI
solver against code that shares nothing with it:

* :func:`mooney_rivlin_pk1`: closed-form first Piola stress P = dW/dF and its
  tangent A = dP/dF of the decoupled Mooney-Rivlin energy of SPEC.md §6.2-6.3(b),
      W = C10 (I1b - 3) + C01 (I2b - 3) + K/2 (J - 1)^2,
  I1b = J^(-2/3) I1, I2b = J^(-4/3) (I1^2 - tr C^2) / 2, I1 = tr C, derived directly in F
  (not through S and the material tangent, as myoscale's C++ does).
* :class:`PlaneStrainFE`: total-Lagrangian Newton with scikit-fem's assembly
  (LinearForm for the residual, BilinearForm for the tangent, condense for the
  Dirichlet conditions) on biquadratic quadrilaterals (ElementQuad2, which do
  not lock at K = 100 mu). The plane-strain state F = [[F2, 0], [0, 1]] is the
  exact reduction of the 3D problem the RK model solves (one slab with u_z = 0
  rollers on both z faces: its solution does not depend on z), so 2D Q2 here
  is the same boundary-value problem at a fraction of the cost of 27-node
  hexahedra.
* :func:`yeoh_pk1`: P and A of the decoupled Yeoh (reduced polynomial) energy of
  SPEC.md §6.3(a) (the tendon of Table 3-2), closed form in F like mooney_rivlin_pk1.
* :class:`HexFE`: the same Newton in 3D on triquadratic 27-node hexahedra
  (ElementHex2), one per voxel of :func:`voxel_hex_mesh` -- the IMG-1 reference
  (SPEC.md §9.2: quadratic elements do not lock at the tendon's K/mu ~ 8e3).

Units as in SPEC.md §0 (cm, N/cm^2); forces are per unit thickness.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, List, Sequence, Tuple

import numpy as np
from skfem import (Basis, BilinearForm, ElementHex2, ElementQuad2, ElementVector, LinearForm, MeshHex, MeshQuad,
                   condense, solve)
from scipy.sparse import coo_matrix
from skfem.helpers import grad


# ----------------------------------------------------------------------------- material


def mooney_rivlin_pk1(F: np.ndarray, C10: float, C01: float, K: float,
                      block: int = 3) -> Tuple[np.ndarray, np.ndarray]:
    """P (..., 3, 3) and A (..., b, b, b, b), A[..., i, J, k, L] = dP_iJ/dF_kL, closed form in F.

    block = b: only the components i, J, k, L < b of A (2: the in-plane block plane strain needs).

    With G = F^-T, B = F F^T, C = F^T F (dG_iJ/dF_kL = -G_iL G_kJ, dJ/dF = J G):
        dI1b/dF = J^(-2/3) (2F - 2/3 I1 G)
        dI2b/dF = J^(-4/3) (2 I1 F - 2 F C - 4/3 I2 G)
        dU/dF   = K (J - 1) J G
    """
    F = np.asarray(F, dtype=float)
    J = np.linalg.det(F)
    if np.any(J <= 0):
        raise FloatingPointError("det F <= 0 in the FE reference")
    G = np.swapaxes(np.linalg.inv(F), -1, -2)
    C = np.einsum("...ai,...aj->...ij", F, F)
    Bm = np.einsum("...ia,...ja->...ij", F, F)
    FC = np.einsum("...ia,...aj->...ij", F, C)
    I1 = np.einsum("...ii->...", C)
    I2 = 0.5 * (I1 ** 2 - np.einsum("...ij,...ji->...", C, C))
    j23, j43 = J ** (-2.0 / 3.0), J ** (-4.0 / 3.0)
    e = lambda a: a[..., None, None]  # scalar field -> broadcast over (i, J)
    f = lambda a: a[..., None, None, None, None]  # scalar field -> over (i, J, k, L)
    t1 = 2.0 * F - (2.0 / 3.0) * e(I1) * G
    t2 = 2.0 * e(I1) * F - 2.0 * FC - (4.0 / 3.0) * e(I2) * G
    P = C10 * e(j23) * t1 + C01 * e(j43) * t2 + K * e((J - 1.0) * J) * G

    # the tangent's block: every two-index factor restricted to i, J < b before the products
    b = int(block)
    F, G, C, Bm, FC, t1, t2 = (X[..., :b, :b] for X in (F, G, C, Bm, FC, t1, t2))
    eye = np.eye(b)
    # index juggling by broadcasting over (..., i, J, k, L) (much faster than einsum with '...')
    outer = lambda X, Y: X[..., :, :, None, None] * Y[..., None, None, :, :]  # X_iJ Y_kL
    cross = lambda X, Y: X[..., :, None, None, :] * np.swapaxes(Y, -1, -2)[..., None, :, :, None]  # X_iL Y_kJ
    GG = cross(G, G)  # G_iL G_kJ
    dd = eye[:, None, :, None] * eye[None, :, None, :]  # delta_ik delta_JL
    # d(F C)_iJ/dF_kL = delta_ik C_LJ + F_iL F_kJ + B_ik delta_JL
    dFC = (eye[:, None, :, None] * np.swapaxes(C, -1, -2)[..., None, :, None, :]
           + cross(F, F) + Bm[..., :, None, :, None] * eye[None, :, None, :])
    dI2 = 2.0 * (e(I1) * F - FC)
    A1 = C10 * (f(-2.0 / 3.0 * j23) * outer(t1, G)
                + f(j23) * (2.0 * dd - (4.0 / 3.0) * outer(G, F) + f(2.0 / 3.0 * I1) * GG))
    A2 = C01 * (f(-4.0 / 3.0 * j43) * outer(t2, G)
                + f(j43) * (4.0 * outer(F, F) + 2.0 * f(I1) * dd - 2.0 * dFC
                            - (4.0 / 3.0) * outer(G, dI2) + f(4.0 / 3.0 * I2) * GG))
    A3 = K * (f(2.0 * J * J - J) * outer(G, G) - f(J * J - J) * GG)
    return P, A1 + A2 + A3


def yeoh_pk1(F: np.ndarray, C10: float, C20: float, C30: float, K: float) -> Tuple[np.ndarray, np.ndarray]:
    """P (..., 3, 3) and A (..., 3, 3, 3, 3) of W = C10 x + C20 x^2 + C30 x^3 + K/2 (J - 1)^2,
    x = I1b - 3, I1b = J^(-2/3) tr(F^T F) (SPEC.md §6.3(a)), closed form in F.

    With G = F^-T and W1 = dW/dI1b = C10 + 2 C20 x + 3 C30 x^2, W11 = 2 C20 + 6 C30 x:
        dI1b/dF = J^(-2/3) (2F - 2/3 I1 G) =: D
        d2I1b/dF dF = J^(-2/3) (2 delta_ik delta_JL - 4/3 (F (x) G + G (x) F) + 4/9 I1 G (x) G
                      + 2/3 I1 G_iL G_kJ)
        P = W1 D + K (J - 1) J G,  A = W11 D (x) D + W1 d2I1b + K ((2J^2 - J) G (x) G - (J^2 - J) G_iL G_kJ)
    """
    F = np.asarray(F, dtype=float)
    J = np.linalg.det(F)
    if np.any(J <= 0):
        raise FloatingPointError("det F <= 0 in the FE reference")
    G = np.swapaxes(np.linalg.inv(F), -1, -2)
    I1 = np.einsum("...ij,...ij->...", F, F)
    j23 = J ** (-2.0 / 3.0)
    x = j23 * I1 - 3.0
    W1 = C10 + 2.0 * C20 * x + 3.0 * C30 * x ** 2
    W11 = 2.0 * C20 + 6.0 * C30 * x
    e = lambda a: a[..., None, None]
    f = lambda a: a[..., None, None, None, None]
    D = e(j23) * (2.0 * F - (2.0 / 3.0) * e(I1) * G)
    P = e(W1) * D + K * e((J - 1.0) * J) * G
    eye = np.eye(3)
    outer = lambda X, Y: X[..., :, :, None, None] * Y[..., None, None, :, :]
    GG = G[..., :, None, None, :] * np.swapaxes(G, -1, -2)[..., None, :, :, None]  # G_iL G_kJ
    dd = eye[:, None, :, None] * eye[None, :, None, :]
    d2 = f(j23) * (2.0 * dd - (4.0 / 3.0) * (outer(F, G) + outer(G, F)) + f(4.0 / 9.0 * I1) * outer(G, G)
                   + f(2.0 / 3.0 * I1) * GG)
    A = f(W11) * outer(D, D) + f(W1) * d2 + K * (f(2.0 * J * J - J) * outer(G, G) - f(J * J - J) * GG)
    return P, A


# ----------------------------------------------------------------------------- FE model


def graded_coordinates(breaks: Sequence[float], spacings: Sequence[float]) -> np.ndarray:
    """Mesh lines from breaks[0] to breaks[-1], spacing spacings[k] on [breaks[k], breaks[k+1]]."""
    lines = [float(breaks[0])]
    for x0, x1, h in zip(breaks[:-1], breaks[1:], spacings):
        n = int(round((x1 - x0) / h))
        if n < 1 or abs(n * h - (x1 - x0)) > 1e-12:
            raise ValueError(f"[{x0}, {x1}] is not a multiple of the spacing {h}")
        lines += list(np.linspace(x0, x1, n + 1)[1:])
    return np.array(lines)


def block_with_hole_mesh(xs: np.ndarray, ys: np.ndarray, hole: Tuple[float, float]) -> MeshQuad:
    """Quarter model [0, xs[-1]] x [0, ys[-1]] minus the hole [0, a) x [0, b) (a in xs, b in ys)."""
    m = MeshQuad.init_tensor(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float))
    mid = m.p[:, m.t].mean(axis=1)
    inside = (mid[0] < hole[0]) & (mid[1] < hole[1])
    return m.remove_elements(np.flatnonzero(inside))


def solve_condensed(K, rhs, D: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Solution of K x = rhs with x[D] given (skfem condense, SuperLU)."""
    return solve(*condense(K, rhs, D=D, x=x))


@dataclass
class FEResult:
    """Per load step: load factors (S,), reaction (S,) of the pulled face (x-force per unit
    thickness, internal force at its constrained DOFs), and displacements (S, P, 2) of the
    named points (mesh vertices)."""

    loads: np.ndarray
    reaction: np.ndarray
    points: np.ndarray
    n_dofs: int
    newton_iterations: List[int]
    seconds: float = 0.0


class PlaneStrainFE:
    """Total-Lagrangian plane-strain Newton on a MeshQuad with ElementQuad2 (skfem assembly).

    material(F (..., 3, 3)) -> (P, A) with full 3D indices; the plane-strain
    reduction keeps the in-plane components.
    """

    def __init__(self, mesh: MeshQuad, material: Callable, intorder: int = 4):
        self.mesh = mesh
        self.material = material
        self.basis = Basis(mesh, ElementVector(ElementQuad2()), intorder=intorder)
        self.n_dofs = self.basis.N

        @LinearForm
        def residual(v, w):
            return np.einsum("ij...,ij...->...", w["P"], grad(v))

        @BilinearForm
        def tangent(u, v, w):
            return np.einsum("ijkl...,ij...,kl...->...", w["A"], grad(v), grad(u))

        self._residual, self._tangent = residual, tangent

    def dofs(self, where: Callable, component: int) -> np.ndarray:
        """DOFs of one displacement component (0 = x, 1 = y) on the facets where(x) selects."""
        return self.basis.get_dofs(where).all(f"u^{component + 1}")

    def vertex_dofs(self, point: Sequence[float]) -> np.ndarray:
        """(u_x, u_y) DOFs of the mesh vertex at point."""
        d = np.linalg.norm(self.mesh.p.T - np.asarray(point)[None, :], axis=1)
        k = int(np.argmin(d))
        if d[k] > 1e-9:
            raise ValueError(f"{list(point)} is not a mesh vertex")
        return self.basis.nodal_dofs[:, k]

    def _deformation_gradients(self, u: np.ndarray) -> np.ndarray:
        """Plane-strain F (nel, nqp, 3, 3) at the quadrature points."""
        H = self.basis.interpolate(u).grad  # (2, 2, nel, nqp)
        F = np.zeros(H.shape[2:] + (3, 3))
        F[..., :2, :2] = np.moveaxis(H, (0, 1), (2, 3))
        return F + np.eye(3)

    def _stress(self, u: np.ndarray):
        """In-plane P (2, 2, nel, nqp) and A (2, 2, 2, 2, nel, nqp), skfem's layout."""
        P, A = self.material(self._deformation_gradients(u))
        P2 = np.moveaxis(P[..., :2, :2], (-2, -1), (0, 1))
        A2 = np.moveaxis(A[..., :2, :2, :2, :2], (-4, -3, -2, -1), (0, 1, 2, 3))
        return np.ascontiguousarray(P2), np.ascontiguousarray(A2)

    def _backtrack(self, u: np.ndarray, du: np.ndarray, cuts: int = 8) -> np.ndarray:
        """u + s du with the largest s = 2^-m that keeps det F > 0 at every quadrature point."""
        s = 1.0
        for _ in range(cuts):
            if np.linalg.det(self._deformation_gradients(u + s * du)).min() > 0:
                return u + s * du
            s *= 0.5
        raise RuntimeError("FE Newton: det F <= 0 even for a step of 2^-8 du")

    def internal_force(self, u: np.ndarray) -> np.ndarray:
        return self._linearize(u)[0]

    def _linearize(self, u: np.ndarray):
        """(R = internal force at u, a callable giving the tangent matrix at u)."""
        P, A = self._stress(u)
        return self._residual.assemble(self.basis, P=P), lambda: self._tangent.assemble(self.basis, A=A)

    def solve(self, fixed: Dict[str, np.ndarray], pulled: np.ndarray, displacement: float, load_steps: int,
              points: Sequence[Sequence[float]], tol: float = 1e-10, max_iterations: int = 20) -> FEResult:
        """Zero displacement on the DOFs in fixed, displacement x t on pulled (t = step / load_steps),
        no other loads. Newton to |R_free|_inf <= tol x |R_pulled|_inf at every step."""
        D = np.unique(np.concatenate(list(fixed.values()) + [pulled]))
        pdofs = [self.vertex_dofs(p) for p in points]
        u = np.zeros(self.n_dofs)
        loads, reac, pts, its = [], [], [], []
        free = np.setdiff1d(np.arange(self.n_dofs), D)
        u_prev = None
        for step in range(1, load_steps + 1):
            t = step / load_steps
            target = np.zeros(self.n_dofs)
            target[pulled] = t * displacement
            if u_prev is not None:  # linear extrapolation of the last two converged states
                guess = 2.0 * u - u_prev
                u_prev = u.copy()
                if np.linalg.det(self._deformation_gradients(guess)).min() > 0:
                    u = guess
            else:
                u_prev = u.copy()
            for it in range(1, max_iterations + 1):
                R, tangent = self._linearize(u)
                on_target = np.abs(u[D] - target[D]).max() == 0.0
                if on_target and np.abs(R[free]).max() <= tol * np.abs(R[pulled]).max():
                    break
                # the step's boundary increment goes through the tangent (first iteration), so
                # the interior follows it instead of inverting the elements next to the face
                K = tangent()
                du = np.zeros(self.n_dofs)
                du[D] = target[D] - u[D]
                du = solve_condensed(K, -R, D, du)
                u = self._backtrack(u, du)
                u[D] = target[D]
            else:
                raise RuntimeError(f"FE Newton did not converge at load step {step} (|R| = {np.abs(R[free]).max()})")
            loads.append(t)
            reac.append(float(R[pulled].sum()))
            pts.append([u[d] for d in pdofs])
            its.append(it)
        return FEResult(np.array(loads), np.array(reac), np.array(pts), self.n_dofs, its)


# ----------------------------------------------------------------------------- 3D hexahedra (IMG-1)


def voxel_hex_mesh(mask: np.ndarray, spacing: Sequence[float]) -> MeshHex:
    """One hexahedron per True voxel of mask (nx, ny, nz); voxel (i, j, k) is the box
    [i s_x, (i + 1) s_x] x ... (its centre at (i + 1/2) s, half a voxel off myoscale's
    node frame, which puts node (0, 0, 0) at the origin: shift by -s/2 to compare points)."""
    mask = np.asarray(mask, dtype=bool)
    lines = [np.arange(n + 1) * float(h) for n, h in zip(mask.shape, spacing)]
    m = MeshHex.init_tensor(*lines)
    mid = m.p[:, m.t].mean(axis=1)
    idx = tuple(np.floor(mid[a] / float(spacing[a])).astype(int) for a in range(3))
    return m.remove_elements(np.flatnonzero(~mask[idx]))


class HexFE(PlaneStrainFE):
    """Total-Lagrangian 3D Newton on a MeshHex with ElementHex2 (27 nodes; skfem's basis,
    quadrature and element DOFs) with the mean-dilatation volumetric treatment (the Q2/P0
    three-field method of Simo, Taylor and Pister, one pressure per element, the 3D "B-bar"
    for finite strain):

        Pi = sum_e [ int_e W_iso(F) dV + V_e U(theta_e) ],  theta_e = (1/V_e) int_e J dV,
        U = K/2 (theta - 1)^2,
        R = int P_iso : grad dv + U'(theta_e) b_e,   b_e = int_e J F^-T : grad dv dV,
        K = int A_iso + U'(theta_e) int_e J (G (x) G - G_iL G_kJ) + U''(theta_e) / V_e b_e (x) b_e.

    Plain 27-node elements lock at the tendon's K/mu ~ 8e3: on a 4 x 4 voxel section the
    clamped cylinder came out 2.9 x stiffer than this (and the 2 x 2 x 2 reduced volumetric rule
    failed to converge beyond 2 % strain). isochoric: F (..., 3, 3) -> (P, A (..., 3, 3, 3, 3))
    of W_iso; K the bulk modulus. The Newton loop is PlaneStrainFE's. :meth:`plane_dofs` selects
    DOFs by location (every node, not only facets), so a condition can hold the mid-plane nodes
    of a voxel layer as well as its face.
    """

    def __init__(self, mesh: MeshHex, isochoric: Callable, K: float, intorder: int = 4):
        self.mesh, self.isochoric, self.K = mesh, isochoric, float(K)
        self.basis = Basis(mesh, ElementVector(ElementHex2()), intorder=intorder)
        self.n_dofs = self.basis.N
        self._locs = self.basis.doflocs
        self._components = self.basis.split_indices()
        self._Gb = np.stack([phi[0].grad for phi in self.basis.basis])  # (81, 3, 3, nel, nqp)
        self._Gm = np.moveaxis(self._Gb.reshape(self._Gb.shape[0], 9, *self.basis.dx.shape), (2, 3), (0, 1))

    def plane_dofs(self, select: Callable, component: int) -> np.ndarray:
        """DOFs of one component (0, 1, 2) at the nodes x (3, n) where select(x) holds."""
        idx = np.asarray(self._components[component])
        return idx[np.asarray(select(self._locs[:, idx]), dtype=bool)]

    def _deformation_gradients(self, u: np.ndarray) -> np.ndarray:
        H = self.basis.interpolate(u).grad  # (3, 3, nel, nqp)
        return np.moveaxis(H, (0, 1), (2, 3)) + np.eye(3)

    def _linearize(self, u: np.ndarray):
        F = self._deformation_gradients(u)  # (e, q, 3, 3)
        P, A = self.isochoric(F)
        J = np.linalg.det(F)
        G = np.swapaxes(np.linalg.inv(F), -1, -2)
        w = self.basis.dx  # (e, q)
        V = w.sum(axis=1)
        theta = (J * w).sum(axis=1) / V
        p = self.K * (theta - 1.0)  # U'(theta) per element
        Gm = self._Gm  # (e, q, 81, 9)
        ne, nq = w.shape
        b = np.einsum("eqai,eqi,eq->ea", Gm, (J[..., None, None] * G).reshape(ne, nq, 9), w)
        Piso = np.einsum("eqai,eqi,eq->ea", Gm, P.reshape(ne, nq, 9), w)
        R = np.zeros(self.n_dofs)
        ed = self.basis.element_dofs  # (81, e)
        np.add.at(R, ed.T, Piso + p[:, None] * b)

        def tangent():
            GG = G[..., :, None, None, :] * np.swapaxes(G, -1, -2)[..., None, :, :, None]  # G_iL G_kJ
            outer = G[..., :, :, None, None] * G[..., None, None, :, :]
            At = A + (p[:, None] * J)[..., None, None, None, None] * (outer - GG)
            AG = np.matmul(At.reshape(ne, nq, 9, 9), np.swapaxes(Gm, -1, -2))  # (e, q, 9, 81)
            Gw = np.moveaxis(Gm * w[:, :, None, None], 2, 1).reshape(ne, Gm.shape[2], nq * 9)
            Ke = np.matmul(Gw, AG.reshape(ne, nq * 9, -1)) + (self.K / V)[:, None, None] * b[:, :, None] * b[:, None, :]
            rows = np.broadcast_to(ed.T[:, :, None], Ke.shape).ravel()
            cols = np.broadcast_to(ed.T[:, None, :], Ke.shape).ravel()
            n = self.n_dofs
            return coo_matrix((Ke.ravel(), (rows, cols)), shape=(n, n)).tocsr()

        return R, tangent
