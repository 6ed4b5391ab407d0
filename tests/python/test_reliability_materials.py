"""Regression tests of issue #10 for mechanics.materials (items 2, 4, 12)."""
import numpy as np
import pytest

import myoscale
from myoscale.mechanics import MaterialAssignment, make_material, materials as mat

from _interrupt import check_interrupts


def _random_F(n, seed=1):
    rng = np.random.default_rng(seed)
    return np.eye(3) + rng.uniform(-0.1, 0.1, (n, 3, 3))


def test_item2_material_evaluate_at_100000_threads_on_100000_points():
    m = make_material("blemker_muscle")
    F = _random_F(10**5)
    N = np.array([0.0, 0.0, 1.0])
    r = m.evaluate(F, N, 0.5, threads=100000, extras=False)
    r1 = m.evaluate(F, N, 0.5, threads=1, extras=False)
    assert np.array_equal(r.P, r1.P) and np.array_equal(r.A, r1.A)


def test_item2_assignment_evaluate_at_100000_threads():
    a = MaterialAssignment({1: "tendon", 2: "ct_soft"})
    F = _random_F(10**4, 2)
    labels = np.arange(10**4) % 2 + 1
    r = a.evaluate(labels, F, threads=100000, tangent=False)
    assert np.array_equal(r.P, a.evaluate(labels, F, threads=1, tangent=False).P)


@pytest.mark.parametrize("law", ["rubber_5_3", "tendon", "guccione", "blemker_muscle", "neo_hookean"])
def test_item4_overflow_raises_numerical_error_naming_the_point(law):
    m = make_material(law)
    N = np.array([1.0, 0.0, 0.0])
    with pytest.raises(myoscale.NumericalError, match="overflow"):
        m.evaluate(1e120 * np.eye(3), N, 0.0)
    F = np.stack([np.eye(3), np.eye(3), 1e120 * np.eye(3)])
    with pytest.raises(myoscale.NumericalError, match="at point 2"):
        m.evaluate(F, N, 0.0)


def test_item4_response_overflow_with_finite_det_F():
    # det F = 1e-60 is finite, but (I1b - 3)^3 overflows: W and P are not finite
    F = np.diag([1e60, 1e-60, 1e-60])
    with pytest.raises(myoscale.NumericalError, match="not finite at point 0"):
        make_material("rubber_5_3").evaluate(F)


def test_item4_every_law_output_checked_for_finiteness():
    for name in mat.list_named_sets():
        m = make_material(name)
        r = m.evaluate(_random_F(20, 3), np.array([0.0, 1.0, 0.0]), 0.4)
        for x in (r.P, r.S, r.sigma, r.W, r.A):
            assert np.all(np.isfinite(x)), name


def test_item12_interrupt_material_evaluation():
    # One long C++ call (4e6 points with tangents on one thread, seconds). A SIGINT that
    # arrives while the child still imports and sets up (a loaded machine) is held back
    # and re-sent 0.3 s into the call, so that it always lands inside the C++ loop.
    check_interrupts("""
        import os, signal, threading
        early = []
        signal.signal(signal.SIGINT, lambda *a: early.append(1))
        import numpy as np
        from myoscale.mechanics import make_material
        m = make_material("guccione")
        F = np.tile(np.eye(3) * 1.01, (4000000, 1, 1))
        signal.signal(signal.SIGINT, signal.default_int_handler)
        if early:
            threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
        m.evaluate(F, [1.0, 0.0, 0.0], threads=1, extras=False)
    """, start_delay=5.0)
