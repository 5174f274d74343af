"""The fidelity-power study (issue 16, item 2): its points, the comparison, its files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from loadersim import generate
from loadersim.planning.cueing_study import COLUMNS, CueingStudy, cueing_study
from loadersim.planning.metrics import fidelity, power_stats
from loadersim.planning.planner import plan


@pytest.fixture(scope="module")
def log():
    return generate(duration=12.0, fs=200.0, seed=16)


@pytest.fixture(scope="module")
def study(mech, log):
    return cueing_study(mech, log, (3.0, 7.0, 12.0), (0.0, 1.0, 30.0))


@pytest.mark.slow
def test_each_point_is_its_plan_measured(mech, log, study):
    """A low-pass point is plan(log, f_gr) measured by planning.metrics (fidelity against
    the raw rates; median |N| per actuator; eta against the unfiltered plan), recomputed
    here independently of the study's bookkeeping."""
    assert [r["method"] for r in study.rows] == ["lowpass"] * 3 + ["mpc"] * 3
    p = plan(mech, log, 7.0)
    base = plan(mech, log, None)
    fid = fidelity(p.omega_raw, p.omega[:, :2], p.fs)
    med = np.asarray(power_stats(p.N)["median_abs"])
    med0 = np.asarray(power_stats(base.N)["median_abs"])
    r = study.rows[1]
    assert r["value"] == 7.0 and set(r) == set(COLUMNS)
    np.testing.assert_allclose([r["rms_error_x"], r["rms_error_y"]], fid["rms_error"], rtol=1e-12)
    np.testing.assert_allclose(r["rms_error"], np.sqrt(np.mean(np.square(fid["rms_error"]))))
    np.testing.assert_allclose([r["median_abs_power_1"], r["median_abs_power_4"]], med)
    np.testing.assert_allclose([r["eta_1"], r["eta_4"]], med / med0, rtol=1e-12)
    # More of the log passed: less error and more power (the low-pass trade).
    lp = study.method("lowpass")
    assert lp[0]["rms_error"] > lp[1]["rms_error"] > lp[2]["rms_error"]
    assert lp[0]["median_abs_power"] < lp[2]["median_abs_power"]
    # A heavier power weight: less power.
    mpc = study.method("mpc")
    assert mpc[0]["median_abs_power"] > mpc[2]["median_abs_power"]
    assert all(row["violations"] == 0 for row in mpc)


def test_the_comparison_at_equal_power_interpolates_in_log_power():
    """Two MPC points around the 7 Hz plan's power: the error is interpolated linearly in
    log power between them (hand computation)."""

    def row(method, value, power, err):
        more = {"method": method, "value": value, "median_abs_power": power, "rms_error": err}
        return dict.fromkeys(COLUMNS, 0.0) | more

    rows = [row("lowpass", 7.0, 4.0, 0.10), row("mpc", 1.0, 2.0, 0.08),
            row("mpc", 0.1, 8.0, 0.02)]  # fmt: skip
    ref = CueingStudy(rows=rows, source="", reference={}).at_equal_power()
    # log(4) is half way between log(2) and log(8): the mean of 0.08 and 0.02.
    np.testing.assert_allclose(ref["mpc_rms_error"], 0.05)
    np.testing.assert_allclose(ref["improvement"], 0.5)
    assert ref["mpc_best_at_or_below"]["power_weight"] == 1.0  # 2 W <= 4 W: error 0.08
    outside = [row("lowpass", 7.0, 40.0, 0.1), *rows[1:]]
    assert CueingStudy(rows=outside, source="", reference={}).at_equal_power() == {}


@pytest.mark.slow
def test_the_command_writes_the_table_the_summary_and_the_figure(tmp_path, log, capsys):
    from loadersim.cli import main

    path = tmp_path / "log.csv"
    log.write(path)
    out = tmp_path / "study"
    code = main(["cueing-study", str(path), "-o", str(out), "--fgr-hz", "3,7",
                 "--power-weights", "0,10"])  # fmt: skip
    assert code == 0
    text = capsys.readouterr().out
    assert "written to" in text and "lowpass" in text and "mpc" in text
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["points"]) == 4
    assert (out / "study.csv").read_text().splitlines()[0] == ",".join(COLUMNS)
    assert (out / "pareto.png").stat().st_size > 10_000
    assert main(["cueing-study", str(path), "-o", str(tmp_path / "x"), "--power-weights",
                 "-1"]) == 2  # fmt: skip
    assert "--power-weights -1" in capsys.readouterr().err


@pytest.mark.slow
def test_the_floor_lies_below_every_plan_within_the_limits(mech, capsys, tmp_path):
    """floor_weights=(0,): the floor point (planning/cueing_floor.py) has less error than
    every low-pass and MPC point that keeps the limits (the floor is a relaxation of
    theirs), and the command takes --floor-weights."""
    short = generate(duration=4.0, fs=200.0, seed=16)
    st = cueing_study(mech, short, (7.0,), (0.3,), floor_weights=(0.0,))
    floor = st.method("floor")
    assert len(floor) == 1 and floor[0]["violations"] == 0
    within = [r for r in st.rows if r["method"] != "floor" and r["violations"] == 0]
    assert within and all(floor[0]["rms_error"] < r["rms_error"] for r in within)
    from loadersim.cli import main

    path = tmp_path / "log.csv"
    short.write(path)
    assert main(["cueing-study", str(path), "-o", str(tmp_path / "f"), "--fgr-hz", "7",
                 "--power-weights", "1", "--floor-weights", "x"]) == 2  # fmt: skip
    assert "--floor-weights x" in capsys.readouterr().err
