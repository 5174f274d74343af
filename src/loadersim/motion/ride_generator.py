"""The ride generator: the road under the wheels and the cab motion it makes, as a log.

:func:`generate` returns a :class:`~loadersim.motion.logs.CabLog`,
:func:`generate_chunks` the same samples chunk by chunk in bounded memory; both take
a :class:`~loadersim.motion.scenario.Scenario` or its fields, and ``method`` chooses
the model's loop (:meth:`loadersim.motion.ride_model.RideModel.simulate`).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from scipy.signal import lfilter

from .logs import CabLog
from .ride_model import RideModel, RideRangeError
from .ride_params import G, RideParameters
from .scenario import Scenario, check_scenario, ride_source, scenario_from
from .terrain import TrackGenerator

__all__ = [
    "RoadInput",
    "generate",
    "generate_chunks",
    "road_chunks",
    "run_ride",
    "scenario_log",
]


def generate_chunks(
    *args,
    chunk: int = 65536,
    lift_off: np.ndarray | None = None,
    method: str = "compiled",
    **kwargs,
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Generate a ride chunk by chunk: yields ``(t, omega, acc)`` per chunk.

    Memory stays bounded whatever the duration, so long rides stream to disk. The
    state is carried from chunk to chunk, so the concatenated chunks equal
    :func:`generate` bit for bit whatever ``chunk`` is.

    Parameters
    ----------
    *args, **kwargs
        The scenario: a :class:`~loadersim.motion.scenario.Scenario`, or its fields
        ``duration`` [s], ``fs`` [Hz] (output and simulation rate; ``rate`` is a
        deprecated alias), ``terrain_class`` (ISO 8608 class A-H), ``speed`` [m/s],
        ``seed`` and ``params`` (:class:`~loadersim.motion.ride_params.RideParameters`),
        positional in that order or by name; the defaults are the default scenario.
    chunk : int
        Samples per chunk.
    lift_off : ndarray of int, shape (3,), optional
        If given, the number of output samples during which the front-left, the
        front-right and the rear contact are off the ground is added to it.
    method : {"compiled", "reference"}
        The model's loop: the compiled kernel (default) or its plain NumPy reference
        (slow; equal to 1.4e-12 of the peak, ``tests/motion/test_ride.py``).

    Yields
    ------
    t : ndarray, shape (m,) [s]
    omega : ndarray, shape (m, 3) [rad/s]
        Cab angular velocity; omega_z is zero (no yaw in the model).
    acc : ndarray, shape (m, 3) [m/s^2]
        Specific force at the sensor point in cab axes (accelerometer reading).
    """
    s = scenario_from(args, kwargs, caller="generate_chunks")
    t_index = 0
    for _, start, y, off, _ in run_ride(s, chunk, method=method):
        if start >= 0:  # the record (not the warm-up)
            m = y.shape[1]
            if lift_off is not None:
                lift_off += off
            t = (t_index + np.arange(m)) / float(s.fs)
            t_index += m
            omega = np.zeros((m, 3))
            omega[:, :2] = y[:2].T
            accel = np.ascontiguousarray(y[2:5].T)
            accel[:, 2] += G
            yield t, omega, accel


def generate(
    *args, lift_off: np.ndarray | None = None, method: str = "compiled", **kwargs
) -> CabLog:
    """Generate a ride and return it as a :class:`~loadersim.motion.logs.CabLog`.

    Same parameters as :func:`generate_chunks` (a Scenario or its fields,
    ``lift_off``, ``method``); the default arguments are the default scenario
    ("rough site").
    """
    s = scenario_from(args, kwargs, caller="generate")
    parts = list(generate_chunks(s, lift_off=lift_off, method=method))
    t = np.concatenate([c[0] for c in parts])
    omega = np.concatenate([c[1] for c in parts])
    accel = np.concatenate([c[2] for c in parts])
    return CabLog(t=t, omega=omega, acc=accel, source=ride_source(s), has_omega_z=False)


def scenario_log(s: Scenario) -> CabLog:
    """Generate the ride of a :class:`~loadersim.motion.scenario.Scenario`."""
    return generate(s)


def run_ride(s: Scenario, chunk: int, *, states: bool = False, method: str = "compiled"):
    """Check the scenario, build the model and run it over the road, chunk by chunk.

    Yields ``(u, start, y, off, xs)`` per chunk: the road input, the index of the
    chunk's first sample in the record (negative in the warm-up), the outputs, the
    samples with each contact lost and (with ``states``) the states, else None. A
    ride that leaves the model's range raises
    :class:`~loadersim.motion.ride_model.RideRangeError` saying when.
    """
    check_scenario(s)
    fs = float(s.fs)
    model = RideModel(s.params, fs)
    x = model.initial_state()
    for u, start in road_chunks(s, chunk):
        try:
            y, x, off, *xs = model.simulate(u, x, states=states, method=method)
        except RideRangeError as e:
            k = start + e.sample
            when = f" at t = {k / fs:.3f} s" if k >= 0 else " before the record starts"
            raise RideRangeError(e.motion, e.angle, k, when) from None
        yield u, start, y, off, (xs[0] if states else None)


def road_chunks(s: Scenario, chunk: int = 65536):
    """The road at the contacts for the ride of ``s``, chunk by chunk: yields ``(u, start)``.

    ``u`` (6, m) is the height under the front-left, front-right wheels and the mean
    under the rear axle [m], then their rates [m/s] (:class:`RoadInput`); ``start`` is
    the index of the chunk's first sample in the record, negative for the warm-up that
    precedes it: the terrain over the wheel base, so that the rear axle has a road, plus
    20 s of settling, so that the record starts in steady state.
    """
    p, fs = s.params, float(s.fs)
    n_total = round(s.duration * fs)
    ds = s.speed / fs
    tracks = TrackGenerator(s.terrain_class, ds, p.track, s.seed, beta=p.coherence_beta)
    road = RoadInput(p, ds, fs)
    warm = road.delay + round(20.0 * fs)
    produced = -warm
    while produced < n_total:
        m = min(chunk, n_total - produced) if produced >= 0 else min(chunk, -produced)
        yield road.next(tracks.next(m)), produced
        produced += m


class RoadInput:
    """The model's road input from the two tracks under the front wheels, at constant speed.

    Each chunk of the raw tracks (2, m) (left, right; one sample per ``ds`` [m] of travel)
    becomes the input ``u`` (6, m) of :class:`~loadersim.motion.ride_model.RideModel`:
    the tyres' enveloping of short waves (a first-order low-pass in distance, corner
    0.443 / contact length, the -3 dB point of the contact-patch moving average), the
    rear wheels on the same tracks ``delay = round(wheel_base / ds)`` samples later (flat
    before the start), the rear axle's mean, and each height's rate by the backward
    difference (zero at the first sample). The state carries over from chunk to chunk.
    """

    def __init__(self, p: RideParameters, ds: float, fs: float) -> None:
        self.fs = float(fs)
        self.delay = round(p.wheel_base / ds)
        ne = 0.443 / p.tyre_contact_length
        self._a = float(np.exp(-2 * np.pi * ne * ds))
        self._zi = np.zeros((2, 1))
        # The last `delay` samples of the road the front wheels have run over (flat
        # before the start): the rear wheels are on them now.
        self._history = np.zeros((2, self.delay))
        self._prev = None

    def next(self, raw: np.ndarray) -> np.ndarray:
        """The input (6, m) for the next ``m`` samples of the raw tracks ``raw`` (2, m) [m]."""
        a, m = self._a, raw.shape[1]
        front, self._zi = lfilter([1.0 - a], [1.0, -a], raw, axis=1, zi=self._zi)
        road = np.concatenate([self._history, front], axis=1)
        rear, self._history = road[:, :m], road[:, m:]
        r = np.vstack([front, rear.mean(axis=0, keepdims=True)])
        last = r[:, :1] if self._prev is None else self._prev
        rdot = np.diff(np.concatenate([last, r], axis=1), axis=1) * self.fs
        self._prev = r[:, -1:]
        return np.vstack([r, rdot])
