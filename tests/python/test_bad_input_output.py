"""Bad-input cases of the results-folder writer, the demo, the command line and the figure helpers (issue #10)."""
import pytest

import tempfile
import types

import numpy as np

import myoscale
from myoscale import InputError, MemoryBudgetError, config, demo, output, runner, vtk
from myoscale.output import OutputLocationError, ResultsFolder

from _bad_input import Case, run_case

CASES = [
    Case("myoscale.output.check_output_folder", lambda: output.check_output_folder(""), OutputLocationError,
         "non-empty path"),
    Case("myoscale.output.check_output_folder", lambda: output.check_output_folder(3), OutputLocationError,
         "output folder"),
    Case("myoscale.output.check_output_folder", lambda: output.check_output_folder(".", ["a/b"]), InputError,
         "file name"),
    Case("myoscale.output.ResultsFolder", lambda: ResultsFolder(None), OutputLocationError, "output folder"),
    Case("myoscale.output.OutputLocationError", lambda: ResultsFolder(""), OutputLocationError, "non-empty"),
    Case("myoscale.demo.run_demo", lambda: demo.run_demo(""), OutputLocationError, "non-empty path"),
    Case("myoscale.output.write_atomic", lambda: output.write_atomic("", print), InputError, "path"),
    Case("myoscale.output.write_atomic", lambda: output.write_atomic("/nonexistent-dir/x.txt", print),
         OutputLocationError, "does not exist"),
]

_P = np.zeros((3, 3))


def _small_budget(call):
    myoscale.set_memory_budget(10)
    try:
        return call()
    finally:
        myoscale.set_memory_budget(None)


CASES += [
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("a.txt", _P), InputError, r"\.vtu", "extension"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points(3, _P), InputError, "path", "path type"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("/nonexistent-dir/a.vtu", _P), InputError, "folder"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("a.vtu", np.zeros((3, 4))), InputError, "points"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("a.vtu", [[0, 0, np.inf]]), InputError, "points",
         "non-finite points"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("a.vtu", _P, {"u": np.zeros(4)}), InputError,
         r"point_data\['u'\]", "rows"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("a.vtu", _P, {"u": np.full(3, np.nan)}),
         InputError, r"point_data\['u'\]", "NaN field"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("a.vtu", _P, {"t": np.array(["a", "b", "c"])}),
         InputError, "integer codes", "strings"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("a.vtu", _P, {"s": np.zeros((3, 2, 2))}),
         InputError, "tensor", "tensor shape"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("a.vtu", _P, [1, 2]), InputError, "point_data"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("a.vtu", _P, {"": np.zeros(3)}), InputError,
         "field name"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points(ResultsFolder(tempfile.mkdtemp()), _P), InputError, "name",
         "folder without name"),
    Case("myoscale.vtk.write_points", lambda: vtk.write_points("a.vtu", _P, name="b.vtu"), InputError, "name",
         "name with a path"),
    Case("myoscale.vtk.write_points", lambda: _small_budget(lambda: vtk.write_points("a.vtu", _P)),
         MemoryBudgetError, "VTK point-cloud", "memory budget"),
    Case("myoscale.vtk.write_voxels", lambda: _small_budget(lambda: vtk.write_voxels("a.vtu", (_P[:1], [1.0] * 3))),
         MemoryBudgetError, "VTK voxel", "memory budget"),
    Case("myoscale.vtk.write_polylines", lambda: vtk.write_polylines("a.vtu", _P, [[0, 5]]), InputError,
         "outside", "index"),
    Case("myoscale.vtk.write_polylines", lambda: vtk.write_polylines("a.vtu", _P, [[0]]), InputError,
         r"lines\[0\]", "short polyline"),
    Case("myoscale.vtk.write_polylines", lambda: vtk.write_polylines("a.vtu", _P, np.zeros((2, 3), int)),
         InputError, "lines", "shape"),
    Case("myoscale.vtk.write_polylines", lambda: vtk.write_polylines("a.vtu", _P, np.zeros((1, 2))),
         InputError, "integer", "float indices"),
    Case("myoscale.vtk.write_polylines", lambda: vtk.write_polylines("a.vtu", _P, "01"), InputError, "lines"),
    Case("myoscale.vtk.write_polylines",
         lambda: vtk.write_polylines("a.vtu", _P, [[0, 1]], cell_data={"r": np.zeros(2)}), InputError,
         r"cell_data\['r'\]", "cell rows"),
    Case("myoscale.vtk.write_voxels", lambda: vtk.write_voxels("a.vtu", (_P, [0.1, 0.1, 0.0])), InputError,
         "spacing"),
    Case("myoscale.vtk.write_voxels", lambda: vtk.write_voxels("a.vtu", (_P + [[0.0], [0.1], [0.25]], [0.1] * 3)),
         InputError, "grid", "off grid"),
    Case("myoscale.vtk.write_voxels", lambda: vtk.write_voxels("a.vtu", _P), InputError, "model", "not a model"),
    Case("myoscale.vtk.write_voxels", lambda: vtk.write_voxels("a.vtu", (np.zeros((0, 3)), [1.0] * 3)),
         InputError, "no nodes"),
    Case("myoscale.vtk.write_voxels", lambda: vtk.write_voxels("a.vtu", (_P[:1], [1.0] * 3), {"a": [1, 2]}),
         InputError, r"point_data\['a'\]"),
    Case("myoscale.vtk.write_voxels",
         lambda: vtk.write_voxels("a.vtu", types.SimpleNamespace(nodes=_P, voxel_index=np.zeros((3, 3)))),
         InputError, "voxel_index", "float voxel_index"),
    Case("myoscale.vtk.write_voxels",
         lambda: vtk.write_voxels("a.vtu", types.SimpleNamespace(nodes=_P, voxel_index=np.zeros((3, 3), int))),
         InputError, "single voxel layer", "flat model"),
    Case("myoscale.vtk.PvdSeries", lambda: vtk.PvdSeries("/nonexistent-dir", "s"), InputError, "folder"),
    Case("myoscale.vtk.PvdSeries", lambda: vtk.PvdSeries(".", "s.pvd"), InputError, "name"),
    Case("myoscale.vtk.PvdSeries", lambda: vtk.PvdSeries(".", "s").add(np.nan, "x.vtu"), InputError, "time"),
    Case("myoscale.vtk.PvdSeries", lambda: vtk.PvdSeries(".", "s").add(0.0, "missing-file.vtu"), InputError,
         "filename", "file not written"),
    Case("myoscale.vtk.PvdSeries", lambda: vtk.PvdSeries(".", "s").add(0.0, "../x.vtu"), InputError, "filename",
         "folder in name"),
    Case("myoscale.vtk.read_pvd", lambda: vtk.read_pvd("/nonexistent.pvd"), InputError, "path"),
]

_CFG = {"study": {"kind": "voxel_mechanics"}, "model": {"source": "box", "shape": [2, 2, 2], "spacing": 0.1},
        "materials": {"muscle": "blemker_muscle"}, "boundary": [{"set": "bottom", "type": "fixed"}]}
CASES += [
    Case("myoscale.config.convert", lambda: config.convert("model.spacing", "5 ms", "cm"), InputError,
         r"model\.spacing.*5 ms.*cm", "wrong dimension"),
    Case("myoscale.config.convert", lambda: config.convert("model.spacing", None, "cm"), InputError,
         "model.spacing", "None"),
    Case("myoscale.config.load_config", lambda: config.load_config("/nonexistent.toml"), InputError, "does not exist"),
    Case("myoscale.config.load_config", lambda: config.load_config(None), InputError, "path"),
    Case("myoscale.config.parse_config", lambda: config.parse_config({**_CFG, "solvr": {}}), config.ConfigError,
         "did you mean 'solver'", "unknown section"),
    Case("myoscale.config.parse_config", lambda: config.parse_config([1, 2]), config.ConfigError, "table of sections"),
    Case("myoscale.config.parse_config", lambda: config.parse_config({"study": {"kind": 3}}), config.ConfigError,
         "study.kind"),
    Case("myoscale.config.parse_config",
         lambda: config.parse_config({**_CFG, "model": {**_CFG["model"], "spacing": float("nan")}}),
         config.ConfigError, "model.spacing", "NaN"),
    Case("myoscale.config.ConfigError", lambda: config.parse_config({**_CFG, "boundary": 3}), config.ConfigError,
         "boundary", "not an array"),
    Case("myoscale.config.describe", lambda: config.describe("nope"), InputError, "kind"),
    Case("myoscale.config.dumps_toml", lambda: config.dumps_toml({"x": float("inf")}), InputError, "non-finite"),
    Case("myoscale.runner.study", lambda: runner.study("a b", sections=()), InputError, "study name"),
    Case("myoscale.runner.study", lambda: runner.study("x", sections=("modle",)), InputError, "sections"),
    Case("myoscale.runner.run_config", lambda: runner.run_config(config.parse_config(_CFG), "", report=None),
         OutputLocationError, "output folder", "empty out"),
    Case("myoscale.runner.run_config", lambda: runner.run_config(config.parse_config(_CFG), ".", resume="no"),
         InputError, "resume"),
    Case("myoscale.runner.run_config", lambda: runner.run_config(config.parse_config(_CFG), ".", report=3),
         InputError, "report"),
    Case("myoscale.runner.run_config", lambda: runner.run_config("/nonexistent.toml", "."), InputError, "config file"),
]

EXEMPT = {
    "myoscale.config.Config": "the validated result of load_config/parse_config (their cases cover bad input)",
    "myoscale.config.Key": "a schema declaration of the package (frozen dataclass), not user input",
    "myoscale.config.Section": "a schema declaration of the package (frozen dataclass), not user input",
    "myoscale.runner.StudyKind": "a registry record built by @study (its cases cover bad input)",
    "myoscale.runner.study_kinds": "takes no arguments",
    "myoscale.cli.main": "exits with a status instead of raising; tests/python/test_cli.py covers its bad input",
    "myoscale.output.verify_folder": "reports problems as a list; tests/python/test_output.py",
    "myoscale.plots.new_figure": "passes its keywords to matplotlib's Figure, which checks them",
    "myoscale.plots.colormap": "a name lookup in matplotlib's registry, which names the bad name",
    "myoscale.plots.excitation.fhn_cable_figure": "draws the CableResult of a validated solve (the demo's)",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)
