"""Options of the commands that read a cab-motion log (``inspect``, ``plan``, ``sweep``).

One set of options, one reading: :func:`read_options` turns them into the keywords of
:func:`loadersim.motion.logread.read_log` (and of the block-wise reader ``plan`` uses),
with ``option_names="cli"`` so that every message names the flag as typed here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError

ColumnOption = Annotated[
    list[str] | None,
    typer.Option(
        "--column",
        help="Map columns of the log: CANONICAL=NAME, or a comma list "
        "(--column t=time,omega_x=wx,omega_y=wy); canonical names t, omega_x, omega_y, "
        "omega_z, a_x, a_y, a_z. Common IMU names (time, timestamp, wx, gyro_x, "
        "angular_velocity.x, ax, accel_x, linear_acceleration.x, ...) are recognised "
        "without it, and said so.",
    ),
]
TimeUnitOption = Annotated[str, typer.Option("--time-unit", help="Unit of t: s, ms, us or ns.")]
OmegaUnitOption = Annotated[
    str, typer.Option("--omega-unit", help="Unit of the rates: rad/s or deg/s.")
]
AccelUnitOption = Annotated[
    str,
    typer.Option("--accel-unit", help="Unit of the accelerations: m/s2 (or m/s^2) or g."),
]
ResampleOption = Annotated[
    bool,
    typer.Option(
        "--resample",
        help="Bridge gaps of up to 10 steps by linear interpolation. Jittered time "
        "stamps are resampled onto the median rate without it; either is said in the "
        "output and in summary.json.",
    ),
]


def parse_columns(items: list[str] | None) -> dict[str, str]:
    """``["t=time_s", "omega_x=wx,omega_y=wy"]`` -> ``{"t": "time_s", ...}``.

    Each item is one ``CANONICAL=NAME`` or a comma list of them; a canonical name
    given twice is refused (the reader refuses two names on one column).
    """
    out: dict[str, str] = {}
    for item in items or []:
        for it in item.split(","):
            if "=" not in it:
                raise InputError(
                    f"--column {it.strip()!r}: give CANONICAL=NAME, e.g. --column t=time or "
                    "--column t=time,omega_x=wx"
                )
            k, v = (x.strip() for x in it.split("=", 1))
            if k in out:
                raise InputError(
                    f"--column {k} given twice ({out[k]!r} and {v!r}); give each canonical "
                    "name once"
                )
            out[k] = v
    return out


def read_options(column, time_unit, omega_unit, accel_unit, resample) -> dict:
    """The keywords of :func:`loadersim.read_log` from the command's log-reading options."""
    return {
        "columns": parse_columns(column),
        "time_unit": time_unit,
        "omega_unit": omega_unit,
        "acc_unit": accel_unit,
        "resample": resample,
        "option_names": "cli",
    }


def read(log: Path, column, time_unit, omega_unit, accel_unit, resample):
    """Read and validate the log with the command's options (:func:`loadersim.read_log`)."""
    from ..motion.cablog import read_log

    return read_log(log, **read_options(column, time_unit, omega_unit, accel_unit, resample))


def print_notes(notes) -> None:
    """One ``note:`` line for each thing reading did to the log (columns, units, grid)."""
    for note in notes:
        print(f"note: {note}")
