"""``loadersim generate`` and ``loadersim inspect``: outputs, exit codes, one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from loadersim.cli import main
from loadersim.motion.cablog import read_log
from loadersim.motion.ride import diagnose, generate


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.slow
def test_generate_default_scenario_reads_back_bit_for_bit(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(["generate", "-o", "ride.csv"], capsys)
    assert code == 0, err
    assert "wrote 36000 samples" in out
    # The share of samples with each wheel off the ground, as diagnose() counts it.
    frac = 100 * diagnose().lift_off_fraction
    assert (
        f"front left {frac[0]:.1f} %, front right {frac[1]:.1f} %, rear axle {frac[2]:.1f} %" in out
    )
    back = read_log(tmp_path / "ride.csv")
    ref = generate()  # the default scenario
    assert np.array_equal(back.t, ref.t)
    assert np.array_equal(back.omega, ref.omega)
    assert np.array_equal(back.acc, ref.acc)


def test_generate_refuses_a_ride_beyond_the_model(tmp_path, capsys):
    out = tmp_path / "ride.csv"
    out.write_text("what the user had\n")
    argv = ["generate", "--terrain-class", "H", "--speed-m-s", "15", "-o", str(out), "--force"]
    code, stdout, err = run(argv, capsys)
    assert stdout == ""
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "leaves the model's range" in err and "--terrain-class" in err
    # The failed run leaves what was there, and no temporary file beside it.
    assert out.read_text() == "what the user had\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ride.csv"]


@pytest.mark.slow
def test_generate_options(tmp_path, capsys):
    p = tmp_path / "r.parquet"
    pytest.importorskip("pyarrow")
    argv = [
        "generate",
        "--duration-s",
        "5",
        "--rate-hz",
        "500",
        "--terrain-class",
        "c",
        "--speed-m-s",
        "2",
        "--seed",
        "7",
        "-o",
        str(p),
        "--json",
    ]
    code, out, err = run(argv, capsys)
    assert code == 0, err
    summary = json.loads(out)
    assert summary["samples"] == 2500 and summary["terrain_class"] == "C"
    # Class C at 2 m/s: gentle enough that no wheel leaves the ground.
    assert summary["lift_off_fraction"] == {"front_left": 0.0, "front_right": 0.0, "rear": 0.0}
    log = read_log(p)
    assert log.fs == pytest.approx(500.0)
    ref = generate(5, 500, "C", 2, 7)
    assert np.array_equal(log.omega, ref.omega)


def test_generate_refuses_to_overwrite(tmp_path, capsys):
    p = tmp_path / "r.csv"
    p.write_text("precious")
    code, _, err = run(["generate", "--duration-s", "2", "-o", str(p)], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("loadersim: error:") and "--force" in err
    assert p.read_text() == "precious"


def test_failed_run_leaves_the_old_file(tmp_path, capsys):
    p = tmp_path / "r.csv"
    p.write_text("precious")
    code, _, err = run(
        ["generate", "--duration-s", "2", "--speed-m-s", "99", "--force", "-o", str(p)], capsys
    )
    assert code == 2 and "--speed-m-s 99: give a finite number >= 0.1 and <= 15 [m/s]" in err
    assert p.read_text() == "precious"
    assert [x.name for x in tmp_path.iterdir()] == ["r.csv"]  # no partial file left


def test_generate_force_replaces(tmp_path, capsys):
    p = tmp_path / "r.csv"
    p.write_text("old")
    code, _, _ = run(["generate", "--duration-s", "2", "--force", "-o", str(p)], capsys)
    assert code == 0 and read_log(p).n == 400


@pytest.mark.slow
def test_inspect_prints_table_and_writes_png(tmp_path, capsys):
    log = tmp_path / "r.csv"
    generate(30.0).write(log)
    png = tmp_path / "spec.png"
    code, out, err = run(["inspect", str(log), "-o", str(png)], capsys)
    assert code == 0, err
    for word in ("max |omega_x|", "roll range", "95 % content", "ISO 2631-1", "a_v"):
        assert word in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, out, _ = run(["inspect", str(log), "-o", str(png), "--force", "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and set(d) >= {"stats", "paper", "iso2631", "png"}
    assert len(d["paper"]) == 7


@pytest.mark.slow
def test_inspect_converts_units(tmp_path, capsys):
    n = 2000
    t_ms = np.arange(n) * 5.0
    w = np.rad2deg(0.2 * np.sin(np.arange(n) / 30))
    lines = ["time,gx,gy,ax,ay,az"] + [
        f"{a},{b},{-b},0.01,0.02,1.0" for a, b in zip(t_ms, w, strict=True)
    ]
    p = tmp_path / "imu.csv"
    p.write_text("\n".join(lines) + "\n")
    argv = [
        "inspect",
        str(p),
        "-o",
        str(tmp_path / "x.png"),
        "--time-unit",
        "ms",
        "--omega-unit",
        "deg/s",
        "--accel-unit",
        "g",
        "--column",
        "t=time",
        "--column",
        "omega_x=gx",
        "--column",
        "omega_y=gy",
        "--column",
        "a_x=ax",
        "--column",
        "a_y=ay",
        "--column",
        "a_z=az",
        "--json",
    ]
    code, out, err = run(argv, capsys)
    assert code == 0, err
    d = json.loads(out)
    assert d["stats"]["max_abs_omega_x"] == pytest.approx(0.2, rel=1e-3)  # analytic
    assert len(d["notes"]) == 3


BAD_LOGS = {
    "empty": b"",
    "binary": b"\x00\x01\x02garbage" * 20,
    "header only": b"t,omega_x,omega_y,omega_z,a_x,a_y,a_z\n",
    "missing column": b"t,omega_x,omega_y,a_x,a_y\n0,0,0,0,0\n0.005,0,0,0,0\n",
    "not a number": b"t,omega_x,omega_y,a_x,a_y,a_z\n0,0,0,0,0,9.8\n0.005,x,0,0,0,9.8\n",
    "backwards": b"t,omega_x,omega_y,a_x,a_y,a_z\n0,0,0,0,0,9.8\n0.005,0,0,0,0,9.8\n"
    b"0.004,0,0,0,0,9.8\n",
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(BAD_LOGS))
def test_bad_logs_exit_2_with_one_line(tmp_path, capsys, case):
    p = tmp_path / "bad.csv"
    p.write_bytes(BAD_LOGS[case])
    code, _, err = run(["inspect", str(p), "-o", str(tmp_path / "x.png")], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("loadersim: error: ")
    assert str(p) in err and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()


def test_bad_option_exit_2(tmp_path, capsys):
    code, _, err = run(["generate", "--terrain-class", "Z", "-o", str(tmp_path / "r.csv")], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "--terrain-class Z: choose one of A, B, C, D, E, F, G, H" in err


@pytest.mark.slow
@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["generate", "--seed", "-5", "--duration-s", "1"], "--seed -5: give a whole number >= 0"),
        (["inspect", "LOG", "--fmax-hz", "-1"], "--fmax-hz -1: give a finite number > 0 [Hz]"),
        (["inspect", "LOG", "--fmax-hz", "nan"], "--fmax-hz nan: give a finite number > 0"),
    ],
)
def test_bad_values_exit_2_with_one_line(tmp_path, capsys, argv, match):
    log = tmp_path / "r.csv"
    generate(2.0).write(log)
    argv = [str(log) if a == "LOG" else a for a in argv]
    code, _, err = run(
        [*argv, "-o", str(tmp_path / "out.png" if "inspect" in argv else tmp_path / "o.csv")],
        capsys,
    )
    assert code == 2 and match in err and err.count("\n") == 1 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv"]  # nothing written


@pytest.mark.slow
def test_too_short_a_log_is_refused_by_inspect_plan_and_sweep(tmp_path, capsys):
    log = tmp_path / "short.csv"
    generate(0.01).write(log)  # 2 samples at 200 Hz
    for argv, match in (
        (["inspect", str(log), "-o", str(tmp_path / "s.png")], "2 samples are too few"),
        (["plan", str(log), "-o", str(tmp_path / "p")], "2 samples are too few to plan"),
        (["sweep", str(log), "-o", str(tmp_path / "w")], "2 samples are too few to plan"),
    ):
        code, _, err = run(argv, capsys)
        assert code == 2 and match in err and str(log) in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.csv"]
