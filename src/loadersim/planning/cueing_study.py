"""The fidelity-power study: the low-pass planner over f_gr, the MPC over its power weight.

For one log, each point is a plan: the low-pass planner (``cueing="lowpass"``) at each
cut-off f_gr, and the model-predictive planner (``cueing="mpc"``) at each power weight.
Each point gives the fidelity of the platform's angular rates against the log's raw rates
(RMS error and correlation, per axis and combined) and the power (median and RMS |N|
per actuator; eta, the paper's power coefficient, against the plan without a filter), and
whether it kept every limit. :func:`cueing_study` returns a :class:`CueingStudy`: its
table, ``summary()`` and the Pareto figure (``plot()``); ``loadersim cueing-study``
writes them. docs/cueing.md.

The comparison the issue asks for: at the median power of the low-pass plan at 7 Hz
(the two actuators' median |N| summed), the MPC's combined RMS rate error, interpolated
along its curve (in log power), against the low-pass plan's.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import InputError
from ..output.figures import figure_axes, plot_kind
from .metrics import fidelity, power_stats
from .options import PlanOptions

__all__ = ["COLUMNS", "DEFAULT_FGR_HZ", "DEFAULT_POWER_WEIGHTS", "CueingStudy", "cueing_study"]

#: Cut-offs of the low-pass planner [Hz] (the paper's Fig. 6 range).
DEFAULT_FGR_HZ = (2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.0, 15.0)
#: Power weights of the MPC planner (docs/cueing.md: against the squared rate error).
DEFAULT_POWER_WEIGHTS = (0.0, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)
#: The table's columns, in order.
COLUMNS = (
    "method", "parameter", "value",
    "rms_error_x", "rms_error_y", "rms_error", "correlation_x", "correlation_y",
    "median_abs_power_1", "median_abs_power_4", "median_abs_power",
    "rms_power_1", "rms_power_4", "eta_1", "eta_4", "violations", "fallbacks",
)  # fmt: skip


def _point(plan, method: str, parameter: str, value: float, base_median) -> dict:
    """One row of the study from a plan."""
    fid = fidelity(plan.omega_raw, plan.omega[:, :2], plan.fs)
    pw = power_stats(plan.N)
    med = np.asarray(pw["median_abs"], dtype=float)
    rms = np.asarray(pw["rms"], dtype=float)
    e = np.asarray(fid["rms_error"])
    cue = (getattr(plan, "reading", None) or {}).get("cueing") or {}
    return {
        "method": method, "parameter": parameter, "value": float(value),
        "rms_error_x": e[0], "rms_error_y": e[1], "rms_error": float(np.sqrt(np.mean(e**2))),
        "correlation_x": fid["correlation"][0], "correlation_y": fid["correlation"][1],
        "median_abs_power_1": med[0], "median_abs_power_4": med[1],
        "median_abs_power": float(med.sum()),
        "rms_power_1": rms[0], "rms_power_4": rms[1],
        "eta_1": med[0] / base_median[0], "eta_4": med[1] / base_median[1],
        "violations": len(plan.violations),
        "fallbacks": int(cue.get("fallbacks", 0)),
    }  # fmt: skip


@dataclass(frozen=True, eq=False)
class CueingStudy:
    """The points of a fidelity-power study of one log.

    Attributes
    ----------
    rows : list of dict
        One per plan, keys :data:`COLUMNS` (SI: rad/s, W); ``method`` "lowpass", "mpc"
        or "floor".
    source : str
        The log's source.
    reference : dict
        The comparison at the low-pass plan at 7 Hz (:meth:`at_equal_power`), or {}.
    """

    PLOT_KINDS: ClassVar[tuple[str, ...]] = ("pareto",)

    rows: list
    source: str
    reference: dict

    def table(self) -> np.ndarray:
        """The numeric columns (all but "method" and "parameter"), shape (n, 15)."""
        return np.array([[r[c] for c in COLUMNS[2:]] for r in self.rows], dtype=float)

    def method(self, name: str) -> list:
        """The rows of one method ("lowpass" or "mpc"), in their order."""
        return [r for r in self.rows if r["method"] == name]

    def summary(self) -> dict:
        """The study as a JSON-ready dict: the points and the comparison."""
        return {"source": self.source, "points": self.rows, "at_lowpass_7_hz": self.reference}

    def plot(self, kind: str | None = None, *, ax=None, **options):
        """The Pareto figure: combined RMS rate error against the summed median |N|, the
        low-pass points labelled by f_gr, the MPC's by power weight."""
        kind, ax = plot_kind("CueingStudy", self.PLOT_KINDS, ("pareto",), kind, ax)
        if options:
            raise InputError(f"CueingStudy.plot takes no options; got {', '.join(options)}")
        fig, ax = figure_axes(ax, figsize=(7.5, 5.0), layout="constrained")
        styles = {
            "lowpass": ("o-", "low-pass, f_gr [Hz]"),
            "mpc": ("s-", "MPC, power weight"),
            "floor": ("^:", "floor (whole record known, forces free), power weight"),
        }
        ax.plot([], [], "o", mfc="white", color="0.4", label="leaves a limit (hollow)")
        for name, (style, label) in styles.items():
            rows = self.method(name)
            if not rows:
                continue
            x = [r["median_abs_power"] for r in rows]
            y = [r["rms_error"] for r in rows]
            (line,) = ax.plot(x, y, style, label=label)
            out = [(xi, yi) for r, xi, yi in zip(rows, x, y, strict=True) if r["violations"]]
            if out:  # the plans that leave a limit: hollow
                ax.plot(*zip(*out, strict=True), style[0], mfc="white", color=line.get_color())
            for r, xi, yi in zip(rows, x, y, strict=True):
                ax.annotate(f"{r['value']:g}", (xi, yi), textcoords="offset points",
                            xytext=(4, 4), fontsize="x-small")  # fmt: skip
        ref = self.reference
        if ref:
            ax.axvline(ref["median_abs_power"], color="0.5", lw=0.8, ls="--")
            ax.plot([ref["median_abs_power"]], [ref["mpc_rms_error"]], "*", ms=12,
                    color="C1", label=f"MPC at the 7 Hz plan's power: "
                    f"{100 * ref['improvement']:.0f} % less error")  # fmt: skip
        ax.set(xscale="log", xlabel="median |N| of the two actuators, summed [W]",
               ylabel="RMS error of (omega_x, omega_y) against the log [rad/s]",
               title=f"fidelity and power: {self.source}")  # fmt: skip
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
        return fig

    def at_equal_power(self, f_gr: float = 7.0) -> dict:
        """The MPC's combined RMS rate error at the low-pass plan's (at ``f_gr``) summed
        median |N|, interpolated linearly in log power along the MPC's points (sorted by
        power), and the MPC's best point that needs no more power than that; {} when
        that power lies outside the MPC's points."""
        lp = [r for r in self.method("lowpass") if r["value"] == f_gr]
        mpc = sorted(self.method("mpc"), key=lambda r: r["median_abs_power"])
        if not lp or len(mpc) < 2:
            return {}
        p = lp[0]["median_abs_power"]
        xs = np.log([r["median_abs_power"] for r in mpc])
        if not xs[0] <= np.log(p) <= xs[-1]:
            return {}
        err = float(np.interp(np.log(p), xs, [r["rms_error"] for r in mpc]))
        e0 = lp[0]["rms_error"]
        below = min((r for r in mpc if r["median_abs_power"] <= p), key=lambda r: r["rms_error"])
        return {
            "f_gr_hz": f_gr,
            "median_abs_power": p,
            "lowpass_rms_error": e0,
            "mpc_rms_error": err,
            "improvement": 1.0 - err / e0,
            # No interpolation: the MPC's best point that costs no more power.
            "mpc_best_at_or_below": {
                "power_weight": below["value"],
                "median_abs_power": below["median_abs_power"],
                "rms_error": below["rms_error"],
                "improvement": 1.0 - below["rms_error"] / e0,
            },
        }


def _floor_point(mech, log, weight: float, base_median) -> dict:
    """One row of the study from the fidelity floor at a power weight (cueing_floor)."""
    from types import SimpleNamespace

    from ..mechanism.dynamics import inverse_dynamics
    from .cueing_floor import fidelity_floor

    fl = fidelity_floor(mech, log, power_weight=weight)
    h = float(log.t[1] - log.t[0])
    sdd = np.vstack([np.diff(fl.sd, axis=0) / h, np.zeros((1, 2))])  # held after each sample
    F = inverse_dynamics(mech, fl.s, fl.sd, sdd)
    raw = np.asarray(log.omega, dtype=float)[:, :2]
    like = SimpleNamespace(omega_raw=raw, omega=fl.omega, fs=1.0 / h, N=F * fl.sd,
                           violations=(), reading=None)  # fmt: skip
    return _point(like, "floor", "power_weight", weight, base_median)


def cueing_study(
    mech,
    log,
    f_grs=DEFAULT_FGR_HZ,
    power_weights=DEFAULT_POWER_WEIGHTS,
    *,
    floor_weights=(),
    options: PlanOptions | None = None,
    progress=None,
) -> CueingStudy:
    """Plan ``log`` by the low-pass planner at each of ``f_grs`` [Hz] and by the MPC at
    each of ``power_weights``; the study of the points.

    Parameters
    ----------
    mech : Mechanism
    log : CabLog
    f_grs : sequence of float [Hz]
    power_weights : sequence of float (>= 0)
    floor_weights : sequence of float (>= 0)
        Power weights of the fidelity floor's points (``method`` "floor":
        :func:`~loadersim.planning.cueing_floor.fidelity_floor`, the forces free, the
        whole record known; minutes each for a long log); default none.
    options : PlanOptions, optional
        The other settings of both planners (washout, the MPC's horizon ...); default
        the defaults.
    progress : callable, optional
        Called with 1 after each plan.
    """
    from .planner import plan

    fields = dataclasses.asdict(options or PlanOptions())
    fields.pop("f_gr")
    bad = [w for w in (*power_weights, *floor_weights) if not (np.isfinite(w) and w >= 0)]
    if bad:
        raise InputError(f"power weights must be finite and >= 0, got {bad[0]!r}")

    def planned(f_gr, **more):
        return plan(mech, log, None if f_gr is None else float(f_gr), **{**fields, **more})

    unfiltered = planned(None, cueing="lowpass")
    base_median = np.asarray(power_stats(unfiltered.N)["median_abs"], dtype=float)
    rows = []
    for f in f_grs:
        rows.append(_point(planned(f, cueing="lowpass"), "lowpass", "f_gr_hz", f, base_median))
        if progress:
            progress(1)
    for w in power_weights:
        p = planned(None, cueing="mpc", mpc_power_weight=float(w))  # the raw rates
        rows.append(_point(p, "mpc", "power_weight", w, base_median))
        if progress:
            progress(1)
    for w in floor_weights:
        rows.append(_floor_point(mech, log, float(w), base_median))
        if progress:
            progress(1)
    study = CueingStudy(rows=rows, source=getattr(log, "source", ""), reference={})
    return dataclasses.replace(study, reference=study.at_equal_power())
