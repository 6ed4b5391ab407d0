"""Figures of the RVE studies (:mod:`myoscale.studies.rve`, SPEC.md §10).

matplotlib is imported lazily, with the Agg backend when there is no display.
"""
from __future__ import annotations

import os
from typing import List, Mapping

from ..errors import InputError

__all__ = ["plot_curves", "save_study_figures"]


def _figure():
    import matplotlib

    if matplotlib.get_backend().lower() != "agg" and not (os.environ.get("DISPLAY")
                                                          or os.environ.get("WAYLAND_DISPLAY")):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots()


def plot_curves(results: Mapping[str, Mapping], title: str = "", ax=None):
    """One curve per case: force (two-step cases) or homogenised stress (compression cases)
    against the stretch. Returns the axes."""
    if not isinstance(results, Mapping) or not results:
        raise InputError("results must be a non-empty mapping case name -> result of myoscale.studies.rve")
    if ax is None:
        _, ax = _figure()
    ylabel = None
    for name, r in results.items():
        if not isinstance(r, Mapping) or "stretch" not in r or not ({"force", "stress"} & set(r)):
            raise InputError(f"results[{name!r}] is not a case result (stretch and force or stress)")
        key = "force" if "force" in r else "stress"
        ylabel = "axial reaction force on z = 1 (N)" if key == "force" else "homogenised stress (N/cm^2)"
        ax.plot(r["stretch"], r[key], marker=".", label=name)
    ax.set_xlabel("stretch λ")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend()
    return ax


def save_study_figures(folder, study: str, results: Mapping[str, Mapping]) -> List[str]:
    """Write <study>.png into a myoscale.output.ResultsFolder; returns the file names."""
    ax = plot_curves(results, title=f"RVE study: {study}")
    name = f"{study}.png"
    folder.write_figure(name, ax.figure)
    import matplotlib.pyplot as plt

    plt.close(ax.figure)
    return [name]


