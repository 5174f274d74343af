"""How to read a cab-motion log: the file's column names and units (:func:`log_read_options`).

The units of the file's columns (:data:`TIME_UNITS`, :data:`OMEGA_UNITS`,
:data:`ACC_UNITS`), the column mapping (canonical name -> the file's name), and the
names IMU exports commonly give their columns (:data:`ALIASES`), recognised when
the canonical name is not in the file (:meth:`ReadOptions.resolved`). Messages name
an option as the caller spells it: ``time_unit='ms'`` from Python, ``--time-unit ms``
at the command line (``option_names="cli"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..errors import InputError, LogError
from .logs import COLUMNS

__all__ = [
    "ACC_COLUMNS",
    "ACC_UNITS",
    "ALIASES",
    "OMEGA_UNITS",
    "REQUIRED_COLUMNS",
    "TIME_UNITS",
    "ReadOptions",
    "log_read_options",
]

#: The columns every log needs: planning uses only time and the roll and pitch rates.
REQUIRED_COLUMNS = ("t", "omega_x", "omega_y")
#: The accelerometer's columns: all three or none (a gyro-only log).
ACC_COLUMNS = ("a_x", "a_y", "a_z")

#: Unit factors to SI, by option value.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
OMEGA_UNITS = {"rad/s": 1.0, "deg/s": math.pi / 180.0}
ACC_UNITS = {"m/s2": 1.0, "m/s^2": 1.0, "g": 9.80665}

#: Names IMU exports give their columns (compared in lower case, after a leading
#: ``field.`` of ``rostopic echo -p``): used where the canonical name is absent.
ALIASES = {
    "t": ("t", "time", "timestamp", "stamp", "header.stamp"),
    **{
        f"omega_{x}": (
            f"omega_{x}",
            f"w{x}",
            f"g{x}",
            f"gyro_{x}",
            f"gyr_{x}",
            f"angular_velocity.{x}",
            f"angular_velocity_{x}",
        )
        for x in "xyz"
    },
    **{
        f"a_{x}": (
            f"a_{x}",
            f"a{x}",
            f"acc_{x}",
            f"accel_{x}",
            f"linear_acceleration.{x}",
            f"linear_acceleration_{x}",
        )
        for x in "xyz"
    },
}

#: The command-line flag of each reading option (messages with ``option_names="cli"``).
_FLAGS = {
    "time_unit": "--time-unit",
    "omega_unit": "--omega-unit",
    "acc_unit": "--accel-unit",
    "resample": "--resample",
    "columns": "--column",
}


def _normal(name: str) -> str:
    n = name.strip().lower()
    return n.removeprefix("field.")


@dataclass(frozen=True)
class ReadOptions:
    """How to read a log: the column names and units of the file, and the checks.

    ``mapping``: canonical name -> the file's name, for every canonical name;
    ``explicit``: the canonical names the caller mapped; ``notes``: what
    :meth:`resolved` recognised.
    """

    mapping: dict
    time_unit: str = "s"
    omega_unit: str = "rad/s"
    acc_unit: str = "m/s2"
    resample: bool = False
    check_units: bool = True
    option_names: str = "python"
    explicit: tuple = ()
    notes: tuple = ()

    @property
    def ts(self) -> float:
        return TIME_UNITS[self.time_unit]

    @property
    def ws(self) -> float:
        return OMEGA_UNITS[self.omega_unit]

    @property
    def acs(self) -> float:
        return ACC_UNITS[self.acc_unit]

    @property
    def cli(self) -> bool:
        return self.option_names == "cli"

    def name(self, option: str) -> str:
        """The option as the caller spells it: ``--time-unit`` or ``time_unit``."""
        return _FLAGS[option] if self.cli else option

    def hint(self, option: str, value) -> str:
        """``pass --time-unit ms`` or ``pass time_unit='ms'``."""
        if option == "resample":
            return "pass --resample" if self.cli else "pass resample=True"
        return f"pass {_FLAGS[option]} {value}" if self.cli else f"pass {option}={value!r}"

    def map_hint(self, canonical: str) -> str:
        """How to map a column: ``--column a_y=NAME`` or ``columns={'a_y': NAME}``."""
        return f"--column {canonical}=NAME" if self.cli else f"columns={{{canonical!r}: NAME}}"

    def resolved(self, header, path) -> ReadOptions:
        """The mapping for a file with column names ``header``.

        A canonical name the caller did not map is read from the column of that name,
        or else from the one column whose name is one of its :data:`ALIASES`; which
        ones were recognised is said in ``notes``. Two canonical names on one column,
        or two columns that both look like one, are refused.
        """
        mapping = {c: self.mapping[c] for c in self.explicit}
        taken = {v: c for c, v in mapping.items()}
        found = []
        for c in COLUMNS:
            if c in mapping:
                continue
            like = [h for h in header if _normal(h) in ALIASES[c]]
            hits = [h for h in like if h not in taken]
            exact = [h for h in hits if h == c]
            if len(hits) > 1 and not exact:
                names = ", ".join(map(repr, hits[:-1])) + f" and {hits[-1]!r}"
                raise LogError(
                    f"{path}: columns {names} each look like {c}; choose one with "
                    f"{self.map_hint(c)}"
                )
            if like and not hits:
                h = like[0]
                raise LogError(
                    f"{path}: column {h!r} is read as {taken[h]} ({self.name('columns')} "
                    f"{taken[h]}={h}); map {c} too, with {self.map_hint(c)}"
                )
            mapping[c] = (exact or hits or [c])[0]
            if hits and mapping[c] != c:
                found.append(c)
            taken.setdefault(mapping[c], c)
        notes = self.notes
        if found:
            used = ",".join(f"{c}={mapping[c]}" for c in COLUMNS if mapping[c] in header)
            how = "--column CANONICAL=NAME" if self.cli else "columns={CANONICAL: NAME}"
            notes += (f"columns recognised by name: {used} (change with {how})",)
        return replace(self, mapping=mapping, notes=notes)


def _unit(ro_name: str, value: str, table: dict, cli: bool) -> None:
    if value in table:
        return
    allowed = ", ".join(table)
    if cli:
        raise InputError(f"{_FLAGS[ro_name]} {value!r}: choose one of {allowed}")
    raise InputError(f"{ro_name} must be one of {allowed}, got {value!r}")


def log_read_options(
    columns=None,
    time_unit="s",
    omega_unit="rad/s",
    acc_unit="m/s2",
    resample=False,
    check_units=True,
    option_names="python",
) -> ReadOptions:
    """Check the reading options of :func:`read_log` (unit names, column mapping)."""
    if option_names not in ("python", "cli"):
        raise InputError(f"option_names must be 'python' or 'cli', got {option_names!r}")
    cli = option_names == "cli"
    _unit("time_unit", time_unit, TIME_UNITS, cli)
    _unit("omega_unit", omega_unit, OMEGA_UNITS, cli)
    _unit("acc_unit", acc_unit, ACC_UNITS, cli)
    flag = _FLAGS["columns"] if cli else "columns"
    mapping = dict(zip(COLUMNS, COLUMNS, strict=True))
    by_file: dict[str, str] = {}
    for k, v in (columns or {}).items():
        if k not in mapping:
            raise InputError(f"{flag} {k}={v}: unknown name {k!r}; use one of {', '.join(COLUMNS)}")
        if not isinstance(v, str) or not v.strip():
            raise InputError(f"{flag} {k}={v!r}: give the name of a column of the file")
        if v in by_file:
            raise InputError(
                f"{flag}: column {v!r} is mapped to both {by_file[v]} and {k}; give each "
                "column of the file one canonical name"
            )
        by_file[v] = k
        mapping[k] = v
    return ReadOptions(
        mapping,
        time_unit,
        omega_unit,
        acc_unit,
        bool(resample),
        bool(check_units),
        option_names,
        explicit=tuple(columns or ()),
    )
