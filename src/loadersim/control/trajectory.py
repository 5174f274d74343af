"""The desired motion a controller follows: :class:`Trajectory` and :func:`check_plan`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._core._checks import check_array, renamed_keyword
from ..errors import InputError, WorkspaceError
from ..mechanism.geometry import Mechanism
from ..motion import timebase
from .models import positive

__all__ = ["Trajectory", "check_plan"]


#: Relative tolerance of a uniform time base, |dt_k - dt| <= this * dt: the readers'
#: and the planner's rule (:mod:`loadersim.motion.timebase`), so a plan always passes.
UNIFORM_RTOL = timebase.UNIFORM_RTOL


@dataclass(frozen=True)
class Trajectory:
    """A desired actuator motion on a uniform time base (what a planner's Plan holds).

    Attributes
    ----------
    t : ndarray, shape (n,) [s]
        Uniform, increasing.
    s, sd, sdd : ndarray, shape (n, 2) [m, m/s, m/s^2]
        Desired lengths, rates and accelerations of actuators (1, 4).
    """

    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray

    @classmethod
    def from_angles(cls, mech: Mechanism, t, q, qd, qdd) -> Trajectory:
        """The actuator motion of a (roll, pitch) motion: s = s(q), s_dot, s_ddot.

        Through the closed-form inverse problem, s_dot = G q_dot
        (:func:`~loadersim.mechanism.differential.rates_from_omega` with omega_x = roll_dot,
        omega_y = pitch_dot cos(roll)) and
        :func:`~loadersim.mechanism.differential.accelerations_from_epsilon` (Eq. 3.2).

        Parameters
        ----------
        mech : Mechanism
        t : array-like, shape (n,) [s]
        q, qd, qdd : array-like, shape (n, 2) [rad, rad/s, rad/s^2]
        """
        from ..mechanism.differential import accelerations_from_epsilon, rates_from_omega
        from ..mechanism.kinematics import inverse

        q = check_array(q, "q", 2)
        qd = check_array(qd, "qd", 2)
        qdd = check_array(qdd, "qdd", 2)
        cr, sr = np.cos(q[..., 0]), np.sin(q[..., 0])
        s = inverse(mech, q)
        sd = rates_from_omega(mech, s, np.stack([qd[..., 0], qd[..., 1] * cr], -1))
        eps = np.stack([qdd[..., 0], qdd[..., 1] * cr - qd[..., 0] * qd[..., 1] * sr], -1)
        sdd = accelerations_from_epsilon(mech, s, sd, eps)
        return cls(check_array(t, "t"), s, sd, sdd)

    @classmethod
    def hold(
        cls, s, duration_s: float, fs: float | None = None, *, rate_hz: float | None = None
    ) -> Trajectory:
        """A fixed set-point s, shape (2,) [m], held for ``duration_s`` [s], sampled at
        ``fs`` [Hz] (default 1000; ``rate_hz=`` is its deprecated old name)."""
        fs = renamed_keyword("Trajectory.hold", "fs", fs, "rate_hz", rate_hz, 1000.0)
        s = check_array(s, "s", 2).reshape(2)
        n = round(positive(duration_s, "duration_s") * positive(fs, "fs")) + 1
        t = np.arange(n) / fs
        z = np.zeros((n, 2))
        return cls(t, np.tile(s, (n, 1)), z, z.copy())


def check_plan(mech: Mechanism, plan) -> Trajectory:
    """Check a plan (any object with ``t, s, sd, sdd``) and return it as a Trajectory.

    Raises
    ------
    InputError
        Missing attributes, wrong shapes, non-finite values, fewer than 2 samples, or
        a time base that is not uniform and increasing (to ``UNIFORM_RTOL``).
    WorkspaceError
        Where the desired lengths leave the strokes.
    """
    for name in ("t", "s", "sd", "sdd"):
        if not hasattr(plan, name):
            raise InputError(
                f"the plan has no attribute {name!r}: give an object with t, s, sd, sdd "
                "(a loadersim Plan or a loadersim.control.controller.Trajectory)"
            )
    t = check_array(plan.t, "plan.t")
    if t.ndim != 1 or t.size < 2:
        raise InputError(f"plan.t must have shape (n,) with n >= 2, got {t.shape}")
    arrs = {}
    for name in ("s", "sd", "sdd"):
        a = check_array(getattr(plan, name), f"plan.{name}", 2)
        if a.shape != (t.size, 2):
            raise InputError(
                f"plan.{name} must have shape ({t.size}, 2) like plan.t, got {a.shape}"
            )
        arrs[name] = a
    dt = np.diff(t)
    step = (t[-1] - t[0]) / (t.size - 1)
    if not step > 0 or np.max(np.abs(dt - step)) > UNIFORM_RTOL * step:
        k = int(np.argmax(np.abs(dt - step)))
        raise InputError(
            f"the plan's time base is not uniform: step {dt[k]:.9g} s at sample {k} against "
            f"the mean {step:.9g} s; resample the plan onto a uniform, increasing time base"
        )
    st = mech.stroke
    s = arrs["s"]
    out = (s < st[:, 0]) | (s > st[:, 1])
    if np.any(out):
        i, j = (int(x) for x in np.argwhere(out)[0])
        raise WorkspaceError(
            f"the plan leaves the stroke of actuator {(1, 4)[j]}: s{(1, 4)[j]} = {s[i, j]:.6g} m "
            f"at t = {t[i]:.6g} s, outside [{st[j, 0]:g}, {st[j, 1]:g}] m; plan within the strokes"
        )
    return Trajectory(t, s, arrs["sd"], arrs["sdd"])
