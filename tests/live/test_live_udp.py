"""The live loop fed by real UDP datagrams on the loopback address.

Expected values: the offline causal plan, ``plan(..., zero_phase=False)``
(loadersim.planning.planner, checked in test_planning.py and test_methods.py).
"""

from __future__ import annotations

import socket

import numpy as np
import pytest

from _live import COL, LiveThread, check_limits, datagrams, ride, send
from loadersim import plan
from loadersim.live import packets
from loadersim.live.outputs import UdpOutput
from loadersim.live.supervisor import FLAG_HELD, PARKED, RUNNING

pytestmark = [pytest.mark.network]

#: The issue's bound: 1e-9 of each column's peak (the same kernels: they agree bit for bit).
RTOL = 1e-9


def _receiver():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.0)
    return sock


def _drain(sock) -> list[dict]:
    out = []
    while True:
        try:
            out.append(packets.decode_setpoint(sock.recv(4096)))
        except BlockingIOError:
            return out


@pytest.mark.slow
def test_setpoints_equal_the_offline_causal_plan_on_the_simulated_clock(mech):
    """A sender streams a seeded ride; each datagram is one cycle of the simulated clock;
    the setpoint datagrams received equal the offline causal plan of the ride."""
    log = ride(duration=2.0, fs=500.0, seed=31)
    rx = _receiver()
    out = UdpOutput(*rx.getsockname())
    try:
        lt = LiveThread(mech, fifo=True, outputs=[out], fs=500.0, clock="simulated", timeout_s=0.5)
        lt.start()
        send(lt.address, datagrams(log), fs=2000.0, burst=10)  # faster than real time
        R = lt.join()
        got = _drain(rx)
    finally:
        out.close()
        rx.close()
    p = plan(mech, log, zero_phase=False)
    planned = [g for g in got if g["state"] == RUNNING and not g["flags"] & FLAG_HELD]
    assert [g["input_seq"] for g in planned] == list(range(1, log.t.size + 1))
    for key, ref in (("s", p.s), ("sd", p.sd), ("sdd", p.sdd), ("F", p.F)):
        val = np.array([g[key] for g in planned])
        assert np.abs(val - ref).max() <= RTOL * np.abs(ref).max(), key
    assert lt.summary["source"]["accepted"] == log.t.size
    assert lt.summary["ended_by"] == "input lost" and R[-1, COL["state"]] == PARKED
    assert len(got) == len(R)  # one setpoint per cycle, none lost on the loopback
    check_limits(mech, R, 500.0)


@pytest.mark.slow
@pytest.mark.realtime
def test_setpoints_track_the_plan_on_the_real_clock(mech):
    """The same stream in real time into a 500 Hz loop: the planner takes the newest
    datagram each cycle, so the setpoints track the plan (a datagram that arrives in the
    same cycle as the next is skipped, one that is late is held)."""
    log = ride(duration=2.0, fs=500.0, seed=32)
    lt = LiveThread(mech, fs=500.0, duration_s=4.0)
    lt.start()
    send(lt.address, datagrams(log), fs=500.0)
    R = lt.join()
    p = plan(mech, log, zero_phase=False)
    run = (R[:, COL["state"]] == RUNNING) & (R[:, COL["input_seq"]] > 0)
    run[np.flatnonzero(R[:, COL["input_seq"]] == log.t.size)[0] :] = False  # until the last
    i = R[run, COL["input_seq"]].astype(int) - 1
    # Near the plan at the sample the loop held: each skipped sample leaves its rate out
    # of the planner's integral (<= 0.5 rad/s x 2 ms = 1 mrad, ~0.5 mm of stroke), so
    # 0.5 mm per skipped sample, counted (at least 5 mm: a quiet machine skips a few; a
    # busy one, whose sender stalls, more).
    skipped = log.t.size - np.unique(i).size
    bound = 0.5e-3 * max(10, skipped)
    assert np.abs(R[run, COL["s1"] : COL["s1"] + 2] - p.s[i]).max() < bound, skipped
    assert lt.summary["source"]["accepted"] >= 0.9 * log.t.size
    check_limits(mech, R, 500.0)


@pytest.mark.slow
@pytest.mark.realtime
def test_operator_commands_go_through_the_supervisor(mech):
    """The dashboard's buttons (LiveLoop.command): a fade parks and stays parked while
    input goes on; start wakes it; e-stop brakes and holds; reset fades and parks."""
    import threading
    import time

    from loadersim.live.supervisor import ESTOP, FADING

    log = ride(duration=6.0, fs=500.0, seed=33)
    lt = LiveThread(mech, fs=500.0, duration_s=12.0)
    lt.start()
    sender = threading.Thread(target=send, args=(lt.address, datagrams(log), 500.0))
    sender.start()
    states = []

    def after(delay, name=None):
        time.sleep(delay)
        if name:
            lt.loop.command(name)
        time.sleep(0.02)
        states.append(lt.loop.sv.state)

    after(0.5, "fade")
    after(1.5)  # input still coming, the platform stays parked
    after(0.0, "start")
    after(1.0)
    after(0.0, "estop")
    after(0.3)
    after(0.0, "reset")
    after(1.5)
    sender.join(10)
    R = lt.join()
    check_limits(mech, R, 500.0)
    assert states[0] == FADING and states[1] == PARKED
    assert states[3] == RUNNING and states[4] == ESTOP and states[5] == ESTOP
    assert states[7] == PARKED
    c = lt.summary["counters"]
    assert c["command_fade"] == c["command_start"] == c["command_estop"] == c["command_reset"] == 1
    assert c["inputs_not_running"] > 0  # the input while held parked was not planned
