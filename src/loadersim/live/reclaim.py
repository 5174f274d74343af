"""The cyclic garbage of closed connections, collected while the live loop runs.

The live loop turns Python's collector off for its run (no collector pause inside a
cycle) and freezes what existed before (:func:`gc.freeze`), so that a collection looks
only at what was made since. A closed WebSocket or HTTP connection leaves a few
kilobytes of reference cycles (tasks, futures, exceptions with their tracebacks):
about 2.4 kB a connection measured here, 24 MB for 10 000 connections if never
collected. The servers' threads therefore collect themselves, in small batches: after
:data:`BATCH` closed connections, or :data:`EVERY_S` after the first, so that each
collection is short (0.04 ms with nothing to free, 0.7 ms for 100 closed connections
measured here: a batch of 16 is about 0.15 ms, well inside half a 1 kHz period).
While the collector is on (no live run), it does the work and this does nothing.
"""

from __future__ import annotations

import gc
import threading
import time

__all__ = ["BATCH", "EVERY_S", "IDLE_S", "Reclaimer"]

#: Closed connections after which a collection runs at once.
BATCH = 16
#: Time [s] after a connection closed within which its garbage is collected.
EVERY_S = 0.1
#: Time [s] after which a collection runs anyway (what was not counted: a handshake
#: that failed before the server saw it); about 0.04 ms when there is nothing to free.
IDLE_S = 1.0


class Reclaimer:
    """Counts closed connections and collects their garbage in small batches.

    Attributes
    ----------
    collections : int
        Collections run.
    max_us : float
        The longest collection [us] (it holds the interpreter's lock: the loop's thread
        waits that long at most).
    """

    def __init__(self) -> None:
        self._pending = 0
        self._since = self._last = time.monotonic()
        self._lock = threading.Lock()
        self.collections = 0
        self.max_us = 0.0

    def closed(self) -> None:
        """A connection closed or was refused (any thread); a full batch is collected."""
        with self._lock:
            if not self._pending:
                self._since = time.monotonic()
            self._pending += 1
        if self._pending >= BATCH:
            self.collect()

    def collect(self) -> None:
        """Collect now if a batch is due (:data:`BATCH`, :data:`EVERY_S`, :data:`IDLE_S`)
        and the collector is off; call it often (the servers: every few ms)."""
        with self._lock:
            now = time.monotonic()
            due = self._pending >= BATCH or (self._pending and now - self._since >= EVERY_S)
            if not (due or now - self._last >= IDLE_S):
                return
            self._pending, self._last = 0, now
            if gc.isenabled():  # no live run: the collector does its own work
                return
            t0 = time.perf_counter()
            gc.collect()
            self.max_us = max(self.max_us, (time.perf_counter() - t0) * 1e6)
            self.collections += 1
