"""Benchmark of the direct position problem (issue 2): closed form, vectorised.

Three ways to the same poses, timed in the same process:

* ``loadersim.mechanism.kinematics.forward`` on 10^6 poses (roll, pitch and R);
* the same closed-form formulas in a per-sample Python loop with the ``math``
  module (what the vectorisation buys);
* ``scipy.optimize.root`` on the loop-closure equations, per sample, started at
  the reference pose (what the closed form buys over a numerical solution).

The two baselines run on fewer samples and are reported per pose; each also
reports its largest disagreement with the closed form, so the figures compare
solutions of the same problem.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import root

from ..mechanism._design_vector import constants, fk_constants
from ..mechanism._kernels import forward_q
from ..mechanism.geometry import Mechanism
from ..mechanism.kinematics import forward, inverse
from ._common import Measurement, timed

__all__ = ["loop_closure_residual", "naive_forward", "root_forward", "run", "sample_lengths"]


def sample_lengths(mech: Mechanism, n: int, seed: int = 0) -> np.ndarray:
    """n seeded actuator-length pairs inside the workspace, shape (n, 2) [m].

    Drawn as (roll, pitch) uniform in +-0.6 of the measured box of the paper
    (12.6 deg x 10.6 deg peak to peak, about the centre), mapped by the inverse
    problem: every sample can be assembled and lies within the strokes.
    """
    rng = np.random.default_rng(seed)
    half = 0.6 * np.deg2rad([12.6, 10.6])
    q = rng.uniform(-half, half, size=(n, 2))
    return inverse(mech, q)


def naive_forward(mech: Mechanism, s: np.ndarray) -> np.ndarray:
    """The closed form of :func:`~loadersim.mechanism.kinematics.forward`, one sample at a time.

    A per-sample Python loop over the Python function of the compiled kernel
    (``_kernels.forward_q.py_func``, the one scalar copy of the formulas; its two
    circle intersections run compiled): what the vectorisation buys.

    Parameters
    ----------
    mech : Mechanism
    s : ndarray, shape (n, 2) [m]

    Returns
    -------
    q : ndarray, shape (n, 2) [rad]
        (roll, pitch).
    """
    c = constants(mech)
    f = fk_constants(mech)
    fq = forward_q.py_func
    return np.array([fq(c, f, s1, s4)[:2] for s1, s4 in s.tolist()])


def _rx(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def loop_closure_residual(x: np.ndarray, mech: Mechanism, s: np.ndarray) -> np.ndarray:
    """The loop-closure equations of the mechanism, written from the joints alone.

    Unknowns x = (theta2, theta3, roll, pitch): the rocker angles about x_r at A2
    and A3 from the reference pose, and R = Rx(roll) Ry(pitch). Rocker 2 carries
    B2 and C4, rocker 3 carries B3, the platform is placed by B2 and R. The four
    residuals [m]: the coupler B3 - B2 = R (B3 - B2)_ref (its y and z components;
    x holds by the planar design), and the actuator lengths |B1 - A1| - s1,
    |C4 - A4| - s4. Nothing of the closed form (circle intersections, branch
    signs) is used.
    """
    p = mech.points
    t2, t3, roll, pitch = x
    R = _rx(roll) @ _ry(pitch)
    r2 = _rx(t2)
    B2 = p["A2"] + r2 @ (p["B2"] - p["A2"])
    C4 = p["A2"] + r2 @ (p["C4"] - p["A2"])
    B3 = p["A3"] + _rx(t3) @ (p["B3"] - p["A3"])
    coupler = B3 - B2 - R @ (p["B3"] - p["B2"])
    B1 = B2 + R @ (p["B1"] - p["B2"])
    return np.array(
        [
            coupler[1],
            coupler[2],
            np.linalg.norm(B1 - p["A1"]) - s[0],
            np.linalg.norm(C4 - p["A4"]) - s[1],
        ]
    )


def root_forward(mech: Mechanism, s: np.ndarray) -> np.ndarray:
    """Direct position problem by ``scipy.optimize.root`` (hybr), one sample at a time.

    Each solve starts at the reference pose (x = 0), as a user of a numerical
    solver without the previous sample would.

    Returns
    -------
    q : ndarray, shape (n, 2) [rad]
    """
    out = []
    for si in s:
        sol = root(loop_closure_residual, np.zeros(4), args=(mech, si), method="hybr", tol=1e-12)
        # MINPACK may stop with "no further improvement" at the rounding floor: judge
        # the solution by its residual (metres), not by the flag.
        if np.abs(sol.fun).max() > 1e-12:
            raise RuntimeError(f"scipy.optimize.root failed at s = {si}: {sol.message}")
        out.append(sol.x[2:])
    return np.array(out)


def run(quick: bool = False, smoke: bool = False) -> list[Measurement]:
    """Forward kinematics of 10^6 poses (10^5 with ``quick``) against both baselines.

    ``smoke``: as ``quick`` (the test suite's smoke test, tests/bench)."""
    quick = quick or smoke
    mech = Mechanism.reference()
    n = 100_000 if quick else 1_000_000
    n_loop = 2_000 if quick else 20_000
    n_root = 100 if quick else 1_000
    s = sample_lengths(mech, n)
    t_vec = timed(lambda: forward(mech, s).R)
    t_ang = timed(lambda: forward(mech, s))
    q_ref = forward(mech, s[:n_loop]).q
    q_loop = naive_forward(mech, s[:n_loop])
    t_loop = timed(lambda: naive_forward(mech, s[:n_loop]), repeat=1)
    q_root = root_forward(mech, s[:n_root])
    t_root = timed(lambda: root_forward(mech, s[:n_root]), repeat=1)
    err_loop = float(np.abs(q_loop - q_ref).max())
    err_root = float(np.abs(q_root - q_ref[:n_root]).max())
    rate_vec = n / t_vec
    return [
        Measurement(
            f"forward kinematics, {n:.0e} poses (roll, pitch, R)",
            rate_vec,
            "poses/s",
            baseline=f"per-sample Python loop of the same formulas ({n_loop} poses)",
            baseline_value=n_loop / t_loop,
            goal=">= 5e6 poses/s on one core",
            note=f"largest |q_loop - q| = {err_loop:.1e} rad",
        ),
        Measurement(
            f"forward kinematics, {n:.0e} poses (roll, pitch)",
            n / t_ang,
            "poses/s",
            baseline=f"scipy.optimize.root of the loop closure ({n_root} poses)",
            baseline_value=n_root / t_root,
            note=f"largest |q_root - q| = {err_root:.1e} rad",
        ),
    ]
