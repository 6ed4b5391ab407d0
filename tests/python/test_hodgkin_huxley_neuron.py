"""Cross-check of the HH cable against NEURON (an independent code), issue #14.

The NEURON model is bench/bench_hh.py's NeuronCable: the SPEC.md §1.2 cable in
NEURON's units, its hh mechanism shifted to rest = 0 mV, celsius = 6.3, exact
rates. Both codes run Hines' staggered Crank-Nicolson (NEURON: secondorder = 2).
The two space discretizations differ only at x = 0: myoscale's node 0 carries
half a cell and the injected current (SPEC.md's ghost node), NEURON's current
enters a zero-area end node half a segment from the first centre. That changes
the launch of the wave by O(dx^2) (measured: 0.0398, 0.0106, 0.0027 ms at dx =
0.02, 0.01, 0.005), not the wave: the speeds agree to 1e-5 and the V(t) traces
at 1.5 cm, aligned by their arrival times, to 0.01 mV.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("neuron")

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/
from bench.bench_hh import NeuronCable, _arrival, import_neuron  # noqa: E402

from myoscale.excitation import hodgkin_huxley as hh  # noqa: E402

DT = 0.01
X_PROBE = 1.5  # cm: a myoscale node (dx = 0.01, 0.005) and a NEURON centre (odd nseg)


@pytest.fixture(scope="module")
def pairs():
    """(myoscale run, NEURON speed, NEURON V(t) at 1.5 cm) at dx = 0.01 and 0.005 (nseg 301, 601)."""
    h = import_neuron()
    out = {}
    for dx, nseg in ((0.01, 301), (0.005, 601)):
        cable = NeuronCable(h, 3.0 / nseg, probes=[X_PROBE])
        try:
            assert cable.probe_x == [pytest.approx(X_PROBE, abs=1e-12)]
            c_neuron = cable.run(DT, secondorder=2)
            V_neuron = cable.probe_V()[:, 0]
        finally:
            cable.close()
        mine = hh.solve_cable(dx=dx, dt=DT, probes=[X_PROBE], arrival_positions=[1.0, 2.0], scheme="crank_nicolson")
        out[dx] = (mine, c_neuron, V_neuron)
    return out


def test_HH_speed_agrees_with_NEURON(pairs):
    for dx, (mine, c_neuron, _) in pairs.items():
        # measured 7.7e-6 (dx 0.01) and 3.3e-6 (0.005)
        assert mine.conduction_speed() == pytest.approx(c_neuron, rel=1e-4)
        assert mine.conduction_speed() == pytest.approx(0.2104, abs=0.001)  # HH-1 (b) for both


def test_HH_V_trace_at_a_probe_agrees_with_NEURON(pairs):
    t = np.arange(round(12.0 / DT) + 1) * DT
    raw = {}
    for dx, (mine, _, V_neuron) in pairs.items():
        V = mine.V_probes[:, 0]
        assert V.shape == V_neuron.shape == t.shape
        raw[dx] = np.max(np.abs(V - V_neuron))
        # Aligned by the arrival at 1.5 cm, the traces agree (measured 0.003 and 0.010 mV) ...
        shift = _arrival(0.0, DT, V_neuron) - _arrival(0.0, DT, V)
        assert abs(shift) < 0.02  # ms; measured 0.0106, 0.0027
        aligned = np.interp(t + shift, t, V_neuron)
        assert np.max(np.abs(aligned - V)[t < 11.0]) < 0.05
        assert np.max(V) == pytest.approx(np.max(V_neuron), abs=0.05)
    # ... and the raw difference (the launch offset) shrinks at second order in dx: 2.34 -> 0.60 mV.
    assert raw[0.005] < 1.0
    assert 3.0 < raw[0.01] / raw[0.005] < 5.0
