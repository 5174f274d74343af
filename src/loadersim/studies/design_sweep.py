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
its figures NaN, the planner's message kept (:meth:`DesignSweep.summary`). docs/studies.md.
"""

from __future__ import annotations

import dataclasses
import math
import uuid
from dataclasses import dataclass
from types import SimpleNamespace
from typing import ClassVar

import numpy as np

from .._core._checks import check_cutoff, check_mechanism
from ..errors import InputError, WorkspaceError
from ..mechanism.geometry import Mechanism
from ..output.figures import plot_kind
from ..planning.metrics import pearson_matrix, power_stats
from ..planning.options import PlanOptions, plan_options
from ..planning.planner import check_log_length, plan
from .cluster import Cluster, Runner, default_workers, run_tasks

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

#: The figures of each pair with their units ("1": a ratio or a count).
UNITS = {
    "within_limits": "1", "outside_strokes": "1", "violations": "1", "scale": "1",
    "peak_force_1": "N", "peak_force_4": "N",
    "median_abs_power_1": "W", "median_abs_power_4": "W", "median_abs_power": "W",
    "rms_power_1": "W", "rms_power_4": "W", "peak_abs_power_1": "W", "peak_abs_power_4": "W",
    "peak_speed_1": "m/s", "peak_speed_4": "m/s", "stroke_used_1": "m", "stroke_used_4": "m",
    "force_use": "1", "speed_use": "1", "stroke_use": "1",
    "p1_paper": "1", "p4_paper": "1", "p_roll_sd4": "1", "p_pitch_sd1": "1",
}  # fmt: skip
#: The figures of a pair, in the table's order.
FIGURES = tuple(UNITS)
#: The table's numeric columns: the design's and the log's index, then :data:`FIGURES`.
COLUMNS = ("design", "log", *FIGURES)
#: Samples of planning a chunk should hold by default: about 50 ms of work at the
#: measured ~1 us a sample, against the ~1-3 ms a Dask task costs (docs/studies.md).
CHUNK_SAMPLES = 50_000
#: The heat maps of :meth:`DesignSweep.plot`: kind -> (column, what it shows).
HEATMAPS = {
    "force": ("force_use", "peak |F| / force limit"),
    "speed": ("speed_use", "peak |s_dot| / speed limit"),
    "stroke": ("stroke_use", "stroke used / stroke"),
    "power": ("median_abs_power", "median |N|, actuators 1 + 4 [W]"),
    "violations": ("violations", "violations (speed, force)"),
}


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


# ---------------------------------------------------------------------- the result


@dataclass(frozen=True, eq=False)
class DesignSweep:
    """The figures of every (design, log) pair of a design sweep.

    Attributes
    ----------
    values : ndarray, shape (pairs, len(COLUMNS))
        One row per pair, design-major (designs[0] on every log, then designs[1], ...):
        the :data:`COLUMNS`, ``design`` and ``log`` (the indices) and :data:`FIGURES`
        (SI units, :data:`UNITS`).
    errors : dict of (int, int) to str
        The planner's message for each (design, log) pair outside the strokes.
    designs : tuple of str
        The designs' names, by index.
    logs : tuple of dict
        Each log's ``source``, ``samples`` and ``duration_s`` [s], by index.
    options : PlanOptions
        The planner's settings.
    where : str
        Where the pairs ran (:meth:`Cluster.describe`).

    Its figures are heat maps of one figure by design and log (:data:`PLOT_KINDS`).
    """

    PLOT_KINDS: ClassVar[tuple[str, ...]] = tuple(HEATMAPS)
    #: The numeric columns of the table (``design_sweep.csv``).
    COLUMNS: ClassVar[tuple[str, ...]] = COLUMNS

    values: np.ndarray
    errors: dict
    designs: tuple
    logs: tuple
    options: PlanOptions
    where: str = ""

    @property
    def table(self) -> list[dict]:
        """The rows as dicts: :data:`COLUMNS` (floats; ``design`` and ``log`` as ints)
        and ``error`` ("" or the planner's message)."""
        rows = []
        for v in self.values.tolist():
            r = dict(zip(COLUMNS, v, strict=True))
            r["design"], r["log"] = int(r["design"]), int(r["log"])
            rows.append(r | {"error": self.errors.get((r["design"], r["log"]), "")})
        return rows

    def array(self, columns=COLUMNS) -> np.ndarray:
        """The table's numeric ``columns``, shape (pairs, len(columns))."""
        unknown = [c for c in columns if c not in COLUMNS]
        if unknown:
            raise InputError(f"unknown column {unknown[0]!r}; give some of {', '.join(COLUMNS)}")
        return self.values[:, [COLUMNS.index(c) for c in columns]]

    def figure(self, name: str) -> np.ndarray:
        """One of :data:`FIGURES` by design and log, shape (designs, logs)."""
        if name not in UNITS:
            raise InputError(f"unknown figure {name!r}; give one of {', '.join(FIGURES)}")
        return self.array((name,)).reshape(len(self.designs), len(self.logs))

    def summary(self) -> dict:
        """The sweep as a JSON-ready dict: inputs, counts and each design's worst case
        over the logs (the table itself is the CSV's)."""
        within = self.figure("within_limits")
        out = self.figure("outside_strokes")
        worst = {k: self.figure(k) for k in ("force_use", "speed_use", "stroke_use",
                                              "median_abs_power")}  # fmt: skip
        per_design = []
        for i, name in enumerate(self.designs):
            worst_i = {f"worst_{k}": _nanmax(v[i]) for k, v in worst.items()}
            per_design.append({"index": i, "name": name,
                               "logs_within_limits": int(within[i].sum()),
                               "logs_outside_strokes": int(out[i].sum()), **worst_i})  # fmt: skip
        return {
            "study": "design sweep",
            "where": self.where,
            "options": self.options.as_dict(),
            "designs": [{"index": i, "name": n} for i, n in enumerate(self.designs)],
            "logs": [{"index": j, **lg} for j, lg in enumerate(self.logs)],
            "pairs": len(self.table),
            "pairs_within_limits": int(within.sum()),
            "pairs_outside_strokes": int(out.sum()),
            "fit_every_log": [
                d["index"] for d in per_design if d["logs_within_limits"] == len(self.logs)
            ],
            "per_design": per_design,
            "outside_strokes": [
                {"design": i, "log": j, "message": m} for (i, j), m in sorted(self.errors.items())
            ],
            "units": UNITS,
        }

    def plot(self, kind: str | None = None, *, ax=None, **options):
        """A heat map of one figure by design (rows) and log (columns); kinds
        :data:`PLOT_KINDS` ("force", "speed", "stroke": the share of the limit;
        "power": median |N| summed [W]; "violations"). Options: ``annotate`` (bool,
        the values in the cells; default when at most 400 cells)."""
        from ..output.sweep_plots import plot_heatmap

        kind, ax = plot_kind("DesignSweep", self.PLOT_KINDS, self.PLOT_KINDS, kind, ax)
        column, label = HEATMAPS[kind]
        unknown = set(options) - {"annotate"}
        if unknown:
            raise InputError(f"DesignSweep.plot takes annotate only; got {', '.join(unknown)}")
        return plot_heatmap(
            self.figure(column),
            rows=[f"{i}: {n}" for i, n in enumerate(self.designs)],
            columns=[f"log {j}" for j in range(len(self.logs))],
            label=label,
            title=f"design sweep: {label}" + (", larger actuator" if "_use" in column else ""),
            limit=1.0 if column.endswith("_use") else None,
            ax=ax,
            **options,
        )

    def write(self, directory) -> list:
        """Write ``design_sweep.csv`` (:data:`COLUMNS`), ``summary.json`` and one PNG per
        kind into ``directory`` (created if missing); returns the paths written."""
        from ..output.results import save_design_sweep

        return save_design_sweep(self, directory, self.summary())


def _nanmax(a) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.nanmax(a)) if np.isfinite(a).any() else math.nan
