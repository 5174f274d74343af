"""Figures of a closed-loop simulation (:class:`loadersim.control.servo.SimulationResult`).

matplotlib with the non-interactive Agg backend (files only). Long runs are
decimated to at most 20 000 points per curve for plotting only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["FIGURES", "plot_simulation"]

#: Names of the figures :func:`plot_simulation` writes (``<name>.png``).
FIGURES = ("tracking", "error", "forces", "power")
_MAX_POINTS = 20_000


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _every(n: int) -> slice:
    return slice(None, None, max(1, n // _MAX_POINTS))


def plot_simulation(result, path=None, *, compare=None) -> dict:
    """Tracking, error, force and power figures of a run.

    Parameters
    ----------
    result : SimulationResult
    path : str or Path, optional
        Directory to write ``tracking.png``, ``error.png``, ``forces.png`` and
        ``power.png`` into (figures closed after writing); None: return them open.
    compare : SimulationResult, optional
        A second run (e.g. without feed-forward) drawn in the error figure.

    Returns
    -------
    dict of name -> Figure (path None) or name -> Path of the PNG.
    """
    plt = _pyplot()
    r = result
    sl = _every(r.t.size)
    ff = "FF+PD" if r.settings.get("feedforward") else "PD"
    figs = {
        "tracking": _tracking_figure(plt, r, sl, ff),
        "error": _error_figure(plt, r, sl, ff, compare),
        "forces": _forces_figure(plt, r, sl),
        "power": _power_figure(plt, r, sl),
    }

    if path is None:
        return figs
    out = Path(path)
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    for name, f in figs.items():
        written[name] = out / f"{name}.png"
        f.savefig(written[name], dpi=110)
        plt.close(f)
    return written


def _tracking_figure(plt, r, sl: slice, ff: str):
    """Desired and actual lengths s1, s4 [mm] and angles roll, pitch [deg] over t [s]."""
    t = r.t[sl]
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True, constrained_layout=True)
    for j, name in enumerate(("1", "4")):
        ax = axes[0, j]
        ax.plot(t, 1e3 * r.s_des[sl, j], "k--", lw=1, label="desired")
        ax.plot(t, 1e3 * r.s[sl, j], lw=1, label=f"actual ({ff})")
        ax.set_ylabel(f"s{name} [mm]")
        ax.legend(loc="best", fontsize=8)
    for j, name in enumerate(("roll", "pitch")):
        ax = axes[1, j]
        ax.plot(t, np.rad2deg(r.q_des[sl, j]), "k--", lw=1, label="desired")
        ax.plot(t, np.rad2deg(r.q[sl, j]), lw=1, label="actual")
        ax.set_ylabel(f"{name} [deg]")
        ax.set_xlabel("t [s]")
    fig.suptitle("Tracking of the plan")
    return fig


def _error_figure(plt, r, sl: slice, ff: str, compare):
    """Tracking errors e1, e4 = s_des - s [mm] over t [s], with ``compare``'s if given."""
    t = r.t[sl]
    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True, constrained_layout=True)
    for j, name in enumerate(("1", "4")):
        ax = axes[j]
        ax.plot(t, 1e3 * r.error[sl, j], lw=1, label=ff)
        if compare is not None:
            cf = "FF+PD" if compare.settings.get("feedforward") else "PD"
            cs = _every(compare.t.size)
            ax.plot(compare.t[cs], 1e3 * compare.error[cs, j], lw=1, alpha=0.7, label=cf)
        ax.set_ylabel(f"e{name} = s_des - s [mm]")
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Tracking error")
    return fig


def _forces_figure(plt, r, sl: slice):
    """Commanded and applied forces F1, F4 [kN] over t [s], with the force limits."""
    t = r.t[sl]
    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True, constrained_layout=True)
    fmax = r.settings.get("force_max_N", [np.nan, np.nan])
    for j, name in enumerate(("1", "4")):
        ax = axes[j]
        ax.plot(t, 1e-3 * r.F_cmd[sl, j], lw=0.8, alpha=0.7, label="commanded")
        ax.plot(t, 1e-3 * r.F[sl, j], lw=1, label="applied")
        for sgn in (1, -1):
            ax.axhline(sgn * 1e-3 * fmax[j], color="r", lw=0.8, ls=":")
        ax.set_ylabel(f"F{name} [kN]")
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Actuator forces (dotted: force limit)")
    return fig


def _power_figure(plt, r, sl: slice):
    """Actuator powers N1, N4 = F s_dot [kW] over t [s]."""
    t = r.t[sl]
    fig, ax = plt.subplots(figsize=(11, 4), constrained_layout=True)
    p = r.power
    for j, name in enumerate(("1", "4")):
        ax.plot(t, 1e-3 * p[sl, j], lw=1, label=f"N{name} = F{name} sdot{name}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("power [kW]")
    ax.legend(loc="best", fontsize=8)
    fig.suptitle("Actuator power")
    return fig
