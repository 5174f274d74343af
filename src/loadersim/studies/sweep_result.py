"""The result of a design sweep: :class:`DesignSweep`, its columns, summary and heat maps.

One row per (design, log) pair of :func:`loadersim.studies.design_sweep.design_sweep`:
the figures :data:`FIGURES` in SI units (:data:`UNITS`). docs/studies.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import InputError
from ..output.figures import plot_kind
from ..planning.options import PlanOptions

__all__ = ["COLUMNS", "FIGURES", "HEATMAPS", "UNITS", "DesignSweep"]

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
#: The heat maps of :meth:`DesignSweep.plot`: kind -> (column, what it shows).
HEATMAPS = {
    "force": ("force_use", "peak |F| / force limit"),
    "speed": ("speed_use", "peak |s_dot| / speed limit"),
    "stroke": ("stroke_use", "stroke used / stroke"),
    "power": ("median_abs_power", "median |N|, actuators 1 + 4 [W]"),
    "violations": ("violations", "violations (speed, force)"),
}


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
