"""Ride generator: the model by property (statics, modal recursion, reproducibility)."""

from __future__ import annotations

import dataclasses
from contextlib import nullcontext

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from loadersim.errors import InputError
from loadersim.motion.ride import (
    DEFAULT_SCENARIO,
    G,
    RideModel,
    RideParameters,
    RideRangeError,
    Scenario,
    diagnose,
    generate,
    generate_chunks,
    natural_frequencies,
    ride_matrices,
    tyre_contacts,
)
from loadersim.motion.ride_generator import run_ride
from loadersim.motion.spectra import PAPER_STATS

P = RideParameters()


def test_model_matrices_are_symmetric_and_definite():
    M, C, K, *_ = ride_matrices(P)
    # Lagrange's equations of a conservative system give symmetric M, K; M > 0.
    np.testing.assert_allclose(M, M.T, atol=1e-9)
    np.testing.assert_allclose(K, K.T, atol=1e-6)
    np.testing.assert_allclose(C, C.T, atol=1e-9)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    assert np.all(np.linalg.eigvalsh(K) > 0)  # stable despite the gravity terms


def test_natural_frequencies_in_the_expected_bands():
    f = natural_frequencies(P)
    # Machine on its tyres (no suspension): bounce, pitch, roll 1-3.5 Hz (measured
    # wheel loaders ride at 1.5-3 Hz); cab on rubber mounts: 4-15 Hz.
    assert np.all((f[:3] > 1.0) & (f[:3] < 3.5)), f
    assert np.all((f[3:] > 4.0) & (f[3:] < 15.0)), f


def _lifting_input(n, fs, amplitude=0.05):
    """A random road that lifts each contact off the ground 20-30 % of the time.

    (Much rougher roads keep the machine airborne, where the gravity terms of its
    rotations about centres below the mass centre amplify round-off from step to
    step; this one stays in the default ride's regime.)
    """
    rng = np.random.default_rng(4)
    r = np.cumsum(rng.standard_normal((3, n)), axis=1) * amplitude / np.sqrt(fs)
    return np.vstack([r, np.gradient(r, 1 / fs, axis=1)])


def test_compiled_loop_equals_plain_state_recursion():
    m = RideModel(P, 200.0)
    u = _lifting_input(3000, 200.0)
    y, _, off = m.simulate(u)
    assert np.all(off > 0)  # the test exercises the lift-off branch on every contact
    y_ref = m.simulate_reference(u)
    # Same discrete system, same operations in another order (compiled loops against
    # NumPy matrix products): rounding, which the machine's unstable airborne
    # rotations amplify between landings; measured 1.4e-12 of the peak, bound 1e-10.
    np.testing.assert_allclose(y, y_ref, rtol=0, atol=1e-10 * np.abs(y_ref).max())


#: A short seeded ride on which the wheels leave the ground (class E at 4.2 m/s).
SHORT = Scenario(duration=3.0, fs=200.0, terrain_class="E", speed=4.2, seed=11)


def test_generate_compiled_equals_reference_end_to_end():
    """Issue 11: generate(method="compiled") against method="reference" on one ride,
    warm-up included (23 s of road from rest, lift-offs and landings)."""
    off_c, off_r = np.zeros(3, dtype=np.int64), np.zeros(3, dtype=np.int64)
    c = generate(SHORT, method="compiled", lift_off=off_c)
    r = generate(SHORT, method="reference", lift_off=off_r)
    assert off_c.sum() > 0  # the ride exercises the lift-off branch
    np.testing.assert_array_equal(off_c, off_r)
    np.testing.assert_array_equal(c.t, r.t)
    assert c.source == r.source
    # The bound of test_compiled_loop_equals_plain_state_recursion: the same discrete
    # system, its operations in another order, rounding amplified by the airborne
    # rotations; the kernel test measured 1.4e-12 of the peak, this ride 1.9e-12 (omega)
    # and 1.8e-12 (acc); bound 1e-10.
    for a, b in ((c.omega, r.omega), (c.acc, r.acc)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * np.abs(b).max())


def test_method_is_checked():
    with pytest.raises(InputError, match="method 'fast'"):
        generate(SHORT, method="fast")


def test_scenario_and_its_fields_are_the_same_ride():
    a = generate(SHORT)
    b = generate(3.0, 200.0, "E", 4.2, 11)
    c = generate(duration=3.0, fs=200.0, seed=11)
    with pytest.warns(DeprecationWarning, match="fs="):  # the old keyword, for now
        d = generate(3.0, rate=200.0, seed=11)
    for other in (b, c, d):
        assert np.array_equal(a.omega, other.omega) and np.array_equal(a.acc, other.acc)
        assert a.source == other.source
    with pytest.warns(DeprecationWarning, match="Scenario.fs"):
        assert SHORT.rate == SHORT.fs
    with pytest.raises(TypeError, match="both fs and its old name rate"):
        generate(fs=200.0, rate=200.0)
    with pytest.raises(TypeError, match="a Scenario or its fields"):
        generate(SHORT, 200.0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'sped'"):
        generate(sped=3.0)


def test_simulation_restarts_exactly_from_its_state():
    m = RideModel(P, 200.0)
    u = _lifting_input(1000, 200.0)
    y, _, off = m.simulate(u)
    y1, x, off1 = m.simulate(u[:, :400])
    y2, _, off2 = m.simulate(u[:, 400:], x)
    # One recursion carried through its state: the same operations, the same bits.
    assert np.array_equal(np.hstack([y1, y2]), y)
    assert np.array_equal(off1 + off2, off)


def _continuous_reference(p, r, rd, t_end):
    """The continuous model with one-sided tyres, integrated by SciPy's DOP853."""
    M, C, K, Bk, Bc, *_ = ride_matrices(p)
    g, k, c, load = tyre_contacts(p)
    Mi = np.linalg.inv(M)

    def rhs(t, x):
        q, qd = x[:6], x[6:]
        rt, rdt = r(t), rd(t)
        spring = load + k * (rt - g.T @ q)
        f = spring + c * (rdt - g.T @ qd)
        # Force of a Kelvin-Voigt tyre that only pushes and only where it touches.
        lift = np.where((spring > 0) & (f > 0), 0.0, -f)
        qdd = Mi @ (-K @ q - C @ qd + Bk @ rt + Bc @ rdt + g @ lift)
        return np.concatenate([qd, qdd])

    # max_step: the contact force has kinks where a wheel lifts or lands, which an
    # adaptive step would straddle; 0.5 ms steps resolve them far below the
    # discretization errors measured against it (>= 1e-4).
    sol = solve_ivp(rhs, (0, t_end), np.zeros(12), "DOP853", dense_output=True,
                    rtol=1e-10, atol=1e-12, max_step=5e-4)  # fmt: skip
    return sol.sol


@pytest.mark.slow
def test_lift_off_converges_to_the_continuous_model():
    # One 0.15 m bump, 0.3 s long, under the front-left tyre only: the machine is
    # thrown (9.7 deg of roll), both front wheels leave the ground, it lands again.
    # The sampled model (each contact configuration exact for a held input, a sample
    # in which a contact switches taken again in 16 sub-steps) must converge to an
    # accurate integration of the continuous equations.
    h, tau = 0.15, 0.3

    def r(t):
        z = h / 2 * (1 - np.cos(2 * np.pi * t / tau)) if t < tau else 0.0
        return np.array([z, 0.0, 0.0])

    def rd(t):
        v = h / 2 * 2 * np.pi / tau * np.sin(2 * np.pi * t / tau) if t < tau else 0.0
        return np.array([v, 0.0, 0.0])

    t_end = 3.0
    ref = _continuous_reference(P, r, rd, t_end)
    errors = []
    for fs in (200.0, 400.0, 800.0):
        m = RideModel(P, fs)
        t = np.arange(round(t_end * fs)) / fs
        # A held input is best sampled at mid-step (midpoint rule): O(h^2) error,
        # so what remains is the error of placing the switches within a sub-step.
        tm = t + 0.5 / fs
        u = np.vstack([np.array([r(s) for s in tm]).T, np.array([rd(s) for s in tm]).T])
        y, _, off = m.simulate(u)
        assert off[0] > 0 and off[1] > 0  # both front wheels leave the ground
        x_ref = ref(t)
        phi_dot = x_ref[8] + x_ref[11]  # machine + cab roll rate
        errors.append(np.abs(y[0] - phi_dot).max() / np.abs(phi_dot).max())
    rate = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # At least first order (a switch is placed within a sub-step), measured 1.4 and
    # 3.6; 0.31 % of the peak roll rate at the generator's 200 Hz for this violent
    # bump (0.05 % for a 0.08 m one), well under what would show in the statistics.
    # (Near 1e-4 the reference's own accuracy would take over.)
    assert np.all(rate > 0.8), (errors, rate)
    assert errors[0] < 0.01, errors


def test_free_fall_when_the_ground_drops_away():
    # The ground drops by 1 m under every wheel: all contacts lose the static loads
    # they carried, and the machine and cab fall. Whatever the isolators do between
    # the two bodies, their joint mass centre must fall as -g t^2 / 2 (exactly, for a
    # held input), which checks that the static loads add up to the weight and that
    # the lifted configurations drop springs, dampers and loads consistently.
    fs = 200.0
    m = RideModel(P, fs)
    n = 60  # 0.3 s: the wheels are still 0.56 m above the dropped ground
    u = np.zeros((6, n))
    u[:3] = -1.0
    _, _, off, xs = m.simulate(u, states=True)
    assert np.all(off == n)  # no wheel touches the ground throughout
    z, theta, z_c = xs[0], xs[1], xs[3]
    mm, mc = P.machine_mass, P.cab_mass
    # Vertical position of the cab's mass centre: z - x theta at the mount centre
    # (rotation of the cab about its mount plane moves its mass centre sideways).
    com = (mm * z + mc * (z - P.cab_x * theta + z_c)) / (mm + mc)
    t = np.arange(n) / fs
    # Matrix exponentials and the 12-state recursion: rounding, 1.7e-16 m measured
    # (a rear load 2 % low would show as 4.7 mm).
    np.testing.assert_allclose(com, -G * t**2 / 2, rtol=0, atol=1e-10)


def test_gentle_ride_never_leaves_the_ground():
    # Class B at 2 m/s: the dynamic tyre force stays well inside the static load, so
    # the one-sided contact never acts and the model is linear.
    off = np.zeros(3, dtype=np.int64)
    list(generate_chunks(30.0, 200.0, "B", 2.0, seed=6, lift_off=off))
    assert np.all(off == 0)


def test_static_tilt_reads_gravity_in_the_accelerometer():
    # A constant step under the front-left tyre: the machine settles tilted, the
    # rates die out and the accelerometer reads g times the tilt (specific force,
    # linearized: a_x = -g theta_tot, a_y = +g phi_tot), with nothing else.
    fs = 200.0
    m = RideModel(P, fs)
    n = int(80 * fs)
    u = np.zeros((6, n))
    u[0] = 0.05  # 5 cm under the front-left tyre
    y, _, _ = m.simulate(u)
    _, _, K, Bk, *_ = ride_matrices(P)
    q = np.linalg.solve(K, Bk @ np.array([0.05, 0.0, 0.0]))  # statics: K q = Bk r
    phi, theta = q[2] + q[5], q[1] + q[4]
    assert phi > 0 and theta < 0  # left side up (roll +), nose up (pitch -)
    np.testing.assert_allclose(y[:2, -1], 0.0, atol=1e-9)  # 80 s: > 25 time constants
    np.testing.assert_allclose(y[2, -1], -G * theta, rtol=1e-6)
    np.testing.assert_allclose(y[3, -1], G * phi, rtol=1e-6)


def test_level_ground_at_rest_reads_one_g():
    log = generate(2.0, 200.0, "A", 0.1, 0, dataclasses.replace(P, coherence_beta=1.0))
    # Class A at 0.1 m/s barely moves the machine: a_z ~ +g (specific force at rest).
    np.testing.assert_allclose(log.acc[:, 2], G, atol=0.05)
    assert np.all(log.omega[:, 2] == 0)


def test_reproducible_from_the_seed():
    a = generate(5.0, 200.0, seed=1)
    b = generate(5.0, 200.0, seed=1)
    c = generate(5.0, 200.0, seed=2)
    assert np.array_equal(a.omega, b.omega) and np.array_equal(a.acc, b.acc)
    assert not np.array_equal(a.omega, c.omega)


def test_chunking_changes_nothing():
    ref = generate(10.0, 200.0, seed=3)
    # 333 samples, and 50: shorter than the 152 samples by which the rear wheels
    # follow the front ones at 4.2 m/s and 200 Hz.
    for chunk in (333, 50):
        parts = list(generate_chunks(10.0, 200.0, seed=3, chunk=chunk))
        # The state is carried across chunk edges: the same bits.
        assert np.array_equal(np.concatenate([p[0] for p in parts]), ref.t)
        assert np.array_equal(np.concatenate([p[1] for p in parts]), ref.omega)
        assert np.array_equal(np.concatenate([p[2] for p in parts]), ref.acc)


def test_rate_changes_the_grid_not_the_ride():
    # The same ride sampled at 200 and 400 Hz: statistics agree to sampling error.
    a = generate(60.0, 200.0, seed=8).stats()
    b = generate(60.0, 400.0, seed=8).stats()
    # Different rates draw different terrain samples: the RMS values of 60 s of ride
    # scatter by ~10 %; 25 % flags a rate-dependent model, not noise.
    assert b.rms_omega_x == pytest.approx(a.rms_omega_x, rel=0.25)
    assert b.rms_a_y == pytest.approx(a.rms_a_y, rel=0.25)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration": -1.0}, "duration must be > 0"),
        ({"rate": 10.0}, "rate must be >= 20 Hz"),  # the old name of fs
        ({"fs": 10.0}, "rate must be >= 20 Hz"),
        ({"speed": 40.0}, "speed must be between"),
        ({"terrain_class": "K"}, "terrain class must be one of"),
        ({"seed": -5}, "seed must be a whole number >= 0"),
        ({"seed": 1.5}, "seed must be a whole number >= 0"),
    ],
)
def test_bad_ride_options(kwargs, match):
    old_name = pytest.warns(DeprecationWarning, match="rate") if "rate" in kwargs else nullcontext()
    with pytest.raises(InputError, match=match), old_name:
        next(generate_chunks(**({"duration": 1.0} | kwargs)))


def test_a_ride_beyond_the_model_is_refused():
    # Class H at 15 m/s throws the machine over: the generator stops where its pitch
    # or roll first passes 15 deg and says so, instead of returning numbers that
    # grow without bound (the tipping machine's linear model diverges).
    with pytest.raises(RideRangeError, match="leaves the model's range") as e:
        list(generate_chunks(60.0, 200.0, "H", 15.0))
    assert np.deg2rad(15.0) < e.value.angle < np.deg2rad(16.0)  # within one sample
    assert "--terrain-class" in str(e.value) and "--speed-m-s" in str(e.value)
    # Class F at 4 m/s gets there 3.27 s into the record, and the message says when:
    # the time is that of the sample the state belongs to, at 200 Hz.
    with pytest.raises(RideRangeError, match=r"at t = 3\.270 s") as e:
        generate(180.0, 200.0, "F", 4.0)
    assert e.value.sample == 654


def test_bad_parameters():
    with pytest.raises(InputError, match="tyre_stiffness must be > 0"):
        RideParameters(tyre_stiffness=0.0)
    with pytest.raises(InputError, match="cg_to_front_axle"):
        RideParameters(cg_to_front_axle=5.0)


def test_default_scenario_is_rough_site():
    d = DEFAULT_SCENARIO
    assert d.fs >= 200 and 60 <= d.duration <= 600  # "a few minutes at >= 200 Hz"


# ---------------------------------------------------------------------------
# The default scenario against the paper's measured figures.
# ---------------------------------------------------------------------------

# What the default scenario gives (seed 2014, 180 s at 200 Hz), as in the table of
# docs/cab-motion.md: a regression pin, so that a change of the model or of its
# parameters shows here and the table is updated with it.
DEFAULT_TABLE = {
    "max_abs_omega_x": 1.395,
    "max_abs_omega_y": 0.6143,
    "max_abs_a_x": 4.627,
    "max_abs_a_y": 8.444,
    "roll_range_deg": 16.87,
    "pitch_range_deg": 8.536,
    "content_hz": 4.110,
}

#: The rows of the paper's table the default ride matches within +-20 % (issue 4).
#: The other five are out of its reach: the peak rates beyond the kinematic bound of
#: test_peak_rates_stay_below_the_kinematic_bound, and the calibration trading max
#: |a_y|, the roll range and the content against them (docs/cab-motion.md, "What
#: does not match"); DEFAULT_TABLE pins how far each misses.
MATCHED_ROWS = ("max_abs_a_x", "pitch_range_deg")


@pytest.fixture(scope="module")
def default_stats():
    return generate().stats()  # the defaults are the default scenario


def test_default_scenario_reproduces_its_table(default_stats):
    for key, value in DEFAULT_TABLE.items():
        # Printed to 4 significant figures in the docs; the same seed gives the same
        # bits on one machine, and BLAS/expm rounding differs by far less than 5e-4.
        assert getattr(default_stats, key) == pytest.approx(value, rel=5e-4), key


@pytest.mark.parametrize("key", MATCHED_ROWS)
def test_default_scenario_within_20_percent_of_the_paper(default_stats, key):
    # Acceptance of issue 4 for the rows the ride reaches (section 4 of the paper).
    assert getattr(default_stats, key) == pytest.approx(PAPER_STATS[key], rel=0.20)


def _rate_bound_terms(scenario):
    """Peak cab rates and the two terms of their kinematic bound over a ride.

    Returns (peak, frame, rocking), each shape (2,) (roll, pitch) [rad/s]:
    ``frame`` the largest difference of the front hubs' vertical velocities over the
    track (roll) and of the axles' over the wheel base (pitch); ``rocking`` 2 pi
    f_rock d / h, with d the largest isolator deflection, h the mounts' half spacing
    across (roll) or along (pitch) and f_rock the higher of the cab's two rocking
    frequencies on its mounts.
    """
    p = scenario.params
    g = tyre_contacts(p)[0]
    peak, frame, mount = np.zeros(2), np.zeros(2), 0.0
    corners = np.array(
        [(1.0, -sx * p.mount_dx, sy * p.mount_dy) for sx in (1, -1) for sy in (1, -1)]
    )
    for _, start, y, _, xs in run_ride(scenario, 65536, states=True):
        if start < 0:  # the warm-up
            continue
        q, qd = xs[:6], xs[6:]
        v = g.T @ qd  # vertical velocities of the front-left, front-right hubs, rear axle
        hubs = np.vstack([(v[0] - v[1]) / p.track, (0.5 * (v[0] + v[1]) - v[2]) / p.wheel_base])
        # The front axle is bolted to the frame: its roll rate is the hubs' difference
        # over the track, and its pitch rate the axles' over the wheel base (rounding).
        np.testing.assert_allclose(np.abs(hubs), np.abs(qd[[2, 1]]), rtol=0, atol=1e-12)
        peak = np.maximum(peak, np.abs(y[:2]).max(axis=1))
        frame = np.maximum(frame, np.abs(hubs).max(axis=1))
        mount = max(mount, float(np.abs(corners @ q[3:]).max()))
    f_rock = natural_frequencies(p)[3:5].max()
    return peak, frame, 2 * np.pi * f_rock * mount / np.array([p.mount_dy, p.mount_dx])


@pytest.mark.parametrize(
    "scenario",
    [
        DEFAULT_SCENARIO,
        *(dataclasses.replace(DEFAULT_SCENARIO, duration=60.0, seed=s) for s in (1, 2, 3)),
        Scenario(duration=60.0, fs=200.0, terrain_class="D", speed=3.0, seed=5),
        Scenario(duration=60.0, fs=400.0, terrain_class="F", speed=2.0, seed=6),
    ],
    ids=["default", "seed1", "seed2", "seed3", "D-3m/s", "F-2m/s-400Hz"],
)
def test_peak_rates_stay_below_the_kinematic_bound(scenario):
    """docs/cab-motion.md, "What does not match": the cab's rate is the frame's plus
    its own on the mounts; the frame's is the hubs' vertical velocity difference over
    the track (wheel base), the cab's own at most 2 pi f times its angle on the mounts
    (rocking at f), the angle at most the largest deflection over the half spacing.
    The peak rates of the ride stay below that bound (the rocking step holds for
    a motion that rocks at its natural frequency; measured: peaks 0.31-0.66 of the
    bound), and the bound itself stays far below the paper's peaks: a ride reaches
    them only with hub velocities and isolator deflections it does not have."""
    peak, frame, rocking = _rate_bound_terms(scenario)
    bound = frame + rocking
    assert np.all(peak <= bound), (peak, frame, rocking)
    # Measured: the default ride's bound is 2.1 and 1.4 rad/s, the roughest of these
    # rides' (class F at 2 m/s, its front wheels thrown off the ground) 2.9 and 1.8
    # rad/s: all below the paper's 4.5 and 3.0 rad/s.
    paper = np.array([PAPER_STATS["max_abs_omega_x"], PAPER_STATS["max_abs_omega_y"]])
    assert np.all(bound < paper), bound


def test_states_are_kept_without_changing_the_output():
    m = RideModel(P, 200.0)
    u = _lifting_input(500, 200.0)
    y, x_end, off = m.simulate(u)
    y2, x_end2, off2, xs = m.simulate(u, states=True)
    assert np.array_equal(y, y2) and np.array_equal(x_end, x_end2)
    assert np.array_equal(off, off2)
    # The state kept at sample k is the state a run over the first k samples ends in.
    _, x_k, _ = m.simulate(u[:, :300])
    assert np.array_equal(xs[:, 300], x_k)


@pytest.fixture(scope="module")
def default_diagnostics():
    return diagnose()


def test_diagnostics_agree_with_the_generated_ride(default_diagnostics):
    d = default_diagnostics
    off = np.zeros(3, dtype=np.int64)
    parts = list(generate_chunks(lift_off=off))
    n = sum(p[0].size for p in parts)
    # The same road and recursion: the same contact losses, sample for sample.
    np.testing.assert_array_equal(d.lift_off_fraction, off / n)
    # The cab's rate is the frame's plus its own on the mounts (triangle inequality).
    omega = np.abs(np.concatenate([p[1] for p in parts])[:, :2]).max(axis=0)
    assert np.all(omega <= d.machine_rate_max + d.cab_relative_rate_max + 1e-12)


# What the default ride does inside (docs/cab-motion.md, "What does not match"):
# a regression pin for the figures the argument quotes.
DEFAULT_DIAGNOSTICS = {
    "machine_angle_max": (0.1473, 0.08178),
    "machine_rate_max": (1.164, 0.5261),
    "cab_relative_rate_max": (0.3661, 0.1848),
    "mount_deflection_max": 0.01316,
    "tyre_deflection_max": 0.1252,
    "lift_off_fraction": (0.2859, 0.2597, 0.07261),
}


def test_default_diagnostics_reproduce_the_docs(default_diagnostics):
    for key, value in DEFAULT_DIAGNOSTICS.items():
        # 4 significant figures, as printed in the docs.
        np.testing.assert_allclose(getattr(default_diagnostics, key), value, rtol=5e-4)
