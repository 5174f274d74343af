"""Sources of cab motion (loadersim.live.sources) over real loopback UDP sockets.

Bounded: every socket is closed by a fixture or ``finally``, every wait has a deadline
(:data:`DEADLINE_S`), and no test sends for more than about a second. Expected values
are the datagrams the test itself sent (seq, t, omega) and the counts that follow from
them (what was skipped, repeated, reordered); the replay's times follow from the log's
grid and the speed, recomputed here in integer nanoseconds.
"""

from __future__ import annotations

import socket
import sys
import time

import numpy as np
import pytest

from loadersim.errors import InputError, LoadersimError
from loadersim.live import packets as P
from loadersim.live.sources import (
    InputHold,
    ReplaySource,
    Source,
    UdpSource,
    new_counters,
    open_source,
)
from loadersim.motion.cablog import CabLog

#: The longest any wait for datagrams lasts [s]: loopback delivers in microseconds, and
#: a machine loaded by other test runs can stall a process for a good part of a second.
DEADLINE_S = 3.0
KEY = b"k3y"


@pytest.fixture
def tx():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.settimeout(1.0)
    try:
        yield s
    finally:
        s.close()


def rejected(c: dict) -> int:
    return sum(c[r] for r in P.REASONS)


def drain(src, received: int, now_ns: int = 0) -> list:
    """Poll until ``received`` datagrams were counted (or the deadline): the samples."""
    out, end = [], time.monotonic() + DEADLINE_S
    while src.counters["received"] < received and time.monotonic() < end:
        src.wait(0.05)
        s = src.poll(now_ns)
        if s is not None:
            out.append(s)
    assert src.counters["received"] == received, src.counters
    return out


def datagram(seq, key=None):
    k = seq % 1000  # omega inside OMEGA_MAX for any seq
    return P.encode_input(seq, seq * 0.01, (0.001 * k, -0.002 * k, 0.0), key=key)


@pytest.mark.network
def test_a_stream_is_decoded_in_order(src, tx):
    for seq in range(1, 201):
        tx.sendto(datagram(seq), src.address)
    got = drain(src, 200)
    assert [s.seq for s in got] == list(range(1, 201))
    assert [s.omega for s in got] == [(0.001 * k, -0.002 * k, 0.0) for k in range(1, 201)]
    assert src.counters["accepted"] == 200 and rejected(src.counters) == 0


@pytest.mark.network
def test_loss_is_counted_as_seq_gaps(src, tx):
    """10 % of 500 seq numbers never sent (seeded): every one is counted in "lost"."""
    rng = np.random.default_rng(13)
    keep = rng.random(500) >= 0.1
    keep[-1] = True  # a gap shows only when a later datagram comes
    sent = [k + 1 for k in np.flatnonzero(keep).tolist()]
    for seq in sent:
        tx.sendto(datagram(seq), src.address)
    got = drain(src, len(sent))
    assert [s.seq for s in got] == sent
    assert src.counters["lost"] == 500 - len(sent) == int((~keep).sum())


@pytest.mark.network
def test_reordered_and_repeated_are_stale(tx):
    src = UdpSource(timestamps="poll")  # 256 per poll: one poll takes them all
    src.open()
    try:
        order = [1, 2, 3, 3, 2, 5, 4, 6, 6, 7]
        for seq in order:
            tx.sendto(datagram(seq), src.address)
        newest, end = None, time.monotonic() + DEADLINE_S
        while src.counters["received"] < len(order) and time.monotonic() < end:
            src.wait(0.05)
            newest = src.poll(0) or newest
        c = src.counters
        # Accepted 1, 2, 3, 5, 6, 7; stale the second 3, the 2, the 4 and the second 6;
        # lost: 4, skipped when 5 came (it came later, and then was stale).
        assert (c["accepted"], c["stale"], c["lost"], c["received"]) == (6, 4, 1, 10)
        assert newest.seq == 7
    finally:
        src.close()


@pytest.mark.network
def test_wrong_key_missing_tag_and_right_key():
    src = UdpSource(key=KEY, max_per_poll=1, timestamps="poll")
    src.open()
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        tx.sendto(datagram(1, key=b"other"), src.address)
        tx.sendto(datagram(2), src.address)  # no tag
        tx.sendto(datagram(3, key=KEY), src.address)
        got = drain(src, 3)
        assert [s.seq for s in got] == [3]
        assert src.counters["auth"] == 2 and src.counters["accepted"] == 1
    finally:
        tx.close()
        src.close()


@pytest.mark.network
def test_every_reason_arrives_counted(src, tx):
    """Malformed datagrams of each kind over the socket, then a good one."""
    good = datagram(1)
    bad = [good[:-1], good + b"x", b"LSIN" + good[4:], good[:4] + b"\2\0" + good[6:],
           P.encode_input(1, 0.0, (np.nan, 0, 0)), P.encode_input(1, 0.0, (1e300, 0, 0)),
           P.encode_input(1, 0.0, (0, 0, 0), flags=8), b'{"version": 1', b"x" * 5000]  # fmt: skip
    for d in [*bad, good]:
        tx.sendto(d, src.address)
    got = drain(src, len(bad) + 1)
    assert [s.seq for s in got] == [1]
    c = src.counters
    want = {"truncated": 1, "oversize": 2, "magic": 1, "version": 1, "nonfinite": 1,
            "range": 1, "flags": 1, "malformed": 1}  # fmt: skip
    assert {r: c[r] for r in P.REASONS if c[r]} == want


@pytest.mark.network
def test_a_restarted_sender_is_followed_after_resync(tx):
    src = UdpSource(max_per_poll=1, resync_s=0.5, timestamps="poll")
    src.open()
    try:
        for seq in (100, 101):
            tx.sendto(datagram(seq), src.address)
        drain(src, 2, now_ns=0)
        tx.sendto(datagram(1), src.address)  # 0.4 s later (on the poll's clock): stale
        assert drain(src, 3, now_ns=400_000_000) == []
        tx.sendto(datagram(2), src.address)  # 0.5 s after the last accepted: a new stream
        (s,) = drain(src, 4, now_ns=500_000_000)
        assert s.seq == 2 and src.counters["stale"] == 1 and src.counters["lost"] == 0
    finally:
        src.close()


def _wall_offset_ns() -> int:
    """CLOCK_REALTIME - CLOCK_MONOTONIC [ns]: it changes when the wall clock is stepped."""
    return time.time_ns() - time.monotonic_ns()


@pytest.mark.network
@pytest.mark.realtime
def test_kernel_timestamps_give_the_arrival_before_the_poll(tx):
    """A datagram that waited 50 ms in the socket arrived ~50 ms before the poll.

    The kernel stamps the arrival on the wall clock (CLOCK_REALTIME), the source converts
    it to the monotonic clock at the poll: a step of the wall clock in between (time
    synchronisation; once seen in a CI run, the arrival equal to the poll) spoils one
    measurement, so a measurement during which the wall clock moved by more than 1 ms
    against the monotonic one is taken again (at most 3 times)."""
    if sys.platform != "linux":
        pytest.skip("kernel time stamps (SO_TIMESTAMPNS) are Linux's")
    for _ in range(3):
        src = UdpSource(max_per_poll=1, resync_s=0.0)
        src.open()
        try:
            before = _wall_offset_ns()
            tx.sendto(datagram(777), src.address)
            time.sleep(0.05)
            src.wait(DEADLINE_S)
            now = time.monotonic_ns()
            s = src.poll(now)
            while s is not None and s.seq != 777:  # a stray datagram of an earlier test's
                s = src.poll(now)
            stepped = abs(_wall_offset_ns() - before) > 1_000_000
        finally:
            src.close()
        if not stepped:
            break
    # At least the 50 ms slept (the clocks' steps are 1 ns); at most the deadline.
    assert 0.05e9 <= now - s.arrival_ns <= DEADLINE_S * 1e9


#: A sender process: 10^5 datagrams, every tenth garbage, as fast as it can for at most
#: one second; prints how many it sent. Plain struct, so that it starts in milliseconds.
FLOOD = """
import socket, struct, sys, time
pack = struct.Struct("<4sHHIId6d").pack
port = int(sys.argv[1])
tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
end = time.monotonic() + 1.0
sent = 0
for seq in range(1, 100_001):
    d = pack(b"LSIM", 1, 0, seq, 0, seq * 1e-5, 0.1, 0.0, 0.0, 0.0, 0.0, 9.81)
    tx.sendto(d if seq % 10 else b"junk", ("127.0.0.1", port))
    sent += 1
    if seq % 1000 == 0 and time.monotonic() > end:
        break
print(sent)
"""


@pytest.mark.slow
@pytest.mark.network
@pytest.mark.realtime
def test_a_flood_of_1e5_datagrams_in_one_second():
    """10^5 datagrams from another process as fast as it can send them (at most one
    second): no poll takes more than max_per_poll, and the counters add up."""
    import subprocess

    src = UdpSource(max_per_poll=256, timestamps="poll")
    src.open()
    proc = subprocess.Popen(
        [sys.executable, "-c", FLOOD, str(src.address[1])], stdout=subprocess.PIPE, text=True
    )
    try:
        end = time.monotonic() + 2 * DEADLINE_S
        while time.monotonic() < end:
            before = src.counters["received"]
            newest = src.poll(0)
            assert src.counters["received"] - before <= 256
            if proc.poll() is not None and src.counters["received"] == before:
                break
        sent = int(proc.communicate(timeout=DEADLINE_S)[0])
        c = src.counters
        assert c["received"] == c["accepted"] + rejected(c)
        assert 0 < c["received"] <= sent
        assert c["truncated"] > 0 and c["accepted"] > 0 and c["stale"] == 0
        assert c["truncated"] + c["accepted"] == c["received"]  # nothing else was sent
        assert newest is None or newest.seq <= sent
    finally:
        proc.kill()
        proc.wait(DEADLINE_S)
        src.close()


@pytest.mark.network
def test_listening_beyond_loopback_is_refused_unless_allowed():
    with pytest.raises(InputError, match="listens beyond this machine"):
        UdpSource("0.0.0.0", 9000)
    with pytest.raises(InputError) as e:
        open_source("udp:0.0.0.0:9000")
    assert str(e.value).startswith("--source udp:0.0.0.0:9000: listens beyond this machine; ")
    assert UdpSource("0.0.0.0", 9000, allow_remote=True).host == "0.0.0.0"  # not opened
    assert isinstance(open_source("udp:localhost:0"), UdpSource)


@pytest.mark.parametrize(
    ("spec", "says"),
    [
        ("udp:127.0.0.1:99999", "--source udp:127.0.0.1:99999: the port '99999' is not"),
        ("udp:127.0.0.1:x", "--source udp:127.0.0.1:x: the port 'x' is not"),
        ("udp:9000", "--source udp:9000: give udp:HOST:PORT"),
        ("replay:", "--source replay:: give replay:LOG"),
        ("tcp", "--source tcp: unknown source; give udp:ADDR:PORT, replay:LOG"),
        ("no_such_module_x:Thing", "--source no_such_module_x:Thing: cannot import module"),
        ("math:nothing", "--source math:nothing: module 'math' has no 'nothing'"),
        ("builtins:dict", "--source builtins:dict: the plug-in gave dict, not a source"),
    ],
)
def test_bad_specs_are_one_line(spec, says):
    with pytest.raises(InputError) as e:
        open_source(spec)
    assert str(e.value).startswith(says) and "\n" not in str(e.value)


def test_a_missing_replay_log_is_one_line(tmp_path):
    with pytest.raises(LoadersimError, match=r"nope\.csv: no such file$"):
        open_source(f"replay:{tmp_path / 'nope.csv'}")


class Counting(Source):
    name = "counting"

    def __init__(self, step=1):
        super().__init__()
        self.step = step


def test_plugins_by_module_attr_and_by_entry_point(monkeypatch):
    s = open_source(f"{__name__}:Counting", step=3)
    assert isinstance(s, Counting) and s.step == 3 and s.counters == new_counters()
    import importlib.metadata as md

    ep = md.EntryPoint("counting", f"{__name__}:Counting", "loadersim.live_sources")
    monkeypatch.setattr(md, "entry_points", lambda group: [ep] if group == ep.group else [])
    assert isinstance(open_source("counting"), Counting)
    with pytest.raises(InputError, match=r"plug-in's name \(counting; entry point group"):
        open_source("other")


# ---------------------------------------------------------------------- replay


def sine_log(n=101, fs=100.0, acc=True):
    t = np.arange(n) / fs
    om = np.column_stack([np.sin(t), np.cos(t), 0 * t])
    a = np.column_stack([0 * t, 0 * t, 9.81 + 0 * t]) if acc else None
    return CabLog(t=t, omega=om, acc=a, source="test")


def test_replay_real_clock_at_speed_2_gives_the_log_times():
    """At speed 2, sample k (t = k / 100 s) is due 5 ms x k after start. Polled late by
    less than MAX_REPLAY_LAG_S (50 ms of the clock, 10 samples here), the replay gives the
    next sample in turn; later than that, the newest due, counting the skipped as lost."""
    from loadersim.live.sources import MAX_REPLAY_LAG_S

    log = sine_log()
    src = ReplaySource(log, speed=2.0)
    assert src.poll(10**9) is None  # not started
    start = 7_000_000_000
    src.start(start)
    step = 5_000_000  # ns of the clock per sample
    # Three polls 2.5 sample steps late each: in turn (samples 0, 1, 2), none lost.
    for k in range(3):
        s = src.poll(start + (k + 2) * step + step // 2)
        assert s.seq == k + 1 and s.t == log.t[k] and s.omega == tuple(log.omega[k])
        assert s.accel == (0.0, 0.0, 9.81)
    assert src.counters["lost"] == 0
    # Then 30 samples late (150 ms > 50 ms): the newest due, 27 skipped.
    now = start + 32 * step + step // 2
    s = src.poll(now)
    assert s.seq == 33 and s.arrival_ns == now and src.counters["lost"] == 29
    assert src.poll(now) is None  # nothing new at the same instant
    assert MAX_REPLAY_LAG_S * 2.0 < 30 * 0.01  # (the lag is in clock time, x speed in log time)
    s = src.poll(start + 100 * step + 1)
    assert s.seq == 101 and src.finished


def test_replay_simulated_clock_gives_every_sample_once():
    log = sine_log(acc=False)  # gyro-only: zero accelerations
    src = ReplaySource(log, clock="simulated")
    src.start(0)
    got = [src.poll(0) for _ in range(log.n)]
    assert [s.seq for s in got] == list(range(1, log.n + 1))
    assert [s.t for s in got] == log.t.tolist()
    assert all(s.accel == (0.0, 0.0, 0.0) for s in got)
    assert src.finished and src.poll(0) is None
    assert src.counters["received"] == src.counters["accepted"] == log.n


def test_replay_refuses_bad_speed_and_clock():
    for speed in (0, -1, float("nan"), float("inf")):
        with pytest.raises(InputError, match="speed"):
            ReplaySource(sine_log(), speed)
    with pytest.raises(InputError, match="clock"):
        ReplaySource(sine_log(), clock="wall")


# ------------------------------------------------------------------- InputHold


def samples(rng, n=20):
    """A 100 Hz stream with seeded jitter in arrival (up to 2 ms late)."""
    a, b = rng.normal(size=3), rng.normal(size=3)
    t = np.arange(n) * 0.01
    arrival = (t * 1e9).astype(np.int64) + rng.integers(0, 2_000_000, n)
    om = a + np.outer(t, b)  # linear in time
    return (
        a,
        b,
        t,
        arrival,
        [
            P.InputSample(k + 1, float(t[k]), tuple(om[k]), (0, 0, 0), 0, int(arrival[k]))
            for k in range(n)
        ],
    )


def test_hold_is_the_newest_sample(rng):
    _, _, _, arrival, ss = samples(rng)
    h = InputHold("hold")
    assert h.value(0) == (0.0, 0.0, 0.0)  # before any sample
    for k, s in enumerate(ss):
        h.push(s)
        for now in rng.integers(arrival[k], arrival[k] + 20_000_000, 5).tolist():
            assert h.value(now) == s.omega


def test_linear_is_exact_on_a_linear_signal_delayed_one_step(rng):
    """omega(t) = a + b t sampled at 100 Hz: between a sample's arrival and one step
    later the value is omega(t_k - 0.01 + elapsed) (delayed by one step, causal); the
    first sample is held, and after one step the newest is held."""
    a, b, t, arrival, ss = samples(rng)
    h = InputHold("linear")
    h.push(ss[0])
    assert h.value(int(arrival[0]) + 5_000_000) == ss[0].omega
    for k in range(1, len(ss)):
        h.push(ss[k])
        for el in rng.uniform(0, 0.01, 10).tolist():
            now = int(arrival[k]) + round(el * 1e9)
            want = a + b * (t[k - 1] + (now - arrival[k]) * 1e-9)
            # Rounding of a few operations on values of order 1: 1e-12 is ~5000 ulp.
            np.testing.assert_allclose(h.value(now), want, rtol=0, atol=1e-12)
        assert h.value(int(arrival[k]) + 15_000_000) == ss[k].omega  # late: held
        assert h.value(int(arrival[k]) - 1_000) == ss[k - 1].omega  # never extrapolates
    h.reset()
    assert h.value(0) == (0.0, 0.0, 0.0)


def test_linear_at_speed_2_takes_half_the_time():
    h = InputHold("linear", speed=2.0)
    h.push(P.InputSample(1, 0.0, (0.0, 0.0, 0.0), (0, 0, 0), 0, 0))
    h.push(P.InputSample(2, 0.01, (1.0, 2.0, 4.0), (0, 0, 0), 0, 5_000_000))
    # 2.5 ms after arrival = 5 ms of the samples' time = half the step (exact in binary).
    assert h.value(7_500_000) == (0.5, 1.0, 2.0)
    assert h.value(10_000_000) == (1.0, 2.0, 4.0)
    with pytest.raises(InputError):
        InputHold("cubic")


@pytest.mark.network
def test_a_stop_or_estop_is_never_dropped_by_a_newer_datagram_in_the_same_poll(tx):
    """Three datagrams waiting at one poll, the first with ESTOP (or STOP): the poll gives
    the newest, with the flag. A RESET before an ESTOP in one poll is dropped (the e-stop
    wins); after it, kept (the loop takes the e-stop first, then the reset)."""
    from loadersim.live.sources import UdpSource, carried_flags

    for flag in (P.FLAG_ESTOP, P.FLAG_STOP):
        src = UdpSource("127.0.0.1", 0)
        src.open()
        try:
            for seq, f in ((1, flag), (2, 0), (3, 0)):
                tx.sendto(P.encode_input(seq, seq * 0.01, (0.0, 0.0, 0.0), flags=f), src.address)
            end = time.monotonic() + DEADLINE_S
            time.sleep(0.05)  # all three in the socket before the one poll
            sample = src.poll(0)
            while sample is None and time.monotonic() < end:
                src.wait(0.05)
                sample = src.poll(0)
            assert sample.seq == 3 and sample.flags & flag, (sample, src.counters)
        finally:
            src.close()
    assert carried_flags(P.FLAG_RESET, P.FLAG_ESTOP) == P.FLAG_ESTOP
    assert carried_flags(P.FLAG_ESTOP, P.FLAG_RESET) == P.FLAG_ESTOP | P.FLAG_RESET
    assert carried_flags(P.FLAG_STOP, 0) == P.FLAG_STOP
