"""Workspace of the platform: the (roll, pitch) region reachable within the strokes.

A grid map over (roll, pitch) with the actuator lengths, the condition number of
the matrix Eq. 3.3 inverts, and the distances to the singular configurations:

* ``r1y``: moment arm of actuator 1 about the pitch axis B2B3 (-> 0: actuator 1
  at a dead point, Eq. 3.2);
* ``r2``: moment arm of actuator 4 about A2 (-> 0: actuator 4 at a dead point);
* ``transmission``: sine of the angle between rocker 3 and the coupler (-> 0: the
  four-bar at a dead point, where s4 no longer fixes the roll);
* ``rockers``: sine of the angle between the rockers (-> 0: the coupler turns
  without rolling, roll undetermined by the rocker angles);
* ``assembly``: where the lengths cannot be assembled at all.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import InputError
from ..output.map_plots import WORKSPACE_KINDS
from .differential import chain_terms, jacobians_of
from .geometry import Mechanism
from .kinematics import pose_from_angles

__all__ = [
    "Coverage",
    "WorkspaceMap",
    "axis_range",
    "coverage",
    "singularity_measures",
    "workspace_map",
]

#: Measured ranges of the paper (docs/design.md), peak to peak [rad].
MEASURED_ROLL_RANGE = np.deg2rad(12.6)
MEASURED_PITCH_RANGE = np.deg2rad(10.6)


def singularity_measures(mech: Mechanism, pose) -> dict[str, np.ndarray]:
    """Distances to singular configurations at a Pose, each shape (...).

    Returns
    -------
    dict
        ``r1y`` [m] and ``r2`` [m] (signed moment arms), ``transmission`` and
        ``rockers`` (sines, dimensionless), ``cond`` (condition number of the
        Eq. 3.3 matrix [[h1.x_r, h4.x_r], [h1.y_r, h4.y_r]], dimensionless since all
        its entries are in rad/m).
    """
    p = chain_terms(pose)
    k = mech._k
    cy, cz = p.c
    Jw = jacobians_of(p)[0]
    with np.errstate(invalid="ignore"):
        cond = np.linalg.cond(Jw[..., :2, :]) if Jw.size else np.empty(pose.shape)
    return {
        # d s1 / d pitch = r1y for B1 on the x_p axis: the general form of the paper's r1y.
        "r1y": np.broadcast_to(p.G01, pose.shape),
        # d s4 / d psi2 = moment arm of actuator 4 about A2 (the paper's r2).
        "r2": p.e4[1] * -p.r4[1] + p.e4[2] * p.r4[0],
        "transmission": (p.r3[0] * cz - p.r3[1] * cy) / (k.d3 * k.b23),
        "rockers": p.den / (k.d2 * k.d3),
        "cond": cond,
    }


@dataclass(frozen=True)
class WorkspaceMap:
    """A grid map of the workspace over (roll, pitch).

    Attributes
    ----------
    mech : Mechanism
        The design.
    roll, pitch : ndarray, shape (n_roll,), (n_pitch,) [rad]
        Grid axes.
    s : ndarray, shape (n_pitch, n_roll, 2) [m]
        Actuator lengths (NaN where the pose cannot be assembled).
    assembled, valid : ndarray of bool, shape (n_pitch, n_roll)
        Assemblable; assemblable and within the strokes.
    measures : dict of ndarray, shape (n_pitch, n_roll)
        :func:`singularity_measures` (NaN where not assembled).
    """

    #: The figure :meth:`plot` draws.
    PLOT_KINDS: ClassVar[tuple[str, ...]] = WORKSPACE_KINDS

    mech: Mechanism
    roll: np.ndarray
    pitch: np.ndarray
    s: np.ndarray
    assembled: np.ndarray
    valid: np.ndarray
    measures: dict

    @property
    def roll_range(self) -> tuple[float, float]:
        """Reachable roll at zero pitch (min, max) [rad], to 1e-9 rad (bisection)."""
        return axis_range(self.mech, 0, float(self.roll[-1]))

    @property
    def pitch_range(self) -> tuple[float, float]:
        """Reachable pitch at zero roll (min, max) [rad], to 1e-9 rad (bisection)."""
        return axis_range(self.mech, 1, float(self.pitch[-1]))

    def summary(self) -> dict:
        """Ranges, extreme condition number and smallest singularity distances (valid cells)."""
        v = self.valid
        out = {
            "roll_range_rad": self.roll_range,
            "pitch_range_rad": self.pitch_range,
            "valid_fraction": float(v.mean()),
        }
        for name, arr in self.measures.items():
            vals = np.abs(arr[v])
            if name == "cond":
                out["cond_max"] = float(vals.max()) if vals.size else np.nan
            else:
                out[f"min_abs_{name}"] = float(vals.min()) if vals.size else np.nan
        return out

    def plot(self, kind: str | None = None, *, ax=None, **options):
        """Draw the map (:func:`loadersim.output.map_plots.plot_workspace`): condition
        number inside the strokes, stroke limits and, with ``coverage=`` (a
        :class:`Coverage`), the measured ranges; returns the Figure.

        ``kind``: "map" (the only one, :attr:`PLOT_KINDS`); ``ax``: an Axes to draw into.
        """
        from ..output.map_plots import plot_workspace

        return plot_workspace(self, kind, ax=ax, **options)


def angle_grid(roll_max: float, pitch_max: float, n: int, what: str = "workspace"):
    """The (roll, pitch) grid of the maps: axes (n,) each and Q (n_pitch, n_roll, 2) [rad].

    Raises
    ------
    InputError
        Unless n >= 3 and both half-widths are positive.
    """
    if not (n >= 3 and roll_max > 0 and pitch_max > 0):
        raise InputError(f"{what} grid needs n >= 3 and positive half-widths, got n={n}")
    roll = np.linspace(-roll_max, roll_max, n)
    pitch = np.linspace(-pitch_max, pitch_max, n)
    return roll, pitch, np.stack(np.meshgrid(roll, pitch), axis=-1)


def workspace_map(
    mech: Mechanism,
    *,
    roll_max: float = np.deg2rad(25.0),
    pitch_max: float = np.deg2rad(25.0),
    n: int = 201,
) -> WorkspaceMap:
    """Map the workspace on an n x n grid over [-roll_max, roll_max] x [-pitch_max, pitch_max].

    Parameters
    ----------
    mech : Mechanism
    roll_max, pitch_max : float [rad]
        Half-widths of the grid.
    n : int
        Grid points per axis.
    """
    roll, pitch, Q = angle_grid(roll_max, pitch_max, n)
    pose = pose_from_angles(mech, Q, strict=False)
    meas = {
        name: np.full(pose.shape, np.nan)
        for name in ("r1y", "r2", "transmission", "rockers", "cond")
    }
    a = pose.assembled
    if a.any():
        sub = pose_from_angles(mech, Q[a], strict=False)
        for name, arr in singularity_measures(mech, sub).items():
            meas[name][a] = arr
    return WorkspaceMap(mech, roll, pitch, pose.s, a, pose.valid, meas)


def axis_range(
    mech: Mechanism, axis: int, limit: float, tol: float = 1e-9, step: float = np.deg2rad(0.25)
) -> tuple[float, float]:
    """Extent of the workspace along one angle with the other at zero (min, max) [rad].

    Marches out from the reference pose in steps of ``step`` to the first invalid
    angle (so only the connected part of the workspace that holds the reference pose
    counts), then bisects to ``tol``; stops at +-``limit``.
    """
    xs = np.arange(step, limit + step, step)
    out = []
    for sign in (-1.0, 1.0):
        q = np.zeros((xs.size, 2))
        q[:, axis] = sign * xs
        bad = np.flatnonzero(~pose_from_angles(mech, q, strict=False).valid)
        if bad.size == 0:
            out.append(sign * limit)
            continue
        lo, hi = (xs[bad[0] - 1] if bad[0] > 0 else 0.0), xs[bad[0]]
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            qm = np.zeros(2)
            qm[axis] = sign * mid
            lo, hi = (mid, hi) if pose_from_angles(mech, qm, strict=False).valid else (lo, mid)
        out.append(sign * lo)
    return out[0], out[1]


@dataclass(frozen=True)
class Coverage:
    """Whether a centred (roll, pitch) box of given peak-to-peak ranges fits in the workspace.

    ``margin`` is the largest factor by which the box can be scaled and still fit
    (> 1: it fits with that margin). ``roll_range``/``pitch_range`` are the box's
    peak-to-peak ranges [rad].
    """

    roll_range: float
    pitch_range: float
    margin: float

    @property
    def covered(self) -> bool:
        return self.margin >= 1.0


def coverage(
    mech: Mechanism,
    roll_range: float = MEASURED_ROLL_RANGE,
    pitch_range: float = MEASURED_PITCH_RANGE,
    *,
    n: int = 41,
) -> Coverage:
    """Largest scale of a centred box of peak-to-peak ranges that stays within the strokes.

    The box is sampled on an n x n grid (boundary and interior) and the scale
    found by bisection to 1e-6.
    """
    u = np.linspace(-0.5, 0.5, n)
    box = np.stack(np.meshgrid(u * roll_range, u * pitch_range), axis=-1).reshape(-1, 2)

    def fits(scale):
        return bool(np.all(pose_from_angles(mech, box * scale, strict=False).valid))

    lo, hi = 0.0, 1.0
    while fits(hi) and hi < 64:
        lo, hi = hi, 2 * hi
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return Coverage(float(roll_range), float(pitch_range), lo)
