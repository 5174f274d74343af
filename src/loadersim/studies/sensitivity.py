"""Sensitivities of a Monte Carlo study's outputs to its sampled inputs, by least squares.

For an output y (one value per sample) and the sampled deviations x_j of the
toleranced dimensions (those with a tolerance d_j > 0), the slope b_j is that of the
least-squares fit

    y ~ c + sum_j b_j x_j                     (all dimensions together, "joint")

when there are at least two more samples than dimensions, else of one fit per
dimension, y ~ c + b_j x_j ("marginal": unbiased for independent x_j, noisier).
For a response linear in the deviations the joint fit gives the partial derivatives
dy/dx_j exactly. Each is reported as the output's change for one tolerance,
``effect = b_j d_j`` (the output's unit), and the dimensions are ranked by |effect|:
the tolerance whose effect is largest matters most. Samples whose output is not
finite (an assembly that did not close) are left out of that output's fit.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SENSITIVITY_COLUMNS", "sensitivities"]

#: The keys of each row :func:`sensitivities` returns.
SENSITIVITY_COLUMNS = ("output", "dimension", "slope", "effect", "rank", "method", "r2")


def _fit(x, y) -> tuple[np.ndarray, str, float]:
    """(slopes (k,), method, R^2 of the joint fit or NaN) of y (m,) on x (m, k)."""
    m, k = x.shape
    xc = x - x.mean(axis=0)
    yc = y - y.mean()
    if m >= k + 2:
        b, *_ = np.linalg.lstsq(xc, yc, rcond=None)
        ss = float(yc @ yc)
        r = yc - xc @ b
        return b, "joint", (1.0 - float(r @ r) / ss) if ss > 0 else float("nan")
    var = np.einsum("ij,ij->j", xc, xc)
    with np.errstate(invalid="ignore", divide="ignore"):
        b = np.where(var > 0, xc.T @ yc / var, np.nan)
    return b, "marginal", float("nan")


def sensitivities(x, outputs: dict, tolerances, names) -> list[dict]:
    """The slope and effect of each toleranced dimension on each output, ranked.

    Parameters
    ----------
    x : array-like, shape (m, d)
        The sampled deviations of the m samples [m] or [rad].
    outputs : dict of str to array-like, shape (m,)
        The outputs (their units), by name.
    tolerances : array-like, shape (d,)
        Each dimension's tolerance (the deviation of the specification) [m] or [rad];
        dimensions with 0 are left out.
    names : sequence of str, length d

    Returns
    -------
    list of dict
        One row per output and toleranced dimension (keys :data:`SENSITIVITY_COLUMNS`):
        ``slope`` [output unit per m or rad], ``effect`` = slope * tolerance [output
        unit], ``rank`` (1: the largest |effect| of that output), ``method`` ("joint"
        or "marginal"), ``r2`` (the joint fit's coefficient of determination, NaN for
        marginal fits). Empty when nothing is toleranced or fewer than 3 samples.
    """
    x = np.asarray(x, dtype=float)
    tol = np.asarray(tolerances, dtype=float)
    active = np.flatnonzero(tol > 0)
    rows: list[dict] = []
    for out, values in outputs.items():
        y = np.asarray(values, dtype=float)
        ok = np.isfinite(y)
        if active.size == 0 or ok.sum() < 3:
            continue
        b, method, r2 = _fit(x[ok][:, active], y[ok])
        effect = b * tol[active]
        order = np.argsort(-np.abs(np.nan_to_num(effect)), kind="stable")
        rank = np.empty(active.size, dtype=int)
        rank[order] = np.arange(1, active.size + 1)
        for i, j in enumerate(active):
            rows.append({"output": out, "dimension": names[j], "slope": float(b[i]),
                         "effect": float(effect[i]), "rank": int(rank[i]), "method": method,
                         "r2": r2})  # fmt: skip
    return rows
