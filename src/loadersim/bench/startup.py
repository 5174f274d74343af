"""Start-up (issue 11, item 7): ``import loadersim`` and ``loadersim --help`` against
the bare interpreter (``python -c pass``), each the best of several fresh processes.

Goal: each at most 0.4 s above the bare interpreter measured in the same run.

``loadersim live`` (issue 25, item 7): from launch to the loop's first cycle (the time
the run prints, "live: started in X s") and to RUNNING (its status server's state, polled
from here), a replay on the real clock, on a quiet machine and with both cores kept busy
by two ``python -c 'while True: pass'`` processes (stopped after each launch). Goal: the
first cycle within 3 s of launch, the cores busy. Each figure is the median of its
launches; the bare interpreter's start-up under the same load is the baseline.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from ._common import Measurement

#: Seconds above ``python -c pass`` that each start-up may take (issue 11, item 7).
GOAL_EXCESS_S = 0.4

#: Seconds from launch to the first cycle of ``loadersim live``, both cores busy (issue 25).
GOAL_LIVE_S = 3.0
#: Longest a launch may take to reach RUNNING before the benchmark gives up [s].
LIVE_TIMEOUT_S = 60.0
#: The line ``loadersim live`` prints at its first cycle.
STARTED = re.compile(r"live: started in ([0-9.]+) s")

#: What each figure starts: ``--help`` as the console script runs it.
COMMANDS = {
    "python -c 'import loadersim'": "import loadersim",
    "loadersim --help": "import sys; from loadersim.cli import main; sys.exit(main(['--help']))",
}


def best_start(code: str, repeat: int) -> float:
    """Best wall-clock time of ``repeat`` fresh ``python -c code`` processes [s]."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, stdout=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
    return best


@contextlib.contextmanager
def busy_cores(n: int):
    """``n`` processes that keep a core each busy (``while True: pass``), for the block."""
    procs = [
        subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)
    ]  # fmt: skip
    try:
        time.sleep(0.5)  # running at full speed
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _state(port: int) -> str | None:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=1) as r:
            return json.loads(r.read()).get("state")
    except (OSError, ValueError):
        return None


def live_start(log: Path) -> tuple[float, float]:
    """(launch to the first cycle as the run prints it, launch to RUNNING) [s] of one
    ``loadersim live --source replay:LOG`` on the real clock; it is stopped after."""
    port = _free_port()
    cmd = [sys.executable, "-m", "loadersim", "live", "--source", f"replay:{log}",
           "--status", f"http:127.0.0.1:{port}", "--duration-s", "30"]  # fmt: skip
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         env=env)  # fmt: skip
    try:
        first = None
        for line in p.stderr:  # the banner, then the start-up line
            if m := STARTED.match(line):
                first = float(m.group(1))
                break
        if first is None:
            raise RuntimeError("loadersim live ended before its first cycle")
        while _state(port) != "RUNNING":
            if p.poll() is not None or time.monotonic() - t0 > LIVE_TIMEOUT_S:
                raise RuntimeError("loadersim live did not reach RUNNING")
            time.sleep(0.01)
        return first, time.monotonic() - t0
    finally:
        p.terminate()
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def live_rows(repeat: int, loads: tuple[int, ...] = (0, 2)) -> list[Measurement]:
    """Launch to the first cycle and to RUNNING, ``repeat`` launches at each load."""
    from ..motion.cablog import CabLog, write_log
    from ..motion.ride import generate

    rows = []
    with tempfile.TemporaryDirectory(prefix="loadersim-bench-") as tmp:
        log = Path(tmp) / "ride.csv"
        ride = generate(duration=40.0, fs=200.0, seed=3)
        write_log(CabLog(t=ride.t, omega=ride.omega, acc=ride.acc, source="bench"), log)
        for n in loads:
            with busy_cores(n) if n else contextlib.nullcontext():
                bare = best_start("pass", repeat)
                runs = [live_start(log) for _ in range(repeat)]
            first = statistics.median(r[0] for r in runs)
            running = statistics.median(r[1] for r in runs)
            where = f"{n} busy-loop processes" if n else "no other load of ours"
            load = f"load average {os.getloadavg()[0]:.2f}"
            base = "python -c pass, the same load"
            rows += [
                Measurement(
                    name=f"start-up: loadersim live to its first cycle ({where})",
                    value=first,
                    unit="s",
                    baseline=base,
                    baseline_value=bare,
                    goal=f"<= {GOAL_LIVE_S:g} s with both cores busy",
                    note=f"median of {repeat}; each: "
                    + ", ".join(f"{r[0]:.2f}" for r in runs)
                    + f" s; {load}",
                ),
                Measurement(
                    name=f"start-up: loadersim live to RUNNING ({where})",
                    value=running,
                    unit="s",
                    baseline=base,
                    baseline_value=bare,
                    note=f"median of {repeat}; the start-up ramp (0.5 s) included; {load}",
                ),
            ]
    return rows


def run(quick: bool = False, smoke: bool = False) -> list[Measurement]:
    """The start-up figures (``quick``: 2 launches each; full: 5).

    ``smoke``: the smallest sizes that still run every code path (the test suite's smoke
    test, tests/bench): one launch each, ``loadersim live`` without the busy cores."""
    repeat = 1 if smoke else 2 if quick else 5
    bare = best_start("pass", repeat)
    rows = []
    for name, code in COMMANDS.items():
        t = best_start(code, repeat)
        rows.append(
            Measurement(
                name=f"start-up: {name}",
                value=t,
                unit="s",
                baseline="python -c pass (the bare interpreter)",
                baseline_value=bare,
                goal=f"<= {GOAL_EXCESS_S:g} s above the bare interpreter",
                note=f"{t - bare:+.3f} s over the bare interpreter; best of {repeat} runs",
            )
        )
    return rows + live_rows(repeat if smoke else 3 if quick else 5, (0,) if smoke else (0, 2))
