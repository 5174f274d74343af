"""The one rule for time bases: what is used as is, what is resampled, what is refused.

Every command and both readers (:func:`loadersim.motion.logread.read_log`, the
block-wise :mod:`loadersim.motion.logstream`) and the planner
(:func:`loadersim.planning.planner.check_time_base`) decide with the functions of
this module:

* the grid step h is the record's span over its number of steps K, each step of
  the file counted as the whole number of median steps nearest to it, at least one
  (:func:`step_count`): without gaps K = n - 1 and h is the mean step, with gaps the
  missing samples are counted too. So h is exact to the rounding of the first and
  last times (the median step alone is off by the jitter, and, for epoch times, by
  the rounding of one step);
* **uniform as is**: every step within :data:`UNIFORM_RTOL` (1e-6) of h
  (:func:`is_uniform`). A clean logger's times written at full precision pass by
  twelve orders of magnitude; the time base is used unchanged;
* **resampled**: anything else the reader accepts, that is, any jitter of the
  steps below :data:`GAP_FACTOR` (1.5) steps (a logger's clock jitter, timestamps
  taken on receipt, epoch times in seconds whose float rounding alone is 2.4e-7 s,
  2.4e-5 of a 100 Hz step), and, when asked for (``resample=True``,
  ``--resample``), gaps of up to :data:`MAX_BRIDGE` (10) steps. The record is
  interpolated linearly onto t0 + h k, and what was done is recorded;
* **refused**: times that do not increase, a grid slower than :data:`MIN_RATE`,
  gaps without ``resample`` and gaps longer than :data:`MAX_BRIDGE` steps.

A gap is bridged only on request because its samples were lost: the interpolation
invents up to ten samples of straight-line motion there, which a user should know.
Jitter moves no sample by more than half a step: linear interpolation of the
recorded values at their recorded times is the measurement on a uniform grid, to
the interpolation error (h^2 / 8 max|omega''|, 1e-4 of the peak rate for 5 Hz
content at 100 Hz).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "GAP_FACTOR",
    "MAX_BRIDGE",
    "MIN_RATE",
    "UNIFORM_RTOL",
    "is_uniform",
    "keeps_origin",
    "step_count",
]

#: Steps within this fraction of the grid step are uniform as is (not resampled).
UNIFORM_RTOL = 1e-6
#: A step longer than this many grid steps is a gap (dropped samples): 1.5 lies
#: half-way between one step and two.
GAP_FACTOR = 1.5
#: With ``resample=True``, gaps up to this many grid steps are bridged by
#: interpolation; longer ones stay an error (no invented motion).
MAX_BRIDGE = 10.0
#: Lowest sample rate accepted [Hz]: the paper's content reaches 8 Hz.
MIN_RATE = 16.0


def step_count(dt, median_step: float) -> int:
    """Grid steps that the file's steps ``dt`` [s] span: each the nearest whole number
    of median steps, at least one (a jittered step is one, a gap of one lost sample two).

    The grid step is then h = span / (the sum over the record).
    """
    return int(np.maximum(1.0, np.rint(np.asarray(dt) / median_step)).sum())


def is_uniform(dt_min: float, dt_max: float, h: float) -> bool:
    """Whether steps from ``dt_min`` to ``dt_max`` [s] are all within UNIFORM_RTOL of ``h``."""
    return bool(h > 0 and dt_min > 0 and max(dt_max - h, h - dt_min) <= UNIFORM_RTOL * h)


def keeps_origin(t0: float, t1: float, h: float) -> bool:
    """Whether the floats of t0 + h k (up to ``t1``) hold the step h uniform to UNIFORM_RTOL.

    A difference of two such times is off by at most two units in the last place of
    the larger: times of 1.7e9 s (epoch seconds) are spaced 2.4e-7 s apart, 2.4e-5
    of a 100 Hz step. Where they cannot, a resampled record counts its times from its
    first sample instead.
    """
    return 2.0 * math.ulp(max(abs(t0), abs(t1))) <= UNIFORM_RTOL * h
