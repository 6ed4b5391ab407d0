"""Readers of myoscale.imaging (issue #13): synthetic data round-trip through each real file format
with spacing (cm, SPEC.md §0) and orientation kept, an oblique affine included; the voxel frame vs the
scanner frame; crop / down-sample / resample."""
import os

import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError
from myoscale.imaging import ImageVolume, crop, downsample, read_volume, resample_like, to_voxel_frame
from myoscale.imaging.volume import rotation_of


def oblique_rotation(a=0.3, b=-0.5, c=0.8):
    """A proper rotation, no axis aligned with a scanner axis."""
    def rx(t):
        return np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])

    def rz(t):
        return np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])

    return rz(a) @ rx(b) @ rz(c)


def affine_of(rotation, spacing, origin):
    a = np.eye(4)
    a[:3, :3] = rotation * np.asarray(spacing)[None, :]
    a[:3, 3] = origin
    return a


DATA = np.arange(4 * 5 * 3, dtype=np.int16).reshape(4, 5, 3) * 7 - 50   # distinct values: order is checked


# ------------------------------------------------------------------ NIfTI


@pytest.mark.parametrize("unit, factor", [("mm", 0.1), ("micron", 1e-4), ("meter", 100.0)])
def test_nifti_round_trip_keeps_oblique_affine_and_spacing_in_cm(tmp_path, unit, factor):
    import nibabel as nib

    r = oblique_rotation()
    aff_mm = affine_of(r, [0.8, 1.1, 2.5], [10.0, -20.0, 5.0])
    img = nib.Nifti1Image(DATA, aff_mm)
    img.header.set_xyzt_units(xyz=unit)
    path = tmp_path / "labels.nii.gz"
    nib.save(img, path)
    vol = read_volume(path)
    assert vol.data.dtype == np.int16 and vol.shape == (4, 5, 3)
    np.testing.assert_array_equal(vol.data, DATA)
    np.testing.assert_allclose(vol.spacing, np.array([0.8, 1.1, 2.5]) * factor, rtol=1e-6)
    np.testing.assert_allclose(vol.affine[:3, :], aff_mm[:3, :] * factor, rtol=1e-6, atol=1e-9 * factor)
    np.testing.assert_allclose(vol.rotation, r, atol=1e-6)
    assert vol.source == str(path)


def test_nifti_spacing_override_keeps_directions_and_origin(tmp_path):
    import nibabel as nib

    r = oblique_rotation()
    nib.save(nib.Nifti1Image(DATA, affine_of(r, [1, 1, 1], [3, 4, 5])), tmp_path / "a.nii")
    vol = read_volume(tmp_path / "a.nii", spacing=(0.05, 0.05, 0.2))
    np.testing.assert_allclose(vol.spacing, [0.05, 0.05, 0.2])
    np.testing.assert_allclose(vol.rotation, r, atol=1e-6)
    np.testing.assert_allclose(vol.affine[:3, 3], [0.3, 0.4, 0.5], rtol=1e-6)  # "unknown" unit read as mm


# ------------------------------------------------------------------ DICOM


def write_dicom_series(folder, data_xyz, spacing_mm, rotation, origin_mm, shuffle=True):
    """One file per slice; pixel_array (rows, cols) = data[:, :, k].T (rows run along j)."""
    import pydicom
    from pydicom.dataset import FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, generate_uid

    os.makedirs(folder, exist_ok=True)
    series = generate_uid()
    nx, ny, nz = data_xyz.shape
    order = [2, 0, 1] if shuffle else range(nz)   # files not in slice order: the reader sorts
    for n, k in enumerate(order):
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = pydicom.uid.MRImageStorage
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds = pydicom.Dataset()
        ds.file_meta = meta
        ds.SOPClassUID = meta.MediaStorageSOPClassUID
        ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
        ds.SeriesInstanceUID = series
        ds.Modality = "MR"
        ds.Rows, ds.Columns = ny, nx
        ds.PixelSpacing = [spacing_mm[1], spacing_mm[0]]            # row spacing (j), column spacing (i)
        ds.ImageOrientationPatient = [*rotation[:, 0], *rotation[:, 1]]
        ds.ImagePositionPatient = list(np.asarray(origin_mm) + k * spacing_mm[2] * rotation[:, 2])
        ds.SliceThickness = spacing_mm[2]
        ds.SamplesPerPixel, ds.PhotometricInterpretation = 1, "MONOCHROME2"
        ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 16, 16, 15, 1
        ds.RescaleSlope, ds.RescaleIntercept = 2, -10
        ds.PixelData = np.ascontiguousarray(data_xyz[:, :, k].T.astype(np.int16)).tobytes()
        ds.save_as(os.path.join(folder, f"im{n:03d}.dcm"), enforce_file_format=True)


def test_dicom_series_round_trip_oblique(tmp_path):
    r = oblique_rotation()
    write_dicom_series(tmp_path / "series", DATA, [0.7, 0.9, 3.0], r, [100.0, -50.0, 20.0])
    vol = read_volume(tmp_path / "series")
    np.testing.assert_array_equal(vol.data, DATA.astype(np.int64) * 2 - 10)   # rescale slope/intercept
    np.testing.assert_allclose(vol.spacing, [0.07, 0.09, 0.3], rtol=1e-6)
    np.testing.assert_allclose(vol.rotation, r, atol=1e-6)
    np.testing.assert_allclose(vol.affine[:3, 3], [10.0, -5.0, 2.0], rtol=1e-6)


def test_dicom_folder_with_a_non_dicom_file_is_refused(tmp_path):
    write_dicom_series(tmp_path / "s", DATA, [1, 1, 1], np.eye(3), [0, 0, 0])
    (tmp_path / "s" / "notes.txt").write_text("not a slice")
    with pytest.raises(InputError, match="notes.txt.*not a DICOM"):
        read_volume(tmp_path / "s")


# ------------------------------------------------------------------ TIFF / PNG


def test_tiff_stack_with_imagej_calibration(tmp_path):
    import tifffile

    zyx = np.transpose(DATA, (2, 1, 0)).astype(np.uint16)       # pages = z, rows = y, columns = x
    tifffile.imwrite(tmp_path / "stack.tif", zyx, imagej=True, resolution=(1 / 0.5, 1 / 0.5),
                     metadata={"spacing": 2.0, "unit": "micron", "axes": "ZYX"})
    vol = read_volume(tmp_path / "stack.tif")
    np.testing.assert_array_equal(vol.data, DATA.astype(np.uint16))
    np.testing.assert_allclose(vol.spacing, [0.5e-4, 0.5e-4, 2.0e-4], rtol=1e-6)


def test_single_png_needs_spacing_and_keeps_xy_order(tmp_path):
    from skimage import io as skio

    yx = (DATA[:, :, 0].T - DATA.min()).astype(np.uint8)
    skio.imsave(tmp_path / "a.png", yx, check_contrast=False)
    with pytest.raises(InputError, match="spacing"):
        read_volume(tmp_path / "a.png")
    vol = read_volume(tmp_path / "a.png", spacing=(0.01, 0.01, 0.01))
    assert vol.shape == (4, 5, 1)
    np.testing.assert_array_equal(vol.data[:, :, 0], yx.T)


def test_folder_of_png_slices_is_a_stack_sorted_by_name(tmp_path):
    from skimage import io as skio

    d = tmp_path / "slices"
    d.mkdir()
    u8 = (DATA - DATA.min()).astype(np.uint8)
    for k in (2, 0, 1):
        skio.imsave(d / f"z{k:02d}.png", u8[:, :, k].T, check_contrast=False)
    vol = read_volume(d, spacing=(0.1, 0.1, 0.3))
    np.testing.assert_array_equal(vol.data, u8)


# ------------------------------------------------------------------ MATLAB / NumPy


def test_mat_file_with_spacing_variable(tmp_path):
    from scipy import io as sio

    sio.savemat(tmp_path / "v.mat", {"labels": DATA, "spacing": [0.1, 0.2, 0.3]})
    vol = read_volume(tmp_path / "v.mat")
    np.testing.assert_array_equal(vol.data, DATA)
    np.testing.assert_allclose(vol.spacing, [0.1, 0.2, 0.3])
    sio.savemat(tmp_path / "two.mat", {"a": DATA, "b": DATA})
    with pytest.raises(InputError, match="variable"):
        read_volume(tmp_path / "two.mat", spacing=(1, 1, 1))
    np.testing.assert_array_equal(read_volume(tmp_path / "two.mat", spacing=(1, 1, 1), variable="b").data, DATA)


def test_npy_and_npz_round_trip(tmp_path):
    np.save(tmp_path / "a.npy", DATA)
    vol = read_volume(tmp_path / "a.npy", spacing=(0.1, 0.1, 0.5))
    np.testing.assert_array_equal(vol.data, DATA)
    aff = affine_of(oblique_rotation(), [0.1, 0.2, 0.3], [1, 2, 3])
    np.savez(tmp_path / "b.npz", data=DATA, affine=aff)
    vol = read_volume(tmp_path / "b.npz")
    np.testing.assert_allclose(vol.affine, aff)
    np.testing.assert_allclose(vol.spacing, [0.1, 0.2, 0.3])


# ------------------------------------------------------------------ bad files


def test_missing_truncated_and_non_image_files_are_refused_naming_the_path(tmp_path):
    import nibabel as nib

    with pytest.raises(InputError, match="does not exist"):
        read_volume(tmp_path / "nope.nii")
    nib.save(nib.Nifti1Image(np.zeros((20, 20, 20), np.float32), np.eye(4)), tmp_path / "full.nii")
    raw = (tmp_path / "full.nii").read_bytes()
    (tmp_path / "cut.nii").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(InputError, match="cut.nii"):
        read_volume(tmp_path / "cut.nii")
    (tmp_path / "text.nii").write_text("hello, not an image\n" * 30)
    with pytest.raises(InputError, match="text.nii"):
        read_volume(tmp_path / "text.nii")
    (tmp_path / "text.tif").write_text("hello")
    with pytest.raises(InputError, match="text.tif"):
        read_volume(tmp_path / "text.tif", spacing=(1, 1, 1))
    (tmp_path / "x.xyz").write_text("hello")
    with pytest.raises(InputError, match="kind="):
        read_volume(tmp_path / "x.xyz")


def test_a_stack_above_the_memory_budget_is_refused_before_reading(tmp_path):
    import nibabel as nib

    nib.save(nib.Nifti1Image(np.zeros((64, 64, 64), np.float32), np.eye(4)), tmp_path / "big.nii")
    myoscale.set_memory_budget(100_000)
    try:
        with pytest.raises(MemoryBudgetError, match="big.nii"):
            read_volume(tmp_path / "big.nii")
    finally:
        myoscale.set_memory_budget(None)


# ------------------------------------------------------------------ frames


def test_to_voxel_frame_undoes_an_oblique_affine_for_vectors_and_tensors():
    r = oblique_rotation()
    aff = affine_of(r, [0.1, 0.2, 0.5], [1, 2, 3])
    rng = np.random.default_rng(0)
    d_vox = rng.standard_normal((7, 3))
    np.testing.assert_allclose(to_voxel_frame(d_vox @ r.T, aff), d_vox, atol=1e-12)   # v = R d
    t_vox = rng.standard_normal((7, 3, 3))
    t_vox = t_vox + np.swapaxes(t_vox, 1, 2)
    t_scan = np.einsum("ia,nab,jb->nij", r, t_vox, r)
    np.testing.assert_allclose(to_voxel_frame(t_scan, aff, kind="tensors"), t_vox, atol=1e-12)
    three = d_vox[:3] @ r.T                 # a (3, 3) array is three vectors unless told otherwise
    np.testing.assert_allclose(to_voxel_frame(three, aff), d_vox[:3], atol=1e-12)
    np.testing.assert_allclose(rotation_of(aff), r, atol=1e-12)


def test_sheared_affine_is_refused():
    aff = np.eye(4)
    aff[0, 1] = 0.3
    with pytest.raises(InputError, match="shear"):
        to_voxel_frame(np.ones((2, 3)), aff)


# ------------------------------------------------------------------ crop / down-sample / resample


def test_crop_moves_the_origin_with_the_box():
    aff = affine_of(oblique_rotation(), [0.1, 0.2, 0.5], [1, 2, 3])
    vol = ImageVolume(DATA, [0.1, 0.2, 0.5], aff, "t")
    c = crop(vol, (1, 2, 0), (3, 5, 2))
    np.testing.assert_array_equal(c.data, DATA[1:3, 2:5, 0:2])
    np.testing.assert_allclose(c.affine[:3, 3], (aff @ [1, 2, 0, 1])[:3])
    with pytest.raises(InputError, match="crop box"):
        crop(vol, (0, 0, 0), (5, 5, 3))


def test_downsample_labels_by_mode_intensities_by_mean_and_the_affine():
    labels = np.zeros((4, 4, 2), np.uint8)
    labels[:2, :2, :] = 3
    labels[0, 0, 0] = 1                       # 1 of 8 voxels of the first block: the mode stays 3
    labels[2:, 2:, :] = 2
    labels[2, 2, 0] = labels[2, 3, 0] = labels[3, 2, 0] = labels[3, 3, 0] = 5   # 4 x 5 vs 4 x 2: tie -> 2
    vol = ImageVolume(labels, [0.1, 0.1, 0.2])
    d = downsample(vol, (2, 2, 2), kind="labels")
    np.testing.assert_array_equal(d.data[:, :, 0], [[3, 0], [0, 2]])
    np.testing.assert_allclose(d.spacing, [0.2, 0.2, 0.4])
    np.testing.assert_allclose(d.affine[:3, 3], [0.05, 0.05, 0.1])   # centre of the first block
    m = downsample(ImageVolume(labels.astype(float), [0.1, 0.1, 0.2]), (2, 2, 2), kind="intensity")
    assert m.data[0, 0, 0] == pytest.approx((7 * 3 + 1) / 8)
    n = downsample(vol, (2, 2, 2), kind="nearest")
    np.testing.assert_array_equal(n.data, labels[1::2, 1::2, 1::2])
    odd = downsample(ImageVolume(np.zeros((5, 4, 3), np.uint8), [1, 1, 1]), (2, 2, 2), kind="labels")
    assert odd.shape == (2, 2, 1)             # voxels beyond the last whole block dropped


def test_resample_like_nearest_for_labels_and_linear_for_intensities():
    labels = np.zeros((4, 4, 4), np.uint8)
    labels[2:] = 1
    coarse = ImageVolume(labels, [0.2, 0.2, 0.2])
    fine_grid = ImageVolume(np.zeros((8, 8, 8), np.uint8), [0.1, 0.1, 0.1])
    r = resample_like(coarse, fine_grid, kind="labels")
    assert set(np.unique(r.data)) == {0, 1} and r.data.dtype == np.uint8
    np.testing.assert_array_equal(r.data[:, 0, 0], [0, 0, 0, 1, 1, 1, 1, 1])   # x = 0.3 -> index 1.5 -> 2 (halves up)
    ramp = ImageVolume(np.broadcast_to(np.arange(4.0)[:, None, None], (4, 4, 4)).copy(), [0.2, 0.2, 0.2])
    lin = resample_like(ramp, fine_grid, kind="intensity")
    np.testing.assert_allclose(lin.data[:7, 3, 3], np.arange(7) * 0.5)


def test_multichannel_imagej_tiff_puts_channels_last_and_ignores_a_default_dpi(tmp_path):
    import tifffile

    cyx = np.stack([DATA[:, :, 0].T + 100 * c for c in range(4)]).astype(np.uint16)   # like the FiberSight images
    tifffile.imwrite(tmp_path / "c.tif", cyx, imagej=True, resolution=(1.0841, 1.0841),
                     metadata={"unit": "micron", "axes": "CYX"})
    vol = read_volume(tmp_path / "c.tif")
    assert vol.data.shape == (4, 5, 1, 4)
    np.testing.assert_array_equal(vol.data[:, :, 0, 2], DATA[:, :, 0] + 200)
    np.testing.assert_allclose(vol.spacing[:2], 1e-4 / 1.0841, rtol=1e-6)
    tifffile.imwrite(tmp_path / "dpi.tif", cyx[0], resolution=(72, 72), resolutionunit="INCH")
    with pytest.raises(InputError, match="no voxel spacing"):
        read_volume(tmp_path / "dpi.tif")
    tifffile.imwrite(tmp_path / "cm.tif", cyx[0], resolution=(200, 200), resolutionunit="CENTIMETER")
    np.testing.assert_allclose(read_volume(tmp_path / "cm.tif").spacing, [0.005, 0.005, 0.005])


def test_scaled_nifti_is_read_as_float(tmp_path):
    import nibabel as nib

    img = nib.Nifti1Image(DATA, np.eye(4))
    img.header.set_slope_inter(0.5, 3.0)
    nib.save(img, tmp_path / "s.nii")
    np.testing.assert_allclose(read_volume(tmp_path / "s.nii").data, DATA * 0.5 + 3.0)
