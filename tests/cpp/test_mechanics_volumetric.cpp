// The volumetric treatment of SCNI sub-cells (mechanics/volumetric.hpp, issue 16): consistent
// symmetric tangent (central differences of the residual), positive definite SPD Newton matrix,
// no change with one cell per node, and the refusal of laws without a volumetric split.
// The block's 36 cells are used as sub-cells of 18 "nodes" (cells 2m, 2m + 1 -> node m): the
// term only sees rows, volumes and the cell -> node map, so any grouping tests its algebra.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include "mechanics_problem.hpp"
#include "scni_block.hpp"

#include "myoscale/core/errors.hpp"
#include "myoscale/mechanics/materials/registry.hpp"
#include "myoscale/mechanics/volumetric.hpp"

using namespace myoscale;
using namespace myoscale::mechanics;

namespace {
struct Setup {
    test::ScniBlock sb = test::make_scni_block();
    MaterialAssignment materials;
    std::unique_ptr<MechanicsProblem> problem;
    std::vector<std::int64_t> pairs;
    explicit Setup(const std::string& law = "mooney_rivlin") {
        sb.model.labels.assign(sb.n(), 0);
        if (law == "mooney_rivlin")
            materials.assign(0, make_material("mooney_rivlin", {{"C10", 10.0}, {"C01", 10.0}, {"K", 1e3}}));
        else
            materials.assign(0, make_material("neo_hookean", {{"mu", 1.0}, {"lambda", 1e3}}));
        problem = std::make_unique<MechanicsProblem>(sb.model, materials);
        for (Index L = 0; L < sb.n(); ++L) pairs.push_back(L / 2);
    }
    void add_springs(double k) {
        const Index n = sb.n();
        problem->add_term(std::make_shared<SpringTerm>(sb.rk->evaluate(sb.nodes.data(), n, false, 1), sb.nodes,
                                                       std::vector<double>(3 * n, k)));
    }
    void add_volumetric(const std::vector<std::int64_t>& cell_node) {
        problem->add_term(std::make_shared<VolumetricTerm>(problem->model(), problem->materials(), cell_node));
    }
};

VectorXd random_state(Index n, double amplitude, unsigned seed) {
    std::srand(seed);
    return amplitude * VectorXd::Random(3 * n);
}
}  // namespace

TEST_CASE("volumetric term: the tangent is the derivative of the residual and symmetric", "[volumetric]") {
    Setup s;
    s.add_volumetric(s.pairs);
    const VectorXd u = random_state(s.sb.n(), 0.05, 7);
    SystemState st;
    s.problem->assemble(u, LoadPoint{}, true, st, 1);
    const Eigen::MatrixXd K(st.K);
    const double h = 1e-6;
    double worst = 0.0;
    for (Index j = 0; j < u.size(); ++j) {
        VectorXd up = u, um = u;
        up[j] += h;
        um[j] -= h;
        SystemState sp, sm;
        s.problem->assemble(up, LoadPoint{}, false, sp, 1);
        s.problem->assemble(um, LoadPoint{}, false, sm, 1);
        worst = std::max(worst, ((sp.R - sm.R) / (2 * h) - K.col(j)).cwiseAbs().maxCoeff());
    }
    const double kmax = K.cwiseAbs().maxCoeff();
    CHECK(worst <= 1e-6 * kmax);
    CHECK((K - K.transpose()).cwiseAbs().maxCoeff() <= 1e-13 * kmax);
    // and the term changes K (it is not zero with two cells per node)
    Setup plain;
    SystemState s0;
    plain.problem->assemble(u, LoadPoint{}, true, s0, 1);
    CHECK((K - Eigen::MatrixXd(s0.K)).cwiseAbs().maxCoeff() > 1e-3 * kmax);
}

TEST_CASE("volumetric term: the SPD Newton matrix is positive definite where K is not", "[volumetric]") {
    Setup s;
    s.add_volumetric(s.pairs);
    s.add_springs(1.0);
    VectorXd u = random_state(s.sb.n(), 0.03, 3);
    for (Index I = 0; I < s.sb.n(); ++I) u[3 * I] += -0.3 * s.sb.nodes[3 * I] + 0.2 * s.sb.nodes[3 * I + 2];
    SystemState st;
    st.projected = true;
    s.problem->assemble(u, LoadPoint{}, true, st, 1);
    const Eigen::MatrixXd K(st.K), Kp(st.K_spd);
    const Eigen::MatrixXd Ks = 0.5 * (K + K.transpose());
    CHECK(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Ks).eigenvalues().minCoeff() < 0.0);
    CHECK(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Kp).eigenvalues().minCoeff() > 0.0);
    CHECK((Kp - Kp.transpose()).cwiseAbs().maxCoeff() <= 1e-12 * Kp.cwiseAbs().maxCoeff());
}

TEST_CASE("volumetric term: one cell per node changes nothing (to round-off)", "[volumetric]") {
    Setup plain, s;
    std::vector<std::int64_t> identity;
    for (Index L = 0; L < s.sb.n(); ++L) identity.push_back(L);
    s.add_volumetric(identity);
    const VectorXd u = random_state(s.sb.n(), 0.05, 11);
    SystemState a, b;
    plain.problem->assemble(u, LoadPoint{}, true, a, 1);
    s.problem->assemble(u, LoadPoint{}, true, b, 1);
    CHECK((a.R - b.R).cwiseAbs().maxCoeff() <= 1e-12 * a.R.cwiseAbs().maxCoeff());
    const Eigen::MatrixXd Ka(a.K), Kb(b.K);
    CHECK((Ka - Kb).cwiseAbs().maxCoeff() <= 1e-12 * Ka.cwiseAbs().maxCoeff());
}

TEST_CASE("volumetric term: laws without a volumetric split are refused, naming the ones with it", "[volumetric]") {
    Setup s("neo_hookean");
    REQUIRE_THROWS_AS(s.add_volumetric(s.pairs), InputError);
    try {
        s.add_volumetric(s.pairs);
    } catch (const InputError& e) {
        const std::string m = e.what();
        CHECK(m.find("neo_hookean") != std::string::npos);
        CHECK(m.find("mooney_rivlin") != std::string::npos);
        CHECK(m.find("blemker_muscle") != std::string::npos);
    }
}
