"""Tissue tables, the calf phantom and the honeycomb generator (SPEC.md §9.1, §9.4; HONEY)."""
import numpy as np
import pytest

from myoscale import InputError
from myoscale.imaging import ImageVolume, TissueTable, calf_phantom, honeycomb
from myoscale.imaging.phantoms import PHANTOM_LABELS, WALLS
from myoscale.imaging.segmentation import chan_vese


# ------------------------------------------------------------------ HONEY (SPEC.md §12)


def test_HONEY_connective_tissue_fractions_of_the_generator():
    """SPEC.md §9.4 / §12 HONEY: mean CT area fraction over seeds 0-2 at n = 81 is 0.132 / 0.253 / 0.399
    (+-0.01) for t = 0.015 / 0.03 / 0.05. Measured: 0.1320, 0.2531, 0.3988."""
    expected = {"thin": 0.132, "medium": 0.253, "thick": 0.399}
    for wall, frac in expected.items():
        mean = np.mean([honeycomb(81, WALLS[wall], seed).mean() for seed in range(3)])
        assert mean == pytest.approx(frac, abs=0.01), wall


def test_honeycomb_is_deterministic_and_wall_names_work():
    a = honeycomb(40, "medium", 5)
    np.testing.assert_array_equal(a, honeycomb(40, 0.03, 5))
    assert not np.array_equal(a, honeycomb(40, 0.03, 6))
    assert a.dtype == bool and a.shape == (40, 40)


@pytest.mark.parametrize("wall, iou_min", [("thin", 0.85), ("medium", 0.97), ("thick", 0.98)])
def test_chan_vese_recovers_the_honeycomb_phases(wall, iou_min):
    """Chan-Vese (SPEC.md §9.3 defaults) on the honeycomb as an image (fibre 0.8, CT 0.3, Gaussian
    noise sd 0.05, seed 1), against the generator's CT mask. Measured CT IoU: thin 0.873, medium
    0.992, thick 0.999 (fibre-phase IoU 0.980 / 0.997 / 0.999)."""
    ct = honeycomb(81, wall, 0)
    img = np.where(ct, 0.3, 0.8) + 0.05 * np.random.default_rng(1).standard_normal(ct.shape)
    fibre, iterations, converged = chan_vese(img)
    assert converged and iterations <= 400
    got_ct = ~fibre
    iou = (got_ct & ct).sum() / (got_ct | ct).sum()
    assert iou >= iou_min


# ------------------------------------------------------------------ the calf phantom


def test_calf_phantom_is_deterministic_and_has_every_tissue():
    vol, fib, table = calf_phantom(seed=3)
    vol2, fib2, _ = calf_phantom(seed=3)
    np.testing.assert_array_equal(vol.data, vol2.data)
    np.testing.assert_array_equal(fib, fib2)
    assert not np.array_equal(vol.data, calf_phantom(seed=4)[0].data)
    assert vol.shape == (40, 32, 48) and fib.shape == (40, 32, 48, 3)
    np.testing.assert_allclose(vol.spacing, [0.25, 0.25, 0.5])
    counts = np.bincount(vol.data.ravel(), minlength=6)
    assert np.all(counts > 0), counts            # background, muscle, aponeurosis, tendon, fat, bone
    assert table.as_dict()[1] == ("muscle", "blemker_muscle")
    assert set(table.node_tissues().values()) == {"muscle", "aponeurosis", "tendon", "fat"}
    # the tendon is distal, the muscle proximal of it
    z_tendon = np.argwhere(vol.data == 3)[:, 2]
    assert z_tendon.max() < 0.3 * vol.shape[2] < np.median(np.argwhere(vol.data == 1)[:, 2])
    # bone holes run the full length
    assert np.all((vol.data == 5).any(axis=(0, 1)))


def test_calf_phantom_fibres_are_pennate_unit_and_only_in_muscle():
    vol, fib, _ = calf_phantom(seed=0, pennation_deg=20.0)
    muscle = vol.data == 1
    np.testing.assert_allclose(np.linalg.norm(fib[muscle], axis=-1), 1.0, atol=1e-12)
    assert np.all(fib[~muscle] == 0)
    angle = np.degrees(np.arccos(np.abs(fib[muscle][:, 2])))
    assert np.all((angle > 17.9) & (angle < 22.1))      # 20 +- 2 degrees from the seed
    assert np.all(fib[muscle][:, 0] == 0)               # in the y-z plane (the sheet tilts about x)
    # bipennate: both lean directions occur
    assert (fib[muscle][:, 1] > 0).any() and (fib[muscle][:, 1] < 0).any()


# ------------------------------------------------------------------ tissue tables


def test_tissue_table_masks_materials_and_node_tissues():
    t = TissueTable({0: "background", 1: "muscle", 2: ("aponeurosis", "ct_stiff"), 7: "bone"})
    labels = np.array([[[0, 1], [2, 7]]])
    np.testing.assert_array_equal(t.mask(labels, "muscle", "aponeurosis"), [[[False, True], [True, False]]])
    assert t.node_tissues() == {1: "muscle", 2: "aponeurosis"}
    assert t.materials() == {1: "blemker_muscle", 2: "ct_stiff"}
    assert t.tissue(7) == "bone" and t.material(0) is None
    assert t.tissues == {0: "background", 1: "muscle", 2: "aponeurosis", 7: "bone"}
    vol = ImageVolume(labels, [1, 1, 1])
    assert t.mask(vol, "bone").sum() == 1


def test_unknown_labels_are_refused_with_their_values_listed():
    t = TissueTable({0: "background", 1: "muscle"})
    labels = np.zeros((3, 3, 3), np.uint8)
    labels[0, 0, 0] = 4
    labels[1, :, :] = 9
    with pytest.raises(InputError, match=r"4 \(1 voxels\), 9 \(9 voxels\)"):
        t.check(labels)


def test_empty_selections_are_refused():
    t = TissueTable(dict(PHANTOM_LABELS))
    with pytest.raises(InputError, match="no voxel"):
        t.mask(np.ones((2, 2, 2), np.uint8), "tendon")
    with pytest.raises(InputError, match="no label of the table is 'connective'"):
        t.mask(np.ones((2, 2, 2), np.uint8), "connective")
    with pytest.raises(InputError, match="at least one"):
        t.mask(np.ones((2, 2, 2), np.uint8))
    with pytest.raises(InputError, match="no node tissue"):
        TissueTable({0: "background", 5: "bone"}).node_tissues()


def test_slice_preview_draws_labels_legend_and_fibre_glyphs():
    from myoscale.plots.imaging import slice_figure

    vol, fib, table = calf_phantom(seed=0)
    fig = slice_figure(vol, fib, axis="x", table=table, stride=4)
    ax = fig.axes[0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["0 background", "1 muscle", "2 aponeurosis", "3 tendon", "4 fat", "5 bone"]
    (quiver,) = [c for c in ax.collections if type(c).__name__ == "Quiver"]
    # one glyph per muscle voxel of the sampled slice, sign-free in-plane components (y, z)
    sampled = vol.data[20, ::4, ::4] == 1
    assert quiver.N == int(sampled.sum())
    assert ax.get_xlabel() == "y (cm)" and ax.get_ylabel() == "z (cm)"
