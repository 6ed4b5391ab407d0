"""Boundary-corrected nodal stress recovery (issue 16; used by MechanicsModel.nodal_stress).

The RK smoothing of the cell stresses (solver.MechanicsModel.nodal_stress) is exact for linear
fields but, at a wall, it reaches one-sidedly over a whole support of a curved field and nothing
tells it the wall's traction. In the pressurized thick cylinder (K = 10^4 mu, 8 x 13 nodes) that
boundary layer is the whole error: sigma_rr of the smoothed field is 10 % of p off at the inner
wall (its deviatoric part +12 %, the pressure -4 %), the interior rings within 3 %. Here the
known part of the wall traction is imposed on the recovered stress of every boundary node:

- the traction is known on a face point where it is loaded by a follower Pressure
  (t = -p n, n the current outward normal) or free (t = 0), in the Cartesian components that no
  Dirichlet condition selecting that face point holds (a roller on y: the x and z components,
  the shear of a symmetry plane, are zero; a fixed face: nothing is known). Faces under a dead
  Traction are left alone (not imposed).
- per node and kind of face (free or pressure x the known components) the area-weighted normal
  tensor sum w N N^T / sum w is split into its principal directions; those carrying at least
  10 % of the area are the node's wall normals (one for a smooth or polygonal curved wall, whose
  faces meet at small angles; two or three at an edge or corner of the body), pushed forward
  with the node's cell-averaged F (n ~ F^-T N).
- the recovered stress is the symmetric tensor closest to the smoothed one (Frobenius norm) with
  sigma n = t in the known components of every wall normal: s' = s - W^-1 C^T (C W^-1 C^T)^+ (C s - d)
  for the 6 components s, W = diag(1, 1, 1, 2, 2, 2).

It is applied to the per-node cell averages before the RK smoothing (so the wall error is not
spread inward) and to the smoothed field again (the smoothing mixes interior values into the
wall nodes). Measured (thick cylinder, ring-pair volumetric patches, max over the wall of
|sigma_rr - exact| / p): 8 x 13 nodes 3.98 % (without the correction 9.95 %), 13 x 21 2.11 % (4.59 %),
15 x 25 nodes 1.77 % (3.61 %), at K = 10^3 mu and 10^4 mu alike; the largest error is then at the
second ring of nodes from the inner wall, near the symmetry planes, where the cells themselves are off.

Memory: per boundary face point a group index; per boundary node at most 27 constraint rows
(27 x 6 doubles) while the correction runs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__: list = []

_SHARE = 0.1  # a principal direction of the normal tensor is a wall normal from this area share on
# index pairs of the 6 symmetric components (xx, yy, zz, yz, xz, xy)
_VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
_METRIC = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])


@dataclass
class Walls:
    """The wall normals of the boundary nodes of one problem (reference configuration).

    node (W,): the boundary node of each wall normal; normal (W, 3) unit reference normal;
    known (W, 3) bool: the traction components known there; pressure (W,) full-load follower
    pressure (0 on free faces)."""

    node: np.ndarray
    normal: np.ndarray
    known: np.ndarray
    pressure: np.ndarray


def walls(owner, normals, weights, known, pressure) -> Walls:
    """The wall normals from the boundary face points: owner (Q,) node, normals (Q, 3) reference
    outward, weights (Q,) dA0, known (Q, 3) bool (traction components known; a face point with
    none is skipped), pressure (Q,) full-load follower pressure (0 free; NaN: not imposed)."""
    use = known.any(axis=1) & np.isfinite(pressure)
    owner, normals, weights, known, pressure = owner[use], normals[use], weights[use], known[use], pressure[use]
    loaded = pressure != 0.0
    code = known @ np.array([1, 2, 4]) + 8 * loaded
    keys, group = np.unique(owner.astype(np.int64) * 16 + code, return_inverse=True)
    G = keys.size
    area = np.bincount(group, weights=weights, minlength=G)
    M = np.zeros((G, 3, 3))
    np.add.at(M, group, weights[:, None, None] * normals[:, :, None] * normals[:, None, :])
    M /= area[:, None, None]
    p = np.bincount(group, weights=weights * pressure, minlength=G) / area
    lam, vec = np.linalg.eigh(M)  # columns of vec: principal directions
    g, k = np.nonzero(lam >= _SHARE)
    bits = (keys[g] % 8)[:, None] & np.array([1, 2, 4])
    return Walls(node=keys[g] // 16, normal=np.ascontiguousarray(vec[g, :, k]), known=bits > 0, pressure=p[g])


def impose(sigma, walls: Walls, F_node, load: float) -> np.ndarray:
    """sigma (N, 3, 3) with sigma n = t imposed (known components) at the walls' nodes; F_node
    (N, 3, 3) the deformation gradient per node (current normals n ~ F^-T N); load: the load
    factor of the pressure."""
    out = np.array(sigma, dtype=float, copy=True)
    if walls.node.size == 0:
        return out
    nodes, slot = np.unique(walls.node, return_inverse=True)
    start = np.searchsorted(walls.node, nodes)  # walls.node is sorted (np.unique keys)
    rank = np.arange(walls.node.size) - start[slot]
    n = np.einsum("wji,wj->wi", np.linalg.inv(F_node[walls.node]), walls.normal)  # F^-T N
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = -(load * walls.pressure)[:, None] * n
    B, R = nodes.size, 3 * (int(rank.max()) + 1)
    C = np.zeros((B, R, 6))
    d = np.zeros((B, R))
    for comp in range(3):  # row (comp) of sigma n = sum_j sigma[comp, j] n_j in Voigt components
        row = 3 * rank + comp
        on = walls.known[:, comp]
        for v, (i, j) in enumerate(_VOIGT):
            coef = (n[:, j] if i == comp else 0.0) + (n[:, i] if j == comp and i != j else 0.0)
            C[slot[on], row[on], v] = np.broadcast_to(coef, n.shape[:1])[on]
        d[slot[on], row[on]] = t[on, comp]
    s = np.stack([out[nodes, i, j] for i, j in _VOIGT], axis=1)
    Ci = C / _METRIC  # C W^-1
    lam = np.einsum("brs,bs->br", np.linalg.pinv(np.einsum("brv,bsv->brs", Ci, C), rcond=1e-10),
                    np.einsum("brv,bv->br", C, s) - d)
    s = s - np.einsum("brv,br->bv", Ci, lam)
    for v, (i, j) in enumerate(_VOIGT):
        out[nodes, i, j] = s[:, v]
        out[nodes, j, i] = s[:, v]
    return out
