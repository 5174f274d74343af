"""Stream a log as input datagrams in real time (``loadersim send``; tests of the loop).

:func:`send_paced` is the one pacing loop of every sender (logs, operator's controls).
"""

from __future__ import annotations

import socket
import time

from ..errors import InputError
from .framing import new_session
from .packets import FLAG_STOP, encode_input, encode_input_json

__all__ = ["LATE_S", "send_log", "send_paced"]

#: A datagram sent more than this [s] after its time counts as late: a tenth of the
#: 10 ms step of a 100 Hz source, and the 1 ms cycle of the default 1 kHz loop.
LATE_S = 1e-3
#: How long before a datagram's time the sender stops sleeping and spins [s]: more
#: than the usual oversleep of ``time.sleep`` on Linux (50-100 us on an idle machine).
_SPIN_S = 3e-4


def _until(target_ns: int) -> int:
    """Sleep until shortly before ``target_ns`` (perf_counter_ns), then spin; the time."""
    now = time.perf_counter_ns()
    ahead = (target_ns - now) * 1e-9 - _SPIN_S
    if ahead > 0:
        time.sleep(ahead)
    while (now := time.perf_counter_ns()) < target_ns:
        pass
    return now


def send_paced(times, datagram, host: str, port: int, *, speed=1.0, final=None, stop=None):
    """Send ``datagram(i)`` at ``(times[i] - times[0]) / speed`` after the start, for each i.

    The one pacing loop of the senders (:func:`send_log`, and
    :func:`loadersim.live.controls.send_controls`): sleep until shortly before each
    time, then spin on :func:`time.perf_counter_ns`.

    Parameters
    ----------
    times : sequence of float, shape (n,) [s]
        When each datagram is due, on the sender's clock (non-decreasing).
    datagram : callable
        ``datagram(i) -> bytes``: the i-th datagram, made just before it is sent.
    host, port : str, int
        Where to (a UDP address; nothing is checked here, see
        :func:`loadersim.live.addresses.check_loopback`).
    speed : float
        Seconds of ``times`` per second (> 0).
    final : bytes, optional
        One more datagram sent right after the last (unless stopped).
    stop : threading.Event, optional
        Set by another thread to stop sending early.

    Returns
    -------
    dict
        ``sent`` (datagrams), ``duration_s`` (first to last paced send), ``late`` (sent
        more than :data:`LATE_S` after their time), ``max_late_s``.
    """
    if not (isinstance(speed, int | float) and 0 < speed < float("inf")):
        raise InputError(f"speed={speed!r}: give a finite number > 0")
    t0 = times[0] if len(times) else 0.0
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_DGRAM)
    to = (host, port)
    sent = late = 0
    worst = 0
    start = first = last = time.perf_counter_ns()
    try:
        for i, ti in enumerate(times):
            if stop is not None and stop.is_set():
                break
            target = start + round((ti - t0) / speed * 1e9)
            now = _until(target)
            sock.sendto(datagram(i), to)
            last = now
            first = now if sent == 0 else first
            sent += 1
            worst = max(worst, now - target)
            late += now - target > LATE_S * 1e9
        if final is not None and not (stop is not None and stop.is_set()):
            sock.sendto(final, to)
            sent += 1
    except OSError as exc:
        raise InputError(f"udp:{host}:{port}: cannot send ({exc.strerror or exc})") from None
    finally:
        sock.close()
    duration_s = (last - first) * 1e-9
    return {"sent": sent, "duration_s": duration_s, "late": late, "max_late_s": worst * 1e-9}


def send_log(
    log,
    host: str,
    port: int,
    *,
    speed: float = 1.0,
    key: bytes | None = None,
    json: bool = False,
    stop_flag_at_end: bool = False,
    stop=None,
) -> dict:
    """Send every sample of ``log`` as a version-1 input datagram, on the log's clock.

    Sample i goes at ``(t[i] - t[0]) / speed`` after the start (:func:`send_paced`),
    with seq i + 1, the log's t, omega and accelerations (zeros for a gyro-only log),
    and one random session for the whole call (a receiver with a key takes a
    restarted sender at once, and never an old datagram again).

    Parameters
    ----------
    log : CabLog
        The log to send.
    host, port : str, int
        Where to (a UDP address; nothing is checked here, see
        :func:`loadersim.live.sources.check_loopback`).
    speed : float
        Log seconds per second (> 0).
    key : bytes, optional
        Shared key: each datagram carries its HMAC-SHA256.
    json : bool
        Send the JSON form instead of the binary one.
    stop_flag_at_end : bool
        After the last sample send one more datagram (seq n + 1, t one step later,
        zero motion) with :data:`~loadersim.live.packets.FLAG_STOP`.
    stop : threading.Event, optional
        Set by another thread to stop sending early.

    Returns
    -------
    dict
        ``sent`` (datagrams), ``duration_s`` (first to last send), ``late`` (sent
        more than :data:`LATE_S` after their time), ``max_late_s``.
    """
    encode = encode_input_json if json else encode_input
    t = log.t.tolist()
    omega = log.omega.tolist()
    acc = log.acc.tolist() if log.acc is not None else [(0.0, 0.0, 0.0)] * len(t)
    final, session = None, new_session()
    if stop_flag_at_end:
        zero = (0.0, 0.0, 0.0)
        final = encode(len(t) + 1, t[-1] + log.dt, zero, zero, FLAG_STOP, key, session)
    return send_paced(
        t,
        lambda i: encode(i + 1, t[i], omega[i], acc[i], 0, key, session),
        host,
        port,
        speed=speed,
        final=final,
        stop=stop,
    )
