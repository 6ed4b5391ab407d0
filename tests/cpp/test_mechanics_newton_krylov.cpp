// mechanics issue 15: the PSD projection of a cell's 9x9 material tangent (assembly.hpp),
// the right-preconditioned GMRES of newton_krylov.hpp, and Newton's fallback when the projected
// tangent is not positive definite (newton.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/SparseLU>

#include "scni_block.hpp"

#include "myoscale/mechanics/assembly.hpp"
#include "myoscale/mechanics/materials/registry.hpp"
#include "myoscale/mechanics/newton.hpp"
#include "myoscale/mechanics/newton_krylov.hpp"

using namespace myoscale;
using namespace myoscale::mechanics;

namespace {
using M9 = Eigen::Matrix<double, 9, 9, Eigen::RowMajor>;

/// Q diag(lam) Q^T with a fixed orthogonal Q.
M9 with_eigenvalues(const Eigen::Matrix<double, 9, 1>& lam) {
    M9 R;
    for (int i = 0; i < 9; ++i)
        for (int j = 0; j < 9; ++j) R(i, j) = std::sin(1.0 + 3.0 * i + 7.0 * j * j);
    const Eigen::HouseholderQR<M9> qr(R);
    const M9 Q = qr.householderQ();
    return Q * lam.asDiagonal() * Q.transpose();
}

/// R_iI -= c u_iI, K -= c I: a negative stiffness no cell projection removes (the projected
/// tangent K+ = K_cells+ + ... - c I is indefinite once c exceeds its smallest eigenvalue).
struct NegativeStiffnessTerm final : Term {
    double c;
    explicit NegativeStiffnessTerm(double c_) : c(c_) {}
    std::string describe() const override { return "negative stiffness (test)"; }
    void validate(Index) const override {}
    void add(const VectorXd& u, const LoadPoint&, const TangentPattern& pattern, bool tangent, SystemState& s,
             int) const override {
        s.R -= c * u;
        if (!tangent) return;
        for (Index I = 0; I < pattern.n_nodes(); ++I)
            for (int i = 0; i < 3; ++i) s.K.valuePtr()[pattern.offset(I, i, I, i)] -= c;  // K+ gets it too
    }
    void fingerprint(std::uint64_t&) const override {}
};
}  // namespace

TEST_CASE("mechanics projection: negative eigenvalues of A are clamped, the rest kept", "[mechanics][newton_krylov]") {
    Eigen::Matrix<double, 9, 1> lam;
    lam << -3.0, -0.5, 0.0, 1.0, 2.0, 2.5, 4.0, 7.0, 10.0;
    const M9 A = with_eigenvalues(lam);
    M9 D;
    REQUIRE(psd_correction(A.data(), D.data()));
    const M9 P = A + D;
    Eigen::SelfAdjointEigenSolver<M9> es(P);
    Eigen::Matrix<double, 9, 1> want;
    want << 0.0, 0.0, 0.0, 1.0, 2.0, 2.5, 4.0, 7.0, 10.0;
    for (int q = 0; q < 9; ++q) CHECK(std::fabs(es.eigenvalues()[q] - want[q]) <= 1e-12 * 10.0);
    // a PSD A (zero eigenvalues: the skew modes of an elasticity tensor) is left alone
    lam << 0.0, 0.0, 0.0, 1.0, 2.0, 2.5, 4.0, 7.0, 10.0;
    const M9 B = with_eigenvalues(lam);
    M9 E = M9::Constant(42.0);
    CHECK_FALSE(psd_correction(B.data(), E.data()));
    CHECK(E(0, 0) == 42.0);
}

TEST_CASE("mechanics GMRES: right-preconditioned, converges on a non-symmetric system to its tolerance",
          "[mechanics][newton_krylov]") {
    const Index n = 200;
    std::vector<Eigen::Triplet<double, int>> t;
    for (int i = 0; i < n; ++i) {  // convection-diffusion-like: 2 on the diagonal, -1.3 / -0.7 off it
        t.emplace_back(i, i, 2.0 + 0.01 * i);
        if (i > 0) t.emplace_back(i, i - 1, -1.3);
        if (i + 1 < n) t.emplace_back(i, i + 1, -0.7);
    }
    SparseMatrixCSC A(n, n);
    A.setFromTriplets(t.begin(), t.end());
    A.makeCompressed();
    VectorXd x_true = VectorXd::LinSpaced(n, -1.0, 2.0), b = A * x_true, x;
    const auto jacobi = [&](const VectorXd& v) {
        VectorXd w = v;
        for (Index i = 0; i < n; ++i) w[i] /= A.coeff(i, i);
        return w;
    };
    const GmresResult g = gmres_right(A, jacobi, b, x, 1e-10, 30, 2000);
    REQUIRE(g.converged);
    CHECK((b - A * x).norm() <= 1e-10 * b.norm() * 1.0001);
    CHECK((x - x_true).lpNorm<Eigen::Infinity>() <= 1e-7);
    // the exact inverse as preconditioner: one iteration
    Eigen::SparseLU<SparseMatrixCSC> lu(A);
    VectorXd y;
    const GmresResult one = gmres_right(A, [&](const VectorXd& v) { return VectorXd(lu.solve(v)); }, b, y, 1e-10, 30, 10);
    CHECK(one.converged);
    CHECK(one.iterations == 1);
    // an iteration cap below what it needs: not converged, the residual reported
    const GmresResult capped = gmres_right(A, jacobi, b, x, 1e-14, 5, 5);
    CHECK_FALSE(capped.converged);
    CHECK(capped.iterations == 5);
    CHECK(capped.residual > 1e-14);
}

TEST_CASE("mechanics Newton: a projected tangent that is not positive definite falls back to the exact tangent",
          "[mechanics][newton_krylov]") {
    test::ScniBlock b = test::make_scni_block();
    const Index n = b.n();
    b.model.labels.assign(n, 0);
    MaterialAssignment materials;
    materials.assign(0, make_named_material("rubber_5_3"));
    const auto springs = std::make_shared<SpringTerm>(b.rk->evaluate(b.nodes.data(), n, false, 1), b.nodes,
                                                      std::vector<double>(3 * n, 1.0));
    VectorXd f = VectorXd::Zero(3 * n);
    for (Index I = 0; I < n; ++I) f[3 * I + 2] = 1e-3 * (1.0 + 0.1 * I);
    // c between the two smallest eigenvalues of K (u = 0, where K = K+): one negative eigenvalue
    MechanicsProblem probe(b.model, materials);
    probe.add_term(springs);
    SystemState s0;
    probe.assemble(VectorXd::Zero(3 * n), LoadPoint{}, true, s0);
    const Eigen::SelfAdjointEigenSolver<MatrixXd> es{MatrixXd(s0.K)};
    const double c = 0.5 * (es.eigenvalues()[0] + es.eigenvalues()[1]);
    REQUIRE(es.eigenvalues()[1] > 1.01 * es.eigenvalues()[0]);
    MechanicsProblem p(b.model, materials);
    p.add_term(springs);
    p.add_term(std::make_shared<NegativeStiffnessTerm>(c));
    p.add_term(std::make_shared<DeadLoadTerm>(f));
    NewtonOptions o;
    o.load_steps = 2;
    o.spacing = 0.5;
    o.tol_R = 1e-12;
    o.method = "direct";
    const NewtonResult exact = solve_newton(p, o);
    REQUIRE(exact.converged);
    for (const char* method : {"newton_krylov", "modified"}) {
        o.method = method;
        const NewtonResult r = solve_newton(p, o);
        INFO(method << ": " << r.message);
        CHECK(r.converged);
        CHECK(r.fallback_steps >= 1);        // every step: CHOLMOD refuses K+ and the exact tangent serves
        CHECK(r.refactorizations == 0);      // no factor of K+ ever succeeded
        CHECK((r.u - exact.u).lpNorm<Eigen::Infinity>() <= 1e-8 * exact.u.lpNorm<Eigen::Infinity>());
    }
}

TEST_CASE("mechanics ProjectedFactor: the excess-iteration rule counts GMRES work beyond a fresh factor's rate",
          "[mechanics][newton_krylov]") {
    ProjectedFactor pf(LinearSolverOptions{});
    // the first solve sets the rate: 8 decades in 2 iterations = 4 per iteration
    CHECK_FALSE(pf.count_excess(2, 1e-8, 10.0));
    CHECK(pf.fresh_rate == Approx(4.0));
    CHECK(pf.excess_iterations == 0.0);
    // 6 decades in 5 iterations: a fresh factor needs 1.5, excess 3.5; a faster solve adds nothing
    CHECK_FALSE(pf.count_excess(5, 1e-6, 10.0));
    CHECK(pf.excess_iterations == Approx(3.5));
    CHECK_FALSE(pf.count_excess(1, 1e-6, 10.0));
    CHECK(pf.excess_iterations == Approx(3.5));
    // 4 decades in 8 iterations: excess 3.5 + 7 = 10.5 >= 10: stale
    CHECK(pf.count_excess(8, 1e-4, 10.0));
    // off (limit 0), no iteration, or no residual reduction: nothing counted
    const double before = pf.excess_iterations;
    CHECK_FALSE(pf.count_excess(50, 1e-4, 0.0));
    CHECK_FALSE(pf.count_excess(0, 1e-4, 10.0));
    CHECK_FALSE(pf.count_excess(3, 1.0, 10.0));
    CHECK_FALSE(pf.count_excess(3, std::nan(""), 10.0));
    CHECK(pf.excess_iterations == before);
}
