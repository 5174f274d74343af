"""Designs by logs: every design planned on every log, the key figures of each pair.

:func:`design_sweep` plans each of a list of designs (:class:`~loadersim.mechanism.
geometry.Mechanism`) on each of a list of cab-motion logs with the planner
(:func:`loadersim.planning.planner.plan`, one :class:`~loadersim.planning.options.
PlanOptions` for all) and keeps, per (design, log) pair, the figures that decide whether
a design suits a duty: the peak actuator forces, the median, RMS and peak powers, the
peak speeds, the stroke used, how much of each limit that is, the violations and the
Pearson coefficients of the paper's Fig. 6 (:mod:`loadersim.planning.metrics`).

The pairs are the tasks of :func:`loadersim.studies.cluster.run_tasks`: the logs (their
time base and (omega_x, omega_y)) and the options are shared, sent to each worker once;
a task is one pair, a design's dictionary form (about 0.9 kB pickled) and a log's
index; ``chunk`` pairs go to a worker at a time. Each pair is planned by the same code
from the same numbers wherever it runs, so the table is the serial one bit for bit.

A pair whose demand leaves the design's strokes (``on_limit="report"`` refuses it with a
:class:`~loadersim.errors.WorkspaceError`) is a row of its own: ``outside_strokes`` 1,
its figures NaN, the planner's message kept (:meth:`DesignSweep.summary`). The result,
:class:`DesignSweep`, is :mod:`.sweep_result`'s. docs/studies.md.
"""

from __future__ import annotations

import dataclasses
import math
import uuid
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from .._core._checks import check_cutoff, check_mechanism
from ..errors import InputError, WorkspaceError
from ..mechanism.geometry import Mechanism
from ..planning.metrics import pearson_matrix, power_stats
from ..planning.options import PlanOptions, plan_options
from ..planning.planner import check_log_length, plan
from .cluster import Cluster, Runner, default_workers, run_tasks
from .sweep_result import COLUMNS, FIGURES, UNITS, DesignSweep

__all__ = [
    "COLUMNS",
    "FIGURES",
    "UNITS",
    "DesignSweep",
    "SweepInputs",
    "design_sweep",
    "plan_pair",
    "sweep_inputs",
    "sweep_tasks",
]

#: Samples of planning a chunk should hold by default: about 50 ms of work at the
#: measured ~1 us a sample, against the ~1-3 ms a Dask task costs (docs/studies.md).
CHUNK_SAMPLES = 50_000

# ---------------------------------------------------------------------- one pair


@dataclass(frozen=True)
class SweepInputs:
    """What every pair shares, sent to each worker once.

    Attributes
    ----------
    logs : tuple of SimpleNamespace
        Each log's ``t`` (n,) [s], ``omega`` (n, 2) [rad/s] (omega_x, omega_y) and
        ``source``.
    options : PlanOptions
    token : str
        A new one for every sweep. Dask names scattered data by a hash of its content:
        without it a second sweep of the same logs on one :class:`Runner` would scatter
        the first one's key while the workers release it (seen: "lost dependencies", a
        hang). One object, not a tuple: a tuple is scattered item by item.
    """

    logs: tuple
    options: PlanOptions
    token: str


#: The last design this process built from its dictionary form: (dict, Mechanism). A
#: chunk's pairs are mostly one design on several logs; it is built once.
_LAST: list = [None, None]


def _mechanism(design: dict) -> Mechanism:
    if _LAST[0] is None or _LAST[0] != design:
        _LAST[:] = [design, Mechanism.from_dict(design)]
    return _LAST[1]


def pair_figures(mech: Mechanism, p) -> dict:
    """The :data:`FIGURES` of the plan ``p`` of design ``mech``, as Python floats.

    ``*_use`` is the larger actuator's share of its limit: peak |F| / F_max, peak |s_dot|
    / v_max, (s_max - s_min) / (stroke_max - stroke_min) of the plan's lengths.
    """
    F = np.abs(p.F).max(axis=0)
    sd = np.abs(p.sd).max(axis=0)
    used = p.s.max(axis=0) - p.s.min(axis=0)
    stroke = mech.stroke[:, 1] - mech.stroke[:, 0]
    pw = power_stats(p.N)
    P = pearson_matrix(p.omega[:, :2], p.sd)
    row = {
        "within_limits": float(not p.violations), "outside_strokes": 0.0,
        "violations": float(len(p.violations)), "scale": float(p.scale),
        "peak_force_1": F[0], "peak_force_4": F[1],
        "median_abs_power_1": pw["median_abs"][0], "median_abs_power_4": pw["median_abs"][1],
        "median_abs_power": pw["median_abs"][0] + pw["median_abs"][1],
        "rms_power_1": pw["rms"][0], "rms_power_4": pw["rms"][1],
        "peak_abs_power_1": pw["peak"][0], "peak_abs_power_4": pw["peak"][1],
        "peak_speed_1": sd[0], "peak_speed_4": sd[1],
        "stroke_used_1": used[0], "stroke_used_4": used[1],
        "force_use": np.max(F / mech.force_max), "speed_use": np.max(sd / mech.speed_max),
        "stroke_use": np.max(used / stroke),
        "p1_paper": P[0, 0], "p4_paper": P[1, 1], "p_roll_sd4": P[0, 1], "p_pitch_sd1": P[1, 0],
    }  # fmt: skip
    return {k: float(v) for k, v in row.items()}


def plan_pair(shared, task) -> tuple[np.ndarray, str]:
    """One task of the sweep: plan one design on one log, return its figures.

    Parameters
    ----------
    shared : SweepInputs
        The logs and the options, as :func:`design_sweep` shares them.
    task : tuple (int, dict, int)
        The design's index, its dictionary form (:meth:`Mechanism.to_dict`) and the
        log's index.

    Returns
    -------
    figures : ndarray, shape (len(FIGURES),)
        :data:`FIGURES` in their order (a compact row: 10^6 pairs are ~200 MB).
    error : str
        "" or the planner's message when the demand leaves the strokes (the figures
        then NaN but ``outside_strokes`` 1 and ``within_limits`` 0).
    """
    logs, options = shared.logs, shared.options
    _, design, j = task
    mech = _mechanism(design)
    try:
        p = plan(mech, logs[j], method="compiled", **dataclasses.asdict(options))
    except WorkspaceError as exc:
        row = dict.fromkeys(FIGURES, math.nan) | {"within_limits": 0.0, "outside_strokes": 1.0}
        return np.array([row[k] for k in FIGURES]), str(exc)
    row = pair_figures(mech, p)
    return np.array([row[k] for k in FIGURES]), ""


# ---------------------------------------------------------------------- the sweep


def _shared_log(log, k: int, opts: PlanOptions) -> SimpleNamespace:
    """What a worker needs of log ``k``: its time base, (omega_x, omega_y) and source;
    a log too short to plan or too slow for the cut-off is refused here, naming it."""
    for name in ("t", "omega"):
        if not hasattr(log, name):
            raise InputError(f"logs[{k}] has no {name!r}: give CabLog objects (read_log)")
    check_log_length(log)
    t = np.ascontiguousarray(log.t, dtype=float)
    omega = np.ascontiguousarray(np.asarray(log.omega, dtype=float)[:, :2])
    source = str(getattr(log, "source", "") or "") or f"logs[{k}]"
    if opts.f_gr is not None:
        try:
            check_cutoff(opts.f_gr, (t.size - 1) / (t[-1] - t[0]), opts.order)
        except InputError as exc:
            raise InputError(f"{source}: {exc}") from None
    return SimpleNamespace(t=t, omega=omega, source=source)


def default_chunk(samples: int, pairs: int, workers: int | None) -> int:
    """Pairs per Dask task: about :data:`CHUNK_SAMPLES` of planning, yet at least four
    chunks per worker (``workers`` None: no such bound, a scheduler's workers unknown)."""
    chunk = max(1, math.ceil(CHUNK_SAMPLES / max(samples, 1)))
    if workers:
        chunk = min(chunk, max(1, pairs // (4 * workers)))
    return chunk


def _workers(cluster) -> int | None:
    """The workers of ``cluster`` (a Cluster, a Runner or None), None for a scheduler's."""
    c = cluster.cluster if isinstance(cluster, Runner) else (cluster or Cluster())
    if c.scheduler is not None:
        return None
    return max(1, c.workers) if c.workers is not None else default_workers()


def sweep_inputs(logs, options: PlanOptions | None = None) -> SweepInputs:
    """What every pair of a sweep of ``logs`` shares (each worker receives it once),
    checked: the options (default ``PlanOptions()``) and each log's length and rate."""
    logs = list(logs)
    if not logs:
        raise InputError("a design sweep needs logs; got none")
    opts = options if options is not None else PlanOptions()
    if not isinstance(opts, PlanOptions):
        raise InputError(f"options must be a PlanOptions, got {type(opts).__name__}")
    plan_options(**dataclasses.asdict(opts))  # refused here, not in every task
    shared_logs = tuple(_shared_log(lg, k, opts) for k, lg in enumerate(logs))
    return SweepInputs(shared_logs, opts, uuid.uuid4().hex)


def sweep_tasks(designs, n_logs: int) -> list[tuple[int, dict, int]]:
    """The tasks of a sweep: (design index, its dictionary form, log index) for every
    pair, design-major; a design's pairs share one dict (pickled once per chunk)."""
    if not designs:
        raise InputError("a design sweep needs designs; got none")
    for k, m in enumerate(designs):
        check_mechanism(m, f"designs[{k}]")
    dicts = [m.to_dict() for m in designs]
    return [(i, d, j) for i, d in enumerate(dicts) for j in range(n_logs)]


def design_sweep(
    designs,
    logs,
    *,
    options: PlanOptions | None = None,
    cluster: Cluster | Runner | None = None,
    chunk: int | None = None,
    progress: bool = False,
) -> DesignSweep:
    """Plan every design on every log; the key figures of each (design, log) pair.

    Parameters
    ----------
    designs : sequence of Mechanism
        The designs (each sent to the workers in its dictionary form).
    logs : sequence of CabLog
        The logs (any objects with ``t`` (n,) [s], ``omega`` (n, 2 or 3) [rad/s] and
        ``source``); shared once per worker.
    options : PlanOptions, optional
        The planner's settings for every pair; default ``PlanOptions()`` (f_gr 7 Hz,
        zero-phase, washout, ``on_limit="report"``).
    cluster : Cluster or Runner, optional
        Where to run (:mod:`loadersim.studies.cluster`): a :class:`Cluster` (default
        ``Cluster()``: an embedded local cluster, one worker per core) or an open
        :class:`Runner` (its cluster kept for other rounds).
    chunk : int, optional
        Pairs per Dask task; default :func:`default_chunk` (about 50 ms of work).
    progress : bool
        Show the progress (pairs) on standard error.

    Returns
    -------
    DesignSweep
        One row per pair, design-major: designs[0] on every log, then designs[1], ...
    """
    designs = list(designs)
    shared = sweep_inputs(logs, options)
    tasks = sweep_tasks(designs, len(shared.logs))
    if chunk is None:
        samples = round(np.mean([lg.t.size for lg in shared.logs]))
        chunk = default_chunk(samples, len(tasks), _workers(cluster))
    runner = cluster if isinstance(cluster, Runner) else None
    rows = _run(runner, cluster, tasks, shared, chunk, progress)
    values = np.empty((len(tasks), len(COLUMNS)))
    values[:, 0] = [i for i, _, _ in tasks]
    values[:, 1] = [j for _, _, j in tasks]
    values[:, 2:] = [r[0] for r in rows] if rows else np.empty((0, len(FIGURES)))
    errors = {(i, j): r[1] for (i, _, j), r in zip(tasks, rows, strict=True) if r[1]}
    where = (runner.cluster if runner else cluster or Cluster()).describe()
    return DesignSweep(
        values=values,
        errors=errors,
        designs=tuple(m.name for m in designs),
        logs=tuple(_log_record(lg) for lg in shared.logs),
        options=shared.options,
        where=where,
    )


def _run(runner, cluster, tasks, shared, chunk, progress) -> list:
    """The rows of ``tasks``: on the open ``runner``, else on ``cluster`` (run_tasks)."""
    desc = "design sweep"
    if runner is None:
        return run_tasks(plan_pair, tasks, shared=shared, cluster=cluster, chunk=chunk,
                         desc=desc, unit="pair", progress=progress)  # fmt: skip
    from .._core._progress import Stage

    with Stage(desc, total=len(tasks), unit="pair", enabled=progress) as stage:
        return runner.map(plan_pair, tasks, shared=shared, chunk=chunk, stage=stage)


def _log_record(lg) -> dict:
    return {
        "source": lg.source,
        "samples": int(lg.t.size),
        "duration_s": float(lg.t[-1] - lg.t[0]),
    }
