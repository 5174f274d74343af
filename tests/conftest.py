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
