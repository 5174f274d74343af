"""Compiled against reference, end to end: ``method="compiled"`` and ``"reference"``.

The same seeded ride is planned both ways (on_limit report, scale and clip; zero-phase
and causal filtering) and simulated both ways (with and without feed-forward), for
four designs: the reference design, it with actuator friction, with link masses
(conftest.TEST_LINKS: rockers, cylinders and pistons), and with both; every output
array is compared. Friction and link masses are the design's (``Mechanism.friction``,
``Mechanism.links``): the compiled planner and servo take them from the design vector
(:mod:`loadersim.mechanism._design_vector`), their references from
:func:`loadersim.mechanism.dynamics.inverse_dynamics` and ``forward_dynamics``.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from conftest import with_links
from loadersim import Mechanism, generate
from loadersim.control.controller import Controller, Trajectory
from loadersim.control.servo import simulate
from loadersim.errors import InputError
from loadersim.motion.cablog import CabLog
from loadersim.planning.blockplan import plan_to_directory
from loadersim.planning.planner import Plan, plan, plan_from_rates
from loadersim.planning.sweep import sweep

#: Every array field of a Plan (t, the raw and filtered demand, the motion, forces, powers).
PLAN_ARRAYS = tuple(f.name for f in fields(Plan) if f.type == "np.ndarray")
SIM_ARRAYS = ("t", "s", "sd", "s_des", "sd_des", "q", "qd", "F_cmd", "F", "F_stop")
#: Plan arrays: the kernels and NumPy evaluate the same formulas in another order, so they
#: differ by rounding (measured <= 6e-15 of each array's peak without the limiter, 4e-13
#: with it, where s_ddot is a second difference of the limited lengths); 1e-11 of the
#: peak leaves a 25x margin and is still 1e6 below any physical tolerance.
PLAN_RTOL_OF_PEAK = 1e-11
#: Servo: the two loops integrate the same ODE in other coordinates (q against s), so
#: they differ by the difference of their discretisation errors: tests/control/test_servo.py
#: measured 7.5e-9 m over 10 s; here (2 s, 100 Hz, one RK4 step) <= 6.5e-9 m, with or
#: without link masses. 1e-7 m is 1/10 of a 1 um encoder count. (A compiled plant and
#: feed-forward that left the links out would be 3.8e-6 m off with feed-forward, 3.1e-4
#: m without, in the 1 s run below.)
SERVO_ATOL_S_M = 1e-7
#: Servo rates, angles and forces, relative to each array's peak. Measured <= 2.8e-8
#: without friction, <= 1.5e-6 with it (link masses change neither): the Coulomb term's
#: steep change through s_dot = 0 makes the ODE stiffer there, and the two
#: coordinates' RK4 errors differ more. Tolerances 1e-7 and 1e-5: 3.5x and 6.5x margin.
SERVO_RTOL_OF_PEAK = {False: 1e-7, True: 1e-5}
#: Simulated time [s]: the reference loop's NumPy dynamics cost 1.8x as much with the
#: six link masses (2.1 ms against 1.15 ms a forward_dynamics call), so the designs
#: with links run 1 s (the first half period of the roll) to keep this file's time.
SERVO_DURATION_S = {False: 2.0, True: 1.0}


def _with_friction(mech) -> Mechanism:
    d = mech.to_dict()
    for i, (c, fc) in {"1": (3000.0, 400.0), "4": (2000.0, 250.0)}.items():
        d["actuator"][i]["friction_viscous_N_s_m"] = c
        d["actuator"][i]["friction_coulomb_N"] = fc
    return Mechanism.from_dict(d)


@pytest.fixture(
    scope="module",
    params=[(False, False), (True, False), (False, True), (True, True)],
    ids=["reference", "friction", "links", "friction+links"],
)
def design(request, mech):
    friction, links = request.param
    out = _with_friction(mech) if friction else mech
    return with_links(out) if links else out


@pytest.fixture(scope="module")
def ride():
    return generate(duration=8.0, fs=500.0, seed=11)


def _close(a, b, rtol_of_peak, what):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    peak = max(float(np.nanmax(np.abs(b))), 1e-300)
    np.testing.assert_allclose(a, b, rtol=0, atol=rtol_of_peak * peak, err_msg=what)


@pytest.mark.slow
@pytest.mark.parametrize("zero_phase", [True, False], ids=["zero-phase", "causal"])
@pytest.mark.parametrize("on_limit", ["report", "scale", "clip"])
def test_plan_compiled_equals_reference(design, ride, on_limit, zero_phase):
    # report: the ride as it is (within the workspace); scale and clip: three times it,
    # so that the scale factor (about 0.6) and the limiter (about 300 samples) work.
    gain = 1.0 if on_limit == "report" else 3.0
    log = CabLog(t=ride.t, omega=gain * ride.omega, acc=ride.acc)
    kw = {"on_limit": on_limit, "zero_phase": zero_phase}
    a = plan(design, log, 7.0, **kw)
    b = plan(design, log, 7.0, method="reference", **kw)
    assert a.scale == b.scale  # the same bisection steps
    if on_limit != "report":
        assert a.scale < 1.0 if on_limit == "scale" else a.clipped.any()
    np.testing.assert_array_equal(a.t, b.t)
    assert len(PLAN_ARRAYS) == 14  # the fields above: none missed
    for name in PLAN_ARRAYS:
        _close(getattr(a, name), getattr(b, name), PLAN_RTOL_OF_PEAK, name)
    if on_limit == "clip":
        np.testing.assert_array_equal(a.clipped, b.clipped)
    assert [(v.kind, v.actuator, v.t_start, v.t_end) for v in a.violations] == [
        (v.kind, v.actuator, v.t_start, v.t_end) for v in b.violations
    ]


def _sine(mech, duration=2.0, fs=100.0):
    t = np.arange(round(duration * fs) + 1) / fs
    a, w = np.array([0.05, 0.04]), 2 * np.pi * np.array([0.5, 0.65])
    ph = np.outer(t, w)
    q, qd, qdd = a * np.sin(ph), a * w * np.cos(ph), -a * w**2 * np.sin(ph)
    return Trajectory.from_angles(mech, t, q, qd, qdd)


@pytest.mark.slow
@pytest.mark.parametrize("feedforward", [True, False], ids=["feed-forward", "PD"])
def test_simulate_compiled_equals_reference(design, feedforward):
    # 2 s (1 s) at 100 Hz, one RK4 step per period: the reference loop costs ~1.5 ms a
    # stage (~2.5 ms with links).
    traj = _sine(design, duration=SERVO_DURATION_S[design.links is not None])
    ctl = Controller.from_bandwidth(design, 3.0, 0.7, fs=100.0).copy(feedforward=feedforward)
    a = simulate(design, traj, ctl, substeps=1)
    b = simulate(design, traj, ctl, substeps=1, method="reference")
    np.testing.assert_allclose(a.s, b.s, rtol=0, atol=SERVO_ATOL_S_M)
    for name in SIM_ARRAYS:
        _close(
            getattr(a, name),
            getattr(b, name),
            SERVO_RTOL_OF_PEAK[design.friction is not None],
            name,
        )
    np.testing.assert_array_equal(a.saturated, b.saturated)


@pytest.mark.parametrize("links", [False, True], ids=["massless", "links"])
def test_sweep_and_block_plan_take_the_method(mech, ride, tmp_path, links):
    design = with_links(mech) if links else mech
    a = sweep(design, ride, [5.0, 10.0], workers=1)
    b = sweep(design, ride, [5.0, 10.0], workers=1, method="reference")
    # Metrics of plans that agree to rounding (see PLAN_RTOL_OF_PEAK).
    np.testing.assert_allclose(a.peak_force, b.peak_force, rtol=1e-11)
    np.testing.assert_allclose(a.pearson, b.pearson, rtol=1e-11)
    (tmp_path / "c").mkdir()
    (tmp_path / "r").mkdir()
    sa = plan_to_directory(design, ride, tmp_path / "c", plots=False)
    sb = plan_to_directory(design, ride, tmp_path / "r", plots=False, method="reference")
    assert sa.keys() == sb.keys()
    peaks = [s["metrics"]["peaks"]["force_N"] for s in (sa, sb)]
    np.testing.assert_allclose(peaks[0], peaks[1], rtol=1e-11)
    # The same forces as plan() of the whole ride (the block planner's own path).
    whole = plan(design, ride, 7.0)
    np.testing.assert_allclose(peaks[0], np.abs(whole.F).max(axis=0), rtol=1e-11)
    if links:  # the links' share of the peak forces is far above the tolerance
        massless = sweep(mech, ride, [5.0, 10.0], workers=1)
        assert np.abs(a.peak_force - massless.peak_force).max() > 1e-3 * a.peak_force.max()


@pytest.mark.parametrize(
    "call",
    [
        lambda m, lg, tmp: plan(m, lg, method="fast"),
        lambda m, lg, tmp: plan_from_rates(m, lg.t, lg.omega[:, :2], method="numba"),
        lambda m, lg, tmp: sweep(m, lg, [5.0], method=None),
        lambda m, lg, tmp: plan_to_directory(m, lg, tmp, plots=False, method="Compiled"),
        lambda m, lg, tmp: simulate(
            m, _sine(m), Controller.from_bandwidth(m, 3.0, 0.7, fs=100.0), method="euler"
        ),
    ],
    ids=["plan", "plan_from_rates", "sweep", "plan_to_directory", "simulate"],
)
def test_a_bad_method_names_the_choices(mech, ride, tmp_path, call):
    with pytest.raises(InputError, match="choose one of compiled, reference"):
        call(mech, ride, tmp_path)


def test_simulate_keeps_the_former_name_fast(mech):
    traj = _sine(mech, duration=0.5)
    ctl = Controller.from_bandwidth(mech, 3.0, 0.7, fs=100.0)
    a = simulate(mech, traj, ctl, method="fast")
    b = simulate(mech, traj, ctl)
    np.testing.assert_array_equal(a.s, b.s)  # the same compiled loop
    assert a.settings["method"] == b.settings["method"] == "fast"  # summary.json v1 spelling
