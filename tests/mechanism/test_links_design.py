"""Link masses carried by the design (TOML [links.NAME], Mechanism.links) and used by the
dynamics, the reactions, the holding forces, the planner and the servo simulation whenever
they are not given links of their own.

Expected values come from the massless design with an explicit ``links=`` built here from
the numbers of conftest.TEST_LINKS (not through the design file), the functions' own
argument since before the links were part of the design.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import TEST_LINKS, random_q, with_links
from loadersim import Mechanism, generate, plan
from loadersim.cli import main
from loadersim.control.controller import ActuatorModel, Controller, Trajectory
from loadersim.control.servo import simulate
from loadersim.errors import DesignError
from loadersim.mechanism.dynamics import (
    ActuatorPartInertia,
    LinkInertia,
    RockerInertia,
    force_split,
    forward_dynamics,
    inverse_dynamics,
    mass_matrix,
)
from loadersim.mechanism.kinematics import inverse
from loadersim.mechanism.reactions import joint_reactions
from loadersim.mechanism.statics import gravity_forces
from loadersim.testing.mjcf import mjcf_from_mechanism


def _explicit() -> LinkInertia:
    """TEST_LINKS as a LinkInertia, built without the design file."""
    parts = {}
    for name, v in TEST_LINKS.items():
        if name.startswith("rocker"):
            parts[name] = RockerInertia(v["mass_kg"], v["centre_m"], np.diag(v["inertia_kg_m2"]))
        else:
            parts[name] = ActuatorPartInertia(v["mass_kg"], v["distance_m"], v["inertia_kg_m2"])
    return LinkInertia(**parts)


@pytest.fixture
def mech_l(mech):
    return with_links(mech)


@pytest.fixture
def states(mech, rng):
    s = inverse(mech, random_q(mech, rng, 300))
    return s, rng.normal(0.0, 0.3, s.shape), rng.normal(0.0, 2.0, s.shape)


def _with(mech, links) -> Mechanism:
    return Mechanism(mech.points, mech.mass, mech.inertia, mech.limits, links=links)


def test_design_file_round_trip(mech, mech_l, tmp_path):
    # From the file's tables the same parts as built here (compared in dictionary form:
    # the parts hold arrays).
    assert mech_l.to_dict()["links"] == _with(mech, _explicit()).to_dict()["links"]
    path = tmp_path / "d.toml"
    mech_l.to_toml(path)
    back = Mechanism.from_toml(path)
    assert back.to_dict() == mech_l.to_dict()
    assert back.to_dict()["links"]["cylinder1"] == TEST_LINKS["cylinder1"]
    # The reference design stays massless and its file says nothing of links; an empty
    # [links] table and a LinkInertia() with no part are massless (None).
    assert Mechanism.reference().links is None
    assert "links" not in Mechanism.reference().to_dict()
    assert with_links(Mechanism.reference(), {}).links is None
    assert _with(mech, LinkInertia()).links is None


def test_a_design_refuses_links_of_another_type(mech):
    with pytest.raises(DesignError, match="links must be a LinkInertia or None, got dict"):
        _with(mech, {"rocker2": 25.0})


def test_dynamics_use_the_design_links(mech, mech_l, states):
    s, sd, sdd = states
    lk = _explicit()
    want = inverse_dynamics(mech, s, sd, sdd, links=lk)
    # The same kernel with the same constants: the same bits.
    np.testing.assert_array_equal(inverse_dynamics(mech_l, s, sd, sdd), want)
    np.testing.assert_array_equal(mass_matrix(mech_l, s), mass_matrix(mech, s, links=lk))
    np.testing.assert_array_equal(
        force_split(mech_l, s, sd, sdd).inertia, force_split(mech, s, sd, sdd, links=lk).inertia
    )
    F = want
    np.testing.assert_array_equal(
        forward_dynamics(mech_l, s, sd, F), forward_dynamics(mech, s, sd, F, links=lk)
    )
    np.testing.assert_array_equal(
        joint_reactions(mech_l, s, sd, sdd).B2, joint_reactions(mech, s, sd, sdd, links=lk).B2
    )
    # An explicit LinkInertia() wins over the design's: massless.
    np.testing.assert_array_equal(
        inverse_dynamics(mech_l, s, sd, sdd, links=LinkInertia()),
        inverse_dynamics(mech, s, sd, sdd),
    )
    # The links' share is far above rounding (measured up to 1.1e3 N of forces up to 2e5 N).
    assert np.abs(want - inverse_dynamics(mech, s, sd, sdd)).max() > 100.0


def test_the_mujoco_model_takes_the_design_links(mech, mech_l):
    # The independent model of tests/mechanism/test_crosscheck_mujoco.py: the same MJCF text.
    assert mjcf_from_mechanism(mech_l) == mjcf_from_mechanism(mech, links=_explicit())
    assert mjcf_from_mechanism(mech_l, links=LinkInertia()) == mjcf_from_mechanism(mech)


def test_holding_forces_carry_the_link_weights(mech, mech_l):
    q = np.deg2rad([[0.0, 0.0], [5.0, -3.0], [-8.0, 6.0]])
    s = inverse(mech, q)
    z = np.zeros_like(s)
    got = gravity_forces(mech_l, q)
    np.testing.assert_array_equal(got, inverse_dynamics(mech, s, z, z, links=_explicit()))
    # Every weight shows: measured 31-157 N in each force (the links weigh 96 kg).
    assert np.abs(got - gravity_forces(mech, q)).min() > 10.0


def test_plan_forces_include_the_design_links(mech, mech_l):
    log = generate(duration=8.0, fs=500.0, seed=3)
    p0 = plan(mech, log, 7.0)
    p1 = plan(mech_l, log, 7.0)
    # Link masses change no kinematics, only the forces (and powers).
    np.testing.assert_array_equal(p1.s, p0.s)
    np.testing.assert_array_equal(p1.sdd, p0.sdd)
    # The compiled planner's forces = the NumPy inverse dynamics with explicit links
    # (two forms of the same formulas: rounding, 5.1e-15 of the peak measured; 1e-12
    # leaves a margin of 200).
    want = inverse_dynamics(mech, p0.s, p0.sd, p0.sdd, links=_explicit())
    np.testing.assert_allclose(p1.F, want, rtol=0, atol=1e-12 * np.abs(want).max())
    np.testing.assert_allclose(p1.N, p1.F * p1.sd, rtol=1e-15)
    assert np.abs(p1.F - p0.F).max() > 100.0  # measured 475 N


def _sine(mech):
    t = np.arange(3001) / 1000.0
    w = 2 * np.pi * np.array([0.5, 0.65])
    a = np.array([0.05, 0.04])
    ph = np.outer(t, w)
    return Trajectory.from_angles(
        mech, t, a * np.sin(ph), a * w * np.cos(ph), -a * w**2 * np.sin(ph)
    )


def test_servo_plant_and_feedforward_use_the_design_links(mech, mech_l):
    traj = _sine(mech_l)
    act = ActuatorModel(saturate=False)
    known = simulate(mech_l, traj, Controller.from_bandwidth(mech_l, 5.0), actuator=act)
    # The same gains, but the feed-forward of a controller whose model is massless.
    ctl = Controller.from_bandwidth(mech_l, 5.0)
    blind = Controller(mech, ctl.kp, ctl.kd, fs=ctl.fs)
    unknown = simulate(mech_l, traj, blind, actuator=act)
    # RMS tracking errors: measured 1.7e-6 m against 7.4e-5 m (a ratio of 0.023); the
    # bound 0.1 leaves a factor of 4.
    err = [np.sqrt(np.mean((r.s - r.s_des) ** 2)) for r in (known, unknown)]
    assert err[0] < 0.1 * err[1], err


def test_cli_reports_the_design_links(mech_l, tmp_path, capsys):
    design = tmp_path / "d.toml"
    mech_l.to_toml(design)
    assert main(["geometry", "--design", str(design)]) == 0
    out = capsys.readouterr().out
    assert "link masses: rocker2 25 kg, rocker3 25 kg, cylinder1 15 kg, piston1 8 kg" in out
    assert main(["geometry", "--json", "--design", str(design)]) == 0
    assert json.loads(capsys.readouterr().out)["links"]["piston4"]["distance_m"] == 0.15
