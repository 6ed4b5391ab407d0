"""VTK output (myoscale.vtk): round trips through meshio.read, atomic writes, .pvd series written last."""
import json
import os

import meshio
import numpy as np
import pytest

from myoscale import InputError
from myoscale.output import MANIFEST, ResultsFolder, verify_folder
from myoscale.vtk import PvdSeries, read_pvd, write_points, write_polylines, write_voxels


def _fields(n, rng):
    return {"phi": rng.normal(size=n), "u": rng.normal(size=(n, 3)), "sigma": rng.normal(size=(n, 3, 3)),
            "label": rng.integers(0, 5, size=n), "active": rng.random(n) > 0.5}


@pytest.mark.parametrize("ext", [".vtu", ".vtk"])
def test_points_round_trip_all_field_kinds(tmp_path, ext):
    rng = np.random.default_rng(1)
    pts = rng.random((17, 3))
    fields = _fields(17, rng)
    path = write_points(tmp_path / f"cloud{ext}", pts, fields)
    assert path == str(tmp_path / f"cloud{ext}")
    m = meshio.read(path)
    np.testing.assert_array_equal(m.points, pts)
    assert m.cells[0].type == "vertex" and np.array_equal(m.cells[0].data.ravel(), np.arange(17))
    np.testing.assert_array_equal(m.point_data["phi"], fields["phi"])
    np.testing.assert_array_equal(m.point_data["u"], fields["u"])
    np.testing.assert_array_equal(m.point_data["sigma"], fields["sigma"].reshape(17, 9))  # VTK row-major 9
    np.testing.assert_array_equal(m.point_data["label"], fields["label"])
    assert m.point_data["label"].dtype.kind in "iu"
    np.testing.assert_array_equal(m.point_data["active"], fields["active"].astype(np.uint8))
    assert [p for p in os.listdir(tmp_path) if p.endswith(".part")] == []


def test_points_2d_get_z_zero(tmp_path):
    m = meshio.read(write_points(tmp_path / "p.vtu", [[0.0, 1.0], [2.0, 3.0]]))
    np.testing.assert_array_equal(m.points, [[0, 1, 0], [2, 3, 0]])


def test_polylines_round_trip_from_index_lists_and_segments(tmp_path):
    pts = np.arange(18, dtype=float).reshape(6, 3)
    radius = np.linspace(0.1, 0.6, 6)
    m = meshio.read(write_polylines(tmp_path / "tree.vtu", pts, [np.array([0, 1, 2, 3]), np.array([1, 4, 5])],
                                    {"radius": radius}, cell_data={"order": np.array([0, 0, 0, 1, 1])}))
    np.testing.assert_array_equal(m.cells_dict["line"], [[0, 1], [1, 2], [2, 3], [1, 4], [4, 5]])
    np.testing.assert_array_equal(m.point_data["radius"], radius)
    np.testing.assert_array_equal(m.cell_data["order"][0], [0, 0, 0, 1, 1])
    seg = np.array([[0, 5], [2, 3]])
    m2 = meshio.read(write_polylines(tmp_path / "seg.vtu", pts, seg))
    np.testing.assert_array_equal(m2.cells_dict["line"], seg)


def test_voxels_share_corners_and_cover_each_voxel(tmp_path):
    h = np.array([0.1, 0.2, 0.3])
    ijk = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [3, 2, 1]])  # an L plus an isolated voxel
    nodes = 1.0 + (ijk + 0.5) * h
    fibres = np.tile([0.0, 0.0, 1.0], (4, 1))
    m = meshio.read(write_voxels(tmp_path / "vox.vtu", (nodes, h), {"fibres": fibres, "id": np.arange(4)}))
    hexes = m.cells_dict["hexahedron"]
    assert hexes.shape == (4, 8)
    assert len(m.points) == 12 + 4 + 8  # two voxels share a face (4 corners), the third shares 4 more
    corners = m.points[hexes]                       # (4, 8, 3)
    np.testing.assert_allclose(corners.mean(axis=1), nodes, rtol=0, atol=1e-14)
    np.testing.assert_allclose(corners.max(axis=1) - corners.min(axis=1), np.tile(h, (4, 1)), rtol=1e-14)
    # VTK hexahedron order: corner 6 is opposite corner 0
    np.testing.assert_allclose(corners[:, 6] - corners[:, 0], np.tile(h, (4, 1)), rtol=1e-14)
    np.testing.assert_array_equal(m.cell_data["fibres"][0], fibres)
    np.testing.assert_array_equal(m.cell_data["id"][0], np.arange(4))


def test_voxels_from_a_model_object_write_its_labels_and_fibres(tmp_path):
    class Model:  # the VoxelModel attributes the writer uses
        nodes = (np.array([[0, 0, 0], [0, 0, 1]]) + 0.5) * 0.05
        spacing = np.array([0.05, 0.05, 0.05])
        labels = np.array([1, 2])
        fibres = np.array([[1.0, 0, 0], [0, 1.0, 0]])

    m = meshio.read(write_voxels(tmp_path / "m.vtu", Model(), {"p": np.array([3.0, 4.0])}))
    np.testing.assert_array_equal(m.cell_data["labels"][0], [1, 2])
    np.testing.assert_array_equal(m.cell_data["fibres"][0], Model.fibres)
    np.testing.assert_array_equal(m.cell_data["p"][0], [3, 4])


def test_voxels_of_a_model_without_spacing_use_its_voxel_index(tmp_path):
    class Model:
        voxel_index = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
        nodes = (voxel_index + 0.5) * [0.1, 0.2, 0.3]

    m = meshio.read(write_voxels(tmp_path / "m.vtu", Model()))
    corners = m.points[m.cells_dict["hexahedron"]]
    np.testing.assert_allclose(corners.max(axis=1) - corners.min(axis=1), np.tile([0.1, 0.2, 0.3], (4, 1)),
                               rtol=1e-14)


def test_pvd_series_in_a_results_folder_is_written_after_its_files_and_listed(tmp_path):
    pts = np.zeros((3, 3))
    with ResultsFolder(tmp_path / "out") as folder:
        with PvdSeries(folder, "u") as series:
            for k, t in enumerate([0.0, 0.5, 1.25]):
                name = series.next_name()
                write_points(folder, pts + k, {"k": np.full(3, float(k))}, name=name)
                series.add(t, name)
                assert not os.path.exists(folder.file_path("u.pvd"))  # nothing to open before the end
        assert os.path.exists(folder.file_path("u.pvd")) and not os.path.exists(folder.file_path(MANIFEST))
    assert verify_folder(tmp_path / "out") == []
    listed = [f["name"] for f in json.load(open(tmp_path / "out" / MANIFEST))["files"]]
    assert listed == ["u.pvd", "u_00000.vtu", "u_00001.vtu", "u_00002.vtu"]
    steps = read_pvd(tmp_path / "out" / "u.pvd")
    assert [t for t, _ in steps] == [0.0, 0.5, 1.25]
    for k, (_, f) in enumerate(steps):
        np.testing.assert_array_equal(meshio.read(f).point_data["k"], np.full(3, float(k)))


def test_pvd_series_interrupted_midway_leaves_no_collection(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with PvdSeries(str(tmp_path), "s") as series:
            write_points(tmp_path / "s_00000.vtu", np.zeros((1, 3)))
            series.add(0.0, "s_00000.vtu")
            raise KeyboardInterrupt
    assert not (tmp_path / "s.pvd").exists()


def test_failed_write_leaves_neither_the_file_nor_a_temporary(tmp_path, monkeypatch):
    target = tmp_path / "x.vtu"
    target.write_text("old")

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(meshio, "write", boom)
    with pytest.raises(KeyboardInterrupt):
        write_points(target, np.zeros((2, 3)))
    assert target.read_text() == "old" and sorted(os.listdir(tmp_path)) == ["x.vtu"]


def test_non_finite_field_is_refused_naming_field_and_row(tmp_path):
    u = np.zeros((4, 3))
    u[2, 1] = np.nan
    with pytest.raises(InputError, match=r"point_data\['u'\].*\(2, 1\)"):
        write_points(tmp_path / "a.vtu", np.zeros((4, 3)), {"u": u})
    assert os.listdir(tmp_path) == []
