"""The block loop every vectorised kernel shares: samples in slices of :data:`BLOCK`."""

from __future__ import annotations

from collections.abc import Iterator

#: Samples per block of the kernels: the ~100 temporaries of a block stay in cache.
BLOCK = 8192


def block_slices(n: int, block: int = BLOCK) -> Iterator[slice]:
    """Slices ``[0, block), [block, 2 block), ...`` covering ``range(n)``."""
    for i0 in range(0, n, block):
        yield slice(i0, i0 + block)
