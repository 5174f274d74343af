"""Sources of cab motion for the live loop: UDP datagrams, a replayed log, plug-ins.

Every source has the methods of :class:`Source` (subclass it, or duck-type them):
``open``, ``start``, ``poll`` (the newest accepted sample since the last poll, never
blocking), ``wait``, ``finished``, ``counters`` and ``close``. :func:`open_source`
makes one from the ``--source`` text. :class:`~loadersim.live.hold.InputHold`
(re-exported here) turns a slower source's samples into a demand every cycle.
See docs/live.md, "Sources".
"""

from __future__ import annotations

import importlib
import select
import socket
import struct
import sys
import time

import numpy as np

from ..errors import InputError
from .addresses import check_loopback, parse_udp
from .hold import InputHold
from .packets import (
    FLAG_ESTOP,
    FLAG_RESET,
    MAX_JSON,
    REASONS,
    TAG_SIZE,
    InputSample,
    decode_input,
    newer,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "InputHold",
    "ReplaySource",
    "Source",
    "UdpSource",
    "check_loopback",
    "new_counters",
    "open_source",
    "parse_udp",
]

#: The entry-point group in which installed packages name their sources.
ENTRY_POINT_GROUP = "loadersim.live_sources"

_U32 = 0xFFFFFFFF
#: Receive buffer: larger than any datagram accepted (JSON + tag), so that a longer one
#: is seen to be longer (it arrives cut to this size and is refused as "oversize").
_BUFFER = 2 * (MAX_JSON + TAG_SIZE)
#: Linux's SO_TIMESTAMPNS (= SCM_TIMESTAMPNS; Python does not name it): the kernel's
#: arrival time of each datagram (CLOCK_REALTIME, struct timespec: two C longs).
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35 if sys.platform == "linux" else None)
_TIMESPEC = struct.Struct("@ll")
_ANC_SIZE = socket.CMSG_SPACE(_TIMESPEC.size) if hasattr(socket, "CMSG_SPACE") else 0


def carried_flags(before: int, flags: int) -> int:
    """The flags a poll gives when a datagram with ``flags`` follows accepted ones whose
    flags were ``before``: every STOP and ESTOP is kept (a newer datagram in the same poll
    must not drop them); a RESET is dropped by a later ESTOP (the e-stop wins), and a
    RESET after an ESTOP stays (the loop takes the e-stop first, then the reset)."""
    if flags & FLAG_ESTOP:
        before &= ~FLAG_RESET
    return before | flags


def new_counters() -> dict[str, int]:
    """The counters of a source: "received", "accepted", "lost" (seq gaps), each reason.

    ``received == accepted + sum(counters[r] for r in REASONS)`` at any time.
    """
    return dict.fromkeys(("received", "accepted", "lost", *REASONS), 0)


class Source:
    """Base class of the sources of cab motion; a plug-in subclasses it (or duck-types
    these methods and the ``counters`` dict).

    Attributes
    ----------
    name : str
        What the source is, for messages and the recording.
    counters : dict of str to int
        "received", "accepted", "lost" (missing seq numbers) and one per reason of
        :data:`loadersim.live.packets.REASONS` (:func:`new_counters`).
    """

    name: str = "source"

    def __init__(self) -> None:
        self.counters = new_counters()

    def open(self) -> None:
        """Bind sockets, open files (before the loop starts)."""

    def start(self, now_ns: int) -> None:
        """The supervisor entered RUNNING: begin the stream (default: nothing)."""

    def poll(self, now_ns: int) -> InputSample | None:
        """The newest accepted sample since the last poll, or None; never blocks."""
        return None

    def wait(self, timeout_s: float) -> bool:
        """Block until input may be ready, at most ``timeout_s`` [s] (the simulated
        clock's loop waits here); default: sleep ``min(timeout_s, 1 ms)``, True."""
        time.sleep(max(0.0, min(timeout_s, 1e-3)))
        return True

    @property
    def finished(self) -> bool:
        """Whether the source has given its last sample (a replay); default False."""
        return False

    def close(self) -> None:
        """Release sockets and files (the loop calls it in ``finally``)."""

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class UdpSource(Source):
    """Input datagrams (:mod:`loadersim.live.packets`) from a UDP socket.

    Non-blocking; :meth:`poll` drains up to ``max_per_poll`` datagrams, counts each,
    and returns the newest accepted one, with the STOP and ESTOP flags of every datagram
    accepted in that poll (:func:`carried_flags`). Accepted: decoded without a reason and with a
    seq newer (:func:`~loadersim.live.packets.newer`) than the last accepted one; an
    older or repeated seq is "stale", and the seq numbers skipped are counted in
    "lost" (lost in transit, or arriving later as "stale"). After ``resync_s`` without
    an accepted datagram any seq starts a new stream (a restarted sender).

    Parameters
    ----------
    host : str
        Address to listen on; loopback only unless ``allow_remote``.
    port : int
        UDP port; 0 picks a free one (:attr:`address` after :meth:`open`).
    key : bytes, optional
        Shared key: datagrams without the right HMAC are refused ("auth").
    max_per_poll : int
        Datagrams read per :meth:`poll` at most (a flood cannot stall the loop).
    allow_remote : bool
        Allow a non-loopback ``host``.
    resync_s : float
        Time [s] without an accepted datagram after which any seq is accepted.
    timestamps : {"kernel", "poll"}
        ``arrival_ns`` from the kernel's arrival time of each datagram (Linux; the
        time it waited in the socket is subtracted from the poll's ``now_ns``), or the
        poll's ``now_ns``. "kernel" falls back to "poll" where unavailable.
    where : str, optional
        The option as typed, for messages (default ``udp:HOST:PORT``).
    fifo : bool
        Give every accepted datagram in turn, the oldest first (the simulated clock's
        loop: one cycle per datagram), instead of the newest of each poll.
    """

    name = "udp"
    #: The loop may run a cycle as soon as :meth:`wait` says a datagram came.
    event_driven = True
    #: ``decode(data, arrival_ns, key)``: a datagram's sample or its reason (a subclass
    #: receives other datagrams: :class:`loadersim.live.controls.ControlReceiver`).
    decode = staticmethod(decode_input)

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        key: bytes | None = None,
        max_per_poll: int = 256,
        allow_remote: bool = False,
        *,
        resync_s: float = 0.5,
        timestamps: str = "kernel",
        where: str | None = None,
        fifo: bool = False,
    ) -> None:
        super().__init__()
        self.fifo = bool(fifo)
        self.where = where or f"udp:{host}:{port}"
        check_loopback(host, self.where, allow_remote)
        if timestamps not in ("kernel", "poll"):
            raise InputError(f"timestamps={timestamps!r}: give 'kernel' or 'poll'")
        self.host, self.port, self.key = host, int(port), key
        self.max_per_poll = int(max_per_poll)
        self.resync_ns = int(resync_s * 1e9)
        self.timestamps = timestamps
        self._sock: socket.socket | None = None
        self._buf = bytearray(_BUFFER)
        self._view = memoryview(self._buf)
        self._last_seq: int | None = None
        self._last_ns = 0
        self._kernel = False

    def open(self) -> None:
        """Bind the socket (non-blocking, 4 MiB receive buffer as far as allowed); once."""
        if self._sock is not None:
            return
        family = socket.AF_INET6 if ":" in self.host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            sock.setblocking(False)
            try:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
            except OSError:
                pass  # best effort: the system's maximum applies
            if self.timestamps == "kernel" and _SO_TIMESTAMPNS is not None and _ANC_SIZE:
                try:
                    sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                    self._kernel = True
                except OSError:
                    self._kernel = False
            sock.bind((self.host, self.port))
        except OSError as exc:
            sock.close()
            raise InputError(f"{self.where}: cannot listen ({exc.strerror or exc})") from None
        self._sock = sock

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) the socket listens on (after :meth:`open`)."""
        if self._sock is None:
            return self.host, self.port
        return self._sock.getsockname()[:2]

    def _receive(self, sock, now_ns: int, wall_ns: int) -> tuple[int, int]:
        """One datagram into the buffer: (its size, its arrival_ns); raises when none."""
        if not self._kernel:
            return sock.recv_into(self._buf), now_ns
        n, anc, _, _ = sock.recvmsg_into((self._buf,), _ANC_SIZE)
        for level, kind, data in anc:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS:
                sec, nsec = _TIMESPEC.unpack_from(data)
                return n, now_ns - max(0, wall_ns - (sec * 1_000_000_000 + nsec))
        return n, now_ns

    def poll(self, now_ns: int) -> InputSample | None:
        """The newest accepted sample among up to ``max_per_poll`` datagrams, or None."""
        sock = self._sock
        if sock is None:
            return None
        c, key, view = self.counters, self.key, self._view
        wall_ns = time.time_ns() if self._kernel else 0
        newest, flags = None, 0
        for _ in range(self.max_per_poll):
            try:
                n, arrival = self._receive(sock, now_ns, wall_ns)
            except OSError:  # nothing more (BlockingIOError) or a transient error
                break
            c["received"] += 1
            r = self.decode(view[:n], arrival, key)
            if r.__class__ is str:
                c[r] += 1
                continue
            last = self._last_seq
            if last is not None and arrival - self._last_ns < self.resync_ns:
                if not newer(r.seq, last):
                    c["stale"] += 1
                    continue
                c["lost"] += ((r.seq - last) & _U32) - 1
            self._last_seq, self._last_ns = r.seq, arrival
            c["accepted"] += 1
            newest, flags = r, carried_flags(flags, r.flags)
            if self.fifo:
                break
        if newest is not None and newest.flags != flags:
            newest = newest._replace(flags=flags)  # a stop or e-stop is never dropped
        return newest

    def wait(self, timeout_s: float) -> bool:
        """Block until a datagram is waiting or ``timeout_s`` [s] passed; True if one is."""
        if self._sock is None:
            return super().wait(timeout_s)
        ready, _, _ = select.select([self._sock], [], [], max(0.0, timeout_s))
        return bool(ready)

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


#: How far [s of the clock] a real-clock replay may fall behind before it skips to the
#: newest sample: a loop that runs a few cycles late and catches up gets every sample in
#: turn (the offline causal plan's), one stalled longer skips what it missed.
MAX_REPLAY_LAG_S = 0.05


class ReplaySource(Source):
    """A log's samples as input: on the real clock at ``speed``, or one per poll.

    Parameters
    ----------
    log : CabLog
        The log (:func:`loadersim.motion.cablog.read_log`); its accelerations if it
        has them, else zeros.
    speed : float
        Log seconds per second of the clock ("real" clock only), > 0.
    clock : {"real", "simulated"}
        "real": ``poll(now)`` gives the next sample in turn once it is due (``t - t[0]
        <= (now - start_ns) * speed``), or, when that one is more than
        :data:`MAX_REPLAY_LAG_S` late, the newest due (the samples skipped count in
        "lost"); "simulated": each poll gives the next sample. Before :meth:`start`
        nothing is given.

    Notes
    -----
    ``seq`` is the sample's index + 1, ``arrival_ns`` the poll's ``now_ns``;
    :attr:`finished` after the last sample.
    """

    name = "replay"

    def __init__(self, log, speed: float = 1.0, *, clock: str = "real") -> None:
        super().__init__()
        if not (isinstance(speed, int | float) and 0 < speed < float("inf")):
            raise InputError(f"speed={speed!r}: give a finite number > 0")
        if clock not in ("real", "simulated"):
            raise InputError(f"clock={clock!r}: give 'real' or 'simulated'")
        self.log, self.speed, self.clock = log, float(speed), clock
        self._rel = np.asarray(log.t, float) - float(log.t[0])
        self._acc = log.acc if log.acc is not None else np.zeros_like(log.omega)
        self._start_ns: int | None = None
        self._next = 0  # index of the next sample to give

    def start(self, now_ns: int) -> None:
        """Start the replay's clock at ``now_ns`` (from the first sample)."""
        self._start_ns, self._next = now_ns, 0

    def _sample(self, i: int, now_ns: int) -> InputSample:
        log = self.log
        omega = tuple(log.omega[i].tolist())
        return InputSample(i + 1, float(log.t[i]), omega, tuple(self._acc[i].tolist()), 0, now_ns)

    def poll(self, now_ns: int) -> InputSample | None:
        if self._start_ns is None or self._next >= self._rel.size:
            return None
        if self.clock == "simulated":
            i = self._next
        else:
            elapsed = (now_ns - self._start_ns) * 1e-9 * self.speed
            i = int(np.searchsorted(self._rel, elapsed, side="right")) - 1
            if i < self._next:
                return None
            if elapsed - self._rel[self._next] <= MAX_REPLAY_LAG_S * self.speed:
                i = self._next  # behind by a few cycles: every sample in turn, none skipped
            self.counters["lost"] += i - self._next
        self._next = i + 1
        self.counters["received"] += 1
        self.counters["accepted"] += 1
        return self._sample(i, now_ns)

    @property
    def finished(self) -> bool:
        return self._next >= self._rel.size


def _plugin(spec: str, where: str):
    """The factory a plug-in spec names: an entry point of the group, or module:attr."""
    from importlib.metadata import entry_points

    found = [ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name == spec]
    if found:
        return found[0].load()
    mod, sep, attr = spec.partition(":")
    names = sorted(ep.name for ep in entry_points(group=ENTRY_POINT_GROUP))
    if not sep or not mod or not attr:
        raise InputError(
            f"{where}: unknown source; give udp:ADDR:PORT, replay:LOG, module:attr (a class "
            f"or factory) or an installed plug-in's name ({', '.join(names) or 'none installed'}"
            f"; entry point group {ENTRY_POINT_GROUP})"
        )
    try:
        factory = importlib.import_module(mod)
        for part in attr.split("."):
            factory = getattr(factory, part)
    except ImportError as exc:
        raise InputError(f"{where}: cannot import module {mod!r} ({exc})") from None
    except AttributeError:
        raise InputError(f"{where}: module {mod!r} has no {attr!r}") from None
    return factory


def open_source(
    spec: str,
    *,
    key: bytes | None = None,
    speed: float = 1.0,
    clock: str = "real",
    read_options: dict | None = None,
    allow_remote: bool = False,
    option: str = "--source",
    **options,
) -> Source:
    """The source that ``spec`` names (not opened yet: call ``open()``).

    Parameters
    ----------
    spec : str
        ``udp:ADDR:PORT`` (:class:`UdpSource`), ``replay:PATH`` (:class:`ReplaySource`
        of :func:`~loadersim.motion.cablog.read_log` of PATH), the name of an entry
        point of the group :data:`ENTRY_POINT_GROUP`, or ``module:attr``; the last two
        name a class or factory called with ``**options``.
    key : bytes, optional
        Shared key of a UDP source.
    speed : float
        Replay speed (log seconds per second).
    clock : {"real", "simulated"}
        A replay's clock; a UDP source on the simulated clock gives every datagram in
        turn (``fifo``).
    read_options : dict, optional
        Keywords of ``read_log`` for a replay (the command's log-reading options).
    allow_remote : bool
        Let a UDP source listen beyond the loopback address.
    option : str
        The option the spec came from, for messages (``--source udp:...: ...``).
    **options
        Keywords of a plug-in's factory.

    Raises
    ------
    InputError
        An unknown spec, a bad port or host, a plug-in that cannot be found or
        is not a source (one line naming the spec as typed).
    """
    where = f"{option} {spec}"
    if spec.startswith("udp:"):
        host, port = parse_udp(spec, where)
        fifo = clock == "simulated"
        return UdpSource(host, port, key, allow_remote=allow_remote, where=where, fifo=fifo)
    if spec.startswith("replay:"):
        from ..motion.cablog import read_log

        path = spec[len("replay:") :]
        if not path:
            raise InputError(f"{where}: give replay:LOG, the path of a log")
        return ReplaySource(read_log(path, **(read_options or {})), speed, clock=clock)
    try:
        source = _plugin(spec, where)(**options)
    except TypeError as exc:  # options it does not take
        raise InputError(f"{where}: the plug-in refused {', '.join(options)} ({exc})") from None
    if not callable(getattr(source, "poll", None)):
        raise InputError(f"{where}: the plug-in gave {type(source).__name__}, not a source")
    return source
