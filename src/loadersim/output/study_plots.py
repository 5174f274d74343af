"""Figures of the design studies: the tolerance study's orientation errors and sensitivities.

The study computes (``loadersim.studies.tolerance.ToleranceStudy.plot``); these draw
what they are handed: arrays and rows, no study object is imported.
"""

from __future__ import annotations

import math

import numpy as np

from .figures import figure_axes

__all__ = ["plot_orientation_errors", "plot_sensitivities"]


def plot_orientation_errors(errors, labels, *, ax=None):
    """Histogram of each assembly's largest orientation error, one per log, in degrees.

    Parameters
    ----------
    errors : sequence of array-like, shape (m,) [rad]
        Per log: each sample's max over time of the angle of R_true R_nom^T
        (NaN for an assembly that did not close: left out).
    labels : sequence of str
        The logs' names.
    ax : matplotlib Axes, optional
    """
    fig, ax = figure_axes(ax, figsize=(7.0, 4.5), layout="constrained")
    finite = [np.degrees(np.asarray(e, float)[np.isfinite(e)]) for e in errors]
    top = max((float(e.max()) for e in finite if e.size), default=0.0)
    bins = np.linspace(0.0, top * 1.05 if top > 0 else 1e-6, 31)
    for e, label in zip(finite, labels, strict=True):
        ax.hist(e, bins=bins, alpha=0.6, label=f"{label} ({e.size} assemblies)")
    ax.set(xlabel="largest orientation error over the log [deg]", ylabel="assemblies",
           title="orientation error of the as-built platform")  # fmt: skip
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def plot_sensitivities(rows, title: str, *, top: int = 12, ax=None):
    """Horizontal bars of the effect of each tolerance on one output, largest first.

    Parameters
    ----------
    rows : sequence of dict
        Rows of one output and one log with ``dimension``, ``effect`` (the output's
        change for one tolerance) and ``rank``.
    title : str
    top : int
        Bars drawn at most (the highest ranks).
    ax : matplotlib Axes, optional
    """
    fig, ax = figure_axes(ax, figsize=(7.0, 5.0), layout="constrained")
    rows = sorted(rows, key=lambda r: r["rank"])[: max(int(top), 1)]
    effects = [r["effect"] if math.isfinite(r["effect"]) else 0.0 for r in rows]
    y = np.arange(len(rows))[::-1]
    ax.barh(y, effects, color=["C3" if e < 0 else "C0" for e in effects])
    ax.set_yticks(y, [r["dimension"] for r in rows])
    ax.axvline(0.0, color="0.3", lw=0.8)
    ax.set(xlabel="change of the output for one tolerance (slope x tolerance)", title=title)
    ax.grid(True, axis="x", alpha=0.3)
    if not rows:
        ax.text(0.5, 0.5, "no toleranced dimension", ha="center", transform=ax.transAxes)
    return fig
