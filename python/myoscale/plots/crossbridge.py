"""Figures of the Huxley cross-bridge model (:mod:`myoscale.crossbridge`).

matplotlib is imported lazily, with the Agg backend when there is no display,
so the numerics module never imports it.
"""
from __future__ import annotations

import os
from typing import Optional

from ..crossbridge import HillFit, HuxleyRun, steady_state
from ..errors import InputError

__all__ = ["plot_run", "plot_force_velocity"]


def _axes(ax):
    if ax is not None:
        return ax
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg",) and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _, ax = plt.subplots()
    return ax


def plot_run(run: HuxleyRun, ax=None, analytic_v: Optional[float] = None, params=None):
    """Plot n(x) at the last level of a run (and the analytic steady state for v = analytic_v)."""
    if not isinstance(run, HuxleyRun):
        raise InputError(f"run must be a HuxleyRun, got {type(run).__name__}")
    ax = _axes(ax)
    ax.plot(run.x, run.n, label=f"{run.scheme}, t = {run.t_end:g}")
    if analytic_v is not None:
        ax.plot(run.x, steady_state(run.x, analytic_v, params), "k--", label=f"n_s, v = {analytic_v:g}")
    ax.set_xlabel("x (normalised by r)")
    ax.set_ylabel("n")
    ax.legend()
    return ax


def plot_force_velocity(fit: HillFit, ax=None):
    """Plot Q1(v)/Q1(0) and the fitted Hill curve (works headless: Agg)."""
    if not isinstance(fit, HillFit):
        raise InputError(f"fit must be a HillFit, got {type(fit).__name__}")
    ax = _axes(ax)
    ax.plot(fit.v, fit.ratio, "o", ms=2, label="Huxley Q1(v)/Q1(0)")
    ax.plot(fit.v, fit.fitted, "-", label=f"Hill fit, a_H = {fit.a_h:.3f}")
    ax.set_xlabel("shortening velocity v (1/s, x normalised by r)")
    ax.set_ylabel("P/P0")
    ax.set_title(f"force-velocity, V_max = {fit.v_max:.3f}")
    ax.legend()
    return ax
