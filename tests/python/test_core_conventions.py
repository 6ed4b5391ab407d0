"""Package-wide conventions (issues #10, #11): the error hierarchy, parameter
tables read from C++, the step-count rule, the memory budget, thread counts."""
import json

import numpy as np
import pytest

import myoscale
from myoscale import Parameters, _core, errors
from myoscale import _validate as v
from myoscale.parameters import models, parameter_info


@pytest.mark.parametrize("name,builtin", [
    ("InputError", ValueError),
    ("StabilityError", ValueError),
    ("MemoryBudgetError", MemoryError),
    ("NumericalError", ArithmeticError),
    ("SolverError", RuntimeError),
    ("InvertedConfigurationError", RuntimeError),
])
def test_every_error_is_a_myoscale_error_and_its_builtin(name, builtin):
    cls = getattr(myoscale, name)
    assert issubclass(cls, myoscale.Error)
    assert issubclass(cls, builtin)


def test_stability_and_inverted_errors_derive_from_their_parents():
    assert issubclass(myoscale.StabilityError, myoscale.InputError)
    assert issubclass(myoscale.MemoryBudgetError, myoscale.InputError)
    assert issubclass(myoscale.InvertedConfigurationError, myoscale.SolverError)


def test_interrupted_is_a_keyboard_interrupt_not_an_error():
    assert issubclass(myoscale.Interrupted, KeyboardInterrupt)
    assert not issubclass(myoscale.Interrupted, Exception)
    e = errors.interrupted("stopped", result=42)
    assert e.result == 42


def test_errors_raised_in_cpp_are_caught_by_the_base():
    with pytest.raises(myoscale.Error):
        _core.step_count(1.0, 0.0, "t_end")
    with pytest.raises(myoscale.Error, match="fhn.c5 = -1 time is outside"):
        _core.FhnParameters(c5=-1.0)


def test_step_count_is_round_half_away_from_zero():
    assert v.step_count(0.25, 0.1) == 3  # Python's round(2.5) would give 2
    assert v.step_count(30.0, 0.02) == 1500
    with pytest.raises(myoscale.InputError, match="t_end"):
        v.step_count(1e300, 1e-3)


def test_numeric_strings_are_not_numbers():
    with pytest.raises(myoscale.InputError, match="dx must be a number"):
        v.positive("dx", "0.1")
    with pytest.raises(myoscale.InputError, match="must be a number"):
        v.finite("x", True)
    assert v.positive("dx", np.float32(0.5)) == 0.5


def test_threads_none_means_all_and_below_one_is_refused():
    assert v.threads("threads", None) == 0
    assert v.threads("threads", 3) == 3
    for bad in (0, -1, 2.5, "2"):
        with pytest.raises(myoscale.InputError, match="threads"):
            v.threads("threads", bad)
    assert 1 <= myoscale.max_threads() < 100000


def test_memory_budget_refuses_with_both_sizes_and_can_be_reset():
    try:
        myoscale.set_memory_budget(1e6)
        assert myoscale.memory_budget() == 1e6
        with pytest.raises(myoscale.MemoryBudgetError, match=r"the grid needs 2 GB, above the memory budget of 1 MB"):
            v.memory("the grid", 2e9)
        with pytest.raises(MemoryError):
            v.memory("the grid", 2e9)
    finally:
        myoscale.set_memory_budget(None)
    assert myoscale.memory_budget() == pytest.approx(myoscale.available_memory(), rel=0.2)


def test_parameters_read_defaults_units_ranges_and_sets_from_cpp():
    p = Parameters("fhn", set="S1")
    assert p["c5"] == 12.5 and p.c5 == 12.5 and p.set_name == "S1"
    q = p.replace(c5=10.0)
    assert q.c5 == 10.0 and p.c5 == 12.5
    with pytest.raises(myoscale.InputError, match=r"fhn\.c3 = 0 1/time is outside \(0, inf\)"):
        p.replace(c3=0.0)
    with pytest.raises(myoscale.InputError, match="unknown parameter 'c9' of fhn"):
        Parameters("fhn", c9=1.0)
    with pytest.raises(myoscale.InputError, match="unknown parameter set 'S9' of fhn"):
        Parameters("fhn", set="S9")
    with pytest.raises(myoscale.InputError, match="fhn.c1 must be a number"):
        Parameters("fhn", c1="1")
    with pytest.raises(AttributeError):
        p.c1 = 2.0
    text = p.table()
    assert "c1" in text and "length^2/time" in text and "SPEC.md §1.3" in text


def test_parameters_round_trip_through_json_and_toml():
    p = Parameters("fhn", set="S3", c4=0.5)
    assert Parameters.from_json(p.to_json()) == p
    assert Parameters.from_toml(p.to_toml()) == p
    assert json.loads(p.to_json())["values"]["c4"] == 0.5
    with pytest.raises(myoscale.InputError):
        Parameters.from_toml("model = 3")


def test_every_table_has_units_ranges_and_in_range_defaults():
    """Walk every registered table: each parameter has a unit, a range and a
    default inside it or a required mark; each named set passes validation."""
    assert "fhn" in models()
    for model in models():
        table = _core.parameter_table(model)
        assert table["source"], model
        for info in parameter_info(model):
            assert info.unit, f"{model}.{info.name} has no unit"
            assert info.range, f"{model}.{info.name} has no range"
            assert info.source, f"{model}.{info.name} has no source"
            if info.default is None:
                assert info.required_by or table["sets"], f"{model}.{info.name} is required but nothing supplies it"
            else:
                assert info.contains(info.default), f"{model}.{info.name} default {info.default} outside {info.range}"
        for s in table["sets"]:
            Parameters(model, set=s["name"])  # each named set passes its own validation


def test_bound_parameter_struct_has_keyword_construction_and_as_dict():
    c = _core.FhnParameters(c1=2.0)
    assert c.c1 == 2.0 and c.c5 == 12.5
    assert c.as_dict()["c1"] == 2.0
    assert _core.FhnParameters.named_set("S2").c5 == 3.0
    with pytest.raises(myoscale.InputError, match="fhn.c1 = -1"):
        c.c1 = -1.0
    with pytest.raises(myoscale.InputError, match="fhn.c1 must be a number"):
        c.c1 = "2"
    with pytest.raises(myoscale.InputError, match="unknown parameter 'q' of fhn"):
        _core.FhnParameters(q=1.0)
