"""The ride model: machine and cab on tyres and isolators, discretized (:class:`RideModel`).

Model (linear, small angles; frames of ``docs/design.md``: x forward, y left,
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

import numpy as np
from scipy.linalg import expm

from ..errors import InputError
from .ride_params import G, RideParameters

__all__ = [
    "MAX_MACHINE_ANGLE",
    "NQ",
    "NU",
    "NU_DRIVING",
    "N_CONFIG",
    "N_SUB",
    "RideModel",
    "RideRangeError",
    "contact_configuration",
    "inertial_forces",
    "natural_frequencies",
    "reference_loop",
    "ride_matrices",
    "tyre_contacts",
]

NQ = 6  # z, theta, phi, z_c, theta_c, phi_c
NU = 6  # road at FL, FR, rear mean; and their rates
#: Inputs of a driven model (:class:`RideModel` with ``driving=True``): the road's six,
#: then the horizontal acceleration (a_x, a_y) [m/s^2] of the frame at the machine's mass
#: centre (driving: braking, accelerating, turning), in machine axes.
NU_DRIVING = NU + 2


def _jac_machine(p: RideParameters, x, y, z) -> np.ndarray:
    """Velocity of the machine point (x, y, z), linear in q': rows (vx, vy, vz), shape (3, 6)."""
    hp, hr = p.pitch_centre_height, p.roll_centre_height
    j = np.zeros((3, NQ))
    j[0, 1] = z - hp
    j[1, 2] = -(z - hr)
    j[2, 0] = 1.0
    j[2, 1] = -x
    j[2, 2] = y
    return j


def _jac_cab(p: RideParameters, dx, dy, dz) -> tuple[np.ndarray, np.ndarray]:
    """Velocity of the cab point E + (dx, dy, dz) (E: centre of the mount plane), shape
    (3, 6), and the cab's angular velocity, shape (3, 6), both linear in q'."""
    j = _jac_machine(p, p.cab_x, 0.0, p.cab_floor_height)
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


def _mass_matrix(p: RideParameters) -> np.ndarray:
    """M (6, 6) [kg, kg m, kg m^2] from the velocity Jacobians of machine and cab."""
    w_machine = np.zeros((3, NQ))
    w_machine[0, 2] = 1.0
    w_machine[1, 1] = 1.0
    jm = _jac_machine(p, 0.0, 0.0, p.cg_height)
    im = np.diag([p.roll_inertia, p.pitch_inertia, 0.0])
    jc, wc = _jac_cab(p, 0.0, 0.0, p.cab_cg_height)
    ic = np.diag([p.cab_roll_inertia, p.cab_pitch_inertia, 0.0])
    return (
        p.machine_mass * jm.T @ jm
        + w_machine.T @ im @ w_machine
        + p.cab_mass * jc.T @ jc
        + wc.T @ ic @ wc
    )


def _springs_and_dampers(p: RideParameters):
    """K, C (6, 6) of tyres and isolators, and the road input matrices Bk, Bc (6, 3)."""
    a = p.cg_to_front_axle
    b = p.wheel_base - a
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
    return K, C, Bk, Bc


def _add_gravity(p: RideParameters, K: np.ndarray) -> None:
    """Add to K (in place) the destabilising gravity terms: bodies rotating about centres
    below their mass centres (second-order drop of the mass centre)."""
    hp, hr = p.pitch_centre_height, p.roll_centre_height
    dm_p = p.cg_height - hp
    dm_r = p.cg_height - hr
    K[1, 1] -= p.machine_mass * G * dm_p
    K[2, 2] -= p.machine_mass * G * dm_r
    mc, dc, ze = p.cab_mass, p.cab_cg_height, p.cab_floor_height
    K[1, 1] -= mc * G * (ze - hp)
    K[2, 2] -= mc * G * (ze - hr)
    # d_c ((theta + theta_c)^2 + (phi + phi_c)^2) / 2
    for i, j in ((1, 4), (2, 5)):
        K[np.ix_([i, j], [i, j])] -= mc * G * dc * np.ones((2, 2))


def inertial_forces(p: RideParameters) -> np.ndarray:
    """Generalized forces (6, 2) of a horizontal acceleration (a_x, a_y) of the frame.

    Two parts. In the frame that moves with the machine's planar motion every mass feels
    the d'Alembert force -m a, on the machine at its mass centre and on the cab at its
    own: -(m J_m + m_c J_c)^T (a_x, a_y, 0), with the velocity Jacobians of the points.
    And the ground's horizontal forces that make the acceleration, (m + m_c) (a_x, a_y),
    act on the tyres at ground level, below the pitch and roll centres:
    (m + m_c) J_g^T (a_x, a_y, 0), J_g the Jacobian of a point on the ground. Together
    the moments about the centres are those about the ground, (m + m_c) a h: the load
    transfer between the tyres that tips a machine in a fast turn. Braking (a_x < 0)
    gives a positive pitch moment (nose down); a left turn (a_y > 0) a positive roll
    moment (the body leans out of the turn, to the right).
    """
    jm = _jac_machine(p, 0.0, 0.0, p.cg_height)
    jc, _ = _jac_cab(p, 0.0, 0.0, p.cab_cg_height)
    jg = _jac_machine(p, 0.0, 0.0, 0.0)
    total = p.machine_mass + p.cab_mass
    return total * jg[:2].T - (p.machine_mass * jm[:2].T + p.cab_mass * jc[:2].T)


def ride_matrices(p: RideParameters):
    """Equations of motion M q'' + C q' + K q = Bk r + Bc r' of all tyres in touch.

    Returns
    -------
    M, C, K : ndarray, shape (6, 6)
        Mass, damping and stiffness matrices, q = (z, theta, phi, z_c, theta_c, phi_c).
    Bk, Bc : ndarray, shape (6, 3)
        Road input matrices (front left, front right, rear axle).
    js, ws : ndarray, shape (3, 6)
        Velocity of the sensor point and angular velocity of the cab, linear in q'.
    """
    M = _mass_matrix(p)
    K, C, Bk, Bc = _springs_and_dampers(p)
    _add_gravity(p, K)
    js, ws = _jac_cab(p, *p.sensor)
    return M, C, K, Bk, Bc, js, ws


def tyre_contacts(p: RideParameters):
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

    def __init__(
        self,
        motion: str,
        angle: float,
        sample: int,
        when: str = "",
        advice: str = "choose a smoother --terrain-class or a lower --speed-m-s",
    ) -> None:
        self.motion, self.angle, self.sample = motion, angle, sample
        super().__init__(
            f"the ride leaves the model's range: the machine {motion} by "
            f"{np.rad2deg(angle):.3g} deg{when} (the model holds to "
            f"{np.rad2deg(MAX_MACHINE_ANGLE):.0f} deg: small angles, the rear axle "
            f"against its stops, a machine tipping over); {advice}"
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

    With ``driving=True`` (the operator-driven loader, :mod:`loadersim.motion.loader_model`)
    the input has two more rows, the frame's horizontal acceleration (a_x, a_y) at the
    machine's mass centre (:data:`NU_DRIVING`, :func:`inertial_forces`): the load transfer
    of braking and cornering. The outputs' specific force is then relative to the frame
    (the driver adds the frame's own acceleration at the sensor).

    Attributes
    ----------
    A, B : ndarray
        Continuous state model x' = A x + B u of all contacts in touch, x = (q, q'),
        u = (r, r') (and the frame's (a_x, a_y) when driving).
    Ad, Bd : ndarray, shape (12, 12), (12, nu)
        Its exact discretization (nu = 6, or 8 when driving).
    nu : int
        Rows of the input.
    """

    def __init__(self, params: RideParameters, fs: float, *, driving: bool = False) -> None:
        if not (np.isfinite(fs) and fs > 0):
            raise InputError(f"sample rate must be > 0 Hz, got {fs!r}")
        self.params = params
        self.fs = float(fs)
        M, C, K, Bk, Bc, js, ws = ride_matrices(params)
        g, self._k, self._c, self._load = tyre_contacts(params)
        self._g = g
        Mi = np.linalg.inv(M)
        n = 2 * NQ
        nu = self.nu = NU_DRIVING if driving else NU
        dt = 1.0 / self.fs
        self._step = tuple(np.empty((N_CONFIG, *shape)) for shape in ((n, n), (n, nu), (n,)))
        self._sub = tuple(np.empty((N_CONFIG, *shape)) for shape in ((n, n), (n, nu), (n,)))
        self._out = tuple(np.empty((N_CONFIG, *shape)) for shape in ((5, n), (5, nu), (5,)))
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
            B = np.zeros((n, nu + 1))
            B[NQ:, :3] = Mi @ Bks
            B[NQ:, 3:NU] = Mi @ Bcs
            if driving:
                B[NQ:, NU:nu] = Mi @ inertial_forces(params)
            B[NQ:, nu] = Mi @ force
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
            D = np.zeros((5, nu + 1))
            D[2:5] = js @ B[NQ:]
            for mats, h in ((self._step, dt), (self._sub, dt / N_SUB)):
                aug = np.zeros((n + nu + 1, n + nu + 1))
                aug[:n, :n] = A * h
                aug[:n, n:] = B * h
                e = expm(aug)
                mats[0][conf], mats[1][conf], mats[2][conf] = e[:n, :n], e[:n, n:-1], e[:n, -1]
            self._out[0][conf], self._out[1][conf], self._out[2][conf] = Cy, D[:, :nu], D[:, nu]
            if conf == N_CONFIG - 1:
                self.A, self.B = A, B[:, :nu]
        self.Ad, self.Bd = self._step[0][-1], self._step[1][-1]

    def kernel_args(self) -> tuple:
        """What a compiled step of the model takes (:func:`~loadersim.motion._ride_kernel.
        switched_step`): ``(step, sub, n_sub, out, g, k, c, load)``."""
        return self._step, self._sub, N_SUB, self._out, self._g, self._k, self._c, self._load

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies [Hz] with all tyres on the ground, sorted."""
        M, _, K, *_ = ride_matrices(self.params)
        w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
        return np.sort(np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi))

    def initial_state(self) -> np.ndarray:
        """State at rest in static equilibrium (zeros), shape (12,)."""
        return np.zeros(2 * NQ)

    def simulate(
        self,
        u: np.ndarray,
        x0: np.ndarray | None = None,
        *,
        states: bool = False,
        method: str = "compiled",
    ):
        """Run the model on input ``u`` (6, n) from state ``x0``.

        With ``states=True`` the state at each sample, shape (12, n), is returned too
        (a fourth element). ``method`` chooses the loop: ``"compiled"`` (default, the
        Numba kernel :func:`loadersim.motion._ride_kernel.contact_loop`) or
        ``"reference"`` (:func:`reference_loop`, the same recursion in plain NumPy,
        slow and clear; ``tests/motion/test_ride.py`` holds the two to 1.4e-12 of the peak).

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
        if method not in METHODS:
            raise InputError(f"method {method!r}: choose one of {', '.join(METHODS)}")
        u = np.ascontiguousarray(u, dtype=float)
        x = (self.initial_state() if x0 is None else np.array(x0, dtype=float)).copy()
        y = np.empty((5, u.shape[1]))
        off = np.zeros(3, dtype=np.int64)
        xs = np.empty((2 * NQ, u.shape[1] if states else 0))
        stop = np.full(2, -1, dtype=np.int64)
        if method == "compiled":
            from ._ride_kernel import contact_loop as loop  # compiled; imported on first use
        else:
            loop = reference_loop
        loop(*self.kernel_args(), u, x, y, off, xs, MAX_MACHINE_ANGLE, stop)
        if stop[0] >= 0:
            # The ride leaves the model's range (MAX_MACHINE_ANGLE): refuse it.
            motion = "pitches" if stop[1] == 1 else "rolls"
            raise RideRangeError(motion, float(abs(x[stop[1]])), int(stop[0]))
        return (y, x, off, xs) if states else (y, x, off)

    def simulate_reference(self, u: np.ndarray) -> np.ndarray:
        """Clear, slow reference of :meth:`simulate` from rest: its outputs ``y`` (5, n).

        The same as ``simulate(u, method="reference")[0]`` (:func:`reference_loop`).
        """
        return self.simulate(u, method="reference")[0]


#: The loops of :meth:`RideModel.simulate`: the compiled kernel and its reference.
METHODS = ("compiled", "reference")


def contact_configuration(g, k, c, load, x: np.ndarray, u: np.ndarray) -> int:
    """Which contacts touch the ground at state ``x`` (12,) and input ``u`` (6,) (bit mask).

    ``g`` (6, 3), ``k``, ``c``, ``load`` (3,) are the contacts of :func:`tyre_contacts`;
    a driven model's two more inputs (the frame's acceleration) do not enter.
    """
    d = u[:3] - g.T @ x[:NQ]
    dd = u[3:6] - g.T @ x[NQ:]
    spring = load + k * d
    # In touch: compressed beyond its free length, and pushing (a wheel that
    # springs back faster than its damper allows carries nothing either).
    touch = (spring > 0.0) & (spring + c * dd > 0.0)
    return int(touch @ (1 << np.arange(3)))


def reference_loop(step, sub, n_sub, out, g, k, c, load, u, x, y, off, xs, limit, stop):
    """The switched recursion in plain NumPy: the reference of the compiled kernel.

    Same arguments and contract as :func:`loadersim.motion._ride_kernel.contact_loop`:
    the configuration ``s`` at the start of sample j gives the output ``y[:, j] = Cy[s]
    x + Dy[s] u + cy[s]`` and the step ``x <- Ad[s] x + Bd[s] u + ed[s]``; a sample in
    which a contact lifts off or lands is taken again in ``n_sub`` sub-steps, each with
    the configuration at its start. ``x``, ``y``, ``off``, ``xs`` and ``stop`` are
    updated in place.
    """
    (Ad, Bd, ed), (As, Bs, es), (Cy, Dy, cy) = step, sub, out
    keep = xs.shape[1] == u.shape[1]
    xk = x.copy()
    for j in range(u.shape[1]):
        if keep:
            xs[:, j] = xk
        for i in (1, 2):
            if not abs(xk[i]) <= limit:
                stop[:] = (j, i)
                x[:] = xk
                return
        uk = u[:, j]
        s = contact_configuration(g, k, c, load, xk, uk)
        off += [not s >> i & 1 for i in range(3)]
        y[:, j] = Cy[s] @ xk + Dy[s] @ uk + cy[s]
        xn = Ad[s] @ xk + Bd[s] @ uk + ed[s]
        if contact_configuration(g, k, c, load, xn, uk) != s:
            # A contact lifts off or lands during the sample: take it again in
            # sub-steps, each with the configuration at its start.
            xn = xk
            for _ in range(n_sub):
                cs = contact_configuration(g, k, c, load, xn, uk)
                xn = As[cs] @ xn + Bs[cs] @ uk + es[cs]
        xk = xn
    x[:] = xk


def natural_frequencies(params: RideParameters | None = None) -> np.ndarray:
    """Undamped natural frequencies of the machine/cab model [Hz], sorted."""
    return RideModel(params or RideParameters(), 1000.0).natural_frequencies()
