"""Driving from the dashboard in a real headless Chromium (Debian's ``chromium``, Playwright):
synthetic key presses on the page drive a source that takes controls; the page shows the
speed rising and the heading turning, and the platform moves. Skips without
/usr/bin/chromium (the line says how to install it); fails under CI=true.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from loadersim.live.packets import InputSample
from loadersim.live.sources import Source
from test_dashboard_browser import dashboard_in_browser, running

FS = 200.0
#: The source treats controls older than this as lost (the loader source's rule) [s].
CONTROLS_LOST_S = 0.25


class FakeLoader(Source):
    """A stand-in of a driven source: a point vehicle (speed, heading, position) stepped at
    each poll from the newest controls, one cab sample per poll. Not a wheel loader: the
    page's test needs speed and heading to follow the pedals and steering, the platform a
    motion that grows with speed (a roll rate of 0.05 rad/s per m/s, 0.5 Hz)."""

    name = "fake-loader"

    def __init__(self):
        super().__init__()
        self.lock = threading.Lock()
        self.controls = (0.0, 0.0, 0.0, 1, "none", 0)  # a, b, s, d, origin, when [ns]
        self.v = self.psi = self.x = self.y = self.t = 0.0
        self.last_ns = None

    def set_controls(self, accelerator, brake, steering, direction, origin="dashboard"):
        with self.lock:
            self.controls = (accelerator, brake, steering, direction, origin, time.monotonic_ns())

    def poll(self, now_ns):
        a, b, s, d, _, when = self.controls
        if (time.monotonic_ns() - when) * 1e-9 > CONTROLS_LOST_S:
            a, b = 0.0, 0.5
        h = 0.0 if self.last_ns is None else (now_ns - self.last_ns) * 1e-9
        self.last_ns = now_ns
        accel = d * 2.0 * a - math.copysign(4.0 * b, self.v) if self.v or d else 0.0
        v = max(0.0, self.v + h * accel) if d >= 0 else min(0.0, self.v + h * accel)
        yaw = v * 0.2 * s
        self.v, self.psi, self.t = v, self.psi + h * yaw, self.t + h
        self.x += h * v * math.cos(self.psi)
        self.y += h * v * math.sin(self.psi)
        roll = 0.05 * abs(v) * math.sin(math.pi * self.t)
        n = self.counters["accepted"] = self.counters["accepted"] + 1
        self.counters["received"] += 1
        return InputSample(n, self.t, (roll, 0.0, yaw), (accel, v * yaw, 9.81), 0, now_ns)

    def vehicle(self) -> dict:
        a, b, s, d, origin, _ = self.controls
        return {"speed_m_s": self.v, "heading_deg": math.degrees(self.psi), "x_m": self.x,
                "y_m": self.y, "articulation_deg": 35.0 * s, "accelerator": a, "brake": b,
                "steering": s, "direction": d, "controls": origin}  # fmt: skip


@pytest.fixture
def driven(mech):
    """A real-clock live loop at 200 Hz on the driven source, with the dashboard (the
    ``loadersim live`` objects, built from its options), in a thread; stopped at the end."""
    from loadersim.cli.live_run import LiveRequest, build

    req = LiveRequest(source="test_drive_browser:FakeLoader", rate_hz=FS, duration_s=50.0,
                      dashboard="127.0.0.1:0", quiet=True)  # fmt: skip
    rows = []
    loop, _, _, servers = build(mech, req, on_row=lambda r: rows.append(r.copy()))
    server = servers[0]
    src = loop.source
    loop.set_status(lambda st: server.publish({**st, "vehicle": src.vehicle()}))
    with running(loop, server, rows):
        yield loop, server


def _shown(page, name: str) -> float:
    """The number in the Drive box's row ``name`` (as the page shows it)."""
    text = page.evaluate(
        """(name) => [...document.querySelectorAll('#live-vehicle tr')]
             .find((tr) => tr.cells[0].textContent === name).cells[1].textContent""",
        name,
    )
    return float(text.split()[0])


def _hold(page, seconds: float, frames: list) -> None:
    """Let ``seconds`` pass, keeping the scene's frames the page received (every 50 ms)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        frames.append(page.evaluate("window.loadersimDashboard.state().last.frame"))
        time.sleep(0.05)


def _gaps(server, seconds: float) -> np.ndarray:
    """The times between the control messages the server passed on, seen by polling its
    count every 5 ms for ``seconds`` [s]."""
    seen, count, end = [], server.controls, time.monotonic() + seconds
    while time.monotonic() < end:
        if server.controls != count:
            count = server.controls
            seen.append(time.monotonic())
        time.sleep(0.005)
    return np.diff(seen)


def test_keys_on_the_page_drive_the_loader_and_move_the_platform(driven):
    loop, server = driven
    messages, frames = [], []
    with dashboard_in_browser(server, messages, height=700) as page:
        page.wait_for_function(
            "document.getElementById('live-state').textContent === 'RUNNING'"
            " && document.getElementById('live-drive').className === 'on'",
            timeout=30_000,
        )
        assert page.evaluate("document.documentElement.scrollHeight > innerHeight")
        heading0 = _shown(page, "heading")
        page.keyboard.down("ArrowUp")
        _hold(page, 2.0, frames)
        speed = _shown(page, "speed")
        page.keyboard.down("ArrowLeft")
        _hold(page, 2.0, frames)
        heading = _shown(page, "heading")
        gaps = _gaps(server, 1.0)  # both keys held, the values steady: the repeats only
        page_gap_ms = page.evaluate("window.loadersimDashboard.state().drive.gapMs")
        page.keyboard.up("ArrowLeft")
        page.keyboard.up("ArrowUp")
        page.keyboard.down("ArrowDown")  # braking: also a key that would scroll the page
        _hold(page, 0.5, frames)
        page.keyboard.up("ArrowDown")
        scrolled = page.evaluate("window.scrollY")
        shown_origin = page.evaluate("window.loadersimDashboard.state().last.vehicle.controls")
        # Losing focus lets go: accelerator 0 at once, then nothing more is sent.
        page.keyboard.down("ArrowUp")
        time.sleep(0.3)
        page.evaluate("window.dispatchEvent(new Event('blur'))")
        sent = page.evaluate("window.loadersimDashboard.state().drive.sent")
        time.sleep(0.5)
        after_blur = page.evaluate("window.loadersimDashboard.state().drive")
        page.keyboard.up("ArrowUp")
    # Full accelerator after a 0.3 s ramp for 2 s: the fake vehicle (2 m/s^2) reaches about
    # 3.4 m/s = 12 km/h, the loader some km/h; 1 km/h is plainly moving.
    assert speed > 1.0, f"speed shown {speed} km/h after 2 s of accelerator"
    assert abs(heading - heading0) > 2.0, f"heading {heading0} -> {heading} deg while steering"
    assert scrolled == 0, "the arrow keys scrolled the page"
    assert shown_origin == "dashboard"
    assert after_blur["armed"] is False and after_blur["sent"] == sent
    assert loop.source.controls[0] == 0.0, "the accelerator was not released on blur"
    # The platform moved: the scene's lengths left park (neutral) by more than 1 mm, or
    # roll or pitch by more than 0.001 rad (about 1 mm at the platform's 1 m scale).
    s0 = loop.mech.s_reference
    got = [f for f in frames if f]
    moved = max(max(abs(f["s1"] - s0[0]), abs(f["s4"] - s0[1])) for f in got)
    turned = max(max(abs(f["roll"]), abs(f["pitch"])) for f in got)
    print(
        f"shown: {speed} km/h, heading {heading0} -> {heading} deg; platform moved "
        f"{1e3 * moved:.1f} mm, turned {turned:.4f} rad; {server.controls} controls"
    )
    assert moved > 1e-3 or turned > 1e-3, (moved, turned)
    # Held keys: the page sends at least every 100 ms, so the controls never go stale at
    # the source (lost after 0.25 s): the page's own longest gap between two sends, and
    # those the server saw (this test's polling adds up to 5 ms, a busy machine more).
    print(f"controls passed on: {server.controls}; longest gap between sends "
          f"{page_gap_ms:.0f} ms (page), {1e3 * gaps.max():.0f} ms (server)")  # fmt: skip
    assert page_gap_ms < 1e3 * CONTROLS_LOST_S and gaps.max() < CONTROLS_LOST_S
    assert len(gaps) >= 5 and server.rejected_controls == 0
    errors = [m for m in messages if m[0] in ("error", "pageerror")]
    assert errors == []
