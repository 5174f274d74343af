"""One writer at a time: the lock file beside an output (see :mod:`loadersim.cli._output`).

A run holds an exclusive ``flock`` on ``.{name}.loadersim.lock`` beside its output from
before its checks until after its clean-up; a second run on the same output is refused
at once with one line naming the holder's pid. Where ``flock`` is missing (Windows),
runs are not serialised.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputError

try:
    import fcntl
except ImportError:  # no flock (Windows): runs are not serialised there
    fcntl = None


def holder(fd: int) -> str:
    """`` (pid N)`` of the run holding the lock (it writes N just after locking)."""
    for _ in range(20):  # up to 0.1 s for a holder that has just locked
        try:
            os.lseek(fd, 0, os.SEEK_SET)
            text = os.read(fd, 32).decode("ascii", "replace").strip()
        except OSError:
            return ""
        if text.isdigit():
            return f" (pid {text})"
        time.sleep(0.005)
    return ""


def acquire(lock: Path, shown: Path, option: str) -> int:
    """An open descriptor of ``lock``, locked exclusively; refuse if another run holds it.

    After locking, the path must still name the locked file: a run that removed the
    lock file at its end between our open and our flock would otherwise leave two
    runs each holding a lock on a different file.
    """
    for _ in range(100):
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            raise InputError(
                f"{option} {shown}: cannot write in {lock.parent}: {exc.strerror}"
            ) from None
        if fcntl is None:
            return fd
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = holder(fd)
            os.close(fd)
            raise InputError(
                f"another loadersim run{pid} is writing {shown}; wait for it or give another "
                f"{option}"
            ) from None
        except OSError as exc:
            os.close(fd)
            raise InputError(f"{option} {shown}: cannot lock {lock}: {exc.strerror}") from None
        st = os.fstat(fd)
        try:
            now = os.stat(lock)
            if (now.st_ino, now.st_dev) == (st.st_ino, st.st_dev):
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)
    raise InputError(f"{option} {shown}: cannot lock {lock}: it keeps being replaced")


@contextmanager
def locked(out: Path, shown: Path, option: str) -> Iterator[None]:
    """Hold the lock ``.{name}.loadersim.lock`` beside ``out``; remove it at the end."""
    lock = out.with_name(f".{out.name}.loadersim.lock")
    fd = acquire(lock, shown, option)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        lock.unlink(missing_ok=True)  # while still holding it: see acquire
        os.close(fd)
