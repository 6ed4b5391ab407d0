// excitation/hodgkin_huxley: SPEC.md §1.2 kernels and HH-1/HH-2.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "myoscale/core/crossings.hpp"
#include "myoscale/core/errors.hpp"
#include "myoscale/excitation/hodgkin_huxley.hpp"

using namespace myoscale;
using namespace myoscale::excitation;
using Catch::Matchers::Contains;

namespace {

// The rate formulas exactly as SPEC.md §1.2 prints them (away from the singularities).
double spec_alpha_n(double V) { return 0.01 * (10 - V) / (std::exp((10 - V) / 10) - 1); }
double spec_alpha_m(double V) { return 0.1 * (25 - V) / (std::exp((25 - V) / 10) - 1); }
double spec_beta_h(double V) { return 1 / (std::exp((30 - V) / 10) + 1); }

double rel(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

// Independent reference for one step: dense matrix, Eigen LU, the same
// fixed-point iteration written out plainly.
HhCableState dense_reference_step(const HhCableState& s0, const HhParameters& p, double dx, double dt,
                                double Is, double tol) {
    const Index N = s0.V.size();
    const double k = cable_kappa(p) / (dx * dx);
    HhCableState it = s0;
    VectorXd V_prev = s0.V;
    for (int iter = 0; iter < 200; ++iter) {
        MatrixXd A = MatrixXd::Zero(N, N);
        VectorXd b(N);
        for (Index i = 0; i < N; ++i) {
            const double gna = p.g_Na * std::pow(it.m[i], 3) * it.h[i], gk = p.g_K * std::pow(it.n[i], 4);
            A(i, i) = p.C / dt + 2 * k + gna + gk + p.g_L;
            b[i] = p.C / dt * s0.V[i] + gna * p.E_Na + gk * p.E_K + p.g_L * p.E_L;
            if (i == 0) {
                A(0, 1) = -2 * k;
            } else if (i == N - 1) {
                A(i, i - 1) = -2 * k;
            } else {
                A(i, i - 1) = -k;
                A(i, i + 1) = -k;
            }
        }
        b[0] += Is / (M_PI * p.a * dx);
        const VectorXd V = A.partialPivLu().solve(b);
        for (Index i = 0; i < N; ++i) {
            it.n[i] = (s0.n[i] + dt * alpha_n(V[i])) / (1 + dt * (alpha_n(V[i]) + beta_n(V[i])));
            it.m[i] = (s0.m[i] + dt * alpha_m(V[i])) / (1 + dt * (alpha_m(V[i]) + beta_m(V[i])));
            it.h[i] = (s0.h[i] + dt * alpha_h(V[i])) / (1 + dt * (alpha_h(V[i]) + beta_h(V[i])));
        }
        it.V = V;
        if ((V - V_prev).cwiseAbs().maxCoeff() < tol) return it;
        V_prev = V;
    }
    FAIL("dense reference did not converge");
    return it;
}

HhCableOptions hh1_options(double dx, double dt) {
    HhCableOptions o;
    o.length = 3.0;
    o.dx = dx;
    o.dt = dt;
    o.t_end = 12.0;
    o.arrival_x = {0.0, 0.5, 1.0, 2.0};
    return o;
}

}  // namespace

TEST_CASE("HH rates: the SPEC.md §1.2 formulas", "[hh][rates]") {
    for (double V : {-30.0, -5.0, 0.0, 7.0, 40.0, 100.0}) {
        CHECK(rel(alpha_n(V), spec_alpha_n(V)) < 1e-13);
        CHECK(rel(alpha_m(V), spec_alpha_m(V)) < 1e-13);
        CHECK(rel(beta_h(V), spec_beta_h(V)) < 1e-14);
        CHECK(rel(beta_n(V), 0.125 * std::exp(-V / 80)) < 1e-15);
        CHECK(rel(beta_m(V), 4 * std::exp(-V / 18)) < 1e-15);
        CHECK(rel(alpha_h(V), 0.07 * std::exp(-V / 20)) < 1e-15);
    }
}

TEST_CASE("HH rates: removable singularities give the limits 0.1 and 1.0, continuously", "[hh][rates]") {
    CHECK(alpha_n(10.0) == Approx(0.1).epsilon(1e-15));
    CHECK(alpha_m(25.0) == Approx(1.0).epsilon(1e-15));
    CHECK(gate_rates(10.0).alpha_n == Approx(0.1).epsilon(1e-15));
    CHECK(gate_rates(25.0).alpha_m == Approx(1.0).epsilon(1e-15));
    CHECK(std::isfinite(alpha_n(10.0)));
    // Slopes at the singular points: d/dV [0.1 x/(e^x-1)] = 0.1 * (-1/2) * (-1/10) = 0.005 per mV.
    for (double h : {1e-9, 1e-6, 1e-3, 0.1}) {
        CHECK(alpha_n(10.0 + h) == Approx(0.1 + 0.005 * h).epsilon(1e-3 * h + 1e-14));
        CHECK(alpha_m(25.0 - h) == Approx(1.0 - 0.05 * h).epsilon(1e-3 * h + 1e-14));
    }
    CHECK(exprel_inverse(0.0) == 1.0);
    CHECK(exprel_inverse(800.0) == 0.0);       // e^x overflows: limit 0
    CHECK(exprel_inverse(-800.0) == 800.0);    // e^x underflows: limit -x
}

TEST_CASE("HH rates: the fused kernel agrees with the one-function-per-rate reference", "[hh][rates]") {
    double worst = 0.0;
    for (double V = -500.0; V <= 500.0; V += 0.0137) {  // both sides of the Taylor range |V| <= 180
        for (double Vs : {V, 10.0 + (V - 10.0) * 1e-6, 25.0 + (V - 25.0) * 1e-6}) {
            const GateRates a = gate_rates(Vs), b = gate_rates_reference(Vs);
            for (auto pr : {std::make_pair(a.alpha_n, b.alpha_n), std::make_pair(a.beta_n, b.beta_n),
                            std::make_pair(a.alpha_m, b.alpha_m), std::make_pair(a.beta_m, b.beta_m),
                            std::make_pair(a.alpha_h, b.alpha_h), std::make_pair(a.beta_h, b.beta_h)})
                worst = std::max(worst, rel(pr.first, pr.second));
        }
    }
    CHECK(worst < 1e-12);
}

TEST_CASE("HH: gate equilibria at rest are SPEC.md's n0, m0, h0", "[hh][gates]") {
    const Gates g = gate_equilibrium(0.0);
    CHECK(g.n == Approx(0.317677).margin(1e-6));
    CHECK(g.m == Approx(0.052932).margin(1e-6));
    CHECK(g.h == Approx(0.596121).margin(1e-6));
    // The equilibrium is a fixed point of the backward-Euler gate update.
    const GateRates r = gate_rates(0.0);
    CHECK(gate_backward_euler(g.n, 0.01, r.alpha_n, r.beta_n) == Approx(g.n).epsilon(1e-15));
}

TEST_CASE("HH: resting current is 2.7e-3 uA/cm^2 with the printed E_L and zero with 10.5989", "[hh][gates]") {
    HhParameters p;
    const Gates g = gate_equilibrium(0.0);
    CHECK(ionic_current(p, 0.0, g) == Approx(2.7e-3).margin(5e-5));
    p.E_L = kZeroRestE_L;
    // 10.5989 is rounded to 4 decimals: g_L * 5e-5 mV bounds what is left.
    CHECK(std::abs(ionic_current(p, 0.0, g)) < 0.3 * 5e-5);
}

TEST_CASE("HH: parameters are validated and kappa = u a/(2R)", "[hh][params]") {
    HhParameters p;
    CHECK(cable_kappa(p) == Approx(0.2 / 20.4));
    p.cable_unit_factor = 1000.0;
    CHECK(cable_kappa(p) == Approx(9.8039215686));
    p.R = 0.0;
    CHECK_THROWS_AS(validate(p), InputError);
    p = {};
    p.g_K = -1.0;
    CHECK_THROWS_WITH(validate(p), Contains("g_K"));
    p = {};
    p.E_L = NAN;
    CHECK_THROWS_WITH(validate(p), Contains("E_L"));
}

TEST_CASE("HH: one backward-Euler step matches a dense fixed-point reference", "[hh][step]") {
    HhParameters p;
    HhCableState s = resting_state(41);
    for (Index i = 0; i < 41; ++i) s.V[i] = 60.0 * std::exp(-0.01 * i * i);  // a depolarised bump
    const double dx = 0.01, dt = 0.05, Is = 10.0;
    const HhCableState ref = dense_reference_step(s, p, dx, dt, Is, 1e-12);
    StepWorkspace w;
    const int it = cable_step(s, p, dx, dt, Is, {1e-12, 100}, w, 0);
    CHECK(it > 1);
    CHECK((s.V - ref.V).cwiseAbs().maxCoeff() < 1e-9);
    CHECK((s.n - ref.n).cwiseAbs().maxCoeff() < 1e-11);
    CHECK((s.m - ref.m).cwiseAbs().maxCoeff() < 1e-11);
    CHECK((s.h - ref.h).cwiseAbs().maxCoeff() < 1e-11);
}

TEST_CASE("HH: the vectorized pass hands singular and extreme voltages to the exact path", "[hh][step]") {
    HhParameters p;
    p.C = 1e12;  // V barely moves in the step, so the iterate sits on the singular points...
    HhCableState s = resting_state(12);
    const double V0[12] = {10.0, 25.0, 10.0 + 1e-9, 25.0 - 1e-7, 3000.0, -2000.0, 10.05, 24.95, 0.0, 50.0, 100.0, 5.0};
    for (Index i = 0; i < 12; ++i) s.V[i] = V0[i];
    const double dx = 0.5, dt = 1.0;  // ...while a long step makes rate errors visible in the gates
    const HhCableState ref = dense_reference_step(s, p, dx, dt, 0.0, 1e-12);
    StepWorkspace w;
    cable_step(s, p, dx, dt, 0.0, {1e-12, 100}, w, 0);
    CHECK((s.V - ref.V).cwiseAbs().maxCoeff() < 1e-9);
    CHECK((s.n - ref.n).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((s.m - ref.m).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((s.h - ref.h).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("HH: passive step conserves charge: the node-0 source Is/(pi a dx) injects exactly Is", "[hh][step]") {
    HhParameters p;
    p.g_Na = p.g_K = p.g_L = 0.0;
    for (double u : {1.0, 1000.0}) {  // the source does not depend on the unit factor
        p.cable_unit_factor = u;
        HhCableState s = resting_state(101);
        const HhCableState s0 = s;
        StepWorkspace w;
        const double dx = 0.01, dt = 0.01, Is = 10.0;
        cable_step(s, p, dx, dt, Is, {1e-12, 10}, w, 0);
        // Trapezoid-weighted capacitive current over the membrane area 2 pi a dx per node.
        double q = 0.0;
        for (Index i = 0; i < 101; ++i)
            q += (i == 0 || i == 100 ? 0.5 : 1.0) * p.C * (s.V[i] - s0.V[i]) / dt * 2 * M_PI * p.a * dx;
        CHECK(q == Approx(Is).epsilon(1e-10));
    }
}

TEST_CASE("HH: the resting cable stays at rest with the zero-current E_L", "[hh][step]") {
    HhParameters p;
    p.E_L = kZeroRestE_L;
    HhCableState s = resting_state(11);
    StepWorkspace w;
    for (int j = 0; j < 100; ++j) cable_step(s, p, 0.1, 0.1, 0.0, {1e-10, 20}, w, j);
    CHECK(s.V.cwiseAbs().maxCoeff() < 1e-3);  // 6e-6 uA/cm^2 left over by rounding E_L
}

TEST_CASE("HH: non-convergence is a SolverError naming the step, non-finite V a NumericalError naming the node",
          "[hh][errors]") {
    HhParameters p;
    HhCableState s = resting_state(11);
    StepWorkspace w;
    CHECK_THROWS_AS(cable_step(s, p, 0.01, 0.01, 10.0, {1e-8, 1}, w, 7), SolverError);
    CHECK_THROWS_WITH(cable_step(s, p, 0.01, 0.01, 10.0, {1e-8, 1}, w, 7), Contains("step 7"));
    CHECK_THROWS_AS(cable_step(s, p, 0.01, 0.01, 1e308, {1e-8, 5}, w, 3), NumericalError);
    CHECK_THROWS_WITH(cable_step(s, p, 0.01, 0.01, 1e308, {1e-8, 5}, w, 3), Contains("node 0"));
    HhCableState one = resting_state(1);
    CHECK_THROWS_AS(cable_step(one, p, 0.01, 0.01, 0.0, {}, w, 0), InputError);
}

TEST_CASE("HH: solve_cable validates its options", "[hh][errors]") {
    HhParameters p;
    auto bad = [&](auto edit, const char* word) {
        HhCableOptions o = hh1_options(0.1, 0.1);
        o.t_end = 1.0;
        edit(o);
        CHECK_THROWS_AS(solve_cable(p, o), InputError);
        CHECK_THROWS_WITH(solve_cable(p, o), Contains(word));
    };
    bad([](HhCableOptions& o) { o.dt = 0.0; }, "dt");
    bad([](HhCableOptions& o) { o.dt = NAN; }, "dt");
    bad([](HhCableOptions& o) { o.dx = -0.1; }, "dx");
    bad([](HhCableOptions& o) { o.length = INFINITY; }, "length");
    bad([](HhCableOptions& o) { o.length = 3.05; }, "multiple of dx");
    bad([](HhCableOptions& o) { o.t_end = 0.0; }, "t_end");
    bad([](HhCableOptions& o) { o.t_end = 0.04; }, "t_end");
    bad([](HhCableOptions& o) { o.stimulus_duration = -0.2; }, "stimulus_duration");
    bad([](HhCableOptions& o) { o.iteration.tol = 0.0; }, "tol");
    bad([](HhCableOptions& o) { o.iteration.max_iterations = 0; }, "max_iterations");
    bad([](HhCableOptions& o) { o.probe_x = {3.5}; }, "probe position");
    bad([](HhCableOptions& o) { o.arrival_x = {-0.1}; }, "arrival position");
    bad([](HhCableOptions& o) { o.snapshot_times = {2.0}; }, "snapshot_times");
}

TEST_CASE("HH_1: (a) dx = dt = 0.01: peak, arrival times and conduction speed", "[hh][HH-1]") {
    const HhCableResult r = solve_cable({}, hh1_options(0.01, 0.01));
    CHECK(r.peak_V == Approx(102.9).margin(1.0));
    const double expected[4] = {0.763, 2.916, 5.248, 9.913};
    for (int k = 0; k < 4; ++k) CHECK(r.arrival_times[k] == Approx(expected[k]).epsilon(0.03));
    const double c = 1.0 / (r.arrival_times[3] - r.arrival_times[2]);
    CHECK(c == Approx(0.2144).margin(0.005));
}

TEST_CASE("HH_1: first-order trend: c falls with dt towards the converged 0.2104", "[hh][HH-1]") {
    auto speed = [](double dx, double dt) {
        HhCableOptions o = hh1_options(dx, dt);
        o.arrival_x = {1.0, 2.0};
        const HhCableResult r = solve_cable({}, o);
        return 1.0 / (r.arrival_times[1] - r.arrival_times[0]);
    };
    const double c1 = speed(0.01, 0.005), c2 = speed(0.005, 0.0025);
    CHECK(c1 == Approx(0.2122).margin(0.0005));
    CHECK(c2 == Approx(0.2113).margin(0.0005));
    CHECK(c2 < c1);
}

TEST_CASE("HH_2: with u = 1000 (R literally in ohm cm) no wave forms", "[hh][HH-2]") {
    HhParameters p;
    p.cable_unit_factor = 1000.0;
    HhCableOptions o = hh1_options(0.01, 0.01);
    const HhCableResult r = solve_cable(p, o);
    CHECK(r.peak_V < 5.0);
    CHECK(r.peak_V == Approx(1.23).margin(0.01));  // SPEC.md §1.2: max V = 1.23 mV
    for (Index k = 0; k < r.arrival_times.size(); ++k) CHECK(std::isnan(r.arrival_times[k]));
}

TEST_CASE("HH: outputs agree: arrivals vs the probe history, snapshots vs probes, stimulus schedule",
          "[hh][outputs]") {
    HhCableOptions o = hh1_options(0.02, 0.02);
    o.t_end = 6.0;
    o.probe_x = {0.0, 1.0};
    o.arrival_x = {1.0};
    o.snapshot_times = {0.0, 3.0, 6.0};
    const HhCableResult r = solve_cable({}, o);
    REQUIRE(r.t.size() == 301);
    REQUIRE(r.probe_V.rows() == 301);
    CrossingOptions co;
    co.level = 50.0;
    co.direction = CrossingDirection::Up;
    co.interpolate = true;
    std::vector<double> hist(301);
    for (int n = 0; n < 301; ++n) hist[n] = r.probe_V(n, 1);
    const auto ev = detect_crossings(r.t.data(), hist.data(), 301, co);
    REQUIRE(!ev.empty());
    CHECK(r.arrival_times[0] == ev[0]);
    CHECK(r.snapshot_steps[1] == 150);
    CHECK(r.snapshots(1, 50) == r.probe_V(150, 1));
    CHECK(r.snapshots(0, 0) == 0.0);
    CHECK(r.peak_V == r.peak_per_node.maxCoeff());
    CHECK(r.peak_per_node[50] == *std::max_element(hist.begin(), hist.end()));
    CHECK(r.iterations.size() == 300);
    // The source is on for round(Ts/dt) = 10 steps: V(0) rises through all of them.
    for (int n = 1; n <= 10; ++n) CHECK(r.probe_V(n, 0) > r.probe_V(n - 1, 0));
}

TEST_CASE("HH: a progress callback that returns false stops the run early", "[hh][outputs]") {
    HhCableOptions o = hh1_options(0.05, 0.01);
    o.t_end = 10.0;
    o.probe_x = {0.0};
    long calls = 0;
    const ProgressFn progress = [&](long done, long total) {
        ++calls;
        CHECK(total == 1000);
        return done < 512;
    };
    const HhCableResult r = solve_cable({}, o, progress);
    CHECK(calls == 2);
    CHECK(r.steps_done == 512);
    CHECK(r.t.size() == 513);
    CHECK(r.probe_V.rows() == 513);
}

// --- Crank-Nicolson (Hines' staggered scheme, issue #14) ----------------------------

namespace {

// Independent reference for one staggered Crank-Nicolson step: a dense matrix
// for the full CN equation (not the half-step form the kernel uses), Eigen LU,
// then the exact exponential gate update with the one-function-per-rate
// reference rates and std::exp.
HhCableState dense_cn_step(const HhCableState& s0, const HhParameters& p, double dx, double dt, double Is) {
    const Index N = s0.V.size();
    const double k = cable_kappa(p) / (dx * dx);
    MatrixXd L = MatrixXd::Zero(N, N);  // kappa V_xx with the ghost nodes
    for (Index i = 0; i < N; ++i) {
        L(i, i) = -2 * k;
        if (i == 0) {
            L(0, 1) = 2 * k;
        } else if (i == N - 1) {
            L(i, i - 1) = 2 * k;
        } else {
            L(i, i - 1) = L(i, i + 1) = k;
        }
    }
    VectorXd pv(N), qv(N);
    for (Index i = 0; i < N; ++i) {
        const double gna = p.g_Na * std::pow(s0.m[i], 3) * s0.h[i], gk = p.g_K * std::pow(s0.n[i], 4);
        pv[i] = gna + gk + p.g_L;
        qv[i] = gna * p.E_Na + gk * p.E_K + p.g_L * p.E_L;
    }
    // C (V1 - V0)/dt = L (V1 + V0)/2 - p (V1 + V0)/2 + q + source
    const MatrixXd A = (p.C / dt) * MatrixXd::Identity(N, N) - 0.5 * L + 0.5 * MatrixXd(pv.asDiagonal());
    VectorXd b = (p.C / dt) * s0.V + 0.5 * (L * s0.V) - 0.5 * pv.cwiseProduct(s0.V) + qv;
    b[0] += Is / (M_PI * p.a * dx);
    HhCableState out = s0;
    out.V = A.partialPivLu().solve(b);
    auto gate = [dt](double y, double a, double bb) {
        const double inf = a / (a + bb);
        return inf + (y - inf) * std::exp(-dt * (a + bb));
    };
    for (Index i = 0; i < N; ++i) {
        const double V = out.V[i];
        out.n[i] = gate(s0.n[i], alpha_n(V), beta_n(V));
        out.m[i] = gate(s0.m[i], alpha_m(V), beta_m(V));
        out.h[i] = gate(s0.h[i], alpha_h(V), beta_h(V));
    }
    return out;
}

}  // namespace

TEST_CASE("HH CN: one staggered Crank-Nicolson step matches a dense reference", "[hh][cn]") {
    HhParameters p;
    HhCableState s = resting_state(41);
    for (Index i = 0; i < 41; ++i) {
        s.V[i] = 60.0 * std::exp(-0.01 * i * i);  // a depolarised bump with gates off equilibrium
        s.m[i] = 0.05 + 0.02 * i;
        s.h[i] = 0.6 - 0.01 * i;
    }
    // dt = 0.05: the fast path; dt = 2: dt (alpha + beta) > 8 at some nodes, the exact path.
    for (double dt : {0.05, 2.0}) {
        HhCableState t = s;
        const HhCableState ref = dense_cn_step(t, p, 0.01, dt, 10.0);
        StepWorkspace w;
        cable_step_cn(t, p, 0.01, dt, 10.0, w, 0);
        CHECK((t.V - ref.V).cwiseAbs().maxCoeff() < 1e-9);
        CHECK((t.n - ref.n).cwiseAbs().maxCoeff() < 1e-12);
        CHECK((t.m - ref.m).cwiseAbs().maxCoeff() < 1e-12);
        CHECK((t.h - ref.h).cwiseAbs().maxCoeff() < 1e-12);
    }
}

TEST_CASE("HH CN: the exact half steps are inverse to each other and fix the equilibrium", "[hh][cn]") {
    HhCableState s = resting_state(5);
    const double V0[5] = {-20.0, 10.0, 25.0, 60.0, 110.0};
    for (Index i = 0; i < 5; ++i) s.V[i] = V0[i];
    const HhCableState s0 = s;
    advance_gates_exactly(s, 0.005);
    CHECK((s.m - s0.m).cwiseAbs().maxCoeff() > 1e-3);  // it moved
    advance_gates_exactly(s, -0.005);
    CHECK((s.n - s0.n).cwiseAbs().maxCoeff() < 1e-14);
    CHECK((s.m - s0.m).cwiseAbs().maxCoeff() < 1e-14);
    CHECK((s.h - s0.h).cwiseAbs().maxCoeff() < 1e-14);
    HhCableState rest = resting_state(3);
    advance_gates_exactly(rest, 0.5);
    CHECK(rest.n[1] == Approx(gate_equilibrium(0.0).n).epsilon(1e-14));
}

TEST_CASE("HH CN: a run takes one solve per step, keeps the gates in [0, 1] and conducts at 0.2103",
          "[hh][cn]") {
    HhCableOptions o = hh1_options(0.01, 0.02);
    o.scheme = HhScheme::CrankNicolson;
    const HhCableResult r = solve_cable({}, o);
    CHECK(r.steps_done == 600);
    CHECK(std::all_of(r.iterations.begin(), r.iterations.end(), [](std::int32_t k) { return k == 1; }));
    for (const VectorXd* g : {&r.final_state.n, &r.final_state.m, &r.final_state.h})
        CHECK((g->minCoeff() >= 0.0 && g->maxCoeff() <= 1.0));
    // Within 0.2 % of the converged 0.21029 cm/ms (Richardson limit, bench/bench_hh.py) at dt = 0.02,
    // where backward Euler is +2 %.
    const double c = 1.0 / (r.arrival_times[3] - r.arrival_times[2]);
    CHECK(c == Approx(0.21029).epsilon(0.002));
}
