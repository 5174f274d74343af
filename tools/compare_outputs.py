"""Compare two output directories of loadersim (e.g. the demo's before and after a change).

    python tools/compare_outputs.py BEFORE AFTER [--rtol 1e-12] [--scale cell|column]

Every ``*.json`` is compared value by value (numbers to ``rtol`` relative, everything
else exactly), every ``*.csv`` cell by cell (numbers to ``rtol`` relative, comment
lines and text cells exactly), and every other file byte for byte, except figures
(``*.png``) and the HTML report, which embed renderer and time details and are only
required to exist on both sides. One line per difference; the exit status is 1 if
there is any, 0 otherwise.

``--scale cell`` (the default) takes each number relative to itself. ``--scale column``
takes a CSV cell relative to the largest magnitude of its column in BEFORE (or to itself,
if larger): a column that is a small difference of large numbers, such as a servo's
tracking error (micrometres, from lengths of half a metre), changes by the rounding of
those numbers, which is not small relative to the difference itself.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

#: Files whose bytes are not compared (they embed figures or times), only their presence.
PRESENCE_ONLY = {".png", ".html"}


def _close(a: float, b: float, rtol: float, scale: float = 0.0) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= rtol * max(abs(a), abs(b), scale)


def _number(x):
    if isinstance(x, bool) or not isinstance(x, int | float):
        return None
    return float(x)


def compare_json(a, b, where: str, rtol: float, out: list[str]) -> None:
    """Append one line to ``out`` for each value of ``a`` and ``b`` that differs."""
    na, nb = _number(a), _number(b)
    if na is not None and nb is not None:
        if not _close(na, nb, rtol):
            out.append(f"{where}: {a!r} != {b!r}")
    elif isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{where}/{k}: only in {'after' if k in b else 'before'}")
            else:
                compare_json(a[k], b[k], f"{where}/{k}", rtol, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: length {len(a)} != {len(b)}")
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            compare_json(x, y, f"{where}[{i}]", rtol, out)
    elif a != b:
        out.append(f"{where}: {a!r} != {b!r}")


def _cell(text: str):
    try:
        return float(text)
    except ValueError:
        return None


def column_scales(lines: list[str]) -> list[float]:
    """The largest finite magnitude of each column's numbers (0 where there is none)."""
    scales: list[float] = []
    for row in lines:
        if row.startswith("#"):
            continue
        cells = [_cell(x) for x in row.split(",")]
        scales.extend([0.0] * (len(cells) - len(scales)))
        for j, v in enumerate(cells):
            if v is not None and math.isfinite(v):
                scales[j] = max(scales[j], abs(v))
    return scales


def compare_csv(
    pa: Path, pb: Path, where: str, rtol: float, out: list[str], by_column: bool = False
) -> None:
    """Append one line to ``out`` for each line or cell of two CSV files that differs."""
    la = pa.read_text("utf-8").splitlines()
    lb = pb.read_text("utf-8").splitlines()
    scales = column_scales(la) if by_column else []
    if len(la) != len(lb):
        out.append(f"{where}: {len(la)} lines != {len(lb)}")
    for i, (ra, rb) in enumerate(zip(la, lb, strict=False), start=1):
        if ra == rb:
            continue
        ca, cb = ra.split(","), rb.split(",")
        if ra.startswith("#") or len(ca) != len(cb):
            out.append(f"{where}:{i}: {ra!r} != {rb!r}")
            continue
        for j, (x, y) in enumerate(zip(ca, cb, strict=True), start=1):
            fx, fy = _cell(x), _cell(y)
            scale = scales[j - 1] if j <= len(scales) else 0.0
            if x != y and (fx is None or fy is None or not _close(fx, fy, rtol, scale)):
                out.append(f"{where}:{i}:{j}: {x} != {y}")


def compare_dirs(
    before: Path, after: Path, rtol: float = 1e-12, by_column: bool = False
) -> list[str]:
    """Every difference between two output directories, one line each."""
    out: list[str] = []
    fa = {p.relative_to(before) for p in before.rglob("*") if p.is_file()}
    fb = {p.relative_to(after) for p in after.rglob("*") if p.is_file()}
    for rel in sorted(fa ^ fb):
        out.append(f"{rel}: only in {'after' if rel in fb else 'before'}")
    for rel in sorted(fa & fb):
        pa, pb = before / rel, after / rel
        if rel.suffix == ".json":
            compare_json(
                json.loads(pa.read_text("utf-8")),
                json.loads(pb.read_text("utf-8")),
                str(rel),
                rtol,
                out,
            )
        elif rel.suffix == ".csv":
            compare_csv(pa, pb, str(rel), rtol, out, by_column)
        elif rel.suffix not in PRESENCE_ONLY and pa.read_bytes() != pb.read_bytes():
            out.append(f"{rel}: bytes differ")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--rtol", type=float, default=1e-12, help="relative tolerance of numbers")
    ap.add_argument(
        "--scale",
        choices=("cell", "column"),
        default="cell",
        help="CSV numbers relative to themselves (cell) or to their column's largest (column)",
    )
    args = ap.parse_args(argv)
    for d in (args.before, args.after):
        if not d.is_dir():
            print(f"compare_outputs: {d} is not a directory", file=sys.stderr)
            return 2
    diffs = compare_dirs(args.before, args.after, args.rtol, args.scale == "column")
    for line in diffs:
        print(line)
    print(f"{len(diffs)} difference(s)", file=sys.stderr)
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
