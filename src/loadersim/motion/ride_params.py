"""Physical parameters of the ride model: machine, cab and tyres (:class:`RideParameters`).

The model they feed is described in :mod:`loadersim.motion.ride_equations`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..mechanism.dynamics import G_Z

__all__ = ["G", "RideParameters"]

G = -G_Z  # [m/s^2], as in docs/design.md


@dataclass(frozen=True)
class RideParameters:
    """Physical parameters of the machine, cab and tyres (SI units).

    The defaults describe a 5-tonne-class articulated wheel loader (the paper's YTO
    ZL50D-11 class: rated load 5 t, operating mass about 17 t, wheel base about
    3.2 m, track about 2.2 m, 23.5-25 tyres). Each default names its source or the
    reasoning behind it; values marked *calibrated* were chosen inside the stated
    plausible range so that the default scenario reproduces the paper's measured
    figures (``docs/cab-motion.md``).

    Attributes
    ----------
    machine_mass : float [kg]
        Operating mass without the cab: 17 000 kg (5-t class loaders weigh
        16.5-17.5 t) minus the 800 kg cab.
    pitch_inertia : float [kg m^2]
        Pitch inertia about the machine's mass centre: m r^2 with a radius of
        gyration of 2.1 m (about a quarter of the 8 m overall length, mass spread
        from bucket to counterweight). Plausible range r = 1.8-2.4 m.
    roll_inertia : float [kg m^2]
        Roll inertia about the mass centre: m r^2 with r = 0.95 m (width about
        2.9 m over the tyres, mass concentrated in the frames and axles).
    wheel_base : float [m]
        3.2 m (brief; ZL50-class loaders 3.2-3.3 m).
    track : float [m]
        Distance of the wheel planes, 2.2 m (brief; 23.5-25 tyres on a 2.2-2.25 m
        track).
    cg_to_front_axle : float [m]
        Longitudinal distance of the mass centre behind the front axle: 0.55 of the
        wheel base, i.e. the empty machine puts 45 % of its weight on the front
        axle (counterweight behind the rear axle; 40-50 % is usual unloaded).
    cg_height : float [m]
        Height of the mass centre above ground, 1.3 m (1.2-1.4 m for the class).
    pitch_centre_height : float [m]
        Height of the point the machine pitches about, 1.12 m, a little below the
        mass centre (*calibrated*, range 0-1.3 m: ground level if the tyres were rigid
        longitudinally, the mass centre if they were free; large OTR tyres are
        about as compliant longitudinally as vertically, so the centre lies high).
    roll_centre_height : float [m]
        Height of the roll axis at the mass centre, 1.18 m (*calibrated*, range
        0-1.3 m). Kinematically the axis runs from the front tyre contacts to the
        rear axle pivot (about 0.5 m at the mass centre), but the tyres' lateral
        compliance lets the body sway as it rolls, which moves the effective
        centre up towards the mass centre.
    tyre_stiffness : float [N/m]
        Vertical stiffness of one 23.5-25 tyre: about 1.1 MN/m (rated load about
        100 kN at roughly 90 mm deflection at 0.3-0.35 MPa; 0.9-1.4 MN/m).
    tyre_damping : float [N s/m]
        Vertical damping of one tyre, 7.08 kN s/m (*calibrated*, range 6-20 kN s/m;
        0.05 of critical for the machine's bounce, 0.04 in pitch and roll;
        0.05-0.15 is usual for large bias-ply tyres).
    tyre_contact_length : float [m]
        Length of the contact patch, 0.352 m (*calibrated*, range 0.35-0.6 m:
        radius 0.8 m and about 90 mm deflection give a chord of 2 sqrt(2 r d) =
        0.76 m; the loaded patch of a flat-profile OTR tyre is shorter).
    cab_mass : float [kg]
        800 kg, the platform mass of ``docs/design.md`` (cab, seat, operator).
    cab_pitch_inertia, cab_roll_inertia : float [kg m^2]
        About the cab's mass centre: 301 and 283 kg m^2 (``docs/design.md``).
    cab_cg_height : float [m]
        Height of the cab's mass centre above its mount plane, 0.8 m (a 2.1 m high
        cab with its floor and operator low).
    cab_x : float [m]
        Longitudinal position of the centre of the cab mounts relative to the
        machine's mass centre (forward positive): -0.15 m (the cab sits on the rear
        frame just behind the articulation joint, which is near mid wheel base).
    cab_floor_height : float [m]
        Height of the cab mount plane above ground, 1.8 m.
    mount_dx, mount_dy : float [m]
        Half spacing of the four isolators, longitudinal 0.6 m and lateral 0.55 m
        (a cab floor about 1.3 m by 1.2 m).
    mount_stiffness : float [N/m]
        Vertical stiffness of one isolator, 0.856 MN/m (*calibrated*, range
        0.58-1.5 MN/m, i.e. cab rocking at 5-8 Hz): the cab's roll and pitch modes at
        6.1-6.3 Hz and its bounce at 10.7 Hz, within the 5-15 Hz of rubber cab mounts
        of earth-moving machines.
    mount_damping : float [N s/m]
        Vertical damping of one isolator, 2.3 kN s/m (*calibrated*, range 2.3-7 kN
        s/m: 0.05-0.15 of critical in the rocking modes, usual for rubber; 0.053 here,
        0.09 in bounce).
    sensor : tuple of 3 float [m]
        Position of the IMU (the paper's Crossbow block at P1) relative to the centre
        of the cab mount plane, in cab axes. The paper's Fig. 3 gives it, but the
        figure is not in the text available; we put the block on the cab floor near
        its centre, (0, 0, 0.05) m.
    coherence_beta : float [-]
        Left/right track coherence parameter (:mod:`loadersim.motion.terrain`), 0.25.
    """

    machine_mass: float = 16200.0
    pitch_inertia: float = 16200.0 * 2.1**2
    roll_inertia: float = 16200.0 * 0.95**2
    wheel_base: float = 3.2
    track: float = 2.2
    cg_to_front_axle: float = 0.55 * 3.2
    cg_height: float = 1.3
    pitch_centre_height: float = 1.12
    roll_centre_height: float = 1.18
    tyre_stiffness: float = 1.1e6
    tyre_damping: float = 7.08e3
    tyre_contact_length: float = 0.352
    cab_mass: float = 800.0
    cab_pitch_inertia: float = 301.0
    cab_roll_inertia: float = 283.0
    cab_cg_height: float = 0.8
    cab_x: float = -0.15
    cab_floor_height: float = 1.8
    mount_dx: float = 0.6
    mount_dy: float = 0.55
    mount_stiffness: float = 0.856e6
    mount_damping: float = 2.3e3
    sensor: tuple[float, float, float] = (0.0, 0.0, 0.05)
    coherence_beta: float = 0.25

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            for x in vals:
                if not np.isfinite(x):
                    raise InputError(f"RideParameters.{f.name} must be finite, got {v!r}")
        positive = (
            "machine_mass pitch_inertia roll_inertia wheel_base track tyre_stiffness "
            "tyre_contact_length cab_mass cab_pitch_inertia cab_roll_inertia mount_dx "
            "mount_dy mount_stiffness coherence_beta"
        ).split()
        for name in positive:
            if not getattr(self, name) > 0:
                raise InputError(f"RideParameters.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("tyre_damping", "mount_damping"):
            if getattr(self, name) < 0:
                raise InputError(f"RideParameters.{name} must be >= 0")
        if not 0 < self.cg_to_front_axle < self.wheel_base:
            raise InputError("RideParameters.cg_to_front_axle must lie between the axles")
