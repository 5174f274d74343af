"""Dynamics commands: ``statics`` (gravity forces over the workspace) and ``forces``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import LoadersimError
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
from .kinematics import PitchArgument, RollArgument, angles_pose


@app.command(short_help="Forces that hold the cab at rest, over the workspace (PNG).")
def statics(
    output: Annotated[
        Path, typer.Option("-o", "--output", help="PNG file of the force maps.", dir_okay=False)
    ] = Path("statics.png"),
    n: GridOption = 121,
    extent_deg: ExtentOption = 25.0,
    design: DesignOption = None,
    force: ForceOption = False,
    json: JsonOption = False,
):
    """Map the actuator forces F1, F4 that hold the cab at rest; write a PNG, print the peaks."""
    import numpy as np

    from ..mechanism.statics import statics_map

    target = png_target(output, "the force map", force=force, inputs=[design])
    mech = load_design(design)
    half = np.deg2rad(extent_deg)
    sm = statics_map(mech, roll_max=half, pitch_max=half, n=n)
    from ..output.results import write_png

    write_png(target, sm.plot(), dpi=110)
    summ = sm.summary()
    if json:
        echo_json({**summ, "png": str(output)})
        return
    print(f"forces holding the cab at rest (mass {mech.mass:g} kg), design '{mech.name}':")
    for name in ("F1", "F4"):
        print(
            f"  |{name}| <= {summ[f'max_abs_{name}_N']:8.1f} N over the workspace, "
            f"<= {summ[f'max_abs_{name}_measured_box_N']:8.1f} N over the measured ranges "
            f"(limit {summ[f'force_max_{name}_N']:g} N)"
        )
    print(f"maps written to {output}")


#: The rates and accelerations of ``forces`` as typed: rad/s, rad/s^2 (deg with --deg).
_RATE = Number(unit="rad/s, or deg/s with --deg")
_ACC = Number(unit="rad/s^2, or deg/s^2 with --deg")


@app.command(context_settings=NUMERIC_ARGS, short_help="Actuator forces of one state (Eq. 3.7).")
def forces(
    roll: RollArgument,
    pitch: PitchArgument,
    roll_rate: Annotated[
        float,
        typer.Option("--roll-rate", click_type=_RATE, help="Roll rate [rad/s] (deg/s with --deg)."),
    ] = 0.0,
    pitch_rate: Annotated[
        float,
        typer.Option(
            "--pitch-rate", click_type=_RATE, help="Pitch rate [rad/s] (deg/s with --deg)."
        ),
    ] = 0.0,
    roll_acc: Annotated[
        float,
        typer.Option(
            "--roll-acc", click_type=_ACC, help="Roll acceleration [rad/s^2] (deg/s^2 with --deg)."
        ),
    ] = 0.0,
    pitch_acc: Annotated[
        float,
        typer.Option(
            "--pitch-acc",
            click_type=_ACC,
            help="Pitch acceleration [rad/s^2] (deg/s^2 with --deg).",
        ),
    ] = 0.0,
    deg: Annotated[bool, typer.Option("--deg", help="Angles and their rates in degrees.")] = False,
    design: DesignOption = None,
    json: JsonOption = False,
):
    """Actuator forces for one state: ROLL PITCH and their rates and accelerations (Eq. 3.7).

    ROLL and PITCH in radians (degrees with --deg). The rates are those of the angles
    of R = Rx(roll) Ry(pitch): omega_x = roll_rate, omega_y = pitch_rate cos(roll).
    """
    import numpy as np

    mech = load_design(design)
    x = np.array([roll, pitch, roll_rate, pitch_rate, roll_acc, pitch_acc], dtype=float)
    if deg:
        x = np.deg2rad(x)
    _check_state(x, [roll, pitch, roll_rate, pitch_rate, roll_acc, pitch_acc], deg)
    angles_pose(mech, roll, pitch, deg)  # a state outside the workspace: one line
    result = _state_forces(mech, x)
    if json:
        echo_json(result)
        return
    _print_forces(mech, result)


def _check_state(x, given, deg: bool) -> None:
    """Refuse a state ``x`` (shape (6,), rad, rad/s, rad/s^2) outside the sane bounds.

    ``given`` holds the six numbers as typed (for the message); ``deg`` says whether
    they were in degrees.
    """
    import numpy as np

    # Far beyond any cab's motion (the paper's logs reach 4.5 rad/s), and the forces
    # of any plausible design stay finite within them: rad, rad/s, rad/s^2.
    bound = np.array([1e3, 1e3, 1e3, 1e3, 1e6, 1e6])
    if not np.all(np.abs(x) <= bound):
        names = ("ROLL =", "PITCH =", "--roll-rate", "--pitch-rate", "--roll-acc", "--pitch-acc")
        i = int(np.argmin(np.abs(x) <= bound))
        unit = ("rad", "rad/s", "rad/s^2")[i // 2]
        lim = (
            f"{np.rad2deg(bound[i]):.4g} {unit.replace('rad', 'deg')}"
            if deg
            else f"{bound[i]:g} {unit}"
        )
        raise LoadersimError(f"{names[i]} {given[i]:g}: give a finite number within +-{lim}")


def _state_forces(mech, x) -> dict:
    """Joint motion, force split (Eq. 3.7) and power for the state ``x`` (shape (6,)).

    ``x`` is roll, pitch [rad], their rates [rad/s] and accelerations [rad/s^2].
    """
    import numpy as np

    from ..mechanism.differential import accelerations_from_epsilon, joint_jacobian
    from ..mechanism.dynamics import actuator_power, force_split

    q, qd, qdd = x[0:2], x[2:4], x[4:6]
    s = mech.inverse(q)
    sd = joint_jacobian(mech, s) @ qd
    cr, sr = np.cos(q[0]), np.sin(q[0])
    eps_xy = np.array([qdd[0], qdd[1] * cr - qd[0] * qd[1] * sr])
    sdd = accelerations_from_epsilon(mech, s, sd, eps_xy)
    split = force_split(mech, s, sd, sdd)
    N = actuator_power(split.total, sd)
    return {
        "roll": q[0],
        "pitch": q[1],
        "roll_rate": qd[0],
        "pitch_rate": qd[1],
        "roll_acc": qdd[0],
        "pitch_acc": qdd[1],
        "s": s,
        "sd": sd,
        "sdd": sdd,
        "F": split.total,
        "F_gravity": split.gravity,
        "F_inertia": split.inertia,
        "F_gyroscopic": split.gyroscopic,
        "F_friction": split.friction,
        "power": N,
        "within_force_limits": bool(np.all(np.abs(split.total) <= mech.force_max)),
        "within_speed_limits": bool(np.all(np.abs(sd) <= mech.speed_max)),
    }


def _print_forces(mech, result: dict) -> None:
    """Print the table of ``forces`` for one state's ``result`` (from ``_state_forces``)."""
    import numpy as np

    print(
        f"state: roll {np.rad2deg(result['roll']):+.3f} deg, "
        f"pitch {np.rad2deg(result['pitch']):+.3f} deg"
    )
    print(f"{'':22s} {'actuator 1':>12s} {'actuator 4':>12s}")
    rows = (
        ("length [m]", result["s"], "{:12.6f}"),
        ("rate [m/s]", result["sd"], "{:+12.6f}"),
        ("acceleration [m/s^2]", result["sdd"], "{:+12.5f}"),
        ("force [N]", result["F"], "{:+12.2f}"),
        ("  gravity [N]", result["F_gravity"], "{:+12.2f}"),
        ("  inertia [N]", result["F_inertia"], "{:+12.2f}"),
        ("  gyroscopic [N]", result["F_gyroscopic"], "{:+12.2f}"),
        *((("  friction [N]", result["F_friction"], "{:+12.2f}"),) if mech.friction else ()),
        ("power [W]", result["power"], "{:+12.2f}"),
    )
    for label, v, fmt in rows:
        print(f"{label:22s} {fmt.format(v[0])} {fmt.format(v[1])}")
    fmax, vmax = mech.force_max, mech.speed_max
    print(
        f"limits: force {fmax[0]:g} / {fmax[1]:g} N "
        f"({'within' if result['within_force_limits'] else 'EXCEEDED'}), "
        f"speed {vmax[0]:g} / {vmax[1]:g} m/s "
        f"({'within' if result['within_speed_limits'] else 'EXCEEDED'})"
    )
