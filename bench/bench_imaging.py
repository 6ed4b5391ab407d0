"""Image input of the issue-13 pipeline: the read / labels / fibre-field part of "a 256 x 256 x 40
label stack with 2 x 10^5 muscle voxels to a ready model in <= 10 s and <= 2 GB".

Measured on NIfTI files written (untimed) to a temporary folder: read_volume of the uint8 label
stack, TissueTable.check + mask (muscle), read_volume of a float32 6-component DTI volume of the
same grid (an oblique header), fibres_from_tensor (vectorized numpy.linalg.eigh over the muscle
voxels, frame="scanner"). Reference in the same run: the same principal-eigenvector computation
as a per-voxel Python loop (numpy.linalg.eigh on one 3 x 3 matrix at a time) over a sample of
voxels, scaled to the muscle count. Peak memory: tracemalloc's peak of the timed steps (NumPy
allocations are traced), an upper bound of what the steps add beyond the inputs.
"""
from __future__ import annotations

import os
import tempfile
import time
import tracemalloc

import numpy as np

GOAL_SECONDS = 10.0           # the budget for the whole model (this part is a share of it)
GOAL_BYTES = 2 * 1024 ** 3


def _stack(shape, rng):
    """Labels (0 background, 1 muscle, 4 fat) with an elliptic muscle cross-section, and tensors."""
    nx, ny, nz = shape
    x = (np.arange(nx) + 0.5) / nx * 2 - 1
    y = (np.arange(ny) + 0.5) / ny * 2 - 1
    r = x[:, None] ** 2 / 0.8 ** 2 + y[None, :] ** 2 / 0.6 ** 2
    labels = np.zeros(shape, np.uint8)
    labels[(r <= 0.35)[:, :, None].repeat(nz, axis=2)] = 4
    labels[(r <= 0.2)[:, :, None].repeat(nz, axis=2)] = 1   # ~2e5 muscle voxels at 256 x 256 x 40
    n = rng.standard_normal((*shape, 3))
    n[..., 2] += 3.0
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    d = 1.4e-3 * n[..., :, None] * n[..., None, :] + 0.3e-3 * np.eye(3)
    six = np.stack([d[..., 0, 0], d[..., 0, 1], d[..., 1, 1], d[..., 0, 2], d[..., 1, 2], d[..., 2, 2]], axis=-1)
    return labels, six.astype(np.float32)


def image_input(quick: bool) -> dict:
    import nibabel as nib

    from myoscale.imaging import TissueTable, fibres_from_tensor, read_volume

    shape = (64, 64, 10) if quick else (256, 256, 40)
    rng = np.random.default_rng(0)
    labels, six = _stack(shape, rng)
    c, s = np.cos(0.3), np.sin(0.3)
    aff = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]) @ np.diag([1.0, 1.0, 5.0, 1.0])
    table = TissueTable({0: "background", 1: "muscle", 4: "fat"})
    with tempfile.TemporaryDirectory() as tmp:
        lpath, dpath = os.path.join(tmp, "labels.nii.gz"), os.path.join(tmp, "dti.nii")
        nib.save(nib.Nifti1Image(labels, aff), lpath)
        nib.save(nib.Nifti1Image(six, aff), dpath)
        del six
        tracemalloc.start()
        t0 = time.perf_counter()
        vol = read_volume(lpath)
        t_read = time.perf_counter()
        muscle = table.mask(vol, "muscle")
        t_mask = time.perf_counter()
        tens = read_volume(dpath)
        t_dti = time.perf_counter()
        fib = fibres_from_tensor(tens, muscle, frame="scanner")
        t_fib = time.perf_counter()
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    n_muscle = int(muscle.sum())
    # same-run reference: the per-voxel loop on a sample
    sample = np.argwhere(muscle)[rng.choice(n_muscle, size=min(n_muscle, 2000 if quick else 5000), replace=False)]
    d = np.asarray(tens.data, dtype=np.float64)
    t_loop0 = time.perf_counter()
    out = np.empty((len(sample), 3))
    for k, (i, j, m) in enumerate(sample):   # the slow reference, deliberately per voxel
        xx, xy, yy, xz, yz, zz = d[i, j, m]
        _, v = np.linalg.eigh(np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
        out[k] = v[:, 2]
    t_loop = (time.perf_counter() - t_loop0) / len(sample) * n_muscle
    r = tens.rotation
    agree = float(np.min(np.abs(np.sum((out @ r) * fib[tuple(sample.T)], axis=1))))
    total = t_fib - t0
    t_vec = t_fib - t_dti
    return {
        "figures": {
            "shape": list(shape), "muscle_voxels": n_muscle,
            "read_labels_s": t_read - t0, "mask_s": t_mask - t_read, "read_dti_s": t_dti - t_mask,
            "fibres_from_tensor_s": t_vec, "total_s": total, "peak_traced_bytes": int(peak),
            "per_voxel_loop_estimated_s": t_loop, "loop_sample": int(len(sample)),
            "min_abs_cos_vectorized_vs_loop": agree,
        },
        "ratios": {"loop_over_vectorized_fibres": t_loop / t_vec, "total_over_goal_10s": total / GOAL_SECONDS,
                   "peak_over_goal_2GB": peak / GOAL_BYTES},
        "notes": ("read (nibabel) + label check/mask + DTI read + principal eigenvectors (vectorized eigh) on a "
                  f"{shape} stack; reference: per-voxel eigh loop on a sample, scaled to the muscle count; the "
                  "goal (10 s, 2 GB) is for the whole ready model (neighbours, shape functions, SCNI: H13b)"),
    }


BENCHMARKS = {"image_input": image_input}


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys

    t0 = time.perf_counter()
    print(json.dumps(image_input("--quick" in sys.argv)), time.perf_counter() - t0)
