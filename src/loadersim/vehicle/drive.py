"""A scripted drive, faster than real time: the loader on a site, and the cab-motion log.

:func:`drive` runs :class:`~loadersim.vehicle.loader_model.LoaderModel` over a drive
script's controls (:mod:`loadersim.vehicle.drive_script`) and returns a
:class:`DriveResult`: its :attr:`~DriveResult.log` is a cab-motion log that ``plan``,
``sweep`` and ``report`` take, and :meth:`~DriveResult.write` writes it with the
machine's speed, heading, position and the controls as extra columns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import InputError
from ..motion.logs import CabLog, LogWriter
from ..output.figures import new_figure, plot_kind
from . import _loader_kernel as K
from .loader_model import LoaderModel
from .loader_params import LoaderParameters

__all__ = ["DRIVE_COLUMNS", "DriveResult", "drive"]

#: The extra columns of a driven log, after the seven of every log.
DRIVE_COLUMNS = (
    "speed_m_s", "heading_rad", "x_m", "y_m", "articulation_rad",
    "accelerator", "brake", "steering", "direction",
)  # fmt: skip
#: Steps per compiled call (the progress bar's unit).
CHUNK = 1 << 16


@dataclass(frozen=True, eq=False)
class DriveResult:
    """A drive: the model's outputs at each sample and the controls that made them.

    Attributes
    ----------
    t : ndarray, shape (n,) [s]
    outputs : ndarray, shape (n, 13)
        :data:`~loadersim.vehicle.loader_model.OUTPUT_NAMES`, each at its sample's start.
    controls : ndarray, shape (n, 5)
        :data:`~loadersim.vehicle.loader_model.CONTROL_NAMES`.
    source : str
        What was driven where (the log's source line).
    site : Site
    """

    PLOT_KINDS: ClassVar[tuple[str, ...]] = ("drive",)

    t: np.ndarray
    outputs: np.ndarray
    controls: np.ndarray
    source: str
    site: object

    @property
    def log(self) -> CabLog:
        """The cab-motion log: angular velocity and specific force at the sensor point."""
        o = self.outputs
        return CabLog(t=self.t, omega=o[:, 0:3].copy(), acc=o[:, 3:6].copy(), source=self.source)

    @property
    def speed(self) -> np.ndarray:
        """The rear axle's speed [m/s] (negative in reverse)."""
        return self.outputs[:, K.O_SPEED]

    @property
    def heading(self) -> np.ndarray:
        """The rear frame's heading [rad], unwrapped (0: along +x, positive to the left)."""
        return self.outputs[:, K.O_HEADING]

    def extra(self) -> np.ndarray:
        """The extra columns (n, 9) of :data:`DRIVE_COLUMNS`."""
        o, c = self.outputs, self.controls
        return np.column_stack([o[:, K.O_SPEED : K.O_GAMMA + 1], c[:, :4]])

    def summary(self) -> dict:
        """Distance, top speed, largest accelerations and rates of the drive (SI)."""
        o = self.outputs
        return {
            "duration_s": float(self.t[-1] - self.t[0]) if len(self.t) else 0.0,
            "distance_m": float(o[-1, K.O_ODOMETER]) if len(o) else 0.0,
            "top_speed_m_s": float(np.max(np.abs(self.speed))),
            "heading_change_deg": float(np.rad2deg(self.heading[-1] - self.heading[0])),
            "max_abs_omega_rad_s": np.max(np.abs(o[:, 0:3]), axis=0).tolist(),
            "max_abs_a_xy_m_s2": np.max(np.abs(o[:, 3:5]), axis=0).tolist(),
            "samples_wheel_off_ground": int(np.sum(o[:, K.O_CONTACTS] != 7)),
        }

    def write(self, path, *, overwrite: bool = False):
        """Write the log with :data:`DRIVE_COLUMNS` after its seven columns, atomically."""
        o = self.outputs
        with LogWriter(path, source=self.source, overwrite=overwrite, extra=DRIVE_COLUMNS) as w:
            w.write(self.t, o[:, 0:3], o[:, 3:6], self.extra())
        return w.path

    def plot(self, kind: str | None = None, *, ax=None, **options):
        """The drive: its path on the site's map, speed and heading, rates, accelerations
        (a figure of four axes; no options)."""
        plot_kind("DriveResult", self.PLOT_KINDS, (), kind, ax)
        if options:
            raise InputError(f"DriveResult.plot takes no options; got {', '.join(options)}")
        o, t = self.outputs, self.t
        fig = new_figure(figsize=(11, 7.5), layout="constrained")
        grid = fig.add_gridspec(3, 2, width_ratios=(1.1, 1))
        ax_map = fig.add_subplot(grid[:, 0])
        if hasattr(self.site, "plot"):
            self.site.plot(ax=ax_map)
        ax_map.plot(o[:, K.O_X], o[:, K.O_Y], color="k", lw=1.5, label="rear axle")
        ax_map.plot(o[:1, K.O_X], o[:1, K.O_Y], "o", color="k", label="start")
        ax_map.set(xlabel="x [m]", ylabel="y [m]", title=self.source)
        ax_map.set_aspect("equal", adjustable="box")
        ax_map.legend(loc="best", fontsize="small")
        a1 = fig.add_subplot(grid[0, 1])
        a1.plot(t, o[:, K.O_SPEED] * 3.6, label="speed [km/h]")
        a1.plot(t, np.rad2deg(o[:, K.O_HEADING]) / 10, label="heading [10 deg]")
        a1.plot(t, np.rad2deg(o[:, K.O_GAMMA]), label="articulation [deg]")
        a2 = fig.add_subplot(grid[1, 1], sharex=a1)
        for i, name in enumerate(("omega_x", "omega_y", "omega_z")):
            a2.plot(t, o[:, i], lw=0.8, label=f"{name} [rad/s]")
        a3 = fig.add_subplot(grid[2, 1], sharex=a1)
        for i, name in enumerate(("a_x", "a_y", "a_z")):
            a3.plot(t, o[:, 3 + i], lw=0.8, label=f"{name} [m/s²]")
        a3.set_xlabel("t [s]")
        for a in (a1, a2, a3):
            a.grid(True, alpha=0.3)
            a.legend(loc="upper right", fontsize="x-small", ncols=3)
        return fig


def drive(
    script,
    site=None,
    params: LoaderParameters | None = None,
    *,
    fs: float = 200.0,
    progress=None,
) -> DriveResult:
    """Drive the loader by a script, faster than real time.

    Parameters
    ----------
    script : DriveScript or Controls
        The controls (:mod:`loadersim.vehicle.drive_script`); a script is resampled at
        ``fs`` (pedals and steering linear between its rows, direction held).
    site : Site, optional
        The terrain (default :func:`~loadersim.site.site.default_site`); the machine
        starts at rest at the site's start (moving at the first prescribed speed, if the
        script prescribes one).
    params : LoaderParameters, optional
        The machine (default: the site's ``[machine]`` table, else the defaults).
    fs : float [Hz]
        Sample rate of the model and the log: 200 Hz, the default ride's.
    progress : callable, optional
        Called with the number of samples done after each chunk.

    Raises
    ------
    RideRangeError
        The machine pitched or rolled beyond the ride model's range (saying when).
    """
    from .loader_params import site_parameters

    if site is None:
        from ..site.site import default_site

        site = default_site()
    if params is None:
        params = site_parameters(site)
    controls = script.resample(fs) if hasattr(script, "resample") else script
    values = np.ascontiguousarray(controls.values, dtype=float)
    model = LoaderModel(params, site, fs)
    first = values[0, 4] * values[0, 3] if len(values) and not np.isnan(values[0, 4]) else 0.0
    model.reset(speed=first)
    parts = []
    for i in range(0, len(values), CHUNK):
        parts.append(model.run(values[i : i + CHUNK]))
        if progress is not None:
            progress(len(parts[-1]))
    outputs = np.concatenate(parts) if parts else np.zeros((0, K.N_OUT))
    where = getattr(script, "source", "") or "a drive script"
    source = f"loadersim drive {where} on {site.source or site.name}, {fs:g} Hz"
    return DriveResult(t=np.asarray(controls.t, float), outputs=outputs, controls=values,
                       source=source, site=site)  # fmt: skip
