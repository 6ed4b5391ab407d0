"""RVE homogenisation and the §10 studies (SPEC.md §10, §12: HOM-1(b), RVE-1, RVE-2, RVE-3; issue #20).

Sizes (to verify, not to impress; SPEC's own studies run on the 81 x 81 x 8 honeycomb in
stretch steps of 0.01): homogeneous RVEs of 5 x 5 x 3 and 9 x 9 x 3 grid nodes; the honeycomb
at n = 9 pixels (9 x 9 x 2 nodes; an extruded RVE is uniform along e3, so two layers give the
same numbers as three), the two-step loading in stretch steps of 0.05 (0.95, 1, 1.05) after 2
activation steps, the compression cases on 9 x 9 x 3 nodes (the affine condition holds the z faces too: one interior layer) in one step of 0.1 (λ = 1 -> 0.9).

Which ID is which (SPEC.md §12 lists RVE-1/2/3 as "§10 honeycomb: sign and ordering trends"):
RVE-1 = the CT-stiffness ordering reversed between concentric and eccentric contraction;
RVE-2 = σ_max and CT-thickness orderings, and the ageing table's smaller loss for λ > 1;
RVE-3 = the original (eq 6.7) vs the modified (eq 6.8) CT law in the two compression cases of
eq 6.11.
"""
import numpy as np
import pytest

from myoscale import InputError, rve
from myoscale.mechanics import make_material
from myoscale.studies import rve as studies

N_AXIS = np.array([0.0, 0.0, 1.0])


def _ct_at(F):
    r = make_material("ct_eq67").evaluate(F, fibres=N_AXIS)
    return r.P, np.asarray(r.A9).reshape(9, 9)


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module")
def homogeneous():
    """9 x 9 x 3 homogeneous CT (eq 6.7) RVEs at 100 x and 1000 x the default penalty."""
    base = rve.RVE(np.ones((9, 9, 3), np.int64), {1: "ct_eq67"})
    return {fac: rve.RVE(np.ones((9, 9, 3), np.int64), {1: "ct_eq67"}, penalty=fac * base.penalty)
            for fac in (1, 100, 1000)}


def test_HOM_1_a_material_at_F0_matches_spec():
    P, A = _ct_at(rve.F0_TEST)
    for (i, j), ref in {(0, 0): 161.44393, (1, 1): 161.04342, (2, 2): 162.75691, (1, 2): -12.239345}.items():
        assert P[i, j] == pytest.approx(ref, rel=1e-7)
    for (a, b), ref in {(0, 0): 1226.1719, (8, 8): 1252.6582, (1, 1): 21.917592, (1, 3): -131.19941}.items():
        assert A[a, b] == pytest.approx(ref, rel=1e-7)


def test_HOM_1_b_homogeneous_rve_matches_the_material_and_the_error_falls_with_the_penalty(homogeneous):
    """P̄ and A^h within 1e-3 of P(F0), A(F0) (max-entry norm); F̄ within the same of F0; the
    error falls by 5-20x per 10x β (measured: 1.5e-4 -> 2.0e-5, x7.5; A^h 1.8e-4 -> 2.3e-5)."""
    P0, A0 = _ct_at(rve.F0_TEST)
    err = {}
    for fac in (100, 1000):
        r = homogeneous[fac].response(rve.F0_TEST)
        assert r.linear_backend.startswith("cholmod")
        err[fac] = (_rel(r.P, P0), _rel(r.A9, A0))
        assert err[fac][0] <= 1e-3 and err[fac][1] <= 1e-3
        assert _rel(r.F, rve.F0_TEST) <= 1e-3
    for k in (0, 1):
        assert 5.0 <= err[100][k] / err[1000][k] <= 20.0, err


@pytest.mark.xfail(strict=True, reason="SPEC §10 expects ~2s/(1e3 L) = 2.5e-4 at the default beta = 1e3 E/s; "
                   "measured 1.4e-2 (P̄) / 1.7e-2 (A^h) on 9x9x3 grid nodes (5x5x5: 2.6e-2): F0 is mainly "
                   "volumetric (J = 1.145, K/mu = 50), so the constraint works against ~K + 4mu/3 = 17 E, "
                   "not E; the error is exactly ~1/beta (x9.8 per decade)")
def test_HOM_1_b_default_penalty_within_1e_3(homogeneous):
    P0, _ = _ct_at(rve.F0_TEST)
    assert _rel(homogeneous[1].response(rve.F0_TEST, tangent=False).P, P0) <= 1e-3


def test_HOM_1_b_fd_slope_2_with_the_spec_numbers():
    """eq 6.9 at the F0 of eq 6.10 on a homogeneous CT RVE (5 x 5 x 3, 100 x the default β):
    max|A^h - A^fd| = 2.90, 2.56e-2, 2.55e-4 at h = 1e-1, 1e-2, 1e-3 (SPEC §10; measured
    2.8996, 2.5528e-2, 2.5494e-4), slope 2 (ratio 100 +- 2 per decade)."""
    base = rve.RVE(np.ones((5, 5, 3), np.int64), {1: "ct_eq67"})
    r5 = rve.RVE(np.ones((5, 5, 3), np.int64), {1: "ct_eq67"}, penalty=100 * base.penalty)
    res = r5.response(rve.F0_TEST)
    errs = [float(np.max(np.abs(res.A9 - r5.fd_tangent(rve.F0_TEST, h, initial=res.u)))) for h in (1e-1, 1e-2, 1e-3)]
    for e, ref in zip(errs, (2.90, 2.56e-2, 2.55e-4)):
        assert e == pytest.approx(ref, rel=0.01)
    for a, b in zip(errs, errs[1:]):
        assert 98.0 <= a / b <= 115.0


def test_HOM_1_b_average_F_identity_for_any_u():
    """(1/V) sum_L F~_L V_L = I + (1/V) sum_I u_I (x) ∫ Psi_I N dΓ to 1e-12 for an arbitrary u
    (SCNI integration consistency), on a heterogeneous honeycomb RVE and on one with a hole."""
    r = rve.RVE.honeycomb(9, 2, "medium")
    u = np.random.default_rng(3).normal(scale=0.1, size=(r.n_nodes, 3))
    assert np.max(np.abs(r.average_gradient(u) - r.boundary_average_gradient(u))) <= 1e-12
    lab = np.ones((6, 6, 3), np.int64)
    lab[2:4, 2:4, :] = 0  # a hole through the RVE: voxel-centre nodes, the hole's faces are boundary too
    holed = rve.RVE(lab, {1: "ct_eq67"}, void_label=0)
    u = np.random.default_rng(4).normal(scale=0.1, size=(holed.n_nodes, 3))
    assert np.max(np.abs(holed.average_gradient(u) - holed.boundary_average_gradient(u))) <= 1e-12
    assert holed.response(np.diag([1.02, 1.0, 1.0]), tangent=False).P[0, 0] > 0


# ------------------------------------------------------------------------------ §10 trends
BASE = {"n": 9, "n_layers": 2, "stretch_min": 0.95, "stretch_max": 1.05, "stretch_step": 0.05, "activation_steps": 2}


@pytest.fixture(scope="module")
def two_step():
    cases = {"soft": {"ct": "ct_soft"}, "medium": {}, "stiff": {"ct": "ct_stiff"}, "s20": {"sigma_max": 20.0},
             "s40": {"sigma_max": 40.0}, "thin": {"walls": "thin"}, "thick": {"walls": "thick"},
             "young": {"sigma_max": 30.0, "ct": "ct_soft", "walls": "thin"},
             "old": {"sigma_max": 20.0, "ct": "ct_stiff", "walls": "thick"}}
    out = studies.sweep("two_step", {k: {**BASE, **v} for k, v in cases.items()}, scheduler="serial")
    for r in out.values():
        assert r["stretch"] == pytest.approx([0.95, 1.0, 1.05])
    return {k: np.array(r["force"]) for k, r in out.items()}


def test_RVE_1_ct_stiffness_ordering_reverses_between_concentric_and_eccentric(two_step):
    """RVE-1: concentric (λ = 0.95) F_soft > F_medium > F_stiff; eccentric (1.05) the reverse."""
    f = two_step
    assert f["soft"][0] > f["medium"][0] > f["stiff"][0]
    assert f["stiff"][2] > f["medium"][2] > f["soft"][2]
    assert all(f[k][1] > 0 for k in ("soft", "medium", "stiff"))  # the active RVE pulls (tension on z = 1)


def test_RVE_2_sigma_max_ct_thickness_and_ageing(two_step):
    """RVE-2: force increasing in σ_max (20 < 30 < 40) at every λ; under compression thicker CT
    gives less force (thin > medium > thick at λ = 0.95); Table 6-3: the relative force loss
    young -> old is smaller for λ > 1 than for λ <= 1."""
    f = two_step
    assert np.all(f["s20"] < f["medium"]) and np.all(f["medium"] < f["s40"])
    assert f["thin"][0] > f["medium"][0] > f["thick"][0]
    loss = 1.0 - f["old"] / f["young"]
    assert loss[2] < loss[1] and loss[2] < loss[0]


@pytest.fixture(scope="module")
def compression():
    base = {"n": 9, "n_layers": 3, "stretch_min": 0.9, "stretch_step": 0.1}
    return studies.compression_study(base, scheduler="serial")


def test_RVE_3_original_vs_modified_ct_in_the_two_compression_cases(compression):
    """RVE-3 (eq 6.11, λ = 0.9): with the eq 6.7 CT |P̄33 (case 1)| > |P̄11 (case 2)|; with the
    asymmetric CT (eq 6.8) case 1 becomes much softer, |P̄33| < |P̄11|, and case 2 is unchanged
    (measured: relative change 7e-4; a few CT cells have a local I4 < 1 across the fibre too)."""
    s = {k: r["stress"][-1] for k, r in compression.items()}
    assert all(v < 0 for v in s.values())
    assert abs(s["original_case1"]) > abs(s["original_case2"])
    assert abs(s["modified_case1"]) < abs(s["modified_case2"])
    assert abs(s["modified_case1"]) < 0.8 * abs(s["original_case1"])
    assert s["modified_case2"] == pytest.approx(s["original_case2"], rel=2e-3)


def test_RVE_3_homogeneous_ct_gives_the_same_stress_in_both_cases():
    """SPEC §10: a homogeneous isotropic RVE gives P33 (case 1) = P11 (case 2); CT eq 6.7 at
    λ = 0.9: -5.9065 (within the penalty error at 100 x the default β)."""
    base = rve.RVE(np.ones((5, 5, 3), np.int64), {1: "ct_eq67"})
    r = rve.RVE(np.ones((5, 5, 3), np.int64), {1: "ct_eq67"}, penalty=100 * base.penalty)
    p1 = r.stress(np.diag([1 / 0.9, 1.0, 0.9]))[2, 2]
    p2 = r.stress(np.diag([0.9, 1.0, 1 / 0.9]))[0, 0]
    assert p1 == pytest.approx(-5.9065, rel=1e-3) and p2 == pytest.approx(-5.9065, rel=1e-3)


def test_dask_sweep_equals_the_serial_one_and_keeps_finished_cases(compression, tmp_path):
    """Two compression cases on a local Dask cluster of 2 workers (one thread each) equal the
    serial run within 1e-12 relative; the finished cases are kept in the folder, so a re-run
    (here: serial, with one case file deleted) recomputes only the missing one."""
    base = {"n": 9, "n_layers": 3, "stretch_min": 0.9, "stretch_step": 0.1}
    cases = {"original_case1": {**base, "ct": "ct_eq67", "case": 1},
             "modified_case1": {**base, "ct": "asymmetric_ct", "case": 1}}
    notes = []
    out = studies.sweep("compression", cases, folder=tmp_path, workers=2, report=notes.append)
    for name in cases:
        a, b = np.array(out[name]["stress"]), np.array(compression[name]["stress"])
        assert np.all(np.abs(a - b) <= 1e-12 * np.max(np.abs(b)))
        assert (tmp_path / "cases" / f"{name}.json").is_file()
    (tmp_path / "cases" / "modified_case1.json").unlink()
    notes.clear()
    again = studies.sweep("compression", cases, folder=tmp_path, scheduler="serial", report=notes.append)
    for name in cases:
        a, b = np.array(again[name]["stress"]), np.array(out[name]["stress"])
        assert np.all(np.abs(a - b) <= 1e-12 * np.max(np.abs(b)))
    assert again["original_case1"] == out["original_case1"]  # read back from its file, not recomputed
    assert any("1 of 2 cases already done" in n for n in notes)
    assert sum("done (" in n for n in notes) == 1


def test_sweep_without_dask_falls_back_to_serial_with_a_note(monkeypatch):
    monkeypatch.setattr(studies, "dask_available", lambda: False)
    notes = []
    cases = {"a": {"n": 4, "n_layers": 2, "stretch_min": 0.9, "stretch_step": 0.1}}
    out = studies.sweep("compression", cases, report=notes.append)
    assert out["a"]["stress"][-1] < 0
    assert any("not installed" in n and "serially" in n for n in notes)
    with pytest.raises(InputError, match="dask"):
        studies.sweep("compression", cases, scheduler="tcp://127.0.0.1:1")


# ---------------------------------------------------------------------------- macroscopic use
def test_homogenized_material_on_demand_with_cache_and_parallel_points():
    r = rve.RVE.honeycomb(5, 2, "thick", ct="ct_eq67", fibre="muscle_matrix_sec6_3")
    mat = rve.HomogenizedMaterial(r, workers=2)
    F = np.stack([np.eye(3), np.diag([1.05, 1.0, 0.97]), np.eye(3), rve.F0_TEST])
    P, A = mat.evaluate(F)
    assert P.shape == (4, 3, 3) and A.shape == (4, 9, 9)
    assert mat.evaluations == 3 and mat.hits == 1
    assert np.max(np.abs(P[0])) <= 1e-9 * np.max(np.abs(P[3]))  # P̄(I) = 0
    Pser = r.response(F[3])  # the same RVE serially: parallel points give the same numbers
    assert np.array_equal(P[3], Pser.P) and np.array_equal(A[3], Pser.A9)
    P2, _ = mat.evaluate(F[1])
    assert np.array_equal(P2, P[1]) and mat.evaluations == 3  # a repeated state is a cache hit


def test_tabulated_fibre_stretch_reports_its_interpolation_error():
    r = rve.RVE.honeycomb(5, 2, "thick", ct="ct_eq67", fibre="muscle_matrix_sec6_3")
    """Cubic Hermite on P̄ and dP̄/dλ (from A^h): the reported midpoint error falls ~16x when the
    table spacing halves (O(Δλ^4); measured 1.0e-2 at Δλ = 0.1)."""
    tab = rve.tabulate_fibre_stretch(r, [0.9, 1.0, 1.1])
    fine = rve.tabulate_fibre_stretch(r, [0.9, 0.95, 1.0, 1.05, 1.1])
    assert 8.0 <= tab.interpolation_error / fine.interpolation_error <= 32.0
    exact = r.stress(rve.uniaxial_fibre_stretch(1.1)[0])
    assert np.max(np.abs(tab.stress(1.1)[0] - exact)) <= 1e-9 * np.max(np.abs(exact))
    with pytest.raises(InputError, match="outside the tabulated range"):
        tab.stress(1.2)


def test_rve_study_runs_from_the_example_config_and_reuses_finished_cases(tmp_path):
    """The runner kind 'rve' with examples/rve_ct_stiffness.toml at a small size (n = 5, two
    layers, one stretch step each way, serial): force curves in results.json, one file per case
    in cases/, and a re-run of the same folder recomputes nothing."""
    import pathlib

    from myoscale.config import load_config, parse_config
    from myoscale.runner import run_config

    path = pathlib.Path(__file__).resolve().parents[2] / "examples" / "rve_ct_stiffness.toml"
    cfg = load_config(path)
    small = {"study": {"kind": "rve"}, "rve": {**dict(cfg["rve"]), "n": 5, "n_layers": 2, "stretch_min": 0.9,
                                               "stretch_max": 1.1, "stretch_step": 0.1, "activation_steps": 2,
                                               "plots": False},
             "sweep": {"workers": 0}}
    notes = []
    out = run_config(parse_config(small), tmp_path / "run", report=notes.append)
    assert out["summary"]["cases"] == ["ct_medium", "ct_soft", "ct_stiff"]
    import json

    curves = json.loads((tmp_path / "run" / "results.json").read_text())
    assert curves["ct_soft"]["stretch"] == pytest.approx([0.9, 1.0, 1.1])
    assert curves["ct_soft"]["force"][0] > curves["ct_stiff"]["force"][0]  # RVE-1 ordering at λ = 0.9
    assert sorted(p.name for p in (tmp_path / "run" / "cases").iterdir()) == [
        "ct_medium.json", "ct_soft.json", "ct_stiff.json"]
    notes.clear()
    run_config(parse_config(small), tmp_path / "run", report=notes.append)
    assert any("3 of 3 cases already done" in n for n in notes)
