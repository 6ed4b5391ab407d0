// excitation/fitzhugh_nagumo: SPEC.md §1.3 kernels and the FHN rows of §12.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/excitation/fitzhugh_nagumo.hpp"

using namespace myoscale;
using namespace myoscale::excitation;
using Catch::Matchers::Contains;

namespace {

const FhnParameters S1 = fhn_parameter_set("S1");

/// §1.3 test problem: [0, 50], dx = 0.1, V0 = -2 on [0, 10], 1.2 beyond.
VectorXd front_initial_state() {
    VectorXd v(501);
    for (Index m = 0; m < 501; ++m) v[m] = m <= 100 ? -2.0 : 1.2;
    return v;
}

CableOptions frozen_options(CableScheme s, double dt, double t_end) {
    CableOptions o;
    o.scheme = s;
    o.dx = 0.1;
    o.dt = dt;
    o.t_end = t_end;
    o.frozen_w = true;
    o.w_frozen = rest_state(S1).w;
    return o;
}

double speed(const CableResult& r, double ta, double tb) {
    const VectorXd a = r.snapshots_v.row(0).transpose(), b = r.snapshots_v.row(1).transpose();
    return (front_position(b.data(), b.size(), 0.1) - front_position(a.data(), a.size(), 0.1)) / (tb - ta);
}

}  // namespace

TEST_CASE("FHN_R: rest state of S1, S2, S3", "[fhn][FHN-R]") {
    for (const char* name : {"S1", "S2", "S3"}) {
        const auto r = rest_state(fhn_parameter_set(name));
        CHECK(r.v == Approx(1.199408).margin(1e-6));
        CHECK(r.w == Approx(-0.624260).margin(1e-6));
    }
    CHECK_THROWS_AS(fhn_parameter_set("S4"), InputError);
}

TEST_CASE("FHN_C: frozen roots and front speed", "[fhn][FHN-C]") {
    const double wr = rest_state(S1).w;
    const auto r = frozen_roots(S1, wr);
    CHECK(r[0] == Approx(-1.985729).margin(1e-5));
    CHECK(r[1] == Approx(0.786321).margin(1e-5));
    CHECK(r[2] == Approx(1.199408).margin(1e-5));
    CHECK(front_speed_frozen(S1, wr) == Approx(0.96304).margin(1e-5));
    CHECK_THROWS_AS(frozen_roots(S1, 5.0), InputError);  // one real root: no front
}

TEST_CASE("real_cubic_roots: one, two (double) and three real roots", "[fhn]") {
    auto r3 = real_cubic_roots(1.0, -6.0, 11.0, -6.0);  // (x-1)(x-2)(x-3)
    REQUIRE(r3.size() == 3);
    CHECK(r3[0] == Approx(1.0).margin(1e-12));
    CHECK(r3[1] == Approx(2.0).margin(1e-12));
    CHECK(r3[2] == Approx(3.0).margin(1e-12));
    auto r1 = real_cubic_roots(1.0, 0.0, 1.0, -2.0);  // x^3 + x - 2 = (x-1)(x^2+x+2)
    REQUIRE(r1.size() == 1);
    CHECK(r1[0] == Approx(1.0).margin(1e-12));
    CHECK_THROWS_AS(real_cubic_roots(0.0, 1.0, 1.0, 1.0), InputError);
}

TEST_CASE("FHN_B: naive and refined FTCS bounds on S1 and S3", "[fhn][FHN-B]") {
    CHECK(heat_equation_dt(S1.c1, 0.1) == Approx(0.005).epsilon(1e-14));
    CHECK(max_abs_reaction_derivative(S1, -2.0, 1.2) == Approx(3.0).epsilon(1e-14));
    CHECK(ftcs_stability_bound(S1.c1, 0.1, 3.0) == Approx(2.0 / 403.0).epsilon(1e-14));
    const auto S3 = fhn_parameter_set("S3");
    CHECK(heat_equation_dt(S3.c1, 0.1) == Approx(5e-4).epsilon(1e-14));
    CHECK(ftcs_stability_bound(S3.c1, 0.1, max_abs_reaction_derivative(S3, -2.0, 1.2)) ==
          Approx(2.0 / 4030.0).epsilon(1e-14));
    CHECK(max_abs_reaction_derivative(S1, -0.5, 0.5) == Approx(1.0));  // interior extremum at V = 0
    CHECK_THROWS_AS(heat_equation_dt(1.0, 0.0), InputError);
    CHECK_THROWS_AS(ftcs_stability_bound(1.0, NAN, 3.0), InputError);
    CHECK_THROWS_AS(max_abs_reaction_derivative(S1, 1.0, -1.0), InputError);
}

TEST_CASE("FHN_EIG: minimum eigenvalues of I - dt Lap_N - dt diag(1 - V0^2)", "[fhn][FHN-EIG]") {
    const VectorXd v0 = front_initial_state();
    std::vector<double> fp(v0.size());
    for (Index m = 0; m < v0.size(); ++m) fp[m] = fhn_reaction_dv(S1, v0[m]);
    const double dts[] = {0.005, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0};
    const double expected[] = {1.0022, 1.0088, 1.0221, 1.0441, 1.1104, 1.2207, 1.4415};
    for (int k = 0; k < 7; ++k)
        CHECK(btcs_min_eigenvalue(1.0, 0.1, dts[k], fp.data(), v0.size()) == Approx(expected[k]).margin(1e-4));
}

TEST_CASE("symmetric_tridiagonal_min_eigenvalue: discrete Laplacian", "[fhn]") {
    // tridiag(-1, 2, -1) of size n: eigenvalues 2 - 2 cos(k pi/(n+1)).
    const int n = 50;
    const std::vector<double> d(n, 2.0), e(n - 1, -1.0);
    const double pi = std::acos(-1.0);
    CHECK(symmetric_tridiagonal_min_eigenvalue(d, e) == Approx(2.0 - 2.0 * std::cos(pi / (n + 1))).margin(1e-13));
    // Neumann Lap_N (symmetrised): the constant mode gives eigenvalue exactly 1 of I - dt Lap_N.
    std::vector<double> zero(n, 0.0);
    CHECK(btcs_min_eigenvalue(1.0, 0.1, 0.3, zero.data(), n) == Approx(1.0).margin(1e-12));
    CHECK(btcs_min_eigenvalue(1.0, 0.1, 0.3, zero.data(), 2) == Approx(1.0).margin(1e-12));
}

TEST_CASE("neumann_heat_factor solves I - mu Lap_N", "[fhn][tridiagonal]") {
    for (int n : {2, 3, 7, 8}) {  // one-sided below 4, twisted above
        std::vector<double> x(n), y(n);
        for (int i = 0; i < n; ++i) x[i] = std::sin(1.0 + i);
        const double mu = 3.7;  // I - mu Lap_N, Neumann rows
        for (int i = 0; i < n; ++i) {
            const double l = i == 0 ? 2 * (x[1] - x[0]) : i == n - 1 ? 2 * (x[n - 2] - x[n - 1]) : x[i - 1] - 2 * x[i] + x[i + 1];
            y[i] = x[i] - mu * l;
        }
        neumann_heat_factor(n, mu).solve(y.data());
        for (int i = 0; i < n; ++i) CHECK(y[i] == Approx(x[i]).margin(1e-12));
    }
}

TEST_CASE("fhn_ftcs_step: one step by hand, Neumann ends, source, non-finite detection", "[fhn][ftcs]") {
    const std::vector<double> v = {1.0, 0.5, -0.5, 2.0}, w = {0.1, 0.2, -0.3, 0.0};
    std::vector<double> vo(4), wo(4);
    const double dt = 0.01, dx = 0.5, r = S1.c1 / (dx * dx);
    REQUIRE(fhn_ftcs_step(S1, dt, dx, v.data(), w.data(), vo.data(), wo.data(), 4, nullptr, 0, -10.0) == -1);
    auto f = [&](int m) { return fhn_reaction(S1, v[m], w[m]); };
    CHECK(vo[0] == Approx(v[0] + dt * (r * 2 * (v[1] - v[0]) + f(0) - 10.0)));
    CHECK(vo[1] == Approx(v[1] + dt * (r * (v[0] - 2 * v[1] + v[2]) + f(1))));
    CHECK(vo[3] == Approx(v[3] + dt * (r * 2 * (v[2] - v[3]) + f(3))));
    CHECK(wo[2] == Approx(w[2] + dt * fhn_recovery(S1, v[2], w[2])));
    // Frozen W: W is neither read nor written.
    const double wf = -0.6;
    REQUIRE(fhn_ftcs_step(S1, dt, dx, v.data(), nullptr, vo.data(), nullptr, 4, &wf, -1, 0.0) == -1);
    CHECK(vo[2] == Approx(v[2] + dt * (r * (v[1] - 2 * v[2] + v[3]) + fhn_reaction(S1, v[2], wf))));
    std::vector<double> vbad = {1.0, 1e200, 1.0, 1.0};
    CHECK(fhn_ftcs_step(S1, dt, dx, vbad.data(), nullptr, vo.data(), nullptr, 4, &wf, -1, 0.0) == 1);
}

TEST_CASE("fhn_pc_step and fhn_btcs_newton_step solve the BTCS equations", "[fhn][pc][btcs]") {
    const Index n = 21;
    const double dt = 0.05, dx = 0.1, wf = rest_state(S1).w;
    std::vector<double> v0(n), work(6 * n);
    for (Index m = 0; m < n; ++m) v0[m] = m < 10 ? -2.0 : 1.2;
    std::vector<double> vb = v0, vp = v0;
    ImplicitSettings s;
    const int itb = fhn_btcs_newton_step(S1, dt, dx, vb.data(), nullptr, n, &wf, 0, -1.0, s, work.data());
    const TridiagonalFactor heat = neumann_heat_factor(n, S1.c1 * dt / (dx * dx));
    const int itp = fhn_pc_step(S1, dt, dx, heat, vp.data(), nullptr, n, &wf, 0, -1.0, s, work.data());
    CHECK(itb >= 2);
    CHECK(itb <= 6);
    CHECK(itp >= 2);
    // Both satisfy R(V) = V - V^n - dt (c1 Lap_N V + f(V) + src) = 0 (frozen W: the same fixed point).
    const double r = S1.c1 / (dx * dx);
    for (Index m = 0; m < n; ++m) {
        const double lap = m == 0 ? 2 * (vb[1] - vb[0]) : m == n - 1 ? 2 * (vb[n - 2] - vb[n - 1]) : vb[m - 1] - 2 * vb[m] + vb[m + 1];
        const double res = vb[m] - v0[m] - dt * (r * lap + fhn_reaction(S1, vb[m], wf) + (m == 0 ? -1.0 : 0.0));
        CHECK(std::abs(res) < 1e-9);
        CHECK(vp[m] == Approx(vb[m]).margin(1e-9));
    }
    // Active W in BTCS: backward Euler after V.
    std::vector<double> v = v0, w(n, wf);
    fhn_btcs_newton_step(S1, dt, dx, v.data(), w.data(), n, nullptr, -1, 0.0, s, work.data());
    for (Index m = 0; m < n; ++m) CHECK(w[m] == Approx(wf + dt * fhn_recovery(S1, v[m], w[m])).margin(1e-12));
    // The iteration caps raise SolverError.
    ImplicitSettings one;
    one.max_iterations = 1;
    std::vector<double> vc = v0;
    CHECK_THROWS_AS(fhn_btcs_newton_step(S1, dt, dx, vc.data(), nullptr, n, &wf, -1, 0.0, one, work.data()),
                    SolverError);
    vc = v0;
    CHECK_THROWS_AS(fhn_pc_step(S1, dt, dx, heat, vc.data(), nullptr, n, &wf, -1, 0.0, one, work.data()), SolverError);
}

TEST_CASE("FHN_E1: FTCS frozen-W front speed 0.9615 at dt = 0.0045", "[fhn][FHN-E1]") {
    auto o = frozen_options(CableScheme::Ftcs, 0.0045, 9.0);
    o.snapshot_times = {6.75, 9.0};  // steps 1500, 2000
    const auto r = solve_cable(S1, o, front_initial_state(), VectorXd());
    CHECK(speed(r, 6.75, 9.0) == Approx(0.9615).margin(0.005));
}

TEST_CASE("FHN_E2: refined bound separates bounded and saw-tooth runs", "[fhn][FHN-E2]") {
    auto sawtooth = [](double dt) {
        auto o = frozen_options(CableScheme::Ftcs, dt, 10.0);  // round(10/dt) = floor(10/dt) for both dt
        o.allow_unstable = true;
        const auto r = solve_cable(S1, o, front_initial_state(), VectorXd());
        double m = 0.0;
        for (Index i = 1; i + 1 < r.v_final.size(); ++i)
            m = std::max(m, std::abs(r.v_final[i + 1] - 2 * r.v_final[i] + r.v_final[i - 1]));
        return m;
    };
    CHECK(sawtooth(4.96e-3) < 0.01);
    CHECK(sawtooth(4.97e-3) > 0.1);
    CHECK(4.97e-3 < heat_equation_dt(1.0, 0.1));  // the naive bound calls both stable
}

TEST_CASE("FHN_E3: dt = 0.0055 is refused, and blows up when allowed", "[fhn][FHN-E3]") {
    auto o = frozen_options(CableScheme::Ftcs, 0.0055, 0.5);
    CHECK_THROWS_AS(solve_cable(S1, o, front_initial_state(), VectorXd()), StabilityError);
    CHECK_THROWS_WITH(solve_cable(S1, o, front_initial_state(), VectorXd()), Contains("stable choice is dt"));
    o.allow_unstable = true;
    for (Index m = 0; m < 501; ++m) o.probe_nodes.push_back(m);
    const auto r = solve_cable(S1, o, front_initial_state(), VectorXd());
    REQUIRE(r.diverged_at_step > 0);
    CHECK(r.diverged_at_step * 0.0055 < 0.5);
    CHECK(r.probe_v.rows() == r.steps_done + 1);
    CHECK(r.probe_v.allFinite());
    CHECK(r.probe_v.cwiseAbs().maxCoeff() > 5.0);
}

TEST_CASE("FHN_PC: speed in [0.96, 0.99], <= 20 iterations, no convergence at dt = 0.1", "[fhn][FHN-PC]") {
    auto o = frozen_options(CableScheme::PredictorCorrector, 0.02, 10.0);
    o.snapshot_times = {8.0, 10.0};
    const auto r = solve_cable(S1, o, front_initial_state(), VectorXd());
    const double c = speed(r, 8.0, 10.0);
    CHECK(c >= 0.96);
    CHECK(c <= 0.99);
    CHECK(*std::max_element(r.iterations.begin(), r.iterations.end()) <= 20);
    auto o2 = frozen_options(CableScheme::PredictorCorrector, 0.1, 10.0);
    CHECK_THROWS_AS(solve_cable(S1, o2, front_initial_state(), VectorXd()), SolverError);
}

TEST_CASE("FHN_BE: BTCS-Newton speeds 0.986 and 1.100", "[fhn][FHN-BE]") {
    const double dts[] = {0.1, 0.5}, expected[] = {0.986, 1.100};
    for (int k = 0; k < 2; ++k) {
        auto o = frozen_options(CableScheme::BtcsNewton, dts[k], 10.0);
        o.snapshot_times = {8.0, 10.0};
        const auto r = solve_cable(S1, o, front_initial_state(), VectorXd());
        CHECK(speed(r, 8.0, 10.0) == Approx(expected[k]).margin(0.005));
        CHECK(*std::max_element(r.iterations.begin(), r.iterations.end()) <= 5);
    }
}

TEST_CASE("FHN_PP: reaction-only S2 firing and threshold", "[fhn][FHN-PP]") {
    const auto S2 = fhn_parameter_set("S2");
    const double wr = rest_state(S2).w;
    CHECK(fhn_reaction_only(S2, 0.6, wr, 30.0).min_v == Approx(-1.44).margin(0.01));
    CHECK(fhn_reaction_only(S2, 0.65, wr, 30.0).min_v == Approx(0.58).margin(0.01));
    CHECK(fhn_reaction_only(S2, 0.7, wr, 30.0).min_v == Approx(0.68).margin(0.01));
    CHECK(fhn_firing_threshold(S2, wr, 0.6, 0.65, 30.0, 1e-6, 0.0) == Approx(0.6023).margin(0.002));
    CHECK_THROWS_AS(fhn_firing_threshold(S2, wr, 0.65, 0.7, 30.0, 1e-6, 0.0), InputError);
}

TEST_CASE("Dormand-Prince integrates the linearised decay accurately", "[fhn][ode]") {
    // c3 tiny and c4 = 0: dV/dt ~ -V (c2 = -1), exact V0 exp(-t).
    FhnParameters p = S1;
    p.c2 = -1.0;
    p.c3 = 1e-300;
    p.c4 = 0.0;
    const auto tr = fhn_reaction_only(p, 1.0, 0.0, 2.0);
    CHECK(tr.t.back() == Approx(2.0));
    CHECK(tr.v.back() == Approx(std::exp(-2.0)).epsilon(1e-8));
}

TEST_CASE("FHN_ST: stimulated cable fires at -800 and -600, not at -580/-500", "[fhn][FHN-ST]") {
    const auto rs = rest_state(S1);
    auto arrival = [&](double Is, CableScheme s, StimulusMode mode) {
        CableOptions o;
        o.scheme = s;
        o.dx = 0.05;
        o.dt = 0.02;
        o.t_end = 30.0;              // 1500 steps
        o.stimulus_current = Is;
        o.stimulus_duration = 0.1;   // 5 steps
        o.stimulus_mode = mode;
        o.probe_nodes = {200};
        const auto r = solve_cable(S1, o, VectorXd::Constant(401, rs.v), VectorXd::Constant(401, rs.w));
        for (Index k = 1; k <= r.steps_done; ++k)
            if (r.probe_v(k, 0) < 0) return k * 0.02;
        return -1.0;
    };
    CHECK(arrival(-800, CableScheme::BtcsNewton, StimulusMode::EndNode) == Approx(12.48).margin(0.3));
    CHECK(arrival(-800, CableScheme::PredictorCorrector, StimulusMode::EndNode) == Approx(12.48).margin(0.3));
    CHECK(arrival(-600, CableScheme::BtcsNewton, StimulusMode::EndNode) == Approx(16.88).margin(0.3));
    CHECK(arrival(-600, CableScheme::PredictorCorrector, StimulusMode::EndNode) > 0);
    CHECK(arrival(-580, CableScheme::PredictorCorrector, StimulusMode::EndNode) < 0);
    CHECK(arrival(-500, CableScheme::BtcsNewton, StimulusMode::EndNode) < 0);
    CHECK(arrival(-500, CableScheme::BtcsNewton, StimulusMode::NodeSource) > 0);
}

TEST_CASE("solve_cable: bad input", "[fhn][input]") {
    const VectorXd v0 = VectorXd::Constant(11, 1.2);
    auto o = frozen_options(CableScheme::PredictorCorrector, 0.01, 0.1);
    auto bad = o;
    bad.dt = 0.0;
    CHECK_THROWS_AS(solve_cable(S1, bad, v0, VectorXd()), InputError);
    bad = o;
    bad.dx = NAN;
    CHECK_THROWS_AS(solve_cable(S1, bad, v0, VectorXd()), InputError);
    bad = o;
    bad.probe_nodes = {11};
    CHECK_THROWS_AS(solve_cable(S1, bad, v0, VectorXd()), InputError);
    bad = o;
    bad.snapshot_times = {0.11};  // step 11 of 10
    CHECK_THROWS_AS(solve_cable(S1, bad, v0, VectorXd()), InputError);
    bad = o;
    bad.frozen_w = false;  // w0 of the wrong length
    CHECK_THROWS_AS(solve_cable(S1, bad, v0, VectorXd::Zero(3)), InputError);
    CHECK_THROWS_AS(solve_cable(S1, o, VectorXd::Constant(1, 1.2), VectorXd()), InputError);
    VectorXd vnan = v0;
    vnan[3] = NAN;
    CHECK_THROWS_AS(solve_cable(S1, o, vnan, VectorXd()), InputError);
    // Non-finite blow-up in a normal FTCS run: NumericalError naming step and node.
    auto f = frozen_options(CableScheme::Ftcs, 0.004, 1.0);
    VectorXd vbig = v0;
    vbig[4] = 1e3;
    CHECK_THROWS_AS(solve_cable(S1, f, vbig, VectorXd()), NumericalError);
    CHECK_THROWS_WITH(solve_cable(S1, f, vbig, VectorXd()), Contains("node") && Contains("step"));
}

TEST_CASE("fhn_ftcs_interior updates only [begin, end) and matches the full step there", "[fhn][ftcs]") {
    const Index n = 12;
    std::vector<double> v(n), w(n), vo_full(n), wo_full(n), vo(n, 99.0), wo(n, 99.0);
    for (Index m = 0; m < n; ++m) {
        v[m] = std::cos(0.7 * m);
        w[m] = -0.5 + 0.01 * m;
    }
    fhn_ftcs_step(S1, 0.004, 0.1, v.data(), w.data(), vo_full.data(), wo_full.data(), n, nullptr, -1, 0.0);
    REQUIRE(fhn_ftcs_interior(S1, 0.004, 0.1, v.data(), w.data(), vo.data(), wo.data(), 3, 9, nullptr) == -1);
    for (Index m = 0; m < n; ++m) {
        if (m >= 3 && m < 9) {
            CHECK(vo[m] == vo_full[m]);
            CHECK(wo[m] == wo_full[m]);
        } else {
            CHECK(vo[m] == 99.0);  // untouched: ends and junctions belong to the caller
        }
    }
    CHECK_THROWS_AS(fhn_ftcs_interior(S1, 0.004, 0.1, v.data(), w.data(), vo.data(), wo.data(), 0, 5, nullptr),
                    InputError);
}
