"""Sparse factorization of an RKPM-like tangent (SPEC.md §8 Newton step): CHOLMOD
supernodal LL^T (through myoscale.mechanics.linear_solvers, kind "auto") against
scipy.sparse.linalg.spsolve (SuperLU, its default COLAMD ordering) and SuperLU with
the symmetric ordering MMD_AT_PLUS_A, on the same matrix in the same run.

Matrix: an m x m x m grid of nodes, 3 unknowns per node, axial springs k e e^T / L
between every pair of nodes within a 5 x 5 x 5 box (each node couples to 125 nodes,
375 nonzeros per interior row: the pattern of an RKPM tangent with d = 1.5 box
supports), plus a penalty on the face x = 0 (SPD, like a penalty-clamped body).
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from myoscale import _core
from myoscale.mechanics import linear_solvers as ls


def rkpm_like_tangent(m: int, reach: int = 2, beta: float = 1e3) -> sp.csr_matrix:
    """Spring-network stiffness with the 3x3-block, (2 reach + 1)^3-node coupling pattern."""
    idx = np.arange(m ** 3, dtype=np.int64).reshape(m, m, m)
    r3 = np.arange(3)
    rows, cols, vals = [], [], []
    for d in np.ndindex(2 * reach + 1, 2 * reach + 1, 2 * reach + 1):
        d = np.array(d) - reach
        if tuple(d) <= (0, 0, 0):  # each unordered direction once
            continue
        L = np.linalg.norm(d)
        E = (np.outer(d, d) / L ** 3).ravel()
        sl = tuple(slice(max(0, -k), m - max(0, k)) for k in d)
        a = idx[sl].ravel()
        b = a + d[0] * m * m + d[1] * m + d[2]
        for p, q, s in ((a, a, 1.0), (b, b, 1.0), (a, b, -1.0), (b, a, -1.0)):
            rows.append(np.repeat(3 * p[:, None] + r3, 3, axis=1).ravel().astype(np.int32))
            cols.append(np.tile(3 * q[:, None] + r3, (1, 3)).ravel().astype(np.int32))
            vals.append(np.broadcast_to(s * E, (p.size, 9)).ravel())
    n = 3 * m ** 3
    K = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    del rows, cols, vals
    pen = np.zeros(n)
    pen[(3 * idx[0].ravel()[:, None] + r3).ravel()] = beta
    K = (K + sp.diags(pen)).tocsr()
    K.sort_indices()
    return K


def blas_in_use() -> str:
    """The BLAS library the extension loads (ldd, symlinks resolved)."""
    try:
        out = subprocess.run(["ldd", _core.__file__], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown (ldd failed)"
    libs = []
    for line in out.splitlines():
        if "blas" in line or "lapack" in line:
            parts = line.split("=>")
            path = parts[1].split("(")[0].strip() if len(parts) > 1 else parts[0].strip()
            libs.append(os.path.realpath(path) if path else line.strip())
    return ", ".join(libs) or "none linked"


def dgemm_gflops(n: int, repeat: int = 3) -> float:
    """Dense matrix-multiply rate of NumPy's BLAS (GFlop/s, best of `repeat`): the machine bound
    the supernodal factorization's BLAS-3 kernels approach, measured in the same run (the
    machine is shared, so absolute times move with its load)."""
    a = np.random.default_rng(0).standard_normal((n, n))
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        a @ a
        best = min(best, time.perf_counter() - t0)
    return 2.0 * n ** 3 / best / 1e9


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _run_cholmod(K, b):
    s = ls.make_solver("auto")
    t0 = time.perf_counter()
    s.analyze(K)
    t1 = time.perf_counter()
    s.factorize(K)
    t2 = time.perf_counter()
    x = s.solve(b)
    t3 = time.perf_counter()
    info = s.info
    # A second factorization with new values and the same pattern (a Newton iteration): no analysis.
    K2 = K * 1.5
    t4 = time.perf_counter()
    s.factorize(K2)
    t5 = time.perf_counter()
    del K2
    assert s.info.analyses == info.analyses
    return x, info, {"analyze": t1 - t0, "factorize": t2 - t1, "solve": t3 - t2, "refactorize": t5 - t4,
                     "total_wall": t3 - t0}


def _run_superlu(K, b, permc):
    Kc = K.tocsc()
    t0 = time.perf_counter()
    lu = spla.splu(Kc, permc_spec=permc)
    t1 = time.perf_counter()
    x = lu.solve(b)
    t2 = time.perf_counter()
    nnz = lu.L.nnz + lu.U.nnz
    del lu
    return x, {"factorize": t1 - t0, "solve": t2 - t1, "total": t2 - t0, "factor_nnz": nnz}


def _superlu_child(folder: str, permc: str) -> None:
    """Child process: load the parent's matrix and rhs, run SuperLU, print one JSON line.
    A separate process gives SuperLU its own peak RSS and lets the parent enforce a time limit."""
    K = sp.load_npz(os.path.join(folder, "K.npz"))
    b = np.load(os.path.join(folder, "b.npy"))
    x_ref = np.load(os.path.join(folder, "x.npy"))
    rss0 = _rss_mb()
    x, t = _run_superlu(K, b, permc)
    t["max_rel_diff_x_vs_cholmod"] = float(np.max(np.abs(x - x_ref)) / np.max(np.abs(x_ref)))
    t["rss_before_mb"], t["peak_rss_mb"] = rss0, _rss_mb()
    print(json.dumps(t))


def _superlu_subprocess(K, b, x_ref: np.ndarray, permc: str, timeout: float) -> dict:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        sp.save_npz(os.path.join(tmp, "K.npz"), K, compressed=False)
        np.save(os.path.join(tmp, "b.npy"), b)
        np.save(os.path.join(tmp, "x.npy"), x_ref)
        code = f"from bench.bench_linear_solvers import _superlu_child; _superlu_child({tmp!r}, {permc!r})"
        try:
            proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return {"timed_out": True, "total": timeout}
    if proc.returncode != 0:
        raise RuntimeError(f"SuperLU child failed: {proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _one_size(m: int, superlu_timeout: float) -> dict:
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    K = rkpm_like_tangent(m)
    t_build = time.perf_counter() - t0
    n = K.shape[0]
    b = np.random.default_rng(1).standard_normal(n)
    rss_matrix = _rss_mb()
    x, info, t = _run_cholmod(K, b)
    rss_cholmod = _rss_mb()
    res = float(np.linalg.norm(K @ x - b) / np.linalg.norm(b))
    out = {
        "nodes": m ** 3, "unknowns": n, "nnz_A": int(K.nnz), "nnz_per_row": K.nnz / n,
        "backend": info.backend, "ordering": info.ordering,
        "cholmod_analyze_s_inside": info.analyze_seconds, "cholmod_factorize_s_inside": info.factorize_seconds,
        "cholmod_analyze_s": t["analyze"], "cholmod_factorize_s": t["factorize"], "cholmod_solve_s": t["solve"],
        "cholmod_refactorize_same_pattern_s": t["refactorize"],
        "cholmod_total_s": t["total_wall"],
        "factor_nnz_L": info.factor_nnz, "factor_flops": info.factor_flops,
        "cholmod_factorize_GFlops": info.factor_flops / info.factorize_seconds / 1e9, "cholmod_peak_memory_bytes": info.factor_memory_bytes,
        "cholmod_bytes_per_node": info.factor_memory_bytes / m ** 3,
        "relative_residual": res,
        "matrix_build_s": t_build,
        "rss_before_mb": rss0, "rss_after_matrix_mb": rss_matrix, "rss_after_cholmod_mb": rss_cholmod,
    }
    for permc in ("COLAMD", "MMD_AT_PLUS_A"):
        ts = _superlu_subprocess(K, b, x, permc, superlu_timeout)
        key = "superlu_" + permc.lower()
        if ts.get("timed_out"):
            out[key + "_timed_out_after_s"] = superlu_timeout
            out[key + "_total_s"] = superlu_timeout  # a lower bound: the ratio below is then a lower bound too
            continue
        out[key + "_factorize_s"] = ts["factorize"]
        out[key + "_solve_s"] = ts["solve"]
        out[key + "_factor_nnz_LU"] = ts["factor_nnz"]
        out[key + "_max_rel_diff_x_vs_cholmod"] = ts["max_rel_diff_x_vs_cholmod"]
        out[key + "_peak_rss_mb"] = ts["peak_rss_mb"]
        out[key + "_total_s"] = ts["total"]
    return out


def factorization(quick: bool) -> dict:
    sizes = [10] if quick else [16, 20]  # 1,000 nodes; 4,096 and 8,000 nodes
    results = [_one_size(m, superlu_timeout=60.0 if quick else 300.0) for m in sizes]
    big = results[-1]
    gemm = dgemm_gflops(1000 if quick else 2000)
    figures = {"blas": blas_in_use(), "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS", "unset"),
               "cpus": os.cpu_count(), "numpy_dgemm_GFlops": gemm}
    for r in results:
        for k, v in r.items():
            figures[f"N{r['nodes']}_{k}"] = v
    ratios = {}
    for r in results:
        N = r["nodes"]
        ratios[f"N{N}_cholmod_factorize_GFlops_over_dgemm"] = r["cholmod_factorize_GFlops"] / gemm
        ratios[f"N{N}_superlu_spsolve_default_over_cholmod_total"] = r["superlu_colamd_total_s"] / r["cholmod_total_s"]
        ratios[f"N{N}_superlu_mmd_ata_over_cholmod_total"] = r["superlu_mmd_at_plus_a_total_s"] / r["cholmod_total_s"]
        if "superlu_colamd_factor_nnz_LU" in r:
            ratios[f"N{N}_superlu_default_over_cholmod_factor_nnz"] = r["superlu_colamd_factor_nnz_LU"] / r["factor_nnz_L"]
    return {
        "figures": {**figures, "load_average_1min_at_end": os.getloadavg()[0]},
        "ratios": ratios,
        "notes": (f"3 unknowns/node, 125-node (5x5x5) coupling, penalty-clamped face; CHOLMOD supernodal LL^T via "
                  f"kind='auto' (analyze+factorize+solve) vs scipy splu (= spsolve's factorization, default "
                  f"COLAMD, and MMD_AT_PLUS_A) + solve, same matrix and rhs, same run; ratios > 1 = CHOLMOD "
                  f"faster; BLAS: {figures['blas']}. Largest N = {big['nodes']} nodes: factorize "
                  f"{big['cholmod_factorize_s']:.2f} s ({big['cholmod_factorize_GFlops']:.1f} GFlop/s vs NumPy dgemm "
                  f"{gemm:.1f}), nnz(L) = {big['factor_nnz_L']:.3g}, CHOLMOD peak "
                  f"{big['cholmod_peak_memory_bytes'] / 2**20:.0f} MiB ({big['cholmod_bytes_per_node'] / 1024:.1f} "
                  f"KiB/node). rss_after_cholmod_mb = peak RSS of the process up to the end of the CHOLMOD run (incl. "
                  f"the matrix build); SuperLU runs in a child process on the same matrix (saved to .npz) "
                  f" (its own peak RSS; a *_timed_out_after_s key makes that ratio a lower bound)."),
    }


BENCHMARKS = {"linsolve_factor": factorization}
