"""Cab motion, the planner's input: logs (``logs``, ``logread``, ``logchecks``,
``logstream``, with ``logoptions`` and the time-base rule ``timebase``; ``cablog``
re-exports the first three), a synthetic ride (``ride_params``, ``ride_equations``,
``ride_model`` and its kernel ``_ride_kernel``, ``scenario``, ``ride_generator``,
``ride_diagnostics``; ``ride`` re-exports them) over road profiles (``terrain``), motion
from a specification (``spec_file``, ``spec_motion``), ``spectra`` and ``comfort``.

The driven loader and its site left for :mod:`loadersim.vehicle` and
:mod:`loadersim.site` (issue 25); their old paths here are aliases that warn, for one
release (:mod:`loadersim._core._moved`).
"""
