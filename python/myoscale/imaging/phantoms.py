"""Deterministic synthetic inputs: a calf-like phantom and the honeycomb of SPEC.md §9.4.

* :func:`calf_phantom`: a label volume with a muscle belly (an elliptic cross-
  section narrowing towards a distal tendon), an oblique aponeurosis sheet
  through the belly continuing the tendon into its distal part (it ends inside
  the belly: in series with the fibres proximal of it, not anchored at the
  proximal end), a subcutaneous fat layer, two bone holes (tibia- and
  fibula-like), background around, and a bipennate fibre field (fibres at the
  pennation angle to the long axis z, leaning towards the aponeurosis from both
  sides). Small shape variations come from ``numpy.random.default_rng(seed)``:
  the same seed gives the same phantom bit for bit.
* :func:`honeycomb`: the §9.4 generator (seeds on a jittered 4 x 4 grid, 3 x 3
  periodic images, CT where d2 - d1 < t), returning the CT mask.

Labels of the phantom (:data:`PHANTOM_LABELS`): 0 background, 1 muscle,
2 aponeurosis, 3 tendon, 4 fat, 5 bone.
"""
from __future__ import annotations

from typing import Tuple

import numpy as np

from .. import _validate
from ..errors import InputError
from .tissues import TissueTable
from .volume import ImageVolume

__all__ = ["calf_phantom", "honeycomb", "PHANTOM_LABELS", "WALLS"]

PHANTOM_LABELS = {0: "background", 1: "muscle", 2: "aponeurosis", 3: "tendon", 4: "fat", 5: "bone"}

#: SPEC.md §9.4 wall classes: name -> t.
WALLS = {"thin": 0.015, "medium": 0.03, "thick": 0.05}


def calf_phantom(shape=(40, 32, 48), spacing=(0.25, 0.25, 0.5), seed=0, *, pennation_deg=15.0,
                 sheet_end=0.6, distal="fat") -> Tuple[ImageVolume, np.ndarray, TissueTable]:
    """(labels ImageVolume, fibres (nx, ny, nz, 3), TissueTable) of a calf-like phantom.

    ``shape`` (nx, ny, nz) voxels of ``spacing`` (cm) (default 10 x 8 x 24 cm); z
    is the long axis (z = 0 distal: the tendon is the lowest fifth). Fibres: unit at
    muscle voxels (voxel frame), zero elsewhere: ``cos(a) e_z + sin(a) n``, with
    ``n`` the aponeurosis normal pointing towards it and ``a`` = ``pennation_deg``
    (+-2 degrees from the seed). The aponeurosis sheet runs from the tendon (z = 0.2 of the
    length) to ``sheet_end`` x the length (default 0.6: mid-belly), like a distal aponeurosis:
    the tendon's extension into the belly, with the fibres proximal of it in series with it.
    A sheet reaching the proximal end (``sheet_end`` = 1, the phantom before issue 18's IMG-3
    work) is anchored on both fixed slices of the isometric study (SPEC.md §9.1), in parallel
    with the fibres: stiffening it (IMG-3) then raised the force without saturating (8 x 8 x 6
    voxels: 154, 171, 212, 272 N for s = 0.1, 1, 10, 100). ``distal``: the distal part (z < 0.25
    of the length) inside the belly's outline: ``"fat"`` (default, the phantom before: fat around
    the narrow tendon) or ``"tendon"`` (every non-bone voxel there is tendon, fat only under the
    skin: the distal force path runs aponeurosis -> tendon, not through fat in parallel; the voxels
    above and the random draws are unchanged). Memory: 33 bytes per voxel.
    """
    shp = np.asarray(shape)
    if shp.shape != (3,) or shp.dtype.kind not in "iu" or np.any(shp < 4):
        raise InputError(f"shape must be 3 integers >= 4, got {shape!r}")
    sp = _validate.array("spacing", spacing, shape=(3,))
    if np.any(sp <= 0):
        raise InputError(f"spacing must be > 0 cm, got {sp.tolist()}")
    seed = _validate.positive_int("seed", seed, minimum=0)
    pen = _validate.in_range("pennation_deg", pennation_deg, 0.0, 60.0)
    sheet_end = _validate.in_range("sheet_end", sheet_end, 0.25, 1.0)
    distal = _validate.choice("distal", distal, ("fat", "tendon"))
    n_vox = float(np.prod(shp.astype(np.float64)))
    _validate.memory("calf phantom", n_vox * 33.0)
    rng = np.random.default_rng(seed)
    u = rng.random(8)
    nx, ny, nz = (int(s) for s in shp)
    # normalized coordinates in [-1, 1] across, [0, 1] along z (voxel centres)
    x = (np.arange(nx) + 0.5) / nx * 2.0 - 1.0
    y = (np.arange(ny) + 0.5) / ny * 2.0 - 1.0
    z = (np.arange(nz) + 0.5) / nz
    X, Y, Z = np.meshgrid(x, y, z, indexing="ij")
    ax, ay = 0.88 + 0.06 * u[0], 0.86 + 0.06 * u[1]             # outer (skin) semi-axes
    fat = 0.10 + 0.03 * u[2]                                    # fat layer thickness (normalized)
    r_outer = (X / ax) ** 2 + (Y / ay) ** 2
    labels = np.zeros(shp, dtype=np.uint8)
    labels[r_outer <= 1.0] = 4                                  # fat inside the skin
    belly = (X / (ax - fat)) ** 2 + (Y / (ay - fat)) ** 2 <= 1.0
    labels[belly] = 1
    z_tendon = 0.2
    taper = np.clip((Z - z_tendon) / 0.3, 0.0, 1.0)             # the belly narrows towards the tendon
    r_tendon = 0.18 + 0.04 * u[3]
    r_belly_z = r_tendon + (1.0 - r_tendon) * np.sqrt(taper)
    in_belly = (X / (ax - fat)) ** 2 + (Y / (ay - fat)) ** 2 <= r_belly_z ** 2
    labels[belly & ~in_belly] = 4
    tendon = (X ** 2 + (Y + 0.1) ** 2 <= r_tendon ** 2) & (Z < z_tendon + 0.05)
    labels[tendon & (r_outer <= 1.0)] = 3
    if distal == "tendon":  # the tendon fills the belly's outline below the muscle (fat only under the skin)
        labels[belly & (Z < z_tendon + 0.05)] = 3
    # aponeurosis: the sheet |n . (x - p)| < h through the belly, tilted about x
    tilt = np.deg2rad(8.0 + 4.0 * u[4])
    normal = np.array([0.0, np.cos(tilt), -np.sin(tilt)])
    c0 = 0.05 * (2 * u[5] - 1)
    dist = Y * normal[1] + (Z - 0.5) * normal[2] * 2.0 - c0
    h = max(1.5 / ny, 0.04)
    sheet = (np.abs(dist) < h) & (labels == 1) & (Z >= z_tendon) & (Z < sheet_end)
    labels[sheet] = 2
    # bones: two holes (tibia-like anterior-medial, fibula-like lateral), full length
    b1 = ((X + 0.35 + 0.05 * u[6]) ** 2 + (Y - 0.45) ** 2) <= 0.17 ** 2
    b2 = ((X - 0.45) ** 2 + (Y - 0.40 - 0.05 * u[7]) ** 2) <= 0.09 ** 2
    labels[(b1 | b2) & (r_outer <= 1.0)] = 5
    labels[r_outer > 1.0] = 0
    # fibres: bipennate about the sheet, at the pennation angle to z
    a = np.deg2rad(pen + 2.0 * (2.0 * rng.random() - 1.0))
    side = np.where(dist >= 0.0, -1.0, 1.0)                     # towards the sheet
    fib = np.zeros((*shp, 3))
    muscle = labels == 1
    fib[..., 1] = np.sin(a) * side * normal[1]
    fib[..., 2] = np.cos(a) + np.sin(a) * side * normal[2]
    fib /= np.linalg.norm(fib, axis=-1, keepdims=True)
    fib[~muscle] = 0.0
    vol = ImageVolume(labels, sp, None, f"calf_phantom(seed={seed})")
    return vol, fib, TissueTable(dict(PHANTOM_LABELS))


def honeycomb(n=81, t=0.03, seed=0) -> np.ndarray:
    """The CT mask (n, n) bool (True = connective tissue) of SPEC.md §9.4's honeycomb.

    Pixel (i, j) has centre ((i + 1/2)/n, (j + 1/2)/n). ``t``: wall parameter (or a
    name of :data:`WALLS`: thin 0.015, medium 0.03, thick 0.05). ``seed``: for
    ``numpy.random.default_rng`` (one call ``rng.random((16, 2))``). Memory: about
    150 n^2 bytes.
    """
    n = _validate.positive_int("n", n, minimum=2)
    if isinstance(t, str):
        t = WALLS[_validate.choice("t", t, tuple(WALLS))]
    t = _validate.positive("t", t)
    seed = _validate.positive_int("seed", seed, minimum=0)
    _validate.memory("honeycomb", 150.0 * float(n) ** 2)
    rng = np.random.default_rng(seed)
    i, j = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")     # i outer, j inner
    centres = np.stack([(i.ravel() + 0.5) / 4, (j.ravel() + 0.5) / 4], axis=1)
    seeds = np.mod(centres + 0.25 * 0.25 * (2.0 * rng.random((16, 2)) - 1.0), 1.0)
    shifts = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)], dtype=np.float64)
    images = (seeds[None, :, :] + shifts[:, None, :]).reshape(-1, 2)   # 144 seed images
    c = (np.arange(n) + 0.5) / n
    P = np.stack(np.meshgrid(c, c, indexing="ij"), axis=-1).reshape(-1, 2)
    d = np.empty((P.shape[0], 2))
    for k in range(0, P.shape[0], 4096):   # blocks of pixels: bounded temporaries
        dist = np.linalg.norm(P[k:k + 4096, None, :] - images[None, :, :], axis=2)
        d[k:k + 4096] = np.partition(dist, 1, axis=1)[:, :2]
    return (d[:, 1] - d[:, 0] < t).reshape(n, n)
