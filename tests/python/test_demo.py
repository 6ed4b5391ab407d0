"""The main job: `myoscale demo` runs the FHN stimulated cable (SPEC.md §1.3) and writes PNG/JSON/CSV."""
import csv
import json
import os

import numpy as np
import pytest

from myoscale import cli
from myoscale.demo import run_demo


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("demo") / "results")  # not yet existing: the demo creates it
    assert cli.main(["demo", "--out", out]) == 0
    return out


def test_demo_writes_png_json_csv(demo_out):
    for name in ("fhn_cable.png", "fhn_cable.json", "fhn_cable_probes.csv"):
        assert os.path.getsize(os.path.join(demo_out, name)) > 100, name
    with open(os.path.join(demo_out, "fhn_cable.png"), "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_demo_wave_arrives_at_sensible_times(demo_out):
    with open(os.path.join(demo_out, "fhn_cable.json")) as fh:
        doc = json.load(fh)
    assert doc["parameters"]["set"] == "S1" and doc["setup"]["stim_steps"] == 5
    arrival = {p["x"]: p["arrival_time"] for p in doc["probes"]}
    assert arrival[10.0] == pytest.approx(12.48, abs=0.3)  # FHN-ST
    times = [arrival[x] for x in sorted(arrival)]
    assert all(t is not None for t in times) and np.all(np.diff(times) > 0)  # travels left to right
    # Full FHN (W active) plane-wave speed is ~0.815 (SPEC §1.3 (a), documented value).
    assert doc["wave_speed"] == pytest.approx(0.815, abs=0.02)


def test_demo_csv_matches_json_arrivals(demo_out):
    with open(os.path.join(demo_out, "fhn_cable_probes.csv")) as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    assert header[0] == "t" and "V(x=10)" in header and data.shape == (1501, 11)
    t, v10 = data[:, 0], data[:, header.index("V(x=10)")]
    first = t[np.flatnonzero(v10 < 0)[0]]
    with open(os.path.join(demo_out, "fhn_cable.json")) as fh:
        doc = json.load(fh)
    assert first == pytest.approx([p for p in doc["probes"] if p["x"] == 10.0][0]["arrival_time"])


def test_run_demo_returns_the_paths(tmp_path, capsys):
    paths = run_demo(str(tmp_path / "again"))
    assert set(paths) == {"png", "json", "csv"} and all(os.path.exists(p) for p in paths.values())
    assert "fhn_cable.json" in capsys.readouterr().out
