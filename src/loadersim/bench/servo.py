"""Benchmark of the servo loop (issue 6), each figure beside a plain Python baseline.

* ``Controller.step`` called from Python, microseconds per call, against the same
  law written the obvious way with NumPy (``np.interp`` and array arithmetic per
  call).
* The closed-loop simulation at 1 kHz control with 4 RK4 sub-steps, in plant steps
  (RK4 sub-steps, 4 dynamics evaluations each) per second, against the plain
  Python reference loop (:func:`loadersim.control.servo.simulate` with
  ``method="reference"``: Controller.step and NumPy forward dynamics per stage).

Numba compilation is excluded (one warm-up run first; the kernels are cached).
"""

from __future__ import annotations

import time

import numpy as np

from ..control.controller import ActuatorModel, Controller, Trajectory
from ..control.servo import fast_loop, simulate
from ..mechanism.geometry import Mechanism
from ._common import Measurement, timed

__all__ = ["run", "sine_plan"]


def sine_plan(mech: Mechanism, duration_s: float, fs: float = 1000.0) -> Trajectory:
    """roll = 0.05 sin(pi t), pitch = 0.04 sin(1.3 pi t) [rad], sampled at ``fs`` [Hz],
    mapped to the actuators."""
    t = np.arange(round(duration_s * fs) + 1) / fs
    a = np.array([0.05, 0.04])
    w = 2 * np.pi * np.array([0.5, 0.65])
    ph = np.outer(t, w)
    return Trajectory.from_angles(
        mech, t, a * np.sin(ph), a * w * np.cos(ph), -a * w**2 * np.sin(ph)
    )


class _NumpyStep:
    """Baseline: the PD + feed-forward law of Controller.step written with NumPy."""

    def __init__(self, ctl: Controller):
        p = ctl.plan
        self.t, self.s, self.sd, self.ff = p.t, p.s, p.sd, ctl.ff
        self.kp, self.kd = ctl.kp, ctl.kd

    def step(self, t, s, sd):
        s_des = np.array([np.interp(t, self.t, self.s[:, j]) for j in range(2)])
        sd_des = np.array([np.interp(t, self.t, self.sd[:, j]) for j in range(2)])
        ff = np.array([np.interp(t, self.t, self.ff[:, j]) for j in range(2)])
        return ff + self.kp * (s_des - np.asarray(s)) + self.kd * (sd_des - np.asarray(sd))


def _per_call(fn, n: int) -> float:
    """Best of 3 mean wall time of ``fn(t, s, sd)`` over n calls [s]."""
    ts = np.arange(n) * 1e-3
    s = (0.5, 0.555)
    sd = (0.01, -0.02)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for t in ts:
            fn(t, s, sd)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def run(quick: bool = False, smoke: bool = False) -> list[Measurement]:
    """Controller.step and closed-loop steps/s (quick: shorter runs, a few seconds).

    ``smoke``: as ``quick`` (the test suite's smoke test, tests/bench)."""
    quick = quick or smoke
    mech = Mechanism.reference()
    dur = 2.0 if quick else 10.0
    plan = sine_plan(mech, dur)
    ctl = Controller.from_bandwidth(mech, 5.0, 1.0, plan=plan)
    n = 20_000 if quick else 200_000
    t_step = _per_call(ctl.step, n)
    t_np = _per_call(_NumpyStep(ctl).step, n // 10)
    rows = [
        Measurement(
            "Controller.step from Python, time per call",
            t_step,
            "s",
            baseline="the same law with NumPy per call (np.interp, array arithmetic)",
            baseline_value=t_np,
            goal="<= 10 us per call",
            note=f"{1e6 * t_step:.3g} us/call (NumPy baseline {1e6 * t_np:.3g} us/call); "
            "plain floats and a list of plan rows, linear interpolation in the plan",
        )
    ]
    act = ActuatorModel(lag_hz=30.0)
    sub = 4
    simulate(mech, plan, ctl, actuator=act, substeps=sub, duration_s=0.01)  # compile/load
    t_fast = timed(lambda: simulate(mech, plan, ctl, actuator=act, substeps=sub), repeat=7)
    steps = round(dur * ctl.fs) * sub
    dur_ref = 0.02 if quick else 0.1
    t_ref = timed(
        lambda: simulate(
            mech, plan, ctl, actuator=act, substeps=sub, duration_s=dur_ref, method="reference"
        ),
        repeat=1,
    )
    steps_ref = round(dur_ref * ctl.fs) * sub
    rate = steps / t_fast
    rows.append(
        Measurement(
            f"closed loop, 1 kHz control x {sub} RK4 sub-steps, {dur:g} s simulated",
            rate,
            "steps/s",
            baseline=f"plain Python reference loop (method='reference'), {dur_ref:g} s simulated",
            baseline_value=steps_ref / t_ref,
            goal=">= 1e6 plant steps/s",
            note=(
                f"a step = one RK4 sub-step (4 dynamics evaluations); "
                f"{rate / sub:.3g} control periods/s = {rate / sub / ctl.fs:.0f}x real time; "
                "includes setup (checks, feed-forward of the 1 kHz plan, result); "
                "30 Hz force lag; best of 7"
            ),
        )
    )
    # The compiled loop alone: the same run without simulate()'s vectorised setup
    # (checks, feed-forward of the whole plan, initial state) and result assembly.
    run_ctl = ctl.copy()
    run_ctl.set_plan(plan)
    n_ctrl = round(dur * ctl.fs)
    noise = np.zeros((n_ctrl + 1, 4))
    y0 = np.concatenate([plan.s[0], plan.sd[0], run_ctl.ff[0]])
    t_loop = timed(
        lambda: fast_loop(mech, run_ctl, act, noise, np.zeros(4), n_ctrl, sub, False, y0),
        repeat=7,
    )
    rows.append(
        Measurement(
            f"compiled closed loop alone, 1 kHz x {sub} RK4 sub-steps, {dur:g} s simulated",
            steps / t_loop,
            "steps/s",
            baseline="plain Python reference loop (as above)",
            baseline_value=steps_ref / t_ref,
            goal=">= 1e6 plant steps/s",
            note=f"{steps / t_loop / sub / ctl.fs:.0f}x real time",
        )
    )
    return rows
