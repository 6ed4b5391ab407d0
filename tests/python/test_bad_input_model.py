"""Bad input to myoscale.model (VoxelModel; issue #10 format: _bad_input.py)."""
import numpy as np
import pytest

from myoscale import InputError, MemoryBudgetError
from myoscale.model import VoxelModel

from _bad_input import Case, run_case
from test_bad_input_meshfree import with_budget

LAB = np.ones((4, 3, 3), dtype=np.int32)
LAB[0, 0, :] = 4
T = {1: "muscle", 4: "bone"}
VM = VoxelModel(LAB, 0.1, T)


class _Volume:
    def __init__(self, data, spacing=(0.1, 0.1, 0.1)):
        self.data, self.spacing = data, np.asarray(spacing)


def nan_fibres():
    f = np.zeros(LAB.shape + (3,))
    f[2, 1, 1, 0] = np.nan
    return f


V = "myoscale.model.VoxelModel"
CASES = [
    Case(V, lambda: VoxelModel(LAB.astype(float), 0.1, T), InputError, "labels", "float labels"),
    Case(V, lambda: VoxelModel(LAB[:, :, 0], 0.1, T), InputError, "labels", "2D labels"),
    Case(V, lambda: VoxelModel(LAB[:, :, :1], 0.1, T), InputError, "labels", "one slice"),
    Case(V, lambda: VoxelModel("labels.nii", 0.1, T), InputError, "labels", "string labels"),
    Case(V, lambda: VoxelModel(LAB, (0.1, 0.1), T), InputError, "spacing", "two spacings"),
    Case(V, lambda: VoxelModel(LAB, 0.1, T, pad="yes"), InputError, "pad", "pad: a word, not axes"),
    Case(V, lambda: VoxelModel(LAB, 0.1, T, pad=1), InputError, "pad", "pad: a number"),
    Case(V, lambda: VoxelModel(LAB, 0.1, T, pad="xx"), InputError, "pad", "pad: an axis twice"),
    Case(V, lambda: VoxelModel(LAB, (0.1, 0.0, 0.1), T), InputError, "spacing", "zero spacing"),
    Case(V, lambda: VoxelModel(LAB, "0.1", T), InputError, "spacing", "string spacing"),
    Case(V, lambda: VoxelModel(LAB, 0.1, T, origin=(0, np.inf, 0)), InputError, "origin", "inf origin"),
    Case(V, lambda: VoxelModel(LAB, 0.1, {}), InputError, "tissues", "empty mapping"),
    Case(V, lambda: VoxelModel(LAB, 0.1, [1, 2]), InputError, "tissues", "list"),
    Case(V, lambda: VoxelModel(LAB, 0.1, {"1": "muscle"}), InputError, "label", "string label"),
    Case(V, lambda: VoxelModel(LAB, 0.1, {1: 3}), InputError, r"tissues\[1\]", "number tissue"),
    Case(V, lambda: VoxelModel(LAB, 0.1, {7: "muscle"}), InputError, "selection is empty", "no node voxel"),
    Case(V, lambda: VoxelModel(LAB, 0.1, {4: "bone"}), InputError, "selection is empty", "bone only"),
    Case(V, lambda: VoxelModel(LAB, 0.1, T, np.zeros((4, 3, 3))), InputError, "fibres", "fibres shape"),
    Case(V, lambda: VoxelModel(LAB, 0.1, T, nan_fibres()), InputError, r"fibres: 1 node voxel.*\(2, 1, 1\)",
         "nan fibre"),
    Case(V, lambda: VoxelModel(LAB, 0.1, T, threads=0), InputError, "threads", "zero threads"),
    Case(V, lambda: VoxelModel(LAB, 0.1, T, rk_parameters="cubic"), InputError, "rk_parameters", "string"),
    Case(V, lambda: VoxelModel(LAB, 0.1, T, dilation=-1), InputError, "dilation", "negative dilation"),
    Case(V, lambda: VoxelModel(LAB, 0.1, T, n_gauss=0), InputError, "n_gauss", "zero n_gauss"),
    Case(V, lambda: with_budget(10 ** 4, lambda: VoxelModel(LAB, 0.1, T)), MemoryBudgetError, "voxel model",
         "budget"),
    Case(V, lambda: VoxelModel.from_image(LAB, T), InputError, "volume", "array as volume"),
    Case(V, lambda: VoxelModel.from_image(_Volume(LAB), "table"), InputError, "table", "string table"),
    Case(V, lambda: VoxelModel.from_image(_Volume(LAB, (0.1, -0.1, 0.1)), T), InputError, "spacing",
         "negative spacing"),
    Case(V, lambda: VM.where("left"), InputError, "boundary set", "unknown set"),
    Case(V, lambda: VM.where(3), InputError, "boundary set", "int set"),
    Case(V, lambda: VM.mechanics(), InputError, "materials", "no table"),
    Case(V, lambda: VM.mechanics("neo_hookean", labels=np.zeros(VM.n_nodes, int)), InputError, "labels",
         "labels keyword"),
    Case(V, lambda: VM.mechanics({2: "neo_hookean"}), InputError, "label 1", "unassigned label"),
]


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)


def test_a_thin_wall_is_refused_naming_the_point():
    """A one-voxel wall has one node layer: the linear moment matrix is singular at its faces;
    the error names the face point and the remedy (a larger support)."""
    lab = np.zeros((5, 4, 4), dtype=np.int8)
    lab[2, :, :] = 1
    vm = VoxelModel(lab, 0.1, {1: "muscle"})
    with pytest.raises(InputError, match=r"face point .*singular.*dilation"):
        vm.gradients
