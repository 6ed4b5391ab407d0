"""myoscale.signals: the crossing detector (SPEC.md §0, §1.2, §2.1; NMJ-1)."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, detect_crossings, first_crossing


def test_NMJ_1_one_event_per_downward_crossing():
    s = np.arange(6.0)
    y = np.array([1.2, 0.5, -1.0, -2.0, 1.0, -0.5])
    np.testing.assert_array_equal(detect_crossings(s, y), [2.0, 5.0])


def test_NMJ_1_chattering_signal_below_rearm_level_gives_exactly_one_event():
    t = np.linspace(0.0, 1.0, 201)
    # Drops through V_th = 0, then chatters around it (amplitude 0.3 < V_re = 0.5) for the rest.
    y = np.where(t < 0.1, 1.2, 0.3 * np.sin(2 * np.pi * 40 * t))
    assert detect_crossings(t, y, level=0.0, rearm_level=0.5).size == 1
    assert detect_crossings(t, y, level=0.0).size > 10  # without re-arm level it chatters


def test_NMJ_1_rearm_after_return_to_rest_gives_a_second_event():
    t = np.arange(8.0)
    y = np.array([1.2, -2.0, 0.3, -1.0, 1.0, 1.2, -2.0, -2.0])
    np.testing.assert_array_equal(detect_crossings(t, y, rearm_level=0.5), [1.0, 6.0])


def test_NMJ_1_refractory_time_is_respected():
    t = np.arange(7.0)
    y = np.array([1, -1, 1, -1, 1, 1, -1], dtype=float)
    np.testing.assert_array_equal(detect_crossings(t, y, refractory=2.5), [1.0, 6.0])
    np.testing.assert_array_equal(detect_crossings(t, y), [1.0, 3.0, 6.0])


def test_upward_interpolated_crossing_over_space_finds_the_front():
    x = np.linspace(0.0, 10.0, 101)
    v = np.tanh(x - 6.321)  # crosses 0 upward at 6.321
    pos = detect_crossings(x, v, level=0.0, direction="up", interpolate=True)
    assert pos.size == 1
    assert abs(pos[-1] - 6.321) < 2e-3  # linear interpolation error of tanh over dx = 0.1


def test_columns_match_single_signal_runs(rng):
    t = np.linspace(0, 10, 400)
    Y = np.cos(np.outer(t, rng.uniform(0.5, 3.0, 5)))
    cols = detect_crossings(t, Y, interpolate=True)
    assert len(cols) == 5
    for j in range(5):
        np.testing.assert_array_equal(cols[j], detect_crossings(t, Y[:, j], interpolate=True))
    first = first_crossing(t, Y)
    np.testing.assert_array_equal(first, [c[0] for c in detect_crossings(t, Y)])


def test_first_crossing_is_nan_without_a_crossing():
    t = np.arange(5.0)
    assert np.isnan(first_crossing(t, np.ones(5)))
    assert first_crossing(t, np.array([1.0, 0.5, -1.0, -1.0, -1.0])) == 2.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(s=[0, 1, 1], y=[1, 0, -1]), "strictly increasing"),
        (dict(s=[0, 1, 2], y=[1, 0]), "one sample per entry"),
        (dict(s=[0, 1, 2], y=[1, np.nan, 0]), "non-finite"),
        (dict(s=[0, 1, 2], y=[1, 0, -1], direction="sideways"), "direction"),
        (dict(s=[0, 1, 2], y=[1, 0, -1], rearm_level=-1.0), "rearm_level"),
        (dict(s=[0, 1, 2], y=[1, 0, -1], refractory=-1.0), "refractory"),
        (dict(s=[0, 1, 2], y=["a", "b", "c"]), "real numeric"),
    ],
)
def test_bad_input_is_refused_with_a_clear_message(kwargs, match):
    with pytest.raises(InputError, match=match):
        detect_crossings(**kwargs)


def test_exception_hierarchy_maps_to_python_builtins():
    assert issubclass(myoscale.InputError, ValueError)
    assert issubclass(myoscale.StabilityError, myoscale.InputError)
    assert issubclass(myoscale.NumericalError, ArithmeticError)
    assert issubclass(myoscale.SolverError, RuntimeError)
    assert issubclass(myoscale.InvertedConfigurationError, myoscale.SolverError)
