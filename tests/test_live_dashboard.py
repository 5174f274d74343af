"""The live dashboard's server (loadersim.live.dashboard): the page, the status over a
WebSocket, the operator's buttons through the supervisor (a WebSocket client here; the
page itself in a browser: test_view_browser.py)."""

from __future__ import annotations

import json
import time
import urllib.request

import pytest

from _live import LiveThread, check_limits, datagrams, ride, send
from loadersim.errors import InputError
from loadersim.live.dashboard import DashboardServer
from loadersim.live.supervisor import ESTOP

websockets = pytest.importorskip("websockets.sync.client")


def test_status_frames_and_an_emergency_stop_over_the_websocket(mech):
    lt = LiveThread(mech, fs=500.0, duration_s=6.0)
    server = DashboardServer("127.0.0.1", 0, on_command=lt.loop.command)
    lt.loop.set_status(server.publish)
    try:
        host, port = server.address
        page = urllib.request.urlopen(f"http://{host}:{port}/", timeout=5).read()
        assert b"EMERGENCY STOP" in page and b"<script" in page
        lt.start()
        with websockets.connect(f"ws://{host}:{port}/ws", open_timeout=5) as ws:
            send(lt.address, datagrams(ride(duration=1.0, fs=500.0, seed=71)), fs=500.0)
            frames = [json.loads(ws.recv(timeout=5)) for _ in range(20)]
            assert frames[-1]["state"] == "RUNNING"
            assert frames[-1]["counters"]["accepted"] > frames[0]["counters"]["accepted"]
            ws.send(json.dumps({"cmd": "estop"}))
            end = time.monotonic() + 5
            while lt.loop.sv.state != ESTOP:
                assert time.monotonic() < end
                ws.recv(timeout=5)
            ws.send(json.dumps({"cmd": "launch"}))  # not a command: answered, not passed on
            replies = [json.loads(ws.recv(timeout=5)) for _ in range(60)]
        assert any("error" in r for r in replies) and server.rejected_commands == 1
        R = lt.join()
    finally:
        server.close()
    check_limits(mech, R, 500.0)
    assert lt.summary["counters"]["command_estop"] == 1


def test_the_dashboard_stays_on_this_machine_unless_allowed():
    with pytest.raises(InputError, match="beyond this machine"):
        DashboardServer("192.0.2.1", 0, on_command=print)
