"""Figures of the image input (SPEC.md §9): a slice of a label volume with fibre glyphs; a segmentation."""
from __future__ import annotations

from typing import Optional

import numpy as np

from .. import _validate
from ..errors import InputError
from . import colormap, new_figure

__all__ = ["slice_figure", "segmentation_figure"]

_AXES = ("x", "y", "z")


def slice_figure(labels, fibres=None, *, axis: str = "z", index: Optional[int] = None, table=None, stride=2,
                 title: str = ""):
    """One slice of a label volume (categorical colours, legend from ``table``) with fibre glyphs.

    ``labels``: an ImageVolume (or a (nx, ny, nz) integer array: unit spacing);
    ``fibres``: (nx, ny, nz, 3) or None; ``axis``: the slice normal ("x", "y", "z");
    ``index``: the slice (default: the middle one); ``table``: a TissueTable naming the
    labels; ``stride``: one glyph every ``stride`` voxels. The glyphs are the fibres'
    in-plane components (headless segments centred on the voxel, sign-free), their
    length scaled by the in-plane fraction. Returns the Figure.
    """
    from ..imaging.volume import ImageVolume

    if isinstance(labels, ImageVolume):
        lab, spacing = labels.data, labels.spacing
    else:
        lab, spacing = np.asarray(labels), np.ones(3)
    if lab.ndim != 3 or lab.dtype.kind not in "biu":
        raise InputError(f"labels must be an integer (nx, ny, nz) volume, got {lab.dtype} {lab.shape}")
    ax_i = _AXES.index(_validate.choice("axis", axis, _AXES))
    n = lab.shape[ax_i]
    k = n // 2 if index is None else _validate.positive_int("index", index, minimum=0)
    if k >= n:
        raise InputError(f"index {k} is outside the {n} slices along {axis}")
    step = _validate.positive_int("stride", stride, minimum=1)
    plane = [a for a in range(3) if a != ax_i]
    sl = np.take(lab, k, axis=ax_i)                           # (n_a, n_b) of the two in-plane axes
    values = np.unique(lab)
    codes = np.searchsorted(values, sl)
    cmap = colormap("tab10")
    fig = new_figure(figsize=(6.5, 5.5), layout="constrained")
    ax = fig.subplots()
    extent = (0, sl.shape[0] * spacing[plane[0]], 0, sl.shape[1] * spacing[plane[1]])
    ax.imshow(codes.T, origin="lower", extent=extent, cmap=cmap, vmin=0, vmax=9, interpolation="nearest")
    from matplotlib.patches import Patch

    handles = []
    for c, v in enumerate(values[:10]):
        name = f"{v}"
        if table is not None:
            try:
                name = f"{v} {table.tissue(int(v))}"
            except InputError:
                name = f"{v} (not in table)"
        handles.append(Patch(color=cmap(c), label=name))
    ax.legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.8)
    if fibres is not None:
        f = _validate.array("fibres", fibres)
        if f.shape != (*lab.shape, 3):
            raise InputError(f"fibres must have shape {(*lab.shape, 3)}, got {f.shape}")
        fs = np.take(f, k, axis=ax_i)[::step, ::step]
        ia, ib = np.meshgrid(np.arange(0, sl.shape[0], step), np.arange(0, sl.shape[1], step), indexing="ij")
        u, v = fs[..., plane[0]], fs[..., plane[1]]
        has = np.linalg.norm(fs, axis=-1) > 0
        xa, xb = (ia[has] + 0.5) * spacing[plane[0]], (ib[has] + 0.5) * spacing[plane[1]]
        ax.quiver(xa, xb, u[has], v[has], angles="xy", pivot="mid", headwidth=0, headlength=0,
                  headaxislength=0, color="k", width=0.003, scale=1.0 / (step * spacing[plane[0]]),
                  scale_units="xy")
    ax.set(xlabel=f"{_AXES[plane[0]]} (cm)", ylabel=f"{_AXES[plane[1]]} (cm)",
           title=title or f"slice {axis} = {k} of {n}")
    return fig


def segmentation_figure(image, segmentation, reference=None, title: str = "", fig=None):
    """A micrograph, its contrast-enhanced image and the fibre instances (with reference outlines).

    ``image`` (nx, ny) grey image; ``segmentation`` a :class:`myoscale.imaging.segmentation.Segmentation`;
    ``reference``: optional (nx, ny) integer labels drawn as red outlines; ``fig``: a Figure or
    SubFigure to draw on (default: a new one). Returns the figure.
    """
    img = _validate.array("image", image)
    if img.ndim != 2 or segmentation.fibres.shape != img.shape:
        raise InputError(f"image must be 2D and match the segmentation {segmentation.fibres.shape}, got {img.shape}")
    if fig is None:
        fig = new_figure(figsize=(13, 4.6), layout="constrained")
    axs = fig.subplots(1, 3)
    panels = [(img, "gray", "micrograph"), (segmentation.enhanced, "gray", "contrast-enhanced"),
              (np.where(segmentation.fibres > 0, segmentation.fibres % 20 + 1, 0), "tab20",
               f"{segmentation.n_fibres} fibres, CT {segmentation.ct.mean():.2f} "
               f"({segmentation.iterations} iterations)")]
    outline = None
    if reference is not None:
        from skimage.segmentation import find_boundaries

        ref = np.asarray(reference)
        if ref.shape != img.shape or ref.dtype.kind not in "biu":
            raise InputError(f"reference must be integer labels of shape {img.shape}, got {ref.dtype} {ref.shape}")
        outline = np.zeros((*img.shape[::-1], 4))
        outline[find_boundaries(ref, mode="inner").T] = (1.0, 0.0, 0.0, 1.0)
    for ax, (a, cm, name) in zip(axs, panels):
        ax.imshow(a.T, origin="upper", cmap=cm, interpolation="nearest")
        if outline is not None:
            ax.imshow(outline, origin="upper", interpolation="nearest")
        ax.set(title=name, xticks=[], yticks=[])
    if title:
        fig.suptitle(title)
    return fig
