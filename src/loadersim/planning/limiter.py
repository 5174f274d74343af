"""The rate and position limiter of ``on_limit="clip"``: each actuator slews at most at
its speed limit and stops at its stroke ends."""

from __future__ import annotations

import numpy as np

from ..mechanism.kinematics import pose_from_angles

__all__ = ["limit_actuators", "limiter_target", "slew_limit"]


def too_fast(mech, sd, inside) -> bool:
    """Whether the limiter of on_limit "clip" has work: a sample outside the workspace
    (``inside`` False) or faster than the design's speed limit."""
    return bool((np.abs(sd) > mech.speed_max).any()) if inside.all() else True


def limiter_input(mech, q, s, inside):
    """The lengths the limiter follows: the kernel's inside the workspace, elsewhere those
    of :func:`pose_from_angles` (NaN where the pose cannot be assembled)."""
    return np.where(inside[:, None], s, pose_from_angles(mech, q, strict=False).s)


def limit_actuators(mech, s, fs):
    """Rate and position limiter on each actuator: slew at most at the speed limit, stop
    at the stroke ends. Returns s, s_dot, s_ddot and where the limiter acted; s_dot and
    s_ddot are second-order differences of the limited s (``np.gradient``, central inside,
    one-sided at the ends), for every sample, also where the limiter did not act."""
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
