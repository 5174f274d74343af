"""Cab-motion commands: ``generate`` (synthetic ride to a log) and ``inspect`` (a log's figures)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ..output._files import write_atomic
from ._app import ForceOption, JsonOption, app, echo_json, png_output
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
from ._types import Choice, Number, Whole, positive

_D = None  # the default scenario, imported lazily (keeps `loadersim --help` fast)

#: Highest ``generate --rate-hz`` [Hz]. The log streams to disk chunk by chunk, but the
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
            f"--duration-s x --rate-hz: {samples:.4g} samples need at least {need / 1e9:.3g} GB, "
            f"and {where} has {free / 1e9:.3g} GB free; give a shorter ride or a lower rate"
        )


def _default():
    global _D
    if _D is None:
        from ..motion.ride import DEFAULT_SCENARIO

        _D = DEFAULT_SCENARIO
    return _D


#: ISO 8608 road classes (``generate --terrain-class``), smoothest first; the same as
#: :data:`loadersim.motion.terrain.ROAD_CLASSES` (a test checks), written here so that
#: ``--help`` imports no NumPy.
TERRAIN_CLASSES = tuple("ABCDEFGH")


# The options of ``generate`` (its signature below names them); the defaults are the
# default scenario's, filled in when the command runs.
LogOutputOption = Annotated[
    Path,
    typer.Option("-o", "--output", help="Log file to write (.csv or .parquet).", dir_okay=False),
]
RideDurationOption = Annotated[
    float | None,
    typer.Option(
        "--duration-s", click_type=positive("s"), help="Length of the ride [s]; default 180."
    ),
]
SampleRateOption = Annotated[
    float | None,
    typer.Option(
        "--rate-hz",
        click_type=Number(
            unit="Hz",
            min=20.0,
            max=MAX_RATE_HZ,
            hint="the model's modes reach about 12 Hz; above 100 kHz its rear-axle "
            "delay line outgrows memory",
        ),
        help="Sample rate [Hz]; default 200.",
    ),
]
TerrainOption = Annotated[
    str | None,
    typer.Option(
        "--terrain-class",
        click_type=Choice(TERRAIN_CLASSES, upper=True),
        help="ISO 8608 road class, A (smoothest) to H (roughest); default E (very "
        "poor: unpaved, rutted site tracks).",
    ),
]
SpeedOption = Annotated[
    float | None,
    typer.Option(
        "--speed-m-s",
        click_type=Number(unit="m/s", min=0.1, max=15.0, hint="loader speeds"),
        help="Travel speed [m/s]; default 4.2.",
    ),
]
SpecOption = Annotated[
    str | None,
    typer.Option(
        "--spec",
        metavar="NAME|FILE.toml",
        help="Synthesise motion meeting a specification instead of a ride: 'paper' (the "
        "paper's seven figures) or a TOML file (docs/cab-motion.md, 'Motion from a "
        "specification'). A specification envelope, not a vehicle.",
    ),
]
RideSeedOption = Annotated[
    int | None,
    typer.Option("--seed", click_type=Whole(min=0), help="Random seed; default 2014."),
]


@app.command(short_help="Synthetic wheel-loader ride -> a log file.")
def generate(
    output: LogOutputOption = Path("ride.csv"),
    duration_s: RideDurationOption = None,
    rate_hz: SampleRateOption = None,
    terrain_class: TerrainOption = None,
    speed_m_s: SpeedOption = None,
    seed: RideSeedOption = None,
    spec: SpecOption = None,
    force: ForceOption = False,
    json: JsonOption = False,
):
    """Generate a synthetic wheel-loader ride and stream it to a log file.

    With no option it writes the default scenario "rough site" (the one whose
    statistics are compared with the paper's measurements). With --spec it writes
    motion synthesised to meet a specification's figures instead.
    """
    d = _default()
    if spec is not None:
        for name, value in (("--terrain-class", terrain_class), ("--speed-m-s", speed_m_s)):
            if value is not None:
                raise InputError(
                    f"{name} and --spec: a specification envelope has no terrain and no "
                    "speed; give one or the other"
                )
        seed = d.seed if seed is None else seed
        _generate_spec(
            output, spec, duration_s, d.fs if rate_hz is None else rate_hz, seed, force, json
        )
        return
    duration = d.duration if duration_s is None else duration_s
    rate = d.fs if rate_hz is None else rate_hz
    terrain_class = d.terrain_class if terrain_class is None else terrain_class
    speed = d.speed if speed_m_s is None else speed_m_s
    seed = d.seed if seed is None else seed
    n_total = round(duration * rate)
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


def _generate_spec(output: Path, name: str, duration_s, rate: float, seed: int, force, json):
    """``generate --spec``: synthesise, write, print the figures beside the specification's."""
    from ..motion.cablog import LogWriter
    from ..motion.spec_file import load_spec
    from ..motion.spec_motion import check_rate, synthesize
    from ..motion.spectra import compare_with_paper

    spec = load_spec(name, option="--spec")
    duration = spec.duration_s if duration_s is None else duration_s
    check_rate(spec, rate, duration, rate_name="--rate-hz", duration_name="--duration-s")
    target = output_file(output, force=force)
    check_room(output, round(duration * rate))
    log = synthesize(spec, fs=rate, seed=seed, duration=duration).log
    with LogWriter(target, source=log.source, overwrite=force) as w:
        w.write(log.t, log.omega, log.acc)
    rows = compare_with_paper(log.stats())
    for r in rows:  # the specification's figures in the paper's place
        r["spec"] = spec.targets()[r["key"]]
        r["diff_pct"] = 100.0 * (r["log"] - r["spec"]) / r["spec"]
        del r["paper"]
    if json:
        echo_json(
            {
                "output": str(output),
                "samples": w.rows,
                "duration_s": duration,
                "rate_hz": rate,
                "seed": seed,
                "spec": spec.name,
                "source": log.source,
                "figures": rows,
            }
        )
        return
    print(f"wrote {w.rows} samples ({duration:g} s at {rate:g} Hz) to {output}")
    print(f"source: {log.source}")
    for r in rows:
        print(
            f"{r['quantity']:16s} {r['log']:8.4g} {r['unit']:6s} (specification "
            f"{r['spec']:g}, {r['diff_pct']:+.2f} %)"
        )


def _stream_ride(target: Path, ride: tuple, params, n_total: int, force: bool):
    """Generate the ride chunk by chunk into the log ``target``, showing the progress
    (:class:`loadersim._core._progress.Stage`: a bar on a terminal, else one line).

    ``ride`` is (duration [s], rate [Hz], terrain class, speed [m/s], seed).
    Returns (source text, rows written, lift-off counts of shape (3,)).
    """
    import numpy as np

    from .._core._progress import Stage
    from ..motion.cablog import LogWriter
    from ..motion.ride import generate_chunks, ride_source

    source = ride_source(*ride)
    lift_off = np.zeros(3, dtype=np.int64)
    chunks = generate_chunks(*ride, params, lift_off=lift_off)
    with (
        LogWriter(target, source=source, overwrite=force) as w,
        Stage("generate", total=n_total, unit="sample", unit_scale=True) as stage,
    ):
        for t, omega, acc in chunks:
            w.write(t, omega, acc)
            stage.update(t.size)
    return source, w.rows, lift_off


def lift_off_line(lift_off, samples: int) -> str:
    """One line: the share of ``samples`` with each wheel off the ground."""
    import numpy as np

    fl, fr, rear = 100 * np.asarray(lift_off) / max(samples, 1)
    return (
        f"wheels off the ground: front left {fl:.1f} %, front right {fr:.1f} %, "
        f"rear axle {rear:.1f} % of the time"
    )


@app.command(short_help="A log's figures beside the paper's, ISO 2631-1, spectra.")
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
    fmax_hz: Annotated[
        float,
        typer.Option(
            "--fmax-hz",
            click_type=positive("Hz"),
            help="Upper end of the spectra's frequency axis [Hz].",
        ),
    ] = 20.0,
    force: ForceOption = False,
    json: JsonOption = False,
):
    """Statistics of a log against the paper's figures, ISO 2631-1 values, spectra PNG."""
    from ..motion.comfort import comfort
    from ..motion.spectra import compare_with_paper, format_comparison

    png = output if output is not None else Path(f"{log.stem}_spectra.png")
    png_output(png, "the spectra plot")
    target = output_file(png, force=force, inputs=[log])
    cab = read(log, column, time_unit, omega_unit, accel_unit, resample)
    stats = cab.stats()
    rows = compare_with_paper(stats)
    com = comfort(cab) if cab.has_acc else None
    fig = cab.plot(fmax=fmax_hz)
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
