"""Figures of the image-based continuum studies (:mod:`myoscale.studies.image_studies`, SPEC.md §9.2).

matplotlib is imported only when a figure is drawn (:func:`myoscale.plots.new_figure`).
"""
from __future__ import annotations

from typing import Mapping, Optional, Sequence, Tuple

import numpy as np

from .. import _validate
from ..errors import InputError
from . import new_figure

__all__ = ["force_activation_figure", "fibre_stretch_figure", "tendon_figure"]

_STATS = ("median", "mean", "q1", "q3", "min", "max")


def _curve(name: str, x, y) -> Tuple[np.ndarray, np.ndarray]:
    a = _validate.array(f"{name} x", x, ndim=1)
    b = _validate.array(f"{name} y", y, ndim=1)
    if a.shape != b.shape or a.size == 0:
        raise InputError(f"{name}: x and y must be non-empty and of one length, got {a.shape} and {b.shape}")
    return a, b


def force_activation_figure(curves: Mapping[str, Tuple[Sequence[float], Sequence[float]]],
                            title: Optional[str] = None):
    """Contractile force (N) against activation, one line per case: curves maps a label to
    (activation (S,), force (S,)). Returns the Figure."""
    if not isinstance(curves, Mapping) or not curves:
        raise InputError(f"curves must be a non-empty mapping label -> (activation, force), got {curves!r}")
    data = {str(k): _curve(f"curves[{k!r}]", *_pair(k, c)) for k, c in curves.items()}
    fig = new_figure(figsize=(6.0, 4.2), layout="constrained")
    ax = fig.subplots()
    for label, (a, f) in data.items():
        ax.plot(np.concatenate([[0.0], a]), np.concatenate([[0.0], f]), marker="o", ms=3, label=label)
    ax.set_xlabel("activation α")
    ax.set_ylabel("contractile force F (N)")
    ax.grid(alpha=0.3)
    if len(data) > 1:
        ax.legend()
    if title:
        ax.set_title(title)
    return fig


def _pair(key, value):
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise InputError(f"curves[{key!r}] must be a pair (x, y) of arrays, got {type(value).__name__}")
    return value


def fibre_stretch_figure(cases: Mapping[str, Mapping[str, float]], title: Optional[str] = None):
    """The muscle-fibre stretch statistics per case as box plots: the box spans the quartiles,
    the line is the median, the whiskers min and max, the dot the mean. cases maps a label
    to a mapping with the keys median, mean, q1, q3, min, max. Returns the Figure."""
    if not isinstance(cases, Mapping) or not cases:
        raise InputError(f"cases must be a non-empty mapping label -> statistics, got {cases!r}")
    stats = []
    for k, st in cases.items():
        if not isinstance(st, Mapping) or any(s not in st for s in _STATS):
            raise InputError(f"cases[{k!r}] must be a mapping with the keys {', '.join(_STATS)}")
        stats.append({"label": str(k), "med": _validate.finite(f"cases[{k!r}].median", st["median"]),
                      "mean": _validate.finite(f"cases[{k!r}].mean", st["mean"]),
                      "q1": _validate.finite(f"cases[{k!r}].q1", st["q1"]),
                      "q3": _validate.finite(f"cases[{k!r}].q3", st["q3"]),
                      "whislo": _validate.finite(f"cases[{k!r}].min", st["min"]),
                      "whishi": _validate.finite(f"cases[{k!r}].max", st["max"]), "fliers": []})
    fig = new_figure(figsize=(6.0, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.bxp(stats, showmeans=True, meanprops={"marker": "o", "markerfacecolor": "k", "markeredgecolor": "k",
                                             "markersize": 4})
    ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
    ax.set_ylabel("muscle-fibre stretch λ = |F N|")
    ax.grid(alpha=0.3, axis="y")
    if title:
        ax.set_title(title)
    return fig


def tendon_figure(displacement, force, homogeneous=None, reference=None, title: Optional[str] = None):
    """IMG-1: the tendon's axial reaction force (N) against the top displacement (cm), with the
    free-lateral homogeneous force and, if given, a reference (e.g. finite elements) of the
    same length. Returns the Figure."""
    d, f = _curve("force", displacement, force)
    fig = new_figure(figsize=(6.0, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(d, f, marker="o", ms=3, label="RK / SCNI")
    for name, other, style in (("homogeneous uniaxial (§6.4)", homogeneous, ":"), ("reference", reference, "--")):
        if other is not None:
            _, g = _curve(name, displacement, other)
            ax.plot(d, g, ls=style, label=name)
    ax.set_xlabel("top displacement (cm)")
    ax.set_ylabel("axial reaction force (N)")
    ax.grid(alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    return fig
