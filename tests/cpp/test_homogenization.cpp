// RVE homogenisation (mechanics/homogenization.hpp, SPEC.md §10) on the 4 x 3 x 3-node SCNI
// block: the average-F identity of SCNI integration consistency for an arbitrary u (1e-12),
// and on a homogeneous RVE under the affine penalty BC (face quadrature points): P̄ and A^h
// against the material at F0 (eq 6.10) and A^h against central differences of P̄ (eq 6.9).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "mechanics_problem.hpp"
#include "scni_block.hpp"

#include "myoscale/mechanics/homogenization.hpp"
#include "myoscale/mechanics/materials/registry.hpp"
#include "myoscale/mechanics/newton.hpp"

using namespace myoscale;
using namespace myoscale::mechanics;

namespace {
const double F0v[9] = {1.049, 0.037, 0.0056, 0.028, 1.056, 0.033, 0.027, 0.097, 1.040};

struct Rve {
    test::ScniBlock sb;
    MaterialAssignment materials;
    meshfree::CsrRows psi;              // Psi at the boundary-face quadrature points
    std::vector<double> pts, w, nrm;
};

Rve make_rve() {
    Rve r{test::make_scni_block(), {}, {}, {}, {}, {}};
    r.sb.model.labels.assign(r.sb.n(), 0);
    r.materials.assign(0, make_named_material("ct_eq67"));
    const auto& f = r.sb.faces;
    for (std::size_t q = 0; q < f.owner.size(); ++q) {
        if (f.neighbour[q] >= 0) continue;
        for (int d = 0; d < 3; ++d) {
            r.pts.push_back(f.points[3 * q + d]);
            r.nrm.push_back(f.normals[3 * q + d]);
        }
        r.w.push_back(f.weights[q]);
    }
    r.psi = r.sb.rk->evaluate(r.pts.data(), static_cast<Index>(r.w.size()), false, 1);
    return r;
}

/// Internal forces + the affine penalty u = (F - I) x at the face points.
std::unique_ptr<MechanicsProblem> affine_problem(const Rve& r, const double* F, double beta) {
    auto p = std::make_unique<MechanicsProblem>(r.sb.model, r.materials);
    PenaltyBoundary bc;
    bc.psi = r.psi;
    bc.points = r.pts;
    bc.areas = r.w;
    const std::size_t Q = r.w.size();
    bc.mask.assign(3 * Q, 1);
    bc.g.assign(3 * Q, 0.0);
    for (std::size_t q = 0; q < Q; ++q)
        for (int i = 0; i < 3; ++i)
            for (int J = 0; J < 3; ++J) bc.g[3 * q + i] += (F[3 * i + J] - (i == J ? 1.0 : 0.0)) * r.pts[3 * q + J];
    bc.beta = beta;
    p->add_term(std::make_shared<PenaltyTerm>(std::move(bc), std::vector<std::string>{}, std::vector<std::vector<std::int64_t>>{}));
    return p;
}

VectorXd solve(const MechanicsProblem& p) {
    NewtonOptions o;
    o.load_steps = 2;
    o.tol_R = 1e-12;
    o.spacing = 0.5;
    o.method = "direct";
    const NewtonResult res = solve_newton(p, o);
    REQUIRE(res.converged);
    return res.u;
}
}  // namespace

TEST_CASE("homogenization: the cell average of F~ equals its boundary form for any u (1e-12)",
          "[mechanics][homogenization]") {
    Rve r = make_rve();
    auto p = affine_problem(r, F0v, 1e3);
    std::mt19937 gen(7);
    std::uniform_real_distribution<double> U(-0.2, 0.2);
    VectorXd u(3 * r.sb.n());
    for (Index k = 0; k < u.size(); ++k) u[k] = U(gen);
    HomogenizationOptions o;
    o.tangent = false;
    const auto h = homogenize(*p, u, LoadPoint{}, o);
    const auto Fb = boundary_average_gradient(r.psi, r.w, r.nrm, h.volume, u);
    CHECK(h.volume == Approx(1.5).epsilon(1e-14));
    for (int q = 0; q < 9; ++q) CHECK(std::fabs(h.F[q] - Fb[q]) <= 1e-12);
}

TEST_CASE("homogenization: a homogeneous RVE gives P(F0), A(F0) within 1e-3 and A^h = central differences of P̄",
          "[mechanics][homogenization]") {
    Rve r = make_rve();
    const double beta = 1e3 * 1e3 * 60.0 / 0.5;  // 10^3 x the default 1e3 E / s (E ~ 60)
    auto p = affine_problem(r, F0v, beta);
    const VectorXd u = solve(*p);
    const auto h = homogenize(*p, u, LoadPoint{});
    MaterialResponse m;
    Mat3 F;
    for (int q = 0; q < 9; ++q) F(q / 3, q % 3) = F0v[q];
    r.materials.material(0).evaluate(F, Vec3(0, 0, 1), 0.0, m, true);
    double eP = 0, eA = 0, mP = 0, mA = 0;
    for (int q = 0; q < 9; ++q) {
        eP = std::max(eP, std::fabs(h.P[q] - m.P(q / 3, q % 3)));
        mP = std::max(mP, std::fabs(m.P(q / 3, q % 3)));
    }
    for (int a = 0; a < 9; ++a)
        for (int b = 0; b < 9; ++b) {
            eA = std::max(eA, std::fabs(h.A[9 * a + b] - m.A.m(a, b)));
            mA = std::max(mA, std::fabs(m.A.m(a, b)));
        }
    CHECK(eP <= 1e-3 * mP);
    CHECK(eA <= 1e-3 * mA);
    CHECK(m.P(0, 0) == Approx(161.44393).epsilon(1e-7));  // SPEC §10 HOM-1(a)
    // eq 6.9 at h = 1e-3 on two columns (kl = 11 and 23): O(h^2) ~ 1e-3 x 2.5e-4 of max|A|
    const double hh = 1e-3;
    for (int kl : {0, 5}) {
        double Fp[9], Fm[9];
        for (int q = 0; q < 9; ++q) Fp[q] = Fm[q] = F0v[q];
        Fp[kl] += hh;
        Fm[kl] -= hh;
        auto pp = affine_problem(r, Fp, beta);
        auto pm = affine_problem(r, Fm, beta);
        HomogenizationOptions o;
        o.tangent = false;
        const auto hp = homogenize(*pp, solve(*pp), LoadPoint{}, o);
        const auto hm = homogenize(*pm, solve(*pm), LoadPoint{}, o);
        for (int a = 0; a < 9; ++a) CHECK(std::fabs((hp.P[a] - hm.P[a]) / (2 * hh) - h.A[9 * a + kl]) <= 1e-5 * mA);
    }
}
