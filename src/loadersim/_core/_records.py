"""Result records: the one ``as_dict`` of the frozen dataclasses that return plain numbers."""

from __future__ import annotations

from dataclasses import asdict


class AsDictMixin:
    """Gives a dataclass ``as_dict()``: its fields as a plain ``dict`` (for JSON summaries)."""

    __slots__ = ()

    def as_dict(self) -> dict:
        """The fields as a ``dict`` (:func:`dataclasses.asdict`, nested values copied)."""
        return asdict(self)
