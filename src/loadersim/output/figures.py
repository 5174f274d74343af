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
