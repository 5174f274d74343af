"""Figures of a plan and of a cut-off sweep (Matplotlib, Agg); they receive results and only draw.

:func:`plot_plan` and :func:`plot_sweep` follow the plot convention of
:mod:`loadersim.output.figures`: one Figure per kind, ``ax`` for the kinds of one
axes. The workspace, statics and spectra figures are in
:mod:`loadersim.output.map_plots` (re-exported here by their old names).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .figures import (
    Zoom,
    close,
    decimate_for_plot,
    decimation_step,
    figure_axes,
    new_figure,
    plot_kind,
    pyplot,
)
from .map_plots import draw_workspace, plot_statics, plot_workspace

__all__ = [
    "PLAN_KINDS",
    "SWEEP_KINDS",
    "close",
    "decimation_step",
    "new_figure",
    "plot_plan",
    "plot_statics",
    "plot_sweep",
    "plot_workspace",
]

#: The figures of a plan (``Plan.PLOT_KINDS``); the first is the default.
PLAN_KINDS = ("actuators", "inputs", "angles", "path")
#: The figures of a cut-off sweep (``SweepResult.PLOT_KINDS``).
SWEEP_KINDS = ("fig6", "fig7", "limits")


def _title(plan) -> str:
    f_gr = plan.options.f_gr
    return f"f_gr = {f_gr:g} Hz" if f_gr is not None else "no filter"


def plot_plan(plan, kind: str | None = None, *, ax=None, workspace=None, coverage=None):
    """A figure of a :class:`~loadersim.planning.result.Plan`; returns the Figure.

    Parameters
    ----------
    plan : Plan
    kind : {"actuators", "inputs", "angles", "path"}, default "actuators"
        "inputs": demanded omega [rad/s], raw and filtered, and what the platform does;
        "angles": roll and pitch [deg]; "actuators": lengths, rates, forces, powers,
        with the design's limits; "path": the path through ``workspace``.
    ax : matplotlib Axes, optional
        For "angles" and "path": draw into it.
    workspace : WorkspaceMap
        For "path" (the caller computes it), with the measured box of ``coverage``.
    coverage : optional
        For "path": the coverage of the measured ranges (:func:`loadersim.coverage`).
    """
    kind, ax = plot_kind(type(plan).__name__, PLAN_KINDS, ("angles", "path"), kind, ax)
    if kind == "inputs":
        return _plan_inputs(plan)
    if kind == "angles":
        return _plan_angles(plan, ax)
    if kind == "actuators":
        return _plan_actuators(plan)
    if workspace is None:
        raise InputError('plot_plan(kind="path") needs the workspace map (workspace=...)')
    return _plan_path(plan, ax, workspace, coverage)


def _plan_inputs(plan):
    """Demanded and planned (omega_x, omega_y) [rad/s] over t [s]: two rows, each the full
    trace beside a window of :data:`~loadersim.output.figures.ZOOM_S` centred on the sample
    of largest |omega demand| (over both axes). Both from the samples
    :func:`~loadersim.output.figures.decimate_for_plot` keeps (the block planner's figures
    are drawn from those alone)."""
    title = _title(plan)
    tt, raw, dem, act = decimate_for_plot(plan.t, plan.omega_raw, plan.omega_demand, plan.omega)
    zoom = Zoom(tt, dem, "|omega demand|")
    fig, axes = zoom.figure(2, 6.5)
    names = ("omega_x (roll rate)", "omega_y (pitch rate)")
    for col, sl in zoom.columns(tt):
        for j, name in enumerate(names):
            ax = axes[j, col]
            ax.plot(tt[sl], raw[sl, j], lw=0.6, color="0.6", label="log (raw)")
            ax.plot(tt[sl], dem[sl, j], lw=0.8, color="tab:blue", label=f"demand ({title})")
            ax.plot(
                tt[sl], act[sl, j], lw=0.8, color="tab:red", ls="--", label="platform (washout)"
            )
            ax.set_ylabel(f"{name} [rad/s]")
    for ax in axes[:, 0]:
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"Demanded and planned angular velocity ({title})")
    return fig


def _plan_angles(plan, ax):
    """Roll and pitch [deg] over t [s]."""
    fig, ax = figure_axes(ax, figsize=(11, 4), layout="constrained")
    tt, q = decimate_for_plot(plan.t, plan.q)
    ax.plot(tt, np.rad2deg(q[:, 0]), lw=0.8, label="roll")
    ax.plot(tt, np.rad2deg(q[:, 1]), lw=0.8, label="pitch")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("angle [deg]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"Platform orientation, R = Rx(roll) Ry(pitch) ({_title(plan)})")
    return fig


def _plan_actuators(plan):
    """Lengths, rates, forces and powers of both actuators over t [s], with the limits."""
    mech = plan.mech
    fig, axes = pyplot().subplots(4, 2, figsize=(12, 10), sharex=True, layout="constrained")
    tt, s, sd, F, N = decimate_for_plot(plan.t, plan.s, plan.sd, plan.F, plan.N)
    rows = (
        ("length [m]", s, [tuple(mech.stroke[0]), tuple(mech.stroke[1])]),
        ("rate [m/s]", sd, [(-v, v) for v in mech.speed_max]),
        ("force [kN]", F / 1e3, [(-f / 1e3, f / 1e3) for f in mech.force_max]),
        ("power [kW]", N / 1e3, [None, None]),
    )
    for r, (label, x, lims) in enumerate(rows):
        for j, act in enumerate((1, 4)):
            ax = axes[r, j]
            ax.plot(tt, x[:, j], lw=0.6, color=("tab:blue", "tab:orange")[j])
            if lims[j] is not None:
                for v in lims[j]:
                    ax.axhline(v, color="tab:red", lw=0.8, ls="--")
            ax.set_ylabel(label)
            if r == 0:
                ax.set_title(f"actuator {act}")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"Actuators ({_title(plan)}); dashed: the design's limits")
    return fig


#: Colour of the plan's path over the workspace map (visible on viridis and in the legend).
PATH_COLOR = "magenta"


def _plan_path(plan, ax, workspace, coverage):
    """The plan's (roll, pitch) path [deg] over the workspace map, with the plan's own
    ranges (peak to peak of the planned roll and pitch over the samples drawn, those of
    :func:`~loadersim.output.figures.decimate_for_plot`: the box from their minima to
    their maxima) beside the paper's measured ranges of ``coverage`` (centred)."""
    fig, ax = figure_axes(ax, figsize=(7.5, 6.0), layout="constrained")
    draw_workspace(workspace, ax, coverage)
    _, q = decimate_for_plot(plan.t, plan.q)
    deg = np.rad2deg(q)
    ax.plot(deg[:, 0], deg[:, 1], lw=0.5, color=PATH_COLOR, alpha=0.8, label="plan")
    lo, hi = deg.min(axis=0), deg.max(axis=0)
    box = pyplot().Rectangle(tuple(lo), *(hi - lo), fill=False, ec=PATH_COLOR, lw=1.2, ls=":")
    box.set_label(
        f"this plan's ranges: roll {hi[0] - lo[0]:.2f} deg, pitch {hi[1] - lo[1]:.2f} deg "
        "peak to peak"
    )
    ax.add_patch(box)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"Path of the plan through the workspace ({_title(plan)})")
    return fig


def plot_sweep(sw, kind: str | None = None, *, ax=None):
    """A figure of a :class:`~loadersim.planning.sweep.SweepResult`; returns the Figure.

    Parameters
    ----------
    sw : SweepResult
    kind : {"fig6", "fig7", "limits"}, default "fig6"
        "fig6": Pearson coefficients vs f_gr (the paper's Fig. 6), above the fidelity of
        the platform's rates to the log's (their correlation and RMS error per axis);
        "fig7": power coefficients vs f_gr (Fig. 7); "limits": peak speed, force and
        power vs f_gr against the design's limits.
    ax : matplotlib Axes, optional
        For "fig7": draw into it.
    """
    kind, ax = plot_kind(type(sw).__name__, SWEEP_KINDS, ("fig7",), kind, ax)
    if kind == "fig6":
        return _sweep_fig6(sw)
    if kind == "fig7":
        return _sweep_fig7(sw, ax)
    return _sweep_limits(sw)


#: The two axes of a sweep's fidelity panels: (index, name, marker).
_AXES = ((0, "omega_x (roll rate)", "o-"), (1, "omega_y (pitch rate)", "s-"))


def _sweep_fig6(sw):
    """Fig. 6 (Pearson coefficients) above the fidelity panels, sharing f_gr."""
    f = sw.f_gr
    fig, axes = pyplot().subplots(3, 1, figsize=(8, 11), sharex=True, layout="constrained")
    ax = axes[0]
    f, P = sw.f_gr, sw.pearson
    ax.plot(f, P[:, 0, 1], "o-", ms=3, label="corr(omega_x, sd4): roll rate, lateral actuator")
    ax.plot(f, P[:, 1, 0], "s-", ms=3, label="corr(omega_y, sd1): pitch rate, rear actuator")
    ax.plot(f, P[:, 0, 0], ":", color="0.5", label="corr(omega_x, sd1): the paper's p1 pairing")
    ax.plot(f, P[:, 1, 1], "--", color="0.5", label="corr(omega_y, sd4): the paper's p4 pairing")
    ax.set_ylabel("Pearson coefficient")
    ax.set_ylim(-1.05, 1.05)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(
        "Pearson coefficients vs cut-off (cf. the paper's Fig. 6): platform rates against "
        "actuator rates,\nlinear through the Jacobian whatever the filter",
        fontsize=10,
    )
    # The RMS of the log's own rates: the error of a platform that does not move.
    still = (sw.baseline.get("fidelity") or {}).get("rms_demand", [np.nan, np.nan])
    for j, name, marker in _AXES:
        axes[1].plot(f, sw.fidelity_correlation[:, j], marker, ms=3, label=name)
        line = axes[2].plot(f, sw.rms_error[:, j], marker, ms=3, label=name)[0]
        axes[2].axhline(
            still[j], color=line.get_color(), ls=":", lw=0.8, label=f"RMS of the log's {name}"
        )
    axes[1].set_ylabel("corr(platform, log)")
    axes[1].set_title(
        "Fidelity: correlation of the platform's rates (after filter, washout, limits) "
        "with the log's raw rates",
        fontsize=10,
    )
    axes[2].set_ylabel("RMS(platform - log) [rad/s]")
    axes[2].set_ylim(bottom=0.0)
    axes[2].set_title("Fidelity: RMS error of the platform's rates against the log's", fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)
    for ax in axes[1:]:
        ax.legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("cut-off frequency f_gr [Hz]")
    return fig


def _sweep_fig7(sw, ax):
    """Power coefficients (median and RMS of |N|) of both actuators vs f_gr."""
    fig, ax = figure_axes(ax, figsize=(8, 5), layout="constrained")
    for j, (act, c) in enumerate(((1, "tab:blue"), (4, "tab:orange"))):
        ax.plot(
            sw.f_gr, sw.eta[:, j], "o-", ms=3, color=c, label=f"eta_{act} (median |N|, the paper's)"
        )
        ax.plot(sw.f_gr, sw.eta_rms[:, j], ":", color=c, label=f"eta_{act} (RMS N)")
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xlabel("cut-off frequency f_gr [Hz]")
    ax.set_ylabel("power coefficient eta = N(f_gr) / N(no filter)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Power coefficients vs cut-off (cf. the paper's Fig. 7)")
    return fig


def _sweep_limits(sw):
    """Peak speed, force and power of both actuators vs f_gr, with the limits."""
    fig, axes = pyplot().subplots(1, 3, figsize=(14, 4.5), layout="constrained")
    mech = sw.mech
    rows = (
        ("peak |rate| [m/s]", sw.peak_speed, mech.speed_max),
        ("peak |force| [kN]", sw.peak_force / 1e3, mech.force_max / 1e3),
        ("peak |power| [kW]", sw.peak_power / 1e3, None),
    )
    for ax, (label, x, lim) in zip(axes, rows, strict=True):
        for j, (act, c) in enumerate(((1, "tab:blue"), (4, "tab:orange"))):
            ax.plot(sw.f_gr, x[:, j], "o-", ms=3, color=c, label=f"actuator {act}")
            if lim is not None:
                ax.axhline(lim[j], color=c, ls="--", lw=0.8)
        ax.set_xlabel("f_gr [Hz]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    rec = sw.recommended_f_gr
    fig.suptitle(
        "Peaks vs cut-off; dashed: limits; "
        + (f"highest cut-off within every limit: {rec:g} Hz" if rec else "no cut-off within limits")
    )
    return fig
