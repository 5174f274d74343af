"""The safety supervisor and its envelope (loadersim.live.supervisor, loadersim.live.envelope).

Every test asserts the limits directly on the commands, whatever was wished: strokes,
speeds and accelerations of the design (src/loadersim/data/reference.toml: strokes
[0.35, 0.65] and [0.47, 0.67] m, 1 m/s, 20 m/s^2), and the consistency of the command
sequence (x_k - x_(k-1) = h (v_(k-1) + v_k) / 2, |v_k - v_(k-1)| <= a_max h).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from loadersim.live.envelope import envelope
from loadersim.live.supervisor import (
    ESTOP,
    FADING,
    FLAG_LIMITED,
    FLAG_NO_TARGET,
    PARKED,
    RAMP_ACCEL_FRACTION,
    RAMP_SPEED_FRACTION,
    RUNNING,
    STARTING,
    Supervisor,
)

H = 1e-3  # 1 kHz, the default loop
#: Rounding slack of the limit checks: the envelope clamps to the limits exactly, the
#: products h (v + u) / 2 round in the last bit of metre-sized numbers.
EPS = 1e-12


def check_commands(mech, cmds, h=H):
    """cmds (n, 6): s1, s4, sd1, sd4, sdd1, sdd4 of consecutive cycles: inside every limit."""
    st, vmax, amax = mech.stroke, mech.speed_max, mech.accel_max
    s, v, a = cmds[:, 0:2], cmds[:, 2:4], cmds[:, 4:6]
    assert np.all(np.isfinite(cmds))
    assert np.all(s >= st[:, 0] - EPS) and np.all(s <= st[:, 1] + EPS)
    assert np.all(np.abs(v) <= vmax * (1 + EPS))
    assert np.all(np.abs(a) <= amax * (1 + EPS))
    assert np.all(np.abs(np.diff(v, axis=0)) <= amax * h * (1 + 1e-9))
    assert np.all(np.abs(np.diff(s, axis=0)) <= vmax * h * (1 + 1e-9))


def test_envelope_keeps_the_limits_whatever_is_wished(rng):
    """Seeded random wishes: NaN, inf, 1e300, jumps, too fast, too far, and a sine."""
    lo, hi, vmax, amax = 0.35, 0.65, 1.0, 20.0
    bad = [math.nan, math.inf, -math.inf, 1e300, -1e300]
    for trial in range(20):
        x, v = 0.5, 0.0
        f = 1.0 + trial % 5
        for k in range(2000):
            r = rng.random()
            if r < 0.2:
                w = rng.uniform(0, 1), rng.uniform(-5, 5), rng.uniform(-100, 100)
            elif r < 0.3:
                w = (bad[k % 5], 0.0, 0.0) if r < 0.25 else (0.5, bad[k % 5], bad[(k + 1) % 5])
            else:
                ph = 2 * math.pi * f * k * H
                w = 0.5 + 0.2 * math.sin(ph), 0.4 * math.pi * f * math.cos(ph), 0.0
            x1, u, a, _, infeasible = envelope(x, v, *w, lo, hi, vmax, amax, H, True)
            assert not infeasible
            assert lo <= x1 <= hi and abs(u) <= vmax and abs(a) <= amax
            assert abs(u - v) <= amax * H * (1 + 1e-9) and abs(x1 - x) <= vmax * H * (1 + 1e-9)
            # It can always still stop before either end (the braking condition, to rounding).
            assert x1 + max(u, 0) ** 2 / (2 * amax) <= hi + 1e-12
            assert x1 - max(-u, 0) ** 2 / (2 * amax) >= lo - 1e-12
            x, v = x1, u


def test_a_feasible_wish_passes_bit_for_bit():
    lo, hi, vmax, amax = 0.35, 0.65, 1.0, 20.0
    x, v = 0.5, 0.0
    for k in range(1, 3000):
        ph = 2 * math.pi * 0.5 * k * H
        xt, vt, at = 0.5 + 0.05 * math.sin(ph), 0.05 * math.pi * math.cos(ph), 0.0
        x1, u, a, limited, _ = envelope(x, v, xt, vt, at, lo, hi, vmax, amax, H, True)
        if k > 1:  # the first step from rest jumps in velocity by 0.16 m/s: followed
            assert (x1, u, a, limited) == (xt, vt, at, False)
        x, v = xt, vt


def test_approaching_an_end_of_stroke_brakes_in_time():
    """A wish running at the speed limit through the end: the command stops short of it,
    decelerating at no more than a_max; stopping from 1 m/s at 20 m/s^2 takes 25 mm."""
    lo, hi, vmax, amax = 0.35, 0.65, 1.0, 20.0
    x, v, xs, vs = 0.55, 1.0, [], []
    for k in range(400):
        xt = 0.55 + 1.0 * (k + 1) * H
        x, v, _a, _, _ = envelope(x, v, xt, 1.0, 0.0, lo, hi, vmax, amax, H, True)
        xs.append(x)
        vs.append(v)
    assert max(xs) <= hi and vs[-1] == 0.0
    # It braked late, not early: it reached within 1 mm of the end.
    assert max(xs) > hi - 1e-3
    k_brake = next(i for i, u in enumerate(vs) if u < 1.0)
    assert xs[k_brake] == pytest.approx(hi - 0.025, abs=1.1e-3)  # v^2 / (2 a_max) = 25 mm


def test_start_up_and_shut_down_within_the_ramp_limits(mech):
    park = mech.stroke[:, 0] + np.array([0.05, 0.03])
    sv = Supervisor(mech, 1000.0, park=park)
    sv.begin()
    assert sv.state == STARTING
    cmds, states = [], []
    for _k in range(20000):
        sv.step(None)
        cmds.append(sv.out[:6].copy())
        states.append(sv.state)
        if sv.state == RUNNING and states.count(RUNNING) > 100:
            sv.stop("end")
        if sv.state == PARKED:
            break
    cmds, states = np.array(cmds), np.array(states)
    check_commands(mech, cmds)
    # The ramps' peaks are within their fractions of the limits (the quintic's peaks, checked
    # on 401 points when its duration is chosen; 1 % for the points between).
    assert np.all(np.abs(cmds[:, 2:4]) <= 1.01 * RAMP_SPEED_FRACTION * mech.speed_max)
    assert np.all(np.abs(cmds[:, 4:6]) <= 1.01 * RAMP_ACCEL_FRACTION * mech.accel_max)
    assert np.allclose(cmds[-1, :2], park, atol=1e-9) and np.allclose(cmds[-1, 2:6], 0, atol=1e-9)
    n_start = int((states == STARTING).sum())
    # Analytic: the quintic's peak speed is 1.875 d / T, its peak acceleration
    # 5.774 d / T^2; actuator 1 moves d = 0.1 m: T = 1.875 * 0.1 / 0.25 = 0.75 s (the speed
    # binds; the acceleration would need sqrt(5.774 * 0.1 / 2) = 0.54 s).
    assert n_start * 1e-3 == pytest.approx(0.75, abs=2e-3)
    assert FADING in states


def test_emergency_stop_brakes_at_the_limit_and_holds(mech):
    sv = Supervisor(mech, 1000.0)
    sv.begin()
    while sv.state != RUNNING:
        sv.step(None)
    target = np.zeros(15)
    target[14] = 1.0
    cmds = []
    for k in range(300):  # actuator 4 moving at 0.3 m/s, then an e-stop at k = 200
        s4 = sv.neutral[1] + 0.3 * (k + 1) * 1e-3 * min(k, 100) / 100
        target[6:12] = sv.neutral[0], s4, 0.0, 0.3 * min(k, 100) / 100, 0.0, 0.0
        if k == 200:
            sv.emergency_stop("test")
        sv.step(target if sv.state == RUNNING else None)
        cmds.append(sv.out[:6].copy())
    cmds = np.array(cmds)
    check_commands(mech, cmds)
    assert sv.state == ESTOP
    v = cmds[200:, 3]
    # From ~0.3 m/s at 20 m/s^2: standstill within 0.3 / 20 = 15 ms (+ one cycle).
    assert np.all(v[16:] == 0.0) and np.ptp(cmds[220:, 1]) == 0.0
    assert np.all(np.abs(np.diff(cmds[199:217, 3])) <= 20.0 * 1e-3 * (1 + 1e-9))


def test_a_target_outside_the_workspace_is_braked_and_flagged(mech):
    sv = Supervisor(mech, 1000.0)
    sv.begin()
    while sv.state != RUNNING:
        sv.step(None)
    bad = np.full(15, np.nan)
    bad[14] = 0.0
    flags = [sv.step(bad) for _ in range(10)]
    assert all(f & FLAG_NO_TARGET for f in flags) and sv.counters["no_target"] == 10
    ok = np.zeros(15)
    ok[6:8], ok[14] = sv.neutral + 0.01, 1.0  # a 10 mm jump: followed, flagged as limited
    assert sv.step(ok) & FLAG_LIMITED
