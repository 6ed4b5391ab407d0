"""Fibre direction fields from diffusion data (SPEC.md §9.1; issue #13).

SPEC.md §9.1: at muscle nodes the fibre direction is the eigenvector of the DTI
tensor with the largest eigenvalue (sign irrelevant); tissues without fibres get
none (zero vectors). Three sources, one pipeline:

* :func:`fibres_from_tensor`: a tensor volume, 6 components or 3 x 3 per voxel;
* :func:`fibres_from_vectors`: a fibre-vector volume (treated through its
  dyadic n n^T, so opposite signs never cancel);
* :func:`fibres_from_dwi`: diffusion-weighted images with b-values/b-vectors,
  fitted with dipy's ``TensorModel`` (extra ``images``); also the FA.

Frames (see :mod:`myoscale.imaging.volume`): ``frame`` says which frame the
tensor components / vectors / b-vectors are expressed in: ``"voxel"`` (the
image axes, as FSL's dtifit and bvecs) or ``"scanner"`` (the affine's frame).
It may be left out only when the volume's affine is axis-aligned with positive
axes (R = I, both frames coincide): an oblique or flipped header must never
silently give wrong fibres. The result is always in the voxel frame of the
output grid (the mask's when the mask is an ImageVolume, else the data's).

Grids: a mask given as an ImageVolume on another grid (shape, spacing or affine)
is refused unless ``resample=True``, which interpolates the tensors (scanner
frame, trilinear; a convex combination of positive-definite tensors stays
positive definite) onto the mask's voxel centres.

Bad voxels (inside the mask): zero, non-finite and not positive-definite
tensors (zero or non-finite vectors) are counted and located; ``on_bad="refuse"``
(default) raises InputError listing them, ``on_bad="default"`` gives them
``default_direction`` (voxel frame, default (0, 0, 1): the long axis) and warns.

``smooth`` (cm): Gaussian smoothing of the direction field, sign-free (the
dyadic n n^T is smoothed over the mask and its principal eigenvector taken).

Memory: about 200 bytes per voxel of the mask (3 x 3 tensors, eigen-
decompositions, the output), checked against the memory budget first.
"""
from __future__ import annotations

import warnings
from typing import Optional, Tuple

import numpy as np

from .. import _validate
from ..errors import InputError
from .volume import ImageVolume, rotation_of, same_grid, resample_like

__all__ = ["fibres_from_tensor", "fibres_from_vectors", "fibres_from_dwi", "smooth_directions",
           "fractional_anisotropy", "COMPONENT_ORDERS"]

#: Orders of the 6 independent components of a symmetric tensor.
COMPONENT_ORDERS = {
    "nifti": ("xx", "xy", "yy", "xz", "yz", "zz"),    # NIfTI SYMMATRIX (lower triangle, row-wise) = dipy
    "fsl": ("xx", "xy", "xz", "yy", "yz", "zz"),      # FSL dtifit --save_tensor (upper triangle)
    "mrtrix": ("xx", "yy", "zz", "xy", "xz", "yz"),   # MRtrix3
}
_AXIS = {"x": 0, "y": 1, "z": 2}
_BYTES_PER_VOXEL = 200.0


def _full_tensor(data: np.ndarray, components: str) -> np.ndarray:
    if data.shape[3:] == (3, 3):
        d = np.asarray(data, dtype=np.float64)
        with np.errstate(invalid="ignore", over="ignore"):
            asym = np.abs(d - np.swapaxes(d, -1, -2)).max(axis=(-1, -2)) > 1e-6 * np.abs(d).max(axis=(-1, -2))
        if asym.any():
            raise InputError(f"tensors: {int(asym.sum())} voxels hold a non-symmetric 3 x 3 tensor "
                             "(a diffusion tensor is symmetric; check the component layout)")
        return d
    if data.shape[3:] != (6,):
        raise InputError(f"tensors must have 6 components or 3 x 3 per voxel, got data shape {data.shape}")
    order = COMPONENT_ORDERS[_validate.choice("components", components, tuple(COMPONENT_ORDERS))]
    out = np.empty((*data.shape[:3], 3, 3))
    for c, name in enumerate(order):
        i, j = _AXIS[name[0]], _AXIS[name[1]]
        out[..., i, j] = data[..., c]
        out[..., j, i] = data[..., c]
    return out


def _frame_rotation(name: str, vol: ImageVolume, frame: Optional[str]) -> np.ndarray:
    """R taking the data's frame to the scanner frame (identity for scanner-frame data)."""
    r = rotation_of(vol.affine)
    if frame is None:
        if not np.allclose(r, np.eye(3), atol=1e-9):
            raise InputError(f"frame: the affine of {name} is not axis-aligned (R = {np.round(r, 4).tolist()}); "
                             "say which frame its directions are in: frame='voxel' or frame='scanner'")
        return np.eye(3)
    frame = _validate.choice("frame", frame, ("voxel", "scanner"))
    return r if frame == "voxel" else np.eye(3)


def _mask_and_grid(mask, vol: ImageVolume, resample) -> Tuple[np.ndarray, ImageVolume]:
    """(bool mask on the output grid, the output grid)."""
    resample = _validate.flag("resample", resample)
    if isinstance(mask, ImageVolume):
        m = np.asarray(mask.data)
        if m.ndim != 3 or m.dtype.kind not in "biu":
            raise InputError(f"mask must be a boolean or integer (nx, ny, nz) volume, got {m.dtype} {m.shape}")
        if same_grid(mask, vol):
            return m != 0, vol
        if not resample:
            raise InputError(f"mask grid (shape {mask.shape}, spacing {mask.spacing.tolist()} cm) differs from "
                             f"the direction data's (shape {vol.shape}, spacing {vol.spacing.tolist()} cm, or "
                             "their affines); pass resample=True to interpolate the data onto the mask's grid")
        return m != 0, mask
    m = np.asarray(mask)
    if m.dtype.kind not in "biu":
        raise InputError(f"mask must be a boolean or integer array, got dtype {m.dtype}")
    if m.shape != vol.shape:
        raise InputError(f"mask shape {m.shape} differs from the direction data's grid {vol.shape}; pass an "
                         "ImageVolume mask (with its spacing) to resample, or a mask of the same shape")
    return m != 0, vol


def _pipeline(vol: ImageVolume, tensors_at, r_in: np.ndarray, mask, *, resample, on_bad, default_direction,
              smooth, check_pd: bool, what: str) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Common tail: resample, rotate into the output voxel frame, check, eigen-decompose.

    ``tensors_at(sel)``: the (n, 3, 3) tensors of the voxels ``sel`` (bool, vol's grid) in the
    data's frame, or of the whole grid (..., 3, 3) for ``sel=None``; ``r_in``: data frame ->
    scanner frame. Returns (fibres (nx, ny, nz, 3), eigenvalues (n_mask, 3) ascending, mask).
    """
    on_bad = _validate.choice("on_bad", on_bad, ("refuse", "default"))
    default = _validate.array("default_direction", default_direction, shape=(3,))
    if np.linalg.norm(default) == 0:
        raise InputError("default_direction must be a non-zero vector")
    default = default / np.linalg.norm(default)
    m, grid = _mask_and_grid(mask, vol, resample)
    if not m.any():
        raise InputError("mask selects no voxel")
    n = int(m.sum())
    _validate.memory(f"fibre field of {n} voxels", float(n) * _BYTES_PER_VOXEL + float(np.prod(grid.shape)) * 24.0)
    r_out = rotation_of(grid.affine)
    if grid is vol:   # same grid: only the mask's voxels are touched
        d = np.array(tensors_at(m), dtype=np.float64)
        q = r_out.T @ r_in                      # data frame -> output voxel frame
        if not np.array_equal(q, np.eye(3)):
            with np.errstate(invalid="ignore", over="ignore"):
                d = q @ d @ q.T
    else:
        _validate.memory("resampled tensors", float(np.prod(vol.shape) + np.prod(grid.shape)) * 3 * 72.0)
        with np.errstate(invalid="ignore", over="ignore"):
            scanner = r_in @ np.asarray(tensors_at(None), dtype=np.float64) @ r_in.T
        src = ImageVolume(scanner.reshape(*vol.shape, 9), vol.spacing, vol.affine, vol.source)
        res = resample_like(src, grid, kind="intensity").data.reshape(*grid.shape, 3, 3)
        with np.errstate(invalid="ignore", over="ignore"):
            d = r_out.T @ res[m] @ r_out         # voxel frame of the output grid
    idx = np.argwhere(m)
    nonfinite = ~np.all(np.isfinite(d), axis=(1, 2))
    d[nonfinite] = 0.0
    zero = ~nonfinite & np.all(d == 0.0, axis=(1, 2))
    w, v = np.linalg.eigh(d)
    notpd = ~nonfinite & ~zero & (w[:, 0] <= 0.0) if check_pd else np.zeros(n, dtype=bool)
    bad = nonfinite | zero | notpd
    e1 = v[:, :, 2]
    if bad.any():
        parts = []
        for name, sel in (("non-finite", nonfinite), ("zero", zero), ("not positive definite", notpd)):
            if sel.any():
                where = ", ".join(str(tuple(int(i) for i in p)) for p in idx[sel][:5])
                parts.append(f"{int(sel.sum())} {name} (at {where}{' ...' if sel.sum() > 5 else ''})")
        msg = (f"{what}: {int(bad.sum())} of {n} mask voxels have no usable direction: {'; '.join(parts)}")
        if on_bad == "refuse":
            raise InputError(msg + f"; pass on_bad='default' to give them default_direction {default.tolist()}")
        warnings.warn(msg + f"; they get default_direction {default.tolist()} (voxel frame)", stacklevel=3)
        e1[bad] = default
        w[bad] = 0.0
    out = np.zeros((*grid.shape, 3))
    out[m] = _canonical_sign(e1)
    if smooth is not None:
        out = smooth_directions(out, m, smooth, grid.spacing)
    return out, w, m


def _canonical_sign(e: np.ndarray) -> np.ndarray:
    """n and -n are the same fibre: return the one whose largest |component| is positive."""
    k = np.argmax(np.abs(e), axis=-1)
    s = np.sign(np.take_along_axis(e, k[..., None], axis=-1))
    s[s == 0] = 1.0
    return e * s


def _as_volume(name: str, vol, trailing: Tuple[int, ...] = ()) -> ImageVolume:
    if not isinstance(vol, ImageVolume):
        raise InputError(f"{name} must be an ImageVolume (data with its spacing and affine), got "
                         f"{type(vol).__name__}")
    if vol.data.dtype.kind not in "iuf":
        raise InputError(f"{name} must hold real numbers, got dtype {vol.data.dtype}")
    return vol


def fibres_from_tensor(tensors: ImageVolume, mask, *, components: str = "nifti", frame: Optional[str] = None,
                       on_bad: str = "refuse", default_direction=(0.0, 0.0, 1.0), resample=False,
                       smooth=None) -> np.ndarray:
    """Fibre directions (nx, ny, nz, 3), unit at mask voxels and zero elsewhere (voxel frame).

    ``tensors``: ImageVolume with data (nx, ny, nz, 6) (order ``components``, one of
    :data:`COMPONENT_ORDERS`, default NIfTI's lower triangle xx, xy, yy, xz, yz, zz) or
    (nx, ny, nz, 3, 3). ``mask``: boolean (nx, ny, nz) array on the tensor grid, or an
    ImageVolume (nonzero = fibres) on any grid (see ``resample``). The principal
    eigenvector (numpy.linalg.eigh, vectorized over voxels), sign-free (returned with
    its largest component positive). See the module docstring for ``frame``,
    ``on_bad``, ``default_direction``, ``resample`` and ``smooth``.
    """
    vol = _as_volume("tensors", tensors)
    if vol.data.shape[3:] not in ((6,), (3, 3)):
        raise InputError(f"tensors must have 6 components or 3 x 3 per voxel, got data shape {vol.data.shape}")
    r = _frame_rotation("tensors", vol, frame)

    def tensors_at(sel):
        return _full_tensor(vol.data if sel is None else vol.data[sel][:, None, None], components).reshape(
            (*vol.shape, 3, 3) if sel is None else (-1, 3, 3))

    out, _, _ = _pipeline(vol, tensors_at, r, mask, resample=resample, on_bad=on_bad,
                          default_direction=default_direction, smooth=smooth, check_pd=True, what="tensors")
    return out


def fibres_from_vectors(vectors: ImageVolume, mask, *, frame: Optional[str] = None, on_bad: str = "refuse",
                        default_direction=(0.0, 0.0, 1.0), resample=False, smooth=None) -> np.ndarray:
    """Unit fibre directions (nx, ny, nz, 3) from a vector volume (nx, ny, nz, 3), voxel frame.

    The vectors need not be unit or sign-consistent: each is taken through its
    dyadic v v^T (resampling and smoothing stay sign-free). Zero and non-finite
    vectors in the mask are bad voxels (``on_bad``). Arguments as
    :func:`fibres_from_tensor`.
    """
    vol = _as_volume("vectors", vectors)
    if vol.data.shape[3:] != (3,):
        raise InputError(f"vectors must have 3 components per voxel, got data shape {vol.data.shape}")
    r = _frame_rotation("vectors", vol, frame)

    def tensors_at(sel):
        v = np.asarray(vol.data if sel is None else vol.data[sel], dtype=np.float64)
        with np.errstate(invalid="ignore", over="ignore"):
            return v[..., :, None] * v[..., None, :]

    out, _, _ = _pipeline(vol, tensors_at, r, mask, resample=resample, on_bad=on_bad,
                          default_direction=default_direction, smooth=smooth, check_pd=False, what="vectors")
    return out


def fibres_from_dwi(dwi: ImageVolume, bvals, bvecs, mask, *, frame: Optional[str] = None, b0_threshold=50.0,
                    on_bad: str = "refuse", default_direction=(0.0, 0.0, 1.0), resample=False, smooth=None,
                    return_fa=False):
    """Fibre directions from diffusion-weighted images via dipy's tensor fit.

    ``dwi``: ImageVolume (nx, ny, nz, n) of n diffusion-weighted images; ``bvals`` (n,)
    s/mm^2 and ``bvecs`` (n, 3) or (3, n) (arrays, or paths of FSL-style text
    files), in ``frame``. ``mask``: as :func:`fibres_from_tensor`; the fit runs only
    on the mask's voxels (on the DWI grid). Returns fibres (nx, ny, nz, 3), or
    (fibres, fa) with ``return_fa=True``: the fractional anisotropy
    (:func:`fractional_anisotropy` of the fitted eigenvalues; 0 outside the mask).
    """
    from .io import _optional

    _optional("dipy", "fitting tensors to diffusion-weighted images")
    from dipy.core.gradients import gradient_table
    from dipy.reconst.dti import TensorModel

    vol = _as_volume("dwi", dwi)
    if vol.data.ndim != 4:
        raise InputError(f"dwi must be (nx, ny, nz, n) diffusion-weighted images, got data shape {vol.data.shape}")
    n_dir = vol.data.shape[3]
    bvals = _read_table("bvals", bvals).ravel()
    bvecs = _read_table("bvecs", bvecs, finite=False)
    if bvecs.shape == (3, n_dir) and n_dir != 3:
        bvecs = bvecs.T
    if bvals.shape != (n_dir,) or bvecs.shape != (n_dir, 3):
        raise InputError(f"bvals/bvecs: need {n_dir} b-values and {n_dir} x 3 b-vectors for dwi of "
                         f"{n_dir} images, got {bvals.shape} and {bvecs.shape}")
    b0 = _validate.nonnegative("b0_threshold", b0_threshold)
    return_fa = _validate.flag("return_fa", return_fa)
    if np.any(bvals < 0):
        raise InputError(f"bvals must be >= 0, got min {bvals.min()}")
    low = bvals <= b0
    bvecs[low] = np.where(np.isfinite(bvecs[low]), bvecs[low], 0.0)  # b0 rows may carry NaN (e.g. dipy's files)
    if not np.all(np.isfinite(bvecs)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(bvecs), axis=1))[0])
        raise InputError(f"bvecs: row {bad} (b = {bvals[bad]}) is not finite")
    if int(np.sum(bvals > b0)) < 6:
        raise InputError(f"bvals: a tensor fit needs >= 6 diffusion-weighted images above b0_threshold {b0}, "
                         f"got {int(np.sum(bvals > b0))}")
    r = _frame_rotation("dwi", vol, frame)
    m_fit, grid = _mask_and_grid(mask, vol, resample)
    if grid is not vol:  # fit where the resampled mask will look: the DWI voxels nearest to mask voxels, dilated
        back = resample_like(ImageVolume(m_fit.astype(np.uint8), grid.spacing, grid.affine), vol, kind="labels").data
        from scipy import ndimage

        m_fit = ndimage.binary_dilation(back != 0, iterations=1)
    if not m_fit.any():
        raise InputError("mask selects no voxel")
    _validate.memory(f"tensor fit of {int(m_fit.sum())} voxels", float(m_fit.sum()) * 8.0 * (n_dir + 40))
    nonzero = np.linalg.norm(bvecs, axis=1) > 0
    unit = bvecs.copy()
    unit[nonzero] /= np.linalg.norm(bvecs[nonzero], axis=1)[:, None]
    gtab = gradient_table(bvals, bvecs=unit, b0_threshold=b0)
    data = np.asarray(vol.data, dtype=np.float64)
    fit = TensorModel(gtab).fit(data, mask=m_fit)
    q = np.asarray(fit.quadratic_form, dtype=np.float64)

    def tensors_at(sel):
        return q if sel is None else q[sel]

    out, w, m = _pipeline(vol, tensors_at, r, mask, resample=resample, on_bad=on_bad,
                          default_direction=default_direction, smooth=smooth, check_pd=True, what="dwi tensors")
    if not return_fa:
        return out
    fa = np.zeros(out.shape[:3])
    fa[m] = fractional_anisotropy(w)
    return out, fa


def _read_table(name: str, value, finite: bool = True) -> np.ndarray:
    import os

    if isinstance(value, (str, os.PathLike)):
        if not os.path.isfile(value):
            raise InputError(f"{name}: file {os.fspath(value)!r} does not exist")
        try:
            value = np.loadtxt(value, ndmin=2)
        except ValueError as e:
            raise InputError(f"{name}: cannot read {os.fspath(value)!r} as a table of numbers: {e}") from e
    return _validate.array(name, value, finite=finite)


def fractional_anisotropy(eigenvalues) -> np.ndarray:
    """FA = sqrt(1/2) sqrt((l1-l2)^2 + (l2-l3)^2 + (l3-l1)^2) / sqrt(l1^2 + l2^2 + l3^2) per row of (n, 3); 0 for 0."""
    w = _validate.array("eigenvalues", eigenvalues, shape=(None, 3))
    num = np.sqrt(0.5 * ((w[:, 0] - w[:, 1]) ** 2 + (w[:, 1] - w[:, 2]) ** 2 + (w[:, 2] - w[:, 0]) ** 2))
    den = np.sqrt((w ** 2).sum(axis=1))
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0)


def smooth_directions(fibres, mask, sigma, spacing) -> np.ndarray:
    """Sign-free Gaussian smoothing of a direction field over a mask.

    ``fibres`` (nx, ny, nz, 3) (voxel frame), ``mask`` bool (nx, ny, nz), ``sigma`` (cm,
    > 0), ``spacing`` (3,) cm. The dyadic n n^T is smoothed by normalized convolution
    over the mask (scipy.ndimage.gaussian_filter of mask * n n^T divided by that of
    the mask) and its principal eigenvector returned at mask voxels (zero elsewhere).
    Memory: about 100 bytes per voxel of the grid.
    """
    from scipy import ndimage

    f = _validate.array("fibres", fibres)
    if f.ndim != 4 or f.shape[3] != 3:
        raise InputError(f"fibres must be (nx, ny, nz, 3), got shape {f.shape}")
    m = np.asarray(mask)
    if m.shape != f.shape[:3] or m.dtype.kind not in "biu":
        raise InputError(f"mask must be a boolean (nx, ny, nz) array matching fibres {f.shape[:3]}, got "
                         f"{m.dtype} {m.shape}")
    m = m != 0
    s = _validate.positive("sigma", sigma)
    sp = _validate.array("spacing", spacing, shape=(3,))
    if np.any(sp <= 0):
        raise InputError(f"spacing must be > 0, got {sp.tolist()}")
    _validate.memory("smoothed direction field", float(m.size) * 100.0)
    sig = s / sp
    weight = ndimage.gaussian_filter(m.astype(np.float64), sig, mode="nearest")
    dyad = np.zeros((int(m.sum()), 3, 3))
    fm = f[m]
    for i in range(3):          # the 6 components of the dyadic, each smoothed over the whole grid
        for j in range(i, 3):
            g = np.zeros(m.shape)
            g[m] = fm[:, i] * fm[:, j]
            sm = ndimage.gaussian_filter(g, sig, mode="nearest")[m] / weight[m]
            dyad[:, i, j] = dyad[:, j, i] = sm
    _, v = np.linalg.eigh(dyad)
    out = np.zeros_like(f)
    e1 = v[:, :, 2]
    zero = np.linalg.norm(fm, axis=1) == 0
    e1[zero] = 0.0
    out[m] = _canonical_sign(e1)
    return out
