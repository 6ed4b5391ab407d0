"""The command line: one-line errors on stderr, exit status 2 for usage errors (a bad --out is
refused before the solve), 1 when the model or a write fails, 130 on Ctrl-C; never a traceback
for an expected error."""
import os
import subprocess
import sys

import pytest

import myoscale
from myoscale import cli, coupling, demo
from myoscale.output import MANIFEST, ResultsFolder

#: the demo's config on a tiny muscle for 3 ms (the CLI's behaviour, not the physics, is tested here)
TINY = (demo.DEMO_CONFIG.replace("intervals = [5.0, 10.0, 15.0]", "intervals = [10.0]\nstop = 3.0\nt_end = 3.0")
        .replace("shape = [4, 15, 4]", "shape = [3, 5, 3]").replace("junction_y = 6.0", "junction_y = 1.0")
        .replace("point = [0.3, 3.0, 0.3]", "point = [0.3, 0.5, 0.3]") + "\n[recording]\nvtk = false\n")


@pytest.fixture(autouse=True)
def tiny_demo(monkeypatch):
    monkeypatch.setattr(demo, "DEMO_CONFIG", TINY)


@pytest.fixture
def no_solve(monkeypatch):
    """Replace the demo's excitation by a recorder: a usage error must be found before it runs."""
    calls = []
    monkeypatch.setattr(coupling, "excite", lambda *a, **k: calls.append(1) or pytest.fail("solved"))
    return calls


def run(argv, capsys):
    status = cli.main(argv)
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line_error(err, *fragments):
    assert err.startswith("myoscale: error: ") and err.endswith("\n") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for f in fragments:
        assert f in err, err


def _read_only_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    for cand in (str(ro), "/sys"):
        try:
            with open(os.path.join(cand, ".myoscale-write-test"), "w"):
                pass
            os.remove(os.path.join(cand, ".myoscale-write-test"))
        except OSError:
            return cand
    return None


def test_bad_output_locations_exit_2_with_one_line_before_the_solve(tmp_path, capsys, no_solve):
    (tmp_path / "file").write_text("keep me")
    (tmp_path / "taken" / "rate_coding.png").mkdir(parents=True)
    cases = [(tmp_path / "file", "exists and is not a folder"),
             (tmp_path / "file" / "sub", "is a file, not a folder"),
             (tmp_path / "taken", "rate_coding.png': a folder of that name exists")]
    ro = _read_only_folder(tmp_path)
    if ro is not None:  # root can write into chmod-555 folders; /sys refuses even root
        cases += [(ro, "writ"), (os.path.join(ro, "new-sub"), "writ")]
    try:
        for path, fragment in cases:
            status, out, err = run(["demo", "--out", str(path)], capsys)
            assert status == 2, (path, err)
            assert_one_line_error(err, str(path), fragment)
    finally:
        os.chmod(tmp_path / "ro", 0o755)
    assert no_solve == [] and (tmp_path / "file").read_text() == "keep me"


def test_missing_parents_are_created_and_the_run_completes(tmp_path, capsys):
    out = tmp_path / "a" / "b" / "c"
    status, stdout, err = run(["demo", "--out", str(out)], capsys)
    assert status == 0
    names = set(os.listdir(out))
    assert {"rate_coding.png", "force.json", "force.csv", "config.toml", MANIFEST} <= names
    assert "checkpoints" not in names and "T_int = 10 ms: max F" in stdout


def test_a_model_failure_exits_1_with_the_error_type(tmp_path, capsys, monkeypatch):
    def diverge(*args, **kwargs):
        raise myoscale.SolverError("the corrector did not converge in 50 iterations at step 7")

    monkeypatch.setattr(coupling, "excite", diverge)
    status, _, err = run(["demo", "--out", str(tmp_path / "o")], capsys)
    assert status == 1
    assert_one_line_error(err, "SolverError: the corrector did not converge")
    assert not (tmp_path / "o" / MANIFEST).exists()


def test_a_write_failure_after_the_checks_exits_1(tmp_path, capsys, monkeypatch):
    def disk_full(self, name, fig, **kwargs):
        raise OSError(28, "No space left on device", os.path.join(self.path, name))

    monkeypatch.setattr(ResultsFolder, "write_figure", disk_full)
    status, _, err = run(["demo", "--out", str(tmp_path / "o")], capsys)
    assert status == 1
    assert_one_line_error(err, "No space left on device", "rate_coding.png")
    assert not (tmp_path / "o" / MANIFEST).exists()  # the CSV and JSON are there, whole; no manifest


def test_ctrl_c_exits_130_with_one_line(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(coupling, "excite", interrupted)
    status, _, err = run(["demo", "--out", str(tmp_path / "o")], capsys)
    assert status == 130 and err == "myoscale: interrupted\n"


def test_unknown_arguments_exit_2_with_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["demo", "--bogus"])
    assert exc.value.code == 2
    assert_one_line_error(capsys.readouterr().err, "unrecognized arguments: --bogus")
    with pytest.raises(SystemExit) as exc:
        cli.main(["demo", "--out"])
    assert exc.value.code == 2
    assert_one_line_error(capsys.readouterr().err, "--out", "expected one argument")


def test_version_and_help(capsys):
    assert run(["--version"], capsys)[1].strip() == myoscale.__version__
    status, out, _ = run([], capsys)
    assert status == 0 and "demo" in out


def test_the_real_process_prints_no_traceback_for_a_file_in_the_way(tmp_path):
    (tmp_path / "file").write_text("x")
    proc = subprocess.run([sys.executable, "-m", "myoscale.cli", "demo", "--out", str(tmp_path / "file" / "sub")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == ""
    assert_one_line_error(proc.stderr, "is a file, not a folder")


def test_parameters_lists_the_models_and_prints_one_table(capsys):
    code, out, err = run(["parameters"], capsys)
    assert code == 0 and not err
    for model in ("fhn", "hh", "calcium", "huxley", "blemker_muscle", "neo_hookean"):
        assert model in out
    code, out, _ = run(["parameters", "calcium"], capsys)
    assert code == 0 and "tau1" in out and "set rat" in out


def test_parameters_writes_a_file_that_parameters_reads_back(capsys):
    code, out, _ = run(["parameters", "fhn", "--set", "S3", "--format", "toml"], capsys)
    assert code == 0
    assert myoscale.Parameters.from_toml(out) == myoscale.Parameters("fhn", set="S3")
    code, out, _ = run(["parameters", "hh", "--format", "json"], capsys)
    assert code == 0 and myoscale.Parameters.from_json(out) == myoscale.Parameters("hh")


def test_parameters_of_an_unknown_model_or_set_exit_2_with_one_line(capsys):
    code, _, err = run(["parameters", "nope"], capsys)
    assert code == 2
    assert_one_line_error(err, "unknown model 'nope'")
    code, _, err = run(["parameters", "fhn", "--set", "S9"], capsys)
    assert code == 2
    assert_one_line_error(err, "S9")
