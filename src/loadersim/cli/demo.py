"""``loadersim demo``: the main job on the built-in default data (what ``make demo`` runs).

1. the reference design and its workspace (a pose table, the workspace map);
2. the default synthetic ride ("rough site", the cab-motion generator's scenario
   calibrated to the paper's measured figures), written as a log;
3. a cut-off sweep of f_gr (the paper's Figs. 6 and 7);
4. plans at 7 Hz (the paper's choice) and at the highest cut-off that keeps
   every actuator within its limits;
5. a closed-loop servo simulation of the 7 Hz plan (PD with inverse-dynamics
   feed-forward, 5 Hz bandwidth, 1 kHz control, force limits), beside PD alone;
6. one HTML report of all of it, and where it is.

The time series (each plan's ``plan.csv``, ``simulation/simulation.csv``) are written
only with ``--series``; without it the demo's folder is about 19 MB (summaries,
figures, the report, the 3D view ``view.html``, ``ride.csv``, ``ride.json``: the ride
against the paper, for the report) instead of about 68 MB.

Everything goes to one directory (``-o/--output``, default ``loadersim-demo``), written
through :func:`loadersim.cli._output.output_dir`: a directory the user had is never
overwritten, and a failed run leaves the previous output as it was.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from ._app import DesignOption, app, load_design
from ._output import output_dir

#: The paper's figures for the comparison table (docs/design.md).
PAPER_ETA_7HZ = 0.5
PAPER_F_GR = 7.0
#: The title of the demo's report.html.
REPORT_TITLE = "loadersim report: demo of the default ride"
#: The caption of workspace.png in the report.
WORKSPACE_CAPTION = "The design's workspace (log10 condition number), the paper's measured ranges"


def pose_table(mech) -> list[dict]:
    """Poses at the corners and on the axes of the paper's measured ranges.

    Each row: roll, pitch [rad]; s1, s4 [m]; cond, the condition number of the
    2x2 matrix of Eq. 3.3 (omega_x, omega_y) -> (sdot1, sdot4); F1, F4 [N], the
    actuator forces that hold the cab at rest there.
    """
    import numpy as np

    from ..mechanism.kinematics import pose_from_angles
    from ..mechanism.statics import gravity_forces
    from ..mechanism.workspace import (
        MEASURED_PITCH_RANGE,
        MEASURED_ROLL_RANGE,
        singularity_measures,
    )

    hr, hp = 0.5 * MEASURED_ROLL_RANGE, 0.5 * MEASURED_PITCH_RANGE
    q = np.array(
        [[0, 0], [hr, 0], [-hr, 0], [0, hp], [0, -hp], [hr, hp], [-hr, hp], [hr, -hp], [-hr, -hp]],
        dtype=float,
    )
    pose = pose_from_angles(mech, q)
    s = pose.s
    cond = singularity_measures(mech, pose)["cond"]
    F = gravity_forces(mech, q)
    return [
        {
            "roll": q[i, 0],
            "pitch": q[i, 1],
            "s1": s[i, 0],
            "s4": s[i, 1],
            "cond": cond[i],
            "F1": F[i, 0],
            "F4": F[i, 1],
        }
        for i in range(q.shape[0])
    ]


def _print_kinematics(mech) -> tuple:
    import numpy as np

    from ..mechanism.workspace import coverage, workspace_map

    print(f"design: {mech.name} ({mech.description})")
    s_ref = mech.s_reference
    print(f"reference pose: s1 = {s_ref[0]:.4f} m, s4 = {s_ref[1]:.4f} m")
    print("\nposes on the corners and axes of the measured ranges (paper, section 4):")
    print(
        f"{'roll':>8s} {'pitch':>8s} {'s1':>8s} {'s4':>8s} {'cond':>6s} "
        f"{'F1 rest':>9s} {'F4 rest':>9s}"
    )
    print(
        f"{'[deg]':>8s} {'[deg]':>8s} {'[m]':>8s} {'[m]':>8s} {'3.3':>6s} {'[N]':>9s} {'[N]':>9s}"
    )
    for r in pose_table(mech):
        print(
            f"{np.rad2deg(r['roll']):+8.2f} {np.rad2deg(r['pitch']):+8.2f} {r['s1']:8.4f} "
            f"{r['s4']:8.4f} {r['cond']:6.2f} {r['F1']:+9.1f} {r['F4']:+9.1f}"
        )
    wm = workspace_map(mech, n=201)
    cov = coverage(mech)
    summ = wm.summary()
    r0, r1 = np.rad2deg(summ["roll_range_rad"])
    p0, p1 = np.rad2deg(summ["pitch_range_rad"])
    print(
        f"\nworkspace: roll {r0:+.2f} ... {r1:+.2f} deg at zero pitch, "
        f"pitch {p0:+.2f} ... {p1:+.2f} deg at zero roll"
    )
    print(
        f"measured ranges (roll {np.rad2deg(cov.roll_range):.1f} deg, pitch "
        f"{np.rad2deg(cov.pitch_range):.1f} deg peak to peak): "
        f"{'covered' if cov.covered else 'NOT covered'}, margin x{cov.margin:.3f}"
    )
    return wm, cov


def comparison_rows(sw, plan7: dict) -> list[list]:
    """The paper's findings beside this run's, as [what, text] rows."""
    m = plan7["metrics"]
    p = m["pearson"]
    eta = m["power_coefficients"]["eta"]
    return [
        [
            "|Pearson| between platform rates and actuator rates",
            f"paper: close to 1; here at 7 Hz: |corr(omega_x, sd4)| = {abs(p['p_roll_sd4']):.4f}, "
            f"|corr(omega_y, sd1)| = {abs(p['p_pitch_sd1']):.4f} (the paper's p1, p4 pairing: "
            f"{p['p1_paper']:+.3f}, {p['p4_paper']:+.3f})",
        ],
        [
            "power coefficient eta at f_gr = 7 Hz",
            f"paper: about {PAPER_ETA_7HZ} (power smaller by about 50 %); here: "
            f"eta1 = {eta[0]:.3f}, eta4 = {eta[1]:.3f}",
        ],
        [
            "highest cut-off within every limit",
            f"{sw.recommended_f_gr:g} Hz" if sw.recommended_f_gr else "none in the sweep",
        ],
    ]


@app.command(short_help="The whole job on built-in data, with an HTML report.")
def demo(
    output: Annotated[
        Path,
        typer.Option("-o", "--output", help="Directory for the demo's files.", file_okay=False),
    ] = Path("loadersim-demo"),
    design: DesignOption = None,
    series: Annotated[
        bool,
        typer.Option(
            "--series",
            help="Also write the time series: each plan's plan.csv and "
            "simulation/simulation.csv (at the plan's sample times), about 50 MB.",
        ),
    ] = False,
):
    """Run the main job on the default data: ride, sweep, plans, servo simulation, report.

    On the reference design (or --design): its workspace; the default synthetic ride
    ("rough site", 180 s at 200 Hz) beside the paper's measured figures; a cut-off
    sweep f_gr = 0.5 ... 20 Hz (Figs. 6 and 7); plans at 7 Hz (the paper's choice) and
    at the highest cut-off within every limit; a closed-loop servo simulation of the
    7 Hz plan (PD with inverse-dynamics feed-forward, beside PD alone); one HTML report
    of it all, in about half a minute; everything goes to OUTPUT.
    """
    from .._core._progress import Stage
    from ..output.report import write_report

    mech = load_design(design)
    with output_dir(output, "demo", inputs=[design]) as tmp:
        with Stage("workspace map"):
            wm, cov = _print_kinematics(mech)
            wm.plot(coverage=cov).savefig(tmp / "workspace.png", dpi=110)
            mech.to_toml(tmp / "design.toml")
        log = _write_ride(tmp)
        sw = _run_sweep(mech, log)
        plans, cutoffs, p7 = _write_plans(mech, log, sw, tmp, series)
        sim7 = _write_simulation(mech, p7, tmp, series)
        comparison = comparison_rows(sw, plans[PAPER_F_GR])
        print("\n== beside the paper")
        for what, text in comparison:
            print(f"  {what}: {text}")
        with Stage("view"):
            _write_view(p7, sim7, tmp / "view.html")
        with Stage("report"):
            (tmp / "sweep").mkdir()
            sw.save(tmp / "sweep", comparison=comparison)
            write_report(
                [tmp / "sweep", *(tmp / f"plan-{fg:g}hz" for fg in cutoffs), tmp / "simulation"],
                tmp / "report.html",
                title=REPORT_TITLE,
                ride=tmp / "ride.json",
                figures=[(tmp / "workspace.png", WORKSPACE_CAPTION)],
                view="view.html",
            )
    sys.stdout.flush()
    print(
        f"\nwritten to {output}/: report.html (open it in a browser), view.html (the 3D view "
        f"of the 7 Hz plan: {output / 'view.html'}), ride.csv, ride.json, "
        "sweep/, "
        + ", ".join(f"plan-{fg:g}hz/" for fg in cutoffs)
        + ", simulation/, workspace.png, design.toml"
    )
    if not series:
        left = [f"plan-{fg:g}hz/plan.csv" for fg in cutoffs] + ["simulation/simulation.csv"]
        print(f"left out: the time series {', '.join(left)}; `loadersim demo --series` writes them")


def _write_ride(tmp: Path):
    """Generate the default ride, write it as ``tmp/ride.csv``, print its comparison."""
    import numpy as np

    from .._core._json import dumps
    from .._core._progress import Stage
    from ..motion.cablog import write_log
    from ..motion.ride import default_scenario, generate
    from ..motion.spectra import compare_with_paper, format_comparison
    from .ride import lift_off_line

    sc = default_scenario()
    print(f"\n== the default ride: {sc.duration:g} s at {sc.fs:g} Hz, class {sc.terrain_class}")
    off = np.zeros(3, dtype=np.int64)
    with Stage("ride"):
        log = generate(
            sc.duration, sc.fs, sc.terrain_class, sc.speed, sc.seed, sc.params, lift_off=off
        )
        write_log(log, tmp / "ride.csv")
    rows = compare_with_paper(log.stats())
    print(format_comparison(rows))
    note = (
        lift_off_line(off, log.n)
        + " (docs/cab-motion.md: why the peak rates stay below the paper's)"
    )
    print(note)
    # What the report shows of the ride (loadersim.output.report.render_page, ride=).
    ride = {"kind": "ride", "source": "ride.csv", "comparison": rows, "note": note}
    (tmp / "ride.json").write_text(dumps(ride, indent=2) + "\n")
    return log


def _run_sweep(mech, log):
    """The cut-off sweep f_gr = 0.5 ... 20 Hz (Figs. 6 and 7) of ``log``, printed."""
    import numpy as np

    from ..planning.sweep import sweep
    from .planning import print_sweep

    print("\n== cut-off sweep, f_gr = 0.5 ... 20 Hz (Figs. 6 and 7)")
    f_list = np.round(np.arange(0.5, 20.0 + 1e-9, 0.5), 12).tolist()
    sw = sweep(mech, log, f_list, progress=True)
    print_sweep(sw)
    return sw


def _write_plans(mech, log, sw, tmp: Path, series: bool):
    """Plans at 7 Hz and at the sweep's recommended cut-off, each in ``tmp/plan-<f>hz``
    (plan.csv only with ``series``).

    Returns (saved plans by cut-off [Hz], the cut-offs, the 7 Hz Plan).
    """
    from .._core._progress import Stage
    from ..planning.planner import plan
    from .planning import print_plan

    plans = {}
    cutoffs = [PAPER_F_GR]
    if sw.recommended_f_gr is not None and sw.recommended_f_gr != PAPER_F_GR:
        cutoffs.append(sw.recommended_f_gr)
    # The sweep planned the same log without the filter: its power figures give eta.
    p7 = None
    for fg in cutoffs:
        name = f"plan-{fg:g}hz"
        print(f"\n== plan at f_gr = {fg:g} Hz -> {name}/")
        with Stage(f"plan at {fg:g} Hz"):
            d = tmp / name
            d.mkdir()
            p = plan(mech, log, f_gr=fg)
            plans[fg] = p.save(d, baseline_power=sw.baseline["power_W"], series=series)
        p7 = p if fg == PAPER_F_GR else p7
        print_plan(plans[fg])
    return plans, cutoffs, p7


def _write_simulation(mech, p7, tmp: Path, series: bool):
    """Servo simulation of the 7 Hz plan ``p7`` with and without feed-forward -> tmp/simulation
    (simulation.csv, at the plan's sample times, only with ``series``)."""
    from .._core._progress import Stage
    from ..control.controller import Controller
    from ..control.servo import compare_feedforward
    from .servo import print_simulation

    print("\n== servo simulation of the 7 Hz plan -> simulation/")
    ctl = Controller.from_bandwidth(mech, 5.0, 1.0, fs=1000.0)
    with Stage("servo simulation"):
        with_ff, without_ff = compare_feedforward(mech, p7, ctl)
        sim = with_ff.save(
            tmp / "simulation", without_ff, title="Servo simulation of plan-7hz", series=series
        )
    print_simulation(sim)
    return with_ff


def _write_view(p7, sim7, path: Path) -> None:
    """The viewer page of the 7 Hz plan ``p7``, with the desired and actual lengths of its
    simulation ``sim7`` (docs/view.md)."""
    from ..output.view import write_view
    from .view import view_of_plan

    write_view(view_of_plan(p7, title="loadersim demo: the 7 Hz plan", sim=sim7), path)
