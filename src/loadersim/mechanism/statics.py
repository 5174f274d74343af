"""Statics: the actuator forces that hold the cab at rest, over the workspace.

At rest (s_dot = s_ddot = 0) the inverse dynamics (Eq. 3.7) reduces to the gravity
term, F = -m_p J_v^T g: the forces the actuators must hold to keep a pose. At the
middle position O_k lies above the axes the platform turns about, so these forces
vanish there (the paper, section 2: the actuators carry none of the cab's weight;
the bearings A2, A3 do) and grow as the cab tilts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..output.map_plots import STATICS_KINDS
from .dynamics import inverse_dynamics
from .geometry import Mechanism
from .kinematics import pose_from_angles
from .workspace import MEASURED_PITCH_RANGE, MEASURED_ROLL_RANGE, angle_grid

__all__ = ["StaticsMap", "gravity_forces", "statics_map"]


def gravity_forces(mech: Mechanism, q) -> np.ndarray:
    """Actuator forces that hold the cab at rest at (roll, pitch).

    Parameters
    ----------
    mech : Mechanism
    q : array-like, shape (..., 2) [rad]
        (roll, pitch), inside the workspace.

    Returns
    -------
    F : ndarray, shape (..., 2) [N]
        (F1, F4), positive when the actuator pushes.
    """
    s = mech.inverse(q)
    zero = np.zeros_like(s)
    return inverse_dynamics(mech, s, zero, zero)


@dataclass(frozen=True)
class StaticsMap:
    """Gravity forces of the actuators on a (roll, pitch) grid.

    Attributes
    ----------
    mech : Mechanism
        The design.
    roll, pitch : ndarray, shape (n_roll,), (n_pitch,) [rad]
        Grid axes.
    F : ndarray, shape (n_pitch, n_roll, 2) [N]
        (F1, F4) at rest; NaN outside the workspace.
    valid : ndarray of bool, shape (n_pitch, n_roll)
        Inside the workspace (assemblable, within the strokes).
    """

    #: The figures :meth:`plot` draws; the first is the default.
    PLOT_KINDS: ClassVar[tuple[str, ...]] = STATICS_KINDS

    mech: Mechanism
    roll: np.ndarray
    pitch: np.ndarray
    F: np.ndarray
    valid: np.ndarray

    def summary(self, n_box: int = 41) -> dict:
        """Largest |F1|, |F4| over the grid and over the paper's measured ranges [N].

        The measured ranges (roll 12.6 deg, pitch 10.6 deg peak to peak, centred) are
        sampled on their own n_box x n_box grid, edges included, so the corners count;
        poses of the box outside the workspace are left out (``box_covered`` says
        whether there were any).
        """
        hr, hp = 0.5 * MEASURED_ROLL_RANGE, 0.5 * MEASURED_PITCH_RANGE
        Q = np.stack(np.meshgrid(np.linspace(-hr, hr, n_box), np.linspace(-hp, hp, n_box)), axis=-1)
        ok = pose_from_angles(self.mech, Q, strict=False).valid
        Fbox = gravity_forces(self.mech, Q[ok]) if ok.any() else np.full((1, 2), np.nan)
        out = {"box_covered": bool(ok.all())}
        for i, name in enumerate(("F1", "F4")):
            out[f"max_abs_{name}_N"] = float(np.nanmax(np.abs(self.F[..., i])))
            out[f"max_abs_{name}_measured_box_N"] = float(np.nanmax(np.abs(Fbox[:, i])))
            out[f"force_max_{name}_N"] = float(self.mech.force_max[i])
        return out

    def plot(self, kind: str | None = None, *, ax=None, **options):
        """The force maps in kN with the paper's measured ranges
        (:func:`loadersim.output.map_plots.plot_statics`); returns the Figure.

        ``kind``: "forces" (F1 and F4 side by side), "F1" or "F4" (:attr:`PLOT_KINDS`);
        ``ax``: an Axes to draw "F1" or "F4" into; ``measured=``: other (roll, pitch)
        ranges [rad, peak to peak] for the dashed box.
        """
        from ..output.map_plots import plot_statics

        options.setdefault("measured", (MEASURED_ROLL_RANGE, MEASURED_PITCH_RANGE))
        return plot_statics(self, kind, ax=ax, **options)


def statics_map(
    mech: Mechanism,
    *,
    roll_max: float = np.deg2rad(25.0),
    pitch_max: float = np.deg2rad(25.0),
    n: int = 121,
) -> StaticsMap:
    """Gravity forces F1, F4 on the grid of :func:`~loadersim.mechanism.workspace.workspace_map`.

    Parameters are those of :func:`~loadersim.mechanism.workspace.workspace_map`.
    """
    roll, pitch, Q = angle_grid(roll_max, pitch_max, n, "statics")
    valid = pose_from_angles(mech, Q, strict=False).valid
    F = np.full((*valid.shape, 2), np.nan)
    if valid.any():
        F[valid] = gravity_forces(mech, Q[valid])
    return StaticsMap(mech, roll, pitch, F, valid)
