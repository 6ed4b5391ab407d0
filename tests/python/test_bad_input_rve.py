"""Bad-input cases of myoscale.rve, myoscale.studies.rve and myoscale.plots.rve (issues #10, #20):
F0 with det <= 0 or non-finite entries, a micrograph that segments into one phase, a node set not
connected through its cells, a tabulated material queried outside its range, and the usual
shapes / types / names."""
import numpy as np
import pytest

from myoscale import InputError, MemoryBudgetError
from myoscale import rve
from myoscale.plots import rve as plots_rve
from myoscale.studies import rve as studies_rve

from _bad_input import Case, run_case

LAB = np.ones((4, 4, 2), dtype=np.int64)
MATS = {1: "ct_eq67"}


def _small():
    return rve.RVE(LAB, MATS)


def _holed():
    lab = np.ones((6, 6, 2), dtype=np.int64)
    lab[3, :, :] = 0  # a void plane cuts the RVE in two
    return rve.RVE(lab, MATS, void_label=0)


def _one_phase():
    from myoscale.imaging.segmentation import Segmentation

    img = np.random.default_rng(0).random((16, 16))
    return Segmentation(np.ones((16, 16), bool), np.zeros((16, 16), bool), np.ones((16, 16), np.int64), img, 1, True)


def _table():
    return rve.TabulatedMaterial(np.array([1.0, 1.1]), np.zeros((2, 3, 3)), np.zeros((2, 3, 3)))


CASES = [
    Case("myoscale.rve.RVE", lambda: rve.RVE(np.ones((4, 4)), MATS), InputError, "n_layers", "2D without layers"),
    Case("myoscale.rve.RVE", lambda: rve.RVE(np.ones((4, 4, 2, 2), np.int64), MATS), InputError, "labels",
         "4D labels"),
    Case("myoscale.rve.RVE", lambda: rve.RVE(np.ones((4, 4, 2)), MATS), InputError, "labels", "float labels"),
    Case("myoscale.rve.RVE", lambda: rve.RVE(LAB, {2: "ct_eq67"}), InputError, "materials", "label without material"),
    Case("myoscale.rve.RVE", lambda: rve.RVE(LAB, "ct_eq67"), InputError, "materials", "materials not a mapping"),
    Case("myoscale.rve.RVE", _holed, InputError, "not connected", "disconnected node set"),
    Case("myoscale.rve.RVE", lambda: rve.RVE(LAB, MATS, void_label=1), InputError, "void", "all void"),
    Case("myoscale.rve.RVE", lambda: rve.RVE(LAB, MATS, void_label="0"), InputError, "void_label", "str void"),
    Case("myoscale.rve.RVE", lambda: rve.RVE(LAB, MATS, fibre_direction=(0, 0, 0)), InputError, "fibre_direction",
         "zero fibre"),
    Case("myoscale.rve.RVE", lambda: rve.RVE(LAB, MATS, threads=-1), InputError, "threads", "negative threads"),
    Case("myoscale.rve.RVE", lambda: rve.RVE(LAB, MATS, activation={1: 2.0}), InputError, "activation",
         "alpha > 1"),
    Case("myoscale.rve.RVE", lambda: rve.RVE(np.broadcast_to(np.int64(1), (10**4, 10**4, 10**3)), MATS),
         MemoryBudgetError, "RVE", "huge"),
    Case("myoscale.rve.RVE", lambda: rve.RVE.from_micrograph(_one_phase(), 2), InputError,
         "one phase", "one-phase micrograph"),
    Case("myoscale.rve.RVE", lambda: _small().response(np.diag([1.0, 1.0, -1.0])), InputError, "F0",
         "det F0 < 0"),
    Case("myoscale.rve.RVE", lambda: _small().response(np.zeros((3, 3))), InputError, "F0", "det F0 = 0"),
    Case("myoscale.rve.RVE", lambda: _small().response(np.diag([1.0, np.nan, 1.0])), InputError, "F0", "nan F0"),
    Case("myoscale.rve.RVE", lambda: _small().response(np.eye(2)), InputError, "F0", "F0 shape"),
    Case("myoscale.rve.RVE", lambda: _small().response(np.eye(3), tangent="yes"), InputError, "tangent", "str flag"),
    Case("myoscale.rve.RVE", lambda: _small().fd_tangent(np.eye(3), 0.0), InputError, "h", "h = 0"),
    Case("myoscale.rve.RVE", lambda: _small().boundary_average_gradient(np.zeros(3)), InputError, "u", "u shape"),
    Case("myoscale.rve.HomogenizedMaterial", lambda: rve.HomogenizedMaterial("ct"), InputError, "rve", "not an RVE"),
    Case("myoscale.rve.HomogenizedMaterial", lambda: rve.HomogenizedMaterial(_small(), workers=0), InputError,
         "workers", "0 workers"),
    Case("myoscale.rve.HomogenizedMaterial", lambda: rve.HomogenizedMaterial(_small()).evaluate(np.ones((2, 3))),
         InputError, "F", "F shape"),
    Case("myoscale.rve.HomogenizedMaterial",
         lambda: rve.HomogenizedMaterial(_small()).evaluate(np.stack([np.eye(3), -np.eye(3)])), InputError,
         r"F\[1\]", "det F < 0 at a point"),
    Case("myoscale.rve.TabulatedMaterial", lambda: _table().stress(1.2), InputError, "outside the tabulated range",
         "query above the range"),
    Case("myoscale.rve.TabulatedMaterial", lambda: _table().stress(0.5), InputError, "outside the tabulated range",
         "query below the range"),
    Case("myoscale.rve.TabulatedMaterial", lambda: _table().stress("x"), InputError, "stretch", "str stretch"),
    Case("myoscale.rve.tabulate_fibre_stretch", lambda: rve.tabulate_fibre_stretch("rve", [1.0, 1.1]), InputError,
         "rve", "not an RVE"),
    Case("myoscale.rve.tabulate_fibre_stretch", lambda: rve.tabulate_fibre_stretch(_small(), [1.1, 1.0]),
         InputError, "stretches", "decreasing"),
    Case("myoscale.rve.uniaxial_fibre_stretch", lambda: rve.uniaxial_fibre_stretch([1.0, -1.0]), InputError,
         "stretch", "negative stretch"),
    Case("myoscale.studies.rve.two_step_case", lambda: studies_rve.two_step_case({"sigma": 20}), InputError,
         "sigma", "unknown parameter"),
    Case("myoscale.studies.rve.two_step_case", lambda: studies_rve.two_step_case({"stretch_max": 0.95}),
         InputError, "stretch_max", "stretch_max < 1"),
    Case("myoscale.studies.rve.compression_case", lambda: studies_rve.compression_case({"case": 3}), InputError,
         "case", "case 3"),
    Case("myoscale.studies.rve.compression_case", lambda: studies_rve.compression_case({"stretch_min": 1.2}),
         InputError, "stretch_min", "stretch_min > 1"),
    Case("myoscale.studies.rve.sweep", lambda: studies_rve.sweep("nope", {"a": {}}), InputError, "kind",
         "unknown kind"),
    Case("myoscale.studies.rve.sweep", lambda: studies_rve.sweep("compression", {}), InputError, "cases",
         "no cases"),
    Case("myoscale.studies.rve.sweep", lambda: studies_rve.sweep("compression", {"a/b": {}}), InputError,
         "case name", "bad case name"),
    Case("myoscale.studies.rve.sweep", lambda: studies_rve.sweep("compression", {"a": {"cse": 1}}), InputError,
         "cse", "typo in a case"),
    Case("myoscale.studies.rve.sweep", lambda: studies_rve.sweep("compression", {"a": {}}, workers=0), InputError,
         "workers", "0 workers"),
    Case("myoscale.studies.rve.sweep", lambda: studies_rve.sweep("compression", {"a": {}}, scheduler=3), InputError,
         "scheduler", "numeric scheduler"),
    Case("myoscale.studies.rve.ct_stiffness_study", lambda: studies_rve.ct_stiffness_study({"walls": "x"},
                                                                                              scheduler="serial"),
         InputError, "t", "unknown walls"),
    Case("myoscale.studies.rve.sigma_max_study", lambda: studies_rve.sigma_max_study({"nn": 3}), InputError, "nn",
         "unknown parameter"),
    Case("myoscale.studies.rve.ct_thickness_study", lambda: studies_rve.ct_thickness_study({"nn": 3}), InputError,
         "nn", "unknown parameter"),
    Case("myoscale.studies.rve.ageing_study", lambda: studies_rve.ageing_study({"nn": 3}), InputError, "nn",
         "unknown parameter"),
    Case("myoscale.studies.rve.compression_study", lambda: studies_rve.compression_study({"nn": 3}), InputError,
         "nn", "unknown parameter"),
    Case("myoscale.plots.rve.plot_curves", lambda: plots_rve.plot_curves({}), InputError, "results", "empty"),
    Case("myoscale.plots.rve.plot_curves", lambda: plots_rve.plot_curves({"a": {"x": 1}}), InputError, "results",
         "not a case result"),
    Case("myoscale.plots.rve.save_study_figures", lambda: plots_rve.save_study_figures(None, "s", {}), InputError,
         "results", "empty"),
]

EXEMPT = {
    "myoscale.rve.HomogenizedResponse": "result container built by RVE.response",
    "myoscale.studies.rve.dask_available": "takes no argument (reports whether dask.distributed imports)",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)
