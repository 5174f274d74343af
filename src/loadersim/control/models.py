"""The plant side of the servo loop: :class:`ActuatorModel` and :class:`SensorModel`.

Saturation, force lag, end stops and friction of the actuators; noise and
quantization of the sensors (the settings of :func:`loadersim.control.servo.simulate`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._core._checks import check_number, check_seed
from .._core._values import ValueRecord
from ..errors import InputError
from ..mechanism.dynamics import Friction
from ..mechanism.geometry import Mechanism

__all__ = ["ActuatorModel", "SensorModel"]


def pair(v, what: str, *, positive: bool = False) -> np.ndarray:
    try:
        a = np.broadcast_to(np.asarray(v, dtype=float), (2,)).copy()
    except (TypeError, ValueError):
        raise InputError(
            f"{what} must be a number or two numbers (actuators 1, 4), got {v!r}"
        ) from None
    if not np.all(np.isfinite(a)) or np.any(a < 0) or (positive and np.any(a == 0)):
        bound = "positive" if positive else "non-negative"
        raise InputError(f"{what} must be finite and {bound}, got {a}")
    return a


def positive(v, what: str, *, allow_none: bool = False) -> float | None:
    """A finite positive number (or None with ``allow_none``), else an InputError."""
    return None if v is None and allow_none else check_number(v, what, positive=True)


@dataclass(frozen=True, eq=False)
class ActuatorModel(ValueRecord):
    """Settings of the actuators in :func:`loadersim.control.servo.simulate`.

    Parameters
    ----------
    saturate : bool, default True
        Clip the commanded force to +-``force_max``.
    force_max : array-like, shape (2,) [N], optional
        Default: the design's force limits (``mech.force_max``).
    lag_hz : float, optional [Hz]
        Bandwidth f_a of a first-order force lag F' = 2 pi f_a (F_cmd - F); None
        (default): the force follows the command at once.
    end_stop_stiffness : float [N/m], default 1e8
    end_stop_damping : float [N s/m], default 2e5
        Beyond its stroke an actuator meets a one-sided spring-damper,
        F_stop = -k p - c p_dot for penetration p > 0 (limited to push the actuator
        back, never to pull); 1e8 N/m and 2e5 N s/m damp a ~1000 kg actuator mass
        with zeta ~ 0.3 at ~50 Hz, which 4 RK4 sub-steps of 1 ms resolve.
    friction : Friction, optional
        Actuator friction in the plant (see :class:`loadersim.mechanism.dynamics.Friction`);
        None: the plant design's (``mech.friction``, often None: frictionless).
    """

    saturate: bool = True
    force_max: np.ndarray | None = None
    lag_hz: float | None = None
    end_stop_stiffness: float = 1e8
    end_stop_damping: float = 2e5
    friction: Friction | None = None

    def __post_init__(self):
        if self.force_max is not None:
            object.__setattr__(
                self, "force_max", pair(self.force_max, "force_max [N]", positive=True)
            )
        object.__setattr__(self, "lag_hz", positive(self.lag_hz, "lag_hz [Hz]", allow_none=True))
        for name in ("end_stop_stiffness", "end_stop_damping"):
            v = float(pair(getattr(self, name), name)[0])
            object.__setattr__(self, name, v)
        if self.friction is not None and not isinstance(self.friction, Friction):
            raise InputError(
                f"friction must be a Friction or None, got {type(self.friction).__name__}"
            )

    def __hash__(self) -> int:
        # Equal models (ValueRecord's ==, field by field) have these fields equal.
        return hash((self.saturate, self.lag_hz, self.end_stop_stiffness, self.end_stop_damping))

    def limits(self, mech: Mechanism) -> np.ndarray:
        """The force limits used, shape (2,) [N]."""
        return mech.force_max.copy() if self.force_max is None else self.force_max.copy()


@dataclass(frozen=True, eq=False)
class SensorModel(ValueRecord):
    """Settings of the length and rate sensors (seeded, reproducible).

    Measured = quantize(true + noise): noise ~ N(0, sigma) drawn at each control
    instant from ``numpy.random.default_rng(seed)``, then rounded to the
    resolution (0: no quantization).

    Parameters
    ----------
    noise_s : float or array-like, shape (2,) [m]
    noise_sd : float or array-like, shape (2,) [m/s]
    resolution_s : float or array-like, shape (2,) [m]
    resolution_sd : float or array-like, shape (2,) [m/s]
    seed : int, default 0
    """

    noise_s: np.ndarray = 0.0
    noise_sd: np.ndarray = 0.0
    resolution_s: np.ndarray = 0.0
    resolution_sd: np.ndarray = 0.0
    seed: int = 0

    def __post_init__(self):
        for name in ("noise_s", "noise_sd", "resolution_s", "resolution_sd"):
            object.__setattr__(self, name, pair(getattr(self, name), name))
        check_seed(self.seed)

    def noise(self, n: int) -> np.ndarray:
        """The noise of n control instants, shape (n, 4): (s1, s4, sd1, sd4) [m, m/s]."""
        sigma = np.concatenate([self.noise_s, self.noise_sd])
        if not np.any(sigma):
            return np.zeros((n, 4))
        return np.random.default_rng(self.seed).normal(size=(n, 4)) * sigma

    @property
    def resolution(self) -> np.ndarray:
        """(s1, s4, sd1, sd4) resolutions, shape (4,)."""
        return np.concatenate([self.resolution_s, self.resolution_sd])
