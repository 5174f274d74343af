"""Cross-check of the as-built mechanism with an independent MuJoCo model (issue 17).

The MuJoCo model (``loadersim.testing.crosscheck_assembly``) is built from the
assembly's joint centres and hinge axes alone. It shares with loadersim only the
configuration at a given s (assembly_forward's), which MuJoCo's own constraint
residual checks; its velocities and accelerations come from its own constraint
Jacobian and ``mj_jacDot``, its forces from ``mj_inverse`` projected on the
constraint null space. The measured figures below are mujoco 4.0.1's; nothing here
depends on MuJoCo's soft-constraint parameters (the projection removes them).
"""

from __future__ import annotations

import numpy as np
import pytest

import loadersim
from loadersim.mechanism.assembly_dynamics import assembly_loads
from test_assembly import _states, perturbed

pytest.importorskip("mujoco")

from loadersim.testing.crosscheck_assembly import MujocoAssembly

#: Seeded as-built assemblies: deviations N(0, 1.5 mm) per coordinate of every point,
#: N(0, 0.4 deg) of each hinge axis about y_r and z_r (the brief's 1-2 mm, 0.2-0.5 deg).
SEEDS = (101, 102, 103)
#: Loop closure in MuJoCo's model [m]: the solution is closed to 1e-14 m and MuJoCo
#: recomputes the sites through its kinematic tree (a few products of metre-sized
#: numbers, ~1e-16 m each); measured <= 7.3e-16 m with mujoco 4.0.1.
TOL_POS_M = 1e-13
#: Forces: 1e-9 of each array's peak or 1e-6 N (as tests/mechanism/test_crosscheck_mujoco.py):
#: both sides are exact up to the model's link masses (1e-10 kg, forces ~1e-9 N) and
#: rounding; measured <= 3.8e-12 (F) and 3.5e-11 (joints) of each sample's largest
#: component with mujoco 4.0.1.
RTOL_F = 1e-9
ATOL_F = 1e-6  # N


@pytest.fixture(scope="module")
def mech():
    return loadersim.Mechanism.reference()


@pytest.mark.parametrize("seed", SEEDS)
def test_mujoco_closes_the_as_built_loops_at_the_solution(mech, seed):
    asm = perturbed(mech, seed)
    model = MujocoAssembly(asm)
    # At the as-built reference lengths the solution is MuJoCo's qpos0 (R = I, rockers
    # at zero, slides at zero): both sides start from the same reference configuration.
    q = model.qpos_from_s(asm.reference_lengths)
    np.testing.assert_allclose(q, model.model.qpos0, rtol=0, atol=1e-14)
    s, sd, sdd = _states(mech, 8, seed)
    for x in zip(s, sd, sdd, strict=True):
        model.set_state(*x)
        assert model.constraint_residual() <= TOL_POS_M
        assert model.velocity_residual() <= 1e-13  # J_c qvel, rounding of a 9x11 SVD


@pytest.mark.parametrize("seed", SEEDS)
def test_mujoco_forces_are_the_as_built_loads(mech, seed):
    asm = perturbed(mech, seed)
    model = MujocoAssembly(asm)
    s, sd, sdd = _states(mech, 8, seed)
    loads = assembly_loads(asm, s, sd, sdd)
    for i, x in enumerate(zip(s, sd, sdd, strict=True)):
        model.set_state(*x)
        u, forces = model.joint_forces()
        np.testing.assert_allclose(u, loads.F[i], rtol=RTOL_F, atol=ATOL_F)
        for n in ("B1", "B2", "B3", "C4", "A2", "A3"):
            np.testing.assert_allclose(
                forces[n], getattr(loads, n)[i], rtol=RTOL_F, atol=ATOL_F, err_msg=n
            )
    # The as-built forces differ from the nominal's well beyond these bounds: the
    # comparison sees the deviations.
    nominal = loadersim.inverse_dynamics(mech, s, sd, sdd)
    assert np.abs(loads.F - nominal).max() > 1e3 * ATOL_F
