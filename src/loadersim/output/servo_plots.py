"""Figures of a closed-loop simulation (:class:`loadersim.control.simulation.SimulationResult`).

matplotlib with the non-interactive Agg backend (files only); the plot convention of
:mod:`loadersim.output.figures`. Long runs are decimated to at most 20 000 points per
curve for plotting only.
"""

from __future__ import annotations

import numpy as np

from .figures import plot_kind, pyplot

__all__ = ["FIGURES", "SIMULATION_KINDS", "plot_simulation"]

#: The figures of a run (``SimulationResult.PLOT_KINDS``); the first is the default.
SIMULATION_KINDS = ("tracking", "error", "forces", "power")
#: The former name of :data:`SIMULATION_KINDS`.
FIGURES = SIMULATION_KINDS
_MAX_POINTS = 20_000


def _every(n: int) -> slice:
    return slice(None, None, max(1, n // _MAX_POINTS))


def _label(r) -> str:
    return "FF+PD" if r.settings.get("feedforward") else "PD"


def plot_simulation(result, kind: str | None = None, *, ax=None, compare=None):
    """One figure of a run; returns the Figure.

    Parameters
    ----------
    result : SimulationResult
    kind : {"tracking", "error", "forces", "power"}, default "tracking"
        "tracking": desired and actual lengths [mm] and angles [deg]; "error": the
        tracking errors [mm]; "forces": commanded and applied forces [kN] with the
        limit; "power": the actuator powers [kW].
    ax : matplotlib Axes, optional
        For "power": draw into it.
    compare : SimulationResult, optional
        A second run (e.g. without feed-forward), drawn in the "error" figure.
    """
    kind, ax = plot_kind(type(result).__name__, SIMULATION_KINDS, ("power",), kind, ax)
    sl = _every(result.t.size)
    if kind == "tracking":
        return _tracking_figure(result, sl)
    if kind == "error":
        return _error_figure(result, sl, compare)
    if kind == "forces":
        return _forces_figure(result, sl)
    return _power_figure(result, sl, ax)


def _tracking_figure(r, sl: slice):
    """Desired and actual lengths s1, s4 [mm] and angles roll, pitch [deg] over t [s]."""
    t = r.t[sl]
    fig, axes = pyplot().subplots(2, 2, figsize=(11, 6.5), sharex=True, constrained_layout=True)
    for j, name in enumerate(("1", "4")):
        ax = axes[0, j]
        ax.plot(t, 1e3 * r.s_des[sl, j], "k--", lw=1, label="desired")
        ax.plot(t, 1e3 * r.s[sl, j], lw=1, label=f"actual ({_label(r)})")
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


def _error_figure(r, sl: slice, compare):
    """Tracking errors e1, e4 = s_des - s [mm] over t [s], with ``compare``'s if given."""
    t = r.t[sl]
    fig, axes = pyplot().subplots(2, 1, figsize=(11, 6), sharex=True, constrained_layout=True)
    for j, name in enumerate(("1", "4")):
        ax = axes[j]
        ax.plot(t, 1e3 * r.error[sl, j], lw=1, label=_label(r))
        if compare is not None:
            cs = _every(compare.t.size)
            ax.plot(
                compare.t[cs], 1e3 * compare.error[cs, j], lw=1, alpha=0.7, label=_label(compare)
            )
        ax.set_ylabel(f"e{name} = s_des - s [mm]")
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Tracking error")
    return fig


def _forces_figure(r, sl: slice):
    """Commanded and applied forces F1, F4 [kN] over t [s], with the force limits."""
    t = r.t[sl]
    fig, axes = pyplot().subplots(2, 1, figsize=(11, 6), sharex=True, constrained_layout=True)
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


def _power_figure(r, sl: slice, ax):
    """Actuator powers N1, N4 = F s_dot [kW] over t [s]."""
    t = r.t[sl]
    if ax is None:
        fig, ax = pyplot().subplots(figsize=(11, 4), constrained_layout=True)
        fig.suptitle("Actuator power")
    else:
        fig = ax.figure
        ax.set_title("Actuator power")
    p = r.power
    for j, name in enumerate(("1", "4")):
        ax.plot(t, 1e-3 * p[sl, j], lw=1, label=f"N{name} = F{name} sdot{name}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("power [kW]")
    ax.legend(loc="best", fontsize=8)
    return fig
