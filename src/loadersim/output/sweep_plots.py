"""Figures of design studies: a heat map of one figure by design and log.

Receives the matrix and its labels (``DesignSweep.plot`` computes them) and only draws.
"""

from __future__ import annotations

import numpy as np

from .figures import figure_axes

__all__ = ["plot_heatmap"]

#: Cells up to which the values are written into them by default.
ANNOTATE_CELLS = 400


def plot_heatmap(
    values,
    *,
    rows,
    columns,
    label: str,
    title: str = "",
    limit: float | None = None,
    ax=None,
    annotate: bool | None = None,
):
    """Draw ``values`` as a heat map, rows down and columns across.

    Parameters
    ----------
    values : array-like, shape (n_rows, n_columns)
        The figure of each cell; NaN cells (a design outside its strokes on that log)
        are drawn grey and marked "out".
    rows, columns : sequence of str
        The rows' and columns' labels (designs, logs).
    label : str
        What the values are, with their unit (the colour bar's label).
    title : str
        The axes' title.
    limit : float, optional
        A limit of the values (1 for a share of a design's limit): cells above it are
        outlined in red and the colour scale reaches at least to it.
    ax : matplotlib Axes, optional
        Draw into it; default a new figure.
    annotate : bool, optional
        Write each value into its cell; default when there are at most
        :data:`ANNOTATE_CELLS` cells.

    Returns
    -------
    matplotlib.figure.Figure
    """
    v = np.asarray(values, dtype=float)
    n, m = v.shape
    size = (min(5.5 + 0.9 * m, 14.0), min(2.2 + 0.32 * n, 16.0))
    fig, ax = figure_axes(ax, figsize=size, layout="constrained")
    finite = v[np.isfinite(v)]
    vmax = max(finite.max(initial=0.0), limit or 0.0)
    cmap = _cmap()
    im = ax.imshow(np.ma.masked_invalid(v), cmap=cmap, vmin=0.0, vmax=vmax or 1.0,
                   aspect="auto", interpolation="nearest")  # fmt: skip
    fig.colorbar(im, ax=ax, label=label)
    if annotate is None:
        annotate = v.size <= ANNOTATE_CELLS
    for i, j in zip(*np.nonzero(~np.isfinite(v)), strict=True):
        ax.text(j, i, "out", ha="center", va="center", fontsize="x-small", color="0.2")
    if annotate:
        for i, j in zip(*np.nonzero(np.isfinite(v)), strict=True):
            ax.text(j, i, f"{v[i, j]:.3g}", ha="center", va="center", fontsize="x-small",
                    color="white" if v[i, j] > 0.6 * (vmax or 1.0) else "black")  # fmt: skip
    if limit is not None:
        for i, j in zip(*np.nonzero(v > limit), strict=True):
            ax.add_patch(_cell_outline(i, j))
    ax.set_xticks(range(m), [str(c) for c in columns], rotation=30, ha="right")
    ax.set_yticks(range(n), [str(r) for r in rows])
    if n > 40:  # too many names to read: every k-th
        k = int(np.ceil(n / 40))
        ax.set_yticks(range(0, n, k), [str(r) for r in rows][::k])
    ax.set(xlabel="log", ylabel="design", title=title)
    return fig


def _cmap():
    import matplotlib

    return matplotlib.colormaps["viridis"].with_extremes(bad="0.85")


def _cell_outline(i: int, j: int):
    from matplotlib.patches import Rectangle

    return Rectangle((j - 0.5, i - 0.5), 1.0, 1.0, fill=False, edgecolor="red", lw=1.5)
