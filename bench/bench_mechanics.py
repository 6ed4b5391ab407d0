"""Nonlinear RKPM/SCNI mechanics (SPEC.md §8): one Newton iteration, against scikit-fem (issue 5).

mechanics_newton_iteration: voxel blocks of n^3 nodes (spacing 0.1 cm; full run
22^3 = 10,648 and 31^3 = 29,791 nodes, --quick 8^3 = 512) of the active muscle law
(blemker_muscle, fibres along z, alpha = 1) at a non-trivial state (5 % stretch
along the fibres), bottom face fixed and top face on z rollers:

* RK (C++): assembly of R and K (single thread, for the per-nonzero comparison,
  and with all threads), factorization and solve through
  myoscale.mechanics.linear_solvers ("auto"), each timed; peak RSS per size
  (every size runs in its own child process, so ru_maxrss is that size's own).
  The factorization runs last, under a time limit (the active tangent at this
  state is indefinite, so "auto" falls back to UMFPACK's LU; measured on the
  10^4 block: 50 s, 1.07e8 factor nonzeros, vs 264-287 s for simplicial LDL^T;
  the 3x10^4 block did not finish within 1,200 s): a timed-out factorization
  is reported as a lower bound and the assembly figures are kept.
* scikit-fem (same run, same unknowns: an n^3-node MeshHex of trilinear
  hexahedra, ElementHex1, 2x2x2 Gauss points): the same hyperelastic residual
  and tangent, P and A = dP/dF from myoscale's material evaluator at the
  quadrature points (single thread; so the comparison is about assembly), the
  residual a LinearForm and the tangent a BilinearForm. Timed: interpolation of
  grad u, material evaluation, residual and tangent assembly. Own child process.

Ratios (> 1: myoscale faster): seconds per tangent nonzero and per unknown of
scikit-fem over the single-threaded C++ assembly (target >= 5 per nonzero), and
the previous NumPy/SciPy triple-product reference of the same RK assembly on
the 10^3 block (8^3 in --quick).
"""
from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import time

import numpy as np
import scipy.sparse as sp

from myoscale.mechanics.linear_solvers import LinearSolver
from myoscale.mechanics.solver import MechanicsModel, fixed, roller
from myoscale.meshfree.rk import grid_nodes

SPACING = 0.1  # cm
STRETCH = 0.05  # u_z = STRETCH z: the state at which R and K are assembled
LAW = "blemker_muscle"


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _block(n_side, threads: int = 1):
    shape = (n_side, n_side, n_side)
    nodes = grid_nodes(shape, SPACING, dilation=1.5)
    N = nodes.n_nodes
    fib = np.tile([0.0, 0.0, 1.0], (N, 1))
    model = MechanicsModel(nodes, LAW, fibres=fib, activation=np.ones(N), threads=threads)
    top = SPACING * (n_side - 1)
    bcs = [fixed(lambda x: np.isclose(x[:, 2], 0.0)), roller(lambda x: np.isclose(x[:, 2], top), "z")]
    model.problem(bcs)
    u = np.zeros((N, 3))
    u[:, 2] = STRETCH * nodes.nodes[:, 2]
    return model, u


def numpy_tangent(model, u):
    """Reference assembly of R and K with scipy.sparse (same algorithm, vectorized)."""
    N = model.n_nodes
    # the same (pruned) smoothed gradients the C++ assembly uses
    # the gradients the C++ problem assembles with (round-off entries dropped, problem.hpp)
    g_ptr, g_idx, g_val = model._core_problem.gradients
    g_val = np.asarray(g_val).reshape(-1, 3)
    G = [sp.csr_matrix((g_val[:, c], g_idx, g_ptr), shape=(N, N)) for c in range(3)]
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


def _emit(d: dict) -> None:
    """One JSON line per finished phase: a parent that stops the child keeps what it printed."""
    print(json.dumps(d), flush=True)


# ----------------------------------------------------------------------------- RK child


def rk_child(n_side: int) -> None:
    """Child process: RK model, assembly (1 thread and all), factorization and solve of one size."""
    out = {"rss_start_mb": _rss_mb()}
    t0 = time.perf_counter()
    model, u = _block(n_side, threads=1)
    out["model_build_s"] = time.perf_counter() - t0
    N = model.n_nodes
    out.update(nodes=N, unknowns=3 * N, rss_after_model_mb=_rss_mb())
    prob = model._prob()
    uu = np.ascontiguousarray(u.ravel())
    best1, bestall = math.inf, math.inf
    for _ in range(2):  # best of two (shared machine)
        t0 = time.perf_counter()
        prob.assemble(uu, 1.0, True, 1)
        best1 = min(best1, time.perf_counter() - t0)
        t0 = time.perf_counter()
        prob.assemble(uu, 1.0, True, 0)
        bestall = min(bestall, time.perf_counter() - t0)
    t0 = time.perf_counter()
    R, K, _ = model.assemble(u, 1.0)  # + the conversion to scipy CSR the Newton loop in Python would pay
    out["assembly_with_scipy_conversion_s"] = time.perf_counter() - t0
    nnz = int(K.nnz)
    out.update(assembly_1thread_s=best1, assembly_all_threads_s=bestall, omp_threads=os.environ.get(
        "OMP_NUM_THREADS", "unset"), tangent_nnz=nnz, nnz_per_unknown=nnz / (3 * N),
        assembly_1thread_ns_per_tangent_nnz=1e9 * best1 / nnz, assembly_1thread_us_per_unknown=1e6 * best1 / (3 * N),
        tangent_csr_mb=(nnz * 12 + 8 * (3 * N + 1)) / 2 ** 20, rss_after_assembly_mb=_rss_mb())
    _emit(out)
    solver = LinearSolver("auto")
    t0 = time.perf_counter()
    solver.factorize(K)
    out["factorize_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    du = solver.solve(-R)
    out["solve_s"] = time.perf_counter() - t0
    info = solver.info
    out.update(backend=info.backend, fallbacks=info.fallbacks, fallback_reason=info.fallback_reason,
               factor_nnz=info.factor_nnz, factor_memory_mb=info.factor_memory_bytes / 2 ** 20,
               increment_max=float(np.abs(du).max()),
               relative_residual=float(np.linalg.norm(K @ du + R) / np.linalg.norm(R)),
               peak_rss_mb=_rss_mb(), peak_rss_kb_per_node=1024 * _rss_mb() / N)
    _emit(out)


# ----------------------------------------------------------------------------- scikit-fem child


def skfem_child(n_side: int) -> None:
    """Child process: the same hyperelastic R and K with scikit-fem trilinear hexahedra."""
    from skfem import Basis, BilinearForm, ElementHex1, ElementVector, LinearForm, MeshHex
    from skfem.helpers import grad

    from myoscale.mechanics.materials import make_material

    out = {"rss_start_mb": _rss_mb()}
    t0 = time.perf_counter()
    x = SPACING * np.arange(n_side)
    mesh = MeshHex.init_tensor(x, x, x)
    basis = Basis(mesh, ElementVector(ElementHex1()), intorder=2)
    nel, nqp = basis.nelems, basis.X.shape[1]
    material = make_material(LAW)
    u = np.zeros(basis.N)
    u[basis.nodal_dofs[2]] = STRETCH * mesh.p[2]
    fib = np.tile([0.0, 0.0, 1.0], (nel * nqp, 1))
    act = np.ones(nel * nqp)

    @LinearForm
    def residual(v, w):
        return np.einsum("ij...,ij...->...", w["P"], grad(v))

    @BilinearForm
    def tangent(du, v, w):
        return np.einsum("ijkl...,ij...,kl...->...", w["A"], grad(v), grad(du))

    out.update(setup_s=time.perf_counter() - t0, nodes=int(mesh.p.shape[1]), unknowns=int(basis.N), elements=int(nel),
               quadrature_points_per_element=int(nqp))
    t = {}
    t0 = time.perf_counter()
    Hg = basis.interpolate(u).grad  # (3, 3, nel, nqp)
    F = np.eye(3)[None] + np.moveaxis(Hg, (0, 1), (2, 3)).reshape(-1, 3, 3)
    t["interpolate_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    r = material.evaluate(F, fib, act, tangent=True, threads=1, extras=False)
    P = np.ascontiguousarray(np.moveaxis(r.P.reshape(nel, nqp, 3, 3), (2, 3), (0, 1)))
    A = np.ascontiguousarray(np.moveaxis(r.A.reshape(nel, nqp, 3, 3, 3, 3), (2, 3, 4, 5), (0, 1, 2, 3)))
    t["material_s"] = time.perf_counter() - t0
    del r
    t0 = time.perf_counter()
    R = residual.assemble(basis, P=P)
    t["residual_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    K = tangent.assemble(basis, A=A).tocsr()
    t["tangent_s"] = time.perf_counter() - t0
    total = sum(t.values())
    nnz = int(K.nnz)
    out.update(t)
    out.update(assembly_s=total, tangent_nnz=nnz, nnz_per_unknown=nnz / basis.N,
               assembly_ns_per_tangent_nnz=1e9 * total / nnz, assembly_us_per_unknown=1e6 * total / basis.N,
               residual_max=float(np.abs(R).max()), symmetric_rel=float(abs(K - K.T).max() / abs(K).max()),
               peak_rss_mb=_rss_mb())
    _emit(out)


# ----------------------------------------------------------------------------- parent


def _child(kind: str, n_side: int, timeout: float) -> dict:
    code = f"from bench.bench_mechanics import {kind}_child; {kind}_child({n_side})"
    try:  # the child inherits the environment (BLAS threads included: the factorization uses them)
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout)
        text, timed_out = proc.stdout, False
        if proc.returncode != 0:
            raise RuntimeError(f"{kind} child (n = {n_side}) failed: {proc.stderr[-3000:]}")
    except subprocess.TimeoutExpired as exc:
        text = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        timed_out = True
    lines = [ln for ln in text.strip().splitlines() if ln.startswith("{")]
    if not lines:
        raise RuntimeError(f"{kind} child (n = {n_side}) printed nothing within {timeout} s")
    d = json.loads(lines[-1])
    if timed_out:
        d["timed_out_after_s"] = timeout
    return d


def _growth(a: dict, b: dict, key: str) -> float:
    """Exponent p of key ~ N^p between two sizes."""
    return math.log(b[key] / a[key]) / math.log(b["nodes"] / a["nodes"])


def newton_iteration(quick: bool) -> dict:
    sides = [8] if quick else [22, 31]  # 512; 10,648 and 29,791 nodes
    timeouts = {8: 120.0, 22: 900.0, 31: 1200.0}  # s per child (the factorization is the slow part)
    figures, ratios, rk, fe = {}, {}, {}, {}
    for n in sides:
        rk[n] = _child("rk", n, timeouts[n])
        fe[n] = _child("skfem", n, timeouts[n])
        N = rk[n]["nodes"]
        for k, val in rk[n].items():
            figures[f"N{N}_rk_{k}"] = val
        for k, val in fe[n].items():
            figures[f"N{N}_skfem_{k}"] = val
        ratios[f"N{N}_skfem_over_rk_1thread_s_per_tangent_nnz"] = (fe[n]["assembly_ns_per_tangent_nnz"]
                                                                   / rk[n]["assembly_1thread_ns_per_tangent_nnz"])
        ratios[f"N{N}_skfem_over_rk_1thread_s_per_unknown"] = (fe[n]["assembly_us_per_unknown"]
                                                               / rk[n]["assembly_1thread_us_per_unknown"])
    if len(sides) == 2:
        a, b = rk[sides[0]], rk[sides[1]]
        # keys missing at a size (a factorization that timed out) give no exponent
        for key in ("assembly_1thread_s", "tangent_nnz", "rss_after_assembly_mb", "peak_rss_mb", "factorize_s",
                    "factor_nnz"):
            if key in a and key in b:
                figures[f"growth_exponent_rk_{key}"] = _growth(a, b, key)
        fa, fb = fe[sides[0]], fe[sides[1]]
        figures["growth_exponent_skfem_assembly_s"] = math.log(fb["assembly_s"] / fa["assembly_s"]) / math.log(
            fb["nodes"] / fa["nodes"])
    # the NumPy/SciPy triple-product reference of the same RK assembly on a small block (this process)
    ref_side = 8 if quick else 10
    qmodel, qu = _block(ref_side)
    prob = qmodel._prob()
    quu = np.ascontiguousarray(qu.ravel())
    t0 = time.perf_counter()
    prob.assemble(quu, 1.0, True, 1)
    t_cpp_q = time.perf_counter() - t0
    t0 = time.perf_counter()
    Rn, Kn = numpy_tangent(qmodel, qu)
    t_np_q = time.perf_counter() - t0
    Rq, Kq, fpen = qmodel.assemble(qu, 1.0)
    figures["numpy_check_rel_err_R"] = float(np.abs((Rq - fpen) - Rn).max() / np.abs(Rn).max())
    ratios[f"N{ref_side ** 3}_scipy_triple_product_over_rk_1thread_assembly"] = t_np_q / t_cpp_q
    big = rk[sides[-1]]
    N = big["nodes"]
    fac = (f"factorize {big['factorize_s']:.1f} s ({big['backend']})" if "factorize_s" in big else
           f"factorization not finished within {big.get('timed_out_after_s', 0):.0f} s (auto -> UMFPACK, the indefinite fallback)")
    return {
        "params": {"sizes_nodes": [rk[n]["nodes"] for n in sides], "law": LAW, "alpha": 1.0, "dilation": 1.5,
                   "spacing_cm": SPACING, "stretch": STRETCH, "skfem_element": "ElementHex1 (2x2x2 Gauss)"},
        "figures": {**figures, "load_average_1min_at_end": os.getloadavg()[0]},
        "ratios": ratios,
        "notes": (f"Largest block N = {N} nodes ({3 * N} unknowns): RK tangent nnz {big['tangent_nnz']:.3g} "
                  f"({big['nnz_per_unknown']:.0f}/unknown), 1-thread assembly {big['assembly_1thread_s']:.2f} s = "
                  f"{big['assembly_1thread_ns_per_tangent_nnz']:.1f} ns/nnz, {fac}, peak RSS "
                  f"{big.get('peak_rss_mb', big['rss_after_assembly_mb']):.0f} MB; scikit-fem Hex1 at the same "
                  f"unknowns: {fe[sides[-1]]['assembly_s']:.2f} s = "
                  f"{fe[sides[-1]]['assembly_ns_per_tangent_nnz']:.1f} ns/nnz (its tangent has "
                  f"{fe[sides[-1]]['nnz_per_unknown']:.0f} nnz/unknown). Ratios > 1: myoscale faster "
                  f"(target >= 5 per tangent nonzero). Each size and code runs in its own child process "
                  f"(peak_rss_mb is that child's own); tangent bytes ~ 12 per nonzero (CSR)."),
    }


BENCHMARKS = {"mechanics_newton_iteration": newton_iteration}
