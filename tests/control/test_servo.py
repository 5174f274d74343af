"""Closed-loop simulation (issue 6): plant, integrator, fast path against reference.

Plans are analytic (roll, pitch) sinusoids mapped to the actuators by
:meth:`Trajectory.from_angles`; nothing depends on the planner.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q, with_links
from loadersim import Mechanism
from loadersim.control import _fast_servo
from loadersim.control.controller import (
    ActuatorModel,
    Controller,
    SensorModel,
    Trajectory,
    gains_from_bandwidth,
)
from loadersim.control.servo import compare_feedforward, energy, simulate
from loadersim.errors import InputError, WorkspaceError
from loadersim.mechanism.differential import joint_jacobian, platform_motion
from loadersim.mechanism.dynamics import (
    Friction,
    actuator_space_dynamics,
    forward_dynamics,
    inverse_dynamics,
)
from loadersim.mechanism.kinematics import inverse


def sine_plan(mech, duration=10.0, fs=1000.0, amp=(0.05, 0.04), f=(0.5, 0.65)):
    """roll = a0 sin(w0 t), pitch = a1 sin(w1 t), with exact derivatives, as a Trajectory."""
    t = np.arange(round(duration * fs) + 1) / fs
    a, w = np.asarray(amp), 2 * np.pi * np.asarray(f)
    ph = np.outer(t, w)
    q, qd, qdd = a * np.sin(ph), a * w * np.cos(ph), -a * w**2 * np.sin(ph)
    return Trajectory.from_angles(mech, t, q, qd, qdd)


NO_SAT = ActuatorModel(saturate=False)


@pytest.fixture(params=[False, True], ids=["massless", "links"])
def plant(request, mech):
    """The reference design, and the same with the link masses of conftest.TEST_LINKS."""
    return with_links(mech) if request.param else mech


def test_compiled_plant_equals_forward_dynamics(plant, rng):
    """The kernel's q_ddot = platform_motion(forward_dynamics) at seeded random states.

    With link masses the kernel's mass matrix and bias include the links' (through
    _kernels.links_q), forward_dynamics the NumPy forces_block's: two forms of them.
    """
    q = random_q(plant, rng, 200)
    qd = rng.normal(0.0, 0.5, (200, 2))
    F = rng.normal(0.0, 1e4, (200, 2))
    s = inverse(plant, q)
    sd = np.einsum("...ij,...j->...i", joint_jacobian(plant, s), qd)
    want = platform_motion(plant, s, sd, forward_dynamics(plant, s, sd, F)).qdd
    got = _fast_servo.plant_accelerations(_fast_servo.constants(plant), np.zeros(13), q, qd, F)
    # Same equations in other coordinates: rounding of ~100 operations on O(10) rad/s^2.
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.max(np.abs(want)))
    if plant.links is not None:  # the links change q_ddot by far more than the tolerance
        massless = _fast_servo.plant_accelerations(
            _fast_servo.constants(Mechanism.reference()), np.zeros(13), q, qd, F
        )
        assert np.abs(got - massless).max() > 1e-3 * np.abs(want).max()


def test_compiled_feedforward_equals_inverse_dynamics(plant, rng):
    """The fast path's F_ff (forward problem + Eq. 3.7, compiled) = inverse_dynamics."""
    from loadersim.control.servo import feedforward_forces

    mech = plant
    s = inverse(mech, random_q(mech, rng, 300))
    sd = rng.normal(0.0, 0.5, (300, 2))
    sdd = rng.normal(0.0, 5.0, (300, 2))
    fr = Friction([800.0, 500.0], [150.0, 90.0], velocity_scale=0.02)
    want = inverse_dynamics(mech, s, sd, sdd, friction=fr)
    got = feedforward_forces(mech, s, sd, sdd, fr)
    # The same formulas in another order: rounding relative to the forces' size (1e4 N).
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.max(np.abs(want)))


def test_trajectory_from_angles_is_consistent(mech):
    """s_dot and s_ddot of from_angles equal central differences of s(t) (error O(dt^2))."""
    p = sine_plan(mech, duration=1.0, fs=2000.0)
    dt = p.t[1] - p.t[0]
    sd_fd = (p.s[2:] - p.s[:-2]) / (2 * dt)
    sdd_fd = (p.s[2:] - 2 * p.s[1:-1] + p.s[:-2]) / dt**2
    # Truncation dt^2/6 |s'''| ~ 4e-8 * 3 m/s^3 and dt^2/12 |s''''| (+ rounding 1e-16/dt^2).
    np.testing.assert_allclose(sd_fd, p.sd[1:-1], atol=1e-6)
    np.testing.assert_allclose(sdd_fd, p.sdd[1:-1], atol=1e-4)


def test_feedforward_tracks_ten_times_better(mech):
    """Acceptance: plant = model, no noise, no saturation: FF+PD RMS <= PD RMS / 10."""
    p = sine_plan(mech)
    ctl = Controller.from_bandwidth(mech, 5.0, 1.0)
    ff, pd = compare_feedforward(mech, p, ctl, actuator=NO_SAT)
    rms_ff = np.array(ff.metrics()["rms_error_m"])
    rms_pd = np.array(pd.metrics()["rms_error_m"])
    print(f"RMS error FF+PD {rms_ff} m, PD {rms_pd} m, ratio {rms_pd / rms_ff}")
    assert np.all(rms_pd >= 10 * rms_ff)
    assert ff.settings["kp_N_m"] == pd.settings["kp_N_m"]
    assert np.all(ff.metrics()["saturation_time_s"] == np.zeros(2))


def test_energy_conserved_under_pure_p(mech):
    """Acceptance: a P spring about a set-point, continuous, conserves T + V_g + V_spring.

    Relative to the oscillation energy E(0) - E(equilibrium) (3 J, against ~7460 J
    of gravity potential: the strict normalisation). RK4 at h = 0.25 ms on a ~2 Hz
    oscillation: energy error ~ (w h)^4 ~ 1e-10 per period, far below 1e-6.
    """
    kp, _, _ = gains_from_bandwidth(mech, 2.0, 0.0)
    s_set = mech.s_reference + actuator_space_dynamics(mech, mech.s_reference, [0, 0]).g / kp
    plan = Trajectory.hold(s_set, 10.0, 1000.0)
    ctl = Controller(mech, kp, 0.0, feedforward=False)
    r = simulate(
        mech, plan, ctl, continuous=True, actuator=NO_SAT,
        s_initial=s_set + np.array([0.005, -0.005]), sd_initial=[0.0, 0.0],
    )  # fmt: skip
    E = energy(mech, r.q, r.qd, kp, s_set)
    E_eq = energy(mech, [[0.0, 0.0]], [[0.0, 0.0]], kp, s_set)  # equilibrium: s_ref, q = 0
    osc = E[0] - E_eq[0]
    drift = np.max(np.abs(E - E[0]))
    print(f"energy drift {drift:.3g} J = {drift / osc:.3g} of the oscillation energy {osc:.4g} J")
    assert osc > 1.0  # the run does oscillate (5 mm on ~1.6e5 N/m)
    assert np.ptp(r.s[:, 0]) > 0.009
    assert drift <= 1e-6 * osc


def test_rk4_converges_at_fourth_order(mech):
    """Sub-steps 1, 2, 4, 8 against 64: the error ratio per halving tends to 2^4 = 16."""
    p = sine_plan(mech, duration=2.0, fs=100.0)
    ctl = Controller.from_bandwidth(mech, 3.0, 0.7, fs=100.0)
    act = ActuatorModel(lag_hz=20.0, friction=Friction(500.0, 100.0, velocity_scale=0.01))
    runs = {n: simulate(mech, p, ctl, actuator=act, substeps=n) for n in (1, 2, 4, 8, 64)}
    err = [np.max(np.abs(runs[n].s - runs[64].s)) for n in (1, 2, 4, 8)]
    order = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    print(f"errors {err} m, observed orders {order}")
    # The finest pair is in the asymptotic range (h = 1.25-2.5 ms, w h < 0.2 for the
    # 20 Hz lag); 64 sub-steps carry (1/8)^4 of the 8-step error.
    assert 3.7 <= order[-1] <= 4.5
    assert np.all(order > 3.5)


def _settings():
    return {
        "actuator": ActuatorModel(
            lag_hz=20.0, friction=Friction(500.0, 100.0, velocity_scale=0.01)
        ),
        "sensor": SensorModel(noise_s=1e-4, noise_sd=1e-3, seed=3),
    }


@pytest.mark.slow
def test_fast_equals_reference_on_a_10_s_run(mech):
    """Acceptance: fast (q-space, compiled) = reference (actuator space, Python) over 10 s.

    100 Hz control, one RK4 step of 10 ms per period (the reference costs ~1.5 ms per
    stage), force lag, friction, seeded noise, feed-forward. The two integrate the
    same ODE in different coordinates, so they differ by at most the sum of their
    discretisation errors (each estimated by |x(h) - x(h/8)|, ~2e-6 m here); in fact
    they make nearly the same error (measured difference 7.5e-9 m). Tolerance 1e-7 m:
    1/10 of a 1 um encoder count, < 1/1800 of the RMS tracking error, 13x margin.
    """
    p = sine_plan(mech, duration=10.0, fs=100.0)
    ctl = Controller.from_bandwidth(mech, 3.0, 0.7, fs=100.0)
    ref = simulate(mech, p, ctl, substeps=1, method="reference", **_settings())
    fast = simulate(mech, p, ctl, substeps=1, **_settings())
    fine = simulate(mech, p, ctl, substeps=8, **_settings())
    est = np.max(np.abs(fast.s - fine.s))
    diff = np.max(np.abs(fast.s - ref.s))
    print(f"fast - reference {diff:.3g} m; discretisation estimate {est:.3g} m")
    assert diff <= min(1e-7, 2 * est)
    # Angles: |ds/dq| >= ~0.3 m/rad over this motion, so 1e-7 m <-> ~3e-7 rad.
    np.testing.assert_allclose(fast.q, ref.q, rtol=0, atol=3.3e-7)
    assert np.array_equal(fast.t, ref.t)


@pytest.mark.slow
def test_fast_equals_reference_at_end_stops_and_saturation(mech):
    """Short 1 kHz run into the end stop of actuator 1, forces saturated at 4 kN."""
    st = mech.stroke
    s0 = np.array([st[0, 1] - 0.002, mech.s_reference[1]])
    plan = Trajectory.hold(s0, 0.12, 1000.0)
    ctl = Controller.from_bandwidth(mech, 5.0, 1.0)
    act = ActuatorModel(force_max=4000.0)
    kw = {"actuator": act, "s_initial": s0, "sd_initial": [0.4, -0.1], "substeps": 1}
    ref = simulate(mech, plan, ctl, method="reference", **kw)
    fast = simulate(mech, plan, ctl, **kw)
    fine = simulate(mech, plan, ctl, **{**kw, "substeps": 8})
    assert np.any(fast.F_stop[:, 0] < 0) and np.any(fast.saturated)
    assert np.max(fast.s[:, 0]) > st[0, 1]
    # The stiff stop (w h ~ 0.3 at h = 1 ms) makes the discretisation error large
    # (est ~ 4e-5 m), yet both paths make the same error up to the coordinate change;
    # measured 1.3e-10 m. Tolerance 1e-9 m: 1/1000 of a 1 um encoder count, 7x margin.
    est = np.max(np.abs(fast.s - fine.s))
    diff = np.max(np.abs(fast.s - ref.s))
    print(f"end stops: fast - reference {diff:.3g} m; discretisation estimate {est:.3g} m")
    assert diff <= 1e-9
    np.testing.assert_array_equal(fast.saturated, ref.saturated)
    # F_stop = k p + c p_dot: k = 1e8 N/m, c p_dot ~ c w p with w ~ 300 rad/s (the stop's).
    k, c = act.end_stop_stiffness, act.end_stop_damping
    np.testing.assert_allclose(fast.F_stop, ref.F_stop, rtol=0, atol=(k + 300 * c) * 1e-9)


def test_pd_sags_by_gravity_over_kp_and_integral_removes_it(mech):
    """Held set-point without feed-forward: static equilibrium kp e = g(s) (decoupled).

    Away from the balanced reference pose gravity loads the actuators; PD settles at
    e = g(s_end) / kp (F = g at rest, Eq. 3.7 with zero motion); PID drives e to 0.
    """
    s_set = inverse(mech, [[0.08, 0.1]])[0]
    plan = Trajectory.hold(s_set, 8.0, 1000.0)
    pd = Controller.from_bandwidth(mech, 2.0, 1.0, feedforward=False)
    r = simulate(mech, plan, pd, s_initial=s_set, sd_initial=[0, 0])
    g = actuator_space_dynamics(mech, r.s[-1], [0.0, 0.0]).g
    assert np.max(np.abs(g)) > 100.0
    # 8 s = 100 time constants 1/w of a critically damped 2 Hz loop: nothing left of
    # the transient (rtol 1e-5 covers the coupling M_14 and rounding).
    np.testing.assert_allclose(r.error[-1], g / pd.kp, rtol=1e-5)
    pid = Controller.from_bandwidth(mech, 2.0, 1.0, 0.2, feedforward=False)
    r2 = simulate(mech, plan, pid, s_initial=s_set, sd_initial=[0, 0])
    assert np.all(np.abs(r2.error[-1]) < 0.01 * np.abs(r.error[-1]))


def test_sensor_noise_is_seeded(mech):
    p = sine_plan(mech, duration=0.5)
    ctl = Controller.from_bandwidth(mech, 5.0, 1.0)
    sen = SensorModel(noise_s=1e-4, resolution_s=1e-5, seed=7)
    a = simulate(mech, p, ctl, sensor=sen)
    b = simulate(mech, p, ctl, sensor=sen)
    c = simulate(mech, p, ctl, sensor=SensorModel(noise_s=1e-4, resolution_s=1e-5, seed=8))
    np.testing.assert_array_equal(a.s, b.s)
    assert not np.array_equal(a.s, c.s)


@pytest.mark.slow
def test_result_metrics_plot_and_save(mech, tmp_path):
    p = sine_plan(mech, duration=1.0)
    ctl = Controller.from_bandwidth(mech, 5.0, 1.0)
    ff, pd = compare_feedforward(mech, p, ctl)
    m = ff.metrics()
    assert m["steps"] == 1000 and ff.t.shape == (1001,)
    np.testing.assert_allclose(m["rms_error_m"], np.sqrt(np.mean(ff.error**2, axis=0)))
    np.testing.assert_allclose(ff.power, ff.F * ff.sd)
    summary = ff.save(tmp_path, pd)
    assert summary["kind"] == "simulation" and summary["title"]
    assert "without_feedforward" in summary
    for name in ("summary.json", "simulation.csv", "tracking.png", "error.png", "forces.png"):
        assert (tmp_path / name).stat().st_size > 0
    data = np.genfromtxt(tmp_path / "simulation.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(data["s1"], ff.s[:, 0])  # full precision (%.17g)


def test_rows_at_the_plan_samples(mech):
    """Issue 12, point 15: simulation.csv's rows are the control instants nearest the
    plan's samples: every 5th for a 200 Hz plan at 1 kHz (1000 / 200), and within half a
    control period (0.5 ms, plus rounding) of each sample of a 300 Hz plan; one row per
    plan sample either way."""
    ctl = Controller.from_bandwidth(mech, 5.0, 1.0)
    for fs in (200.0, 300.0):
        p = sine_plan(mech, duration=1.0, fs=fs)
        r = simulate(mech, p, ctl)
        assert r.settings["plan_fs_hz"] == pytest.approx(fs, rel=1e-12)
        rows = r.plan_sample_rows()
        assert rows.size == p.t.size and np.all(np.diff(rows) > 0)
        assert np.all(np.abs(r.t[rows] - p.t) <= 0.5e-3 + 1e-12)
        if fs == 200.0:
            np.testing.assert_array_equal(rows, np.arange(0, r.t.size, 5))


# ---------------------------------------------------------------------- bad input


def test_plan_outside_the_strokes_is_refused(mech):
    p = sine_plan(mech, duration=1.0)
    s = p.s.copy()
    s[700, 1] = mech.stroke[1, 1] + 1e-3
    with pytest.raises(WorkspaceError, match="leaves the stroke of actuator 4"):
        simulate(mech, Trajectory(p.t, s, p.sd, p.sdd), Controller.from_bandwidth(mech, 5.0))


def test_non_uniform_time_base_is_refused(mech):
    p = sine_plan(mech, duration=1.0)
    t = p.t.copy()
    t[500] += 1e-4
    with pytest.raises(InputError, match="not uniform"):
        simulate(mech, Trajectory(t, p.s, p.sd, p.sdd), Controller.from_bandwidth(mech, 5.0))


def test_unstable_gains_are_refused(mech):
    p = sine_plan(mech, duration=1.0)
    with pytest.raises(InputError, match="unstable gains for actuator"):
        simulate(mech, p, Controller.from_bandwidth(mech, 80.0, 1.0, fs=200.0))
    with pytest.raises(InputError, match="lag"):  # stable without the lag, not with it
        simulate(
            mech, p, Controller.from_bandwidth(mech, 10.0, 0.7), actuator=ActuatorModel(lag_hz=3.0)
        )


def test_other_bad_input(mech):
    p = sine_plan(mech, duration=1.0)
    ctl = Controller.from_bandwidth(mech, 5.0)
    with pytest.raises(InputError, match="no attribute"):
        simulate(mech, object(), ctl)
    with pytest.raises(InputError, match="substeps"):
        simulate(mech, p, ctl, substeps=0)
    with pytest.raises(InputError, match="integral"):
        simulate(mech, p, Controller.from_bandwidth(mech, 2.0, 1.0, 0.1), continuous=True)
    with pytest.raises(WorkspaceError, match="initial lengths"):
        simulate(mech, p, ctl, s_initial=[0.9, 0.5])
    with pytest.raises(InputError, match="sd_initial"):
        simulate(mech, p, ctl, sd_initial=[np.nan, 0.0])
    with pytest.raises(InputError, match="method"):
        simulate(mech, p, ctl, method="euler")
    with pytest.raises(InputError, match="seed must be a whole number >= 0"):
        SensorModel(noise_s=1e-4, seed=-1)  # numpy's generator would raise inside
