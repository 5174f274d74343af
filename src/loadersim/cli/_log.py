"""Options of the commands that read a cab-motion log (``inspect``, ``plan``, ``sweep``)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError

ColumnOption = Annotated[
    list[str] | None,
    typer.Option(
        "--column",
        help="Map a column of the log: CANONICAL=NAME (t, omega_x, omega_y, omega_z, a_x, "
        "a_y, a_z); repeat as needed.",
    ),
]
TimeUnitOption = Annotated[str, typer.Option("--time-unit", help="Unit of t: s or ms.")]
OmegaUnitOption = Annotated[
    str, typer.Option("--omega-unit", help="Unit of the rates: rad/s or deg/s.")
]
AccUnitOption = Annotated[
    str, typer.Option("--acc-unit", help="Unit of the accelerations: m/s2 or g.")
]
ResampleOption = Annotated[
    bool,
    typer.Option(
        "--resample",
        help="Resample non-uniform sampling onto a uniform grid (linear interpolation; "
        "said so in the output).",
    ),
]


def parse_columns(items: list[str] | None) -> dict[str, str]:
    """``["t=time_s", ...]`` -> ``{"t": "time_s", ...}``."""
    out = {}
    for it in items or []:
        if "=" not in it:
            raise InputError(f"--column {it!r}: give CANONICAL=NAME, e.g. --column t=time_s")
        k, v = it.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def read_options(column, time_unit, omega_unit, acc_unit, resample) -> dict:
    """The keywords of :func:`loadersim.read_log` from the command's log-reading options."""
    return {
        "columns": parse_columns(column),
        "time_unit": time_unit,
        "omega_unit": omega_unit,
        "acc_unit": acc_unit,
        "resample": resample,
    }


def read(log: Path, column, time_unit, omega_unit, acc_unit, resample):
    """Read and validate the log with the command's options (:func:`loadersim.read_log`)."""
    from ..motion.cablog import read_log

    return read_log(log, **read_options(column, time_unit, omega_unit, acc_unit, resample))
