"""Two Python threads on one material object and one MaterialAssignment
(issue #10): a law is immutable, so concurrent evaluations give the same
numbers as serial ones."""
import numpy as np

from myoscale.mechanics import MaterialAssignment, make_material
from _concurrency import run_in_threads


def _run_two(fn):
    return run_in_threads([lambda: fn(0), lambda: fn(1)], timeout=60)


def _random_F(n, seed):
    rng = np.random.default_rng(seed)
    return np.eye(3) + rng.uniform(-0.1, 0.1, (n, 3, 3))


def test_two_threads_evaluate_one_material():
    m = make_material("blemker_muscle")
    F = [_random_F(2000, t) for t in range(2)]
    N = np.array([0.0, 0.0, 1.0])
    ref = [m.evaluate(F[t], N, 0.5).A for t in range(2)]
    got = _run_two(lambda t: [m.evaluate(F[t], N, 0.5).A for _ in range(5)])
    for t in range(2):
        for A in got[t]:
            assert np.array_equal(A, ref[t])


def test_two_threads_evaluate_one_assignment():
    a = MaterialAssignment({1: "tendon", 2: "guccione"})
    F = _random_F(3000, 7)
    labels = np.where(np.arange(3000) % 3 == 0, 1, 2)
    N = np.tile([1.0, 0.0, 0.0], (3000, 1))
    ref = a.evaluate(labels, F, N).P
    got = _run_two(lambda t: a.evaluate(labels, F, N).P)
    assert np.array_equal(got[0], ref) and np.array_equal(got[1], ref)
