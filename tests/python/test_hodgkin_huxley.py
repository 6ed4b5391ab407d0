"""myoscale.excitation.hodgkin_huxley: SPEC.md §1.2 (HH-1, HH-2) and bad input."""
import math

import numpy as np
import pytest

import myoscale
from myoscale import InputError, NumericalError, SolverError, first_crossing
from myoscale.excitation import hodgkin_huxley as hh
from myoscale.excitation.hodgkin_huxley import HhParameters

HH1_X = [0.0, 0.5, 1.0, 2.0]


# --- independent NumPy references (SPEC.md §1.2 formulas as printed) ------------------

def spec_rates(V):
    V = np.asarray(V, dtype=float)
    return (
        0.01 * (10 - V) / (np.exp((10 - V) / 10) - 1),
        0.125 * np.exp(-V / 80),
        0.1 * (25 - V) / (np.exp((25 - V) / 10) - 1),
        4 * np.exp(-V / 18),
        0.07 * np.exp(-V / 20),
        1 / (np.exp((30 - V) / 10) + 1),
    )


def dense_step(state, dx, dt, p, Is, tol=1e-12):
    """One backward-Euler step with a dense matrix and np.linalg.solve."""
    V0, n0, m0, h0 = (np.asarray(a, dtype=float) for a in state)
    N = V0.size
    k = p.cable_unit_factor * p.a / (2 * p.R) / dx ** 2
    n, m, h, V_prev = n0, m0, h0, V0
    for _ in range(200):
        gna, gk = p.g_Na * m ** 3 * h, p.g_K * n ** 4
        A = np.diag(p.C / dt + 2 * k + gna + gk + p.g_L)
        A += np.diag(np.full(N - 1, -k), 1) + np.diag(np.full(N - 1, -k), -1)
        A[0, 1] = A[N - 1, N - 2] = -2 * k
        b = p.C / dt * V0 + gna * p.E_Na + gk * p.E_K + p.g_L * p.E_L
        b[0] += Is / (math.pi * p.a * dx)
        V = np.linalg.solve(A, b)
        an, bn, am, bm, ah, bh = spec_rates(V)
        n = (n0 + dt * an) / (1 + dt * (an + bn))
        m = (m0 + dt * am) / (1 + dt * (am + bm))
        h = (h0 + dt * ah) / (1 + dt * (ah + bh))
        if np.max(np.abs(V - V_prev)) < tol:
            return V, n, m, h
        V_prev = V
    raise AssertionError("dense reference did not converge")


# --- parameters, rates, gates ------------------------------------------------------------

def test_parameters_defaults_are_the_spec_table_with_units():
    p = HhParameters()
    assert (p.C, p.E_Na, p.E_K, p.E_L, p.g_Na, p.g_K, p.g_L, p.a, p.R, p.cable_unit_factor) == (
        1.0, 115.0, -12.0, 10.5898, 120.0, 36.0, 0.3, 0.2, 10.2, 1.0)
    assert p.kappa == pytest.approx(0.2 / (2 * 10.2))
    assert HhParameters.named_set("literal_ohm_cm").kappa == pytest.approx(1000 * 0.2 / 20.4)
    assert HhParameters.named_set("zero_rest_current").E_L == hh.ZERO_REST_E_L == 10.5989
    assert HhParameters.named_set("printed") == p
    assert myoscale.Parameters("hh", g_L=0.5).g_L == 0.5
    info = {i.name: i for i in myoscale.parameters.parameter_info("hh")}
    assert info["g_Na"].unit == "mS/cm^2" and info["C"].unit == "uF/cm^2" and "1.2" in info["E_L"].source
    assert set(info) == set(p.as_dict())


@pytest.mark.parametrize("field, value", [("C", 0.0), ("a", -0.2), ("R", 0.0), ("cable_unit_factor", -1.0),
                                          ("g_Na", -1.0), ("g_L", float("inf")), ("E_L", float("nan")),
                                          ("E_K", "x")])
def test_parameters_refuse_bad_values(field, value):
    with pytest.raises(InputError, match=field):
        HhParameters(**{field: value})
    with pytest.raises(InputError, match=field):
        hh.solve_cable(params={field: value})


def test_rates_match_the_spec_formulas_and_keep_the_shape():
    V = np.linspace(-40.0, 120.0, 77).reshape(7, 11)  # avoids V = 10, 25 exactly
    got = hh.rates(V)
    for g, ref in zip(got, spec_rates(V)):
        assert g.shape == V.shape
        np.testing.assert_allclose(g, ref, rtol=1e-12)
    funcs = (hh.alpha_n, hh.beta_n, hh.alpha_m, hh.beta_m, hh.alpha_h, hh.beta_h)
    for f, ref in zip(funcs, spec_rates(3.0)):
        out = f(3.0)
        assert isinstance(out, float)
        assert out == pytest.approx(float(ref), rel=1e-12)


def test_rates_take_the_removable_singularity_limits_continuously():
    assert hh.alpha_n(10.0) == pytest.approx(0.1, rel=1e-15)
    assert hh.alpha_m(25.0) == pytest.approx(1.0, rel=1e-15)
    for d in (1e-10, 1e-7, 1e-4):
        assert hh.alpha_n(10.0 + d) == pytest.approx(0.1 + 0.005 * d, rel=1e-9)
        assert hh.alpha_m(25.0 - d) == pytest.approx(1.0 + 0.05 * d * -1, rel=1e-9)
    assert np.all(np.isfinite(hh.rates(np.array([10.0, 25.0, -300.0, 600.0])).alpha_n))


def test_HH_gate_equilibria_at_rest_are_n0_m0_h0():
    n0, m0, h0 = hh.gate_equilibrium(0.0)
    assert n0 == pytest.approx(0.317677, abs=1e-6)
    assert m0 == pytest.approx(0.052932, abs=1e-6)
    assert h0 == pytest.approx(0.596121, abs=1e-6)
    V = np.array([-10.0, 10.0, 25.0, 60.0])
    an, bn, am, bm, ah, bh = hh.rates(V)
    n, m, h = hh.gate_equilibrium(V)
    np.testing.assert_allclose(n, an / (an + bn), rtol=1e-14)
    np.testing.assert_allclose(m, am / (am + bm), rtol=1e-14)
    np.testing.assert_allclose(h, ah / (ah + bh), rtol=1e-14)


def test_HH_resting_current_printed_E_L_leaves_2_7e_3_and_10_5989_gives_zero():
    assert hh.resting_current() == pytest.approx(2.7e-3, abs=5e-5)
    # 10.5989 is rounded to 4 decimals: g_L * 5e-5 mV bounds what is left.
    assert abs(hh.resting_current("zero_rest_current")) < 0.3 * 5e-5


def test_ionic_current_is_the_spec_formula():
    p = HhParameters()
    V, n, m, h = np.array([0.0, 50.0]), np.array([0.3, 0.6]), np.array([0.05, 0.9]), np.array([0.6, 0.2])
    ref = p.g_Na * m ** 3 * h * (V - p.E_Na) + p.g_K * n ** 4 * (V - p.E_K) + p.g_L * (V - p.E_L)
    np.testing.assert_allclose(hh.ionic_current(V, n, m, h, p), ref, rtol=1e-14)
    with pytest.raises(InputError, match="shape of V"):
        hh.ionic_current(V, n[:1], m, h)


# --- one step ------------------------------------------------------------------------------

def test_resting_state_is_V0_and_equilibrium_gates():
    s = hh.resting_state(5)
    assert np.all(s.V == 0.0)
    assert s.n[0] == pytest.approx(0.317677, abs=1e-6) and s.h.shape == (5,)
    with pytest.raises(InputError, match="nodes"):
        hh.resting_state(1)


def test_cable_step_matches_a_dense_numpy_reference():
    p = HhParameters()
    s = hh.resting_state(31)
    bumped = hh.CableState(60.0 * np.exp(-0.02 * np.arange(31) ** 2), s.n, s.m, s.h)
    new, iters = hh.cable_step(bumped, dx=0.01, dt=0.05, params=p, stimulus_current=10.0, tol=1e-12)
    ref = dense_step(bumped, 0.01, 0.05, p, 10.0)
    assert iters > 1
    for got, want in zip(new, ref):
        np.testing.assert_allclose(got, want, atol=1e-9)


def test_stepping_by_hand_reproduces_solve_cable_and_its_stimulus_schedule():
    p = HhParameters()
    dx, dt, Ts = 0.05, 0.02, 0.2  # stimulus on for the steps n < round(Ts/dt) = 10
    run = hh.solve_cable(length=1.5, dx=dx, dt=dt, t_end=1.0, params=p, stimulus_duration=Ts)
    s = hh.resting_state(31)
    for j in range(50):
        s, _ = hh.cable_step(s, dx, dt, p, stimulus_current=10.0 if j < 10 else 0.0, step_index=j)
    for got, want in zip(s, run.final_state):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_cable_step_errors_name_the_step_and_the_node():
    s = hh.resting_state(11)
    with pytest.raises(SolverError, match="step 7"):
        hh.cable_step(s, 0.01, 0.01, stimulus_current=10.0, max_iterations=1, step_index=7)
    with pytest.raises(NumericalError, match="node 0"):
        hh.cable_step(s, 0.01, 0.01, stimulus_current=1e308)  # the one-step kernel has no stimulus range


@pytest.mark.parametrize(
    "edit, match",
    [
        (dict(dx=0.0), "dx"),
        (dict(dt=float("nan")), "dt"),
        (dict(stimulus_current=float("inf")), "stimulus_current"),
        (dict(tol=-1.0), "tol"),
        (dict(max_iterations=0), "max_iterations"),
        (dict(params="squid"), "squid"),
        (dict(params=3.0), "params"),
    ],
)
def test_cable_step_refuses_bad_arguments(edit, match):
    kw = dict(dx=0.01, dt=0.01)
    kw.update(edit)
    with pytest.raises(InputError, match=match):
        hh.cable_step(hh.resting_state(5), **kw)


def test_cable_step_refuses_bad_states():
    s = hh.resting_state(5)
    with pytest.raises(InputError, match="shape of V"):
        hh.cable_step(hh.CableState(s.V, s.n[:3], s.m, s.h), 0.01, 0.01)
    with pytest.raises(InputError, match="gate m"):
        hh.cable_step(hh.CableState(s.V, s.n, s.m + 2.0, s.h), 0.01, 0.01)
    with pytest.raises(InputError, match="at least 2"):
        hh.cable_step(hh.CableState(s.V[:1], s.n[:1], s.m[:1], s.h[:1]), 0.01, 0.01)
    with pytest.raises(InputError, match="non-finite"):
        hh.cable_step(hh.CableState(s.V + np.nan, s.n, s.m, s.h), 0.01, 0.01)


# --- HH-1, HH-2 -------------------------------------------------------------------------------

def test_HH_1_a_stated_setup_peak_arrivals_and_speed():
    r = hh.solve_cable(length=3.0, dx=0.01, dt=0.01, t_end=12.0, arrival_positions=HH1_X)
    assert r.peak_V == pytest.approx(102.9, abs=1.0)
    np.testing.assert_allclose(r.arrival_times, [0.763, 2.916, 5.248, 9.913], rtol=0.03)
    assert r.conduction_speed(1.0, 2.0) == pytest.approx(0.2144, abs=0.005)
    assert r.max_iterations_used < 100 and r.mean_iterations > 1


@pytest.fixture(scope="module")
def converged():
    # HH-1 (b) at dx = 0.0025 cm, dt = 0.001 ms on [0, 3] cm to 12 ms (just past t(2 cm) = 10.1).
    return hh.solve_cable(length=3.0, dx=0.0025, dt=0.001, t_end=12.0, arrival_positions=[1.0, 2.0])


def test_HH_1_b_converged_speed_arrival_and_peak(converged):
    assert converged.conduction_speed() == pytest.approx(0.2104, abs=0.001)
    assert converged.arrival_time(2.0) == pytest.approx(10.10, rel=0.01)
    assert 102.9 <= converged.peak_V <= 103.0


def test_HH_1_b_first_order_trend_speed_falls_with_dt(converged):
    c1 = hh.solve_cable(dx=0.01, dt=0.005, arrival_positions=[1.0, 2.0]).conduction_speed()
    c2 = hh.solve_cable(dx=0.005, dt=0.0025, arrival_positions=[1.0, 2.0]).conduction_speed()
    assert c1 == pytest.approx(0.2122, abs=5e-4)
    assert c2 == pytest.approx(0.2113, abs=5e-4)
    assert c1 > c2 > converged.conduction_speed()


def test_HH_2_literal_ohm_cm_reading_gives_no_wave():
    r = hh.solve_cable(params="literal_ohm_cm", arrival_positions=HH1_X)
    assert r.peak_V < 5.0
    assert r.peak_V == pytest.approx(1.23, abs=0.01)  # SPEC.md §1.2: max V = 1.23 mV
    assert np.all(np.isnan(r.arrival_times))
    assert math.isnan(r.conduction_speed())


# --- outputs ------------------------------------------------------------------------------------

def test_solve_cable_outputs_are_consistent():
    r = hh.solve_cable(length=2.0, dx=0.02, dt=0.02, t_end=6.0, probes=[0.0, 1.0, 1.005],
                       snapshot_times=[0.0, 3.0, 6.0], arrival_positions=[1.0])
    assert r.x.shape == (101,) and r.t.shape == (301,)
    np.testing.assert_allclose(r.t, 0.02 * np.arange(301), rtol=0, atol=0)
    np.testing.assert_array_equal(r.probe_x, [0.0, 1.0, 1.0])  # nearest node
    assert r.V_probes.shape == (301, 3) and r.V_snapshots.shape == (3, 101)
    np.testing.assert_array_equal(r.snapshot_t, [0.0, 3.0, 6.0])
    assert r.V_snapshots[1, 50] == r.V_probes[150, 1]
    assert np.all(r.V_snapshots[0] == 0.0)
    # The in-loop arrival equals the project's crossing detector on the stored history.
    assert r.arrival_times[0] == first_crossing(r.t, r.V_probes[:, 1], level=50.0, direction="up",
                                                interpolate=True)
    assert r.arrival_time(1.0) == r.arrival_times[0]
    assert r.peak_V == r.peak_per_node.max() and r.peak_per_node[50] == r.V_probes[:, 1].max()
    assert r.iterations.shape == (300,) and r.total_iterations == r.iterations.sum()
    assert r.steps_done == r.steps_requested == 300
    with pytest.raises(InputError, match="arrival positions"):
        r.conduction_speed(0.5, 2.0)


def test_progress_callback_sees_the_run_and_can_stop_it():
    seen = []

    def progress(done, total):
        seen.append((done, total))
        return done < 512

    r = hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=10.0, probes=[0.5], progress=progress)
    assert seen == [(256, 1000), (512, 1000)]
    assert r.steps_done == 512 and r.t.size == 513 and r.V_probes.shape == (513, 1)
    full = hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=10.0, probes=[0.5], progress=lambda d, t: None)
    assert full.steps_done == 1000


def test_an_exception_in_the_progress_callback_reaches_the_caller():
    def progress(done, total):
        raise KeyError("user abort")

    with pytest.raises(KeyError, match="user abort"):
        hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=10.0, progress=progress)


def test_solver_errors_from_a_run_name_the_step():
    with pytest.raises(SolverError, match="step 0"):
        hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=1.0, max_iterations=1)
    # An absurd stimulus is refused by its declared range (|Is| <= 1000 uA; issue #10 item 9).
    with pytest.raises(InputError, match=r"stimulus_current = 1e\+308 uA is outside \[-1000, 1000\]"):
        hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=1.0, stimulus_current=1e308)


@pytest.mark.parametrize(
    "edit, match",
    [
        (dict(dt=0.0), "dt"),
        (dict(dt=-0.01), "dt"),
        (dict(dt=float("nan")), "dt"),
        (dict(dx=float("inf")), "dx"),
        (dict(dx=-0.01), "dx"),
        (dict(length=0.0), "length"),
        (dict(length=1.005), "multiple of dx"),
        (dict(t_end=0.0), "t_end"),
        (dict(t_end=0.004), "at least dt/2"),
        (dict(t_end=float("inf")), "t_end"),
        (dict(stimulus_duration=-0.2), "stimulus_duration"),
        (dict(stimulus_current=float("nan")), "stimulus_current"),
        (dict(probes=[0.5, 1.5]), "probes must lie in"),
        (dict(probes=[[0.5]]), "probes must be 1-dimensional"),
        (dict(probes=["a"]), "real numeric"),
        (dict(probes=[np.nan]), "non-finite"),
        (dict(arrival_positions=[-0.1]), "arrival_positions must lie in"),
        (dict(snapshot_times=[1.5]), "snapshot_times must lie in"),
        (dict(arrival_level=float("inf")), "arrival_level"),
        (dict(tol=0.0), "tol"),
        (dict(max_iterations=0), "max_iterations"),
        (dict(max_iterations=2.5), "max_iterations"),
        (dict(params=dict(C=-1.0)), r"hh\.C = -1"),
        (dict(params=dict(c1=1.0)), "c1"),
        (dict(params=myoscale.Parameters("fhn")), "fhn"),
        (dict(progress=5), "progress"),
    ],
)
def test_solve_cable_refuses_bad_input(edit, match):
    kw = dict(length=1.0, dx=0.01, dt=0.01, t_end=1.0)
    kw.update(edit)
    with pytest.raises(InputError, match=match):
        hh.solve_cable(**kw)


def test_errors_are_the_package_types():
    assert issubclass(InputError, ValueError) and InputError is myoscale.InputError
