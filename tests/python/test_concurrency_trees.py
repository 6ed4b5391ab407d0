"""Two Python threads on one neural tree at once (issue #10): solve_tree and
grow_tree release the GIL and share nothing mutable (the grid is read-only,
each growth has its own PCG64 stream), so each thread gets the serial result
bit for bit."""
import numpy as np

from myoscale.excitation import cable_tree as ct
from _concurrency import twice


def test_two_threads_run_fhn_on_one_grid():
    g = ct.resample(ct.y_tree(), 0.1)

    def run():
        return ct.solve_tree(g, "S1", probe_nodes=g.endings)

    serial = run()
    for r in twice(run):
        np.testing.assert_array_equal(r.arrival, serial.arrival)
        np.testing.assert_array_equal(r.probe_v, serial.probe_v)
        np.testing.assert_array_equal(r.nmj_time, serial.nmj_time)


def test_two_threads_grow_from_one_target_array():
    P = np.random.default_rng(3).uniform(0.0, 10.0, (3000, 3))

    def run():
        return ct.grow_tree(P, seed=4, root=(5, 5, -1), direction=(0, 0, 1), segment_length=0.5)

    serial = run()
    for t in twice(run):
        np.testing.assert_array_equal(t.points, serial.points)
        np.testing.assert_array_equal(t.served, serial.served)
