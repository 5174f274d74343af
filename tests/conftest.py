"""Shared fixtures: the reference design and seeded random states inside its workspace."""

from __future__ import annotations

import numpy as np
import pytest

from loadersim import Mechanism
from loadersim.mechanism.kinematics import pose_from_angles


@pytest.fixture(scope="session")
def mech() -> Mechanism:
    return Mechanism.reference()


def random_q(mech: Mechanism, rng: np.random.Generator, n: int) -> np.ndarray:
    """n seeded random (roll, pitch) inside the strokes (rejection sampling over +-20 deg)."""
    out = np.empty((0, 2))
    while out.shape[0] < n:
        q = rng.uniform(-np.deg2rad(20), np.deg2rad(20), (4 * n, 2))
        valid = pose_from_angles(mech, q, strict=False).valid
        out = np.concatenate([out, q[valid]])
    return out[:n]


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20141001)


def write_sine_log(path, n: int, fs: float = 200.0):
    """A log of n samples at fs [Hz]: roll and pitch rates 0.5 sin(2 pi 1.3 t) and
    0.3 sin(2 pi 2.1 t) rad/s (inside every limit of the reference design), a_z = 9.81."""
    from loadersim.motion.cablog import CabLog, write_log

    t = np.arange(n) / fs
    om = np.zeros((n, 3))
    om[:, 0] = 0.5 * np.sin(2 * np.pi * 1.3 * t)
    om[:, 1] = 0.3 * np.sin(2 * np.pi * 2.1 * t)
    acc = np.zeros_like(om)
    acc[:, 2] = 9.81
    write_log(CabLog(t=t, omega=om, acc=acc, source="test sines"), path)
    return path
