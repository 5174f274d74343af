"""Input datagrams from a UDP socket: :class:`UdpSource` (docs/live.md, "Sources").

Non-blocking, bounded drain per poll, kernel arrival stamps, ordering by serial-number
arithmetic and, with a shared key, no replay: each sender's session is accepted once
per run and its seq must rise across the whole run, silence or not.
"""

from __future__ import annotations

import select
import socket
import struct
import sys
import time

from ..errors import InputError
from .addresses import check_loopback
from .packets import MAX_JSON, TAG_SIZE, InputSample, decode_input, newer
from .source_base import Source, carried_flags

__all__ = ["MAX_SESSIONS", "UdpSource"]

_U32 = 0xFFFFFFFF
#: Receive buffer: larger than any datagram accepted (JSON + tag), so that a longer one
#: is seen to be longer (it arrives cut to this size and is refused as "oversize").
_BUFFER = 2 * (MAX_JSON + TAG_SIZE)
#: Linux's SO_TIMESTAMPNS (= SCM_TIMESTAMPNS; Python does not name it): the kernel's
#: arrival time of each datagram (CLOCK_REALTIME, struct timespec: two C longs).
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35 if sys.platform == "linux" else None)
_TIMESPEC = struct.Struct("@ll")
_ANC_SIZE = socket.CMSG_SPACE(_TIMESPEC.size) if hasattr(socket, "CMSG_SPACE") else 0


#: Senders' sessions one authenticated run takes at most (a restart of the sender is a
#: new session; beyond, a new session is refused as "stale"): far more restarts than a
#: run has, and a bound on what the receiver remembers.
MAX_SESSIONS = 4096


class UdpSource(Source):
    """Input datagrams (:mod:`loadersim.live.packets`) from a UDP socket.

    Non-blocking; :meth:`poll` drains up to ``max_per_poll`` datagrams, counts each,
    and returns the newest accepted one, with the STOP and ESTOP flags of every datagram
    accepted in that poll (:func:`carried_flags`). Accepted: decoded without a reason and with a
    seq newer (:func:`~loadersim.live.packets.newer`) than the last accepted one of its
    session; an older or repeated seq is "stale", and the seq numbers skipped are
    counted in "lost" (lost in transit, or arriving later as "stale"). A datagram of
    another session (a restarted sender) starts a new stream at once.

    Without a key, after ``resync_s`` without an accepted datagram any seq starts a
    new stream too. With a key nothing is accepted twice in a run: a session's seq must
    rise across the whole run, silence or not, and a session once left is closed (its
    datagrams, replayed, are "stale"); at most :data:`MAX_SESSIONS` sessions a run.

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
        Without a key: time [s] without an accepted datagram after which any seq is
        accepted (with a key there is no such time).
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
        self._session: int | None = None  # the current sender's session
        self._closed: set[int] = set()  # sessions left (with a key: never again)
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
            if r.session != self._session:  # another sender's stream, or a replay of one
                if not self._new_session(r.session):
                    c["stale"] += 1
                    continue
            elif last is not None and (key is not None or arrival - self._last_ns < self.resync_ns):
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

    def _new_session(self, session: int) -> bool:
        """Whether a datagram of ``session`` (not the current one) may begin a stream;
        if so the current session is closed (with a key: for the rest of the run)."""
        if self.key is not None:
            if session in self._closed or len(self._closed) >= MAX_SESSIONS:
                return False
            if self._session is not None:
                self._closed.add(self._session)
        self._session = session
        return True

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
