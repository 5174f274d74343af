"""The block planner's output: ``plan.csv`` as its blocks come, the summary, the figures.

:class:`PlanOutput` is the sink of :func:`loadersim.planning.blockplan.plan_to_directory`'s
blocks: it writes each block's rows to ``plan.csv`` with the header of
:func:`loadersim.output.results.write_plan_csv`, adds them to the one-pass statistics
(:class:`loadersim.planning.blockstats.PlanStats`) and keeps the figures' samples
(:class:`~loadersim.planning.blockstats.Decimated`); at the end it writes
``summary.json`` and draws the figures through the same writers as :meth:`Plan.save`,
so the files are those of the whole-log plan. On a failure it removes what it wrote.
"""

from __future__ import annotations

from pathlib import Path

from .._core._csv import RowWriter, write_header
from ..output.results import plan_csv_comment, write_summary
from .blockstats import Decimated, PlanStats
from .metrics import metrics_summary
from .result import PLAN_FIGURES, Plan

__all__ = ["PlanOutput"]


class PlanOutput:
    """The sink of the plan's blocks: plan.csv as it comes, the statistics, the figures'
    samples; :meth:`finish` writes summary.json and the figures.

    Parameters
    ----------
    directory : Path
        The result directory (plan.csv is opened there at once).
    job : object
        The block plan's job (:mod:`loadersim.planning.blockplan`): its source and its
        number of samples.
    opts : PlanOptions
        The plan's options (for the summary).
    plots : bool
        Whether :meth:`finish` draws the figures.
    """

    def __init__(self, directory: Path, job, opts, plots: bool) -> None:
        self.d, self.job, self.opts, self.plots = directory, job, opts, plots
        self.stats = PlanStats(job)
        self.sample = Decimated(job.n)
        self.scale = 1.0
        self._written = ["plan.csv"]
        self._f = open(directory / "plan.csv", "wb")  # closed in finish() or abort()
        self._rows = None

    def add(self, start: int, p: Plan) -> None:
        cols = p.columns()
        if self._rows is None:
            write_header(self._f, cols, plan_csv_comment(self.job.src.source))
            self._rows = RowWriter(self._f)
        self._rows.write(cols)
        self.stats.add(start, p)
        self.sample.add(start, p)

    def finish(self, baseline_power: dict | None) -> dict:
        """Complete plan.csv, draw the figures, write and return the summary."""
        self._rows.close()
        self._f.close()
        job, st = self.job, self.stats
        st.scale = self.scale
        p = self.sample.plan(job.mech, self.opts, self.scale, st.violations.result(), job.src)
        if self.plots:
            self._written += [name for name, _ in PLAN_FIGURES]
            p.save_figures(self.d)
        metrics = metrics_summary(
            p,
            samples=job.n,
            fs=job.fs,
            duration_s=job.duration,
            pearson=st.pearson(),
            power=st.summary(),
            extremes=st.ext,
            fidelity=st.fidelity(),
            baseline_power=baseline_power,
        )
        summary = p.summary(metrics, self.plots)
        self._written.append("summary.json")
        write_summary(self.d, summary)
        return summary

    def abort(self) -> None:
        """Drop what was written."""
        if self._rows is not None:
            self._rows.abort()
        self._f.close()
        for name in self._written:
            (self.d / name).unlink(missing_ok=True)
