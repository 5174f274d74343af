"""The datagrams of live operation (loadersim.live.packets, docs/live.md).

Every expected value here is either packed by the test itself (the fields it reads
back), stated by the format (sizes, offsets, the reasons), or RFC 1982's definition of
serial-number order. Round trips are exact: float64 fields carry the double unchanged
and JSON writes floats by ``repr``, the shortest text that reads back to the same bits.
"""

from __future__ import annotations

import itertools
import json
import math
import re
import struct
from pathlib import Path

import numpy as np
import pytest

from loadersim.errors import InputError
from loadersim.live import packets as P

ROOT = Path(__file__).resolve().parents[2]
KEY = b"shared secret"
OMEGA = (0.125, -0.25, 0.0625)
ACCEL = (0.5, -1.0, 9.81)


def good(key=None, **kw) -> bytes:
    args = {"seq": 7, "t": 0.007, "omega": OMEGA, "accel": ACCEL, "flags": 0} | kw
    return P.encode_input(**args, key=key)


def raw(*, magic=b"LSIM", version=1, flags=0, seq=7, reserved=0, t=0.007, v=OMEGA + ACCEL):
    """An input datagram packed field by field, any field broken at will."""
    return struct.pack("<4sHHIId6d", magic, version, flags, seq, reserved, t, *v)


def with_tag(data: bytes, key=KEY) -> bytes:
    import hmac

    return data + hmac.digest(key, data, "sha256")


# ----------------------------------------------------------- the documented layout


def _table(section: str) -> list[tuple[int, int, str, str]]:
    """(offset, size, type, field) rows of the first table under ``## section``."""
    text = (ROOT / "docs" / "live.md").read_text().split(f"## {section}\n", 1)[1]
    text = text.split("\n## ", 1)[0]
    rows = re.findall(r"^\| (\d+) \| (\d+) \| ([\w ]+) \| (.*) \|$", text, flags=re.M)
    return [(int(o), int(s), ty, f) for o, s, ty, f in rows]


_CODE = {"bytes": "s", "uint16": "H", "uint32": "I", "float64": "d"}


def _read_at(data: bytes, rows) -> list:
    """Each documented field read at its documented offset with its documented type."""
    out = []
    for off, size, ty, _ in rows:
        fmt = f"<{size}s" if ty == "bytes" else f"<{_CODE[ty]}"
        assert struct.calcsize(fmt) == size, (off, ty)
        (x,) = struct.unpack_from(fmt, data, off)
        out.append(x)
    return out


def test_input_offsets_are_those_of_the_docs_table():
    rows = _table("Input datagrams")
    assert [r[0] for r in rows] == [0, 4, 6, 8, 12, 16, 24, 32, 40, 48, 56, 64, 72]
    # The table covers every byte once, up to the tag (72 = INPUT_SIZE, 32 = TAG_SIZE).
    assert all(a[0] + a[1] == b[0] for a, b in itertools.pairwise(rows))
    assert rows[-1][:2] == (P.INPUT_SIZE, P.TAG_SIZE)
    data = P.encode_input(0xDEADBEEF, 12.5, (1.5, -2.5, 3.5), (4.5, -5.5, 6.5), 5, key=KEY)
    import hmac

    tag = hmac.digest(KEY, data[:72], "sha256")
    want = [b"LSIM", 1, 5, 0xDEADBEEF, 0, 12.5, 1.5, -2.5, 3.5, 4.5, -5.5, 6.5, tag]
    assert _read_at(data, rows) == want


def test_setpoint_offsets_are_those_of_the_docs_table():
    rows = _table("Setpoint datagrams")
    assert rows[-1][:2] == (P.SETPOINT_SIZE, P.TAG_SIZE)
    assert all(a[0] + a[1] == b[0] for a, b in itertools.pairwise(rows))
    data = P.encode_setpoint(
        123456, 654321, 3, P.SP_LIMITED | P.SP_INTERPOLATED, 1.25,
        (0.45, 0.55), (0.01, -0.02), (0.3, -0.4), (1200.0, -2300.0), key=KEY,
    )  # fmt: skip
    fields = _read_at(data, rows)
    assert fields[:-1] == [
        b"LSSP", 1, 3, 123456, 654321, 17, 0, 1.25,
        0.45, 0.55, 0.01, -0.02, 0.3, -0.4, 1200.0, -2300.0,
    ]  # fmt: skip
    assert len(data) == P.SETPOINT_SIZE + P.TAG_SIZE


def test_the_documented_reasons_are_the_reasons():
    text = (ROOT / "docs" / "live.md").read_text().split("## Input datagrams", 1)[1]
    documented = re.findall(r"^\| `(\w+)` \|", text.split("## Authentication")[0], flags=re.M)
    assert tuple(documented) == P.REASONS


# ------------------------------------------------------------ one test per reason


def test_a_valid_datagram_decodes_to_its_fields():
    s = P.decode_input(good(), 42)
    assert s == P.InputSample(7, 0.007, OMEGA, ACCEL, 0, 42)
    assert P.decode_input(good(KEY), 42, KEY) == s
    assert P.decode_input(memoryview(bytearray(good())), 42) == s  # what recv_into gives


@pytest.mark.parametrize("key", [None, KEY])
def test_truncated_and_oversize_by_one_byte(key):
    d = good(key)
    assert P.decode_input(d[:-1], 0, key) == "truncated"
    assert P.decode_input(d + b"\0", 0, key) == "oversize"
    assert P.decode_input(b"", 0, key) == "truncated"
    assert P.decode_input(d[:10], 0, key) == "truncated"


def test_a_tagged_datagram_to_a_receiver_without_key_is_oversize():
    assert P.decode_input(good(KEY), 0) == "oversize"


@pytest.mark.parametrize("magic", [b"LSIN", b"lsim", b"LSSP", b"\0\0\0\0"])
def test_magic(magic):
    assert P.decode_input(raw(magic=magic), 0) == "magic"


@pytest.mark.parametrize("version", [0, 2, 0xFFFF])
def test_version(version):
    assert P.decode_input(raw(version=version), 0) == "version"


def test_auth_wrong_key_no_tag_bad_tag_changed_payload():
    d = good(KEY)
    assert P.decode_input(d, 0, b"another key") == "auth"
    assert P.decode_input(good(), 0, KEY) == "auth"  # no tag
    flipped = d[:-1] + bytes([d[-1] ^ 1])
    assert P.decode_input(flipped, 0, KEY) == "auth"
    changed = bytearray(d)
    changed[30] ^= 0x10  # a bit of omega_x, after signing
    assert P.decode_input(bytes(changed), 0, KEY) == "auth"


def test_the_session_field_is_read_both_forms_and_round_trips():
    # Bytes 12..15 (the field was "reserved, 0" before sessions): the sender's session.
    assert P.decode_input(raw(reserved=0xDEADBEEF), 0).session == 0xDEADBEEF
    for encode in (P.encode_input, P.encode_input_json):
        for key in (None, KEY):
            data = encode(7, 0.5, OMEGA, ACCEL, 0, key, session=2**32 - 1)
            assert P.decode_input(data, 0, key).session == 2**32 - 1
    assert P.decode_input(P.encode_input(7, 0.5, OMEGA), 0).session == 0  # none given
    assert b"session" not in P.encode_input_json(7, 0.5, OMEGA)  # 0 is left out
    for bad in ("-1", "4294967296", "1.5", "true", '"7"'):
        text = b'{"version":1,"seq":1,"t":0,"omega":[0,0,0],"session":' + bad.encode() + b"}"
        assert P.decode_input(text, 0) == "malformed", bad


@pytest.mark.parametrize("flags", [8, 16, 0x8000, 0xFFFF])
def test_unknown_flag_bits(flags):
    assert P.decode_input(raw(flags=flags), 0) == "flags"


def test_known_flags_pass():
    for f in range(8):  # every combination of STOP, ESTOP, RESET
        assert P.decode_input(raw(flags=f), 0).flags == f


@pytest.mark.parametrize("i", range(7))  # t, then omega_x .. a_z
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_each_field_nonfinite(i, bad):
    v = [0.007, *OMEGA, *ACCEL]
    v[i] = bad
    assert P.decode_input(raw(t=v[0], v=tuple(v[1:])), 0) == "nonfinite"


@pytest.mark.parametrize("i", range(7))
def test_each_field_out_of_range(i):
    # The bounds themselves pass; the next double beyond them and 1e300 do not.
    bound = [P.T_MAX, *[P.OMEGA_MAX] * 3, *[P.ACCEL_MAX] * 3][i]
    for x, want in ((bound, None), (-bound, None), (math.nextafter(bound, 2 * bound), "range")):
        for value in (x, 1e300) if want else (x,):
            v = [0.007, *OMEGA, *ACCEL]
            v[i] = value
            got = P.decode_input(raw(t=v[0], v=tuple(v[1:])), 0)
            assert (got if isinstance(got, str) else None) == want, (i, value)
    v = [0.007, *OMEGA, *ACCEL]
    v[i] = -1e300
    assert P.decode_input(raw(t=v[0], v=tuple(v[1:])), 0) == "range"


# ------------------------------------------------------------------------ JSON


def js(obj, key=None) -> bytes:
    text = (obj if isinstance(obj, str) else json.dumps(obj)).encode()
    return with_tag(text, key) if key else text


BASE = {"version": 1, "seq": 7, "t": 0.007, "omega": list(OMEGA), "a": list(ACCEL), "flags": 0}


def test_json_valid_and_optional_fields():
    assert P.decode_input(js(BASE), 3) == P.InputSample(7, 0.007, OMEGA, ACCEL, 0, 3)
    short = {"version": 1, "seq": 1, "t": 0, "omega": [0, 0.5, 0]}
    assert P.decode_input(js(short), 3) == P.InputSample(1, 0.0, (0, 0.5, 0), (0, 0, 0), 0, 3)
    assert P.decode_input(js(BASE, KEY), 3, KEY).seq == 7


@pytest.mark.parametrize(
    "change",
    [
        {"seq": "7"}, {"seq": 1.5}, {"seq": True}, {"seq": -1}, {"seq": 2**32}, {"t": "0"},
        {"t": None}, {"omega": [0, 0]}, {"omega": [0, 0, 0, 0]}, {"omega": ["a", 0, 0]},
        {"omega": 0.1}, {"a": [0, 0]}, {"flags": 1.0}, {"flags": True}, {"version": "1"},
        {"extra": 1}, {"omega": [True, 0, 0]},
    ],
)  # fmt: skip
def test_json_wrong_types_and_unknown_keys_are_malformed(change):
    assert P.decode_input(js(BASE | change), 0) == "malformed"


@pytest.mark.parametrize("missing", ["version", "seq", "t", "omega"])
def test_json_missing_field_is_malformed(missing):
    obj = {k: v for k, v in BASE.items() if k != missing}
    assert P.decode_input(js(obj), 0) == "malformed"


@pytest.mark.parametrize(
    "text", ['{"version": 1, "seq": 7', "{", "{]", '{"version": 1}x', "{" + "[" * 600]
)
def test_json_broken_text_is_malformed(text):
    assert P.decode_input(text.encode(), 0) == "malformed"


def test_json_not_utf8_or_not_an_object():
    assert P.decode_input(b'{"version": 1, "seq": \xff}', 0) == "malformed"
    # Text that starts with "{" is JSON; a list is not an object (and does not start so).
    assert P.decode_input(b"[1, 2]", 0) == "truncated"  # binary by its first byte: 6 bytes


def test_json_version_flags_nonfinite_range():
    assert P.decode_input(js(BASE | {"version": 2}), 0) == "version"
    assert P.decode_input(js(BASE | {"flags": 8}), 0) == "flags"
    assert P.decode_input(js(BASE | {"flags": -1}), 0) == "flags"
    assert P.decode_input(js(BASE | {"omega": [math.nan, 0, 0]}), 0) == "nonfinite"
    assert P.decode_input(js(BASE | {"t": math.inf}), 0) == "nonfinite"
    assert P.decode_input(js(BASE).replace(b"0.007", b"1e400"), 0) == "nonfinite"  # inf
    assert P.decode_input(js(BASE | {"a": [0, 0, 1e300]}), 0) == "range"
    assert P.decode_input(js(BASE | {"omega": [10**400, 0, 0]}), 0) == "range"


def test_json_size_limit_and_key():
    text = js(BASE)
    at_limit = text[:-1] + b" " * (P.MAX_JSON - len(text)) + b"}"
    assert len(at_limit) == P.MAX_JSON and P.decode_input(at_limit, 0).seq == 7
    over = at_limit[:-1] + b" }"
    assert P.decode_input(over, 0) == "oversize"
    assert P.decode_input(with_tag(at_limit), 0, KEY).seq == 7  # the tag is not counted
    assert P.decode_input(with_tag(over), 0, KEY) == "oversize"
    assert P.decode_input(js(BASE, KEY), 0, b"other") == "auth"
    assert P.decode_input(js(BASE), 0, KEY) == "auth"  # no tag: its last 32 bytes do not match


# -------------------------------------------------------------- never raises


def test_never_raises_on_any_bytes(rng):
    """Seeded random bytes of every length up to 1100, and valid datagrams (binary and
    JSON, with and without a key) with random bytes changed: a sample or a reason."""
    samples = [good(), good(KEY), js(BASE), js(BASE, KEY)]
    for _ in range(4000):
        if rng.random() < 0.5:
            data = rng.bytes(int(rng.integers(0, 1100)))
        else:
            data = bytearray(samples[int(rng.integers(4))])
            for i in rng.integers(0, len(data), int(rng.integers(1, 4))):
                data[i] = int(rng.integers(256))
            data = bytes(data)
        for key in (None, KEY):
            r = P.decode_input(data, 0, key)
            assert isinstance(r, P.InputSample) or r in P.REASONS


# ------------------------------------------------------------------ round trips


def _random_fields(rng):
    seq = int(rng.integers(0, 2**32))
    t = float(rng.uniform(-P.T_MAX, P.T_MAX))
    omega = tuple(float(x) for x in rng.uniform(-P.OMEGA_MAX, P.OMEGA_MAX, 3))
    accel = tuple(float(x) for x in rng.uniform(-P.ACCEL_MAX, P.ACCEL_MAX, 3))
    return seq, t, omega, accel, int(rng.integers(0, 8))


@pytest.mark.parametrize("encode", [P.encode_input, P.encode_input_json])
@pytest.mark.parametrize("key", [None, KEY])
def test_input_round_trip(rng, encode, key):
    for _ in range(300):
        seq, t, omega, accel, flags = _random_fields(rng)
        got = P.decode_input(encode(seq, t, omega, accel, flags, key), 99, key)
        assert got == P.InputSample(seq, t, omega, accel, flags, 99)


def test_seq_wraps_at_2_32():
    assert P.decode_input(good(seq=2**32 + 5), 0).seq == 5
    assert P.decode_input(P.encode_input_json(2**32, 0.0, OMEGA), 0).seq == 0


@pytest.mark.parametrize("key", [None, KEY])
def test_setpoint_round_trip(rng, key):
    for _ in range(200):
        v = rng.normal(size=9).tolist()
        seq, iseq = (int(x) for x in rng.integers(0, 2**32, 2))
        state, flags = int(rng.integers(0, 5)), int(rng.integers(0, 32))
        data = P.encode_setpoint(seq, iseq, state, flags, v[0], v[1:3], v[3:5], v[5:7], v[7:9], key)
        d = P.decode_setpoint(data, key)
        assert d == {
            "seq": seq, "input_seq": iseq, "state": state, "state_name": P.STATES[state],
            "flags": flags, "t": v[0], "s": tuple(v[1:3]), "sd": tuple(v[3:5]),
            "sdd": tuple(v[5:7]), "F": tuple(v[7:9]),
        }  # fmt: skip


def test_decode_setpoint_refuses_bad_datagrams():
    d = P.encode_setpoint(1, 0, 2, 0, 0.0, (0.5, 0.5), (0, 0), (0, 0), (0, 0), key=KEY)
    for bad, key in ((d[:-1], KEY), (d, None), (d, b"other"), (b"LSIM" + d[4:], KEY)):
        with pytest.raises(InputError):
            P.decode_setpoint(bad, key)
    state9 = P.encode_setpoint(1, 0, 9, 0, 0.0, (0.5, 0.5), (0, 0), (0, 0), (0, 0))
    with pytest.raises(InputError, match="state 9"):
        P.decode_setpoint(state9)


def test_encoders_refuse_what_cannot_be_packed():
    with pytest.raises(InputError):
        P.encode_input("7", 0.0, OMEGA)
    with pytest.raises(InputError):
        P.encode_input(7, 0.0, OMEGA, flags=0x10000)
    with pytest.raises(InputError):
        P.encode_input(7, 0.0, (0.0, 0.0))
    with pytest.raises(InputError):
        P.encode_setpoint(1, 0, 70000, 0, 0.0, (0, 0), (0, 0), (0, 0), (0, 0))


# ----------------------------------------------------------- serial numbers


def test_newer_is_rfc_1982_order(rng):
    """RFC 1982 section 3.2 with SERIAL_BITS = 32: s1 > s2 iff 0 < (s1 - s2) mod 2^32 <
    2^31; a distance of exactly 2^31 is undefined (here: not newer either way)."""
    last = rng.integers(0, 2**32, 2000, dtype=np.uint64)
    d = rng.integers(0, 2**32, 2000, dtype=np.uint64)
    for a, k in zip(last.tolist(), d.tolist(), strict=True):
        b = (a + k) % 2**32
        assert P.newer(b, a) == (0 < k < 2**31)
        if k not in (0, 2**31):
            assert P.newer(b, a) != P.newer(a, b)  # exactly one of the two is newer
    assert P.newer(0, 2**32 - 1) and not P.newer(2**32 - 1, 0)  # the wrap is in order
    assert not P.newer(5, 5)
    assert not P.newer(2**31, 0) and not P.newer(0, 2**31)
