"""Tolerance analysis of the as-built mechanism (issue 17): a Monte Carlo over assemblies.

Each log is planned once on the nominal design (:func:`loadersim.planning.planner.plan`,
its default options, f_gr = 7 Hz); the nominal controller commands that plan's actuator
lengths, rates and accelerations. Each Monte Carlo sample is one as-built assembly:
its deviations drawn from the tolerance specification by the sample's own generator
``np.random.default_rng([seed, i])``, the mechanism built by
:meth:`Assembly.with_deviations`, its true pose and loads solved along every log and
compared with the nominal assembly's (:mod:`loadersim.studies.tolerance_metrics`).
The sensitivities are least-squares slopes of the signed outputs on the deviations
(:mod:`loadersim.studies.sensitivity`). docs/tolerance.md.

The samples are the tasks of :func:`loadersim.studies.cluster.run_tasks`, one sample
(over all logs) per task: the logs' plans and nominal solutions are shared (sent to
each worker once), a task's own argument is ``(seed, i)`` and its result a few hundred
numbers, so the results are the same bit for bit wherever the tasks run.
"""

from __future__ import annotations

import csv
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from .._core._checks import check_mechanism, check_seed
from ..errors import InputError
from .sensitivity import SENSITIVITY_COLUMNS, sensitivities
from .tolerance_file import ToleranceSpec
from .tolerance_metrics import (
    METRICS,
    SIGNED_METRICS,
    NominalLog,
    log_metrics,
    nominal_log,
    orientation_angle,
)

__all__ = ["ToleranceStudy", "column_name", "tolerance_study"]

#: The study's files (``ToleranceStudy.write``), in the order written.
FILES = ("samples.csv", "sensitivities.csv", "summary.json", "orientation.png", "sensitivity.png")


def column_name(dimension: str, unit: str) -> str:
    """The samples table's column of a dimension's deviation: ``A1.x`` -> ``dev_A1_x_m``."""
    return f"dev_{dimension.replace('.', '_')}_{unit}"


class _Shared:
    """What every task needs: sent to each worker once.

    The design travels as its dictionary form (half the bytes of the pickled
    ``Mechanism``, which carries its closed form's constants too) and is rebuilt once
    per process, on first use.
    """

    def __init__(self, design: dict, spec: ToleranceSpec, logs: tuple[NominalLog, ...]):
        self.design, self.spec, self.logs = design, spec, logs
        self._mech = None

    def __getstate__(self) -> dict:
        return {"design": self.design, "spec": self.spec, "logs": self.logs}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state)

    @property
    def mech(self):
        """The design, built from :attr:`design` (the same on every worker)."""
        if self._mech is None:
            from ..mechanism.geometry import Mechanism

            self._mech = Mechanism.from_dict(self.design)
        return self._mech


def _sample(shared: _Shared, task) -> tuple[np.ndarray, list[dict]]:
    """One Monte Carlo sample: its deviations (d,) and its figures on each log."""
    from ..mechanism.assembly import Assembly

    seed, i = task
    x = shared.spec.sample(np.random.default_rng([seed, i]))
    points, axes = shared.spec.deviation_maps(x)
    asm = Assembly.with_deviations(shared.mech, points=points, axes=axes)
    return x, [log_metrics(asm, nom) for nom in shared.logs]


def _rotation(q) -> np.ndarray:
    """R = Rx(roll) Ry(pitch) of angles (n, 2), shape (n, 3, 3) (the project's convention)."""
    cr, sr, cp, sp = np.cos(q[:, 0]), np.sin(q[:, 0]), np.cos(q[:, 1]), np.sin(q[:, 1])
    z = np.zeros_like(cr)
    return np.stack([np.stack([cp, z, sp], -1), np.stack([sr * sp, cr, -sr * cp], -1),
                     np.stack([-cr * sp, sr, cr * cp], -1)], -2)  # fmt: skip


def _stats(v: np.ndarray) -> dict:
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"mean": None, "std": None, "min": None, "p95": None, "max": None}
    return {"mean": float(v.mean()), "std": float(v.std()), "min": float(v.min()),
            "p95": float(np.percentile(v, 95)), "max": float(v.max())}  # fmt: skip


@dataclass(frozen=True, eq=False)
class ToleranceStudy:
    """The result of :func:`tolerance_study`.

    Attributes
    ----------
    spec : ToleranceSpec
    logs : tuple of str
        The logs' sources, in order (the samples table's ``log`` is the index).
    seed : int
    samples : dict of str to ndarray, shape (m * len(logs),)
        One row per sample and log (sample-major): ``sample``, ``log``, the deviations
        ``dev_<joint>_<coord>_m`` / ``dev_<hinge>_rot_<y|z>_rad``, and the figures
        :data:`~loadersim.studies.tolerance_metrics.METRICS` (units in the names; the
        flags 0/1).
    sensitivities : list of dict
        Per log, output and toleranced dimension (:func:`~loadersim.studies.sensitivity.
        sensitivities`, with ``log``), the outputs :data:`SIGNED_METRICS`.
    nominal : list of dict
        Per log: the nominal assembly's peak loads [N], angle ranges [rad], largest
        condition number and its largest angle from the plan's closed form [rad].
    where : str
        Where the tasks ran (:meth:`Cluster.describe`).
    transfer_bytes : dict
        Pickled sizes: ``shared`` (sent once per worker), ``task`` and ``result`` (per task).
    """

    PLOT_KINDS: ClassVar[tuple[str, ...]] = ("orientation", "sensitivity")

    spec: ToleranceSpec
    logs: tuple
    seed: int
    samples: dict
    sensitivities: list
    nominal: list
    where: str = ""
    transfer_bytes: dict | None = None

    @property
    def n_samples(self) -> int:
        """Monte Carlo samples (assemblies)."""
        return len(self.samples["sample"]) // max(len(self.logs), 1)

    def of_log(self, k: int) -> dict:
        """The samples table's rows of log ``k``, by column."""
        rows = self.samples["log"] == k
        return {c: v[rows] for c, v in self.samples.items()}

    def summary(self) -> dict:
        """The study as a JSON-ready dict (units in the keys): per log the statistics of
        every figure over the samples, the counts of unassembled and passive-constraint
        assemblies, and each output's three most important tolerances."""
        per_log = []
        for k, name in enumerate(self.logs):
            t = self.of_log(k)
            top = {}
            for r in self.sensitivities:
                if r["log"] == k and r["rank"] <= 3:
                    top.setdefault(r["output"], []).append(
                        {c: r[c] for c in ("dimension", "effect", "slope", "rank")}
                    )
            per_log.append({
                "log": name,
                "nominal": self.nominal[k],
                "unassembled_count": int(np.nansum(t["unassembled"])),
                "passive_constraint_count": int(np.nansum(t["passive_constraint"])),
                "figures": {m: _stats(t[m]) for m in METRICS[:-2]},
                "most_important_tolerances": {o: sorted(v, key=lambda r: r["rank"])
                                              for o, v in top.items()},
            })  # fmt: skip
        method = sorted({r["method"] for r in self.sensitivities})
        return {
            "tolerances": self.spec.to_dict(),
            "tolerance_file": self.spec.name,
            "samples": self.n_samples,
            "seed": self.seed,
            "ran_on": self.where,
            "transfer_bytes": self.transfer_bytes or {},
            "sensitivity_fit": ", ".join(method),
            "logs": per_log,
        }

    def plot(self, kind: str | None = None, *, ax=None, **options):
        """``"orientation"``: histogram of each sample's largest orientation error per
        log; ``"sensitivity"``: bar chart of the effects of the tolerances on one output
        (options ``output`` (default "C4_peak_change"), ``log`` (index, 0), ``top`` (12))."""
        from ..output.figures import plot_kind
        from ..output.study_plots import plot_orientation_errors, plot_sensitivities

        kind, ax = plot_kind("ToleranceStudy", self.PLOT_KINDS, self.PLOT_KINDS, kind, ax)
        if kind == "orientation":
            if options:
                raise InputError(f"plot('orientation') takes no options; got {', '.join(options)}")
            errors = [self.of_log(k)["orientation_error_max_rad"] for k in range(len(self.logs))]
            return plot_orientation_errors(errors, self.logs, ax=ax)
        bad = sorted(set(options) - {"output", "log", "top"})
        if bad:
            raise InputError(
                f"plot('sensitivity'): unknown option {bad[0]!r}; give output, log, top"
            )
        output = options.get("output", "C4_peak_change")
        k = int(options.get("log", 0))
        if output not in SIGNED_METRICS or not 0 <= k < len(self.logs):
            raise InputError(
                f"plot('sensitivity'): output {output!r}, log {k}: give an output of "
                f"{', '.join(SIGNED_METRICS)} and a log index below {len(self.logs)}"
            )
        rows = [r for r in self.sensitivities if r["log"] == k and r["output"] == output]
        title = f"{output}: {self.logs[k]}"
        return plot_sensitivities(rows, title, top=int(options.get("top", 12)), ax=ax)

    def write(self, directory) -> list[Path]:
        """Write :data:`FILES` into the existing ``directory``; returns their paths."""
        from .._core._csv import write_columns
        from ..output.figures import close
        from ..output.results import write_summary

        d = Path(directory)
        with open(d / FILES[0], "wb") as f:
            write_columns(f, self.samples, comment=f"tolerance study, seed {self.seed}")
        with open(d / FILES[1], "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["log", *SENSITIVITY_COLUMNS])
            for r in self.sensitivities:
                w.writerow([r["log"], *(repr(r[c]) if isinstance(r[c], float) else r[c]
                                        for c in SENSITIVITY_COLUMNS)])  # fmt: skip
        write_summary(d, self.summary(), newline=True)
        for name, kind in zip(FILES[3:], self.PLOT_KINDS, strict=True):
            fig = self.plot(kind)
            try:
                fig.savefig(d / name, dpi=100)
            finally:
                close(fig)
        return [d / n for n in FILES]


def _nominal_record(nom: NominalLog, plan) -> dict:
    return {
        "peak_load_n": dict(nom.peaks),
        "roll_range_rad": float(np.ptp(nom.roll)),
        "pitch_range_rad": float(np.ptp(nom.pitch)),
        "condition_max": nom.condition_max,
        "samples_in_time": int(nom.s.shape[0]),
        # the loop-closure solver's nominal against the plan's closed form
        "solver_vs_closed_form_rad": float(
            np.max(orientation_angle(nom.R, _rotation(np.asarray(plan.q))))
        ),
    }


def _check(mech, spec, logs, samples, seed) -> list:
    check_mechanism(mech)
    if not isinstance(spec, ToleranceSpec):
        raise InputError(
            f"spec must be a ToleranceSpec (load_tolerances), got {type(spec).__name__}"
        )
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 1:
        raise InputError(f"samples must be a whole number >= 1, got {samples!r}")
    check_seed(seed)
    logs = list(logs) if isinstance(logs, list | tuple) else [logs]
    if not logs:
        raise InputError("give at least one log")
    return logs


def tolerance_study(
    mech, spec, logs, *, samples: int, seed: int, cluster=None, progress: bool = False
) -> ToleranceStudy:
    """Monte Carlo tolerance analysis of ``mech`` as built to ``spec`` along ``logs``.

    Parameters
    ----------
    mech : Mechanism
        The nominal design (massless, frictionless links: the as-built model's).
    spec : ToleranceSpec
        The tolerances (:func:`~loadersim.studies.tolerance_file.load_tolerances`).
    logs : CabLog or sequence of CabLog
        Planned on the nominal design at f_gr = 7 Hz, default options.
    samples : int
        Assemblies to draw (>= 1).
    seed : int
        Sample i draws from ``np.random.default_rng([seed, i])``.
    cluster : Cluster, optional
        Where the samples run (:class:`~loadersim.studies.cluster.Cluster`); default
        one worker process per core.
    progress : bool
        Show the stages' progress on standard error.

    Returns
    -------
    ToleranceStudy

    Raises
    ------
    InputError, DesignError, WorkspaceError
        A bad argument; a design the as-built model does not take (link masses,
        friction); a plan outside the strokes (``plan``'s ``on_limit="report"``).
    """
    from .._core._progress import Stage
    from ..planning.planner import plan
    from .cluster import Cluster, run_tasks

    logs = _check(mech, spec, logs, samples, seed)
    cluster = Cluster() if cluster is None else cluster
    shared = _Shared(mech.to_dict(), spec, ())
    mech = shared.mech  # what the tasks build: the nominal is solved on the same design
    noms, records = [], []
    with Stage("tolerance study: plans", total=len(logs), unit="log", enabled=progress) as st:
        for k, log in enumerate(logs):
            p = plan(mech, log)
            name = str(getattr(log, "source", "") or f"log {k}")
            noms.append(nominal_log(mech, name, p.s, p.sd, p.sdd))
            records.append(_nominal_record(noms[-1], p))
            st.update()
    shared.logs = tuple(noms)
    tasks = [(int(seed), i) for i in range(int(samples))]
    results = run_tasks(_sample, tasks, shared=shared, cluster=cluster,
                        desc="tolerance study", unit="sample", progress=progress)  # fmt: skip
    transfer = {"shared": len(pickle.dumps(shared)), "task": len(pickle.dumps(tasks[0])),
                "result": len(pickle.dumps(results[0]))}  # fmt: skip
    return _assemble(spec, [n.name for n in noms], int(seed), results, records, cluster, transfer)


def _assemble(spec, names, seed, results, records, cluster, transfer) -> ToleranceStudy:
    """The study's tables from the tasks' results."""
    nl = len(names)
    x = np.array([r[0] for r in results])  # (m, d)
    cols = {"sample": np.repeat(np.arange(len(results), dtype=float), nl),
            "log": np.tile(np.arange(nl, dtype=float), len(results))}  # fmt: skip
    for j, t in enumerate(spec.tolerances):
        cols[column_name(t.name, t.unit)] = np.repeat(x[:, j], nl)
    for m in METRICS:
        cols[m] = np.array([fig[m] for r in results for fig in r[1]])
    rows = []
    for k in range(nl):
        outputs = {o: np.array([r[1][k][o] for r in results]) for o in SIGNED_METRICS}
        for row in sensitivities(x, outputs, spec.deviations, spec.names):
            rows.append({"log": k, **row})
    return ToleranceStudy(spec=spec, logs=tuple(names), seed=seed, samples=cols,
                          sensitivities=rows, nominal=records, where=cluster.describe(),
                          transfer_bytes=transfer)  # fmt: skip
