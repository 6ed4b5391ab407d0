"""myoscale.output: results folders written file by file atomically, the manifest last.

Unit tests of ResultsFolder and check_output_folder, then `myoscale demo` (on a tiny muscle) killed (SIGKILL at
random moments and at chosen points inside the writer, SIGINT) with the folder invariant
checked each time: no truncated file under a final name, no manifest next to missing or
different files.
"""
import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import myoscale
from myoscale import demo, output
from myoscale.output import MANIFEST, OutputLocationError, ResultsFolder, check_output_folder, verify_folder


def part_files(folder):
    return sorted(n for n in os.listdir(folder) if n.endswith(".part"))


def read_manifest(folder):
    with open(os.path.join(folder, MANIFEST)) as fh:
        return json.load(fh)


# ------------------------------------------------------------------ the writer


def test_every_kind_of_file_is_written_and_listed_in_the_manifest(tmp_path):
    from myoscale.plots import new_figure

    out = tmp_path / "a" / "b"  # missing parents are created (mkdir -p)
    fig = new_figure(figsize=(2, 2))
    fig.subplots().plot([0, 1], [1, 0])
    with ResultsFolder(out, ["t.txt", "d.json", "x.csv", "b.bin", "f.png"], command="unit test") as rf:
        rf.write_text("t.txt", "héllo\n")
        rf.write_json("d.json", {"a": [1, 2], "s": "§1.3"})
        rf.write_csv("x.csv", ["t", "v"], np.array([[0.0, 1.5], [0.25, -2e-12]]))
        rf.write_bytes("b.bin", b"\x00\x01\x02")
        rf.write_figure("f.png", fig, dpi=50)
        assert not (out / MANIFEST).exists()  # not before the end
    assert (out / "t.txt").read_text(encoding="utf-8") == "héllo\n"
    assert json.loads((out / "d.json").read_text(encoding="utf-8")) == {"a": [1, 2], "s": "§1.3"}
    assert (out / "x.csv").read_text() == "t,v\n0,1.5\n0.25,-2e-12\n"
    assert (out / "b.bin").read_bytes() == b"\x00\x01\x02"
    assert (out / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = read_manifest(out)
    assert doc["status"] == "complete" and doc["command"] == "unit test"
    assert doc["myoscale_version"] == myoscale.__version__ and doc["format"] == output.MANIFEST_FORMAT
    assert [f["name"] for f in doc["files"]] == sorted(["t.txt", "d.json", "x.csv", "b.bin", "f.png"])
    for rec in doc["files"]:
        data = (out / rec["name"]).read_bytes()
        assert rec["bytes"] == len(data) and rec["sha256"] == hashlib.sha256(data).hexdigest()
    assert verify_folder(out) == [] and part_files(out) == []


def test_files_get_the_umask_mode_not_mkstemps_0600(tmp_path):
    old = os.umask(0o022)
    try:
        with ResultsFolder(tmp_path) as rf:
            rf.write_text("a.txt", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / MANIFEST).stat().st_mode & 0o777 == 0o644


@pytest.mark.parametrize("exc", [RuntimeError("disk on fire"), KeyboardInterrupt()])
def test_a_failing_writer_leaves_the_old_file_no_temporary_and_no_manifest(tmp_path, exc):
    (tmp_path / "r.csv").write_text("old complete content\n")

    def half_then_fail(tmp):
        with open(tmp, "w") as fh:
            fh.write("t,v\n")  # header only ...
        raise exc  # ... then the failure

    with pytest.raises(type(exc)):
        with ResultsFolder(tmp_path, ["r.csv"]) as rf:
            rf.write_text("first.txt", "whole\n")
            rf.write_with("r.csv", half_then_fail)
    assert (tmp_path / "r.csv").read_text() == "old complete content\n"  # untouched
    assert (tmp_path / "first.txt").read_text() == "whole\n"
    assert part_files(tmp_path) == [] and not (tmp_path / MANIFEST).exists()
    assert verify_folder(tmp_path) == [f"no {MANIFEST}: the folder is incomplete"]


def test_the_manifest_is_the_last_file_moved_into_place(tmp_path, monkeypatch):
    moved = []
    real = os.replace
    monkeypatch.setattr(output.os, "replace", lambda src, dst: (moved.append(os.path.basename(dst)), real(src, dst)))
    with ResultsFolder(tmp_path) as rf:
        rf.write_text("a.txt", "a")
        rf.write_json("b.json", [1])
    assert moved == ["a.txt", "b.json", MANIFEST]


def test_reopening_removes_the_stale_manifest_before_the_first_write(tmp_path):
    with ResultsFolder(tmp_path) as rf:
        rf.write_text("a.txt", "run 1")
    assert (tmp_path / MANIFEST).exists()
    (tmp_path / ".a.txt.abcd1234.part").write_text("left by a killed run")
    rf = ResultsFolder(tmp_path)  # a second run starts ...
    assert not (tmp_path / MANIFEST).exists()  # ... the old manifest no longer vouches for the folder
    assert part_files(tmp_path) == []  # and leftovers of killed runs are swept
    rf.write_text("a.txt", "run 2")
    assert verify_folder(tmp_path) == [f"no {MANIFEST}: the folder is incomplete"]
    rf.close()
    assert verify_folder(tmp_path) == [] and [f["name"] for f in read_manifest(tmp_path)["files"]] == ["a.txt"]
    with pytest.raises(myoscale.InputError, match="closed"):
        rf.write_text("late.txt", "x")


def test_verify_folder_notices_a_changed_or_missing_file(tmp_path):
    with ResultsFolder(tmp_path) as rf:
        rf.write_text("a.txt", "aaa")
        rf.write_text("b.txt", "bbb")
    (tmp_path / "a.txt").write_text("aab")
    (tmp_path / "b.txt").unlink()
    assert verify_folder(tmp_path) == ["a.txt: size or checksum differs from the manifest", "b.txt: missing"]


@pytest.mark.parametrize("name", ["sub/a.txt", "", ".hidden", "..", MANIFEST])
def test_bad_file_names_are_refused(tmp_path, name):
    rf = ResultsFolder(tmp_path)
    with pytest.raises(myoscale.InputError):
        rf.write_text(name, "x")
    assert part_files(tmp_path) == []


def test_csv_table_must_match_the_header(tmp_path):
    rf = ResultsFolder(tmp_path)
    with pytest.raises(myoscale.InputError, match=r"shape \(2, 3\) does not match 2 header columns"):
        rf.write_csv("x.csv", ["a", "b"], np.zeros((2, 3)))
    assert not (tmp_path / "x.csv").exists()


# ------------------------------------------------------------------ the location check


def test_location_problems_are_reported_before_anything_is_created(tmp_path):
    (tmp_path / "file").write_text("x")
    (tmp_path / "res" / "out.png").mkdir(parents=True)
    (tmp_path / "res2" / MANIFEST).mkdir(parents=True)
    cases = {
        tmp_path / "file": "exists and is not a folder",
        tmp_path / "file" / "sub": "is a file, not a folder",
        tmp_path / "res": "a folder of that name exists",
        tmp_path / "res2": "a folder of that name exists",
    }
    for path, message in cases.items():
        with pytest.raises(OutputLocationError, match=message):
            check_output_folder(path, ["out.png"])
    with pytest.raises(OutputLocationError, match="non-empty path"):
        check_output_folder("", [])
    assert isinstance(OutputLocationError("x"), ValueError)  # an InputError
    assert check_output_folder(tmp_path / "new" / "deep", ["a"]) == str(tmp_path / "new" / "deep")
    assert not (tmp_path / "new").exists()  # checked, not created
    assert sorted(os.listdir(tmp_path)) == ["file", "res", "res2"]  # the probe file is gone


def test_an_unwritable_folder_is_refused_by_os_access(tmp_path, monkeypatch):
    monkeypatch.setattr(output.os, "access", lambda path, mode: False)
    with pytest.raises(OutputLocationError, match="is not writable"):
        check_output_folder(tmp_path, [])
    with pytest.raises(OutputLocationError, match="cannot create output folder .* is not writable"):
        check_output_folder(tmp_path / "sub", [])


def test_a_folder_that_refuses_files_is_refused_even_if_os_access_says_yes(tmp_path, monkeypatch):
    # (a really read-only folder: tests/python/test_cli.py)
    def no_files(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(output.tempfile, "mkstemp", no_files)
    with pytest.raises(OutputLocationError, match="cannot write into output folder .*Permission denied"):
        check_output_folder(tmp_path, [])


def test_numerics_modules_do_not_import_matplotlib():
    code = ("import pkgutil, importlib, sys, myoscale\n"
            "for m in pkgutil.walk_packages(myoscale.__path__, 'myoscale.'):\n"
            "    if not m.name.startswith('myoscale.plots'):\n"
            "        importlib.import_module(m.name)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib'))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


# ------------------------------------------------------------------ `myoscale demo`, interrupted

#: the demo's code path on a tiny muscle (3 x 5 x 3 nodes, 6 ms, two intervals): the files and
#: their write order are the real demo's, the run takes seconds
TINY = (demo.DEMO_CONFIG
        .replace("intervals = [5.0, 10.0, 15.0]", "intervals = [3.0, 6.0]\nstop = 6.0\nt_end = 6.0")
        .replace("shape = [4, 15, 4]", "shape = [3, 5, 3]").replace("junction_y = 6.0", "junction_y = 1.0")
        .replace("point = [0.3, 3.0, 0.3]", "point = [0.3, 0.5, 0.3]") + "\n[recording]\nvtk_every = 10\n")
SETUP = f"import sys, myoscale.demo as d; d.DEMO_CONFIG = {TINY!r}; from myoscale.cli import main\n"


def demo_cmd(out):
    return [sys.executable, "-c", SETUP + "sys.exit(main())", "demo", "--out", out]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One complete run: each file's content (bytes; arrays for .npz, whose zip headers carry the
    time; keys for timing.json, which holds seconds) and the run's wall time."""
    out = str(tmp_path_factory.mktemp("ref") / "out")
    t0 = time.perf_counter()
    subprocess.run(demo_cmd(out), check=True, capture_output=True)
    wall = time.perf_counter() - t0
    assert verify_folder(out) == []
    files = {f["name"]: _content(os.path.join(out, f["name"])) for f in read_manifest(out)["files"]}
    assert {"config.toml", "force.csv", "force.json", "rate_coding.png", "excitation_T3.npz"} <= set(files)
    return files, wall


def _content(path):
    if path.endswith(".npz"):
        with np.load(path) as f:
            return {k: np.array(f[k]).tobytes() for k in f.files}
    with open(path, "rb") as fh:
        data = fh.read()
    return sorted(json.loads(data)) if os.path.basename(path) == "timing.json" else data


def assert_folder_invariant(out, reference_files):
    """Every file under a final name is complete; a manifest means all files are there, as listed."""
    if not os.path.isdir(out):
        return
    for name in os.listdir(out):
        if name in reference_files:
            assert _content(os.path.join(out, name)) == reference_files[name], f"{name} is truncated or differs"
        else:
            assert name in (MANIFEST, "checkpoints") or name.endswith(".part"), name
    if os.path.exists(os.path.join(out, MANIFEST)):
        assert verify_folder(out) == []
        assert sorted(f["name"] for f in read_manifest(out)["files"]) == sorted(reference_files)


# where the demo is killed: (hook, file name) -- inside a write, just before or just after a rename
HOOKS = {
    "half-written temporary of the JSON": ("write", "force.json"),
    "just before the PNG's rename": ("before", "rate_coding.png"),
    "just after the JSON's rename": ("after", "force.json"),
    "just before the manifest's rename": ("before", MANIFEST),
}
HOOK_CODE = SETUP + r"""
import os, signal
from myoscale import output
hook, target = sys.argv.pop(1), sys.argv.pop(1)
die = lambda: os.kill(os.getpid(), signal.SIGKILL)
real_replace = os.replace
def replace(src, dst):
    if hook == "before" and os.path.basename(dst) == target:
        die()
    real_replace(src, dst)
    if hook == "after" and os.path.basename(dst) == target:
        die()
output.os.replace = replace
real_with = output.ResultsFolder.write_with
def write_with(self, name, writer):
    if hook == "write" and name == target:
        def half(tmp):
            writer(tmp)
            os.truncate(tmp, os.path.getsize(tmp) // 2)
            die()
        return real_with(self, name, half)
    return real_with(self, name, writer)
output.ResultsFolder.write_with = write_with
sys.exit(main())
"""


@pytest.mark.parametrize("moment", list(HOOKS))
def test_demo_killed_inside_the_writer_leaves_a_consistent_folder(tmp_path, reference, moment):
    out = str(tmp_path / "out")
    hook, target = HOOKS[moment]
    proc = subprocess.run([sys.executable, "-c", HOOK_CODE, hook, target, "demo", "--out", out],
                          capture_output=True, text=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert not os.path.exists(os.path.join(out, MANIFEST))
    assert_folder_invariant(out, reference[0])
    assert os.path.exists(os.path.join(out, target)) == (hook == "after")
    assert os.path.exists(os.path.join(out, "config.toml"))  # written first


def test_demo_sigkilled_at_random_moments_leaves_a_consistent_folder(tmp_path, reference):
    files, wall = reference
    rnd = random.Random(20261217)
    out = str(tmp_path / "out")  # the same folder each time: later runs meet earlier leftovers
    for k in range(4):
        proc = subprocess.Popen(demo_cmd(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rnd.uniform(0.3, 1.1) * wall)
        proc.send_signal(signal.SIGKILL)
        assert proc.wait() in (0, -signal.SIGKILL)
        assert_folder_invariant(out, files)


def test_demo_interrupted_with_sigint_exits_130_with_one_line_and_no_manifest(tmp_path, reference):
    files, wall = reference
    out = str(tmp_path / "out")
    for delay in (0.05, 0.5):
        proc = subprocess.Popen(demo_cmd(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert proc.stdout.readline().startswith("myoscale demo: the coupled pipeline")  # imports done
        time.sleep(delay * wall)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        if proc.returncode == 0 or (proc.returncode == -signal.SIGINT and verify_folder(out) == []):
            # it finished first (a SIGINT during interpreter shutdown, after main returned, ends the
            # process by the signal itself): then the folder is complete
            assert verify_folder(out) == []
            continue
        assert proc.returncode == 130 and err == "myoscale: interrupted\n", err
        assert part_files(out) == []  # the interrupted write cleaned up after itself
        assert_folder_invariant(out, files)  # (a manifest only if the interrupt came after it)
