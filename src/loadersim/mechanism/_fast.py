"""The planner's compiled path: (q, q_dot, q_ddot) -> actuator and platform motion, forces.

A thin wrapper of :func:`loadersim.mechanism._kernels.motion_kernel` (Numba). Without Numba,
:data:`AVAILABLE` is False and the planner uses the NumPy reference
(:func:`loadersim.planning.planner._motion` and
:func:`loadersim.mechanism.dynamics.inverse_dynamics`);
``tests/mechanism/test_fast.py`` checks the two against each other.
"""

from __future__ import annotations

import numpy as np

try:
    from . import _design_vector, _kernels

    AVAILABLE = True
except ImportError:  # pragma: no cover - numba is a dependency; this is the fallback
    _design_vector = _kernels = None
    AVAILABLE = False

__all__ = ["AVAILABLE", "motion_forces_q"]


def motion_forces_q(mech, q, qd, qdd):
    """Actuator motion, platform motion and forces from (q, q_dot, q_ddot), compiled.

    Parameters
    ----------
    mech : Mechanism
    q, qd, qdd : ndarray, shape (n, 2)
        (roll, pitch) [rad], their rates [rad/s] and accelerations [rad/s^2].

    Returns
    -------
    s, sd, sdd : ndarray, shape (n, 2) [m, m/s, m/s^2]
    omega, v_Ok, a_Ok : ndarray, shape (n, 3) [rad/s, m/s, m/s^2]
    F : ndarray, shape (n, 2) [N]
    ok : ndarray of bool, shape (n,)
        Assembled and within the strokes (elsewhere the other outputs are undefined).
        Unlike :func:`loadersim.mechanism.kinematics.inverse`, the kernel does not check the
        assembly branch: callers use it inside the workspace only.
    """
    q = np.ascontiguousarray(q, dtype=float)
    qd = np.ascontiguousarray(qd, dtype=float)
    qdd = np.ascontiguousarray(qdd, dtype=float)
    n = q.shape[0]
    s, sd, sdd, F = (np.empty((n, 2)) for _ in range(4))
    omega, v, a = (np.empty((n, 3)) for _ in range(3))
    ok = np.zeros(n, dtype=np.bool_)
    _kernels.motion_kernel(
        _design_vector.constants(mech), q, qd, qdd, s, sd, sdd, omega, v, a, F, ok
    )
    return s, sd, sdd, omega, v, a, F, ok
