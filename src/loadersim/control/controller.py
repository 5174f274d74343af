"""Servo control of the actuators: the controller and the actuator and sensor models.

The servo loop of the paper's abstract: "the differences between the desired and
actual actuator displacements are used as feedback to compute how much force to
send to the actuators". Per actuator i, with e_i = s_des,i - s_i,

    F_i = F_ff,i + Kp_i e_i + Kd_i e_dot_i + Ki_i z_i,      z_i = sum_k e_i(t_k) T,

where F_ff is the inverse dynamics (Eq. 3.7) of the desired motion in the
controller's model (optional) and T = 1 / fs the control period. Gains from a
bandwidth f [Hz] and a damping ratio zeta (:func:`gains_from_bandwidth`) place the
poles of each actuator's loop, decoupled, at w = 2 pi f:

    Kp_i = M_ii w^2,    Kd_i = 2 zeta w M_ii,    Ki_i = Kp_i w_i,

with M = M(s_reference) the actuator-space mass matrix at the reference pose and
w_i = 2 pi f_i an optional integral corner. :func:`check_stability` rejects gains
whose sampled (zero-order hold) loop is unstable.

:class:`ActuatorModel` and :class:`SensorModel` (:mod:`.models`; re-exported here, as
are :class:`Trajectory` and :func:`check_plan` of :mod:`.trajectory`) hold the settings
of the plant side of :func:`loadersim.control.servo.simulate`: saturation, force lag,
end stops, friction, sensor noise and quantization.
"""

from __future__ import annotations

import copy

import numpy as np

from .._core._checks import renamed_keyword
from ..errors import InputError
from ..mechanism.dynamics import Friction, inverse_dynamics, mass_matrix
from ..mechanism.geometry import Mechanism
from .models import ActuatorModel, SensorModel, pair, positive
from .trajectory import UNIFORM_RTOL, Trajectory, check_plan  # noqa: F401 (re-exported)

__all__ = [
    "ActuatorModel",
    "Controller",
    "SensorModel",
    "Trajectory",
    "check_plan",
    "check_stability",
    "gains_from_bandwidth",
]


# ---------------------------------------------------------------------- trajectories


# ---------------------------------------------------------------------- gains


def gains_from_bandwidth(
    mech: Mechanism,
    bandwidth_hz,
    damping=1.0,
    integral_hz=0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """PD(+I) gains that place each actuator's loop at a bandwidth and damping.

    Kp_i = M_ii w^2, Kd_i = 2 zeta w M_ii, Ki_i = Kp_i 2 pi f_I,i with w = 2 pi f and
    M the actuator-space mass matrix at ``mech.s_reference`` (the coupling M_14 and
    the change of M over the stroke are neglected: they are small, see docs/servo.md).

    Parameters
    ----------
    mech : Mechanism
    bandwidth_hz : float or array-like, shape (2,) [Hz]
        f of actuators (1, 4), positive.
    damping : float or array-like, shape (2,)
        zeta, non-negative (1: critically damped).
    integral_hz : float or array-like, shape (2,) [Hz]
        Integral corner f_I; 0 (default) for PD.

    Returns
    -------
    kp : ndarray, shape (2,) [N/m]
    kd : ndarray, shape (2,) [N s/m]
    ki : ndarray, shape (2,) [N/(m s)]
    """
    f = pair(bandwidth_hz, "bandwidth_hz", positive=True)
    zeta = pair(damping, "damping")
    fi = pair(integral_hz, "integral_hz")
    m = np.diag(mass_matrix(mech, mech.s_reference))
    w = 2 * np.pi * f
    kp = m * w**2
    return kp, 2 * zeta * w * m, kp * 2 * np.pi * fi


def _expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix: scaling and squaring of a 24-term Taylor series.

    Scaled to norm <= 1/2, where 24 terms leave a truncation below 1e-30; squaring
    loses a few ulps per step (a few steps for the matrices here).
    """
    norm = np.max(np.sum(np.abs(M), axis=1))
    k = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0 else 0
    A = M / 2.0**k
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for j in range(1, 25):
        term = term @ A / j
        E = E + term
    for _ in range(k):
        E = E @ E
    return E


def _loop_matrix(m, kp, kd, ki, lag_w, period):
    """Closed-loop transition (or, with period None, system) matrix of one actuator.

    Plant m x'' = f (f = u without lag, f' = w_a (u - f) with one), about a set-point;
    u = -kp x - kd v - ki z. Sampled: u_k from x_k, v_k, z_k = z_{k-1} + T x_k, held
    (ZOH) over T; the plant is discretised exactly (matrix exponential).
    """
    lag = lag_w is not None
    n = 3 if lag else 2
    A = np.zeros((n, n))
    A[0, 1] = 1.0
    B = np.zeros(n)
    if lag:
        A[1, 2] = 1.0 / m
        A[2, 2] = -lag_w
        B[2] = lag_w
    else:
        B[1] = 1.0 / m
    if period is None:  # continuous: z' = x
        Ac = np.zeros((n + 1, n + 1))
        Ac[:n, :n] = A
        Ac[n, 0] = 1.0
        K = np.zeros(n + 1)
        K[0], K[1], K[n] = kp, kd, ki
        Ac[:n, :] -= np.outer(B, K)
        return Ac
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A * period
    aug[:n, n] = B * period
    E = _expm(aug)
    Phi, Gam = E[:n, :n], E[:n, n]
    # State (x_k, v_k, [f_k], z_{k-1}); u_k = -kp x_k - kd v_k - ki (z_{k-1} + T x_k).
    K = np.zeros(n + 1)
    K[0], K[1], K[n] = kp + ki * period, kd, ki
    Ad = np.zeros((n + 1, n + 1))
    Ad[:n, :n] = Phi
    Ad[:n, :] -= np.outer(Gam, K)
    Ad[n, 0] = period
    Ad[n, n] = 1.0
    return Ad


def check_stability(
    mech: Mechanism, kp, kd, ki, fs: float | None, lag_hz: float | None = None
) -> np.ndarray:
    """Check that each actuator's loop is stable; return its stability margin.

    Each actuator is taken alone (decoupled) with its mass M_ii at the reference pose
    (gravity is a constant load and does not change stability). Sampled control
    (control rate ``fs`` [Hz]): the spectral radius of the closed-loop transition matrix
    of the zero-order-hold loop must be < 1. Continuous control (``fs`` None): the
    eigenvalues must have real parts <= 0 (a pure P loop, a conservative spring,
    is accepted as marginally stable).

    Returns
    -------
    margin : ndarray, shape (2,)
        1 - spectral radius (sampled) or -max real part [1/s] (continuous).

    Raises
    ------
    InputError
        Negative gains, a zero Kp, or an unstable loop (naming the actuator).
    """
    kp = pair(kp, "kp [N/m]", positive=True)
    kd = pair(kd, "kd [N s/m]")
    ki = pair(ki, "ki [N/(m s)]")
    m = np.diag(mass_matrix(mech, mech.s_reference))
    period = None if fs is None else 1.0 / fs
    lag_w = None if lag_hz is None else 2 * np.pi * lag_hz
    margin = np.empty(2)
    for i in range(2):
        A = _loop_matrix(m[i], kp[i], kd[i], ki[i], lag_w, period)
        if ki[i] == 0.0:  # without the integral, z is an uncoupled (harmless) mode
            A = A[:-1, :-1]
        ev = np.linalg.eigvals(A)
        if period is None:
            margin[i] = -np.max(ev.real)
            bad = margin[i] < -1e-9 * max(1.0, np.max(np.abs(ev)))
        else:
            margin[i] = 1.0 - np.max(np.abs(ev))
            bad = margin[i] <= 0.0
        if bad:
            where = f"at {fs:g} Hz sampled control" if period else "in continuous time"
            lag = f" with a {lag_hz:g} Hz force lag" if lag_hz else ""
            raise InputError(
                f"unstable gains for actuator {(1, 4)[i]} {where}{lag}: kp = {kp[i]:.6g} N/m, "
                f"kd = {kd[i]:.6g} N s/m, ki = {ki[i]:.6g} N/(m s) (mass {m[i]:.6g} kg; "
                + (
                    f"spectral radius {1 - margin[i]:.6g} >= 1"
                    if period
                    else f"pole real part {-margin[i]:.6g} 1/s > 0"
                )
                + "); lower the bandwidth (--bandwidth-hz), add damping (--damping) or raise "
                "the control rate (--rate-hz)"
            )
    return margin


# ---------------------------------------------------------------------- plant settings


# ---------------------------------------------------------------------- controller


class Controller:
    """PD(+I) servo controller with optional inverse-dynamics feed-forward.

    ``step(t, s_measured, sd_measured)`` returns the commanded forces and updates
    the integral: call it once per control period inside a real loop. It works on
    plain floats (no NumPy in the loop), a few microseconds per call.

    Parameters
    ----------
    mech : Mechanism
        The controller's model (feed-forward and the masses of the gain rule).
    kp, kd, ki : float or array-like, shape (2,)
        Gains [N/m], [N s/m], [N/(m s)] of actuators (1, 4).
    fs : float, default 1000
        Control rate 1 / T [Hz]; the loop holds each command for T (ZOH).
        ``rate_hz=`` is its deprecated old name (it warns).
    feedforward : bool, default True
        Add F_ff = inverse_dynamics(mech, s_des, sd_des, sdd_des) (Eq. 3.7).
    plan : object with t, s, sd, sdd, optional
        The desired motion; or set it later with :meth:`set_plan`.
    friction : Friction, optional
        Friction the feed-forward compensates (its model of the plant's); None: the
        design's (``mech.friction``).
    rate_hz : float, optional
        The deprecated old name of ``fs`` (it warns).

    Notes
    -----
    The constructor does not judge stability (it depends on the actuator lag and on
    sampled or continuous use): :func:`loadersim.control.servo.simulate` calls
    :func:`check_stability`, and so can the user of a real loop.
    The desired motion at t is interpolated linearly between the plan's samples
    (held at its ends). The integral is z_k = z_{k-1} + e_k T (backward rectangle),
    clamped so that |Ki z| <= the design's force limit (anti-windup).
    """

    def __init__(
        self,
        mech: Mechanism,
        kp,
        kd,
        ki=0.0,
        *,
        fs: float | None = None,
        feedforward: bool = True,
        plan=None,
        friction: Friction | None = None,
        rate_hz: float | None = None,
    ):
        self.mech = mech
        self.kp = pair(kp, "kp [N/m]", positive=True)
        self.kd = pair(kd, "kd [N s/m]")
        self.ki = pair(ki, "ki [N/(m s)]")
        fs = renamed_keyword("Controller", "fs", fs, "rate_hz", rate_hz, 1000.0)
        self.fs = positive(fs, "fs [Hz]")
        self.feedforward = bool(feedforward)
        if friction is not None and not isinstance(friction, Friction):
            raise InputError(f"friction must be a Friction or None, got {type(friction).__name__}")
        self.friction = friction
        self._gains = tuple(float(x) for x in (*self.kp, *self.kd, *self.ki))
        self._period = 1.0 / self.fs
        self._zmax = [
            (float(f) / k if k > 0 else 0.0) for f, k in zip(mech.force_max, self.ki, strict=True)
        ]
        self.plan: Trajectory | None = None
        self._ff = None
        self._rows = None
        if plan is not None:
            self.set_plan(plan)
        self.reset()

    @classmethod
    def from_bandwidth(
        cls, mech: Mechanism, bandwidth_hz=2.0, damping=1.0, integral_hz=0.0, **kwargs
    ) -> Controller:
        """A controller with :func:`gains_from_bandwidth` gains; kwargs as the constructor's."""
        kp, kd, ki = gains_from_bandwidth(mech, bandwidth_hz, damping, integral_hz)
        return cls(mech, kp, kd, ki, **kwargs)

    @property
    def period(self) -> float:
        """Control period T [s]."""
        return 1.0 / self.fs

    @property
    def rate_hz(self) -> float:
        """Control rate [Hz]; deprecated alias of :attr:`fs`."""
        import warnings

        warnings.warn(
            "Controller.rate_hz is deprecated; use Controller.fs", DeprecationWarning, stacklevel=2
        )
        return self.fs

    def copy(self, *, feedforward: bool | None = None) -> Controller:
        """A copy with fresh state (and optionally feed-forward switched)."""
        c = copy.copy(self)
        if feedforward is not None:
            c.feedforward = bool(feedforward)
        c.reset()
        return c

    def set_plan(self, plan) -> None:
        """Set the desired motion (checked by :func:`check_plan`).

        F_ff of the plan's samples is computed at its first use (:attr:`ff`).
        """
        traj = check_plan(self.mech, plan)
        self.plan = traj
        self._ff = None
        self._t0 = float(traj.t[0])
        self._n = traj.t.size
        self._inv_dt = (self._n - 1) / float(traj.t[-1] - traj.t[0])
        # Plain Python lists (indexing them is several times cheaper than NumPy
        # arrays), made at the first call of desired(): the compiled loop needs none.
        self._rows = None

    @property
    def ff(self) -> np.ndarray:
        """Feed-forward forces at the plan's samples, shape (n, 2) [N] (Eq. 3.7).

        ``inverse_dynamics(mech, s, sd, sdd, friction=friction)`` of the plan in the
        controller's model (computed whether or not feed-forward is switched on).
        """
        if self.plan is None:
            raise InputError("the controller has no plan: call set_plan(plan) first")
        if self._ff is None:
            p = self.plan
            self._ff = inverse_dynamics(self.mech, p.s, p.sd, p.sdd, friction=self.friction)
        return self._ff

    def reset(self) -> None:
        """Zero the integral."""
        self._z1 = 0.0
        self._z4 = 0.0

    def desired(self, t: float) -> tuple[float, ...]:
        """(s1, s4, sd1, sd4, Fff1, Fff4) of the plan at t, interpolated linearly."""
        if self.plan is None:
            raise InputError("the controller has no plan: call set_plan(plan) first")
        rows = self._rows
        if rows is None:
            p = self.plan
            rows = self._rows = np.concatenate([p.s, p.sd, self.ff], axis=1).tolist()
        x = (t - self._t0) * self._inv_dt
        n = self._n
        if x <= 0.0:
            return rows[0]
        if x >= n - 1:
            return rows[n - 1]
        i = int(x)
        w = x - i
        a = rows[i]
        b = rows[i + 1]
        return tuple(ai + w * (bi - ai) for ai, bi in zip(a, b, strict=True))

    def step(self, t: float, s_measured, sd_measured) -> tuple[float, float]:
        """Commanded forces at time t from the measured state; updates the integral.

        Parameters
        ----------
        t : float [s]
            On the plan's time base.
        s_measured : sequence of 2 floats [m]
            Measured lengths (s1, s4).
        sd_measured : sequence of 2 floats [m/s]
            Measured rates.

        Returns
        -------
        F : tuple of 2 floats [N]
            (F1, F4) commanded, positive pushing, before any saturation.
        """
        r1, r4, v1, v4, f1, f4 = self.desired(t)
        e1 = r1 - s_measured[0]
        e4 = r4 - s_measured[1]
        kp1, kp4, kd1, kd4, ki1, ki4 = self._gains
        F1 = kp1 * e1 + kd1 * (v1 - sd_measured[0])
        F4 = kp4 * e4 + kd4 * (v4 - sd_measured[1])
        if self.feedforward:
            F1 += f1
            F4 += f4
        if ki1 or ki4:
            T = self._period
            zm1, zm4 = self._zmax
            self._z1 = z1 = min(max(self._z1 + e1 * T, -zm1), zm1)
            self._z4 = z4 = min(max(self._z4 + e4 * T, -zm4), zm4)
            F1 += ki1 * z1
            F4 += ki4 * z4
        return F1, F4

    def law(self, t: float, s, sd) -> tuple[float, float]:
        """The stateless part of :meth:`step` (no integral), for continuous-time control."""
        r1, r4, v1, v4, f1, f4 = self.desired(t)
        kp1, kp4, kd1, kd4, _, _ = self._gains
        F1 = kp1 * (r1 - s[0]) + kd1 * (v1 - sd[0])
        F4 = kp4 * (r4 - s[1]) + kd4 * (v4 - sd[1])
        if self.feedforward:
            F1 += f1
            F4 += f4
        return F1, F4
