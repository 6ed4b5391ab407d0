"""The main job: `myoscale demo` runs the coupled pipeline's rate-coding study (SPEC.md §11) on the
bundled small muscle and writes the figure, the data and the manifest.

The bundled config keeps the §1.5 spacing and the §11 steps (checked here); the full demo run
(about 2 minutes) is what the README command and .ci/run execute, so the tests here run the
demo's code path on a shortened copy of its config (3 x 9 x 3 nodes, 12 ms instead of 60 ms,
two intervals) and assert what it writes."""
import json
import os

import numpy as np
import pytest

from myoscale import demo
from myoscale.config import parse_config
from myoscale.output import MANIFEST, verify_folder

SHORT = (demo.DEMO_CONFIG.replace("intervals = [5.0, 10.0, 15.0]", "intervals = [5.0, 10.0]\nstop = 10.0\nt_end = 12.0")
         .replace("shape = [4, 15, 4]", "shape = [3, 9, 3]").replace("junction_y = 6.0", "junction_y = 3.0")
         .replace("point = [0.3, 3.0, 0.3]", "point = [0.3, 1.0, 0.3]"))


def test_the_bundled_demo_config_is_the_11_physics_on_a_small_muscle():
    cfg = parse_config(demo.DEMO_CONFIG)
    assert cfg.kind == "pipeline" and cfg["model"]["spacing"] == [0.3, 0.5, 0.3]  # §1.5 spacing
    assert cfg["excitation"]["dt_max"] == 0.003 and cfg["calcium"]["dt"] == 0.003  # §1.5, §3.4 steps
    assert cfg["mechanics"]["output_interval"] == 0.3 and cfg["stimulation"]["t_end"] == 60.0  # §11 step 6
    assert cfg["stimulation"]["intervals"] == [5.0, 10.0, 15.0] and cfg["stimulation"]["stop"] == 40.0
    assert cfg["excitation"]["stimulus_current"] == -20.0 and cfg["materials"]["muscle"]["set"] == "blemker_muscle"
    assert np.prod(cfg["model"]["shape"]) == 240


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("demo") / "results")  # not yet existing: the demo creates it
    mp = pytest.MonkeyPatch()
    mp.setattr(demo, "DEMO_CONFIG", SHORT)
    try:
        paths = demo.run_demo(out)
    finally:
        mp.undo()
    assert set(paths) == {"png", "json", "csv"} and all(os.path.exists(p) for p in paths.values())
    return out


def test_demo_writes_the_rate_coding_figure_data_and_manifest_last(demo_out):
    assert verify_folder(demo_out) == []
    for name in demo.OUTPUT_FILES.values():
        assert os.path.getsize(os.path.join(demo_out, name)) > 100, name
    with open(os.path.join(demo_out, "rate_coding.png"), "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    with open(os.path.join(demo_out, MANIFEST)) as fh:
        listed = {f["name"] for f in json.load(fh)["files"]}
    assert {"rate_coding.png", "force.json", "force.csv", "config.toml", "timing.json"} <= listed


def test_demo_force_rises_from_zero_and_json_matches_csv(demo_out):
    with open(os.path.join(demo_out, "force.json")) as fh:
        doc = json.load(fh)
    assert doc["intervals_ms"] == [5.0, 10.0] and doc["probe_pulses"]["probe"] == {"T5": 2, "T10": 1}
    table = np.loadtxt(os.path.join(demo_out, "force.csv"), delimiter=",", skiprows=1)
    assert table[0, 1] == 0.0 and table[:, 1].max() > 0.1  # N: the contraction pulls on the support
    assert table[:, 1].max() == pytest.approx(doc["max_force_N"]["T5"], rel=1e-9)
