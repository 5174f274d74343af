"""The kinematics commands of the command line, and how it reports bad input.

Commands run in-process through ``loadersim.cli.main(argv)`` (what the console
script calls); one test runs the installed script to see the real exit status.
Expected values come from the library functions the commands wrap.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import run_cli as run
from loadersim import POINT_NAMES, Mechanism

#: Text output prints 9 decimals of the angles [rad] and lengths [m].
TEXT_TOL = 1e-9


def num(x) -> str:
    """A number as a command-line argument, at full precision."""
    return repr(float(x))


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


# ---------------------------------------------------------------------- commands


def test_fk_json_has_the_documented_keys_and_values(capsys, mech):
    s = np.add(mech.s_reference, [0.03, -0.02])
    d = run_json(capsys, "fk", *map(num, s))
    assert set(d) == {"roll", "pitch", "R", "points"}
    assert set(d["points"]) == set(POINT_NAMES)
    pose = mech.forward(s)
    # JSON carries floats at full precision (repr): equality up to rounding.
    assert d["roll"] == pytest.approx(float(pose.roll), abs=1e-15)
    assert d["pitch"] == pytest.approx(float(pose.pitch), abs=1e-15)
    np.testing.assert_allclose(d["R"], pose.R, rtol=0, atol=1e-15)
    for n in POINT_NAMES:
        np.testing.assert_allclose(d["points"][n], pose.points[n], rtol=0, atol=1e-15)


def test_ik_degrees_and_radians_agree_and_invert_fk(capsys, mech):
    rad = run_json(capsys, "ik", "0.05", "-0.04")
    deg = run_json(capsys, "ik", "--deg", num(np.rad2deg(0.05)), num(np.rad2deg(-0.04)))
    assert rad["s1"] == pytest.approx(deg["s1"], abs=1e-15)
    assert rad["s4"] == pytest.approx(deg["s4"], abs=1e-15)
    back = run_json(capsys, "fk", num(rad["s1"]), num(rad["s4"]))
    # Closed form both ways: round trip to rounding (loop-closure test: <= 1e-12).
    assert back["roll"] == pytest.approx(0.05, abs=1e-12)
    assert back["pitch"] == pytest.approx(-0.04, abs=1e-12)


def test_text_output_of_fk_and_ik(capsys, mech):
    code, out, _ = run(capsys, "ik", "--", "-0.1", "0.05")
    assert code == 0
    s = mech.inverse([-0.1, 0.05])
    assert f"s1 = {s[0]:.9f} m" in out and f"s4 = {s[1]:.9f} m" in out
    code, out, _ = run(capsys, "fk", num(s[0]), num(s[1]))
    assert code == 0
    assert "roll  = -0.100000000 rad" in out
    assert "pitch = +0.050000000 rad" in out


def test_geometry_toml_round_trips_through_design(capsys, tmp_path, mech):
    code, toml_text, err = run(capsys, "geometry", "--toml")
    assert code == 0, err
    path = tmp_path / "design.toml"
    path.write_text(toml_text)
    assert Mechanism.from_toml(path).to_dict() == mech.to_dict()
    a = run_json(capsys, "geometry")
    b = run_json(capsys, "geometry", "--design", str(path))
    assert a == b


def test_workspace_writes_a_png_and_prints_the_ranges(capsys, tmp_path):
    png = tmp_path / "ws.png"
    d = run_json(capsys, "workspace", "-o", str(png), "--n", "41")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Reference design: roll -13.42..+13.16 deg, pitch -10.83..+10.80 deg at the other
    # angle zero (test_workspace.py); the grid does not change the boundary search.
    np.testing.assert_allclose(np.rad2deg(d["roll_range_rad"]), [-13.42, 13.16], atol=0.01)
    np.testing.assert_allclose(np.rad2deg(d["pitch_range_rad"]), [-10.83, 10.80], atol=0.01)
    assert d["measured_box_margin"] > 1.0


def test_demo_refuses_a_directory_it_did_not_write(capsys, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    code, _, err = run(capsys, "demo", "--output", str(mine))
    assert code == 2 and "not written by loadersim" in err
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    assert (mine / "notes.txt").read_text() == "keep me"


def test_bench_quick_runs_the_kinematics_suite(capsys):
    d = run_json(capsys, "bench", "kinematics", "--quick")
    rows = d["kinematics"]
    assert len(rows) == 2
    for r in rows:
        assert r["value"] > 0 and r["baseline_value"] > 0
    # Both baselines solve the same problem: the note gives their disagreement.
    assert all("largest" in r["note"] for r in rows)


# ---------------------------------------------------------------------- bad input


def _bad_design(tmp_path, mech, edit):
    import tomli_w

    d = mech.to_dict()
    edit(d)
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(d))
    return path


BAD = {
    "non-numeric length": (["fk", "abc", "0.5"], "abc"),
    "NaN length": (["fk", "nan", "0.5"], "S1 = nan: give a finite number"),
    "out-of-stroke length": (["fk", "0.30", "0.5554"], "outside the stroke"),
    "unassemblable pose": (["ik", "--deg", "80", "0"], "cannot be assembled"),
    "unknown option": (["fk", "0.5", "0.55", "--bogus"], "--bogus"),
    "missing design file": (["geometry", "--design", "nowhere.toml"], "nowhere.toml"),
    "bad workspace output name": (["workspace", "-o", "ws.jpg"], ".png"),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", BAD)
def test_bad_input_gives_one_line_and_status_2(capsys, tmp_path, monkeypatch, case):
    monkeypatch.chdir(tmp_path)
    argv, needle = BAD[case]
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("loadersim")
    assert needle in err
    assert "Traceback" not in err + out


@pytest.mark.parametrize(
    ("case", "text", "needle"),
    [
        ("malformed TOML", "[points_m\nA1 = [", "bad.toml"),
        ("binary file", "\x00\x01\x02\xff", "bad.toml"),
        ("empty file", "", "points_m"),
    ],
)
def test_unreadable_design_files(capsys, tmp_path, case, text, needle):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="latin-1")
    code, _, err = run(capsys, "fk", "0.5", "0.55", "--design", str(path))
    assert code == 2 and err.count("\n") == 1
    assert needle in err


@pytest.mark.parametrize(
    ("case", "edit", "needle"),
    [
        ("missing point", lambda d: d["points_m"].pop("C4"), "C4"),
        ("inverted stroke", lambda d: d["actuator"]["1"].update(stroke_m=[0.7, 0.3]), "stroke"),
        ("non-planar joint", lambda d: d["points_m"]["B3"].__setitem__(0, 0.2), "planar"),
        ("text for a number", lambda d: d["platform"].update(mass_kg="heavy"), "mass"),
    ],
)
def test_incomplete_or_invalid_design(capsys, tmp_path, mech, case, edit, needle):
    path = _bad_design(tmp_path, mech, edit)
    code, _, err = run(capsys, "geometry", "--design", str(path))
    assert code == 2 and err.count("\n") == 1
    assert needle in err
    assert "Traceback" not in err


@pytest.mark.slow
def test_installed_script_exits_2_without_traceback(tmp_path):
    exe = shutil.which("loadersim") or str(
        __import__("pathlib").Path(sys.executable).with_name("loadersim")
    )
    r = subprocess.run([exe, "fk", "0.30", "0.55"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert "outside the stroke" in r.stderr
