"""Motion specifications: the figures a synthesised record meets, and their TOML file.

A specification (:class:`MotionSpec`) gives the band of the rates' content, their
peaks, the angle ranges and the peak horizontal specific forces: the figures the
paper reports for its loader (:data:`loadersim.motion.spectra.PAPER_STATS`). The
built-in ``paper`` is ``loadersim/data/spec_paper.toml``; other files have the same
keys (docs/cab-motion.md, "Motion from a specification"):

* ``name``: the specification's name in the log's source (default: the file's stem)
* ``band_hz``: ``[f_lo, f_hi]`` [Hz]: the rates' band; 95 % of their power below ``f_hi``
* ``peak_omega_x_rad_s``: max |roll rate| [rad/s]
* ``peak_omega_y_rad_s``: max |pitch rate| [rad/s]
* ``roll_range_deg``: roll peak to peak [deg]
* ``pitch_range_deg``: pitch peak to peak [deg]
* ``peak_a_x_m_s2``: max |a_x| [m/s^2]
* ``peak_a_y_m_s2``: max |a_y| [m/s^2]
* ``duration_s``: length of the record [s] (default 180)
* ``crest_factor``: largest |rate| / r.m.s. the crest-factor control allows (default 3.5)

Every refusal is one line starting with the file as the user typed it and naming the
key and the value, e.g. ``spec.toml: roll_range_deg = -1: give a number > 0``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path

from .._core._toml import read_toml
from ..errors import InputError

__all__ = ["BUILT_IN", "MAX_RANGE_DEG", "MotionSpec", "load_spec", "spec_from_dict"]

#: The built-in specifications (``--spec NAME``) and their files in ``loadersim/data``.
BUILT_IN = {"paper": "spec_paper.toml"}
#: Largest angle range [deg]: the log's small-angle specific force (+-15 deg, as the
#: ride generator's ``MAX_MACHINE_ANGLE``).
MAX_RANGE_DEG = 30.0
#: Bounds of ``crest_factor``: below 2 the clipping cannot restore the band; above 6
#: no 3-minute Gaussian record has such a peak.
CREST_BOUNDS = (2.0, 6.0)

_FIGURES = (
    ("peak_omega_x_rad_s", "max_abs_omega_x"),
    ("peak_omega_y_rad_s", "max_abs_omega_y"),
    ("peak_a_x_m_s2", "max_abs_a_x"),
    ("peak_a_y_m_s2", "max_abs_a_y"),
    ("roll_range_deg", "roll_range_deg"),
    ("pitch_range_deg", "pitch_range_deg"),
)


@dataclass(frozen=True)
class MotionSpec:
    """What a synthesised record must meet (field names are the file's keys).

    Attributes
    ----------
    name : str
    band_hz : tuple of float, length 2 [Hz]
        Lowest and highest frequency of the rates' content; 95 % of the rates'
        power lies below the second (``content_hz`` of
        :func:`~loadersim.motion.spectra.cab_stats`).
    peak_omega_x_rad_s, peak_omega_y_rad_s : float [rad/s]
    roll_range_deg, pitch_range_deg : float [deg]
        Peak to peak, as :func:`~loadersim.motion.spectra.cab_stats` measures them
        (degrees, as :class:`~loadersim.motion.spectra.CabStats`).
    peak_a_x_m_s2, peak_a_y_m_s2 : float [m/s^2]
    duration_s : float [s]
    crest_factor : float
        Largest |rate| / its r.m.s. the crest-factor control clips at.
    """

    name: str
    band_hz: tuple[float, float]
    peak_omega_x_rad_s: float
    peak_omega_y_rad_s: float
    roll_range_deg: float
    pitch_range_deg: float
    peak_a_x_m_s2: float
    peak_a_y_m_s2: float
    duration_s: float = 180.0
    crest_factor: float = 3.5

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InputError(f"name = {self.name!r}: give a non-empty text")
        band = self.band_hz
        if (
            not isinstance(band, list | tuple)
            or len(band) != 2
            or not all(_finite(v) for v in band)
            or not 0 < band[0] < band[1]
        ):
            raise InputError(f"band_hz = {_shown(band)}: give [f_lo, f_hi] with 0 < f_lo < f_hi")
        object.__setattr__(self, "band_hz", (float(band[0]), float(band[1])))
        given = {f.name: getattr(self, f.name) for f in fields(self)[2:]}
        for key, v in given.items():
            if not _finite(v) or v <= 0:
                raise InputError(f"{key} = {_shown(v)}: give a number > 0")
            object.__setattr__(self, key, float(v))
        for key in ("roll_range_deg", "pitch_range_deg"):
            if getattr(self, key) > MAX_RANGE_DEG:
                raise InputError(
                    f"{key} = {_shown(given[key])}: give at most {MAX_RANGE_DEG:g} deg "
                    "(the log's specific force is linearised in the angles)"
                )
        lo, hi = CREST_BOUNDS
        if not lo <= self.crest_factor <= hi:
            raise InputError(
                f"crest_factor = {_shown(given['crest_factor'])}: give a number from "
                f"{lo:g} to {hi:g}"
            )

    def axis(self, i: int) -> tuple[float, float, str]:
        """(peak rate [rad/s], range [deg], the range's key) of roll (0) or pitch (1)."""
        if i == 0:
            return self.peak_omega_x_rad_s, self.roll_range_deg, "roll_range_deg"
        return self.peak_omega_y_rad_s, self.pitch_range_deg, "pitch_range_deg"

    def targets(self) -> dict[str, float]:
        """The figures in :data:`~loadersim.motion.spectra.PAPER_STATS`'s keys."""
        out = {stat: getattr(self, key) for key, stat in _FIGURES}
        return out | {"content_hz": self.band_hz[1]}


def _finite(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _shown(v) -> str:
    return repr(v) if isinstance(v, str) else str(v)


def spec_from_dict(d: dict, where: str, *, default_name: str = "") -> MotionSpec:
    """The specification of a file's dictionary form ``d``; ``where`` starts every message."""
    keys = [f.name for f in fields(MotionSpec)]
    extra = [k for k in d if k not in keys]
    if extra:
        raise InputError(
            f"{where}: unknown key {extra[0]!r}; a specification has {', '.join(keys)}"
        )
    missing = [k for k in keys[1:8] if k not in d]
    if missing:
        raise InputError(
            f"{where}: missing key {missing[0]!r} (a specification needs {', '.join(keys[1:8])})"
        )
    try:
        return MotionSpec(**({"name": default_name} | d))
    except InputError as e:
        raise InputError(f"{where}: {e}") from None


def load_spec(source: str | Path, *, option: str = "") -> MotionSpec:
    """A built-in specification by name (:data:`BUILT_IN`) or a TOML file.

    ``option``: the command-line option that gave ``source``, named when it is
    neither a built-in name nor a file.

    Raises
    ------
    InputError
        One line naming ``source`` as given: no such file, not TOML, a bad key.
    """
    where = str(source)
    if where in BUILT_IN:
        text = resources.files("loadersim").joinpath(f"data/{BUILT_IN[where]}").read_text("utf-8")
        return spec_from_dict(tomllib.loads(text), where, default_name=where)
    path = Path(source)
    missing = (
        f"{option + ' ' if option else ''}{where}: no such file, and not a built-in "
        f"specification ({', '.join(BUILT_IN)})"
    )
    d = read_toml(path, "a TOML specification", missing=missing)
    return spec_from_dict(d, where, default_name=path.stem)
