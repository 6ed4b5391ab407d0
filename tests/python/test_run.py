"""`myoscale run CONFIG.toml`: the example, the voxel_mechanics outputs, --resume, a killed or failed
run leaving no folder that looks complete, and the phantom/image paths against the H13a/H13b contracts."""
import json
import os
import pathlib
import signal
import subprocess
import sys
import time
import types

import meshio
import numpy as np
import pytest

import myoscale
from myoscale import cli
from myoscale.config import load_config
from myoscale.output import MANIFEST, verify_folder

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "voxel_mechanics.toml"


def _config(tmp_path, text: str, name: str = "c.toml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _example(**replace) -> str:
    text = EXAMPLE.read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    return text


def _blemker_fibre_stress(alpha: float, stretch: float = 1.0) -> float:
    """SPEC.md §6.3(d): sigma_fibre = sigma_max (alpha f_active + f_passive)(lambda*) lambda*, lambda* = lambda/1.4
    (blemker_muscle: sigma_max = 30 N/cm^2, lambda_ofl = 1.4; f_passive = 0 for lambda* <= 1)."""
    s = stretch / 1.4
    assert 0.6 < s < 1.0
    return 30.0 * alpha * (1.0 - 4.0 * (1.0 - s) ** 2) * s


def test_example_runs_and_gives_the_homogeneous_isometric_force(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["run", str(EXAMPLE), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "load step 4/4" in err and "manifest last" in err
    assert verify_folder(out) == []
    files = {f["name"] for f in json.load(open(out / MANIFEST))["files"]}
    assert files == {"config.toml", "reactions.csv", "reactions.json", "final.vtu", "summary.json"}
    # the resolved config beside the results loads to the same values as the example
    assert load_config(out / "config.toml").values == load_config(EXAMPLE).values
    # a uniformly activated box held at both ends: u = 0 up to the lateral relaxation, so the end
    # reaction is the fibre stress times the cross-section [0, 0.3] x [0, 0.3] cm (0.09 cm^2);
    # measured 0.14 % below it (clamped ends, K = 5000 compressibility)
    table = np.loadtxt(out / "reactions.csv", delimiter=",", skiprows=1)
    header = (out / "reactions.csv").read_text().splitlines()[0].split(",")
    assert header == ["step", "load", "bottom_Fx", "bottom_Fy", "bottom_Fz", "top_Fx", "top_Fy", "top_Fz"]
    np.testing.assert_allclose(table[:, 1], [0.25, 0.5, 0.75, 1.0], rtol=1e-15)
    expected = np.array([_blemker_fibre_stress(0.5 * t) for t in table[:, 1]]) * 0.09
    np.testing.assert_allclose(table[:, 7], expected, rtol=5e-3)
    np.testing.assert_allclose(table[:, 4], -table[:, 7], rtol=1e-6)  # equilibrium: equal and opposite
    m = meshio.read(out / "final.vtu")
    assert m.cells_dict["hexahedron"].shape == (128, 8)
    for name, width in (("displacement", 3), ("cauchy_stress", 9), ("fibres", 3), ("labels", 1), ("activation", 1)):
        assert m.cell_data[name][0].reshape(128, -1).shape[1] == width
    sigma_zz = m.cell_data["cauchy_stress"][0].reshape(128, 3, 3)[:, 2, 2]
    assert np.median(sigma_zz) == pytest.approx(_blemker_fibre_stress(0.5), rel=2e-2)


def test_stretch_and_series_outputs(tmp_path):
    text = _example(**{'[[boundary]]\nset = "top"\ntype = "fixed"':
                       '[[boundary]]\nset = "top"\ntype = "displacement"\ncomponents = "xyz"\n'
                       'value = [0, 0, "0.5 mm"]\nname = "pull"',
                       "alpha = 0.5": "alpha = 0.0", "series = false": "series = true"})
    out = tmp_path / "out"
    assert cli.main(["run", _config(tmp_path, text), "--out", str(out)]) == 0
    assert verify_folder(out) == []
    reactions = json.load(open(out / "reactions.json"))["reactions"]
    pull = np.array(reactions["pull"])
    assert np.all(np.diff(pull[:, 2]) > 0) and pull[-1, 2] > 0  # a passive stretch pulls back harder each step
    np.testing.assert_allclose(np.array(reactions["bottom"])[:, 2], -pull[:, 2], rtol=1e-6)
    from myoscale.vtk import read_pvd

    steps = read_pvd(out / "state.pvd")
    assert [t for t, _ in steps] == [0.25, 0.5, 0.75, 1.0]
    top = meshio.read(steps[-1][1])
    uz = top.cell_data["displacement"][0][:, 2]
    assert uz.max() == pytest.approx(0.05, rel=2e-2)  # the top nodes moved the prescribed 0.5 mm


def test_resume_skips_a_complete_run_and_refuses_another_config(tmp_path, capsys):
    out = tmp_path / "out"
    cfg = str(EXAMPLE)
    assert cli.main(["run", cfg, "--out", str(out)]) == 0
    stamp = os.stat(out / "final.vtu").st_mtime_ns
    capsys.readouterr()
    assert cli.main(["run", cfg, "--out", str(out), "--resume"]) == 0
    assert "nothing to do" in capsys.readouterr().err
    assert os.stat(out / "final.vtu").st_mtime_ns == stamp
    other = _config(tmp_path, _example(**{"load_steps = 4": "load_steps = 2"}))
    assert cli.main(["run", other, "--out", str(out), "--resume"]) == cli.EXIT_USAGE
    assert "different config" in capsys.readouterr().err
    os.remove(out / MANIFEST)  # an incomplete folder is run again
    assert cli.main(["run", cfg, "--out", str(out), "--resume"]) == 0
    assert "starting from the beginning" in capsys.readouterr().err and verify_folder(out) == []


def test_config_errors_exit_2_before_any_output(tmp_path, capsys):
    out = tmp_path / "out"
    bad = _config(tmp_path, _example(**{'spacing = ["1 mm", "1 mm", "2 mm"]': 'spacing = "1 ms"',
                                        "load_steps = 4": "load_step = 4"}))
    assert cli.main(["run", bad, "--out", str(out)]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert "2 problems" in err and "model.spacing = '1 ms'" in err and "did you mean 'load_steps'" in err
    assert "Traceback" not in err and not out.exists()
    assert cli.main(["run", str(tmp_path / "missing.toml")]) == cli.EXIT_USAGE
    assert "does not exist" in capsys.readouterr().err
    assert cli.main(["run"]) == cli.EXIT_USAGE


def test_describe_from_the_command_line(capsys):
    assert cli.main(["run", "--describe", "voxel_mechanics"]) == 0
    assert "[[boundary]]" in capsys.readouterr().out
    assert cli.main(["run", "--describe"]) == 0
    assert "voxel_mechanics" in capsys.readouterr().out


def test_newton_failure_exits_1_and_leaves_no_manifest(tmp_path, capsys):
    out = tmp_path / "out"
    text = _example(**{"load_steps = 4": "load_steps = 4\nmax_iterations = 1\nmax_cutbacks = 0"})
    assert cli.main(["run", _config(tmp_path, text), "--out", str(out)]) == cli.EXIT_FAILURE
    assert "Newton failed" in capsys.readouterr().err
    assert not (out / MANIFEST).exists() and (out / "summary.json").exists()
    assert json.load(open(out / "summary.json"))["converged"] is False


SLOW = {"shape = [4, 4, 8]": "shape = [8, 8, 16]", "load_steps = 4": "load_steps = 40"}  # ~0.4 s per step


@pytest.mark.parametrize("how", ["kill", "interrupt"])
def test_a_run_stopped_midway_leaves_no_folder_that_looks_complete(tmp_path, how):
    out = tmp_path / "out"
    # a complete earlier run in the same folder: its manifest must go before the new run writes
    assert cli.main(["run", str(EXAMPLE), "--out", str(out)]) == 0
    cfg = _config(tmp_path, _example(**SLOW))
    # the child imports the myoscale this test imported (a developer tree's python/ or the installed
    # package: the source tree has no compiled extension after `pip install`)
    pkg_parent = str(pathlib.Path(myoscale.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": pkg_parent + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-m", "myoscale.cli", "run", cfg, "--out", str(out)], env=env,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        for line in proc.stderr:
            if "load step 1/40" in line or time.monotonic() > deadline:
                break
        t0 = time.monotonic()
        proc.send_signal(signal.SIGKILL if how == "kill" else signal.SIGINT)
        rc = proc.wait(timeout=30)
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert rc == (-signal.SIGKILL if how == "kill" else cli.EXIT_INTERRUPTED)
    assert elapsed < 2.0  # Ctrl-C stops Newton between iterations (PATTERN.md: within 2 s)
    assert not (out / MANIFEST).exists()
    assert verify_folder(out) == [f"no {MANIFEST}: the folder is incomplete"]
    assert [p for p in os.listdir(out) if p.endswith(".part")] == [] or how == "kill"


# -------------------------------------------- phantom and image sources, against the ROUND2.md contracts
def _fake_voxel_packages(monkeypatch, volume_data, spacing):
    """Stand-ins for myoscale.imaging (H13a) and myoscale.model.VoxelModel (H13b) with the contracted
    signatures, for a full box of voxels (so grid nodes and box cells are the model)."""
    from myoscale.meshfree import grid_nodes

    def read_volume(path, *, spacing=None, kind="auto"):
        data = np.load(path)
        return types.SimpleNamespace(data=data, spacing=np.asarray(spacing or (0.1, 0.1, 0.2)), affine=np.eye(4),
                                     source=str(path))

    def calf_phantom(shape=(4, 4, 6), spacing=(0.1, 0.1, 0.2), seed=0):
        vol = types.SimpleNamespace(data=np.asarray(volume_data), spacing=np.asarray(spacing), affine=np.eye(4),
                                    source="phantom")
        return vol, np.tile([0.0, 0.0, 1.0], np.asarray(volume_data).shape + (1,)), {1: "muscle", 0: "background"}

    class VoxelModel:
        def __init__(self, labels, spacing, tissues, fibres=None, *, origin=(0, 0, 0), rk_parameters=None,
                     threads=None):
            labels = np.asarray(labels)
            keep = np.isin(labels, list(tissues))
            assert keep.all(), "the stand-in models full boxes only"
            self.nodeset = grid_nodes(labels.shape, spacing, origin=np.asarray(spacing) / 2)
            self.nodes = self.nodeset.nodes
            self.labels = labels.ravel()
            self.fibres = np.zeros((labels.size, 3)) if fibres is None else np.asarray(fibres).reshape(-1, 3)
            self.cells = None
            k = np.indices(labels.shape)[2].ravel()
            self.boundary_sets = {"bottom": np.flatnonzero(k == 0), "top": np.flatnonzero(k == labels.shape[2] - 1)}
            self.patterns = 27

    imaging = types.ModuleType("myoscale.imaging")
    imaging.read_volume = read_volume
    imaging.fibres_from_vectors = lambda vol, mask, frame=None: np.where(mask[..., None], vol.data, 0.0)
    imaging.phantom = types.SimpleNamespace(calf_phantom=calf_phantom)
    model = types.ModuleType("myoscale.model")
    model.VoxelModel = VoxelModel
    monkeypatch.setitem(sys.modules, "myoscale.imaging", imaging)
    monkeypatch.setitem(sys.modules, "myoscale.model", model)
    # `from .. import imaging` reads the package attribute once the real module has been imported
    monkeypatch.setattr(myoscale, "imaging", imaging, raising=False)
    monkeypatch.setattr(myoscale, "model", model, raising=False)


VOXEL = """
[study]
kind = "voxel_mechanics"
[model]
{model}
[tissues]
{tissues}
[materials]
muscle = "blemker_muscle"
[[boundary]]
set = "bottom"
type = "fixed"
[[boundary]]
set = "top"
type = "fixed"
[activation]
alpha = 0.5
[solver]
load_steps = 2
"""


def test_phantom_source_runs_through_the_voxel_model_contract(tmp_path, monkeypatch):
    _fake_voxel_packages(monkeypatch, np.ones((4, 4, 6), dtype=np.int32), (0.1, 0.1, 0.2))
    out = tmp_path / "out"
    text = VOXEL.format(model='source = "phantom"\nshape = [4, 4, 6]\nspacing = ["1 mm", "1 mm", "2 mm"]', tissues="")
    assert cli.main(["run", _config(tmp_path, text), "--out", str(out)]) == 0
    assert verify_folder(out) == []
    summary = json.load(open(out / "summary.json"))
    assert summary["n_nodes"] == 96 and summary["patterns"] == 27
    # the same isometric force as on a box: the nodes span [0.05, 0.35]^2, cells clipped to it
    fz = summary["reactions_at_final_load_N"]["top"][2]
    assert fz == pytest.approx(_blemker_fibre_stress(0.5) * 0.09, rel=5e-3)


def test_image_source_refuses_labels_without_a_tissue_and_muscle_without_fibres(tmp_path, monkeypatch, capsys):
    data = np.ones((3, 3, 4), dtype=np.int32)
    data[0, 0, 0] = 7
    np.save(tmp_path / "labels.npy", data)
    _fake_voxel_packages(monkeypatch, data, None)
    out = tmp_path / "out"
    model = 'source = "image"\nlabels = "labels.npy"'
    text = VOXEL.format(model=model, tissues='1 = "muscle"')
    assert cli.main(["run", _config(tmp_path, text), "--out", str(out)]) == cli.EXIT_USAGE
    assert "model.fibres is required: materials.muscle = 'blemker_muscle' needs a fibre" in capsys.readouterr().err
    np.save(tmp_path / "fibres.npy", np.tile([0.0, 0.0, 1.0], data.shape + (1,)))
    model += '\nfibres = "fibres.npy"'
    text = VOXEL.format(model=model, tissues='1 = "muscle"')
    assert cli.main(["run", _config(tmp_path, text), "--out", str(out)]) == cli.EXIT_USAGE
    assert "labels without a tissue: 7 (1 voxels)" in capsys.readouterr().err
    assert not (out / MANIFEST).exists()
    # no node tissue at all; a model too large for the memory budget (estimated before it is built)
    text = VOXEL.format(model=model, tissues='1 = "background"\n7 = "bone"')
    assert cli.main(["run", _config(tmp_path, text), "--out", str(out)]) == cli.EXIT_USAGE
    assert "no label of the volume is a node tissue" in capsys.readouterr().err
    text = VOXEL.format(model=model, tissues='1 = "muscle"\n7 = "muscle"')
    myoscale.set_memory_budget(1e5)
    try:
        assert cli.main(["run", _config(tmp_path, text), "--out", str(out)]) == cli.EXIT_USAGE
    finally:
        myoscale.set_memory_budget(None)
    assert "a mechanics model of 36 nodes" in capsys.readouterr().err
    # with the label named, the image model runs
    text = VOXEL.format(model=model, tissues='1 = "muscle"\n7 = "muscle"')
    assert cli.main(["run", _config(tmp_path, text), "--out", str(out)]) == 0
    summary = json.load(open(out / "summary.json"))
    assert summary["n_nodes"] == 36
    # fibres along z on all nodes: the isometric force of the section, as on the box (3 x 3 nodes
    # 0.1 cm apart, cells clipped to their hull: 0.2 x 0.2 cm)
    assert summary["reactions_at_final_load_N"]["top"][2] == pytest.approx(_blemker_fibre_stress(0.5) * 0.04,
                                                                            rel=5e-3)


def test_image_source_through_the_real_readers_and_voxel_model(tmp_path):
    """The merged myoscale.imaging and myoscale.model (no stand-ins): a full box of muscle voxels
    read from .npy gives the isometric force of a box (fibre stress times the section)."""
    data = np.ones((4, 4, 6), dtype=np.int32)
    np.save(tmp_path / "labels.npy", data)
    np.save(tmp_path / "fibres.npy", np.tile([0.0, 0.0, 1.0], data.shape + (1,)))
    model = ('source = "image"\nlabels = "labels.npy"\nimage_spacing = ["1 mm", "1 mm", "2 mm"]\n'
             'fibres = "fibres.npy"')
    out = tmp_path / "out"
    assert cli.main(["run", _config(tmp_path, VOXEL.format(model=model, tissues='1 = "muscle"')),
                     "--out", str(out)]) == 0
    assert verify_folder(out) == []
    summary = json.load(open(out / "summary.json"))
    assert summary["n_nodes"] == 96 and summary["patterns"] > 0
    fz = summary["reactions_at_final_load_N"]["top"][2]
    assert fz == pytest.approx(_blemker_fibre_stress(0.5) * 0.09, rel=5e-3)


def test_phantom_source_through_the_real_phantom_completes(tmp_path):
    out = tmp_path / "out"
    text = VOXEL.format(model='source = "phantom"\nshape = [8, 8, 6]\nspacing = ["2 mm", "2 mm", "4 mm"]',
                        tissues="").replace('muscle = "blemker_muscle"', 'muscle = "blemker_muscle"\n'
                                            'aponeurosis = "ct_medium"\ntendon = "tendon"\nfat = "ct_soft"')
    # the §9.1 rollers: the phantom's bone labels are no nodes but define the "bone" set
    text = text.replace("[activation]", '[[boundary]]\nset = "bone"\ntype = "held"\ncomponents = "xy"\n[activation]')
    code = cli.main(["run", _config(tmp_path, text), "--out", str(out)])
    assert code == 0
    assert verify_folder(out) == []
    summary = json.load(open(out / "summary.json"))
    assert summary["n_nodes"] > 0
    assert set(summary["reactions_at_final_load_N"]) == {"bottom", "top", "bone"}
    assert np.all(np.isfinite(summary["reactions_at_final_load_N"]["bone"]))
