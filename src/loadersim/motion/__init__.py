"""Cab motion, the planner's input: logs (``logs``, ``logread``, ``logchecks``,
``logstream``, with ``logoptions`` and the time-base rule ``timebase``; ``cablog``
re-exports the first three), a synthetic ride (``ride_params``, ``ride_equations``,
``ride_model`` and its kernel ``_ride_kernel``, ``scenario``, ``ride_generator``,
``ride_diagnostics``; ``ride`` re-exports them; ``terrain``), the site a driven loader
rides on (``site``, with ``site_features``, ``site_field``, ``site_file``, ``site_plot``
and ``_site_kernel``), ``spectra`` and ``comfort``."""
