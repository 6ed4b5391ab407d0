"""Micrograph segmentation into fibre and connective-tissue phases (SPEC.md §9.3).

Pipeline (:func:`segment_micrograph`):

1. :func:`enhance_contrast` - the automated form of the dissertation's
   contrast-enhancement step (Fig 6-1b: the cell interfaces are drawn over with
   thick dark lines so that the level set separates the phases): intensities
   stretched to [0, 1] between the 1st and 99.5th percentiles, the thin boundary
   lines (bright in a laminin/fibre-border stain, dark in brightfield) picked up
   by a ridge filter (scikit-image ``sato``), thickened to ``line_width`` pixels
   and made dark, so that fibres are the bright phase.
2. :func:`chan_vese` - the Chan-Vese region-based level set of §9.3 by
   scikit-image's ``chan_vese`` (smoothed Heaviside and delta with eps = 1 pixel,
   region means updated every iteration), with §9.3's defaults: mu = 0.2 on the
   [0, 1] intensity scale (= 0.2 x 255^2 on the 0..255 scale of §9.3; the energy
   scales with intensity^2), lambda1 = lambda2 = 1, dt = 0.5; the level set is
   re-initialised to the signed distance every ``reinit_every`` = 20 iterations,
   and the run stops when fewer than ``tol`` = 0.1 % of the pixels changed sign
   since the previous re-initialisation. Fibre = the region with the higher mean.
3. :func:`fibre_instances` - individual fibres: connected components of the
   fibre phase after an erosion by ``separation`` pixels (cuts the thin bridges
   where a boundary line has a gap), grown back inside the phase.

:func:`extrude` turns the 2D pixel model into the 3D model of §9.3 (n_z layers,
normalised to the unit cube, fibre direction N = (0, 0, 1)).
:func:`segmentation_scores` compares a segmentation with reference fibre
outlines (Dice of the fibre phase, per-fibre IoU, fibre count).

Memory: about 100 bytes per pixel (float64 images and level sets of scikit-image).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Tuple

import numpy as np

from .. import _validate, errors
from ..errors import InputError
from .volume import ImageVolume

__all__ = ["enhance_contrast", "chan_vese", "segment_micrograph", "Segmentation", "fibre_instances",
           "segmentation_scores", "extrude"]

_BYTES_PER_PIXEL = 100.0


def _image2d(name: str, image) -> np.ndarray:
    if isinstance(image, ImageVolume):
        image = image.data[:, :, 0] if image.data.ndim == 3 and image.shape[2] == 1 else image.data
    a = _validate.array(name, image)
    if a.ndim != 2:
        raise InputError(f"{name} must be a 2D grey image (one channel), got shape {a.shape}")
    if min(a.shape) < 8:
        raise InputError(f"{name} must be at least 8 x 8 pixels, got {a.shape}")
    _validate.memory(f"segmentation of a {a.shape[0]} x {a.shape[1]} image", float(a.size) * _BYTES_PER_PIXEL)
    return a


def enhance_contrast(image, *, boundaries: str = "bright", line_width=3) -> np.ndarray:
    """Step 1: the contrast-enhanced image in [0, 1], fibres bright, boundary lines dark and thick.

    ``boundaries``: ``"bright"`` (fluorescent border/laminin stain) or ``"dark"``
    (brightfield: dark interfaces between bright fibres). ``line_width``: the
    thickness (pixels, odd >= 1) the boundary lines are drawn with.
    """
    from scipy import ndimage
    from skimage import filters, morphology

    u = _image2d("image", image)
    boundaries = _validate.choice("boundaries", boundaries, ("bright", "dark"))
    lw = _validate.positive_int("line_width", line_width, minimum=1)
    lo, hi = np.percentile(u, [1.0, 99.5])
    if hi <= lo:
        raise InputError("image has no contrast (its 1st and 99.5th percentiles are equal)")
    u = np.clip((u - lo) / (hi - lo), 0.0, 1.0)
    if boundaries == "dark":
        u = 1.0 - u
    ridge = filters.sato(u, sigmas=(1, 2), black_ridges=False)
    if ridge.max() > 0:
        ridge = ridge / ridge.max()
    lines = np.maximum(u, ridge)
    if lw > 1:
        lines = ndimage.grey_dilation(lines, footprint=morphology.disk(lw // 2))
    return 1.0 - lines


def chan_vese(image, *, mu=0.2, lambda1=1.0, lambda2=1.0, dt=0.5, reinit_every=20, tol=1e-3,
              max_iterations=2000) -> Tuple[np.ndarray, int, bool]:
    """Step 2: (fibre mask (bool, region of the higher mean), iterations, converged).

    SPEC.md §9.3 defaults (see the module docstring); ``image`` is rescaled to [0, 1]
    by scikit-image. ``converged`` is False when ``max_iterations`` ran out first.
    Ctrl-C raises :class:`myoscale.Interrupted` whose ``result`` holds the same triple
    for the last re-initialised level set (None before the first one).
    """
    u = _image2d("image", image)
    mu = _validate.nonnegative("mu", mu)
    lambda1 = _validate.positive("lambda1", lambda1)
    lambda2 = _validate.positive("lambda2", lambda2)
    dt = _validate.positive("dt", dt)
    every = _validate.positive_int("reinit_every", reinit_every, minimum=1)
    tol = _validate.in_range("tol", tol, 0.0, 1.0)
    max_it = _validate.positive_int("max_iterations", max_iterations, minimum=1)
    phi, inside, done, converged = "checkerboard", None, 0, False
    try:
        from scipy import ndimage
        from skimage import segmentation as sks

        while done < max_it:
            n = min(every, max_it - done)
            _, phi, _ = sks.chan_vese(u, mu=mu, lambda1=lambda1, lambda2=lambda2, dt=dt, max_num_iter=n, tol=0.0,
                                      init_level_set=phi, extended_output=True)
            now = phi > 0
            phi = ndimage.distance_transform_edt(now) - ndimage.distance_transform_edt(~now)  # re-initialise
            done += n
            changed = 1.0 if inside is None else np.mean(now != inside)
            inside = now
            if changed < tol:
                converged = True
                break
    except KeyboardInterrupt:  # Ctrl-C: stop at the last re-initialised level set
        partial = None if inside is None else (_fibre_phase(u, inside), done, False)
        raise errors.interrupted(f"chan_vese interrupted after {done} iterations; .result holds (fibre mask, "
                                 "iterations, False) of the last re-initialised level set", result=partial) from None
    return _fibre_phase(u, inside), done, converged


def _fibre_phase(u: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """The region of the higher mean intensity (all False / all True for a one-region result)."""
    if not inside.any() or inside.all():
        return inside.copy()
    return inside if u[inside].mean() >= u[~inside].mean() else ~inside


def fibre_instances(fibre_mask, *, separation=2, min_area=30) -> np.ndarray:
    """Step 3: integer labels (0 = CT) of the individual fibres of a fibre-phase mask.

    Components (4-connected) of the mask eroded by a disk of ``separation`` pixels,
    grown back by ``separation + 1`` pixels inside the mask; components smaller than
    ``min_area`` pixels are dropped.
    """
    from scipy import ndimage
    from skimage import measure, morphology
    from skimage import segmentation as sks

    m = np.asarray(fibre_mask)
    if m.ndim != 2 or m.dtype.kind != "b":
        raise InputError(f"fibre_mask must be a 2D boolean array, got {m.dtype} {m.shape}")
    sep = _validate.positive_int("separation", separation, minimum=0)
    area = _validate.positive_int("min_area", min_area, minimum=0)
    core = ndimage.binary_erosion(m, structure=morphology.disk(sep)) if sep else m
    lab = measure.label(core, connectivity=1)
    if sep:
        lab = sks.expand_labels(lab, distance=sep + 1) * m
    if area:
        sizes = np.bincount(lab.ravel())
        small = sizes < area
        small[0] = False
        lab[small[lab]] = 0
        lab = measure.label(lab > 0, connectivity=1) if small.any() else lab
    return lab


@dataclass
class Segmentation:
    """Result of :func:`segment_micrograph`.

    ``fibre`` bool (nx, ny) fibre phase; ``ct`` its complement (connective tissue);
    ``fibres`` int labels of the individual fibres (0 = CT); ``enhanced`` the
    contrast-enhanced image; ``iterations``, ``converged`` of the level set.
    """

    fibre: np.ndarray
    ct: np.ndarray
    fibres: np.ndarray
    enhanced: np.ndarray
    iterations: int
    converged: bool

    @property
    def n_fibres(self) -> int:
        return int(self.fibres.max(initial=0))


def segment_micrograph(image, *, boundaries: str = "bright", line_width=3, mu=0.2, separation=2, min_area=30,
                       max_iterations=2000) -> Segmentation:
    """Steps 1-3 on a grey micrograph (2D array or a one-slice ImageVolume)."""
    enhanced = enhance_contrast(image, boundaries=boundaries, line_width=line_width)
    fibre, iterations, converged = chan_vese(enhanced, mu=mu, max_iterations=max_iterations)
    fibres = fibre_instances(fibre, separation=separation, min_area=min_area)
    return Segmentation(fibre, ~fibre, fibres, enhanced, iterations, converged)


def segmentation_scores(fibres, reference) -> Dict[str, float]:
    """Compare fibre labels with reference fibre labels (both int (nx, ny), 0 = not a fibre).

    Returns ``dice`` (fibre phase: 2|A n B| / (|A| + |B|)), ``mean_iou`` (over the
    reference fibres, each against the predicted fibre overlapping it most; 0 when
    none), ``matched`` (fraction of reference fibres with IoU > 0.5), ``n_fibres``
    and ``n_reference``.
    """
    a = np.asarray(fibres)
    b = np.asarray(reference)
    if a.shape != b.shape or a.ndim != 2 or a.dtype.kind not in "biu" or b.dtype.kind not in "biu":
        raise InputError(f"fibres and reference must be integer label images of one shape, got "
                         f"{a.dtype} {a.shape} and {b.dtype} {b.shape}")
    a = a.astype(np.int64)
    b = b.astype(np.int64)
    pa, pb = a > 0, b > 0
    if not pb.any():
        raise InputError("reference has no fibre")
    dice = 2.0 * np.sum(pa & pb) / (pa.sum() + pb.sum())
    refs = np.unique(b[pb])
    # overlap table of (reference, predicted) pairs, vectorized with bincount
    na = int(a.max()) + 1
    pair = np.bincount(b.ravel() * na + a.ravel(), minlength=(int(b.max()) + 1) * na).reshape(-1, na)
    size_a = np.bincount(a.ravel(), minlength=na)
    ious = np.zeros(refs.size)
    for n, k in enumerate(refs):  # loop over reference fibres (tens), not pixels
        row = pair[k, 1:]
        if row.max(initial=0) == 0:
            continue
        j = int(np.argmax(row)) + 1
        inter = row[j - 1]
        ious[n] = inter / (pair[k].sum() + size_a[j] - inter)
    return {"dice": float(dice), "mean_iou": float(ious.mean()), "matched": float(np.mean(ious > 0.5)),
            "n_fibres": int(len(np.unique(a[pa]))), "n_reference": int(refs.size)}


def extrude(phases, n_layers, *, fibre_label=1, ct_label=2) -> Tuple[ImageVolume, np.ndarray]:
    """SPEC.md §9.3: the 3D model of a 2D pixel model, normalised to the unit cube.

    ``phases``: bool (nx, ny) fibre mask (True -> ``fibre_label``, False ->
    ``ct_label``) or an integer label image (kept). Returns (labels ImageVolume
    (nx, ny, n_layers) with spacing (1/nx, 1/ny, 1/n_layers): voxel centres at
    ((i + 1/2)/nx, ...) in the unit cube once a model adds half a voxel of origin,
    fibres (nx, ny, n_layers, 3) = (0, 0, 1) at fibre voxels, 0 elsewhere).
    """
    p = np.asarray(phases)
    if p.ndim != 2:
        raise InputError(f"phases must be a 2D mask or label image, got shape {p.shape}")
    nz = _validate.positive_int("n_layers", n_layers, minimum=1)
    fl = _validate.positive_int("fibre_label", fibre_label, minimum=0)
    cl = _validate.positive_int("ct_label", ct_label, minimum=0)
    _validate.memory("extruded model", float(p.size) * nz * 25.0)
    if p.dtype.kind == "b":
        lab2 = np.where(p, fl, cl).astype(np.int32)
    elif p.dtype.kind in "iu":
        lab2 = p.astype(np.int32)
    else:
        raise InputError(f"phases must be boolean or integer, got dtype {p.dtype}")
    labels = np.repeat(lab2[:, :, None], nz, axis=2)
    fib = np.zeros((*labels.shape, 3))
    fib[labels == fl, 2] = 1.0
    spacing = 1.0 / np.array([p.shape[0], p.shape[1], nz], dtype=np.float64)
    return ImageVolume(labels, spacing, None, "extruded pixel model"), fib
