"""Figures, kept out of the numerics (scikit-fem's ``visuals`` idea).

Numerics modules never import matplotlib; the functions here take their results and
return matplotlib Figures, one module per scale (``plots.excitation`` for the demo's FHN
cable). matplotlib is imported only when a figure is drawn, and figures are drawn on
the Agg canvas without touching pyplot or the global backend, so plotting works on a
headless machine and does not change an interactive session's backend. Save them with
:meth:`myoscale.output.ResultsFolder.write_figure` (atomic) or ``fig.savefig``.
"""
from __future__ import annotations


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
