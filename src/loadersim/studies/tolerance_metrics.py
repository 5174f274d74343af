"""What a tolerance study measures of one as-built assembly along one planned log.

The nominal controller commands the nominal plan's actuator lengths s(t) (with their
rates and accelerations) to the as-built mechanism; its true pose follows from the
loop closure (:func:`loadersim.mechanism.loop_closure.assembly_forward`) and its loads
from :func:`loadersim.mechanism.assembly_dynamics.assembly_loads`. Each figure compares
them with the *nominal assembly's* (the design's points and axes solved by the same
two functions at the same s), so that an exact assembly gives exactly zero, bit for
bit (docs/tolerance.md, "Definitions"):

* orientation error e(t) [rad]: the angle of E = R_true R_nom^T (:func:`orientation_angle`);
  its max and RMS over time;
* roll, pitch (and the as-built yaw) errors [rad]: the angle's difference (R =
  Rz(yaw) Rx(roll) Ry(pitch)); max |.|, RMS and the mean (a signed offset);
* range asymmetry of roll and pitch [1]: ((max + min)_true - (max + min)_nom) /
  (max - min)_nom, the shift of the range's middle over half the nominal range
  (0.01: one end reaches 1 % of the half range further, the other 1 % less);
  the same after levelling, with the mean angle offset taken off the true angle
  (``*_asymmetry_levelled``: what a calibration of the neutral attitude leaves);
  and the range's relative change, range_true / range_nom - 1;
* load changes [1]: the peak over time of |R_J| at C4, A2, A3 and of |F1|, |F4|,
  relative to the nominal's peak (peak_true / peak_nom - 1, signed), and the largest
  change of the vector over time against the nominal peak, max |R_true - R_nom| /
  peak_nom (the change of the load transmission, unsigned);
* unassembled: the loop does not close (Newton does not converge) at some instant;
* passive constraint: the constraint Jacobian's largest condition number along the
  log is more than :data:`PASSIVE_CONDITION_RATIO` times the nominal's (the loads of a
  near-singular chain grow as 1 / sigma_min), or the loop does not close.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "LOAD_JOINTS",
    "METRICS",
    "PASSIVE_CONDITION_RATIO",
    "SIGNED_METRICS",
    "NominalLog",
    "log_metrics",
    "nominal_log",
    "orientation_angle",
]

#: An as-built chain whose Jacobian is this many times worse conditioned than the
#: nominal's somewhere along the log meets a passive constraint: its joint loads can
#: grow as much (loads ~ 1 / sigma_min), which bearings sized for the nominal do not take.
PASSIVE_CONDITION_RATIO = 10.0
#: The joints whose forces are compared (actuators: F1, F4).
LOAD_JOINTS = ("C4", "A2", "A3")
_LOADS = (*LOAD_JOINTS, "F1", "F4")
_RANGES = (
    "roll_asymmetry",
    "pitch_asymmetry",
    "roll_asymmetry_levelled",
    "pitch_asymmetry_levelled",
    "roll_range_change",
    "pitch_range_change",
)
#: The signed figures that vary smoothly with the deviations: the outputs of the
#: sensitivities (a max of |.| has a kink at zero and is left out).
SIGNED_METRICS = (
    "roll_offset_mean_rad",
    "pitch_offset_mean_rad",
    "yaw_mean_rad",
    *_RANGES,
    *(f"{j}_peak_change" for j in _LOADS),
)
#: The figures of a sample on a log, in the samples table's order (units in the names).
METRICS = (
    *(f"orientation_error_{k}_rad" for k in ("max", "rms")),
    *(f"{a}_{k}" for a in ("roll", "pitch") for k in ("error_max_rad", "error_rms_rad",
                                                      "offset_mean_rad")),
    "yaw_max_rad",
    "yaw_mean_rad",
    *_RANGES,
    *(f"{j}_{k}_change" for k in ("peak", "max") for j in _LOADS),
    "residual_max_m",
    "condition_ratio",
    "unassembled",
    "passive_constraint",
)  # fmt: skip


def orientation_angle(Ra, Rb) -> np.ndarray:
    """The angle of Ra Rb^T [rad], shape (...), for rotations (..., 3, 3).

    With a_k, b_k the k-th columns, E = Ra Rb^T = sum_k a_k b_k^T, so
    sin(angle) = |sum_k b_k x a_k| / 2 and cos(angle) = (sum_k a_k . b_k - 1) / 2;
    atan2 of the two is accurate at small angles (arccos of the trace is not) and
    exactly 0 for Ra == Rb (each b x b is 0 term by term).
    """
    a = np.swapaxes(Ra, -1, -2)  # rows of a are the columns of Ra
    b = np.swapaxes(Rb, -1, -2)
    w = np.cross(b, a).sum(axis=-2)
    c = (np.einsum("...ki,...ki->...", a, b) - 1.0) / 2.0
    return np.arctan2(np.linalg.norm(w, axis=-1) / 2.0, c)


@dataclass(frozen=True, eq=False)
class NominalLog:
    """One log's nominal plan and the nominal assembly along it (shared by the tasks).

    Attributes
    ----------
    name : str
        The log's source.
    s, sd, sdd : ndarray, shape (n, 2) [m, m/s, m/s^2]
        The plan's actuator lengths, rates and accelerations (what the controller commands).
    R : ndarray, shape (n, 3, 3)
    roll, pitch, yaw : ndarray, shape (n,) [rad]
    loads : dict of str to ndarray
        C4, A2, A3: the joint forces (n, 3) [N]; F1, F4: the actuator forces (n, 1) [N].
    peaks : dict of str to float [N]
        max over time of |.| of each of ``loads``.
    condition_max : float
        The nominal's largest condition number of the constraint Jacobian.
    """

    name: str
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    R: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    loads: dict
    peaks: dict
    condition_max: float


def _solve(asm, s, sd, sdd):
    """(pose, loads) of an assembly along a plan; unassembled instants give NaN loads."""
    from ..mechanism.assembly_dynamics import assembly_loads
    from ..mechanism.loop_closure import assembly_forward

    pose = assembly_forward(asm, s)
    with np.errstate(invalid="ignore"):
        loads = assembly_loads(asm, s, sd, sdd, pose=pose, strict=False)
    out = {j: getattr(loads, j) for j in LOAD_JOINTS}
    out["F1"], out["F4"] = loads.F[:, :1], loads.F[:, 1:]
    return pose, out


def _peak(x) -> float:
    return float(np.max(np.linalg.norm(x, axis=-1)))


def nominal_log(mech, name: str, s, sd, sdd) -> NominalLog:
    """The nominal assembly (:meth:`Assembly.nominal_of`) solved along a plan's lengths."""
    from ..mechanism.assembly import Assembly

    pose, loads = _solve(Assembly.nominal_of(mech), s, sd, sdd)
    pose.raise_unassembled()  # the plan is the nominal's: it closes everywhere
    return NominalLog(
        name=name, s=s, sd=sd, sdd=sdd, R=pose.R, roll=pose.roll, pitch=pose.pitch,
        yaw=pose.yaw, loads=loads, peaks={k: _peak(v) for k, v in loads.items()},
        condition_max=float(np.max(pose.condition)),
    )  # fmt: skip


def _rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def _range(true, nom) -> tuple[float, float]:
    """(asymmetry, relative range change) of an angle against the nominal's."""
    span = float(nom.max() - nom.min())
    if span <= 0.0:
        return float("nan"), float("nan")
    asym = (float(true.max() + true.min()) - float(nom.max() + nom.min())) / span
    return asym, float(true.max() - true.min()) / span - 1.0


def log_metrics(asm, nom: NominalLog) -> dict:
    """The figures :data:`METRICS` of the as-built ``asm`` along ``nom``'s plan.

    An assembly the loop does not close for at some instant is ``unassembled`` (and
    ``passive_constraint``); its other figures are NaN.
    """
    pose, loads = _solve(asm, nom.s, nom.sd, nom.sdd)
    out = dict.fromkeys(METRICS, float("nan"))
    out["residual_max_m"] = float(np.max(pose.residual))
    closed = bool(np.all(pose.converged))
    out["unassembled"] = float(not closed)
    if not closed:
        out["passive_constraint"] = 1.0
        return out
    ratio = float(np.max(pose.condition)) / nom.condition_max
    out["condition_ratio"] = ratio
    out["passive_constraint"] = float(ratio > PASSIVE_CONDITION_RATIO)
    e = orientation_angle(pose.R, nom.R)
    out["orientation_error_max_rad"], out["orientation_error_rms_rad"] = float(e.max()), _rms(e)
    for axis, true, ref in (("roll", pose.roll, nom.roll), ("pitch", pose.pitch, nom.pitch)):
        d = true - ref
        out[f"{axis}_error_max_rad"] = float(np.abs(d).max())
        out[f"{axis}_error_rms_rad"] = _rms(d)
        out[f"{axis}_offset_mean_rad"] = float(d.mean())
        out[f"{axis}_asymmetry"], out[f"{axis}_range_change"] = _range(true, ref)
        out[f"{axis}_asymmetry_levelled"] = _range(true - d.mean(), ref)[0]
    dyaw = pose.yaw - nom.yaw
    out["yaw_max_rad"], out["yaw_mean_rad"] = float(np.abs(dyaw).max()), float(dyaw.mean())
    for j, x in loads.items():
        peak = nom.peaks[j]
        out[f"{j}_peak_change"] = _peak(x) / peak - 1.0
        out[f"{j}_max_change"] = _peak(x - nom.loads[j]) / peak
    return out
