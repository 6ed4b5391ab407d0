"""Segment a muscle cross-section micrograph into fibre and connective-tissue phases and extrude it
to a 3D pixel model (SPEC.md §9.3), checked against reference fibre outlines; the §9.4 honeycomb
as a synthetic control.

What it shows
    The micrographs are 320 x 320 crops of the fibre-border (laminin) channel of FiberSight's test
    images (tests/python/data/fibersight-histology/, MIT; 0.922 um per pixel). Each goes through
    the three steps of myoscale.imaging.segmentation: the contrast-enhancement step (the automated
    form of the dissertation's "thick lines" on the cell interfaces), the Chan-Vese level set with
    SPEC.md §9.3's defaults (mu = 0.2 on the [0, 1] scale, lambda1 = lambda2 = 1, dt = 0.5,
    re-initialised every 20 iterations, stop at < 0.1 % sign changes) and the split of the fibre
    phase into fibres. Against the Cellpose-derived reference outlines:

    * human cross-section (a clean honeycomb of walls): Dice 0.92, mean per-fibre IoU 0.82, all 21
      reference fibres found (21 fibres);
    * rat tibialis anterior (faint, broken walls; wide interstitial areas): Dice 0.72, mean IoU 0.32
      - a two-phase level set merges fibres where a wall is missing.

    The fibre phase is extruded to a unit-cube model with n_z layers (fibre direction (0, 0, 1)).
    The honeycomb (SPEC.md §9.4, medium walls t = 0.03, seed 0) drawn as a noisy image and
    segmented the same way recovers its CT phase (IoU 0.99).

Run it (from the repository root, after ``pip install .``, or with ``PYTHONPATH=python`` in a
developer build)::

    python examples/segment_micrograph.py                        # writes myoscale-out/segment_micrograph/
    python examples/segment_micrograph.py --image my.tif --boundaries dark --spacing 1e-4
    python examples/segment_micrograph.py --small --out /tmp/x   # the human micrograph only (what the test runs)

Output: ``segment_micrograph.png`` (micrograph, enhanced image, fibres with the reference
outlines, per image) and ``segment_micrograph.json`` (the numbers).
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from myoscale.imaging import honeycomb, read_roi_labels, read_volume
from myoscale.imaging.segmentation import chan_vese, extrude, segment_micrograph, segmentation_scores
from myoscale.output import ResultsFolder

NAME = "segment_micrograph"
DATA = Path(__file__).resolve().parents[1] / "tests" / "python" / "data" / "fibersight-histology"
IMAGES = ("skm_hs_cw", "skm_rat_R7x10ta")
N_LAYERS = 4


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true", help="the human micrograph only (the test runs this)")
    p.add_argument("--image", default=None, help="segment this grey image instead (no reference outlines)")
    p.add_argument("--boundaries", choices=("bright", "dark"), default="bright",
                   help="the cell interfaces are bright (fluorescent border stain) or dark (brightfield)")
    p.add_argument("--spacing", type=float, default=None, help="pixel size in cm for --image files without one")
    return p.parse_args(argv)


def main(argv=None) -> dict:
    args = parse_args(argv)
    t0 = time.perf_counter()
    from myoscale.plots import new_figure
    from myoscale.plots.imaging import segmentation_figure

    result = {"small": bool(args.small), "images": []}
    panels = []
    sources = [(args.image, None)] if args.image else [(DATA / f"{n}_border_crop.tif", n)
                                                        for n in (IMAGES[:1] if args.small else IMAGES)]
    for path, name in sources:
        # 1. Read the micrograph (its calibration from the TIFF header) as a one-slice volume.
        spacing = None if args.spacing is None else (args.spacing,) * 3
        vol = read_volume(path, spacing=spacing)
        image = vol.data[:, :, 0] if vol.data.ndim == 3 else vol.data[:, :, 0, 0]

        # 2. Contrast enhancement, Chan-Vese and the fibres (SPEC.md §9.3 defaults).
        seg = segment_micrograph(image, boundaries=args.boundaries)
        row = {"image": os.path.basename(str(path)), "pixels": list(image.shape),
               "pixel_cm": float(vol.spacing[0]), "iterations": seg.iterations, "converged": seg.converged,
               "ct_fraction": float(seg.ct.mean()), "n_fibres": seg.n_fibres}

        # 3. Scores against the reference outlines (when there are any).
        ref = None
        if name is not None:
            ref = read_roi_labels(DATA / f"{name}_crop_fibers_RoiSet.zip", image.shape)
            row.update(segmentation_scores(seg.fibres, ref))

        # 4. The 3D model: the pixel model extruded along e3 and normalised to the unit cube.
        model, fibres = extrude(seg.fibre, N_LAYERS)
        row.update(model_shape=list(model.shape), model_spacing=model.spacing.tolist(),
                   fibre_nodes=int((model.data == 1).sum()))
        result["images"].append(row)
        panels.append((image, seg, ref, row))

    # 5. The synthetic control: the §9.4 honeycomb as an image (fibre 0.8, CT 0.3, noise sd 0.05).
    ct = honeycomb(81, "medium", 0)
    img = np.where(ct, 0.3, 0.8) + 0.05 * np.random.default_rng(1).standard_normal(ct.shape)
    fibre, iterations, _ = chan_vese(img)
    result["honeycomb_ct_fraction"] = float(ct.mean())
    result["honeycomb_ct_iou"] = float(((~fibre) & ct).sum() / ((~fibre) | ct).sum())
    for key in ("dice", "mean_iou", "matched"):   # the first image's scores as top-level numbers
        if key in result["images"][0]:
            result[key] = float(result["images"][0][key])

    # 6. Figure and numbers, written atomically (manifest last).
    fig = new_figure(figsize=(13, 4.6 * len(panels)), layout="constrained")
    subfigs = fig.subfigures(len(panels), 1) if len(panels) > 1 else [fig]
    for sf, (image, seg, ref, row) in zip(subfigs, panels):
        score = f": Dice {row['dice']:.3f}, mean IoU {row['mean_iou']:.3f} (red: reference)" if "dice" in row else ""
        segmentation_figure(image, seg, ref, title=row["image"] + score, fig=sf)
    with ResultsFolder(args.out, [NAME + ".png", NAME + ".json"]) as out:
        out.write_figure(NAME + ".png", fig, dpi=80)
        out.write_json(NAME + ".json", {"spec": "SPEC.md §9.3, §9.4", "units": "pixel_cm in cm", **result})
    result["seconds"] = time.perf_counter() - t0

    for row in result["images"]:
        scores = (f"Dice {row['dice']:.3f}, mean IoU {row['mean_iou']:.3f}, {row['n_fibres']} fibres for "
                  f"{row['n_reference']} reference" if "dice" in row else f"{row['n_fibres']} fibres")
        print(f"{NAME}: {row['image']}: CT fraction {row['ct_fraction']:.3f}, {scores} "
              f"({row['iterations']} Chan-Vese iterations); 3D model {row['model_shape']}")
    print(f"  honeycomb (medium, seed 0): CT IoU {result['honeycomb_ct_iou']:.3f}")
    print(f"  wrote {os.path.join(args.out, NAME + '.png')} and {NAME}.json in {result['seconds']:.1f} s")
    return result


if __name__ == "__main__":
    main()
