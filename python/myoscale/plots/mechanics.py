"""Figures of the mechanics solver (:mod:`myoscale.mechanics`): quasi-static sequences.

matplotlib is imported only when a figure is drawn (:func:`myoscale.plots.new_figure`).
"""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from ..errors import InputError
from ..mechanics.solver import SequenceResult
from . import new_figure

__all__ = ["sequence_figure"]


def sequence_figure(result: SequenceResult, activation: np.ndarray, condition: str, component: int = 2,
                    title: Optional[str] = None, marks: Sequence[float] = ()):
    """Activation, reaction force and Newton iterations against time for a sequence.

    activation: (T,) the (mean) activation at the result's output times; condition: the
    name of the Dirichlet condition whose reaction is drawn (component 0/1/2 = x/y/z);
    marks: times to draw as vertical lines (e.g. where a run was resumed)."""
    if not isinstance(result, SequenceResult):
        raise InputError(f"result must be a SequenceResult, got {type(result).__name__}")
    if condition not in result.reactions:
        raise InputError(f"condition {condition!r} has no reaction; known: {sorted(result.reactions)}")
    a = np.asarray(activation, dtype=float)
    if a.shape != result.times.shape:
        raise InputError(f"activation must have one value per output time {result.times.shape}, got {a.shape}")
    t = result.times
    fig = new_figure(figsize=(7.0, 6.0), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    ax1.plot(t, a, color="tab:orange")
    ax1.set_ylabel("activation α")
    ax2.plot(t, result.reactions[condition][:, component], color="tab:blue")
    ax2.set_ylabel(f"reaction '{condition}' {'xyz'[component]} (N)")
    ax3.bar(t, result.iterations, width=0.8 * float(np.min(np.diff(t))) if t.size > 1 else 0.2, color="0.5")
    ax3.set_ylabel("Newton iterations")
    ax3.set_xlabel("t (ms)")
    for ax in (ax1, ax2, ax3):
        for m in marks:
            ax.axvline(m, color="k", lw=0.6, ls=":")
    if title:
        ax1.set_title(title)
    return fig
