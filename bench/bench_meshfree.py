"""Meshfree core (SPEC.md §7): RK shape functions + SCNI smoothed gradients.

meshfree_voxel:     a ~10^5-node voxel block (d = 1.5, box supports, linear
                    basis, cubic kernel, 2x2 Gauss points per box face).
meshfree_scattered: random nodes with clipped Voronoi cells (Qhull neighbours,
                    C++ clipping), radial supports a_I = d r_k (k = 2 dim).

Both compare the C++ shape-function construction against a vectorized
NumPy/SciPy implementation of the same algorithm (cKDTree neighbours, batched
moment matrices, numpy.linalg.solve) on a smaller node set, as a ratio of
node-neighbour pairs per second (> 1: C++ faster). Single thread (threads=1),
so pairs/s is per core.
"""
from __future__ import annotations

import resource
import time

import numpy as np
from scipy.spatial import cKDTree

import myoscale.meshfree as mf


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _cubic(z):
    return np.where(z <= 0.5, 2 / 3 - 4 * z**2 + 4 * z**3, np.where(z <= 1, 4 / 3 * (1 - z) ** 3, 0.0)), \
        np.where(z <= 0.5, -8 * z + 12 * z**2, np.where(z <= 1, -4 * (1 - z) ** 2, 0.0))


def numpy_shape_functions(nodes, support, points, box=True):
    """Reference: the same RK construction (SPEC.md §7.2), vectorized over pairs."""
    P, dim = points.shape
    amax = support.max(axis=0)
    tree = cKDTree(nodes)
    lists = tree.query_ball_point(points, r=float(amax.max()), p=np.inf if box else 2)
    counts = np.fromiter((len(l) for l in lists), dtype=np.int64, count=P)
    pi = np.repeat(np.arange(P), counts)
    ni = np.concatenate([np.asarray(l, dtype=np.int64) for l in lists])
    dx = points[pi] - nodes[ni]
    a = support[ni]
    if box:
        keep = np.all(np.abs(dx) < a, axis=1)
    else:
        keep = np.linalg.norm(dx, axis=1) < a[:, 0]
    pi, ni, dx, a = pi[keep], ni[keep], dx[keep], a[keep]
    h = support.mean(axis=0)
    if box:
        phi_i, dphi_i = _cubic(np.abs(dx) / a)
        dphi_i = dphi_i * np.sign(dx) / a
        phi = np.prod(phi_i, axis=1)
        dphi = np.stack([dphi_i[:, k] * np.prod(np.delete(phi_i, k, axis=1), axis=1) for k in range(dim)], axis=1)
    else:
        r = np.linalg.norm(dx, axis=1)
        p0, d0 = _cubic(r / a[:, 0])
        phi = p0
        dphi = (d0 / (a[:, 0] * np.maximum(r, 1e-300)))[:, None] * dx
    H = np.concatenate([np.ones((len(pi), 1)), dx / h], axis=1)
    nb = dim + 1
    M = np.zeros((P, nb, nb))
    np.add.at(M, pi, phi[:, None, None] * H[:, :, None] * H[:, None, :])
    Hk = [np.eye(nb)[1 + k] / h[k] for k in range(dim)]
    Mk = []
    for k in range(dim):
        HHk = phi[:, None, None] * Hk[k][None, :, None] * H[:, None, :]
        t = np.zeros((P, nb, nb))
        np.add.at(t, pi, HHk + HHk.transpose(0, 2, 1) + dphi[:, k, None, None] * H[:, :, None] * H[:, None, :])
        Mk.append(t)
    e0 = np.zeros((P, nb, 1))
    e0[:, 0] = 1.0
    b = np.linalg.solve(M, e0)[:, :, 0]
    bk = [-np.linalg.solve(M, (Mk[k] @ b[:, :, None]))[:, :, 0] for k in range(dim)]
    bH = np.einsum("pi,pi->p", b[pi], H)
    psi = bH * phi
    grad = np.stack([np.einsum("pi,pi->p", bk[k][pi], H) * phi + b[pi][:, 1 + k] / h[k] * phi + bH * dphi[:, k]
                     for k in range(dim)], axis=1)
    return pi, ni, psi, grad


def _reference_ratio(nodeset, params, points, box):
    rk = mf.RKApproximation(nodeset, params)
    t0 = time.perf_counter()
    sf = rk.shape_functions(points)
    t_cpp = time.perf_counter() - t0
    t0 = time.perf_counter()
    pi, ni, psi, grad = numpy_shape_functions(nodeset.nodes, nodeset.support, points, box)
    t_np = time.perf_counter() - t0
    diff = float(max(np.abs(sf.psi[pi, ni].A1 - psi).max(),
                     max(np.abs(sf.grad[k][pi, ni].A1 - grad[:, k]).max() for k in range(points.shape[1]))))
    pairs = sf.psi.nnz
    return {"ref_nodes": nodeset.n_nodes, "ref_pairs": pairs, "ref_cpp_pairs_per_s": pairs / t_cpp,
            "ref_numpy_pairs_per_s": pairs / t_np, "ref_max_abs_psi_diff": diff}, (pairs / t_cpp) / (pairs / t_np)


def _scni_pairs(rk, cells):
    """(pairs once per face point, pairs evaluated): the C++ SCNI caches Psi per block
    of 2048 consecutive cells (scni.cpp kBlock), so an interior face point whose two
    cells fall in different blocks is evaluated twice (single thread)."""
    psi = rk.shape_functions(cells.points, gradients=False).psi
    per_point = np.diff(psi.indptr)
    nb = cells.neighbour
    twice = (nb >= 0) & (cells.owner // 2048 != nb // 2048)
    return int(per_point.sum()), int(per_point.sum() + per_point[twice].sum())


def voxel(quick: bool) -> dict:
    n = (10, 10, 10) if quick else (47, 46, 46)  # 99 452 nodes
    s = 0.1  # cm
    params = mf.RKParameters()  # cubic, box, linear, d = 1.5
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    ns = mf.grid_nodes(n, s, dilation=params.dilation)
    rk = mf.RKApproximation(ns, params)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    sf = rk.shape_functions(ns.nodes)
    t_sf = time.perf_counter() - t0
    t0 = time.perf_counter()
    cells = mf.box_cells(ns)
    t_cells = time.perf_counter() - t0
    t0 = time.perf_counter()
    sg = mf.smoothed_gradients(rk, cells)
    t_scni = time.perf_counter() - t0
    rss_cpp = _rss_mb()
    scni_pairs, scni_evaluated = _scni_pairs(rk, cells)
    total = t_build + t_sf + t_cells + t_scni
    nref = (6, 6, 6) if quick else (20, 20, 20)
    ref_ns = mf.grid_nodes(nref, s)
    figures, ratio = _reference_ratio(ref_ns, params, ref_ns.nodes, box=True)
    out_bytes = sf.psi.nnz * (8 + 8 * 4) + sg.grad[0].nnz * (8 + 8 * 3)
    figures.update({
        "nodes": ns.n_nodes, "face_points": int(cells.weights.size),
        "time_build_s": t_build, "time_shape_functions_s": t_sf, "time_box_cells_s": t_cells,
        "time_scni_s": t_scni, "time_total_s": total,
        "shape_function_pairs": int(sf.psi.nnz), "scni_face_point_pairs": scni_pairs,
        "scni_pairs_evaluated": scni_evaluated,
        "shape_function_pairs_per_s_per_core": sf.psi.nnz / t_sf,
        "scni_face_point_pairs_per_s_per_core": scni_pairs / t_scni,
        "scni_evaluated_pairs_per_s_per_core": scni_evaluated / t_scni,
        "all_pairs_per_s_per_core": (sf.psi.nnz + scni_pairs) / total,
        "peak_rss_mb_after_cpp": rss_cpp, "rss_mb_before": rss0,
        "output_bytes_per_node": out_bytes / ns.n_nodes,
    })
    return {"figures": figures, "ratios": {"shape_functions_cpp_vs_numpy_per_pair": ratio},
            "notes": "goal 1e7 pairs/s/core; pairs = (evaluation point, covering node); SCNI rate per face-point "
                     "pair (each face point counted once) and per evaluated pair (block-boundary faces twice); "
                     "CSR with int64 indices: Psi+grad 40 B/pair, b~ 32 B/entry"}


def scattered(quick: bool) -> dict:
    dim = 3
    n = 600 if quick else 100_000
    rng = np.random.default_rng(2024)
    x = rng.uniform(0.0, 1.0, size=(n, dim))
    d = 2.0
    params = mf.RKParameters(support="radial")
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    ns = mf.scattered_nodes(x, dilation=d)
    rk = mf.RKApproximation(ns, params)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    sf = rk.shape_functions(ns.nodes)
    t_sf = time.perf_counter() - t0
    t0 = time.perf_counter()
    cells = mf.voronoi_cells(x, mf.PolytopeDomain.box([0.0] * dim, [1.0] * dim), n_gauss=1)
    t_cells = time.perf_counter() - t0
    t0 = time.perf_counter()
    sg = mf.smoothed_gradients(rk, cells)
    t_scni = time.perf_counter() - t0
    rss_cpp = _rss_mb()
    scni_pairs, scni_evaluated = _scni_pairs(rk, cells)
    total = t_build + t_sf + t_cells + t_scni
    xr = rng.uniform(0.0, 1.0, size=(300 if quick else 5000, dim))
    ref_ns = mf.scattered_nodes(xr, dilation=d)
    figures, ratio = _reference_ratio(ref_ns, params, ref_ns.nodes, box=False)
    figures.update({
        "nodes": n, "dilation": d, "k": 2 * dim, "face_points": int(cells.weights.size), "n_gauss": 1,
        "time_supports_and_grid_s": t_build, "time_shape_functions_s": t_sf, "time_voronoi_cells_s": t_cells,
        "time_scni_s": t_scni, "time_total_s": total,
        "shape_function_pairs": int(sf.psi.nnz), "scni_face_point_pairs": scni_pairs,
        "scni_pairs_evaluated": scni_evaluated,
        "shape_function_pairs_per_s_per_core": sf.psi.nnz / t_sf,
        "scni_face_point_pairs_per_s_per_core": scni_pairs / t_scni,
        "scni_evaluated_pairs_per_s_per_core": scni_evaluated / t_scni,
        "all_pairs_per_s_per_core": (sf.psi.nnz + scni_pairs) / total,
        "peak_rss_mb_after_cpp": rss_cpp, "rss_mb_before": rss0,
    })
    return {"figures": figures, "ratios": {"shape_functions_cpp_vs_numpy_per_pair": ratio},
            "notes": "3D random nodes in the unit cube, radial cubic supports d = 2 (k = 6), Voronoi cells from "
                     "Qhull neighbours clipped in C++, 1 point per face triangle"}


BENCHMARKS = {"meshfree_voxel": voxel, "meshfree_scattered": scattered}
