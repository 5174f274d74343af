"""What a design costs and risks on a set of logs: the optimisation's measures.

Per design and log, the planner's plan (default options: f_gr = 7 Hz, zero-phase,
washout) gives the peak |F|, the median and peak |N| of each actuator, the peak
|s_dot| and the lengths. Over the set of logs (:func:`plan_metrics`):

* **peak force** [N]: the largest |F| of either actuator on any log;
* **median power** [W]: the median |N_i| of each actuator (the paper's "median
  power"), summed over the two actuators and averaged over the logs;
* the **covered box**: the centred (roll, pitch) box of twice the largest |roll| and
  |pitch| of the plans (what :func:`loadersim.mechanism.workspace.coverage` checks),
  scaled by a margin;
* the **distance to singular configurations** over that box (:func:`min_sine`): the
  smallest of four sines, each 1 far from a singularity and 0 at it: the four-bar's
  transmission (rocker 3 against the coupler), the rockers' angle, and the moment arms
  of the actuators over their lever (r1y / b1, r2 / c2).

The objective (:func:`objective`) is ``w_F * peak force / peak force of the reference
+ w_N * median power / median power of the reference`` with w_F + w_N = 1, so the
reference design scores 1 on the logs it is normalised by.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, LoadersimError
from ..mechanism.geometry import Mechanism
from ..mechanism.kinematics import pose_from_angles
from ..mechanism.limits import MAX_SPEED_M_S, ActuatorLimits
from ..mechanism.parameters import MAX_FORCE_N
from ..mechanism.workspace import coverage, singularity_measures
from .catalogue import Need, misfit

__all__ = ["WIDE_LIMITS", "Criteria", "assess", "min_sine", "objective", "plan_metrics"]

#: Limits that hold any plan (the plans' forces do not depend on the limits): a design
#: is planned with them, and its actuators are checked against the real ones after.
_WIDE = ActuatorLimits(1e-3, 15.0, MAX_SPEED_M_S, MAX_FORCE_N)
WIDE_LIMITS = (_WIDE, _WIDE)
#: Points per axis of the covered box's grid (that of ``coverage``).
BOX_N = 41


@dataclass(frozen=True)
class Criteria:
    """The objective's weights and the constraints' thresholds.

    Attributes
    ----------
    margin : float
        The covered box is the logs' ranges times this (>= 1): the strokes must reach it.
    min_singularity : float
        Smallest admissible :func:`min_sine` over the covered box (0 to 1).
    weights : (float, float)
        (w_F, w_N) of peak force and median power (>= 0, not both 0; scaled to sum 1).
    """

    margin: float = 1.25
    min_singularity: float = 0.3
    weights: tuple[float, float] = (0.5, 0.5)

    def __post_init__(self):
        if not (math.isfinite(self.margin) and 1.0 <= self.margin <= 4.0):
            raise InputError(f"margin {self.margin!r}: give a number from 1 to 4")
        if not (math.isfinite(self.min_singularity) and 0.0 <= self.min_singularity < 1.0):
            raise InputError(
                f"min_singularity {self.min_singularity!r}: give a sine from 0 to below 1"
            )
        w = np.asarray(self.weights, dtype=float)
        if w.shape != (2,) or not np.all(np.isfinite(w)) or (w < 0).any() or w.sum() == 0:
            raise InputError(
                f"objective weights {self.weights!r}: give two numbers >= 0, not both 0"
            )
        object.__setattr__(self, "weights", tuple((w / w.sum()).tolist()))


def with_limits(mech: Mechanism, limits) -> Mechanism:
    """``mech`` with other actuator limits (DesignError if its reference lengths leave them)."""
    return dataclasses.replace(mech, limits=tuple(limits))


def plan_metrics(mech: Mechanism, logs) -> dict:
    """The measures of ``mech`` on ``logs`` (module docstring), planned with wide limits.

    Returns
    -------
    dict
        ``peak_force_N`` and ``median_power_W`` (the objective's terms); per actuator,
        shape (2,): ``peak_F_N``, ``median_N_W`` (mean over the logs), ``peak_N_W``,
        ``peak_sd_m_s``, ``s_min_m``, ``s_max_m``; ``q_peak_rad`` (largest |roll|,
        |pitch|).

    Raises
    ------
    LoadersimError
        When a log's motion cannot be assembled (WorkspaceError) or cannot be planned.
    """
    from ..planning.planner import plan

    wide = with_limits(mech, WIDE_LIMITS)
    rows = []
    for log in logs:
        p = plan(wide, log)
        a = np.abs(p.N)
        rows.append(
            (np.abs(p.F).max(0), np.median(a, 0), a.max(0), np.abs(p.sd).max(0),
             p.s.min(0), p.s.max(0), np.abs(p.q).max(0))
        )  # fmt: skip
    peak_F, med, peak_N, sd, s_min, s_max, q = (np.array(c) for c in zip(*rows, strict=True))
    median_N = med.mean(axis=0)
    return {
        "peak_force_N": float(peak_F.max()),
        "median_power_W": float(median_N.sum()),
        "peak_F_N": peak_F.max(0),
        "median_N_W": median_N,
        "peak_N_W": peak_N.max(0),
        "peak_sd_m_s": sd.max(0),
        "s_min_m": s_min.min(0),
        "s_max_m": s_max.max(0),
        "q_peak_rad": q.max(0),
    }


def objective(metrics: dict, norms: dict, weights) -> float:
    """``w_F peak_force / norms' + w_N median_power / norms'`` (dimensionless)."""
    wf, wn = weights
    return float(
        wf * metrics["peak_force_N"] / norms["peak_force_N"]
        + wn * metrics["median_power_W"] / norms["median_power_W"]
    )


def box_grid(q_peak, scale: float, n: int = BOX_N) -> np.ndarray:
    """The centred box of half-widths ``scale * q_peak`` [rad] on an n x n grid, (n*n, 2)."""
    u = np.linspace(-1.0, 1.0, n)
    g = np.stack(np.meshgrid(u * scale * q_peak[0], u * scale * q_peak[1]), axis=-1)
    return g.reshape(-1, 2)


def min_sine(mech: Mechanism, pose) -> float:
    """The smallest distance to a singular configuration at the poses of ``pose``
    (module docstring), a sine from 0 (singular) to 1; NaN for no pose."""
    m = singularity_measures(mech, pose)
    d = mech.dimensions
    sines = (m["transmission"], m["rockers"], m["r1y"] / d["b1"], m["r2"] / d["c2"])
    return float(min(np.abs(s).min() for s in sines)) if pose.roll.size else math.nan


def box_needs(mech: Mechanism, box: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, float]:
    """(unassembled fraction, lengths' minima (2,), maxima (2,), :func:`min_sine`) of
    ``mech`` over the grid ``box`` (n, 2) [rad]; minima and maxima over the assembled
    poses (NaN if none)."""
    pose = pose_from_angles(mech, box, strict=False)
    a = pose.assembled
    if not a.any():
        return 1.0, np.full(2, np.nan), np.full(2, np.nan), math.nan
    s = pose.s[a]
    inside = pose_from_angles(mech, box[a], strict=False)
    return float(1.0 - a.mean()), s.min(0), s.max(0), min_sine(mech, inside)


def needs(metrics: dict, s_lo, s_hi) -> tuple[Need, Need]:
    """What actuators 1 and 4 need: the lengths of the plans and of the box (s_lo, s_hi),
    the plans' peak speeds and forces."""
    lo = np.fmin(metrics["s_min_m"], s_lo)
    hi = np.fmax(metrics["s_max_m"], s_hi)
    return tuple(
        Need(float(lo[i]), float(hi[i]), float(metrics["peak_sd_m_s"][i]),
             float(metrics["peak_F_N"][i]))
        for i in range(2)
    )  # fmt: skip


def assess(design: Mechanism, logs, *, reference: Mechanism, criteria: Criteria | None = None):
    """A design against a reference on ``logs`` (held-out logs, say), each with its own limits.

    Returns
    -------
    dict
        ``objective`` (the design's, normalised by the reference's measures on these
        logs), ``reference`` and ``design``: each ``peak_force_N``, ``median_power_W``,
        ``coverage_margin`` (of the plans' box, :func:`~loadersim.mechanism.workspace.
        coverage`), ``min_sine`` (over the box times ``criteria.margin``),
        ``within_limits`` (every length, speed and force of the plans inside the
        design's limits).
    """
    criteria = criteria or Criteria()
    out = {}
    for key, mech in (("reference", reference), ("design", design)):
        try:
            m = plan_metrics(mech, logs)
        except LoadersimError as exc:
            raise InputError(f"{key} design {mech.name!r}: {exc}") from None
        box = box_grid(m["q_peak_rad"], criteria.margin)
        sine = box_needs(mech, box)[3]
        plans = needs(m, np.nan, np.nan)  # the plans' lengths alone
        fit = [misfit(lim, n) for lim, n in zip(mech.limits, plans, strict=True)]
        q2 = 2.0 * m["q_peak_rad"]
        out[key] = {
            "peak_force_N": m["peak_force_N"],
            "median_power_W": m["median_power_W"],
            "coverage_margin": coverage(mech, q2[0], q2[1]).margin,
            "min_sine": sine,
            "within_limits": bool(max(fit) == 0.0),
        }
    out["objective"] = objective(out["design"], out["reference"], criteria.weights)
    return out
