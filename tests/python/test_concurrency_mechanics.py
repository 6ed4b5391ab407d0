"""Two Python threads solving on one MechanicsModel (issue #10): the solves are
serialized by the model's lock (each sets the terms of the model's one C++ problem and
builds its own linear solver inside the lock, with the GIL released), give the serial
results, and each result keeps the activation it was solved with."""

import numpy as np

from myoscale import meshfree as mf
from myoscale.mechanics import MechanicsModel, NewtonOptions, Pressure, Traction, fixed

from _concurrency import run_in_threads as _run_in_threads


def left(x):
    return np.isclose(x[:, 0], 0.0)


def right(x):
    return np.isclose(x[:, 0], 2.0)


def test_two_threads_solve_on_one_model():
    model = MechanicsModel(mf.grid_nodes((5, 3, 3), 0.5), "rubber_5_3")
    pull = dict(tractions=[Traction(right, (0.2, 0.0, 0.0))], options=NewtonOptions(load_steps=3))
    push = dict(pressures=[Pressure(right, 0.1)], options=NewtonOptions(load_steps=2))
    ref_pull = model.solve([fixed(left, "clamp")], **pull)
    ref_push = model.solve([fixed(left, "clamp")], **push)
    for _ in range(3):
        a, b = _run_in_threads([lambda: model.solve([fixed(left, "clamp")], **pull),
                                lambda: model.solve([fixed(left, "clamp")], **push)])
        assert a.converged and b.converged
        assert np.array_equal(a.u, ref_pull.u) and np.array_equal(b.u, ref_push.u)
        assert np.array_equal(a.reactions["clamp"], ref_pull.reactions["clamp"])
        assert np.array_equal(a.cauchy_stress(), ref_pull.cauchy_stress())
        assert np.array_equal(b.cauchy_stress(), ref_push.cauchy_stress())


def test_two_threads_run_sequences_and_set_the_activation_on_one_model():
    n = 45
    model = MechanicsModel(mf.grid_nodes((5, 3, 3), 0.5), "blemker_muscle", fibres=np.tile([1.0, 0, 0], (n, 1)))
    ends = [fixed(left, "base"), fixed(right, "end")]
    times = [0.3, 0.6, 0.9]
    up = np.repeat(np.array([0.05, 0.1, 0.15])[:, None], n, axis=1)
    down = up[::-1].copy()
    ref_up = model.sequence(ends, times, up, store="all")
    ref_down = model.sequence(ends, times, down, store="all")
    for _ in range(2):
        a, b, _ = _run_in_threads([lambda: model.sequence(ends, times, up, store="all"),
                                   lambda: model.sequence(ends, times, down, store="all"),
                                   lambda: model.set_activation(np.full(n, 0.2))])
        assert np.array_equal(a.states, ref_up.states) and np.array_equal(b.states, ref_down.states)
        assert np.array_equal(a.reactions["end"], ref_up.reactions["end"])
