"""Maps over (roll, pitch) and spectra: the workspace, the holding forces, the log's spectra.

They receive results and only draw (Matplotlib, Agg): :func:`plot_workspace` a
:class:`~loadersim.mechanism.workspace.WorkspaceMap` and its
:class:`~loadersim.mechanism.workspace.Coverage`, :func:`plot_statics` a
:class:`~loadersim.mechanism.statics.StaticsMap` and the measured ranges,
:func:`plot_spectra` the spectra of a log, each computed by the caller.
"""

from __future__ import annotations

import numpy as np

from .figures import figure_axes, new_figure, plot_kind, pyplot

__all__ = [
    "STATICS_KINDS",
    "WORKSPACE_KINDS",
    "draw_workspace",
    "plot_spectra",
    "plot_statics",
    "plot_workspace",
]

#: The figure of a workspace map (``WorkspaceMap.PLOT_KINDS``).
WORKSPACE_KINDS = ("map",)
#: The figures of a statics map (``StaticsMap.PLOT_KINDS``): both forces side by side,
#: or one of them.
STATICS_KINDS = ("forces", "F1", "F4")
_STATICS_PANELS = {"F1": (0, "F1 (rear)"), "F4": (1, "F4 (lateral)")}


def _measured_box(ax, roll_range: float, pitch_range: float, label: str) -> None:
    """The measured ranges [rad, peak to peak], centred, as a dashed box with a legend."""
    hr, hp = np.rad2deg(roll_range) / 2, np.rad2deg(pitch_range) / 2
    box = pyplot().Rectangle((-hr, -hp), 2 * hr, 2 * hp, fill=False, ec="k", lw=1.5, ls="--")
    box.set_label(label)
    ax.add_patch(box)
    ax.legend(loc="upper right", fontsize=8)


def plot_workspace(wm, kind: str | None = None, *, ax=None, coverage=None):
    """The workspace map: log10 condition number inside the strokes, the stroke limits and
    the measured box of ``coverage`` (a :class:`~loadersim.mechanism.workspace.Coverage`).

    ``kind``: "map" (the only one); ``ax``: draw into it. Returns the Figure.
    """
    kind, ax = plot_kind(type(wm).__name__, WORKSPACE_KINDS, WORKSPACE_KINDS, kind, ax)
    fig, ax = figure_axes(ax, figsize=(7.5, 6.0), layout="constrained")
    draw_workspace(wm, ax, coverage)
    return fig


def draw_workspace(wm, ax, coverage=None) -> None:
    """Draw the workspace map ``wm`` into ``ax`` (see :func:`plot_workspace`)."""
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
            f"the paper's measured ranges: roll {np.rad2deg(coverage.roll_range):.2f} deg, "
            f"pitch {np.rad2deg(coverage.pitch_range):.2f} deg (margin x{coverage.margin:.2f})",
        )
    ax.set_xlabel("roll [deg]")
    ax.set_ylabel("pitch [deg]")
    ax.set_title(f"Workspace of design '{wm.mech.name}' within the strokes")
    ax.set_aspect("equal")


def plot_statics(sm, kind: str | None = None, *, ax=None, measured=None):
    """Gravity forces F1, F4 [kN] over the workspace; returns the Figure.

    Parameters
    ----------
    sm : StaticsMap
    kind : {"forces", "F1", "F4"}, default "forces"
        "forces": both, one panel each; "F1", "F4": one of them.
    ax : matplotlib Axes, optional
        For "F1" and "F4": draw into it.
    measured : (float, float), optional
        The measured (roll, pitch) ranges [rad, peak to peak], drawn as a dashed box
        (the caller passes them: this module only draws).
    """
    kind, ax = plot_kind(type(sm).__name__, STATICS_KINDS, ("F1", "F4"), kind, ax)
    if kind == "forces":
        fig, axes = pyplot().subplots(1, 2, figsize=(12.0, 5.2), layout="constrained")
        panels = list(zip(axes, _STATICS_PANELS.values(), strict=True))
    else:
        fig, ax = figure_axes(ax, figsize=(6.4, 5.2), layout="constrained")
        panels = [(ax, _STATICS_PANELS[kind])]
    for ax_i, (i, name) in panels:
        _statics_panel(sm, ax_i, i, name, measured)
    return fig


def _statics_panel(sm, ax, i: int, name: str, measured) -> None:
    """One force map: F_i at rest [kN], its zero contour, the measured box."""
    R, P = np.rad2deg(sm.roll), np.rad2deg(sm.pitch)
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


def plot_spectra(spectra, *, fmax: float = 20.0, title: str = ""):
    """One axes per spectrum (angular velocity, acceleration) up to ``fmax`` [Hz]; returns
    the Figure.

    ``spectra``: the :class:`~loadersim.motion.spectra.Spectrum` records the caller
    computed (``CabLog.spectra()``).
    """
    fig = new_figure(figsize=(8.0, 3.2 * len(spectra)), layout="constrained")
    axes = fig.subplots(len(spectra), 1, squeeze=False)[:, 0]
    for ax, s in zip(axes, spectra, strict=True):
        keep = s.freq <= fmax
        for name, amp in zip(s.names, s.amplitude, strict=True):
            ax.plot(s.freq[keep], amp[keep], lw=1.0, label=name)
        ax.axvline(8.0, color="0.5", ls="--", lw=0.8, label="8 Hz (paper)")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(f"amplitude [{s.unit}]")
        ax.set_xlim(0, fmax)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        axes[0].set_title(title, fontsize=9)
    return fig
