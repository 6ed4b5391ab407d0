// excitation/cable_tree: SPEC.md §1.4 (TREE-1), §2.1 (NMJ-1 on endings), §2.2 (TREEGEN-1).
#include <catch2/catch.hpp>

#include <cmath>
#include <set>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/excitation/cable_tree.hpp"

using namespace myoscale;
using namespace myoscale::excitation;
using Catch::Matchers::Contains;

namespace {

const FhnParameters S1 = fhn_parameter_set("S1");

/// The §1.4 Y-tree: root (0,0,0) -> junction (5,0,0) -> two daughters of length 5.
NeuralTree y_tree() {
    RowMatrixXd p(4, 3);
    const double s = 5.0 / std::sqrt(2.0);
    p << 0, 0, 0, 5, 0, 0, 5 + s, s, 0, 5 + s, -s, 0;
    return make_tree(p, {{0, 1}, {1, 2}, {1, 3}}, 0, {}, {}, {});
}

Index nearest(const TreeGrid& g, double x, double y) {
    Index best = 0;
    double bd = INFINITY;
    for (Index i = 0; i < g.size(); ++i) {
        const double d = std::hypot(g.positions(i, 0) - x, g.positions(i, 1) - y);
        if (d < bd) {
            bd = d;
            best = i;
        }
    }
    return best;
}

}  // namespace

TEST_CASE("TREE-1: Y-tree arrival times and the silent Is = -10", "[cable_tree]") {
    const TreeGrid g = resample_tree(y_tree(), 0.1);
    REQUIRE(g.size() == 151);  // 3 x 50 intervals, junction shared
    REQUIRE(g.branches.size() == 3);
    TreeOptions o;
    const TreeResult r = solve_tree_fhn(S1, g, o);
    const Index mid = nearest(g, 2.5, 0.0), junction = nearest(g, 5.0, 0.0);
    CHECK(r.arrival[mid] == Approx(2.64).epsilon(0.02));
    CHECK(r.arrival[junction] == Approx(7.17).epsilon(0.02));
    REQUIRE(g.endings.size() == 2);
    CHECK(r.arrival[g.endings[0]] == Approx(12.60).epsilon(0.02));
    CHECK(r.arrival[g.endings[0]] == r.arrival[g.endings[1]]);
    o.stimulus_current = -10.0;
    const TreeResult q = solve_tree_fhn(S1, g, o);
    for (Index i = 0; i < g.size(); ++i) CHECK(std::isnan(q.arrival[i]));
    CHECK(q.nmj_time.empty());
}

TEST_CASE("NMJ-1 on tree endings: one event per ending and re-arm", "[cable_tree]") {
    const TreeGrid g = resample_tree(y_tree(), 0.1);
    TreeOptions o;
    o.t_end = 40.0;
    const TreeResult r = solve_tree_fhn(S1, g, o);
    REQUIRE(r.nmj_time.size() == 2);
    std::set<Index> ends(r.nmj_ending.begin(), r.nmj_ending.end());
    CHECK(ends.size() == 2);
    for (size_t k = 0; k < r.nmj_time.size(); ++k) CHECK(r.nmj_time[k] == r.arrival[g.endings[r.nmj_ending[k]]]);
}

TEST_CASE("Tree bounds: the junction bound and StabilityError naming it", "[cable_tree]") {
    const TreeGrid g = resample_tree(y_tree(), 0.1);
    const TreeBound b = tree_stability_bound(S1, g, 0.1, -2.0, 1.2);
    CHECK(b.cable_dt == Approx(2.0 / 403.0).epsilon(1e-12));
    CHECK(b.junction_dt == Approx(2.0 / 303.0).epsilon(1e-12));  // (1 + N_c) dt c1/(A dx) + 3 dt <= 2
    TreeOptions o;
    o.junction_area = 0.01;  // junction bound 2/3003 = 6.7e-4 < dt = 0.004 < cable bound 2/403
    CHECK_THROWS_WITH(solve_tree_fhn(S1, g, o), Contains("junction bound"));
    o.junction_area = 0.1;
    o.dt = 0.005;
    CHECK_THROWS_AS(solve_tree_fhn(S1, g, o), StabilityError);
}

TEST_CASE("Tree validation: cycles, disconnected parts, radii", "[cable_tree]") {
    RowMatrixXd p(4, 3);
    p << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
    CHECK_THROWS_WITH(make_tree(p, {{0, 1}, {1, 2}, {2, 0}}, 0, {}, {}, {}), Contains("cycle"));
    CHECK_THROWS_WITH(make_tree(p, {{0, 1}, {2, 3}}, 0, {}, {}, {}), Contains("node 2"));
    CHECK_THROWS_WITH(make_tree(p, {{0, 1}, {1, 2}, {2, 3}}, 0, {1.0, 0.0, 1.0}, {}, {}), Contains("node 2"));
}

TEST_CASE("PCG64 port: deterministic, choice2 distinct and in range", "[cable_tree]") {
    // Determinism and ranges here; bit-for-bit agreement with numpy is tested in
    // tests/python/test_treegen.py (numpy is the reference).
    Pcg64 r(0, 1, 0, 1, false, 0);
    const auto a = r.next64();
    Pcg64 q(0, 1, 0, 1, false, 0);
    CHECK(q.next64() == a);
    const auto c = r.choice2(10);
    CHECK(c[0] != c[1]);
    CHECK(c[0] >= 0);
    CHECK(c[1] < 10);
}

TEST_CASE("TREEGEN-1 (C++): tree property and every point served once", "[cable_tree]") {
    RowMatrixXd P(300, 3);
    Pcg64 src(0, 12345, 0, 777, false, 0);
    for (Index i = 0; i < P.rows(); ++i)
        for (int k = 0; k < 3; ++k) P(i, k) = 10.0 * src.next_double();
    GrowthOptions o;
    o.root = {5.0, 5.0, -1.0};
    o.direction = {0.0, 0.0, 1.0};
    Pcg64 rng(0, 42, 0, 99, false, 0);
    const NeuralTree t = grow_tree(P, o, rng);
    CHECK(static_cast<Index>(t.parent.size()) == t.size());
    std::vector<int> count(P.rows(), 0);
    for (auto s : t.served) ++count[s];
    for (int c : count) CHECK(c == 1);
    Pcg64 rng2(0, 42, 0, 99, false, 0);
    const NeuralTree u = grow_tree(P, o, rng2);
    CHECK(u.points == t.points);
}

TEST_CASE("Root stimulus train: one NMJ event per pulse and ending; {0} equals the single pulse", "[cable_tree]") {
    const TreeGrid g = resample_tree(y_tree(), 0.1);
    TreeOptions o;
    o.t_end = 120.0;
    const TreeResult single = solve_tree_fhn(S1, g, o);
    o.stimulus_onsets = {0.0};
    const TreeResult same = solve_tree_fhn(S1, g, o);
    REQUIRE(same.nmj_time == single.nmj_time);
    CHECK((same.v_final.array() == single.v_final.array()).all());
    CHECK(same.n_stimuli == 1);
    o.stimulus_onsets = {0.0, 50.0};  // 50 S1 units = the 5 ms interval of §11 in the tree clock
    const TreeResult two = solve_tree_fhn(S1, g, o);
    CHECK(two.n_stimuli == 2);
    REQUIRE(two.nmj_time.size() == 4);  // both endings fire after each pulse
    CHECK(two.nmj_time[0] == single.nmj_time[0]);
    // The second wave starts 50 later from a recovered tree: its delay is within 5 % of the first one's.
    CHECK(two.nmj_time[2] - 50.0 == Approx(two.nmj_time[0]).epsilon(0.05));
    for (double t : {-1.0, 120.0, static_cast<double>(NAN)}) {
        o.stimulus_onsets = {t};
        CHECK_THROWS_AS(solve_tree_fhn(S1, g, o), InputError);
    }
    o.stimulus_onsets = {10.0, 5.0};
    CHECK_THROWS_WITH(solve_tree_fhn(S1, g, o), Contains("strictly increasing"));
}
