"""The fidelity floor (planning/cueing_floor.py): no plan within the limits does better.

The floor is a relaxation (the forces free, the whole future known): every plan that
keeps the strokes, speeds and accelerations is a feasible point of its programme, so its
RMS rate error cannot be below the floor's (up to the solver's tolerance and the
re-linearisation of J, both well under the margins below).
"""

from __future__ import annotations

import numpy as np
import pytest

from loadersim.errors import InputError
from loadersim.mechanism.differential import jacobian_omega
from loadersim.motion.logs import CabLog
from loadersim.motion.spec_file import load_spec
from loadersim.motion.spec_motion import synthesize
from loadersim.planning.cueing_floor import fidelity_floor
from loadersim.planning.metrics import fidelity
from loadersim.planning.planner import plan


@pytest.fixture(scope="module")
def spec_log():
    """The first 4 s of 10 s of the paper's specification motion (seed 5, its shortest
    record): beyond the actuators' speeds."""
    log = synthesize(load_spec("paper"), fs=200.0, seed=5, duration=10.0).log
    n = 800
    return CabLog(t=log.t[:n], omega=np.asarray(log.omega)[:n], acc=None, source=log.source)


def _combined(p) -> float:
    e = np.asarray(fidelity(p.omega_raw, p.omega[:, :2], p.fs)["rms_error"])
    return float(np.sqrt(np.mean(e**2)))


def test_the_floor_keeps_the_limits(mech, spec_log):
    fl = fidelity_floor(mech, spec_log)
    h = spec_log.t[1] - spec_log.t[0]
    # OSQP's tolerance 1e-6 on O(1) rows: the limits hold to 1e-5 of their size.
    st = np.asarray(mech.stroke)
    assert np.all(fl.s >= st[:, 0]) and np.all(fl.s <= st[:, 1])  # clipped into them
    assert np.all(np.abs(fl.sd) <= mech.speed_max * (1 + 1e-5))
    assert np.all(np.abs(np.diff(fl.sd, axis=0)) <= mech.accel_max * h * (1 + 1e-5) + 1e-6)
    np.testing.assert_allclose(np.diff(fl.s, axis=0), 0.5 * h * (fl.sd[1:] + fl.sd[:-1]),
                               atol=1e-5)  # fmt: skip
    # omega is J_omega(s) sd exactly (Eq. 3.2), recomputed here.
    om = np.einsum("kij,kj->ki", jacobian_omega(mech, fl.s)[:, :2], fl.sd)
    np.testing.assert_allclose(fl.omega, om, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_no_plan_within_the_limits_is_below_the_floor(mech, spec_log):
    """The low-pass plan scaled into the limits and the MPC plan (coarse, 20 ms x 15)
    both have more error than the floor; the floor itself is far from zero (the demand
    is beyond the actuators)."""
    floor = fidelity_floor(mech, spec_log).rms_error_combined
    scaled = plan(mech, spec_log, 7.0, on_limit="scale")
    assert not scaled.violations
    mpc = plan(mech, spec_log, None, cueing="mpc", mpc_dt=0.02, mpc_horizon=15)
    assert floor < _combined(scaled)
    assert floor < _combined(mpc)
    rms_demand = float(np.sqrt(np.mean(np.asarray(spec_log.omega)[:, :2] ** 2)))
    assert floor > 0.2 * rms_demand


def test_a_motion_within_reach_has_no_floor(mech):
    """A slow sine the platform can follow (0.2 rad/s at 0.5 Hz about x, within every
    limit): the floor's error is the solver's tolerance, not the motion's."""
    t = np.arange(0.0, 4.0, 0.005)
    om = np.zeros((t.size, 3))
    om[:, 0] = 0.2 * np.sin(2 * np.pi * 0.5 * t)
    fl = fidelity_floor(mech, CabLog(t=t, omega=om, acc=None, source="sine"))
    # OSQP's tolerance, 1e-6 on rows of O(1) rad/s, polished (5.6e-8 seen), against the
    # sine's 0.14 rad/s RMS.
    assert fl.rms_error_combined < 1e-6


def test_a_power_weight_trades_error_for_speed(mech, spec_log):
    a = fidelity_floor(mech, spec_log, power_weight=0.0)
    b = fidelity_floor(mech, spec_log, power_weight=3.0)
    assert b.rms_error_combined > a.rms_error_combined
    assert np.sqrt(np.mean(b.sd**2)) < np.sqrt(np.mean(a.sd**2))


def test_bad_arguments_are_refused(mech, spec_log):
    with pytest.raises(InputError, match="power_weight -1"):
        fidelity_floor(mech, spec_log, power_weight=-1.0)
    short = CabLog(t=np.array([0.0, 0.005]), omega=np.zeros((2, 3)), acc=None, source="x")
    with pytest.raises(InputError, match="3 samples or more"):
        fidelity_floor(mech, short)


def test_with_the_forces_the_floor_keeps_them_too(mech, spec_log):
    """forces=True: the force limits, linearised and re-linearised, hold exactly (Eq. 3.7
    recomputed by inverse_dynamics) on the first second, which the relaxation's plan
    breaks (up to 45 kN against 25 kN); the error is higher than the relaxation's."""
    from loadersim.mechanism.dynamics import inverse_dynamics

    short = CabLog(t=spec_log.t[:200], omega=np.asarray(spec_log.omega)[:200], acc=None,
                   source=spec_log.source)  # fmt: skip
    h = short.t[1] - short.t[0]
    free, kept = fidelity_floor(mech, short), fidelity_floor(mech, short, forces=True)

    def peak(fl):
        F = inverse_dynamics(mech, fl.s[:-1], fl.sd[:-1], np.diff(fl.sd, axis=0) / h)
        return np.abs(F).max(axis=0)

    assert np.any(peak(free) > mech.force_max)
    assert np.all(peak(kept) <= mech.force_max)
    assert kept.rms_error_combined > free.rms_error_combined


def test_the_floor_does_not_depend_on_where_it_starts(mech, spec_log):
    """J depends on s, so the programme is not convex; from the reference pose and from
    two corners of the stroke box (2 cm inside) the iteration reaches the same floor.
    Tolerance 1e-3 relative: the iteration stops at a 0.1 % change."""
    st = np.asarray(mech.stroke)
    floors = [
        fidelity_floor(mech, spec_log, start=s0).rms_error_combined
        for s0 in (None, st[:, 0] + 0.02, np.array([st[0, 0] + 0.02, st[1, 1] - 0.02]))
    ]
    np.testing.assert_allclose(floors, floors[0], rtol=1e-3)
    with pytest.raises(InputError, match=r"start: give finite lengths of shape \(2,\)"):
        fidelity_floor(mech, spec_log, start=[0.5])
