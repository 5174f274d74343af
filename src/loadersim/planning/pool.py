"""The sweep's worker pool: forked processes that die with their parent.

Each worker asks the kernel for SIGKILL when its parent ends (``prctl(PR_SET_PDEATHSIG)``
on Linux; elsewhere a thread polls for the parent's end), ignores SIGINT and SIGTERM
(the parent turns them into a clean exit and ends the workers itself), and is forked
with those signals blocked so none arrives before it ignores them.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import InvalidStateError, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from functools import partial

from ..errors import InputError, LoadersimError

__all__ = ["map_parallel", "worker_count"]


def worker_count(workers: int | None, k: int) -> int:
    """Worker processes: ``workers``, or one per core (at most 2 per 4 cut-offs); 1 where
    processes cannot be forked (the shared state is inherited, never pickled)."""
    if "fork" not in multiprocessing.get_all_start_methods():
        return 1
    if workers is None:
        workers = min(len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1, 8)
        workers = max(1, min(workers, k // 2))
    if not (isinstance(workers, int) and workers >= 1):
        raise InputError(f"workers {workers!r}: give a positive whole number")
    return workers


#: Signals a worker leaves to its parent (the parent ends the workers; see _stop).
_PARENT_SIGNALS = (signal.SIGINT, signal.SIGTERM)


#: prctl(2) option: the signal the kernel sends a process when its parent ends.
_PR_SET_PDEATHSIG = 1


def die_with_parent() -> bool:
    """Ask the kernel to SIGKILL this process when its parent ends (Linux only).

    Returns
    -------
    bool
        True if ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` took effect.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return False
    args = (ctypes.c_ulong(a) for a in (signal.SIGKILL, 0, 0, 0))
    return prctl(ctypes.c_int(_PR_SET_PDEATHSIG), *args) == 0


def _watch_parent(parent: int, period_s: float = 0.5) -> None:
    """Poll for the parent's end (where prctl is missing) and exit then."""
    while os.getppid() == parent:
        time.sleep(period_s)
    os._exit(1)


def _worker_start(parent: int) -> None:
    """Initializer of a sweep worker: die with the parent, leave SIGINT and SIGTERM to it.

    The parent (the CLI) turns those signals into a clean exit and ends the workers
    itself; a Ctrl-C on the terminal, which reaches the whole process group, must not
    make each worker print a traceback. The worker is forked with the signals
    blocked (:func:`_forking`), so none arrives before it ignores them.
    """
    for s in _PARENT_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _PARENT_SIGNALS)
    if not die_with_parent():
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    if os.getppid() != parent:  # the parent ended before prctl took effect
        os._exit(1)


@contextmanager
def _forking():
    """Block SIGINT and SIGTERM in this thread while the pool forks its workers.

    A signal that arrives meanwhile is delivered when the block ends (to the parent,
    which then stops the pool), never to a worker that has not yet ignored it.
    """
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _PARENT_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _stop(pool: ProcessPoolExecutor) -> None:
    """End the pool now: cancel what is queued and SIGKILL the workers (they hold nothing
    worth cleaning up; each plans into its own memory)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    previous = threading.excepthook
    threading.excepthook = partial(_quiet_cancelled, previous)
    try:
        for p in procs:
            p.kill()
        pool.shutdown(wait=True, cancel_futures=True)  # joins the pool's manager thread
    finally:
        threading.excepthook = previous
    for p in procs:
        p.join(timeout=5.0)


def _quiet_cancelled(previous, args) -> None:
    """The threads' excepthook while the pool is ended: Python 3.11's pool manager, finding
    its workers killed, fails every pending future, and raises InvalidStateError on the
    ones ``Executor.map`` cancelled when the interrupt left it (CPython gh-94777, fixed
    in 3.12): a traceback after Ctrl-C's one line. Anything else goes to ``previous``."""
    if not issubclass(args.exc_type, InvalidStateError):
        previous(args)


def map_parallel(fn, n_workers: int, f: list[float], bar) -> list:
    """``[fn(fg) for fg in f]`` on ``n_workers`` forked processes that die with this one.

    ``fn`` must be a module-level function (the workers find it by name); what it reads
    besides its argument is inherited at the fork, never pickled.

    On any exception (SIGTERM's and Ctrl-C's included) the workers are ended before
    it propagates, so no worker outlives the run.
    """
    ctx = multiprocessing.get_context("fork")
    pool = ProcessPoolExecutor(
        n_workers, mp_context=ctx, initializer=_worker_start, initargs=(os.getpid(),)
    )
    try:
        with _forking():
            it = pool.map(fn, f)
        results = list(bar(it))
    except BrokenProcessPool:
        _stop(pool)
        raise LoadersimError(
            "sweep: a worker process died (killed from outside, or by the system for lack "
            "of memory); free some memory or sweep a shorter log"
        ) from None
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown(wait=True)
    return results
