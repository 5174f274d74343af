"""The operator's controls over UDP: the control datagram, its receiver and sender.

For a cab's real pedals and joystick (docs/live.md, "Control datagram"). Binary,
little-endian, version 1, 56 bytes (``"<4sHHIId4d"``): magic ``b"LSCT"``, uint16
version, uint16 flags (bit 0 :data:`CONTROL_ESTOP`: the sender's e-stop button), uint32
seq, uint32 session (the sender's, 0 for none), float64 t [s], accelerator (0..1),
brake (0..1), steering (-1 full right .. 1 full left) and direction (-1, 0, 1, as a
float64 so that the JSON form maps 1:1); with a shared key followed by the 32 bytes of
HMAC-SHA256(key, bytes 0..55). The JSON form is UTF-8 text starting with ``{`` (at most
:data:`~loadersim.live.packets.MAX_JSON` bytes), with a key followed by the HMAC of the
text::

    {"version": 1, "seq": 7, "t": 0.07, "accelerator": 0.4, "brake": 0.0,
     "steering": -0.2, "direction": 1}

A refused datagram gets one of :data:`~loadersim.live.packets.REASONS`, decided in the
order of the input datagram's (size, magic, version, auth, malformed, flags,
nonfinite, range; stale by the receiver). :class:`ControlReceiver` is the input
datagrams' UDP source (:class:`~loadersim.live.sources.UdpSource`: loopback, bounded
drain, ordering, counters) with this decoder; :func:`send_controls` streams sampled
controls on the pacing loop of :func:`loadersim.live.sender.send_paced`.
"""

from __future__ import annotations

import json
import math
import struct
from typing import NamedTuple

from ..errors import InputError
from .addresses import parse_udp
from .framing import VERSION, hmac_tag, json_object, new_session, unpack_checked, whole_u32
from .packets import T_MAX
from .sender import send_paced
from .udp_source import UdpSource

__all__ = [
    "CONTROL_ESTOP",
    "CONTROL_MAGIC",
    "CONTROL_SIZE",
    "ControlInput",
    "ControlReceiver",
    "decode_control",
    "encode_control",
    "encode_control_json",
    "send_controls",
]

CONTROL_MAGIC = b"LSCT"
CONTROL_SIZE = 56
#: Control flag bit 0: the e-stop button of the sender (a cab's mushroom button).
CONTROL_ESTOP = 1

_U32 = 0xFFFFFFFF
_CONTROL = struct.Struct("<4sHHIId4d")
_JSON_REQUIRED = frozenset(("version", "seq", "t", "accelerator", "brake", "steering"))
_JSON_KEYS = _JSON_REQUIRED | {"direction", "flags", "session"}
assert _CONTROL.size == CONTROL_SIZE


class ControlInput(NamedTuple):
    """One accepted control datagram.

    ``seq`` (uint32, +1 per datagram, wrapping at 2^32) and ``t`` (the sender's time
    stamp [s]) as in an input datagram; the pedals ``accelerator`` and ``brake``, 0
    (released) .. 1 (pressed fully); ``steering``, -1 (full right) .. 1 (full left);
    ``direction`` as an int, 1 forward, 0 neutral, -1 reverse; ``flags``,
    :data:`CONTROL_ESTOP` or 0; ``arrival_ns``, when it arrived on the receiver's clock
    [ns]; ``session``, the sender's (uint32 drawn when it started, 0: none).
    """

    seq: int
    t: float
    accelerator: float
    brake: float
    steering: float
    direction: int
    flags: int
    arrival_ns: int
    session: int = 0


def encode_control(
    seq,
    t,
    accelerator,
    brake,
    steering,
    direction=1,
    *,
    flags=0,
    key: bytes | None = None,
    session: int = 0,
) -> bytes:
    """A binary control datagram, version 1 (56 bytes, 88 with a key).

    The values are packed as given (out of range, NaN and inf too, to test
    receivers); ``seq`` is taken modulo 2^32.

    Parameters
    ----------
    seq, t : int, float
        Sequence number and time stamp [s].
    accelerator, brake : float
        Pedals, 0..1.
    steering : float
        -1 (full right) .. 1 (full left).
    direction : float
        1 forward, 0 neutral, -1 reverse.
    flags : int
        :data:`CONTROL_ESTOP` or 0 (uint16).
    key : bytes, optional
        Shared key: HMAC-SHA256(key, the 56 bytes) is appended.
    session : int
        The sender's session (uint32, drawn once per start; 0: none).

    Returns
    -------
    bytes
        The datagram, :data:`CONTROL_SIZE` bytes (+ 32 with a key).
    """
    values = (t, accelerator, brake, steering, direction)
    try:
        data = _CONTROL.pack(CONTROL_MAGIC, VERSION, flags, seq & _U32, session, *values)
    except (struct.error, TypeError) as exc:
        raise InputError(
            f"control datagram: cannot be packed ({exc}); give seq as a whole number, "
            "flags within uint16, and numbers for the values"
        ) from None
    return data if key is None else data + hmac_tag(key, data)


def encode_control_json(
    seq,
    t,
    accelerator,
    brake,
    steering,
    direction=1,
    *,
    flags=0,
    key: bytes | None = None,
    session: int = 0,
) -> bytes:
    """The JSON form of a control datagram (UTF-8; with a key + HMAC-SHA256 of the text).

    Parameters as :func:`encode_control`; ``direction`` is written as a whole number
    when it is one. NaN and inf are written as JSON's extensions ``NaN``, ``Infinity``
    (which the receiver refuses, "nonfinite").
    """
    d = float(direction)
    obj = {
        "version": VERSION,
        "seq": int(seq) & _U32,
        "t": float(t),
        "accelerator": float(accelerator),
        "brake": float(brake),
        "steering": float(steering),
        "direction": int(d) if d.is_integer() else d,
        "flags": int(flags),
    }
    if session:
        obj["session"] = int(session)
    data = json.dumps(obj, separators=(",", ":")).encode()
    return data if key is None else data + hmac_tag(key, data)


def _checked(seq, t, accelerator, brake, steering, direction, flags, arrival_ns, session=0):
    """The input, or "flags", "nonfinite" or "range" (values already numbers)."""
    if flags & ~CONTROL_ESTOP:
        return "flags"
    # NaN fails every comparison: one chain catches NaN, inf and out of range alike.
    if not (
        0.0 <= accelerator <= 1.0
        and 0.0 <= brake <= 1.0
        and -1.0 <= steering <= 1.0
        and direction in (-1.0, 0.0, 1.0)
        and -T_MAX <= t <= T_MAX
    ):
        values = (t, accelerator, brake, steering, direction)
        return "range" if all(math.isfinite(x) for x in values) else "nonfinite"
    return ControlInput(
        seq, t, accelerator, brake, steering, int(direction), flags, arrival_ns, session
    )


def decode_control(data, key: bytes | None = None, arrival_ns: int = 0):
    """A control datagram (binary or JSON), checked: the input, or why it was refused.

    Never raises on any bytes. The checks, in order: size ("truncated", "oversize";
    with a key a datagram without its tag is "auth"), "magic", "version", "auth" (the
    HMAC, compared in constant time), "malformed" (JSON that does not parse or has
    missing, unknown or mistyped fields), "flags" (a bit other than
    :data:`CONTROL_ESTOP`), "nonfinite" (NaN, inf), "range" (pedals outside 0..1,
    steering outside -1..1, a direction other than -1, 0, 1, \\|t\\| beyond
    :data:`~loadersim.live.packets.T_MAX`). "stale" is decided by the receiver.

    Parameters
    ----------
    data : bytes-like
        The datagram (bytes, bytearray or memoryview).
    key : bytes, optional
        Shared key: the datagram must carry HMAC-SHA256(key, payload).
    arrival_ns : int
        When it arrived [ns], stored in the input.

    Returns
    -------
    ControlInput or str
        The input, or one of :data:`~loadersim.live.packets.REASONS`.
    """
    if len(data) and data[0] == 0x7B:  # "{"
        return _decode_json(data, key, arrival_ns)
    fields = unpack_checked(data, _CONTROL, CONTROL_MAGIC, key)
    if fields.__class__ is str:
        return fields
    _, _, flags, seq, session, *values = fields
    return _checked(seq, *values, flags, arrival_ns, session)


def _whole_in(x, high: int) -> bool:
    """Whether ``x`` is a JSON whole number (not a bool) in 0..high."""
    return type(x) is int and 0 <= x <= high


def _decode_json(data, key, arrival_ns: int):
    obj = json_object(data, key)
    if obj.__class__ is str:
        return obj
    if not (isinstance(obj, dict) and _JSON_REQUIRED <= obj.keys() <= _JSON_KEYS):
        return "malformed"
    if type(obj["version"]) is not int:
        return "malformed"
    if obj["version"] != VERSION:
        return "version"
    seq, flags, session = obj["seq"], obj.get("flags", 0), obj.get("session", 0)
    names = ("t", "accelerator", "brake", "steering", "direction")
    values = [obj.get(name, 1) for name in names]  # direction: 1 (forward) when absent
    if not (_whole_in(seq, _U32) and type(flags) is int and whole_u32(session)):
        return "malformed"
    if not all(type(v) in (int, float) for v in values):
        return "malformed"
    if not _whole_in(flags, 0xFFFF):
        return "flags"
    try:
        values = [float(v) for v in values]
    except OverflowError:  # an integer beyond any double
        return "range"
    return _checked(seq, *values, flags, arrival_ns, session)


class ControlReceiver(UdpSource):
    """Control datagrams from a UDP socket, for a vehicle model's live source.

    A :class:`~loadersim.live.sources.UdpSource` with the control datagram's decoder:
    non-blocking, on a loopback address unless ``allow_remote``; :meth:`poll` drains at
    most ``max_per_poll`` datagrams, counts each (``counters``: "received",
    "accepted", "lost", and one per reason of
    :data:`~loadersim.live.packets.REASONS`, "stale" for a seq not newer than the last
    accepted one) and returns the newest accepted :class:`ControlInput`, or None.

    Parameters
    ----------
    host, port, key, allow_remote, where, max_per_poll, resync_s, timestamps
        As :class:`~loadersim.live.sources.UdpSource` (port 0 picks a free port, see
        :attr:`address`; ``key`` the shared key of the HMAC; ``resync_s`` the silence
        [s] after which any seq starts a new stream, a restarted pedal box).
    """

    name = "controls"
    event_driven = False  # a vehicle model's input, not the loop's clock

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        key: bytes | None = None,
        *,
        allow_remote: bool = False,
        where: str | None = None,
        max_per_poll: int = 256,
        resync_s: float = 0.5,
        timestamps: str = "kernel",
    ) -> None:
        super().__init__(
            host, port, key, max_per_poll, allow_remote,
            resync_s=resync_s, timestamps=timestamps, where=where,
        )  # fmt: skip

    @staticmethod
    def decode(data, arrival_ns: int, key: bytes | None):
        """:func:`decode_control` in the order the UDP source calls its decoder."""
        return decode_control(data, key, arrival_ns)


def _target(target) -> tuple[str, int]:
    if isinstance(target, str):
        return parse_udp(target, f"target {target}", port_zero=False)
    host, port = target
    return str(host), int(port)


def send_controls(
    controls, target, *, speed=1.0, key=None, stop_after=None, json=False, stop=None
) -> int:
    """Stream sampled controls as control datagrams, on their own clock.

    Sample i goes at ``(t[i] - t[0]) / speed`` after the start (the pacing loop of
    :func:`loadersim.live.sender.send_paced`), with seq i + 1, its t, the pedals,
    steering and direction; the prescribed speed is not sent (the datagram has no
    field for it: the operator's controls are pedals).

    Parameters
    ----------
    controls : Controls
        :meth:`loadersim.motion.drive_script.DriveScript.resample`'s samples.
    target : str or (str, int)
        ``"udp:HOST:PORT"`` or (host, port); nothing checks the loopback rule here
        (:func:`loadersim.live.addresses.check_loopback`).
    speed : float
        Seconds of the controls per second (> 0).
    key : bytes, optional
        Shared key: each datagram carries its HMAC-SHA256.
    stop_after : float, optional
        Send only the samples with ``t - t[0] <= stop_after`` [s].
    json : bool
        Send the JSON form instead of the binary one.
    stop : threading.Event, optional
        Set by another thread to stop sending early.

    Returns
    -------
    int
        Datagrams sent.
    """
    host, port = _target(target)
    t = controls.t.tolist()
    rows = controls.values[:, :4].tolist()
    if stop_after is not None:
        t = [ti for ti in t if ti - t[0] <= stop_after]
    encode = encode_control_json if json else encode_control
    session = new_session()  # a restarted sender is told from a replay of this one
    result = send_paced(
        t, lambda i: encode(i + 1, t[i], *rows[i], key=key, session=session), host, port,
        speed=speed, stop=stop,
    )  # fmt: skip
    return result["sent"]
