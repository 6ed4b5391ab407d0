"""Bad input of myoscale.mechanics.materials (issue #10; format of _bad_input.py)."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, InvertedConfigurationError, MemoryBudgetError, NumericalError
from myoscale.mechanics import materials as mat

from _bad_input import Case, run_case

M = "myoscale.mechanics.materials."
I3 = np.eye(3)


def _tendon():
    return mat.make_material("tendon")


def _muscle():
    return mat.make_material("blemker_muscle")


def _assign():
    return mat.MaterialAssignment({1: "tendon", 2: "guccione"})


def _with_budget(nbytes, call):
    def run():
        myoscale.set_memory_budget(nbytes)
        try:
            call()
        finally:
            myoscale.set_memory_budget(None)
    return run


CASES = [
    # make_material: names, containers, parameter values (ranges checked in C++, one format)
    Case(M + "make_material", lambda: mat.make_material(3), InputError, "name", "name not a string"),
    Case(M + "make_material", lambda: mat.make_material("rubber"), InputError, "rubber", "unknown name"),
    Case(M + "make_material", lambda: mat.make_material("tendon", [("K", 1.0)]), InputError, "mapping", "list"),
    Case(M + "make_material", lambda: mat.make_material("tendon", {"K": "stiff"}), InputError, r"\.K", "string value"),
    Case(M + "make_material", lambda: mat.make_material("tendon", {"K": float("nan")}), InputError, r"\.K = nan",
         "nan"),
    Case(M + "make_material", lambda: mat.make_material("tendon", K=float("inf")), InputError, r"\.K = inf", "inf"),
    Case(M + "make_material", lambda: mat.make_material("guccione", b_f=-1.0), InputError, r"guccione\.b_f",
         "out of range"),
    Case(M + "make_material", lambda: mat.make_material("tendon", {"C40": 1.0}), InputError, "C40", "unknown param"),
    Case(M + "make_material", lambda: mat.make_material("reduced_polynomial", {"C10": 1.0}), InputError, "K",
         "missing required"),
    Case(M + "make_material", lambda: mat.make_material("neo_hookean", mu=0.0), InputError, r"neo_hookean\.mu",
         "mu = 0"),
    Case(M + "make_material", lambda: mat.make_material("tendon", {1: 2.0}), InputError, "names", "non-str key"),
    # law_info
    Case(M + "law_info", lambda: mat.law_info("rubber"), InputError, "rubber", "unknown law"),
    Case(M + "law_info", lambda: mat.law_info(None), InputError, "law", "None"),
    # Material.evaluate / stress: shapes, types, values, threads, memory
    Case(M + "Material", lambda: _tendon().evaluate(np.eye(2)), InputError, r"F must have shape", "F 2x2"),
    Case(M + "Material", lambda: _tendon().evaluate("F"), InputError, "F", "F string"),
    Case(M + "Material", lambda: _tendon().evaluate(np.full((3, 3), np.nan)), InputError, "F", "F nan"),
    Case(M + "Material", lambda: _tendon().evaluate(np.diag([1.0, 1.0, -1.0])), InvertedConfigurationError, "det F",
         "det F < 0"),
    Case(M + "Material", lambda: _tendon().evaluate(1e120 * I3), NumericalError, "overflow", "overflow"),
    Case(M + "Material", lambda: _muscle().evaluate(I3), InputError, "fibres", "fibres missing"),
    Case(M + "Material", lambda: _muscle().evaluate(I3, [0, 0, 0]), InputError, "fibre", "zero fibre"),
    Case(M + "Material", lambda: _muscle().evaluate(np.stack([I3, I3]), np.ones((3, 3))), InputError, "fibres",
         "fibres shape"),
    Case(M + "Material", lambda: _muscle().evaluate(I3, [0, 0, 1], 1.5), InputError, "activation", "alpha > 1"),
    Case(M + "Material", lambda: _muscle().evaluate(I3, [0, 0, 1], "high"), InputError, "activation",
         "alpha string"),
    Case(M + "Material", lambda: _muscle().evaluate(np.stack([I3, I3]), [0, 0, 1], [0.1, 0.2, 0.3]), InputError,
         "activation", "alpha shape"),
    Case(M + "Material", lambda: _tendon().evaluate(I3, threads=-1), InputError, "threads", "threads < 0"),
    Case(M + "Material", lambda: _tendon().evaluate(I3, threads=2.5), InputError, "threads", "threads float"),
    Case(M + "Material", lambda: _tendon().evaluate(I3, tangent="yes"), InputError, "tangent", "tangent str"),
    Case(M + "Material", _with_budget(1000, lambda: _tendon().evaluate(np.tile(I3, (100, 1, 1)))), MemoryBudgetError,
         "material evaluation", "over budget"),
    Case(M + "Material", lambda: _tendon().stress(np.ones((2, 3))), InputError, "F", "stress F shape"),
    # MaterialAssignment
    Case(M + "MaterialAssignment", lambda: mat.MaterialAssignment({1.5: "tendon"}), InputError, "label",
         "float label"),
    Case(M + "MaterialAssignment", lambda: mat.MaterialAssignment({1: 42}), InputError, "material", "bad material"),
    Case(M + "MaterialAssignment", lambda: mat.MaterialAssignment({1: ("tendon", {"K": -1.0})}), InputError, r"\.K",
         "bad parameters"),
    Case(M + "MaterialAssignment", lambda: _assign()[7], InputError, "label 7", "unknown label lookup"),
    Case(M + "MaterialAssignment", lambda: _assign().evaluate([1, 3], np.stack([I3, I3]), [1, 0, 0]), InputError,
         "label 3", "unassigned label"),
    Case(M + "MaterialAssignment", lambda: _assign().evaluate([1.0, 2.0], np.stack([I3, I3]), [1, 0, 0]), InputError,
         "labels", "float labels"),
    Case(M + "MaterialAssignment", lambda: _assign().evaluate([1, 2, 1], np.stack([I3, I3]), [1, 0, 0]), InputError,
         "labels", "labels shape"),
    Case(M + "MaterialAssignment", lambda: _assign().evaluate([1, 2], np.stack([I3, I3])), InputError, "fibres",
         "fibres missing"),
    Case(M + "MaterialAssignment", lambda: _assign().evaluate([1, 2], np.stack([I3, I3]), [1, 0, 0], threads=0),
         InputError, "threads", "threads 0"),
    Case(M + "MaterialAssignment", lambda: _assign().evaluate([1], 1e120 * I3[None], [1, 0, 0]), NumericalError,
         "point 0", "overflow"),
]

EXEMPT = {
    M + "LawInfo": "result container read from the C++ table",
    M + "NamedSet": "result container read from the C++ table",
    M + "MaterialResponse": "result container built by the package",
    M + "list_laws": "takes no arguments",
    M + "list_named_sets": "takes no arguments",
    M + "named_sets": "takes no arguments",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)
