"""How the files of this folder were made from the FiberSight test images (run once; not part of the tests).

    python tests/python/data/fibersight-histology/make_crops.py /path/to/fibersight-histology

For each 4-channel fluorescence image: channel 3 (the fibre border / laminin stain)
cropped to the 320 x 320 pixels of rows 263-582 / 272-591 (the bottom 320 rows) and
columns 0-319, written as an ImageJ TIFF (uint16, zlib, the original 1.0841 px/um
calibration); the fibre outline RoiSet shifted into the crop (ROIs entirely outside
dropped).
"""
import sys
from pathlib import Path

import numpy as np
import roifile
import tifffile

CROP = 320
HERE = Path(__file__).parent


def main(src):
    src = Path(src)
    for name in ("skm_hs_cw", "skm_rat_R7x10ta"):
        with tifffile.TiffFile(src / f"{name}.tif") as tif:
            img = tif.asarray()[3]
            xres = tif.pages[0].tags["XResolution"].value
        y0 = img.shape[0] - CROP
        crop = np.ascontiguousarray(img[y0:, :CROP])
        tifffile.imwrite(HERE / f"{name}_border_crop.tif", crop, imagej=True, resolution=(xres, xres),
                         metadata={"unit": "micron"}, compression="zlib")
        rois = []
        for roi in roifile.roiread(src / f"{name}_fibers_RoiSet.zip"):
            c = roi.coordinates().astype(np.float64) - [0.0, y0]
            if c[:, 0].min() >= CROP or c[:, 1].max() < 0 or c[:, 1].min() >= CROP:
                continue
            r = roifile.ImagejRoi.frompoints(c)
            r.roitype = roifile.ROI_TYPE.POLYGON
            r.name = roi.name
            rois.append(r)
        out = HERE / f"{name}_crop_fibers_RoiSet.zip"
        if out.exists():
            out.unlink()
        roifile.roiwrite(out, rois)
        print(name, crop.shape, len(rois), "ROIs")


if __name__ == "__main__":
    main(sys.argv[1])
