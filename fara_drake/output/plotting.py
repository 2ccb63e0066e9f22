"""Figures on explicit matplotlib `Figure` objects, in one house style.

Nothing here changes matplotlib's global state. No backend is chosen: a Figure made
directly (not through pyplot) is not registered with any GUI and renders PNG through
Agg whatever the session's backend is, so a notebook keeps its own. The style is applied
with `rc_context` only while a figure is built (`styled`, `subplots`) and while it is
written (`save`): tick labels and simplified paths are made at render time, so saving
needs the style as much as drawing does."""

from __future__ import annotations

import functools
import io

import matplotlib
from matplotlib.figure import Figure

from .results import atomic_write_bytes

# One colour per method, so every figure of the package reads the same way; a method
# not listed (a user's controller) takes matplotlib's colour cycle.
COLORS = {
    "A1": "#1f77b4",
    "A2": "#ff7f0e",
    "A3": "#2ca02c",
    "A4": "#9467bd",
    "A5": "#d62728",
    "A4-as-printed": "#8c564b",
    "CTC": "#7f7f7f",
}
STYLE = {
    "font.size": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.fontsize": 8,
    "path.simplify_threshold": 0.5,
}
DPI = 100  # of the figure while it is laid out
SAVE_DPI = 110  # of the PNG written


def styled(draw):
    """Decorates a drawing function so that everything it makes is in STYLE."""

    @functools.wraps(draw)
    def in_style(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return draw(*args, **kwargs)

    return in_style


@styled
def subplots(nrows: int = 1, ncols: int = 1, *, figsize, **kwargs):
    """(figure, axes) like `pyplot.subplots`, on a new stand-alone Figure with
    constrained layout; `kwargs` go to `Figure.subplots` (sharex, squeeze, ...)."""
    fig = Figure(figsize=figsize, dpi=DPI, layout="constrained")
    return fig, fig.subplots(nrows, ncols, **kwargs)


def save(fig: Figure, path):
    """Writes `fig` as a PNG to `path` atomically (a reader never sees half a file)."""
    return atomic_write_bytes(path, png_bytes(fig))


def png_bytes(fig: Figure) -> bytes:
    """`fig` as PNG data, rendered in STYLE (for a file written with others at once)."""
    buffer = io.BytesIO()
    with matplotlib.rc_context(STYLE):
        fig.savefig(buffer, format="png", dpi=SAVE_DPI)
    return buffer.getvalue()
