"""myoscale.excitation.fitzhugh_nagumo: SPEC.md §1.3 and the FHN rows of §12."""
import math

import numpy as np
import pytest

import myoscale
from myoscale import InputError, NumericalError, SolverError, StabilityError
from myoscale.excitation import fitzhugh_nagumo as fhn

# §1.3 1D test problem: domain [0, 50], dx = 0.1, W frozen at the exact W_R.
L, DX = 50.0, 0.1
X = np.arange(501) * DX
V0 = fhn.front_test_initial_state(X)


def frozen_run(scheme, dt, t_end, snapshot_times=(), **kw):
    return fhn.solve_cable("S1", length=L, dx=DX, dt=dt, t_end=t_end, scheme=scheme, v0=V0, frozen_w=True,
                           snapshot_times=snapshot_times, **kw)


def stimulated_run(Is, scheme="pc", stimulus_mode="end_node", t_end=30.0):
    """§1.3 stimulated cable: S1, h = 0.05, k = 0.02, Ts = 0.1, [0, 20], start at rest, W active."""
    return fhn.solve_cable("S1", length=20.0, dx=0.05, dt=0.02, t_end=t_end, scheme=scheme,
                           stimulus_current=Is, stimulus_duration=0.1, stimulus_mode=stimulus_mode, probe_x=[10.0])


def second_difference(v):
    return np.abs(v[2:] - 2 * v[1:-1] + v[:-2]).max()


# ------------------------------------------------------------------ FHN-R / C / B


@pytest.mark.parametrize("name", ["S1", "S2", "S3"])
def test_FHN_R_rest_state_is_the_same_for_every_set(name):
    vr, wr = fhn.rest_state(name)
    assert vr == pytest.approx(1.199408, abs=1e-6)
    assert wr == pytest.approx(-0.624260, abs=1e-6)
    p = fhn.parameter_set(name)
    assert abs(fhn.reaction(vr, wr, p)) < 1e-12  # f = 0
    assert abs(vr - p.a + p.b * wr) < 1e-12  # g = 0


def test_FHN_C_frozen_roots_and_front_speed():
    np.testing.assert_allclose(fhn.frozen_roots("S1"), [-1.985729, 0.786321, 1.199408], atol=1e-5)
    assert fhn.front_speed_frozen("S1") == pytest.approx(0.96304, abs=1e-5)
    # With the rounded W_R = -0.625 the speed is 0.9654 (§1.3).
    assert fhn.front_speed_frozen("S1", w_frozen=-0.625) == pytest.approx(0.9654, abs=1e-4)
    # The largest root is the rest state: f(V3, W_R) = 0 is the rest equation.
    assert fhn.frozen_roots("S1")[2] == pytest.approx(fhn.rest_state("S1")[0], abs=1e-12)


def test_FHN_B_bounds_on_S1():
    assert fhn.heat_equation_dt(0.1, "S1") == pytest.approx(0.005, rel=1e-14)
    assert fhn.max_abs_reaction_derivative("S1", (-2.0, 1.2)) == pytest.approx(3.0, rel=1e-14)
    assert fhn.ftcs_stability_bound(0.1, "S1") == pytest.approx(2.0 / 403.0, rel=1e-14)
    assert fhn.ftcs_stability_bound(0.1, "S1") == pytest.approx(4.9628e-3, abs=1e-7)


def test_FHN_B_bounds_on_S3_scale_with_the_coefficients():
    # S3 = 10 x S1: c1 = 10 gives dx^2/20 and 2/(4*10/0.01 + 30) = 2/4030.
    assert fhn.heat_equation_dt(0.1, "S3") == pytest.approx(5e-4, rel=1e-14)
    assert fhn.max_abs_reaction_derivative("S3") == pytest.approx(30.0, rel=1e-14)
    assert fhn.ftcs_stability_bound(0.1, "S3") == pytest.approx(2.0 / 4030.0, rel=1e-14)


def test_reaction_and_derivative_match_finite_differences():
    V = np.linspace(-2.5, 2.0, 11)
    h = 1e-6
    fd = (fhn.reaction(V + h, -0.6, "S3") - fhn.reaction(V - h, -0.6, "S3")) / (2 * h)
    np.testing.assert_allclose(fhn.reaction_derivative(V, "S3"), fd, atol=1e-6)
    np.testing.assert_allclose(fhn.reaction_derivative(V), 1 - V ** 2)


def test_max_abs_reaction_derivative_includes_the_interior_extremum():
    # On [-0.5, 0.5] the extremum |f'| = c2 is at V = 0, not at the ends (0.75).
    assert fhn.max_abs_reaction_derivative("S1", (-0.5, 0.5)) == pytest.approx(1.0)
    assert fhn.max_abs_reaction_derivative("S1", (0.5, 0.6)) == pytest.approx(0.75)


# ------------------------------------------------------------------ FHN-EIG


@pytest.mark.parametrize("dt, expected", [(0.005, 1.0022), (0.02, 1.0088), (0.05, 1.0221), (0.1, 1.0441),
                                          (0.25, 1.1104), (0.5, 1.2207), (1.0, 1.4415)])
def test_FHN_EIG_min_eigenvalue_of_inverse_amplification_matrix(dt, expected):
    assert fhn.btcs_min_eigenvalue(V0, dt, DX, "S1") == pytest.approx(expected, abs=1e-4)


def test_FHN_EIG_matches_a_dense_general_eigensolver(rng):
    # Independent check of the symmetrisation: the non-symmetric matrix itself, on a smaller grid.
    n, dx, dt = 101, 0.1, 0.25
    lap = (np.diag(-2.0 * np.ones(n)) + np.diag(np.ones(n - 1), 1) + np.diag(np.ones(n - 1), -1)) / dx ** 2
    lap[0, 1] = lap[-1, -2] = 2.0 / dx ** 2  # Neumann ghost rows (-2, 2) and (2, -2)
    v = rng.uniform(-2.0, 1.2, n)
    A = np.eye(n) - dt * lap - dt * np.diag(1.0 - v ** 2)
    lam = np.linalg.eigvals(A)
    assert np.max(np.abs(lam.imag)) < 1e-8  # similar to a symmetric matrix
    assert fhn.btcs_min_eigenvalue(v, dt, dx) == pytest.approx(lam.real.min(), abs=1e-9)


def test_FHN_EIG_matches_scipy_on_the_symmetrised_501_node_matrix():
    from scipy.linalg import eigh_tridiagonal

    dt, n = 0.1, V0.size
    mu = dt / DX ** 2
    d = 1 + 2 * mu - dt * (1 - V0 ** 2)
    e = np.full(n - 1, -mu)
    e[0] = e[-1] = -np.sqrt(2) * mu
    lam = eigh_tridiagonal(d, e, eigvals_only=True, select="i", select_range=(0, 0))
    assert fhn.btcs_min_eigenvalue(V0, dt, DX) == pytest.approx(lam[0], abs=1e-10)


# ------------------------------------------------------------------ FHN-E1/E2/E3


def test_FHN_E1_ftcs_frozen_front_speed():
    r = frozen_run("ftcs", 0.0045, 9.0, snapshot_times=[6.75, 9.0])
    assert r.front_speed(6.75, 9.0) == pytest.approx(0.9615, abs=0.005)


def test_FHN_E1_full_fhn_speed_documented_only():
    # Documented only in SPEC (0.8149 with W active); asserted loosely so a change is noticed.
    r = fhn.solve_cable("S1", length=L, dx=DX, dt=0.0045, t_end=9.0, scheme="ftcs", v0=V0,
                        snapshot_times=[6.75, 9.0])
    assert r.front_speed(6.75, 9.0) == pytest.approx(0.8149, abs=0.01)
    assert r.front_speed(6.75, 9.0) < fhn.front_speed_frozen("S1") - 0.1  # recovery slows the front


def test_FHN_E2_refined_bound_separates_bounded_run_from_sawtooth():
    bound = fhn.ftcs_stability_bound(DX, "S1")
    naive = fhn.heat_equation_dt(DX, "S1")
    assert 4.96e-3 <= bound < 4.97e-3
    # The naive bound does not separate them: both time steps lie below it.
    assert 4.96e-3 < naive and 4.97e-3 < naive
    out = {}
    for dt in (4.96e-3, 4.97e-3):
        n = math.floor(10.0 / dt)
        r = frozen_run("ftcs", dt, n * dt, allow_unstable=dt > bound)
        assert r.steps_done == n and r.diverged_at_step is None  # saturates, never blows up
        out[dt] = second_difference(r.v_final)
    assert out[4.96e-3] < 0.01
    assert out[4.97e-3] > 0.1
    assert np.all(np.isfinite(r.v_final)) and np.abs(r.v_final).max() < 3  # bounded by the cubic


def test_FHN_E3_ftcs_above_bound_blows_up_when_allowed():
    dt = 0.0055
    r = frozen_run("ftcs", dt, 0.5, probe_nodes=np.arange(X.size), allow_unstable=True)
    assert np.all(np.isfinite(r.probe_v))  # never NaNs as results
    big = np.flatnonzero(np.abs(r.probe_v).max(axis=1) > 5)
    assert big.size and r.t[big[0]] < 0.5
    # It really diverges: the run stops at the first non-finite step, before t = 0.5.
    assert r.diverged_at_step is not None and r.diverged_at_step * dt < 0.5
    assert r.steps_done == r.diverged_at_step - 1 == r.t.size - 1


def test_FHN_E3_ftcs_above_bound_is_refused_by_default():
    with pytest.raises(StabilityError, match=r"refined stability bound .*0\.00496.*stable choice is dt = 0\.0049"):
        frozen_run("ftcs", 0.0055, 0.5)


# ------------------------------------------------------------------ FHN-PC / BE


def test_FHN_PC_speed_and_corrector_iterations():
    r = frozen_run("pc", 0.02, 10.0, snapshot_times=[8.0, 10.0])
    assert 0.96 <= r.front_speed(8.0, 10.0) <= 0.99
    assert r.iterations.size == 500 and r.iterations.max() <= 20 and r.iterations.min() >= 1


def test_FHN_PC_corrector_fails_to_converge_at_dt_0_1():
    with pytest.raises(SolverError, match="corrector"):
        frozen_run("pc", 0.1, 10.0)


@pytest.mark.parametrize("dt, expected", [(0.1, 0.986), (0.5, 1.100)])
def test_FHN_BE_btcs_newton_speed(dt, expected):
    r = frozen_run("btcs", dt, 10.0, snapshot_times=[8.0, 10.0])
    assert r.front_speed(8.0, 10.0) == pytest.approx(expected, abs=0.005)
    assert r.iterations.max() <= 5  # "Newton takes at most 5 iterations"


def test_btcs_newton_iteration_cap_raises_solver_error():
    with pytest.raises(SolverError, match="Newton"):
        frozen_run("btcs", 0.5, 1.0, max_iterations=1)


# ------------------------------------------------------------------ FHN-PP


@pytest.mark.parametrize("v0, fires, min_v", [(0.6, True, -1.44), (0.65, False, 0.58), (0.7, False, 0.68)])
def test_FHN_PP_reaction_only_firing(v0, fires, min_v):
    r = fhn.reaction_only(v0, "S2", t_end=30.0)
    assert r.fires is fires
    assert r.min_v == pytest.approx(min_v, abs=0.01)
    assert r.t[-1] == pytest.approx(30.0) and np.diff(r.t).max() <= 0.01 + 1e-12
    assert r.w[0] == pytest.approx(fhn.rest_state("S2")[1])


def test_FHN_PP_threshold_by_bisection():
    assert fhn.firing_threshold("S2", 0.6, 0.65) == pytest.approx(0.6023, abs=0.002)


def test_reaction_only_rejects_a_bad_bracket_and_large_steps():
    with pytest.raises(InputError, match="does not fire"):
        fhn.firing_threshold("S2", v_fires=0.65, v_silent=0.7)
    with pytest.raises(InputError, match="max_step"):
        fhn.reaction_only(0.6, "S2", max_step=0.05)


def test_reaction_only_rest_state_stays_at_rest():
    vr, wr = fhn.rest_state("S2")
    r = fhn.reaction_only(vr, "S2", w0=wr, t_end=5.0)
    assert np.abs(r.v - vr).max() < 1e-9 and not r.fires


# ------------------------------------------------------------------ FHN-ST


def test_FHN_ST_minus_800_fires_arrival_at_x10():
    for scheme in ("pc", "btcs"):
        r = stimulated_run(-800.0, scheme)
        assert r.arrival_times()[0] == pytest.approx(12.48, abs=0.3), scheme


def test_FHN_ST_minus_600_fires():
    assert np.isfinite(stimulated_run(-600.0, "pc").arrival_times()[0])  # PC: 17.70 (later, still fires)
    assert stimulated_run(-600.0, "btcs").arrival_times()[0] == pytest.approx(16.88, abs=0.3)  # reference scheme


@pytest.mark.parametrize("Is", [-580.0, -500.0])
def test_FHN_ST_below_threshold_does_not_fire(Is):
    for scheme in ("pc", "btcs"):
        r = stimulated_run(Is, scheme)
        assert np.isnan(r.arrival_times()[0]) and r.probe_v[:, 0].min() > 0, scheme


@pytest.mark.parametrize("Is", [-800.0, -600.0, -580.0, -500.0])
def test_FHN_ST_node_source_mode_fires_for_all(Is):
    # The rejected ghost-flux form (source 2 Is/h) fires for every value (reference scheme;
    # the PC corrector diverges under this 40x larger source at k = 0.02).
    r = stimulated_run(Is, "btcs", stimulus_mode="node_source")
    assert np.isfinite(r.arrival_times()[0])


def test_FHN_ST_source_is_sampled_at_t_n_for_n_below_round_Ts_over_dt():
    # 5 steps (n < round(0.1/0.02)) fire at -600; 4 steps (sampling at t_{n+1}) do not.
    r = fhn.solve_cable("S1", length=20.0, dx=0.05, dt=0.02, t_end=30.0, scheme="btcs",
                        stimulus_current=-600.0, stimulus_duration=0.08, probe_x=[10.0])
    assert r.settings["stimulus_steps"] == 4 and np.isnan(r.arrival_times()[0])
    assert stimulated_run(-600.0, "btcs", t_end=1.0).settings["stimulus_steps"] == 5


# ------------------------------------------------------------------ API pieces


def test_parameter_sets_have_names_and_sources():
    sets = myoscale.parameters.named_sets("fhn")
    assert set(sets) == {"S1", "S2", "S3"}
    s3 = fhn.parameter_set("S3")
    assert tuple(s3.as_dict().values()) == (10.0, 10.0, 10.0, 10.0, 1.25, 0.7, 0.8)
    assert all("SPEC.md §1.3" in s["source"] for s in sets.values())
    assert fhn.rest_state(myoscale.Parameters("fhn", set="S3")) == fhn.rest_state("S3") == fhn.rest_state(s3)
    assert fhn.rest_state(dict(s3.as_dict())) == fhn.rest_state("S3")
    with pytest.raises(InputError, match="parameter set"):
        fhn.parameter_set("S9")


def test_front_position_interpolates_the_rightmost_upward_crossing():
    x = np.linspace(0, 10, 101)
    v = np.tanh(x - 3.0) * np.tanh(x - 7.123)  # down at 3, up at 7.123
    assert fhn.front_position(x, v) == pytest.approx(7.123, abs=2e-3)
    assert math.isnan(fhn.front_position(x, np.ones_like(x)))


def test_front_test_initial_state_puts_node_x10_in_the_excited_region():
    assert V0[100] == -2.0 and V0[101] == 1.2 and V0[0] == -2.0 and V0[-1] == 1.2


def test_snapshots_probes_and_time_levels():
    r = frozen_run("pc", 0.02, 1.0, snapshot_times=[0.0, 0.5, 1.0], probe_x=[0.0, 25.0])
    assert r.snapshots_v.shape == (3, 501) and r.n_steps == 50 and r.t.size == 51
    np.testing.assert_allclose(r.snapshot_times, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(r.snapshots_v[0], V0)
    np.testing.assert_array_equal(r.snapshots_v[-1], r.v_final)
    np.testing.assert_array_equal(r.probe_nodes, [0, 250])
    assert r.probe_v.shape == (51, 2) and r.probe_v[-1, 0] == r.v_final[0]
    np.testing.assert_array_equal(r.snapshots_w, fhn.rest_state("S1")[1])  # frozen W
    with pytest.raises(InputError, match="no snapshot"):
        r.snapshot(0.3)


def test_front_is_steady_and_flux_free_at_rest():
    # Starting at rest with no stimulus nothing happens: the rest state is a steady state.
    r = fhn.solve_cable("S1", length=5.0, dx=0.1, dt=0.02, t_end=2.0, scheme="pc")
    assert np.abs(r.v_final - fhn.rest_state("S1")[0]).max() < 1e-12


def test_schemes_agree_on_a_smooth_problem():
    x = np.arange(101) * 0.1
    v0 = 1.2 + 0.1 * np.cos(np.pi * x / 10.0)
    runs = {s: fhn.solve_cable("S1", length=10.0, dx=0.1, dt=0.001, t_end=1.0, scheme=s, v0=v0).v_final
            for s in fhn.SCHEMES}
    assert np.abs(runs["ftcs"] - runs["btcs"]).max() < 1e-3  # first order in time, dt = 1e-3
    # PC's fixed point is backward Euler in (V, W) jointly; BTCS lags W by one step inside f.
    assert np.abs(runs["pc"] - runs["btcs"]).max() < 1e-5


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize("field, bad", [("dt", 0.0), ("dt", -1e-3), ("dt", float("nan")), ("dx", 0.0),
                                        ("dx", float("inf")), ("length", -1.0), ("length", float("nan"))])
def test_bad_input_non_positive_or_non_finite_sizes(field, bad):
    kw = dict(length=10.0, dx=0.1, dt=0.001, t_end=0.1)
    kw[field] = bad
    with pytest.raises(InputError, match=field):
        fhn.solve_cable("S1", **kw)


def test_bad_input_bounds_functions():
    with pytest.raises(InputError, match="dx"):
        fhn.heat_equation_dt(0.0)
    with pytest.raises(InputError, match="dx"):
        fhn.ftcs_stability_bound(float("nan"))
    with pytest.raises(InputError, match="dt"):
        fhn.btcs_min_eigenvalue(V0, -0.1, DX)
    with pytest.raises(InputError, match="v_range"):
        fhn.ftcs_stability_bound(0.1, "S1", v_range=(1.0, -1.0))


def test_bad_input_length_not_a_multiple_of_dx():
    with pytest.raises(InputError, match="integer"):
        fhn.solve_cable("S1", length=10.05, dx=0.1, dt=0.001, t_end=0.1)


def test_bad_input_wrong_shape_or_dtype():
    with pytest.raises(InputError, match=r"v0 must have shape \(501\)"):
        fhn.solve_cable("S1", length=L, dx=DX, dt=0.02, t_end=0.1, v0=np.zeros(500))
    with pytest.raises(InputError, match="w0 must have shape"):
        fhn.solve_cable("S1", length=L, dx=DX, dt=0.02, t_end=0.1, w0=np.zeros((501, 1)))
    with pytest.raises(InputError, match="dtype"):
        fhn.solve_cable("S1", length=L, dx=DX, dt=0.02, t_end=0.1, v0=V0.astype(complex))
    with pytest.raises(InputError, match="dtype"):
        fhn.front_position(X, np.array(["a"] * 501))
    with pytest.raises(InputError, match="non-finite"):
        fhn.solve_cable("S1", length=L, dx=DX, dt=0.02, t_end=0.1, v0=np.where(X > 1, V0, np.nan))
    with pytest.raises(InputError, match="probe_nodes"):
        fhn.solve_cable("S1", length=L, dx=DX, dt=0.02, t_end=0.1, probe_nodes=[0.5])
    with pytest.raises(InputError, match="probe_nodes must lie"):
        fhn.solve_cable("S1", length=L, dx=DX, dt=0.02, t_end=0.1, probe_nodes=[501])
    with pytest.raises(InputError, match="probe_x"):
        fhn.solve_cable("S1", length=L, dx=DX, dt=0.02, t_end=0.1, probe_x=[-1.0])
    with pytest.raises(InputError, match="snapshot_times"):
        fhn.solve_cable("S1", length=L, dx=DX, dt=0.02, t_end=0.1, snapshot_times=[0.5])


def test_bad_input_names():
    with pytest.raises(InputError, match="scheme"):
        fhn.solve_cable("S1", length=L, dx=DX, dt=0.02, t_end=0.1, scheme="rk4")
    with pytest.raises(InputError, match="stimulus_mode"):
        fhn.solve_cable("S1", length=L, dx=DX, dt=0.02, t_end=0.1, stimulus_mode="ghost")
    with pytest.raises(InputError, match="params"):
        fhn.rest_state(42)


def test_bad_input_dt_above_bound_names_bound_and_stable_dt():
    with pytest.raises(StabilityError) as e:
        frozen_run("ftcs", 0.005, 0.1)
    msg = str(e.value)
    assert "0.004962779156" in msg and "dt = 0.005" in msg and "stable choice" in msg
    assert isinstance(e.value, InputError)


def test_bad_input_non_finite_blow_up_in_a_normal_run_names_step_and_node():
    # dt is below the bound for V in [-2, 1.2], but one node starts far outside that range.
    x = np.arange(101) * 0.1
    v0 = np.full(101, 1.2)
    v0[37] = 1e3
    with pytest.raises(NumericalError, match=r"non-finite at step \d+ .*node 3[678]"):
        fhn.solve_cable("S1", length=10.0, dx=0.1, dt=0.004, t_end=1.0, scheme="ftcs", v0=v0, frozen_w=True)
    # The same run allowed to be unstable reports the divergence instead of raising.
    r = fhn.solve_cable("S1", length=10.0, dx=0.1, dt=0.004, t_end=1.0, scheme="ftcs", v0=v0, frozen_w=True,
                        allow_unstable=True)
    assert r.diverged_at_step is not None and np.all(np.isfinite(r.v_final))


def test_errors_are_the_package_types():
    assert issubclass(StabilityError, myoscale.InputError)
    assert issubclass(SolverError, RuntimeError)


def test_benchmark_kernel_is_the_ftcs_of_solve_cable():
    # bench/bench_fhn.py times _core.fhn_ftcs_advance; it must be the same algorithm as solve_cable's FTCS.
    from myoscale import _core

    v, w = V0.copy(), np.full(V0.size, fhn.rest_state("S1")[1])
    r = fhn.solve_cable("S1", length=L, dx=DX, dt=0.004, t_end=0.4, scheme="ftcs", v0=v, w0=w)
    sv, sw = np.empty_like(v), np.empty_like(v)
    assert _core.fhn_ftcs_advance(fhn.parameter_set("S1"), 0.004, DX, v, w, 100, None, sv, sw) == 100
    np.testing.assert_array_equal(v, r.v_final)
    np.testing.assert_array_equal(w, r.w_final)
    bad = np.full(V0.size, 1.2)
    bad[7] = 1e200
    with pytest.raises(NumericalError, match="node 7"):
        _core.fhn_ftcs_advance(fhn.parameter_set("S1"), 0.004, DX, bad, None, 3, -0.6)


def test_ftcs_without_diffusion_is_bounded_by_the_reaction_alone():
    p = fhn.FhnParameters(c1=0.0, c2=1.0, c3=1.0, c4=1.0, c5=12.5)  # no diffusion
    assert fhn.ftcs_stability_bound(0.1, p) == pytest.approx(2.0 / 3.0)
    r = fhn.solve_cable(p, length=1.0, dx=0.1, dt=0.5, t_end=5.0, scheme="ftcs", v0=0.5)
    assert np.all(np.isfinite(r.v_final)) and np.ptp(r.v_final) == 0.0  # every node is the same ODE
    with pytest.raises(StabilityError, match="0.6666"):
        fhn.solve_cable(p, length=1.0, dx=0.1, dt=0.7, t_end=5.0, scheme="ftcs")
