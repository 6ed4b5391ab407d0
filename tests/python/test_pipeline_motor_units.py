"""Motor units in the coupled pipeline (issue #19; SPEC.md §4 fibre counts, Fuglevand 1993 recruitment,
§11 chain): examples/pipeline_motor_units_small.toml (10 units on the PIPE-1 test's 81-node box, drive
5 / 15 / 35). Recruitment order (small units first), every node pulsing with its unit's train delayed
by its conduction latency, total = the sum of the unit forces, rate coding (more spikes and more force
with the drive), resumed == uninterrupted bit for bit, config errors before any work."""
import csv
import json
from pathlib import Path

import numpy as np
import pytest

import myoscale
from myoscale import coupling
from myoscale import motor_units as mus
from myoscale.config import ConfigError, parse_config
from myoscale.output import MANIFEST, verify_folder
from myoscale.runner import run_config
from myoscale.studies import pipeline

from test_pipeline import _npz, _quiet, _stop_at  # the PIPE-1 tests' helpers

MU = Path(__file__).resolve().parents[2] / "examples" / "pipeline_motor_units_small.toml"
TAGS = ("E5", "E15", "E35")
STAGES = ("motor_units", "calcium", "mechanics")


@pytest.fixture(scope="module")
def mu_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pipe_mu") / "mu"
    res = run_config(str(MU), str(out), report=_quiet)
    return out, res["summary"]


def _csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_motor_units_are_recruited_small_units_first(mu_run):
    out, summary = mu_run
    info = json.loads((out / "motor_units.json").read_text())
    fibres = np.array(info["fibres"])
    assert np.all(np.diff(fibres) > 0)  # §4: y_i increasing in i
    assert np.isclose(fibres[-1] / fibres[0], 10.0, rtol=1e-12)  # fibre_ratio of the example
    rte = np.array(info["thresholds"])
    recruited = []
    for tag, drive in zip(TAGS, (5.0, 15.0, 35.0)):
        run = info["runs"][tag]
        k = int(np.searchsorted(rte, drive, side="right"))  # units with RTE_i <= E
        assert run["recruited"] == k
        spikes = np.array(run["spikes"])
        # exactly the k smallest units fire (each at t = 0 at least), the larger ones are silent
        assert np.all(spikes[:k] >= 1) and np.all(spikes[k:] == 0), (tag, spikes)
        assert np.all(np.array(run["mean_force_N"])[k:] == 0.0)
        recruited.append(k)
    assert recruited == [4, 7, 10]
    assert summary["motor_units"]["recruited"] == dict(zip(TAGS, recruited))
    # the territories hold nodes in proportion to the fibre counts: the first recruited have the fewest
    nodes = np.array(info["nodes"])
    assert nodes.sum() == 81 and nodes.min() >= 1 and nodes[:4].sum() < nodes[-1]


def test_every_node_pulses_with_its_units_spikes_plus_its_latency(mu_run):
    out, _ = mu_run
    for tag in TAGS:
        f = _npz(out / f"motor_units_{tag}.npz")
        lab, lat = f["labels"], f["latency_ms"]
        assert np.all(lat > 0) and np.all(lat < 1.0)  # the wave from the slab y = 3 cm crosses the box in < 1 ms
        ip, uip = f["indptr"], f["unit_indptr"]
        for node in (0, 40, 80):
            u = lab[node]
            expect = f["unit_times_ms"][uip[u]:uip[u + 1]] + lat[node]
            assert np.array_equal(f["times"][ip[node]:ip[node + 1]], expect)
        assert np.all(f["unit_times_ms"] < 40.0)  # spikes only before stimulation.stop
        assert np.array_equal(np.diff(ip), np.diff(uip)[lab])


def test_total_force_is_the_sum_of_the_unit_forces(mu_run):
    out, _ = mu_run
    head_u, Fu_csv = _csv(out / "motor_units.csv")
    for tag in TAGS:
        F = _npz(out / f"mechanics_{tag}.npz")["force"]
        alpha = _npz(out / f"calcium_{tag}.npz")["alpha"]
        f = _npz(out / f"motor_units_{tag}.npz")
        Fu = coupling.unit_forces(F, alpha, f["labels"], f["weights"], 10)
        on = alpha.max(axis=1) > 0
        assert on[1:].all() and not on[0]
        np.testing.assert_allclose(Fu[on].sum(axis=1), F[on], rtol=1e-12, atol=0)
        assert np.all(Fu[~on] == 0.0) and np.all(Fu >= 0.0)
        # the CSV holds these values (written with 10 significant digits)
        cols = [i for i, h in enumerate(head_u) if h.startswith(f"F_{tag}_u")]
        assert len(cols) == 10
        assert np.array_equal(Fu_csv[:, cols], np.array([[float(f"{x:.10g}") for x in row] for row in Fu]))


def test_rate_coding_holds_with_motor_units(mu_run):
    out, summary = mu_run
    info = json.loads((out / "motor_units.json").read_text())
    runs = [info["runs"][t] for t in TAGS]
    spikes = np.array([r["spikes"] for r in runs])
    rates = np.array([r["rates_hz"] for r in runs])
    assert np.all(np.diff(spikes, axis=0) >= 0)  # no unit fires less at a higher drive
    assert np.all(spikes[-1] >= 2) or spikes[-1].sum() > spikes[0].sum()
    first = rates[0] > 0
    assert np.all(np.diff(rates[:, first], axis=0) >= 0) and np.all(rates[-1, first] > rates[0, first])
    # each unit's activation integral grows with its rate (its own calcium pulses), the total force too
    weights = _npz(out / "motor_units_E5.npz")["weights"]
    labels = _npz(out / "motor_units_E5.npz")["labels"]
    A = np.array([np.bincount(labels, weights=_npz(out / f"calcium_{t}.npz")["alpha"].mean(axis=0) * weights,
                              minlength=10) for t in TAGS])
    assert np.all(np.diff(A, axis=0) >= -1e-15) and np.all(A[-1] > A[0])
    mx = [summary["max_force_N"][t] for t in TAGS]
    mn = [summary["mean_force_N"][t] for t in TAGS]
    assert np.all(np.diff(mx) > 0) and np.all(np.diff(mn) > 0) and summary["force_increases_with_drive"]


def test_motor_unit_results_folder(mu_run):
    out, _ = mu_run
    assert verify_folder(out) == []  # every file listed in the manifest, hashes match
    for name in ("motor_units.csv", "motor_units.json", "motor_units.png", "probes.png", "arrival.png",
                 "pipeline_E35.pvd") + tuple(f"{s}_{t}.npz" for s in STAGES for t in TAGS):
        assert (out / name).is_file(), name
    assert not (out / "rate_coding.png").exists()
    head, _ = _csv(out / "probes.csv")
    assert head[:3] == ["t_ms", "Ca_probe_E5", "alpha_probe_E5"]


def test_unit_forces_is_the_activation_weighted_share():
    F = np.array([0.0, 2.0, 3.0])
    alpha = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.5], [0.2, 0.4, 0.0]])
    Fu = coupling.unit_forces(F, alpha, np.array([0, 1, 1]), np.array([1.0, 2.0, 1.0]))
    # A_u: t1 (0.5, 0.5) -> (1, 1); t2 (0.2, 0.8) -> (0.6, 2.4)
    np.testing.assert_allclose(Fu, [[0.0, 0.0], [1.0, 1.0], [0.6, 2.4]], rtol=1e-15)
    assert coupling.unit_forces(F, alpha, np.array([0, 0, 0]), np.ones(3), n_units=3)[:, 1:].max() == 0.0


def test_motor_units_resumed_run_is_bit_identical(mu_run, tmp_path, monkeypatch):
    ref, _ = mu_run
    out = tmp_path / "resumed"
    for hook in (_stop_at("excitation_done", "latency"), _stop_at("motor_units_done", "E15"),
                 _stop_at("mechanics", "E15")):
        monkeypatch.setattr(pipeline, "_stop_hook", hook)
        with pytest.raises(myoscale.Interrupted):
            run_config(str(MU), str(out), resume=True, report=_quiet)
        assert not (out / MANIFEST).exists()
    monkeypatch.setattr(pipeline, "_stop_hook", None)
    run_config(str(MU), str(out), resume=True, report=_quiet)
    for stage in STAGES:
        for tag in TAGS:
            a, b = _npz(out / f"{stage}_{tag}.npz"), _npz(ref / f"{stage}_{tag}.npz")
            assert set(a) == set(b)
            for k in a:
                assert np.array_equal(a[k], b[k]), (stage, tag, k)
    assert (out / "motor_units.csv").read_bytes() == (ref / "motor_units.csv").read_bytes()


def _doc(**mu):
    doc = __import__("tomllib").loads(MU.read_text())
    doc["motor_units"].update(mu)
    return doc


@pytest.mark.parametrize("changes, fragment", [
    ({"count": 100}, "motor_units.count = 100 is more than the 81 nodes"),
    ({"fibre_ratio": 100.0}, "motor_units: unit 1 of 10 gets none of the 81 nodes"),
    ({"drive": [5, 5]}, "motor_units.drive = [5.0, 5.0] repeats a level"),
    ({"cv": 0.4}, "motor_units.cv"),
    ({"drive": [-1.0]}, "motor_units.drive[0]"),
    ({"count": -1}, "motor_units.count"),
    ({"units": 3}, "unknown key motor_units.units"),
    ({"latency_window": "1 cm"}, "motor_units.latency_window"),
])
def test_motor_unit_config_errors_are_raised_before_any_work(changes, fragment, tmp_path, monkeypatch):
    monkeypatch.setattr(coupling, "excite", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ConfigError) as exc:
        run_config(parse_config(_doc(**changes), base_dir=str(MU.parent)), str(tmp_path / "o"), report=_quiet)
    assert fragment in str(exc.value)
    assert not (tmp_path / "o").exists()


def test_motor_units_with_a_grown_nerve_are_refused_before_any_work(tmp_path, monkeypatch):
    doc = _doc()
    doc["nerve"] = {"kind": "grown"}
    monkeypatch.setattr(coupling, "excite", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ConfigError, match="nerve.kind = 'grown' is not built"):
        run_config(parse_config(doc, base_dir=str(MU.parent)), str(tmp_path / "o"), report=_quiet)


def test_a_latency_window_too_short_for_the_wave_is_a_solver_error(tmp_path):
    doc = _doc(latency_window=0.06)
    with pytest.raises(myoscale.SolverError, match="did not fire within motor_units.latency_window = 0.06 ms"):
        run_config(parse_config(doc, base_dir=str(MU.parent)), str(tmp_path / "o"), report=_quiet)
    assert not (tmp_path / "o" / MANIFEST).exists()


def test_the_example_units_follow_the_motor_units_module():
    # the pipeline's fibre counts and thresholds are motor_units' (§4 MU-1 convention "n-1")
    y = mus.fibre_counts(n=10, R=10.0)
    assert np.isclose(y[-1] / y[0], 10.0) and np.isclose(mus.recruitment_thresholds(10)[-1], 30.0)
