"""Cab motion, the planner's input: logs (``cablog``, ``logstream``), a synthetic ride
(``ride``, its kernel ``_ride_kernel``, ``terrain``), ``spectra`` and ``comfort``."""
