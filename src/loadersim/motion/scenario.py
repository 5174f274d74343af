"""A ride scenario: terrain, speed, duration, sample rate, seed and machine (:class:`Scenario`).

The generator's functions (:mod:`loadersim.motion.ride_generator`,
:mod:`loadersim.motion.ride_diagnostics`) take a :class:`Scenario`, or its fields as
positional and keyword arguments in the order of :data:`SCENARIO_FIELDS`
(:func:`scenario_from`), so that ``generate(20.0)`` and ``generate(Scenario(20.0))``
are the same ride.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np

from .._core._checks import check_seed
from ..errors import InputError
from .ride_params import RideParameters
from .terrain import gd_n0

__all__ = [
    "DEFAULT_SCENARIO",
    "SCENARIO_FIELDS",
    "Scenario",
    "check_scenario",
    "default_scenario",
    "ride_source",
    "scenario_from",
]


@dataclass(frozen=True)
class Scenario:
    """A ride: terrain, speed, duration, output sample rate and seed.

    Attributes
    ----------
    duration : float [s]
        Length of the record (a warm-up precedes it).
    fs : float [Hz]
        Output sample rate, also the simulation rate.
    terrain_class : str
        ISO 8608 class A-H (:mod:`loadersim.motion.terrain`).
    speed : float [m/s]
        Constant travel speed.
    seed : int
        Random seed of the terrain.
    params : RideParameters
        The machine, cab and tyres.
    """

    duration: float = 180.0
    fs: float = 200.0
    terrain_class: str = "E"
    speed: float = 4.2
    seed: int = 2014
    params: RideParameters = dataclasses.field(default_factory=RideParameters)

    @property
    def rate(self) -> float:
        """Output sample rate [Hz]; deprecated alias of :attr:`fs`."""
        warnings.warn(
            "Scenario.rate is deprecated; use Scenario.fs", DeprecationWarning, stacklevel=2
        )
        return self.fs


#: The scenario arguments of the generator's functions, in positional order.
SCENARIO_FIELDS = tuple(f.name for f in dataclasses.fields(Scenario))

#: The default scenario "rough site": 3 minutes at 200 Hz, ISO 8608 class E (very
#: poor; unpaved, rutted site tracks) at 4.2 m/s (15 km/h, a loader travelling on
#: site in second gear). Its statistics against the paper's: docs/cab-motion.md.
DEFAULT_SCENARIO = Scenario()


def default_scenario() -> Scenario:
    """The "rough site" scenario whose statistics are compared with the paper."""
    return DEFAULT_SCENARIO


def scenario_from(args: tuple, kwargs: dict, *, caller: str) -> Scenario:
    """The :class:`Scenario` of a call's scenario arguments.

    Parameters
    ----------
    args : tuple
        Either one :class:`Scenario`, or up to six of its fields in the order of
        :data:`SCENARIO_FIELDS` (duration, fs, terrain_class, speed, seed, params).
    kwargs : dict
        Fields by name; ``rate`` is accepted as a deprecated alias of ``fs``, and
        ``params=None`` means the default :class:`RideParameters`. Fields not given
        are those of :data:`DEFAULT_SCENARIO`.
    caller : str
        The public function's name, for the messages.

    Raises
    ------
    TypeError
        For arguments a function with these parameters would refuse.
    """
    kwargs = dict(kwargs)
    if "rate" in kwargs:
        if "fs" in kwargs:
            raise TypeError(f"{caller}() got both fs and its old name rate; give fs only")
        warnings.warn(
            f"{caller}(rate=...) is deprecated; use fs=", DeprecationWarning, stacklevel=3
        )
        kwargs["fs"] = kwargs.pop("rate")
    if args and isinstance(args[0], Scenario):
        if len(args) > 1 or kwargs:
            raise TypeError(f"{caller}() takes a Scenario or its fields, not both")
        return args[0]
    if len(args) > len(SCENARIO_FIELDS):
        raise TypeError(f"{caller}() takes at most {len(SCENARIO_FIELDS)} positional arguments")
    given = dict(zip(SCENARIO_FIELDS, args, strict=False))  # fewer args than fields
    for name in kwargs:
        if name not in SCENARIO_FIELDS:
            raise TypeError(f"{caller}() got an unexpected keyword argument {name!r}")
        if name in given:
            raise TypeError(f"{caller}() got multiple values for argument {name!r}")
    given.update(kwargs)
    if given.get("params", DEFAULT_SCENARIO.params) is None:
        del given["params"]
    return dataclasses.replace(DEFAULT_SCENARIO, **given)


def check_scenario(s: Scenario) -> None:
    """Refuse a scenario outside the generator's range (InputError naming the field)."""
    duration, fs, speed = s.duration, s.fs, s.speed
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 s, got {duration!r}")
    if not (np.isfinite(fs) and fs >= 20):
        raise InputError(
            f"sample rate must be >= 20 Hz (fs; the model's modes reach about 12 Hz), got {fs!r}"
        )
    if not (np.isfinite(speed) and 0.1 <= speed <= 15):
        raise InputError(f"speed must be between 0.1 and 15 m/s (loader speeds), got {speed!r}")
    gd_n0(s.terrain_class)
    check_seed(s.seed)


def ride_source(*args, **kwargs) -> str:
    """The ``source`` text of a generated log (written into its header).

    Takes a :class:`Scenario` or its fields (:func:`scenario_from`).
    """
    s = scenario_from(args, kwargs, caller="ride_source")
    return (
        f"loadersim ride generator: ISO 8608 class {str(s.terrain_class).upper()}, "
        f"{s.speed:g} m/s, {s.duration:g} s at {s.fs:g} Hz, seed {s.seed}"
    )
