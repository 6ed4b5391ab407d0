"""The coupled pipeline of SPEC.md §11 (study kind "pipeline", myoscale.coupling): PIPE-1 at a CI
size (examples/pipeline_small.toml: the §1.5 spacing and time steps on a 0.6 x 4 x 0.6 cm box),
the per-node pulse counts 8/4/3, the §3.4 activation maxima, resumed == uninterrupted bit for bit,
each stage rerun alone from the previous stage's file, and config errors before any work."""
import json
from pathlib import Path

import numpy as np
import pytest

import myoscale
from myoscale import coupling
from myoscale.chemistry import ArrivalLists
from myoscale.config import ConfigError, load_config, parse_config
from myoscale.excitation import monodomain as md
from myoscale.output import MANIFEST, verify_folder
from myoscale.runner import run_config
from myoscale.studies import pipeline

from _interrupt import check_interrupts

SMALL = Path(__file__).resolve().parents[2] / "examples" / "pipeline_small.toml"
FULL = Path(__file__).resolve().parents[2] / "examples" / "pipeline.toml"
STAGES = ("excitation", "calcium", "mechanics")


def _quiet(message):
    pass


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("pipe") / "small"
    res = run_config(str(SMALL), str(out), report=_quiet)
    return out, res["summary"]


def _npz(path):
    with np.load(path) as f:
        return {k: np.array(f[k]) for k in f.files}


def test_PIPE_1_max_and_mean_force_strictly_decrease_with_the_interval(small):
    out, s = small
    assert verify_folder(out) == []
    doc = json.loads((out / "force.json").read_text())
    order = np.argsort(doc["intervals_ms"])
    tags = [list(doc["max_force_N"])[i] for i in order]
    mx = np.array([doc["max_force_N"][t] for t in tags])
    mean = np.array([doc["mean_force_N"][t] for t in tags])
    assert np.all(np.diff(mx) < 0) and np.all(np.diff(mean) < 0), (mx, mean)
    assert doc["pipe1_strictly_decreasing"] is True and mx.min() > 0
    # the mean is the time average of the F(t) in the CSV over [0, 40] ms (trapezoid rule)
    table = np.loadtxt(out / "force.csv", delimiter=",", skiprows=1)
    t, F5 = table[:, 0], table[:, 1]
    tt = np.append(t[t < 40.0], 40.0)  # 40 ms lies between two output times (every 0.6 ms)
    assert np.trapezoid(np.interp(tt, t, F5), tt) / 40.0 == pytest.approx(doc["mean_force_N"]["T5"], rel=1e-8)
    assert F5[0] == 0.0 and F5.max() == pytest.approx(doc["max_force_N"]["T5"], rel=1e-9)


def test_PIPE_1_every_stimulus_fires_and_the_probe_gets_8_4_3_calcium_pulses(small):
    out, s = small
    assert s["probe_pulses"]["probe"] == {"T5": 8, "T10": 4, "T15": 3}
    assert all(all(f) for f in s["stimuli_fired"].values())
    for tag, n in (("T5", 8), ("T10", 4), ("T15", 3)):
        counts = np.diff(_npz(out / f"excitation_{tag}.npz")["indptr"])
        assert counts.min() == counts.max() == n, tag  # every node re-excites with every stimulus


def test_PIPE_1_probe_activation_follows_the_3_4_table(small):
    """Max alpha over [0, 60] ms at the probe node: 0.7996, 0.7931, 0.7819 (§3.4), shifted by the
    arrival delay only (the pulse train is the same); the first pulse comes after the stimulus."""
    out, s = small
    node = s["probe_nodes"]["probe"]["node"]
    for tag, amax in (("T5", 0.7996), ("T10", 0.7931), ("T15", 0.7819)):
        alpha = _npz(out / f"calcium_{tag}.npz")["alpha"][:, node]
        assert alpha.max() == pytest.approx(amax, abs=2e-4), tag
        e = _npz(out / f"excitation_{tag}.npz")
        assert 0.0 < e["times"][e["indptr"][node]] < 1.5  # the wave from y = 3 reaches y = 1 within ~0.5 ms


def test_PIPE_1_results_folder_has_the_figures_vtk_and_timing(small):
    out, s = small
    for name in ("rate_coding.png", "probes.png", "arrival.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    frames = myoscale.vtk.read_pvd(out / "pipeline_T5.pvd")
    assert frames[0][0] == 0.0 and frames[-1][0] == pytest.approx(60.0)
    timing = json.loads((out / "timing.json").read_text())["stages"]
    assert set(timing["T5"]) == set(STAGES) and timing["total"]["seconds"] > 0
    assert not (out / pipeline.CHECKPOINTS).exists()
    assert json.loads((out / MANIFEST).read_text())["files"]  # written last, by the runner


def test_each_stage_reruns_alone_from_the_previous_stage_file(small):
    out, s = small
    cfg = load_config(SMALL)
    e = _npz(out / "excitation_T10.npz")
    act = coupling.activation_at_outputs(ArrivalLists(e["indptr"], e["times"]), cfg["stimulation"]["t_end"],
                                         output_interval=cfg["mechanics"]["output_interval"])
    c = _npz(out / "calcium_T10.npz")
    assert np.array_equal(act.alpha, c["alpha"]) and np.array_equal(act.calcium, c["calcium"])


def test_excite_first_pulse_equals_the_monodomain_arrival():
    m = md.Monodomain.box((3, 7, 3), (0.3, 0.5, 0.3), fibres=[0, 1, 0], threads=1)
    zones = [md.slab(1, 2.5, 3.0)]
    ev = coupling.stimulus_times(4.0, stop=8.0)
    kw = dict(t_end=9.0, event_times=ev, event_zones=np.zeros(ev.size, dtype=np.int64))
    r = coupling.excite(m, zones, **kw)
    ref = m.run("S3", zones=zones, **kw)
    assert np.all(np.isfinite(ref.arrival))
    np.testing.assert_allclose(r.arrival, ref.arrival, rtol=0, atol=1e-12)
    assert np.array_equal(r.counts, ref.crossings) and r.counts.min() == 2 and r.fired.all()


def test_nmj_events_map_to_zones_in_the_muscle_clock():
    t, z = coupling.nmj_events_to_zones([np.array([100.0, 250.0]), np.array([120.0])], [1, 0])
    assert t.tolist() == [10.0, 12.0, 25.0] and z.tolist() == [1, 0, 1]  # t_ms = t_S1 / 10 (§11)
    assert coupling.stimulus_times(15.0).tolist() == [0.0, 15.0, 30.0]  # 45 >= 40 excluded
    assert coupling.stimulus_times(10.0).tolist() == [0.0, 10.0, 20.0, 30.0]  # 40 itself excluded


def _stop_at(stage, tag, done=None):
    def hook(s, t, d):
        if s == stage and t == tag and (done is None or d >= done):
            raise myoscale.Interrupted(f"test stop at {s} {t} {d}")
    return hook


def test_PIPE_1_resumed_run_is_bit_identical_to_the_uninterrupted_one(small, tmp_path, monkeypatch):
    ref, _ = small
    out = tmp_path / "resumed"
    # where each mechanics sequence starts: one call per interval (in-run checkpoints, issue 19 round 6),
    # plus the resumed one; the first mechanics checkpoint is after output 20 (mechanics.checkpoint_every)
    from myoscale.mechanics import MechanicsModel
    starts, sequence = [], MechanicsModel.sequence

    def counted(self, *a, checkpoint=None, **k):
        starts.append(0 if checkpoint is None else checkpoint.next)
        return sequence(self, *a, checkpoint=checkpoint, **k)
    monkeypatch.setattr(MechanicsModel, "sequence", counted)
    # stopped in the excitation, then in the mechanics, then after the T5 interval: resumed each time
    for hook in (_stop_at("excitation", "T5", 8192), _stop_at("mechanics", "T5"), _stop_at("mechanics_done", "T5")):
        monkeypatch.setattr(pipeline, "_stop_hook", hook)
        with pytest.raises(myoscale.Interrupted):
            run_config(str(SMALL), str(out), resume=True, report=_quiet)
        assert not (out / MANIFEST).exists() and (out / "config.toml").exists()
    assert starts == [0, 20]
    ck = out / pipeline.CHECKPOINTS
    for stage in STAGES:
        a, b = _npz(ck / f"{stage}_T5.npz"), _npz(ref / f"{stage}_T5.npz")
        assert set(a) == set(b), stage
        for k in a:
            assert np.array_equal(a[k], b[k]), (stage, k)
    # another config cannot resume this folder; nothing is run
    other = parse_config(SMALL.read_text().replace("intervals = [5, 10, 15]", "intervals = [5, 10]"),
                         base_dir=str(SMALL.parent))
    monkeypatch.setattr(coupling, "excite", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(myoscale.InputError, match="different config"):
        run_config(other, str(out), resume=True, report=_quiet)


def _cfg(**sections):
    text = SMALL.read_text()
    doc = __import__("tomllib").loads(text)
    for name, values in sections.items():
        doc.setdefault(name, {}).update(values)
    return doc


@pytest.mark.parametrize("changes, fragment", [
    ({"stimulation": {"interval": 5}}, "unknown key stimulation.interval; did you mean 'intervals'"),
    ({"stimulation": {"junction_y": "12 ms"}}, "stimulation.junction_y = '12 ms': ms is a time unit"),
    ({"stimulation": {"intervals": ["5 cm"]}}, "stimulation.intervals[0]"),
    ({"stimulation": {"junction_y": 20.0}}, "stimulation.junction_y = 20 cm is outside the muscle"),
    ({"probes": [{"point": [5.0, 1.0, 0.3]}]}, "probes[0].point = [5.0, 1.0, 0.3] cm is outside the muscle"),
    ({"excitation": {"dt": 0.01}}, "excitation.dt = 0.01 ms is above excitation.dt_max = 0.003 ms"),
    ({"mechanics": {"output_interval": 0.3001}}, "must be a multiple of calcium.dt"),
    ({"mechanics": {"force_plane": "x_max"}}, "mechanics.force_plane = 'x_max' is not one of mechanics.fixed"),
    ({"model": {"fibre_direction": [0, 0, 1]}}, "model.fibre_direction = [0.0, 0.0, 1.0] must be along y"),
])
def test_PIPE_1_config_errors_are_raised_before_any_work(changes, fragment, tmp_path, monkeypatch):
    doc = _cfg(**{k: v for k, v in changes.items() if k != "probes"})
    if "probes" in changes:
        doc["probes"] = changes["probes"]
    monkeypatch.setattr(coupling, "excite", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ConfigError) as exc:
        run_config(parse_config(doc, base_dir=str(SMALL.parent)), str(tmp_path / "o"), report=_quiet)
    assert fragment in str(exc.value)
    assert not (tmp_path / "o").exists()


def test_PIPE_1_an_explicit_step_above_the_bound_is_refused_before_the_stages(tmp_path, monkeypatch):
    # 0.015 ms <= dt_max but above this box's forward-Euler bound dt_c = 0.0138 ms (§1.5)
    doc = _cfg(excitation={"dt": 0.015, "dt_max": 0.02})
    monkeypatch.setattr(coupling, "excite", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(myoscale.StabilityError, match="dt"):
        run_config(parse_config(doc, base_dir=str(SMALL.parent)), str(tmp_path / "o"), report=_quiet)
    assert not (tmp_path / "o" / MANIFEST).exists()


def test_full_example_config_is_valid():
    cfg = load_config(FULL)
    assert cfg["model"]["shape"] == [21, 29, 17] and cfg["stimulation"]["junction_y"] == 12.0
    assert cfg["mechanics"]["output_interval"] == 0.3 and cfg["stimulation"]["intervals"] == [5.0, 10.0, 15.0]


def test_ctrl_c_stops_the_excitation_stage():
    check_interrupts("""
import numpy as np
from myoscale import coupling
from myoscale.excitation import monodomain as md
m = md.Monodomain.box((3, 9, 3), (0.3, 0.5, 0.3), fibres=[0, 1, 0], threads=1)
coupling.excite(m, [md.slab(1, 2.5, 3.5)], t_end=1e5, event_times=[0.0], event_zones=[0], output_interval=3.0)
""")


def test_cli_resume_dir_uses_the_saved_config_and_skips_a_complete_run(small, tmp_path, capsys):
    from myoscale import cli

    out, _ = small
    assert cli.main(["run", "--resume", str(out)]) == 0
    assert "nothing to do" in capsys.readouterr().err
    assert verify_folder(out) == []
    assert cli.main(["run", "--resume", str(tmp_path)]) == cli.EXIT_USAGE  # no config.toml in it
    assert "no config.toml" in capsys.readouterr().err
