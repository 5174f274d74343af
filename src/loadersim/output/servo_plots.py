"""Figures of a closed-loop simulation (:class:`loadersim.control.simulation.SimulationResult`).

matplotlib with the non-interactive Agg backend (files only); the plot convention of
:mod:`loadersim.output.figures`. Long runs are decimated to at most 20 000 points per
curve for plotting only.
"""

from __future__ import annotations

import numpy as np

from .figures import Zoom, plot_kind, pyplot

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

    "tracking", "error" and "forces" draw every row twice: the whole run (decimated) and,
    beside it, a window of :data:`~loadersim.output.figures.ZOOM_S` centred on the control
    instant of largest desired actuator speed |sd_des| (over both actuators; the same
    window in the three figures), shaded on the whole run.

    Parameters
    ----------
    result : SimulationResult
    kind : {"tracking", "error", "forces", "power"}, default "tracking"
        "tracking": desired and actual lengths [mm] and angles [deg]; "error": the
        tracking errors [mm], ``compare``'s in rows of their own (own scale);
        "forces": commanded and applied forces [kN] with the limit; "power": the
        actuator powers [kW].
    ax : matplotlib Axes, optional
        For "power": draw into it.
    compare : SimulationResult, optional
        A second run (e.g. without feed-forward), drawn in the "error" figure.
    """
    kind, ax = plot_kind(type(result).__name__, SIMULATION_KINDS, ("power",), kind, ax)
    if kind == "power":
        return _power_figure(result, _every(result.t.size), ax)
    zoom = Zoom(result.t, result.sd_des, "|sd_des|")
    if kind == "tracking":
        return _tracking_figure(result, zoom)
    if kind == "error":
        return _error_figure(result, zoom, compare)
    return _forces_figure(result, zoom)


def _tracking_figure(r, zoom: Zoom):
    """Desired and actual lengths s1, s4 [mm] and angles roll, pitch [deg] over t [s]."""
    fig, axes = zoom.figure(4, 10)
    rows = (
        ("s1 [mm]", 1e3 * r.s_des[:, 0], 1e3 * r.s[:, 0]),
        ("s4 [mm]", 1e3 * r.s_des[:, 1], 1e3 * r.s[:, 1]),
        ("roll [deg]", np.rad2deg(r.q_des[:, 0]), np.rad2deg(r.q[:, 0])),
        ("pitch [deg]", np.rad2deg(r.q_des[:, 1]), np.rad2deg(r.q[:, 1])),
    )
    for col, sl in zoom.columns(r.t):
        for i, (label, want, got) in enumerate(rows):
            ax = axes[i, col]
            ax.plot(r.t[sl], got[sl], lw=1.5, label=f"actual ({_label(r)})")
            ax.plot(r.t[sl], want[sl], "k--", lw=0.8, label="desired")  # on top: visible
            ax.set_ylabel(label)
    for ax in axes[:, 0]:
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle("Tracking of the plan")
    return fig


def _error_figure(r, zoom: Zoom, compare):
    """Tracking errors e1, e4 = s_des - s [mm] over t [s]; ``compare``'s, if given, in a
    row of its own under each (its own scale: without feed-forward the error is about
    a hundred times larger in the demo)."""
    runs = [r] if compare is None else [r, compare]
    fig, axes = zoom.figure(2 * len(runs), 3 * len(runs) + 1)
    for k, run in enumerate(runs):
        color = ("tab:blue", "tab:orange")[k]
        for col, sl in zoom.columns(run.t):
            for j, name in enumerate(("1", "4")):
                ax = axes[j * len(runs) + k, col]
                ax.plot(run.t[sl], 1e3 * run.error[sl, j], lw=1, color=color, label=_label(run))
                ax.set_ylabel(f"e{name} ({_label(run)}) [mm]")
    for ax in axes[:, 0]:
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle("Tracking error e = s_des - s (each run on its own scale)")
    return fig


def _forces_figure(r, zoom: Zoom):
    """Commanded and applied forces F1, F4 [kN] over t [s], with the force limits."""
    fig, axes = zoom.figure(2, 6.5)
    fmax = r.settings.get("force_max_N", [np.nan, np.nan])
    for col, sl in zoom.columns(r.t):
        for j, name in enumerate(("1", "4")):
            ax = axes[j, col]
            ax.plot(r.t[sl], 1e-3 * r.F_cmd[sl, j], lw=0.8, alpha=0.7, label="commanded")
            ax.plot(r.t[sl], 1e-3 * r.F[sl, j], lw=1, label="applied")
            for sgn in (1, -1):
                ax.axhline(sgn * 1e-3 * fmax[j], color="r", lw=0.8, ls=":")
            ax.set_ylabel(f"F{name} [kN]")
    for ax in axes[:, 0]:
        ax.legend(loc="upper right", fontsize=8)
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
