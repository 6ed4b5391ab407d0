"""Bad input to myoscale.studies.image_studies and myoscale.plots.image_studies (issue #10 format:
_bad_input.py). Every case is refused before a model is solved."""
import numpy as np
import pytest

from myoscale import InputError, MemoryBudgetError
from myoscale.mechanics import NewtonOptions
from myoscale.model import VoxelModel
from myoscale.plots import image_studies as plots
from myoscale.studies import image_studies as st

from _bad_input import Case, run_case
from test_bad_input_meshfree import with_budget

LAB = np.ones((4, 4, 4), dtype=np.int32)
LAB[0, :, :] = 5          # a bone wall: the nodes of x = 1 touch it
LAB[1:, 0, :] = 2         # an aponeurosis row
T = {1: "muscle", 2: "aponeurosis", 5: "bone"}
FIB = np.zeros(LAB.shape + (3,))
FIB[..., 2] = 1.0
VM = VoxelModel(LAB, 0.5, T, FIB)
NO_BONE = VoxelModel(np.ones((3, 3, 3), dtype=np.int32), 0.5, {1: "muscle"}, np.tile([0.0, 0.0, 1.0], (3, 3, 3, 1)))
NO_MUSCLE = VoxelModel(np.full((3, 3, 3), 2, dtype=np.int32), 0.5, {2: "aponeurosis"})
MATS = {1: "blemker_muscle", 2: "ct_medium"}
F = np.tile(np.eye(3), (4, 1, 1))
N = np.tile([0.0, 0.0, 1.0], (4, 1))

I, A, R = ("myoscale.studies.image_studies." + n for n in ("isometric_contraction", "aponeurosis_stiffness",
                                                          "resolution_convergence"))
CASES = [
    Case("myoscale.studies.image_studies.tendon_cylinder", lambda: st.tendon_cylinder(radius=0.0), InputError,
         "radius", "zero radius"),
    Case("myoscale.studies.image_studies.tendon_cylinder", lambda: st.tendon_cylinder(spacing=(0.1, 0.2, 0.5)),
         InputError, "spacing", "unequal in-plane spacing"),
    Case("myoscale.studies.image_studies.tendon_cylinder", lambda: st.tendon_cylinder(length="19"), InputError,
         "length", "string length"),
    Case("myoscale.studies.image_studies.tendon_cylinder", lambda: st.tendon_cylinder(length=0.6), InputError,
         "length", "one slice"),
    Case("myoscale.studies.image_studies.tendon_cylinder", lambda: with_budget(1e3, lambda: st.tendon_cylinder(
        length=1e4)), MemoryBudgetError, "cylinder", "huge"),
    Case("myoscale.studies.image_studies.tendon_stretch", lambda: st.tendon_stretch(stretch=-1.0), InputError,
         "stretch", "negative stretch"),
    Case("myoscale.studies.image_studies.tendon_stretch", lambda: st.tendon_stretch(threads=-1), InputError,
         "threads", "negative threads"),
    Case("myoscale.studies.image_studies.tendon_stretch", lambda: st.tendon_stretch(options={"load_steps": 2}),
         InputError, "options", "dict options"),
    Case("myoscale.studies.image_studies.homogeneous_tendon_force",
         lambda: st.homogeneous_tendon_force("tendon", [1.0, -0.1], 1.0), InputError, "stretch", "negative"),
    Case("myoscale.studies.image_studies.homogeneous_tendon_force",
         lambda: st.homogeneous_tendon_force("tendon", [1.1], np.nan), InputError, "area", "nan area"),
    Case(I, lambda: st.isometric_contraction("model", MATS), InputError, "model", "not a VoxelModel"),
    Case(I, lambda: st.isometric_contraction(NO_MUSCLE, {2: "ct_medium"}, rollers=False), InputError, "muscle",
         "no muscle voxels"),
    Case(I, lambda: st.isometric_contraction(NO_BONE, {1: "blemker_muscle"}), InputError, "bone|rollers",
         "rollers without bone contact"),
    Case(I, lambda: st.isometric_contraction(VM, MATS, alpha=0.0), InputError, "alpha", "zero alpha"),
    Case(I, lambda: st.isometric_contraction(VM, MATS, alpha=np.nan), InputError, "alpha", "nan alpha"),
    Case(I, lambda: st.isometric_contraction(VM, MATS, rollers="yes"), InputError, "rollers", "string flag"),
    Case(I, lambda: st.isometric_contraction(VM, {1: "blemker_muscle"}), InputError, "materials|label",
         "missing material"),
    Case(I, lambda: st.isometric_contraction(VM, MATS, activated="muscle"), InputError, "activated", "a string"),
    Case(I, lambda: st.isometric_contraction(VM, MATS, activated=["fat"]), InputError, "activated", "absent"),
    Case(I, lambda: st.isometric_contraction(VM, MATS, threads=-2), InputError, "threads", "negative threads"),
    Case(I, lambda: with_budget(1e3, lambda: st.isometric_contraction(VM, MATS)), MemoryBudgetError, "nodes",
         "over budget"),
    Case(A, lambda: st.aponeurosis_stiffness(VM, MATS, scales=(0.0, 1.0, 10.0)), InputError, "scales",
         "zero scale"),
    Case(A, lambda: st.aponeurosis_stiffness(VM, MATS, scales=(-1.0, 1.0)), InputError, "scales",
         "negative scale"),
    Case(A, lambda: st.aponeurosis_stiffness(VM, MATS, scales=(10.0, 1.0)), InputError, "scales", "decreasing"),
    Case(A, lambda: st.aponeurosis_stiffness(VM, MATS, fat_factor=0.0), InputError, "fat_factor", "zero"),
    Case(A, lambda: st.aponeurosis_stiffness(VM, MATS, tissue="tendon"), InputError, "tendon", "absent tissue"),
    Case(A, lambda: st.aponeurosis_stiffness(VM, {1: "blemker_muscle", 2: "blemker_muscle"}), InputError,
         "C10|parameter", "unscalable law"),
    Case(A, lambda: st.aponeurosis_stiffness(VM, MATS, progress=3), InputError, "progress", "not callable"),
    Case(R, lambda: st.resolution_convergence(LAB, 0.5, T, MATS, FIB, refine=1), InputError, "refine", "refine 1"),
    Case(R, lambda: st.resolution_convergence(LAB, (0.5, -1, 1), T, MATS, FIB), InputError, "spacing",
         "negative spacing"),
    Case(R, lambda: with_budget(1e4, lambda: st.resolution_convergence(LAB, 0.5, T, MATS, FIB, refine=8)),
         MemoryBudgetError, "refined", "over budget"),
    Case("myoscale.studies.image_studies.refine_in_plane", lambda: st.refine_in_plane(LAB, 0), InputError, "factor",
         "zero factor"),
    Case("myoscale.studies.image_studies.refine_in_plane", lambda: st.refine_in_plane(LAB[0], 2), InputError,
         "volume", "2D"),
    Case("myoscale.studies.image_studies.fibre_stretch_statistics",
         lambda: st.fibre_stretch_statistics(F, np.zeros((4, 3))), InputError, "fibre", "no fibre"),
    Case("myoscale.studies.image_studies.fibre_stretch_statistics",
         lambda: st.fibre_stretch_statistics(F[:, :2], N), InputError, "F", "wrong shape"),
    Case("myoscale.studies.image_studies.fibre_stretch_statistics",
         lambda: st.fibre_stretch_statistics(F, N[:3]), InputError, "fibres", "wrong length"),
    Case("myoscale.studies.image_studies.scaled_material", lambda: st.scaled_material("ct_medium", 0.0),
         InputError, "factor", "zero factor"),
    Case("myoscale.studies.image_studies.scaled_material", lambda: st.scaled_material("ct_medium", -1.0),
         InputError, "factor", "negative factor"),
    Case("myoscale.studies.image_studies.scaled_material", lambda: st.scaled_material("blemker_muscle", 2.0),
         InputError, "C10|parameter", "no CT parameters"),
    Case("myoscale.studies.image_studies.write_phantom_images", lambda: st.write_phantom_images("/no/such/dir"),
         InputError, "folder", "missing folder"),
    Case("myoscale.studies.image_studies.write_phantom_images",
         lambda: st.write_phantom_images(".", labels_name="labels.png"), InputError, "labels_name", "not NIfTI"),
    Case("myoscale.plots.image_studies.force_activation_figure", lambda: plots.force_activation_figure({}),
         InputError, "curves", "empty"),
    Case("myoscale.plots.image_studies.force_activation_figure",
         lambda: plots.force_activation_figure({"a": ([0.1, 0.2], [1.0])}), InputError, "curves", "ragged"),
    Case("myoscale.plots.image_studies.force_activation_figure",
         lambda: plots.force_activation_figure({"a": [0.1, 0.2, 0.3]}), InputError, "curves", "not a pair"),
    Case("myoscale.plots.image_studies.fibre_stretch_figure",
         lambda: plots.fibre_stretch_figure({"s": {"median": 1.0}}), InputError, "cases", "missing keys"),
    Case("myoscale.plots.image_studies.fibre_stretch_figure",
         lambda: plots.fibre_stretch_figure({"s": dict.fromkeys(("median", "mean", "q1", "q3", "min", "max"),
                                                                np.nan)}), InputError, "cases", "nan"),
    Case("myoscale.plots.image_studies.tendon_figure", lambda: plots.tendon_figure([0.1, 0.2], [1.0, np.inf]),
         InputError, "force", "inf force"),
    Case("myoscale.plots.image_studies.tendon_figure", lambda: plots.tendon_figure([0.1, 0.2], [1.0, 2.0], [1.0]),
         InputError, "homogeneous", "ragged reference"),
]
EXEMPT = {f"myoscale.studies.image_studies.{n}": "result container built by the study"
          for n in ("TendonResult", "IsometricResult", "StiffnessResult", "ConvergenceResult")}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)
