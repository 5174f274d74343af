"""Helpers of the kill-and-race harness (tests/output/test_output_safety.py).

A run of ``.venv/bin/loadersim`` is started in its own session (so its process
group is its own), stopped at a stage of writing its output directory through the
test hook of :func:`loadersim.output._files.pause` (``LOADERSIM_TEST_PAUSE_AT`` and
``LOADERSIM_TEST_PAUSE_FILE``), looked at, raced, and killed or let go.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

EXE = Path(sys.executable).with_name("loadersim")
#: Longest wait for a run to reach its pause or to end [s]: a run takes 2-4 s alone,
#: several times that on a loaded 2-core machine.
TIMEOUT_S = 90.0
#: A progress line of loadersim._core._progress (standard error not a terminal).
PROGRESS_LINE = re.compile(r"[^:]+: (\d+ \S+ )?done in \d+\.\d s")
#: How long the workers of a killed run may take to die [s] (PR_SET_PDEATHSIG acts at
#: once; the margin is for a loaded machine).
DIE_S = 5.0


class Run:
    """One ``loadersim`` subprocess, optionally paused at ``stage``.

    Its standard error goes to a file (no pipe to fill); ``pause`` is the file whose
    removal lets it go on.
    """

    def __init__(self, argv: list[str], workdir: Path, stage: str | None = None):
        self.err_path = workdir / f"stderr-{time.monotonic_ns()}.txt"
        env = dict(os.environ)
        self.pause = None
        if stage is not None:
            self.pause = workdir / f"pause-{time.monotonic_ns()}"
            self.pause.touch()
            env.update(LOADERSIM_TEST_PAUSE_AT=stage, LOADERSIM_TEST_PAUSE_FILE=str(self.pause))
        with open(self.err_path, "wb") as err:
            self.proc = subprocess.Popen(
                [str(EXE), *argv],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=err,
                cwd=workdir,
                env=env,
                start_new_session=True,
            )
        self.pid = self.proc.pid

    def stderr(self) -> str:
        return self.err_path.read_text(errors="replace")

    def wait_paused(self) -> None:
        """Block until the run prints its pause line (fail if it ends or times out)."""
        deadline = time.monotonic() + TIMEOUT_S
        while "loadersim-test: paused at" not in self.stderr():
            if self.proc.poll() is not None:
                raise AssertionError(f"run ended (rc {self.proc.returncode}): {self.stderr()}")
            if time.monotonic() > deadline:
                raise AssertionError(f"run never paused: {self.stderr()}")
            time.sleep(0.02)

    def resume(self) -> None:
        self.pause.unlink(missing_ok=True)

    def kill(self, sig: int) -> None:
        os.kill(self.pid, sig)

    def wait(self) -> int:
        return self.proc.wait(timeout=TIMEOUT_S)

    def message_lines(self) -> list[str]:
        """Standard error without the test hook's line and the progress lines (a run whose
        standard error is not a terminal prints "<stage>: ... done in <t> s" per stage)."""
        return [
            ln
            for ln in self.stderr().splitlines()
            if not ln.startswith("loadersim-test:") and not PROGRESS_LINE.fullmatch(ln)
        ]


def processes() -> list[tuple[int, str, int, int]]:
    """(pid, state, ppid, pgrp) of every process, from /proc/PID/stat."""
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:  # it ended meanwhile
            continue
        state, ppid, pgrp = stat[stat.rindex(")") + 2 :].split()[:3]  # after "pid (comm) "
        found.append((int(d.name), state, int(ppid), int(pgrp)))
    return found


def group_members(pgid: int) -> list[int]:
    """Live (not zombie) processes whose process group is ``pgid``."""
    return [pid for pid, st, _, pgrp in processes() if pgrp == pgid and st not in "ZX"]


def children(pid: int) -> list[int]:
    """Live processes whose parent is ``pid``."""
    return [p for p, st, ppid, _ in processes() if ppid == pid and st not in "ZX"]


def wait_group_gone(pgid: int) -> list[int]:
    """Wait up to :data:`DIE_S` for the group to be empty; return who is left."""
    deadline = time.monotonic() + DIE_S
    while (left := group_members(pgid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    for pid in left:  # do not leave them running past the test
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return left


def siblings(out: Path) -> list[str]:
    """What loadersim may write beside ``out``: names starting ``.{name}.loadersim``."""
    return sorted(
        p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.loadersim")
    )


def listed_files(out: Path) -> list[str]:
    """The names the mark of ``out`` lists."""
    return json.loads((out / ".loadersim-output").read_text())["files"]


def tree(path: Path) -> dict[str, bytes | None]:
    """Every entry below ``path`` (and ``path`` itself): file bytes, None for a directory."""
    if path.is_file():
        return {".": path.read_bytes()}
    out = {".": None}
    for p in sorted(path.rglob("*")):
        out[p.relative_to(path).as_posix()] = None if p.is_dir() else p.read_bytes()
    return out
