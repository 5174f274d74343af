"""Cab-motion logs: exact round trips, unit and column mapping, validation messages."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loadersim.errors import InputError, LogError
from loadersim.motion import logread, logs
from loadersim.motion.cablog import COLUMNS, CabLog, LogWriter, read_log, write_log

FS = 200.0


def random_log(rng, n=2000, fs=FS) -> CabLog:
    t = np.arange(n) / fs
    omega = rng.normal(0.0, 0.5, (n, 3))
    acc = rng.normal(0.0, 1.0, (n, 3)) + np.array([0.0, 0.0, 9.81])
    return CabLog(t=t, omega=omega, acc=acc, source="test")


def write_csv(path, header, rows, comment=True):
    lines = (["# a test log"] if comment else []) + [",".join(header)]
    lines += [",".join(str(v) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def good_rows(n=50, fs=FS, over=None):
    rows = []
    for k in range(n):
        r = {
            "t": k / fs,
            "omega_x": 0.1,
            "omega_y": -0.1,
            "omega_z": 0.0,
            "a_x": 0.2,
            "a_y": -0.3,
            "a_z": 9.8,
        }
        rows.append(r)
    for (k, c), v in (over or {}).items():
        rows[k][c] = v
    return [[r[c] for c in COLUMNS] for r in rows]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip_is_exact(tmp_path, rng, suffix):
    log = random_log(rng)
    p = write_log(log, tmp_path / f"log{suffix}")
    back = read_log(p)
    # Shortest round-trip decimal (CSV) / binary float64 (Parquet): same bits.
    assert np.array_equal(back.t, log.t)
    assert np.array_equal(back.omega, log.omega)
    assert np.array_equal(back.acc, log.acc)
    assert back.notes == ()


def test_round_trip_without_pyarrow_is_exact(tmp_path, rng, monkeypatch):
    monkeypatch.setattr(logs, "_have_arrow", lambda: False)  # the writer ...
    monkeypatch.setattr(logread, "_have_arrow", lambda: False)  # ... and the reader
    log = random_log(rng, n=300)
    back = read_log(write_log(log, tmp_path / "log.csv"))  # compiled writer and loadtxt
    assert np.array_equal(back.omega, log.omega) and np.array_equal(back.acc, log.acc)


def test_chunked_writer_equals_one_write(tmp_path, rng):
    log = random_log(rng, n=1000)
    with LogWriter(tmp_path / "a.csv", source="x") as w:
        for k in range(0, 1000, 300):
            w.write(log.t[k : k + 300], log.omega[k : k + 300], log.acc[k : k + 300])
    write_log(log, tmp_path / "b.csv")
    a = (tmp_path / "a.csv").read_text().splitlines()[1:]
    b = (tmp_path / "b.csv").read_text().splitlines()[1:]
    assert a == b


def test_writer_refuses_to_overwrite_and_keeps_file_on_failure(tmp_path, rng):
    p = tmp_path / "log.csv"
    p.write_text("precious")
    with pytest.raises(InputError, match="exists"):
        LogWriter(p)
    with pytest.raises(RuntimeError), LogWriter(p, overwrite=True) as w:
        w.write([0.0, 0.005], np.zeros((2, 3)), np.zeros((2, 3)))
        raise RuntimeError("disk full")
    assert p.read_text() == "precious"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["log.csv"]  # no partial file


def test_units_and_column_mapping(tmp_path):
    n = 40
    rows = [[k * 5.0, 10.0, -20.0, 1.0, 0.5] for k in range(n)]  # ms, deg/s, g
    p = tmp_path / "imu.csv"
    p.write_text(
        "time_ms,gx,gy,ax,ay,az\n" + "\n".join(",".join(map(str, [*r, 1.0])) for r in rows)
    )
    log = read_log(
        p,
        columns={
            "t": "time_ms",
            "omega_x": "gx",
            "omega_y": "gy",
            "a_x": "ax",
            "a_y": "ay",
            "a_z": "az",
        },
        time_unit="ms",
        omega_unit="deg/s",
        acc_unit="g",
    )
    assert log.fs == pytest.approx(200.0, rel=1e-12)
    with pytest.warns(DeprecationWarning, match="CabLog.fs"):  # the old name, for now
        assert log.rate == log.fs
    # Exact conversions: pi/180 rad per degree, 9.80665 m/s^2 per g (ISO 80000-3).
    np.testing.assert_allclose(log.omega[:, 0], 10 * math.pi / 180, rtol=1e-15)
    np.testing.assert_allclose(log.acc[:, 2], 9.80665, rtol=1e-15)
    assert not log.has_omega_z and np.all(log.omega[:, 2] == 0)
    assert len(log.notes) == 3


def test_jitter_is_resampled_and_gaps_on_request(tmp_path, rng):
    """Issue 12, point 1: jitter (here 20 % of a step) is resampled without asking; a
    gap only with resample=True."""
    n = 400
    t = np.arange(n) / FS + rng.uniform(-0.2, 0.2, n) / FS  # 20 % jitter
    t[0] = 0.0
    rows = [[ti, math.sin(ti), 0, 0, 0, 0, 9.8] for ti in t]
    p = write_csv(tmp_path / "jit.csv", COLUMNS, rows)
    log = read_log(p)
    assert "resampled" in log.notes[0] and log.resampled["method"] == "linear interpolation"
    # The grid step: the span over its whole number of median steps, here n - 1 of them.
    np.testing.assert_allclose(np.diff(log.t), (t[-1] - t[0]) / (n - 1), rtol=1e-12)
    assert log.resampled["gaps"] == 0 and log.resampled["max_abs_dt_error_s"] > 0.1 / FS
    # Linear interpolation of a sine sampled at 200 Hz: error <= h^2/8 max|f''| ~ 3e-6.
    np.testing.assert_allclose(log.omega[:, 0], np.sin(log.t), atol=1e-5)
    gapped = write_csv(tmp_path / "gap.csv", COLUMNS, [r for k, r in enumerate(rows) if k != 9])
    with pytest.raises(LogError, match=r"gap of .* pass resample=True"):
        read_log(gapped)
    log = read_log(gapped, resample=True)
    assert log.resampled["gaps"] == 1 and log.n == n  # the lost sample is on the grid again
    np.testing.assert_allclose(log.omega[:, 0], np.sin(log.t), atol=1e-4)  # (2h)^2/8 < 1e-4
    too_long = write_csv(tmp_path / "long.csv", COLUMNS, rows[:100] + rows[112:])  # 13 steps
    with pytest.raises(LogError, match=r"line 103: gap of .* too long to bridge"):
        read_log(too_long, resample=True)


BAD = {
    "missing column": (
        lambda p: write_csv(
            p, [c for c in COLUMNS if c != "a_y"], [r[:5] + r[6:] for r in good_rows()]
        ),
        r"missing column 'a_y' \(a log has all three accelerations or none\).*"
        r"columns=\{'a_y': NAME\}",
    ),
    "time backwards": (
        lambda p: write_csv(p, COLUMNS, good_rows(over={(10, "t"): 0.01})),
        r"column 't', line 13: time goes backwards",
    ),
    "time repeated": (
        lambda p: write_csv(p, COLUMNS, good_rows(over={(10, "t"): 9 / FS})),
        r"line 13: time repeats",
    ),
    "gap": (
        lambda p: write_csv(p, COLUMNS, [r for k, r in enumerate(good_rows()) if k != 20]),
        r"line 23: gap of 0.01 s after t = 0.095",
    ),
    "nan": (
        lambda p: write_csv(p, COLUMNS, good_rows(over={(7, "omega_y"): "nan"})),
        r"column 'omega_y', line 10: value nan",
    ),
    "not a number": (
        lambda p: write_csv(p, COLUMNS, good_rows(over={(3, "a_x"): "abc"})),
        r"column 'a_x', line 6: 'abc' is not a number",
    ),
    "ragged row": (
        lambda p: write_csv(p, COLUMNS, [*good_rows()[:4], [0.02, 1.0], *good_rows()[5:]]),
        r"line 7 has 2 fields, the header has 7",
    ),
    "deg/s as rad/s": (
        lambda p: write_csv(p, COLUMNS, good_rows(over={(30, "omega_x"): 57.3})),
        r"column 'omega_x', line 33: 57.3 rad/s .* looks like deg/s; pass omega_unit='deg/s'$",
    ),
    "ms as s": (
        lambda p: write_csv(p, COLUMNS, [[k * 5.0, *r[1:]] for k, r in enumerate(good_rows())]),
        r"median time step 5 s \(0.2 Hz\) is below 16 Hz; if the times are in ms, pass "
        r"time_unit='ms'$",
    ),
    "empty": (lambda p: p.write_text(""), r"the file is empty"),
    "binary": (
        lambda p: p.write_bytes(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR" * 10),
        r"binary file \(NUL byte at offset 8\)",
    ),
    "header only": (lambda p: write_csv(p, COLUMNS, []), r"header only, no data rows"),
    "comments only": (lambda p: p.write_text("# nothing\n"), r"only comments, no header"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_logs_say_what_and_where(tmp_path, case):
    make, pattern = BAD[case]
    p = tmp_path / "bad.csv"
    make(p)
    with pytest.raises(LogError) as exc:
        read_log(p)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(str(p))
    assert __import__("re").search(pattern, msg), msg


def test_bad_parquet(tmp_path):
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    p = tmp_path / "x.parquet"
    pq.write_table(pa.table({"t": [0.0, 0.005], "omega_x": ["a", "b"]}), p)
    with pytest.raises(LogError, match="column 'omega_x' has type string"):
        read_log(p)
    p.write_text("not parquet")
    with pytest.raises(LogError, match="not a readable Parquet file"):
        read_log(p)


def test_no_such_file(tmp_path):
    with pytest.raises(LogError, match="no such file"):
        read_log(tmp_path / "nope.csv")


def test_cablog_shapes_checked():
    with pytest.raises(InputError, match=r"omega must have shape \(3, 3\)"):
        CabLog(t=[0, 1, 2], omega=np.zeros((3, 2)), acc=np.zeros((3, 3)))


def test_cablog_keeps_the_old_names():
    """Issue 11: motion/cablog.py split into logs, logread and logchecks; the old module
    still gives every public name it had."""
    from loadersim.motion import cablog, logchecks

    assert cablog.CabLog is CabLog and cablog.read_log is read_log
    assert cablog.sniff is logread.sniff and cablog.LogChecks is logchecks.LogChecks
    assert cablog.OMEGA_SUSPECT == logchecks.OMEGA_SUSPECT
    with pytest.raises(AttributeError):
        cablog._have_arrow  # noqa: B018  (private names stay where they live)
