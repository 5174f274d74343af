"""Driving from the dashboard in a real headless Chromium (Debian's ``chromium``, Playwright):
synthetic key presses on the page drive ``loadersim live --source loader``; the page shows
the speed rising and the heading turning, the platform moves, the controls come often
enough, the keys do not scroll the page and losing the focus lets go of the pedals. Skips without
/usr/bin/chromium (the line says how to install it); fails under CI=true.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from loadersim.live.loader import CONTROL_TIMEOUT_S
from test_dashboard_browser import dashboard_in_browser, running

FS = 200.0
#: The loader source treats controls older than this as lost [s].
CONTROLS_LOST_S = CONTROL_TIMEOUT_S


@pytest.fixture
def driven(mech):
    """``loadersim live --source loader --virtual --dashboard-at 127.0.0.1:0 --rate-hz 200
    --duration-s 50`` (the objects the command builds from these options) in a thread;
    stopped at the end of the test."""
    from loadersim.cli.live_run import LiveRequest, build

    req = LiveRequest(source="loader", rate_hz=FS, duration_s=50.0, dashboard="127.0.0.1:0",
                      quiet=True)  # fmt: skip
    rows = []
    loop, _, _, servers = build(mech, req, on_row=lambda r: rows.append(r.copy()))
    server = servers[0]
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
        # Losing focus lets go: accelerator 0 at once (within 0.1 s, before the source
        # would call the controls lost), then nothing more is sent (lost after 0.25 s).
        page.keyboard.down("ArrowUp")
        time.sleep(0.5)
        pressed = loop.source.status()
        page.evaluate("window.dispatchEvent(new Event('blur'))")
        sent = page.evaluate("window.loadersimDashboard.state().drive.sent")
        time.sleep(0.1)
        released = loop.source.status()
        time.sleep(0.5)
        after_blur = page.evaluate("window.loadersimDashboard.state().drive")
        quiet = loop.source.status()
        page.keyboard.up("ArrowUp")
    # Full accelerator after a 0.3 s ramp for 2 s from standstill: 1 km/h is plainly moving
    # (the loader showed 17 km/h here, printed below).
    assert speed > 1.0, f"speed shown {speed} km/h after 2 s of accelerator"
    assert abs(heading - heading0) > 2.0, f"heading {heading0} -> {heading} deg while steering"
    assert scrolled == 0, "the arrow keys scrolled the page"
    assert shown_origin == "dashboard"
    assert pressed["accelerator"] > 0.9 and pressed["controls"] == "dashboard"
    assert released["accelerator"] == 0.0 and released["controls"] == "dashboard", released
    assert after_blur["armed"] is False and after_blur["sent"] == sent
    assert quiet["controls"] == "lost", quiet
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
