"""The operator-driven loader's physics (issue 15): each expected number says its source."""

from __future__ import annotations

import numpy as np
import pytest

from loadersim.motion.ride_generator import RoadInput
from loadersim.motion.ride_model import RideModel, inertial_forces, ride_matrices
from loadersim.motion.ride_params import G, RideParameters
from loadersim.motion.terrain import TrackGenerator
from loadersim.site.site import flat_site, profile_site
from loadersim.site.site_features import feature_row
from loadersim.vehicle import _loader_kernel as K
from loadersim.vehicle.loader_model import LoaderModel
from loadersim.vehicle.loader_params import LoaderParameters, loader_parameters_from
from loadersim.vehicle.loader_reference import reference_step

P = LoaderParameters()
LF, LR = P.front_axle_to_joint, P.rear_axle_to_joint
MASS = P.mass


def pedals(n, accelerator=0.0, brake=0.0, steering=0.0, direction=1.0, speed=np.nan):
    """Controls (n, 5) held constant."""
    return np.tile([accelerator, brake, steering, direction, speed], (n, 1))


def _features(*rows):
    return np.array([feature_row(kind, table) for kind, table in rows])


@pytest.mark.slow
def test_compiled_step_equals_the_numpy_reference():
    """Seeded random controls on a rough grid: the compiled kernel and the NumPy reference
    step (written apart: rotation matrices, the site's NumPy heights, the ride model's
    NumPy recursion) agree to 1e-9 of each output's peak (double rounding through the
    12-state recursion; measured 1e-12)."""
    rng = np.random.default_rng(15)
    heights = np.cumsum(rng.normal(0.0, 0.002, (1200, 300)), axis=0)
    site = flat_site(features=_features(("bump", {"x_m": 10, "y_m": 1, "length_m": 1,
                                                  "width_m": 1, "height_m": 0.08})))  # fmt: skip
    site = type(site)(heights=heights - heights.mean(), x0=-20.0, y0=-15.0, dx=0.1, dy=0.1,
                      features=site.features)  # fmt: skip
    a, b = LoaderModel(site=site, fs=500.0), LoaderModel(site=site, fs=500.0)
    got, want = [], []
    for j in range(3000):
        if j % 300 == 0:
            # Pedals that keep it below about 4 m/s: faster, full-lock turns tip it.
            ctl = [rng.uniform(0, 0.4), rng.uniform(0, 0.3), rng.uniform(-1, 1),
                   rng.choice([1.0, 1.0, -1.0, 0.0]), np.nan]  # fmt: skip
        got.append(a.step(*ctl).copy())
        want.append(reference_step(b, ctl))
    got, want = np.array(got), np.array(want)
    assert np.ptp(got[:, K.O_X]) > 2.0  # it went somewhere
    peak = np.max(np.abs(want), axis=0) + 1e-300
    assert np.all(np.max(np.abs(got - want), axis=0) <= 1e-9 * peak)


def test_straight_at_constant_speed_gives_the_ride_generator_output():
    """Over a straight road profile (the ride generator's ISO 8608 class-E tracks, flat
    for the first 6 m) at a constant 4 m/s, the loader's cab motion is the ride
    generator's for that profile: its road input (RoadInput: enveloping, the rear
    wheels a wheel base later) through its model (RideModel, not driven). 4 m/s at
    200 Hz is 0.02 m a sample, so the wheel base is 160 samples (the generator's delay
    is exact). Tolerance 1e-9 of the peak: the two models' matrices come from matrix
    exponentials of different sizes (rounding 1e-16), carried through a stable recursion."""
    rp, fs, v = RideParameters(), 200.0, 4.0
    ds = v / fs
    n = 8000
    tracks = TrackGenerator("E", ds, rp.track, seed=2014).next(n + 400)
    tracks[:, :300] = 0.0  # flat under the machine at the start: both start at rest
    site = profile_site(tracks[0], tracks[1], ds, rp.track)
    model = LoaderModel(site=site, fs=fs)
    model.reset(x=0.0, y=0.0, heading=0.0, speed=v)
    out = model.run(pedals(n, speed=v))
    delay = RoadInput(rp, ds, fs).delay
    assert delay == 160
    u = RoadInput(rp, ds, fs).next(tracks[:, delay : delay + n])
    y, *_ = RideModel(rp, fs).simulate(u)
    ride = np.column_stack([y[0], y[1], y[2], y[3], y[4] + G])
    loader = out[:, [0, 1, 3, 4, 5]]
    assert np.max(np.abs(ride[:, :4])) > 0.05  # a rough ride, not zeros
    err = np.max(np.abs(loader - ride), axis=0)
    assert np.all(err <= 1e-9 * np.max(np.abs(ride), axis=0)), err
    assert np.max(np.abs(out[:, K.O_OMEGA + 2])) == 0.0  # no yaw going straight
    np.testing.assert_allclose(out[-1, K.O_X], (n - 1) * ds, rtol=1e-12)


def _cornering(v: float, steering: float, seconds: float = 25.0, fs: float = 200.0):
    model = LoaderModel(site=flat_site(length=400, width=400), fs=fs)
    model.reset(x=0.0, y=0.0, heading=0.0, speed=v)
    out = model.run(pedals(round(seconds * fs), steering=steering, speed=v))
    return model, out


@pytest.mark.parametrize(("v", "steering"), [(4.0, 0.5), (2.5, 1.0), (6.0, -0.3)])
def test_steady_cornering_radius_and_lateral_acceleration(v, steering):
    """Steady turn at speed v and articulation gamma: the rear axle's path is a circle of
    the articulated-vehicle radius R = (l_f + l_r cos gamma) / sin gamma (no side slip at
    either axle; least-squares circle through the last 10 s of the path), and the cab's
    lateral acceleration is v^2 / R (the sensor's accelerometer with the tilt of the
    cab, g (phi + phi_c), taken out), both to 1 %. The sensor's acceleration is also
    checked against the second finite difference of its own path (1 %)."""
    fs = 200.0
    model, out = _cornering(v, steering, fs=fs)
    gamma = steering * P.articulation_max
    np.testing.assert_allclose(out[-1, K.O_GAMMA], gamma, rtol=1e-12)
    radius = (LF + LR * np.cos(gamma)) / np.sin(gamma)
    tail = out[-round(10 * fs) :]
    x, y = tail[:, K.O_X], tail[:, K.O_Y]
    # Circle fit: x^2 + y^2 = 2 a x + 2 b y + c (linear least squares).
    A = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    a, b, c = np.linalg.lstsq(A, x**2 + y**2, rcond=None)[0]
    np.testing.assert_allclose(np.sqrt(c + a**2 + b**2), abs(radius), rtol=0.01)
    # The accelerometer minus the tilt (ride state: phi + phi_c, theta + theta_c).
    rs = model.ride_state
    lateral = out[-1, K.O_ACC + 1] - G * (rs[2] + rs[5])
    np.testing.assert_allclose(lateral, v**2 / radius, rtol=0.01)
    # Leaning out of the turn: a left turn (gamma > 0) rolls the body right, phi > 0.
    assert np.sign(rs[2]) == np.sign(gamma) and abs(rs[2]) > 1e-4
    # The sensor's path by finite differences, in rear-frame axes.
    d = model.pp[K.P_SENSOR_X]
    psi = tail[:, K.O_HEADING]
    px, py = x + d * np.cos(psi), y + d * np.sin(psi)
    h = 1 / fs
    ax = (px[2:] - 2 * px[1:-1] + px[:-2]) / h**2
    ay = (py[2:] - 2 * py[1:-1] + py[:-2]) / h**2
    c_, s_ = np.cos(psi[1:-1]), np.sin(psi[1:-1])
    body = np.column_stack([c_ * ax + s_ * ay, -s_ * ax + c_ * ay])
    tilt = np.array([-G * (rs[1] + rs[4]), G * (rs[2] + rs[5])])
    planar = tail[1:-1, K.O_ACC : K.O_ACC + 2] - tilt
    np.testing.assert_allclose(planar.mean(axis=0), body.mean(axis=0), rtol=0.01, atol=1e-3)


def test_braking_gives_the_commanded_deceleration_and_pitches_nose_down():
    """From 10 m/s on flat ground the brake pedal goes to 0.6 over 1 s and stays. Held,
    it decelerates by 0.6 x 4.5 m/s^2 (the brake) + 0.03 g (rolling resistance) =
    2.994 m/s^2 (the model's definition, measured by finite differences of the speed,
    1 %); the machine stops when the pedal's integral says (to two samples) and stays
    stopped; it pitches nose down (positive pitch, docs/design.md) to the static pitch
    of the load transfer, K theta = Q a (the ride model's stiffness and the d'Alembert
    force): 5 %, the pitch mode (damping 0.04 of critical) still swings by the +-3.3 %
    the pedal's 1 s ramp excites; and the cab's first pitch rate is positive."""
    fs, v0 = 500.0, 10.0
    n = round(5.0 * fs)
    brake = 0.6 * np.minimum(np.arange(n) / fs, 1.0)
    ctl = pedals(n)
    ctl[:, 1] = brake
    model = LoaderModel(site=flat_site(), fs=fs)
    model.reset(speed=v0)
    theta = []
    out = np.array([(model.step(*c).copy(), theta.append(model.ride_state[1]))[0] for c in ctl])
    theta = np.array(theta)
    decel = 0.6 * P.brake_deceleration + P.rolling_resistance * G
    held = (np.arange(n) > fs) & (out[:, K.O_SPEED] > 0.5)
    measured = -np.diff(out[:, K.O_SPEED])[held[:-1]].mean() * fs
    np.testing.assert_allclose(measured, decel, rtol=0.01)
    lost = np.cumsum(brake * P.brake_deceleration + P.rolling_resistance * G) / fs
    stop = np.argmax(out[:, K.O_SPEED] <= 0.0)
    assert abs(stop - np.argmax(lost >= v0)) <= 2
    assert np.all(out[stop:, K.O_SPEED] == 0.0)
    _, _, Km, *_ = ride_matrices(RideParameters())
    static = np.linalg.solve(Km, inertial_forces(RideParameters()) @ [-decel, 0.0])[1]
    assert static > 0
    hold = slice(round(1.5 * fs), stop - round(0.2 * fs))
    np.testing.assert_allclose(theta[hold], static, rtol=0.05)
    onset = out[: round(0.5 * fs), K.O_OMEGA + 1]
    assert onset[np.argmax(np.abs(onset) > 1e-4)] > 0


def test_a_bump_under_the_left_front_wheel_rolls_the_cab_left_side_up():
    """A 0.1 m bump under the left front wheel only (0.8 m wide, centred on the left
    track at y = +1.1 m; the right track is 2.2 m away): climbing it lifts the left side,
    a positive roll (docs/design.md: positive roll lifts the left side): the machine's
    first roll is positive, and so is the cab's first roll beyond 0.3 deg (machine and
    cab on its mounts) and its first roll rate beyond 0.05 rad/s. (Smaller things come
    first: a dip of -0.001 rad/s, the cab rocking back on its mounts as the machine rolls
    about its roll centre below it; after the bump the wheel lands and the rates swing
    both ways, up to -0.67 rad/s.)"""
    bump = ("bump", {"x_m": 10.0, "y_m": P.ride.track / 2, "length_m": 1.0, "width_m": 0.8,
                     "height_m": 0.1})  # fmt: skip
    site = flat_site(features=_features(bump))
    assert site.height(10.0, -P.ride.track / 2) == 0.0
    model = LoaderModel(site=site, fs=500.0)
    model.reset(x=0.0, y=0.0, heading=0.0, speed=2.0)
    rolls = []
    for _ in range(round(5.0 * 500)):
        out = model.step(0.0, 0.0, 0.0, 1.0, 2.0)
        rolls.append((out[K.O_OMEGA], model.ride_state[2], model.ride_state[5]))
    wx, phi, phi_c = np.array(rolls).T
    assert phi[np.argmax(np.abs(phi) > 1e-5)] > 0
    cab = phi + phi_c
    assert np.any(np.abs(cab) > np.deg2rad(0.3))
    assert cab[np.argmax(np.abs(cab) > np.deg2rad(0.3))] > 0
    assert wx[np.argmax(np.abs(wx) > 0.05)] > 0


def test_energy_of_a_free_coast_down_a_slope():
    """Coasting (no pedals) down a 10 % ramp from its plateau onto flat ground: the
    kinetic energy gained is the potential energy lost less the rolling resistance's
    work, m g H - c_rr m g s (s the distance rolled), to 0.1 % of m g H. The grade force
    comes from the terrain under the axles at each step, the heights here from the
    site; the 0.1 % is the explicit integration's error, first order in the step:
    measured 0.037 % at 250 Hz, 0.019 % at 500 Hz, 0.009 % at 1 kHz."""
    rise, run_ = 2.0, 20.0
    ramp = ("ramp", {"x_m": -40.0, "y_m": 0.0, "length_m": run_, "rise_m": rise,
                     "width_m": 20.0, "top_m": 30.0, "down_m": run_})  # fmt: skip
    site = flat_site(length=300, features=_features(ramp))
    fs, v0 = 500.0, 2.0
    model = LoaderModel(site=site, fs=fs)
    model.reset(x=4.0, y=0.0, heading=0.0, speed=v0)  # on the plateau (-20 .. 10 m)
    assert site.height(4.0, 0.0) == site.height(7.2, 0.0) == pytest.approx(rise, abs=1e-12)
    out = model.run(pedals(round(30.0 * fs)))
    x_end = out[-1, K.O_X]
    assert x_end > 40.0 and site.height(x_end, 0.0) == 0.0  # on flat ground again
    v1 = out[-1, K.O_SPEED]
    s = out[-1, K.O_ODOMETER]
    kinetic = 0.5 * MASS * (v1**2 - v0**2)
    budget = MASS * G * rise - P.rolling_resistance * MASS * G * s
    assert abs(kinetic - budget) <= 1e-3 * MASS * G * rise


def test_bucket_load_moves_the_mass_centre_and_pitches_nose_down():
    """5000 kg in the bucket 1.7 m ahead of the front axle: the front axle carries
    m_l g (L + e) / L more and the rear m_l g e / L less; on tyre springs of 2 k per
    axle the machine pitches nose down by (df - dr) / L (1 %: the gravity terms of the
    model's stiffness, about 0.4 % of the tyres' pitch stiffness, are left out of this
    hand computation). The mass centre moves to the mass-weighted mean position."""
    p = LoaderParameters(bucket_load=5000.0)
    rp, L, e, m_l = p.ride, p.ride.wheel_base, p.bucket_ahead, p.bucket_load
    k = 2 * rp.tyre_stiffness
    df, dr = m_l * G * (L + e) / L / k, -m_l * G * e / L / k
    np.testing.assert_allclose(p.static_pitch(), (df - dr) / L, rtol=0.01)
    loaded = p.loaded()
    a = (rp.machine_mass * rp.cg_to_front_axle - m_l * e) / (rp.machine_mass + m_l)
    np.testing.assert_allclose(loaded.cg_to_front_axle, a, rtol=1e-12)
    assert loaded.machine_mass == rp.machine_mass + m_l
    model = LoaderModel(p, site=flat_site(), fs=200.0)
    out = model.run(pedals(200))
    np.testing.assert_allclose(out[-1, K.O_ACC], -G * p.static_pitch(), rtol=1e-9)


def test_prescribed_speed_and_reverse():
    """A prescribed speed is reached within the drive's acceleration (150 kN / 17 t) and
    then held; in reverse the machine backs up (x decreases) at the reverse top speed
    at most (16 km/h)."""
    fs = 200.0
    model = LoaderModel(site=flat_site(), fs=fs)
    out = model.run(pedals(round(3 * fs), speed=5.0))
    up = P.tractive_force / MASS
    assert out[-1, K.O_SPEED] == 5.0
    assert np.max(np.diff(out[:, K.O_SPEED])) <= up / fs * (1 + 1e-12)
    model.reset()
    back = model.run(pedals(round(20 * fs), accelerator=1.0, direction=-1.0))
    assert back[-1, K.O_X] < -20.0
    assert back[-1, K.O_SPEED] < -0.9 * P.speed_reverse
    assert np.min(back[:, K.O_SPEED]) >= -P.speed_reverse


def test_machine_table_of_a_site_file():
    """The [machine] table: keys with their units; RideParameters by name; refusals."""
    p = loader_parameters_from({"bucket_load_kg": 2500, "articulation_max_deg": 35,
                                "tyre_stiffness": 1.2e6})  # fmt: skip
    assert p.bucket_load == 2500.0 and p.ride.tyre_stiffness == 1.2e6
    np.testing.assert_allclose(p.articulation_max, np.deg2rad(35.0))
    with pytest.raises(Exception, match=r"site.toml: \[machine\]: unknown key 'bucket'"):
        loader_parameters_from({"bucket": 1}, "site.toml: [machine]")
    with pytest.raises(Exception, match="speed_forward must be > 0"):
        loader_parameters_from({"speed_forward_km_h": 0}, "x")
    with pytest.raises(Exception, match="give a number"):
        loader_parameters_from({"wheel_power_w": "lots"}, "x")


def test_a_fast_turn_lifts_the_inner_front_wheel_where_the_statics_say():
    """The rear axle oscillates, so the front axle carries the whole lateral load
    transfer M a_y h / T (h: the mass centre of machine and cab, 1.361 m): the inner
    front wheel lifts, and the machine tips, at a_y = W_FL T / (M h) = 3.55 m/s^2 (its
    static load, tyre_contacts). Turning at steering 0.5 (R = 9.56 m) with the speed
    raised slowly (0.1 m/s^2, quasi-static): at 0.9 of that every wheel stays down;
    above 1.1 of it the machine rolls over (beyond the model's 15 deg)."""
    from loadersim.motion.ride_model import RideRangeError, tyre_contacts

    rp = RideParameters()
    _, _, _, load = tyre_contacts(rp)
    m = rp.machine_mass + rp.cab_mass
    h = (
        rp.machine_mass * rp.cg_height + rp.cab_mass * (rp.cab_floor_height + rp.cab_cg_height)
    ) / m
    a_lift = load[0] * rp.track / (m * h)
    np.testing.assert_allclose(a_lift, 3.55, atol=0.01)
    gamma = 0.5 * P.articulation_max
    radius = (LF + LR * np.cos(gamma)) / np.sin(gamma)
    fs = 200.0

    def turn(a_y):
        v_end = np.sqrt(a_y * radius)
        v = np.minimum(1.0 + 0.1 * np.arange(round(60 * fs)) / fs, v_end)
        ctl = pedals(len(v), steering=0.5)
        ctl[:, 4] = v
        model = LoaderModel(site=flat_site(length=400, width=400), fs=fs)
        model.reset(speed=1.0)
        return model.run(ctl)

    out = turn(0.9 * a_lift)
    assert np.all(out[-round(10 * fs) :, K.O_CONTACTS] == 7)
    with pytest.raises(RideRangeError, match="rolls"):
        turn(1.1 * a_lift)
