"""MJCF model of a :class:`~loadersim.Mechanism` for the MuJoCo cross-check.

:func:`mjcf_from_mechanism` writes the closed chain at its reference pose: rockers
on hinges about x_r, the platform on a ball joint at B2, each actuator a cylinder on
a universal joint carrying a piston on a slide, and the spherical joints outside the
tree (B3, B1, C4) as site-based connect equalities (``docs/mujoco-crosscheck.md``).
:mod:`loadersim.testing.crosscheck` drives it.
"""

from __future__ import annotations

import numpy as np

from ..errors import DesignError
from ..mechanism.dynamics import G_Z, LinkInertia
from ..mechanism.geometry import Mechanism

__all__ = [
    "CONNECTS",
    "LINK_BODIES",
    "LINK_MASS_KG",
    "mjcf_from_assembly",
    "mjcf_from_mechanism",
    "unit",
]

#: Default mass of the links the paper's model treats as massless [kg]: small enough
#: that its inertial and gravity forces (~1e-10 kg * 10 m/s^2 = 1e-9 N) are below 1e-12
#: of the cab's (~1e3 N), large enough that MuJoCo accepts the bodies as moving (its
#: bound is mjMINVAL = 1e-15 on mass and inertia).
LINK_MASS_KG = 1e-10
#: Radius of gyration of the near-massless links [m]: their inertia is m * r^2.
LINK_GYRATION_M = 0.1
#: The connect equalities of spherical joints outside the kinematic tree:
#: (name, site on body 1, site on body 2). Order fixes the rows of ``efc_J[:ne]``.
LINK_BODIES = ("rocker2", "rocker3", "cylinder1", "piston1", "cylinder4", "piston4")
CONNECTS = (
    ("B3", "rocker3_B3", "platform_B3"),
    ("B1", "piston1_B1", "platform_B1"),
    ("C4", "piston4_C4", "rocker2_C4"),
)


def _fmt(v) -> str:
    """Numbers for MJCF attributes, at full (round-trip) precision."""
    return " ".join(repr(float(x)) for x in np.ravel(v))


def unit(v: np.ndarray) -> np.ndarray:
    """v / |v|, shape (3,)."""
    return v / np.linalg.norm(v)


def _universal_axes(e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two hinge axes (a, b) of a universal joint for an actuator along e.

    (a, b, e) is right-handed and orthonormal: a is horizontal (perpendicular to z_r
    and e) unless e is vertical, so the cross of the joint is far from gimbal lock
    over the workspace.
    """
    a = np.cross(e, [0.0, 0.0, 1.0])
    if np.linalg.norm(a) < 1e-6:
        a = np.cross(e, [1.0, 0.0, 0.0])
    a = unit(a)
    b = np.cross(e, a)
    return a, b


def _link_inertials(mech: Mechanism, links, link_mass: float) -> dict[str, str]:
    """``<inertial>`` element of each link body, in the body's frame at qpos0.

    The body frames are parallel to the base axes at the reference pose; rockers have
    their origin at A2 (A3), cylinders and pistons at A1 (A4). A link not given in
    ``links`` gets ``link_mass`` (near-massless). A slender cylinder or piston of
    transverse moment I_t gets the inertia I_t (1 - e e^T) + I_ax e e^T with a
    near-zero axial moment I_ax (MuJoCo needs a positive definite tensor).
    """
    li = link_mass * LINK_GYRATION_M**2
    tiny = f'<inertial pos="0 0 0" mass="{link_mass!r}" diaginertia="{li!r} {li!r} {li!r}"/>'
    out = {n: tiny for n in LINK_BODIES}
    if links is None:
        return out
    p = mech.points

    def full(t):  # MJCF fullinertia order: Ixx Iyy Izz Ixy Ixz Iyz
        return _fmt([t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[0, 2], t[1, 2]])

    for name, pivot in (("rocker2", "A2"), ("rocker3", "A3")):
        rk = getattr(links, name)
        if rk is not None:
            inertia = np.asarray(rk.inertia) + li * np.eye(3)
            mass = max(rk.mass, link_mass)  # MuJoCo needs a positive mass
            out[name] = (
                f'<inertial pos="{_fmt(rk.centre - p[pivot])}" mass="{mass!r}" '
                f'fullinertia="{full(inertia)}"/>'
            )
    for i, base, tip in (("1", "A1", "B1"), ("4", "A4", "C4")):
        e = unit(p[tip] - p[base])
        s_ref = float(np.linalg.norm(p[tip] - p[base]))
        for part in ("cylinder", "piston"):
            lk = getattr(links, f"{part}{i}")
            if lk is None:
                continue
            d = lk.distance if part == "cylinder" else s_ref - lk.distance
            # Transverse moment, plus li so that MuJoCo's bounds hold; the axial moment
            # li is what the slender model neglects (its effect ~1e-12 kg m^2 * eps).
            inertia = (lk.inertia + li) * (np.eye(3) - np.outer(e, e)) + li * np.outer(e, e)
            out[f"{part}{i}"] = (
                f'<inertial pos="{_fmt(d * e)}" mass="{max(lk.mass, link_mass)!r}" '
                f'fullinertia="{full(inertia)}"/>'
            )
    return out


#: Compiler, options (gravity G_Z [m/s^2] along z_r, docs/design.md; no contacts) and
#: joint and equality defaults of the model.
_SETTINGS = f"""  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 {G_Z!r}" integrator="Euler" cone="elliptic">
    <flag contact="disable"/>
  </option>
  <default>
    <joint armature="0" damping="0" stiffness="0" frictionloss="0" limited="false"/>
    <!-- Stiff, critically damped soft equalities; the force extraction projects the
         constraint forces out, so these only matter for forward simulation. -->
    <equality solref="0.002 1" solimp="0.99 0.99 0.001"/>
  </default>"""
#: The motors F1, F4 [N] on the slides, gear 1: positive when the actuator pushes.
_ACTUATORS = """  <actuator>
    <motor name="F1" joint="s1" gear="1"/>
    <motor name="F4" joint="s4" gear="1"/>
  </actuator>"""


def _leg_xml(i: str, base: np.ndarray, tip: np.ndarray, tip_name: str, inertial: dict) -> str:
    """MJCF of actuator ``i``: cylinder on a universal joint at ``base``, piston on a slide."""
    e = unit(tip - base)
    a, b = _universal_axes(e)
    return f"""
    <body name="cylinder{i}" pos="{_fmt(base)}">
      {inertial[f"cylinder{i}"]}
      <joint name="u{i}a" type="hinge" pos="0 0 0" axis="{_fmt(a)}"/>
      <joint name="u{i}b" type="hinge" pos="0 0 0" axis="{_fmt(b)}"/>
      <body name="piston{i}" pos="0 0 0">
        {inertial[f"piston{i}"]}
        <joint name="s{i}" type="slide" pos="0 0 0" axis="{_fmt(e)}"/>
        <site name="piston{i}_{tip_name}" pos="{_fmt(tip - base)}"/>
      </body>
    </body>"""


def mjcf_from_mechanism(
    mech: Mechanism,
    *,
    link_mass: float = LINK_MASS_KG,
    links: LinkInertia | None = None,
    points=None,
    axes=None,
) -> str:
    """MJCF model of the closed-chain platform at its reference pose (``qpos0``).

    Parameters
    ----------
    mech : Mechanism
        The design: its joint centres, the platform's mass properties and its links.
    link_mass : float, default :data:`LINK_MASS_KG` [kg]
        Mass of each rocker, cylinder and piston (massless in the paper's model),
        with inertia ``link_mass * 0.1**2`` [kg m^2] about each axis.
    links : LinkInertia, optional
        Real masses of the links, as :func:`loadersim.mechanism.dynamics.inverse_dynamics`
        takes them; default None: the design's (``mech.links``). Links not given (all,
        for a design without link masses) get ``link_mass``.
    points, axes : mapping of str to ndarray, shape (3,), optional
        Joint centres [m] and the hinge axes of ``A2``, ``A3`` to build instead of the
        design's (an as-built :class:`~loadersim.mechanism.assembly.Assembly`'s, see
        :func:`mjcf_from_assembly`); default None: ``mech.points``, x_r.

    Returns
    -------
    str
        MJCF XML. Joints ``rocker2``, ``rocker3`` (hinges about x_r), ``platform_B2``
        (ball), ``u1a``, ``u1b``, ``u4a``, ``u4b`` (universal joints), ``s1``, ``s4``
        (slides, qpos = s - s_ref [m]); equalities ``B3``, ``B1``, ``C4``
        (site-based connects); motors ``F1``, ``F4`` [N] on the slides, gear 1.
    """
    if not (np.isfinite(link_mass) and link_mass > 0):
        raise DesignError(f"link_mass must be a positive number of kg, got {link_mass!r}")
    if links is not None and not isinstance(links, LinkInertia):
        raise DesignError(f"links must be a LinkInertia or None, got {type(links).__name__}")
    links = mech.links if links is None else links
    p = mech.points if points is None else points
    ax = {"A2": (1.0, 0.0, 0.0), "A3": (1.0, 0.0, 0.0)} if axes is None else axes
    A1, A2, A3, A4, B1, B2, B3, C4, Op, Ok = (
        p[n] for n in ("A1", "A2", "A3", "A4", "B1", "B2", "B3", "C4", "Op", "Ok")
    )
    I = mech.inertia  # noqa: E741, about Ok in platform axes = base axes at the reference pose
    full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    inertial = _link_inertials(mech, links, link_mass)
    legs = _leg_xml("1", A1, B1, "B1", inertial) + _leg_xml("4", A4, C4, "C4", inertial)
    connects = "\n".join(
        f'    <connect name="{n}" site1="{s1}" site2="{s2}"/>' for n, s1, s2 in CONNECTS
    )
    return f"""<mujoco model="loadersim {mech.name}">
  <!-- Generated by loadersim.testing.crosscheck.mjcf_from_mechanism: closed-chain model of the
       2-DOF cab platform at its reference pose (Knapczyk & Tora 2014, section 2). -->
{_SETTINGS}
  <worldbody>
    <body name="rocker2" pos="{_fmt(A2)}">
      {inertial["rocker2"]}
      <joint name="rocker2" type="hinge" pos="0 0 0" axis="{_fmt(ax["A2"])}"/>
      <site name="rocker2_B2" pos="{_fmt(B2 - A2)}"/>
      <site name="rocker2_C4" pos="{_fmt(C4 - A2)}"/>
      <body name="platform" pos="{_fmt(Op - A2)}">
        <inertial pos="{_fmt(Ok - Op)}" mass="{mech.mass!r}" fullinertia="{_fmt(full)}"/>
        <joint name="platform_B2" type="ball" pos="{_fmt(B2 - Op)}"/>
        <site name="platform_B1" pos="{_fmt(B1 - Op)}"/>
        <site name="platform_B3" pos="{_fmt(B3 - Op)}"/>
      </body>
    </body>
    <body name="rocker3" pos="{_fmt(A3)}">
      {inertial["rocker3"]}
      <joint name="rocker3" type="hinge" pos="0 0 0" axis="{_fmt(ax["A3"])}"/>
      <site name="rocker3_B3" pos="{_fmt(B3 - A3)}"/>
    </body>{legs}
  </worldbody>
  <equality>
{connects}
  </equality>
{_ACTUATORS}
</mujoco>
"""


def mjcf_from_assembly(asm, *, link_mass: float = LINK_MASS_KG) -> str:
    """MJCF model of an as-built :class:`~loadersim.mechanism.assembly.Assembly`.

    The model of :func:`mjcf_from_mechanism` built from the assembly's joint centres
    and hinge axes at its reference configuration (massless links: ``link_mass``).
    """
    return mjcf_from_mechanism(asm.nominal, link_mass=link_mass, points=asm.points, axes=asm.axes)
