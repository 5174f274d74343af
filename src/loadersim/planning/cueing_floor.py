"""The best fidelity any plan within the actuators' limits can have on a log.

A planner within the limits cannot reproduce a log's angular rates better than the
solution of one quadratic programme over the whole record: with the whole future known
(no horizon), and the forces left free (a relaxation: every plan that keeps the force
limits also keeps these constraints), choose the actuators' speeds sd_k and lengths s_k
at every sample k to

    minimise   sum_k |J_k sd_k - w_k|^2 + w_p sum_k sum_i (sd_ki / v_max_i)^2 / 2

subject to s_{k+1} = s_k + h (sd_k + sd_{k+1}) / 2 (the sample's integral for a constant
acceleration between samples, which a plan's s, sd and sdd satisfy), |sd_ki| <= v_max_i,
|sd_{k+1,i} - sd_ki| <= a_max_i h and s_lo_i <= s_ki <= s_hi_i, where w_k is the log's
(omega_x, omega_y) and J_k the rows x, y of J_omega (Eq. 3.2) at s_k. J depends on the
solution, so the programme is solved again with J taken along the previous solution,
until the RMS error changes by less than 0.1 % (sequential convex programming; from J at
the reference pose; the platform's rates are then recomputed exactly with J at the
solution). The error it reaches is the floor of every planner's: the low-pass planner's
(scaled or clipped into the limits) and the MPC's (docs/cueing.md, "The floor"). With J
depending on s the programme is not convex: the iteration finds a local optimum (from
five different starting poses the same one, docs/cueing.md).

``power_weight`` (the speed half of the MPC's power surrogate) trades the floor against
the speed the actuators need. OSQP solves it (sparse; 4 n variables for n samples).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from .._core._records import AsDictMixin
from ..errors import InputError
from .mpc import FD_STEP, MARGIN  # the MPC's force differences and margin

__all__ = ["FidelityFloor", "fidelity_floor"]

#: Relative change of the RMS error at which the re-linearisation stops.
CONVERGED = 1e-3
#: OSQP's tolerances: the rows are O(1) (speeds in m/s, lengths in m, rates in rad/s)
#: and 1e-6 puts the solution's error well below the 0.1 % the iteration resolves.
EPS = 1e-6
#: The force rows' share of the force limit: the linearisation's error between
#: programmes (the MPC's, 1 - MARGIN: 0.98).
FORCE_MARGIN = 1.0 - MARGIN


@dataclass(frozen=True)
class FidelityFloor(AsDictMixin):
    """The best plan within the limits (forces free) of one log.

    Attributes
    ----------
    s, sd : ndarray, shape (n, 2) [m, m/s]
        Its lengths and speeds.
    omega : ndarray, shape (n, 2) [rad/s]
        Its platform's (omega_x, omega_y), J_omega(s) sd exactly.
    rms_error : ndarray, shape (2,) [rad/s]
        RMS of omega - the log's rates, per axis.
    rms_error_combined : float [rad/s]
        The root of the mean of the two axes' squares (the cueing study's measure).
    iterations : int
        Programmes solved (re-linearisations).
    status : str
        OSQP's status of the last solve.
    """

    s: np.ndarray
    sd: np.ndarray
    omega: np.ndarray
    rms_error: np.ndarray
    rms_error_combined: float
    iterations: int
    status: str


def _tracking(J: np.ndarray, w: np.ndarray, vmax: np.ndarray, power_weight: float):
    """P (the speed block) and q of the objective, for J (n, 2, 2) and the rates w (n, 2)."""
    n = len(w)
    JtJ = np.einsum("kji,kjl->kil", J, J) + np.diag(power_weight / (2.0 * vmax**2))
    base = 2 * np.arange(n)[:, None, None]
    rows = base + np.array([[0, 0], [1, 1]])
    cols = base + np.array([[0, 1], [0, 1]])
    P = sparse.csc_matrix((2.0 * JtJ.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * n,) * 2)
    q = -2.0 * np.einsum("kji,kj->ki", J, w).ravel()
    return P, q


def _force_rows(mech, s, sd, h: float):
    """G (2 (n-1), 4 n) and c (2 (n-1),): the forces of Eq. 3.7 at samples 0 ... n-2,
    F ~ G x + c, to first order about (s, sd) and sdd = diff(sd) / h."""
    from ..mechanism.dynamics import actuator_space_dynamics, inverse_dynamics

    n = len(s)
    sb, vb = s[:-1], sd[:-1]
    ab = np.diff(sd, axis=0) / h
    e = FD_STEP * np.eye(2)
    F0 = inverse_dynamics(mech, sb, vb, ab)
    K = np.stack([(inverse_dynamics(mech, sb + e[j], vb, ab) - F0) / FD_STEP for j in (0, 1)], -1)
    D = np.stack([(inverse_dynamics(mech, sb, vb + e[j], ab) - F0) / FD_STEP for j in (0, 1)], -1)
    M = actuator_space_dynamics(mech, sb, vb).M
    c = F0 - np.einsum("kij,kj->ki", K, sb) - np.einsum("kij,kj->ki", D, vb)
    c -= np.einsum("kij,kj->ki", M, ab)
    k = np.arange(n - 1)[:, None, None]
    i = np.arange(2)[None, :, None]
    j = np.arange(2)[None, None, :]
    rows = np.broadcast_to(2 * k + i, (n - 1, 2, 2))
    blocks = ((2 * k + j, K), (2 * n + 2 * k + j, D - M / h), (2 * n + 2 * (k + 1) + j, M / h))
    G = sparse.csc_matrix(
        (
            np.concatenate([b.ravel() for _, b in blocks]),
            (
                np.concatenate([rows.ravel()] * 3),
                np.concatenate([np.broadcast_to(col, (n - 1, 2, 2)).ravel() for col, _ in blocks]),
            ),
        ),
        shape=(2 * (n - 1), 4 * n),
    )
    return G, c.ravel()


def _constraints(n: int, h: float, mech):
    """A, l, u of the integral, the accelerations and the boxes, for x = (s, sd)."""
    m = 2 * n
    diff = sparse.diags([-np.ones(m - 2), np.ones(m - 2)], [0, 2], shape=(m - 2, m))
    mean = sparse.diags([np.ones(m - 2), np.ones(m - 2)], [0, 2], shape=(m - 2, m))
    A = sparse.vstack(
        [
            sparse.hstack([diff, -0.5 * h * mean]),
            sparse.hstack([sparse.csc_matrix((m - 2, m)), diff]),
            sparse.identity(2 * m),
        ],
        format="csc",
    )
    stroke = np.asarray(mech.stroke, dtype=float)
    vmax = np.broadcast_to(np.asarray(mech.speed_max, dtype=float), (2,))
    dv = np.tile(np.broadcast_to(np.asarray(mech.accel_max, dtype=float), (2,)) * h, n - 1)
    lo = np.concatenate([np.zeros(m - 2), -dv, np.tile(stroke[:, 0], n), -np.tile(vmax, n)])
    hi = np.concatenate([np.zeros(m - 2), dv, np.tile(stroke[:, 1], n), np.tile(vmax, n)])
    return A, lo, hi


def _programme(mech, w, h, s, sd, power_weight: float, forces: bool):
    """P, q, A, l, u of one programme, linearised about (s, sd)."""
    from ..mechanism.differential import jacobian_omega

    n = len(w)
    vmax = np.broadcast_to(np.asarray(mech.speed_max, dtype=float), (2,))
    P, q = _tracking(jacobian_omega(mech, s)[:, :2], w, vmax, power_weight)
    P = sparse.block_diag([sparse.csc_matrix(P.shape), P], format="csc")
    q = np.concatenate([np.zeros(q.size), q])
    A, lo, hi = _constraints(n, h, mech)
    if forces:
        G, c = _force_rows(mech, s, sd, h)
        fmax = np.tile(np.broadcast_to(np.asarray(mech.force_max, dtype=float), (2,)), n - 1)
        W = sparse.diags(power_weight / fmax**2)
        P = (P + G.T @ W @ G).tocsc()
        q = q + G.T @ (W @ c)
        unit = sparse.diags(1.0 / fmax)  # the force rows in units of the limit: O(1)
        A = sparse.vstack([A, unit @ G], format="csc")
        lo = np.concatenate([lo, -FORCE_MARGIN - c / fmax])
        hi = np.concatenate([hi, FORCE_MARGIN - c / fmax])
    return P, q, A, lo, hi


def fidelity_floor(
    mech,
    log,
    *,
    power_weight: float = 0.0,
    forces: bool = False,
    max_iterations: int = 8,
    start=None,
) -> FidelityFloor:
    """The best fidelity to ``log``'s rates of any plan within ``mech``'s limits.

    Parameters
    ----------
    mech : Mechanism
    log : CabLog
        ``t`` (n,) [s] uniform, ``omega`` (n, 2 or 3) [rad/s]; n >= 3.
    power_weight : float
        w_p >= 0 [(rad/s)^2] on the normalised squared speeds and forces (module
        docstring).
    forces : bool
        Keep the force limits (linearised, re-linearised each programme); False: the
        forces free, a relaxation whose error is a floor of every plan's.
    max_iterations : int
        Most programmes solved.
    start : array-like, shape (2,) or (n, 2) [m], optional
        The lengths J is first taken at; default the reference pose's.

    Returns
    -------
    FidelityFloor
    """
    import osqp

    from ..mechanism.differential import jacobian_omega

    w = np.asarray(log.omega, dtype=float)[:, :2]
    t = np.asarray(log.t, dtype=float)
    if len(w) < 3:
        raise InputError(f"the floor needs a log of 3 samples or more, got {len(w)}")
    if not (np.isfinite(power_weight) and power_weight >= 0):
        raise InputError(f"power_weight {power_weight!r}: give a finite number >= 0")
    h = float(t[1] - t[0])
    stroke = np.asarray(mech.stroke, dtype=float)
    first = mech.s_reference if start is None else np.asarray(start, dtype=float)
    if first.shape not in ((2,), (len(w), 2)) or not np.isfinite(first).all():
        raise InputError(f"start: give finite lengths of shape (2,) or ({len(w)}, 2) [m]")
    s = np.broadcast_to(first, (len(w), 2)).copy()
    sd = np.zeros_like(s)
    last, status, done = np.inf, "", 0
    while done < max_iterations:
        done += 1
        solver = osqp.OSQP()
        solver.setup(
            *_programme(mech, w, h, s, sd, power_weight, forces),
            verbose=False, eps_abs=EPS, eps_rel=EPS, max_iter=100_000, polishing=True,
        )  # fmt: skip
        res = solver.solve(raise_error=False)
        status = str(res.info.status)
        x = np.asarray(res.x).reshape(2, len(w), 2)
        s, sd = np.clip(x[0], *stroke.T), x[1]
        omega = np.einsum("kij,kj->ki", jacobian_omega(mech, s)[:, :2], sd)
        err = np.sqrt(np.mean((omega - w) ** 2, axis=0))
        comb = float(np.sqrt(np.mean(err**2)))
        if abs(last - comb) <= CONVERGED * comb:
            break
        last = comb
    return FidelityFloor(s, sd, omega, err, comb, done, status)
