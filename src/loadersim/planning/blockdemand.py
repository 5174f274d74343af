"""The low-passed demand of a plan made block by block (:mod:`.blockplan`).

As :func:`loadersim.planning.filters.lowpass`, in bounded memory: the zero-phase filter
is ``sosfiltfilt``'s own method done in blocks (odd extension at both ends, forward
pass, backward pass, each from the state the previous block left), the causal one
``sosfilt`` from the steady state of the first sample; the result goes to a scratch
column and is read back by rows. Each ``job`` is the block planner's.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from .._core._checks import check_cutoff
from ..errors import InputError
from .filters import washout_design

__all__ = ["Demand"]


class Demand:
    """The low-passed demand (omega_x, omega_y) [rad/s], read back by rows.

    As :func:`loadersim.planning.planner.lowpass`: zero-phase (``sosfiltfilt``'s odd padding,
    forward then backward pass) or causal (``sosfilt`` from the steady state of the
    first sample); without a cut-off, the log's own rates.
    """

    def __init__(self, job, opts) -> None:
        self.job, self._store, self._edge = job, None, 0
        # The washout's corner against the log's rate, before the first pass: a bad one
        # is refused before any work (and any progress line).
        washout_design(job.fs, opts.washout_hz if opts.washout else None, opts.washout_damping)
        if opts.f_gr is None:
            return
        check_cutoff(opts.f_gr, job.fs, opts.order)
        sos = signal.butter(int(opts.order), opts.f_gr, btype="low", fs=job.fs, output="sos")
        self._store = job.columns(2, "demand")
        if opts.zero_phase:
            self._edge = pad_length(sos)
            if job.n <= self._edge:
                raise InputError(
                    f"{job.src.source or 'the log'}: {job.n} samples are too few for the "
                    f"zero-phase filter of order {opts.order} (it pads {self._edge} samples "
                    "at each end); give a longer log, a lower order or causal filtering"
                )
            _forward_backward(job, sos, self._edge, self._store)
        else:
            _causal(job, sos, self._store)

    def read(self, start: int, stop: int) -> np.ndarray:
        if self._store is None:
            return self.job.src.read(start, stop)[1][:, :2]
        return self._store.read(start + self._edge, stop + self._edge)

    def close(self) -> None:
        if self._store is not None:
            self._store.close()


def pad_length(sos) -> int:
    """scipy.signal.sosfiltfilt's default pad length for ``sos``."""
    ntaps = 2 * len(sos) + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return 3 * ntaps


def _causal(job, sos, store) -> None:
    """sosfilt from sosfilt_zi times the first sample, block by block into ``store``."""
    z = None
    for a, b in job.ranges("filter"):
        x = job.src.read(a, b)[1][:, :2]
        if z is None:
            z = signal.sosfilt_zi(sos)[:, :, None] * x[0]
        y, z = signal.sosfilt(sos, x, axis=0, zi=z)
        store.append(y)


def _forward_backward(job, sos, edge: int, store) -> None:
    """sosfiltfilt of the demand, in blocks: odd extension by ``edge`` samples at both
    ends, forward pass into ``store``, backward pass in place, each carrying zi."""
    zi = signal.sosfilt_zi(sos)[:, :, None]

    def extended():  # scipy.signal's odd_ext, piece by piece
        head = job.src.read(0, edge + 1)[1][:, :2]
        yield 2 * head[:1] - head[edge:0:-1]
        for a, b in job.ranges("filter (forward)"):
            yield job.src.read(a, b)[1][:, :2]
        tail = job.src.read(job.n - edge - 1, job.n)[1][:, :2]
        yield 2 * tail[-1:] - tail[-2::-1]

    z = None
    for x in extended():
        y, z = signal.sosfilt(sos, x, axis=0, zi=zi * x[:1] if z is None else z)
        store.append(y)
    z = zi * store.read(store.n - 1, store.n)
    for a, b in job.ranges("filter (backward)", total=store.n, backward=True):
        y, z = signal.sosfilt(sos, store.read(a, b)[::-1], axis=0, zi=z)
        store.write_at(a, y[::-1])
