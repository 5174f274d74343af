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
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter

from .._core._checks import check_seed
from ..errors import InputError
from ..mechanism.dynamics import G_Z
from .cablog import CabLog
from .terrain import TrackGenerator, gd_n0

__all__ = [
    "DEFAULT_SCENARIO",
    "RideDiagnostics",
    "RideModel",
    "RideParameters",
    "Scenario",
    "default_scenario",
    "diagnose",
    "generate",
    "generate_chunks",
    "natural_frequencies",
    "ride_source",
    "scenario_log",
]

G = -G_Z  # [m/s^2], as in reference-design.md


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
        800 kg, the platform mass of ``reference-design.md`` (cab, seat, operator).
    cab_pitch_inertia, cab_roll_inertia : float [kg m^2]
        About the cab's mass centre: 301 and 283 kg m^2 (``reference-design.md``).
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


@dataclass(frozen=True)
class Scenario:
    """A ride: terrain, speed, duration, output rate and seed."""

    duration: float = 180.0  #: [s]
    rate: float = 200.0  #: output sample rate [Hz]
    terrain_class: str = "E"  #: ISO 8608 class
    speed: float = 4.2  #: [m/s]
    seed: int = 2014  #: random seed
    params: RideParameters = dataclasses.field(default_factory=RideParameters)


#: The default scenario "rough site": 3 minutes at 200 Hz, ISO 8608 class E (very
#: poor; unpaved, rutted site tracks) at 4.2 m/s (15 km/h, a loader travelling on
#: site in second gear). Its statistics against the paper's: docs/cab-motion.md.
DEFAULT_SCENARIO = Scenario()


def default_scenario() -> Scenario:
    """The "rough site" scenario whose statistics are compared with the paper."""
    return DEFAULT_SCENARIO


# ---------------------------------------------------------------------------
# Linear model
# ---------------------------------------------------------------------------

NQ = 6  # z, theta, phi, z_c, theta_c, phi_c
NU = 6  # road at FL, FR, rear mean; and their rates


def _matrices(p: RideParameters):
    """M, C, K (6x6), the road input matrices Bk, Bc (6x3) and output maps."""
    a = p.cg_to_front_axle
    b = p.wheel_base - a
    hp, hr = p.pitch_centre_height, p.roll_centre_height

    # Point velocity on the machine body, linear in q': rows (vx, vy, vz).
    def jac_machine(x, y, z):
        j = np.zeros((3, NQ))
        j[0, 1] = z - hp
        j[1, 2] = -(z - hr)
        j[2, 0] = 1.0
        j[2, 1] = -x
        j[2, 2] = y
        return j

    xe, ze = p.cab_x, p.cab_floor_height

    def jac_cab(dx, dy, dz):
        """Velocity of the cab point E + (dx, dy, dz) (E: centre of the mount plane)."""
        j = jac_machine(xe, 0.0, ze)
        # omega_cab = (phi' + phi_c', theta' + theta_c', 0); v = v_E + omega x r + z_c' e_z
        r = np.array([dx, dy, dz])
        w = np.zeros((3, NQ))
        w[0, 2] = w[0, 5] = 1.0
        w[1, 1] = w[1, 4] = 1.0
        cross = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        # omega x r = -r x omega
        j = j - cross @ w
        j[2, 3] += 1.0
        return j, w

    w_machine = np.zeros((3, NQ))
    w_machine[0, 2] = 1.0
    w_machine[1, 1] = 1.0
    jm = jac_machine(0.0, 0.0, p.cg_height)
    im = np.diag([p.roll_inertia, p.pitch_inertia, 0.0])
    jc, wc = jac_cab(0.0, 0.0, p.cab_cg_height)
    ic = np.diag([p.cab_roll_inertia, p.cab_pitch_inertia, 0.0])
    M = (
        p.machine_mass * jm.T @ jm
        + w_machine.T @ im @ w_machine
        + p.cab_mass * jc.T @ jc
        + wc.T @ ic @ wc
    )

    K = np.zeros((NQ, NQ))
    C = np.zeros((NQ, NQ))
    Bk = np.zeros((NQ, 3))
    Bc = np.zeros((NQ, 3))
    kt, ct = p.tyre_stiffness, p.tyre_damping
    # Tyres: deflection = road - (z - x theta + y phi) at the contact.
    tyres = [
        (np.array([1.0, -a, p.track / 2]), kt, ct, 0),  # front left
        (np.array([1.0, -a, -p.track / 2]), kt, ct, 1),  # front right
        (np.array([1.0, b, 0.0]), 2 * kt, 2 * ct, 2),  # rear axle at its pivot
    ]
    for g3, k, c, i in tyres:
        g = np.zeros(NQ)
        g[:3] = g3
        K += k * np.outer(g, g)
        C += c * np.outer(g, g)
        Bk[:, i] += k * g
        Bc[:, i] += c * g
    # Isolators: relative vertical displacement z_c - x theta_c + y phi_c.
    km, cm = p.mount_stiffness, p.mount_damping
    for sx in (1, -1):
        for sy in (1, -1):
            g = np.zeros(NQ)
            g[3:] = (1.0, -sx * p.mount_dx, sy * p.mount_dy)
            K += km * np.outer(g, g)
            C += cm * np.outer(g, g)
    # Gravity: bodies rotating about centres below their mass centres (second-order
    # drop of the mass centre).
    dm_p = p.cg_height - hp
    dm_r = p.cg_height - hr
    K[1, 1] -= p.machine_mass * G * dm_p
    K[2, 2] -= p.machine_mass * G * dm_r
    mc, dc = p.cab_mass, p.cab_cg_height
    K[1, 1] -= mc * G * (ze - hp)
    K[2, 2] -= mc * G * (ze - hr)
    # d_c ((theta + theta_c)^2 + (phi + phi_c)^2) / 2
    for i, j in ((1, 4), (2, 5)):
        K[np.ix_([i, j], [i, j])] -= mc * G * dc * np.ones((2, 2))

    js, ws = jac_cab(*p.sensor)
    return M, C, K, Bk, Bc, js, ws


def _contacts(p: RideParameters):
    """Tyre contacts: Jacobians G (6, 3), stiffness, damping and static loads (3,).

    Columns: front left, front right, rear axle (its two tyres at the pivot). The
    deflection of contact i beyond the static one is ``r_i - G[:, i] . q``; the static
    loads share the weight of machine and cab between the axles by moments about the
    machine's mass centre (the cab sits ``cab_x`` from it).
    """
    a = p.cg_to_front_axle
    b = p.wheel_base - a
    g = np.zeros((NQ, 3))
    g[:3, 0] = (1.0, -a, p.track / 2)
    g[:3, 1] = (1.0, -a, -p.track / 2)
    g[:3, 2] = (1.0, b, 0.0)
    k = np.array([1.0, 1.0, 2.0]) * p.tyre_stiffness
    c = np.array([1.0, 1.0, 2.0]) * p.tyre_damping
    m_total = p.machine_mass + p.cab_mass
    x_cg = p.cab_mass * p.cab_x / m_total  # combined mass centre, forward of the machine's
    weight = m_total * G
    front = weight * (b + x_cg) / p.wheel_base
    load = np.array([front / 2, front / 2, weight - front])
    return g, k, c, load


#: Contact configurations: bit i set when contact i (front left, front right, rear)
#: touches the ground. All eight are discretized exactly in advance.
N_CONFIG = 8
#: Sub-steps of a sample in which a contact lifts off or lands.
N_SUB = 16
#: Largest pitch or roll of the machine [rad] the model is used for: 15 deg. Beyond
#: it the small angles of the linear model fail (sin 15 deg is 1.2 % below 15 deg in
#: rad), the rear axle of a loader is against its oscillation stops (about +-12 deg)
#: and a machine with a wheel off the ground may be tipping over; the generator
#: refuses such a ride rather than return numbers that mean nothing.
MAX_MACHINE_ANGLE = np.deg2rad(15.0)


class RideRangeError(InputError):
    """A ride so rough that the machine leaves the range of the model."""

    def __init__(self, motion: str, angle: float, sample: int, when: str = "") -> None:
        self.motion, self.angle, self.sample = motion, angle, sample
        super().__init__(
            f"the ride leaves the model's range: the machine {motion} by "
            f"{np.rad2deg(angle):.3g} deg{when} (the model holds to "
            f"{np.rad2deg(MAX_MACHINE_ANGLE):.0f} deg: small angles, the rear axle "
            "against its stops, a machine tipping over); choose a smoother "
            "--terrain-class or a lower --speed"
        )


class RideModel:
    """The discretized machine/cab model at sample rate ``fs``.

    Linear while all tyres touch the ground. A tyre cannot pull: when the force of a
    contact (static load plus the dynamic part) would become tension, the wheel
    leaves the ground and the contact carries nothing until the tyre is compressed
    again (it lands when it reaches the ground, not before). Each of
    the eight configurations of contacts in touch is a linear system of its own,
    discretized exactly for inputs held over a step (zero-order hold); the
    configuration is chosen at the start of each step, and a step in which it
    changes is taken again in ``N_SUB`` sub-steps.

    Attributes
    ----------
    A, B : ndarray
        Continuous state model x' = A x + B u of all contacts in touch, x = (q, q'),
        u = (r, r').
    Ad, Bd : ndarray, shape (12, 12), (12, 6)
        Its exact discretization.
    """

    def __init__(self, params: RideParameters, fs: float) -> None:
        if not (np.isfinite(fs) and fs > 0):
            raise InputError(f"sample rate must be > 0 Hz, got {fs!r}")
        self.params = params
        self.fs = float(fs)
        M, C, K, Bk, Bc, js, ws = _matrices(params)
        g, self._k, self._c, self._load = _contacts(params)
        self._g = g
        Mi = np.linalg.inv(M)
        n = 2 * NQ
        dt = 1.0 / self.fs
        self._step = tuple(np.empty((N_CONFIG, *shape)) for shape in ((n, n), (n, NU), (n,)))
        self._sub = tuple(np.empty((N_CONFIG, *shape)) for shape in ((n, n), (n, NU), (n,)))
        self._out = tuple(np.empty((N_CONFIG, *shape)) for shape in ((5, n), (5, NU), (5,)))
        for conf in range(N_CONFIG):
            Ks, Cs, Bks, Bcs = K.copy(), C.copy(), Bk.copy(), Bc.copy()
            force = np.zeros(NQ)  # constant generalized force
            for i in range(3):
                if not conf >> i & 1:
                    # Contact i off the ground: its spring and damper act no more,
                    # and the static load it carried is missing.
                    gi = g[:, i]
                    Ks -= self._k[i] * np.outer(gi, gi)
                    Cs -= self._c[i] * np.outer(gi, gi)
                    Bks[:, i] = 0.0
                    Bcs[:, i] = 0.0
                    force -= self._load[i] * gi
            A = np.zeros((n, n))
            A[:NQ, NQ:] = np.eye(NQ)
            A[NQ:, :NQ] = -Mi @ Ks
            A[NQ:, NQ:] = -Mi @ Cs
            B = np.zeros((n, NU + 1))
            B[NQ:, :3] = Mi @ Bks
            B[NQ:, 3:NU] = Mi @ Bcs
            B[NQ:, NU] = Mi @ force
            # Outputs: omega_x, omega_y (cab), specific force at the sensor (3):
            # acceleration = js q'' = js (A[NQ:] x + B[NQ:] (u, 1)).
            Cy = np.zeros((5, n))
            Cy[0, NQ:] = ws[0]
            Cy[1, NQ:] = ws[1]
            Cy[2:5] = js @ A[NQ:]
            # specific force: f = a - g in cab axes, linearized (module docstring).
            Cy[2, 1] -= G
            Cy[2, 4] -= G  # a_x - g theta_tot
            Cy[3, 2] += G
            Cy[3, 5] += G  # a_y + g phi_tot
            D = np.zeros((5, NU + 1))
            D[2:5] = js @ B[NQ:]
            for mats, h in ((self._step, dt), (self._sub, dt / N_SUB)):
                aug = np.zeros((n + NU + 1, n + NU + 1))
                aug[:n, :n] = A * h
                aug[:n, n:] = B * h
                e = expm(aug)
                mats[0][conf], mats[1][conf], mats[2][conf] = e[:n, :n], e[:n, n:-1], e[:n, -1]
            self._out[0][conf], self._out[1][conf], self._out[2][conf] = Cy, D[:, :NU], D[:, NU]
            if conf == N_CONFIG - 1:
                self.A, self.B = A, B[:, :NU]
        self.Ad, self.Bd = self._step[0][-1], self._step[1][-1]

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies [Hz] with all tyres on the ground, sorted."""
        M, _, K, *_ = _matrices(self.params)
        w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
        return np.sort(np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi))

    def initial_state(self) -> np.ndarray:
        """State at rest in static equilibrium (zeros), shape (12,)."""
        return np.zeros(2 * NQ)

    def _configuration(self, x: np.ndarray, u: np.ndarray) -> int:
        """Which contacts touch the ground at state ``x`` and input ``u`` (bit mask)."""
        d = u[:3] - self._g.T @ x[:NQ]
        dd = u[3:] - self._g.T @ x[NQ:]
        spring = self._load + self._k * d
        # In touch: compressed beyond its free length, and pushing (a wheel that
        # springs back faster than its damper allows carries nothing either).
        touch = (spring > 0.0) & (spring + self._c * dd > 0.0)
        return int(touch @ (1 << np.arange(3)))

    def simulate(self, u: np.ndarray, x0: np.ndarray | None = None, *, states: bool = False):
        """Run the model on input ``u`` (6, n) from state ``x0`` (compiled loop).

        With ``states=True`` the state at each sample, shape (12, n), is returned too
        (a fourth element).

        Returns
        -------
        y : ndarray, shape (5, n)
            omega_x, omega_y [rad/s] and the specific force at the sensor [m/s^2]
            (without the static +g of a_z).
        x_end : ndarray, shape (12,)
            State after the last sample, to continue from.
        off : ndarray of int, shape (3,)
            Samples with the front-left, front-right and rear contacts lost.
        """
        u = np.ascontiguousarray(u, dtype=float)
        x = (self.initial_state() if x0 is None else np.array(x0, dtype=float)).copy()
        y = np.empty((5, u.shape[1]))
        off = np.zeros(3, dtype=np.int64)
        xs = np.empty((2 * NQ, u.shape[1] if states else 0))
        stop = np.full(2, -1, dtype=np.int64)
        from ._ride_kernel import contact_loop  # compiled; imported on first use

        contact_loop(
            self._step, self._sub, N_SUB, self._out,
            self._g, self._k, self._c, self._load, u, x, y, off, xs,
            MAX_MACHINE_ANGLE, stop,
        )  # fmt: skip
        if stop[0] >= 0:
            # The ride leaves the model's range (MAX_MACHINE_ANGLE): refuse it.
            motion = "pitches" if stop[1] == 1 else "rolls"
            raise RideRangeError(motion, float(abs(x[stop[1]])), int(stop[0]))
        return (y, x, off, xs) if states else (y, x, off)

    def simulate_reference(self, u: np.ndarray) -> np.ndarray:
        """Clear, slow reference of :meth:`simulate` (a plain switched recursion)."""
        u = np.asarray(u, dtype=float)
        x = np.zeros(2 * NQ)
        y = np.empty((5, u.shape[1]))
        (Ad, Bd, ed), (As, Bs, es), (Cy, Dy, cy) = self._step, self._sub, self._out
        for k in range(u.shape[1]):
            uk = u[:, k]
            s = self._configuration(x, uk)
            y[:, k] = Cy[s] @ x + Dy[s] @ uk + cy[s]
            xn = Ad[s] @ x + Bd[s] @ uk + ed[s]
            if self._configuration(xn, uk) != s:
                # A contact lifts off or lands during the sample: take it again in
                # sub-steps, each with the configuration at its start.
                xn = x
                for _ in range(N_SUB):
                    c = self._configuration(xn, uk)
                    xn = As[c] @ xn + Bs[c] @ uk + es[c]
            x = xn
        return y


def natural_frequencies(params: RideParameters | None = None) -> np.ndarray:
    """Undamped natural frequencies of the machine/cab model [Hz], sorted."""
    return RideModel(params or RideParameters(), 1000.0).natural_frequencies()


# ---------------------------------------------------------------------------
# Generation
# ---------------------------------------------------------------------------


def _check_ride(duration, rate, terrain_class, speed, seed):
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 s, got {duration!r}")
    if not (np.isfinite(rate) and rate >= 20):
        raise InputError(
            f"rate must be >= 20 Hz (the model's modes reach about 12 Hz), got {rate!r}"
        )
    if not (np.isfinite(speed) and 0.1 <= speed <= 15):
        raise InputError(f"speed must be between 0.1 and 15 m/s (loader speeds), got {speed!r}")
    gd_n0(terrain_class)
    check_seed(seed)


def generate_chunks(
    duration: float = DEFAULT_SCENARIO.duration,
    rate: float = DEFAULT_SCENARIO.rate,
    terrain_class: str = DEFAULT_SCENARIO.terrain_class,
    speed: float = DEFAULT_SCENARIO.speed,
    seed: int = DEFAULT_SCENARIO.seed,
    params: RideParameters | None = None,
    *,
    chunk: int = 65536,
    lift_off: np.ndarray | None = None,
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Generate a ride chunk by chunk: yields ``(t, omega, acc)`` per chunk.

    Memory stays bounded whatever the duration, so long rides stream to disk. The
    state is carried from chunk to chunk, so the concatenated chunks equal
    :func:`generate` bit for bit whatever ``chunk`` is.

    Parameters
    ----------
    duration : float [s]
    rate : float [Hz]
        Output sample rate (also the simulation rate).
    terrain_class : str
        ISO 8608 class A-H.
    speed : float [m/s]
        Constant travel speed.
    seed : int
    params : RideParameters, optional
    chunk : int
        Samples per chunk.
    lift_off : ndarray of int, shape (3,), optional
        If given, the number of output samples during which the front-left, the
        front-right and the rear contact are off the ground is added to it.

    Yields
    ------
    t : ndarray, shape (m,) [s]
    omega : ndarray, shape (m, 3) [rad/s]
        Cab angular velocity; omega_z is zero (no yaw in the model).
    acc : ndarray, shape (m, 3) [m/s^2]
        Specific force at the sensor point in cab axes (accelerometer reading).
    """
    t_index = 0
    for _, start, y, off, _ in _ride(duration, rate, terrain_class, speed, seed, params, chunk):
        if start >= 0:  # the record (not the warm-up)
            m = y.shape[1]
            if lift_off is not None:
                lift_off += off
            t = (t_index + np.arange(m)) / float(rate)
            t_index += m
            omega = np.zeros((m, 3))
            omega[:, :2] = y[:2].T
            accel = np.ascontiguousarray(y[2:5].T)
            accel[:, 2] += G
            yield t, omega, accel


def _ride(duration, rate, terrain_class, speed, seed, params, chunk, *, states=False):
    """Check the options, build the model and run it over the road, chunk by chunk.

    Yields ``(u, start, y, off, xs)`` per chunk: the road input, the index of the
    chunk's first sample in the record (negative in the warm-up), the outputs, the
    samples with each contact lost and (with ``states``) the states, else None. A
    ride that leaves the model's range raises :class:`RideRangeError` saying when.
    """
    _check_ride(duration, rate, terrain_class, speed, seed)
    p = params or RideParameters()
    fs = float(rate)
    model = RideModel(p, fs)
    x = model.initial_state()
    for u, start in road_chunks(p, fs, round(duration * fs), terrain_class, speed, seed, chunk):
        try:
            y, x, off, *xs = model.simulate(u, x, states=states)
        except RideRangeError as e:
            k = start + e.sample
            when = f" at t = {k / fs:.3f} s" if k >= 0 else " before the record starts"
            raise RideRangeError(e.motion, e.angle, k, when) from None
        yield u, start, y, off, (xs[0] if states else None)


def road_chunks(p: RideParameters, fs, n_total, terrain_class, speed, seed, chunk):
    """The road at the contacts, chunk by chunk: yields ``(u, start)``.

    ``u`` (6, m) is the height under the front-left, front-right wheels and the mean
    under the rear axle [m], then their rates [m/s]; ``start`` is the index of the
    chunk's first sample in the record, negative for the warm-up that precedes it:
    the terrain over the wheel base, so that the rear axle has a road, plus 20 s of
    settling, so that the record starts in steady state.
    """
    ds = speed / fs
    tracks = TrackGenerator(terrain_class, ds, p.track, seed, beta=p.coherence_beta)
    # Rear wheels run over the same tracks one wheel base later.
    delay = round(p.wheel_base / ds)
    # Tyre enveloping: first-order low-pass in distance, corner 0.443 / l_c.
    ne = 0.443 / p.tyre_contact_length
    ae = float(np.exp(-2 * np.pi * ne * ds))
    zi_env = np.zeros((2, 1))
    warm = delay + round(20.0 * fs)
    # The last `delay` samples of the road the front wheels have run over (flat
    # before the start): the rear wheels are on them now.
    history = np.zeros((2, delay))
    prev = None
    produced = -warm
    while produced < n_total:
        m = min(chunk, n_total - produced) if produced >= 0 else min(chunk, -produced)
        raw = tracks.next(m)
        front, zi_env = lfilter([1.0 - ae], [1.0, -ae], raw, axis=1, zi=zi_env)
        # The rear wheels run `delay` samples behind the front ones.
        road = np.concatenate([history, front], axis=1)
        rear = road[:, :m]
        history = road[:, m:]
        r = np.vstack([front, rear.mean(axis=0, keepdims=True)])
        last = r[:, :1] if prev is None else prev
        rdot = np.diff(np.concatenate([last, r], axis=1), axis=1) * fs
        prev = r[:, -1:]
        yield np.vstack([r, rdot]), produced
        produced += m


@dataclass(frozen=True)
class RideDiagnostics:
    """What the machine and its parts did during a generated ride (SI units).

    The figures by which to judge whether a ride is physically plausible: how fast
    the machine itself rolled and pitched, how far the cab's isolators had to
    deflect, and how often each wheel left the ground.

    Attributes
    ----------
    machine_angle_max : ndarray, shape (2,) [rad]
        Largest |roll| and |pitch| of the machine's frame from its static pose (the
        generator refuses rides beyond :data:`MAX_MACHINE_ANGLE`).
    machine_rate_max : ndarray, shape (2,) [rad/s]
        Largest |roll rate| and |pitch rate| of the machine's frame.
    cab_relative_rate_max : ndarray, shape (2,) [rad/s]
        Largest |roll rate| and |pitch rate| of the cab relative to the frame.
    mount_deflection_max : float [m]
        Largest dynamic deflection of any of the four isolators.
    tyre_deflection_max : float [m]
        Largest dynamic compression of any front tyre beyond its static one.
    lift_off_fraction : ndarray, shape (3,) [-]
        Share of the samples with the front-left, front-right and rear contact off
        the ground.
    """

    machine_angle_max: np.ndarray
    machine_rate_max: np.ndarray
    cab_relative_rate_max: np.ndarray
    mount_deflection_max: float
    tyre_deflection_max: float
    lift_off_fraction: np.ndarray


def diagnose(
    duration: float = DEFAULT_SCENARIO.duration,
    rate: float = DEFAULT_SCENARIO.rate,
    terrain_class: str = DEFAULT_SCENARIO.terrain_class,
    speed: float = DEFAULT_SCENARIO.speed,
    seed: int = DEFAULT_SCENARIO.seed,
    params: RideParameters | None = None,
) -> RideDiagnostics:
    """Run the ride of :func:`generate` (same arguments) and report its internals.

    The same road and the same recursion as :func:`generate`, keeping the state of
    each chunk to take maxima over the record; memory stays bounded.
    """
    p = params or RideParameters()
    g = _contacts(p)[0]
    angles = np.zeros(2)
    rates = np.zeros(2)
    rel = np.zeros(2)
    mount = 0.0
    tyre = 0.0
    off_total = np.zeros(3, dtype=np.int64)
    n = 0
    corners = np.array(
        [(1.0, -sx * p.mount_dx, sy * p.mount_dy) for sx in (1, -1) for sy in (1, -1)]
    )
    for u, start, _, off, xs in _ride(
        duration, rate, terrain_class, speed, seed, p, 65536, states=True
    ):
        if start < 0:  # the warm-up before the record
            continue
        q, qd = xs[:NQ], xs[NQ:]
        angles = np.maximum(angles, np.abs(q[[2, 1]]).max(axis=1))
        rates = np.maximum(rates, np.abs(qd[[2, 1]]).max(axis=1))
        rel = np.maximum(rel, np.abs(qd[[5, 4]]).max(axis=1))
        mount = max(mount, float(np.abs(corners @ q[3:]).max()))
        tyre = max(tyre, float((u[:2] - g[:, :2].T @ q).max()))
        off_total += off
        n += u.shape[1]
    return RideDiagnostics(angles, rates, rel, mount, tyre, off_total / max(n, 1))


def generate(
    duration: float = DEFAULT_SCENARIO.duration,
    rate: float = DEFAULT_SCENARIO.rate,
    terrain_class: str = DEFAULT_SCENARIO.terrain_class,
    speed: float = DEFAULT_SCENARIO.speed,
    seed: int = DEFAULT_SCENARIO.seed,
    params: RideParameters | None = None,
    *,
    lift_off: np.ndarray | None = None,
) -> CabLog:
    """Generate a ride and return it as a :class:`~loadersim.motion.logs.CabLog`.

    Same parameters as :func:`generate_chunks`; the default arguments are the
    default scenario ("rough site").
    """
    parts = list(
        generate_chunks(duration, rate, terrain_class, speed, seed, params, lift_off=lift_off)
    )
    t = np.concatenate([c[0] for c in parts])
    omega = np.concatenate([c[1] for c in parts])
    accel = np.concatenate([c[2] for c in parts])
    src = ride_source(duration, rate, terrain_class, speed, seed)
    return CabLog(t=t, omega=omega, acc=accel, source=src, has_omega_z=False)


def ride_source(duration, rate, terrain_class, speed, seed) -> str:
    """The ``source`` text of a generated log (written into its header)."""
    return (
        f"loadersim ride generator: ISO 8608 class {str(terrain_class).upper()}, "
        f"{speed:g} m/s, {duration:g} s at {rate:g} Hz, seed {seed}"
    )


def scenario_log(s: Scenario) -> CabLog:
    """Generate the ride of a :class:`Scenario`."""
    return generate(s.duration, s.rate, s.terrain_class, s.speed, s.seed, s.params)
