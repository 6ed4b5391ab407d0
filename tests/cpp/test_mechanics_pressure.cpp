// Follower pressure (pressure.hpp) and the Newton line search (newton.hpp):
// the pressure force at u = 0 is -p N dA0, cof(F) = det(F) F^-T, the
// non-symmetric pressure tangent equals central differences of the residual,
// and the line search rescues a step that inverts cells at eta = 1.
#include <catch2/catch.hpp>

#include "mechanics_problem.hpp"
#include "scni_block.hpp"

#include <cmath>
#include <random>

#include "myoscale/core/errors.hpp"
#include "myoscale/mechanics/materials/registry.hpp"
#include "myoscale/mechanics/newton.hpp"
#include "myoscale/mechanics/pressure.hpp"
#include "myoscale/meshfree/scni.hpp"
#include "myoscale/meshfree/shape_functions.hpp"

using namespace myoscale;
using namespace myoscale::mechanics;
using namespace myoscale::meshfree;

namespace {
struct PressBlock {
    std::vector<double> nodes;
    ScniModel model;
    PenaltyBoundary bc;
    MaterialAssignment materials;
    PressureLoad pressure;
    double loaded_area = 0.0;
};

// 4 x 3 x 3 nodes, spacing 0.5, d = 1.5. x = 0 fixed (all components, area 0.25
// per node); pressure p on the boundary faces of the plane x = 1.5 (and, with
// all_faces, on every boundary face whose normal is not -e_x).
PressBlock make_pressure_block(double p, bool all_faces) {
    PressBlock b;
    test::ScniBlock sb = test::make_scni_block();
    const Index n = sb.n();
    const ReproducingKernel& rk = *sb.rk;
    const CellFaces& f = sb.faces;
    b.nodes = sb.nodes;
    b.model = sb.model;
    b.model.labels.assign(n, 1);
    b.materials.assign(1, make_named_material("mooney_rivlin_beam"));
    std::vector<double> pts;
    for (Index I = 0; I < n; ++I)
        if (b.nodes[3 * I] == 0.0) {
            pts.insert(pts.end(), b.nodes.begin() + 3 * I, b.nodes.begin() + 3 * I + 3);
            b.bc.areas.push_back(0.25);
            b.bc.mask.insert(b.bc.mask.end(), {1, 1, 1});
            b.bc.g.insert(b.bc.g.end(), {0.0, 0.0, 0.0});
        }
    b.bc.points = pts;
    b.bc.psi = rk.evaluate(pts.data(), static_cast<Index>(pts.size() / 3), false, 1);
    b.bc.beta = 1e3;
    std::vector<double> xq;
    const Index Q = static_cast<Index>(f.weights.size());
    for (Index q = 0; q < Q; ++q) {
        if (f.neighbour[q] >= 0) continue;
        const double* N = &f.normals[3 * q];
        const bool right = N[0] > 0.5;
        if (!(right || (all_faces && N[0] > -0.5))) continue;
        xq.insert(xq.end(), f.points.begin() + 3 * q, f.points.begin() + 3 * q + 3);
        b.pressure.normals.insert(b.pressure.normals.end(), N, N + 3);
        b.pressure.weights.push_back(f.weights[q]);
        b.pressure.pressure.push_back(p);
        if (right) b.loaded_area += f.weights[q];
    }
    b.pressure.shape = rk.evaluate(xq.data(), static_cast<Index>(xq.size() / 3), true, 1);
    return b;
}

VectorXd random_u(Index n, double amp, unsigned seed) {
    std::mt19937 gen(seed);
    std::uniform_real_distribution<double> U(-amp, amp);
    VectorXd u(n);
    for (Index i = 0; i < n; ++i) u[i] = U(gen);
    return u;
}
}  // namespace

TEST_CASE("pressure: cof(F) = det(F) F^-T", "[mechanics][pressure]") {
    Mat3 F;
    F << 1.2, 0.1, -0.3, 0.05, 0.9, 0.2, -0.1, 0.15, 1.1;
    const Mat3 ref = F.determinant() * F.inverse().transpose();
    CHECK((cofactor(F) - ref).cwiseAbs().maxCoeff() <= 1e-14);
    CHECK((cofactor(Mat3::Identity()) - Mat3::Identity()).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("pressure: at u = 0 the load is -p N dA0 and sums to -p x area along the normal",
          "[mechanics][pressure]") {
    PressBlock b = make_pressure_block(2.0, false);
    validate(b.pressure, b.model.n_nodes());
    const Index n = 3 * b.model.n_nodes();
    VectorXd R = VectorXd::Zero(n), f = VectorXd::Zero(n);
    add_pressure(b.pressure, VectorXd::Zero(n), 0.5, R, &f, nullptr, nullptr);
    Vec3 total = Vec3::Zero();
    for (Index I = 0; I < b.model.n_nodes(); ++I) total += f.segment<3>(3 * I);
    CHECK(b.loaded_area == Approx(1.0).epsilon(1e-12));  // the 1 x 1 face x = 1.5
    CHECK(total[0] == Approx(-0.5 * 2.0 * b.loaded_area).epsilon(1e-12));
    CHECK(std::abs(total[1]) <= 1e-12);
    CHECK(std::abs(total[2]) <= 1e-12);
    CHECK((R + f).cwiseAbs().maxCoeff() <= 1e-15);
}

TEST_CASE("pressure: the non-symmetric tangent is the derivative of the residual (central differences)",
          "[mechanics][pressure]") {
    for (bool all_faces : {false, true}) {
        PressBlock b = make_pressure_block(3.0, all_faces);
        const Index n = 3 * b.model.n_nodes();
        const VectorXd u = random_u(n, 0.08, 11);
        const VectorXd f_ext = VectorXd::Zero(n);
        const auto prob_pat = test::problem_of(b, f_ext, {}, &b.pressure);
        const TangentPattern& pat = prob_pat->pattern();
        // the pressure part alone: FD of its residual against its tangent
        SparseMatrixCSC Kp = pat.zero_matrix();
        VectorXd Rp = VectorXd::Zero(n);
        add_pressure(b.pressure, u, 0.8, Rp, nullptr, &pat, &Kp);
        const MatrixXd K = MatrixXd(Kp);
        const double asym = (K - K.transpose()).cwiseAbs().maxCoeff();
        INFO("all_faces = " << all_faces << ", max |Kp - Kp^T| = " << asym);
        CHECK(asym > 1e-3 * K.cwiseAbs().maxCoeff());  // genuinely non-symmetric
        const double h = 1e-6;
        double worst = 0.0;
        for (Index j = 0; j < n; ++j) {
            VectorXd up = u, um = u;
            up[j] += h;
            um[j] -= h;
            VectorXd Rpp = VectorXd::Zero(n), Rpm = VectorXd::Zero(n);
            add_pressure(b.pressure, up, 0.8, Rpp, nullptr, nullptr, nullptr);
            add_pressure(b.pressure, um, 0.8, Rpm, nullptr, nullptr, nullptr);
            worst = std::max(worst, ((Rpp - Rpm) / (2 * h) - K.col(j)).cwiseAbs().maxCoeff());
        }
        INFO("max |Kp - Kp_fd| = " << worst << ", max |Kp| = " << K.cwiseAbs().maxCoeff());
        CHECK(worst <= 1e-7 * K.cwiseAbs().maxCoeff());
        // the whole system (internal + penalty + pressure)
        SystemState s;
        prob_pat->assemble(u, test::RampPoint(*prob_pat, 0.8).at, true, s, 1);
        const MatrixXd Ks = MatrixXd(s.K);
        double worst_s = 0.0;
        for (Index j = 0; j < n; j += 3) {
            VectorXd up = u, um = u;
            up[j] += h;
            um[j] -= h;
            SystemState sp, sm;
            prob_pat->assemble(up, test::RampPoint(*prob_pat, 0.8).at, false, sp, 1);
            prob_pat->assemble(um, test::RampPoint(*prob_pat, 0.8).at, false, sm, 1);
            worst_s = std::max(worst_s, ((sp.R - sm.R) / (2 * h) - Ks.col(j)).cwiseAbs().maxCoeff());
        }
        INFO("system: max |K - K_fd| = " << worst_s << ", max |K| = " << Ks.cwiseAbs().maxCoeff());
        CHECK(worst_s <= 1e-6 * Ks.cwiseAbs().maxCoeff());
    }
}

TEST_CASE("pressure: Newton with a follower pressure converges quadratically through UMFPACK",
          "[mechanics][pressure]") {
    PressBlock b = make_pressure_block(4.0, false);  // compress the block along x
    NewtonOptions o;
    o.load_steps = 4;
    o.spacing = 0.5;
    const NewtonResult r = solve_newton(*test::problem_of(b, VectorXd(), {}, &b.pressure), o);
    REQUIRE(r.converged);
    CHECK(r.linear_backend.find("umfpack") != std::string::npos);
    for (int it : r.step_iterations) CHECK(it <= 8);
    // the right end moved against the pressure (towards x = 0)
    double ux = 0.0;
    for (Index I = 0; I < b.model.n_nodes(); ++I)
        if (b.nodes[3 * I] == 1.5) ux = std::min(ux, r.u[3 * I]);
    CHECK(ux < -0.01);
    NewtonOptions chol = o;
    chol.linear_solver = "cholmod";
    CHECK_THROWS_AS(solve_newton(*test::problem_of(b, VectorXd(), {}, &b.pressure), chol), InputError);
    CHECK_THROWS_WITH(solve_newton(*test::problem_of(b, VectorXd(), {}, &b.pressure), chol),
                      Catch::Contains("non-symmetric"));
}

TEST_CASE("pressure input: bad normals, weights and values are InputErrors", "[mechanics][pressure]") {
    PressBlock b = make_pressure_block(1.0, false);
    const Index nn = b.model.n_nodes();
    PressureLoad bad = b.pressure;
    bad.normals[0] = 2.0;
    CHECK_THROWS_WITH(validate(bad, nn), Catch::Contains("unit vector"));
    bad = b.pressure;
    bad.pressure[1] = std::nan("");
    CHECK_THROWS_WITH(validate(bad, nn), Catch::Contains("non-finite pressure"));
    bad = b.pressure;
    bad.weights[2] = -1.0;
    CHECK_THROWS_WITH(validate(bad, nn), Catch::Contains("area weight"));
    bad = b.pressure;
    bad.weights.pop_back();
    CHECK_THROWS_AS(validate(bad, nn), InputError);
}

TEST_CASE("line search: a dead load whose full Newton step inverts the block converges without cut-backs",
          "[mechanics][line_search]") {
    // Mooney-Rivlin C10 = C01 = 10, K = 400 (small-strain E ~ 116): a compressive dead traction
    // of 130 on the 1 x 1 face x = 1.5 makes the linear step u_x ~ -1.6, past the fixed face x = 0;
    // the equilibrium (u_x ~ -0.66) is reached by 16 full-Newton load steps.
    PressBlock b = make_pressure_block(0.0, false);
    b.materials = MaterialAssignment();
    b.materials.assign(1, make_material("mooney_rivlin", {{"C10", 10.0}, {"C01", 10.0}, {"K", 400.0}}));
    const Index n = 3 * b.model.n_nodes();
    VectorXd f_ext = VectorXd::Zero(n);
    const auto& s = b.pressure.shape;
    for (Index q = 0; q < b.pressure.n_points(); ++q)
        for (auto p = s.indptr[q]; p < s.indptr[q + 1]; ++p)
            f_ext[3 * s.indices[p]] -= 130.0 * s.values[4 * p] * b.pressure.weights[q];
    NewtonOptions o;
    o.load_steps = 1;
    o.spacing = 0.5;
    o.max_cutbacks = 0;
    o.line_search = "off";
    const NewtonResult plain = solve_newton(*test::problem_of(b, f_ext, {}), o);
    CHECK_FALSE(plain.converged);
    CHECK(plain.message.find("inverted") != std::string::npos);
    o.line_search = "safeguard";
    const NewtonResult ls = solve_newton(*test::problem_of(b, f_ext, {}), o);
    REQUIRE(ls.converged);
    CHECK(ls.cutbacks == 0);
    REQUIRE(!ls.history.empty());
    CHECK(ls.history.front().step_factor < 1.0);
    CHECK(ls.history.front().step_factor > 0.0);
    o.line_search = "slope";
    const NewtonResult sl = solve_newton(*test::problem_of(b, f_ext, {}), o);
    CHECK(sl.converged);
    CHECK(sl.cutbacks == 0);
    CHECK((sl.u - ls.u).cwiseAbs().maxCoeff() <= 1e-6 * ls.u.cwiseAbs().maxCoeff());
    o.line_search_max = -1;
    CHECK_THROWS_AS(solve_newton(*test::problem_of(b, f_ext, {}), o), InputError);
    o.line_search_max = 6;
    o.line_search = "wolfe";
    CHECK_THROWS_WITH(solve_newton(*test::problem_of(b, f_ext, {}), o), Catch::Contains("line_search must be"));
}
