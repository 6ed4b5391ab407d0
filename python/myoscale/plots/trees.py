"""Figures of neural trees (SPEC.md §1.4, §2.2): the tree coloured by arrival
time (3D or projected on a coordinate plane) and V(t) at chosen endings."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from ..errors import InputError
from . import colormap, new_figure

__all__ = ["tree_arrival_figure", "ending_potentials_figure"]

_PLANES = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}


def _check_result(result):
    from ..excitation.cable_tree import TreeResult

    if not isinstance(result, TreeResult):
        raise InputError(f"result must be a TreeResult (cable_tree.solve_tree), got {type(result).__name__}")
    return result


def tree_arrival_figure(result, projection: str = "3d", title: Optional[str] = None):
    """The tree's grid edges coloured by arrival time (grey where the wave never
    arrived), endings marked; ``projection`` is ``"3d"``, ``"xy"``, ``"xz"`` or ``"yz"``.
    Returns the Figure."""
    r = _check_result(result)
    if projection not in ("3d", *_PLANES):
        raise InputError(f"projection must be '3d', 'xy', 'xz' or 'yz', got {projection!r}")
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    g = r.grid
    pos, edges, arr = g.positions, g.edges, r.arrival
    seg_t = np.fmax(arr[edges[:, 0]], arr[edges[:, 1]]) if edges.size else np.zeros(0)  # NaN only if both are
    finite = np.isfinite(seg_t)
    norm = Normalize(vmin=np.nanmin(arr) if finite.any() else 0.0, vmax=np.nanmax(arr) if finite.any() else 1.0)
    cmap = colormap("viridis")
    colors = np.where(finite[:, None], cmap(norm(np.where(finite, seg_t, 0.0))), (0.75, 0.75, 0.75, 1.0))
    fig = new_figure(figsize=(7, 6), layout="constrained")
    if projection == "3d":
        from mpl_toolkits.mplot3d.art3d import Line3DCollection

        ax = fig.add_subplot(projection="3d")
        ax.add_collection(Line3DCollection(pos[edges], colors=colors, linewidths=1.2))
        e = pos[g.endings]
        ax.scatter(e[:, 0], e[:, 1], e[:, 2], s=8, c="k")
        for k, lab in enumerate("xyz"):
            getattr(ax, f"set_{lab}lim")(pos[:, k].min(), pos[:, k].max() + 1e-12)
        ax.set(xlabel="x", ylabel="y", zlabel="z")
    else:
        i, j = _PLANES[projection]
        ax = fig.add_subplot()
        ax.add_collection(LineCollection(pos[edges][:, :, [i, j]], colors=colors, linewidths=1.2))
        ax.scatter(pos[g.endings, i], pos[g.endings, j], s=8, c="k", zorder=3)
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set(xlabel=projection[0], ylabel=projection[1])
    from matplotlib.cm import ScalarMappable

    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="arrival time (first V < 0)")
    ax.set_title(title or f"Neural tree: {len(g)} nodes, {len(g.endings)} endings")
    return fig


def ending_potentials_figure(result, endings: Optional[Sequence[int]] = None, title: Optional[str] = None):
    """V(t) at endings recorded as probes (``solve_tree(..., probe_nodes=grid.endings)``),
    with their NMJ events marked. ``endings``: indices into ``grid.endings`` (default:
    every recorded ending, at most 8). Returns the Figure."""
    r = _check_result(result)
    ends = np.asarray(r.grid.endings)
    recorded = {int(q): j for j, q in enumerate(r.probe_nodes)}
    if endings is None:
        chosen = [k for k in range(ends.size) if int(ends[k]) in recorded][:8]
    else:
        chosen = list(np.atleast_1d(endings))
    for k in chosen:
        if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)) or not 0 <= k < ends.size:
            raise InputError(f"endings must be indices into grid.endings (0..{ends.size - 1}), got {k!r}")
        if int(ends[k]) not in recorded:
            raise InputError(f"ending {k} (grid node {int(ends[k])}) was not recorded: pass it in probe_nodes")
    if not chosen:
        raise InputError("no ending was recorded: run solve_tree with probe_nodes=grid.endings")
    fig = new_figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.add_subplot()
    for k in chosen:
        line, = ax.plot(r.probe_t, r.probe_v[:, recorded[int(ends[k])]], lw=1.0, label=f"ending {k}")
        ev = r.events_at(k)
        ax.plot(ev, np.zeros_like(ev), "v", color=line.get_color(), ms=6)
    ax.axhline(0.0, color="0.6", lw=0.8, ls="--")
    ax.set(xlabel="t (model units)", ylabel="V", title=title or "V(t) at the endings (triangles: NMJ events)")
    ax.legend(fontsize=7, ncol=2)
    return fig
