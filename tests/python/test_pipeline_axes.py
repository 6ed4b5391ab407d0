"""The pipeline's own junction and force axes (issue #19): [stimulation] junction_axis and [mechanics]
force_axis (defaults y: the §11 box unchanged). The PIPE-1 test box turned so that its fibres run
along z gives the same pulses and the same force; inconsistent axes are refused before any work."""
import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from myoscale import coupling
from myoscale.config import ConfigError, parse_config
from myoscale.runner import run_config

from test_pipeline import _npz, _quiet  # the PIPE-1 tests' helpers

SMALL = Path(__file__).resolve().parents[2] / "examples" / "pipeline_small.toml"


def _short():
    doc = tomllib.loads(SMALL.read_text())
    doc["stimulation"].update(intervals=[10.0], stop=12.0, t_end=12.0)
    doc["recording"] = {"vtk": False, "figures": False}
    return doc


def _turned(doc):
    rot = copy.deepcopy(doc)
    rot["model"].update(shape=[3, 3, 9], spacing=[0.3, 0.3, 0.5], fibre_direction=[0.0, 0.0, 1.0])
    rot["stimulation"]["junction_axis"] = "z"
    rot["mechanics"].update(fixed=["z_min", "z_max"], force_plane="z_max", force_axis="z")
    rot["probes"] = [{"point": [0.3, 0.3, 1.0], "name": "probe"}]
    return rot


def test_a_box_with_fibres_along_z_gives_the_y_box_results(tmp_path):
    doc = _short()
    run_config(parse_config(doc, base_dir=str(SMALL.parent)), str(tmp_path / "y"), report=_quiet)
    run_config(parse_config(_turned(doc), base_dir=str(SMALL.parent)), str(tmp_path / "z"), report=_quiet)
    ey, ez = _npz(tmp_path / "y" / "excitation_T10.npz"), _npz(tmp_path / "z" / "excitation_T10.npz")
    # node (i, j, k) of the y box is node (i, k, j) of the z box: the same pulses, node by node
    perm = np.arange(81).reshape(3, 9, 3).transpose(0, 2, 1).ravel()  # z-box node -> y-box node
    cy, cz = np.diff(ey["indptr"]), np.diff(ez["indptr"])
    assert np.array_equal(cz, cy[perm]) and cy.min() >= 1
    first_y, first_z = ey["times"][ey["indptr"][:-1]], ez["times"][ez["indptr"][:-1]]
    np.testing.assert_allclose(first_z, first_y[perm], rtol=1e-12)
    fy, fz = _npz(tmp_path / "y" / "mechanics_T10.npz")["force"], _npz(tmp_path / "z" / "mechanics_T10.npz")["force"]
    assert fy.max() > 1.0
    np.testing.assert_allclose(fz, fy, rtol=1e-9, atol=1e-12 * fy.max())


@pytest.mark.parametrize("change, fragment", [
    (lambda d: d["mechanics"].update(force_axis="x"), "mechanics.force_axis = 'x' is not the fibre axis"),
    (lambda d: d["stimulation"].update(junction_axis="z"), "model.fibre_direction = [0.0, 1.0, 0.0] must be along z"),
    (lambda d: d["mechanics"].update(force_plane="y_max", fixed=["z_min", "y_max"]),
     "mechanics.force_plane = 'y_max' is not perpendicular to mechanics.force_axis = 'z'"),
    (lambda d: d.update(nerve={"kind": "grown"}), "nerve.kind = 'grown' with stimulation.junction_axis = 'z'"),
    (lambda d: d["stimulation"].update(junction_axis="w"), "stimulation.junction_axis"),
])
def test_inconsistent_axes_are_refused_before_any_work(change, fragment, tmp_path, monkeypatch):
    doc = _short()
    if "must be along z" not in fragment:  # the others start from the turned (z) box
        doc = _turned(doc)
    change(doc)
    monkeypatch.setattr(coupling, "excite", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ConfigError) as exc:
        run_config(parse_config(doc, base_dir=str(SMALL.parent)), str(tmp_path / "o"), report=_quiet)
    assert fragment in str(exc.value)
    assert not (tmp_path / "o").exists()
