"""Figures of the 3D FitzHugh-Nagumo (SPEC.md §1.5): the arrival-time field on slices."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from .. import _validate as v
from ..errors import InputError
from . import colormap, new_figure

__all__ = ["arrival_slices"]


def arrival_slices(model, arrival, axis: int = 2, positions: Optional[Sequence[float]] = None,
                   title: str = "arrival time", unit: str = "ms"):
    """The arrival-time field on the node planes x_axis = position (default: the middle plane).

    model: a :class:`myoscale.excitation.monodomain.Monodomain` (its nodes are
    used; any node set: a plane holds the nodes within 1e-9 of it); arrival (N,)
    per node (NaN where the wave never arrived, drawn grey). Returns the Figure.
    """
    from ..excitation.monodomain import Monodomain

    if not isinstance(model, Monodomain):
        raise InputError(f"model must be a Monodomain, got {type(model).__name__}")
    x = model.nodes
    t = v.array("arrival", arrival, shape=(x.shape[0],), finite=False)
    dim = x.shape[1]
    axis = v.positive_int("axis", axis, minimum=0)
    if axis >= dim or dim < 2:
        raise InputError(f"axis must be < the model's dimension ({dim}; 2D or 3D models), got {axis}")
    levels = np.unique(np.round(x[:, axis], 9))
    if positions is None:
        positions = [levels[levels.size // 2]]
    pos = v.array("positions", positions, ndim=1, min_size=1)
    others = [i for i in range(dim) if i != axis][:2]
    fig = new_figure(figsize=(4.5 * pos.size, 4.5), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, pos.size))
    cmap = colormap("viridis")
    finite = t[np.isfinite(t)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    names = "xyz"
    im = None
    for ax, p in zip(axes, pos):
        sel = np.abs(x[:, axis] - p) < 1e-9 * max(1.0, abs(p)) + 1e-9
        if not sel.any():
            raise InputError(f"positions: no node plane at x_{axis} = {p} (planes: {levels.tolist()[:10]}...)")
        xs = x[sel]
        ts = t[sel]
        bad = ~np.isfinite(ts)
        ax.scatter(xs[bad, others[0]], xs[bad, others[1]], c="0.8", s=12, marker="s")
        im = ax.scatter(xs[~bad, others[0]], xs[~bad, others[1]], c=ts[~bad], cmap=cmap, vmin=vmin, vmax=vmax,
                        s=14, marker="s")
        ax.set(xlabel=f"{names[others[0]]} (cm)", ylabel=f"{names[others[1]]} (cm)",
               title=f"{names[axis]} = {p:g}", aspect="equal")
    if im is not None:
        fig.colorbar(im, ax=list(axes), label=f"{title} ({unit})")
    return fig
