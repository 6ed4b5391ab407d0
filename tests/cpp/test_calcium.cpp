// chemistry/calcium: SPEC.md §3 (CA-P, CA-B, CA-1a, CA-1b) and the kernel's invariants.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "myoscale/chemistry/calcium.hpp"
#include "myoscale/core/errors.hpp"
#include "myoscale/core/steps.hpp"

using namespace myoscale;
using namespace myoscale::chemistry;
using Catch::Matchers::Contains;

namespace {

struct Csr {
    std::vector<std::int64_t> indptr{0};
    std::vector<double> times;
    void add(const std::vector<double>& t) {
        times.insert(times.end(), t.begin(), t.end());
        indptr.push_back(static_cast<std::int64_t>(times.size()));
    }
    ArrivalLists view() const {
        return {indptr.data(), times.data(), static_cast<Index>(indptr.size()) - 1, static_cast<Index>(times.size())};
    }
};

std::vector<double> train(double period, double t_end, double t_first = 0.0) {
    std::vector<double> t;
    for (int i = 0; t_first + i * period < t_end; ++i) t.push_back(t_first + i * period);
    return t;
}

struct Stats {
    std::vector<double> mean, mn, mx, mean_al, mn_al, mx_al, final_ca;
    explicit Stats(Index n) : mean(n), mn(n), mx(n), mean_al(n), mn_al(n), mx_al(n), final_ca(n) {}
    CalciumOutputs outputs() {
        CalciumOutputs o;
        o.mean_ca = mean.data();
        o.min_ca = mn.data();
        o.max_ca = mx.data();
        o.mean_alpha = mean_al.data();
        o.min_alpha = mn_al.data();
        o.max_alpha = mx_al.data();
        o.final_ca = final_ca.data();
        return o;
    }
};

Stats period_study(CalciumScheme scheme, double dt) {
    Csr c;
    for (double P : {0.5, 1.5, 2.5}) c.add(train(P, 10.0));
    CalciumRunOptions o;
    o.dt = dt;
    o.n_steps = step_count(10.0, dt);
    o.scheme = scheme;
    o.has_window = true;
    o.window_lo = 5.0;
    o.window_hi = 10.0;
    Stats s(3);
    const auto info = integrate_calcium(CalciumParameters{}, c.view(), nullptr, o, s.outputs());
    REQUIRE(info.window_samples == step_count(5.0, dt) + 1);
    REQUIRE(info.diverged_at_step == -1);
    return s;
}

}  // namespace

TEST_CASE("CA_P: pulse maximum 133.748 at t* = 2.0118 ms and unit integral", "[calcium][CA-P]") {
    const double tau1 = 0.005, tau2 = 0.001;
    CHECK(calcium_pulse_peak_time(tau1, tau2) == Approx(2.0118e-3).margin(1e-3 * 1e-3));
    CHECK(calcium_pulse_max(tau1, tau2) == Approx(133.748).margin(1e-3));
    CHECK(calcium_pulse_integral(0.0, std::numeric_limits<double>::infinity(), tau1, tau2) ==
          Approx(1.0).margin(1e-12));
    // the peak is a maximum: neighbours are lower
    const double ts = calcium_pulse_peak_time(tau1, tau2);
    CHECK(calcium_pulse(ts * 0.99, tau1, tau2) < calcium_pulse(ts, tau1, tau2));
    CHECK(calcium_pulse(ts * 1.01, tau1, tau2) < calcium_pulse(ts, tau1, tau2));
}

TEST_CASE("pulse is 0 for t <= 0 without overflow, integral is additive", "[calcium]") {
    CHECK(calcium_pulse(0.0, 0.005, 0.001) == 0.0);
    CHECK(calcium_pulse(-1e6, 0.005, 0.001) == 0.0);  // exp(1e9) would overflow
    CHECK(calcium_pulse_integral(-5.0, 0.0, 0.005, 0.001) == 0.0);
    const double a = calcium_pulse_integral(0.0, 0.003, 0.005, 0.001);
    const double b = calcium_pulse_integral(0.003, 0.02, 0.005, 0.001);
    CHECK(a + b == Approx(calcium_pulse_integral(0.0, 0.02, 0.005, 0.001)).epsilon(1e-14));
    CHECK_THROWS_AS(calcium_pulse_integral(1.0, 0.0, 0.005, 0.001), InputError);
    const std::vector<double> ti = {0.0, 0.004};
    CHECK(calcium_pulse_train(0.006, ti.data(), 2, 0.005, 0.001) ==
          Approx(calcium_pulse(0.006, 0.005, 0.001) + calcium_pulse(0.002, 0.005, 0.001)));
}

TEST_CASE("CA_B: stability bound 0.01493 s and positivity bound 7.48e-3 s", "[calcium][CA-B]") {
    const CalciumParameters p;
    CHECK(calcium_stability_bound(p, CalciumScheme::ForwardEuler) == Approx(0.01493).margin(1e-4));
    CHECK(calcium_positivity_bound(p) == Approx(7.48e-3).margin(1e-5));
    CHECK(calcium_stability_bound(p, CalciumScheme::ExactRelease) == Approx(2 * 0.2 / 0.047));
}

TEST_CASE("CA_1a: forward Euler dt = 0.01, period study means and ranges", "[calcium][CA-1a]") {
    const Stats s = period_study(CalciumScheme::ForwardEuler, 0.01);
    const double mean[3] = {0.1759, 0.1410, 0.1208}, lo[3] = {0.1706, 0.1255, 0.0963},
                 hi[3] = {0.1811, 0.1559, 0.1477}, al[3] = {0.756, 0.664, 0.590};
    for (int i = 0; i < 3; ++i) {
        CHECK(s.mean[i] == Approx(mean[i]).margin(2e-3));
        CHECK(s.mn[i] == Approx(lo[i]).margin(2e-3));
        CHECK(s.mx[i] == Approx(hi[i]).margin(2e-3));
        CHECK(s.mean_al[i] == Approx(al[i]).margin(2e-3));
    }
}

TEST_CASE("CA_1b: exact-release integrator at dt = 0.01 is converged", "[calcium][CA-1b]") {
    const Stats s = period_study(CalciumScheme::ExactRelease, 0.01);
    const double mean[3] = {0.1877, 0.1656, 0.1474}, lo[3] = {0.1822, 0.1499, 0.1227},
                 hi[3] = {0.1930, 0.1812, 0.1735}, al[3] = {0.7789, 0.7318, 0.6815};
    for (int i = 0; i < 3; ++i) {
        CHECK(s.mean[i] == Approx(mean[i]).margin(1e-3));
        CHECK(s.mn[i] == Approx(lo[i]).margin(2e-3));
        CHECK(s.mx[i] == Approx(hi[i]).margin(2e-3));
        CHECK(s.mean_al[i] == Approx(al[i]).margin(2e-3));
    }
}

TEST_CASE("forward Euler with accumulators equals the direct sum of pulses at t_n", "[calcium]") {
    const CalciumParameters p;
    Csr c;
    const std::vector<double> t = {0.0, 0.013, 0.41, 0.415, 1.234};  // off-grid, overlapping pulses
    c.add(t);
    CalciumRunOptions o;
    o.dt = 0.005;
    o.n_steps = 400;
    o.record_every = 1;
    std::vector<double> hist(static_cast<size_t>(o.n_steps + 1));
    CalciumOutputs out;
    out.history = hist.data();
    integrate_calcium(p, c.view(), nullptr, o, out);
    double x = p.ca0;
    double worst = 0.0;
    for (Index n = 0; n < o.n_steps; ++n) {
        const double chi = calcium_pulse_train(n * o.dt, t.data(), 5, p.tau1, p.tau2);
        x += o.dt * (p.r0 * chi * (1 - x / p.ca_star) - p.vm * x / (p.km + x));
        worst = std::max(worst, std::abs(x - hist[static_cast<size_t>(n + 1)]));
    }
    CHECK(worst < 1e-12);
}

TEST_CASE("exact release: one pulse with no uptake gives [Ca]* - ([Ca]* - x0) exp(-R0/[Ca]*)", "[calcium]") {
    CalciumParameters p;
    p.vm = 0.0;
    p.ca0 = 0.05;
    Csr c;
    c.add({0.0123});
    CalciumRunOptions o;
    o.dt = 0.01;
    o.n_steps = 100;  // 1 s: the pulse has fully decayed (exp(-1/0.005) ~ 1e-87)
    o.scheme = CalciumScheme::ExactRelease;
    std::vector<double> fin(1);
    CalciumOutputs out;
    out.final_ca = fin.data();
    integrate_calcium(p, c.view(), nullptr, o, out);
    CHECK(fin[0] == Approx(p.ca_star - (p.ca_star - p.ca0) * std::exp(-p.r0 / p.ca_star)).epsilon(1e-12));
}

TEST_CASE("ragged multi-node run equals single-node runs", "[calcium]") {
    const CalciumParameters p;
    Csr all;
    const std::vector<std::vector<double>> lists = {{0.1, 0.6}, {}, {0.0, 0.25, 0.5, 0.75}, {0.333}};
    for (const auto& l : lists) all.add(l);
    CalciumRunOptions o;
    o.dt = 0.005;
    o.n_steps = 300;
    o.record_every = 7;
    const Index rows = calcium_record_count(o.n_steps, o.record_every);
    std::vector<double> h(static_cast<size_t>(rows * 4));
    CalciumOutputs out;
    out.history = h.data();
    integrate_calcium(p, all.view(), nullptr, o, out);
    for (int j = 0; j < 4; ++j) {
        Csr one;
        one.add(lists[static_cast<size_t>(j)]);
        std::vector<double> h1(static_cast<size_t>(rows));
        CalciumOutputs o1;
        o1.history = h1.data();
        integrate_calcium(p, one.view(), nullptr, o, o1);
        for (Index r = 0; r < rows; ++r) CHECK(h[static_cast<size_t>(r * 4 + j)] == h1[static_cast<size_t>(r)]);
    }
}

TEST_CASE("many nodes (several blocks) with ca0 per node keep 0 <= x <= [Ca]* below the positivity bound",
          "[calcium]") {
    const CalciumParameters p;
    Csr c;
    const Index n = 700;  // > 2 blocks of 256
    std::vector<double> ca0(static_cast<size_t>(n));
    for (Index j = 0; j < n; ++j) {
        c.add(train(0.05, 1.0, 0.0007 * static_cast<double>(j % 13)));
        ca0[static_cast<size_t>(j)] = 0.2 * static_cast<double>(j % 5) / 4.0;
    }
    CalciumRunOptions o;
    o.dt = 0.007;  // below 7.48e-3
    o.n_steps = 143;
    o.has_window = true;
    o.window_lo = 0.0;
    o.window_hi = 1.0;
    Stats s(n);
    integrate_calcium(p, c.view(), ca0.data(), o, s.outputs());
    for (Index j = 0; j < n; ++j) {
        CHECK(s.mn[static_cast<size_t>(j)] >= 0.0);
        CHECK(s.mx[static_cast<size_t>(j)] <= p.ca_star);
    }
}

TEST_CASE("above the stability bound: StabilityError unless allowed; divergence is cut at a finite state",
          "[calcium]") {
    const CalciumParameters p;
    Csr c;
    c.add(train(0.5, 10.0, 0.018));
    CalciumRunOptions o;
    o.dt = 0.02;
    o.n_steps = 500;
    o.record_every = 1;
    std::vector<double> h(501);
    CalciumOutputs out;
    out.history = h.data();
    REQUIRE_THROWS_WITH(integrate_calcium(p, c.view(), nullptr, o, out), Contains("stability bound"));
    o.allow_unstable = true;
    const auto info = integrate_calcium(p, c.view(), nullptr, o, out);
    double big = 0.0;
    for (Index n = 0; n < info.records_written; ++n) {
        REQUIRE(std::isfinite(h[static_cast<size_t>(n)]));
        big = std::max(big, std::abs(h[static_cast<size_t>(n)]));
    }
    CHECK(big > 1.0);
    if (info.diverged_at_step >= 0) CHECK(info.steps_done == info.diverged_at_step - 1);
}

TEST_CASE("bad input is refused with a clear message", "[calcium]") {
    CalciumParameters p;
    p.r0 = -0.1;
    CHECK_THROWS_WITH(validate(p), Contains("r0"));
    p = CalciumParameters{};
    p.ca0 = 0.3;
    CHECK_THROWS_WITH(validate(p), Contains("ca_star"));
    p = CalciumParameters{};
    p.tau2 = p.tau1;
    CHECK_THROWS_WITH(validate(p), Contains("differ"));
    p = CalciumParameters{};
    p.km = 0.0;
    CHECK_THROWS_WITH(validate(p), Contains("km"));

    Csr c;
    c.add({0.3, 0.1});
    CalciumRunOptions o;
    o.n_steps = 10;
    CalciumOutputs out;
    CHECK_THROWS_WITH(integrate_calcium(CalciumParameters{}, c.view(), nullptr, o, out), Contains("sorted"));
    std::vector<std::int64_t> bad_ip = {0, 3};
    std::vector<double> t = {0.1, 0.2};
    ArrivalLists al{bad_ip.data(), t.data(), 1, 2};
    CHECK_THROWS_WITH(validate(al), Contains("number of arrival times (2)"));
    Csr ok;
    ok.add({0.1});
    std::vector<double> ca0 = {-0.1};
    CHECK_THROWS_WITH(integrate_calcium(CalciumParameters{}, ok.view(), ca0.data(), o, out), Contains("ca0"));
    o.dt = -1.0;
    CHECK_THROWS_WITH(integrate_calcium(CalciumParameters{}, ok.view(), nullptr, o, out), Contains("dt"));
    o.dt = 0.01;
    o.has_window = true;
    o.window_lo = 5.0;
    o.window_hi = 6.0;
    CHECK_THROWS_WITH(integrate_calcium(CalciumParameters{}, ok.view(), nullptr, o, out), Contains("window"));
}

TEST_CASE("Calcium: indptr entries past the times are refused before any read (issue #10 item 1)", "[calcium]") {
    // indptr [0, 2, 4] over two times used to read past the array and return a result.
    std::vector<std::int64_t> ip = {0, 2, 4};
    std::vector<double> t = {0.1, 0.2};
    ArrivalLists al{ip.data(), t.data(), 2, 2};
    CHECK_THROWS_WITH(validate(al), Contains("exceeds the number of arrival times (2)"));
    // [0, 1, 3]: the message quotes indptr, never a value read out of bounds.
    std::vector<std::int64_t> ip2 = {0, 1, 3};
    ArrivalLists al2{ip2.data(), t.data(), 2, 2};
    CHECK_THROWS_WITH(validate(al2), Contains("entry 2 (3) exceeds"));
}

TEST_CASE("Calcium: an absurd thread count is capped, results unchanged (issue #10 item 2)", "[calcium]") {
    Csr c;
    for (int j = 0; j < 600; ++j) c.add(train(0.1 + 0.001 * j, 1.0));
    CalciumRunOptions o;
    o.dt = 0.001;
    o.n_steps = 1000;
    std::vector<double> a(600), b(600);
    CalciumOutputs oa, ob;
    oa.final_ca = a.data();
    ob.final_ca = b.data();
    o.threads = 1;
    integrate_calcium(CalciumParameters{}, c.view(), nullptr, o, oa);
    o.threads = 100000;
    integrate_calcium(CalciumParameters{}, c.view(), nullptr, o, ob);
    CHECK(a == b);
}

TEST_CASE("Calcium: progress returning false stops at a complete step with consistent outputs", "[calcium]") {
    Csr c;
    c.add(train(0.5, 100.0));
    CalciumRunOptions o;
    o.dt = 1e-5;
    o.n_steps = 10000000;  // chunks of 2^22 steps for one node
    o.record_every = 1000000;
    o.has_window = true;
    o.window_lo = 0.0;
    o.window_hi = 100.0;
    std::vector<double> hist(11), fin(1);
    Stats s(1);
    CalciumOutputs out = s.outputs();
    out.history = hist.data();
    long calls = 0;
    const auto info = integrate_calcium(CalciumParameters{}, c.view(), nullptr, o, out, [&](long done, long total) {
        ++calls;
        CHECK(total == 10000000);
        CHECK(done < total);
        return false;
    });
    CHECK(calls == 1);
    CHECK_FALSE(info.interrupted);
    CHECK(info.steps_done == (Index(1) << 22));
    CHECK(info.records_written == 5);
    CHECK(info.window_samples == info.steps_done + 1);
    // The same run cut at that step by its length gives the same numbers.
    CalciumRunOptions o2 = o;
    o2.n_steps = info.steps_done;
    o2.window_hi = o.t_start + static_cast<double>(info.steps_done) * o.dt;
    std::vector<double> hist2(11);
    Stats s2(1);
    CalciumOutputs out2 = s2.outputs();
    out2.history = hist2.data();
    integrate_calcium(CalciumParameters{}, c.view(), nullptr, o2, out2);
    CHECK(s.final_ca == s2.final_ca);
    CHECK(s.mean == s2.mean);
    CHECK(s.mx_al == s2.mx_al);
    for (int r = 0; r < 5; ++r) CHECK(hist[r] == hist2[r]);
}
