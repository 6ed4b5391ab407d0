"""examples/neural_tree.py at --small size (grow, excite, plot): its numbers
against SPEC.md (TREE-1 ±2 %, TREEGEN-1 exact), its figures and JSON."""
import importlib.util
import json
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "neural_tree.py"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    spec = importlib.util.spec_from_file_location("example_neural_tree", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path_factory.mktemp("neural_tree") / "out"
    return mod.main(["--small", "--out", str(out)]), out


def test_neural_tree_example_small(run):
    r, out = run
    assert r["tree1_arrival_mid"] == pytest.approx(2.64, rel=0.02)
    assert r["tree1_arrival_junction"] == pytest.approx(7.17, rel=0.02)
    assert r["tree1_arrival_ends"] == [pytest.approx(12.60, rel=0.02)] * 2
    assert r["tree1_silent_at_minus_10"] and r["every_point_served_once"] and r["same_seed_same_tree"]
    assert 0 < r["endings_fired"] <= r["grown_endings"] == 40
    assert r["nmj_events"] == r["endings_fired"]  # one event per reached ending
    for png in ("neural_tree.png", "neural_tree_endings.png"):
        with open(out / png, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((out / "neural_tree.json").read_text())
    assert doc["spec"].startswith("SPEC.md §") and doc["small"] is True
    assert doc["endings_fired"] == r["endings_fired"]
