"""Figures of a geometry optimisation (:class:`loadersim.studies.optimisation.Optimisation`).

* "pareto": peak force against median power of every evaluated design (feasible ones
  dark, infeasible ones light), the Pareto set joined, the base design and the chosen
  design marked;
* "geometry": the chosen design's joints and links against the base design's, in the
  four-bar's plane (y, z) and from the side (x, z).

Like every drawing function here, they read the result by its attributes (``records``,
``pareto``, ``base_record``, ``best_record``, ``base``, ``best``) and import no stage
above ``output``.
"""

from __future__ import annotations

from ..errors import InputError
from .figures import figure_axes, new_figure, plot_kind

__all__ = ["DESIGN_KINDS", "plot_design_study"]

#: The kinds of :meth:`Optimisation.plot`; the first is the default.
DESIGN_KINDS = ("pareto", "geometry")

#: The links drawn in each view: pairs of joint names.
_PLANE_LINKS = (("A2", "B2"), ("B2", "B3"), ("B3", "A3"), ("A2", "C4"), ("C4", "B2"),
                ("A4", "C4"), ("A2", "A3"))  # fmt: skip
_SIDE_LINKS = (("A1", "B1"), ("B1", "Op"), ("Op", "Ok"))


def plot_design_study(result, kind=None, *, ax=None, **options):
    """Draw ``kind`` of an optimisation's result (module docstring); returns the Figure."""
    kind, ax = plot_kind("Optimisation", DESIGN_KINDS, ("pareto",), kind, ax)
    if options:
        raise InputError(f"Optimisation.plot takes no options; got {', '.join(options)}")
    if kind == "pareto":
        return _pareto(result, ax)
    return _geometry(result)


def _pareto(result, ax):
    fig, ax = figure_axes(ax, figsize=(7.5, 5.0), layout="constrained")
    recs = [r for r in result.records if r["peak_force_N"] == r["peak_force_N"]]  # not NaN
    for feasible, style in ((False, dict(color="0.8", s=6)), (True, dict(color="C0", s=8))):
        pts = [r for r in recs if bool(r["feasible"]) == feasible]
        if pts:
            ax.scatter([r["peak_force_N"] / 1e3 for r in pts],
                       [r["median_power_W"] for r in pts],
                       label="feasible" if feasible else "infeasible", **style)  # fmt: skip
    front = result.pareto
    if front:
        ax.plot([r["peak_force_N"] / 1e3 for r in front], [r["median_power_W"] for r in front],
                "o-", color="C1", ms=4, label="Pareto set")  # fmt: skip
    for rec, marker, label in ((result.base_record, "*", "base design"),
                               (result.best_record, "D", "chosen design")):  # fmt: skip
        if rec is not None:
            ax.plot([rec["peak_force_N"] / 1e3], [rec["median_power_W"]], marker, ms=12,
                    mec="k", label=f"{label} (objective {rec['objective']:.3f})")  # fmt: skip
    feasible = [r for r in recs if r["feasible"]]
    shown = [r for r in [*feasible, result.base_record] if r is not None] or recs
    if shown:  # near-singular designs need forces far beyond the feasible ones': out of view
        ax.set_xlim(0.0, 1.3e-3 * max(r["peak_force_N"] for r in shown))
        ax.set_ylim(0.0, 1.3 * max(r["median_power_W"] for r in shown))
    ax.set(xlabel="peak |F| of either actuator [kN]",
           ylabel="median |N| of the two actuators, summed [W]",
           title="designs evaluated: peak force and median power")  # fmt: skip
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def _draw(ax, points, links, i: int, j: int, style: dict, label: str) -> None:
    """The links of one design in the plane of coordinates (i, j), its joints named."""
    for k, (a, b) in enumerate(links):
        ax.plot([points[a][i], points[b][i]], [points[a][j], points[b][j]],
                label=label if k == 0 else None, **style)  # fmt: skip
    names = sorted({n for pair in links for n in pair})
    ax.plot([points[n][i] for n in names], [points[n][j] for n in names], "o",
            color=style["color"], ms=4)  # fmt: skip
    if style.get("ls", "-") == "-":
        for n in names:
            ax.annotate(n, (points[n][i], points[n][j]), textcoords="offset points",
                        xytext=(4, 4), fontsize="x-small")  # fmt: skip


def _geometry(result):
    fig = new_figure(figsize=(11.0, 4.8), layout="constrained")
    plane, side = fig.subplots(1, 2)
    designs = [(result.base, dict(color="0.55", ls="--", lw=1.2), "base design")]
    if result.best is not None:
        designs.append((result.best, dict(color="C3", ls="-", lw=1.8), "chosen design"))
    for mech, style, label in designs:
        _draw(plane, mech.points, _PLANE_LINKS, 1, 2, style, label)
        _draw(side, mech.points, _SIDE_LINKS, 0, 2, style, label)
    plane.set(xlabel="y_r [m]", ylabel="z_r [m]",
              title="four-bar plane (x = 0), seen from the front")  # fmt: skip
    side.set(xlabel="x_r [m]", ylabel="z_r [m]", title="actuator 1, seen from the side")
    for a in (plane, side):
        a.set_aspect("equal", adjustable="datalim")
        a.grid(True, alpha=0.3)
        a.legend(fontsize="small")
    return fig
