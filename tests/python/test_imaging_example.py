"""examples/segment_micrograph.py at its --small size (the human micrograph), its numbers asserted like
tests/python/test_examples.py does for the other examples (the lead may move it into NAMES there)."""
import importlib.util
import json
import runpy
import sys
from pathlib import Path

import pytest

from myoscale.output import verify_folder

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "segment_micrograph.py"


def load():
    spec = importlib.util.spec_from_file_location("example_segment_micrograph", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("segment_micrograph") / "out"
    return load().main(["--small", "--out", str(out)]), out


def test_segment_micrograph_small_reproduces_the_stated_accuracy(small_run):
    """Same thresholds as test_imaging_segmentation (measured: Dice 0.917, mean IoU 0.821, 21 of 21
    fibres; honeycomb CT IoU 0.992)."""
    r, out = small_run
    (row,) = r["images"]
    assert row["n_reference"] == 21 and abs(row["n_fibres"] - 21) <= 1
    assert r["dice"] >= 0.90 and r["mean_iou"] >= 0.80 and r["matched"] >= 0.95
    assert row["model_shape"] == [320, 320, 4] and row["fibre_nodes"] == pytest.approx(
        4 * 320 * 320 * (1 - row["ct_fraction"]))
    assert r["honeycomb_ct_iou"] >= 0.97


def test_segment_micrograph_writes_png_json_and_manifest(small_run):
    r, out = small_run
    png = out / "segment_micrograph.png"
    assert png.stat().st_size > 1000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((out / "segment_micrograph.json").read_text())
    assert doc["spec"].startswith("SPEC.md §") and doc["small"] is True
    for key, value in r.items():
        if key != "seconds" and isinstance(value, float):
            assert doc[key] == pytest.approx(value, rel=1e-12), key
    assert verify_folder(out) == []


def test_segment_micrograph_opens_with_its_command_lines_and_numbered_steps(capsys, monkeypatch):
    lines = [line.strip() for line in load().__doc__.splitlines()]
    assert any(line.startswith("python examples/segment_micrograph.py") and "--small" not in line for line in lines)
    assert any(line.startswith("python examples/segment_micrograph.py --small --out /tmp/x") for line in lines)
    src = EXAMPLE.read_text()
    assert "# 1." in src and "# 2." in src and "# 3." in src
    assert "segment_micrograph.py" in (EXAMPLE.parent / "README.md").read_text()
    monkeypatch.setattr(sys, "argv", [str(EXAMPLE), "--help"])
    with pytest.raises(SystemExit) as exc:
        runpy.run_path(str(EXAMPLE), run_name="__main__")
    assert exc.value.code == 0
    assert "--small" in capsys.readouterr().out
