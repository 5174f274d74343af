"""Geometry optimisation over a set of logs (docs/optimise.md).

SciPy's differential evolution searches the design family
(:mod:`loadersim.studies.design_family`) for the design that minimises the objective
of :mod:`loadersim.studies.design_score` (peak force and median power, normalised by
the base design's on the same logs) under three constraints:

* the strokes reach the box of the logs' roll and pitch ranges times ``margin``
  (the workspace covers them);
* the distance to singular configurations over that box (the smallest sine of
  :func:`~loadersim.studies.design_score.min_sine`) is at least ``min_singularity``;
* each actuator's lengths, peak speed and peak force fit an actuator of the catalogue
  (the first that fits is taken), or the base design's limits without a catalogue.

A design that breaks a constraint is penalised: its score is ``objective + 1 + 10 *
violation`` (the violation's terms are each dimensionless: the box's unassembled
fraction, the shortfall of the sine relative to ``min_singularity``, the actuators'
misfits of :func:`~loadersim.studies.catalogue.misfit`); a design the Mechanism refuses,
or whose plan cannot be assembled, scores :data:`REFUSED_SCORE`. The best design is the
feasible evaluation of the lowest objective.

Each generation's population is evaluated through a :class:`~loadersim.studies.cluster.
Runner` (the logs and the problem shared with the workers once): SciPy's
``differential_evolution(..., workers=<map>, updating="deferred")`` hands the whole
population to the map, and its choices depend on its seed alone, so the results are
the same bit for bit in this process and on a cluster.
"""

from __future__ import annotations

import inspect
import math
import time
from dataclasses import dataclass

import numpy as np

from .._core._progress import Stage
from ..errors import InputError, LoadersimError
from ..mechanism.geometry import Mechanism
from ..mechanism.workspace import coverage
from .catalogue import Catalogue, misfit
from .cluster import Cluster, Runner
from .design_family import PARAMETERS, DesignFamily, design_family
from .design_score import (
    WIDE_LIMITS,
    Criteria,
    box_grid,
    box_needs,
    needs,
    objective,
    plan_metrics,
    with_limits,
)
from .optimisation import Optimisation

__all__ = ["PENALTY", "REFUSED_SCORE", "Problem", "evaluate", "optimise"]

#: Score per unit of violation, added to the objective and 1 (module docstring).
PENALTY = 10.0
#: Score of a design the Mechanism refuses or whose plans cannot be assembled.
REFUSED_SCORE = 100.0
#: The per-actuator measures of a record (from :func:`plan_metrics`' arrays).
MEASURES = ("peak_F_N_1", "peak_F_N_4", "median_N_W_1", "median_N_W_4", "peak_N_W_1", "peak_N_W_4")
#: A misfit beyond this (a length that cannot be assembled) counts as this.
MAX_MISFIT = 10.0


@dataclass(frozen=True, eq=False)
class Problem:
    """What every evaluation needs (shared with the workers once).

    Attributes
    ----------
    family : DesignFamily
    logs : tuple of CabLog
    criteria : Criteria
    norms : dict
        The base design's ``peak_force_N`` and ``median_power_W`` on the logs.
    q_peak : ndarray, shape (2,) [rad]
        Largest |roll| and |pitch| of the logs' plans.
    catalogue : Catalogue or None
    """

    family: DesignFamily
    logs: tuple
    criteria: Criteria
    norms: dict
    q_peak: np.ndarray
    catalogue: Catalogue | None = None

    def actuator(self, i: int, need) -> tuple[int, float]:
        """(choice, misfit) for actuator i (0: actuator 1, 1: actuator 4): the catalogue's
        first entry that fits (its index), or -1 for the base design's limits."""
        if self.catalogue is None:
            return -1, misfit(self.family.base.limits[i], need)
        return self.catalogue.choose(need)

    def limits(self, choice: tuple[int, int]):
        """The ActuatorLimits of actuator choices (:meth:`actuator`)."""
        base = self.family.base.limits
        return tuple(base[i] if c < 0 else self.catalogue.limits[c] for i, c in enumerate(choice))

    def actuator_name(self, c: int) -> str:
        """The catalogue's name of choice c, or "base" (the base design's limits)."""
        return "base" if c < 0 else self.catalogue.names[c]


def _record(x, **fields) -> dict:
    rec = {n: float(v) for n, v in zip(PARAMETERS, x, strict=True)}
    blank = dict.fromkeys(
        ("objective", "violation", "peak_force_N", "median_power_W", "min_sine",
         "coverage_margin", *MEASURES), math.nan
    )  # fmt: skip
    rec.update(blank, feasible=False, refused="", actuator_1=-1, actuator_4=-1)
    rec.update(fields)
    return rec


def evaluate(problem: Problem, x) -> dict:
    """One design of the family at the parameters x (9,) [m]: its measures, constraints
    and score (module docstring), as a record of plain numbers and strings."""
    x = np.asarray(x, dtype=float)
    try:
        geo = problem.family.design_from(x, limits=WIDE_LIMITS)
        m = plan_metrics(geo, problem.logs)
    except LoadersimError as exc:
        return _record(x, refused=str(exc), score=REFUSED_SCORE)
    crit = problem.criteria
    unassembled, s_lo, s_hi, sine = box_needs(geo, box_grid(problem.q_peak, crit.margin))
    choice, fits = zip(
        *(problem.actuator(i, n) for i, n in enumerate(needs(m, s_lo, s_hi))), strict=True
    )
    short = 1.0 if math.isnan(sine) else max(0.0, crit.min_singularity - sine)
    violation = unassembled + sum(min(f, MAX_MISFIT) for f in fits)
    violation += short / crit.min_singularity if crit.min_singularity > 0 else 0.0
    j = objective(m, problem.norms, crit.weights)
    rec = _record(
        x,
        objective=j,
        violation=float(violation),
        peak_force_N=m["peak_force_N"],
        median_power_W=m["median_power_W"],
        min_sine=sine,
        actuator_1=int(choice[0]),
        actuator_4=int(choice[1]),
        **{c: float(m[c[:-2]][i]) for c, i in zip(MEASURES, (0, 1) * 3, strict=True)},
    )
    if violation > 0:
        rec["score"] = j + 1.0 + PENALTY * violation
        return rec
    design = with_limits(geo, problem.limits(choice))
    q2 = 2.0 * problem.q_peak
    rec.update(feasible=True, score=j, coverage_margin=coverage(design, q2[0], q2[1]).margin)
    return rec


class _Population:
    """The map SciPy's optimiser evaluates a population with: :func:`evaluate` on the
    Runner, every record kept (with its generation and index)."""

    def __init__(self, runner: Runner, shared, stage: Stage | None):
        self.runner, self.shared, self.stage = runner, shared, stage
        self.records: list[dict] = []
        self.generation = 0

    def __call__(self, func, population) -> list[float]:
        xs = [np.asarray(x, dtype=float) for x in population]
        recs = self.runner.map(evaluate, xs, shared=self.shared, stage=self.stage)
        for r in recs:
            r.update(index=len(self.records), generation=self.generation)
            self.records.append(r)
        self.generation += 1
        return [r["score"] for r in recs]


def _seed_keyword(seed) -> dict:
    """SciPy >= 1.15 takes ``rng``, older versions ``seed`` (an int either way)."""
    from scipy.optimize import differential_evolution

    params = inspect.signature(differential_evolution).parameters
    return {"rng" if "rng" in params else "seed": seed}


def _check_whole(name: str, v, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
        raise InputError(f"{name} {v!r}: give a whole number >= {lo}")
    return int(v)


def _problem(base, logs, bounds, catalogue, criteria, shown) -> Problem:
    """The shared problem: the family, and the base design's measures as the norms."""
    family = design_family(base, bounds, shown=shown)
    logs = tuple(logs)
    if not logs:
        raise InputError("no logs: give at least one log to optimise over")
    try:
        norms = plan_metrics(base, logs)
    except LoadersimError as exc:
        raise InputError(f"the base design {base.name!r} cannot plan the logs: {exc}") from None
    if not (norms["peak_force_N"] > 0 and norms["median_power_W"] > 0):
        raise InputError("the logs ask no force or no power of the base design: nothing to lower")
    keep = {k: norms[k] for k in ("peak_force_N", "median_power_W")}
    return Problem(family, logs, criteria, keep, norms["q_peak_rad"], catalogue)


def optimise(
    base: Mechanism,
    logs,
    *,
    bounds: dict | None = None,
    catalogue: Catalogue | None = None,
    margin: float = 1.25,
    min_singularity: float = 0.3,
    objective: tuple[float, float] = (0.5, 0.5),
    generations: int = 30,
    popsize: int = 10,
    seed: int = 0,
    cluster: Cluster | None = None,
    progress: bool = False,
    bounds_shown: dict | None = None,
) -> Optimisation:
    """Optimise the geometry of ``base`` over ``logs`` (module docstring).

    Parameters
    ----------
    base : Mechanism
        A member of the design family; its mass properties (and, without a catalogue,
        its actuator limits) are kept.
    logs : sequence of CabLog
        The logs every design is planned on (default plan options).
    bounds : dict of str to (float, float), optional [m]
        Bounds of the family's parameters by name (:func:`design_family`).
    catalogue : Catalogue, optional
        The actuators to choose from; default the base design's limits.
    margin : float
        Scale of the logs' roll and pitch ranges the strokes must reach (>= 1).
    min_singularity : float
        Smallest admissible sine of :func:`~loadersim.studies.design_score.min_sine`.
    objective : (float, float)
        Weights of peak force and median power (scaled to sum 1).
    generations : int
        Generations of differential evolution (``maxiter``), >= 1.
    popsize : int
        SciPy's ``popsize``: the population has ``popsize * 9`` designs, >= 1.
    seed : int
        Seed of the optimiser: the same seed, the same designs.
    cluster : Cluster, optional
        Where the evaluations run; default this process (``Cluster(workers=0)``).
    progress : bool
        Show the evaluations' progress on standard error.
    bounds_shown : dict of str to str, optional
        How messages name each bound (:func:`design_family`'s ``shown``).

    Returns
    -------
    Optimisation
    """
    generations = _check_whole("generations", generations, 1)
    popsize = _check_whole("popsize", popsize, 1)
    seed = _check_whole("seed", seed, 0)
    criteria = Criteria(margin=margin, min_singularity=min_singularity, weights=objective)
    problem = _problem(base, logs, bounds, catalogue, criteria, bounds_shown)
    cluster = Cluster(workers=0) if cluster is None else cluster
    t0 = time.perf_counter()
    records, result = _evolve(problem, cluster, generations, popsize, seed, progress)
    return Optimisation.of(
        problem,
        records,
        settings={
            "generations": generations,
            "popsize": popsize,
            "seed": seed,
            "where": cluster.describe(),
            "seconds": time.perf_counter() - t0,
            "scipy_message": str(result.message),
            "scipy_nfev": int(result.nfev),
        },
    )


def _evolve(problem: Problem, cluster: Cluster, generations, popsize, seed, progress):
    """(every record, SciPy's result) of differential evolution over ``problem``'s family
    (docs/optimise.md, "The optimiser"), each population evaluated on ``cluster``."""
    from scipy.optimize import differential_evolution

    total = popsize * len(PARAMETERS) * (generations + 1)
    with Stage("optimise", total=total, unit="design", enabled=progress) as stage:
        with Runner(cluster) as runner:
            population = _Population(runner, runner.share(problem), stage)
            result = differential_evolution(
                lambda x: evaluate(problem, x)["score"],
                problem.family.bounds,
                maxiter=generations,
                popsize=popsize,
                tol=0.0,
                atol=0.0,
                polish=False,
                init="latinhypercube",
                x0=problem.family.values,
                updating="deferred",
                workers=population,
                **_seed_keyword(seed),
            )
    return population.records, result
