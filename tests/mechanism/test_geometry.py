"""The Mechanism: the reference design, TOML round trip, and validation errors."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from loadersim import DesignError, Mechanism


def test_reference_design_numbers(mech):
    # docs/design.md: s1 = 0.5 m and s4 = sqrt(0.51^2 + 0.22^2) m at the reference pose.
    np.testing.assert_allclose(mech.s_reference, [0.5, np.hypot(0.51, 0.22)], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(mech.points["Op"], [0.0, 0.0, 0.35])  # midpoint of B2B3
    assert mech.mass == 800.0
    np.testing.assert_array_equal(np.diag(mech.inertia), [283.0, 301.0, 243.0])
    np.testing.assert_array_equal(mech.stroke, [[0.35, 0.65], [0.47, 0.67]])
    d = mech.dimensions
    # b1 = |OpB1| = 0.8 m, b23 = 0.6 m, d2 = |A2B2| = hypot(0.15, 0.35), c2 = hypot(0.1, 0.23).
    assert d["b1"] == pytest.approx(0.8, abs=1e-15)
    assert d["b23"] == pytest.approx(0.6, abs=1e-15)
    assert d["d2"] == pytest.approx(np.hypot(0.15, 0.35), abs=1e-15)
    assert d["c2"] == pytest.approx(np.hypot(0.1, 0.23), abs=1e-15)


def test_immutable(mech):
    with pytest.raises(AttributeError):
        mech.mass = 1.0
    with pytest.raises(TypeError):
        mech.points["A1"] = np.zeros(3)
    with pytest.raises(ValueError):
        mech.points["A1"][0] = 1.0


def test_toml_round_trip(mech, tmp_path):
    path = tmp_path / "design.toml"
    mech.to_toml(path)
    back = Mechanism.from_toml(path)
    assert back.to_dict() == mech.to_dict()
    for n, p in mech.points.items():
        np.testing.assert_array_equal(back.points[n], p)


def _data(mech):
    return copy.deepcopy(mech.to_dict())


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["points_m"].pop("B3"), "missing point(s) B3"),
        (lambda d: d["points_m"].__setitem__("B9", [0, 0, 0]), "unknown point name(s) B9"),
        (lambda d: d["points_m"].__setitem__("C4", [0.0, -0.45, 0.0]), "zero-length link"),
        (
            lambda d: d["points_m"].__setitem__("C4", [0.01, -0.35, 0.23]),
            "planar condition broken: C4",
        ),
        (
            lambda d: d["points_m"].__setitem__("B3", [0.0, 0.3, 0.36]),
            "coupler B2B3 must run along",
        ),
        (lambda d: d["points_m"].__setitem__("A1", "here"), "point A1 must be three"),
        (lambda d: d["points_m"].__setitem__("A1", [0, 0]), "point A1 must be three"),
        (lambda d: d["actuator"]["1"].__setitem__("stroke_m", [0.65, 0.35]), "0 < min < max"),
        (lambda d: d["actuator"]["4"].__setitem__("stroke_m", [0.60, 0.67]), "outside its stroke"),
        (lambda d: d["actuator"]["4"].__setitem__("speed_m_s", -1.0), "must be positive"),
        (lambda d: d["actuator"].pop("4"), "missing table [actuator.4]"),
        (lambda d: d["platform"].__setitem__("mass_kg", 0.0), "mass must be positive"),
        (lambda d: d["platform"].__setitem__("mass_kg", "heavy"), "must be a number"),
        (
            lambda d: d["platform"].__setitem__("inertia_kg_m2", [[1, 2, 0], [0, 1, 0], [0, 0, 1]]),
            "symmetric",
        ),
        (lambda d: d["platform"].__setitem__("inertia_kg_m2", [-1, 1, 1]), "positive definite"),
        (lambda d: d["revolute_axes"].__setitem__("A3", [0, 1, 0]), "axis at A3 must be along x_r"),
        (lambda d: d.pop("points_m"), "missing table [points_m]"),
        (lambda d: d.__setitem__("format", 7), "unsupported design format"),
        # Keys format 1 does not read are refused, not ignored.
        (lambda d: d.__setitem__("linkz", {}), "unknown key 'linkz' at the top level"),
        # Link masses ([links.NAME]): each table, key and value is checked and named.
        (lambda d: d.__setitem__("links", {"rocker4": {}}), "unknown key 'rocker4' in [links]"),
        (lambda d: d.__setitem__("links", {"rocker2": 12.0}), "[links.rocker2] must be a table"),
        (
            lambda d: d.__setitem__("links", {"rocker2": {"mass_kg": 12.0}}),
            "[links.rocker2] missing key centre_m",
        ),
        (
            lambda d: d.__setitem__("links", {"piston1": {"mass_kg": 8.0, "stroke_m": 0.2}}),
            "unknown key 'stroke_m' in [links.piston1]",
        ),
        (
            lambda d: d.__setitem__("links", {"piston4": {"mass_kg": -8.0, "distance_m": 0.2}}),
            "[links.piston4] mass_kg = -8.0: must be finite and non-negative",
        ),
        (
            lambda d: d.__setitem__("links", {"cylinder1": {"mass_kg": 15.0}}),
            "missing key distance_m in [links.cylinder1]",
        ),
        (
            lambda d: d.__setitem__(
                "links", {"cylinder4": {"mass_kg": 15e3 * 1e3, "distance_m": 0.2}}
            ),
            "[links.cylinder4] mass_kg: 1.5e+07 kg is beyond the plausible 100000 kg",
        ),
        (
            lambda d: d.__setitem__(
                "links",
                {
                    "rocker3": {
                        "mass_kg": 25.0,
                        "centre_m": [0, 0.4, 0.2],
                        "inertia_kg_m2": [1, -1, 1],
                    }
                },
            ),
            "[links.rocker3] rocker inertia must be positive semi-definite",
        ),
        (
            lambda d: d.__setitem__(
                "links", {"rocker2": {"mass_kg": 25.0, "centre_m": [0, -400.0, 200.0]}}
            ),
            "[links.rocker2] centre_m: 400 m is beyond the plausible 10 m",
        ),
        (lambda d: d["platform"].__setitem__("mas_kg", 9.0), "unknown key 'mas_kg' in [platform]"),
        (lambda d: d["actuator"]["1"].__setitem__("speed", 2.0), "in [actuator.1]"),
        (lambda d: d["actuator"].__setitem__("2", {}), "unknown key '2' in [actuator]"),
        (lambda d: d["revolute_axes"].__setitem__("A4", [1, 0, 0]), "in [revolute_axes]"),
    ],
)
def test_validation_errors(mech, edit, message):
    d = _data(mech)
    edit(d)
    with pytest.raises(DesignError, match=None) as exc:
        Mechanism.from_dict(d)
    assert message in str(exc.value)


def test_op_must_be_midpoint(mech):
    d = _data(mech)
    d["points_m"]["Op"] = [0.0, 0.01, 0.35]
    with pytest.raises(DesignError, match="midpoint of B2B3"):
        Mechanism.from_dict(d)
    d["points_m"]["Op"] = [0.0, 0.0, 0.35]
    assert Mechanism.from_dict(d).points["Op"][2] == 0.35


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("points_m = [", "not valid TOML"),
        ("", "missing table [points_m]"),
        ("format = 1\n[points_m]\nA1 = [0, 0, 0]\n", "missing table [platform]"),
        ("\x00\x01\x02", "not valid TOML"),
    ],
)
def test_malformed_toml_names_the_file(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(DesignError) as exc:
        Mechanism.from_toml(path)
    assert str(path) in str(exc.value) and message in str(exc.value)


def test_missing_file(tmp_path):
    with pytest.raises(DesignError, match="no such design file"):
        Mechanism.from_toml(tmp_path / "nope.toml")


def test_a_shifted_plane_is_accepted(mech):
    # The four-bar plane need not be x = 0: shifting every point by the same dx keeps
    # every length, so s_reference is unchanged (exact up to rounding of the shift).
    d = _data(mech)
    for n in d["points_m"]:
        d["points_m"][n][0] += 0.1
    m2 = Mechanism.from_dict(d)
    np.testing.assert_allclose(m2.s_reference, mech.s_reference, rtol=0, atol=1e-15)
