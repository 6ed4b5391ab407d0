"""Two Python threads on one object (issue #10): the calcium and Huxley runs
release the GIL; sharing arrival lists or a parameter struct between threads
gives the serial results."""
import numpy as np

from myoscale import chemistry as ch
from myoscale import crossbridge as cb
from myoscale import motor_units as mu
from _concurrency import twice as _twice


def test_two_threads_share_one_arrival_list_and_parameter_struct():
    rng = np.random.default_rng(3)
    al = ch.arrival_lists([np.sort(rng.uniform(0, 2, 5)) for _ in range(600)])
    p = ch.calcium_parameters("rat")
    serial = ch.simulate_calcium(al, 2.0, dt=0.001, params=p, record_every=50, window=(0.5, 2.0))
    a, b = _twice(lambda: ch.simulate_calcium(al, 2.0, dt=0.001, params=p, record_every=50, window=(0.5, 2.0)))
    for r in (a, b):
        np.testing.assert_array_equal(r.calcium, serial.calcium)
        np.testing.assert_array_equal(r.stats.mean_alpha, serial.stats.mean_alpha)


def test_two_threads_share_one_huxley_parameter_struct():
    p = cb.huxley_parameters(coupling="loose")
    serial = cb.solve_ftfs(10.0, 0.001, 0.3, params=p, alpha=0.6, record_every=50)
    a, b = _twice(lambda: cb.solve_ftfs(10.0, 0.001, 0.3, params=p, alpha=0.6, record_every=50))
    for r in (a, b):
        np.testing.assert_array_equal(r.snapshots, serial.snapshots)
        np.testing.assert_array_equal(r.q1, serial.q1)
    c, d = _twice(lambda: cb.solve_characteristic(10.0, 0.002, 0.3, params=p))
    np.testing.assert_array_equal(c.n, d.n)


def test_two_threads_share_one_drive_for_spike_trains():
    t = np.linspace(0, 5, 501)
    drive = np.clip(8 * t, 0, 35)
    serial = mu.spike_trains(t, drive, 120, seed=4)
    a, b = _twice(lambda: mu.spike_trains(t, drive, 120, seed=4))
    for r in (a, b):
        np.testing.assert_array_equal(r.times, serial.times)
        np.testing.assert_array_equal(r.indptr, serial.indptr)
