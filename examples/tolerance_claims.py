"""The tolerance study of docs/tolerance.md: the paper's two claims on the reference design.

Writes the default ride (60 s) and the specification motion (``--spec paper``, 180 s),
then runs ``loadersim tolerance`` on both at uniform tolerances of 0.5, 1 and 2 mm on
every joint centre coordinate and of 0.1 and 0.5 deg on both hinge axes (each case
alone), and prints the two tables of docs/tolerance.md from the summaries and the
sensitivities.

    python examples/tolerance_claims.py OUTDIR [--samples N] [--workers N]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from loadersim.cli import main
from loadersim.studies.tolerance_file import ToleranceSpec

#: case -> (tolerance of every centre coordinate [mm], of both angles of both axes [deg])
CASES = {
    "points-0.5mm": (0.5, 0.0),
    "points-1mm": (1.0, 0.0),
    "points-2mm": (2.0, 0.0),
    "axes-0.1deg": (0.0, 0.1),
    "axes-0.5deg": (0.0, 0.5),
}


def run(out: Path, samples: int, workers: int) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    ride, spec = out / "ride.csv", out / "spec.csv"
    for args in (
        ["generate", "--duration-s", "60", "-o", ride],
        ["generate", "--spec", "paper", "-o", spec],
    ):
        if not Path(args[-1]).exists():
            assert main([str(a) for a in args]) == 0
    summaries = {}
    for case, (mm, deg) in CASES.items():
        tol = out / f"{case}.toml"
        tol.write_text(ToleranceSpec.every(mm * 1e-3, math.radians(deg)).to_toml())
        res = out / case
        argv = ["tolerance", tol, ride, spec, "-o", res, "--samples", samples, "--workers", workers]
        assert main([str(a) for a in argv]) == 0
        summaries[case] = json.loads((res / "summary.json").read_text())
    return summaries


def table(summaries: dict) -> str:
    """The markdown table of docs/tolerance.md."""

    def span(f, scale, fmt):
        return f"{fmt.format(scale * f['min'])} .. {fmt.format(scale * f['max'])}"

    head = (
        "| case | log | orientation error max, p95 / max [deg] | roll asymmetry [%] | "
        "pitch asymmetry [%] | roll / pitch asym. levelled, max abs [%] | "
        "peak C4 change [%] | peak A2 / A3 change, max abs [%] | "
        "C4 max change [%] | cond. ratio max | unassembled | passive |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for case, s in summaries.items():
        for lg in s["logs"]:
            f = lg["figures"]
            oe = f["orientation_error_max_rad"]
            lev = max(
                abs(f[k][e])
                for k in ("roll_asymmetry_levelled", "pitch_asymmetry_levelled")
                for e in ("min", "max")
            )
            a23 = max(
                abs(f[k][e]) for k in ("A2_peak_change", "A3_peak_change") for e in ("min", "max")
            )
            lines.append(
                f"| {case} | {Path(lg['log']).stem} "
                f"| {math.degrees(oe['p95']):.3f} / {math.degrees(oe['max']):.3f} "
                f"| {span(f['roll_asymmetry'], 100, '{:+.2f}')} "
                f"| {span(f['pitch_asymmetry'], 100, '{:+.2f}')} "
                f"| {100 * lev:.2f} "
                f"| {span(f['C4_peak_change'], 100, '{:+.2f}')} "
                f"| {100 * a23:.2f} "
                f"| {100 * f['C4_max_change']['max']:.2f} "
                f"| {f['condition_ratio']['max']:.3f} "
                f"| {lg['unassembled_count']} | {lg['passive_constraint_count']} |"
            )
    return "\n".join(lines)


#: The outputs of the worst-case table: the linear stack-up of the sensitivities.
WORST = ("roll_asymmetry", "pitch_asymmetry", "roll_asymmetry_levelled", "C4_peak_change",
         "A2_peak_change", "A3_peak_change")  # fmt: skip


def worst_case(out: Path) -> str:
    """The markdown table of the linear worst case: sum over the toleranced dimensions of
    |effect| (each deviation at its tolerance, with the sign that adds), per case and log [%]."""
    import csv

    head = "| case | log | " + " | ".join(WORST) + " |"
    lines = [head, "|" + "---|" * (len(WORST) + 2)]
    for case in CASES:
        summary = json.loads((out / case / "summary.json").read_text())
        with open(out / case / "sensitivities.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        for k, lg in enumerate(summary["logs"]):
            total = {o: sum(abs(float(r["effect"])) for r in rows
                            if int(r["log"]) == k and r["output"] == o) for o in WORST}  # fmt: skip
            cells = " | ".join(f"{100 * total[o]:.2f}" for o in WORST)
            lines.append(f"| {case} | {Path(lg['log']).stem} | {cells} |")
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    print(table(run(a.out, a.samples, a.workers)))
    print()
    print(worst_case(a.out))
