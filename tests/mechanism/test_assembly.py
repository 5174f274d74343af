"""The as-built mechanism (issue 17): Assembly, its loop-closure solver, rates and loads.

Reference values: the nominal design's closed form (``kinematics.forward``, Eq. 3.1),
its inverse dynamics (Eq. 3.7) and joint reactions (``reactions.joint_reactions``),
finite differences of the forward solution along a trajectory, and the power balance.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import loadersim
from loadersim.errors import DesignError, InputError, WorkspaceError
from loadersim.mechanism.assembly import Assembly, axis_from_deviation
from loadersim.mechanism.assembly_dynamics import assembly_loads, assembly_rates
from loadersim.mechanism.dynamics import inverse_dynamics
from loadersim.mechanism.loop_closure import assembly_forward
from loadersim.mechanism.parameters import GRAVITY, RockerInertia
from loadersim.mechanism.reactions import joint_reactions

POINTS = ("A1", "A2", "A3", "A4", "B1", "B2", "B3", "C4", "Ok")
#: Position agreement with the closed form [m]: both sides are a few products and
#: square roots of metre-sized numbers (~2.2e-16 m each); 1e-12 m is the brief's bound.
TOL_POS_M = 1e-12


@pytest.fixture(scope="module")
def mech():
    return loadersim.Mechanism.reference()


def _lengths(mech, n, seed):
    """n seeded valid lengths: (roll, pitch) uniform in the workspace's box, kept where
    they assemble within the strokes (the reference design reaches |roll| < 0.24 rad)."""
    rng = np.random.default_rng(seed)
    s = mech.inverse(rng.uniform(-0.24, 0.24, size=(6 * n, 2)), strict=False)
    st = mech.stroke
    ok = np.all(np.isfinite(s), -1) & np.all((s >= st[:, 0]) & (s <= st[:, 1]), -1)
    assert ok.sum() >= n
    return s[ok][:n]


def perturbed(mech, seed, *, point_mm=1.5, axis_deg=0.4):
    """A seeded as-built assembly: every point moved by N(0, point_mm) per coordinate,
    both hinge axes turned by N(0, axis_deg) about y_r and z_r."""
    rng = np.random.default_rng(seed)
    pts = {n: rng.normal(0.0, point_mm * 1e-3, 3) for n in POINTS}
    axes = {n: np.radians(rng.normal(0.0, axis_deg, 2)) for n in ("A2", "A3")}
    return Assembly.with_deviations(mech, points=pts, axes=axes)


# ---------------------------------------------------------------------- the assembly


def test_nominal_assembly_has_the_designs_points_and_x_axes(mech):
    nom = Assembly.nominal_of(mech)
    for n in loadersim.POINT_NAMES:  # Op = midpoint of B2B3, computed alike: bit for bit
        assert np.array_equal(nom.points[n], mech.points[n]), n
    for n in ("A2", "A3"):
        assert np.array_equal(nom.axes[n], [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(nom.reference_lengths, mech.s_reference)


def test_zero_deviations_are_the_nominal_bit_for_bit(mech):
    zero = Assembly.with_deviations(
        mech, points=dict.fromkeys(POINTS, np.zeros(3)), axes={"A2": [0.0, 0.0], "A3": [0, 0]}
    )
    nom = Assembly.nominal_of(mech)
    for n in loadersim.POINT_NAMES:
        assert np.array_equal(zero.points[n], nom.points[n]), n
    for n in ("A2", "A3"):
        assert np.array_equal(zero.axes[n], nom.axes[n])


def test_axis_deviation_is_two_rotations_about_y_and_z():
    # Rz(dz) Ry(dy) x_r written out: (cos dz cos dy, sin dz cos dy, -sin dy).
    dy, dz = 0.01, -0.02
    R_y = np.array([[np.cos(dy), 0, np.sin(dy)], [0, 1, 0], [-np.sin(dy), 0, np.cos(dy)]])
    R_z = np.array([[np.cos(dz), -np.sin(dz), 0], [np.sin(dz), np.cos(dz), 0], [0, 0, 1]])
    np.testing.assert_allclose(axis_from_deviation([dy, dz]), R_z @ R_y @ [1, 0, 0], atol=1e-16)


def test_reference_lengths_are_those_of_the_moved_points(mech):
    asm = Assembly.with_deviations(mech, points={"B1": [0.0, 0.0, 0.002], "A4": [0, 0.001, 0]})
    p = mech.points
    want = [
        np.linalg.norm(p["B1"] + [0, 0, 0.002] - p["A1"]),
        np.linalg.norm(p["C4"] - p["A4"] - [0, 0.001, 0]),
    ]
    np.testing.assert_allclose(asm.reference_lengths, want, rtol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"points": {"B9": [0, 0, 0]}}, "unknown joint"),
        ({"points": {"B2": [0, 0]}}, "deviation of B2"),
        ({"axes": {"A2": [0.0, 0.0, 0.0]}}, "two finite numbers"),
        ({"axes": {"A3": [1.0, 0.0]}}, "give radians"),
    ],
)
def test_bad_deviations_are_one_line(mech, kwargs, match):
    with pytest.raises(DesignError, match=match) as info:
        Assembly.with_deviations(mech, **kwargs)
    assert "\n" not in str(info.value)


def test_design_with_link_masses_or_friction_is_refused(mech):
    heavy = RockerInertia(20.0, mech.points["B2"])
    for design in (
        dataclasses.replace(mech, friction=loadersim.Friction(viscous=100.0)),
        dataclasses.replace(mech, links=loadersim.LinkInertia(rocker2=heavy)),
    ):
        with pytest.raises(DesignError, match="massless, frictionless") as info:
            Assembly.nominal_of(design)
        assert "\n" not in str(info.value)


# ---------------------------------------------------------------------- forward


def test_nominal_forward_is_the_closed_form(mech):
    s = _lengths(mech, 300, seed=17)
    ref = mech.forward(s)
    pose = assembly_forward(Assembly.nominal_of(mech), s)
    assert pose.converged.all() and pose.iterations == 0  # the closed form already closes
    np.testing.assert_array_equal(pose.R, ref.R)  # started there, no step: bit for bit
    for n in loadersim.POINT_NAMES:
        np.testing.assert_allclose(pose.points[n], ref.points[n], rtol=0, atol=TOL_POS_M)
    # roll, pitch from R (atan2 of its entries) against atan2 of the closed form's cos, sin.
    np.testing.assert_allclose(pose.roll, ref.roll, rtol=0, atol=1e-15)
    np.testing.assert_allclose(pose.pitch, ref.pitch, rtol=0, atol=1e-15)
    assert np.all(pose.yaw == 0.0)  # R[0, 1] is exactly 0 in Rx(roll) Ry(pitch)


def test_nominal_forward_from_the_reference_configuration_converges_to_the_closed_form(mech):
    """Started from R = I (a guess at the reference configuration), Newton finds the
    closed form's pose: the solver does not rely on being started at the answer."""
    nom = Assembly.nominal_of(mech)
    s = _lengths(mech, 200, seed=5)
    start = assembly_forward(nom, nom.reference_lengths)
    # tol 1e-14 m (a few ulps of the metre-sized points): the pose error is about
    # |Phi_q^-1| (~1/sigma_min ~ 10) times the residual, so the default 1e-12 m would
    # leave ~1e-11; quadratic convergence makes the extra step cheap.
    pose = assembly_forward(nom, s, guess=start, tol=1e-14)
    ref = mech.forward(s)
    assert pose.converged.all() and pose.iterations >= 2
    np.testing.assert_allclose(pose.R, ref.R, rtol=0, atol=TOL_POS_M)
    for n in loadersim.POINT_NAMES:
        np.testing.assert_allclose(pose.points[n], ref.points[n], rtol=0, atol=TOL_POS_M)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_perturbed_forward_closes_the_loops(mech, seed):
    asm = perturbed(mech, seed)
    s = _lengths(mech, 300, seed=seed)
    pose = assembly_forward(asm, s)
    assert pose.converged.all()
    assert pose.residual.max() <= 1e-12
    # Independently of the solver's residual (SciPy's rotations): the rockers' ends
    # meet the platform's B2, B3, the legs have the lengths s, the bodies stay rigid.
    p, P = asm.points, pose.points
    for j, (a, b) in enumerate((("A2", "B2"), ("A3", "B3"))):
        turn = Rotation.from_rotvec(asm.axes[a] * pose.rocker[:, j, None])
        np.testing.assert_allclose(p[a] + turn.apply(p[b] - p[a]), P[b], rtol=0, atol=1e-12)
    lengths = [
        np.linalg.norm(P["B1"] - P["A1"], axis=-1),
        np.linalg.norm(P["C4"] - P["A4"], axis=-1),
    ]
    np.testing.assert_allclose(np.stack(lengths, -1), s, rtol=0, atol=1e-12)
    for a, b in (("B1", "B2"), ("B2", "B3"), ("B3", "Ok"), ("Ok", "B1"), ("C4", "B2")):
        np.testing.assert_allclose(
            np.linalg.norm(P[a] - P[b], axis=-1), np.linalg.norm(p[a] - p[b]), rtol=0, atol=1e-12
        )
    np.testing.assert_allclose(
        pose.R @ np.swapaxes(pose.R, -1, -2), np.broadcast_to(np.eye(3), pose.R.shape), atol=1e-14
    )
    # The as-built pose differs from the nominal one: the test is not of the nominal.
    assert np.abs(pose.roll - mech.forward(s).roll).max() > 1e-4


def test_euler_angles_rebuild_R(mech):
    pose = assembly_forward(perturbed(mech, 4), _lengths(mech, 50, seed=4))
    R = Rotation.from_euler("ZXY", np.stack([pose.yaw, pose.roll, pose.pitch], -1)).as_matrix()
    np.testing.assert_allclose(R, pose.R, rtol=0, atol=1e-14)  # R = Rz Rx Ry (intrinsic ZXY)
    assert np.abs(pose.yaw).max() > 1e-5  # the tilted hinge axes turn the platform about z


def test_shapes_and_trajectory_guess(mech):
    asm = perturbed(mech, 6)
    s = _lengths(mech, 12, seed=6).reshape(3, 4, 2)
    pose = assembly_forward(asm, s)
    assert pose.R.shape == (3, 4, 3, 3) and pose.points["B1"].shape == (3, 4, 3)
    assert pose.roll.shape == pose.converged.shape == pose.condition.shape == (3, 4)
    one = assembly_forward(asm, s[1, 2])
    assert one.R.shape == (3, 3) and one.roll.shape == ()
    np.testing.assert_allclose(one.R, pose.R[1, 2], rtol=0, atol=1e-13)
    # Along a trajectory from the previous sample's solution: fewer steps, same pose.
    again = assembly_forward(asm, s[1, 2] + 1e-4, guess=one)
    assert again.converged and again.iterations <= 2


def test_unreachable_lengths_are_flagged_not_raised(mech):
    asm = perturbed(mech, 7)
    s = np.array([[0.5, 0.55], [0.5, 2.5], [0.5, 0.56]])  # s4 = 2.5 m: A4C4 cannot reach
    pose = assembly_forward(asm, s)
    assert pose.converged.tolist() == [True, False, True]
    with pytest.raises(
        WorkspaceError, match=r"s4 = 2.5 m at sample \(1,\) cannot be assembled"
    ) as info:
        pose.raise_unassembled()
    assert "\n" not in str(info.value)
    assembly_forward(asm, s[[0, 2]]).raise_unassembled()  # all assembled: nothing raised


@pytest.mark.slow
def test_edge_of_assembly_is_a_singular_jacobian(mech):
    """Where the loop stops closing (s4 lengthened until actuator 4 and the crank A2C4
    are in line, a fold of the position problem), Phi_q is singular: sigma_min goes to
    zero as the square root of the distance d to the edge (a fold's normal form,
    x^2 = d), so sigma_min(1e-4) / sigma_min(1e-8) = sqrt(1e4) = 100."""
    asm = perturbed(mech, 8)
    s, step, up = np.array([0.5, 0.555]), 0.01, np.array([0.0, 1.0])
    last = assembly_forward(asm, s)
    while step > 1e-11:  # continuation with bisection to the edge, to 1e-11 m
        trial = assembly_forward(asm, s + step * up, guess=last, max_iter=60)
        if trial.converged:
            s, last = s + step * up, trial
        else:
            step /= 2
    # The edge is the dead point of actuator 4, s4 = |A2A4| + |A2C4| to first order.
    p = asm.points
    fold = np.linalg.norm(p["A4"] - p["A2"]) + np.linalg.norm(p["C4"] - p["A2"])
    assert abs(s[1] - fold) < 5e-3
    sig = [
        assembly_forward(asm, s - d * up, guess=last, max_iter=60).sigma_min for d in (1e-4, 1e-8)
    ]
    # 10 % for the higher-order terms of the fold at d = 1e-4 (x ~ 1e-2 of the link
    # lengths) and the edge's own error (1e-11 m, 0.1 % of d = 1e-8).
    np.testing.assert_allclose(sig[0] / sig[1], 100.0, rtol=0.1)
    assert last.condition > 1e5  # at 1e-11 m from the edge: cond ~ 1 / sqrt(1e-11)


def test_bad_input_is_one_line(mech):
    asm = Assembly.nominal_of(mech)
    for call, match in (
        (lambda: assembly_forward(mech, [0.5, 0.55]), "must be an Assembly"),
        (lambda: assembly_forward(asm, [0.5]), "s"),
        (lambda: assembly_forward(asm, [0.5, np.nan]), "s"),
        (lambda: assembly_forward(asm, [0.5, 0.55], tol=0.0), "tol"),
        (lambda: assembly_forward(asm, [0.5, 0.55], guess="x"), "guess"),
    ):
        with pytest.raises(InputError, match=match) as info:
            call()
        assert "\n" not in str(info.value)


# ---------------------------------------------------------------------- rates and loads


def _states(mech, n, seed):
    """Seeded states: valid lengths, sd ~ N(0, 0.5 m/s), sdd ~ N(0, 5 m/s^2) (the size of
    the actuator limits, 1 m/s, and of the paper's measured accelerations, ~4.5 m/s^2)."""
    rng = np.random.default_rng(seed)
    s = _lengths(mech, n, seed)
    return s, rng.normal(0.0, 0.5, (n, 2)), rng.normal(0.0, 5.0, (n, 2))


def test_nominal_loads_are_the_closed_forms(mech):
    """Against Eq. 3.7 (inverse_dynamics, virtual work in q = (roll, pitch)) and the
    Newton-Euler joint reactions: formulations independent of the Lagrange multipliers.
    rtol 1e-9 per array's peak (the brief): both are exact, rounding of forces up to
    ~1e5 N near the stroke ends is ~1e-11 N relative to them."""
    s, sd, sdd = _states(mech, 300, seed=11)
    loads = assembly_loads(Assembly.nominal_of(mech), s, sd, sdd)
    F = inverse_dynamics(mech, s, sd, sdd)
    np.testing.assert_allclose(loads.F, F, rtol=0, atol=1e-9 * np.abs(F).max())
    ref = joint_reactions(mech, s, sd, sdd)
    for n in ("A1", "A2", "A3", "A4", "B1", "B2", "B3", "C4", "moment_A2", "moment_A3"):
        want = getattr(ref, n)
        np.testing.assert_allclose(
            getattr(loads, n), want, rtol=0, atol=1e-9 * np.abs(want).max(), err_msg=n
        )


def test_bearing_moments_are_normal_to_the_hinge_axes(mech):
    asm = perturbed(mech, 12)
    s, sd, sdd = _states(mech, 100, seed=12)
    loads = assembly_loads(asm, s, sd, sdd)
    for n in ("A2", "A3"):
        m = getattr(loads, f"moment_{n}")
        # rounding of |M| ~ 1e4 N m: 1e-9 of the peak
        assert np.abs(m @ asm.axes[n]).max() < 1e-9 * np.abs(m).max()


def _trajectory(t):
    """s(t) [m] and its two derivatives: two sines (1.0 and 1.3 Hz, 30 and 25 mm) about the
    middle of the strokes, analytic derivatives."""
    w = 2 * np.pi * np.array([1.0, 1.3])
    amp = np.array([0.03, 0.025])
    mid = np.array([0.5, 0.56])
    ph = w * t[:, None] + np.array([0.3, 1.1])
    return mid + amp * np.sin(ph), amp * w * np.cos(ph), -amp * w**2 * np.sin(ph)


def test_rates_are_the_finite_differences_of_the_forward_solution(mech):
    """Central differences with h = 1e-4 s: truncation h^2/6 x''' ~ 1e-8 h^-2 ... of the
    rates (w^2 h^2 / 6 = 1.1e-7 relative at 1.3 Hz), rounding ~1e-15 m / h = 1e-11 m/s
    (positions solved to tol 1e-14 m); 1e-6 of each peak bounds both with margin."""
    asm = perturbed(mech, 13)
    t = np.linspace(0.0, 1.0, 41)
    h = 1e-4
    s, sd, sdd = _trajectory(t)
    r = assembly_rates(asm, s, sd, sdd)
    plus = assembly_forward(asm, _trajectory(t + h)[0], tol=1e-14)
    minus = assembly_forward(asm, _trajectory(t - h)[0], tol=1e-14)
    Rdot = (plus.R - minus.R) / (2 * h)
    W = Rdot @ np.swapaxes(assembly_forward(asm, s, tol=1e-14).R, -1, -2)  # [omega]x
    omega = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], -1)
    fd = {
        "omega": omega,
        "v_origin": (plus.origin - minus.origin) / (2 * h),
        "rocker_rate": (plus.rocker - minus.rocker) / (2 * h),
    }
    # Accelerations: central differences of the analytic rates (same h, same bounds).
    rp = assembly_rates(asm, *_trajectory(t + h))
    rm = assembly_rates(asm, *_trajectory(t - h))
    for name, rate in (("eps", "omega"), ("a_origin", "v_origin"), ("rocker_acc", "rocker_rate")):
        fd[name] = (getattr(rp, rate) - getattr(rm, rate)) / (2 * h)
    for name, want in fd.items():
        got = getattr(r, name)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6 * np.abs(want).max(), err_msg=name)


def test_power_balance_along_a_trajectory(mech):
    """F . s_dot = d/dt (T + V), T = m |v_Ok|^2 / 2 + omega . I omega / 2, V = -m g . x_Ok:
    the actuators' power is the platform's energy rate (massless, frictionless links).
    d/dt by central differences of T + V (h = 1e-4 s, truncation ~1e-7 of the peak
    power at 1.3 Hz); 1e-6 of the peak power."""
    asm = perturbed(mech, 14)
    t = np.linspace(0.0, 1.0, 41)
    h = 1e-4
    s, sd, sdd = _trajectory(t)
    P = np.einsum("ni,ni->n", assembly_loads(asm, s, sd, sdd).F, sd)

    def energy(tt):
        st = _trajectory(tt)
        pose = assembly_forward(asm, st[0], tol=1e-14)
        r = assembly_rates(asm, *st, pose=pose)
        inertia = pose.R @ asm.inertia @ np.swapaxes(pose.R, -1, -2)
        T = 0.5 * asm.mass * np.sum(r.v_Ok**2, -1)
        T += 0.5 * np.einsum("ni,nij,nj->n", r.omega, inertia, r.omega)
        return T - asm.mass * pose.points["Ok"] @ GRAVITY

    dE = (energy(t + h) - energy(t - h)) / (2 * h)
    np.testing.assert_allclose(P, dE, rtol=0, atol=1e-6 * np.abs(P).max())
    assert np.abs(P).max() > 100.0  # a real motion: hundreds of watts


def test_loads_of_an_unassembled_sample(mech):
    asm = perturbed(mech, 15)
    s = np.array([[0.5, 0.55], [0.5, 2.5]])
    with pytest.raises(WorkspaceError, match=r"sample \(1,\)"):
        assembly_loads(asm, s, np.zeros(2), np.zeros(2))
    loads = assembly_loads(asm, s, np.zeros(2), np.zeros(2), strict=False)
    assert np.all(np.isfinite(loads.F[0])) and np.all(np.isnan(loads.F[1]))
