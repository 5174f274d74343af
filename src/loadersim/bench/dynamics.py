"""Benchmark of the inverse dynamics (issue 3) against MuJoCo, in the same process.

Three costs of the same actuator forces:

* :func:`loadersim.mechanism.dynamics.inverse_dynamics` on 10^6 states (lengths, rates and
  accelerations), with the position and rate kinematics it needs;
* MuJoCo's engine call alone: ``mj_inverse`` on the closed-chain model of
  :mod:`loadersim.testing.crosscheck`, repeated on a state already made consistent with
  the loop closure (a lower bound on what any MuJoCo-based pipeline costs);
* MuJoCo's whole per-state pipeline in Python: joint positions from the loop
  closure (``qpos_from_s``), velocities and accelerations made consistent
  (``set_state``: SVD of the constraint Jacobian, ``mj_jacDot``), ``mj_inverse``
  and the null-space projection.

MuJoCo runs on fewer states and is reported per state; the largest relative
disagreement of the forces on those states is reported beside it, so the figures
compare solutions of the same problem. Without ``mujoco`` installed those rows are
reported as skipped.
"""

from __future__ import annotations

import numpy as np

from ..mechanism.dynamics import ActuatorPartInertia, LinkInertia, RockerInertia, inverse_dynamics
from ..mechanism.geometry import Mechanism
from ._common import Measurement, timed

__all__ = ["run", "sample_states"]


def sample_states(mech: Mechanism, n: int, seed: int = 0):
    """n seeded states (s, s_dot, s_ddot), each shape (n, 2), inside the workspace.

    (roll, pitch) uniform in +-0.6 of the paper's measured ranges (12.6 deg x 10.6
    deg peak to peak), mapped by the inverse position problem; rates ~ N(0, 0.5 m/s)
    and accelerations ~ N(0, 5 m/s^2), the size of the actuator limits and of the
    paper's measured accelerations.
    """
    rng = np.random.default_rng(seed)
    half = 0.6 * np.deg2rad([12.6, 10.6])
    s = mech.inverse(rng.uniform(-half, half, size=(n, 2)))
    return s, rng.normal(0.0, 0.5, (n, 2)), rng.normal(0.0, 5.0, (n, 2))


def _skipped(name: str, why: str) -> Measurement:
    return Measurement(name, float("nan"), "states/s", note=f"skipped: {why}")


def run(quick: bool = False, smoke: bool = False) -> list[Measurement]:
    """Inverse dynamics of 10^6 states (2 * 10^4 with ``quick``) beside MuJoCo's per-state cost.

    ``smoke``: as ``quick`` (the test suite's smoke test, tests/bench)."""
    quick = quick or smoke
    mech = Mechanism.reference()
    n = 20_000 if quick else 1_000_000
    n_mj = 200 if quick else 2_000
    s, sd, sdd = sample_states(mech, n)
    rows = _our_rows(mech, s, sd, sdd, quick)
    try:
        import mujoco  # noqa: F401  (optional, test-only dependency)

        from ..testing.crosscheck import MujocoPlatform  # noqa: F401
    except ImportError:
        rows.append(_skipped("MuJoCo mj_inverse alone", "mujoco is not installed"))
        rows.append(_skipped("MuJoCo per-state pipeline", "mujoco is not installed"))
        return rows
    return rows + _mujoco_rows(mech, (s, sd, sdd), n_mj, quick, ours=rows[0].value)


def _our_rows(mech: Mechanism, s, sd, sdd, quick: bool) -> list[Measurement]:
    """Rates [states/s] of :func:`inverse_dynamics` on the states (each (n, 2)), with links too."""
    n = len(s)
    t_ours = timed(lambda: inverse_dynamics(mech, s, sd, sdd), repeat=2 if quick else 3)
    ours = n / t_ours
    rows = [
        Measurement(
            f"inverse dynamics (paper model), {n:.0e} states",
            ours,
            "states/s",
            goal=">= 5x mj_inverse alone, >= 100x MuJoCo pipeline",
            note="closed-form kinematics + Eq. 3.7 in components, blocks of 8192 states",
        )
    ]
    links = LinkInertia(
        rocker2=RockerInertia(12.0, [0.02, -0.40, 0.20], np.diag([0.5, 0.3, 0.25])),
        rocker3=RockerInertia(9.0, [-0.01, 0.40, 0.18], np.diag([0.4, 0.2, 0.22])),
        cylinder1=ActuatorPartInertia(6.0, 0.15, 0.05),
        piston1=ActuatorPartInertia(3.0, 0.20, 0.02),
        cylinder4=ActuatorPartInertia(5.0, 0.12, 0.04),
        piston4=ActuatorPartInertia(2.5, 0.18, 0.015),
    )
    t_links = timed(
        lambda: inverse_dynamics(mech, s, sd, sdd, links=links), repeat=2 if quick else 3
    )
    rows.append(
        Measurement(
            "inverse dynamics with all six link masses",
            n / t_links,
            "states/s",
            baseline="the paper's platform-only model, same run",
            baseline_value=ours,
            note="the cost of LinkInertia (rockers, cylinders, pistons)",
        )
    )
    return rows


def _mujoco_rows(mech: Mechanism, states, n_mj: int, quick: bool, ours: float):
    """MuJoCo's per-state costs on the first ``n_mj`` of ``states`` (s, sd, sdd; (n, 2) each).

    ``ours`` is the rate [states/s] of :func:`inverse_dynamics` they are compared with.
    """
    import mujoco

    from ..testing.crosscheck import MujocoPlatform

    s, sd, sdd = states
    platform = MujocoPlatform(mech)
    m, d = platform.model, platform.data
    platform.set_state(s[0], sd[0], sdd[0])

    def engine():
        for _ in range(n_mj):
            mujoco.mj_inverse(m, d)

    t_engine = timed(engine, repeat=3) / n_mj
    F_mj = np.empty((n_mj, 2))

    def pipeline():
        for i in range(n_mj):
            F_mj[i] = platform.actuator_forces(s[i], sd[i], sdd[i])

    t_pipe = timed(pipeline, repeat=1 if quick else 2) / n_mj
    F = inverse_dynamics(mech, s[:n_mj], sd[:n_mj], sdd[:n_mj])
    abs_err = float(np.abs(F - F_mj).max())
    big = np.abs(F_mj) > 1.0
    rel_err = float(np.max(np.abs(F - F_mj)[big] / np.abs(F_mj)[big]))
    return [
        Measurement(
            "inverse dynamics vs MuJoCo mj_inverse alone",
            ours,
            "states/s",
            baseline=(
                f"mujoco {mujoco.__version__} mj_inverse on one consistent state, "
                f"{n_mj} calls from Python: {t_engine * 1e6:.2f} us/state"
            ),
            baseline_value=1.0 / t_engine,
            goal=">= 5x",
        ),
        Measurement(
            "inverse dynamics vs MuJoCo per-state pipeline",
            ours,
            "states/s",
            baseline=(
                f"qpos_from_s + set_state + mj_inverse + projection, {n_mj} states: "
                f"{t_pipe * 1e6:.1f} us/state"
            ),
            baseline_value=1.0 / t_pipe,
            goal=">= 100x",
            note=(
                f"on those states: max |F - F_mujoco| = {abs_err:.1e} N, "
                f"max relative = {rel_err:.1e} (|F| > 1 N)"
            ),
        ),
    ]
