"""Where a study's tasks run: in this process, on an embedded Dask cluster, or on a scheduler.

Every study (tolerance Monte Carlo, geometry optimisation, sweeps of designs by logs)
hands its work to :func:`run_tasks` as a pure function and a list of small task
arguments, and gets the results back in the order of the tasks. Where they run is the
caller's choice, a :class:`Cluster`:

* ``Cluster(workers=0)``: in this process, one after the other (the serial path);
* ``Cluster(workers=N)``: an embedded Dask ``LocalCluster`` of N worker processes, one
  thread each, on the loopback address, started for the run and closed after it;
* ``Cluster(scheduler="tcp://host:8786")``: an existing Dask scheduler and its workers.

The results do not depend on the choice: a task's randomness comes from its own
arguments (a seed spawned per task, never a global generator), each task computes the
same floating-point operations wherever it runs, and the results are put back in task
order. What is shared by every task (a log, a plan, a design) is sent to each worker
once (``Client.scatter(..., broadcast=True)``); a task's own arguments are a few
numbers, so the transfer is small against the work. Tasks are grouped into chunks
(``chunk`` tasks per Dask task) so that the scheduler's overhead (about 1 ms a task)
stays small against a chunk's work.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from .._core._progress import Stage
from ..errors import InputError

__all__ = ["Cluster", "Runner", "default_workers", "run_tasks"]

#: Seconds to wait for a scheduler given by address before giving up.
CONNECT_TIMEOUT_S = 10.0
#: Environment of the embedded cluster's workers: one thread each for the numerical
#: libraries, so N workers use N cores (the tasks are the parallelism).
WORKER_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}


def default_workers() -> int:
    """Worker processes of the embedded cluster by default: one per core this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class Cluster:
    """Where a study runs.

    Parameters
    ----------
    workers : int, optional
        0: in this process (serial); N >= 1: an embedded local cluster of N worker
        processes; None: one per core (:func:`default_workers`). Ignored with
        ``scheduler``.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``).
    timeout_s : float
        Seconds to wait for that scheduler to answer [s].
    """

    workers: int | None = None
    scheduler: str | None = None
    timeout_s: float = CONNECT_TIMEOUT_S

    def __post_init__(self) -> None:
        w = self.workers
        if w is not None and not (isinstance(w, int) and not isinstance(w, bool) and w >= 0):
            raise InputError(f"workers {w!r}: give 0 (this process) or a positive whole number")
        if self.scheduler is not None and "://" not in str(self.scheduler):
            raise InputError(
                f"scheduler {self.scheduler!r}: give a Dask scheduler's address, "
                "for example tcp://10.0.0.5:8786"
            )

    @property
    def serial(self) -> bool:
        """True when the tasks run in this process, without Dask."""
        return self.scheduler is None and self.workers == 0

    def describe(self) -> str:
        """Where the tasks run, in a few words (the study's summary records it)."""
        if self.scheduler is not None:
            return f"Dask scheduler {self.scheduler}"
        if self.serial:
            return "this process (serial)"
        n = default_workers() if self.workers is None else self.workers
        return f"embedded Dask local cluster, {n} worker{'s' if n != 1 else ''}"


def _check_chunk(chunk) -> None:
    if not (isinstance(chunk, int) and chunk >= 1):
        raise InputError(f"chunk {chunk!r}: give a positive whole number")


def _chunks(n: int, chunk: int) -> list[range]:
    return [range(i, min(i + chunk, n)) for i in range(0, n, chunk)]


def _run_chunk(fn: Callable, shared: Any, tasks: Sequence) -> list:
    """One Dask task: ``fn(shared, task)`` for each task of a chunk, in order."""
    return [fn(shared, t) for t in tasks]


def _client(cluster: Cluster):
    """A Dask client for ``cluster`` (and the local cluster it started, or None)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - a dependency of the package
        raise InputError(f"Dask's distributed scheduler is not installed ({exc})") from None
    if cluster.scheduler is not None:
        try:
            return Client(cluster.scheduler, timeout=cluster.timeout_s), None
        except OSError as exc:
            raise InputError(
                f"--scheduler {cluster.scheduler}: no Dask scheduler answered within "
                f"{cluster.timeout_s:g} s ({exc}); start one (`dask scheduler`) or check the "
                "address"
            ) from None
    n = default_workers() if cluster.workers is None else cluster.workers
    local = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",  # its HTTP server on loopback, a free port
        worker_dashboard_address=None,
        silence_logs=logging.ERROR,
        env=WORKER_ENV,
    )
    return Client(local), local


class Runner:
    """A cluster held open for several rounds of tasks (an optimiser's generations).

    A context manager: entering starts the embedded cluster (or connects to the
    scheduler), leaving closes it. :meth:`share` sends an object to every worker once;
    :meth:`map` runs a round of tasks. With ``Cluster(workers=0)`` nothing is started
    and everything runs in this process.

    Parameters
    ----------
    cluster : Cluster, optional
        Where to run; default ``Cluster()``.
    """

    def __init__(self, cluster: Cluster | None = None) -> None:
        self.cluster = Cluster() if cluster is None else cluster
        self._client = self._local = None

    def __enter__(self) -> Runner:
        if not self.cluster.serial:
            self._client, self._local = _client(self.cluster)
        return self

    def __exit__(self, kind, exc, tb) -> None:
        if self._client is not None:
            self._client.close()
        if self._local is not None:
            self._local.close()
        self._client = self._local = None

    def share(self, obj: Any) -> Any:
        """``obj`` as the tasks receive it: on a cluster, a handle to its copy on every worker."""
        if self._client is None or obj is None:
            return obj
        # In a list, so that a tuple or dict goes as one object, not item by item; not
        # hashed, so that sharing equal data again gets a new key, never one that the
        # workers may still be releasing from an earlier round.
        return self._client.scatter([obj], broadcast=True, hash=False)[0]

    def map(
        self,
        fn: Callable[[Any, Any], Any],
        tasks: Sequence,
        *,
        shared: Any = None,
        chunk: int = 1,
        stage: Stage | None = None,
    ) -> list:
        """``[fn(shared, t) for t in tasks]`` on the cluster, in task order.

        ``shared`` is an object or what :meth:`share` returned; ``stage`` (optional) is
        told of each finished task. The other parameters are those of :func:`run_tasks`.
        """
        _check_chunk(chunk)
        tasks = list(tasks)
        count = stage.update if stage is not None else (lambda n=1: None)
        if self._client is None:
            out = []
            for t in tasks:
                out.append(fn(shared, t))
                count()
            return out
        from distributed import Future, as_completed

        if shared is not None and not isinstance(shared, Future):
            shared = self.share(shared)
        parts = _chunks(len(tasks), chunk)
        futures = [
            self._client.submit(_run_chunk, fn, shared, [tasks[i] for i in r], pure=False)
            for r in parts
        ]
        where = {f.key: k for k, f in enumerate(futures)}
        results: list = [None] * len(parts)
        for f in as_completed(futures):
            k = where[f.key]
            results[k] = f.result()
            count(len(parts[k]))
        return [r for part in results for r in part]


def run_tasks(
    fn: Callable[[Any, Any], Any],
    tasks: Sequence,
    *,
    shared: Any = None,
    cluster: Cluster | None = None,
    chunk: int = 1,
    desc: str = "study",
    unit: str = "task",
    progress: bool = False,
) -> list:
    """``[fn(shared, t) for t in tasks]``, run where ``cluster`` says, in task order.

    Parameters
    ----------
    fn : callable
        A module-level function ``fn(shared, task) -> result`` (pickled to the workers).
        It must depend on nothing but its arguments.
    tasks : sequence
        The tasks' own arguments, each small (a few numbers, a seed).
    shared : object, optional
        What every task needs (a log, a design, a plan): sent to each worker once.
    cluster : Cluster, optional
        Where to run; default ``Cluster()`` (an embedded local cluster, one worker per
        core).
    chunk : int
        Tasks per Dask task (>= 1): raise it when one task's work is well under 10 ms.
    desc, unit : str
        The progress stage's name and what it counts.
    progress : bool
        Show the progress on standard error (a bar on a terminal, else a line when done).

    Returns
    -------
    list
        ``fn(shared, task)`` for each task, in the order of ``tasks``.
    """
    tasks = list(tasks)
    runner = Runner(cluster)
    _check_chunk(chunk)  # before a cluster is started for nothing
    with Stage(desc, total=len(tasks), unit=unit, enabled=progress) as stage:
        if not tasks:
            return []
        with runner:
            return runner.map(fn, tasks, shared=shared, chunk=chunk, stage=stage)
