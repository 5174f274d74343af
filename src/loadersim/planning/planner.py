"""Motion planning: from the cab's measured angular velocity to the platform's motion.

The paper's main job (section 5). From a cab-motion log the planner

1. takes the demanded angular velocity (omega_x, omega_y) of the platform from the
   log (as the paper does: the components along x_r and y_r of the cab's rate);
2. low-passes it with a Butterworth filter of cut-off f_gr (zero-phase for offline
   planning, the default, or causal as a real-time controller must);
3. integrates it to the platform's orientation, through q = (roll, pitch):
   roll_dot = omega_x, pitch_dot = omega_y / cos(roll) (R = Rx(roll) Ry(pitch)),
   each through a washout that keeps the platform in its workspace: the angle is
   H(s) q_dot_demand with H(s) = s / (s^2 + 2 zeta w s + w^2), a second-order
   high-pass on the rate (so neither a constant rate nor a constant angle offset
   drifts the platform away); without the washout H(s) = 1/s. Both are discretised
   by the trapezoidal rule (Tustin), so angle and rate are consistent to the
   trapezoidal rule exactly, and the scheme is of order 2;
4. computes the actuator lengths (closed-form inverse problem), rates and
   accelerations (s_dot = G q_dot, s_ddot = G q_ddot + c), the platform's
   omega (with omega_z, Eq. 3.2), v_Ok and a_Ok (Eq. 3.4), the forces (Eq. 3.7) and
   the powers N_i = F_i s_dot_i;
5. checks them against the design's strokes, speeds and forces, and reports every
   violation with its time span and size, scales the motion down until it fits, or
   clips the actuators' motion (``on_limit``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from .._core._blocks import block_slices
from .._core._checks import check_array, check_cutoff, check_record_length
from ..errors import InputError, WorkspaceError
from ..mechanism.differential import chain_geometry, chain_rates, platform_motion
from ..mechanism.dynamics import inverse_dynamics
from ..mechanism.geometry import Mechanism
from ..mechanism.kinematics import forward, pose_from_angles
from .method import check_method

__all__ = [
    "ON_LIMIT",
    "Plan",
    "PlanOptions",
    "Violation",
    "find_violations",
    "lowpass",
    "plan",
    "plan_from_rates",
    "washout",
]

#: What the planner does when the motion exceeds the design's limits.
ON_LIMIT = ("report", "scale", "clip")


@dataclass(frozen=True)
class PlanOptions:
    """Settings of a plan, as used (they are written into every summary).

    Attributes
    ----------
    f_gr : float or None [Hz]
        Cut-off of the low-pass filter on (omega_x, omega_y); None: no filter.
    order : int
        Order of the Butterworth filter (the zero-phase filter applies it twice:
        order 2 * ``order``, -6 dB at f_gr).
    zero_phase : bool
        True: forward-backward filtering (offline planning, no delay); False: causal
        filtering, as a real-time controller must (delay of the filter's group delay).
    washout : bool
        Keep the platform in its workspace with the washout high-pass.
    washout_hz : float [Hz]
        Corner frequency w / 2 pi of the washout.
    washout_damping : float
        Damping ratio zeta of the washout.
    on_limit : {"report", "scale", "clip"}
        "report": list the violations of the speed and force limits (leaving the
        strokes is an error); "scale": scale the demanded angular velocity down
        by the largest factor <= 1 that keeps every limit; "clip": limit each
        actuator's rate to its speed and its length to its stroke (a rate and
        position limiter) and report what is left (forces).
    """

    f_gr: float | None = 7.0
    order: int = 4
    zero_phase: bool = True
    washout: bool = True
    washout_hz: float = 0.1
    washout_damping: float = 1.0
    on_limit: str = "report"

    def as_dict(self) -> dict:
        return {
            "f_gr_hz": self.f_gr,
            "filter": (
                "none"
                if self.f_gr is None
                else f"Butterworth order {self.order}, "
                + ("zero-phase (forward-backward)" if self.zero_phase else "causal")
            ),
            "order": self.order,
            "zero_phase": self.zero_phase,
            "washout": self.washout,
            "washout_hz": self.washout_hz if self.washout else None,
            "washout_damping": self.washout_damping if self.washout else None,
            "on_limit": self.on_limit,
        }


@dataclass(frozen=True)
class Violation:
    """One span of time during which an actuator exceeds a limit of the design.

    Attributes
    ----------
    kind : {"stroke", "speed", "force"}
    actuator : {1, 4}
    t_start, t_end : float [s]
        First and last sample of the span.
    peak : float
        Largest excess of the span's value over the limit: |value| for speed and
        force [m/s, N], the length for the stroke [m].
    limit : float
        The limit exceeded (for the stroke, the end it passes) [m/s, N, m].
    """

    kind: str
    actuator: int
    t_start: float
    t_end: float
    peak: float
    limit: float

    def as_dict(self) -> dict:
        return dict(vars(self))

    def __str__(self) -> str:
        unit = {"stroke": "m", "speed": "m/s", "force": "N"}[self.kind]
        what = {"stroke": "length", "speed": "|rate|", "force": "|force|"}[self.kind]
        return (
            f"actuator {self.actuator} {self.kind}: {what} {self.peak:.4g} {unit} beyond "
            f"{self.limit:.4g} {unit}, t = {self.t_start:.3f} ... {self.t_end:.3f} s"
        )


def true_spans(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of each run of True in a 1-D mask."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def find_violations(mech: Mechanism, t, s, sd, F) -> list[Violation]:
    """Every span of time during which s, s_dot or F exceeds the design's limits.

    Parameters
    ----------
    mech : Mechanism
    t : array-like, shape (n,) [s]
    s, sd, F : array-like, shape (n, 2) [m, m/s, N]

    Returns
    -------
    list of Violation, in order of kind, actuator and time.
    """
    out = []
    st, vmax, fmax = mech.stroke, mech.speed_max, mech.force_max
    for i, act in enumerate((1, 4)):
        for lo_hi, mask, val, lim in (
            ("min", s[:, i] < st[i, 0], s[:, i], st[i, 0]),
            ("max", s[:, i] > st[i, 1], s[:, i], st[i, 1]),
        ):
            for a, b in true_spans(mask):
                seg = val[a : b + 1]
                peak = seg.min() if lo_hi == "min" else seg.max()
                out.append(Violation("stroke", act, float(t[a]), float(t[b]), float(peak), lim))
        for kind, val, lim in (("speed", sd[:, i], vmax[i]), ("force", F[:, i], fmax[i])):
            for a, b in true_spans(np.abs(val) > lim):
                peak = np.abs(val[a : b + 1]).max()
                out.append(Violation(kind, act, float(t[a]), float(t[b]), float(peak), float(lim)))
    return sorted(out, key=violation_order)


def violation_order(v: Violation) -> tuple:
    """Sort key of violations: kind (stroke, speed, force), actuator, start."""
    return ({"stroke": 0, "speed": 1, "force": 2}[v.kind], v.actuator, v.t_start)


def lowpass(x, fs: float, f_gr: float | None, *, order: int = 4, zero_phase: bool = True):
    """Butterworth low-pass of each column of x, cut-off f_gr.

    Parameters
    ----------
    x : array-like, shape (n, ...)
        Signals sampled at fs, along axis 0.
    fs : float [Hz]
    f_gr : float or None [Hz]
        Cut-off, 0 < f_gr < fs / 2 and at least ``_checks.min_cutoff_hz(fs, order)``
        (1e-5 of the Nyquist frequency from order 2 on, where the designed filter's
        gain is still right to 1e-6); None returns x unchanged.
    order : int
        Butterworth order (zero-phase filtering applies it twice).
    zero_phase : bool
        Forward-backward (``scipy.signal.sosfiltfilt``) or causal (``sosfilt``,
        started in the steady state of the first sample).

    Returns
    -------
    ndarray, shape of x
    """
    x = np.asarray(x, dtype=float)
    if f_gr is None:
        return x.copy()
    check_cutoff(f_gr, fs, order)  # within (0, Nyquist) and realisable at this order
    sos = signal.butter(int(order), f_gr, btype="low", fs=fs, output="sos")
    if zero_phase:
        return signal.sosfiltfilt(sos, x, axis=0)
    zi = signal.sosfilt_zi(sos)[:, :, None] * x[0]
    zi = zi.reshape(zi.shape[0], 2, *x.shape[1:])
    return signal.sosfilt(sos, x, axis=0, zi=zi)[0]


def washout(rate, fs: float, corner_hz: float | None, damping: float = 1.0):
    """Angle and rate of the platform from a demanded rate, through the washout.

    angle = H(s) rate, H(s) = s / (s^2 + 2 zeta w s + w^2), w = 2 pi corner_hz;
    with ``corner_hz`` None, H(s) = 1/s (plain integration from zero). Both are
    discretised by the trapezoidal rule (Tustin), from rest before the first
    sample; the returned rate is s H(s) applied to the demand, so
    angle[k] - angle[k-1] = (rate[k] + rate[k-1]) / (2 fs) holds exactly.

    Parameters
    ----------
    rate : ndarray, shape (n,) [rad/s]
    fs : float [Hz]
    corner_hz : float or None [Hz]
    damping : float

    Returns
    -------
    angle : ndarray, shape (n,) [rad]
    angle_rate : ndarray, shape (n,) [rad/s]
    """
    rate = np.asarray(rate, dtype=float)
    angle, angle_rate, _ = _washout_run(rate, fs, _washout_design(fs, corner_hz, damping))
    return angle, angle_rate


def _washout_design(fs: float, corner_hz: float | None, damping: float):
    """The washout's Tustin filters ((b, a) of the angle, (b, a) of the rate); None
    without a corner (plain trapezoidal integration)."""
    if corner_hz is None:
        return None
    if not (np.isfinite(corner_hz) and 0.0 < corner_hz < 0.5 * fs):
        raise InputError(f"washout corner {corner_hz:g} Hz: give a frequency in (0, {fs / 2:g}) Hz")
    if not (np.isfinite(damping) and damping > 0):
        raise InputError(f"washout damping {damping:g}: give a positive damping ratio")
    w = 2.0 * np.pi * corner_hz
    den = [1.0, 2.0 * damping * w, w * w]
    return (
        signal.bilinear([1.0, 0.0], den, fs=fs),
        signal.bilinear([1.0, 0.0, 0.0], den, fs=fs),
    )


def _washout_run(rate, fs: float, design, state=None, commit: int | None = None):
    """Angle and rate of the washout ``design`` for ``rate`` (m,), from ``state``.

    ``state`` None: at rest before the first sample. Returns the angle, its rate and
    the state after the first ``commit`` samples (default: all; the samples after it
    are a look-ahead). Block after block, with the state carried, the result equals
    the one-shot call bit for bit: the filters run sample by sample (``lfilter`` with
    its ``zi``), the integral is a cumulative sum that starts from the last angle.
    """
    m = rate.size if commit is None else commit
    if design is None:  # trapezoidal rule, as scipy's cumulative_trapezoid(initial=0)
        last_rate, last_angle = (None, 0.0) if state is None else state
        ext = rate if last_rate is None else np.concatenate([[last_rate], rate])
        steps = (1.0 / fs) * (ext[1:] + ext[:-1]) / 2.0
        angle = np.cumsum(np.concatenate([[last_angle], steps]))[ext.size - rate.size :]
        after = (rate[m - 1], angle[m - 1]) if m else state
        return angle, rate.copy(), after
    zi = [np.zeros(len(a) - 1) for _, a in design] if state is None else state
    out, after = [], []
    for (b, a), z in zip(design, zi, strict=True):
        y, z = signal.lfilter(b, a, rate[:m], zi=z)
        after.append(z)
        if m < rate.size:
            y = np.concatenate([y, signal.lfilter(b, a, rate[m:], zi=z)[0]])
        out.append(y)
    return out[0], out[1], after


#: The figures of a plan (``Plan.save``): file name and caption.
PLAN_FIGURES = (
    ("inputs.png", "Demanded angular velocity: log, filtered demand, platform"),
    ("angles.png", "Platform roll and pitch"),
    ("actuators.png", "Actuator lengths, rates, forces and powers, with the limits"),
    ("path.png", "The plan's path through the workspace map"),
)


@dataclass(frozen=True, eq=False)
class Plan:
    """The planned motion of the platform and what it costs, on the log's time base.

    Arrays have n rows (samples); pairs are (actuator 1, actuator 4) or (x, y).

    Attributes
    ----------
    t : (n,) [s]
    omega_raw : (n, 2) [rad/s]
        (omega_x, omega_y) of the log, unfiltered.
    omega_demand : (n, 2) [rad/s]
        The demand after the low-pass filter (and the scale factor).
    omega : (n, 3) [rad/s]
        The platform's angular velocity in base axes, omega_z included (Eq. 3.2).
    q : (n, 2) [rad]
        (roll, pitch); ``qd``, ``qdd`` their rates and accelerations.
    s, sd, sdd : (n, 2) [m, m/s, m/s^2]
    v_Ok, a_Ok : (n, 3) [m/s, m/s^2]
        Velocity and acceleration of the cab's mass centre (Eq. 3.4).
    F : (n, 2) [N]
        Actuator forces (Eq. 3.7), positive when pushing.
    N : (n, 2) [W]
        Actuator powers F_i s_dot_i.
    options : PlanOptions
    scale : float
        Factor applied to the demand (1 unless ``on_limit="scale"``).
    violations : list of Violation
        What still exceeds the design's limits.
    clipped : (n, 2) bool or None
        With ``on_limit="clip"``, where each actuator's motion was limited.
    """

    mech: Mechanism
    t: np.ndarray
    omega_raw: np.ndarray
    omega_demand: np.ndarray
    omega: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    v_Ok: np.ndarray
    a_Ok: np.ndarray
    F: np.ndarray
    N: np.ndarray
    options: PlanOptions
    scale: float = 1.0
    violations: list = field(default_factory=list)
    clipped: np.ndarray | None = None
    source: str = ""

    @property
    def fs(self) -> float:
        """Sampling rate [Hz]."""
        return (self.t.size - 1) / (self.t[-1] - self.t[0])

    @property
    def roll(self) -> np.ndarray:
        return self.q[:, 0]

    @property
    def pitch(self) -> np.ndarray:
        return self.q[:, 1]

    def columns(self) -> dict[str, np.ndarray]:
        """The columns of ``plan.csv``, SI units, in order."""
        c = {
            "t": self.t,
            "omega_x_raw": self.omega_raw[:, 0],
            "omega_y_raw": self.omega_raw[:, 1],
            "omega_x_demand": self.omega_demand[:, 0],
            "omega_y_demand": self.omega_demand[:, 1],
            "omega_x": self.omega[:, 0],
            "omega_y": self.omega[:, 1],
            "omega_z": self.omega[:, 2],
            "roll": self.q[:, 0],
            "pitch": self.q[:, 1],
        }
        for i, a in enumerate(("1", "4")):
            c[f"s{a}"] = self.s[:, i]
        for i, a in enumerate(("1", "4")):
            c[f"sd{a}"] = self.sd[:, i]
        for i, a in enumerate(("1", "4")):
            c[f"sdd{a}"] = self.sdd[:, i]
        for i, a in enumerate(("1", "4")):
            c[f"F{a}"] = self.F[:, i]
        for i, a in enumerate(("1", "4")):
            c[f"N{a}"] = self.N[:, i]
        for j, x in enumerate("xyz"):
            c[f"v_Ok_{x}"] = self.v_Ok[:, j]
        for j, x in enumerate("xyz"):
            c[f"a_Ok_{x}"] = self.a_Ok[:, j]
        return c

    def metrics(self, baseline: Plan | None = None, *, baseline_power: dict | None = None) -> dict:
        """Pearson coefficients, power, peaks, fidelity: :func:`.metrics.plan_metrics`."""
        from .metrics import plan_metrics

        return plan_metrics(self, baseline, baseline_power=baseline_power)

    def plot(self, kind: str = "actuators"):
        """One figure of the plan: "inputs", "angles", "actuators" or "path". Returns the Figure."""
        from ..output.plotting import plot_plan

        if kind != "path":
            return plot_plan(self, kind)
        from ..mechanism.workspace import coverage, workspace_map

        wm = workspace_map(self.mech, n=121)
        return plot_plan(self, kind, workspace=wm, coverage=coverage(self.mech))

    def to_csv(self, path) -> None:
        """Write :meth:`columns` to ``path`` as CSV, every number at full precision."""
        from .._core._csv import write_columns

        with open(path, "wb") as f:
            write_columns(f, self.columns(), comment=f"loadersim plan v1; source: {self.source}")

    def save(
        self,
        directory,
        baseline: Plan | None = None,
        *,
        baseline_power: dict | None = None,
        plots: bool = True,
    ) -> dict:
        """Write ``plan.csv``, ``summary.json`` and the figures into ``directory``.

        Returns the summary; ``baseline`` (the plan without the filter), or its
        ``baseline_power`` (:func:`loadersim.planning.metrics.power_stats`, e.g. a sweep's
        ``baseline["power_W"]``), gives the power coefficients.
        """
        from pathlib import Path

        from .._core._json import dumps

        d = Path(directory)
        self.to_csv(d / "plan.csv")
        if plots:
            self.save_figures(d)
        summary = self.summary(self.metrics(baseline, baseline_power=baseline_power), plots)
        (d / "summary.json").write_text(dumps(summary, indent=2))
        return summary

    def save_figures(self, directory) -> None:
        """Draw the figures of :data:`PLAN_FIGURES` into ``directory`` (PNG, 100 dpi)."""
        from pathlib import Path

        from ..output.plotting import close

        for name, _ in PLAN_FIGURES:
            fig = self.plot(name.removesuffix(".png"))
            fig.savefig(Path(directory) / name, dpi=100)
            close(fig)

    def summary(self, metrics: dict, plots: bool = True) -> dict:
        """The content of ``summary.json`` with the plan's ``metrics``."""
        title = (
            f"Plan at f_gr = {self.options.f_gr:g} Hz"
            if self.options.f_gr is not None
            else "Plan without the low-pass filter"
        )
        return {
            "kind": "plan",
            "title": f"loadersim: {title}",
            "source": self.source,
            "design": self.mech.name,
            # The design's actuator friction, included in the forces and powers.
            "friction": None if self.mech.friction is None else self.mech.friction.as_dict(),
            "metrics": metrics,
            "figures": [list(f) for f in PLAN_FIGURES] if plots else [],
            "files": {"plan.csv": list(self.columns())},
        }


# ---------------------------------------------------------------------- the kernel


def _motion(mech: Mechanism, q, qd, qdd):
    """s, s_dot, s_ddot, omega, v_Ok, a_Ok of (q, q_dot, q_ddot), shape (n, ...).

    One pass of the chain of :mod:`loadersim.mechanism.differential` per block: the rates of
    every point follow from q_dot and q_ddot directly (no solve).
    """
    n = q.shape[0]
    s = np.empty((n, 2))
    sd = np.empty((n, 2))
    sdd = np.empty((n, 2))
    omega = np.empty((n, 3))
    v = np.empty((n, 3))
    a = np.empty((n, 3))
    for sl in block_slices(n):
        pose = pose_from_angles(mech, q[sl], strict=False)
        s[sl] = pose.s
        if not pose.assembled.all():
            continue  # reported by the caller
        c = chain_rates(chain_geometry(pose), qd[sl], qdd[sl])
        sd[sl], sdd[sl] = c["sd"], c["sdd"]
        omega[sl], v[sl], a[sl] = c["omega"], c["v_Ok"], c["a_Ok"]
    return s, sd, sdd, omega, v, a


def _angles(t, w, fs, opts: PlanOptions):
    """(q, q_dot, q_ddot) from the demanded (omega_x, omega_y), shape (n, 2)."""
    q, qd, _ = angle_rates(w, fs, opts)
    qdd = np.gradient(qd, 1.0 / fs, axis=0, edge_order=2)
    return q, qd, qdd


def angle_rates(w, fs, opts: PlanOptions, state=None, commit: int | None = None):
    """(q, q_dot) from the demand w (m, 2) through the washouts of roll and pitch,
    from ``state`` (None: at rest); also the state after ``commit`` samples
    (:func:`_washout_run`)."""
    design = _washout_design(fs, opts.washout_hz if opts.washout else None, opts.washout_damping)
    s_roll, s_pitch = (None, None) if state is None else state
    roll, roll_d, s_roll = _washout_run(w[:, 0], fs, design, s_roll, commit)
    pitch_rate = w[:, 1] / np.cos(roll)
    pitch, pitch_d, s_pitch = _washout_run(pitch_rate, fs, design, s_pitch, commit)
    q = np.stack([roll, pitch], axis=-1)
    qd = np.stack([roll_d, pitch_d], axis=-1)
    return q, qd, (s_roll, s_pitch)


def outside_strokes(mech, s) -> np.ndarray:
    """Where lengths s (n, 2) cannot be assembled or leave the strokes, shape (n,)."""
    st = mech.stroke
    return ~np.isfinite(s).all(axis=1) | ((s < st[:, 0]) | (s > st[:, 1])).any(axis=1)


def _first_out(t, q, s, mech) -> str:
    bad = outside_strokes(mech, s)
    k = int(np.flatnonzero(bad)[0])
    return out_message(
        mech, t[k], q[k], s[k], len(true_spans(bad)), int(bad.sum()), t.size, t[-1] - t[0]
    )


def out_message(mech, t_k, q_k, s_k, spans: int, count: int, n: int, duration) -> str:
    """Where the demand first leaves the workspace (time t_k, pose q_k, lengths s_k) and
    how much of it does: ``count`` of the ``n`` samples, in ``spans`` spans."""
    st = mech.stroke
    total = count / (n - 1) * duration
    what = (
        "cannot be assembled"
        if not np.isfinite(s_k).all()
        else f"needs s1 = {s_k[0]:.4f} m, s4 = {s_k[1]:.4f} m"
    )
    return (
        f"the demand leaves the workspace at t = {t_k:.3f} s (roll {np.rad2deg(q_k[0]):+.2f} "
        f"deg, pitch {np.rad2deg(q_k[1]):+.2f} deg {what}; strokes {st[0].tolist()} and "
        f"{st[1].tolist()} m), in {spans} span(s) of {total:.3f} s in all"
    )


#: What a plan that leaves the workspace may do instead.
OUT_HINT = "; plan with on_limit 'scale' or 'clip', or a stronger washout"


def motion_forces(mech, q, qd, qdd, method: str = "compiled"):
    """(s, sd, sdd, omega, v_Ok, a_Ok, F, inside) of (q, q_dot, q_ddot).

    ``method`` "compiled": the compiled kernel (:mod:`loadersim.mechanism._fast`) when
    Numba is there; "reference" (or no Numba): the NumPy reference (:func:`_motion` and
    :func:`inverse_dynamics`). See :mod:`loadersim.planning.method`.
    """
    from ..mechanism import _fast

    if check_method(method) and _fast.AVAILABLE:
        s, sd, sdd, omega, v, a, F, inside = _fast.motion_forces_q(mech, q, qd, qdd)
        if mech.friction is not None:  # the kernel has the paper's frictionless model
            F = F + mech.friction.force(sd)
        return s, sd, sdd, omega, v, a, F, inside
    s, sd, sdd, omega, v, a = _motion(mech, q, qd, qdd)
    st = mech.stroke
    inside = np.isfinite(s).all(axis=1) & ((s >= st[:, 0]) & (s <= st[:, 1])).all(axis=1)
    F = inverse_dynamics(mech, s, sd, sdd) if inside.all() else np.full_like(s, np.nan)
    return s, sd, sdd, omega, v, a, F, inside


def _assemble(mech, t, w_raw, w_dem, q, qd, qdd, opts, scale, clip_action, method="compiled"):
    fs = (t.size - 1) / (t[-1] - t[0])
    s, sd, sdd, omega, v, a, F, inside = motion_forces(mech, q, qd, qdd, method)
    clipped = None
    if clip_action:
        clipped = np.zeros(s.shape, dtype=bool)
        if too_fast(mech, sd, inside):
            s = limiter_input(mech, q, s, inside)
            s, sd, sdd, clipped = _limit_actuators(mech, s, fs)
            q, qd, qdd, omega, v, a, F = clipped_motion(mech, s, sd, sdd)
    elif not inside.all():
        s = pose_from_angles(mech, q, strict=False).s
        raise WorkspaceError(_first_out(t, q, s, mech) + OUT_HINT)
    motion = (q, qd, qdd, s, sd, sdd, omega, v, a, F)
    return plan_rows(mech, t, w_raw, w_dem, motion, opts, scale, clipped)


def too_fast(mech, sd, inside) -> bool:
    """Whether the limiter of on_limit "clip" has work: a sample outside the workspace
    (``inside`` False) or faster than the design's speed limit."""
    return bool((np.abs(sd) > mech.speed_max).any()) if inside.all() else True


def limiter_input(mech, q, s, inside):
    """The lengths the limiter follows: the kernel's inside the workspace, elsewhere those
    of :func:`pose_from_angles` (NaN where the pose cannot be assembled)."""
    return np.where(inside[:, None], s, pose_from_angles(mech, q, strict=False).s)


def clipped_motion(mech, s, sd, sdd):
    """(q, q_dot, q_ddot, omega, v_Ok, a_Ok, F) of limited actuator motion (s, s_dot, s_ddot)."""
    pose = forward(mech, s)
    pm = platform_motion(mech, pose, sd, sdd)
    F = inverse_dynamics(mech, s, sd, sdd)
    return pose.q, pm.qd, pm.qdd, pm.omega, pm.v_Ok, pm.a_Ok, F


def plan_rows(mech, t, w_raw, w_dem, motion, opts, scale, clipped=None) -> Plan:
    """A :class:`Plan` of the samples t: ``motion`` is (q, qd, qdd, s, sd, sdd, omega, v_Ok,
    a_Ok, F); the powers and the violations follow."""
    q, qd, qdd, s, sd, sdd, omega, v, a, F = motion
    N = F * sd
    return Plan(
        mech=mech,
        t=t,
        omega_raw=w_raw,
        omega_demand=w_dem,
        omega=omega,
        q=q,
        qd=qd,
        qdd=qdd,
        s=s,
        sd=sd,
        sdd=sdd,
        v_Ok=v,
        a_Ok=a,
        F=F,
        N=N,
        options=opts,
        scale=scale,
        violations=find_violations(mech, t, s, sd, F),
        clipped=clipped,
    )


def _limit_actuators(mech, s, fs):
    """Rate and position limiter on each actuator: slew at most at the speed limit, stop
    at the stroke ends. Returns s, s_dot, s_ddot (consistent: s is the trapezoidal
    integral of s_dot) and where the limiter acted."""
    h = 1.0 / fs
    step = mech.speed_max * h
    target, _ = limiter_target(mech, s)
    # An actuator whose target never steps by more than vmax h follows it as it is.
    smooth = np.all(np.abs(np.diff(target, axis=0)) <= step, axis=0)
    out, _ = slew_limit(target, step, smooth)
    acted = ~(np.abs(out - s) <= 1e-12)  # NaN (not assembled) counts as acted
    sd = np.gradient(out, h, axis=0, edge_order=2)
    sdd = np.gradient(sd, h, axis=0, edge_order=2)
    return out, sd, sdd, acted


def limiter_target(mech, s, held=None):
    """What the limiter follows: s (m, 2) where it can be assembled, else the last length
    that could, clipped to the strokes.

    ``held``: the last finite lengths before this block (None: the first block, whose
    first sample, if not finite, is the reference length). Returns the target and the
    lengths held after the block.
    """
    st = mech.stroke
    if held is None:
        x = np.array(s, dtype=float)
        first = ~np.isfinite(x[0])
        x[0, first] = mech.s_reference[first]
    else:
        x = np.concatenate([np.asarray(held, dtype=float)[None], s])
    ok = np.isfinite(x)
    last = np.maximum.accumulate(np.where(ok, np.arange(x.shape[0])[:, None], 0), axis=0)
    x = np.take_along_axis(x, last, axis=0)[0 if held is None else 1 :]
    return np.clip(x, st[:, 0], st[:, 1]), x[-1].copy()


def slew_limit(target, step, smooth, prev=None):
    """The sequential rate limiter: each step is the target's, clipped to +-step (2,).

    Columns with ``smooth`` True are the target as it is. ``prev``: the limiter's last
    output before this block (None: it starts on the target). Returns the output and
    its last row.
    """
    y = np.array(target, dtype=float)
    for i in np.flatnonzero(~np.asarray(smooth)):
        lim = float(step[i])
        ys = target[:, i].tolist()
        yk = None if prev is None else float(prev[i])
        for k, tk in enumerate(ys):
            yk = tk if yk is None else yk + min(max(tk - yk, -lim), lim)
            ys[k] = yk
        y[:, i] = ys
    return y, y[-1].copy()


#: Fewest samples a plan is made from (the zero-phase filters pad the record).
MIN_PLAN_SAMPLES = 16


def check_log_length(log) -> None:
    """Refuse a log too short to plan from, naming its source."""
    src = getattr(log, "source", "")
    check_record_length(np.shape(log.omega)[0], MIN_PLAN_SAMPLES, src, "to plan")


def plan_from_rates(
    mech: Mechanism,
    t,
    omega_xy,
    options: PlanOptions | None = None,
    *,
    source: str = "",
    method: str = "compiled",
) -> Plan:
    """Plan the platform's motion from a demanded angular velocity (see :func:`plan`).

    Parameters
    ----------
    mech : Mechanism
    t : array-like, shape (n,) [s]
        Uniform time base.
    omega_xy : array-like, shape (n, 2) [rad/s]
        Demanded (omega_x, omega_y) of the platform, base axes.
    options : PlanOptions, optional
    source : str
        Where the rates come from (written into the summary).
    method : {"compiled", "reference"}, default "compiled"
        The compiled kernel or the NumPy reference (:mod:`loadersim.planning.method`).

    Returns
    -------
    Plan
    """
    opts = options or PlanOptions()
    check_on_limit(opts)
    check_method(method)
    t, w_raw = checked_rates(t, omega_xy)
    fs = (t.size - 1) / (t[-1] - t[0])
    w_f = lowpass(w_raw, fs, opts.f_gr, order=opts.order, zero_phase=opts.zero_phase)

    def attempt(k: float, clip: bool = False):
        w = k * w_f
        q, qd, qdd = _angles(t, w, fs, opts)
        return _assemble(mech, t, w_raw, w, q, qd, qdd, opts, k, clip, method)

    if opts.on_limit == "report":
        p = attempt(1.0)
    elif opts.on_limit == "clip":
        p = attempt(1.0, clip=True)
    else:
        p = _scaled(attempt)
    return _with_source(p, source)


def check_on_limit(opts: PlanOptions) -> None:
    """Refuse an unknown ``on_limit``."""
    if opts.on_limit not in ON_LIMIT:
        raise InputError(f"on_limit {opts.on_limit!r}: choose one of {', '.join(ON_LIMIT)}")


def checked_rates(t, omega_xy):
    """(t, omega_xy) as float arrays after checking shapes, finiteness and the time base."""
    t = check_array(t, "t")
    w_raw = check_array(omega_xy, "omega_xy", 2)
    if t.ndim != 1 or t.size < MIN_PLAN_SAMPLES or w_raw.shape != (t.size, 2):
        raise InputError(
            f"t must have shape (n,) with n >= {MIN_PLAN_SAMPLES} and omega_xy shape (n, 2), "
            f"got {t.shape} and {w_raw.shape}"
        )
    dt = np.diff(t)
    check_time_base(dt.min(), dt.max(), dt.mean())
    return t, w_raw


def check_time_base(dt_min: float, dt_max: float, dt_mean: float) -> None:
    """Refuse steps [s] that do not increase or vary by more than 1e-6 of their mean."""
    if not (dt_min > 0 and dt_max - dt_min <= 1e-6 * dt_mean):
        raise InputError("t must be a uniform, increasing time base (resample the log first)")


def plan_options(f_gr: float | None = 7.0, **options) -> PlanOptions:
    """The :class:`PlanOptions` of :func:`plan`'s keywords, checked."""
    try:
        opts = PlanOptions(f_gr=f_gr, **options)
    except TypeError as exc:
        raise InputError(f"unknown planning option: {exc}") from None
    check_on_limit(opts)
    return opts


def _with_source(p: Plan, source: str) -> Plan:
    object.__setattr__(p, "source", source)
    return p


def _scaled(attempt, iterations: int = 16) -> Plan:
    """The plan at the largest scale factor k <= 1 with no violation (bisection, to 2^-16)."""
    last = {}

    def fits(k) -> bool:
        try:
            p = attempt(k)
        except WorkspaceError:
            return False
        if p.violations:
            return False
        last["plan"] = p  # the plan of the latest k that fits: the one returned
        return True

    largest_scale(fits, iterations)
    return last["plan"]


def largest_scale(fits, iterations: int = 16) -> float:
    """The largest k <= 1 with ``fits(k)`` True: 1, or found by bisection to 2^-iterations.

    Raises
    ------
    WorkspaceError
        If no k down to 2^-iterations fits.
    """
    if fits(1.0):
        return 1.0
    lo, hi, best = 0.0, 1.0, None
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if fits(mid):
            lo = best = mid
        else:
            hi = mid
    if best is None:
        raise WorkspaceError(
            "no scale factor down to 2^-16 keeps the motion within the limits: the forces "
            "that hold the cab at rest may already exceed them"
        )
    return best


def plan(
    mech: Mechanism, log, f_gr: float | None = 7.0, *, method: str = "compiled", **options
) -> Plan:
    """Plan the platform's motion for a cab-motion log (the paper's section 5).

    Parameters
    ----------
    mech : Mechanism
    log : CabLog
        Any object with ``t`` (n,) [s] and ``omega`` (n, 2 or 3) [rad/s]; the first
        two columns of ``omega`` are the demand (omega_x, omega_y).
    f_gr : float or None, default 7.0 [Hz]
        Cut-off of the low-pass filter; None: no filter.
    method : {"compiled", "reference"}, default "compiled"
        The compiled kernel or the NumPy reference (:mod:`loadersim.planning.method`).
    **options
        The other fields of :class:`PlanOptions`: ``order``, ``zero_phase``,
        ``washout``, ``washout_hz``, ``washout_damping``, ``on_limit``.

    Returns
    -------
    Plan

    Raises
    ------
    InputError
        On a bad option (f_gr not in (0, Nyquist), unknown on_limit or method, ...).
    WorkspaceError
        With ``on_limit="report"``, where the demand leaves the strokes.
    """
    opts = plan_options(f_gr, **options)
    check_method(method)
    check_log_length(log)
    omega = np.asarray(log.omega, dtype=float)
    source = str(getattr(log, "source", "") or "")
    return plan_from_rates(mech, log.t, omega[:, :2], opts, source=source, method=method)
