"""Readers of label volumes and image stacks (issue #13) into :class:`ImageVolume`.

``read_volume(path, *, spacing=None, kind="auto")`` reads

* NIfTI ``.nii`` / ``.nii.gz`` (nibabel): data in (i, j, k) order, the sform/qform
  affine (RAS), units from ``xyzt_units`` (``unknown`` is read as mm, the
  NIfTI tools' convention);
* a DICOM series (pydicom, extra ``images``): a folder of slices of one series,
  sorted along the slice normal by ImagePositionPatient; the affine from
  ImageOrientationPatient / PixelSpacing / the slice positions (the patient's
  LPS frame); RescaleSlope/Intercept applied;
* TIFF stacks and single TIFF/PNG images (tifffile / scikit-image): a
  multi-page TIFF, one 2D image, or a folder of 2D slices (sorted by file
  name); the ImageJ calibration (pixel size, unit, slice spacing) or a
  centimetre ResolutionUnit when present (an inch resolution is taken as no
  calibration: 72 dpi is many writers' default).
  Channels (C or RGB samples) become the trailing axis;
* MATLAB ``.mat`` (scipy.io, formats v4-v7.2): the only numeric array of >= 2
  dimensions (or ``variable=``), axes as stored; an optional ``spacing``
  variable (cm);
* NumPy ``.npy`` (axes as stored) and ``.npz`` (array ``data`` or the only array;
  optional ``spacing`` (cm) and ``affine`` arrays).

Spacing is in cm (SPEC.md §0). ``spacing=`` overrides the header's (the affine
keeps its directions). A file without a calibration (PNG, an uncalibrated TIFF,
a ``.npy``) needs ``spacing=``: nothing is silently assumed. Before the data are
read, the memory they need (header shape x item size) is checked against the
budget (:func:`myoscale.set_memory_budget`). Missing, truncated and non-image
files raise :class:`myoscale.InputError` naming the path.

Memory: the volume as stored (e.g. 2 bytes per voxel for int16) plus, for
DICOM/TIFF folders, one slice of temporaries.
"""
from __future__ import annotations

import os
from typing import Optional

import numpy as np

from .. import _validate
from ..errors import InputError
from .volume import ImageVolume

__all__ = ["read_volume", "read_roi_labels", "KINDS"]

KINDS = ("auto", "nifti", "dicom", "tiff", "png", "mat", "npy", "npz")
_UNIT_CM = {"meter": 100.0, "m": 100.0, "mm": 0.1, "millimeter": 0.1, "micron": 1e-4, "um": 1e-4,
            "\u00b5m": 1e-4, "\\u00B5m": 1e-4, "cm": 1.0, "centimeter": 1.0, "inch": 2.54, "unknown": 0.1,
            "nm": 1e-7}
_TIFF_EXT = (".tif", ".tiff")
_PNG_EXT = (".png", ".jpg", ".jpeg", ".bmp")


def read_volume(path, *, spacing=None, kind: str = "auto", variable: Optional[str] = None) -> ImageVolume:
    """Read an image volume; see the module docstring for the formats and frames.

    ``spacing``: (3,) cm overriding the file's voxel sizes (required for files
    without a calibration). ``kind``: one of :data:`KINDS` (``auto``: from the
    extension, a folder being a DICOM series or a stack of 2D images).
    ``variable``: the array to read from a ``.mat`` / ``.npz`` file.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise InputError(f"path must be a file or folder name, got {type(path).__name__} {path!r}")
    path = os.fspath(path)
    kind = _validate.choice("kind", kind, KINDS)
    if variable is not None and not isinstance(variable, str):
        raise InputError(f"variable must be a string, got {type(variable).__name__}")
    if not os.path.exists(path):
        raise InputError(f"path {path!r} does not exist")
    if kind == "auto":
        kind = _detect(path)
    reader = {"nifti": _read_nifti, "dicom": _read_dicom, "tiff": _read_tiff, "png": _read_png,
              "mat": _read_mat, "npy": _read_npy, "npz": _read_npz}[kind]
    try:
        data, file_spacing, affine = reader(path, variable)
    except (InputError, MemoryError, ImportError):
        raise
    except Exception as e:  # noqa: BLE001 - each library's own error for a truncated or non-image file
        raise InputError(f"cannot read {path!r} as {kind}: {type(e).__name__}: {e}") from e
    if spacing is None and file_spacing is None:
        raise InputError(f"{path!r} has no voxel spacing in its header; pass spacing=(sx, sy, sz) in cm")
    vol = ImageVolume(data, file_spacing if file_spacing is not None else spacing, affine, path)
    return vol if spacing is None else vol.with_spacing(spacing)


def _detect(path: str) -> str:
    low = path.lower()
    if os.path.isdir(path):
        names = sorted(os.listdir(path))
        if not names:
            raise InputError(f"folder {path!r} is empty (expected a DICOM series or 2D image slices)")
        if all(n.lower().endswith(_TIFF_EXT) for n in names):
            return "tiff"
        if all(n.lower().endswith(_PNG_EXT) for n in names):
            return "png"
        return "dicom"
    for ext, kind in ((".nii", "nifti"), (".nii.gz", "nifti"), (".mat", "mat"), (".npy", "npy"),
                      (".npz", "npz"), (".dcm", "dicom")):
        if low.endswith(ext):
            return kind
    if low.endswith(_TIFF_EXT):
        return "tiff"
    if low.endswith(_PNG_EXT):
        return "png"
    raise InputError(f"cannot tell the format of {path!r} from its name; pass kind= one of "
                     f"{', '.join(KINDS[1:])}")


def _optional(module: str, what: str):
    """Import an optional dependency (extra ``images``) or say how to install it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise ImportError(f"{what} needs the optional package {module}: pip install 'myoscale[images]'") from e


def _check_memory(path: str, shape, itemsize: int) -> None:
    _validate.memory(f"image volume {os.path.basename(path)!r} of shape {tuple(int(s) for s in shape)}",
                     float(np.prod(np.asarray(shape, dtype=np.float64))) * itemsize)


# ---------------------------------------------------------------- NIfTI


def _read_nifti(path, variable):
    import nibabel as nib

    img = nib.load(path)
    shape = img.shape
    if len(shape) < 2:
        raise InputError(f"{path!r}: NIfTI data of shape {shape} is not an image")
    scaled = img.dataobj.slope != 1 or img.dataobj.inter != 0   # scl_slope/inter: read as float64
    _check_memory(path, shape, 8 if scaled else np.dtype(img.get_data_dtype()).itemsize)
    space, _ = img.header.get_xyzt_units()
    factor = _UNIT_CM.get(str(space), 0.1)
    data = np.asanyarray(img.dataobj)
    if not np.issubdtype(data.dtype, np.number):
        raise InputError(f"{path!r}: NIfTI data type {data.dtype} is not numeric")
    affine = np.array(img.affine, dtype=np.float64)
    affine[:3, :] *= factor
    spacing = np.linalg.norm(affine[:3, :3], axis=0)
    return data, spacing, affine


# ---------------------------------------------------------------- DICOM


def _read_dicom(path, variable):
    pydicom = _optional("pydicom", "reading DICOM series")

    files = [os.path.join(path, n) for n in sorted(os.listdir(path))] if os.path.isdir(path) else [path]
    slices = []
    for f in files:
        if not os.path.isfile(f):
            continue
        try:
            ds = pydicom.dcmread(f, stop_before_pixels=True)
        except pydicom.errors.InvalidDicomError as e:
            raise InputError(f"{f!r} is not a DICOM file ({e}); a DICOM folder must hold only one series") from e
        slices.append((f, ds))
    if not slices:
        raise InputError(f"{path!r} holds no DICOM files")
    uids = {getattr(ds, "SeriesInstanceUID", None) for _, ds in slices}
    if len(uids) > 1:
        raise InputError(f"{path!r} mixes {len(uids)} DICOM series; put one series per folder")
    ds0 = slices[0][1]
    for tag in ("Rows", "Columns", "PixelSpacing", "ImageOrientationPatient", "ImagePositionPatient"):
        if tag not in ds0:
            raise InputError(f"{slices[0][0]!r}: DICOM tag {tag} is missing (needed for the geometry)")
    rows, cols = int(ds0.Rows), int(ds0.Columns)
    _check_memory(path, (cols, rows, len(slices)), 8)
    iop = np.array(ds0.ImageOrientationPatient, dtype=np.float64)
    e_row, e_col = iop[:3], iop[3:]          # direction of increasing column index / row index
    normal = np.cross(e_row, e_col)
    pos = np.array([np.array(ds.ImagePositionPatient, dtype=np.float64) for _, ds in slices])
    order = np.argsort(pos @ normal, kind="stable")
    slices = [slices[i] for i in order]
    pos = pos[order]
    dr, dc = (float(v) for v in ds0.PixelSpacing)  # row spacing (between rows), column spacing (mm)
    if len(slices) > 1:
        step = (pos[-1] - pos[0]) / (len(slices) - 1)
        gaps = np.diff(pos @ normal)
        if np.any(gaps <= 0) or np.ptp(gaps) > 1e-3 * max(abs(gaps.mean()), 1e-12):
            raise InputError(f"{path!r}: DICOM slices are not evenly spaced along the slice normal "
                             f"(gaps {np.round(gaps, 4).tolist()[:6]} mm)")
    else:
        step = normal * float(getattr(ds0, "SliceThickness", 1.0) or 1.0)
    data = np.empty((cols, rows, len(slices)), dtype=np.float64)
    for k, (f, _) in enumerate(slices):  # one file per slice: the loop is over files, not voxels
        ds = pydicom.dcmread(f)
        a = np.asarray(ds.pixel_array, dtype=np.float64)
        if a.shape != (rows, cols):
            raise InputError(f"{f!r}: slice of shape {a.shape} in a series of {rows} x {cols}")
        slope = float(getattr(ds, "RescaleSlope", 1.0) or 1.0)
        icpt = float(getattr(ds, "RescaleIntercept", 0.0) or 0.0)
        data[:, :, k] = a.T * slope + icpt
    affine = np.eye(4)
    affine[:3, 0] = e_row * dc
    affine[:3, 1] = e_col * dr
    affine[:3, 2] = step
    affine[:3, 3] = pos[0]
    affine[:3, :] *= 0.1  # mm -> cm
    if np.all(data == np.rint(data)) and np.abs(data).max(initial=0) < 2**31:
        data = data.astype(np.int32 if data.min(initial=0) < 0 else np.uint32)
    return data, np.linalg.norm(affine[:3, :3], axis=0), affine


# ---------------------------------------------------------------- TIFF / PNG


def _axes_to_voxel(a: np.ndarray, axes: str) -> np.ndarray:
    """(..., Z, Y, X, C) in any order -> (X, Y, Z, C...)."""
    axes = axes.upper().replace("S", "C").replace("Q", "Z").replace("I", "Z")
    if "X" not in axes or "Y" not in axes:
        raise InputError(f"TIFF axes {axes!r} have no X and Y")
    if "T" in axes and "Z" in axes:
        raise InputError(f"TIFF axes {axes!r}: both time and z; read one time point")
    axes = axes.replace("T", "Z")
    if "Z" not in axes:
        a = a[..., None]
        axes = axes + "Z"
    chans = [i for i, c in enumerate(axes) if c == "C"]
    if len(chans) > 1 or len(axes) != a.ndim:
        raise InputError(f"TIFF axes {axes!r} do not match the data's shape {a.shape}")
    src = [axes.index("X"), axes.index("Y"), axes.index("Z")] + chans
    return np.ascontiguousarray(np.transpose(a, src))


def _read_tiff(path, variable):
    import tifffile

    if os.path.isdir(path):
        return _read_slices(path, tifffile.imread)
    with tifffile.TiffFile(path) as tif:
        if not tif.series:
            raise InputError(f"{path!r} holds no image")
        series = tif.series[0]
        _check_memory(path, series.shape, np.dtype(series.dtype).itemsize)
        a = series.asarray()
        data = _axes_to_voxel(a, series.axes)
        spacing = _tiff_spacing(tif)
    return data, spacing, None


def _tiff_spacing(tif) -> Optional[np.ndarray]:
    page = tif.pages[0]
    ij = tif.imagej_metadata or {}
    xr, yr = page.tags.get("XResolution"), page.tags.get("YResolution")
    if xr is None or yr is None:
        return None
    unit = ij.get("unit")
    if unit is None:  # only a centimetre ResolutionUnit counts: "72 dpi" is many writers' default, not a calibration
        ru = page.tags.get("ResolutionUnit")
        unit = "cm" if ru is not None and int(ru.value) == 3 else None
    if unit is None or str(unit).lower() not in _UNIT_CM or str(unit).lower() == "unknown":
        return None
    factor = _UNIT_CM[str(unit).lower()]

    def size(tag):
        num, den = tag.value
        return factor * den / num if num else None

    sx, sy = size(xr), size(yr)
    if not sx or not sy:
        return None
    sz = float(ij.get("spacing", 0.0) or 0.0) * factor or sx  # one slice: z as thick as a pixel
    return np.array([sx, sy, sz])


def _read_png(path, variable):
    from skimage import io as skio

    if os.path.isdir(path):
        return _read_slices(path, skio.imread)
    a = np.asarray(skio.imread(path))
    if a.ndim == 3:   # (y, x, channels)
        return np.ascontiguousarray(np.transpose(a, (1, 0, 2))[:, :, None, :]), None, None
    if a.ndim != 2:
        raise InputError(f"{path!r}: image of shape {a.shape} is not 2D")
    return np.ascontiguousarray(a.T[:, :, None]), None, None


def _read_slices(path, imread):
    names = sorted(n for n in os.listdir(path) if not n.startswith("."))
    first = np.asarray(imread(os.path.join(path, names[0])))
    if first.ndim not in (2, 3):
        raise InputError(f"{os.path.join(path, names[0])!r}: slice of shape {first.shape} is not 2D")
    _check_memory(path, (len(names), *first.shape), first.dtype.itemsize)
    out = np.empty((first.shape[1], first.shape[0], len(names), *first.shape[2:]), dtype=first.dtype)
    for k, n in enumerate(names):  # one file per slice
        a = first if k == 0 else np.asarray(imread(os.path.join(path, n)))
        if a.shape != first.shape:
            raise InputError(f"{os.path.join(path, n)!r}: slice of shape {a.shape}, the first is {first.shape}")
        out[:, :, k] = np.swapaxes(a, 0, 1)
    return out, None, None


# ---------------------------------------------------------------- MATLAB / NumPy


def _read_mat(path, variable):
    from scipy import io as sio

    info = sio.whosmat(path)
    arrays = [(n, s, c) for n, s, c in info if len(s) >= 2 and c not in ("char", "cell", "struct", "object")
              and n != "spacing"]
    if variable is None:
        if len(arrays) != 1:
            raise InputError(f"{path!r} holds {len(arrays)} candidate arrays ({', '.join(n for n, _, _ in arrays)}); "
                             "pass variable=")
        variable = arrays[0][0]
    match = [a for a in arrays if a[0] == variable]
    if not match:
        raise InputError(f"{path!r} has no numeric array named {variable!r}; it has "
                         f"{', '.join(n for n, _, _ in arrays) or 'none'}")
    _check_memory(path, match[0][1], 8)
    names = [variable] + (["spacing"] if any(n == "spacing" for n, _, _ in info) else [])
    m = sio.loadmat(path, variable_names=names)
    data = np.asarray(m[variable])
    spacing = np.asarray(m["spacing"], dtype=np.float64).ravel() if "spacing" in m else None
    return data, spacing, None


def _read_npy(path, variable):
    a = np.load(path, mmap_mode="r", allow_pickle=False)
    _check_memory(path, a.shape, a.dtype.itemsize)
    return np.array(a), None, None


def _read_npz(path, variable):
    with np.load(path, allow_pickle=False) as z:
        names = list(z.files)
        data_names = [n for n in names if n not in ("spacing", "affine")]
        if variable is None:
            variable = "data" if "data" in names else (data_names[0] if len(data_names) == 1 else None)
            if variable is None:
                raise InputError(f"{path!r} holds arrays {names}; pass variable= (or store the volume as 'data')")
        if variable not in names:
            raise InputError(f"{path!r} has no array named {variable!r}; it has {names}")
        data = z[variable]
        _check_memory(path, data.shape, data.dtype.itemsize)
        spacing = np.asarray(z["spacing"], dtype=np.float64) if "spacing" in names else None
        affine = np.asarray(z["affine"], dtype=np.float64) if "affine" in names else None
    if affine is not None and spacing is None:
        spacing = np.linalg.norm(affine[:3, :3], axis=0)
    return data, spacing, affine


def read_roi_labels(path, shape) -> np.ndarray:
    """ImageJ polygon ROIs (a ``.roi`` file or a RoiSet ``.zip``, e.g. reference fibre outlines)
    rasterised into an int32 label image of ``shape`` (nx, ny): ROI k (1-based, file order)
    fills the pixels inside its polygon; ROI point (x, y) is pixel [x, y] (voxel-index order,
    as :func:`read_volume` returns images). Needs ``roifile`` (extra ``images``).
    """
    if not isinstance(path, (str, os.PathLike)):
        raise InputError(f"path must be a file name, got {type(path).__name__} {path!r}")
    if not os.path.isfile(path):
        raise InputError(f"path {os.fspath(path)!r} does not exist")
    shp = np.asarray(shape)
    if shp.shape != (2,) or shp.dtype.kind not in "iu" or np.any(shp < 1):
        raise InputError(f"shape must be 2 integers >= 1 (nx, ny), got {shape!r}")
    roifile = _optional("roifile", "reading ImageJ ROIs")
    from skimage import draw

    try:
        rois = roifile.roiread(os.fspath(path))
    except Exception as e:  # noqa: BLE001 - roifile's own error for a non-ROI file
        raise InputError(f"cannot read {os.fspath(path)!r} as ImageJ ROIs: {type(e).__name__}: {e}") from e
    rois = rois if isinstance(rois, list) else [rois]
    lab = np.zeros(tuple(int(n) for n in shp), np.int32)
    for k, roi in enumerate(rois, 1):  # one polygon per ROI (tens), rasterised by scikit-image
        c = roi.coordinates()
        rr, cc = draw.polygon(c[:, 0], c[:, 1], lab.shape)
        lab[rr, cc] = k
    return lab
