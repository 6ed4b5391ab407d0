"""Figures of the coupled pipeline (SPEC.md §11; :mod:`myoscale.studies.pipeline`): rate coding,
calcium and activation at a probe, the arrival-time map.

matplotlib is imported only when a figure is drawn (:func:`myoscale.plots.new_figure`).
"""
from __future__ import annotations

from typing import Dict, Mapping, Sequence, Tuple

import numpy as np

from .. import _validate as v
from ..errors import InputError
from . import new_figure

__all__ = ["rate_coding_figure", "probes_figure", "arrival_figure", "motor_units_figure"]


def _series(name: str, times: np.ndarray, series: Mapping) -> Dict[str, np.ndarray]:
    if not isinstance(series, Mapping) or not series:
        raise InputError(f"{name} must be a non-empty mapping label -> array, got {type(series).__name__}")
    return {str(k): v.array(f"{name}[{k!r}]", a, shape=times.shape) for k, a in series.items()}


def rate_coding_figure(times, forces: Mapping, intervals: Sequence[float], max_force: Mapping,
                       mean_force: Mapping, stop: float = 40.0):
    """Left: F(t) for every stimulation interval; right: max F and mean F over [0, stop] against
    T_int (SPEC.md §11 step 7: both decrease with the interval). forces, max_force, mean_force:
    label -> values, in the order of `intervals` (ms)."""
    t = v.array("times", times, ndim=1)
    f = _series("forces", t, forces)
    T = v.array("intervals", intervals, ndim=1)
    if T.size != len(f):
        raise InputError(f"intervals must have one entry per force series ({len(f)}), got {T.size}")
    fig = new_figure(figsize=(10.0, 4.0), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [2, 1]})
    for (label, F), Ti in zip(f.items(), T):
        ax1.plot(t, F, label=f"T_int = {Ti:g} ms")
    ax1.axvline(v.finite("stop", stop), color="0.6", lw=0.8, ls=":")
    ax1.set_xlabel("t (ms)")
    ax1.set_ylabel("reaction force F (N)")
    ax1.set_title("isometric force for trains of stimuli (SPEC.md §11)")
    ax1.legend(loc="lower right")
    order = np.argsort(T)
    labels = list(f)
    ax2.plot(T[order], [max_force[labels[i]] for i in order], "o-", label="max F over the run")
    ax2.plot(T[order], [mean_force[labels[i]] for i in order], "s-", label=f"mean F over [0, {stop:g}] ms")
    ax2.set_xlabel("stimulation interval T_int (ms)")
    ax2.set_ylabel("F (N)")
    ax2.set_title("rate coding")
    ax2.legend()
    return fig


def probes_figure(times, series: Mapping[str, Tuple[np.ndarray, np.ndarray]], probe: str = "p0"):
    """[Ca] (top) and alpha (bottom) at one probe node for every interval: label -> (ca, alpha)."""
    t = v.array("times", times, ndim=1)
    if not isinstance(series, Mapping) or not series:
        raise InputError("series must be a non-empty mapping label -> (calcium, alpha)")
    fig = new_figure(figsize=(7.0, 5.0), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for label, pair in series.items():
        if not isinstance(pair, (tuple, list)) or len(pair) != 2:
            raise InputError(f"series[{label!r}] must be (calcium, alpha)")
        ax1.plot(t, v.array("calcium", pair[0], shape=t.shape), label=label)
        ax2.plot(t, v.array("alpha", pair[1], shape=t.shape), label=label)
    ax1.set_ylabel("[Ca] (µmol/mg)")
    ax1.set_title(f"calcium and activation at the probe node '{probe}' (SPEC.md §3.4)")
    ax2.set_ylabel("activation α")
    ax2.set_xlabel("t (ms)")
    ax1.legend()
    return fig


def arrival_figure(nodes, arrival, label: str = ""):
    """The first pulse time per node on the mid plane x = const (y horizontal, z vertical)."""
    x = v.array("nodes", nodes, shape=(None, 3))
    a = v.array("arrival", arrival, shape=(x.shape[0],), finite=False)
    xs = np.unique(x[:, 0])
    mid = xs[len(xs) // 2]
    sel = np.abs(x[:, 0] - mid) <= 1e-9 * (1 + abs(mid))
    fig = new_figure(figsize=(7.0, 3.5), layout="constrained")
    ax = fig.subplots()
    sc = ax.scatter(x[sel, 1], x[sel, 2], c=a[sel], cmap="viridis", s=40, marker="s")
    fig.colorbar(sc, ax=ax, label="first pulse time (ms)")
    ax.set_xlabel("y (cm, along the fibres)")
    ax.set_ylabel("z (cm)")
    ax.set_aspect("equal")
    ax.set_title(f"first pulse time on the plane x = {mid:g} cm" + (f" ({label})" if label else ""))
    return fig


def motor_units_figure(times, unit_forces: Mapping, drives: Sequence[float], totals: Mapping, stop: float = 40.0):
    """Left: each unit's force share (stacked, coupling.unit_forces) at the highest drive level, and the
    total; right: mean force over [0, stop] of every unit against the drive (recruitment: small units
    first) and the total. unit_forces: label -> (T, U); totals: label -> (T,), in the order of `drives`."""
    t = v.array("times", times, ndim=1)
    if not isinstance(unit_forces, Mapping) or not unit_forces:
        raise InputError("unit_forces must be a non-empty mapping label -> (T, U) array")
    fu = {str(k): v.array(f"unit_forces[{k!r}]", a, shape=(t.size, None)) for k, a in unit_forces.items()}
    tot = _series("totals", t, totals)
    E = v.array("drives", drives, ndim=1)
    if E.size != len(fu) or set(tot) != set(fu):
        raise InputError(f"drives and totals must have one entry per unit_forces series ({len(fu)})")
    stop = v.finite("stop", stop)
    labels = list(fu)
    top = labels[int(np.argmax(E))]
    fig = new_figure(figsize=(10.0, 4.0), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [2, 1]})
    ax1.stackplot(t, fu[top].T, lw=0.3)
    ax1.plot(t, tot[top], "k-", lw=1.0, label=f"total (drive {E.max():g})")
    ax1.axvline(stop, color="0.6", lw=0.8, ls=":")
    ax1.set_xlabel("t (ms)")
    ax1.set_ylabel("force share of each unit (N, stacked)")
    ax1.set_title("motor-unit forces (SPEC.md §4, §11)")
    ax1.legend(loc="upper right")
    order = np.argsort(E)
    sel = t <= stop
    mean = np.array([fu[labels[i]][sel].mean(axis=0) for i in order])  # (levels, U)
    ax2.plot(E[order], mean, "-", color="0.6", lw=0.6)
    ax2.plot(E[order], [tot[labels[i]][sel].mean() for i in order], "ko-", label="total")
    ax2.set_xlabel("drive E")
    ax2.set_ylabel(f"mean F over [0, {stop:g}] ms (N)")
    ax2.set_title("recruitment and rate coding")
    ax2.legend()
    return fig
