"""``loadersim cueing-study``: fidelity against power, low-pass beside MPC (docs/cueing.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._app import DesignOption, JsonOption, app, echo_json, load_design
from ._log import read
from ._output import output_dir
from .planning import LogArgument


def _weights(text: str, option: str) -> list[float]:
    from ..errors import InputError

    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        vals = []
    if not vals or not all(v >= 0 and v < float("inf") for v in vals):
        raise InputError(f"{option} {text}: give a list of weights >= 0, e.g. 0,0.1,1,10")
    return vals


@app.command("cueing-study", short_help="Fidelity against power: low-pass beside MPC cueing.")
def cueing_study_command(
    log: LogArgument,
    output: Annotated[
        Path,
        typer.Option("-o", "--output", help="Directory for study.csv, summary.json, pareto.png."),
    ] = Path("cueing-study"),
    fgr_hz: Annotated[
        str, typer.Option("--fgr-hz", help="The low-pass planner's cut-offs [Hz]: a list a,b,c.")
    ] = "2,3,4,5,6,7,8,10,12,15",
    power_weights: Annotated[
        str, typer.Option("--power-weights", help="The MPC planner's power weights: a list.")
    ] = "0,0.03,0.1,0.3,1,3,10,30,100",
    floor_weights: Annotated[
        str | None,
        typer.Option(
            "--floor-weights",
            help="Power weights of the fidelity floor's points (the best any plan within "
            "the limits can do, the whole log known; minutes each): a list; default none.",
        ),
    ] = None,
    design: DesignOption = None,
    json: JsonOption = False,
):
    """Plan LOG by the low-pass planner at each cut-off and by the MPC at each power
    weight; the fidelity of the angular rates against the log's and the actuators' power
    of each, the Pareto figure, and the MPC's error at the 7 Hz plan's median power."""
    from .._core._progress import Stage
    from ..output.results import write_summary
    from ..planning.cueing_study import COLUMNS, cueing_study
    from ..planning.sweep import parse_cutoffs

    f_list = parse_cutoffs(fgr_hz)
    weights = _weights(power_weights, "--power-weights")
    floors = [] if floor_weights is None else _weights(floor_weights, "--floor-weights")
    mech = load_design(design)
    lg = read(log, None, "s", "rad/s", "m/s2", False)
    with output_dir(output, "cueing-study", inputs=[log, design]) as tmp:
        total = len(f_list) + len(weights) + len(floors)
        with Stage("cueing study", total=total, unit="plan") as stage:
            study = cueing_study(
                mech, lg, f_list, weights, floor_weights=floors, progress=stage.update
            )
        _write_table(tmp / "study.csv", study, COLUMNS)
        write_summary(tmp, study.summary())
        from ..output.figures import close

        fig = study.plot()
        fig.savefig(tmp / "pareto.png", dpi=110)
        close(fig)
    if json:
        echo_json(study.summary())
        return
    _print(study)
    print(f"written to {output}/: study.csv, summary.json, pareto.png")


def _write_table(path: Path, study, columns) -> None:
    lines = [",".join(columns)]
    for r in study.rows:
        lines.append(
            ",".join(str(r[c]) if isinstance(r[c], str) else f"{r[c]:.6g}" for c in columns)
        )
    path.write_text("\n".join(lines) + "\n")


def _print(study) -> None:
    print(f"{'method':8s} {'value':>7s} {'RMS err [rad/s]':>16s} {'corr x/y':>13s} "
          f"{'median |N| 1/4 [W]':>20s} {'eta 1/4':>13s} {'viol.':>5s}")  # fmt: skip
    for r in study.rows:
        print(
            f"{r['method']:8s} {r['value']:7g} {r['rms_error']:16.4f} "
            f"{r['correlation_x']:6.3f}/{r['correlation_y']:6.3f} "
            f"{r['median_abs_power_1']:9.2f}/{r['median_abs_power_4']:9.2f} "
            f"{r['eta_1']:6.3f}/{r['eta_4']:6.3f} {r['violations']:5d}"
        )
    ref = study.reference
    if ref:
        print(
            f"at the 7 Hz low-pass plan's median power ({ref['median_abs_power']:.2f} W): "
            f"RMS error {ref['lowpass_rms_error']:.4f} (low-pass), {ref['mpc_rms_error']:.4f} "
            f"rad/s (MPC, interpolated): {100 * ref['improvement']:.0f} % less"
        )
        b = ref["mpc_best_at_or_below"]
        print(
            f"the MPC's best point at no more power: weight {b['power_weight']:g}, "
            f"{b['median_abs_power']:.2f} W, {b['rms_error']:.4f} rad/s: "
            f"{100 * b['improvement']:.0f} % less"
        )
    else:
        print("the 7 Hz low-pass plan's median power lies outside the MPC's points")
