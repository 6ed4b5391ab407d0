"""Two Python threads on one excitation model at once (issue #10): the
solvers release the GIL and share nothing mutable, so each thread gets the
result of a serial run, bit for bit."""
import numpy as np

from myoscale.excitation import fitzhugh_nagumo as fhn
from myoscale.excitation import hodgkin_huxley as hh
from _concurrency import twice as _twice


def test_two_threads_run_fhn_cables_with_one_parameter_object():
    p = fhn.parameter_set("S1")

    def run():
        return fhn.solve_cable(p, length=20.0, dx=0.05, dt=0.02, t_end=10.0, scheme="btcs",
                               stimulus_current=-800.0, stimulus_duration=0.1, probe_x=[10.0])

    serial = run()
    for r in _twice(run):
        np.testing.assert_array_equal(r.v_final, serial.v_final)
        np.testing.assert_array_equal(r.probe_v, serial.probe_v)


def test_two_threads_run_hh_cables_with_one_parameter_object():
    p = hh.HhParameters()

    def run():
        return hh.solve_cable(length=1.5, dx=0.01, dt=0.01, t_end=4.0, params=p, probes=[1.0])

    serial = run()
    for r in _twice(run):
        np.testing.assert_array_equal(r.V_probes, serial.V_probes)
        assert r.peak_V == serial.peak_V
