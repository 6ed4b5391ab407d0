"""The image volume of the image-based models (SPEC.md §9.1) and its frames.

Two frames (SPEC.md §0: lengths in cm):

* the **voxel frame**: axes along the array's index axes (i, j, k), lengths in
  cm (``spacing``); voxel (i, j, k) has its centre at ``(i, j, k) * spacing``
  (plus an ``origin`` a model may add). Nodes of a :class:`myoscale.model.VoxelModel`
  live here, and every fibre field this package returns is expressed here.
* the **scanner frame**: the file's own physical frame (NIfTI: RAS; DICOM: the
  patient's LPS), reached with ``affine`` (4 x 4, voxel index -> scanner, cm).
  Its linear part is ``R @ diag(spacing)`` with ``R`` orthogonal (a rotation,
  possibly with a reflection; oblique scans have R != I).

Direction data (fibre vectors, DTI tensors, b-vectors) expressed in the scanner
frame are rotated into the voxel frame with :func:`to_voxel_frame` (``d = R^T v``,
tensors ``R^T D R``); an oblique header therefore never silently gives wrong
fibres. Sheared affines (R not orthogonal) are refused: the voxel frame is not
Cartesian there.

Memory: an ImageVolume holds its ``data`` array (as read: e.g. 1 byte per voxel
for uint8 labels, 8 per voxel and component for float64) plus 200 bytes.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from .. import _validate
from ..errors import InputError

__all__ = ["ImageVolume", "to_voxel_frame", "rotation_of", "crop", "downsample", "resample_like",
           "same_grid"]

_ORTHO_TOL = 1e-6


def _spacing(name: str, spacing) -> np.ndarray:
    s = _validate.array(name, spacing, ndim=1)
    if s.shape != (3,):
        raise InputError(f"{name} must be 3 voxel sizes (sx, sy, sz) in cm, got shape {s.shape}")
    if np.any(s <= 0):
        raise InputError(f"{name} must be > 0 in every direction (cm), got {s.tolist()}")
    return s


def _affine(name: str, affine) -> np.ndarray:
    a = _validate.array(name, affine, shape=(4, 4))
    if not np.allclose(a[3], [0.0, 0.0, 0.0, 1.0]):
        raise InputError(f"{name} must have last row (0, 0, 0, 1), got {a[3].tolist()}")
    if abs(np.linalg.det(a[:3, :3])) < 1e-300:
        raise InputError(f"{name} is singular (a voxel axis has zero length)")
    return a


@dataclass
class ImageVolume:
    """An image volume: ``data`` in voxel-index order, ``spacing`` (cm), ``affine``, ``source``.

    * ``data``: (nx, ny, nz) array (labels or intensities), or (nx, ny, nz, ...)
      for per-voxel vectors, tensors, diffusion-weighted series or colour channels.
    * ``spacing``: (3,) voxel sizes in cm (SPEC.md §0).
    * ``affine``: (4, 4) voxel index -> scanner frame (cm); its column norms are
      ``spacing``. Default: ``diag(spacing, 1)`` (the two frames coincide).
    * ``source``: where the volume came from (a path, "phantom", ...).

    A 2D image is stored as (nx, ny, 1). Construction checks shapes, that the
    spacing is positive and finite and that it agrees with the affine's column
    norms (to 1e-6 relative).
    """

    data: np.ndarray
    spacing: np.ndarray
    affine: Optional[np.ndarray] = None
    source: str = ""

    def __post_init__(self):
        data = np.asarray(self.data)
        if data.dtype.kind not in "biuf":
            raise InputError(f"ImageVolume data must be a numeric array, got dtype {data.dtype}")
        if data.ndim == 2:
            data = data[:, :, None]
        if data.ndim < 3:
            raise InputError(f"ImageVolume data must be (nx, ny, nz[, ...]), got shape {data.shape}")
        if min(data.shape[:3]) < 1:
            raise InputError(f"ImageVolume data is empty: shape {data.shape}")
        self.data = data
        self.spacing = _spacing("spacing", self.spacing)
        if self.affine is None:
            self.affine = np.diag([*self.spacing, 1.0])
        else:
            self.affine = _affine("affine", self.affine)
            norms = np.linalg.norm(self.affine[:3, :3], axis=0)
            if not np.allclose(norms, self.spacing, rtol=1e-6, atol=0.0):
                raise InputError(f"spacing {self.spacing.tolist()} cm disagrees with the affine's column norms "
                                 f"{norms.tolist()} cm")
        if not isinstance(self.source, str):
            raise InputError(f"source must be a string, got {type(self.source).__name__}")

    @property
    def shape(self) -> Tuple[int, int, int]:
        """The grid (nx, ny, nz)."""
        return tuple(int(n) for n in self.data.shape[:3])

    @property
    def rotation(self) -> np.ndarray:
        """R = affine[:3, :3] diag(1/spacing): voxel-frame axes in the scanner frame (columns)."""
        return rotation_of(self.affine)

    def with_spacing(self, spacing) -> "ImageVolume":
        """The same data with the voxel sizes overridden (cm); the affine keeps its directions and origin."""
        s = _spacing("spacing", spacing)
        a = self.affine.copy()
        a[:3, :3] = self.rotation * s[None, :]
        return ImageVolume(self.data, s, a, self.source)

    def centres(self) -> np.ndarray:
        """Voxel-frame centres (nx, ny, nz, 3) in cm: index * spacing."""
        idx = np.indices(self.shape, dtype=np.float64)
        return np.moveaxis(idx, 0, -1) * self.spacing


def rotation_of(affine) -> np.ndarray:
    """The orthogonal part R of an affine (columns: unit voxel axes in the scanner frame).

    Orthogonal to round-off (the polar factor of the normalized columns). Refuses sheared affines (R^T R != I to 1e-6): their voxel frame is not Cartesian.
    """
    a = _affine("affine", affine)
    m = a[:3, :3]
    r = m / np.linalg.norm(m, axis=0)[None, :]
    err = np.abs(r.T @ r - np.eye(3)).max()
    if err > _ORTHO_TOL:
        raise InputError(f"affine has shear (voxel axes not orthogonal: max |R^T R - I| = {err:.3g}); "
                         "resample the image onto an orthogonal grid first")
    u, _, vt = np.linalg.svd(r)
    return u @ vt  # the nearest orthogonal matrix: headers store float32 affines (R^T R = I to 1e-7 only)


def to_voxel_frame(directions, affine, *, kind: str = "vectors") -> np.ndarray:
    """Rotate scanner-frame direction data into the voxel frame of ``affine``.

    ``kind="vectors"``: ``directions`` (..., 3), d = R^T v; ``kind="tensors"``:
    (..., 3, 3), R^T D R; R = :func:`rotation_of` (affine). (A (3, 3) array is three
    vectors unless ``kind="tensors"`` says otherwise.) Lengths and eigenvalues are
    kept; zero vectors stay zero. Non-finite entries are refused.
    """
    kind = _validate.choice("kind", kind, ("vectors", "tensors"))
    r = rotation_of(affine)
    d = np.asarray(directions)
    if d.dtype.kind not in "iuf":
        raise InputError(f"directions must be a real numeric array, got dtype {d.dtype}")
    d = np.asarray(d, dtype=np.float64)
    if kind == "tensors":
        if d.ndim < 2 or d.shape[-2:] != (3, 3):
            raise InputError(f"directions must be (..., 3, 3) tensors for kind='tensors', got shape {d.shape}")
        _finite("directions", d)
        return r.T @ d @ r
    if d.ndim < 1 or d.shape[-1] != 3:
        raise InputError(f"directions must be (..., 3) vectors, got shape {d.shape}")
    _finite("directions", d)
    return d @ r  # row vectors: (R^T v)^T = v^T R


def _finite(name: str, a: np.ndarray) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        first = np.unravel_index(int(np.flatnonzero(bad.ravel())[0]), a.shape)
        raise InputError(f"{name} has {int(bad.sum())} non-finite entries (first at index "
                         f"{tuple(int(i) for i in first)})")


def _volume(name: str, vol) -> ImageVolume:
    if not isinstance(vol, ImageVolume):
        raise InputError(f"{name} must be an ImageVolume, got {type(vol).__name__}")
    return vol


def same_grid(a: ImageVolume, b: ImageVolume) -> bool:
    """True when two volumes share shape and affine (to 1e-9 cm): their voxels coincide."""
    _volume("a", a)
    _volume("b", b)
    return a.shape == b.shape and np.allclose(a.affine, b.affine, rtol=0.0, atol=1e-9)


def crop(vol: ImageVolume, lower, upper) -> ImageVolume:
    """The sub-volume of voxel indices lower <= (i, j, k) < upper (the affine's origin moves with it).

    ``lower``/``upper``: 3 integers each, 0 <= lower < upper <= shape.
    """
    vol = _volume("vol", vol)
    lo = _index3("lower", lower)
    hi = _index3("upper", upper)
    shape = np.array(vol.shape)
    if np.any(lo < 0) or np.any(hi > shape) or np.any(lo >= hi):
        raise InputError(f"crop box lower {lo.tolist()} / upper {hi.tolist()} must satisfy "
                         f"0 <= lower < upper <= shape {shape.tolist()}")
    data = vol.data[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]].copy()
    a = vol.affine.copy()
    a[:3, 3] = vol.affine[:3, :3] @ lo + vol.affine[:3, 3]
    return ImageVolume(data, vol.spacing, a, f"{vol.source} cropped [{lo.tolist()}, {hi.tolist()})")


def _index3(name: str, value) -> np.ndarray:
    a = np.asarray(value)
    if a.shape != (3,) or a.dtype.kind not in "iu":
        raise InputError(f"{name} must be 3 integers, got {value!r}")
    return a.astype(np.int64)


def downsample(vol: ImageVolume, factors, *, kind: str) -> ImageVolume:
    """A coarser volume: blocks of f_x x f_y x f_z voxels become one voxel.

    * ``kind="labels"``: each block takes its most frequent label (ties: the
      smallest label); ``kind="nearest"``: the block's centre voxel (index f//2);
      ``kind="intensity"``: the block mean (float64).
    * Voxels beyond the last whole block are dropped (the result has
      shape // factors voxels; say so in studies that compare volumes).
    * The new spacing is ``spacing * factors``; the affine's origin moves to the
      centre of the first block.

    Memory: the result, plus for ``labels`` about n_voxels x (8 + n_distinct
    labels) bytes of temporaries (checked against the memory budget).
    """
    vol = _volume("vol", vol)
    kind = _validate.choice("kind", kind, ("labels", "nearest", "intensity"))
    f = np.asarray(factors)
    if f.shape != (3,) or f.dtype.kind not in "iu" or np.any(f < 1):
        raise InputError(f"factors must be 3 integers >= 1, got {factors!r}")
    shape = np.array(vol.shape)
    nb = shape // f
    if np.any(nb < 1):
        raise InputError(f"factors {f.tolist()} exceed the volume's shape {shape.tolist()}")
    d = vol.data[: nb[0] * f[0], : nb[1] * f[1], : nb[2] * f[2]]
    extra = d.shape[3:]
    if kind == "nearest":
        out = d[f[0] // 2:: f[0], f[1] // 2:: f[1], f[2] // 2:: f[2]][: nb[0], : nb[1], : nb[2]].copy()
    else:
        blocks = d.reshape(nb[0], f[0], nb[1], f[1], nb[2], f[2], *extra)
        blocks = np.moveaxis(blocks, (1, 3, 5), (3, 4, 5)).reshape(*nb, int(np.prod(f)), *extra)
        if kind == "intensity":
            out = blocks.astype(np.float64).mean(axis=3)
        else:
            if extra:
                raise InputError(f"kind='labels' needs a scalar label volume, got data shape {vol.data.shape}")
            if d.dtype.kind not in "biu":
                raise InputError(f"kind='labels' needs integer labels, got dtype {d.dtype}")
            values = np.unique(d)
            _validate.memory("down-sampled label counts", float(blocks.size) * (8 + values.size))
            codes = np.searchsorted(values, blocks)
            counts = np.zeros((*nb, values.size), dtype=np.int32)
            for c in range(values.size):  # loop over distinct labels (a handful), not voxels
                counts[..., c] = (codes == c).sum(axis=3)
            out = values[np.argmax(counts, axis=3)].astype(d.dtype)
    a = vol.affine.copy()
    a[:3, :3] = vol.affine[:3, :3] * f[None, :]
    a[:3, 3] = vol.affine[:3, :3] @ ((f - 1) / 2.0) + vol.affine[:3, 3]
    return ImageVolume(out, vol.spacing * f, a, f"{vol.source} down-sampled x{f.tolist()} ({kind})")


def resample_like(vol: ImageVolume, target: ImageVolume, *, kind: str) -> ImageVolume:
    """``vol`` interpolated onto ``target``'s voxel centres (through both affines, scanner frame).

    ``kind="labels"``: nearest voxel (labels are never averaged); ``kind="intensity"``:
    trilinear (scipy.ndimage.map_coordinates order 1), per trailing component.
    Points outside ``vol`` take the nearest edge voxel. Direction data must be in
    the scanner frame before resampling (rotate with the affines afterwards).

    Memory: the result plus 24 bytes per target voxel of coordinates.
    """
    from scipy import ndimage

    vol = _volume("vol", vol)
    target = _volume("target", target)
    kind = _validate.choice("kind", kind, ("labels", "intensity"))
    n_t = int(np.prod(target.shape))
    extra = vol.data.shape[3:]
    _validate.memory("resampled volume", float(n_t) * (24 + 8 * int(np.prod(extra, dtype=np.int64))))
    m = np.linalg.inv(vol.affine) @ target.affine
    idx = np.indices(target.shape, dtype=np.float64).reshape(3, -1)
    coords = m[:3, :3] @ idx + m[:3, 3:4]
    order = 0 if kind == "labels" else 1
    flat = vol.data.reshape(*vol.shape, -1)
    cols = []
    for c in range(flat.shape[3]):  # per component (a handful), vectorized over voxels
        src = flat[..., c] if kind == "labels" else flat[..., c].astype(np.float64)
        if kind == "labels":
            ci = np.clip(np.floor(coords + 0.5),  # nearest voxel, halves up
                              0, np.array(vol.shape)[:, None] - 1).astype(np.int64)
            cols.append(src[ci[0], ci[1], ci[2]])
        else:
            cols.append(ndimage.map_coordinates(src, coords, order=order, mode="nearest"))
    out = np.stack(cols, axis=-1).reshape(*target.shape, *extra) if extra else cols[0].reshape(target.shape)
    return ImageVolume(out, target.spacing, target.affine, f"{vol.source} resampled onto {target.source or 'a grid'}")
