"""docs/live.md keeps its promises: the example sender and the plug-in example run.

The sender's expected samples are what its text says it sends (a 0.1 rad/s, 1 Hz
roll-rate sine at 100 Hz, seq from 1, a_z = 9.81), recomputed here with the same
expression; they compare exactly because the datagram carries each double unchanged.
"""

from __future__ import annotations

import math
import re
import sys
import threading
import time
from pathlib import Path

import pytest

from loadersim.live.sources import UdpSource, open_source

ROOT = Path(__file__).resolve().parents[2]
DEADLINE_S = 5.0  # the patched sender runs 0.3 s; a loaded machine adds less than this


def _section(title: str) -> str:
    text = (ROOT / "docs" / "live.md").read_text()
    return text.split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]


def _blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


@pytest.mark.network
@pytest.mark.realtime
def test_the_example_sender_is_short_stdlib_and_sends_what_it_says():
    (code,) = _blocks(_section("An example sender in plain Python"))
    assert len(code.strip().splitlines()) <= 20
    imports = re.findall(r"^import (\w+)", code, flags=re.M)
    assert set(imports) <= set(sys.stdlib_module_names) and "from " not in code
    line = "PORT, DURATION_S, FS = 9000, 5.0, 100.0\n"
    assert line in code and '("127.0.0.1", PORT)' in code
    src = UdpSource(max_per_poll=1, timestamps="poll")
    src.open()
    try:
        patched = code.replace(line, f"PORT, DURATION_S, FS = {src.address[1]}, 0.3, 100.0\n")
        th = threading.Thread(target=exec, args=(compile(patched, "live.md", "exec"), {}))
        th.daemon = True
        th.start()
        got, end = [], time.monotonic() + DEADLINE_S
        while src.counters["received"] < 30 and time.monotonic() < end:
            src.wait(0.05)
            s = src.poll(0)
            if s is not None:
                got.append(s)
        th.join(DEADLINE_S)
    finally:
        src.close()
    assert [s.seq for s in got] == list(range(1, 31))
    for i, s in enumerate(got):
        t = i / 100.0
        assert s.t == t
        assert s.omega == (0.1 * math.sin(2 * math.pi * 1.0 * t), 0.0, 0.0)
        assert s.accel == (0.0, 0.0, 9.81)
    assert src.counters["accepted"] == 30 and src.counters["lost"] == 0


def test_the_plugin_example_is_a_source(tmp_path, monkeypatch):
    (code,) = _blocks(_section("Sources"))
    (tmp_path / "mymodule_livedoc.py").write_text(code)
    monkeypatch.syspath_prepend(str(tmp_path))
    source = open_source("mymodule_livedoc:Still")
    source.open()
    try:
        a, b = source.poll(10**9), source.poll(2 * 10**9)
    finally:
        source.close()
    assert (a.seq, b.seq, b.t, b.omega, b.accel) == (1, 2, 2.0, (0.0, 0.0, 0.0), (0, 0, 9.81))
    assert source.counters["received"] == source.counters["accepted"] == 2
    assert not source.finished
