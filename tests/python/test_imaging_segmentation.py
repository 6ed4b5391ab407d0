"""Chan-Vese segmentation of real micrographs against their reference fibre outlines (SPEC.md §9.3),
the scores, and the extrusion to 3D.

Data: tests/python/data/fibersight-histology/ (FiberSight's test images, MIT; 320 x 320 crops of the
fibre-border channel and the Cellpose-derived outline ROIs reaching into them; see its README).
"""
from pathlib import Path

import numpy as np
import pytest

from myoscale import InputError
from myoscale.imaging import read_roi_labels, read_volume
from myoscale.imaging.segmentation import extrude, fibre_instances, segment_micrograph, segmentation_scores

DATA = Path(__file__).parent / "data" / "fibersight-histology"


def reference_labels(name, shape):
    return read_roi_labels(DATA / f"{name}_crop_fibers_RoiSet.zip", shape)


@pytest.fixture(scope="module")
def scores():
    cache = {}

    def run(name):
        if name not in cache:
            vol = read_volume(DATA / f"{name}_border_crop.tif")
            image = vol.data[:, :, 0]
            seg = segment_micrograph(image, boundaries="bright")
            cache[name] = (vol, seg, segmentation_scores(seg.fibres, reference_labels(name, image.shape)))
        return cache[name]

    return run


def test_micrograph_is_read_with_its_calibration(scores):
    vol, seg, _ = scores("skm_hs_cw")
    assert vol.shape == (320, 320, 1)
    np.testing.assert_allclose(vol.spacing[:2], 1e-4 / 1.0841, rtol=1e-4)   # 1.0841 px/um, in cm
    assert seg.converged


def test_human_cross_section_fibres_against_the_reference_outlines(scores):
    """skm_hs_cw (clean laminin honeycomb), defaults (line_width 3, mu 0.2, separation 2).
    Measured: Dice 0.917, mean per-fibre IoU 0.821, all 21 reference fibres matched (IoU > 0.5),
    21 fibres found for 21 reference fibres; 260 iterations."""
    _, seg, s = scores("skm_hs_cw")
    assert s["n_reference"] == 21
    assert s["dice"] >= 0.90
    assert s["mean_iou"] >= 0.80
    assert s["matched"] >= 0.95
    assert abs(s["n_fibres"] - s["n_reference"]) <= 1
    ct = seg.ct.mean()
    assert 0.05 < ct < 0.35          # the CT phase is the walls, not a half of the image


def test_rat_cross_section_fibres_against_the_reference_outlines(scores):
    """skm_rat_R7x10ta (rat tibialis anterior: faint and broken walls, wide interstitial areas that the
    two-phase model puts with the fibres), defaults. Measured: Dice 0.720, mean per-fibre IoU 0.324,
    10 of 34 reference fibres matched (IoU > 0.5), 38 fibres found for 34. The thresholds state this
    weaker accuracy honestly: neighbouring fibres merge where a wall is missing."""
    _, _, s = scores("skm_rat_R7x10ta")
    assert s["n_reference"] == 34
    assert s["dice"] >= 0.70
    assert s["mean_iou"] >= 0.30
    assert s["matched"] >= 0.25
    assert abs(s["n_fibres"] - s["n_reference"]) <= 6


def test_scores_of_identical_and_disjoint_labels():
    a = np.zeros((10, 10), np.int32)
    a[1:4, 1:4] = 1
    a[6:9, 6:9] = 2
    s = segmentation_scores(a, a)
    assert s == {"dice": 1.0, "mean_iou": 1.0, "matched": 1.0, "n_fibres": 2, "n_reference": 2}
    b = np.zeros_like(a)
    b[1:4, 6:9] = 5
    s = segmentation_scores(b, a)
    assert s["dice"] == 0.0 and s["mean_iou"] == 0.0 and s["n_fibres"] == 1
    c = a.copy()
    c[1:4, 1] = 0                    # fibre 1 lost a column: IoU 6/9
    assert segmentation_scores(c, a)["mean_iou"] == pytest.approx((6 / 9 + 1) / 2)


def test_fibre_instances_cut_thin_bridges():
    m = np.zeros((30, 30), bool)
    m[2:12, 2:12] = True
    m[2:12, 14:24] = True
    m[6:8, 12:14] = True            # a 2-pixel bridge between the two fibres
    assert fibre_instances(m, separation=0).max() == 1
    lab = fibre_instances(m, separation=2)
    assert lab.max() == 2
    assert np.all((lab > 0) <= m)   # grown back only inside the phase


def test_extrusion_to_the_unit_cube():
    mask = np.zeros((4, 6), bool)
    mask[1:3, 2:5] = True
    vol, fib = extrude(mask, 5)
    assert vol.shape == (4, 6, 5)
    np.testing.assert_allclose(vol.spacing, [1 / 4, 1 / 6, 1 / 5])
    np.testing.assert_allclose(vol.spacing * vol.shape, 1.0)        # the unit cube
    assert np.all(vol.data[mask] == 1) and np.all(vol.data[~mask] == 2)
    np.testing.assert_array_equal(fib[vol.data == 1], np.broadcast_to([0.0, 0.0, 1.0], (6 * 5, 3)))
    assert np.all(fib[vol.data == 2] == 0)
    with pytest.raises(InputError, match="n_layers"):
        extrude(mask, 0)


def test_ctrl_c_stops_chan_vese_with_the_last_level_set():
    from _interrupt import check_interrupts

    check_interrupts("""
    import numpy as np
    from myoscale.imaging.segmentation import chan_vese
    chan_vese(np.random.default_rng(0).random((500, 500)), tol=0.0, max_iterations=10**6)
    """, start_delay=2.0)
