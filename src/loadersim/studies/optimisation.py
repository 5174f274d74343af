"""The result of a geometry optimisation: every evaluated design, the Pareto set, the best.

:class:`Optimisation` is what :func:`loadersim.studies.optimise.optimise` returns: the
records of every design it evaluated (parameters, measures, constraints, score), the
Pareto set of the feasible ones in peak force and median power, the best design (the
feasible one of the lowest objective) as a :class:`~loadersim.mechanism.geometry.
Mechanism` with its chosen actuators, its improvement on the base design, the figures
(:meth:`Optimisation.plot`) and the files (:meth:`Optimisation.write`).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..output.design_plots import DESIGN_KINDS, plot_design_study
from .design_family import PARAMETERS

__all__ = ["COLUMNS", "Optimisation", "pareto_front"]

#: The columns of ``evaluations.csv`` and ``pareto.csv``, in order (SI units).
COLUMNS = (
    "index", "generation", *PARAMETERS, "feasible", "score", "objective", "violation",
    "peak_force_N", "median_power_W", "peak_F_N_1", "peak_F_N_4", "median_N_W_1",
    "median_N_W_4", "peak_N_W_1", "peak_N_W_4", "min_sine", "coverage_margin",
    "actuator_1", "actuator_4", "refused",
)  # fmt: skip
#: The figures of :meth:`Optimisation.plot`, written as ``<kind>.png``.
FIGURE_DPI = 110


def pareto_front(records) -> list[dict]:
    """The feasible records no other feasible record dominates in (peak_force_N,
    median_power_W) (lower is better in both), by increasing peak force."""
    feas = sorted(
        (r for r in records if r["feasible"]),
        key=lambda r: (r["peak_force_N"], r["median_power_W"]),
    )
    front, best_power = [], np.inf
    for r in feas:
        if r["median_power_W"] < best_power:
            front.append(r)
            best_power = r["median_power_W"]
    return front


def _ratio(new: float, old: float) -> float:
    return float(1.0 - new / old)


@dataclass(frozen=True, eq=False)
class Optimisation:
    """A geometry optimisation's result (module docstring).

    Attributes
    ----------
    records : list of dict
        Every evaluated design, keys :data:`COLUMNS` (``actuator_1``/``_4`` as names).
    pareto : list of dict
        :func:`pareto_front` of the records.
    best : Mechanism or None
        The feasible design of the lowest objective, with its chosen actuators (None if
        no design was feasible).
    base : Mechanism
        The design the family was built around.
    best_record, base_record : dict or None
        Their records (the base design is evaluated like every other).
    problem : Problem
        The family, logs, criteria and catalogue.
    settings : dict
        The optimiser's settings, where it ran, how long it took [s].
    """

    PLOT_KINDS: ClassVar[tuple[str, ...]] = DESIGN_KINDS

    records: list
    pareto: list
    best: Any
    base: Any
    best_record: dict | None
    base_record: dict | None
    problem: Any
    settings: dict

    @classmethod
    def of(cls, problem, records: list, settings: dict) -> Optimisation:
        """The result of ``records`` (the optimiser's evaluations) of ``problem``."""
        named = [
            {**r, "actuator_1": problem.actuator_name(r["actuator_1"]),
             "actuator_4": problem.actuator_name(r["actuator_4"])}
            for r in records
        ]  # fmt: skip
        values = problem.family.values
        base_rec = next(
            (r for r in named if np.array_equal([r[n] for n in PARAMETERS], values)), None
        )
        feas = [i for i, r in enumerate(records) if r["feasible"]]
        best, best_rec = None, None
        if feas:
            k = min(feas, key=lambda i: (records[i]["objective"], i))
            raw, best_rec = records[k], named[k]
            best = problem.family.design_from(
                [raw[n] for n in PARAMETERS],
                limits=problem.limits((raw["actuator_1"], raw["actuator_4"])),
                name="optimised",
            )
            best = _described(best, problem, best_rec)
        return cls(
            records=named,
            pareto=pareto_front(named),
            best=best,
            base=problem.family.base,
            best_record=best_rec,
            base_record=base_rec,
            problem=problem,
            settings=settings,
        )

    def improvement(self) -> dict:
        """The best design against the base design on the optimisation's logs: 1 - new/old
        of the objective, the peak force and the median power ({} without both)."""
        b, o = self.best_record, self.base_record
        if b is None or o is None:
            return {}
        return {
            "objective": _ratio(b["objective"], o["objective"]),
            "peak_force": _ratio(b["peak_force_N"], o["peak_force_N"]),
            "median_power": _ratio(b["median_power_W"], o["median_power_W"]),
        }

    def summary(self) -> dict:
        """The optimisation as a JSON-ready dict (settings, family, criteria, the base and
        best records, the improvement, counts)."""
        p = self.problem
        crit = p.criteria
        return {
            "base_design": self.base.name,
            "logs": [str(getattr(lg, "source", "")) for lg in p.logs],
            "parameters_m": {
                n: {"base": float(v), "bounds": [float(lo), float(hi)]}
                for n, v, (lo, hi) in zip(PARAMETERS, p.family.values, p.family.bounds, strict=True)
            },
            "criteria": {
                "margin": crit.margin,
                "min_singularity": crit.min_singularity,
                "weights_force_power": list(crit.weights),
                "catalogue": None if p.catalogue is None else p.catalogue.source,
            },
            "norms": dict(p.norms),
            "optimiser": dict(self.settings),
            "evaluations": len(self.records),
            "feasible": sum(1 for r in self.records if r["feasible"]),
            "refused": sum(1 for r in self.records if r["refused"]),
            "pareto_size": len(self.pareto),
            "base": self.base_record,
            "best": self.best_record,
            "improvement": self.improvement(),
        }

    def plot(self, kind: str | None = None, *, ax=None, **options):
        """The figures (:func:`loadersim.output.design_plots.plot_design_study`): "pareto"
        (peak force against median power of every evaluated design, the Pareto set, the
        base and the best design marked) or "geometry" (the best design's joints against
        the base design's, in the four-bar's plane and from the side)."""
        return plot_design_study(self, kind, ax=ax, **options)

    def write(self, directory) -> list[str]:
        """Write ``best.toml`` (when a design was feasible), ``evaluations.csv``,
        ``pareto.csv``, ``summary.json`` and the figures into the existing ``directory``;
        returns the names written."""
        from ..output.results import save_figures, write_summary

        d = Path(directory)
        names = []
        if self.best is not None:
            self.best.to_toml(d / "best.toml")
            names.append("best.toml")
        for name, rows in (("evaluations.csv", self.records), ("pareto.csv", self.pareto)):
            _write_rows(d / name, rows)
            names.append(name)
        write_summary(d, self.summary())
        names.append("summary.json")
        figs = save_figures(self, d, dpi=FIGURE_DPI)
        return [*names, *(f.name for f in figs)]


def _described(best, problem, rec):
    """``best`` with a description of where it comes from."""
    from dataclasses import replace

    text = (
        f"optimised from {problem.family.base.name!r} by loadersim optimise "
        f"(docs/optimise.md): objective {rec['objective']:.4f} of the base design's 1; "
        f"actuators {rec['actuator_1']} and {rec['actuator_4']}"
    )
    return replace(best, description=text)


def _write_rows(path: Path, rows) -> None:
    """The records as CSV: :data:`COLUMNS`, numbers as Python's shortest round trip."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([int(r[c]) if c == "feasible" else r[c] for c in COLUMNS])
