"""Two Python threads on one 3D FHN model at once (issue #10): assembly, the stability bound and the
runs release the GIL and share nothing mutable (the model's operators are read-only, every run
owns its state and buffers), so each thread gets the result of a serial run, bit for bit."""
import numpy as np

from myoscale.excitation import monodomain as mono
from _concurrency import run_in_threads, twice

S_3D = (0.3, 0.5, 0.3)


def _model(threads=None):
    return mono.Monodomain.box((3, 11, 3), S_3D, fibres=(0.0, 1.0, 0.0), threads=threads)


def test_two_threads_run_one_model():
    m = _model()
    zone = mono.slab(1, -1.0, 0.5)

    def run():
        return m.run("S3", t_end=0.9, zones=zone, probes=[[0.3, 2.5, 0.3]])

    serial = run()
    assert np.isfinite(serial.arrival).sum() > 10  # the wave runs: the threads do real work
    for r in twice(run):
        np.testing.assert_array_equal(r.arrival, serial.arrival)
        np.testing.assert_array_equal(r.probe_v, serial.probe_v)
        np.testing.assert_array_equal(r.w_final, serial.w_final)


def test_two_threads_run_both_schemes_and_the_bound_on_one_model():
    m = _model(threads=1)
    zone = mono.slab(1, -1.0, 0.5)
    fe = lambda: m.run("S3", t_end=0.6, zones=zone).v_final  # noqa: E731
    im = lambda: m.run("S3", t_end=0.6, zones=zone, scheme="imex", dt=0.004).v_final  # noqa: E731
    bound = lambda: m.stability("S3").dt_bound  # noqa: E731
    serial = [fe(), im(), bound()]
    out = run_in_threads([fe, im, bound, fe])
    np.testing.assert_array_equal(out[0], serial[0])
    np.testing.assert_array_equal(out[1], serial[1])
    assert out[2] == serial[2]
    np.testing.assert_array_equal(out[3], serial[0])


def test_two_threads_assemble_models_at_once():
    serial = _model().stiffness()
    for k in twice(lambda: _model().stiffness()):
        assert (k != serial).nnz == 0
