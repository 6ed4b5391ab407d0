// chemistry/motor_units: SPEC.md §4 (MU-1) and Fuglevand et al. 1993 recruitment.
#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>
#include <vector>

#include "myoscale/chemistry/motor_units.hpp"
#include "myoscale/core/errors.hpp"

using namespace myoscale;
using namespace myoscale::chemistry;
using Catch::Matchers::Contains;

TEST_CASE("MU_1: a = 10, n = 120, R = 100 gives y_n = 1000, y_t = 26090.31", "[motor_units][MU-1]") {
    const auto y = motor_unit_fibre_counts(10.0, 120, 100.0, MuExponentConvention::NMinus1);
    REQUIRE(y.size() == 120);
    CHECK(y.front() == Approx(10.0).epsilon(1e-12));
    CHECK(y.back() == Approx(1000.0).epsilon(1e-6));
    CHECK(std::accumulate(y.begin(), y.end(), 0.0) == Approx(26090.31).epsilon(1e-6));
}

TEST_CASE("MU_1: the printed 'n' convention gives y_n = 962.35, y_t = 25305.26", "[motor_units][MU-1]") {
    const auto y = motor_unit_fibre_counts(10.0, 120, 100.0, MuExponentConvention::N);
    CHECK(y.back() == Approx(962.35).epsilon(1e-6));
    CHECK(std::accumulate(y.begin(), y.end(), 0.0) == Approx(25305.26).epsilon(1e-6));
}

TEST_CASE("recruitment thresholds and peak rates (Fuglevand 1993)", "[motor_units]") {
    const RecruitmentParameters p;
    const auto rte = recruitment_thresholds(120, p.recruitment_range);
    CHECK(rte.front() == Approx(std::exp(std::log(30.0) / 120.0)));
    CHECK(rte.back() == Approx(30.0));
    CHECK(peak_firing_rate(rte.front(), rte.back(), p) == Approx(34.657).margin(1e-3));
    CHECK(peak_firing_rate(rte.back(), rte.back(), p) == Approx(25.0));
    CHECK(firing_rate(rte[10] - 1e-9, rte[10], rte.back(), p) == 0.0);
    CHECK(firing_rate(rte[10], rte[10], rte.back(), p) == Approx(8.0));
    CHECK(firing_rate(rte[10] + 2.5, rte[10], rte.back(), p) == Approx(10.5));
    CHECK(firing_rate(1e3, rte[10], rte.back(), p) == Approx(peak_firing_rate(rte[10], rte.back(), p)));
}

TEST_CASE("deterministic trains: spike count for a constant drive follows the rate law", "[motor_units]") {
    const RecruitmentParameters p;
    const Index n_units = 50;
    const double E = 12.3, T = 3.0;
    std::vector<double> t(301), e(301, E);
    for (int k = 0; k < 301; ++k) t[static_cast<size_t>(k)] = 0.01 * k;
    const auto st = motor_unit_spike_trains(t.data(), e.data(), 301, n_units, p, 0.0, 7);
    const auto rte = recruitment_thresholds(n_units, p.recruitment_range);
    for (Index i = 0; i < n_units; ++i) {
        const double r = firing_rate(E, rte[static_cast<size_t>(i)], rte.back(), p);
        const auto count = st.indptr[static_cast<size_t>(i) + 1] - st.indptr[static_cast<size_t>(i)];
        const std::int64_t expect = r > 0 ? static_cast<std::int64_t>(std::floor(T * r)) + 1 : 0;
        CHECK(count == expect);
    }
}

TEST_CASE("variable trains are reproducible for a seed, differ across seeds and from cv = 0",
          "[motor_units]") {
    const RecruitmentParameters p;
    std::vector<double> t(201), e(201);
    for (int k = 0; k < 201; ++k) {
        t[static_cast<size_t>(k)] = 0.01 * k;
        e[static_cast<size_t>(k)] = 30.0 * k / 200.0;  // ramp
    }
    const auto a = motor_unit_spike_trains(t.data(), e.data(), 201, 20, p, 0.2, 3);
    const auto b = motor_unit_spike_trains(t.data(), e.data(), 201, 20, p, 0.2, 3);
    const auto c = motor_unit_spike_trains(t.data(), e.data(), 201, 20, p, 0.2, 4);
    const auto d = motor_unit_spike_trains(t.data(), e.data(), 201, 20, p, 0.0, 3);
    CHECK(a.times == b.times);
    CHECK(a.times != c.times);
    CHECK(a.times != d.times);
    // each unit's train is strictly increasing
    for (Index i = 0; i < 20; ++i)
        for (auto k = a.indptr[static_cast<size_t>(i)] + 1; k < a.indptr[static_cast<size_t>(i) + 1]; ++k)
            CHECK(a.times[static_cast<size_t>(k)] > a.times[static_cast<size_t>(k) - 1]);
}

TEST_CASE("motor-unit bad input", "[motor_units]") {
    CHECK_THROWS_WITH(motor_unit_fibre_counts(10.0, 120, 0.5, MuExponentConvention::NMinus1), Contains("R"));
    CHECK_THROWS_WITH(motor_unit_fibre_counts(-1.0, 120, 100.0, MuExponentConvention::NMinus1), Contains("a"));
    CHECK_THROWS_AS(motor_unit_fibre_counts(10.0, 0, 100.0, MuExponentConvention::NMinus1), InputError);
    RecruitmentParameters p;
    p.min_firing_rate = 30.0;  // above the last unit's peak rate 25
    CHECK_THROWS_WITH(validate(p), Contains("min_firing_rate"));
    p = RecruitmentParameters{};
    p.gain = -1.0;
    CHECK_THROWS_WITH(validate(p), Contains("gain"));
    std::vector<double> t = {0.0, 0.1, 0.1}, e = {1.0, 1.0, 1.0};
    CHECK_THROWS_WITH(motor_unit_spike_trains(t.data(), e.data(), 3, 5, RecruitmentParameters{}, 0.0, 0),
                      Contains("strictly increasing"));
    t = {0.0, 0.1, 0.2};
    CHECK_THROWS_WITH(motor_unit_spike_trains(t.data(), e.data(), 3, 5, RecruitmentParameters{}, 0.5, 0),
                      Contains("cv"));
}
