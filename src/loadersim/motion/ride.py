"""Synthetic ride of a wheel loader over rough terrain: the cab motion an IMU would log.

Model (linear, small angles; frames of ``reference-design.md``: x forward, y left,
z up; roll phi about x, pitch theta about y, positive by the right-hand rule, so a
positive pitch lowers the nose and a positive roll lifts the left side):

* **Machine** (front and rear frames taken as one rigid body, steering straight): heave
  z, pitch theta and roll phi on its four tyres, vertical tyre springs and dampers, no
  axle suspension. The front axle is bolted to the front frame; the rear axle
  oscillates on a longitudinal pivot, so it carries vertical load at the pivot but no
  roll moment: roll is carried by the front tyres alone, and the rear axle sees the
  mean of its two tracks. The machine pitches about a point at height
  ``pitch_centre_height`` and rolls about an axis at height ``roll_centre_height``
  (where the tyres' horizontal compliance puts them; see :class:`RideParameters`).
* **Tyre contact** is one-sided: a tyre pushes but cannot pull. When the dynamic
  force of a contact would take away more than its static load, the wheel leaves the
  ground and that contact carries nothing until it lands (on rough ground at speed
  a loader's front wheels do leave the ground; a linear model would have the tyres
  pull the machine down instead).
* **Cab** on four rubber isolators at the corners of its floor: its own heave, pitch
  and roll relative to the frame, vertical mount springs and dampers (shear taken as
  stiff, so the cab rocks about its mount plane).
* **Terrain**: two ISO 8608 tracks (:mod:`loadersim.motion.terrain`), low-passed by the tyre's
  enveloping of short waves (a first-order filter in distance with corner
  0.443 / contact length, the -3 dB point of the contact-patch moving average).

Equations of motion M q'' + C q' + K q = F(road), q = (z, theta, phi, z_c, theta_c,
phi_c); M from the velocity Jacobians of the two bodies, K with the destabilising
gravity terms of bodies rotating about centres below their mass centres. Each of
the eight configurations of tyres on the ground is a linear system (a lifted
contact loses its spring and damper and the static load it carried), discretized
exactly for a zero-order hold on the road input (matrix exponential); the
configuration is chosen at the start of each step from the contacts, and a step in
which a contact lifts off or lands is taken again in sub-steps, so that those
instants are placed within 1/16 of a step. The
recursion runs as one compiled loop (Numba), which is what makes an hour at 1 kHz
take seconds.

Output: the cab's angular velocity (omega_x = phi' + phi_c', omega_y = theta' +
theta_c', omega_z = 0: the model has no yaw) and, at the sensor point P1, the
specific force in cab axes that an accelerometer there reads, f = a - g, so that
a_z is about +9.81 m/s^2 at rest and tilt shows in a_x, a_y (a_x = ax - g theta_tot,
a_y = ay + g phi_tot), exactly as in a recorded IMU log.

This module is the home of the ride's public names since before issue 11, kept so that
existing imports work; the code lives in :mod:`loadersim.motion.ride_params` (the
parameters), :mod:`loadersim.motion.ride_model` (the model and its discretization),
:mod:`loadersim.motion.scenario` (the scenario, its defaults and checks),
:mod:`loadersim.motion.ride_generator` (the road and the generator) and
:mod:`loadersim.motion.ride_diagnostics`.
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
