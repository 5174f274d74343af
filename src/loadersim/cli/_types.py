"""Number and choice types of the command line's options and arguments.

A value the user types is checked where click parses it, before any file is read or
written: a number must be finite and within its bounds, a choice one of its values.
What is refused is one line that names the option or argument *as typed* and says
what to give instead::

    --bandwidth-hz 0: give a finite number > 0 [Hz]
    S4 = nan: give a finite number [m]

The refusal is an :class:`~loadersim.errors.InputError`, printed as every other
value the run refuses (``loadersim: error: ...``, status 2). The bounds also appear in
``--help`` (click's ``[x>0]``). This module imports only click and
:mod:`loadersim.errors` (the types are built when ``loadersim --help`` runs).
"""

from __future__ import annotations

import math

import click

from ..errors import InputError

__all__ = ["Choice", "Number", "Whole", "positive", "typed"]


def typed(param: click.Parameter | None, value) -> str:
    """``value`` as the user gave it: ``--rate-hz 0`` for an option, ``S4 = nan`` for an
    argument (its name in the usage line)."""
    text = value if isinstance(value, str) else format(value, "g")
    if isinstance(param, click.Option):
        return f"{max(param.opts, key=len)} {text}"
    if param is not None:
        return f"{param.human_readable_name} = {text}"
    return text


class _Bounded:
    """What :class:`Number` and :class:`Whole` share: parse with ``parse``, then refuse
    a non-finite value or one outside [min, max] (open ends where asked) in one line."""

    parse: click.ParamType
    noun = "a finite number"

    def __init__(self, unit: str = "", hint: str = "", **bounds) -> None:
        super().__init__(**bounds)
        self.unit, self.hint = unit, hint

    def wanted(self) -> str:
        """What to give, e.g. ``a finite number > 0 [Hz]``."""
        lo = "" if self.min is None else f"{'>' if self.min_open else '>='} {self.min:g}"
        hi = "" if self.max is None else f"{'<' if self.max_open else '<='} {self.max:g}"
        bounds = " and ".join(b for b in (lo, hi) if b)
        return (
            self.noun
            + (f" {bounds}" if bounds else "")
            + (f" [{self.unit}]" if self.unit else "")
            + (f" ({self.hint})" if self.hint else "")
        )

    def _inside(self, x: float) -> bool:
        above = self.min is None or (x > self.min if self.min_open else x >= self.min)
        below = self.max is None or (x < self.max if self.max_open else x <= self.max)
        return above and below

    def convert(self, value, param, ctx):
        try:
            x = self.parse.convert(value, param, ctx)
        except click.BadParameter:
            raise InputError(f"{typed(param, value)}: give {self.wanted()}") from None
        if not (math.isfinite(x) and self._inside(x)):
            raise InputError(f"{typed(param, value)}: give {self.wanted()}")
        return x


class Number(_Bounded, click.FloatRange):
    """A finite real number within optional bounds.

    Parameters
    ----------
    unit : str
        The unit the number is in, for the message (``"Hz"``).
    hint : str
        Why the bounds are what they are, for the message.
    min, max, min_open, max_open
        The bounds, as :class:`click.FloatRange`'s.
    """

    name = "float"
    parse = click.FLOAT


def positive(unit: str) -> Number:
    """A finite number > 0 in ``unit`` (a frequency, a duration)."""
    return Number(unit=unit, min=0, min_open=True)


class Whole(_Bounded, click.IntRange):
    """A whole number within optional bounds (as :class:`Number`)."""

    name = "integer"
    parse = click.INT
    noun = "a whole number"


class Choice(click.Choice):
    """One of ``choices``; anything else is one line naming the option and every value.

    ``upper``: the value is taken in capitals (``--terrain-class c`` is class C), and
    ``--help`` lists the choices as they are written.
    """

    def __init__(self, choices, *, upper: bool = False) -> None:
        super().__init__(choices)
        self.upper = upper

    def convert(self, value, param, ctx):
        try:
            return super().convert(value.upper() if self.upper else value, param, ctx)
        except click.BadParameter:
            values = ", ".join(map(str, self.choices))
            raise InputError(f"{typed(param, value)}: choose one of {values}") from None
