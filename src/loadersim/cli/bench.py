"""``loadersim bench``: the benchmark suites, each figure beside a same-run baseline."""

from __future__ import annotations

import importlib
from typing import Annotated

import typer

from ..bench import SUITES, format_table
from ..errors import LoadersimError
from ._app import JsonOption, app, echo_json


@app.command(short_help="The benchmarks, each figure beside a same-run baseline.")
def bench(
    suites: Annotated[
        list[str] | None,
        typer.Argument(help=f"Suites to run (default: all): {', '.join(SUITES)}."),
    ] = None,
    quick: Annotated[
        bool,
        typer.Option(
            "--quick",
            help="Small problem sizes, a smoke run: a few seconds per suite, but about a "
            "minute for planning (it starts eight fresh processes); over a minute for all.",
        ),
    ] = False,
    json: JsonOption = False,
):
    """Run the benchmarks; print each figure with its baseline and their ratio.

    The full suites take several minutes (planning alone: plans of 1, 4 and 8 h of
    1 kHz through the command line); docs/benchmarks.md has the figures.
    """
    names = list(suites) if suites else list(SUITES)
    unknown = [n for n in names if n not in SUITES]
    if unknown:
        raise LoadersimError(
            f"unknown benchmark suite {unknown[0]!r}; choose from {', '.join(SUITES)}"
        )
    results = {}
    for name in names:
        try:
            module = importlib.import_module(SUITES[name])
        except ModuleNotFoundError as exc:
            raise LoadersimError(f"benchmark suite {name!r} is not available: {exc}") from None
        results[name] = module.run(quick=quick)
        if not json:
            print(f"== {name}")
            print(format_table(results[name]))
    if json:
        echo_json({k: [m.as_dict() for m in v] for k, v in results.items()})
