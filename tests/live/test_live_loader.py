"""The loader as a live source (issue 15): the loop steps it, the operator drives it.

Every loop here ends by itself (a duration) and is joined with a time bound.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from loadersim.control.virtual import VirtualPlatform
from loadersim.errors import InputError
from loadersim.live.loader import CONTROL_TIMEOUT_S, LOST_BRAKE, LoaderSource
from loadersim.live.loop import RECORD_COLUMNS, LiveLoop, LiveSettings
from loadersim.live.sources import open_source
from loadersim.site.site import flat_site
from loadersim.site.site_features import feature_row
from loadersim.vehicle import _loader_kernel as K
from loadersim.vehicle.loader_model import LoaderModel

COL = {name: i for i, name in enumerate((*RECORD_COLUMNS, *LoaderSource.record_columns))}


def _site():
    bump = feature_row("bump", {"x_m": 6.0, "y_m": 1.1, "length_m": 1.0, "width_m": 0.8,
                                "height_m": 0.08})  # fmt: skip
    return flat_site(features=np.array([bump]))


def _run(loop):
    rows, box = [], {}
    loop.set_rows(lambda r: rows.append(r.copy()))
    thread = threading.Thread(target=lambda: box.update(summary=loop.run()), daemon=True)
    thread.start()
    return thread, rows, box


def test_entry_point_names_the_loader():
    """``--source loader`` is found through the plug-in point (the entry point of
    pyproject.toml); its options go to it; a udp source refuses them."""
    src = open_source("loader")
    assert isinstance(src, LoaderSource)
    with pytest.raises(InputError, match="the plug-in refused"):
        open_source("loader", colour="red")


def test_simulated_clock_gives_the_offline_model_step_for_step(mech):
    """On the simulated clock the source takes one model step per cycle: the recorded
    machine state equals LoaderModel.run on the same controls (parked, brake on, until
    the platform runs; then the operator's), bit for bit."""
    fs = 200.0
    src = LoaderSource(site=_site())
    src.set_controls(0.6, 0.0, 0.3, 1)
    loop = LiveLoop(mech, src, LiveSettings(fs=fs, duration_s=4.0, clock="simulated"))
    thread, rows, _ = _run(loop)
    thread.join(60)
    assert not thread.is_alive()
    rows = np.array(rows)
    running = rows[:, COL["state"]] == 2
    first = int(np.argmax(running))
    n = len(rows)
    assert 0 < first < n and rows[-1, COL["speed_m_s"]] > 1.0
    # The cycle that enters RUNNING polled the source before it was started.
    ctl = np.tile([0.0, 1.0, 0.0, 0.0, np.nan], (n, 1))
    ctl[first + 1 :] = [0.6, 0.0, 0.3, 1.0, np.nan]
    model = LoaderModel(src.params, src.site, fs)
    # Cycle k records the state after the source's step k (its outputs at that step's
    # start); the source's first step comes with the first cycle, after one warm-up step.
    model.step(0.0, 1.0, 0.0, 0.0)
    model.reset()
    out = model.run(ctl)
    for name, j in (("speed_m_s", K.O_SPEED), ("heading_rad", K.O_HEADING), ("x_m", K.O_X)):
        np.testing.assert_array_equal(rows[:, COL[name]], out[:, j])
    np.testing.assert_array_equal(rows[first + 1 :, COL["accelerator"]], 0.6)
    np.testing.assert_array_equal(rows[: first + 1, COL["brake"]], 1.0)


@pytest.mark.slow
@pytest.mark.network
@pytest.mark.realtime
def test_real_clock_drive_moves_the_platform_and_lost_controls_brake(mech):
    """Real clock, 200 Hz, the virtual platform: the operator holds the accelerator
    (controls every 50 ms) for 2.5 s, then stops sending. The machine speeds up, the
    platform moves (the cab pitches on its mounts as the machine accelerates and rides
    over a bump), and CONTROL_TIMEOUT_S after the last control the brake goes to
    LOST_BRAKE with no accelerator; the machine stops."""
    fs = 200.0
    src = LoaderSource(site=_site())
    loop = LiveLoop(mech, src, LiveSettings(fs=fs, duration_s=9.0),
                    platform=VirtualPlatform(mech, fs))  # fmt: skip
    thread, rows, box = _run(loop)
    end = time.monotonic() + 20
    while loop.sv.state != 2:
        assert time.monotonic() < end and thread.is_alive()
        time.sleep(0.01)
    stop_at = time.monotonic() + 2.5
    while time.monotonic() < stop_at:
        src.set_controls(1.0, 0.0, 0.0, 1)
        time.sleep(0.05)
    speed = src.status()["speed_m_s"]
    thread.join(30)
    assert not thread.is_alive()
    rows = np.array(rows)
    assert speed > 1.5
    assert src.counters["controls_lost"] == 1
    lost = rows[:, COL["brake"]] == LOST_BRAKE
    assert lost.any() and np.all(rows[lost, COL["accelerator"]] == 0.0)
    assert rows[-1, COL["speed_m_s"]] == 0.0
    s = rows[:, COL["s1"] : COL["s4"] + 1]
    running = rows[:, COL["state"]] == 2
    assert np.ptp(s[running], axis=0).max() > 1e-3  # the platform moved (1 mm)
    assert box["summary"]["ended_by"] == "duration"
    assert CONTROL_TIMEOUT_S == 0.25


def test_a_machine_that_tips_fades_and_ends_the_run(mech):
    """Up a 1 m step (a kerb along y, the ground beyond x = 30 m higher) the machine
    pitches beyond the ride model's range (15 deg; atan(1 / 3.2) = 17 deg standing
    across it): the source stops the model, the loop fades to park and the run ends
    ("input ended")."""
    kerb = feature_row("kerb", {"x_m": 30.0, "y_m": 0.0, "angle_deg": -90.0, "length_m": 40.0,
                                "height_m": 1.0})  # fmt: skip
    src = LoaderSource(site=flat_site(features=np.array([kerb])))
    src.set_controls(1.0, 0.0, 0.0, 1)
    loop = LiveLoop(mech, src, LiveSettings(fs=200.0, duration_s=60.0, clock="simulated"))
    thread, rows, box = _run(loop)
    thread.join(60)
    assert not thread.is_alive()
    assert src.counters["model_stops"] == 1 and src.finished
    assert box["summary"]["ended_by"] == "input ended"
    assert np.array(rows)[-1, COL["state"]] == 0  # parked


@pytest.mark.slow
@pytest.mark.network
@pytest.mark.realtime
def test_control_datagrams_drive_it_and_their_estop_stops_the_platform(mech):
    """Control datagrams on loopback UDP (a cab's pedals, docs/live.md): with a shared
    key they drive the machine (its speed rises), a wrong key is refused ("auth"),
    and the sender's e-stop bit e-stops the platform."""
    import socket

    from loadersim.live.controls import encode_control

    key = b"k" * 16
    src = LoaderSource(site=_site(), controls="udp:127.0.0.1:0", key=key)
    loop = LiveLoop(mech, src, LiveSettings(fs=200.0, duration_s=6.0))
    thread, _, _ = _run(loop)
    end = time.monotonic() + 20
    while loop.sv.state != 2:
        assert time.monotonic() < end and thread.is_alive()
        time.sleep(0.01)
    host, port = src.receiver.address
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for seq in range(1, 41):  # 2 s at 20 Hz
            s.sendto(encode_control(seq, seq * 0.05, 1.0, 0.0, 0.0, 1, key=key), (host, port))
            time.sleep(0.05)
        speed, origin = src.status()["speed_m_s"], src.status()["controls"]
        s.sendto(encode_control(99, 9.0, 1.0, 0.0, 0.0, 1, key=b"wrong" * 4), (host, port))
        s.sendto(encode_control(41, 2.1, 0.0, 1.0, 0.0, 1, flags=1, key=key), (host, port))
        time.sleep(0.2)
        assert loop.sv.state == 4  # ESTOP
    loop.request_stop("test")
    thread.join(30)
    assert not thread.is_alive()
    assert speed > 1.0 and origin == "udp"
    assert src.receiver.counters["auth"] == 1 and src.counters["control_estops"] == 1
