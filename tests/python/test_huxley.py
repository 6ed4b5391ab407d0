"""myoscale.crossbridge: Huxley two-state cross-bridge model (SPEC.md §5; HX-A, HX-FTFS, HX-CL, HX-ISO)."""
import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

import myoscale
from myoscale import InputError, StabilityError
from myoscale import crossbridge as cb

X = np.arange(-250, 251) * 0.02  # SPEC.md §5.2 grid, x_m = (m - 250) dx


# --------------------------------------------------------------------------- HX-A


def test_HX_A_steady_state_matches_analytic():
    assert abs(cb.q1_steady(10.0) - 0.270882) < 1e-5
    assert abs(cb.q0_steady(10.0) - 0.764503) < 1e-5
    ns = cb.steady_state(np.array([0.0, 0.5, -0.1]), 10.0)
    np.testing.assert_allclose(ns, [0.829429, 0.760089, 0.354510], atol=1e-5)
    # SPEC quotes V_max to 3 decimals: agreement to half a unit of the last digit
    # (the literal 1e-5 check is the xfail test below); V_max is a root to round-off.
    assert round(cb.max_shortening_velocity(), 3) == 44.340
    assert abs(cb.q1_steady(cb.max_shortening_velocity())) < 1e-14


@pytest.mark.xfail(strict=True, reason="measured V_max = 44.340296 (root of eq 4.11 to round-off); SPEC quotes "
                                       "44.340 to 3 decimals, so the row tolerance 1e-5 cannot hold literally")
def test_HX_A_v_max_to_the_row_tolerance_1e_5():
    assert abs(cb.max_shortening_velocity() - 44.340) < 1e-5


def test_HX_A_q0_analytic_agrees_with_quadrature_of_the_steady_state():
    # Gauss-Legendre on each smooth piece, [-5, 0] and [0, 1] (n_s = 0 beyond r).
    s, w = np.polynomial.legendre.leggauss(120)
    q0 = q1 = 0.0
    for a, b in ((-5.0, 0.0), (0.0, 1.0)):
        x = 0.5 * (a + b) + 0.5 * (b - a) * s
        ns = cb.steady_state(x, 10.0)
        q0 += 0.5 * (b - a) * np.dot(w, ns)
        q1 += 0.5 * (b - a) * np.dot(w, x * ns)
    assert abs(q0 - cb.q0_steady(10.0)) < 1e-9
    assert abs(q1 - cb.q1_steady(10.0)) < 1e-9


def test_HX_A_force_velocity_ratios_table():
    v = np.array([1, 2, 5, 10, 20, 30, 40.0])
    want = [0.95744, 0.91433, 0.78359, 0.59181, 0.33675, 0.17229, 0.04735]
    np.testing.assert_allclose(cb.force_velocity(v), want, atol=1e-5)
    assert abs(cb.q1_steady(0.0) - 0.457717) < 1e-5
    assert abs(cb.q0_steady(0.0) - 0.915433) < 1e-5


def test_HX_A_hill_fit_a_H():
    fit = cb.fit_hill()
    assert fit.v.size == 200
    assert fit.v[0] == 0.5 and abs(fit.v[-1] - 0.99 * fit.v_max) < 1e-12
    assert abs(fit.a_h - 0.743) < 2e-3
    assert abs(fit.max_residual - 0.016) < 1e-3
    # Fitting only the seven tabulated v gives 0.765 (SPEC.md §5.2).
    assert abs(cb.fit_hill(v=[1, 2, 5, 10, 20, 30, 40]).a_h - 0.765) < 2e-3


def test_hill_fit_is_plottable_headless():
    from myoscale.plots.crossbridge import plot_force_velocity

    fit = cb.fit_hill(n_samples=50)
    ax = plot_force_velocity(fit)
    assert len(ax.lines) == 2
    np.testing.assert_allclose(ax.lines[1].get_ydata(), cb.hill_relation(fit.v, fit.v_max, fit.a_h))


def test_hill_relation_endpoints():
    assert cb.hill_relation(0.0, 44.0, 0.7) == 1.0
    assert cb.hill_relation(44.0, 44.0, 0.7) == 0.0


# --------------------------------------------------------------------------- rates, bounds


def test_rates_on_the_exact_grid():
    f, g = cb.rates(X)
    assert X[250] == 0.0 and X[300] == 1.0
    assert f[250] == 0.0 and g[250] == 0.0 and f[300] == 43.3
    assert np.all(g[:250] == 85.0)
    assert g[350] == pytest.approx(4.0 * 2 + 10.0)  # x = 2: g1 x/r + g3 (x/r - 1)
    _, g_alt = cb.rates(2.0, cb.huxley_parameters(g3_form="proportional"))
    assert g_alt == pytest.approx(20.0)


def test_overlap_factor_eq_3_22():
    np.testing.assert_allclose(cb.overlap_factor([0.5, 0.8, 1.0, 1.4, 1.9]), [0, 0.75, 1, 0.5, 0])
    assert cb.overlap_factor(1.0) == 1.0


def test_stability_bounds():
    assert cb.ftfs_stability_bound() == pytest.approx(2 / (2 * 10 / 0.02 + 85))
    assert abs(cb.ftfs_stability_bound() - 1.843e-3) < 1e-6
    assert cb.cfl_reference_step() == pytest.approx(0.002)
    assert cb.characteristic_stability_bound() == pytest.approx(2 / 85)
    assert cb.max_total_rate() == 85.0
    assert cb.ftfs_stability_bound(v=0.0) == pytest.approx(2 / 85)


def test_parameters_round_trip_as_plain_data():
    p = cb.huxley_parameters(g2=90.0, coupling="loose")
    d = p.as_dict()
    assert d["g2"] == 90.0 and set(d) == {"f1", "g1", "g2", "g3", "r", "f_prime", "g_prime", "huxley_C"}
    q = cb.huxley_parameters(p, g2=85.0)
    assert q == cb.huxley_parameters(coupling="loose") and q.coupling == "loose"
    assert q != cb.huxley_parameters() and q != cb.huxley_parameters(coupling="loose", g3_form="proportional")
    assert cb.max_total_rate(q) == 85.0 and cb.max_total_rate(p) == 90.0
    assert cb.huxley_parameters(myoscale.Parameters("huxley", g2=90.0), coupling="loose") == p
    assert cb.huxley_parameters({"g2": 90.0, "coupling": "loose"}).coupling == "loose"


def test_step_count_rounds_half_up():
    assert cb.step_count(0.4, 0.0019) == 211
    assert cb.step_count(0.2, 0.03) == 7
    assert cb.step_count(0.2, 0.001) == 200


def test_parameters_are_documented_data():
    info = {row.name: row for row in myoscale.parameters.parameter_info("huxley")}
    for name in ("f1", "g1", "g2", "g3", "r", "f_prime", "g_prime", "huxley_C"):
        assert name in info and info[name].source.startswith("SPEC.md") and info[name].unit
    assert cb.huxley_parameters().g3_form == "linear" and cb.huxley_parameters().coupling == "strong"
    assert cb.plateau() == pytest.approx(43.3 / 47.3)


# --------------------------------------------------------------------------- HX-FTFS


@pytest.mark.parametrize("dt", [0.001, 0.0018])
def test_HX_FTFS_stable_steps_stay_bounded(dt):
    run = cb.solve_ftfs(10.0, dt, 0.4)
    assert not run.above_bound
    assert run.max_abs_at(0.4) <= 1.0
    assert run.max_abs_at(0.2) == pytest.approx(0.8272, abs=1e-4)
    assert abs(run.q1[run.level(0.2)] - 0.27860) < 1e-4
    assert np.abs(run.n - cb.steady_state(X, 10.0)).max() == pytest.approx(0.079, abs=5e-4)


def test_HX_FTFS_0_0019_is_unstable():
    with pytest.raises(StabilityError, match="stability bound"):
        cb.solve_ftfs(10.0, 0.0019, 0.4)
    run = cb.solve_ftfs(10.0, 0.0019, 0.4, allow_unstable=True)
    assert run.above_bound and not run.diverged
    assert run.max_abs_at(0.4) > 2 * run.max_abs_at(0.2)
    assert run.max_abs_at(0.2) == pytest.approx(0.8272, abs=1e-4)
    assert run.max_abs_at(0.4) == pytest.approx(4.555, abs=1e-3)


def test_HX_FTFS_0_002_blows_up():
    run = cb.solve_ftfs(10.0, 0.002, 0.4, allow_unstable=True)
    assert run.max_abs_at(0.2) > 100
    assert run.max_abs_at(0.4) > 1e6


def test_HX_FTFS_steady_q1_does_not_depend_on_dt():
    q = [cb.solve_ftfs(10.0, dt, 0.2).q1[-1] for dt in (0.0005, 0.001, 0.0018)]
    for qi in q:
        assert abs(qi - 0.27860) < 1e-4


def test_HX_FTFS_refinement_converges_at_first_order():
    exact = cb.q1_steady(10.0)
    dxs = [0.04, 0.02, 0.01, 0.005, 0.0025]
    err = []
    for dx in dxs:
        run = cb.solve_ftfs(10.0, 0.9 * cb.ftfs_stability_bound(dx, 10.0), 0.4, dx=dx)
        err.append(abs(run.q1[-1] - exact))
    rates = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    assert len(rates) >= 3
    assert np.all(rates >= 0.9), rates
    assert np.all(rates <= 1.1), rates


def test_ftfs_divergence_returns_history_to_the_last_finite_state():
    run = cb.solve_ftfs(0.0, 0.1, 200.0, allow_unstable=True)
    assert run.diverged
    assert run.steps_done == run.diverged_at_step - 1
    assert run.t.size == run.steps_done + 1 and run.q1.size == run.t.size
    assert np.all(np.isfinite(run.n)) and np.all(np.isfinite(run.max_abs_n))
    with pytest.raises(InputError, match="diverged"):
        run.level(200.0)


def test_ftfs_snapshots_and_force():
    params = cb.huxley_parameters(huxley_C=2.5)
    run = cb.solve_ftfs(10.0, 0.001, 0.2, params=params, alpha=0.5, record_every=50)
    np.testing.assert_allclose(run.snapshot_t, [0, 0.05, 0.1, 0.15, 0.2])
    np.testing.assert_array_equal(run.snapshots[-1], run.n)
    np.testing.assert_allclose(run.force, 2.5 * 0.5 * run.q1)
    np.testing.assert_allclose(run.stiffness, 2.5 * run.q0)
    m = cb.moments(run.x, run.n)
    assert (m.q0, m.q1, m.q2) == pytest.approx((run.q0[-1], run.q1[-1], run.q2[-1]), rel=1e-12)
    assert cb.fibre_force(run.q1[-1], 0.5, params) == pytest.approx(run.force[-1])
    assert cb.fibre_stiffness(run.q0[-1], params) == pytest.approx(run.stiffness[-1])


def test_ftfs_analytic_steady_state_with_activation_and_overlap():
    # Generalised eq 4.10 (A' = alpha p f1/S, S = alpha f1 + g1 strong / f1 + g1 loose).
    exact = {}
    for coupling in ("strong", "loose"):
        p = cb.huxley_parameters(coupling=coupling)
        exact[coupling] = cb.q1_steady(10.0, p, alpha=0.6, overlap=0.8)
        err = []
        for dx in (0.01, 0.005):
            run = cb.solve_ftfs(10.0, 0.9 * cb.ftfs_stability_bound(dx, 10.0), 0.4, params=p, alpha=0.6,
                                overlap=0.8, dx=dx)
            err.append(abs(run.q1[-1] - exact[coupling]))
        assert err[1] < 2e-3 and np.log2(err[0] / err[1]) >= 0.9, err
    assert abs(exact["strong"] - exact["loose"]) > 0.01


# --------------------------------------------------------------------------- time-varying v


def _numpy_ftfs(F, G, v, dt, dx, steps, n0):
    """Independent NumPy oracle of eq 4.5 with the upwind side from the sign of v."""
    n = n0.copy()
    for j in range(steps):
        vj = v[j]
        nu = abs(vj) * dt / dx
        s = dt * (F * (1 - n) - G * n)
        new = n + s
        if vj > 0:
            new[:-1] += nu * (n[1:] - n[:-1])
            new[-1] = 0.0
        elif vj < 0:
            new[1:] += nu * (n[:-1] - n[1:])
            new[0] = 0.0
        n = new
    return n


def test_ftfs_time_varying_v_with_sign_changes_matches_a_numpy_oracle():
    dt, steps = 0.001, 400
    t = np.arange(steps) * dt
    v = 10.0 * np.sin(2 * np.pi * t / 0.15)  # changes sign 5 times
    run = cb.solve_ftfs(v, dt, steps * dt)
    f, g = cb.rates(X)
    ref = _numpy_ftfs(f, g, v, dt, 0.02, steps, np.zeros_like(X))
    np.testing.assert_allclose(run.n, ref, rtol=0, atol=1e-12)


def test_ftfs_constant_v_as_samples_equals_scalar_v():
    a = cb.solve_ftfs(10.0, 0.001, 0.1)
    b = cb.solve_ftfs(np.full(100, 10.0), 0.001, 0.1)
    np.testing.assert_array_equal(a.n, b.n)
    np.testing.assert_array_equal(a.q1, b.q1)


def test_ftfs_upwind_flip_is_exact_transport_at_unit_courant_number():
    # Pure transport (all rates 0) at nu = 1 is an exact shift: 8 steps with
    # v > 0 then 8 with v < 0 bring a bump back exactly, and Q0 is conserved.
    p = cb.huxley_parameters(f1=0, g1=0, g2=0, g3=0)
    dx, v, dt = 0.25, 8.0, 1 / 32  # v dt = dx exactly in binary
    x = np.arange(-20, 21) * dx
    bump = np.maximum(0.0, 1 - np.abs(x))
    vs = np.r_[np.full(8, v), np.full(8, -v)]
    assert dt == cb.ftfs_stability_bound(dx, v, p)
    run = cb.solve_ftfs(vs, dt, 16 * dt, params=p, dx=dx, n0=bump, record_every=8)
    np.testing.assert_allclose(run.snapshots[1], np.interp(x + 2.0, x, bump), atol=1e-15)
    np.testing.assert_allclose(run.n, bump, atol=1e-15)
    np.testing.assert_allclose(run.q0, run.q0[0], rtol=1e-14)


def test_ftfs_v_negative_is_the_mirror_image_of_v_positive():
    # Pure transport: the v < 0 run of the mirrored state is the mirror of the
    # v > 0 run, node for node (upwind side and inflow boundary both flip).
    p = cb.huxley_parameters(f1=0, g1=0, g2=0, g3=0)
    bump = np.exp(-((X - 1.3) / 0.4) ** 2) * (1 + 0.5 * np.sin(7 * X))
    right = cb.solve_ftfs(7.0, 0.0017, 0.3, params=p, n0=bump)
    left = cb.solve_ftfs(-7.0, 0.0017, 0.3, params=p, n0=bump[::-1])
    np.testing.assert_array_equal(left.n, right.n[::-1])
    np.testing.assert_allclose(left.q0, right.q0, rtol=1e-14)  # summed in mirrored order
    assert right.n[-1] == 0.0 and left.n[0] == 0.0


def test_ftfs_sign_change_converges_to_the_lengthening_steady_state():
    # v = +10 (shortening) until t = 0.3, then v = -10 (lengthening): the
    # inflow boundary moves to x_min and n relaxes to the analytic v < 0 state.
    dt = 0.001
    steps = cb.step_count(1.5, dt)
    v = np.where(np.arange(steps) * dt < 0.3, 10.0, -10.0)
    run = cb.solve_ftfs(v, dt, 1.5, record_every=300)
    np.testing.assert_allclose(run.snapshots[1], cb.solve_ftfs(10.0, dt, 0.3).n)
    assert run.n[0] == 0.0 and run.n[-1] > 0
    err = np.abs(run.n - cb.steady_state(X, -10.0)).max()
    assert err < 0.01  # first-order upwind at dx = 0.02 (0.0090 measured)


def test_ftfs_lengthening_refinement_converges_at_first_order():
    err = []
    for dx in (0.02, 0.01, 0.005):
        run = cb.solve_ftfs(-10.0, 0.9 * cb.ftfs_stability_bound(dx, 10.0), 1.2, dx=dx)
        err.append(np.abs(run.n - cb.steady_state(run.x, -10.0)).max())
    assert np.all(np.log2(np.array(err[:-1]) / np.array(err[1:])) >= 0.9)


# --------------------------------------------------------------------------- HX-CL


def test_HX_CL_characteristic_line_errors_and_stability():
    assert cb.characteristic_stability_bound() == pytest.approx(2 / 85)
    run = cb.solve_characteristic(10.0, 0.001, 0.2)
    # Output positions: feet -5 + (m + 1/4) dx shifted by -vT, inside [-5, 5].
    assert run.x.size == 500 and run.x[0] == pytest.approx(-4.995) and run.x[-1] <= 5.0
    np.testing.assert_allclose(np.diff(run.x), 0.02, atol=1e-12)
    err = np.abs(run.n - cb.steady_state(run.x, 10.0)).max()
    assert err < 0.05
    assert err == pytest.approx(0.032, abs=5e-4)
    bounded = cb.solve_characteristic(10.0, 0.02, 0.2)
    assert bounded.n.max() < 1.0
    assert bounded.n.max() == pytest.approx(0.912, abs=1e-3)
    with pytest.raises(StabilityError, match="2/max"):
        cb.solve_characteristic(10.0, 0.03, 0.2)
    unstable = cb.solve_characteristic(10.0, 0.03, 0.2, allow_unstable=True)
    assert unstable.n.max() > 5
    assert unstable.n.max() == pytest.approx(5.44, abs=1e-2)
    assert np.abs(unstable.n).max() == pytest.approx(7.36, abs=1e-2)


def test_characteristic_line_accepts_alpha_samples_and_plots():
    a = cb.solve_characteristic(10.0, 0.001, 0.2, alpha=0.7)
    b = cb.solve_characteristic(10.0, 0.001, 0.2, alpha=np.full(201, 0.7))
    np.testing.assert_array_equal(a.n, b.n)
    np.testing.assert_allclose(a.force, 0.7 * a.q1)
    from myoscale.plots.crossbridge import plot_run

    ax = plot_run(a, analytic_v=10.0)
    assert len(ax.lines) == 2


def test_isometric_solution_starts_at_n0_and_relaxes_to_the_fixed_point():
    n0 = np.linspace(0, 1, X.size)
    np.testing.assert_allclose(cb.isometric(X, 0.0, n0=n0), n0, rtol=0, atol=1e-15)
    far = cb.isometric(X, 50.0, n0=n0)
    np.testing.assert_allclose(far[X > 0.2], cb.isometric_fixed_point(X)[X > 0.2], atol=1e-12)
    with pytest.raises(InputError, match="n0"):
        cb.isometric(X, 1.0, n0=np.zeros(3))


def test_HX_CL_table_at_dt_0_01():
    run = cb.solve_characteristic(10.0, 0.01, 0.2)
    assert run.n.max() == pytest.approx(0.874, abs=1e-3)
    assert np.abs(run.n - cb.steady_state(run.x, 10.0)).max() == pytest.approx(0.476, abs=1e-3)


def test_HX_CL_error_shrinks_with_dt():
    # dt and the foot spacing halve together (v dt/dx = 1/2 fixed), so the
    # 1/4 offset keeps every position off the rate jumps (SPEC.md §5.2).
    err = []
    for k in range(4):
        dt, dx = 0.002 / 2 ** k, 0.04 / 2 ** k
        run = cb.solve_characteristic(10.0, dt, 0.2, dx=dx)
        err.append(np.abs(run.n - cb.steady_state(run.x, 10.0)).max())
    err = np.array(err)
    assert np.all(np.diff(err) < 0), err
    assert np.all(np.log2(err[:-1] / err[1:]) >= 0.6), err


def test_characteristic_line_lengthening_matches_the_analytic_state():
    run = cb.solve_characteristic(-10.0, 0.0005, 1.2)
    assert run.x[0] >= -5 and run.x[-1] <= 5
    assert np.abs(run.n - cb.steady_state(run.x, -10.0)).max() < 0.01


def test_characteristic_line_is_cheaper_per_accuracy_than_ftfs_at_the_test_problem():
    # Same target accuracy: CL at dt = 0.001 reaches 0.032; FTFS at dx = 0.02 only 0.079.
    cl = cb.solve_characteristic(10.0, 0.001, 0.2)
    ft = cb.solve_ftfs(10.0, 0.001, 0.2)
    e_cl = np.abs(cl.n - cb.steady_state(cl.x, 10.0)).max()
    e_ft = np.abs(ft.n - cb.steady_state(ft.x, 10.0)).max()
    assert e_cl < e_ft / 2


# --------------------------------------------------------------------------- HX-ISO


def test_HX_ISO_forward_euler_matches_eq_4_12():
    run = cb.solve_ftfs(0.0, 0.001, 0.2)
    err = np.abs(run.n - cb.isometric(X, 0.2)).max()
    assert err < 2e-3
    assert err == pytest.approx(1.24e-3, abs=1e-5)


def test_HX_ISO_discrete_fixed_point_holds_to_round_off():
    fixed = cb.isometric_fixed_point(X)
    f, g = cb.rates(X)
    with np.errstate(invalid="ignore", divide="ignore"):
        np.testing.assert_allclose(fixed, np.where(f + g > 0, f / (f + g), 0.0), rtol=1e-15, atol=0)
    run = cb.solve_ftfs(0.0, 0.001, 0.5, n0=fixed)
    assert np.abs(run.n - fixed).max() < 1e-14
    np.testing.assert_allclose(cb.isometric(X, 7.0, n0=fixed), fixed, atol=1e-15)


def test_HX_ISO_q1_limit_is_analytic():
    assert abs(cb.isometric_q1_limit() - 0.457717) < 1e-6
    assert cb.isometric_q1_limit() == pytest.approx(cb.plateau() / 2)
    # The time-stepped Q1 approaches the grid's fixed-point Q1 slowly from below:
    # deficit about A/(47.3 t)^2 (SPEC.md §5.2).
    run = cb.solve_ftfs(0.0, 0.001, 2.0)
    q_fixed = cb.moments(X, cb.isometric_fixed_point(X)).q1
    A = cb.plateau()
    for t in (0.5, 1.0, 2.0):
        deficit = q_fixed - run.q1[run.level(t)]
        assert 0 < deficit < A / (47.3 * t) ** 2


@pytest.mark.parametrize("coupling", ["strong", "loose"])
def test_HX_ISO_q1_equals_overlap_times_q1_0_for_both_couplings(coupling):
    # The model's only length dependence is p(l) (the dissertation's point).
    params = cb.huxley_parameters(coupling=coupling)
    ref = cb.solve_ftfs(0.0, 0.001, 0.3, params=params)
    for l in (0.7, 0.9, 1.0, 1.25, 1.6):
        p = cb.overlap_factor(l)
        run = cb.solve_ftfs(0.0, 0.001, 0.3, params=params, overlap=p)
        np.testing.assert_allclose(run.q1, p * ref.q1, rtol=1e-12, atol=1e-15)
        assert cb.isometric_q1_limit(params, overlap=p) == pytest.approx(p * 0.457717, abs=1e-6)
        # Also at partial activation: strong and loose differ, both scale with p.
        assert cb.isometric_q1_limit(params, alpha=0.5, overlap=p) == pytest.approx(
            p * cb.isometric_q1_limit(params, alpha=0.5), rel=1e-12)


def test_strong_and_loose_coupling_differ_below_full_activation():
    s = cb.isometric_q1_limit(cb.huxley_parameters(coupling="strong"), alpha=0.5)
    lo = cb.isometric_q1_limit(cb.huxley_parameters(coupling="loose"), alpha=0.5)
    assert s == pytest.approx(0.5 * 43.3 / (0.5 * 43.3 + 4.0) / 2)
    assert lo == pytest.approx(0.5 * 43.3 / 47.3 / 2)


def test_two_path_rates_reduce_to_eq_4_2_at_zero_and_shift_the_fixed_point():
    base = cb.solve_ftfs(10.0, 0.001, 0.1)
    same = cb.solve_ftfs(10.0, 0.001, 0.1, params=cb.huxley_parameters(f_prime=0.0, g_prime=0.0))
    np.testing.assert_array_equal(base.n, same.n)
    p = cb.huxley_parameters(f_prime=2.0, g_prime=1.0)
    fixed = cb.isometric_fixed_point(X, p)
    f, g = cb.rates(X)
    np.testing.assert_allclose(fixed, (f + 1.0) / (f + 1.0 + 2.0 + g), rtol=1e-14)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(f1=-1.0), "f1"),
        (dict(g2=-85.0), "g2"),
        (dict(g3=float("nan")), "g3"),
        (dict(r=0.0), r"huxley\.r = 0"),
        (dict(f_prime=-0.1), "f_prime"),
        (dict(huxley_C=float("inf")), "huxley_C"),
        (dict(coupling="medium"), "coupling"),
        (dict(g3_form="cubic"), "g3_form"),
    ],
)
def test_bad_parameters_are_refused(kwargs, match):
    with pytest.raises(InputError, match=match):
        cb.huxley_parameters(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(v=np.full(199, 10.0)), "one sample per step"),
        (dict(v=np.full(201, 10.0)), "one sample per step"),
        (dict(alpha=np.ones(200)), "one sample per time level"),
        (dict(v=[10.0, np.nan] + [10.0] * 198), "non-finite"),
        (dict(v=np.inf), "non-finite"),
        (dict(dt=float("nan")), "dt"),
        (dict(dt=-0.001), "dt"),
        (dict(t_end=0.0), "t_end"),
        (dict(t_end=1e4, record_every=1), "memory budget"),
        (dict(alpha=1.5), "alpha"),
        (dict(overlap=-0.1), "overlap"),
        (dict(n0=np.zeros(3)), "n0 must have one value per node"),
        (dict(n0=np.r_[np.nan, np.zeros(500)]), "non-finite"),
        (dict(x_min=-5.01), "integer multiple"),
        (dict(dx=0.0), "dx"),
        (dict(params="default"), "parameter set"),
        (dict(params=1.0), "params"),
    ],
)
def test_bad_ftfs_input_is_refused(kwargs, match):
    args = dict(v=10.0, dt=0.001, t_end=0.2)
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        cb.solve_ftfs(**args)


def test_steps_above_the_bound_name_the_bound():
    with pytest.raises(StabilityError, match=r"0\.00184"):
        cb.solve_ftfs(10.0, 0.0019, 0.4)
    with pytest.raises(StabilityError, match=r"0\.0235"):
        cb.solve_characteristic(10.0, 0.03, 0.2)
    # A time-varying v is bounded by its largest |v|.
    v = np.r_[np.full(100, 1.0), np.full(100, -12.0)]
    with pytest.raises(StabilityError):
        cb.solve_ftfs(v, 0.0018, 0.36)
    assert issubclass(myoscale.StabilityError, myoscale.InputError)


def test_bad_characteristic_and_analytic_input_is_refused():
    with pytest.raises(InputError, match="constant v"):
        cb.solve_characteristic(np.full(200, 10.0), 0.001, 0.2)
    with pytest.raises(InputError, match="v must be >= 0"):
        cb.q1_steady(-1.0)
    with pytest.raises(InputError, match="f_prime"):
        cb.steady_state(X, 10.0, cb.huxley_parameters(f_prime=1.0))
    with pytest.raises(InputError, match="non-finite"):
        cb.overlap_factor(np.nan)
    with pytest.raises(InputError, match="non-finite"):
        cb.steady_state([0.0, np.inf], 10.0)
    with pytest.raises(InputError, match="v_hi_fraction"):
        cb.fit_hill(v_hi_fraction=1.5)
    with pytest.raises(InputError, match="same length|one value per x"):
        cb.moments([0.0, 1.0], [1.0])
    with pytest.raises(InputError, match="strictly increasing"):
        cb.moments([0.0, 1.0, 0.5], [1.0, 1.0, 1.0])
