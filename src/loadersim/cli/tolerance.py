"""``loadersim tolerance``: the as-built mechanism's tolerance study (docs/tolerance.md)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from ._app import DesignOption, ForceOption, JsonOption, app, echo_json, load_design
from ._study import SchedulerOption, WorkersOption, cluster_from
from ._types import Whole

#: Defaults of the study: samples and seed.
DEFAULT_SAMPLES = 200
DEFAULT_SEED = 2014


@app.command("tolerance", short_help="Monte Carlo tolerance study of the as-built mechanism.")
def tolerance_command(
    tolerances: Annotated[
        Path | None,
        typer.Argument(
            help="Tolerance file (TOML; `loadersim tolerance --example -o FILE` writes one).",
            show_default=False,
        ),
    ] = None,
    logs: Annotated[
        list[Path] | None,
        typer.Argument(help="Cab-motion logs (.csv or .parquet).", show_default=False),
    ] = None,
    output: Annotated[
        Path | None,
        typer.Option(
            "-o",
            "--output",
            help="Directory for samples.csv, sensitivities.csv, summary.json and the figures "
            "(default tolerance-study); with --example the file to write (default "
            "tolerances.toml).",
        ),
    ] = None,
    design: DesignOption = None,
    samples: Annotated[
        int,
        typer.Option(
            "--samples", click_type=Whole(min=1, max=1_000_000), help="Assemblies to draw."
        ),
    ] = DEFAULT_SAMPLES,
    seed: Annotated[
        int, typer.Option("--seed", click_type=Whole(min=0), help="Random seed of the draws.")
    ] = DEFAULT_SEED,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
    example: Annotated[
        bool,
        typer.Option("--example", help="Write a commented example tolerance file to -o and stop."),
    ] = False,
    force: ForceOption = False,
    json: JsonOption = False,
):
    """Draw as-built assemblies of the design from the tolerances of TOLERANCES, plan
    each LOG on the nominal design (f_gr 7 Hz), command its lengths to every assembly
    and compare its true pose and loads with the nominal's: orientation error, range
    asymmetry, load changes, unassemblable and passive-constraint assemblies, and the
    sensitivity of each output to each tolerance."""
    from ..errors import InputError

    if example:
        _write_example(output, force, given=[tolerances, *(logs or [])])
        return
    if tolerances is None or not logs:
        raise InputError(
            "give a tolerance file and at least one LOG (loadersim tolerance TOL.toml "
            "LOG... -o DIR), or --example -o FILE for an example tolerance file"
        )
    if force:
        raise InputError("--force is for --example; a result directory of ours is replaced")
    from ..studies.tolerance import FILES, tolerance_study
    from ..studies.tolerance_file import load_tolerances
    from ._log import read
    from ._output import output_dir

    spec = load_tolerances(tolerances)
    cluster = cluster_from(workers, scheduler)
    mech = load_design(design)
    read_logs = [read(lg, None, "s", "rad/s", "m/s2", False) for lg in logs]
    out = Path("tolerance-study") if output is None else output
    with output_dir(out, "tolerance", inputs=[tolerances, *logs, design]) as tmp:
        study = tolerance_study(
            mech, spec, read_logs, samples=samples, seed=seed, cluster=cluster, progress=True
        )
        study.write(tmp)
    if json:
        echo_json(study.summary())
        return
    _print(study)
    print(f"written to {out}/: {', '.join(FILES)}")


def _write_example(output: Path | None, force: bool, given) -> None:
    from ..errors import InputError
    from ..output._files import write_atomic
    from ..studies.tolerance_file import example_text
    from ._output import output_file

    if any(g is not None for g in given):
        raise InputError("--example takes no TOLERANCES or LOG; give --example -o FILE alone")
    out = Path("tolerances.toml") if output is None else output
    target = output_file(out, force=force)
    write_atomic(target, lambda tmp: Path(tmp).write_text(example_text(), encoding="utf-8"))
    print(f"wrote the example tolerance file {out}")


def _deg(x) -> str:
    return "-" if x is None else f"{math.degrees(x):.3f}"


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:+.2f}"


def _print(study) -> None:
    s = study.summary()
    print(f"{s['samples']} assemblies, seed {s['seed']}, on {s['ran_on']}")
    for lg in s["logs"]:
        f = lg["figures"]
        oe = f["orientation_error_max_rad"]
        print(f"{lg['log']}:")
        print(f"  orientation error, max over the log [deg]: mean {_deg(oe['mean'])}, "
              f"p95 {_deg(oe['p95'])}, max {_deg(oe['max'])}")  # fmt: skip
        for key, what in (("roll_asymmetry", "roll asymmetry"),
                          ("pitch_asymmetry", "pitch asymmetry"),
                          ("C4_peak_change", "peak |C4| change"),
                          ("A2_peak_change", "peak |A2| change"),
                          ("A3_peak_change", "peak |A3| change")):  # fmt: skip
            v = f[key]
            print(f"  {what} [%]: min {_pct(v['min'])}, max {_pct(v['max'])}")
        print(f"  unassemblable: {lg['unassembled_count']}, passive constraint: "
              f"{lg['passive_constraint_count']}")  # fmt: skip
        top = lg["most_important_tolerances"].get("C4_peak_change", [])
        if top:
            names = ", ".join(f"{r['dimension']} ({_pct(r['effect'])} %)" for r in top)
            print(f"  tolerances that matter most for peak |C4|: {names}")
    dims = len({r["dimension"] for r in study.sensitivities})
    if any(r["method"] == "marginal" for r in study.sensitivities):
        print(f"note: {s['samples']} assemblies for {dims} toleranced dimensions: the "
              "sensitivities are one-dimension fits, rough; --samples "
              f"{dims + 2} or more gives the joint fit (docs/tolerance.md)")  # fmt: skip
