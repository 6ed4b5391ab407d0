"""The pipeline on the bundled calf phantom (issue #19: [model] source = "phantom";
examples/pipeline_phantom_small.toml, 8 x 8 x 6 voxels): the excitation, calcium and activation on the
muscle nodes only, the fibres from the phantom, the junction plane z = const (junction_axis = "z"),
F = the z reaction of the top slice; rate coding holds; the model's geometry is checked before any stage."""
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

from myoscale import coupling
from myoscale.config import ConfigError, parse_config
from myoscale.output import verify_folder
from myoscale.runner import run_config

from test_pipeline import _npz, _quiet  # the PIPE-1 tests' helpers

PHANTOM = Path(__file__).resolve().parents[2] / "examples" / "pipeline_phantom_small.toml"


def _run(doc, out):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="VoxelModel: node voxels touch")  # the phantom's box (issue 13)
        return run_config(parse_config(doc, base_dir=str(PHANTOM.parent)), str(out), report=_quiet)


def test_pipeline_on_the_calf_phantom_keeps_rate_coding(tmp_path):
    res = _run(tomllib.loads(PHANTOM.read_text()), tmp_path / "ph")
    s = res["summary"]
    out = tmp_path / "ph"
    assert verify_folder(out) == []
    assert s["n_nodes"] == 234 and s["muscle_nodes"] == 102  # 102 muscle voxels of 234 node voxels
    assert s["pipe1_strictly_decreasing"]
    assert s["max_force_N"]["T5"] > s["max_force_N"]["T10"] > 1.0
    assert s["mean_force_N"]["T5"] > s["mean_force_N"]["T10"] > 0.0
    for tag, pulses in (("T5", 2), ("T10", 1)):
        e = _npz(out / f"excitation_{tag}.npz")
        assert e["v_outputs"].shape[1] == 102
        assert np.all(np.diff(e["indptr"]) == pulses)  # every muscle node fires after every stimulus
        c = _npz(out / f"calcium_{tag}.npz")
        assert c["alpha"].shape[1] == 102 and c["alpha"].max() > 0.5
    # the probe is the nearest MUSCLE node; probes.csv holds its V, [Ca], alpha
    assert s["probe_nodes"]["belly"]["x"] == [1.0, 0.75, 2.0]
    assert s["probe_pulses"]["belly"] == {"T5": 2, "T10": 1}
    head = (out / "probes.csv").read_text().splitlines()[0].split(",")
    assert head[:4] == ["t_ms", "V_belly_T5", "Ca_belly_T5", "alpha_belly_T5"]
    assert (out / "probes.png").is_file() and (out / "pipeline_T5.pvd").is_file()
    # the force is the top slice's z reaction: positive (the muscle pulls on its support)
    m = _npz(out / "mechanics_T5.npz")
    j = list(m["reaction_names"]).index("top")
    np.testing.assert_array_equal(m["force"], m["reactions"][:, j, 2])


@pytest.mark.parametrize("change, fragment", [
    (lambda d: d["stimulation"].update(junction_y=4.0), "the slab |z - 4| <= 0.5 cm holds no muscle node"),
    (lambda d: d["mechanics"].update(fixed=["y_max", "top"]), "mechanics.fixed: 'y_max' is not a node set"),
    (lambda d: (d["stimulation"].update(junction_axis="x"), d["mechanics"].update(force_axis="x")),
     "the muscle fibres are not along stimulation.junction_axis = 'x'"),
    (lambda d: d.update(probes=[{"point": [5.0, 0.5, 0.5]}]), "probes[0].point = [5.0, 0.5, 0.5] cm is outside"),
    (lambda d: d.update(motor_units={"count": 200}), "motor_units.count = 200 is more than the 102 nodes"),
])
def test_phantom_geometry_errors_are_raised_before_any_stage(change, fragment, tmp_path, monkeypatch):
    doc = tomllib.loads(PHANTOM.read_text())
    change(doc)
    monkeypatch.setattr(coupling, "excite", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ConfigError) as exc:
        _run(doc, tmp_path / "o")
    assert fragment in str(exc.value)
    assert not (tmp_path / "o" / "manifest.json").exists()


def test_an_image_model_without_fibres_is_refused(tmp_path):
    doc = tomllib.loads(PHANTOM.read_text())
    labels = tmp_path / "labels.npy"
    np.save(labels, np.ones((3, 3, 3), dtype=np.uint8))
    doc["model"] = {"source": "image", "labels": str(labels)}
    with pytest.raises(ConfigError, match="model.fibres is required with source = 'image'"):
        _run(doc, tmp_path / "o")
