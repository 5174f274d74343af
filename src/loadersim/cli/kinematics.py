"""Kinematics commands: ``geometry``, ``fk``, ``ik``, ``workspace``."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from ._app import (
    NUMERIC_ARGS,
    DesignOption,
    ExtentOption,
    GridOption,
    JsonOption,
    ReplacePngOption,
    app,
    echo_json,
    load_design,
    png_target,
)


def _design_dict(mech) -> dict:
    d = mech.to_dict()
    d["derived"] = {
        "s_reference_m": mech.s_reference.tolist(),
        "dimensions_m": mech.dimensions,
    }
    return d


@app.command()
def geometry(
    design: DesignOption = None,
    json: JsonOption = False,
    toml: Annotated[
        bool, typer.Option("--toml", help="Print the design as a TOML design file.")
    ] = False,
):
    """Show the design: joint centres, mass properties and actuator limits."""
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
            f"speed {lim.speed_max:g} m/s, force {lim.force_max:g} N"
            + (
                f"; friction {fr.viscous[j]:g} N s/m, Coulomb {fr.coulomb[j]:g} N"
                if fr is not None
                else "; frictionless"
            )
        )
    s = mech.s_reference
    print(f"reference lengths: s1 = {s[0]:.9f} m, s4 = {s[1]:.9f} m")


@app.command(context_settings=NUMERIC_ARGS)
def fk(
    s1: Annotated[float, typer.Argument(help="Length of actuator 1 [m].")],
    s4: Annotated[float, typer.Argument(help="Length of actuator 4 [m].")],
    design: DesignOption = None,
    json: JsonOption = False,
):
    """Direct position problem: actuator lengths S1 S4 [m] -> roll, pitch and joint centres."""
    from ..mechanism.geometry import POINT_NAMES

    mech = load_design(design)
    pose = mech.forward([s1, s4])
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


@app.command(context_settings=NUMERIC_ARGS)
def ik(
    roll: Annotated[float, typer.Argument(help="Roll angle [rad] (degrees with --deg).")],
    pitch: Annotated[float, typer.Argument(help="Pitch angle [rad] (degrees with --deg).")],
    deg: Annotated[bool, typer.Option("--deg", help="ROLL and PITCH are in degrees.")] = False,
    design: DesignOption = None,
    json: JsonOption = False,
):
    """Inverse position problem: ROLL PITCH -> actuator lengths s1, s4 [m]."""
    import numpy as np

    mech = load_design(design)
    q = np.deg2rad([roll, pitch]) if deg else np.array([roll, pitch])
    s = mech.inverse(q)
    if json:
        echo_json({"roll": float(q[0]), "pitch": float(q[1]), "s1": float(s[0]), "s4": float(s[1])})
        return
    print(f"roll = {q[0]:+.9f} rad, pitch = {q[1]:+.9f} rad")
    print(f"s1 = {s[0]:.9f} m\ns4 = {s[1]:.9f} m")


@app.command()
def workspace(
    output: Annotated[
        Path, typer.Option("-o", "--output", help="PNG file of the workspace map.", dir_okay=False)
    ] = Path("workspace.png"),
    n: GridOption = 201,
    extent_deg: ExtentOption = 25.0,
    design: DesignOption = None,
    force: ReplacePngOption = False,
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
