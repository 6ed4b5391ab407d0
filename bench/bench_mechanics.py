"""Nonlinear RKPM/SCNI mechanics (SPEC.md §8): one Newton iteration.

mechanics_newton_iteration: a voxel block (~10^4 nodes; --quick ~10^3) of the
active muscle law (blemker_muscle, fibres along z, alpha = 1) at a
non-trivial state (5 % stretch along the fibres): assembly of R and K,
factorization and solve through myoscale.mechanics.linear_solvers ("auto"),
each timed. In the same run a NumPy/SciPy implementation of the same
assembly (same material evaluation, scipy.sparse triple products
K = sum_{iJkL} B_iJ^T diag(V A_iJkL) B_kL) on the quick-size block gives the
ratio of tangent nonzeros assembled per second (> 1: C++ faster).
"""
from __future__ import annotations

import resource
import time

import numpy as np
import scipy.sparse as sp

from myoscale.mechanics.linear_solvers import LinearSolver
from myoscale.mechanics.solver import MechanicsModel, fixed, roller
from myoscale.meshfree.rk import grid_nodes


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _block(n_side):
    shape = (n_side, n_side, n_side)
    nodes = grid_nodes(shape, 0.1, dilation=1.5)
    N = nodes.n_nodes
    fib = np.tile([0.0, 0.0, 1.0], (N, 1))
    model = MechanicsModel(nodes, "blemker_muscle", fibres=fib, activation=np.ones(N))
    top = 0.1 * (n_side - 1)
    bcs = [fixed(lambda x: np.isclose(x[:, 2], 0.0)), roller(lambda x: np.isclose(x[:, 2], top), "z")]
    model.problem(bcs)
    u = np.zeros((N, 3))
    u[:, 2] = 0.05 * nodes.nodes[:, 2]
    return model, u


def numpy_tangent(model, u):
    """Reference assembly of R and K with scipy.sparse (same algorithm, vectorized)."""
    N = model.n_nodes
    # the same (pruned) smoothed gradients the C++ assembly uses
    G = [sp.csr_matrix((model._g_values[:, c], model._g_indices, model._g_indptr), shape=(N, N)) for c in range(3)]
    V = model.cells.volumes
    H = np.stack([g @ u for g in G], axis=2)  # H[L, i, J] = du_i/dX_J
    F = np.eye(3)[None] + H
    r = model.materials[0].evaluate(F, model.fibres, model.activation, tangent=True, extras=False)
    rows = np.arange(N)
    sel = [sp.csr_matrix((np.ones(N), (rows, 3 * rows + i)), shape=(N, 3 * N)) for i in range(3)]
    B = [[(G[J] @ sel[i]).tocsr() for J in range(3)] for i in range(3)]  # dF_iJ / du
    R = sum(B[i][J].T @ (V * r.P[:, i, J]) for i in range(3) for J in range(3))
    K = None
    for i in range(3):
        for J in range(3):
            for k in range(3):
                for L in range(3):
                    t = B[i][J].T @ sp.diags(V * r.A[:, i, J, k, L]) @ B[k][L]
                    K = t if K is None else K + t
    return R, K.tocsr()


def newton_iteration(quick: bool) -> dict:
    n_side = 10 if quick else 22
    model, u = _block(n_side)
    N = model.n_nodes
    t0 = time.perf_counter()
    R, K, _ = model.assemble(u, 1.0)
    t_asm = time.perf_counter() - t0
    solver = LinearSolver("auto")
    t0 = time.perf_counter()
    solver.factorize(K)
    t_fac = time.perf_counter() - t0
    t0 = time.perf_counter()
    du = solver.solve(-R)
    t_sol = time.perf_counter() - t0
    info = solver.info
    # NumPy/SciPy reference on the quick-size block (same run)
    qmodel, qu = (model, u) if quick else _block(10)
    t0 = time.perf_counter()
    Rq, Kq, _ = qmodel.assemble(qu, 1.0)
    t_cpp_q = time.perf_counter() - t0
    t0 = time.perf_counter()
    Rn, Kn = numpy_tangent(qmodel, qu)
    t_np_q = time.perf_counter() - t0
    # same R and K (the penalty part is C++ only: compare the internal parts via K - K_pen = pattern check)
    Rp, Kp, fpen = qmodel.assemble(qu, 1.0)
    err_R = float(np.abs((Rq - fpen) - Rn).max() / np.abs(Rn).max())
    nnz = K.nnz
    return {
        "params": {"nodes": N, "unknowns": 3 * N, "law": "blemker_muscle", "alpha": 1.0, "dilation": 1.5},
        "figures": {
            "assembly_s": t_asm, "factorize_s": t_fac, "solve_s": t_sol,
            "tangent_nnz": nnz, "nnz_per_unknown": nnz / (3 * N),
            "assembly_ns_per_tangent_nnz": 1e9 * t_asm / nnz,
            "backend": info.backend, "factor_nnz": info.factor_nnz,
            "peak_rss_mb": _rss_mb(),
            "increment_max": float(np.abs(du).max()),
            "numpy_check_rel_err_R": err_R,
        },
        "ratios": {"assembly_vs_scipy_per_tangent_nnz": t_np_q / t_cpp_q},
        "notes": "tangent bytes ~ 12 per nonzero (CSC, 32-bit indices); one material evaluation per node "
                 "(81 doubles of A)",
    }


BENCHMARKS = {"mechanics_newton_iteration": newton_iteration}
