// Huxley cross-bridge kernels (SPEC.md §5): rates, bounds, grid, moments,
// analytic steady state, FTFS and characteristic-line solvers.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/steps.hpp"
#include "myoscale/crossbridge/huxley.hpp"

using namespace myoscale;
using namespace myoscale::crossbridge;

namespace {

const HuxleyParameters P{};

Drive constant_drive(double v, double alpha = 1.0, double overlap = 1.0) {
    Drive d;
    d.v = {v};
    d.alpha = {alpha};
    d.overlap = overlap;
    return d;
}

StepOptions steps(double dt, double T, bool allow = false) {
    StepOptions o;
    o.dt = dt;
    o.steps = step_count(T, dt);
    o.allow_unstable = allow;
    return o;
}

HuxleyRun ftfs(double v, double dt, double T, bool allow = false, double dx = 0.02) {
    const UniformGrid g = make_grid(dx, -5.0, 5.0);
    return solve_ftfs(P, g, constant_drive(v), steps(dt, T, allow), VectorXd::Zero(g.size()));
}

double max_error_vs_steady(const HuxleyRun& r, double v) {
    double e = 0.0;
    for (Index i = 0; i < r.x.size(); ++i) e = std::max(e, std::abs(r.n[i] - steady_state(r.x[i], v, P, 1, 1)));
    return e;
}

}  // namespace

TEST_CASE("Huxley rates follow eqs 4.3-4.4 with the closed interval [0, r]", "[huxley]") {
    CHECK(huxley_f(0.0, P) == 0.0);
    CHECK(huxley_f(1.0, P) == 43.3);
    CHECK(huxley_f(std::nextafter(1.0, 2.0), P) == 0.0);
    CHECK(huxley_f(-0.1, P) == 0.0);
    CHECK(huxley_g(0.0, P) == 0.0);
    CHECK(huxley_g(-1e-12, P) == 85.0);
    CHECK(huxley_g(0.5, P) == Approx(2.0));
    CHECK(huxley_g(2.0, P) == Approx(4.0 * 2 + 10.0 * 1));
    HuxleyParameters alt = P;
    alt.g3_form = G3Form::Proportional;
    CHECK(huxley_g(2.0, alt) == Approx(20.0));
}

TEST_CASE("Huxley source coefficients: strong and loose coupling reduce to eq 4.2 at p = alpha = 1", "[huxley]") {
    HuxleyParameters loose = P;
    loose.coupling = Coupling::Loose;
    for (double x : {-0.5, 0.0, 0.3, 1.0, 2.5}) {
        const auto s = source_coefficients(x, P, 1.0, 1.0), l = source_coefficients(x, loose, 1.0, 1.0);
        CHECK(s.a == Approx(huxley_f(x, P)));
        CHECK(s.b == Approx(huxley_f(x, P) + huxley_g(x, P)));
        CHECK(l.a == s.a);
        CHECK(l.b == s.b);
    }
    // alpha scales attachment only in the strong form's detachment sum.
    CHECK(source_coefficients(0.5, P, 0.5, 0.8).b == Approx(0.5 * 21.65 + 2.0));
    CHECK(source_coefficients(0.5, loose, 0.5, 0.8).b == Approx(21.65 + 2.0));
    CHECK(source_coefficients(0.5, loose, 0.5, 0.8).a == Approx(0.4 * 21.65));
}

TEST_CASE("Huxley overlap factor p(l), eq 3.22, clipped to [0, 1]", "[huxley]") {
    CHECK(overlap_factor(1.0) == 1.0);
    CHECK(overlap_factor(0.8) == Approx(0.75));
    CHECK(overlap_factor(1.4) == Approx(0.5));
    CHECK(overlap_factor(0.5) == 0.0);
    CHECK(overlap_factor(1.9) == 0.0);
    CHECK_THROWS_AS(overlap_factor(std::nan("")), InputError);
}

TEST_CASE("HX_FTFS / HX_CL: stability bounds 1.843e-3, CFL 0.002 and 2/85", "[huxley]") {
    const double rate = max_total_rate(P, 1.0, -5.0, 5.0);
    CHECK(rate == 85.0);
    CHECK(ftfs_stability_bound(0.02, 10.0, rate) == Approx(2.0 / (1000.0 + 85.0)));
    CHECK(ftfs_stability_bound(0.02, 10.0, rate) == Approx(1.843e-3).epsilon(1e-3));
    CHECK(cfl_reference_step(0.02, 10.0) == Approx(0.002));
    CHECK(characteristic_stability_bound(rate) == Approx(2.0 / 85.0));
    CHECK(std::isinf(cfl_reference_step(0.02, 0.0)));
    // Domain without x < 0: the maximum is f1 + g1 at x = r, or g(x_max).
    CHECK(max_total_rate(P, 1.0, 0.0, 1.0) == Approx(47.3));
    CHECK(max_total_rate(P, 1.0, 0.0, 5.0) == Approx(60.0));
}

TEST_CASE("Huxley grid: nodes from integers, x = 0 and x = r exactly", "[huxley]") {
    const UniformGrid g = make_grid(0.02, -5.0, 5.0);
    REQUIRE(g.size() == 501);
    CHECK(g.x(250) == 0.0);
    CHECK(g.x(300) == 1.0);
    CHECK(g.x(0) == -5.0);
    CHECK(g.x(500) == 5.0);
    CHECK_THROWS_AS(make_grid(0.03, -5.0, 5.0), InputError);
    CHECK_THROWS_AS(make_grid(-0.02, -5.0, 5.0), InputError);
    CHECK_THROWS_AS(make_grid(0.02, 5.0, -5.0), InputError);
}

TEST_CASE("Huxley trapezoid moments are exact for piecewise-linear integrands", "[huxley]") {
    const double x[] = {0.0, 0.5, 1.0};
    const double n[] = {1.0, 1.0, 1.0};
    const Moments m = trapezoid_moments(x, n, 3);
    CHECK(m.q0 == Approx(1.0));
    CHECK(m.q1 == Approx(0.5));
    CHECK(m.q2 == Approx(0.375));  // trapezoid of x^2: (0 + 2*0.25 + 1)/4
}

TEST_CASE("HX_A: analytic steady state, Q1, Q0 and V_max", "[huxley]") {
    const double tol = 1e-5;
    CHECK(std::abs(steady_state(0.0, 10.0, P, 1, 1) - 0.829429) < tol);
    CHECK(std::abs(steady_state(0.5, 10.0, P, 1, 1) - 0.760089) < tol);
    CHECK(std::abs(steady_state(-0.1, 10.0, P, 1, 1) - 0.354510) < tol);
    CHECK(steady_state(1.5, 10.0, P, 1, 1) == 0.0);
    CHECK(std::abs(q1_steady(10.0, P, 1, 1) - 0.270882) < tol);
    CHECK(std::abs(q0_steady(10.0, P, 1, 1) - 0.764503) < tol);
    CHECK(std::abs(q1_steady(0.0, P, 1, 1) - 0.457717) < tol);
    CHECK(std::abs(q0_steady(0.0, P, 1, 1) - 0.915433) < tol);
    // SPEC quotes V_max = 44.340 to 3 decimals (measured 44.340296): half a unit of the last digit.
    CHECK(std::abs(max_shortening_velocity(P) - 44.340) < 5e-4);
    CHECK(std::abs(q1_steady(max_shortening_velocity(P), P, 1, 1)) < 1e-14);
    const double v[] = {1, 2, 5, 10, 20, 30, 40};
    const double ratio[] = {0.95744, 0.91433, 0.78359, 0.59181, 0.33675, 0.17229, 0.04735};
    for (int i = 0; i < 7; ++i) CHECK(std::abs(q1_steady(v[i], P, 1, 1) / q1_steady(0, P, 1, 1) - ratio[i]) < tol);
}

TEST_CASE("Huxley Q0 quadrature: integral of exp(beta (s^2 - 1)) over [0, 1]", "[huxley]") {
    CHECK(gauss_exp_integral(0.0) == Approx(1.0).epsilon(1e-14));
    CHECK(gauss_exp_integral(1.0) == Approx(1.4626517459071816 * std::exp(-1.0)).epsilon(1e-13));
    const double b = 1e4;  // asymptotic 1/(2b) (1 + 1/(2b) + 3/(4b^2))
    CHECK(gauss_exp_integral(b) == Approx(1.0 / (2 * b) * (1 + 1 / (2 * b) + 3 / (4 * b * b))).epsilon(1e-10));
}

TEST_CASE("HX_FTFS: stable at 0.001 and 0.0018, unstable at 0.0019 and 0.002, Q1 = 0.27860", "[huxley]") {
    for (double dt : {0.001, 0.0018}) {
        const HuxleyRun r = ftfs(10.0, dt, 0.4);
        CHECK(r.max_abs_n[r.max_abs_n.size() - 1] <= 1.0);
        CHECK(r.max_abs_n[r.max_abs_n.size() - 1] == Approx(0.8272).margin(1e-4));
        const Index k = step_count(0.2, dt);
        CHECK(std::abs(r.q1[k] - 0.27860) < 1e-4);
    }
    CHECK_THROWS_AS(ftfs(10.0, 0.0019, 0.4), StabilityError);
    const HuxleyRun u = ftfs(10.0, 0.0019, 0.4, true);
    CHECK(u.above_bound);
    CHECK(u.max_abs_n[u.max_abs_n.size() - 1] > 2.0 * u.max_abs_n[105]);
    const HuxleyRun w = ftfs(10.0, 0.002, 0.4, true);
    CHECK(w.max_abs_n[100] > 100.0);
    CHECK(w.max_abs_n[200] > 1e6);
}

TEST_CASE("Huxley FTFS: divergence stops at the last finite state", "[huxley]") {
    // v = 0 far above 2/85: |1 - dt b| = 3.73 at x = r, overflow after ~540 steps.
    // (At v = 10 the unstable mode is swept out of the domain and stays finite.)
    const HuxleyRun r = ftfs(0.0, 0.1, 200.0, true);
    REQUIRE(r.diverged);
    CHECK(r.diverged_at_step > 100);
    CHECK(r.steps_done == r.diverged_at_step - 1);
    CHECK(r.t.size() == r.steps_done + 1);
    CHECK(r.n.allFinite());
    CHECK(r.q1.allFinite());
}

TEST_CASE("HX_CL: characteristic line at 0.001 / 0.02 / 0.03", "[huxley]") {
    const UniformGrid g = make_grid(0.02, -5.0, 5.0);
    auto run = [&](double dt, bool allow) { return solve_characteristic(P, g, constant_drive(10.0), steps(dt, 0.2, allow)); };
    const HuxleyRun a = run(0.001, false);
    CHECK(max_error_vs_steady(a, 10.0) < 0.05);
    CHECK(max_error_vs_steady(a, 10.0) == Approx(0.032).margin(5e-4));
    CHECK(a.x.size() == 500);
    CHECK(a.x[0] == Approx(-4.995));
    CHECK(run(0.02, false).n.maxCoeff() < 1.0);
    CHECK_THROWS_AS(run(0.03, false), StabilityError);
    CHECK(run(0.03, true).n.maxCoeff() > 5.0);
}

TEST_CASE("Huxley characteristic line: divergence stops at the last finite state", "[huxley]") {
    const UniformGrid g = make_grid(0.02, -5.0, 5.0);
    const HuxleyRun r = solve_characteristic(P, g, constant_drive(0.0), steps(0.1, 200.0, true));
    REQUIRE(r.diverged);
    CHECK(r.steps_done == r.diverged_at_step - 1);
    CHECK(r.n.allFinite());
    CHECK(r.max_abs_n.allFinite());
}

TEST_CASE("HX_ISO: node-wise forward Euler against eq 4.12 and its fixed point", "[huxley]") {
    const HuxleyRun r = ftfs(0.0, 0.001, 0.2);
    double e = 0.0;
    for (Index i = 0; i < r.x.size(); ++i) e = std::max(e, std::abs(r.n[i] - isometric_solution(r.x[i], 0.2, 0.0, P, 1, 1)));
    CHECK(e < 2e-3);
    CHECK(e == Approx(1.24e-3).margin(1e-5));
    // The discrete fixed point f/(f + g) is kept to round-off.
    const UniformGrid g = make_grid(0.02, -5.0, 5.0);
    VectorXd fixed(g.size());
    for (Index i = 0; i < g.size(); ++i) fixed[i] = steady_state(g.x(i), 0.0, P, 1, 1);
    const HuxleyRun s = solve_ftfs(P, g, constant_drive(0.0), steps(0.001, 0.1), fixed);
    CHECK((s.n - fixed).cwiseAbs().maxCoeff() < 1e-14);
}

TEST_CASE("Huxley FTFS lengthening (v < 0): inflow at x_min, converges to the analytic state", "[huxley]") {
    const HuxleyRun r = ftfs(-10.0, 0.001, 1.2);
    CHECK(r.n[0] == 0.0);
    CHECK(max_error_vs_steady(r, -10.0) < 0.01);
}

TEST_CASE("Huxley bad input: negative rates, non-finite drive, mismatched lengths", "[huxley]") {
    HuxleyParameters bad = P;
    bad.g2 = -1.0;
    CHECK_THROWS_AS(validate(bad), InputError);
    const UniformGrid g = make_grid(0.02, -5.0, 5.0);
    Drive d = constant_drive(10.0);
    d.v = {10.0, 10.0, 10.0};
    CHECK_THROWS_AS(solve_ftfs(P, g, d, steps(0.001, 0.2), VectorXd::Zero(g.size())), InputError);
    d.v = {std::numeric_limits<double>::quiet_NaN()};
    CHECK_THROWS_AS(solve_ftfs(P, g, d, steps(0.001, 0.2), VectorXd::Zero(g.size())), InputError);
    CHECK_THROWS_AS(solve_ftfs(P, g, constant_drive(10.0), steps(0.001, 0.2), VectorXd::Zero(3)), InputError);
    Drive tv = constant_drive(10.0);
    tv.v.assign(200, 10.0);
    CHECK_THROWS_AS(solve_characteristic(P, g, tv, steps(0.001, 0.2)), InputError);
    CHECK_THROWS_AS(solve_ftfs(P, g, constant_drive(10.0, 1.5), steps(0.001, 0.2), VectorXd::Zero(g.size())),
                    InputError);
}

TEST_CASE("Huxley: progress returning false stops both solvers after a complete step", "[huxley]") {
    const UniformGrid g = make_grid(0.02, -5.0, 5.0);
    auto stop_at_512 = [](long done, long total) {
        CHECK(total == 2000);
        return done < 512;
    };
    const HuxleyRun a = solve_ftfs(P, g, constant_drive(10.0), steps(0.001, 2.0), VectorXd::Zero(g.size()), stop_at_512);
    CHECK_FALSE(a.interrupted);
    CHECK(a.steps_done == 512);
    CHECK(a.t.size() == 513);
    const HuxleyRun full = solve_ftfs(P, g, constant_drive(10.0), steps(0.001, 0.512), VectorXd::Zero(g.size()));
    CHECK(full.q1[512] == a.q1[512]);
    CHECK((full.n.array() == a.n.array()).all());
    const HuxleyRun c = solve_characteristic(P, g, constant_drive(0.0), steps(0.001, 2.0), stop_at_512);
    CHECK_FALSE(c.interrupted);
    CHECK(c.steps_done == 512);
    request_interrupt();
    const HuxleyRun d = solve_ftfs(P, g, constant_drive(10.0), steps(0.001, 2.0), VectorXd::Zero(g.size()));
    clear_interrupt();
    CHECK(d.interrupted);
    CHECK(d.steps_done == 16);
}
