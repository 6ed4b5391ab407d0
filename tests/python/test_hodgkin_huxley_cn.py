"""The second-order HH cable scheme (issue #14): Hines' staggered Crank-Nicolson.

SPEC.md §1.2 specifies backward Euler (HH-1's numbers stay asserted for it in
test_hodgkin_huxley.py); ``scheme="crank_nicolson"`` is an extension. Here:
it converges at second order in dt (measured rate, against backward Euler's
first), it meets HH-1 (b)'s converged numbers, and its bookkeeping (one
solve per step, synchronous final gates, progress, bad input) holds.
"""
import math

import numpy as np
import pytest

from myoscale import InputError
from myoscale.excitation import hodgkin_huxley as hh

CN = "crank_nicolson"
SPEED_X = [1.0, 2.0]


def rates(values):
    """Observed orders log2(e(dt)/e(dt/2)) from a sequence at dt, dt/2, dt/4, ..."""
    d = np.abs(np.diff(values))
    return np.log2(d[:-1] / d[1:])


@pytest.fixture(scope="module")
def dt_sequences():
    """Speed (1 -> 2 cm) and V(1.5 cm, 8 ms) at dx = 0.02 cm for dt = 0.04, 0.02, 0.01, 0.005 ms."""
    out = {}
    for scheme in ("backward_euler", CN):
        c, V = [], []
        for dt in (0.04, 0.02, 0.01, 0.005):
            r = hh.solve_cable(dx=0.02, dt=dt, arrival_positions=SPEED_X, probes=[1.5], scheme=scheme)
            c.append(r.conduction_speed())
            V.append(r.V_probes[round(8.0 / dt), 0])  # t = 8 ms is a time level of every dt: no interpolation
        out[scheme] = (np.array(c), np.array(V))
    return out


def test_crank_nicolson_converges_at_second_order_in_dt(dt_sequences):
    c, V = dt_sequences[CN]
    # Measured here: speed 2.02, 1.98; V(1.5 cm, 8 ms) (on the upstroke) 2.13, 2.03.
    for observed in (rates(c), rates(V)):
        assert np.all((observed >= 1.8) & (observed <= 2.3)), observed
    # ... where backward Euler on the same grids is first order (1.12, 1.06 for the speed).
    be_c, _ = dt_sequences["backward_euler"]
    assert np.all((rates(be_c) >= 0.8) & (rates(be_c) <= 1.2)), rates(be_c)
    # The dt -> 0 limits of the two schemes agree (same space discretization): Richardson with
    # the orders 2 and 1; CN's is 0.209354 cm/ms at dx = 0.02, BE's 5.6e-5 below it (BE's dt^2
    # term is left by its first-order extrapolation), where BE at dt = 0.005 is still 1.8e-3 above.
    cn_limit = c[-1] + (c[-1] - c[-2]) / 3.0
    be_limit = 2.0 * be_c[-1] - be_c[-2]
    assert cn_limit == pytest.approx(0.209354, abs=2e-6)
    assert be_limit == pytest.approx(cn_limit, abs=1e-4)


def test_HH_1_b_converged_numbers_with_crank_nicolson():
    # SPEC.md §12 HH-1 (b) at its converged grid (dx <= 0.0025 cm, dt <= 0.001 ms).
    r = hh.solve_cable(dx=0.0025, dt=0.001, arrival_positions=SPEED_X, scheme=CN)
    assert r.conduction_speed() == pytest.approx(0.2104, abs=0.001)
    assert r.arrival_time(2.0) == pytest.approx(10.10, rel=0.01)
    assert 102.9 <= r.peak_V <= 103.0
    assert r.iterations.sum() == r.steps_done == 12000  # one linear solve per step


def test_crank_nicolson_meets_HH_1_b_on_a_grid_200_times_coarser():
    # dx = 0.01, dt = 0.02 (0.2 % below the converged 0.21029 cm/ms), where backward Euler is +4 %.
    r = hh.solve_cable(dx=0.01, dt=0.02, arrival_positions=SPEED_X, scheme=CN)
    assert r.conduction_speed() == pytest.approx(0.2104, abs=0.001)
    assert r.arrival_time(2.0) == pytest.approx(10.10, rel=0.01)
    assert 102.9 <= r.peak_V <= 103.0
    be = hh.solve_cable(dx=0.01, dt=0.02, arrival_positions=SPEED_X)
    assert be.conduction_speed() > 0.2104 + 0.005


def test_crank_nicolson_final_gates_are_brought_back_to_the_last_level():
    # The gates live at the half steps; final_state holds them at t_N. Unsynchronized, the dt and
    # dt/2 runs would differ by ~dt/4 dm/dt (~1e-2 near the stimulus at 1 ms); synchronized, by O(dt^2).
    a = hh.solve_cable(length=1.0, dx=0.01, dt=0.01, t_end=1.0, scheme=CN)
    b = hh.solve_cable(length=1.0, dx=0.01, dt=0.005, t_end=1.0, scheme=CN)
    for g_a, g_b in zip(a.final_state[1:], b.final_state[1:]):
        assert np.max(np.abs(g_a - g_b)) < 5e-4  # measured 2.4e-4 (m), 7.5e-5 (n), 6.2e-5 (h)
        assert np.all((g_a >= 0.0) & (g_a <= 1.0))
    # A resting cable stays at rest: the equilibrium gates are a fixed point of the half steps.
    rest = hh.solve_cable(length=1.0, dx=0.1, dt=0.1, t_end=5.0, params="zero_rest_current",
                          stimulus_current=0.0, scheme=CN)
    n0, m0, h0 = hh.gate_equilibrium(0.0)
    assert np.max(np.abs(rest.final_state.V)) < 1e-4  # E_L rounded to 4 decimals leaves 6e-6 uA/cm^2
    for g, g0 in zip(rest.final_state[1:], (n0, m0, h0)):
        np.testing.assert_allclose(g, g0, rtol=0, atol=1e-6)  # measured 6e-8, following that V drift
    assert a.scheme == CN and hh.solve_cable(length=1.0, dx=0.1, dt=0.1, t_end=0.5).scheme == "backward_euler"


def test_crank_nicolson_progress_can_stop_the_run():
    seen = []
    r = hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=10.0, probes=[0.5], scheme=CN,
                       progress=lambda done, total: seen.append(done) or done < 256)
    assert seen == [256] and r.steps_done == 256 and r.V_probes.shape == (257, 1)
    assert np.all(np.isfinite(r.final_state.m))


def test_crank_nicolson_run_stops_within_2_s_of_sigint():
    from _interrupt import check_interrupts

    check_interrupts("""
    from myoscale.excitation import hodgkin_huxley as hh
    hh.solve_cable(length=3, dx=0.001, dt=0.001, t_end=1e4, scheme="crank_nicolson")
    """, need_result=True)


@pytest.mark.parametrize("scheme", ["cn", "Crank_Nicolson", "", 2, None, b"crank_nicolson"])
def test_solve_cable_refuses_unknown_schemes(scheme):
    with pytest.raises(InputError, match="scheme must be one of 'backward_euler', 'crank_nicolson'"):
        hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=1.0, scheme=scheme)
    assert hh.SCHEMES == ("backward_euler", "crank_nicolson")
    assert math.isfinite(hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=0.1, scheme=CN).peak_V)
