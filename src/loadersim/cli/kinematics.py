"""Kinematics commands: ``geometry``, ``fk``, ``ik``, ``workspace``."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from ..errors import WorkspaceError
from ._app import (
    NUMERIC_ARGS,
    DesignOption,
    ExtentOption,
    ForceOption,
    GridOption,
    JsonOption,
    app,
    echo_json,
    load_design,
    png_target,
)
from ._types import Number

#: An actuator length as typed (``fk S1 S4``).
LENGTH = Number(unit="m")
#: An angle as typed (``ik``, ``forces``): radians, or degrees with ``--deg``.
ANGLE = Number(unit="rad, or deg with --deg")
RollArgument = Annotated[
    float,
    typer.Argument(click_type=ANGLE, help="Roll angle about x_r [rad]; in degrees with --deg."),
]
PitchArgument = Annotated[
    float,
    typer.Argument(
        click_type=ANGLE, help="Pitch angle about the rolled y axis [rad]; in degrees with --deg."
    ),
]
#: Beyond this magnitude [rad] (57 deg) no cab platform reaches: numbers typed as
#: radians but this large were most likely meant in degrees.
LOOKS_LIKE_DEGREES = 1.0


def lengths_pose(mech, s1: float, s4: float):
    """The pose of the lengths S1 S4 [m] as typed; one line naming them where there is none."""
    lo, hi = mech.stroke[:, 0], mech.stroke[:, 1]
    for i, (name, v) in enumerate((("S1", s1), ("S4", s4))):
        if not lo[i] <= v <= hi[i]:
            raise WorkspaceError(
                f"{name} = {v:g} m is outside the stroke {lo[i]:g} ... {hi[i]:g} m of actuator "
                f"{(1, 4)[i]}; give a length within it (`loadersim geometry` lists the strokes)"
            )
    pose = mech.forward([s1, s4], strict=False)
    if not bool(pose.valid):
        raise WorkspaceError(
            f"S1 = {s1:g} m, S4 = {s4:g} m cannot be assembled (a loop of the mechanism does "
            "not close); `loadersim ik ROLL PITCH` gives the lengths of a pose"
        )
    return pose


def angles_pose(mech, roll: float, pitch: float, deg: bool):
    """The pose of ROLL PITCH as typed (degrees with ``deg``).

    Outside the workspace: one line naming the angles as typed, the workspace's
    extent along each axis and, for radians beyond any platform's reach, ``--deg``.
    """
    import numpy as np

    from ..mechanism.kinematics import pose_from_angles
    from ..mechanism.workspace import axis_range

    q = np.deg2rad([roll, pitch]) if deg else np.array([roll, pitch], dtype=float)
    pose = pose_from_angles(mech, q, strict=False)
    if bool(pose.valid):
        return pose
    unit = "deg" if deg else "rad"
    why = "cannot be assembled"
    if bool(pose.assembled):
        s = pose.s
        i = int(np.argmax((s < mech.stroke[:, 0]) | (s > mech.stroke[:, 1])))
        why = f"needs s{(1, 4)[i]} = {s[i]:.4g} m, outside the stroke of actuator {(1, 4)[i]}"
    r = np.rad2deg(axis_range(mech, 0, np.deg2rad(89.0)))
    p = np.rad2deg(axis_range(mech, 1, np.deg2rad(89.0)))
    hint = (
        "; these look like degrees: add --deg"
        if not deg and max(abs(roll), abs(pitch)) > LOOKS_LIKE_DEGREES
        else ""
    )
    raise WorkspaceError(
        f"ROLL = {roll:g} {unit}, PITCH = {pitch:g} {unit} {why}: the workspace reaches "
        f"{r[0]:+.1f} ... {r[1]:+.1f} deg of roll (at zero pitch) and {p[0]:+.1f} ... "
        f"{p[1]:+.1f} deg of pitch (at zero roll){hint}"
    )


def _design_dict(mech) -> dict:
    d = mech.to_dict()
    d["derived"] = {
        "s_reference_m": mech.s_reference.tolist(),
        "dimensions_m": mech.dimensions,
    }
    return d


@app.command(short_help="The design: joints, masses, actuator limits.")
def geometry(
    design: DesignOption = None,
    json: JsonOption = False,
    toml: Annotated[
        bool, typer.Option("--toml", help="Print the design as a TOML design file.")
    ] = False,
):
    """Show the design: joint centres, mass properties and actuator limits.

    Without --design: the project's reference design, after Knapczyk & Tora (2014);
    its numbers, frames and provenance are in docs/design.md.
    """
    from ..mechanism.geometry import POINT_NAMES

    mech = load_design(design)
    if toml:
        import tomli_w

        sys.stdout.write(tomli_w.dumps(mech.to_dict()))
        return
    if json:
        echo_json(_design_dict(mech))
        return
    print(f"design: {mech.name}  ({mech.description})")
    print("joint centres at the reference pose, base frame [m]:")
    for n in POINT_NAMES:
        x, y, z = mech.points[n]
        print(f"  {n:3s} {x:9.4f} {y:9.4f} {z:9.4f}")
    print(f"platform mass {mech.mass:g} kg; inertia about Ok, platform axes [kg m^2]:")
    for row in mech.inertia:
        print("  " + " ".join(f"{v:9.3f}" for v in row))
    dims = ", ".join(f"{k} = {v:.4f}" for k, v in mech.dimensions.items())
    print(f"dimensions [m] (Eq. 3.2): {dims}")
    for j, (i, lim) in enumerate(zip((1, 4), mech.limits, strict=True)):
        fr = mech.friction
        print(
            f"actuator {i}: stroke {lim.stroke_min:g} ... {lim.stroke_max:g} m, "
            f"speed {lim.speed_max:g} m/s, acceleration {lim.accel_max:g} m/s^2, "
            f"force {lim.force_max:g} N"
            + (
                f"; friction {fr.viscous[j]:g} N s/m, Coulomb {fr.coulomb[j]:g} N"
                if fr is not None
                else "; frictionless"
            )
        )
    if mech.links is not None:
        parts = ", ".join(f"{n} {p.mass:g} kg" for n, p in mech.links.parts().items())
        print(f"link masses: {parts}")
    s = mech.s_reference
    print(f"reference lengths: s1 = {s[0]:.9f} m, s4 = {s[1]:.9f} m")


@app.command(
    context_settings=NUMERIC_ARGS, short_help="Actuator lengths S1 S4 -> roll, pitch (Eq. 3.1)."
)
def fk(
    s1: Annotated[
        float,
        typer.Argument(click_type=LENGTH, help="Length |A1B1| of actuator 1 (rear) [m]."),
    ],
    s4: Annotated[
        float,
        typer.Argument(click_type=LENGTH, help="Length |A4C4| of actuator 4 (lateral) [m]."),
    ],
    design: DesignOption = None,
    json: JsonOption = False,
):
    """Direct position problem: actuator lengths S1 S4 [m] -> roll, pitch and joint centres.

    S1 and S4 are in metres, each within its actuator's stroke (`loadersim geometry`).
    Roll and pitch are those of R = Rx(roll) Ry(pitch) (docs/conventions.md).
    """
    from ..mechanism.geometry import POINT_NAMES

    mech = load_design(design)
    pose = lengths_pose(mech, s1, s4)
    if json:
        echo_json(
            {
                "roll": float(pose.roll),
                "pitch": float(pose.pitch),
                "R": pose.R.tolist(),
                "points": {n: pose.points[n].tolist() for n in POINT_NAMES},
            }
        )
        return
    print(f"s1 = {s1:.6f} m, s4 = {s4:.6f} m")
    print(
        f"roll  = {float(pose.roll):+.9f} rad ({math.degrees(pose.roll):+.4f} deg)\n"
        f"pitch = {float(pose.pitch):+.9f} rad ({math.degrees(pose.pitch):+.4f} deg)"
    )
    print("R = Rx(roll) Ry(pitch) =")
    for row in pose.R:
        print("  " + " ".join(f"{v:+.9f}" for v in row))
    print("joint centres [m]:")
    for n in POINT_NAMES:
        x, y, z = pose.points[n]
        print(f"  {n:3s} {x:+.6f} {y:+.6f} {z:+.6f}")


@app.command(
    context_settings=NUMERIC_ARGS, short_help="Roll, pitch -> actuator lengths s1, s4 (Eq. 3.1)."
)
def ik(
    roll: RollArgument,
    pitch: PitchArgument,
    deg: Annotated[bool, typer.Option("--deg", help="ROLL and PITCH are in degrees.")] = False,
    design: DesignOption = None,
    json: JsonOption = False,
):
    """Inverse position problem: ROLL PITCH -> actuator lengths s1, s4 [m].

    ROLL and PITCH are in radians (degrees with --deg): R = Rx(roll) Ry(pitch)
    (docs/conventions.md). `loadersim workspace` shows which poses the strokes reach.
    """
    mech = load_design(design)
    pose = angles_pose(mech, roll, pitch, deg)
    q, s = (pose.roll, pose.pitch), pose.s
    if json:
        echo_json({"roll": float(q[0]), "pitch": float(q[1]), "s1": float(s[0]), "s4": float(s[1])})
        return
    print(f"roll = {q[0]:+.9f} rad, pitch = {q[1]:+.9f} rad")
    print(f"s1 = {s[0]:.9f} m\ns4 = {s[1]:.9f} m")


@app.command(short_help="Map of the reachable roll and pitch (PNG).")
def workspace(
    output: Annotated[
        Path, typer.Option("-o", "--output", help="PNG file of the workspace map.", dir_okay=False)
    ] = Path("workspace.png"),
    n: GridOption = 201,
    extent_deg: ExtentOption = 25.0,
    design: DesignOption = None,
    force: ForceOption = False,
    json: JsonOption = False,
):
    """Map the (roll, pitch) workspace within the strokes; write a PNG, print the ranges."""
    import numpy as np

    from ..mechanism.workspace import coverage, workspace_map

    target = png_target(output, "the workspace map", force=force, inputs=[design])
    mech = load_design(design)
    wm = workspace_map(mech, roll_max=np.deg2rad(extent_deg), pitch_max=np.deg2rad(extent_deg), n=n)
    cov = coverage(mech)
    from ..output.results import write_png

    write_png(target, wm.plot(coverage=cov), dpi=120)
    summ = wm.summary()
    if json:
        echo_json({**summ, "measured_box_margin": cov.margin, "png": str(output)})
        return
    r0, r1 = np.rad2deg(summ["roll_range_rad"])
    p0, p1 = np.rad2deg(summ["pitch_range_rad"])
    print(
        f"roll  range at zero pitch: {r0:+.2f} ... {r1:+.2f} deg ({r1 - r0:.2f} deg peak to peak)"
    )
    print(
        f"pitch range at zero roll:  {p0:+.2f} ... {p1:+.2f} deg ({p1 - p0:.2f} deg peak to peak)"
    )
    print(
        f"measured ranges (roll {np.rad2deg(cov.roll_range):.1f} deg, pitch "
        f"{np.rad2deg(cov.pitch_range):.1f} deg peak to peak, centred): "
        f"{'covered' if cov.covered else 'NOT covered'}, margin x{cov.margin:.3f}"
    )
    print(
        f"inside the strokes: cond(Eq. 3.3) <= {summ['cond_max']:.3f}; smallest |r1y| = "
        f"{summ['min_abs_r1y']:.4f} m, |r2| = {summ['min_abs_r2']:.4f} m, four-bar "
        f"transmission sine = {summ['min_abs_transmission']:.3f}, rocker-angle sine = "
        f"{summ['min_abs_rockers']:.3f}"
    )
    print(
        f"grid {n} x {n} over +-{extent_deg:g} deg (resolution {2 * extent_deg / (n - 1):.3f} deg)"
    )
    print(f"map written to {output}")
