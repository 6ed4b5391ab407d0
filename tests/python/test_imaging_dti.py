"""Fibre fields of myoscale.imaging.dti (SPEC.md §9.1; issue #13): principal eigenvectors of known
tensors (sign-free), frames (an oblique affine gives the right fibres), bad tensors counted and located,
grids resampled or refused, sign-free smoothing, and dipy's tensor fit on real DWIs."""
from pathlib import Path

import numpy as np
import pytest

from myoscale import InputError
from myoscale.imaging import ImageVolume, fibres_from_dwi, fibres_from_tensor, fibres_from_vectors, read_volume
from myoscale.imaging.dti import COMPONENT_ORDERS, fractional_anisotropy, smooth_directions

from test_imaging_io import affine_of, oblique_rotation

DWI = Path(__file__).parent / "data" / "dipy-small-dwi"
SHAPE = (4, 3, 5)


def random_rotations(n, rng):
    q, r = np.linalg.qr(rng.standard_normal((n, 3, 3)))
    return q * np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]


def known_tensors(rng, shape=SHAPE, evals=(3.0, 1.0, 0.5)):
    n = int(np.prod(shape))
    q = random_rotations(n, rng)
    d = np.einsum("nij,j,nkj->nik", q, np.asarray(evals), q)
    return d.reshape(*shape, 3, 3), q[:, :, 0].reshape(*shape, 3)


def pack(d, order):
    ax = {"x": 0, "y": 1, "z": 2}
    return np.stack([d[..., ax[c[0]], ax[c[1]]] for c in COMPONENT_ORDERS[order]], axis=-1)


def assert_same_fibres(a, b, atol=1e-10):
    """Unit vectors equal up to sign."""
    np.testing.assert_allclose(np.linalg.norm(a, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(a * b, axis=-1)), 1.0, atol=atol)


@pytest.mark.parametrize("layout", ["3x3", "nifti", "fsl", "mrtrix"])
def test_principal_eigenvector_of_known_tensors_is_recovered_sign_free(layout):
    d, e1 = known_tensors(np.random.default_rng(1))
    data = d if layout == "3x3" else pack(d, layout)
    kw = {} if layout == "3x3" else {"components": layout}
    f = fibres_from_tensor(ImageVolume(data, [0.1, 0.1, 0.2]), np.ones(SHAPE, bool), **kw)
    assert_same_fibres(f, e1)
    # the returned sign: largest component positive (deterministic)
    k = np.argmax(np.abs(f), axis=-1)
    assert np.all(np.take_along_axis(f, k[..., None], -1) > 0)


def test_only_mask_voxels_get_fibres_and_bad_tensors_outside_the_mask_do_not_matter():
    d, e1 = known_tensors(np.random.default_rng(2))
    mask = np.zeros(SHAPE, bool)
    mask[1:3] = True
    d[0] = np.nan
    f = fibres_from_tensor(ImageVolume(d, [1, 1, 1]), mask)
    assert np.all(f[~mask] == 0)
    assert_same_fibres(f[mask], e1[mask])


def test_oblique_affine_gives_the_right_fibres_in_the_voxel_frame():
    r = oblique_rotation()
    aff = affine_of(r, [0.1, 0.1, 0.3], [2, 3, 4])
    d_vox, e1_vox = known_tensors(np.random.default_rng(3))
    d_scan = np.einsum("ia,...ab,jb->...ij", r, d_vox, r)
    mask = np.ones(SHAPE, bool)
    assert_same_fibres(fibres_from_tensor(ImageVolume(d_scan, [0.1, 0.1, 0.3], aff), mask, frame="scanner"), e1_vox)
    assert_same_fibres(fibres_from_tensor(ImageVolume(d_vox, [0.1, 0.1, 0.3], aff), mask, frame="voxel"), e1_vox)
    with pytest.raises(InputError, match="frame"):
        fibres_from_tensor(ImageVolume(d_scan, [0.1, 0.1, 0.3], aff), mask)
    v_scan = e1_vox @ r.T * 2.5          # any length, scanner frame
    assert_same_fibres(fibres_from_vectors(ImageVolume(v_scan, [0.1, 0.1, 0.3], aff), mask, frame="scanner"), e1_vox)


def test_bad_tensors_in_the_mask_are_counted_and_located_then_refused_or_defaulted():
    d, e1 = known_tensors(np.random.default_rng(4))
    d[0, 0, 0] = 0.0                                   # zero
    d[1, 2, 3] = np.diag([1.0, np.inf, 1.0])           # non-finite
    d[2, 1, 4] = np.diag([2.0, 1.0, -0.1])             # not positive definite
    d[3, 0, 1] = np.diag([1.0, 0.0, 0.0])              # semi-definite: also not positive definite
    vol = ImageVolume(d, [1, 1, 1])
    mask = np.ones(SHAPE, bool)
    with pytest.raises(InputError) as e:
        fibres_from_tensor(vol, mask)
    msg = str(e.value)
    assert "4 of 60 mask voxels" in msg and "on_bad" in msg
    assert "1 non-finite (at (1, 2, 3))" in msg and "1 zero (at (0, 0, 0))" in msg
    assert "2 not positive definite (at (2, 1, 4), (3, 0, 1))" in msg
    with pytest.warns(UserWarning, match="4 of 60"):
        f = fibres_from_tensor(vol, mask, on_bad="default", default_direction=(1.0, 0.0, 0.0))
    for idx in [(0, 0, 0), (1, 2, 3), (2, 1, 4), (3, 0, 1)]:
        np.testing.assert_array_equal(f[idx], [1.0, 0.0, 0.0])
    good = np.ones(SHAPE, bool)
    for idx in [(0, 0, 0), (1, 2, 3), (2, 1, 4), (3, 0, 1)]:
        good[idx] = False
    assert_same_fibres(f[good], e1[good])


def test_grids_of_different_shape_or_spacing_are_refused_or_resampled():
    rng = np.random.default_rng(5)
    q = random_rotations(1, rng)[0]
    d = np.broadcast_to(q @ np.diag([3.0, 1.0, 0.5]) @ q.T, (4, 4, 4, 3, 3)).copy()
    tens = ImageVolume(d, [0.2, 0.2, 0.2])
    fine = ImageVolume(np.ones((8, 8, 8), np.uint8), [0.1, 0.1, 0.1])
    with pytest.raises(InputError, match="resample=True"):
        fibres_from_tensor(tens, fine)
    with pytest.raises(InputError, match="mask shape"):
        fibres_from_tensor(tens, np.ones((8, 8, 8), bool))
    f = fibres_from_tensor(tens, fine, resample=True)
    assert f.shape == (8, 8, 8, 3)
    assert_same_fibres(f, np.broadcast_to(q[:, 0], f.shape))
    # a rotated mask grid: the fibres come out in ITS voxel frame
    r = oblique_rotation()
    rot = ImageVolume(np.ones((3, 3, 3), np.uint8), [0.1, 0.1, 0.1], affine_of(r, [0.1] * 3, [0.2, 0.2, 0.2]))
    g = fibres_from_tensor(tens, rot, resample=True)
    assert_same_fibres(g, np.broadcast_to(r.T @ q[:, 0], g.shape))


def test_vectors_with_random_signs_do_not_cancel_when_resampled_or_smoothed():
    rng = np.random.default_rng(6)
    n = np.array([0.3, -0.4, 0.866])
    n /= np.linalg.norm(n)
    signs = rng.choice([-1.0, 1.0], size=(6, 6, 6, 1))
    vol = ImageVolume(signs * n, [0.2, 0.2, 0.2])
    fine = ImageVolume(np.ones((12, 12, 12), np.uint8), [0.1, 0.1, 0.1])
    assert_same_fibres(fibres_from_vectors(vol, fine, resample=True), np.broadcast_to(n, (12, 12, 12, 3)))
    assert_same_fibres(fibres_from_vectors(vol, np.ones((6, 6, 6), bool), smooth=0.3),
                       np.broadcast_to(n, (6, 6, 6, 3)))
    z = vol.data.copy()
    z[2, 2, 2] = 0.0
    with pytest.raises(InputError, match=r"1 zero \(at \(2, 2, 2\)\)"):
        fibres_from_vectors(ImageVolume(z, [0.2] * 3), np.ones((6, 6, 6), bool))


def test_smoothing_pulls_a_noisy_field_towards_its_mean_direction():
    rng = np.random.default_rng(7)
    n = np.array([0.0, 0.6, 0.8])
    noisy = n + 0.35 * rng.standard_normal((10, 10, 10, 3))
    noisy /= np.linalg.norm(noisy, axis=-1, keepdims=True)
    noisy *= rng.choice([-1.0, 1.0], size=(10, 10, 10, 1))
    mask = np.ones((10, 10, 10), bool)
    before = np.abs(noisy @ n).mean()
    after = np.abs(smooth_directions(noisy, mask, 0.2, (0.1, 0.1, 0.1)) @ n).mean()
    assert before < 0.95 and after > 0.995


def test_dwi_fit_on_a_simulated_signal_recovers_the_tensor_direction_and_fa():
    # the real gradient table of small_64D; the signal S0 exp(-b g.D.g) of known tensors (mm^2/s)
    bvals = np.loadtxt(DWI / "small_64D.bval")
    bvecs = np.loadtxt(DWI / "small_64D.bvec")
    rng = np.random.default_rng(8)
    d, e1 = known_tensors(rng, shape=(3, 3, 2), evals=(1.7e-3, 0.4e-3, 0.3e-3))
    g = np.nan_to_num(bvecs if bvecs.shape[1] == 3 else bvecs.T)   # the b0 row is NaN in the file
    sig = 1000.0 * np.exp(-bvals * np.einsum("ni,...ij,nj->...n", g, d, g))
    fib, fa = fibres_from_dwi(ImageVolume(sig, [0.2, 0.2, 0.2]), bvals, bvecs, np.ones((3, 3, 2), bool),
                              return_fa=True)
    assert_same_fibres(fib, e1, atol=1e-6)
    l1, l2, l3 = 1.7, 0.4, 0.3
    fa_exact = np.sqrt(0.5 * ((l1 - l2) ** 2 + (l2 - l3) ** 2 + (l3 - l1) ** 2) / (l1 ** 2 + l2 ** 2 + l3 ** 2))
    np.testing.assert_allclose(fa, fa_exact, atol=1e-6)


@pytest.mark.parametrize("name, frame", [("small_25", None), ("small_64D", "voxel")])
def test_dipy_tensor_fit_on_the_real_dwi_gives_fa_and_directions_in_range(name, frame):
    from dipy.core.gradients import gradient_table
    from dipy.reconst.dti import TensorModel

    vol = read_volume(DWI / f"{name}.nii.gz")
    bval, bvec = DWI / f"{name}.bval", DWI / f"{name}.bvec"
    data = vol.data.astype(float)
    mask = data[..., 0] > 0.3 * np.percentile(data[..., 0], 90)    # b0 above the background
    fib, fa = fibres_from_dwi(vol, bval, bvec, mask, frame=frame, on_bad="default", return_fa=True)
    assert fib.shape == (*vol.shape, 3) and fa.shape == vol.shape
    np.testing.assert_allclose(np.linalg.norm(fib[mask], axis=-1), 1.0, atol=1e-12)
    assert np.all(fib[~mask] == 0) and np.all(fa[~mask] == 0)
    assert 0.0 <= fa[mask].min() and fa[mask].max() <= 1.0
    # against dipy's own fit (the b-vectors are in the voxel frame for both files)
    b = np.nan_to_num(np.loadtxt(bvec))
    b = b if b.shape[1] == 3 else b.T
    norm = np.linalg.norm(b, axis=1, keepdims=True)
    b = np.divide(b, norm, out=np.zeros_like(b), where=norm > 0)   # the 4-digit vectors made unit, as the reader does
    gt = gradient_table(np.loadtxt(bval), bvecs=b)
    ref = TensorModel(gt).fit(data, mask=mask)
    ok = mask & np.all(ref.evals > 0, axis=-1)
    np.testing.assert_allclose(fa[ok], ref.fa[ok], atol=1e-10)
    assert_same_fibres(fib[ok], ref.evecs[ok][..., 0], atol=1e-8)
    if name == "small_25":   # the dataset README: FA 0.19-0.87
        assert 0.15 < np.median(fa[ok]) < 0.9 and fa[ok].max() > 0.5


def test_fractional_anisotropy_limits():
    np.testing.assert_allclose(fractional_anisotropy([[1, 1, 1], [1, 0, 0], [0, 0, 0]]), [0.0, 1.0, 0.0])


def test_phantom_fibres_survive_a_tensor_round_trip_through_an_oblique_nifti(tmp_path):
    """calf phantom fibres n -> D = 1.7e-3 n n^T + 0.3e-3 (I - n n^T) in the scanner frame of an oblique
    header -> NIfTI file (6 components, NIfTI order) -> read -> fibres_from_tensor(frame="scanner") -> n."""
    import nibabel as nib

    from myoscale.imaging import calf_phantom

    labels, n, table = calf_phantom(shape=(12, 10, 16), seed=2)
    muscle = table.mask(labels, "muscle")
    r = oblique_rotation()
    n_scan = n @ r.T
    d = 1.4e-3 * n_scan[..., :, None] * n_scan[..., None, :] + 0.3e-3 * np.eye(3)
    d[~muscle] = 0.0                                   # no tensor outside muscle: must not matter
    aff_mm = affine_of(r, labels.spacing * 10.0, [5.0, -3.0, 2.0])
    nib.save(nib.Nifti1Image(pack(d, "nifti").astype(np.float32), aff_mm), tmp_path / "dti.nii.gz")
    tens = read_volume(tmp_path / "dti.nii.gz")
    np.testing.assert_allclose(tens.spacing, labels.spacing, rtol=1e-6)
    f = fibres_from_tensor(tens, muscle, frame="scanner")
    assert_same_fibres(f[muscle], n[muscle], atol=1e-6)  # float32 storage
    assert np.all(f[~muscle] == 0)


def test_a_mask_volume_on_the_same_grid_needs_no_resampling():
    d, e1 = known_tensors(np.random.default_rng(9))
    aff = affine_of(oblique_rotation(), [0.1, 0.1, 0.3], [1, 1, 1])
    tens = ImageVolume(d, [0.1, 0.1, 0.3], aff)
    mask = ImageVolume(np.ones(SHAPE, np.uint8), [0.1, 0.1, 0.3], aff)
    f = fibres_from_tensor(tens, mask, frame="voxel")       # resample=False: the grids are the same
    np.testing.assert_array_equal(f, fibres_from_tensor(tens, np.ones(SHAPE, bool), frame="voxel"))
    assert_same_fibres(f, e1)
