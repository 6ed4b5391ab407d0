"""myoscale.mechanics.linear_solvers: the solver layer of the SPEC.md §8 Newton step.

Test matrices: the 7-point 3D Laplacian (SPD), a 3-unknowns-per-node spring network
(linear-elastic-like 3x3 blocks, rigid-body modes when no face is fixed), shifted
Laplacians (symmetric indefinite, like active-fibre tangents) and a convection-diffusion
operator (non-symmetric).
"""
import numpy as np
import pytest
import scipy.sparse as sp

import myoscale
from myoscale import InputError, SolverError
from myoscale.mechanics import linear_solvers as ls

KINDS = ("auto", "cholmod", "ldlt", "umfpack", "krylov")


def laplacian(m, neumann=False, shift=0.0, convection=0.0):
    e = np.ones(m)
    T = sp.diags([-e[:-1], 2 * e, -e[:-1]], [-1, 0, 1], format="lil")
    if neumann:
        T[0, 0] = T[-1, -1] = 1.0
    I = sp.identity(m)
    A = sp.kron(sp.kron(T, I), I) + sp.kron(sp.kron(I, T), I) + sp.kron(sp.kron(I, I), T)
    if convection:
        D = sp.diags([-e[:-1], e], [-1, 0])  # upwind d/dx (non-symmetric)
        A = A + convection * sp.kron(sp.kron(D, I), I)
    return (A - shift * sp.identity(m ** 3)).tocsr()


def spring_network(m, fixed_face=True, beta=1e3):
    """Axial springs k e e^T / L between grid nodes within one cell; penalty beta on the face x = 0."""
    idx = np.arange(m ** 3).reshape(m, m, m)
    rows, cols, vals = [], [], []
    r3 = np.arange(3)
    for d in np.ndindex(3, 3, 3):
        d = np.array(d) - 1
        if tuple(d) <= (0, 0, 0):  # each unordered direction once
            continue
        L = np.linalg.norm(d)
        E = np.outer(d, d) / L ** 3
        sl = tuple(slice(max(0, -k), m - max(0, k)) for k in d)
        a = idx[sl].ravel()
        b = a + d[0] * m * m + d[1] * m + d[2]
        for p, q, s in ((a, a, 1.0), (b, b, 1.0), (a, b, -1.0), (b, a, -1.0)):
            rows.append(np.repeat(3 * p[:, None] + r3, 3, axis=1).ravel())
            cols.append(np.tile(3 * q[:, None] + r3, (1, 3)).ravel())
            vals.append(np.broadcast_to(s * E.ravel(), (p.size, 9)).ravel())
    n = 3 * m ** 3
    K = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    if fixed_face:
        pen = np.zeros(n)
        pen[(3 * idx[0].ravel()[:, None] + r3).ravel()] = beta
        K = K + sp.diags(pen)
    return K.tocsr()


def relres(A, x, b):
    return np.linalg.norm(A @ x - b) / np.linalg.norm(b)


@pytest.fixture(scope="module")
def spd():
    return laplacian(8)


@pytest.fixture(scope="module")
def elastic():
    return spring_network(6)


def test_spring_network_is_symmetric_with_six_rigid_modes():
    K = spring_network(3, fixed_face=False)
    assert abs(K - K.T).max() < 1e-14
    w = np.linalg.eigvalsh(K.toarray())
    assert np.sum(np.abs(w) < 1e-10) == 6 and w[6] > 1e-3


@pytest.mark.parametrize("kind", KINDS)
def test_every_backend_solves_spd_laplacian_and_elastic_blocks(kind, spd, elastic, rng):
    for A in (spd, elastic):
        b = rng.standard_normal(A.shape[0])
        s = ls.make_solver(kind)
        x = s.factorize(A).solve(b)
        assert relres(A, x, b) < 1e-10
        info = s.info
        assert info.residual < 1e-10 and info.fallbacks == 0 and info.kind == kind
        assert info.n == A.shape[0] and info.nnz == A.nnz and info.symmetric


def test_auto_uses_supernodal_cholesky_for_spd(elastic, rng):
    s = ls.make_solver()
    s.factorize(elastic).solve(rng.standard_normal(elastic.shape[0]))
    assert s.info.backend == "cholmod_supernodal_llt"
    assert s.info.factor_nnz > elastic.nnz / 2 and s.info.min_pivot_ratio > 1e-3


def test_auto_falls_back_from_llt_on_indefinite_symmetric_matrix(rng):
    A = laplacian(8, shift=1.7)  # negative eigenvalues, like an active-fibre tangent
    assert np.linalg.eigvalsh(A.toarray())[0] < 0
    b = rng.standard_normal(A.shape[0])
    s = ls.make_solver("auto")
    x = s.factorize(A).solve(b)
    assert relres(A, x, b) < 1e-10
    assert s.info.fallbacks >= 1 and s.info.backend != "cholmod_supernodal_llt"
    assert "not positive definite" in s.info.fallback_reason
    with pytest.raises(SolverError, match="not positive definite"):
        ls.make_solver("cholmod").factorize(A)


def test_auto_solves_saddle_point_system_with_zero_diagonal_block(rng):
    K = laplacian(5)
    B = sp.random(20, K.shape[0], density=0.1, random_state=1, format="csr")
    A = sp.bmat([[K, B.T], [B, None]], format="csr")  # mixed-formulation-like: indefinite, zero diagonal
    b = rng.standard_normal(A.shape[0])
    s = ls.make_solver()
    x = s.factorize(A).solve(b)
    assert relres(A, x, b) < 1e-10
    assert s.info.fallbacks >= 1 and s.info.backend in ("cholmod_simplicial_ldlt", "umfpack_lu")


def test_unstable_ldlt_solution_fails_backward_error_check_and_goes_to_umfpack(rng):
    blocks = [sp.csr_matrix([[1e-9, 1.0], [1.0, 1e-9]])] * 20  # LDL^T growth 1e9
    A = sp.block_diag(blocks, format="csr")
    b = rng.standard_normal(40)
    s = ls.make_solver("auto", refinement_steps=0, indefinite_fallback="ldlt")
    x = s.factorize(A).solve(b)
    assert s.info.backend == "umfpack_lu" and s.info.fallbacks == 2
    assert relres(A, x, b) < 1e-10
    with pytest.raises(SolverError, match="backward-error"):
        ls.make_solver("ldlt", refinement_steps=0).factorize(A).solve(b)


def test_nonsymmetric_matrix_goes_to_umfpack(rng):
    A = laplacian(8, convection=5.0)
    b = rng.standard_normal(A.shape[0])
    s = ls.make_solver()
    x = s.factorize(A).solve(b)
    assert s.info.backend == "umfpack_lu" and not s.info.symmetric
    assert relres(A, x, b) < 1e-10
    # The CSR -> CSC conversion keeps the orientation: compare with SciPy's answer.
    np.testing.assert_allclose(x, sp.linalg.spsolve(A.tocsc(), b), rtol=1e-9, atol=1e-12)
    with pytest.raises(InputError, match="symmetric"):
        ls.make_solver("cholmod").factorize(A)


@pytest.mark.parametrize("method,pre", [("cg", "ic"), ("bicgstab", "ilut"), ("gmres", "jacobi")])
def test_krylov_converges_on_well_conditioned_system(method, pre, spd, rng):
    b = rng.standard_normal(spd.shape[0])
    s = ls.make_solver("krylov", krylov_method=method, preconditioner=pre, tol=1e-11)
    x = s.factorize(spd).solve(b)
    assert relres(spd, x, b) <= 1e-11
    assert s.info.iterations > 0 and s.info.backend == f"krylov_{method}_{pre}"


def test_krylov_with_too_few_iterations_raises_with_the_residual(spd, rng):
    s = ls.make_solver("krylov", max_iterations=2, preconditioner="jacobi").factorize(spd)
    with pytest.raises(SolverError, match=r"did not converge: relative residual [0-9.e+-]+ after 2 iterations"):
        s.solve(rng.standard_normal(spd.shape[0]))


@pytest.mark.parametrize("kind", ["auto", "ldlt", "umfpack"])
def test_singular_free_body_and_neumann_raise_solver_error_naming_rigid_modes(kind):
    for A in (laplacian(8, neumann=True), spring_network(6, fixed_face=False)):
        with pytest.raises(SolverError, match=r"(?s)singular.*rigid-body.*[Cc]onstrain the body"):
            ls.make_solver(kind).factorize(A)


def test_singular_matrix_with_cholmod_is_refused():
    with pytest.raises(SolverError, match="singular|not positive definite"):
        ls.make_solver("cholmod").factorize(spring_network(6, fixed_face=False))


@pytest.mark.parametrize("kind", ["auto", "cholmod", "ldlt", "umfpack"])
def test_symbolic_analysis_reused_across_factorizations_with_same_pattern(kind, rng):
    A1 = spring_network(5)
    A2 = A1 + sp.diags(rng.uniform(0.0, 2.0, A1.shape[0]) * A1.diagonal())  # same pattern, new values
    assert (A2.indptr == A1.indptr).all() and (A2.indices == A1.indices).all()
    b = rng.standard_normal(A1.shape[0])
    s = ls.make_solver(kind).analyze(A1)
    assert s.info.analyses == 1
    x1 = s.factorize(A1).solve(b)
    x2 = s.factorize(A2).solve(b)
    assert relres(A1, x1, b) < 1e-10 and relres(A2, x2, b) < 1e-10
    assert s.info.analyses == 1 and s.info.factorizations == 2
    A3 = spring_network(4)
    s.factorize(A3)
    assert s.info.analyses == 2


@pytest.mark.parametrize("ordering", ["amd", "metis", "nesdis"])
def test_cholmod_ordering_is_chosen_and_reported(ordering, elastic, rng):
    b = rng.standard_normal(elastic.shape[0])
    s = ls.make_solver("cholmod", ordering=ordering)
    x = s.factorize(elastic).solve(b)
    assert s.info.ordering == ordering and relres(elastic, x, b) < 1e-10


def test_multiple_right_hand_sides(elastic, rng):
    B = rng.standard_normal((elastic.shape[0], 4))
    for kind in KINDS:
        X = ls.make_solver(kind).factorize(elastic).solve(B)
        assert X.shape == B.shape
        np.testing.assert_array_less(np.linalg.norm(elastic @ X - B, axis=0) / np.linalg.norm(B, axis=0), 1e-10)


def test_one_shot_solve_and_dense_or_other_sparse_formats(rng):
    A = laplacian(4)
    b = rng.standard_normal(64)
    for M in (A, A.tocsc(), A.tocoo(), A.toarray()):
        assert relres(A, ls.solve(M, b), b) < 1e-12
    coo = sp.coo_matrix((np.r_[A.tocoo().data, [0.5, -0.5]], (np.r_[A.tocoo().row, [0, 0]], np.r_[A.tocoo().col, [0, 0]])),
                        shape=A.shape)  # duplicates are summed
    assert relres(A, ls.solve(coo, b), b) < 1e-12


def test_max_factor_nnz_makes_auto_use_krylov(spd, rng):
    s = ls.make_solver("auto", max_factor_nnz=100)
    b = rng.standard_normal(spd.shape[0])
    x = s.factorize(spd).solve(b)
    assert s.info.backend.startswith("krylov") and "max_factor_nnz" in s.info.fallback_reason
    assert relres(spd, x, b) <= 1e-10


def test_sticky_fallback_skips_failing_llt_on_next_factorization(rng):
    A = laplacian(6, shift=1.7)
    for fallback, backend in (("umfpack", "umfpack_lu"), ("ldlt", "cholmod_simplicial_ldlt")):
        s = ls.make_solver("auto", sticky_fallback=True, indefinite_fallback=fallback)
        s.factorize(A)
        assert s.info.fallbacks == 1
        s.factorize(A)
        assert s.info.fallbacks == 0 and s.info.backend == backend


def test_indefinite_fallback_goes_straight_to_umfpack_by_default(rng):
    A = laplacian(6, shift=1.7)
    b = rng.standard_normal(A.shape[0])
    s = ls.make_solver("auto")
    x = s.factorize(A).solve(b)
    assert s.info.backend == "umfpack_lu" and s.info.fallbacks == 1 and relres(A, x, b) < 1e-10
    with pytest.raises(InputError, match="indefinite_fallback"):
        ls.make_solver("auto", indefinite_fallback="lu")


def test_bad_input_raises_input_error(spd):
    s = ls.make_solver()
    with pytest.raises(InputError, match="square"):
        s.factorize(sp.random(5, 4, density=0.5, format="csr"))
    bad = spd.copy()
    bad.data[7] = np.nan
    with pytest.raises(InputError, match=r"non-finite entry at \(row \d+, column \d+\)"):
        s.factorize(bad)
    with pytest.raises(InputError, match="factorize"):
        s.solve(np.ones(spd.shape[0]))
    s.factorize(spd)
    with pytest.raises(InputError, match="shape"):
        s.solve(np.ones(spd.shape[0] - 1))
    with pytest.raises(InputError, match="one row per unknown"):
        s.solve(np.ones((spd.shape[0] - 1, 2)))
    with pytest.raises(InputError, match="non-finite"):
        s.solve(np.full(spd.shape[0], np.inf))
    with pytest.raises(InputError, match="1D"):
        s.solve(np.ones((spd.shape[0], 1, 1)))
    with pytest.raises(InputError, match="real"):
        s.factorize(spd.astype(complex))
    with pytest.raises(InputError, match="2D"):
        ls.solve(np.ones(3), np.ones(3))
    with pytest.raises(InputError, match="kind"):
        ls.make_solver("lu")
    with pytest.raises(InputError, match="no field 'tolerance'"):
        ls.make_solver(tolerance=1e-8)
    with pytest.raises(InputError, match="krylov_method"):
        ls.make_solver("krylov", krylov_method="minres")
    with pytest.raises(InputError, match="tol"):
        ls.make_solver("krylov", tol=0.0)
    with pytest.raises(InputError, match="ordering"):
        ls.make_solver("cholmod", ordering="rcm")
    with pytest.raises(InputError, match="max_iterations"):
        ls.make_solver("krylov", max_iterations=0)


def test_errors_are_the_package_types():
    assert issubclass(InputError, ValueError) and issubclass(SolverError, RuntimeError)
    assert myoscale.SolverError is SolverError


def test_iterative_tolerance_is_newtons_forcing_term(rng):
    A = laplacian(8)
    b = rng.standard_normal(A.shape[0])
    s = ls.make_solver("krylov").factorize(A)
    assert s.iterative
    tight_its = (s.solve(b), s.info.iterations)[1]
    x = s.set_iterative_tolerance(1e-3).solve(b)
    assert relres(A, x, b) <= 1e-3 and s.info.iterations < tight_its
    with pytest.raises(InputError, match="iterative tolerance"):
        s.set_iterative_tolerance(1e-12)
    d = ls.make_solver("cholmod").factorize(A)
    assert not d.iterative and relres(A, d.set_iterative_tolerance(1e-3).solve(b), b) < 1e-12
