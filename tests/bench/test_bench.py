"""Every benchmark suite runs (``--quick``) and reports each figure beside its baseline.

A smoke test of the code paths, not a timing: the figures are not checked against
the goals here (benchmarks are never timed tests; docs/benchmarks.md has the figures).
"""

from __future__ import annotations

import json
import math

from loadersim.bench import SUITES
from loadersim.cli import main


def test_every_suite_runs_quick_and_reports_baselines(capsys):
    code = main(["bench", "--quick", "--json", *[s for s in SUITES if s != "kinematics"]])
    out, err = capsys.readouterr()
    assert code == 0, err
    results = json.loads(out)
    assert set(results) == set(SUITES) - {"kinematics"}  # kinematics: test_cli_kinematics
    for suite, rows in results.items():
        assert rows, suite
        for r in rows:
            assert r["value"] is not None, (suite, r["name"])
            if r["unit"] == "%":  # a share of events (deadline misses): none is a result
                assert 0 <= r["value"] <= 100, (suite, r["name"])
            else:
                assert r["value"] > 0, (suite, r["name"])
            if r["baseline"]:
                assert r["baseline_value"] is not None and math.isfinite(r["baseline_value"])
                assert r["baseline_value"] > 0, (suite, r["name"])
