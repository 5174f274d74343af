"""The tolerance study of the as-built mechanism (issue 17, part 2; docs/tolerance.md).

Short logs (5 s of sines at 100 Hz) and a few samples keep the file fast; the study's
own numbers on the default ride and the specification motion are in docs/tolerance.md.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from conftest import run_cli, write_sine_log
from loadersim.errors import InputError
from loadersim.mechanism.assembly import Assembly
from loadersim.motion.cablog import CabLog
from loadersim.planning.planner import plan
from loadersim.studies.cluster import Cluster
from loadersim.studies.tolerance import FILES, tolerance_study
from loadersim.studies.tolerance_file import (
    ToleranceSpec,
    example_text,
    load_tolerances,
    tolerances_from_dict,
)
from loadersim.studies.tolerance_metrics import METRICS, log_metrics, nominal_log

SERIAL = Cluster(workers=0)


def _log(seconds: float = 5.0, fs: float = 100.0) -> CabLog:
    """Roll and pitch rates 0.5 sin(2 pi 1.3 t), 0.3 sin(2 pi 2.1 t) rad/s (conftest's
    write_sine_log, inside every limit of the reference design)."""
    t = np.arange(round(seconds * fs)) / fs
    om = np.zeros((t.size, 3))
    om[:, 0] = 0.5 * np.sin(2 * np.pi * 1.3 * t)
    om[:, 1] = 0.3 * np.sin(2 * np.pi * 2.1 * t)
    acc = np.zeros_like(om)
    acc[:, 2] = 9.81
    return CabLog(t=t, omega=om, acc=acc, source="test sines")


@pytest.fixture(scope="module")
def log() -> CabLog:
    return _log()


# ------------------------------------------------------------------ the study


def test_zero_tolerances_give_the_nominal_bit_for_bit(mech, log):
    """An exact assembly is the nominal one: every error and change is 0.0 exactly (the
    sample is solved by the same functions as the nominal, on the same points)."""
    st = tolerance_study(mech, ToleranceSpec.every(0.0, 0.0), [log, _log(3.0)], samples=3,
                         seed=1, cluster=SERIAL)  # fmt: skip
    exact = [m for m in METRICS if m not in ("residual_max_m", "condition_ratio")]
    for m in exact:
        assert np.all(st.samples[m] == 0.0), m
    assert np.all(st.samples["condition_ratio"] == 1.0)
    dev = [c for c in st.samples if c.startswith("dev_")]
    assert len(dev) == 28 and all(np.all(st.samples[c] == 0.0) for c in dev)
    assert st.sensitivities == []  # nothing toleranced, nothing to fit
    for rec in st.nominal:
        # The loop-closure solver's nominal is the closed form's (tolerance of the
        # solver, 1e-12 m on the residual, over lever arms of ~0.5 m: ~1e-12 rad).
        assert rec["solver_vs_closed_form_rad"] < 1e-12
    s = st.summary()
    assert s["samples"] == 3 and [lg["unassembled_count"] for lg in s["logs"]] == [0, 0]


#: (dimension, tolerance, outputs): a tolerance on one dimension only. Tolerances: 0.1 mm
#: and 0.01 deg keep the spread small, so the least-squares slope over it differs from
#: the derivative at zero only by the curvature term ~ (deviation / lever), 0.1 mm /
#: 0.2-0.5 m or 1.7e-4 rad: below 5e-4 relative (measured: 3e-6 to 1.2e-4).
ONE_DIMENSION = [
    ("C4.y", 1e-4, ("roll_offset_mean_rad", "roll_asymmetry", "C4_peak_change")),
    ("B2.z", 1e-4, ("pitch_asymmetry", "roll_range_change", "A2_peak_change")),
    ("A2.rot_z", math.radians(0.01), ("pitch_offset_mean_rad", "yaw_mean_rad")),
]


@pytest.mark.parametrize(("dim", "tol", "outputs"), ONE_DIMENSION)
def test_sensitivity_is_the_central_difference(mech, log, dim, tol, outputs):
    """The reported slope of an output on the only toleranced dimension is its
    derivative, by central differences of the same figures at +-h.

    h = 1e-5 (m or rad): truncation error (h / lever)^2 < 1e-8 relative; the solver's
    residual (<= 1e-12 m) perturbs a figure by ~1e-12 relative, 1e-7 after dividing by
    2h. rtol 1e-3 covers the slope's curvature term (ONE_DIMENSION) with room.
    """
    spec = ToleranceSpec.from_values({dim: tol})
    st = tolerance_study(mech, spec, [log], samples=8, seed=5, cluster=SERIAL)
    p = plan(mech, log)
    nom = nominal_log(mech, "test", p.s, p.sd, p.sdd)
    j = spec.names.index(dim)
    h = 1e-5

    def figures(v):
        x = np.zeros(len(spec.names))
        x[j] = v
        points, axes = spec.deviation_maps(x)
        return log_metrics(Assembly.with_deviations(mech, points=points, axes=axes), nom)

    up, down = figures(h), figures(-h)
    rows = {r["output"]: r for r in st.sensitivities}
    for out in outputs:
        fd = (up[out] - down[out]) / (2 * h)
        r = rows[out]
        assert r["dimension"] == dim and r["rank"] == 1
        np.testing.assert_allclose(r["slope"], fd, rtol=1e-3)
        assert r["effect"] == r["slope"] * tol


def _bits(rows):
    """Rows with each float as its shortest repr (NaN equal to NaN, -0.0 not 0.0)."""
    return [{k: repr(v) if isinstance(v, float) else v for k, v in r.items()} for r in rows]


@pytest.mark.slow
@pytest.mark.network
def test_serial_and_dask_bit_for_bit(mech, log):
    """The same seed gives the same samples and sensitivities, to the bit, in this
    process and on an embedded cluster of two workers."""
    spec = ToleranceSpec.every(1e-3, math.radians(0.1))
    args = dict(samples=4, seed=11)
    a = tolerance_study(mech, spec, [log], cluster=SERIAL, **args)
    b = tolerance_study(mech, spec, [log], cluster=Cluster(workers=2), **args)
    assert a.samples.keys() == b.samples.keys()
    for c in a.samples:
        np.testing.assert_array_equal(a.samples[c], b.samples[c], err_msg=c)
    assert _bits(a.sensitivities) == _bits(b.sensitivities)
    assert "2 workers" in b.where and a.where == "this process (serial)"


def test_refuses_a_design_with_link_masses(log):
    from conftest import with_links
    from loadersim import Mechanism
    from loadersim.errors import DesignError

    with pytest.raises(DesignError, match="link masses or friction"):
        tolerance_study(with_links(Mechanism.reference()), ToleranceSpec.every(1e-3), [log],
                        samples=1, seed=0, cluster=SERIAL)  # fmt: skip


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"samples": 0, "seed": 0}, "samples must be a whole number >= 1"),
        ({"samples": 2, "seed": -1}, "seed must be a whole number"),
    ],
)
def test_refuses_bad_arguments(mech, log, kwargs, match):
    with pytest.raises(InputError, match=match):
        tolerance_study(mech, ToleranceSpec.every(1e-3), [log], cluster=SERIAL, **kwargs)


# ------------------------------------------------------------------ the file


def test_example_parses_and_round_trips():
    spec = tolerances_from_dict(tomllib.loads(example_text()), "example.toml")
    assert spec.active.sum() == 28
    byname = dict(zip(spec.names, spec.tolerances, strict=True))
    assert byname["A1.x"].deviation == 1e-3 and byname["A1.x"].distribution == "uniform"
    assert byname["C4.y"].distribution == "normal"  # [points.C4] distribution
    assert byname["B2.z"].distribution == "normal" and byname["B2.x"].distribution == "uniform"
    assert byname["A3.rot_z"].deviation == math.radians(0.1)
    again = tolerances_from_dict(tomllib.loads(spec.to_toml()), "again.toml")
    assert [t.distribution for t in again.tolerances] == [t.distribution for t in spec.tolerances]
    # mm -> m -> mm and deg -> rad -> deg: a product and its inverse, within 2 ulp.
    np.testing.assert_allclose(again.deviations, spec.deviations, rtol=5e-16, atol=0)


def test_sampling_follows_the_distributions():
    """Seeded: uniform draws lie within +-d with variance d^2 / 3; normal ones have
    sigma = d / 3. 4000 draws: the standard deviation's sampling error is about
    1 / sqrt(2 * 4000) = 1.1 %, so rtol 5 %."""
    d = 2e-3
    spec = ToleranceSpec.from_values({"A1.x": d, "A1.y": d}, "uniform")
    normal = ToleranceSpec.from_values({"A1.x": d}, "normal")
    rng = np.random.default_rng(17)
    u = np.array([spec.sample(rng) for _ in range(4000)])
    n = np.array([normal.sample(rng) for _ in range(4000)])
    assert np.all(np.abs(u[:, :2]) <= d) and np.all(u[:, 2:] == 0.0)
    np.testing.assert_allclose(u[:, :2].std(axis=0), d / math.sqrt(3), rtol=0.05)
    np.testing.assert_allclose(n[:, 0].std(), d / 3, rtol=0.05)


BAD_FILES = [
    ("distribution = 'uniform'\n", "no format: give format = 1"),
    ("format = 2\n", "format = 2: give format = 1"),
    ("format = 1\nsize = 3\n", "unknown key 'size'"),
    ("format = 1\ndistribution = 'gauss'\n", "distribution = 'gauss': give \"normal\""),
    ("format = 1\n[points.A5]\nx_mm = 1\n", "[points.A5]: unknown joint; give one of A1"),
    ("format = 1\n[points.A1]\nx = 1\n", "unknown key points.A1.x; give x_mm"),
    ("format = 1\n[points.A1]\nx_mm = -1\n", "points.A1.x_mm = -1: give a deviation >= 0"),
    ("format = 1\n[points.A1]\nx_mm = 25\n", "x_mm = 25: give a deviation >= 0 and <= 20 [mm]"),
    ("format = 1\n[points.A1]\nx_mm = 'a'\n", "points.A1.x_mm = 'a'"),
    ("format = 1\n[points.A1]\nx_mm = nan\n", "points.A1.x_mm = nan"),
    ("format = 1\n[points.A1]\nx_mm = true\n", "points.A1.x_mm = True"),
    ("format = 1\n[axes.A1]\ny_deg = 0.1\n", "[axes.A1]: unknown joint; give one of A2 A3"),
    ("format = 1\n[axes.A2]\nx_deg = 0.1\n", "unknown key axes.A2.x_deg; give y_deg, z_deg"),
    ("format = 1\n[axes.A2]\ny_deg = 6\n", "y_deg = 6: give a deviation >= 0 and <= 5 [deg]"),
    ("format = 1\n[axes.A2]\nz_distribution = 'flat'\n", "axes.A2.z_distribution = 'flat'"),
    ("format = 1\npoints = 3\n", "points must be a table"),
    ("format = 1\n[points]\nA1 = 3\n", "points.A1 must be a table"),
    ("format = 1\n[points.A1\n", "not valid TOML"),
]  # fmt: skip


@pytest.mark.parametrize(("text", "match"), BAD_FILES)
def test_tolerance_file_refusals(tmp_path, text, match):
    path = tmp_path / "tol.toml"
    path.write_text(text)
    with pytest.raises(InputError) as e:
        load_tolerances(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: ") and match in msg and "\n" not in msg


def test_tolerance_file_not_there(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_tolerances(tmp_path / "missing.toml")


# ------------------------------------------------------------------ the command


def test_cli_bad_spec_is_one_line_and_writes_nothing(capsys, tmp_path):
    tol = tmp_path / "tol.toml"
    tol.write_text("format = 1\n[points.B2]\nz_mm = -0.5\n")
    log = write_sine_log(tmp_path / "log.csv", 500, fs=100.0)
    code, out, err = run_cli(capsys, "tolerance", tol, log, "-o", tmp_path / "out")
    assert code == 2 and out == ""
    assert err == f"loadersim: error: {tol}: points.B2.z_mm = -0.5: give a deviation >= 0 " \
                  "and <= 20 [mm]\n"  # fmt: skip
    assert not (tmp_path / "out").exists()
    code, _, err = run_cli(capsys, "tolerance", tol, "-o", tmp_path / "out")
    assert code == 2 and "give a tolerance file and at least one LOG" in err


@pytest.mark.slow
def test_cli_run_writes_its_files(capsys, tmp_path):
    tol = tmp_path / "tol.toml"
    tol.write_text("format = 1\n[points.C4]\ny_mm = 1\n[axes.A2]\nz_deg = 0.2\n")
    log = write_sine_log(tmp_path / "log.csv", 500, fs=100.0)
    out_dir = tmp_path / "out"
    code, out, err = run_cli(capsys, "tolerance", tol, log, "-o", out_dir, "--samples", "5",
                             "--workers", "0", "--seed", "3")  # fmt: skip
    assert code == 0, err
    assert sorted(p.name for p in out_dir.iterdir()) == sorted([*FILES, ".loadersim-output"])
    assert "5 assemblies, seed 3" in out and "unassemblable: 0, passive constraint: 0" in out
    import json

    s = json.loads((out_dir / "summary.json").read_text())
    assert s["samples"] == 5 and s["tolerances"]["points"]["C4"] == {"y_mm": 1.0}
    lines = (out_dir / "samples.csv").read_text().splitlines()
    assert lines[0].startswith("# tolerance study") and len(lines) == 2 + 5


def test_cli_example(capsys, tmp_path):
    path = tmp_path / "tol.toml"
    code, out, _ = run_cli(capsys, "tolerance", "--example", "-o", path)
    assert code == 0 and path.read_text() == example_text()
    assert out == f"wrote the example tolerance file {path}\n"
    path.write_text("mine")
    code, _, err = run_cli(capsys, "tolerance", "--example", "-o", path)
    assert code == 2 and "the file exists; give another name or --force" in err
    assert path.read_text() == "mine"
    code, _, _ = run_cli(capsys, "tolerance", "--example", "-o", path, "--force")
    assert code == 0 and load_tolerances(path).active.sum() == 28
