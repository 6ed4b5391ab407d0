"""examples/*.py run at their --small size, their numbers asserted against SPEC.md (so no example rots).

Each example is imported by path and its ``main(["--small", "--out", DIR])`` run once per
module; the returned numbers are checked with the SPEC.md §12 tolerances, and the PNG/JSON
files it writes are checked to exist and to agree with the returned numbers.
"""
import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
NAMES = ("fhn_stability", "hh_conduction", "calcium_rate_coding", "huxley_force_velocity", "cantilever",
         "pressurized_cylinder", "activation_sequence",
         "fhn_3d", "rve_fe2_bar")


def load_example(name):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def run_small(tmp_path_factory):
    """Run each example once at --small size; returns name -> (result dict, output folder)."""
    cache = {}

    def run(name):
        if name not in cache:
            out = tmp_path_factory.mktemp(name) / "out"  # not yet existing: the example creates it
            result = load_example(name).main(["--small", "--out", str(out)])
            cache[name] = (result, out)
        return cache[name]

    return run


def read_json(out, name):
    with open(out / f"{name}.json") as fh:
        return json.load(fh)


# ------------------------------------------------------------------ every example


@pytest.mark.parametrize("name", NAMES)
def test_example_writes_png_and_json_that_match_its_numbers(run_small, name):
    result, out = run_small(name)
    png = out / f"{name}.png"
    assert png.stat().st_size > 1000
    with open(png, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    doc = read_json(out, name)
    assert doc["spec"].startswith("SPEC.md §") and doc["small"] is True
    for key, value in result.items():
        if key != "seconds" and isinstance(value, float):
            assert doc[key] == pytest.approx(value, rel=1e-12, nan_ok=True), key


@pytest.mark.parametrize("name", NAMES)
def test_example_opens_with_its_command_lines_and_numbered_steps(name):
    mod = load_example(name)
    doc = mod.__doc__
    lines = [line.strip() for line in doc.splitlines()]
    assert any(line.startswith(f"python examples/{name}.py") and "--small" not in line for line in lines)
    assert any(line.startswith(f"python examples/{name}.py --small --out /tmp/x") for line in lines)
    src = (EXAMPLES / f"{name}.py").read_text()
    assert "# 1." in src and "# 2." in src and "# 3." in src
    readme = (EXAMPLES / "README.md").read_text()
    assert f"{name}.py" in readme


@pytest.mark.parametrize("name", NAMES)
def test_example_runs_as_a_script(name, capsys, monkeypatch):
    # The `if __name__ == "__main__"` path with the command-line parser (--help: no computation).
    import runpy

    monkeypatch.setattr(sys, "argv", [str(EXAMPLES / f"{name}.py"), "--help"])
    with pytest.raises(SystemExit) as exc:
        runpy.run_path(str(EXAMPLES / f"{name}.py"), run_name="__main__")
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--small" in out and "--out" in out


# ------------------------------------------------------------------ fhn_stability (SPEC §1.3 (a))


def test_fhn_stability_example_FHN_B_bounds(run_small):
    r, _ = run_small("fhn_stability")
    assert r["naive_bound"] == pytest.approx(0.005, rel=1e-14)
    assert r["refined_bound"] == pytest.approx(2.0 / 403.0, rel=1e-14)
    assert r["max_abs_fprime"] == pytest.approx(3.0, rel=1e-14)
    assert r["dt_below"] < r["refined_bound"] < r["dt_above"] < r["naive_bound"]


def test_fhn_stability_example_FHN_E2_sawtooth_above_the_refined_bound(run_small):
    r, _ = run_small("fhn_stability")
    assert (r["steps_below"], r["steps_above"]) == (2016, 2012)  # floor(10/dt)
    assert r["sawtooth_below"] < 0.01      # SPEC: 5.19e-3
    assert r["sawtooth_above"] > 0.1       # SPEC: 0.534
    assert r["sawtooth_below"] == pytest.approx(5.19e-3, rel=0.02)
    assert r["sawtooth_above"] == pytest.approx(0.534, rel=0.02)
    assert r["diverged_above"] is False    # the cubic saturates it


def test_fhn_stability_example_FHN_E3_and_E1(run_small):
    r, _ = run_small("fhn_stability")
    assert r["t_abs_v_above_5"] < 0.5      # SPEC: |V| > 5 at t ~ 0.10
    assert r["front_speed_ftcs"] == pytest.approx(0.9615, abs=0.005)
    assert r["front_speed_analytic"] == pytest.approx(0.96304, abs=1e-5)


def test_fhn_stability_example_FHN_EIG(run_small):
    r, _ = run_small("fhn_stability")
    expected = {0.005: 1.0022, 0.02: 1.0088, 0.05: 1.0221, 0.1: 1.0441, 0.25: 1.1104, 0.5: 1.2207, 1.0: 1.4415}
    eig = r["btcs_min_eigenvalue"]
    assert len(eig) >= 3
    for dt, lam in eig.items():
        assert lam == pytest.approx(expected[float(dt)], abs=1e-4), dt


# ------------------------------------------------------------------ hh_conduction (SPEC §1.2)


def test_hh_conduction_example_HH_1_a(run_small):
    r, _ = run_small("hh_conduction")
    assert r["peak_V"] == pytest.approx(102.9, abs=1.0)
    assert r["arrival_x"] == [0.0, 0.5, 1.0, 2.0]
    np.testing.assert_allclose(r["arrival_times"], [0.763, 2.916, 5.248, 9.913], rtol=0.03)
    assert r["speed"] == pytest.approx(0.2144, abs=0.005)
    assert r["kappa_mS"] == pytest.approx(0.2 / (2 * 10.2), rel=1e-12)


def test_hh_conduction_example_refinement_lowers_the_speed(run_small):
    r, _ = run_small("hh_conduction")
    conv = r["convergence"]
    assert len(conv) == 2 and (conv[1]["dx"], conv[1]["dt"]) == (0.01, 0.005)
    # SPEC §1.2 (b): 0.2122 at (dx 0.01, dt 0.005); backward Euler is first order, so c falls with dt.
    assert conv[1]["speed"] == pytest.approx(0.2122, abs=0.001)
    assert conv[1]["speed"] < conv[0]["speed"]
    assert r["speed_finest"] == conv[-1]["speed"]


def test_hh_conduction_example_HH_2_literal_units_no_wave(run_small):
    r, _ = run_small("hh_conduction")
    assert r["literal_ohm_cm_peak_V"] < 5.0
    assert r["literal_ohm_cm_peak_V"] == pytest.approx(1.23, abs=0.01)


# ------------------------------------------------------------------ calcium_rate_coding (SPEC §3, §4)

CA_1A = [(0.1759, 0.1706, 0.1811, 0.756), (0.1410, 0.1255, 0.1559, 0.664), (0.1208, 0.0963, 0.1477, 0.590)]
CA_1B = [(0.1877, 0.7789), (0.1656, 0.7318), (0.1474, 0.6815)]


def test_calcium_example_CA_1a_period_table(run_small):
    r, _ = run_small("calcium_rate_coding")
    assert r["periods_s"] == [0.5, 1.5, 2.5]
    tol = 2e-3
    np.testing.assert_allclose(r["ca1a_mean_ca"], [row[0] for row in CA_1A], atol=tol)
    np.testing.assert_allclose(r["ca1a_min_ca"], [row[1] for row in CA_1A], atol=tol)
    np.testing.assert_allclose(r["ca1a_max_ca"], [row[2] for row in CA_1A], atol=tol)
    np.testing.assert_allclose(r["ca1a_mean_alpha"], [row[3] for row in CA_1A], atol=tol)
    assert np.all(np.diff(r["ca1a_mean_ca"]) < 0)  # higher frequency, higher [Ca]


def test_calcium_example_CA_1b_converged_table(run_small):
    r, _ = run_small("calcium_rate_coding")
    np.testing.assert_allclose(r["ca1b_mean_ca"], [row[0] for row in CA_1B], atol=1e-3)
    np.testing.assert_allclose(r["ca1b_mean_alpha"], [row[1] for row in CA_1B], atol=2e-3)


def test_calcium_example_CA_P_and_CA_B(run_small):
    r, _ = run_small("calcium_rate_coding")
    t_star, peak = r["pulse_peak"]
    assert t_star == pytest.approx(2.0118e-3, abs=1e-6)
    assert peak == pytest.approx(133.748, abs=1e-3)
    assert r["stability_bound_s"] == pytest.approx(0.01493, abs=1e-4)


def test_calcium_example_CA_2_pipeline_intervals(run_small):
    r, _ = run_small("calcium_rate_coding")
    assert r["intervals_ms"] == [5.0, 10.0, 15.0]
    mean = r["pipeline_mean_alpha"]
    assert mean[0] > mean[1] > mean[2]  # CA-2 asserts the ordering
    # The §3.4 table itself (4 and 3 printed digits).
    np.testing.assert_allclose(r["pipeline_alpha_40ms"], [0.7996, 0.7923, 0.7791], atol=1e-4)
    np.testing.assert_allclose(mean, [0.722, 0.694, 0.671], atol=1e-3)
    np.testing.assert_allclose(r["pipeline_max_alpha"], [0.7996, 0.7931, 0.7819], atol=1e-4)


def test_calcium_example_MU_1_and_rate_coding(run_small):
    from myoscale import motor_units as mu

    r, _ = run_small("calcium_rate_coding")
    assert r["mu_fibres_largest"] == pytest.approx(1000.0, rel=1e-6)
    assert r["mu_fibres_total"] == pytest.approx(26090.31, rel=1e-6)
    alpha = np.array(r["rate_coding_mean_alpha"])
    assert alpha.size >= 3 and np.all(np.diff(alpha) > 0)  # activation rises with drive
    assert 0.0 <= alpha[0] and alpha[-1] <= 1.0
    rows = r["rate_coding"]
    n_units = r["size"]["n_units"]
    for row in rows:
        assert row["active_units"] == mu.active_units(row["drive_mid"], n_units)
    assert np.all(np.diff(r["rate_coding_active_units"]) >= 0)
    rates = [row["mean_rate_active_hz"] for row in rows]
    assert all(8.0 <= x <= 35.0 for x in rates) and rates[-1] > rates[0]  # MFR 8 Hz .. PFR1 35 Hz
    assert r["n_spikes"] > 0


# ------------------------------------------------------------------ huxley_force_velocity (SPEC §5)


def test_huxley_example_bounds(run_small):
    r, _ = run_small("huxley_force_velocity")
    assert r["ftfs_bound"] == pytest.approx(2.0 / (2 * 10 / 0.02 + 85), rel=1e-12)
    assert r["ftfs_bound"] == pytest.approx(1.843e-3, abs=1e-6)
    assert r["cfl_reference"] == pytest.approx(0.002, rel=1e-12)
    assert r["characteristic_bound"] == pytest.approx(2.0 / 85.0, rel=1e-12)


def test_huxley_example_HX_A_analytic(run_small):
    r, _ = run_small("huxley_force_velocity")
    assert r["q1_analytic"] == pytest.approx(0.270882, abs=1e-5)
    assert r["q0_analytic"] == pytest.approx(0.764503, abs=1e-5)
    assert r["n_s_at_0"] == pytest.approx(0.829429, abs=1e-5)
    assert r["v_max"] == pytest.approx(44.340, abs=5e-4)  # printed to 3 decimals
    assert r["q1_isometric"] == pytest.approx(0.457717, abs=1e-5)
    np.testing.assert_allclose(r["force_velocity_ratio"],
                               [0.95744, 0.91433, 0.78359, 0.59181, 0.33675, 0.17229, 0.04735], atol=1e-5)


def test_huxley_example_HX_FTFS_and_HX_CL(run_small):
    r, _ = run_small("huxley_force_velocity")
    assert r["ftfs_q1"] == pytest.approx(0.27860, abs=1e-4)
    assert r["ftfs_max_error"] == pytest.approx(0.079, abs=1e-3)
    assert r["characteristic_max_error"] < 0.05
    assert r["characteristic_max_error"] == pytest.approx(0.032, abs=1e-3)
    assert abs(r["characteristic_q1"] - r["q1_analytic"]) < abs(r["ftfs_q1"] - r["q1_analytic"])


def test_huxley_example_hill_fit(run_small):
    r, _ = run_small("huxley_force_velocity")
    assert r["hill_a_h"] == pytest.approx(0.743, abs=2e-3)
    assert r["hill_max_residual"] == pytest.approx(0.016, abs=1e-3)
    assert r["hill_a_h_seven_points"] == pytest.approx(0.765, abs=1e-3)
    assert "stability" not in r  # the small run skips the stability demonstrations
    assert math.isfinite(r["seconds"])


# ------------------------------------------------------------------ cantilever (SPEC §8 NL-3)

NL3_K = (0.5, 1.0)                      # the table entries the --small run reaches
NL3_U = (0.03397, 0.10805)              # SPEC.md §8 NL-3 u/L
NL3_V = (0.23595, 0.41180)              # SPEC.md §8 NL-3 v/L


def test_cantilever_example_NL_3_subcell_scni_within_spec_at_small_load(run_small):
    r, _ = run_small("cantilever")
    assert r["n_nodes"] == 161 * 2 * 9 and r["subcells"] == [1, 1, 2]
    assert r["volumetric"] is False  # K/mu = 0.67: "auto" keeps plain sub-cells (issue 16)
    # --small: the first 6 of the 24-step schedule to k = 4, so k = 1/6, ..., 1
    assert r["load_steps"] == 6 and r["k_max"] == pytest.approx(1.0, rel=1e-14)
    np.testing.assert_allclose(r["k"], np.arange(1, 7) / 6.0, rtol=1e-12)
    assert [row["k"] for row in r["table"]] == list(NL3_K)
    for row, u_ref, v_ref in zip(r["table"], NL3_U, NL3_V):
        assert row["u_over_L"] == pytest.approx(u_ref, rel=0.02), row
        assert row["v_over_L"] == pytest.approx(v_ref, rel=0.02), row
    assert r["u_over_L_k1"] == r["table"][1]["u_over_L"] and r["v_over_L_k0_5"] == r["table"][0]["v_over_L"]
    assert r["within_spec"] is True and max(r["max_error_u_pct"], r["max_error_v_pct"]) <= 2.0
    assert r["cutbacks"] == 0
    assert np.all(np.diff(r["v_over_L"]) > 0) and np.all(np.diff(r["u_over_L"]) > 0)


# ------------------------------------------------------------------ pressurized_cylinder (follower pressure)


def test_pressurized_cylinder_example_matches_incompressible_analytic(run_small):
    from scipy.optimize import brentq

    r, _ = run_small("pressurized_cylinder")
    assert r["bulk_over_shear"] >= 1e3  # issue 5: K >= 1e3 mu
    assert (r["n_r"], r["n_theta"], r["n_nodes"]) == (8, 13, 8 * 13 * 2)
    # the analytic inner radius, recomputed here from the incompressible plane-strain neo-Hookean tube
    A, B, mu, p = 1.0, 2.0, r["shear_modulus"], r["p_final"]

    def pressure(a):
        c = a * a - A * A
        b = np.sqrt(B * B + c)
        return mu * (np.log(B / A) - np.log(b / a) + 0.5 * c * (1.0 / a**2 - 1.0 / b**2))

    u_exact = brentq(lambda a: pressure(a) - p, A, 50.0 * A, xtol=1e-14) - A
    assert r["ur_final_analytic"] == pytest.approx(u_exact, rel=1e-10)
    assert u_exact >= 0.2 * A  # the nonlinear regime
    assert r["ur_final"] == pytest.approx(u_exact, rel=0.02)  # issue 5: within 2 %
    assert r["within_tolerance"] is True
    np.testing.assert_allclose(r["ur_follower"], r["ur_follower_analytic"], rtol=0.02)
    # dead load on the reference wall: the true pressure p A / a is smaller, so the tube inflates less
    u_dead = brentq(lambda a: pressure(a) - p * A / a, A, 50.0 * A, xtol=1e-14) - A
    assert r["ur_dead_final_analytic"] == pytest.approx(u_dead, rel=1e-10)
    assert r["ur_dead_final"] == pytest.approx(u_dead, rel=0.02)
    assert r["ur_dead_final"] < 0.9 * r["ur_final"]
    assert "umfpack" in r["follower_linear_backend"]


def test_activation_sequence_example_force_follows_the_twitch_and_resumes_bit_for_bit(run_small):
    """Issue 12: a sequence from warm starts equals rebuilt models solved from zero, takes fewer
    Newton iterations, and a run resumed from its written checkpoint equals the uninterrupted one."""
    r, out = run_small("activation_sequence")
    assert r["n_nodes"] == 4 * 4 * 6 and r["output_times"] == 12
    assert r["peak_time"] == r["peak_alpha_time"] == pytest.approx(15.0)
    assert r["peak_force"] > 0 and abs(r["force_final"]) <= 1e-6 * r["peak_force"]  # alpha(T) ~ 0
    assert r["force_relative_difference"] <= 1e-6  # both converged to the Newton tolerance
    assert r["sequence_iterations_mean"] < r["rebuilt_iterations_mean"]
    assert r["resumed_identical"] is True
    assert (out / "checkpoint.npz").stat().st_size > 0


# ------------------------------------------------------------------ fhn_3d (SPEC §1.5, 3D-1)


def test_fhn_3d_example_3D_1_speeds_ratio_and_train(run_small):
    r, _ = run_small("fhn_3d")
    assert r["dt"] == 0.003 and r["dt_bound"] > 0.003
    assert r["c_par"] == pytest.approx(8.15, rel=0.10)
    assert r["c_perp"] == pytest.approx(2.48, rel=0.15)
    assert 2.8 <= r["ratio"] <= 3.7
    assert r["imex_max_rel_arrival_error"] < 0.01
    assert r["fires"] == {"15.0": 3}


# ------------------------------------------------------------------ rve_fe2_bar (SPEC §10, issue #20)


def test_rve_fe2_bar_example_two_scales_with_the_exact_homogenized_tangent(run_small):
    """Equal stress in the series elements, total stretch met, softer (thin-walled) elements
    stretched most, and quadratic macroscopic Newton convergence from the exact A^h."""
    res, _ = run_small("rve_fe2_bar")
    lam = np.array(res["element_stretch"])
    assert np.all(np.diff(lam) < 0) and abs(lam.mean() - 1.08) <= 1e-12
    r = res["residuals"]
    assert r[-1] <= 1e-9 and res["newton_iterations"] <= 5
    assert r[-1] <= 10.0 * r[-2] ** 2  # quadratic
    assert res["rve_evaluations"] == 3 * (res["newton_iterations"] + 1)

