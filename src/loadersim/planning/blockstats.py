"""One-pass statistics of a plan made block by block (:mod:`.blockplan`).

Sums and centred moments (Pearson coefficients, RMS errors), the powers' exact medians
(radix selection over scratch columns), the violations joined across block edges, the
decimated samples the figures draw, and the fidelity's delays (cross-correlation summed
block by block). Each ``job`` is the block planner's: the design, the log, the block
size, the scratch space.
"""

from __future__ import annotations

import numpy as np
from scipy import fft

from .._core._scratch import medians
from ..motion.logs import reading_record
from ..output.figures import decimation_step
from .metrics import correlation, fidelity_summary, peak_lag, power_summary
from .options import Violation, violation_order
from .result import Plan

__all__ = ["Decimated", "PlanStats", "PowerStats"]

#: Lags of the fidelity's delay: +-0.5 s (as :func:`loadersim.planning.metrics.delay`).
MAX_LAG_S = 0.5


def row_sums(x: np.ndarray) -> np.ndarray:
    """Column sums of x (m, k), pairwise over contiguous rows (as the whole-log metrics)."""
    return np.ascontiguousarray(x.T).sum(axis=1)


class Sum:
    """A sum of per-block sums (k,), compensated (Neumaier) across the blocks."""

    def __init__(self, k: int) -> None:
        self.s, self.c = np.zeros(k), np.zeros(k)

    def add(self, x) -> None:
        t = self.s + x
        big = np.abs(self.s) >= np.abs(x)
        self.c += np.where(big, (self.s - t) + x, (x - t) + self.s)
        self.s = t

    @property
    def value(self) -> np.ndarray:
        return self.s + self.c


class Moments:
    """Count, means and centred co-moments of k signals, merged block by block (Chan,
    Golub and LeVeque): the co-moments of the whole record without a second pass."""

    def __init__(self, k: int) -> None:
        self.n, self.mean, self.C = 0, np.zeros(k), np.zeros((k, k))

    def add(self, x: np.ndarray) -> None:
        rows = np.ascontiguousarray(x.T)
        m = rows.shape[1]
        mu = rows.mean(axis=1)
        d = rows - mu[:, None]
        c = d @ d.T
        if self.n == 0:
            self.n, self.mean, self.C = m, mu, c
            return
        n = self.n + m
        delta = mu - self.mean
        self.mean = self.mean + delta * (m / n)
        self.C = self.C + c + np.outer(delta, delta) * (self.n * m / n)
        self.n = n


class PowerStats:
    """Median, mean and RMS of |N_i| in one pass (the median exactly, from a scratch
    copy of |N|): :func:`loadersim.planning.metrics.power_stats` of the whole record."""

    def __init__(self, job, name: str) -> None:
        self.job = job
        self.n = 0
        self.sums = {key: Sum(2) for key in ("abs", "signed", "square")}
        self.peak = np.zeros(2)
        self.abs_power = job.columns(2, f"{name}-power")
        self.scale = 1.0

    def add(self, start: int, p: Plan) -> None:
        a = np.abs(p.N)
        self.abs_power.append(a)
        self.sums["abs"].add(row_sums(a))
        self.sums["signed"].add(row_sums(p.N))
        self.sums["square"].add(row_sums(p.N * p.N))
        self.peak = np.maximum(self.peak, a.max(axis=0))
        self.n += a.shape[0]

    def summary(self) -> dict:
        """The dict of :func:`loadersim.planning.metrics.power_stats`."""
        try:
            med = medians(self.abs_power.blocks, self.n, [0, 1])
        finally:
            self.abs_power.close()
        s = self.sums
        return power_summary(
            med,
            s["abs"].value / self.n,
            s["signed"].value / self.n,
            s["square"].value / self.n,
            self.peak,
        )


class ViolationSpans:
    """The violations of a plan made block by block: a span that reaches the end of a
    block and one that starts the next, of the same kind, actuator and limit, are one."""

    def __init__(self) -> None:
        self.closed: list[Violation] = []
        self.open: dict[tuple, Violation] = {}

    def add(self, found, t_first: float, t_last: float) -> None:
        still = {}
        for v in found:
            key = (v.kind, v.actuator, v.limit)
            if v.t_start == t_first and key in self.open:
                v = joined(self.open.pop(key), v)
            if v.t_end == t_last:
                still[key] = v
            else:
                self.closed.append(v)
        self.closed.extend(self.open.values())
        self.open = still

    def result(self) -> list[Violation]:
        return sorted(self.closed + list(self.open.values()), key=violation_order)


def joined(a: Violation, b: Violation) -> Violation:
    """One violation of the spans a and b that follow each other."""
    low = a.peak < a.limit  # below a stroke's lower end: the peak is the smallest length
    peak = min(a.peak, b.peak) if low else max(a.peak, b.peak)
    return Violation(a.kind, a.actuator, a.t_start, b.t_end, peak, a.limit)


class Decimated:
    """Every k-th sample of a plan (k = :func:`loadersim.output.figures.decimation_step` of n,
    counted from the first), as the figures of the whole-log plan use them."""

    FIELDS = (
        "t",
        "omega_raw",
        "omega_demand",
        "omega",
        "q",
        "qd",
        "qdd",
        "s",
        "sd",
        "sdd",
        "v_Ok",
        "a_Ok",
        "F",
        "N",
    )

    def __init__(self, n: int) -> None:
        self.k = decimation_step(n)
        self.parts: dict[str, list] = {f: [] for f in self.FIELDS}

    def add(self, start: int, p: Plan) -> None:
        sl = slice((-start) % self.k, None, self.k)
        for f in self.FIELDS:
            self.parts[f].append(getattr(p, f)[sl].copy())  # a view would keep the block

    def plan(self, mech, opts, scale, violations, src) -> Plan:
        """The decimated Plan of the log ``src`` (its source and reading record kept)."""
        cols = {f: np.concatenate(v) for f, v in self.parts.items()}
        return Plan(
            mech=mech,
            options=opts,
            scale=scale,
            violations=violations,
            source=src.source,
            reading=reading_record(src),
            **cols,
        )


class PlanStats(PowerStats):
    """Everything :func:`.metrics.plan_metrics` reports, gathered block by block."""

    def __init__(self, job) -> None:
        super().__init__(job, "plan")
        # omega_x, omega_y of the platform, sd1, sd4, omega_x, omega_y of the log
        self.moments = Moments(6)
        self.err2, self.raw2 = Sum(2), Sum(2)
        self.ext = {
            "speed": np.zeros(2),
            "force": np.zeros(2),
            "q_min": np.full(2, np.inf),
            "q_max": np.full(2, -np.inf),
            "s_min": np.full(2, np.inf),
            "s_max": np.full(2, -np.inf),
        }
        self.violations = ViolationSpans()
        self.actual = job.columns(2, "platform-rates")

    def add(self, start: int, p: Plan) -> None:
        super().add(start, p)
        act = p.omega[:, :2]
        self.moments.add(np.concatenate([act, p.sd, p.omega_raw], axis=1))
        self.err2.add(row_sums((act - p.omega_raw) ** 2))
        self.raw2.add(row_sums(p.omega_raw**2))
        e = self.ext
        e["speed"] = np.maximum(e["speed"], np.abs(p.sd).max(axis=0))
        e["force"] = np.maximum(e["force"], np.abs(p.F).max(axis=0))
        for name, x in (("q", p.q), ("s", p.s)):
            e[f"{name}_min"] = np.minimum(e[f"{name}_min"], x.min(axis=0))
            e[f"{name}_max"] = np.maximum(e[f"{name}_max"], x.max(axis=0))
        self.violations.add(p.violations, float(p.t[0]), float(p.t[-1]))
        self.actual.append(act)

    def pearson(self) -> np.ndarray:
        C = self.moments.C
        d = np.diag(C)
        return correlation(C[:2, 2:4], d[:2], d[2:4])

    def fidelity(self) -> dict:
        C, n = self.moments.C, self.n
        corr = [
            float(correlation(C[4 + i, i], C[4 + i, 4 + i : 5 + i], C[i, i : i + 1])[0, 0])
            for i in range(2)
        ]
        try:
            delays = fidelity_delays(self.job, self.actual, self.moments.mean)
        finally:
            self.actual.close()
        return fidelity_summary(self.err2.value / n, self.raw2.value / n, corr, delays)


def fidelity_delays(job, actual, means) -> list[float]:
    """The delay [s] of the platform's (omega_x, omega_y) behind the log's: the peak of
    their cross-correlation within +-MAX_LAG_S, summed block by block (FFT of each block
    of the log against the platform's rates over the block and m samples each side)."""
    n = job.n
    m = min(int(MAX_LAG_S * job.fs), n - 1)
    r = np.zeros((2 * m + 1, 2))
    for a, b in job.ranges():
        x = job.src.read(a, b)[1][:, :2] - means[4:6]
        lo, hi = max(0, a - m), min(n, b + m)
        y = actual.read(lo, hi) - means[:2]
        y = np.pad(y, ((lo - (a - m), (b + m) - hi), (0, 0)))
        size = fft.next_fast_len(y.shape[0], real=True)
        c = fft.irfft(fft.rfft(y, size, axis=0) * np.conj(fft.rfft(x, size, axis=0)), size, axis=0)
        r += c[: 2 * m + 1]
    lags = np.concatenate([np.arange(0, m + 1), np.arange(-m, 0)])
    return [peak_lag(lags, np.concatenate([r[m:, i], r[:m, i]]), job.fs) for i in range(2)]
