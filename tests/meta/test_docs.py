"""The README's worked example runs, and prints what the README says it prints."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_example_runs_and_matches_its_comments():
    (block,) = _python_blocks((ROOT / "README.md").read_text())
    ns: dict = {}
    exec(compile(block, "README.md", "exec"), ns)
    # The values the README shows as comments (rounded as printed there).
    np.testing.assert_allclose(ns["s"], [[0.4561, 0.600577], [0.525616, 0.522484]], atol=1e-6)
    np.testing.assert_allclose(ns["sd"], [[-0.0229, 0.2606], [0.3958, 0.0]], atol=1e-4)
    np.testing.assert_allclose(ns["F"], [[422.0, -2758.9], [-208.7, 2889.7]], atol=0.1)


@pytest.mark.slow
def test_readme_own_log_is_planned_with_one_command(tmp_path, monkeypatch, capsys):
    """Issue 12: the README's "With your own log" export is planned by the one command
    shown, which prints what the README shows (lines ending in "..." as prefixes)."""
    from loadersim.cli import main
    from loadersim.motion.ride import generate

    text = (ROOT / "README.md").read_text().split("With your own log", 1)[1]
    sample, session = re.findall(r"```\n(.*?)```", text, flags=re.S)[:2]
    header = sample.splitlines()[0]
    command, *shown = session.strip().splitlines()
    assert header == "time,wx,wy,wz,ax,ay,az" and command.startswith("$ loadersim plan ")
    # What the README says the export is: 25 s at 100 Hz, epoch seconds, +-20 us jitter.
    log = generate(25.0, 100.0, "E", 4.2, 7)
    t = 1.7e9 + log.t + np.random.default_rng(3).uniform(-2e-5, 2e-5, log.n)
    rows = np.column_stack([t, log.omega, log.acc])
    lines = [header] + [f"{r[0]:.6f}," + ",".join(f"{x:.6g}" for x in r[1:]) for r in rows]
    assert sample.splitlines()[1:4] == lines[1:4]  # the README's rows are these
    (tmp_path / "imu.csv").write_text("\n".join(lines) + "\n")
    monkeypatch.chdir(tmp_path)
    assert main(command.split()[2:]) == 0
    out = capsys.readouterr().out.splitlines()
    for want, got in zip(shown, out, strict=False):
        if want.endswith("..."):
            assert got.startswith(want.removesuffix("...").rstrip()), (want, got)
        else:
            assert got == want
