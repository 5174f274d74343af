"""Plots (matplotlib, non-interactive backend); kept apart from the mathematics."""

from __future__ import annotations

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def new_figure(**kw):
    """A new matplotlib Figure (Agg)."""
    return _pyplot().figure(**kw)


def _measured_box(ax, roll_range: float, pitch_range: float, label: str) -> None:
    """The measured ranges [rad, peak to peak], centred, as a dashed box with a legend."""
    plt = _pyplot()
    hr, hp = np.rad2deg(roll_range) / 2, np.rad2deg(pitch_range) / 2
    box = plt.Rectangle((-hr, -hp), 2 * hr, 2 * hp, fill=False, ec="k", lw=1.5, ls="--")
    box.set_label(label)
    ax.add_patch(box)
    ax.legend(loc="upper right", fontsize=8)


def plot_workspace(wm, ax=None, *, coverage=None):
    """Workspace map: log10 condition number inside the strokes, stroke limits, box."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 6.0), layout="constrained")
    R, P = np.rad2deg(wm.roll), np.rad2deg(wm.pitch)
    cond = np.where(wm.valid, wm.measures["cond"], np.nan)
    im = ax.pcolormesh(R, P, np.log10(cond), shading="auto", cmap="viridis")
    ax.figure.colorbar(im, ax=ax, label="log10 cond(Eq. 3.3 matrix)")
    st = wm.mech.stroke
    for i, (name, color) in enumerate((("s1", "tab:red"), ("s4", "tab:orange"))):
        cs = ax.contour(R, P, wm.s[..., i], levels=sorted(st[i]), colors=color, linewidths=1.2)
        ax.clabel(cs, fmt={st[i, 0]: f"{name} min", st[i, 1]: f"{name} max"}, fontsize=8)
    if coverage is not None:
        _measured_box(
            ax,
            coverage.roll_range,
            coverage.pitch_range,
            f"measured ranges (margin x{coverage.margin:.2f})",
        )
    ax.set_xlabel("roll [deg]")
    ax.set_ylabel("pitch [deg]")
    ax.set_title(f"Workspace of design '{wm.mech.name}' within the strokes")
    ax.set_aspect("equal")
    return ax


def plot_statics(sm, axes=None, *, measured: tuple[float, float] | None = None):
    """Gravity forces F1, F4 [kN] over the workspace, one panel each.

    ``measured``: the measured (roll, pitch) ranges [rad, peak to peak], drawn as a
    dashed box (the caller passes them: this module only draws).
    """

    plt = _pyplot()
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(12.0, 5.2), layout="constrained")
    R, P = np.rad2deg(sm.roll), np.rad2deg(sm.pitch)
    for i, (ax, name) in enumerate(zip(axes, ("F1 (rear)", "F4 (lateral)"), strict=True)):
        f = sm.F[..., i] / 1e3
        lim = np.nanmax(np.abs(f)) or 1.0
        im = ax.pcolormesh(R, P, f, shading="auto", cmap="RdBu_r", vmin=-lim, vmax=lim)
        ax.figure.colorbar(im, ax=ax, label=f"{name} at rest [kN], + = pushing")
        ax.contour(R, P, f, levels=[0.0], colors="k", linewidths=0.8)
        if measured is not None:
            _measured_box(ax, measured[0], measured[1], "measured ranges")
        ax.set_xlabel("roll [deg]")
        ax.set_ylabel("pitch [deg]")
        ax.set_title(f"{name}: holding force of design '{sm.mech.name}'")
        ax.set_aspect("equal")
    return axes


def decimation_step(n: int, max_points: int = 20_000) -> int:
    """The k of every k-th sample that leaves a line plot of n samples at most
    ``max_points`` points."""
    return max(1, int(np.ceil(n / max_points)))


def _decimate_for_plot(t, *arrays, max_points: int = 20_000):
    """Every k-th sample so that a line plot has at most ``max_points`` points."""
    k = decimation_step(t.size, max_points)
    return (t[::k], *(a[::k] for a in arrays))


def plot_plan(plan, kind: str = "actuators", *, workspace=None, coverage=None):
    """A figure of a :class:`~loadersim.planning.planner.Plan`; returns the Figure.

    kind: "inputs" (demanded omega, raw and filtered, and what the platform does),
    "angles" (roll and pitch), "actuators" (lengths, rates, forces, powers, with
    the design's limits) or "path" (the path through ``workspace``, a
    :class:`~loadersim.mechanism.workspace.WorkspaceMap` the caller computes, with the
    measured box of ``coverage``).
    """
    plt = _pyplot()
    t = plan.t
    mech = plan.mech
    opts = plan.options
    title = f"f_gr = {opts.f_gr:g} Hz" if opts.f_gr is not None else "no filter"
    if kind == "inputs":
        fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True, layout="constrained")
        tt, raw, dem, act = _decimate_for_plot(t, plan.omega_raw, plan.omega_demand, plan.omega)
        for j, (ax, name) in enumerate(
            zip(axes, ("omega_x (roll rate)", "omega_y (pitch rate)"), strict=True)
        ):
            ax.plot(tt, raw[:, j], lw=0.6, color="0.6", label="log (raw)")
            ax.plot(tt, dem[:, j], lw=0.8, color="tab:blue", label=f"demand ({title})")
            ax.plot(tt, act[:, j], lw=0.8, color="tab:red", ls="--", label="platform (washout)")
            ax.set_ylabel(f"{name} [rad/s]")
            ax.legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("t [s]")
        fig.suptitle(f"Demanded and planned angular velocity ({title})")
        return fig
    if kind == "angles":
        fig, ax = plt.subplots(figsize=(11, 4), layout="constrained")
        tt, q = _decimate_for_plot(t, plan.q)
        ax.plot(tt, np.rad2deg(q[:, 0]), lw=0.8, label="roll")
        ax.plot(tt, np.rad2deg(q[:, 1]), lw=0.8, label="pitch")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("angle [deg]")
        ax.legend(loc="upper right", fontsize=8)
        ax.set_title(f"Platform orientation, R = Rx(roll) Ry(pitch) ({title})")
        return fig
    if kind == "actuators":
        fig, axes = plt.subplots(4, 2, figsize=(12, 10), sharex=True, layout="constrained")
        tt, s, sd, F, N = _decimate_for_plot(t, plan.s, plan.sd, plan.F, plan.N)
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
        fig.suptitle(f"Actuators ({title}); dashed: the design's limits")
        return fig
    if kind == "path":
        if workspace is None:
            raise ValueError('plot_plan(kind="path") needs the workspace map (workspace=...)')
        fig, ax = plt.subplots(figsize=(7.5, 6.0), layout="constrained")
        plot_workspace(workspace, ax=ax, coverage=coverage)
        _, q = _decimate_for_plot(t, plan.q)
        ax.plot(
            np.rad2deg(q[:, 0]), np.rad2deg(q[:, 1]), lw=0.5, color="w", alpha=0.8, label="plan"
        )
        ax.legend(loc="upper right", fontsize=8)
        ax.set_title(f"Path of the plan through the workspace ({title})")
        return fig
    raise ValueError(f"unknown plan plot {kind!r}: inputs, angles, actuators or path")


def plot_sweep(sw, kind: str = "fig6"):
    """A figure of a :class:`~loadersim.planning.sweep.SweepResult`; returns the Figure.

    kind: "fig6" (Pearson coefficients vs f_gr, the paper's Fig. 6, above the fidelity
    of the platform's rates to the log's: their correlation and RMS error per axis),
    "fig7" (power coefficients vs f_gr, Fig. 7) or "limits" (peak speed, force and
    power vs f_gr against the design's limits).
    """
    draw = {"fig6": _sweep_fig6, "fig7": _sweep_fig7, "limits": _sweep_limits}.get(kind)
    if draw is None:
        raise ValueError(f"unknown sweep plot {kind!r}: fig6, fig7 or limits")
    return draw(_pyplot(), sw, sw.f_gr)


#: The two axes of a sweep's fidelity panels: (index, name, marker).
_AXES = ((0, "omega_x (roll rate)", "o-"), (1, "omega_y (pitch rate)", "s-"))


def _sweep_fig6(plt, sw, f):
    """Fig. 6 (Pearson coefficients) above the fidelity panels, sharing f_gr."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 11), sharex=True, layout="constrained")
    ax = axes[0]
    P = sw.pearson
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


def _sweep_fig7(plt, sw, f):
    fig, ax = plt.subplots(figsize=(8, 5), layout="constrained")
    for j, (act, c) in enumerate(((1, "tab:blue"), (4, "tab:orange"))):
        ax.plot(f, sw.eta[:, j], "o-", ms=3, color=c, label=f"eta_{act} (median |N|, the paper's)")
        ax.plot(f, sw.eta_rms[:, j], ":", color=c, label=f"eta_{act} (RMS N)")
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xlabel("cut-off frequency f_gr [Hz]")
    ax.set_ylabel("power coefficient eta = N(f_gr) / N(no filter)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Power coefficients vs cut-off (cf. the paper's Fig. 7)")
    return fig


def _sweep_limits(plt, sw, f):
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.5), layout="constrained")
    mech = sw.mech
    rows = (
        ("peak |rate| [m/s]", sw.peak_speed, mech.speed_max),
        ("peak |force| [kN]", sw.peak_force / 1e3, mech.force_max / 1e3),
        ("peak |power| [kW]", sw.peak_power / 1e3, None),
    )
    for ax, (label, x, lim) in zip(axes, rows, strict=True):
        for j, (act, c) in enumerate(((1, "tab:blue"), (4, "tab:orange"))):
            ax.plot(f, x[:, j], "o-", ms=3, color=c, label=f"actuator {act}")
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


def close(fig) -> None:
    """Release a figure's memory (pyplot keeps every figure it made)."""
    _pyplot().close(fig)
