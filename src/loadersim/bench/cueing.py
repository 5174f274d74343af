"""Benchmark of model-predictive cueing: one MPC step's QP, warm-started and cold.

The default ride (180 s at 200 Hz; ``quick``: 10 s) planned with the default MPC
(10 ms steps, a horizon of 25): each step's QP is solved by the planner's solver (warm
start from the previous solution) and, set to the same data, by a second solver with
warm starting off (cold), in the same run. The goal (issue 16): p99 of the warm solve
<= 1 ms and its mean <= 0.3 ms, so that the MPC runs in the live loop at 200 Hz or more.
A solve is the wall time of ``CueingQP.solve`` (OSQP's ``solve`` with its Python
wrapper); the update before it (new values of P and A: OSQP refactorises) and the whole
step (linearisation, update, solve, the certificate) are reported beside it.
"""

from __future__ import annotations

import time

import numpy as np

from ..mechanism.geometry import Mechanism
from ..motion.ride import generate
from ..planning.mpc import MPCCueing, mpc_steps
from ..planning.mpc_qp import CueingQP
from ..planning.options import PlanOptions
from ._common import Measurement

__all__ = ["run"]


def _steps(quick: bool) -> dict:
    """Per-step wall times [s] and OSQP iterations, warm and cold, over the ride."""
    mech = Mechanism.reference()
    log = generate(duration=10.0 if quick else 180.0)
    opts = PlanOptions(cueing="mpc")
    fs = (log.t.size - 1) / (log.t[-1] - log.t[0])
    m = mpc_steps(fs, opts.mpc_dt)
    cue = MPCCueing(mech, m / fs, opts, samples=m)
    cold = CueingQP(
        cue.n, cue.dt, cue._bounds, cue._weights, {**cue._settings, "warm_starting": False}
    )
    w = log.omega[:, :2]
    n = w.shape[0]
    ahead = m * np.arange(1, cue.n + 1)
    keys = ("warm", "cold", "update", "step", "it_warm", "it_cold", "c_warm", "c_cold")
    out = {k: [] for k in keys}
    for k in range(0, n, m):
        ref = w[np.minimum(k + ahead, n - 1)]
        t0 = time.perf_counter()
        lin = cue.linearise(cue.x[:2], cue.x[2:])
        cue.qp.update(lin, cue.x, ref)
        t1 = time.perf_counter()
        res = cue.qp.solve()
        t2 = time.perf_counter()
        a = cue.choose(res)
        t3 = time.perf_counter()
        cold.update(lin, cue.x, ref)
        t4 = time.perf_counter()
        rc = cold.solve()
        t5 = time.perf_counter()
        cue.advance(a, 1.0 / fs, m)
        out["update"].append(t1 - t0)
        out["warm"].append(t2 - t1)
        out["step"].append(t3 - t0)
        out["cold"].append(t5 - t4)
        out["it_warm"].append(res.info.iter)
        out["it_cold"].append(rc.info.iter)
        out["c_warm"].append(res.info.solve_time)  # OSQP's own clock, its C code only
        out["c_cold"].append(rc.info.solve_time)
    out = {k: np.asarray(v, dtype=float) for k, v in out.items()}
    out["label"] = f"{log.t[-1] - log.t[0]:.0f} s ride, N = {cue.n}, dt = {cue.dt * 1e3:g} ms"
    out["counts"] = cue.counts
    return out


def run(quick: bool = False, smoke: bool = False) -> list[Measurement]:
    """The QP of each MPC step over the default ride, warm and cold (``quick``: 10 s).

    ``smoke``: as ``quick`` (the test suite's smoke test, tests/bench)."""
    quick = quick or smoke
    r = _steps(quick)
    warm, cold, lab = r["warm"], r["cold"], r["label"]
    iters = f"iterations: mean {r['it_warm'].mean():.1f} warm, {r['it_cold'].mean():.1f} cold"
    c = r["counts"]
    return [
        Measurement(
            name=f"MPC solve, mean ({warm.size} steps)",
            value=warm.mean(),
            unit="s",
            baseline="the same QPs solved cold (no warm start)",
            baseline_value=cold.mean(),
            goal="mean <= 0.3 ms",
            note=f"{lab}; {iters}; OSQP's own solve_time (C only): mean "
            f"{r['c_warm'].mean() * 1e3:.3f} ms warm, {r['c_cold'].mean() * 1e3:.3f} ms cold",
        ),
        Measurement(
            name="MPC solve, p99",
            value=float(np.percentile(warm, 99)),
            unit="s",
            baseline="the same QPs solved cold, p99",
            baseline_value=float(np.percentile(cold, 99)),
            goal="p99 <= 1 ms",
            note=f"max {warm.max() * 1e3:.3f} ms warm, {cold.max() * 1e3:.3f} ms cold; OSQP's "
            f"own p99 {np.percentile(r['c_warm'], 99) * 1e3:.3f} ms warm, "
            f"{np.percentile(r['c_cold'], 99) * 1e3:.3f} ms cold",
        ),
        Measurement(
            name="MPC update (P, A values; OSQP refactorises), mean",
            value=r["update"].mean(),
            unit="s",
            note=f"p99 {np.percentile(r['update'], 99) * 1e3:.3f} ms; linearisation included",
        ),
        Measurement(
            name="MPC whole step (linearise, update, solve, certify), mean",
            value=r["step"].mean(),
            unit="s",
            note=f"p99 {np.percentile(r['step'], 99) * 1e3:.3f} ms; solves {c['solves']}, "
            f"held {c['fallbacks']}, braked {c['brakes']}",
        ),
    ]
