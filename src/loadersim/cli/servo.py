"""Servo-control command: ``loadersim simulate PLAN.csv -o SIMDIR``.

Reads a plan (the planner's ``plan.csv``: columns ``t, s1, s4, sd1, sd4, sdd1,
sdd4`` by name, SI units, an optional first comment line starting with ``#``),
simulates the closed loop with and without feed-forward at the same gains, and
writes ``SIMDIR/summary.json``, ``simulation.csv`` (the servo steps at the plan's
sample times; every step with ``--full-rate``) and PNG figures.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ._app import DesignOption, JsonOption, app, echo_json, load_design
from ._output import output_dir

#: Columns of plan.csv the simulation needs.
PLAN_COLUMNS = ("t", "s1", "s4", "sd1", "sd4", "sdd1", "sdd4")


def read_plan_csv(path: Path):
    """A :class:`loadersim.control.controller.Trajectory` from a plan CSV, read by column name."""
    import numpy as np

    from ..control.controller import Trajectory

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"cannot read the plan {path}: {exc.strerror or exc}") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if len(lines) < 3:
        raise InputError(f"{path}: a plan needs a header row and at least 2 data rows")
    rows = list(csv.reader(lines))
    header = [h.strip() for h in rows[0]]
    missing = [c for c in PLAN_COLUMNS if c not in header]
    if missing:
        raise InputError(
            f"{path}: missing column(s) {', '.join(missing)}; a plan needs "
            f"{', '.join(PLAN_COLUMNS)} (SI units)"
        )
    idx = [header.index(c) for c in PLAN_COLUMNS]
    data = np.empty((len(rows) - 1, len(idx)))
    for i, row in enumerate(rows[1:]):
        try:
            data[i] = [float(row[j]) for j in idx]
        except (ValueError, IndexError):
            raise InputError(
                f"{path}: row {i + 2} is not numeric in the columns {', '.join(PLAN_COLUMNS)}"
            ) from None
    if not np.all(np.isfinite(data)):
        raise InputError(f"{path}: the plan holds non-finite values")
    return Trajectory(t=data[:, 0], s=data[:, 1:3], sd=data[:, 3:5], sdd=data[:, 5:7])


def print_simulation(summary: dict) -> None:
    """Print a run's ``summary`` (the rows of :func:`loadersim.output.report_tables.
    simulation_lines`, which the HTML report shows too)."""
    from ..output.report_tables import simulation_lines

    first, rows = simulation_lines(summary)
    print(first)
    print(f"{'':34s} {'actuator 1':>12s} {'actuator 4':>12s}")
    for label, vals, fmt in rows:
        print(f"{label:34s} {vals[0]:{fmt}} {vals[1]:{fmt}}")


@app.command("simulate")
def simulate_command(
    plan_csv: Annotated[Path, typer.Argument(help="The planner's plan.csv (columns by name).")],
    output: Annotated[
        Path, typer.Option("-o", "--output", help="Directory for summary.json, CSV, plots.")
    ] = Path("simulation"),
    bandwidth_hz: Annotated[
        float, typer.Option("--bandwidth-hz", help="Closed-loop bandwidth of each actuator [Hz].")
    ] = 5.0,
    damping: Annotated[float, typer.Option("--damping", help="Damping ratio zeta.")] = 1.0,
    integral_hz: Annotated[
        float, typer.Option("--integral-hz", help="Integral corner [Hz]; 0: PD.")
    ] = 0.0,
    rate_hz: Annotated[float, typer.Option("--rate-hz", help="Control rate [Hz].")] = 1000.0,
    substeps: Annotated[
        int, typer.Option("--substeps", min=1, help="RK4 sub-steps per control period.")
    ] = 4,
    feedforward: Annotated[
        bool,
        typer.Option("--feedforward/--no-feedforward", help="Inverse-dynamics feed-forward."),
    ] = True,
    lag_hz: Annotated[
        float | None, typer.Option("--lag-hz", help="Bandwidth of the actuator force lag [Hz].")
    ] = None,
    saturate: Annotated[
        bool, typer.Option("--saturate/--no-saturate", help="Clip forces at the design's limit.")
    ] = True,
    noise_mm: Annotated[
        float, typer.Option("--noise-mm", help="Length-sensor noise, standard deviation [mm].")
    ] = 0.0,
    noise_mm_s: Annotated[
        float, typer.Option("--noise-mm-s", help="Rate-sensor noise, standard deviation [mm/s].")
    ] = 0.0,
    resolution_um: Annotated[
        float, typer.Option("--resolution-um", help="Length-sensor resolution [um]; 0: none.")
    ] = 0.0,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the sensor noise.")] = 0,
    duration_s: Annotated[
        float | None, typer.Option("--duration-s", help="Simulated time [s]; default: the plan.")
    ] = None,
    full_rate: Annotated[
        bool,
        typer.Option(
            "--full-rate",
            help="Write every servo step to simulation.csv (default: the steps at the "
            "plan's sample times).",
        ),
    ] = False,
    design: DesignOption = None,
    json: JsonOption = False,
):
    """Simulate the servo loop following PLAN_CSV; write summary.json, simulation.csv, plots."""
    from ..control.controller import ActuatorModel, Controller, SensorModel
    from ..control.servo import compare_feedforward

    for name, v in (
        ("--noise-mm", noise_mm),
        ("--noise-mm-s", noise_mm_s),
        ("--resolution-um", resolution_um),
    ):
        if not (math.isfinite(v) and v >= 0):
            raise InputError(f"{name} must be a finite number >= 0, got {v:g}")
    mech = load_design(design)
    plan = read_plan_csv(plan_csv)
    ctl = Controller.from_bandwidth(
        mech, bandwidth_hz, damping, integral_hz, rate_hz=rate_hz, feedforward=feedforward
    )
    act = ActuatorModel(saturate=saturate, lag_hz=lag_hz)
    sen = SensorModel(
        noise_s=1e-3 * noise_mm, noise_sd=1e-3 * noise_mm_s, resolution_s=1e-6 * resolution_um,
        seed=seed,
    )  # fmt: skip
    kw = {"actuator": act, "sensor": sen, "substeps": substeps, "duration_s": duration_s}
    # The output is checked (and locked) before the simulation runs.
    with output_dir(output, "simulate", inputs=[plan_csv, design]) as tmp:
        with_ff, without_ff = compare_feedforward(mech, plan, ctl, **kw)
        main, other = (with_ff, without_ff) if feedforward else (without_ff, with_ff)
        summary = main.save(
            tmp,
            other,
            title=f"Servo simulation of {plan_csv.name}",
            source=str(plan_csv),
            full_rate=full_rate,
        )
    if json:
        echo_json(summary)
        return
    print_simulation(summary)
    figs = ", ".join(f[0] for f in summary["figures"])
    print(f"written to {output}/: summary.json, simulation.csv, {figs}")
    print(series_line(summary["files"]["simulation.csv"]))


def series_line(info: dict) -> str:
    """What ``simulation.csv`` holds (its ``summary.json`` entry ``info``), in one line."""
    if info["every_servo_step"]:
        return f"simulation.csv: {info['rows']} rows, every servo step"
    return (
        f"simulation.csv: {info['rows']} rows at the plan's sample times "
        "(--full-rate writes every servo step)"
    )
