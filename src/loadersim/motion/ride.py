"""Synthetic ride of a wheel loader over rough terrain: the cab motion an IMU would log.

The home of the ride's public names since before issue 11, kept so that existing
imports work. The code lives in :mod:`loadersim.motion.ride_params` (the machine's
parameters), :mod:`loadersim.motion.ride_equations` (the model's equations of motion,
described there), :mod:`loadersim.motion.ride_model` (their discretization, the one-sided
contacts), :mod:`loadersim.motion.scenario` (the scenario, its defaults and
checks), :mod:`loadersim.motion.ride_generator` (the road and the generator) and
:mod:`loadersim.motion.ride_diagnostics` (what the machine did during a ride).
"""

from __future__ import annotations

from .ride_diagnostics import RideDiagnostics, diagnose
from .ride_generator import generate, generate_chunks, road_chunks, run_ride, scenario_log
from .ride_model import (
    MAX_MACHINE_ANGLE,
    N_CONFIG,
    N_SUB,
    NQ,
    NU,
    RideModel,
    RideRangeError,
    natural_frequencies,
    ride_matrices,
    tyre_contacts,
)
from .ride_params import G, RideParameters
from .scenario import DEFAULT_SCENARIO, Scenario, default_scenario, ride_source

__all__ = [
    "DEFAULT_SCENARIO",
    "MAX_MACHINE_ANGLE",
    "NQ",
    "NU",
    "N_CONFIG",
    "N_SUB",
    "G",
    "RideDiagnostics",
    "RideModel",
    "RideParameters",
    "RideRangeError",
    "Scenario",
    "default_scenario",
    "diagnose",
    "generate",
    "generate_chunks",
    "natural_frequencies",
    "ride_matrices",
    "ride_source",
    "road_chunks",
    "run_ride",
    "scenario_log",
    "tyre_contacts",
]
