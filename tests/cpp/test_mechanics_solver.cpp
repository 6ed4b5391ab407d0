// Total-Lagrangian SCNI assembly, penalty BCs and Newton (SPEC.md §8): the
// tangent is the derivative of the residual (central differences), the
// rigid-body-mode check, and the Newton failure path.
#include <catch2/catch.hpp>

#include "mechanics_problem.hpp"
#include "scni_block.hpp"

#include <cmath>
#include <random>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/mechanics/materials/registry.hpp"
#include "myoscale/mechanics/newton.hpp"
#include "myoscale/meshfree/scni.hpp"
#include "myoscale/meshfree/shape_functions.hpp"

using namespace myoscale;
using namespace myoscale::mechanics;
using namespace myoscale::meshfree;

namespace {
struct Block {
    std::vector<double> nodes;
    ScniModel model;
    PenaltyBoundary bc;
    MaterialAssignment materials;
};

// 4 x 3 x 3 nodes, spacing 0.5, d = 1.5; boundary points: nodes on x = 0 with
// `mask0`, nodes on x = 1.5 with u_x = g (full load) and area 0.25 each.
Block make_block(const std::string& set, std::array<std::uint8_t, 3> mask0, double g_right) {
    Block b;
    test::ScniBlock sb = test::make_scni_block();
    const Index n = sb.n();
    const ReproducingKernel& rk = *sb.rk;
    b.nodes = sb.nodes;
    b.model = std::move(sb.model);
    b.model.labels.assign(n, 7);
    b.materials.assign(7, make_named_material(set));
    std::vector<double> pts;
    for (Index I = 0; I < n; ++I) {
        const double x = b.nodes[3 * I];
        if (x == 0.0 || x == 1.5) {
            pts.insert(pts.end(), b.nodes.begin() + 3 * I, b.nodes.begin() + 3 * I + 3);
            b.bc.areas.push_back(0.25);
            if (x == 0.0) {
                b.bc.mask.insert(b.bc.mask.end(), mask0.begin(), mask0.end());
                b.bc.g.insert(b.bc.g.end(), {0.0, 0.0, 0.0});
            } else {
                b.bc.mask.insert(b.bc.mask.end(), {1, 0, 0});
                b.bc.g.insert(b.bc.g.end(), {g_right, 0.0, 0.0});
            }
        }
    }
    b.bc.points = pts;
    b.bc.psi = rk.evaluate(pts.data(), static_cast<Index>(pts.size() / 3), false, 1);
    b.bc.beta = 1e3;
    return b;
}
}  // namespace

TEST_CASE("mechanics assembly: the tangent is the derivative of the residual (central differences)",
          "[mechanics][solver]") {
    for (const std::string set : {"rubber_5_3", "mooney_rivlin_beam"}) {
        Block b = make_block(set, {1, 1, 1}, 0.3);
        const Index n = 3 * b.model.n_nodes();
        std::mt19937 gen(3);
        std::uniform_real_distribution<double> U(-0.05, 0.05);
        VectorXd u(n);
        for (Index i = 0; i < n; ++i) u[i] = U(gen);
        const VectorXd f_ext = VectorXd::Zero(n);
        const auto prob_pat = test::problem_of(b);
        SystemState s;
        prob_pat->assemble(u, test::RampPoint(*prob_pat, 0.7).at, true, s, 1);
        const MatrixXd K = MatrixXd(s.K);
        CHECK((K - K.transpose()).cwiseAbs().maxCoeff() <= 1e-10 * K.cwiseAbs().maxCoeff());
        const double h = 1e-6;
        double worst = 0.0;
        for (Index j = 0; j < n; j += 5) {
            VectorXd up = u, um = u;
            up[j] += h;
            um[j] -= h;
            SystemState sp, sm;
            prob_pat->assemble(up, test::RampPoint(*prob_pat, 0.7).at, false, sp, 1);
            prob_pat->assemble(um, test::RampPoint(*prob_pat, 0.7).at, false, sm, 1);
            const VectorXd col = (sp.R - sm.R) / (2 * h);
            worst = std::max(worst, (col - K.col(j)).cwiseAbs().maxCoeff());
        }
        INFO(set << ": max |K - K_fd| = " << worst << ", max |K| = " << K.cwiseAbs().maxCoeff());
        CHECK(worst <= 1e-6 * K.cwiseAbs().maxCoeff());
    }
}

TEST_CASE("mechanics assembly: zero internal force at u = 0 and sum_I R_I = 0 for any u (equilibrium of SCNI)",
          "[mechanics][solver]") {
    Block b = make_block("rubber_5_3", {1, 1, 1}, 0.3);
    const Index n = 3 * b.model.n_nodes();
    TangentPattern pat(b.model.n_nodes(), {&b.model.gradients});
    VectorXd R = VectorXd::Zero(n);
    assemble_internal(b.model, b.materials, VectorXd::Zero(n), 0.0, pat, R, nullptr, 1);
    CHECK(R.cwiseAbs().maxCoeff() <= 1e-12);
    VectorXd u = VectorXd::Zero(n);
    for (Index I = 0; I < b.model.n_nodes(); ++I) u[3 * I] = 0.1 * b.nodes[3 * I + 1] * b.nodes[3 * I + 1];
    R.setZero();
    assemble_internal(b.model, b.materials, u, 0.0, pat, R, nullptr, 1);
    Vec3 sum = Vec3::Zero();
    for (Index I = 0; I < b.model.n_nodes(); ++I) sum += R.segment<3>(3 * I);
    CHECK(sum.cwiseAbs().maxCoeff() <= 1e-12 * R.cwiseAbs().maxCoeff() * b.model.n_nodes());
}

TEST_CASE("mechanics penalty: free rigid-body modes are named before factorizing", "[mechanics][solver]") {
    Block b = make_block("rubber_5_3", {1, 0, 0}, 0.3);  // x-rollers only: y, z translations and x rotation free
    CHECK_THROWS_AS(check_rigid_body_modes(b.bc), SolverError);
    CHECK_THROWS_WITH(check_rigid_body_modes(b.bc), Catch::Contains("translation in y") &&
                                                        Catch::Contains("rigid-body modes free"));
    Block ok = make_block("rubber_5_3", {1, 1, 1}, 0.3);
    CHECK_NOTHROW(check_rigid_body_modes(ok.bc));
    NewtonOptions o;
    o.load_steps = 2;
    CHECK_THROWS_AS(solve_newton(*test::problem_of(b, VectorXd(), {}), o), SolverError);
}

TEST_CASE("mechanics Newton: uniaxial pull converges; reaction equals the internal force", "[mechanics][solver]") {
    Block b = make_block("rubber_5_3", {1, 1, 1}, 0.3);
    NewtonOptions o;
    o.load_steps = 4;
    o.spacing = 0.5;
    std::vector<std::int64_t> left, right;
    for (Index B = 0; B < b.bc.n_points(); ++B) (b.bc.points[3 * B] == 0.0 ? left : right).push_back(B);
    const NewtonResult r = solve_newton(*test::problem_of(b, VectorXd(), {left, right}), o);
    REQUIRE(r.converged);
    CHECK(r.step_loads.size() == 4);
    CHECK(r.load == 1.0);
    // global equilibrium: the two reactions balance
    const double rl = r.reactions[r.reactions.size() - 6], rr = r.reactions[r.reactions.size() - 3];
    CHECK(rr > 0.0);
    CHECK(std::abs(rl + rr) <= 1e-6 * rr);
    for (int it : r.step_iterations) CHECK(it <= 8);  // quadratic convergence: few iterations per step
}

TEST_CASE("mechanics Newton: an inverting load fails with the last converged state and the history",
          "[mechanics][solver]") {
    Block b = make_block("rubber_5_3", {1, 1, 1}, -1.6);  // push the right end past the left one
    NewtonOptions o;
    o.load_steps = 2;
    o.spacing = 0.5;
    o.max_cutbacks = 2;
    const NewtonResult r = solve_newton(*test::problem_of(b, VectorXd(), {}), o);
    CHECK_FALSE(r.converged);
    CHECK(r.message.find("Newton failed") != std::string::npos);
    CHECK(r.cutbacks >= 2);
    CHECK(r.load < 1.0);
    CHECK(!r.history.empty());
    CHECK(r.u.allFinite());
}

TEST_CASE("mechanics input: unknown material labels and bad boundary data are InputErrors", "[mechanics][solver]") {
    Block b = make_block("rubber_5_3", {1, 1, 1}, 0.3);
    b.model.labels[5] = 99;
    CHECK_THROWS_AS(validate(b.model, b.materials), InputError);
    // the integration cell (here node 5, one-point SCNI) is named as the materials' point 5
    CHECK_THROWS_WITH(validate(b.model, b.materials), Catch::Contains("label 99") && Catch::Contains("point 5"));
    Block c = make_block("rubber_5_3", {1, 1, 1}, 0.3);
    c.bc.beta = -1.0;
    CHECK_THROWS_WITH(validate(c.bc, c.model.n_nodes()), Catch::Contains("beta"));
    c.bc.beta = 1.0;
    c.bc.areas.pop_back();
    CHECK_THROWS_WITH(validate(c.bc, c.model.n_nodes()), Catch::Contains("areas"));
    NewtonOptions o;
    o.load_steps = 0;
    CHECK_THROWS_AS(solve_newton(*test::problem_of(b, VectorXd(), {}), o), InputError);
}

TEST_CASE("mechanics overflow: a huge state is a NumericalError naming the cell, not an inversion",
          "[mechanics][solver]") {
    Block b = make_block("rubber_5_3", {1, 1, 1}, 0.3);
    const auto prob_pattern = test::problem_of(b);
    VectorXd u = VectorXd::LinSpaced(3 * b.model.n_nodes(), 0.0, 1.0) * 1e200;
    SystemState s;
    CHECK_THROWS_AS(prob_pattern->assemble(u, test::RampPoint(*prob_pattern, 1.0).at, true, s, 0), NumericalError);
    CHECK_THROWS_WITH(prob_pattern->assemble(u, test::RampPoint(*prob_pattern, 1.0).at, true, s, 0),
                      Catch::Contains("cell") && Catch::Contains("overflow"));
    // a huge dead load: Newton fails on the overflow and raises it
    NewtonOptions o;
    o.load_steps = 1;
    o.spacing = 0.5;
    o.max_cutbacks = 1;
    VectorXd f = VectorXd::Constant(3 * b.model.n_nodes(), 1e300);
    CHECK_THROWS_AS(solve_newton(*test::problem_of(b, f, {}), o), NumericalError);
}

TEST_CASE("mechanics interrupt: a pending interrupt returns the last converged state flagged",
          "[mechanics][solver]") {
    Block b = make_block("rubber_5_3", {1, 1, 1}, 0.3);
    NewtonOptions o;
    o.load_steps = 4;
    o.spacing = 0.5;
    request_interrupt();
    const NewtonResult r = solve_newton(*test::problem_of(b, VectorXd(), {}), o);
    CHECK(r.interrupted);
    CHECK_FALSE(r.converged);
    CHECK(r.load == 0.0);
    CHECK_FALSE(interrupt_requested());  // cleared for the next call
}
