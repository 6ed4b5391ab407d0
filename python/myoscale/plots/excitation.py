"""Figures of the excitation models (SPEC.md §1): the FitzHugh-Nagumo cable of the demo."""
from __future__ import annotations

import numpy as np

from . import colormap, new_figure


__all__ = ["fhn_cable_figure"]


def fhn_cable_figure(res, arrival, speed: float, title: str = "FitzHugh-Nagumo cable (S1, Is = -800 at x = 0)"):
    """V(x) at the snapshot times (top) and V(t) at the probes (bottom) of a ``CableResult``.

    `arrival` are the probes' arrival times (NaN where none), `speed` the wave speed
    (both as in the demo's JSON). Returns the Figure.
    """
    fig = new_figure(figsize=(8, 7), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1)
    cmap = colormap("viridis")
    n = len(res.snapshot_times)
    for k, (t, V) in enumerate(zip(res.snapshot_times, res.snapshots_v)):
        ax1.plot(res.x, V, color=cmap(k / max(1, n - 1)), label=f"t = {t:g}")
    ax1.set(xlabel="x (model units)", ylabel="V", title=f"{title}: V(x)")
    ax1.legend(fontsize=7, ncol=3)
    for j, x in enumerate(res.probe_x):
        lab = f"x = {x:g}" + (f" (arrival {arrival[j]:.2f})" if np.isfinite(arrival[j]) else "")
        ax2.plot(res.t, res.probe_v[:, j], label=lab)
    ax2.axhline(0.0, color="0.6", lw=0.8, ls="--")
    ax2.set(xlabel="t (model units)", ylabel="V", title=f"V(t) at the probes; wave speed {speed:.3f}")
    ax2.legend(fontsize=7)
    return fig
