"""tools/compare_outputs.py: two output directories, one line per difference, exit 1 if any."""

from __future__ import annotations

import json
from pathlib import Path

from conftest import load_tool


def _load():
    return load_tool("compare_outputs")


def _write(d: Path, summary: dict, csv: str) -> Path:
    (d / "sub").mkdir(parents=True)
    (d / "sub" / "summary.json").write_text(json.dumps(summary))
    (d / "plan.csv").write_text(csv)
    (d / "figure.png").write_bytes(bytes([len(csv) % 256]))  # figures: presence only
    return d


def test_equal_within_rtol_and_each_difference_one_line(tmp_path, capsys):
    cmp = _load()
    a = _write(tmp_path / "a", {"x": 1.0, "k": "plan", "v": [1, 2]}, "# c\nt,s\n0,1.0\n")
    b = _write(tmp_path / "b", {"x": 1.0 + 1e-15, "k": "plan", "v": [1, 2]}, "# c\nt,s\n0,1.0\n\n")
    # 1e-15 relative is within 1e-12; the extra empty line is one difference
    assert cmp.main([str(a), str(b)]) == 1
    assert capsys.readouterr().out.splitlines() == ["plan.csv: 3 lines != 4"]
    c = _write(tmp_path / "c", {"x": 1.1, "k": "other", "v": [1]}, "# c\nt,s\n0,1.5\n")
    assert cmp.main([str(a), str(c)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out == [
        "plan.csv:3:2: 1.0 != 1.5",
        "sub/summary.json/k: 'plan' != 'other'",
        "sub/summary.json/v: length 2 != 1",
        "sub/summary.json/x: 1.0 != 1.1",
    ]
    assert cmp.main([str(a), str(a)]) == 0


def test_column_scale_takes_a_cell_relative_to_its_column(tmp_path, capsys):
    cmp = _load()
    # The second column is a difference of large numbers: 1e-16 on a 1e-6 cell is 1e-10
    # relative to the cell but 1e-16 relative to the column's largest value, 1.0.
    a = _write(tmp_path / "a", {}, "t,e\n0,1.0\n1,1e-06\n")
    b = _write(tmp_path / "b", {}, "t,e\n0,1.0\n1,1.0000000001e-06\n")
    assert cmp.main([str(a), str(b)]) == 1
    assert capsys.readouterr().out.splitlines() == ["plan.csv:3:2: 1e-06 != 1.0000000001e-06"]
    assert cmp.main([str(a), str(b), "--scale", "column"]) == 0
    c = _write(tmp_path / "c", {}, "t,e\n0,1.0\n1,1.1e-06\n")  # 1e-7 of the column: found
    assert cmp.main([str(a), str(c), "--scale", "column"]) == 1
