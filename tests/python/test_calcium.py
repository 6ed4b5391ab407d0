"""myoscale.chemistry: calcium kinetics and activation (SPEC.md §3; CA-P, CA-B, CA-1a, CA-1b, CA-2)."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, StabilityError
from myoscale import chemistry as ch
from myoscale.studies import calcium as studies

PERIODS = (0.5, 1.5, 2.5)
# SPEC.md §3.3 tables: (mean [Ca], min, max, mean alpha)
CA_1A = [(0.1759, 0.1706, 0.1811, 0.756), (0.1410, 0.1255, 0.1559, 0.664), (0.1208, 0.0963, 0.1477, 0.590)]
CA_1B = [(0.1877, 0.1822, 0.1930, 0.7789), (0.1656, 0.1499, 0.1812, 0.7318), (0.1474, 0.1227, 0.1735, 0.6815)]


# --- pulse and bounds ---------------------------------------------------------


def test_CA_P_pulse_maximum_and_time():
    t_star, peak = ch.pulse_peak("rat")
    assert abs(peak - 133.748) < 1e-3
    assert abs(t_star * 1e3 - 2.0118) < 1e-3
    # the maximum is a maximum of the sampled function
    t = np.linspace(0, 0.01, 100001)
    assert ch.pulse(t).max() <= peak + 1e-9
    assert abs(t[np.argmax(ch.pulse(t))] - t_star) < 1e-6


def test_CA_P_pulse_integrates_to_one():
    assert abs(float(ch.pulse_integral(0.0, np.inf)[0]) - 1.0) < 1e-3
    # and the exact integral matches quadrature of the pulse
    t = np.linspace(0.0, 0.2, 200001)
    assert abs(np.trapezoid(ch.pulse(t), t) - 1.0) < 1e-6


def test_pulse_is_zero_before_arrival_without_overflow():
    with np.errstate(over="raise"):
        vals = ch.pulse(np.array([-1e6, -1.0, 0.0]))
    np.testing.assert_array_equal(vals, 0.0)


def test_pulse_integral_is_additive_over_intervals():
    a = ch.pulse_integral([0.0, 0.003], [0.003, 0.05])
    assert abs(a.sum() - float(ch.pulse_integral(0.0, 0.05)[0])) < 1e-14


def test_pulse_train_sums_shifted_pulses_per_node():
    t = np.linspace(-0.01, 0.05, 61)
    chi = ch.pulse_train(t, [[0.0, 0.02], [0.01]])
    assert chi.shape == (61, 2)
    np.testing.assert_allclose(chi[:, 0], ch.pulse(t) + ch.pulse(t - 0.02), rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(chi[:, 1], ch.pulse(t - 0.01), rtol=1e-14, atol=1e-12)


def test_pulse_train_times_exclude_the_end():
    np.testing.assert_allclose(ch.pulse_train_times(5.0, 40.0), [0, 5, 10, 15, 20, 25, 30, 35])
    assert ch.pulse_train_times(15.0, 40.0).size == 3
    np.testing.assert_allclose(ch.pulse_train_times(0.5, 1.6, t_first=0.018), [0.018, 0.518, 1.018, 1.518])


def test_CA_B_stability_bound():
    assert abs(ch.stability_bound("rat") - 0.01493) < 1e-4
    t_star, peak = ch.pulse_peak()
    assert ch.stability_bound() == pytest.approx(2.0 / (peak * 0.2 / 0.2 + 0.047 / 0.2), rel=1e-14)


def test_CA_B_positivity_bound():
    assert abs(ch.positivity_bound("rat") - 7.48e-3) < 1e-5
    assert ch.stability_bound("rat", scheme="exact_release") == pytest.approx(2 * 0.2 / 0.047)


def test_activation_law():
    np.testing.assert_allclose(ch.activation([0.0, 0.1, 0.2]), [0.0, 0.5, 0.8])
    assert ch.activation([0.1], mu=0.2)[0] == pytest.approx(0.2)


def test_parameter_sets_carry_units_and_source():
    rat, pipe = ch.calcium_parameters("rat"), ch.calcium_parameters("pipeline")
    assert (rat.vm, rat.ca0) == (0.047, 0.2)
    assert (pipe.vm, pipe.km, pipe.ca0) == (0.05, 0.2, 0.0)
    sets = myoscale.parameters.named_sets("calcium")
    assert "§8.4" in sets["rat"]["source"] and "§8.5" in sets["pipeline"]["source"]
    text = myoscale.Parameters("calcium", set="rat").table()
    assert "vm" in text and "0.047" in text and "umol/mg/s" in text and "km" in text
    assert ch.calcium_parameters("rat", r0=0.1).r0 == 0.1
    # one table: the defaults are the rat set, and the struct is the Python type
    assert ch.calcium_parameters("rat") == ch.CalciumParameters() == ch.CalciumParameters.named_set("rat")
    assert ch.calcium_parameters(myoscale.Parameters("calcium", set="pipeline")) == pipe
    assert ch.calcium_parameters({"vm": 0.05, "ca0": 0.0}) == pipe


# --- CA-1: stimulation-period study --------------------------------------------


@pytest.mark.parametrize("i", range(3))
def test_CA_1a_forward_euler_period_study_matches_table(i):
    s = studies.stimulation_period_study(PERIODS, dt=0.01, scheme="forward_euler", t_first=0.0)
    mean, lo, hi, al = CA_1A[i]
    assert abs(s.mean_ca[i] - mean) < 2e-3
    assert abs(s.min_ca[i] - lo) < 2e-3
    assert abs(s.max_ca[i] - hi) < 2e-3
    assert abs(s.mean_alpha[i] - al) < 2e-3


def test_CA_1a_higher_frequency_gives_higher_calcium_and_shift_by_5ms():
    s = studies.stimulation_period_study(PERIODS)
    assert s.mean_ca[0] > s.mean_ca[1] > s.mean_ca[2]
    shifted = studies.stimulation_period_study(PERIODS, t_first=0.005)
    np.testing.assert_allclose(shifted.mean_ca, [0.193, 0.180, 0.168], atol=1e-3)
    assert shifted.mean_ca[0] > shifted.mean_ca[1] > shifted.mean_ca[2]
    rows = s.rows()
    assert [r[0] for r in rows] == list(PERIODS) and len(rows[0][2]) == 2


@pytest.mark.parametrize("i", range(3))
def test_CA_1b_exact_release_period_study_matches_converged_table(i):
    s = studies.stimulation_period_study(PERIODS, dt=0.01, scheme="exact_release")
    mean, lo, hi, al = CA_1B[i]
    assert abs(s.mean_ca[i] - mean) < 1e-3
    assert abs(s.min_ca[i] - lo) < 2e-3
    assert abs(s.max_ca[i] - hi) < 2e-3
    assert abs(s.mean_alpha[i] - al) < 2e-3


@pytest.mark.parametrize("dt", [0.02, 0.025])
def test_CA_1b_exact_release_stays_within_tolerance_at_larger_steps(dt):
    s = studies.stimulation_period_study(PERIODS, dt=dt, scheme="exact_release")
    table = np.array(CA_1B)
    np.testing.assert_allclose(s.mean_ca, table[:, 0], atol=1e-3)
    np.testing.assert_allclose(s.min_ca, table[:, 1], atol=2e-3)
    np.testing.assert_allclose(s.max_ca, table[:, 2], atol=2e-3)
    np.testing.assert_allclose(s.mean_alpha, table[:, 3], atol=2e-3)


def test_CA_1b_exact_release_reproduces_the_issue_values_at_dt_0_01():
    s = studies.stimulation_period_study(PERIODS, dt=0.01, scheme="exact_release")
    np.testing.assert_allclose(s.mean_ca, [0.1876, 0.1654, 0.1472], atol=1e-4)


def test_CA_1b_forward_euler_at_1e_4_is_within_1e_4_of_converged():
    s = studies.stimulation_period_study(PERIODS, dt=1e-4, scheme="forward_euler")
    np.testing.assert_allclose(s.mean_ca, [r[0] for r in CA_1B], atol=1e-4)


# --- CA-2: pipeline time scale -------------------------------------------------


def _pipeline(interval_ms, s_c=1e-3):
    tt = ch.pulse_train_times(interval_ms, 40.0)  # t_i < 40 ms
    return studies.pipeline_calcium(tt, t_end_ms=60.0, dt_ms=0.003, calcium_time_scale=s_c, record_every=1,
                               window_ms=(0.0, 60.0))


def test_CA_2_activation_ordering_over_intervals():
    mean = [float(_pipeline(T).stats.mean_alpha[0]) for T in (5, 10, 15)]
    assert mean[0] > mean[1] > mean[2]
    # the ordering holds for the alternative reading s_c = 1 as well (SPEC.md §3.4)
    alt = [float(_pipeline(T, s_c=1.0).stats.mean_alpha[0]) for T in (5, 10, 15)]
    assert alt[0] > alt[1] > alt[2]


@pytest.mark.parametrize("i, T", list(enumerate((5, 10, 15))))
def test_CA_2_pipeline_numbers_match_the_3_4_table(i, T):
    r = _pipeline(T)
    assert r.parameter_set == "pipeline" and r.params.ca0 == 0.0
    t_ms = r.times_excitation
    assert t_ms[-1] == pytest.approx(60.0)
    alpha = r.alpha[:, 0]
    a40 = np.interp(40.0, t_ms, alpha)
    assert abs(a40 - (0.7996, 0.7923, 0.7791)[i]) < 1e-4
    assert abs(r.stats.mean_alpha[0] - (0.722, 0.694, 0.671)[i]) < 1e-3
    assert abs(r.stats.max_alpha[0] - (0.7996, 0.7931, 0.7819)[i]) < 1e-4
    assert r.stats.mean_alpha[0] == pytest.approx(alpha.mean(), rel=1e-12)


# --- scheme behaviour ------------------------------------------------------------


@pytest.mark.parametrize("ca0", [0.0, 0.2])
def test_below_positivity_bound_forward_euler_stays_in_range_for_any_phase(ca0):
    dt = 0.0074
    assert dt <= ch.positivity_bound()
    phases = np.linspace(0.0, dt, 37, endpoint=False)
    res = ch.simulate_calcium([ch.pulse_train_times(0.5, 10.0, ph) for ph in phases], 10.0, dt=dt, ca0=ca0,
                              window=(0.0, 10.0))
    assert res.stats.min_ca.min() >= 0.0
    assert res.stats.max_ca.max() <= 0.2


def test_at_dt_0_01_some_pulse_phase_overshoots_ca_star():
    # above the positivity bound (ratio 1.34) the invariant is lost for pulses sampled near the peak
    dt = 0.01
    phases = np.linspace(0.0, dt, 37, endpoint=False)
    res = ch.simulate_calcium([ch.pulse_train_times(0.5, 10.0, ph) for ph in phases], 10.0, dt=dt, ca0=0.0,
                              window=(0.0, 10.0))
    assert res.stats.max_ca.max() > 0.2


def test_above_stability_bound_peak_sampling_diverges_but_grid_pulses_stay_bounded():
    dt, tend = 0.02, 10.0
    assert dt > ch.stability_bound()
    peak = ch.simulate_calcium(ch.pulse_train_times(0.5, tend, 0.018), tend, dt=dt, record_every=1,
                               allow_unstable=True)
    assert np.all(np.isfinite(peak.calcium))
    assert np.abs(peak.calcium).max() > 1.0  # leaves [0, [Ca]*] by two orders of magnitude
    assert peak.times[-1] <= tend + 1e-12
    if peak.diverged:
        assert peak.steps_done == peak.diverged_at_step - 1 == peak.calcium.shape[0] - 1
    grid = ch.simulate_calcium(ch.pulse_train_times(0.5, tend, 0.0), tend, dt=dt, record_every=1,
                               allow_unstable=True)
    assert not grid.diverged
    assert grid.calcium.min() >= 0.0 and grid.calcium.max() <= 0.2


def test_unstable_run_that_overflows_returns_only_finite_history():
    # pulses every 0.04 s sampled near their peak with dt = 0.02: node 0 grows until its state is
    # non-finite (step 1087); node 1 (pulses on the grid) stays bounded. Every output stops at the last
    # step whose state is finite for all nodes, and no NaN is returned.
    T, dt = 60.0, 0.02
    lists = [ch.pulse_train_times(0.04, T, dt - 0.002), ch.pulse_train_times(0.04, T, 0.0)]
    r = ch.simulate_calcium(lists, T, dt=dt, record_every=1, window=(0.0, T), allow_unstable=True)
    assert r.diverged and 0 < r.diverged_at_step < r.n_steps
    assert r.steps_done == r.diverged_at_step - 1
    assert r.calcium.shape == (r.steps_done + 1, 2)
    assert np.all(np.isfinite(r.calcium)) and np.all(np.isfinite(r.final_ca))
    np.testing.assert_array_equal(r.final_ca, r.calcium[-1])
    assert r.stats.n_samples == r.steps_done + 1
    np.testing.assert_allclose(r.stats.mean_ca, r.calcium.mean(axis=0), rtol=1e-12)
    assert np.abs(r.calcium[:, 0]).max() > 1e50
    assert 0.0 <= r.calcium[:, 1].min() and r.calcium[:, 1].max() <= 0.2
    with pytest.raises(StabilityError):
        ch.simulate_calcium(lists, T, dt=dt)


def test_stability_error_names_the_bound():
    with pytest.raises(StabilityError, match=r"stability bound .*= 0\.01492"):
        ch.simulate_calcium([0.0, 0.5], 1.0, dt=0.02)
    assert issubclass(StabilityError, InputError)


def test_ragged_arrival_lists_equal_single_node_runs():
    lists = [[0.1, 0.6, 0.61], [], [0.0, 0.25, 0.5, 0.75], [0.333], [-0.2, 0.4]]
    multi = ch.simulate_calcium(lists, 2.0, dt=0.005, record_every=3, window=(0.5, 2.0))
    for j, lst in enumerate(lists):
        one = ch.simulate_calcium([lst], 2.0, dt=0.005, record_every=3, window=(0.5, 2.0), allow_empty=True)
        np.testing.assert_array_equal(multi.calcium[:, j], one.calcium[:, 0])
        assert multi.stats.mean_ca[j] == one.stats.mean_ca[0]
        assert multi.stats.max_alpha[j] == one.stats.max_alpha[0]


def test_crossing_detector_output_feeds_the_calcium_model():
    t = np.linspace(0.0, 1.0, 1001)
    V = np.stack([np.cos(2 * np.pi * 3 * t), np.cos(2 * np.pi * 5 * t + 1.0)], axis=1) + 0.5
    lists = myoscale.detect_crossings(t, V, level=0.0)  # one array per node
    indptr = np.concatenate([[0], np.cumsum([c.size for c in lists])])  # the CSR form of the same events
    values = np.concatenate(lists)
    a = ch.simulate_calcium(lists, 1.0, dt=0.001, record_every=10)
    b = ch.simulate_calcium(ch.ArrivalLists.from_csr(indptr, values), 1.0, dt=0.001, record_every=10)
    np.testing.assert_array_equal(a.calcium, b.calcium)
    assert a.calcium.shape == (101, 2)


def test_window_statistics_equal_statistics_of_the_history():
    lists = [ch.pulse_train_times(P, 4.0) for P in (0.3, 0.7)]
    r = ch.simulate_calcium(lists, 4.0, dt=0.005, scheme="exact_release", record_every=1, window=(1.0, 3.0))
    sel = (r.times >= 1.0 - 1e-12) & (r.times <= 3.0 + 1e-12)
    assert r.stats.n_samples == sel.sum() == 401
    np.testing.assert_allclose(r.stats.mean_ca, r.calcium[sel].mean(axis=0), rtol=1e-13)
    np.testing.assert_array_equal(r.stats.min_ca, r.calcium[sel].min(axis=0))
    np.testing.assert_allclose(r.stats.mean_alpha, r.alpha[sel].mean(axis=0), rtol=1e-13)
    np.testing.assert_allclose(r.stats.max_alpha, r.alpha[sel].max(axis=0), rtol=1e-14)
    np.testing.assert_array_equal(r.final_ca, r.calcium[-1])


def test_threads_do_not_change_results():
    rng = np.random.default_rng(1)
    n = 1000  # several blocks
    lists = ch.ArrivalLists(np.arange(0, 3 * n + 1, 3, dtype=np.int64), np.sort(rng.uniform(0, 2, (n, 3)), axis=1).ravel())
    a = ch.simulate_calcium(lists, 2.0, dt=0.01, window=(0, 2), threads=1)
    b = ch.simulate_calcium(lists, 2.0, dt=0.01, window=(0, 2), threads=2)
    np.testing.assert_array_equal(a.stats.mean_ca, b.stats.mean_ca)
    np.testing.assert_array_equal(a.final_ca, b.final_ca)


def test_pure_uptake_needs_allow_empty_and_decays():
    r = ch.simulate_calcium([[]], 1.0, dt=0.01, allow_empty=True, record_every=100)
    assert r.calcium[-1, 0] < r.calcium[0, 0] == 0.2


# --- bad input ------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(arrivals=[]), "empty"),
        (dict(arrivals=[[], []]), "empty"),
        (dict(arrivals=[0.5, 0.1]), "sorted"),
        (dict(arrivals=[[0.1], [0.3, 0.2]]), "node 1 must be sorted"),
        (dict(arrivals=[[0.1, np.nan]]), "non-finite"),
        (dict(arrivals=[[0.1], [0.2]], ca0=[0.1, 0.1, 0.1]), "one entry per node"),
        (dict(arrivals=[0.1], ca0=-0.1), "ca0"),
        (dict(arrivals=[0.1], ca0=0.5), "ca0"),
        (dict(arrivals=[0.1], dt=-0.01), "dt"),
        (dict(arrivals=[0.1], dt=0.02), "stability bound"),
        (dict(arrivals=[0.1], scheme="rk4"), "scheme"),
        (dict(arrivals=[0.1], params="mouse"), "parameter set"),
        (dict(arrivals=[0.1], t_end="1"), "t_end"),
        (dict(arrivals=[0.1], window=(5.0, 6.0)), "contains no time step"),
        (dict(arrivals=[0.1], window=(0.8, 0.2)), "start <= end"),
        (dict(arrivals=[0.1], t_end=-1.0), "t_end"),
        (dict(arrivals=[0.1], record_every=0), "record_every"),
    ],
)
def test_bad_simulation_input_is_refused_with_a_clear_message(kwargs, match):
    args = dict(t_end=1.0, dt=0.01)
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        ch.simulate_calcium(**args)


@pytest.mark.parametrize(
    "changes, match",
    [
        (dict(r0=-0.2), "r0"),
        (dict(vm=-0.047), "vm"),
        (dict(km=-0.2), "km"),
        (dict(ca_star=0.0), "ca_star"),
        (dict(ca0=-0.1), "ca0"),
        (dict(ca0=0.3), "must not exceed ca_star"),
        (dict(tau2=0.005), "differ"),
        (dict(tau1=0.0), "tau1"),
        (dict(mu=-1.0), "mu"),
        (dict(foo=1.0), "foo"),
    ],
)
def test_parameters_outside_physical_range_are_refused(changes, match):
    with pytest.raises(InputError, match=match):
        ch.calcium_parameters("rat", **changes)


def test_other_bad_inputs():
    with pytest.raises(InputError, match="non-negative concentration"):
        ch.activation([0.1, -0.01])
    with pytest.raises(InputError, match="a <= b"):
        ch.pulse_integral(1.0, 0.0)
    with pytest.raises(InputError, match="indptr must start at 0"):
        ch.ArrivalLists.from_csr(np.array([0, 3]), np.array([0.1, 0.2]))
    with pytest.raises(InputError, match="integer"):
        ch.ArrivalLists.from_csr(np.array([0.0, 1.0]), np.array([0.1]))
    with pytest.raises(InputError, match="1D array"):
        ch.arrival_lists(np.zeros((2, 2)))
    with pytest.raises(InputError, match="period"):
        ch.pulse_train_times(0.0, 1.0)
    with pytest.raises(InputError, match="periods"):
        studies.stimulation_period_study((0.5, -1.0))
    with pytest.raises(InputError, match="calcium_time_scale"):
        studies.pipeline_calcium([0.0], calcium_time_scale=0.0)
