"""Inverse and forward dynamics (Eqs. 3.6-3.7), by property.

Expected values and where they come from:

* Eq. 3.7 as printed (with R I_p R^T), evaluated with the public Jacobians of
  :mod:`loadersim.mechanism.differential` (themselves checked against finite differences and
  MuJoCo): the fast component kernel must reproduce it.
* Energy: along analytic trajectories q(t) = q0 + sum A sin(w t + phi), the power the
  actuators deliver equals d/dt (T + V), T and V written from positions and rigid-body
  velocities only, and differentiated by an 8th-order central difference in t.
* Statics: the paper (section 2) says the actuators carry none of the cab's weight at
  the middle position.
* Forward dynamics: the inverse of inverse dynamics; M from the virtual work is
  symmetric positive definite.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q
from loadersim import InputError, WorkspaceError
from loadersim.errors import DesignError
from loadersim.mechanism.differential import (
    accelerations_from_epsilon,
    jacobian_omega,
    jacobian_v,
    platform_motion,
    rates_from_omega,
)
from loadersim.mechanism.dynamics import (
    ActuatorPartInertia,
    Friction,
    LinkInertia,
    RockerInertia,
    actuator_power,
    actuator_space_dynamics,
    force_split,
    forward_dynamics,
    inverse_dynamics,
    mass_matrix,
)
from loadersim.mechanism.kinematics import forward, inverse

G = 9.81

#: A plausible set of link masses (steel rockers of ~10 kg, cylinders and pistons of a
#: few kg), off-centre and with products of inertia, so that no term vanishes by symmetry.
LINKS = LinkInertia(
    rocker2=RockerInertia(
        12.0, [0.02, -0.40, 0.20], [[0.5, 0.01, 0.02], [0.01, 0.3, 0.03], [0.02, 0.03, 0.25]]
    ),
    rocker3=RockerInertia(9.0, [-0.01, 0.40, 0.18], [[0.4, 0, 0], [0, 0.2, 0.01], [0, 0.01, 0.22]]),
    cylinder1=ActuatorPartInertia(6.0, 0.15, 0.05),
    piston1=ActuatorPartInertia(3.0, 0.20, 0.02),
    cylinder4=ActuatorPartInertia(5.0, 0.12, 0.04),
    piston4=ActuatorPartInertia(2.5, 0.18, 0.015),
)


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(b).max()


@pytest.fixture
def states(mech, rng):
    """200 seeded states inside the workspace; rates and accelerations of the size of
    the actuator limits (1 m/s) and the paper's measured accelerations (4.5 m/s^2)."""
    n = 200
    s = mech.inverse(random_q(mech, rng, n))
    sd = rng.normal(0.0, 0.5, (n, 2))
    sdd = rng.normal(0.0, 5.0, (n, 2))
    return s, sd, sdd


# ---------------------------------------------------------------------- Eq. 3.7


def _eq_3_7(mech, s, sd, sdd):
    """Eq. 3.7 literally: m J_v^T (a - g) + J_w^T (I eps + omega x I omega), I = R I_p R^T."""
    pm = platform_motion(mech, s, sd, sdd)
    R = forward(mech, s).R
    I = R @ mech.inertia @ np.swapaxes(R, -1, -2)  # noqa: E741
    g = np.array([0.0, 0.0, -G])
    Jv, Jw = jacobian_v(mech, s), jacobian_omega(mech, s)
    Iw = np.einsum("nij,nj->ni", I, pm.omega)
    torque = np.einsum("nij,nj->ni", I, pm.epsilon) + np.cross(pm.omega, Iw)
    return np.einsum("nji,nj->ni", Jv, mech.mass * (pm.a_Ok - g)) + np.einsum(
        "nji,nj->ni", Jw, torque
    )


def test_matches_eq_3_7_as_printed(mech, states):
    # Same equations, different arithmetic (einsum/Jacobians vs components): rounding
    # of forces up to ~1e5 N, ~1e-13 relative; 1e-11 leaves margin.
    F = inverse_dynamics(mech, *states)
    assert _rel(F, _eq_3_7(mech, *states)) <= 1e-11


def test_inertia_in_base_axes_is_R_Ip_RT(mech, states):
    """The paper prints R I_p R; only R I_p R^T is the tensor in base axes.

    With a non-diagonal I_p the two differ; inverse dynamics agrees with Eq. 3.7
    written with R^T and not with the misprint (the difference is ~10 % of the
    inertia torque here, far above rounding).
    """
    d = mech.to_dict()
    d["platform"]["inertia_kg_m2"] = [
        [283.0, 30.0, -20.0],
        [30.0, 301.0, 15.0],
        [-20.0, 15.0, 243.0],
    ]
    m2 = type(mech).from_dict(d)
    s, sd, sdd = states
    F = inverse_dynamics(m2, s, sd, sdd)
    assert _rel(F, _eq_3_7(m2, s, sd, sdd)) <= 1e-11
    pm = platform_motion(m2, s, sd, sdd)
    R = forward(m2, s).R
    I_bad = R @ m2.inertia @ R
    Iw = np.einsum("nij,nj->ni", I_bad, pm.omega)
    torque = np.einsum("nij,nj->ni", I_bad, pm.epsilon) + np.cross(pm.omega, Iw)
    F_bad = np.einsum(
        "nji,nj->ni", jacobian_v(m2, s), m2.mass * (pm.a_Ok - np.array([0.0, 0.0, -G]))
    )
    F_bad += np.einsum("nji,nj->ni", jacobian_omega(m2, s), torque)
    assert _rel(F_bad, F) > 1e-6


# ---------------------------------------------------------------------- energy


def _trajectory(mech, rng, t):
    """q(t) = q0 + sum_k A_k sin(w_k t + phi_k), its exact derivatives, and s, s_dot, s_ddot.

    Three harmonics per angle, 0.3-3 Hz (the paper's band reaches 8 Hz, but the
    amplitudes are workspace-limited); |q| stays below 0.17 rad, inside the strokes.
    """
    q0 = rng.uniform(-0.05, 0.05, 2)
    A = rng.uniform(0.005, 0.035, (3, 2))
    w = 2 * np.pi * rng.uniform(0.3, 3.0, (3, 2))
    ph = rng.uniform(0, 2 * np.pi, (3, 2))
    arg = w * t[:, None, None] + ph
    q = q0 + np.sum(A * np.sin(arg), axis=1)
    qd = np.sum(A * w * np.cos(arg), axis=1)
    qdd = -np.sum(A * w**2 * np.sin(arg), axis=1)
    s = inverse(mech, q)
    cr, sr = np.cos(q[:, 0]), np.sin(q[:, 0])
    sd = rates_from_omega(mech, s, np.stack([qd[:, 0], qd[:, 1] * cr], axis=-1))
    # eps_x = roll_ddot, eps_y = pitch_ddot cos(roll) - roll_dot pitch_dot sin(roll).
    eps = np.stack([qdd[:, 0], qdd[:, 1] * cr - qd[:, 0] * qd[:, 1] * sr], axis=-1)
    sdd = accelerations_from_epsilon(mech, s, sd, eps)
    return s, sd, sdd


def _cross2(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _energy(mech, s, sd, links=None):
    """T + V [J] from positions and rigid-body velocities (no virtual work, no Jacobian^T)."""
    pose = forward(mech, s)
    P = pose.points
    pm = platform_motion(mech, pose, sd)
    R = pose.R
    I = R @ mech.inertia @ np.swapaxes(R, -1, -2)  # noqa: E741
    w, v = pm.omega, pm.v_Ok
    T = 0.5 * mech.mass * np.sum(v * v, -1) + 0.5 * np.einsum("ni,nij,nj->n", w, I, w)
    ref = mech.points
    V = mech.mass * G * (P["Ok"][:, 2] - ref["Ok"][2])
    if links is None:
        return T + V

    def point_velocity(name):
        return v + np.cross(w, P[name] - P["Ok"])

    psd = {}
    for rk, pivot, tip in ((links.rocker2, "A2", "B2"), (links.rocker3, "A3", "B3")):
        r = (P[tip] - P[pivot])[:, 1:]
        r0 = (ref[tip] - ref[pivot])[1:]
        psd[pivot] = _cross2(r, point_velocity(tip)[:, 1:]) / np.sum(r * r, -1)
        cos, sin = r @ r0 / (r0 @ r0), _cross2(np.broadcast_to(r0, r.shape), r) / (r0 @ r0)
        c0 = (rk.centre - ref[pivot])[1:]
        rcz = sin * c0[0] + cos * c0[1]  # z of the rotated centre, from the pivot
        J = rk.inertia[0, 0] + rk.mass * (c0 @ c0)
        T = T + 0.5 * J * psd[pivot] ** 2
        V = V + rk.mass * G * (rcz - (rk.centre[2] - ref[pivot][2]))
    v_C4 = np.zeros_like(v)
    rc4 = (P["C4"] - P["A2"])[:, 1:]
    v_C4[:, 1], v_C4[:, 2] = -psd["A2"] * rc4[:, 1], psd["A2"] * rc4[:, 0]
    legs = (
        ("A1", "B1", point_velocity("B1"), sd[:, 0], links.cylinder1, links.piston1),
        ("A4", "C4", v_C4, sd[:, 1], links.cylinder4, links.piston4),
    )
    for base, tip, vP, sdi, cyl, pis in legs:
        d = P[tip] - P[base]
        length = np.linalg.norm(d, axis=-1)
        e = d / length[:, None]
        ed = (vP - sdi[:, None] * e) / length[:, None]
        wl2 = np.sum(np.cross(e, ed) ** 2, -1)  # |leg angular velocity|^2
        # Cylinder: centre A + d e; piston: centre A + (s - d) e.
        vc = cyl.distance * ed
        T = T + 0.5 * cyl.mass * np.sum(vc * vc, -1) + 0.5 * cyl.inertia * wl2
        V = V + cyl.mass * G * (P[base][:, 2] + cyl.distance * e[:, 2])
        lever = length - pis.distance
        vc = sdi[:, None] * e + lever[:, None] * ed
        T = T + 0.5 * pis.mass * np.sum(vc * vc, -1) + 0.5 * pis.inertia * wl2
        V = V + pis.mass * G * (P[base][:, 2] + lever * e[:, 2])
    return T + V


#: 8th-order central difference of a first derivative.
_FD8 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])


@pytest.mark.parametrize("links", [None, LINKS], ids=["platform", "with-links"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_power_balance_along_smooth_trajectories(mech, seed, links):
    """sum_i F_i s_dot_i = d/dt (T + V) (acceptance: <= 1e-8 relative).

    d/dt by an 8th-order central difference with h = 1e-3 s: truncation ~
    h^8 |E^(9)| / 630 with |E^(9)| <~ E w^9 ~ 1e4 J (19 rad/s)^9, ~1e-11 W; rounding
    ~ 1.5 eps |E| / h ~ 1e-9 W (V measured from the reference pose keeps |E| ~ 1e3
    J). Against powers of ~1e3 W that is ~1e-12 relative, well inside 1e-8.
    """
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, 41)
    h = 1e-3
    k = np.arange(-4, 5)
    tt = (t[:, None] + h * k).ravel()
    # The same trajectory at the stencil points (the generator is re-seeded).
    s, sd, sdd = _trajectory(mech, np.random.default_rng(seed), tt)
    E = _energy(mech, s, sd, links).reshape(t.size, k.size)
    dE = E @ _FD8 / h
    s, sd, sdd = _trajectory(mech, rng, t)
    power = np.sum(inverse_dynamics(mech, s, sd, sdd, links=links) * sd, axis=-1)
    assert np.abs(power).max() > 100.0  # a real motion, not a near-static one
    assert _rel(power, dE) <= 1e-8


def test_friction_dissipates(mech, states):
    """With friction, sum F s_dot exceeds the frictionless power by c s_dot^2 + F_c |s_dot|."""
    s, sd, sdd = states
    fr = Friction(viscous=[800.0, 500.0], coulomb=[150.0, 100.0])
    P0 = np.sum(inverse_dynamics(mech, s, sd, sdd) * sd, -1)
    P1 = np.sum(inverse_dynamics(mech, s, sd, sdd, friction=fr) * sd, -1)
    expected = np.sum(fr.viscous * sd**2 + fr.coulomb * np.abs(sd), -1)
    # Rounding of powers ~1e4 W: 1e-12 relative to them.
    np.testing.assert_allclose(P1 - P0, expected, rtol=0, atol=1e-12 * np.abs(P0).max())
    assert np.all(P1 - P0 > 0)


def test_friction_laws(mech):
    fr = Friction(viscous=100.0, coulomb=[10.0, 20.0])
    sd = np.array([[0.5, -0.25], [0.0, 0.0]])
    np.testing.assert_array_equal(fr.force(sd), [[60.0, -45.0], [0.0, 0.0]])
    smooth = Friction(coulomb=10.0, velocity_scale=0.01)
    np.testing.assert_allclose(
        smooth.force([[0.01, -1.0]]), [[10 * np.tanh(1.0), -10.0]], rtol=1e-15
    )
    z = np.zeros(2)
    F = inverse_dynamics(mech, mech.s_reference, [0.5, -0.25], z, friction=fr)
    F0 = inverse_dynamics(mech, mech.s_reference, [0.5, -0.25], z)
    np.testing.assert_allclose(F - F0, [60.0, -45.0], rtol=1e-12)


# ---------------------------------------------------------------------- forward dynamics


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"links": LINKS},
        {"links": LINKS, "friction": Friction(600.0, 80.0, velocity_scale=0.02)},
    ],
    ids=["paper", "links", "links+friction"],
)
def test_forward_inverts_inverse(mech, states, options):
    """forward_dynamics(s, sd, inverse_dynamics(s, sd, sdd)) = sdd (acceptance <= 1e-10).

    Rounding: forces ~1e4 N with h + g of the same size, M ~1e3 kg, a 2x2 solve of
    condition ~10: ~1e-13 relative to |sdd| ~ 5 m/s^2.
    """
    s, sd, sdd = states
    F = inverse_dynamics(mech, s, sd, sdd, **options)
    assert _rel(forward_dynamics(mech, s, sd, F, **options), sdd) <= 1e-10


def test_equations_of_motion_are_consistent(mech, states):
    """M s_ddot + h + g = inverse dynamics, and g = the forces at rest."""
    s, sd, sdd = states
    d = actuator_space_dynamics(mech, s, sd, links=LINKS)
    F = np.einsum("nij,nj->ni", d.M, sdd) + d.h + d.g
    assert _rel(F, inverse_dynamics(mech, s, sd, sdd, links=LINKS)) <= 1e-12
    z = np.zeros_like(s)
    assert _rel(d.g, inverse_dynamics(mech, s, z, z, links=LINKS)) <= 1e-13


@pytest.mark.parametrize("links", [None, LINKS], ids=["platform", "with-links"])
def test_mass_matrix_spd_over_the_workspace(mech, links):
    """M(s) symmetric positive definite on a 61 x 61 grid of (roll, pitch) in the workspace.

    Symmetry is checked on the columns as inverse dynamics gives them (F of unit
    s_ddot at rest, minus the forces at rest), before any symmetrisation: the
    difference cancels the weight (~1e4 N) against M (~1e3 kg), so ~1e-12 relative.
    """
    g = np.linspace(-0.3, 0.3, 61)
    q = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    s = inverse(mech, q, strict=False)
    ok = forward(mech, np.nan_to_num(s, nan=0.5), strict=False).valid & np.all(np.isfinite(s), -1)
    s = s[ok]
    assert s.shape[0] > 500
    z = np.zeros_like(s)
    F0 = inverse_dynamics(mech, s, z, z, links=links)
    cols = [inverse_dynamics(mech, s, z, e, links=links) - F0 for e in ([1.0, 0.0], [0.0, 1.0])]
    M_raw = np.stack(cols, axis=-1)
    np.testing.assert_allclose(
        M_raw[:, 0, 1], M_raw[:, 1, 0], rtol=0, atol=1e-11 * np.abs(M_raw).max()
    )
    M = mass_matrix(mech, s, links=links)
    assert _rel(M, M_raw) <= 1e-11
    np.testing.assert_array_equal(M, np.swapaxes(M, -1, -2))
    assert np.linalg.eigvalsh(M).min() > 0


# ---------------------------------------------------------------------- statics and the split


def test_no_actuator_force_at_rest_in_the_middle_position(mech):
    """Paper, section 2: the actuators carry none of the cab's weight there (<= 1e-9 N).

    The reference design has O_k above O_p with B1 in the plane of B2 B3 at the
    same height: the weight's line passes through the coupler axis and the four-bar
    is symmetric, so F = 0 exactly; rounding of 7848 N * lever arms gives ~1e-12 N.
    """
    z = np.zeros(2)
    F = inverse_dynamics(mech, mech.s_reference, z, z)
    np.testing.assert_allclose(F, 0.0, rtol=0, atol=1e-9)


@pytest.mark.parametrize("links", [None, LINKS], ids=["platform", "with-links"])
def test_force_split(mech, states, links):
    s, sd, sdd = states
    fr = Friction(300.0, 40.0)
    sp = force_split(mech, s, sd, sdd, links=links, friction=fr)
    F = inverse_dynamics(mech, s, sd, sdd, links=links, friction=fr)
    # Parts are computed separately; their sum differs from F by rounding only.
    assert _rel(sp.gravity + sp.inertia + sp.gyroscopic + sp.friction, F) <= 1e-12
    np.testing.assert_array_equal(sp.total, sp.gravity + sp.inertia + sp.gyroscopic + sp.friction)
    z = np.zeros_like(s)
    # The gravity part is the force at rest in the same pose.
    assert _rel(sp.gravity, inverse_dynamics(mech, s, z, z, links=links)) <= 1e-13
    # The friction part is the friction law.
    np.testing.assert_array_equal(sp.friction, fr.force(sd))
    # At s_dot = 0 the gyroscopic part vanishes (omega = 0) and the inertia part is M sdd.
    sp0 = force_split(mech, s, z, sdd, links=links)
    np.testing.assert_array_equal(sp0.gyroscopic, 0.0)
    M = mass_matrix(mech, s, links=links)
    assert _rel(sp0.inertia, np.einsum("nij,nj->ni", M, sdd)) <= 1e-12
    # The gyroscopic part is J_w^T (omega x I omega) of the platform (links add none).
    pm = platform_motion(mech, s, sd)
    R = forward(mech, s).R
    I = R @ mech.inertia @ np.swapaxes(R, -1, -2)  # noqa: E741
    gyro = np.cross(pm.omega, np.einsum("nij,nj->ni", I, pm.omega))
    ref = np.einsum("nji,nj->ni", jacobian_omega(mech, s), gyro)
    assert _rel(sp.gyroscopic, ref) <= 1e-11


def test_actuator_power(mech, states):
    s, sd, sdd = states
    F = inverse_dynamics(mech, s, sd, sdd)
    np.testing.assert_array_equal(actuator_power(F, sd), F * sd)
    with pytest.raises(InputError, match="shape"):
        actuator_power(F, sd[:3])


# ---------------------------------------------------------------------- link masses


def test_massless_links_give_the_paper_model(mech, states):
    zero = LinkInertia(
        rocker2=RockerInertia(0.0, [0.0, -0.4, 0.2]),
        cylinder1=ActuatorPartInertia(0.0, 0.1),
        piston4=ActuatorPartInertia(0.0, 0.1),
    )
    np.testing.assert_array_equal(
        inverse_dynamics(mech, *states, links=zero), inverse_dynamics(mech, *states)
    )


def test_link_forces_are_linear_in_the_link_masses(mech, states):
    """Doubling every link mass and inertia doubles the links' share of the forces."""

    def scaled(c):
        return LinkInertia(
            **{
                n: (
                    RockerInertia(c * v.mass, v.centre, c * v.inertia)
                    if isinstance(v, RockerInertia)
                    else ActuatorPartInertia(c * v.mass, v.distance, c * v.inertia)
                )
                for n, v in vars(LINKS).items()
            }
        )

    F0 = inverse_dynamics(mech, *states)
    F1 = inverse_dynamics(mech, *states, links=scaled(1.0))
    F2 = inverse_dynamics(mech, *states, links=scaled(2.0))
    assert np.abs(F1 - F0).max() > 10.0  # the links matter (tens of N)
    # Rounding of forces ~1e5 N: 1e-10 of the links' share of a few hundred N.
    np.testing.assert_allclose(F2 - F0, 2 * (F1 - F0), rtol=0, atol=1e-9 * np.abs(F0).max())


# ---------------------------------------------------------------------- shapes and bad input


@pytest.mark.parametrize("shape", [(), (1,), (3, 1), (2, 5)])
def test_batch_shapes(mech, rng, shape):
    n = int(np.prod(shape))
    s = mech.inverse(random_q(mech, rng, n)).reshape(*shape, 2)
    sd = rng.normal(0, 0.5, (*shape, 2))
    sdd = rng.normal(0, 5, (*shape, 2))
    F = inverse_dynamics(mech, s, sd, sdd)
    assert F.shape == (*shape, 2)
    flat = inverse_dynamics(mech, s.reshape(-1, 2), sd.reshape(-1, 2), sdd.reshape(-1, 2))
    np.testing.assert_array_equal(F.reshape(-1, 2), flat)
    assert forward_dynamics(mech, s, sd, F).shape == (*shape, 2)
    assert mass_matrix(mech, s).shape == (*shape, 2, 2)
    assert force_split(mech, s, sd, sdd).gravity.shape == (*shape, 2)


def test_broadcasting_a_pose_against_many_rates(mech, rng):
    sd = rng.normal(0, 0.5, (7, 2))
    F = inverse_dynamics(mech, mech.s_reference, sd, np.zeros(2))
    ref = inverse_dynamics(mech, np.tile(mech.s_reference, (7, 1)), sd, np.zeros((7, 2)))
    np.testing.assert_array_equal(F, ref)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([0.5, 0.55, 0.1], [0, 0], [0, 0]), r"s must have shape \(\.\.\., 2\), got \(3,\)"),
        (([0.5, 0.55], [[0, 0, 0]], [0, 0]), r"sd must have shape"),
        (([0.5, 0.55], [0, 0], [np.nan, 0]), r"sdd holds a non-finite value"),
        (([0.5, np.inf], [0, 0], [0, 0]), r"s holds a non-finite value"),
        ((["a", "b"], [0, 0], [0, 0]), r"s must be numeric"),
        (([[0.5, 0.55]] * 3, [[0, 0]] * 2, [0, 0]), r"one shape"),
    ],
)
def test_bad_input(mech, args, match):
    with pytest.raises(InputError, match=match):
        inverse_dynamics(mech, *args)


def test_outside_the_workspace(mech):
    z = np.zeros(2)
    with pytest.raises(WorkspaceError, match=r"s1 = 0.7 m at sample \(1,\) is outside the stroke"):
        inverse_dynamics(mech, [[0.5, 0.55], [0.7, 0.55]], [z, z], [z, z])
    with pytest.raises(WorkspaceError, match="cannot be assembled"):
        forward_dynamics(mech, [0.5, 5.0], z, z)
    with pytest.raises(WorkspaceError, match="outside the stroke"):
        mass_matrix(mech, [[[0.5, 0.55]], [[0.5, 0.69]]])


def test_bad_options(mech):
    z = np.zeros(2)
    with pytest.raises(DesignError, match="rocker mass"):
        RockerInertia(-1.0, [0, 0, 0])
    with pytest.raises(DesignError, match="rocker centre"):
        RockerInertia(1.0, [0, 0])
    with pytest.raises(DesignError, match="symmetric"):
        RockerInertia(1.0, [0, 0, 0], [[1, 2, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(DesignError, match="positive semi-definite"):
        RockerInertia(1.0, [0, 0, 0], -np.eye(3))
    with pytest.raises(DesignError, match="triangle inequality"):
        RockerInertia(1.0, [0, 0, 0], np.diag([0.1, 0.1, 1.0]))
    with pytest.raises(DesignError, match="distance"):
        ActuatorPartInertia(1.0, np.nan)
    with pytest.raises(DesignError, match="ActuatorPartInertia"):
        LinkInertia(piston1=RockerInertia(1.0, [0, 0, 0]))
    with pytest.raises(DesignError, match="viscous"):
        Friction(viscous=[-1.0, 0.0])
    with pytest.raises(DesignError, match="coulomb"):
        Friction(coulomb=[1.0, 2.0, 3.0])
    with pytest.raises(DesignError, match="velocity_scale"):
        Friction(velocity_scale=0.0)
    with pytest.raises(InputError, match="links must be a LinkInertia"):
        inverse_dynamics(mech, mech.s_reference, z, z, links={"rocker2": 1})
    with pytest.raises(InputError, match="friction must be a Friction"):
        inverse_dynamics(mech, mech.s_reference, z, z, friction=0.5)


def test_singular_configurations_are_reported(mech):
    """Non-finite forces (an exactly singular pose) raise WorkspaceError naming the sample.

    Exactly singular poses of the reference design fail assembly first (a dead point
    of actuator 4 is the boundary of its circle intersection), so the guard is
    exercised directly; a pose 1e-12 m inside a widened stroke's dead point gives
    finite forces of ~3e9 N, which are returned as they are.
    """
    from loadersim.mechanism.dynamics import check_finite_results

    s = np.array([[0.5, 0.55], [0.51, 0.56]])
    with pytest.raises(WorkspaceError, match=r"singular configuration at sample \(1,\)"):
        check_finite_results([np.array([[1.0, 2.0], [np.inf, 0.0]])], s, s.shape)
