"""The tilt the operator perceives: the target of the MPC's tilt term (``mpc_tilt_weight``).

A seated operator takes the direction of the specific force f = a - g (what the
vestibular organs and an accelerometer in the cab sense) for "up". With the project's
frames (R = Rx(roll) Ry(pitch), z up, gravity -z; docs/reference-design), a cab at rest
at (roll, pitch) reads, in cab axes,

    f = R^T (0, 0, g) = g (-sin(pitch) cos(roll), sin(roll), cos(pitch) cos(roll)),

so the perceived tilt is the pair of angles that gives this direction back:

    roll_t = atan2(f_y, hypot(f_x, f_z)),   pitch_t = atan2(-f_x, f_z)

(:func:`perceived_tilt`; exact for any roll and pitch within +-90 deg, where a cab at
rest gives its own angles back). A level cab in a steady turn, with a lateral specific
force f_y = g tan(phi) and f_z = g, is perceived as rolled by phi.

:func:`tilt_target` is the target per sample, (n, 2) [rad]:

* from the log's specific force ``acc`` (n, 3) [m/s^2], cab axes, when it has one:
  the specific force low-passed at ``mpc_tilt_hz`` (zero-phase or causal as the plan;
  None: unfiltered; zero-phase padded by :data:`TILT_PAD_PERIODS` periods of the
  cut-off), then :func:`perceived_tilt`. The filter comes first: it is linear in
  the physical signal, and the direction of a vibrating specific force (its f_z now and
  then below zero on the default ride) is no tilt anyone perceives;
* without it (a gyro-only log, the live loop): the log's angles integrated from its
  rates, roll_dot = omega_x, pitch_dot = omega_y / cos(roll), through the washout
  high-pass at ``washout_hz`` (:func:`.filters.angle_rates`; ``washout=False``: plain
  integration, which drifts), from the demand the MPC tracks.
"""

from __future__ import annotations

import numpy as np

from .._core._checks import check_array
from ..errors import InputError
from .filters import angle_rates, angle_run, lowpass, washout_design

__all__ = ["IntegratedTilt", "perceived_tilt", "tilt_target"]

#: Periods of the tilt's cut-off in the zero-phase filter's odd extension at each end
#: (scipy's default of a few samples leaves a start-up of seconds at 0.5 Hz: 0.8 deg on
#: a shaken cab; with four periods 5e-6 deg, ``tests/planning/test_mpc.py``).
TILT_PAD_PERIODS = 4


def perceived_tilt(acc) -> np.ndarray:
    """(roll, pitch) whose gravity direction is the specific force ``acc``.

    roll = atan2(f_y, hypot(f_x, f_z)), pitch = atan2(-f_x, f_z), for R = Rx(roll) Ry(pitch):
    the inverse of f = R^T (0, 0, g) (module docstring).

    Parameters
    ----------
    acc : array-like, shape (..., 3) [m/s^2]
        Specific force f = a - g in cab axes (an accelerometer's reading).

    Returns
    -------
    ndarray, shape (..., 2) [rad]
    """
    f = check_array(acc, "acc", 3)
    roll = np.arctan2(f[..., 1], np.hypot(f[..., 0], f[..., 2]))
    pitch = np.arctan2(-f[..., 0], f[..., 2])
    return np.stack([roll, pitch], axis=-1)


def tilt_target(w_dem, fs: float, opts, acc=None) -> np.ndarray:
    """The tilt target q_tilt (n, 2) [rad] of a plan (module docstring).

    Parameters
    ----------
    w_dem : ndarray, shape (n, 2) [rad/s]
        The demand the MPC tracks (the log's rates after the low-pass f_gr, if any).
    fs : float [Hz]
    opts : PlanOptions
        ``mpc_tilt_hz``, ``order``, ``zero_phase`` (the specific force's target) or
        ``washout``, ``washout_hz``, ``washout_damping`` (the integrated rates').
    acc : array-like, shape (n, 3) [m/s^2], optional
        The log's specific force in cab axes; None: integrate the rates.
    """
    if acc is None:
        return angle_rates(np.asarray(w_dem, dtype=float), fs, opts)[0]
    f = check_array(acc, "acc", 3)
    if f.shape != (np.shape(w_dem)[0], 3):
        raise InputError(f"acc must have shape ({np.shape(w_dem)[0]}, 3), got {f.shape}")
    fc = opts.mpc_tilt_hz
    pad = None if fc is None else min(f.shape[0] - 1, round(TILT_PAD_PERIODS * fs / fc))
    f = lowpass(f, fs, fc, order=opts.order, zero_phase=opts.zero_phase, padlen=pad)
    return perceived_tilt(f)


class IntegratedTilt:
    """The integrated-rates target one sample at a time (the live MPC's): the same
    numbers as :func:`tilt_target` without ``acc`` on the whole record, bit for bit (the
    washout's state carried from sample to sample, :func:`.filters.washout_run`).

    Parameters
    ----------
    fs : float [Hz]
    opts : PlanOptions
        ``washout``, ``washout_hz``, ``washout_damping``.
    """

    def __init__(self, fs: float, opts):
        self.fs = float(fs)
        corner = opts.washout_hz if opts.washout else None
        self.design = washout_design(self.fs, corner, opts.washout_damping)
        self.reset()

    def reset(self) -> None:
        """At rest: the washout's state forgotten."""
        self.state = None

    def step(self, w) -> np.ndarray:
        """The target (roll, pitch) (2,) [rad] after the demand w = (omega_x, omega_y)
        [rad/s] of this sample."""
        q, _, self.state = angle_run(np.reshape(w, (1, 2)), self.fs, self.design, self.state)
        return q[0]
