"""The safety envelope: what every command passes through just before it leaves.

Per actuator, each cycle of period h, from the last command (x, v) and a wish (x*, v*,
a*) (the planner's sample, a ramp's, or "stop"), the command (x', u, a) that

* never leaves the stroke [lo, hi], the speed limit |u| <= v_max or the acceleration
  limit |a| <= a_max of the design;
* can always still stop before an end of stroke: x' + u^2 / (2 a_max) <= hi for u >= 0
  (and the mirror at lo), so that braking at a_max, which keeps that condition true from
  one cycle to the next (``docs/live.md``, "The envelope"), never runs into an end;
* is consistent from cycle to cycle: x' = x + h (v + u) / 2 and a = (u - v) / h, so
  |x' - x| <= v_max h and |u - v| <= a_max h: the commanded sequence itself, not only
  each value, stays within the limits.

The wish passes unchanged when it already satisfies all of that and follows on from
the last command (``pass-through``: the live plan equals the offline causal plan while
it is inside the limits); otherwise the envelope moves toward it as fast as the limits
allow (a velocity law of square-root form, which can always stop in time) and says so
(``limited``). A wish that is not finite is a stop: brake at a_max to standstill.
"""

from __future__ import annotations

import math

from ..mechanism._design_vector import jit

__all__ = ["envelope", "stop_distance_ok"]

#: Relative slack of the pass-through tests (rounding of sums of metre-sized numbers).
SLACK = 1e-9
#: Largest mismatch [in units of v_max h] between a wish and the trapezoidal step from
#: the last command for it to pass unchanged: 1e-3 (1 um at 1 kHz and 1 m/s). Larger
#: jumps (a planner restart, a ramp's start) are followed within the limits instead.
STEP_TOL = 1e-3
#: Bandwidth of the follower toward a wish it cannot pass [1/s]: the position error
#: decays at this rate where the acceleration limit does not bind (5 Hz).
FOLLOW_RATE = 2.0 * math.pi * 5.0


@jit
def stop_distance_ok(x, u, lo, hi, amax):
    """Whether an actuator at x moving at u can stop at amax before the ends of [lo, hi]."""
    if u >= 0.0:
        return x + u * u / (2.0 * amax) <= hi * (1.0 + SLACK) + SLACK
    return x - u * u / (2.0 * amax) >= lo * (1.0 - SLACK) - SLACK


@jit
def _u_bounds(x, v, lo, hi, vmax, amax, h):
    """The velocities u of this cycle that keep every limit: (u_lo, u_hi)."""
    xm = x + 0.5 * h * v  # x' = xm + h u / 2
    if xm <= hi:
        u_hi = 0.5 * (-amax * h + math.sqrt(amax * amax * h * h + 8.0 * amax * (hi - xm)))
    else:
        u_hi = 2.0 * (hi - xm) / h
    if xm >= lo:
        u_lo = 0.5 * (amax * h - math.sqrt(amax * amax * h * h + 8.0 * amax * (xm - lo)))
    else:
        u_lo = 2.0 * (lo - xm) / h
    u_hi = min(u_hi, vmax, v + amax * h)
    u_lo = max(u_lo, -vmax, v - amax * h)
    return u_lo, u_hi


@jit
def envelope(x, v, xt, vt, at, lo, hi, vmax, amax, h, may_pass):
    """One actuator, one cycle: the command (x', u, a, limited, infeasible).

    Parameters
    ----------
    x, v : float [m, m/s]
        The last command.
    xt, vt, at : float [m, m/s, m/s^2]
        The wish; any of them not finite: stop.
    lo, hi, vmax, amax : float
        Stroke [m], speed [m/s] and acceleration [m/s^2] limits.
    h : float [s]
        The period.
    may_pass : bool
        Whether the wish may pass unchanged (False: always follow, e.g. a stop).

    Returns
    -------
    x1, u, a : float
        The command [m, m/s, m/s^2].
    limited : bool
        The wish did not pass unchanged.
    infeasible : bool
        No velocity kept every limit (rounding, or a state the envelope did not make):
        braked at a_max toward the inside instead.
    """
    finite = math.isfinite(xt) and math.isfinite(vt) and math.isfinite(at)
    if may_pass and finite:
        step = xt - x - 0.5 * h * (v + vt)
        if (
            lo <= xt <= hi
            and abs(vt) <= vmax
            and abs(at) <= amax
            and abs(vt - v) <= amax * h * (1.0 + SLACK)
            and abs(step) <= STEP_TOL * vmax * h
            and stop_distance_ok(xt, vt, lo, hi, amax)
        ):
            return xt, vt, at, False, False
    if finite:
        e = xt - x - h * v  # where the wish is, seen from the command coasting on
        ae = abs(e)
        pull = min(FOLLOW_RATE * ae, math.sqrt(amax * ae))
        u_wish = vt + (pull if e > 0.0 else -pull)
    else:
        u_wish = 0.0
    u_lo, u_hi = _u_bounds(x, v, lo, hi, vmax, amax, h)
    if u_lo > u_hi:  # brake as hard as allowed toward the side that is still open
        u = v - amax * h if u_hi < v else v + amax * h
        u = max(-vmax, min(vmax, u))
        # On the stopping curve itself the bounds cross by rounding (1e-15 m/s): not a fault.
        infeasible = u_lo - u_hi > SLACK * vmax
    else:
        infeasible = False
        u = max(u_lo, min(u_hi, u_wish))
    a = (u - v) / h
    a = max(-amax, min(amax, a))
    x1 = x + 0.5 * h * (v + u)
    x1 = max(lo, min(hi, x1))
    return x1, u, a, True, infeasible
