"""Figures of the package (issue #11: numerics modules never import matplotlib).

One module per area: :mod:`.excitation` (the demo's FHN cable), :mod:`.crossbridge`, ...
The functions take a model's results and return matplotlib Figures (or draw on given
axes); matplotlib is imported only when a figure is drawn. :func:`new_figure` draws on
the Agg canvas without pyplot or a global backend change, so plotting works on a
headless machine and leaves an interactive session's backend alone. Save figures with
:meth:`myoscale.output.ResultsFolder.write_figure` (atomic) or ``fig.savefig``.
"""
from __future__ import annotations

__all__: list = ["new_figure", "colormap"]  # the submodules are imported by name


def new_figure(**kwargs):
    """A matplotlib Figure on an Agg canvas (no pyplot, no global backend change).

    Keyword arguments go to ``matplotlib.figure.Figure`` (figsize, layout, ...).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def colormap(name: str = "viridis"):
    """A matplotlib colormap by name."""
    import matplotlib

    return matplotlib.colormaps[name]
