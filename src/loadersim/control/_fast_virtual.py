"""Compiled step of the virtual platform (:class:`loadersim.control.virtual.VirtualPlatform`).

One control period of :func:`loadersim.control._fast_servo.run_loop`, for a setpoint
that arrives one at a time: :func:`virtual_step` writes the setpoint into a two-row
plan (so that the loop's interpolation returns it as it is) and calls
:func:`~loadersim.control._fast_servo.control_period`, the same function the whole
run calls at each of its periods. It allocates nothing: the state, the plan rows,
the noise block and the record are arrays of the caller's.
"""

from __future__ import annotations

import math

from ..mechanism._design_vector import jit
from ._fast_servo import control_period

__all__ = ["N_REC", "N_STATE", "REC_F", "REC_Q", "REC_S", "REC_SAT", "REC_SD", "virtual_step"]

#: The state vector: y (0:6; phi, theta, phi_dot, theta_dot, F_act1, F_act4), the
#: integrals z (6:8), the next row of the noise block (8), failed (9), steps done (10).
N_STATE = 11
S_NOISE, S_FAILED, S_STEPS = 8, 9, 10
#: Columns of the record (one row): q, qd, s, sd, reference (4), F_cmd, F, F_stop, saturated.
REC_Q, REC_QD, REC_S, REC_SD, REC_REF = 0, 2, 4, 6, 8
REC_FCMD, REC_F, REC_STOP, REC_SAT = 12, 14, 16, 18
N_REC = 20


@jit
def virtual_step(c, pp, g, period, nsub, res, rows, st, noise, s, sd, F, rec):
    """One control period 1 / fs under the setpoint (s, sd, F) (2,) each [m, m/s, N].

    Parameters (float64 arrays unless said)
    ----------
    c, pp, g, res : as :func:`~loadersim.control._fast_servo.run_loop`'s.
    period : float [s]; nsub : int, RK4 steps per period.
    rows : (2, 6) scratch: the setpoint as a constant plan.
    st : (N_STATE,) the state, advanced in place.
    noise : (m, 4) the block of sensor noise; row st[S_NOISE] is this step's.
    rec : (1, N_REC) the record of this step's control instant, written.

    Returns
    -------
    status : int, 0 ok; 1 the plant has left the assembly region (the record is NaN);
        3 ok and the noise block is used up (refill it, set st[S_NOISE] = 0);
        -1 a setpoint that is not three arrays of 2 (nothing done).
    """
    if s.size != 2 or sd.size != 2 or F.size != 2:
        return -1
    if st[S_FAILED] != 0.0:
        rec[0, :] = math.nan
        return 1
    for i in range(2):
        rows[i, 0] = s[0]
        rows[i, 1] = s[1]
        rows[i, 2] = sd[0]
        rows[i, 3] = sd[1]
        rows[i, 4] = F[0]
        rows[i, 5] = F[1]
    outs = (
        rec[:, REC_Q : REC_Q + 2], rec[:, REC_QD : REC_QD + 2], rec[:, REC_S : REC_S + 2],
        rec[:, REC_SD : REC_SD + 2], rec[:, REC_REF : REC_REF + 4],
        rec[:, REC_FCMD : REC_FCMD + 2], rec[:, REC_F : REC_F + 2],
        rec[:, REC_STOP : REC_STOP + 2], rec[:, REC_SAT : REC_SAT + 2],
    )  # fmt: skip
    j = int(st[S_NOISE])
    # t = t0 = 0: the two equal rows are read as they are (the sampled law reads t only
    # there; continuous control, which would read it in the sub-steps, is not stepped).
    status = control_period(
        c, pp, g, rows, 0.0, 1.0, 0.0, period, nsub, noise[j], res, st[0:6], st[6:8], outs, 0,
        False,
    )  # fmt: skip
    st[S_STEPS] += 1.0
    if status == 1:
        st[S_FAILED] = 1.0
        rec[0, :] = math.nan
        return 1
    if status == 2:  # this step's record holds; the next finds the plant gone
        st[S_FAILED] = 1.0
    st[S_NOISE] = j + 1
    if j + 1 >= noise.shape[0]:
        return 3
    return 0
