"""myoscale.motor_units: fibre counts (SPEC.md §4, MU-1), node assignment, recruitment and rate
coding after Fuglevand, Winter & Patla (1993)."""
import numpy as np
import pytest

from myoscale import InputError
from myoscale import chemistry as ch
from myoscale import motor_units as mu


def test_MU_1_fibre_counts_n_minus_1_convention():
    y = mu.fibre_counts(a=10, n=120, R=100)
    assert y.shape == (120,)
    assert y[0] == pytest.approx(10.0, rel=1e-12)
    assert y[-1] == pytest.approx(1000.0, rel=1e-6)
    assert y.sum() == pytest.approx(26090.31, rel=1e-6)
    assert np.all(np.diff(y) > 0)


def test_MU_1_fibre_counts_printed_n_convention():
    y = mu.fibre_counts(a=10, n=120, R=100, mu_exponent_convention="n")
    assert y[-1] == pytest.approx(962.35, rel=1e-6)
    assert y.sum() == pytest.approx(25305.26, rel=1e-6)


def test_fibre_counts_round_only_on_request():
    y = mu.fibre_counts()
    yi = mu.fibre_counts(round_to_int=True)
    assert y.dtype == np.float64 and yi.dtype == np.int64
    np.testing.assert_array_equal(yi, np.rint(y).astype(np.int64))
    assert yi[-1] == 1000
    assert mu.fibre_counts(a=5, n=1, R=100)[0] == 5.0


def test_node_assignment_is_deterministic_proportional_and_complete():
    y = mu.fibre_counts(a=10, n=20, R=30)
    a = mu.assign_nodes_to_units(5000, y, seed=7)
    b = mu.assign_nodes_to_units(5000, y, seed=7)
    c = mu.assign_nodes_to_units(5000, y, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    counts = np.bincount(a, minlength=20)
    assert counts.sum() == 5000
    # largest-remainder rounding: every unit within one node of its proportional share
    assert np.all(np.abs(counts - y / y.sum() * 5000) < 1.0)
    np.testing.assert_array_equal(np.bincount(c, minlength=20), counts)  # same sizes, other nodes


def test_recruitment_thresholds_and_peak_rates():
    rte = mu.recruitment_thresholds(120)
    assert rte[0] == pytest.approx(np.exp(np.log(30) / 120))
    assert rte[-1] == pytest.approx(30.0)
    pfr = mu.peak_firing_rates(120)
    assert pfr[0] == pytest.approx(34.7, abs=0.05)
    assert pfr[-1] == pytest.approx(25.0)


def test_firing_rate_law():
    p = mu.recruitment_parameters()
    rte = mu.recruitment_thresholds(120)
    pfr = mu.peak_firing_rates(120)
    E = np.array([0.5, 5.0, 20.0, 100.0])
    r = mu.firing_rates(E, 120)
    assert r.shape == (4, 120)
    expect = np.where(E[:, None] >= rte, np.minimum(p.min_firing_rate + p.gain * (E[:, None] - rte), pfr), 0.0)
    np.testing.assert_allclose(r, expect, rtol=1e-14)
    assert np.all(r[0] == 0.0)  # below every threshold
    np.testing.assert_allclose(r[-1], pfr)  # saturated at the peak rates
    assert mu.firing_rates(5.0, 120).shape == (120,)


def test_recruitment_number_of_active_units_increases_with_drive():
    drive = np.linspace(0.0, 35.0, 71)
    n_active = mu.active_units(drive, 120)
    assert n_active[0] == 0 and n_active[-1] == 120
    assert np.all(np.diff(n_active) >= 0)
    rte = mu.recruitment_thresholds(120)
    np.testing.assert_array_equal(mu.active_units(rte, 120), np.arange(1, 121))  # each threshold adds one
    # the same from the spike trains: units that fire at least once over 1 s of constant drive
    t = np.linspace(0.0, 1.0, 101)
    fired = [int((mu.spike_trains(t, np.full_like(t, E), 120, cv=0.0).counts > 0).sum()) for E in (2, 5, 10, 20, 31)]
    assert fired == [int(mu.active_units(E, 120)) for E in (2, 5, 10, 20, 31)]
    assert all(a < b for a, b in zip(fired, fired[1:]))


@pytest.mark.parametrize("E", [3.7, 12.3, 28.0, 60.0])
def test_deterministic_spike_count_equals_rate_law_prediction(E):
    T = 2.5
    t = np.linspace(0.0, T, 251)
    trains = mu.spike_trains(t, np.full_like(t, E), 120, cv=0.0)
    r = mu.firing_rates(E, 120)
    predicted = np.where(r > 0, np.floor(T * r) + 1, 0).astype(np.int64)  # spikes at k/r, k >= 0, k/r <= T
    np.testing.assert_array_equal(trains.counts, predicted)
    active = np.flatnonzero(r > 0)
    for i in active[:: max(1, active.size // 5)]:
        np.testing.assert_allclose(np.diff(trains.unit(i)), 1.0 / r[i], rtol=1e-12)


def test_train_pauses_below_threshold_and_restarts():
    t = np.linspace(0.0, 3.0, 301)
    E = np.where((t >= 1.0) & (t < 2.0), 0.5, 10.0)  # drops below every threshold for [1, 2)
    tr = mu.spike_trains(t, E, 10, cv=0.0)
    active = np.flatnonzero(mu.firing_rates(10.0, 10) > 0)
    assert active.size == 6 and np.all(tr.counts[6:] == 0)
    for i in active:
        s = tr.unit(i)
        assert not np.any((s > 1.0 + 1e-9) & (s < 2.0 - 1e-9))
        assert np.any(s >= 2.0) and s[0] == 0.0
        assert s[s >= 2.0][0] == pytest.approx(2.0)  # restarts at the first sample above threshold


def test_variable_trains_have_the_requested_cv_and_are_seeded():
    t = np.linspace(0.0, 200.0, 2001)
    E = np.full_like(t, 60.0)  # every unit recruited, rates at their peaks
    a = mu.spike_trains(t, E, 5, cv=0.2, seed=11)
    b = mu.spike_trains(t, E, 5, cv=0.2, seed=11)
    c = mu.spike_trains(t, E, 5, cv=0.2, seed=12)
    np.testing.assert_array_equal(a.times, b.times)
    assert not np.array_equal(a.times, c.times)
    r = mu.firing_rates(60.0, 5)
    np.testing.assert_allclose(r, mu.peak_firing_rates(5))
    for i in range(5):
        isi = np.diff(a.unit(i))
        assert isi.size > 2000
        assert isi.mean() == pytest.approx(1.0 / r[i], rel=0.02)
        assert isi.std() / isi.mean() == pytest.approx(0.2, abs=0.02)
        assert isi.min() > 0


def test_unit_trains_feed_the_calcium_model_per_node():
    y = mu.fibre_counts(a=10, n=8, R=10)
    labels = mu.assign_nodes_to_units(40, y, seed=3)
    t = np.linspace(0.0, 1.0, 101)
    trains = mu.spike_trains(t, np.full_like(t, 20.0), 8, cv=0.0)
    al = mu.node_arrivals(labels, trains)
    assert al.n_nodes == 40
    for j in (0, 17, 39):
        np.testing.assert_array_equal(al.node(j), trains.unit(labels[j]))
    per_node = ch.simulate_calcium(al, 1.0, dt=0.001, window=(0.5, 1.0))
    per_unit = ch.simulate_calcium(trains.as_arrivals(), 1.0, dt=0.001, window=(0.5, 1.0))
    np.testing.assert_array_equal(per_node.stats.mean_ca, per_unit.stats.mean_ca[labels])


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: mu.fibre_counts(R=0.5), "R"),
        (lambda: mu.fibre_counts(a=-1.0), r"motor_units\.a = -1"),
        (lambda: mu.fibre_counts(n=0), "n must be"),
        (lambda: mu.fibre_counts(mu_exponent_convention="n+1"), "mu_exponent_convention"),
        (lambda: mu.assign_nodes_to_units(10, [1.0, -2.0]), "non-negative"),
        (lambda: mu.assign_nodes_to_units(0, [1.0]), "n_nodes"),
        (lambda: mu.recruitment_parameters(recruitment_range=0.5), "recruitment_range"),
        (lambda: mu.recruitment_parameters(gain=-1.0), "gain"),
        (lambda: mu.recruitment_parameters(min_firing_rate=-8.0), "min_firing_rate"),
        (lambda: mu.recruitment_parameters(min_firing_rate=30.0), "min_firing_rate"),
        (lambda: mu.spike_trains([0.0, 1.0, 1.0], [1, 1, 1]), "strictly increasing"),
        (lambda: mu.spike_trains([0.0, 1.0, 2.0], [1, 1]), "one sample per time"),
        (lambda: mu.spike_trains([0.0, 1.0], [1, np.nan]), "non-finite"),
        (lambda: mu.spike_trains([0.0, 1.0], [1, 1], cv=0.4), "cv"),
        (lambda: mu.spike_trains([0.0, 1.0], [1, 1], cv=-0.1), "cv"),
        (lambda: mu.spike_trains([0.0, 1.0], [1, 1], seed=-1), "seed"),
        (lambda: mu.firing_rates([1.0], 120, params="fuglevand"), "parameter set"),
        (lambda: mu.firing_rates([1.0], 120, params=3.0), "params"),
        (lambda: mu.assign_nodes_to_units(10, [1, 2, 3], seed=-1), "seed"),
        (lambda: mu.node_arrivals(np.array([0, 5]), mu.spike_trains([0.0, 1.0], [10, 10], 3, cv=0)), "labels"),
    ],
)
def test_bad_motor_unit_input_is_refused_with_a_clear_message(call, match):
    with pytest.raises(InputError, match=match):
        call()
