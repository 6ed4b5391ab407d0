"""Bad-input cases of myoscale.imaging and myoscale.plots.imaging (issues #10, #13)."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError
from myoscale.imaging import ImageVolume, TissueTable, dti, io, phantoms, segmentation, tissues, volume
from myoscale.plots import imaging as plots_imaging

from _bad_input import Case, run_case

VOL = ImageVolume(np.zeros((4, 4, 4), np.uint8), [0.1, 0.1, 0.1])
TENS = ImageVolume(np.broadcast_to(np.eye(3), (4, 4, 4, 3, 3)).copy(), [0.1, 0.1, 0.1])
VECS = ImageVolume(np.broadcast_to([0.0, 0.0, 1.0], (4, 4, 4, 3)).copy(), [0.1, 0.1, 0.1])
DWI = ImageVolume(np.ones((2, 2, 2, 7)), [0.2, 0.2, 0.2])
MASK = np.ones((4, 4, 4), bool)
IMG = np.random.default_rng(0).random((16, 16))
NAN_IMG = IMG.copy()
NAN_IMG[3, 4] = np.nan
HUGE = (10**5, 10**5, 10**4)


def _oblique():
    a = np.eye(4)
    a[:3, :3] = [[0.0, -0.1, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.1]]
    return ImageVolume(VECS.data, [0.1, 0.1, 0.1], a)


def _seg():
    return segmentation.Segmentation(np.ones((16, 16), bool), np.zeros((16, 16), bool),
                                     np.ones((16, 16), np.int64), IMG, 1, True)


CASES = [
    # ImageVolume
    Case("myoscale.imaging.volume.ImageVolume", lambda: ImageVolume(np.zeros((2, 2, 2)), [0.1, 0.0, 0.1]),
         InputError, "spacing", "zero spacing"),
    Case("myoscale.imaging.volume.ImageVolume", lambda: ImageVolume(np.zeros((2, 2, 2)), [0.1, np.nan, 0.1]),
         InputError, "spacing", "nan spacing"),
    Case("myoscale.imaging.volume.ImageVolume", lambda: ImageVolume(np.array(["a", "b"]), [1, 1, 1]),
         InputError, "data", "strings"),
    Case("myoscale.imaging.volume.ImageVolume", lambda: ImageVolume(np.zeros(5), [1, 1, 1]), InputError, "data",
         "1D"),
    Case("myoscale.imaging.volume.ImageVolume", lambda: ImageVolume(np.zeros((2, 2, 2)), [1, 1, 1], np.eye(4) * 2),
         InputError, "affine", "bad last row"),
    Case("myoscale.imaging.volume.ImageVolume", lambda: ImageVolume(np.zeros((2, 2, 2)), [1, 1, 1], np.diag([2, 1, 1, 1])),
         InputError, "spacing.*disagrees", "spacing vs affine"),
    Case("myoscale.imaging.volume.ImageVolume", lambda: ImageVolume(np.zeros((2, 2, 2)), "0.1"), InputError, "spacing",
         "string spacing"),
    # frames
    Case("myoscale.imaging.volume.to_voxel_frame", lambda: volume.to_voxel_frame(np.ones((2, 4)), np.eye(4)),
         InputError, "directions", "wrong shape"),
    Case("myoscale.imaging.volume.to_voxel_frame", lambda: volume.to_voxel_frame([[np.nan, 0, 1]], np.eye(4)),
         InputError, "directions", "nan"),
    Case("myoscale.imaging.volume.to_voxel_frame", lambda: volume.to_voxel_frame(np.ones(3), "eye"), InputError,
         "affine", "string affine"),
    Case("myoscale.imaging.volume.to_voxel_frame", lambda: volume.to_voxel_frame(np.ones(3), np.eye(4), kind="t"),
         InputError, "kind", "kind"),
    Case("myoscale.imaging.volume.to_voxel_frame",
         lambda: volume.to_voxel_frame(np.ones((2, 3)), np.eye(4), kind="tensors"), InputError, "tensors",
         "vectors as tensors"),
    Case("myoscale.imaging.volume.rotation_of", lambda: volume.rotation_of(np.eye(3)), InputError, "affine", "3x3"),
    Case("myoscale.imaging.volume.rotation_of", lambda: volume.rotation_of(np.diag([0.0, 1, 1, 1])), InputError,
         "singular", "singular"),
    Case("myoscale.imaging.volume.same_grid", lambda: volume.same_grid(VOL, np.zeros((4, 4, 4))), InputError,
         "ImageVolume", "array"),
    # crop / downsample / resample
    Case("myoscale.imaging.volume.crop", lambda: volume.crop(VOL, (0, 0, 0), (5, 4, 4)), InputError, "crop box",
         "beyond"),
    Case("myoscale.imaging.volume.crop", lambda: volume.crop(VOL, "0", (4, 4, 4)), InputError, "lower", "string"),
    Case("myoscale.imaging.volume.crop", lambda: volume.crop(VOL, (0.5, 0, 0), (4, 4, 4)), InputError, "lower",
         "float"),
    Case("myoscale.imaging.volume.downsample", lambda: volume.downsample(VOL, (2, 2, 2), kind="max"), InputError,
         "kind", "kind"),
    Case("myoscale.imaging.volume.downsample", lambda: volume.downsample(VOL, (0, 2, 2), kind="labels"), InputError,
         "factors", "zero factor"),
    Case("myoscale.imaging.volume.downsample", lambda: volume.downsample(VOL, (8, 2, 2), kind="labels"), InputError,
         "factors", "too large"),
    Case("myoscale.imaging.volume.downsample",
         lambda: volume.downsample(ImageVolume(np.zeros((4, 4, 4)), [1, 1, 1]), (2, 2, 2), kind="labels"),
         InputError, "integer labels", "float labels"),
    Case("myoscale.imaging.volume.resample_like", lambda: volume.resample_like(VOL, VOL, kind="cubic"), InputError,
         "kind", "kind"),
    Case("myoscale.imaging.volume.resample_like", lambda: volume.resample_like(VOL, "grid", kind="labels"),
         InputError, "target", "string target"),
    # readers
    Case("myoscale.imaging.io.read_volume", lambda: io.read_volume(3), InputError, "path", "number"),
    Case("myoscale.imaging.io.read_volume", lambda: io.read_volume("/nonexistent/x.nii"), InputError,
         "does not exist", "missing"),
    Case("myoscale.imaging.io.read_volume", lambda: io.read_volume(__file__, kind="jpeg2000"), InputError, "kind",
         "kind"),
    Case("myoscale.imaging.io.read_volume", lambda: io.read_volume(__file__), InputError, "kind=", "python file"),
    Case("myoscale.imaging.io.read_volume", lambda: io.read_volume(__file__, kind="nifti"), InputError,
         "test_bad_input_imaging", "not NIfTI"),
    Case("myoscale.imaging.io.read_roi_labels", lambda: io.read_roi_labels("/nonexistent.zip", (4, 4)), InputError,
         "does not exist", "missing"),
    Case("myoscale.imaging.io.read_roi_labels", lambda: io.read_roi_labels(__file__, (4, 4, 4)), InputError,
         "shape", "3D shape"),
    Case("myoscale.imaging.io.read_roi_labels", lambda: io.read_roi_labels(__file__, (4, 4)), InputError,
         "ImageJ ROIs", "not a ROI file"),
    # tissues
    Case("myoscale.imaging.tissues.TissueTable", lambda: TissueTable({1: "bone marrow"}), InputError, "tissue",
         "unknown tissue"),
    Case("myoscale.imaging.tissues.TissueTable", lambda: TissueTable({1.5: "muscle"}), InputError, "label",
         "float label"),
    Case("myoscale.imaging.tissues.TissueTable", lambda: TissueTable({1: ("muscle", "steel")}), InputError,
         "material set", "unknown set"),
    Case("myoscale.imaging.tissues.TissueTable", lambda: TissueTable({}), InputError, "entries", "empty"),
    Case("myoscale.imaging.tissues.TissueTable", lambda: TissueTable({1: "muscle"}).mask(np.zeros((2, 2, 2), int),
                                                                                          "muscle"),
         InputError, r"0 \(8 voxels\)", "unknown label in volume"),
    Case("myoscale.imaging.tissues.TissueTable", lambda: TissueTable({1: "muscle"}).mask(np.ones((2, 2, 2)) * 0.5,
                                                                                          "muscle"),
         InputError, "labels must be integers", "fractional labels"),
    # fibre fields
    Case("myoscale.imaging.dti.fibres_from_tensor", lambda: dti.fibres_from_tensor(np.ones((4, 4, 4, 6)), MASK),
         InputError, "tensors", "array not volume"),
    Case("myoscale.imaging.dti.fibres_from_tensor",
         lambda: dti.fibres_from_tensor(ImageVolume(np.ones((4, 4, 4, 5)), [1, 1, 1]), MASK), InputError,
         "6 components", "5 components"),
    Case("myoscale.imaging.dti.fibres_from_tensor",
         lambda: dti.fibres_from_tensor(ImageVolume(np.ones((4, 4, 4, 6)), [1, 1, 1]), MASK, components="afni"),
         InputError, "components", "order"),
    Case("myoscale.imaging.dti.fibres_from_tensor", lambda: dti.fibres_from_tensor(TENS, MASK, on_bad="skip"),
         InputError, "on_bad", "on_bad"),
    Case("myoscale.imaging.dti.fibres_from_tensor", lambda: dti.fibres_from_tensor(TENS, MASK[:3]), InputError,
         "mask shape", "mask shape"),
    Case("myoscale.imaging.dti.fibres_from_tensor", lambda: dti.fibres_from_tensor(TENS, ~MASK), InputError,
         "no voxel", "empty mask"),
    Case("myoscale.imaging.dti.fibres_from_tensor",
         lambda: dti.fibres_from_tensor(TENS, MASK, on_bad="default", default_direction=(0, 0, 0)), InputError,
         "default_direction", "zero default"),
    Case("myoscale.imaging.dti.fibres_from_tensor", lambda: dti.fibres_from_tensor(TENS, MASK, resample="yes"),
         InputError, "resample", "string flag"),
    Case("myoscale.imaging.dti.fibres_from_tensor", lambda: dti.fibres_from_tensor(TENS, MASK, frame="world"),
         InputError, "frame", "frame"),
    Case("myoscale.imaging.dti.fibres_from_vectors", lambda: dti.fibres_from_vectors(_oblique(), MASK), InputError,
         "frame", "oblique without frame"),
    Case("myoscale.imaging.dti.fibres_from_vectors", lambda: dti.fibres_from_vectors(TENS, MASK), InputError,
         "3 components", "tensors as vectors"),
    Case("myoscale.imaging.dti.fibres_from_vectors", lambda: dti.fibres_from_vectors(VECS, MASK, smooth=-1.0),
         InputError, "sigma", "negative smoothing"),
    Case("myoscale.imaging.dti.fibres_from_dwi", lambda: dti.fibres_from_dwi(DWI, np.ones(6), np.ones((7, 3)),
                                                                            np.ones((2, 2, 2), bool)),
         InputError, "bvals/bvecs", "length"),
    Case("myoscale.imaging.dti.fibres_from_dwi", lambda: dti.fibres_from_dwi(DWI, np.r_[0, np.ones(6) * 1000],
                                                                            np.ones((7, 3)), np.ones((2, 2, 2), bool),
                                                                            b0_threshold=-1),
         InputError, "b0_threshold", "negative b0"),
    Case("myoscale.imaging.dti.fibres_from_dwi", lambda: dti.fibres_from_dwi(DWI, np.r_[0, np.ones(6) * 10],
                                                                            np.ones((7, 3)), np.ones((2, 2, 2), bool)),
         InputError, "bvals", "too few DWIs"),
    Case("myoscale.imaging.dti.fibres_from_dwi", lambda: dti.fibres_from_dwi(DWI, "/nonexistent.bval", np.ones((7, 3)),
                                                                            np.ones((2, 2, 2), bool)),
         InputError, "bvals", "missing file"),
    Case("myoscale.imaging.dti.fibres_from_dwi", lambda: dti.fibres_from_dwi(VOL, np.ones(7), np.ones((7, 3)), MASK),
         InputError, "dwi", "3D dwi"),
    Case("myoscale.imaging.dti.smooth_directions",
         lambda: dti.smooth_directions(VECS.data, MASK, 0.1, (0.1, 0.0, 0.1)), InputError, "spacing", "zero spacing"),
    Case("myoscale.imaging.dti.smooth_directions", lambda: dti.smooth_directions(VECS.data, MASK[:2], 0.1, (1, 1, 1)),
         InputError, "mask", "mask shape"),
    Case("myoscale.imaging.dti.smooth_directions", lambda: dti.smooth_directions(VECS.data, MASK, "wide", (1, 1, 1)),
         InputError, "sigma", "string sigma"),
    Case("myoscale.imaging.dti.fractional_anisotropy", lambda: dti.fractional_anisotropy([[1.0, 2.0]]), InputError,
         "eigenvalues", "shape"),
    Case("myoscale.imaging.dti.fractional_anisotropy", lambda: dti.fractional_anisotropy([[1.0, np.inf, 2.0]]),
         InputError, "eigenvalues", "inf"),
    # phantoms
    Case("myoscale.imaging.phantoms.calf_phantom", lambda: phantoms.calf_phantom(shape=(3, 10, 10)), InputError,
         "shape", "too small"),
    Case("myoscale.imaging.phantoms.calf_phantom", lambda: phantoms.calf_phantom(shape=HUGE), MemoryBudgetError,
         "calf phantom", "huge"),
    Case("myoscale.imaging.phantoms.calf_phantom", lambda: phantoms.calf_phantom(seed=-1), InputError, "seed",
         "negative seed"),
    Case("myoscale.imaging.phantoms.calf_phantom", lambda: phantoms.calf_phantom(pennation_deg=75.0), InputError,
         "pennation_deg", "angle"),
    Case("myoscale.imaging.phantoms.calf_phantom", lambda: phantoms.calf_phantom(spacing=(0.1, -0.1, 0.1)),
         InputError, "spacing", "negative spacing"),
    Case("myoscale.imaging.phantoms.honeycomb", lambda: phantoms.honeycomb(n=10**7), MemoryBudgetError, "honeycomb",
         "huge"),
    Case("myoscale.imaging.phantoms.honeycomb", lambda: phantoms.honeycomb(t="hairline"), InputError, "t",
         "wall name"),
    Case("myoscale.imaging.phantoms.honeycomb", lambda: phantoms.honeycomb(t=np.nan), InputError, "t", "nan t"),
    Case("myoscale.imaging.phantoms.honeycomb", lambda: phantoms.honeycomb(n=81.0), InputError, "n", "float n"),
    # segmentation
    Case("myoscale.imaging.segmentation.enhance_contrast", lambda: segmentation.enhance_contrast(NAN_IMG),
         InputError, "image", "nan pixel"),
    Case("myoscale.imaging.segmentation.enhance_contrast", lambda: segmentation.enhance_contrast(np.ones((16, 16))),
         InputError, "contrast", "flat image"),
    Case("myoscale.imaging.segmentation.enhance_contrast",
         lambda: segmentation.enhance_contrast(IMG, boundaries="grey"), InputError, "boundaries", "choice"),
    Case("myoscale.imaging.segmentation.enhance_contrast", lambda: segmentation.enhance_contrast(IMG, line_width=0),
         InputError, "line_width", "zero width"),
    Case("myoscale.imaging.segmentation.chan_vese", lambda: segmentation.chan_vese(IMG, mu=-1.0), InputError, "mu",
         "negative mu"),
    Case("myoscale.imaging.segmentation.chan_vese", lambda: segmentation.chan_vese(IMG, max_iterations=0),
         InputError, "max_iterations", "zero iterations"),
    Case("myoscale.imaging.segmentation.chan_vese", lambda: segmentation.chan_vese(np.ones((4, 4, 4))), InputError,
         "image", "3D"),
    Case("myoscale.imaging.segmentation.chan_vese", lambda: segmentation.chan_vese(IMG, tol=2.0), InputError, "tol",
         "tol > 1"),
    Case("myoscale.imaging.segmentation.segment_micrograph",
         lambda: segmentation.segment_micrograph(IMG, separation=-1), InputError, "boundaries|separation",
         "negative separation"),
    Case("myoscale.imaging.segmentation.segment_micrograph", lambda: segmentation.segment_micrograph("img.png"),
         InputError, "image", "path instead of image"),
    Case("myoscale.imaging.segmentation.fibre_instances", lambda: segmentation.fibre_instances(IMG), InputError,
         "fibre_mask", "float mask"),
    Case("myoscale.imaging.segmentation.fibre_instances",
         lambda: segmentation.fibre_instances(IMG > 0.5, min_area=-1), InputError, "min_area", "negative area"),
    Case("myoscale.imaging.segmentation.segmentation_scores",
         lambda: segmentation.segmentation_scores(np.ones((3, 3), int), np.ones((4, 4), int)), InputError,
         "reference", "shape mismatch"),
    Case("myoscale.imaging.segmentation.segmentation_scores",
         lambda: segmentation.segmentation_scores(np.ones((3, 3), int), np.zeros((3, 3), int)), InputError,
         "reference has no fibre", "empty reference"),
    Case("myoscale.imaging.segmentation.extrude", lambda: segmentation.extrude(IMG > 0.5, 2.5), InputError,
         "n_layers", "float layers"),
    Case("myoscale.imaging.segmentation.extrude", lambda: segmentation.extrude(IMG, 2), InputError, "phases",
         "float phases"),
    Case("myoscale.imaging.segmentation.extrude", lambda: segmentation.extrude(IMG > 0.5, 10**9), MemoryBudgetError,
         "extruded model", "huge"),
    # plots
    Case("myoscale.plots.imaging.slice_figure", lambda: plots_imaging.slice_figure(VOL, axis="w"), InputError, "axis",
         "axis"),
    Case("myoscale.plots.imaging.slice_figure", lambda: plots_imaging.slice_figure(VOL, index=9), InputError, "index",
         "index beyond"),
    Case("myoscale.plots.imaging.slice_figure", lambda: plots_imaging.slice_figure(VOL, np.ones((4, 4, 4))),
         InputError, "fibres", "fibre shape"),
    Case("myoscale.plots.imaging.slice_figure", lambda: plots_imaging.slice_figure("labels.nii"), InputError,
         "labels", "path"),
    Case("myoscale.plots.imaging.segmentation_figure",
         lambda: plots_imaging.segmentation_figure(np.ones((5, 5)), _seg()), InputError, "image", "shape mismatch"),
    Case("myoscale.plots.imaging.segmentation_figure",
         lambda: plots_imaging.segmentation_figure(IMG, _seg(), reference=np.ones((16, 16))), InputError, "reference",
         "float reference"),
]

EXEMPT = {
    "myoscale.imaging.segmentation.Segmentation": "result container built by segment_micrograph",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)


def test_a_huge_micrograph_is_refused_by_the_memory_budget():
    myoscale.set_memory_budget(10_000)
    try:
        with pytest.raises(MemoryBudgetError, match="segmentation"):
            segmentation.chan_vese(IMG)
    finally:
        myoscale.set_memory_budget(None)


def test_the_package_namespace_names_the_same_functions():
    import myoscale.imaging as im

    assert im.read_volume is io.read_volume and im.TissueTable is tissues.TissueTable
    assert im.phantom.calf_phantom is phantoms.calf_phantom


def test_a_non_symmetric_tensor_is_refused():
    d = TENS.data.copy()
    d[1, 1, 1, 0, 2] = 0.5
    with pytest.raises(InputError, match="1 voxels hold a non-symmetric"):
        dti.fibres_from_tensor(ImageVolume(d, [0.1, 0.1, 0.1]), MASK)
