"""Designs by logs (studies/design_sweep.py): the cluster's table is the serial one bit for
bit, each cell is a direct plan's figures, and the command's files and one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from loadersim.cli import main
from loadersim.errors import InputError, WorkspaceError
from loadersim.mechanism.geometry import Mechanism
from loadersim.motion.ride import generate
from loadersim.planning.metrics import plan_metrics
from loadersim.planning.options import PlanOptions
from loadersim.planning.planner import plan
from loadersim.studies.cluster import Cluster, Runner
from loadersim.studies.design_sweep import COLUMNS, FIGURES, DesignSweep, design_sweep


def _variant(name: str, **change) -> Mechanism:
    d = Mechanism.reference().to_dict()
    d["name"] = name
    if "mass_kg" in change:
        d["platform"]["mass_kg"] = change["mass_kg"]
    if "stroke4_m" in change:
        d["actuator"]["4"]["stroke_m"] = change["stroke4_m"]
    return Mechanism.from_dict(d)


@pytest.fixture(scope="module")
def designs():
    """The reference design, a heavier cab (larger forces), and actuator 4 with a 6 cm
    stroke about its reference length 0.5616 m: the rides leave it (the error path)."""
    return [
        Mechanism.reference(),
        _variant("heavy cab", mass_kg=1600.0),
        _variant("short stroke 4", stroke4_m=[0.54, 0.60]),
    ]


@pytest.fixture(scope="module")
def logs():
    """Two seeded 5 s rides at 100 Hz (short: the test's time goes into the cluster)."""
    return [generate(duration=5.0, fs=100.0, seed=s) for s in (11, 12)]


@pytest.fixture(scope="module")
def serial(designs, logs):
    return design_sweep(designs, logs, cluster=Cluster(workers=0))


@pytest.mark.slow
@pytest.mark.network
def test_two_workers_give_the_serial_table_bit_for_bit(designs, logs, serial):
    # One embedded cluster of 2 workers for two rounds: a pair per Dask task, and
    # chunks of 4 pairs (a chunk spans two designs); both equal the in-process loop.
    with Runner(Cluster(workers=2)) as runner:
        one = design_sweep(designs, logs, cluster=runner, chunk=1)
        four = design_sweep(designs, logs, cluster=runner, chunk=4)
    for got in (one, four):
        assert got.values.tobytes() == serial.values.tobytes()  # the bits, NaNs included
        assert got.errors == serial.errors
    assert one.where == "embedded Dask local cluster, 2 workers"
    assert serial.where == "this process (serial)"


def test_each_cell_is_a_direct_plan_s_figures(designs, logs, serial):
    """Each row against plan() of that design on that log, its figures recomputed from
    the Plan by plan_metrics (the summary's path). Equal exactly: maxima, the shared
    power_stats and pearson_matrix, and differences of the same doubles."""
    rows = serial.table
    assert [(r["design"], r["log"]) for r in rows] == [(i, j) for i in range(3) for j in range(2)]
    for r in rows:
        mech, log = designs[r["design"]], logs[r["log"]]
        try:
            p = plan(mech, log)
        except WorkspaceError as exc:
            assert r["error"] == str(exc)
            assert r["outside_strokes"] == 1 and r["within_limits"] == 0
            assert np.isnan([r[k] for k in FIGURES[2:]]).all()
            continue
        m = plan_metrics(p)
        pk, pw = m["peaks"], m["power_W"]
        assert r["error"] == "" and r["outside_strokes"] == 0
        assert [r["peak_force_1"], r["peak_force_4"]] == pk["force_N"]
        assert [r["peak_speed_1"], r["peak_speed_4"]] == pk["speed_m_s"]
        assert [r["median_abs_power_1"], r["median_abs_power_4"]] == pw["median_abs"]
        assert [r["rms_power_1"], r["rms_power_4"]] == pw["rms"]
        assert [r["peak_abs_power_1"], r["peak_abs_power_4"]] == pw["peak"]
        assert [r["stroke_used_1"], r["stroke_used_4"]] == [
            hi - lo for lo, hi in pk["stroke_used_m"]
        ]
        P = m["pearson"]
        assert [r["p1_paper"], r["p4_paper"], r["p_roll_sd4"], r["p_pitch_sd1"]] == [
            P["p1_paper"], P["p4_paper"], P["p_roll_sd4"], P["p_pitch_sd1"]
        ]  # fmt: skip
        assert r["violations"] == len(m["violations"])
        assert r["within_limits"] == m["within_limits"]
        # The share of the limits, from the design's own limits.
        assert r["force_use"] == max(np.array(pk["force_N"]) / mech.force_max)
        stroke = mech.stroke[:, 1] - mech.stroke[:, 0]
        used = np.array([hi - lo for lo, hi in pk["stroke_used_m"]])
        assert r["stroke_use"] == max(used / stroke)


def test_the_summary_counts_and_each_design_s_worst_case(serial):
    s = serial.summary()
    assert s["pairs"] == 6
    # Designs 0 and 1 keep every limit on both rides (test above: their rows), 2 leaves.
    assert s["fit_every_log"] == [0, 1]
    assert [d["logs_outside_strokes"] for d in s["per_design"]] == [0, 0, 2]
    assert [(e["design"], e["log"]) for e in s["outside_strokes"]] == [(2, 0), (2, 1)]
    force = serial.figure("force_use")
    assert s["per_design"][1]["worst_force_use"] == force[1].max()
    # A heavier cab needs more force on the same rides (Eq. 3.7: the inertial terms
    # scale with the mass), so its worst share is larger.
    assert s["per_design"][1]["worst_force_use"] > s["per_design"][0]["worst_force_use"]
    assert np.isnan(s["per_design"][2]["worst_force_use"])


@pytest.mark.slow
def test_write_puts_the_table_the_summary_and_the_heat_maps(tmp_path, serial):
    from loadersim._core._csv import read_columns

    written = serial.write(tmp_path / "sw")
    assert sorted(p.name for p in written) == sorted(
        ["design_sweep.csv", "summary.json"] + [f"{k}.png" for k in DesignSweep.PLOT_KINDS]
    )
    cols = read_columns(tmp_path / "sw" / "design_sweep.csv")
    assert list(cols) == list(COLUMNS)
    back = np.column_stack([cols[c] for c in COLUMNS])
    # The CSV's numbers are the shortest round-trip digits: the same doubles come back.
    assert back.tobytes() == serial.values.tobytes()


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda d, lg: design_sweep([], lg), "needs designs; got none"),
        (lambda d, lg: design_sweep(d, []), "needs logs; got none"),
        (lambda d, lg: design_sweep(["x"], lg), r"designs\[0\] must be a Mechanism"),
        (lambda d, lg: design_sweep(d, lg, options={"f_gr": 7}), "options must be a PlanOptions"),
        (lambda d, lg: design_sweep(d, lg, options=PlanOptions(on_limit="cut")), "on_limit"),
        # 100 Hz logs: the Nyquist frequency is 50 Hz; the message names the log.
        (lambda d, lg: design_sweep(d, lg, options=PlanOptions(f_gr=60.0)), "seed 11: f_gr = 60"),
    ],
)
def test_bad_arguments_are_refused_before_any_task(designs, logs, call, match):
    with pytest.raises(InputError, match=match):
        call(designs, logs)


# ---------------------------------------------------------------------- the command


@pytest.fixture(scope="module")
def files(tmp_path_factory, designs, logs):
    from loadersim.motion.logs import write_log

    d = tmp_path_factory.mktemp("sweep-inputs")
    for k, m in enumerate(designs[:2]):
        m.to_toml(d / f"d{k}.toml")
    for k, lg in enumerate(logs):
        write_log(lg, d / f"r{k}.csv")
    return d


@pytest.mark.slow
def test_the_command_writes_the_sweep_and_prints_each_design(files, tmp_path, capsys):
    out = tmp_path / "out"
    args = [str(files / "d0.toml"), str(files / "d1.toml"), "--log", str(files / "r0.csv")]
    code = main(["design-sweep", *args, "--log", str(files / "r1.csv"), "-o", str(out),
                 "--workers", "0"])  # fmt: skip
    text = capsys.readouterr().out
    assert code == 0, text
    assert "design sweep: 2 designs x 2 logs on this process (serial)" in text
    assert "1: heavy cab" in text and "2/2" in text
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["design_sweep.csv", "summary.json", ".loadersim-output"]
        + [f"{k}.png" for k in DesignSweep.PLOT_KINDS]
    )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["nope.toml", "--log", "{F}/r0.csv"], "nope.toml: no such design file"),
        (["{F}/d0.toml"], "Missing option '--log'"),
        (["{F}/d0.toml", "--log", "missing.csv"], "missing.csv: no such file"),
        (["{F}/d0.toml", "--log", "{F}/r0.csv", "--fgr-hz", "60"], "r0.csv: f_gr = 60 Hz"),
        (["{F}/d0.toml", "--log", "{F}/r0.csv", "--workers", "-1"], "--workers -1"),
        (
            ["{F}/d0.toml", "--log", "{F}/r0.csv", "--scheduler", "host:8786"],
            "--scheduler host:8786: give a Dask scheduler's address",
        ),
        (
            ["{F}/d0.toml", "--log", "{F}/r0.csv", "--workers", "2", "--scheduler", "tcp://h:1"],
            "--workers 2 with --scheduler tcp://h:1",
        ),
    ],
)
def test_bad_input_is_one_line_and_nothing_is_written(files, tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    code = main(["design-sweep", *[a.replace("{F}", str(files)) for a in args], "-o", str(out)])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and needle in captured.err, captured.err
    assert "Traceback" not in captured.err
    assert not out.exists()
