"""A catalogue of actuators: what an optimised design may be built with.

The catalogue is a small TOML file (format 1), its entries in the order of preference::

    format = 1
    description = "..."
    [[actuator]]
    name = "SC40-200"
    stroke_m = [0.35, 0.55]   # pin-to-pin length, retracted and extended [m]
    speed_m_s = 1.0           # rated speed [m/s]
    force_N = 20100.0         # rated force [N]
    accel_m_s2 = 20.0         # optional (default: the design format's 20 m/s^2)

For each actuator of a design, :meth:`Catalogue.choose` takes the first entry that
holds its needs (the lengths, the peak speed and the peak force); when none does, the
entry that misses least and by how much (the optimisation's penalty). The shipped
example, ``loadersim/data/actuators.toml`` (:func:`example_catalogue`), is illustrative.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import DesignError, InputError
from ..mechanism.limits import DEFAULT_ACCEL_M_S2, ActuatorLimits

__all__ = ["Catalogue", "Need", "example_catalogue", "misfit", "read_catalogue"]

_KEYS = ("name", "stroke_m", "speed_m_s", "force_N", "accel_m_s2")


@dataclass(frozen=True)
class Need:
    """What one actuator of a design needs: its lengths, peak speed and peak force.

    Attributes
    ----------
    s_min, s_max : float [m]
        Shortest and longest length (NaN where the design cannot be assembled).
    speed : float [m/s]
        Peak |s_dot|.
    force : float [N]
        Peak |F|.
    """

    s_min: float
    s_max: float
    speed: float
    force: float


def misfit(limits: ActuatorLimits, need: Need) -> float:
    """How far ``limits`` miss ``need`` (0: they hold it), dimensionless.

    The lengths beyond the stroke in units of the stroke, plus the relative excess
    of the peak speed and of the peak force; inf when a length is NaN.
    """
    if not (np.isfinite(need.s_min) and np.isfinite(need.s_max)):
        return float("inf")
    stroke = limits.stroke_max - limits.stroke_min
    return float(
        max(0.0, limits.stroke_min - need.s_min) / stroke
        + max(0.0, need.s_max - limits.stroke_max) / stroke
        + max(0.0, need.speed / limits.speed_max - 1.0)
        + max(0.0, need.force / limits.force_max - 1.0)
    )


@dataclass(frozen=True)
class Catalogue:
    """Actuators to choose from, in the order of preference.

    Attributes
    ----------
    names : tuple of str
    limits : tuple of ActuatorLimits
    source : str
        Where the catalogue was read from.
    """

    names: tuple[str, ...]
    limits: tuple[ActuatorLimits, ...]
    source: str = ""

    def choose(self, need: Need) -> tuple[int, float]:
        """(index, misfit) of the first entry that holds ``need`` (misfit 0), else of
        the entry that misses least (the first of equals)."""
        scores = [misfit(lim, need) for lim in self.limits]
        for i, m in enumerate(scores):
            if m == 0.0:
                return i, 0.0
        i = int(np.argmin(scores))
        return i, scores[i]


def _entry(i: int, e, where: str) -> tuple[str, ActuatorLimits]:
    """The name and limits of the catalogue's ``[[actuator]]`` number i (from 1)."""
    at = f"{where}: [[actuator]] {i}"
    if not isinstance(e, dict):
        raise InputError(f"{at} must be a table")
    extra = [k for k in e if k not in _KEYS]
    if extra:
        raise InputError(f"{at}: unknown key {extra[0]!r}; an entry reads {', '.join(_KEYS)}")
    name = e.get("name", f"actuator {i}")
    stroke = e.get("stroke_m")
    if not (isinstance(stroke, list) and len(stroke) == 2):
        raise InputError(f"{at} ({name}): stroke_m must be [min, max] in metres")
    try:
        nums = [*stroke, e["speed_m_s"], e["force_N"], e.get("accel_m_s2", DEFAULT_ACCEL_M_S2)]
    except KeyError as exc:
        raise InputError(f"{at} ({name}): missing key {exc.args[0]}") from None
    if any(isinstance(v, bool) or not isinstance(v, int | float) for v in nums):
        raise InputError(f"{at} ({name}): stroke_m, speed_m_s, force_N must be numbers")
    try:
        return str(name), ActuatorLimits(*(float(v) for v in nums))
    except DesignError as exc:
        raise InputError(f"{at} ({name}): {exc}") from None


def catalogue_from_dict(data: dict, where: str = "catalogue") -> Catalogue:
    """A :class:`Catalogue` from the dictionary form of its TOML file (module docstring)."""
    if data.get("format", 1) != 1:
        raise InputError(f"{where}: unsupported catalogue format {data.get('format')!r}; give 1")
    extra = [k for k in data if k not in ("format", "description", "actuator")]
    if extra:
        raise InputError(
            f"{where}: unknown key {extra[0]!r}; a catalogue reads format, description and "
            "[[actuator]] tables"
        )
    entries = data.get("actuator")
    if not (isinstance(entries, list) and entries):
        raise InputError(f"{where}: no [[actuator]] entries; give at least one")
    parsed = [_entry(i + 1, e, where) for i, e in enumerate(entries)]
    return Catalogue(
        names=tuple(n for n, _ in parsed), limits=tuple(lim for _, lim in parsed), source=where
    )


def read_catalogue(path) -> Catalogue:
    """Read a catalogue file (TOML, module docstring).

    Raises
    ------
    InputError
        Naming the file (and the entry and key) when it is unreadable, not TOML or
        not a catalogue.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: no such catalogue file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the catalogue ({exc})") from None
    return catalogue_from_dict(data, str(path))


def example_catalogue() -> Catalogue:
    """The shipped, illustrative catalogue ``loadersim/data/actuators.toml``."""
    text = resources.files("loadersim").joinpath("data/actuators.toml").read_text("utf-8")
    return catalogue_from_dict(tomllib.loads(text), "loadersim/data/actuators.toml")
