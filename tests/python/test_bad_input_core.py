"""Bad-input cases of the package-level API: crossings, parameters, resources, errors."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError, Parameters, parameters, resources, signals

from _bad_input import Case, run_case

t = np.linspace(0.0, 1.0, 11)

CASES = [
    Case("myoscale.signals.detect_crossings", lambda: signals.detect_crossings(t, np.zeros(5)), InputError, "y"),
    Case("myoscale.signals.detect_crossings", lambda: signals.detect_crossings(t[::-1], t), InputError, "s"),
    Case("myoscale.signals.detect_crossings", lambda: signals.detect_crossings(t, t, level="0"), InputError, "level"),
    Case("myoscale.signals.detect_crossings", lambda: signals.detect_crossings(t, t, direction="left"),
         InputError, "direction"),
    Case("myoscale.signals.detect_crossings", lambda: signals.detect_crossings(t, t * np.nan), InputError, "y"),
    Case("myoscale.signals.detect_crossings", lambda: signals.detect_crossings(t, t, refractory=-1),
         InputError, "refractory"),
    Case("myoscale.signals.first_crossing", lambda: signals.first_crossing(t, "abc"), InputError, "y"),
    Case("myoscale.signals.first_crossing", lambda: signals.first_crossing(t, t, interpolate="yes"),
         InputError, "interpolate"),
    Case("myoscale.parameters.Parameters", lambda: Parameters("nope"), InputError, "unknown model 'nope'"),
    Case("myoscale.parameters.Parameters", lambda: Parameters(3), InputError, "model"),
    Case("myoscale.parameters.Parameters", lambda: Parameters("fhn", c1=float("nan")), InputError, r"fhn\.c1"),
    Case("myoscale.parameters.Parameters", lambda: Parameters("fhn", values=[1, 2]), InputError, "mapping"),
    Case("myoscale.parameters.Parameters", lambda: Parameters("fhn", set="S7"), InputError, "S7"),
    Case("myoscale.parameters.parameter_info", lambda: parameters.parameter_info("nope"), InputError, "nope"),
    Case("myoscale.parameters.named_sets", lambda: parameters.named_sets(None), InputError, "model"),
    Case("myoscale.parameters.describe", lambda: parameters.describe(7), InputError, "model"),
    Case("myoscale.resources.set_memory_budget", lambda: resources.set_memory_budget(-1), InputError, "nbytes"),
    Case("myoscale.resources.set_memory_budget", lambda: resources.set_memory_budget("1GB"), InputError, "nbytes"),
    Case("myoscale.resources.require_memory", lambda: resources.require_memory("a huge array", 1e30),
         MemoryBudgetError, "a huge array needs"),
]

EXEMPT = {
    "myoscale.resources.memory_budget": "takes no arguments",
    "myoscale.resources.available_memory": "takes no arguments",
    "myoscale.resources.max_threads": "takes no arguments",
    "myoscale.parameters.models": "takes no arguments",
    "myoscale.parameters.ParameterInfo": "record type built from the C++ table",
    "myoscale.errors.Error": "exception type",
    "myoscale.errors.InputError": "exception type",
    "myoscale.errors.Interrupted": "exception type",
    "myoscale.errors.InvertedConfigurationError": "exception type",
    "myoscale.errors.MemoryBudgetError": "exception type",
    "myoscale.errors.NumericalError": "exception type",
    "myoscale.errors.SolverError": "exception type",
    "myoscale.errors.StabilityError": "exception type",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)


def test_describe_lists_models_and_one_table():
    text = parameters.describe()
    assert "fhn" in text and "S1" in text
    one = parameters.describe("fhn")
    assert "length^2/time" in one and "set S3" in one
    with pytest.raises(InputError, match="unknown model"):
        parameters.describe("nope")
