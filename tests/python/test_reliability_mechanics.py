"""Regression tests of the issue-#10 items of the mechanics solver (SPEC.md §8)."""
import threading

import numpy as np
import pytest

import myoscale
from myoscale import InputError, NumericalError, _core
from myoscale import meshfree as mf
from myoscale.mechanics import Dirichlet, MechanicsModel, NewtonOptions, Traction, fixed

from _interrupt import check_interrupts


def left(x):
    return np.isclose(x[:, 0], 0.0)


def right(x):
    return np.isclose(x[:, 0], 1.5)


@pytest.fixture(scope="module")
def model():
    return MechanicsModel(mf.grid_nodes((4, 3, 3), 0.5), "rubber_5_3")


def test_item4_overflow_in_assemble_is_a_numerical_error_not_an_inversion(model):
    res = model.solve([fixed(left)], tractions=[Traction(right, (0.1, 0, 0))], options=NewtonOptions(load_steps=1))
    with pytest.raises(NumericalError, match="cell .*overflow") as e:
        model.assemble(1e200 * res.u)
    assert "det F = " not in str(e.value) and not isinstance(e.value, myoscale.InvertedConfigurationError)


def test_item4_huge_traction_is_a_numerical_error(model):
    with pytest.raises(NumericalError, match="overflow") as e:
        model.solve([fixed(left)], tractions=[Traction(right, (1e300, 0, 0))], options=NewtonOptions(load_steps=1))
    assert not isinstance(e.value, myoscale.InvertedConfigurationError)


def test_item6_components_tuple_is_validated(model):
    with pytest.raises(InputError, match="components"):
        model.solve([Dirichlet(lambda x: np.isclose(x[:, 0], 0), (5,))])


def test_item6_cauchy_stress_state_index_is_validated(model):
    kw = dict(tractions=[Traction(right, (0.1, 0, 0))])
    res = model.solve([fixed(left)], options=NewtonOptions(load_steps=2), **kw)
    with pytest.raises(InputError, match="state"):
        res.cauchy_stress(99)
    with pytest.raises(InputError, match="state"):
        res.deformation_gradients(-3)
    assert res.cauchy_stress(-2).shape == (36, 3, 3)
    res = model.solve([fixed(left)], options=NewtonOptions(load_steps=2, store_states=False), **kw)
    with pytest.raises(InputError, match="store_states"):
        res.cauchy_stress(3)
    np.testing.assert_array_equal(res.cauchy_stress(), res.cauchy_stress(-1))


def test_item6_traction_returning_strings_names_the_traction(model):
    with pytest.raises(InputError, match="traction 0"):
        model.solve([fixed(left)], tractions=[Traction(right, lambda x: np.full((len(x), 3), "1.0"))])


def test_item9_dilation_in_rk_parameters_is_refused_not_ignored():
    with pytest.raises(InputError, match="dilation"):
        MechanicsModel(mf.grid_nodes((4, 3, 3), 0.5), "rubber_5_3", rk_parameters=mf.RKParameters(dilation=3.0))
    with pytest.raises(InputError, match="rk_parameters"):
        MechanicsModel(mf.grid_nodes((4, 3, 3), 0.5), "rubber_5_3", rk_parameters={"dilation": 3.0})


def test_item12_newton_is_interruptible_and_returns_the_last_converged_state():
    out = check_interrupts("""
    import numpy as np
    from myoscale import meshfree as mf
    from myoscale.mechanics import MechanicsModel, NewtonOptions, Traction, fixed
    model = MechanicsModel(mf.grid_nodes((8, 5, 5), 0.5), "rubber_5_3")
    try:  # 1000 load steps of two Newton iterations each: minutes
        model.solve([fixed(lambda x: np.isclose(x[:, 0], 0.0))],
                    tractions=[Traction(lambda x: np.isclose(x[:, 0], 3.5), (0.2, 0, 0))],
                    options=NewtonOptions(load_steps=1000, store_states=False))
    except myoscale.Interrupted as e:
        r = e.result
        print("LOAD", r.load, r.converged, r.step_loads.size, "load step" in str(e))
        raise
    """, start_delay=6.0, need_result=True)  # the delay covers imports and set-up on a loaded machine
    line = next(ln for ln in out.splitlines() if ln.startswith("LOAD"))
    _, load, converged, steps, named = line.split()
    assert 0.0 < float(load) < 1.0 and converged == "False" and int(steps) > 0 and named == "True"


def test_item12_assembly_polls_for_interrupts():
    """The tangent scatter polls (the flag set from a thread, as the SIGINT hook does)."""
    model = MechanicsModel(mf.grid_nodes((8, 5, 5), 0.5), "rubber_5_3")
    model.problem([fixed(left)])
    u = np.zeros((model.n_nodes, 3))
    timer = threading.Timer(0.05, _core._request_interrupt)
    timer.start()
    try:
        with pytest.raises(myoscale.Interrupted, match="tangent assembly|interrupted"):
            for _ in range(100_000):
                model.assemble(u)
    finally:
        timer.cancel()
        _core._clear_interrupt()
    R, K, _ = model.assemble(u)  # the flag was cleared
    assert K.shape == (600, 600)
