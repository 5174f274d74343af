"""Cab-motion commands: ``generate`` (synthetic ride to a log) and ``inspect`` (a log's figures)."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ..output._files import write_atomic
from ._app import JsonOption, app, echo_json, png_output
from ._log import (
    AccelUnitOption,
    ColumnOption,
    OmegaUnitOption,
    ResampleOption,
    TimeUnitOption,
    print_notes,
    read,
)
from ._output import output_file

_D = None  # the default scenario, imported lazily (keeps `loadersim --help` fast)

#: Highest ``generate --rate`` [Hz]. The log streams to disk chunk by chunk, but the
#: rear axle runs over the road the front wheels ran over wheel_base / speed earlier
#: (32 s at 0.1 m/s): a delay line of that many samples, about 100 MB at 100 kHz.
#: The ride model's modes lie below 12 Hz; cab IMUs log at a few kHz at most.
MAX_RATE_HZ = 1e5
#: Fewest bytes a row of a generated log takes on disk (7 numbers; a CSV row is about
#: 105 bytes, a Parquet row about 50): the estimate that refuses a log that cannot fit.
_ROW_BYTES = {".csv": 60, ".parquet": 30}


def check_room(output: Path, samples: int) -> None:
    """Refuse a log of ``samples`` rows that cannot fit on the file system of ``output``."""
    import shutil

    where = Path(output).absolute().parent
    while not where.exists() and where != where.parent:
        where = where.parent
    try:
        free = shutil.disk_usage(where).free
    except OSError:
        return  # the writer will say what is wrong with the place
    need = samples * _ROW_BYTES.get(Path(output).suffix.lower(), 60)
    if need > free:
        raise InputError(
            f"--duration x --rate: {samples:.4g} samples need at least {need / 1e9:.3g} GB, "
            f"and {where} has {free / 1e9:.3g} GB free; give a shorter ride or a lower rate"
        )


def _default():
    global _D
    if _D is None:
        from ..motion.ride import DEFAULT_SCENARIO

        _D = DEFAULT_SCENARIO
    return _D


@app.command()
def generate(
    output: Annotated[
        Path,
        typer.Option(
            "-o", "--output", help="Log file to write (.csv or .parquet).", dir_okay=False
        ),
    ] = Path("ride.csv"),
    duration: Annotated[
        float | None, typer.Option("--duration", help="Length of the ride [s]; default 180.")
    ] = None,
    rate: Annotated[
        float | None, typer.Option("--rate", help="Sample rate [Hz]; default 200.")
    ] = None,
    terrain_class: Annotated[
        str | None,
        typer.Option("--terrain-class", help="ISO 8608 road class A-H; default E."),
    ] = None,
    speed: Annotated[
        float | None, typer.Option("--speed", help="Travel speed [m/s]; default 4.2.")
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Random seed; default 2014.")] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace OUTPUT if it exists.")] = False,
    json: JsonOption = False,
):
    """Generate a synthetic wheel-loader ride and stream it to a log file.

    With no option it writes the default scenario "rough site" (the one whose
    statistics are compared with the paper's measurements).
    """
    d = _default()
    duration = d.duration if duration is None else duration
    rate = d.fs if rate is None else rate
    terrain_class = d.terrain_class if terrain_class is None else terrain_class
    speed = d.speed if speed is None else speed
    seed = d.seed if seed is None else seed
    n_total = _check_ride(duration, rate)
    target = output_file(output, force=force)  # a place that cannot be written: first
    check_room(output, n_total)
    ride = (duration, rate, terrain_class, speed, seed)
    source, rows, lift_off = _stream_ride(target, ride, d.params, n_total, force)
    summary = {
        "output": str(output),
        "samples": rows,
        "duration_s": duration,
        "rate_hz": rate,
        "terrain_class": terrain_class.upper(),
        "speed_m_s": speed,
        "seed": seed,
        # Share of the samples with each contact off the ground (front left, front
        # right, rear axle): the wheels of a loader on rough ground do leave it.
        "lift_off_fraction": dict(
            zip(
                ("front_left", "front_right", "rear"),
                (lift_off / max(rows, 1)).tolist(),
                strict=True,
            )
        ),
    }
    if json:
        echo_json(summary)
        return
    print(f"wrote {rows} samples ({duration:g} s at {rate:g} Hz) to {output}")
    print(f"source: {source}")
    print(lift_off_line(lift_off, rows))


def _check_ride(duration: float, rate: float) -> int:
    """Refuse a bad ``duration`` [s] or ``rate`` [Hz]; return the number of samples."""
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"--duration must be > 0 s, got {duration:g}")
    if not rate <= MAX_RATE_HZ:  # NaN too; the lower bound is the ride model's
        raise InputError(
            f"--rate {rate:g} Hz: give a finite rate of at most {MAX_RATE_HZ:g} Hz (the "
            "model's modes lie below 12 Hz; above it the rear-axle delay line outgrows memory)"
        )
    return round(duration * rate) if math.isfinite(rate) and rate > 0 else 0


def _stream_ride(target: Path, ride: tuple, params, n_total: int, force: bool):
    """Generate the ride chunk by chunk into the log ``target``, with a progress bar.

    ``ride`` is (duration [s], rate [Hz], terrain class, speed [m/s], seed).
    Returns (source text, rows written, lift-off counts of shape (3,)).
    """
    import numpy as np
    from tqdm import tqdm

    from ..motion.cablog import LogWriter
    from ..motion.ride import generate_chunks, ride_source

    source = ride_source(*ride)
    lift_off = np.zeros(3, dtype=np.int64)
    chunks = generate_chunks(*ride, params, lift_off=lift_off)
    with (
        LogWriter(target, source=source, overwrite=force) as w,
        tqdm(
            total=n_total,
            unit="sample",
            unit_scale=True,
            file=sys.stderr,
            disable=None,
            desc="generate",
            leave=False,
        ) as bar,
    ):
        for t, omega, acc in chunks:
            w.write(t, omega, acc)
            bar.update(t.size)
    return source, w.rows, lift_off


def lift_off_line(lift_off, samples: int) -> str:
    """One line: the share of ``samples`` with each wheel off the ground."""
    import numpy as np

    fl, fr, rear = 100 * np.asarray(lift_off) / max(samples, 1)
    return (
        f"wheels off the ground: front left {fl:.1f} %, front right {fr:.1f} %, "
        f"rear axle {rear:.1f} % of the time"
    )


@app.command()
def inspect(
    log: Annotated[Path, typer.Argument(help="Cab-motion log (.csv or .parquet).")],
    output: Annotated[
        Path | None,
        typer.Option(
            "-o",
            "--output",
            help="PNG of the spectra; default LOG_spectra.png in the current directory.",
            dir_okay=False,
        ),
    ] = None,
    column: ColumnOption = None,
    time_unit: TimeUnitOption = "s",
    omega_unit: OmegaUnitOption = "rad/s",
    accel_unit: AccelUnitOption = "m/s2",
    resample: ResampleOption = False,
    fmax: Annotated[float, typer.Option("--fmax", help="Upper end of the plots [Hz].")] = 20.0,
    force: Annotated[bool, typer.Option("--force", help="Replace the PNG if it exists.")] = False,
    json: JsonOption = False,
):
    """Statistics of a log against the paper's figures, ISO 2631-1 values, spectra PNG."""
    from ..motion.comfort import comfort
    from ..motion.spectra import compare_with_paper, format_comparison

    if not (math.isfinite(fmax) and fmax > 0):
        raise InputError(f"--fmax must be > 0 Hz (the upper end of the plots), got {fmax:g}")
    png = output if output is not None else Path(f"{log.stem}_spectra.png")
    png_output(png, "the spectra plot")
    target = output_file(png, force=force, inputs=[log])
    cab = read(log, column, time_unit, omega_unit, accel_unit, resample)
    stats = cab.stats()
    rows = compare_with_paper(stats)
    com = comfort(cab) if cab.has_acc else None
    fig = cab.plot(fmax=fmax)
    write_atomic(target, lambda p: fig.savefig(p, dpi=110, format="png"))
    if json:
        echo_json(
            {
                "log": str(log),
                "notes": list(cab.notes),
                "resampled": cab.resampled,
                "stats": stats.as_dict(),
                "paper": rows,
                "iso2631": None if com is None else com.as_dict(),
                "png": str(png),
            }
        )
        return
    print(
        f"log: {log}  ({cab.n} samples, {cab.duration:.3f} s at {cab.fs:.6g} Hz"
        f"{'' if cab.has_omega_z else ', no omega_z'}{'' if cab.has_acc else ', no a_x, a_y, a_z'})"
    )
    print_notes(cab.notes)
    print(format_comparison(rows))
    if com is None:
        print(
            f"rms (mean removed): omega_x {stats.rms_omega_x:.3f} rad/s, omega_y "
            f"{stats.rms_omega_y:.3f} rad/s"
        )
        print(
            "the accelerations' figures and the ISO 2631-1 comfort values need accelerations: "
            "the log has no a_x, a_y, a_z (map them with --column a_x=NAME,a_y=NAME,a_z=NAME)"
        )
    else:
        print_comfort(stats, com)
    print(f"spectra written to {png}")


def print_comfort(stats, com) -> None:
    """The r.m.s. values and the ISO 2631-1 comfort values of ``inspect``."""
    print(
        f"rms (mean removed): omega_x {stats.rms_omega_x:.3f} rad/s, omega_y "
        f"{stats.rms_omega_y:.3f} rad/s, a_x {stats.rms_a_x:.3f} m/s^2, a_y "
        f"{stats.rms_a_y:.3f} m/s^2"
    )
    print(
        "ISO 2631-1 weighted r.m.s. (seat surface, comfort): "
        f"a_wx {com.a_wx:.3f}, a_wy {com.a_wy:.3f} (Wd), a_wz {com.a_wz:.3f} (Wk) m/s^2; "
        f"a_wrx {com.a_wrx:.3f}, a_wry {com.a_wry:.3f}, a_wrz {com.a_wrz:.3f} (We) rad/s^2; "
        f"vibration total value a_v {com.a_v:.3f} m/s^2"
    )
    worst = max(com.crest.values())
    if worst > 9:
        print(f"note: crest factor {worst:.1f} > 9: ISO 2631-1 asks for VDV/MTVV beside r.m.s.")
