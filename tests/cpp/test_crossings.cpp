// core/crossings: SPEC.md §2.1 (NMJ-1) and the §0 arrival conventions.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "myoscale/core/crossings.hpp"
#include "myoscale/core/errors.hpp"

using namespace myoscale;

namespace {
std::vector<double> range(int n, double ds) {
    std::vector<double> s(n);
    for (int k = 0; k < n; ++k) s[k] = k * ds;
    return s;
}
}  // namespace

TEST_CASE("NMJ_1: one event per downward crossing, at the end of the crossing step", "[crossings][NMJ-1]") {
    const std::vector<double> s = range(6, 1.0);
    const std::vector<double> y = {1.2, 0.5, -1.0, -2.0, 1.0, -0.5};
    CrossingOptions o;  // level 0, down, no interpolation, re-arm at the level
    const auto ev = detect_crossings(s.data(), y.data(), 6, o);
    REQUIRE(ev.size() == 2);
    CHECK(ev[0] == 2.0);
    CHECK(ev[1] == 5.0);
}

TEST_CASE("NMJ_1: the crossing rule is y_prev > level >= y", "[crossings][NMJ-1]") {
    const std::vector<double> s = range(3, 1.0);
    const std::vector<double> y = {1.0, 0.0, -1.0};  // touches the level exactly at s = 1
    CrossingOptions o;
    const auto ev = detect_crossings(s.data(), y.data(), 3, o);
    REQUIRE(ev.size() == 1);
    CHECK(ev[0] == 1.0);
}

TEST_CASE("NMJ_1: a signal chattering around the threshold below the re-arm level gives one event",
          "[crossings][NMJ-1]") {
    const std::vector<double> s = range(9, 0.1);
    const std::vector<double> y = {1.2, -0.1, 0.2, -0.2, 0.3, -0.3, 0.4, -0.5, -1.0};
    CrossingOptions o;
    o.has_rearm_level = true;
    o.rearm_level = 0.5;
    CHECK(detect_crossings(s.data(), y.data(), 9, o).size() == 1);
    o.has_rearm_level = false;  // without the re-arm level every crossing counts
    CHECK(detect_crossings(s.data(), y.data(), 9, o).size() == 4);
}

TEST_CASE("NMJ_1: the refractory time is respected", "[crossings][NMJ-1]") {
    const std::vector<double> s = range(7, 1.0);
    const std::vector<double> y = {1, -1, 1, -1, 1, 1, -1};  // crossings at 1, 3, 6
    CrossingOptions o;
    o.refractory = 2.5;  // the crossing at 3 comes 2 after the one at 1
    const auto ev = detect_crossings(s.data(), y.data(), 7, o);
    REQUIRE(ev.size() == 2);
    CHECK(ev[0] == 1.0);
    CHECK(ev[1] == 6.0);
}

TEST_CASE("upward interpolated crossings (HH arrival, FHN front position)", "[crossings]") {
    const std::vector<double> s = {0.0, 0.5, 1.0};
    const std::vector<double> y = {0.0, 40.0, 80.0};
    CrossingOptions o;
    o.level = 50.0;
    o.direction = CrossingDirection::Up;
    o.interpolate = true;
    const auto ev = detect_crossings(s.data(), y.data(), 3, o);
    REQUIRE(ev.size() == 1);
    CHECK(ev[0] == Approx(0.5 + 0.5 * 10.0 / 40.0).epsilon(1e-15));
}

TEST_CASE("column detection equals per-signal detection", "[crossings]") {
    const int n = 50, m = 3;
    std::vector<double> s = range(n, 0.1), y(n * m);
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < m; ++j) y[k * m + j] = std::cos((j + 1) * s[k]);
    CrossingOptions o;
    const auto r = detect_crossings_columns(s.data(), y.data(), n, m, o);
    for (int j = 0; j < m; ++j) {
        std::vector<double> col(n);
        for (int k = 0; k < n; ++k) col[k] = y[k * m + j];
        const auto ev = detect_crossings(s.data(), col.data(), n, o);
        REQUIRE(static_cast<size_t>(r.indptr[j + 1] - r.indptr[j]) == ev.size());
        for (size_t e = 0; e < ev.size(); ++e) CHECK(r.values[r.indptr[j] + e] == ev[e]);
    }
}

TEST_CASE("bad crossing options and coordinates are refused", "[crossings][errors]") {
    CrossingOptions o;
    o.has_rearm_level = true;
    o.rearm_level = -0.5;  // below the threshold for downward detection: could never re-arm
    CHECK_THROWS_AS(validate(o), InputError);
    o.rearm_level = 0.5;
    o.refractory = -1.0;
    CHECK_THROWS_AS(validate(o), InputError);
    CrossingOptions ok;
    const std::vector<double> s = {0.0, 0.0};
    const std::vector<double> y = {1.0, -1.0};
    CHECK_THROWS_AS(detect_crossings(s.data(), y.data(), 2, ok), InputError);
}
