// mechanics/linear_solvers: the solver layer of the SPEC.md §8 Newton step.
// Matrices: 7-point 3D Laplacian (SPD), a 3-unknowns-per-node spring network
// (linear-elastic-like 3x3 blocks; rigid-body modes when no face is fixed),
// shifted Laplacians (symmetric indefinite, like active-fibre tangents) and a
// convection-diffusion operator (non-symmetric).
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/mechanics/linear_solvers.hpp"
#include "myoscale/mechanics/newton_krylov.hpp"

using namespace myoscale;
using namespace myoscale::mechanics;
using Catch::Matchers::Contains;

namespace {

using Triplets = std::vector<Eigen::Triplet<double, int>>;

SparseMatrixCSC from_triplets(Index n, const Triplets& t) {
    SparseMatrixCSC A(n, n);
    A.setFromTriplets(t.begin(), t.end());
    A.makeCompressed();
    return A;
}

/// 7-point Laplacian on an m^3 grid; Dirichlet (SPD) or pure Neumann (singular, constant null vector);
/// `shift` is subtracted from the diagonal, `convection` adds an upwind x-derivative (non-symmetric).
SparseMatrixCSC laplacian(int m, bool neumann = false, double shift = 0.0, double convection = 0.0) {
    Triplets t;
    auto id = [m](int i, int j, int k) { return (i * m + j) * m + k; };
    for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j)
            for (int k = 0; k < m; ++k) {
                const int p = id(i, j, k);
                double diag = -shift;
                const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k}, {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
                for (const auto& q : nb) {
                    const bool inside = q[0] >= 0 && q[0] < m && q[1] >= 0 && q[1] < m && q[2] >= 0 && q[2] < m;
                    if (inside) {
                        t.emplace_back(p, id(q[0], q[1], q[2]), -1.0);
                        diag += 1.0;
                    } else if (!neumann) {
                        diag += 1.0;
                    }
                }
                if (convection != 0.0 && i > 0) {
                    t.emplace_back(p, id(i - 1, j, k), -convection);
                    diag += convection;
                }
                t.emplace_back(p, p, diag);
            }
    return from_triplets(static_cast<Index>(m) * m * m, t);
}

/// Axial springs between every pair of grid nodes within one cell (26 neighbours): 3x3 blocks
/// k e e^T / L. With `fixed_face` the nodes of x = 0 get a penalty beta on all components.
SparseMatrixCSC spring_network(int m, bool fixed_face, double beta = 1e3) {
    Triplets t;
    auto id = [m](int i, int j, int k) { return (i * m + j) * m + k; };
    for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j)
            for (int k = 0; k < m; ++k)
                for (int di = -1; di <= 1; ++di)
                    for (int dj = -1; dj <= 1; ++dj)
                        for (int dk = -1; dk <= 1; ++dk) {
                            const int a = id(i, j, k);
                            const int ii = i + di, jj = j + dj, kk = k + dk;
                            if ((di == 0 && dj == 0 && dk == 0) || ii < 0 || ii >= m || jj < 0 || jj >= m || kk < 0 ||
                                kk >= m)
                                continue;
                            const int b = id(ii, jj, kk);
                            const double L = std::sqrt(double(di * di + dj * dj + dk * dk));
                            const double e[3] = {di / L, dj / L, dk / L};
                            for (int r = 0; r < 3; ++r)
                                for (int c = 0; c < 3; ++c) {
                                    const double v = e[r] * e[c] / L;
                                    t.emplace_back(3 * a + r, 3 * a + c, v);  // each pair visited twice: a-a and b-b
                                    t.emplace_back(3 * a + r, 3 * b + c, -v);
                                }
                        }
    if (fixed_face)
        for (int j = 0; j < m; ++j)
            for (int k = 0; k < m; ++k)
                for (int r = 0; r < 3; ++r) t.emplace_back(3 * id(0, j, k) + r, 3 * id(0, j, k) + r, beta);
    return from_triplets(3 * static_cast<Index>(m) * m * m, t);
}

VectorXd random_rhs(Index n, unsigned seed = 7) {
    std::srand(seed);
    return VectorXd::Random(n);
}

double relres(const SparseMatrixCSC& A, const VectorXd& x, const VectorXd& b) { return (b - A * x).norm() / b.norm(); }

const char* kKinds[] = {"auto", "cholmod", "ldlt", "umfpack", "krylov"};

}  // namespace

TEST_CASE("linear solvers: every backend solves the SPD 3D Laplacian to 1e-10", "[linear_solvers]") {
    const SparseMatrixCSC A = laplacian(10);
    const VectorXd b = random_rhs(A.rows());
    for (const char* kind : kKinds) {
        INFO("kind = " << kind);
        auto s = make_linear_solver(kind);
        s->factorize(A);
        const VectorXd x = s->solve(b);
        CHECK(relres(A, x, b) < 1e-10);
        CHECK(s->info().residual < 1e-10);
        CHECK(s->info().fallbacks == 0);
        CHECK(s->name() == kind);
    }
}

TEST_CASE("linear solvers: every backend solves an elastic-like 3x3-block system to 1e-10", "[linear_solvers]") {
    const SparseMatrixCSC A = spring_network(6, true);
    const VectorXd b = random_rhs(A.rows(), 3);
    for (const char* kind : kKinds) {
        INFO("kind = " << kind);
        auto s = make_linear_solver(kind);
        s->factorize(A);
        CHECK(relres(A, s->solve(b), b) < 1e-10);
    }
    auto s = make_linear_solver("auto");
    s->factorize(A);
    CHECK(s->info().backend == "cholmod_supernodal_llt");
    CHECK(s->info().symmetric);
    CHECK(s->info().factor_nnz > A.nonZeros() / 2);
    CHECK(s->info().min_pivot_ratio > 1e-3);  // well constrained: no pivot anywhere near singular
}

TEST_CASE("linear solvers: auto falls back from LL^T on a symmetric indefinite matrix", "[linear_solvers]") {
    const SparseMatrixCSC A = laplacian(8, false, 1.7);  // eigenvalues 2(3 - cos..) - 1.7: some negative
    const VectorXd b = random_rhs(A.rows());
    auto s = make_linear_solver("auto");
    s->factorize(A);
    const VectorXd x = s->solve(b);
    CHECK(relres(A, x, b) < 1e-10);
    CHECK(s->info().fallbacks >= 1);
    CHECK(s->info().backend != "cholmod_supernodal_llt");
    CHECK_THAT(s->info().fallback_reason, Contains("not positive definite"));

    auto llt = make_linear_solver("cholmod");
    CHECK_THROWS_AS(llt->factorize(A), SolverError);
    CHECK_THROWS_WITH(llt->factorize(A), Contains("not positive definite"));
}

TEST_CASE("linear solvers: an unstable LDL^T solution fails the backward-error check and goes to UMFPACK",
          "[linear_solvers]") {
    // 2x2 blocks [[d, 1], [1, d]] with d = 1e-9: LDL^T without pivoting has growth 1/d.
    Triplets t;
    const Index n = 40;
    for (Index i = 0; i < n; i += 2) {
        t.emplace_back(i, i, 1e-9);
        t.emplace_back(i + 1, i + 1, 1e-9);
        t.emplace_back(i, i + 1, 1.0);
        t.emplace_back(i + 1, i, 1.0);
    }
    const SparseMatrixCSC A = from_triplets(n, t);
    const VectorXd b = random_rhs(n);
    LinearSolverOptions o;
    o.refinement_steps = 0;
    o.indefinite_fallback = "ldlt";
    auto s = make_linear_solver("auto", o);
    s->factorize(A);
    CHECK(s->info().backend == "cholmod_simplicial_ldlt");
    const VectorXd x = s->solve(b);
    CHECK(s->info().backend == "umfpack_lu");
    CHECK(s->info().fallbacks == 2);
    CHECK_THAT(s->info().fallback_reason, Contains("backward-error"));
    CHECK(relres(A, x, b) < 1e-10);

    auto ldlt = make_linear_solver("ldlt", o);
    ldlt->factorize(A);
    CHECK_THROWS_WITH(ldlt->solve(b), Contains("backward-error") && Contains("umfpack"));

    LinearSolverOptions r;
    r.indefinite_fallback = "ldlt";
    auto refined = make_linear_solver("auto", r);  // default refinement rescues LDL^T
    refined->factorize(A);
    CHECK(relres(A, refined->solve(b), b) < 1e-10);
    CHECK(refined->info().backend == "cholmod_simplicial_ldlt");
    CHECK(refined->info().backward_error <= 1e-10);
}

TEST_CASE("linear solvers: a non-symmetric matrix goes to UMFPACK", "[linear_solvers]") {
    const SparseMatrixCSC A = laplacian(8, false, 0.0, 5.0);
    const VectorXd b = random_rhs(A.rows());
    auto s = make_linear_solver("auto");
    s->factorize(A);
    CHECK(relres(A, s->solve(b), b) < 1e-10);
    CHECK(s->info().backend == "umfpack_lu");
    CHECK_FALSE(s->info().symmetric);
    CHECK(s->info().fallbacks == 0);
    auto k = make_linear_solver("krylov");
    k->factorize(A);
    CHECK(relres(A, k->solve(b), b) < 1e-10);
    for (const char* sym : {"cholmod", "ldlt"}) {
        auto c = make_linear_solver(sym);
        CHECK_THROWS_AS(c->factorize(A), InputError);
        CHECK_THROWS_WITH(c->factorize(A), Contains("symmetric"));
    }
}

TEST_CASE("linear solvers: Krylov converges, and reports the residual when it runs out of iterations",
          "[linear_solvers]") {
    const SparseMatrixCSC A = laplacian(10);
    const VectorXd b = random_rhs(A.rows());
    for (const char* method : {"cg", "bicgstab", "gmres"})
        for (const char* pre : {"ilut", "ic", "jacobi"}) {
            INFO(method << " + " << pre);
            LinearSolverOptions o;
            o.krylov_method = method;
            o.preconditioner = pre;
            auto s = make_linear_solver("krylov", o);
            s->factorize(A);
            CHECK(relres(A, s->solve(b), b) <= 1e-10);
            CHECK(s->info().iterations > 0);
            CHECK(s->info().backend == std::string("krylov_") + method + "_" + pre);
        }
    LinearSolverOptions few;
    few.max_iterations = 2;
    few.preconditioner = "jacobi";
    auto s = make_linear_solver("krylov", few);
    s->factorize(A);
    CHECK_THROWS_AS(s->solve(b), SolverError);
    CHECK_THROWS_WITH(s->solve(b), Contains("did not converge") && Contains("relative residual") &&
                                       Contains("2 iterations"));
}

TEST_CASE("linear solvers: singular matrices (free body, pure Neumann) raise SolverError naming rigid modes",
          "[linear_solvers]") {
    const SparseMatrixCSC neumann = laplacian(8, true);
    const SparseMatrixCSC free_body = spring_network(6, false);
    for (const SparseMatrixCSC* A : {&neumann, &free_body})
        for (const char* kind : {"auto", "cholmod", "ldlt", "umfpack"}) {
            INFO("kind = " << kind << ", n = " << A->rows());
            auto s = make_linear_solver(kind);
            CHECK_THROWS_AS(s->factorize(*A), SolverError);
            try {
                s->factorize(*A);
            } catch (const SolverError& e) {
                const std::string msg = e.what();
                if (std::string(kind) == "cholmod") {
                    // LL^T may meet the roundoff-sized last pivot as negative (not PD) or tiny.
                    CHECK((msg.find("singular") != std::string::npos ||
                           msg.find("not positive definite") != std::string::npos));
                } else {
                    CHECK_THAT(msg, Contains("singular") && Contains("rigid-body"));
                }
            }
            CHECK_THROWS_AS(s->solve(random_rhs(A->rows())), InputError);  // no factor to solve with
        }
}

TEST_CASE("linear solvers: symbolic analysis is reused across factorizations with the same pattern",
          "[linear_solvers]") {
    const SparseMatrixCSC A1 = spring_network(5, true);
    SparseMatrixCSC A2 = A1;  // same pattern, different values (stiffer diagonal: still SPD)
    for (Index j = 0; j < A2.outerSize(); ++j)
        for (SparseMatrixCSC::InnerIterator it(A2, j); it; ++it)
            if (it.row() == it.col()) it.valueRef() *= 1.0 + 0.5 * std::sin(double(j)) * std::sin(double(j));
    const VectorXd b = random_rhs(A1.rows());
    for (const char* kind : {"cholmod", "ldlt", "umfpack", "auto"}) {
        INFO("kind = " << kind);
        auto s = make_linear_solver(kind);
        s->analyze(A1);
        CHECK(s->info().analyses == 1);
        s->factorize(A1);
        CHECK(relres(A1, s->solve(b), b) < 1e-10);
        s->factorize(A2);
        const VectorXd x2 = s->solve(b);
        CHECK(relres(A2, x2, b) < 1e-10);
        CHECK(s->info().analyses == 1);
        CHECK(s->info().factorizations == 2);
        // A different pattern triggers a new analysis.
        const SparseMatrixCSC A3 = spring_network(4, true);
        s->factorize(A3);
        CHECK(s->info().analyses == 2);
        CHECK(relres(A3, s->solve(random_rhs(A3.rows())), random_rhs(A3.rows())) < 1e-10);
    }
}

TEST_CASE("linear solvers: sticky fallback skips the failing LL^T on later factorizations", "[linear_solvers]") {
    const SparseMatrixCSC A = laplacian(6, false, 1.7);
    LinearSolverOptions o;
    o.sticky_fallback = true;
    o.indefinite_fallback = "ldlt";
    auto s = make_linear_solver("auto", o);
    s->factorize(A);
    CHECK(s->info().fallbacks == 1);
    s->factorize(A);
    CHECK(s->info().fallbacks == 0);
    CHECK(s->info().backend == "cholmod_simplicial_ldlt");
    auto u = make_linear_solver("auto");  // default indefinite fallback: UMFPACK directly
    u->factorize(A);
    CHECK(u->info().backend == "umfpack_lu");
    CHECK(u->info().fallbacks == 1);
    LinearSolverOptions bad;
    bad.indefinite_fallback = "lu";
    CHECK_THROWS_AS(make_linear_solver("auto", bad), InputError);
    const VectorXd b = random_rhs(A.rows());
    CHECK(relres(A, s->solve(b), b) < 1e-10);
}

TEST_CASE("linear solvers: auto uses Krylov when the direct factor would exceed max_factor_nnz", "[linear_solvers]") {
    const SparseMatrixCSC A = laplacian(8);
    LinearSolverOptions o;
    o.max_factor_nnz = 100.0;
    auto s = make_linear_solver("auto", o);
    s->factorize(A);
    CHECK(s->info().backend == "krylov_bicgstab_ilut");
    CHECK(s->info().fallbacks == 1);
    CHECK_THAT(s->info().fallback_reason, Contains("max_factor_nnz"));
    const VectorXd b = random_rhs(A.rows());
    CHECK(relres(A, s->solve(b), b) <= 1e-10);
}

TEST_CASE("linear solvers: the CHOLMOD ordering can be chosen and is reported", "[linear_solvers]") {
    const SparseMatrixCSC A = spring_network(5, true);
    const VectorXd b = random_rhs(A.rows());
    for (const char* ord : {"amd", "metis", "nesdis"}) {
        INFO("ordering = " << ord);
        LinearSolverOptions o;
        o.ordering = ord;
        auto s = make_linear_solver("cholmod", o);
        s->factorize(A);
        CHECK(s->info().ordering == ord);
        CHECK(relres(A, s->solve(b), b) < 1e-10);
    }
    auto u = make_linear_solver("umfpack");
    u->factorize(A);
    CHECK_FALSE(u->info().ordering.empty());
    for (const char* ord : {"amd", "metis"}) {
        INFO("UMFPACK ordering = " << ord);
        LinearSolverOptions o;
        o.ordering = ord;
        auto uo = make_linear_solver("umfpack", o);
        uo->factorize(A);
        CHECK(uo->info().ordering == (std::string(ord) == "amd" ? "amd/colamd" : "metis"));
        CHECK(relres(A, uo->solve(b), b) < 1e-10);
    }
    LinearSolverOptions bad;
    bad.ordering = "rcm";
    CHECK_THROWS_WITH(make_linear_solver("cholmod", bad), Contains("ordering"));
}

TEST_CASE("linear solvers: several right-hand sides at once", "[linear_solvers]") {
    const SparseMatrixCSC A = spring_network(4, true);
    std::srand(11);
    const MatrixXd B = MatrixXd::Random(A.rows(), 3);
    for (const char* kind : kKinds) {
        INFO("kind = " << kind);
        auto s = make_linear_solver(kind);
        s->factorize(A);
        const MatrixXd X = s->solve_many(B);
        REQUIRE(X.cols() == 3);
        for (Index j = 0; j < 3; ++j) CHECK(relres(A, X.col(j), B.col(j)) < 1e-10);
        CHECK(s->info().solves == 3);
    }
}

TEST_CASE("linear solvers: bad input raises InputError", "[linear_solvers]") {
    auto s = make_linear_solver("auto");
    SparseMatrixCSC rect(4, 3);
    rect.insert(0, 0) = 1.0;
    rect.makeCompressed();
    CHECK_THROWS_WITH(s->factorize(rect), Contains("square"));
    SparseMatrixCSC A = laplacian(3);
    A.valuePtr()[5] = std::nan("");
    CHECK_THROWS_AS(s->factorize(A), InputError);
    CHECK_THROWS_WITH(s->factorize(A), Contains("non-finite"));
    A.valuePtr()[5] = INFINITY;
    CHECK_THROWS_WITH(s->analyze(A), Contains("non-finite"));
    const SparseMatrixCSC good = laplacian(3);
    CHECK_THROWS_WITH(s->solve(VectorXd::Ones(27)), Contains("before a successful factorize"));
    s->factorize(good);
    CHECK_THROWS_WITH(s->solve(VectorXd::Ones(26)), Contains("27 rows"));
    VectorXd bad = VectorXd::Ones(27);
    bad[3] = std::nan("");
    CHECK_THROWS_WITH(s->solve(bad), Contains("non-finite"));
    CHECK_THROWS_WITH(make_linear_solver("lu"), Contains("kind must be one of"));
    LinearSolverOptions o;
    o.krylov_method = "minres";
    CHECK_THROWS_AS(make_linear_solver("krylov", o), InputError);
    o = LinearSolverOptions{};
    o.tol = 0.0;
    CHECK_THROWS_WITH(make_linear_solver("krylov", o), Contains("tol"));
}

TEST_CASE("csc_from_csr: transposes the CSR arrays correctly and rejects malformed structure", "[linear_solvers]") {
    // [[1, 2, 0], [0, 3, 4], [5, 0, 6]]
    const std::int64_t indptr[] = {0, 2, 4, 6};
    const std::int64_t indices[] = {0, 1, 1, 2, 0, 2};
    const double data[] = {1, 2, 3, 4, 5, 6};
    const SparseMatrixCSC A = csc_from_csr(3, 3, indptr, indices, data);
    CHECK(A.coeff(0, 1) == 2.0);
    CHECK(A.coeff(1, 2) == 4.0);
    CHECK(A.coeff(2, 0) == 5.0);
    CHECK(A.coeff(1, 0) == 0.0);
    CHECK(A.nonZeros() == 6);
    const std::int64_t unsorted[] = {1, 0, 1, 2, 0, 2};
    CHECK_THROWS_WITH(csc_from_csr(3, 3, indptr, unsorted, data), Contains("sorted without duplicates"));
    const std::int64_t out_of_range[] = {0, 1, 1, 3, 0, 2};
    CHECK_THROWS_WITH(csc_from_csr(3, 3, indptr, out_of_range, data), Contains("out of range"));
    const std::int64_t decreasing[] = {0, 3, 2, 6};
    CHECK_THROWS_WITH(csc_from_csr(3, 3, decreasing, indices, data), Contains("non-decreasing"));
    const double nan_data[] = {1, 2, 3, std::nan(""), 5, 6};
    CHECK_THROWS_WITH(csc_from_csr(3, 3, indptr, indices, nan_data), Contains("(row 1, column 2)"));
    // The non-symmetric solve through the converted matrix matches the dense answer.
    auto s = make_linear_solver("auto");
    s->factorize(A);
    const VectorXd x = s->solve(VectorXd::Ones(3));
    CHECK((MatrixXd(A) * x - VectorXd::Ones(3)).norm() < 1e-14);
}

TEST_CASE("linear solvers: Newton's forcing term sets the Krylov tolerance; direct backends ignore it",
          "[linear_solvers]") {
    const SparseMatrixCSC A = laplacian(8);
    const VectorXd b = random_rhs(A.rows());
    auto k = make_linear_solver("krylov");
    k->factorize(A);
    CHECK(k->iterative());
    const VectorXd tight = k->solve(b);
    const Index tight_its = k->info().iterations;
    k->set_iterative_tolerance(1e-3);
    const VectorXd loose = k->solve(b);
    CHECK(relres(A, loose, b) <= 1e-3);
    CHECK(relres(A, tight, b) <= 1e-10);
    CHECK(k->info().iterations < tight_its);
    CHECK_THROWS_AS(k->set_iterative_tolerance(1e-12), InputError);  // below options.tol
    CHECK_THROWS_AS(k->set_iterative_tolerance(1.0), InputError);
    auto d = make_linear_solver("cholmod");
    d->factorize(A);
    CHECK_FALSE(d->iterative());
    d->set_iterative_tolerance(1e-3);
    CHECK(relres(A, d->solve(b), b) < 1e-12);
}

TEST_CASE("An empty column is a clear SolverError naming the unknown, for every kind", "[linear_solvers][errors]") {
    const SparseMatrixCSC A = from_triplets(3, {{0, 0, 1.0}, {2, 2, 1.0}});
    for (const char* kind : {"auto", "cholmod", "ldlt", "umfpack", "krylov"}) {
        INFO(kind);
        auto s = make_linear_solver(kind);
        CHECK_THROWS_WITH(s->factorize(A), Contains("column 1") && Contains("singular"));
        CHECK_THROWS_AS(s->analyze(A), SolverError);
    }
}

TEST_CASE("Krylov iterations stop on an interrupt request; the factorization stays usable", "[linear_solvers]") {
    const SparseMatrixCSC A = laplacian(12);
    const VectorXd b = random_rhs(A.rows());
    LinearSolverOptions o;
    o.krylov_method = "cg";
    auto s = make_linear_solver("krylov", o);
    s->factorize(A);
    request_interrupt();
    CHECK_THROWS_AS(s->solve(b), Interrupted);
    clear_interrupt();
    CHECK(relres(A, s->solve(b), b) <= 1e-10);
}

TEST_CASE("linear solvers (newton_krylov): apply_factor, GMRES's preconditioner, is the factor applied once; "
          "'single' is its float32 copy", "[linear_solvers][newton_krylov]") {
    const SparseMatrixCSC A = spring_network(10, true);  // 3000 unknowns, supernodal
    const VectorXd b = random_rhs(A.rows(), 5);
    auto d = make_linear_solver("cholmod");
    VectorXd y;
    REQUIRE_THROWS_AS(d->apply_factor(b, y), InputError);  // before factorize()
    d->factorize(A);
    const VectorXd x = d->solve(b);
    d->apply_factor(b, y);
    CHECK((y - x).norm() <= 1e-13 * x.norm());
    LinearSolverOptions o;
    o.apply_precision = "single";
    auto f = make_linear_solver("cholmod", o);
    f->factorize(A);
    VectorXd z;
    f->apply_factor(b, z);
    const double rel = (z - x).norm() / x.norm();
    CHECK(rel <= 1e-4);   // float32 (eps 6e-8) times this matrix's conditioning
    CHECK(rel >= 1e-10);  // and it is the float copy, not the double factor
    CHECK((f->solve(b) - x).norm() <= 1e-13 * x.norm());  // solve() stays double
    // GMRES right-preconditioned by the float copy reaches a double-precision tolerance
    VectorXd u;
    const GmresResult g = gmres_right(A, [&](const VectorXd& v, VectorXd& out) { f->apply_factor(v, out); }, b, u,
                                      1e-12, 30, 30, 2);
    CHECK(g.converged);
    CHECK(g.iterations <= 4);
    CHECK(relres(A, u, b) <= 1e-12 * 1.0001);
    o.apply_precision = "half";
    CHECK_THROWS_AS(make_linear_solver("cholmod", o), InputError);
}

TEST_CASE("newton_krylov BlockSpmv: A x over column blocks, the same bits for every thread count",
          "[linear_solvers][newton_krylov]") {
    const SparseMatrixCSC A = spring_network(14, true);  // ~0.6 M nonzeros: 2 blocks
    const VectorXd x = random_rhs(A.rows(), 9);
    const VectorXd ref = A * x;
    VectorXd y1, y2, yh;
    BlockSpmv one(A, 1), two(A, 2), huge(A, 100000);
    CHECK(one.blocks() == 2);
    one.apply(x, y1);
    two.apply(x, y2);
    huge.apply(x, yh);
    CHECK((y1 - ref).norm() <= 1e-14 * ref.norm());
    CHECK(y1 == y2);
    CHECK(y1 == yh);
    const SparseMatrixCSC small = laplacian(5);  // one block below 2^18 nonzeros: the serial sum
    BlockSpmv s(small, 2);
    CHECK(s.blocks() == 1);
    const VectorXd xs = random_rhs(small.rows(), 3);
    s.apply(xs, y1);
    CHECK((y1 - small * xs).norm() <= 1e-15 * (small * xs).norm());
}
