"""The demand between the samples of a source slower than the loop (docs/live.md).

:class:`InputHold`: a zero-order hold of the newest sample, or a causal linear
interpolation between the last two, delayed by one input interval.
"""

from __future__ import annotations

from ..errors import InputError
from .packets import InputSample

__all__ = ["InputHold"]


class InputHold:
    """The demand between the samples of a source slower than the loop.

    Parameters
    ----------
    mode : {"hold", "linear"}
        "hold": the newest sample's omega (zero-order hold). "linear": linear
        interpolation between the last two samples, delayed by one input interval so
        that it is causal: from the newest sample's ``arrival_ns`` on, the value moves
        from the previous sample's omega to the newest one's over ``t_k - t_{k-1}``
        (the samples' own time steps) and stays there; the first sample is held.
    speed : float
        Sample seconds per second of the loop's clock (a replay at ``speed``).
    """

    def __init__(self, mode: str = "hold", *, speed: float = 1.0) -> None:
        if mode not in ("hold", "linear"):
            raise InputError(f"mode={mode!r}: give 'hold' or 'linear'")
        self.mode, self.speed = mode, float(speed)
        self.reset()

    def reset(self) -> None:
        """Forget the samples (the value is zeros until the next push)."""
        self.sample: InputSample | None = None
        self._prev: InputSample | None = None

    def push(self, sample: InputSample) -> None:
        """Take the newest sample."""
        self._prev, self.sample = self.sample, sample

    def value(self, now_ns: int) -> tuple[float, float, float]:
        """(omega_x, omega_y, omega_z) [rad/s] at ``now_ns``; zeros before any sample."""
        new, old = self.sample, self._prev
        if new is None:
            return (0.0, 0.0, 0.0)
        step = new.t - old.t if old is not None else 0.0
        if self.mode == "hold" or not step > 0.0:
            return new.omega
        f = (now_ns - new.arrival_ns) * 1e-9 * self.speed / step
        if f >= 1.0:
            return new.omega
        f = max(f, 0.0)
        a, b = old.omega, new.omega
        return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]))
