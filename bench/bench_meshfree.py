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

Measured 2026-12-17 ~23:10 UTC, 2 shared cores, load 11-13, branch h13h-work
(branch-free candidate filter, rcond estimate only where a cheap bound fails,
uninitialised result buffers in huge pages) against main d8a578d in the same
session, meshfree_scattered (10^5 nodes, 4.75e6 pairs, Psi + grad, one cold call):
shape functions 1.243 s CPU / 5.05 s wall = 3.82e6 pairs/s/core (main 1.370 s
CPU / 4.81 s wall = 3.47e6: 1.10x); SCNI 7.82e6 vs 7.01e6 face-point pairs/s/core
(1.12x). Warm repeated calls (same nodes, best of 2-3, load 7-17): with
gradients 0.85-1.10 s CPU = 4.3e6-5.6e6 pairs/s (main 1.18-1.21 s = 3.9e6-4.0e6),
values only 0.63-0.68 s = 7.0e6-7.6e6 (main 0.82-0.86 s = 5.5e6-5.8e6);
MYOSCALE_NO_HUGEPAGES=1 (4 KiB pages) 1.14 s / 0.75 s in the same minute as
0.975 s / 0.65 s with huge pages. The 5e6 goal with gradients is reached warm
on a good minute only, not on the cold call: not met.

Round 6 (the lead, 2026-12-18, idle machine, load 0.6-1.5, the same 10^5 scattered call with
gradients, 4.75e6 pairs, threads=1): the thread's row buffer is now reserved at twice the first 64
rows' mean (their Z-curve corner rows have 0.76 of the mean, so the old 17/16 margin under-reserved
and a doubling copy into fresh pages followed). Fresh processes: first call 1.17-1.31 s CPU (main
4171ea8 at 01:25: 1.17 s) and repeated calls 0.79-0.88 s (5.4e6-6.0e6 pairs/s/core) in the first
half hour; half an hour later, still idle, 1.02-1.18 s for first and repeated calls alike
(4.0e6-4.7e6), the same code: the machine's speed (STREAM 21.1 -> 16.7 GB/s meanwhile) moves the
figure by ~1/3. perf of a first call: clear_page_erms (the kernel zeroing fresh huge pages) 16 % of
the process's samples in one run and 1.8 % in another (fresh pages cost what the VM's memory state
makes them cost); numpy's first touch of 342 MB in a fresh process 0.235 s against 0.038 s
reused. The whole bench in one process (meshfree_voxel first, so the scattered call gets reused
pages): 0.766 s = 6.20e6 pairs/s/core at 01:17; in its own process 1.156 s / 1.240 s (4.1e6 /
3.8e6). The 5e6 goal holds on warm calls on a fast minute only: not claimed.

Round 7 (H13w, 2026-12-18 04:35-05:32 UTC, shared machine, load 5.7-10 on 2 cores; branch h13w-work
against main 0f582a5, same session, CPU time, threads=1). perf of a cold call on main: the kernel
zeroing fresh pages 33 % (the per-thread row buffer of every value, then the final arrays: 342 MB
of fresh pages for 171 MB of result), the neighbour search 28 % (bin columns: two divisions and a
square root each, ~50 columns of ~3 candidates per point over 4 support classes), the evaluation
17 %, std::sort of each row's ~48 neighbours 8 %. Now: two passes (the search keeps each row's
grid entries as 4-byte keys, the evaluation writes each row once, in its final place), neighbour
order by rank (no branch), a branch-free cubic spline, the moment matrices one at a time in
registers, bin ranges by multiplication. Results bit-identical to main (147 arrays: scattered
radial and box, cubic/quintic, linear/quadratic, grid and pattern paths, SCNI on box and Voronoi
cells, 1 and 2 threads). This benchmark, the two back to back (load 6.6-10): shape functions
0.832 s CPU / 1.69 s wall = 5.71e6 pairs/s/core against main 1.204 s / 3.16 s = 3.94e6: 1.45x;
SCNI 7.82e6 vs 7.51e6 face-point pairs/s/core; harness peak RSS 3.60 GB vs 5.04 GB. Cold calls in
fresh processes, alternating with main, 7 each (load 6.0-6.7): 0.684-0.757 s CPU (median 0.730 s,
6.5e6 pairs/s/core; wall median 1.48 s) against 0.938-1.170 s (median 1.061 s, 4.5e6; wall 2.10 s):
1.37x best to best, 1.45x median to median. The C++ call alone (no Python wrapping), alternating,
best of 4-5: 0.72 s vs 1.03 s (1.44x). So the 5e6 goal now holds on a loaded machine; the asked
margin (1.5x main, ~7.5e6 on a slow idle hour) is not quite reached (1.37-1.45x); 1e7 is not.
Left, by the last profile: the search's bin columns (~1/3: the two small support classes cost a
full visit each for a few candidates), the kernel (a square root and two divisions per pair) and
the moment sums (~1/3), and the Python layer's three index copies (SciPy matrices each own theirs).
Idle re-run by the lead after the merge (2026-12-18 05:52-05:55 UTC, main 9593fa3, load 0.7-1.9,
two runs in fresh processes; STREAM 18.9 then 14.9 GB/s in the benchmark beside it): shape
functions 0.683 / 0.674 s CPU = 6.96e6 / 7.05e6 pairs/s/core (main 0f582a5 at 04:35 UTC, idle:
0.771 s = 6.16e6; in yesterday's slow idle half hour 4.0e6-4.7e6); SCNI 9.12e6 / 8.98e6 face-point
pairs/s/core; C++ peak 1.55 GB, harness 3.60 GB. The 5e6 goal holds idle in both runs and at load
6-10 (5.71e6 above).
"""
from __future__ import annotations

import resource
import time

import numpy as np
from scipy.spatial import cKDTree

import myoscale.meshfree as mf


class _Clock:
    """Wall and CPU time of a section. The C++ runs single-threaded, so CPU
    time is core time: it stays meaningful on a shared, oversubscribed machine
    where wall time is inflated by other processes."""

    def __enter__(self):
        self.w, self.c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.w
        self.cpu = time.process_time() - self.c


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
    """C++ vs NumPy shape functions (values and gradients) on the same nodes and points."""
    rk = mf.RKApproximation(nodeset, params)
    with _Clock() as t_cpp:
        sf = rk.shape_functions(points, threads=1)
    with _Clock() as t_np:
        pi, ni, psi, grad = numpy_shape_functions(nodeset.nodes, nodeset.support, points, box)
    diff = float(max(np.abs(sf.psi[pi, ni].A1 - psi).max(),
                     max(np.abs(sf.grad[k][pi, ni].A1 - grad[:, k]).max() for k in range(points.shape[1]))))
    pairs = sf.psi.nnz
    return {"ref_nodes": nodeset.n_nodes, "ref_pairs": pairs, "ref_cpp_pairs_per_cpu_s": pairs / t_cpp.cpu,
            "ref_numpy_pairs_per_cpu_s": pairs / t_np.cpu, "ref_max_abs_psi_or_grad_diff": diff}, t_np.cpu / t_cpp.cpu


def _morton_rank(x):
    """Position of each node along the Z-curve the C++ SCNI visits cells in (NodeGrid::morton_order, neighbors.cpp)."""
    lo, hi = x.min(axis=0), x.max(axis=0)
    t = np.where(hi > lo, (x - lo) / np.where(hi > lo, hi - lo, 1.0), 0.0)
    c = np.clip(np.floor(t * 1024.0), 0, 1023).astype(np.uint64)
    key = np.zeros(x.shape[0], dtype=np.uint64)
    for b in range(9, -1, -1):
        for i in range(x.shape[1]):
            key = (key << np.uint64(1)) | ((c[:, i] >> np.uint64(b)) & np.uint64(1))
    rank = np.empty(x.shape[0], dtype=np.int64)
    rank[np.argsort(key, kind="stable")] = np.arange(x.shape[0])
    return rank


def _scni_pairs(rk, cells):
    """(pairs once per face point, pairs evaluated): the C++ SCNI caches Psi per block
    of 2048 cells consecutive in Morton order (scni.cpp kBlock), so an interior face
    point whose two cells fall in different blocks is evaluated twice (single thread)."""
    psi = rk.shape_functions(cells.points, gradients=False, threads=1).psi
    per_point = np.diff(psi.indptr)
    del psi
    block = _morton_rank(rk.nodeset.nodes) // 2048
    nb = cells.neighbour
    twice = (nb >= 0) & (block[cells.owner] != block[np.maximum(nb, 0)])
    return int(per_point.sum()), int(per_point.sum() + per_point[twice].sum())


def _figures(n_nodes, clocks, sf, cells, scni_pairs, scni_evaluated, rss0, rss_cpp):
    cpu = {k: v.cpu for k, v in clocks.items()}
    total = sum(cpu.values())
    f = {"nodes": n_nodes, "face_points": int(cells.weights.size)}
    f.update({f"cpu_{k}_s": v for k, v in cpu.items()})
    f.update({f"wall_{k}_s": v.wall for k, v in clocks.items()})
    f.update({
        "cpu_total_s": total,
        "shape_function_pairs": int(sf.psi.nnz), "scni_face_point_pairs": scni_pairs,
        "scni_pairs_evaluated": scni_evaluated,
        "shape_function_pairs_per_s_per_core": sf.psi.nnz / cpu["shape_functions"],
        "scni_face_point_pairs_per_s_per_core": scni_pairs / cpu["scni"],
        "scni_evaluated_pairs_per_s_per_core": scni_evaluated / cpu["scni"],
        "all_pairs_per_s_per_core": (sf.psi.nnz + scni_pairs) / total,
        "peak_rss_mb_after_cpp": rss_cpp, "rss_mb_before": rss0,
        "rss_bytes_per_node": (rss_cpp - rss0) * 1024**2 / n_nodes,
        "output_bytes_per_node": (sf.psi.nnz * (4 + 8 * (1 + cells.dim))) / n_nodes,
    })
    return f


NOTES = ("goal 1e7 pairs/s/core; pairs = (evaluation point, covering node); rates use CPU time of the "
         "single-threaded C++ (wall times also listed; the machine is shared); SCNI rate per face-point pair "
         "(each face point once) and per evaluated pair (faces between cells of different 2048-cell Morton "
         "blocks twice); the C++ writes the final CSR (int32 indices shared by Psi and grad, one array per component: 36 B per pair in 3D; SciPy's matrices then get their own index copies); peak_rss_mb_after_cpp is "
         "the core's peak, the harness's peak_rss_mb also includes the benchmark's own pair counting (Psi at "
         "every face point at once) and the NumPy reference")


def voxel(quick: bool) -> dict:
    n = (10, 10, 10) if quick else (47, 46, 46)  # 99 452 nodes
    s = 0.1  # cm
    params = mf.RKParameters()  # cubic, box, linear, d = 1.5
    rss0 = _rss_mb()
    clk = {}
    with _Clock() as clk["build"]:
        ns = mf.grid_nodes(n, s, dilation=1.5)  # the supports belong to the node set
        rk = mf.RKApproximation(ns, params)
    with _Clock() as clk["shape_functions"]:
        sf = rk.shape_functions(ns.nodes, threads=1)
    with _Clock() as clk["cells"]:
        cells = mf.box_cells(ns)
    with _Clock() as clk["scni"]:
        mf.smoothed_gradients(rk, cells, threads=1)
    rss_cpp = _rss_mb()
    scni_pairs, scni_evaluated = _scni_pairs(rk, cells)
    figures = _figures(ns.n_nodes, clk, sf, cells, scni_pairs, scni_evaluated, rss0, rss_cpp)
    nref = (6, 6, 6) if quick else (20, 20, 20)
    ref_ns = mf.grid_nodes(nref, s)
    ref, ratio = _reference_ratio(ref_ns, params, ref_ns.nodes, box=True)
    figures.update(ref)
    return {"figures": figures, "ratios": {"shape_functions_cpp_vs_numpy_per_pair": ratio},
            "notes": "voxel block, d = 1.5 box cubic linear, 2x2 Gauss per box face; " + NOTES}


def scattered(quick: bool) -> dict:
    dim = 3
    n = 600 if quick else 100_000
    rng = np.random.default_rng(2024)
    x = rng.uniform(0.0, 1.0, size=(n, dim))
    d = 2.0
    params = mf.RKParameters(support="radial")
    rss0 = _rss_mb()
    clk = {}
    with _Clock() as clk["build"]:
        ns = mf.scattered_nodes(x, dilation=d)
        rk = mf.RKApproximation(ns, params)
    with _Clock() as clk["shape_functions"]:
        sf = rk.shape_functions(ns.nodes, threads=1)
    with _Clock() as clk["cells"]:
        cells = mf.voronoi_cells(x, mf.PolytopeDomain.box([0.0] * dim, [1.0] * dim), n_gauss=1)
    with _Clock() as clk["scni"]:
        mf.smoothed_gradients(rk, cells, threads=1)
    rss_cpp = _rss_mb()
    scni_pairs, scni_evaluated = _scni_pairs(rk, cells)
    figures = _figures(n, clk, sf, cells, scni_pairs, scni_evaluated, rss0, rss_cpp)
    xr = rng.uniform(0.0, 1.0, size=(300 if quick else 5000, dim))
    ref_ns = mf.scattered_nodes(xr, dilation=d)
    ref, ratio = _reference_ratio(ref_ns, params, ref_ns.nodes, box=False)
    figures.update(ref)
    figures.update({"dilation": d, "k": 2 * dim, "n_gauss": 1})
    return {"figures": figures, "ratios": {"shape_functions_cpp_vs_numpy_per_pair": ratio},
            "notes": "3D random nodes in the unit cube, radial cubic supports a = 2 r_6, Voronoi cells from Qhull "
                     "neighbours clipped in C++ (cells time includes Qhull), 1 point per face triangle; " + NOTES}


BENCHMARKS = {"meshfree_voxel": voxel, "meshfree_scattered": scattered}
