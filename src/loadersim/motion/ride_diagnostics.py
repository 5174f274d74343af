"""What the machine and its parts did during a generated ride (:func:`diagnose`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ride_equations import NQ, tyre_contacts
from .ride_generator import run_ride
from .scenario import scenario_from

__all__ = ["RideDiagnostics", "diagnose"]


@dataclass(frozen=True)
class RideDiagnostics:
    """What the machine and its parts did during a generated ride (SI units).

    The figures by which to judge whether a ride is physically plausible: how fast
    the machine itself rolled and pitched, how far the cab's isolators had to
    deflect, and how often each wheel left the ground.

    Attributes
    ----------
    machine_angle_max : ndarray, shape (2,) [rad]
        Largest |roll| and |pitch| of the machine's frame from its static pose (the
        generator refuses rides beyond :data:`MAX_MACHINE_ANGLE`).
    machine_rate_max : ndarray, shape (2,) [rad/s]
        Largest |roll rate| and |pitch rate| of the machine's frame.
    cab_relative_rate_max : ndarray, shape (2,) [rad/s]
        Largest |roll rate| and |pitch rate| of the cab relative to the frame.
    mount_deflection_max : float [m]
        Largest dynamic deflection of any of the four isolators.
    tyre_deflection_max : float [m]
        Largest dynamic compression of any front tyre beyond its static one.
    lift_off_fraction : ndarray, shape (3,) [-]
        Share of the samples with the front-left, front-right and rear contact off
        the ground.
    """

    machine_angle_max: np.ndarray
    machine_rate_max: np.ndarray
    cab_relative_rate_max: np.ndarray
    mount_deflection_max: float
    tyre_deflection_max: float
    lift_off_fraction: np.ndarray


def diagnose(*args, **kwargs) -> RideDiagnostics:
    """Run the ride of :func:`~loadersim.motion.ride_generator.generate` (same scenario
    arguments: a Scenario or its fields) and report its internals.

    The same road and the same recursion as :func:`~loadersim.motion.ride_generator.generate`,
    keeping the state of each chunk to take maxima over the record; memory stays
    bounded.
    """
    s = scenario_from(args, kwargs, caller="diagnose")
    p = s.params
    g = tyre_contacts(p)[0]
    angles = np.zeros(2)
    rates = np.zeros(2)
    rel = np.zeros(2)
    mount = 0.0
    tyre = 0.0
    off_total = np.zeros(3, dtype=np.int64)
    n = 0
    corners = np.array(
        [(1.0, -sx * p.mount_dx, sy * p.mount_dy) for sx in (1, -1) for sy in (1, -1)]
    )
    for u, start, _, off, xs in run_ride(s, 65536, states=True):
        if start < 0:  # the warm-up before the record
            continue
        q, qd = xs[:NQ], xs[NQ:]
        angles = np.maximum(angles, np.abs(q[[2, 1]]).max(axis=1))
        rates = np.maximum(rates, np.abs(qd[[2, 1]]).max(axis=1))
        rel = np.maximum(rel, np.abs(qd[[5, 4]]).max(axis=1))
        mount = max(mount, float(np.abs(corners @ q[3:]).max()))
        tyre = max(tyre, float((u[:2] - g[:, :2].T @ q).max()))
        off_total += off
        n += u.shape[1]
    return RideDiagnostics(angles, rates, rel, mount, tyre, off_total / max(n, 1))
