"""The quadratic programme of model-predictive cueing, on OSQP with a fixed sparsity pattern.

One horizon of N steps of length dt in actuator space (docs/cueing.md): the variables
are z = (U_0, X_1, U_1, X_2, ..., U_{N-1}, X_N), shape (6 N,), with X_j = (s1, s4, sd1,
sd4) [m, m/s] the state after j steps and U_j = (sdd1, sdd4) [m/s^2] the accelerations
held over step j. The model is the double integrator of each actuator, exact for a
constant acceleration over a step:

    X_{j+1} = A X_j + B U_j,  A = [[I, dt I], [0, I]],  B = [[dt^2/2 I], [dt I]].

Per step only the vectors (q, l, u) and the values of P and of the force rows of A
change (:meth:`CueingQP.update`); the pattern is built once, every entry that any pose
can make nonzero kept (an entry that is zero at one pose is stored as an explicit
zero), so OSQP factorises the same structure every step and starts from the previous
solution (its warm start).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

__all__ = ["SOLVED", "CueingQP", "Linearisation", "QPWeights", "csc_pattern"]

#: OSQP's status value of a solved problem (``osqp.SolverStatus.OSQP_SOLVED``).
SOLVED = 1

#: Variables per step: U_j (2), X_{j+1} (4).
NV = 6


@dataclass(frozen=True)
class Linearisation:
    """The platform about the current state (s0, sd0), for one horizon.

    Attributes
    ----------
    J : ndarray, shape (2, 2) [rad/m]
        Rows omega_x, omega_y of J_omega(s0) (Eq. 3.2): omega_xy ~ J sd.
    M : ndarray, shape (2, 2) [kg]
        The mass matrix M(s0): dF / d sdd (Eq. 3.7 is affine in sdd).
    K, D : ndarray, shape (2, 2) [N/m, N s/m]
        dF / ds and dF / d sd at (s0, sd0, sdd = 0) (forward differences).
    F0 : ndarray, shape (2,) [N]
        F(s0, sd0, 0) of Eq. 3.7, friction at sd0 included.
    s0, sd0 : ndarray, shape (2,) [m, m/s]
        The state it is taken about.
    q0 : ndarray, shape (2,) [rad]
        (roll, pitch) at s0 (the forward problem, Eq. 3.1).
    Gi : ndarray, shape (2, 2) [rad/m]
        G^-1 = dq/ds at s0 (q_dot = G^-1 sd): q ~ q0 + Gi (s - s0), the tilt term's model.
    """

    J: np.ndarray
    M: np.ndarray
    K: np.ndarray
    D: np.ndarray
    F0: np.ndarray
    s0: np.ndarray
    sd0: np.ndarray
    q0: np.ndarray
    Gi: np.ndarray


@dataclass(frozen=True)
class QPWeights:
    """Weights of the objective, each in (rad/s)^2 (the unit of the tracking term).

    ``power`` (a float, or one per actuator (2,)): on the power surrogate
    ((F/F_max)^2 + (sd/v_max)^2) / 2 >= |N| / (F_max v_max); ``neutral``: on
    ((s - s_neutral) / half stroke)^2; ``accel``: on (sdd / a_max)^2; ``tilt`` [1/s^2]:
    on |q - q_tilt|^2, the platform's angles against the perceived tilt (0: no term).
    """

    power: float | tuple
    neutral: float
    accel: float
    tilt: float = 0.0


def csc_pattern(mask: np.ndarray):
    """(rows, cols, matrix) of a boolean mask in CSC order, every True entry stored."""
    cols, rows = np.nonzero(mask.T)  # column-major: CSC's order
    m = sparse.csc_matrix((np.ones(rows.size), (rows, cols)), shape=mask.shape)
    m.sort_indices()
    return rows, cols, m


class CueingQP:
    """The QP of one horizon: set up once, then :meth:`update` and :meth:`solve` each step.

    Parameters
    ----------
    n : int
        Horizon N [steps].
    dt : float [s]
        Step length.
    bounds : dict
        ``s_lo``, ``s_hi``, ``v_max``, ``a_max``, ``f_max`` (2,) each, already tightened
        by the margins (docs/cueing.md), ``s_neutral`` (2,) and ``half_stroke`` (2,) [m].
    weights : QPWeights
    settings : dict
        OSQP settings (``max_iter``, tolerances, ``warm_starting``).
    """

    def __init__(self, n: int, dt: float, bounds: dict, weights: QPWeights, settings: dict):
        import osqp

        self.n, self.dt, self.b, self.w = int(n), float(dt), bounds, weights
        nz, nrow = NV * self.n, 12 * self.n + 2
        self._A = self._constant_rows(nz, nrow)
        amask = self._A != 0.0
        amask[self._force_rows()] |= self._force_mask(nz)
        self._arows, self._acols, A0 = csc_pattern(amask)
        self._P = np.zeros((nz, nz))
        self._prows, self._pcols, P0 = csc_pattern(np.triu(self._hessian_mask(nz)))
        self.l, self.u = self._constant_bounds(nrow)
        self.q = np.zeros(nz)
        self._maps()
        self.solver = osqp.OSQP()
        P0.data[:] = np.where(self._prows == self._pcols, 1.0, 0.0)
        A0.data[:] = self._A[self._arows, self._acols]
        self.solver.setup(P0, self.q, A0, self.l, self.u, verbose=False, **settings)

    # ------------------------------------------------------------------ structure
    def x_index(self, j: int) -> int:
        """Index of X_j (j >= 1) in z."""
        return NV * (j - 1) + 2

    def u_index(self, j: int) -> int:
        """Index of U_j in z."""
        return NV * j

    def _constant_rows(self, nz: int, nrow: int) -> np.ndarray:
        """A with the rows that never change: dynamics, bounds, terminal."""
        n, dt = self.n, self.dt
        A = np.zeros((nrow, nz))
        I2 = np.eye(2)
        Ad = np.block([[I2, dt * I2], [np.zeros((2, 2)), I2]])
        Bd = np.vstack([0.5 * dt * dt * I2, dt * I2])
        for j in range(n):  # dynamics: X_{j+1} - A X_j - B U_j = (A x0 for j = 0)
            r, xi, ui = 4 * j, self.x_index(j + 1), self.u_index(j)
            A[r : r + 4, xi : xi + 4] = np.eye(4)
            A[r : r + 4, ui : ui + 2] = -Bd
            if j > 0:
                xp = self.x_index(j)
                A[r : r + 4, xp : xp + 4] = -Ad
            rb = 4 * n + 4 * j  # state bounds
            A[rb : rb + 4, xi : xi + 4] = np.eye(4)
            ra = 8 * n + 2 * j  # input bounds
            A[ra : ra + 2, ui : ui + 2] = I2
        xN, rt = self.x_index(n), 12 * n  # terminal: at rest, sd_N = 0
        A[rt : rt + 2, xN + 2 : xN + 4] = I2
        return A

    def _force_rows(self) -> slice:
        return slice(10 * self.n, 12 * self.n)

    def _force_mask(self, nz: int) -> np.ndarray:
        """Where the force rows may be nonzero: F_j of (X_j, U_j), scaled by 1 / F_max."""
        mask = np.zeros((2 * self.n, nz), dtype=bool)
        for j in range(self.n):
            lo = self.u_index(j) if j == 0 else self.x_index(j)
            mask[2 * j : 2 * j + 2, lo : self.u_index(j) + 2] = True
        return mask

    def _hessian_mask(self, nz: int) -> np.ndarray:
        mask = np.zeros((nz, nz), dtype=bool)
        mask[0:2, 0:2] = True
        for j in range(1, self.n):
            mask[self.x_index(j) : self.u_index(j) + 2, self.x_index(j) : self.u_index(j) + 2] = (
                True
            )
        xN = self.x_index(self.n)
        mask[xN : xN + 4, xN : xN + 4] = True
        return mask

    def _constant_bounds(self, nrow: int):
        n, b = self.n, self.b
        lo, hi = np.zeros(nrow), np.zeros(nrow)
        xs_lo = np.concatenate([b["s_lo"], -b["v_max"]])
        xs_hi = np.concatenate([b["s_hi"], b["v_max"]])
        lo[4 * n : 8 * n], hi[4 * n : 8 * n] = np.tile(xs_lo, n), np.tile(xs_hi, n)
        lo[8 * n : 10 * n], hi[8 * n : 10 * n] = np.tile(-b["a_max"], n), np.tile(b["a_max"], n)
        return lo, hi  # the terminal rows: 0 <= sd_N <= 0

    def _maps(self) -> None:
        """Where each step's values go: P's entries from its three blocks, the force rows'
        entries of A from C (2, 6)."""
        n = self.n
        r, c = self._prows, self._pcols
        last = self.x_index(n)
        j = (r + 4) // NV
        self._pmap = np.where(
            r < 2,
            r * 2 + c,
            np.where(
                r >= last,
                40 + (r - last) * 4 + (c - last),
                4 + (r - (NV * j - 4)) * NV + c - (NV * j - 4),
            ),
        )
        fr = (self._arows >= 10 * n) & (self._arows < 12 * n)
        self._fpos = np.flatnonzero(fr)
        rr, cc = self._arows[fr] - 10 * n, self._acols[fr]
        jj = rr // 2
        first = np.array([self.u_index(0) - 4 if k == 0 else self.x_index(k) for k in jj])
        self._fmap = (rr - 2 * jj) * NV + (cc - first)
        self._Ax = self._A[self._arows, self._acols]

    # ------------------------------------------------------------------ each step
    def update(self, lin: Linearisation, x0: np.ndarray, ref: np.ndarray, tilt=None) -> None:
        """Set the problem of one step: the linearisation, the state x0 (4,), the
        reference omega_xy at X_1 ... X_N, shape (N, 2) [rad/s], and the tilt target
        (roll, pitch) there, (N, 2) [rad] (used if the tilt weight is > 0)."""
        n, b = self.n, self.b
        sf = 1.0 / b["f_max"]
        # Force rows: F_j / F_max = S_F (K s_j + D sd_j + M U_j + f), f = F0 - K s0 - D sd0.
        C = sf[:, None] * np.hstack([lin.K, lin.D, lin.M])  # (2, 6) on (X_j, U_j)
        fs = sf * (lin.F0 - lin.K @ lin.s0 - lin.D @ lin.sd0)
        F0s = sf * lin.F0  # stage 0: X_0 = x0 is known, F_0 = F0 + M U_0
        lo, hi = self.l, self.u
        rows = slice(10 * n + 2, 12 * n)
        lo[10 * n : 10 * n + 2], hi[10 * n : 10 * n + 2] = -1.0 - F0s, 1.0 - F0s
        lo[rows], hi[rows] = np.tile(-1.0 - fs, n - 1), np.tile(1.0 - fs, n - 1)
        lo[0:2] = hi[0:2] = x0[:2] + self.dt * x0[2:]
        lo[2:4] = hi[2:4] = x0[2:]
        self._Ax[self._fpos] = C.ravel()[self._fmap]
        Px = self._objective(lin, C, fs, F0s, ref, tilt)
        self.solver.update(q=self.q, l=lo, u=hi, Px=Px, Ax=self._Ax)

    def _objective(self, lin, C, fs, F0s, ref, tilt=None) -> np.ndarray:
        """The values of P's pattern, and q, of the objective (docs/cueing.md)."""
        n, b, w = self.n, self.b, self.w
        wp = np.broadcast_to(np.asarray(w.power, dtype=float), (2,))  # per actuator
        Hw = C.T @ (wp[:, None] * C)  # Hessian of power ((F/F_max)^2) / 2 on (X_j, U_j)
        Hw[4:, 4:] += np.diag(2.0 * w.accel / b["a_max"] ** 2)
        Hx = np.zeros((4, 4))
        Hx[:2, :2] = np.diag(2.0 * w.neutral / b["half_stroke"] ** 2)
        Hx[2:, 2:] = 2.0 * lin.J.T @ lin.J + np.diag(wp / b["v_max"] ** 2)
        wt = float(w.tilt)
        if wt > 0.0:  # w_t |q0 + Gi (s - s0) - q_tilt|^2: a full 2x2 on s (in the pattern)
            Hx[:2, :2] += 2.0 * wt * lin.Gi.T @ lin.Gi
        B6 = Hw.copy()
        B6[:4, :4] += Hx
        vals = np.concatenate([Hw[4:, 4:].ravel(), B6.ravel(), Hx.ravel()])
        gw = C.T @ (wp * fs)  # gradient of the force term on (X_j, U_j)
        q = self.q.reshape(n, NV)  # rows (U_j, X_{j+1})
        q[0, 0:2] = C[:, 4:].T @ (wp * F0s)
        q[1:, 0:2] = gw[4:]
        q[:, 2:4] = -2.0 * w.neutral / b["half_stroke"] ** 2 * b["s_neutral"]
        q[:, 4:6] = -2.0 * ref @ lin.J
        q[:-1, 2:6] += gw[:4]
        if wt > 0.0:
            c = lin.q0 - lin.Gi @ lin.s0 - np.asarray(tilt, dtype=float)  # (N, 2)
            q[:, 2:4] += 2.0 * wt * c @ lin.Gi
        return vals[self._pmap]

    def solve(self):
        """OSQP's result of the problem set by :meth:`update` (status 1: solved)."""
        return self.solver.solve(raise_error=False)
