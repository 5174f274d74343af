"""The actuators' acceleration limit in the design (``[actuator.N] accel_m_s2``), which the
live supervisor never exceeds (docs/live.md)."""

from __future__ import annotations

import pytest

from loadersim import Mechanism
from loadersim.errors import DesignError
from loadersim.mechanism.limits import DEFAULT_ACCEL_M_S2


def test_reference_design_states_its_acceleration_limits(mech):
    # src/loadersim/data/reference.toml gives accel_m_s2 = 20.0 for both actuators.
    assert mech.accel_max.tolist() == [20.0, 20.0]


def test_default_when_the_design_gives_none_and_round_trip(mech, tmp_path):
    d = mech.to_dict()
    for i in ("1", "4"):
        del d["actuator"][i]["accel_m_s2"]
    assert Mechanism.from_dict(d).accel_max.tolist() == [DEFAULT_ACCEL_M_S2] * 2
    d["actuator"]["4"]["accel_m_s2"] = 7.5
    m = Mechanism.from_dict(d)
    path = tmp_path / "d.toml"
    m.to_toml(path)
    assert Mechanism.from_toml(path).accel_max.tolist() == [DEFAULT_ACCEL_M_S2, 7.5]


@pytest.mark.parametrize(
    ("value", "message"),
    [(0.0, "positive"), (-3.0, "positive"), (5e3, "plausible"), ("fast", "must be a number")],
)
def test_bad_acceleration_limit_is_refused(mech, value, message):
    d = mech.to_dict()
    d["actuator"]["1"]["accel_m_s2"] = value
    with pytest.raises(DesignError, match=message):
        Mechanism.from_dict(d)
