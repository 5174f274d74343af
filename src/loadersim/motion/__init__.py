"""Cab motion, the planner's input: logs (``logs``, ``logread``, ``logchecks``,
``logstream``, with ``logoptions`` and the time-base rule ``timebase``; ``cablog``
re-exports the first three), a synthetic ride (``ride_params``, ``ride_model`` and its
kernel ``_ride_kernel``, ``scenario``, ``ride_generator``, ``ride_diagnostics``; ``ride``
re-exports them; ``terrain``), ``spectra`` and ``comfort``."""
