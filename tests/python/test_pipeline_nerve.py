"""The nerve stage of the coupled pipeline (SPEC.md §11 steps 1-2, §2.1, §2.2): a §2.2 tree grown to
serve the muscle, its root stimulated with the train t_S1 = 10 k T_int, the NMJ events of every
ending mapped to the junction zones on y = junction_y, at the PIPE-1 test size
(examples/pipeline_nerve_small.toml). It fires the muscle, rate coding (PIPE-1's orderings and the
probe's 8/4/3 calcium pulses) still holds, a resumed run is bit-identical through the tree stage,
and bad junctions / steps are refused before any work."""
import json
from pathlib import Path

import numpy as np
import pytest

import myoscale
from myoscale import coupling
from myoscale.config import parse_config
from myoscale.excitation import cable_tree as ct
from myoscale.output import MANIFEST, verify_folder
from myoscale.runner import run_config
from myoscale.studies import pipeline

from test_pipeline import _npz, _quiet, _stop_at  # the PIPE-1 tests' helpers

NERVE = Path(__file__).resolve().parents[2] / "examples" / "pipeline_nerve_small.toml"
STAGES = ("nerve", "excitation", "calcium", "mechanics")


@pytest.fixture(scope="module")
def nerve_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pipe_nerve") / "nerve"
    res = run_config(str(NERVE), str(out), report=_quiet)
    return out, res["summary"]


def test_root_train_gives_one_nmj_event_per_stimulus_at_every_ending():
    g = ct.resample(ct.y_tree(), 0.1)
    one = ct.solve_tree(g, t_end=120.0)
    train = ct.solve_tree(g, t_end=120.0, stimulus_onsets=[0.0, 50.0, 100.0])
    assert one.n_stimuli == 1 and train.n_stimuli == 3
    per = train.ending_events()
    assert len(per) == 2 and [a.size for a in per] == [3, 3]
    # the first wave is the single pulse's, bit for bit; each later wave arrives after the same delay (+-5 %)
    assert per[0][0] == one.events_at(0)[0]
    np.testing.assert_allclose(per[0] - [0.0, 50.0, 100.0], per[0][0], rtol=0.05)
    np.testing.assert_array_equal(per[0], per[1])  # the symmetric Y: both daughters alike
    # an explicit onset at 0 is the default single pulse
    same = ct.solve_tree(g, t_end=120.0, stimulus_onsets=[0.0])
    assert np.array_equal(same.v_final, one.v_final) and np.array_equal(same.nmj_time, one.nmj_time)


def _ci_tree():
    nodes = np.stack(np.meshgrid(np.arange(3) * 0.3, np.arange(9) * 0.5, np.arange(3) * 0.3, indexing="ij"),
                     -1).reshape(-1, 3)
    return ct.grow_tree(nodes, seed=0, root=(0.3, 3.0, 0.6), direction=(0, 0, -1), segment_length=1.0)


def test_area_matched_tree_conducts_to_every_ending_where_unit_areas_block():
    tree = _ci_tree()  # the pipeline_nerve_small.toml tree: 161 nodes, 81 endings, 79 junctions
    m = ct.area_matched(tree)
    parent, area = m.parent, m.radius ** 2
    kids = parent >= 0
    # at every branching the children's areas sum to the area of the segment into the node (1 at the root)
    into = np.where(parent >= 0, area, 1.0)
    sums = np.bincount(parent[kids], weights=area[kids], minlength=len(m))
    has = np.bincount(parent[kids], minlength=len(m)) > 0
    np.testing.assert_allclose(sums[has], into[has], rtol=1e-14)
    assert np.array_equal(m.parent, tree.parent) and np.array_equal(m.points, tree.points)
    assert np.array_equal(m.endings, tree.endings) and np.array_equal(m.served, tree.served)
    out = {}
    for name, t in (("unit", tree), ("matched", m)):
        g = ct.resample(t, 0.1)
        dt = 0.9 * ct.stability_bound(g)["dt"]
        r = ct.solve_tree(g, dt=dt, t_end=15.0)
        out[name] = int(np.isfinite(r.arrival[g.endings]).sum())
    assert out == {"unit": 0, "matched": 81}, out


def test_nerve_events_use_the_s1_clock_and_map_to_the_muscle_clock():
    g = ct.resample(ct.y_tree(), 0.1)
    r = coupling.nerve_events(g, [0.0, 5.0], 12.0)  # ms: root at t_S1 = 0 and 50, run to 120 S1 units
    assert r.n_stimuli == 2 and r.steps_done == r.n_steps == 30000 and r.dt == 0.004
    t, z = coupling.nmj_events_to_zones(r.ending_events(), [0, 1])
    assert t.size == 4 and np.all(np.diff(t) >= 0) and sorted(z.tolist()) == [0, 0, 1, 1]
    np.testing.assert_allclose(t[::2], np.sort(r.nmj_time)[::2] / 10.0)


def test_junction_zones_snap_endings_to_node_columns_of_the_junction_plane():
    nodes = np.stack(np.meshgrid(np.arange(3) * 0.3, np.arange(9) * 0.5, np.arange(3) * 0.3, indexing="ij"),
                     -1).reshape(-1, 3)
    ends = np.array([[0.01, 0.0, 0.02], [0.02, 3.9, -0.2], [0.58, 1.0, 0.35], [0.9, 2.0, 0.6]])
    centers, zone = coupling.junction_zones(ends, nodes, 3.0, 0.5)
    # the first two share the column (0, 0); the last lies 0.3 cm beside the muscle (< r_s): column (0.6, 0.6)
    np.testing.assert_array_equal(centers, [[0.0, 3.0, 0.0], [0.6, 3.0, 0.3], [0.6, 3.0, 0.6]])
    assert zone.tolist() == [0, 0, 1, 2]
    with pytest.raises(myoscale.InputError, match=r"nerve ending 1 .* outside the muscle"):
        coupling.junction_zones(ends + [[0, 0, 0], [2.0, 0, 0], [0, 0, 0], [0, 0, 0]], nodes, 3.0, 0.5)


def test_PIPE_1_with_a_grown_tree_fires_the_muscle_and_keeps_rate_coding(nerve_run):
    out, s = nerve_run
    assert verify_folder(out) == []
    nv = s["nerve"]
    assert nv["endings"] == 81 and nv["zones"] == 9 and nv["dt_S1"] < 0.004  # a short branch: 0.9 x its bound
    # every ending fires after every root stimulus (8, 4, 3 stimuli at t_i < 40 ms)
    for tag, n in (("T5", 8), ("T10", 4), ("T15", 3)):
        assert nv["endings_fired"][tag] == 81 and nv["nmj_events"][tag] == 81 * n, (tag, nv)
        f = _npz(out / f"nerve_{tag}.npz")
        assert np.array_equal(np.diff(f["ending_indptr"]), np.full(81, n))
        # the NMJ events are the muscle's stimulation events, in the muscle clock (t_ms = t_S1 / 10)
        np.testing.assert_array_equal(np.sort(f["ending_times_s1"]) / 10.0, f["event_times"])
        assert np.all(f["event_times"] >= np.repeat(f["root_times_ms"], 81))  # each after its root stimulus
    doc = json.loads((out / "force.json").read_text())
    for tag in ("T5", "T10", "T15"):
        assert all(doc["stimuli_fired"][tag]), tag  # every junction zone's every event re-excites it
    mx = [doc["max_force_N"][t] for t in ("T5", "T10", "T15")]
    mean = [doc["mean_force_N"][t] for t in ("T5", "T10", "T15")]
    assert doc["pipe1_strictly_decreasing"] is True
    assert np.all(np.diff(mx) < 0) and np.all(np.diff(mean) < 0) and min(mx) > 0, (mx, mean)
    assert doc["probe_pulses"]["probe"] == {"T5": 8, "T10": 4, "T15": 3}


def test_resumed_run_is_bit_identical_through_the_tree_stage(nerve_run, tmp_path, monkeypatch):
    ref, _ = nerve_run
    text = NERVE.read_text().replace("intervals = [5, 10, 15]", "intervals = [10]")
    cfg = parse_config(text, base_dir=str(NERVE.parent))
    out = tmp_path / "resumed"
    for hook in (_stop_at("nerve_done", "T10"), _stop_at("excitation", "T10", 8192)):
        monkeypatch.setattr(pipeline, "_stop_hook", hook)
        with pytest.raises(myoscale.Interrupted):
            run_config(cfg, str(out), resume=True, report=_quiet)
        assert not (out / MANIFEST).exists()
    monkeypatch.setattr(pipeline, "_stop_hook", None)
    run_config(cfg, str(out), resume=True, report=_quiet)
    assert verify_folder(out) == []
    for stage in STAGES:
        a, b = _npz(out / f"{stage}_T10.npz"), _npz(ref / f"{stage}_T10.npz")
        assert set(a) == set(b), stage
        for k in a:
            assert np.array_equal(a[k], b[k]), (stage, k)


def _doc(**nerve):
    doc = __import__("tomllib").loads(NERVE.read_text())
    doc["nerve"].update(nerve)
    return doc


@pytest.mark.parametrize("nerve, error, fragment", [
    ({"dt": 0.004}, myoscale.StabilityError, "nerve.dt = 0.004 (S1 units) is above the grown tree's FTCS bound"),
    ({"direction": [0, 0, 0]}, myoscale.InputError, "direction"),
    ({"root": [0.3, 3.0]}, myoscale.InputError, "nerve.root"),
    ({"n_end": 0}, myoscale.InputError, "nerve.n_end = 0 must be >= 1"),
    ({"kind": "none", "seed": 3}, myoscale.InputError, "nerve.seed does not apply with kind = 'none'"),
    ({"kind": "image"}, myoscale.InputError, "nerve.kind"),
])
def test_nerve_config_errors_are_raised_before_any_work(nerve, error, fragment, tmp_path, monkeypatch):
    monkeypatch.setattr(coupling, "nerve_events", lambda *a, **k: pytest.fail("work started"))
    monkeypatch.setattr(coupling, "excite", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(error) as exc:
        run_config(parse_config(_doc(**nerve), base_dir=str(NERVE.parent)), str(tmp_path / "o"), report=_quiet)
    assert fragment in str(exc.value)
    assert not (tmp_path / "o" / MANIFEST).exists()


def test_endings_whose_junction_is_outside_the_muscle_are_refused_before_any_work(tmp_path, monkeypatch):
    # a nerve entering far beside the muscle: its endings' clipped branches stay outside in x
    monkeypatch.setattr(coupling, "nerve_events", lambda *a, **k: pytest.fail("work started"))
    doc = _doc(root=[-6.0, 3.0, 0.3], direction=[-1.0, 0.0, 0.0], theta_max=10.0)
    with pytest.raises(myoscale.InputError, match="outside the muscle"):
        run_config(parse_config(doc, base_dir=str(NERVE.parent)), str(tmp_path / "o"), report=_quiet)
    assert not (tmp_path / "o" / MANIFEST).exists()
