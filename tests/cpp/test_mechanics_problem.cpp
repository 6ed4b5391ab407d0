// The mechanics problem as terms (mechanics/problem.hpp) and quasi-static sequences
// (sequence.hpp): a new term needs no change in Newton (springs to ground against their
// analytic stiffness), a term writing outside its declared sparsity is caught and
// named, the activation is a settable field, and a resumed sequence equals the
// uninterrupted one bit for bit.
#include <catch2/catch.hpp>

#include "mechanics_problem.hpp"
#include "scni_block.hpp"

#include "myoscale/core/errors.hpp"
#include "myoscale/mechanics/materials/registry.hpp"
#include "myoscale/mechanics/sequence.hpp"

using namespace myoscale;
using namespace myoscale::mechanics;
using namespace myoscale::meshfree;

namespace {
struct Base {
    test::ScniBlock sb;
    MaterialAssignment materials;
};

Base make_base(const std::string& set = "rubber_5_3") {
    Base b{test::make_scni_block(), {}};
    b.sb.model.labels.assign(b.sb.n(), 0);
    b.materials.assign(0, make_named_material(set));
    return b;
}

/// Springs of stiffness k (all components) at every node.
std::shared_ptr<SpringTerm> springs_at_nodes(const Base& b, double k) {
    const Index n = b.sb.n();
    return std::make_shared<SpringTerm>(b.sb.rk->evaluate(b.sb.nodes.data(), n, false, 1), b.sb.nodes,
                                        std::vector<double>(3 * n, k));
}

/// A term that writes K entries it never declared (coupling() is empty).
struct UndeclaredTerm final : Term {
    std::string describe() const override { return "undeclared test term"; }
    void validate(Index) const override {}
    void add(const VectorXd&, const LoadPoint&, const TangentPattern& pattern, bool tangent, SystemState& s,
             int) const override {
        if (tangent) s.K.valuePtr()[pattern.offset(0, 0, pattern.n_nodes() - 1, 0)] += 1.0;
    }
    void fingerprint(std::uint64_t&) const override {}
};
}  // namespace

TEST_CASE("mechanics terms: springs to ground hold a free body; point forces at the springs translate it by f / k",
          "[mechanics][problem]") {
    Base b = make_base();
    const Index n = b.sb.n();
    const double k = 50.0, fx = 0.3;  // N/cm per node, N per node
    MechanicsProblem p(b.sb.model, b.materials);
    p.add_term(springs_at_nodes(b, k));
    // a point force fx at each spring point x_B: f_I = fx sum_B Psi_I(x_B)
    const CsrRows psi = b.sb.rk->evaluate(b.sb.nodes.data(), n, false, 1);
    VectorXd f = VectorXd::Zero(3 * n);
    for (Index B = 0; B < n; ++B)
        for (auto q = psi.indptr[B]; q < psi.indptr[B + 1]; ++q) f[3 * psi.indices[q]] += fx * psi.values[q];
    p.add_term(std::make_shared<DeadLoadTerm>(f));
    NewtonOptions o;
    o.load_steps = 1;
    o.spacing = 0.5;
    const NewtonResult r = solve_newton(p, o);
    REQUIRE(r.converged);
    // RK reproduces constants (sum_I Psi_I = 1): a uniform translation d has no strain, and
    // every spring carries its point force: k d = fx -> d = fx / k at every node (exact).
    for (Index I = 0; I < n; ++I) {
        CHECK(r.u[3 * I] == Approx(fx / k).epsilon(1e-9));
        CHECK(std::abs(r.u[3 * I + 1]) <= 1e-12);
        CHECK(std::abs(r.u[3 * I + 2]) <= 1e-12);
    }
}

TEST_CASE("mechanics terms: the spring tangent is k Psi Psi^T (analytic) added to the material tangent",
          "[mechanics][problem]") {
    Base b = make_base();
    const Index n = b.sb.n();
    const double k = 7.0;
    MechanicsProblem plain(b.sb.model, b.materials), sprung(b.sb.model, b.materials);
    auto spr = springs_at_nodes(b, k);
    sprung.add_term(spr);
    plain.add_term(std::make_shared<SpringTerm>(b.sb.rk->evaluate(b.sb.nodes.data(), n, false, 1), b.sb.nodes,
                                                std::vector<double>(3 * n, 0.0)));  // same pattern, k = 0
    VectorXd u = VectorXd::LinSpaced(3 * n, -0.01, 0.02);
    SystemState s0, s1;
    plain.assemble(u, LoadPoint{}, true, s0);
    sprung.assemble(u, LoadPoint{}, true, s1);
    const CsrRows psi = b.sb.rk->evaluate(b.sb.nodes.data(), n, false, 1);
    MatrixXd P = MatrixXd::Zero(n, n);  // P(B, I) = Psi_I(x_B)
    for (Index B = 0; B < n; ++B)
        for (auto q = psi.indptr[B]; q < psi.indptr[B + 1]; ++q) P(B, psi.indices[q]) = psi.values[q];
    const MatrixXd Kspring = k * P.transpose() * P;
    const MatrixXd dK = MatrixXd(s1.K) - MatrixXd(s0.K);
    double worst = 0.0;
    for (Index I = 0; I < n; ++I)
        for (Index J = 0; J < n; ++J)
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j)
                    worst = std::max(worst, std::abs(dK(3 * I + i, 3 * J + j) - (i == j ? Kspring(I, J) : 0.0)));
    CHECK(worst <= 1e-12 * Kspring.cwiseAbs().maxCoeff());
    // and R: k Psi^T (Psi u) per component
    const VectorXd dR = s1.R - s0.R;
    for (int i = 0; i < 3; ++i) {
        VectorXd ui(n), dRi(n);
        for (Index I = 0; I < n; ++I) { ui[I] = u[3 * I + i]; dRi[I] = dR[3 * I + i]; }
        CHECK((dRi - Kspring * ui).cwiseAbs().maxCoeff() <= 1e-12 * (Kspring * ui).cwiseAbs().maxCoeff());
    }
}

TEST_CASE("mechanics terms: a term writing outside its declared sparsity is an Error naming it",
          "[mechanics][problem]") {
    Base b = make_base();
    MechanicsProblem p(b.sb.model, b.materials);
    p.add_term(std::make_shared<UndeclaredTerm>());
    SystemState s;
    const VectorXd u = VectorXd::Zero(3 * p.n_nodes());
    // node 0 and the last node share no cell of this block: the entry is outside the pattern
    CHECK_THROWS_AS(p.assemble(u, LoadPoint{}, true, s), Error);
    CHECK_THROWS_WITH(p.assemble(u, LoadPoint{}, true, s),
                      Catch::Contains("undeclared test term") && Catch::Contains("outside the sparsity it declared"));
    CHECK_NOTHROW(p.assemble(u, LoadPoint{}, false, s));  // no tangent, no write
}

TEST_CASE("mechanics sequence: warm starts match independent solves; a resumed run is bit-identical",
          "[mechanics][problem][sequence]") {
    Base b = make_base("blemker_muscle");  // fibre law with activation
    b.sb.model.fibres.assign(3 * b.sb.n(), 0.0);
    for (Index I = 0; I < b.sb.n(); ++I) b.sb.model.fibres[3 * I] = 1.0;
    const Index n = b.sb.n();
    auto build = [&]() {
        auto p = std::make_unique<MechanicsProblem>(b.sb.model, b.materials);
        // clamp x = 0, roller-free elsewhere: a contracting block
        PenaltyBoundary bc;
        for (Index I = 0; I < n; ++I)
            if (b.sb.nodes[3 * I] == 0.0) {
                bc.points.insert(bc.points.end(), b.sb.nodes.begin() + 3 * I, b.sb.nodes.begin() + 3 * I + 3);
                bc.areas.push_back(0.25);
                bc.mask.insert(bc.mask.end(), {1, 1, 1});
                bc.g.insert(bc.g.end(), {0.0, 0.0, 0.0});
            }
        bc.psi = b.sb.rk->evaluate(bc.points.data(), static_cast<Index>(bc.areas.size()), false, 1);
        bc.beta = 1e3;
        std::vector<std::int64_t> all(bc.areas.size());
        for (std::size_t B = 0; B < all.size(); ++B) all[B] = static_cast<std::int64_t>(B);
        p->add_term(std::make_shared<PenaltyTerm>(bc, std::vector<std::string>{"clamp"},
                                                  std::vector<std::vector<std::int64_t>>{all}));
        return p;
    };
    const std::vector<double> times = {1.0, 2.0, 3.0, 4.0};
    const std::vector<double> level = {0.05, 0.1, 0.08, 0.02};
    ActivationFn act = [&](Index k, double) { return std::vector<double>(n, level[k]); };
    auto p = build();
    SequenceOptions so;
    so.times = times;
    so.newton.spacing = 0.5;
    so.store.assign(times.size(), 1);
    const SequenceResult full = solve_sequence(*p, act, so);
    REQUIRE(full.completed);
    REQUIRE(full.states.size() == times.size());
    // each output time against a plain solve of a fresh problem at that activation
    for (std::size_t k = 0; k < times.size(); ++k) {
        auto q = build();
        q->set_activation(std::vector<double>(n, level[k]));
        NewtonOptions o;
        o.load_steps = 2;
        o.spacing = 0.5;
        const NewtonResult r = solve_newton(*q, o);
        REQUIRE(r.converged);
        CHECK((r.u - full.states[k]).cwiseAbs().maxCoeff() <= 1e-6 * r.u.cwiseAbs().maxCoeff());
    }
    // stop after two output times, resume from the checkpoint: the same bits
    SequenceOptions part = so;
    part.progress = [](long done, long) { return done < 2; };
    const SequenceResult first = solve_sequence(*p, act, part);
    CHECK_FALSE(first.completed);
    REQUIRE(first.checkpoint.next == 2);
    auto fresh = build();
    const SequenceResult rest = solve_sequence(*fresh, act, so, VectorXd(), {}, &first.checkpoint);
    REQUIRE(rest.completed);
    REQUIRE(rest.states.size() == 2);
    for (std::size_t k = 0; k < 2; ++k) CHECK(rest.states[k] == full.states[2 + k]);
    CHECK(std::vector<double>(full.reactions.begin() + 6, full.reactions.end()) == rest.reactions);
    // a checkpoint from another problem is refused
    MechanicsProblem other(b.sb.model, b.materials);
    other.add_term(springs_at_nodes(b, 1.0));
    CHECK_THROWS_WITH(solve_sequence(other, act, so, VectorXd(), {}, &first.checkpoint),
                      Catch::Contains("another problem"));
    // output times must increase
    SequenceOptions bad = so;
    bad.times = {1.0, 1.0, 2.0, 3.0};
    CHECK_THROWS_WITH(solve_sequence(*p, act, bad), Catch::Contains("must increase"));
}
