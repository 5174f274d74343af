"""``loadersim send`` and :func:`loadersim.live.sender.send_log` into a UdpSource.

The expected samples are the log's own rows (seq = row + 1, t, omega, accelerations),
compared exactly: the datagram carries each float64 unchanged, and the CSV log reads
back to the same doubles (its writer's shortest round-trip digits). Every receiving
socket is closed in ``finally``; every wait has a deadline.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from conftest import default_sigint, run_cli, write_sine_log
from loadersim.live import packets as P
from loadersim.live.sender import send_log
from loadersim.live.sources import UdpSource
from loadersim.motion.cablog import read_log

#: A bound on waiting, not a timing: loopback delivers in microseconds, but a busy
#: machine stalls a process for seconds.
DEADLINE_S = 30.0


def receive_all(src, n) -> list:
    """Every datagram (max_per_poll=1: one per poll) until n were counted."""
    out, end = [], time.monotonic() + DEADLINE_S
    while src.counters["received"] < n and time.monotonic() < end:
        src.wait(0.05)
        s = src.poll(time.monotonic_ns())
        if s is not None:
            out.append(s)
    return out


def check_rows(got, log, flags=0):
    assert [s.seq for s in got] == list(range(1, log.n + 1))
    assert [s.t for s in got] == log.t.tolist()
    assert [list(s.omega) for s in got] == log.omega.tolist()
    assert [list(s.accel) for s in got] == log.acc.tolist()
    assert all(s.flags == flags for s in got)


@pytest.fixture
def log_path(tmp_path):
    return write_sine_log(tmp_path / "ride.csv", 100)  # 0.5 s at 200 Hz


@pytest.mark.network
def test_send_log_in_a_thread_delivers_every_sample(src, log_path):
    log = read_log(log_path)
    result = {}
    th = threading.Thread(
        target=lambda: result.update(send_log(log, *src.address, speed=2.0)), daemon=True
    )
    th.start()
    got = receive_all(src, log.n)
    th.join(DEADLINE_S)
    check_rows(got, log)
    assert result["sent"] == log.n
    # 99 steps of 5 ms at speed 2: the last send is 0.2475 s after the first, give or
    # take the lateness of the first and last (the worst of which is reported).
    assert abs(result["duration_s"] - 0.2475) <= result["max_late_s"] + 1e-3
    assert src.counters["lost"] == src.counters["stale"] == 0


@pytest.mark.network
def test_send_log_json_with_key_and_stop_flag(log_path):
    log = read_log(log_path)
    src = UdpSource(key=b"k", max_per_poll=1, timestamps="poll")
    src.open()
    try:
        r = send_log(log, *src.address, speed=20.0, key=b"k", json=True, stop_flag_at_end=True)
        got = receive_all(src, log.n + 1)
        assert r["sent"] == log.n + 1 == len(got)
        check_rows(got[:-1], log)
        stop = got[-1]
        assert (stop.seq, stop.flags, stop.omega) == (log.n + 1, P.FLAG_STOP, (0.0, 0.0, 0.0))
        assert stop.t == log.t[-1] + log.dt
    finally:
        src.close()


@pytest.mark.network
def test_the_command_sends_the_log(src, log_path, capsys):
    host, port = src.address
    code, out, err = run_cli(capsys, "send", log_path, "--to", f"udp:{host}:{port}", "--speed", 10)
    assert (code, err) == (0, "")
    got = receive_all(src, 100)  # the socket held them while the command ran
    check_rows(got, read_log(log_path))
    assert out.startswith(f"sent 100 datagrams to udp:{host}:{port} in ")
    assert "(speed 10); " in out and out.count("\n") == 1


@pytest.mark.network
def test_the_command_with_a_key_file(tmp_path, log_path, capsys):
    (tmp_path / "key").write_bytes(b"  s3cret\n")
    src = UdpSource(key=b"s3cret", max_per_poll=1, timestamps="poll")  # stripped
    wrong = UdpSource(key=b"other", timestamps="poll")
    src.open()
    wrong.open()
    try:
        for s in (src, wrong):
            to = "udp:{}:{}".format(*s.address)
            code, _, err = run_cli(capsys, "send", log_path, "--to", to, "--speed", 20,
                                   "--key-file", tmp_path / "key", "--json")  # fmt: skip
            assert (code, err) == (0, "")
        assert len(receive_all(src, 100)) == 100
        receive_all(wrong, 100)
        assert wrong.counters["auth"] == 100 and wrong.counters["accepted"] == 0
    finally:
        src.close()
        wrong.close()


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (["--to", "udp:0.0.0.0:9000"], "--to udp:0.0.0.0:9000: sends beyond this machine; "),
        (["--to", "tcp:127.0.0.1:9"], "--to tcp:127.0.0.1:9: give udp:HOST:PORT"),
        (["--to", "udp:127.0.0.1:0"], "--to udp:127.0.0.1:0: the port '0' is not a whole"),
        (["--to", "udp:127.0.0.1:x"], "--to udp:127.0.0.1:x: the port 'x' is not a whole"),
        (["--to", "udp:127.0.0.1:9", "--speed", "0"], "--speed 0: give a finite number > 0"),
        (["--to", "udp:127.0.0.1:9", "--speed", "-2"], "--speed -2: give a finite number > 0"),
        (["--to", "udp:127.0.0.1:9", "--speed", "nan"], "--speed nan: give a finite number"),
        (["--to", "udp:127.0.0.1:9", "--key-file", "KEY"], "--key-file KEY: the file is empty"),
        (["--to", "udp:127.0.0.1:9", "--key-file", "nokey"], "--key-file nokey: cannot read"),
    ],
)
def test_bad_options_are_one_line(tmp_path, log_path, capsys, monkeypatch, args, line):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "KEY").write_bytes(b" \n")
    code, out, err = run_cli(capsys, "send", log_path, *args)
    assert (code, out) == (2, "")
    assert err.startswith(f"loadersim: error: {line}") and err.count("\n") == 1


def test_a_missing_log_is_one_line(tmp_path, capsys):
    code, out, err = run_cli(capsys, "send", tmp_path / "no.csv", "--to", "udp:127.0.0.1:9")
    assert (code, out) == (2, "")
    assert err == f"loadersim: error: {tmp_path / 'no.csv'}: no such file\n"


@pytest.mark.network
def test_remote_needs_allow_remote():
    """--allow-remote lets a non-loopback address through the check (nothing sent:
    the address is TEST-NET-1, RFC 5737, and the log is missing)."""
    from loadersim.cli import main

    assert main(["send", "missing.csv", "--to", "udp:192.0.2.1:9000", "--allow-remote"]) == 2


@pytest.mark.network
@pytest.mark.realtime
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_ctrl_c_stops_sending_with_status_130(tmp_path, src):
    """A 20 s log: after the first datagram arrives, SIGINT; the command stops at
    once with the CLI's line and status 130."""
    log = write_sine_log(tmp_path / "long.csv", 4000)
    to = "udp:{}:{}".format(*src.address)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "loadersim", "send", str(log), "--to", to]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         preexec_fn=default_sigint)  # fmt: skip
    try:
        end = time.monotonic() + 30  # the subprocess imports NumPy and reads the log
        while src.counters["received"] == 0 and time.monotonic() < end and p.poll() is None:
            src.wait(0.05)
            src.poll(0)
        assert src.counters["received"] > 0
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=DEADLINE_S)
        assert p.returncode == 130 and err.strip().endswith("loadersim: interrupted")
        assert out == ""  # no summary line: the run did not finish
    finally:
        p.kill()
        p.wait(DEADLINE_S)
    np.testing.assert_array_less(src.counters["received"], 4000)
