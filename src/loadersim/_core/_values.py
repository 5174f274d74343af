"""Value objects: frozen records that hold arrays compare by value and pickle exactly.

The design (:class:`~loadersim.mechanism.geometry.Mechanism`), its parameters, the
as-built assembly and the site are frozen dataclasses holding NumPy arrays, most of
them read-only, and read-only mappings (``MappingProxyType``). The dataclass machinery
leaves them two gaps:

* ``==``: a generated ``__eq__`` compares the fields as tuples, and a tuple holding
  arrays asks an array for its truth value (``ValueError``); with ``eq=False`` it is
  identity, so a copy is never equal to its original;
* pickling: a ``MappingProxyType`` does not pickle, and an unpickled array is
  writeable again.

:class:`ValueRecord` fills both, so that Dask and ``multiprocessing`` can ship these
objects as they are (``tests/meta/test_pickling.py``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from types import MappingProxyType, SimpleNamespace

import numpy as np

__all__ = ["ValueRecord", "same_value"]


def same_value(a, b) -> bool:
    """Whether two field values are equal: arrays element for element (NaN equal to NaN)
    and of one shape, mappings key by key, tuples and lists item by item, else ``==``."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        nan = a.dtype.kind in "fc" and b.dtype.kind in "fc"
        return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=nan))
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(same_value(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list) and isinstance(b, tuple | list):
        return (
            type(a) is type(b)
            and len(a) == len(b)
            and all(same_value(x, y) for x, y in zip(a, b, strict=True))
        )
    return bool(a == b)


class ValueRecord:
    """Mixin of a frozen dataclass (declared ``eq=False``) that holds arrays or mappings.

    ``==`` compares the fields that take part in comparisons (``field(compare=...)``)
    by :func:`same_value`, and only between instances of one class. Pickling (and
    :mod:`copy`) carries the instance's attributes as they are, nothing recomputed or
    checked again: a read-only mapping goes as a plain ``dict`` and comes back
    read-only, and every array that was read-only (an attribute, or an item of an
    attribute that is a mapping or a ``SimpleNamespace``) is made read-only again: an
    array that was a read-only view of another comes back a read-only array of its
    own. Such a record is not hashable unless its class defines ``__hash__`` (from
    fields that ``==`` compares, so that equal records hash alike).
    """

    __slots__ = ()

    def __eq__(self, other) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            same_value(getattr(self, f.name), getattr(other, f.name))
            for f in fields(self)
            if f.compare
        )

    __hash__ = None

    def __getstate__(self) -> tuple[dict, tuple[str, ...], tuple[tuple[str, str | None], ...]]:
        """(attributes, the names of the read-only mappings, the read-only arrays as
        (attribute, its item's key or None))."""
        state, proxies, frozen = {}, [], []
        for name, value in vars(self).items():
            if isinstance(value, MappingProxyType):
                value = dict(value)
                proxies.append(name)
            items = _items(value)
            if items is not None:
                frozen += [(name, k) for k, v in items.items() if _read_only(v)]
            elif _read_only(value):
                frozen.append((name, None))
            state[name] = value
        return state, tuple(proxies), tuple(frozen)

    def __setstate__(self, pickled) -> None:
        state, proxies, frozen = pickled
        for name, key in frozen:
            (state[name] if key is None else _items(state[name])[key]).setflags(write=False)
        for name in proxies:
            state[name] = MappingProxyType(state[name])
        for name, value in state.items():
            object.__setattr__(self, name, value)  # frozen: as __post_init__ sets them


def _items(value) -> Mapping | None:
    """The items of a mapping or a ``SimpleNamespace`` (one level down), else None."""
    if isinstance(value, Mapping):
        return value
    return vars(value) if isinstance(value, SimpleNamespace) else None


def _read_only(value) -> bool:
    return isinstance(value, np.ndarray) and not value.flags.writeable
