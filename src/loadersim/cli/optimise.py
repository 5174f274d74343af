"""``loadersim optimise``: the geometry optimised over a set of logs (docs/optimise.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._app import DesignOption, app, load_design
from ._log import read
from ._output import output_dir
from ._study import SchedulerOption, WorkersOption, cluster_from
from ._types import Number, Whole

LogsArgument = Annotated[
    list[Path],
    typer.Argument(help="Cab-motion logs to optimise over (.csv or .parquet)."),
]


def parse_bounds(items: list[str] | None) -> tuple[dict, dict]:
    """``["A4_y_m=-1.0:-0.7", ...]`` (each item one NAME=LOW:HIGH or a comma list) ->
    ({name: (low, high)}, {name: "--bound NAME=LOW:HIGH" as typed})."""
    from ..errors import InputError

    bounds, shown = {}, {}
    for item in items or []:
        for it in item.split(","):
            name, _, rng = (x.strip() for x in it.partition("="))
            lo, _, hi = rng.partition(":")
            try:
                pair = (float(lo), float(hi))
            except ValueError:
                pair = None
            if not name or pair is None:
                raise InputError(
                    f"--bound {it.strip()}: give NAME=LOW:HIGH in metres, e.g. --bound "
                    "A4_y_m=-1.0:-0.7 (names: `loadersim optimise --help`)"
                )
            if name in bounds:
                raise InputError(f"--bound {name} given twice; give each parameter once")
            bounds[name], shown[name] = pair, f"--bound {it.strip()}"
    return bounds, shown


def _option(kind, names: tuple[str, ...], text: str, click_type=None, **more):
    """``Annotated[kind, typer.Option(*names, ...)]``: the options below, declared once each."""
    return Annotated[kind, typer.Option(*names, click_type=click_type, help=text, **more)]


OutputOption = _option(
    Path, ("-o", "--output"), "Directory for best.toml, evaluations.csv, pareto.csv, "
    "summary.json and the figures."
)  # fmt: skip
CatalogueOption = _option(
    Path | None, ("--catalogue",), "Actuator catalogue (TOML; docs/optimise.md, example in "
    "loadersim/data/actuators.toml): each actuator takes the first entry that fits. "
    "Default: the design's own actuator limits.", dir_okay=False,
)  # fmt: skip
BoundOption = _option(
    list[str] | None, ("--bound",), "Bounds of a parameter, NAME=LOW:HIGH in metres (or a "
    "comma list); names A23_half_m B23_half_m B_height_m A4_y_m A4_z_m C4_y_m C4_z_m x1_m "
    "A1_z_m; default: the design's value -+ about a third of its size (docs/optimise.md).",
)  # fmt: skip
MarginOption = _option(
    float, ("--margin",), "Scale of the logs' roll and pitch ranges the strokes must reach.",
    Number(min=1.0, max=4.0),
)  # fmt: skip
SingularityOption = _option(
    float, ("--min-singularity",), "Smallest admissible sine of the distance to singular "
    "configurations over that box.", Number(min=0.0, max=1.0, max_open=True),
)  # fmt: skip
GenerationsOption = _option(
    int, ("--generations",), "Generations of differential evolution.", Whole(min=1, max=10000)
)
PopsizeOption = _option(
    int, ("--popsize",), "Population per parameter (SciPy's popsize: popsize x 9 designs).",
    Whole(min=1, max=1000),
)  # fmt: skip
SeedOption = _option(int, ("--seed",), "Seed of the optimiser.", Whole(min=0))


@app.command("optimise", short_help="Optimise the geometry over a set of logs.")
def optimise_command(
    logs: LogsArgument,
    output: OutputOption = Path("optimise"),
    design: DesignOption = None,
    catalogue: CatalogueOption = None,
    bound: BoundOption = None,
    margin: MarginOption = 1.25,
    min_singularity: SingularityOption = 0.3,
    generations: GenerationsOption = 30,
    popsize: PopsizeOption = 10,
    seed: SeedOption = 0,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
):
    """Search the design family around the design (docs/optimise.md) for the geometry of
    the lowest peak force and median power over LOG..., planned at the default options,
    within the strokes, speeds and forces of its actuators and away from singular
    configurations; write the best design (best.toml, for --design), every evaluated
    design and the Pareto set."""
    from ..studies.catalogue import read_catalogue
    from ..studies.design_family import design_family
    from ..studies.optimise import optimise

    bounds, shown = parse_bounds(bound)
    mech = load_design(design)
    design_family(mech, bounds, shown=shown)  # refuse bad bounds before reading the logs
    cat = None if catalogue is None else read_catalogue(catalogue)
    cluster = cluster_from(workers, scheduler)
    lgs = [read(p, None, "s", "rad/s", "m/s2", False) for p in logs]
    with output_dir(output, "optimise", inputs=[*logs, design, catalogue]) as tmp:
        opt = optimise(
            mech, lgs, bounds=bounds, bounds_shown=shown, catalogue=cat, margin=margin,
            min_singularity=min_singularity, generations=generations, popsize=popsize,
            seed=seed, cluster=cluster, progress=True,
        )  # fmt: skip
        names = opt.write(tmp)
    _print(opt)
    print(f"written to {output}/: {', '.join(names)}")


def _print(opt) -> None:
    s = opt.summary()
    o = s["optimiser"]
    print(
        f"{s['evaluations']} designs evaluated ({s['feasible']} feasible, {s['refused']} "
        f"refused by the design checks) in {o['seconds']:.1f} s on {o['where']}"
    )
    for key, rec in (("base", opt.base_record), ("best", opt.best_record)):
        if rec is None:
            continue
        ok = "feasible" if rec["feasible"] else "infeasible"
        print(
            f"{key:4s}: objective {rec['objective']:.4f}, peak |F| {rec['peak_force_N']:.0f} N, "
            f"median |N| {rec['median_power_W']:.1f} W, actuators {rec['actuator_1']} / "
            f"{rec['actuator_4']} ({ok})"
        )
    imp = s["improvement"]
    if imp:
        print(
            f"improvement on the base design: objective {100 * imp['objective']:.1f} %, peak "
            f"force {100 * imp['peak_force']:.1f} %, median power {100 * imp['median_power']:.1f} %"
        )
    else:
        print("no feasible design found: widen the bounds, give a catalogue or relax the criteria")
