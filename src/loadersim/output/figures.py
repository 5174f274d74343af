"""What every figure shares: Matplotlib on first use, the plot convention, decimation.

The plot convention of every result that draws (``Plan``, ``SweepResult``,
``SimulationResult``, ``WorkspaceMap``, ``StaticsMap``)::

    result.plot(kind=None, *, ax=None, **options) -> matplotlib.figure.Figure

``kind`` is one of the class attribute ``PLOT_KINDS`` (the first is the default); ``ax``
draws a kind of one axes into the caller's Axes (the Figure returned is then
``ax.figure``); a kind of several axes refuses ``ax``, and an unknown kind is refused
with the list of ``PLOT_KINDS`` (:func:`plot_kind`).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import InputError

__all__ = [
    "ZOOM_S",
    "Zoom",
    "close",
    "decimate_for_plot",
    "decimation_step",
    "figure_axes",
    "new_figure",
    "plot_kind",
    "pyplot",
]


def pyplot():
    """``matplotlib.pyplot`` with the non-interactive Agg backend (files only)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def new_figure(**kw):
    """A new matplotlib Figure (Agg)."""
    return pyplot().figure(**kw)


def close(fig) -> None:
    """Release a figure's memory (pyplot keeps every figure it made)."""
    pyplot().close(fig)


def figure_axes(ax, **subplots):
    """(Figure, Axes) to draw a kind of one axes into: ``ax`` and its figure, or a new
    figure of one Axes made with ``pyplot().subplots(**subplots)``."""
    return (ax.figure, ax) if ax is not None else pyplot().subplots(**subplots)


def plot_kind(owner: str, kinds: tuple[str, ...], single: tuple[str, ...], kind, ax):
    """The (kind, ax) a ``plot(kind, ax=ax)`` call of ``owner`` draws, checked.

    Parameters
    ----------
    owner : str
        The result's class name, for the messages.
    kinds : tuple of str
        The owner's ``PLOT_KINDS``; None picks the first.
    single : tuple of str
        The kinds that draw one axes (the only ones ``ax`` may be given for).
    kind : str or None
        As the caller gave it. An Axes given here (the old ``plot(ax)`` of
        ``WorkspaceMap``) is taken as ``ax``, with a DeprecationWarning.
    ax : matplotlib Axes or None

    Raises
    ------
    InputError
        An unknown kind (the message lists ``kinds``), or ``ax`` for a kind that draws
        several axes.
    """
    if kind is not None and not isinstance(kind, str) and hasattr(kind, "figure") and ax is None:
        warnings.warn(
            f"{owner}.plot(ax) is deprecated; give plot(ax=ax)", DeprecationWarning, stacklevel=4
        )
        kind, ax = None, kind
    if kind is None:
        kind = kinds[0]
    if not isinstance(kind, str) or kind not in kinds:
        raise InputError(
            f"{owner}.plot: unknown kind {kind!r}; give one of {', '.join(map(repr, kinds))}"
        )
    if ax is not None and kind not in single:
        fits = f" (it suits {', '.join(map(repr, single))})" if single else ""
        raise InputError(
            f"{owner}.plot({kind!r}) draws several axes and cannot draw into one ax=; "
            f"leave ax out{fits}"
        )
    return kind, ax


def decimation_step(n: int, max_points: int = 20_000) -> int:
    """The k of every k-th sample that leaves a line plot of n samples at most
    ``max_points`` points."""
    return max(1, int(np.ceil(n / max_points)))


def decimate_for_plot(t, *arrays, max_points: int = 20_000):
    """Every k-th sample (:func:`decimation_step`) of ``t`` and ``arrays``."""
    k = decimation_step(t.size, max_points)
    return (t[::k], *(a[::k] for a in arrays))


#: Width of the zoomed window beside every long time trace [s].
ZOOM_S = 4.0


class Zoom:
    """A full time trace beside a zoomed window of ``width_s`` around one sample.

    The window is centred on the sample of largest ``|key|`` (the largest absolute
    value over every column of ``key``), shifted to lie within ``t`` when the trace
    is shorter than the window or the sample is near an end. Build the figure with
    :meth:`figure`; :meth:`columns` gives, for any time base, the two (column, slice)
    pairs to draw: the full trace decimated (:func:`decimation_step`) into column 0,
    every sample of the window into column 1.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time [s], increasing.
    key : ndarray, shape (n,) or (n, m)
        The demand whose largest absolute value centres the window.
    what : str
        What ``key`` is, for the zoom's title (e.g. "|omega demand|").
    width_s : float
        The window's width [s].
    """

    def __init__(self, t, key, what: str, width_s: float = ZOOM_S):
        a = np.abs(np.asarray(key, dtype=float)).reshape(len(t), -1)
        self.peak = int(np.argmax(np.nanmax(a, axis=1))) if len(t) else 0
        self.t_peak = float(t[self.peak]) if len(t) else 0.0
        start = min(max(self.t_peak - width_s / 2, float(t[0])), float(t[-1]) - width_s)
        self.window = (max(start, float(t[0])), max(start, float(t[0])) + width_s)
        self.what = what

    def title(self) -> str:
        """The zoom column's title: the window and the rule that placed it."""
        w = self.window[1] - self.window[0]
        return (
            f"zoom: {w:g} s centred on t = {self.t_peak:.2f} s\n(the sample of largest {self.what})"
        )

    def columns(self, t) -> tuple[tuple[int, slice], tuple[int, slice]]:
        """((0, the decimated full trace), (1, the window's samples)) of time base ``t``."""
        i0, i1 = np.searchsorted(t, self.window, side="left")
        return (0, slice(None, None, decimation_step(len(t)))), (1, slice(i0, i1 + 1))

    def figure(self, nrows: int, height: float):
        """A figure of ``nrows`` rows, each a full trace (wide, the window shaded) and the
        window (narrow); returns (fig, axes of shape (nrows, 2))."""
        fig, axes = pyplot().subplots(
            nrows,
            2,
            figsize=(13, height),
            sharex="col",
            squeeze=False,
            layout="constrained",
            gridspec_kw={"width_ratios": (3, 1)},
        )
        for ax in axes[:, 0]:
            ax.axvspan(*self.window, color="gold", alpha=0.3, lw=0)
        for ax in axes[:, 1]:
            ax.set_xlim(*self.window)
        axes[0, 1].set_title(self.title(), fontsize=9)
        axes[-1, 0].set_xlabel("t [s] (shaded: the zoomed window)")
        axes[-1, 1].set_xlabel("t [s]")
        return fig, axes
