"""Bad input to the volumetric treatment of SCNI sub-cells (issue 16; format: _bad_input.py):
MechanicsModel(..., volumetric=...) and the model's stress outputs."""
import numpy as np
import pytest

from myoscale import InputError
from myoscale import meshfree as mf
from myoscale.mechanics import MechanicsModel, make_material

from _bad_input import Case, run_case

NODES = mf.grid_nodes((4, 2, 3), 0.5)
P = "myoscale.mechanics.solver."
NH = make_material("neo_hookean", {"mu": 1.0, "lambda": 1e3})


def _model():
    return MechanicsModel(NODES, "rubber_5_3", subcells=(1, 1, 2))


CASES = [
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", volumetric="yes"), InputError,
         "volumetric", "string"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", volumetric=1), InputError,
         "volumetric", "int"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", volumetric=None), InputError,
         "volumetric", "None"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, NH, subcells=(1, 1, 2), volumetric=True), InputError,
         r"volumetric.*neo_hookean.*mooney_rivlin", "law without a split"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", volumetric_patches=np.zeros(5, int)),
         InputError, "volumetric_patches", "wrong length"),
    Case(P + "MechanicsModel", lambda: MechanicsModel(NODES, "rubber_5_3", volumetric_patches=np.zeros(24)),
         InputError, "volumetric_patches", "floats"),
    Case(P + "MechanicsModel", lambda: _model().nodal_stress(np.zeros((5, 3))), InputError, "u", "wrong shape"),
    Case(P + "MechanicsModel", lambda: _model().nodal_stress(np.full((24, 3), np.nan)), InputError, "u",
         "non-finite"),
    Case(P + "MechanicsModel", lambda: _model().cauchy_stress(np.zeros((24, 3)), load="1"), InputError, "load",
         "string load"),
    Case(P + "MechanicsModel", lambda: _model().nodal_stress(np.zeros((24, 3)), walls="no"), InputError, "walls",
         "string walls flag"),
]


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)
