"""``loadersim design-sweep``: every design planned on every log (docs/studies.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._app import app, load_design
from ._log import (
    AccelUnitOption,
    ColumnOption,
    OmegaUnitOption,
    ResampleOption,
    TimeUnitOption,
    read,
)
from ._output import output_dir
from ._study import SchedulerOption, WorkersOption, cluster_from
from ._types import positive

_FGR = "Cut-off f_gr of the low-pass filter [Hz] (below every log's Nyquist frequency)."
FgrOption = Annotated[float, typer.Option("--fgr-hz", click_type=positive("Hz"), help=_FGR)]


@app.command("design-sweep", short_help="Every design planned on every log: forces, power, use.")
def design_sweep_command(
    designs: Annotated[
        list[Path],
        typer.Argument(
            help="Design files (TOML, the format of `loadersim geometry --toml`), one or more.",
            dir_okay=False,
            show_default=False,
        ),
    ],
    log: Annotated[
        list[Path],
        typer.Option(
            "--log",
            help="Cab-motion log (.csv or .parquet), as `loadersim plan` reads it; "
            "give --log once per log.",
            dir_okay=False,
            show_default=False,
        ),
    ],
    output: Annotated[
        Path,
        typer.Option(
            "-o", "--output", help="Directory for design_sweep.csv, summary.json and the PNGs."
        ),
    ] = Path("design-sweep"),
    fgr_hz: FgrOption = 7.0,
    column: ColumnOption = None,
    time_unit: TimeUnitOption = "s",
    omega_unit: OmegaUnitOption = "rad/s",
    accel_unit: AccelUnitOption = "m/s2",
    resample: ResampleOption = False,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
):
    """Plan each DESIGN on each --log (the low-pass f_gr, zero-phase, the washout: the
    planner's defaults otherwise) and write, per (design, log) pair, the peak forces,
    the median, RMS and peak powers, the peak speeds, the stroke used, the share of each
    limit, the violations and the Pearson coefficients; heat maps by design and log;
    each design's worst case over the logs is printed."""
    from ..planning.options import PlanOptions
    from ..studies.design_sweep import design_sweep

    cluster = cluster_from(workers, scheduler)
    mechs = [load_design(d) for d in designs]
    logs = [read(lg, column, time_unit, omega_unit, accel_unit, resample) for lg in log]
    with output_dir(output, "design-sweep", inputs=[*designs, *log]) as tmp:
        sweep = design_sweep(
            mechs, logs, options=PlanOptions(f_gr=fgr_hz), cluster=cluster, progress=True
        )
        summary = sweep.summary()
        summary["design_files"] = [str(d) for d in designs]
        summary["log_files"] = [str(lg) for lg in log]
        from ..output.results import save_design_sweep

        written = save_design_sweep(sweep, tmp, summary)
    _print(summary)
    print(f"written to {output}/: {', '.join(p.name for p in written)}")


def _print(summary: dict) -> None:
    n = len(summary["logs"])
    print(f"design sweep: {len(summary['designs'])} designs x {n} logs on {summary['where']}")
    print(
        f"{'design':28s} {'within limits':>13s} {'outside':>7s} {'worst F/Fmax':>12s} "
        f"{'sd/vmax':>8s} {'stroke':>7s} {'median |N| [W]':>14s}"
    )
    for d in summary["per_design"]:
        name = f"{d['index']}: {d['name']}"[:28]
        print(
            f"{name:28s} {d['logs_within_limits']:>9d}/{n:<3d} {d['logs_outside_strokes']:>7d} "
            f"{d['worst_force_use']:12.3f} {d['worst_speed_use']:8.3f} "
            f"{d['worst_stroke_use']:7.3f} {d['worst_median_abs_power']:14.1f}"
        )
