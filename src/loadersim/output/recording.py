"""Live recordings, the reading and drawing side: :func:`read_recording`, :class:`Recording`.

``loadersim live --record FILE`` writes one CSV file (the writer is
:class:`loadersim.live.recording.Recorder`)::

    # loadersim live recording, format 1
    # meta: {...}                      one JSON line: rate, source, options
    # summary: {...}    <spaces>       one JSON line in a block of SUMMARY_BYTES
    t,omega_x,...,late_us              the header: RECORDING_COLUMNS
    ...                                one row per loop cycle

The summary is written at the end, in place, into the block reserved for it. Every
row is one cycle of the loop at t = k / fs: the input the planner used (held), the
supervisor's state and flags, the commanded setpoint, the planner's target, the
virtual platform's measured lengths and the cycle's timing (``docs/live.md``).
The input columns make the file a cab log (``inspect``, ``plan``), the setpoint
columns a plan (``simulate``); the comment lines are skipped by every reader.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError
from .figures import figure_axes, plot_kind, pyplot

__all__ = [
    "FORMAT_LINE",
    "RECORDING_COLUMNS",
    "SUMMARY_BYTES",
    "Recording",
    "is_recording",
    "read_recording",
    "recording_note",
]

#: The first line of every recording.
FORMAT_LINE = "# loadersim live recording, format 1"
#: The columns, in their order (SI units; the last three in microseconds).
RECORDING_COLUMNS = (
    "t",
    "omega_x", "omega_y", "omega_z", "a_x", "a_y", "a_z",
    "state", "input_seq", "flags",
    "s1", "s4", "sd1", "sd4", "sdd1", "sdd4", "F1", "F4",
    "s1_plan", "s4_plan", "s1_meas", "s4_meas",
    "rejected", "compute_us", "latency_us", "late_us",
)  # fmt: skip
#: Bytes of the summary's comment block (its line, padded with spaces, and "\n").
SUMMARY_BYTES = 16384
META_PREFIX, SUMMARY_PREFIX = "# meta: ", "# summary: "


def is_recording(path) -> bool:
    """Whether ``path`` is a file that starts with :data:`FORMAT_LINE`."""
    try:
        with open(path, "rb") as f:
            return f.readline(200).rstrip(b"\r\n") == FORMAT_LINE.encode()
    except OSError:
        return False


def recording_note(path, header) -> str | None:
    """The note a cab-log reader gives for a live recording (None for any other file):
    which of its columns it reads."""
    if tuple(header[: len(RECORDING_COLUMNS)]) != RECORDING_COLUMNS or not is_recording(path):
        return None
    return (
        "a loadersim live recording: t, omega_x ... a_z (the input the planner used each "
        f"cycle, held) are read as the log, its other {len(header) - 7} columns "
        "are not"
    )


def _comment_json(line: str, prefix: str, path: Path) -> dict | None:
    if not line.startswith(prefix):
        return None
    try:
        return json.loads(line[len(prefix) :])
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: the {prefix[2:-2]} line is not valid JSON ({exc})") from None


class Recording:
    """A live recording, read: its columns as arrays, its meta and summary.

    Attributes
    ----------
    path : Path
    columns : dict of str to ndarray, shape (n,)
        Every column of :data:`RECORDING_COLUMNS` (float64; NaN where the file has
        none: no planner target, no virtual platform, no new input).
    meta, summary : dict
        The meta line and the summary (``{"complete": False}`` for a recording that
        was not closed: a ``.partial.csv``).
    fs : float [Hz]
        The loop's rate (from ``meta["fs_hz"]``).

    Each column is also an attribute (``rec.t``, ``rec.s1_meas``, ...).
    """

    PLOT_KINDS = ("lengths", "state", "timing")

    def __init__(self, path, columns: dict, meta: dict, summary: dict):
        self.path = Path(path)
        self.columns = columns
        self.meta = meta
        self.summary = summary
        self.fs = float(meta.get("fs_hz", np.nan))

    def __getattr__(self, name):
        cols = self.__dict__.get("columns", {})
        if name in cols:
            return cols[name]
        raise AttributeError(name)

    def __len__(self) -> int:
        return self.columns["t"].size

    def plot(self, kind=None, *, ax=None, **options):
        """One Figure of ``kind`` (the plot convention of :mod:`loadersim.output.figures`).

        ``"lengths"``: commanded, planned and measured lengths of both actuators over
        time (two axes); ``"state"``: the supervisor's state over time; ``"timing"``:
        histograms of the cycle's compute time and input-to-setpoint latency [us].
        """
        kind, ax = plot_kind("Recording", self.PLOT_KINDS, ("state", "timing"), kind, ax)
        if options:
            raise InputError(f"Recording.plot takes no options, got {', '.join(options)}")
        return {"lengths": _plot_lengths, "state": _plot_state, "timing": _plot_timing}[kind](
            self, ax
        )


def _plot_lengths(rec: Recording, ax):
    fig, axes = pyplot().subplots(3, 1, figsize=(11, 8), sharex=True, layout="constrained")
    k = max(1, len(rec) // 20000)
    t = rec.t[::k]
    for a, i in zip(axes[:2], ("1", "4"), strict=True):
        a.plot(t, 1e3 * rec.columns[f"s{i}"][::k], lw=1.0, label="commanded")
        a.plot(t, 1e3 * rec.columns[f"s{i}_plan"][::k], lw=0.8, ls="--", label="planned")
        a.plot(t, 1e3 * rec.columns[f"s{i}_meas"][::k], lw=0.8, label="measured (virtual)")
        a.set_ylabel(f"s{i} [mm]")
        axes[2].plot(t, 1e3 * (rec.columns[f"s{i}_meas"] - rec.columns[f"s{i}"])[::k], lw=0.8,
                     label=f"actuator {i}")  # fmt: skip
    axes[2].set_ylabel("measured - commanded [mm]")
    for a in axes:
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    axes[0].set_title("Actuator lengths: commanded, planned, measured")
    axes[-1].set_xlabel("t [s]")
    return fig


def state_names(meta: dict) -> list[str]:
    """The supervisor's state names by code (``meta["states"]``, else the codes)."""
    names = meta.get("states")
    return [str(n) for n in names] if isinstance(names, list) else [str(i) for i in range(5)]


def _plot_state(rec: Recording, ax):
    fig, ax = figure_axes(ax, figsize=(11, 2.5), layout="constrained")
    ax.step(rec.t, rec.state, where="post", lw=1.0)
    names = state_names(rec.meta)
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("t [s]")
    ax.set_title("Supervisor state")
    ax.grid(alpha=0.3)
    return fig


def _plot_timing(rec: Recording, ax):
    fig, ax = figure_axes(ax, figsize=(8, 3.5), layout="constrained")
    for name, label in (("compute_us", "cycle compute"), ("latency_us", "input to setpoint")):
        v = rec.columns[name]
        v = v[np.isfinite(v)]
        if v.size:
            ax.hist(v, bins=100, histtype="step", label=f"{label} ({v.size} cycles)")
    ax.set_yscale("log")
    ax.set_xlabel("time [us]")
    ax.set_ylabel("cycles")
    ax.set_title("Cycle timing")
    ax.legend(fontsize=8)
    return fig


def read_recording(path) -> Recording:
    """Read a live recording (every column bit for bit, the meta and the summary).

    Raises
    ------
    InputError
        Not a recording (no :data:`FORMAT_LINE`), a bad comment line, or a header
        that is not :data:`RECORDING_COLUMNS` (the message names the path).
    """
    from .._core._csv import read_columns

    path = Path(path)
    if not is_recording(path):
        raise InputError(f"{path}: not a loadersim live recording (no {FORMAT_LINE!r} line)")
    meta, summary = {}, {"complete": False}
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            if not line.startswith("#"):
                header = [h.strip() for h in line.split(",")]
                break
            meta = _comment_json(line.rstrip(), META_PREFIX, path) or meta
            summary = _comment_json(line.rstrip(), SUMMARY_PREFIX, path) or summary
        else:
            header = []
    if tuple(header[: len(RECORDING_COLUMNS)]) != RECORDING_COLUMNS:
        raise InputError(
            f"{path}: the header is not that of a live recording, format 1 "
            f"({','.join(RECORDING_COLUMNS)})"
        )
    try:
        columns = read_columns(path)
    except Exception as exc:  # the CSV parsers' messages vary
        raise InputError(f"{path}: the rows cannot be read as numbers ({exc})") from None
    return Recording(path, columns, meta, summary)
