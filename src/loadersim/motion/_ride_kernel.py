"""The ride generator's compiled switched recursion (Numba), see :mod:`loadersim.motion.ride`.

Kept apart so that ``import loadersim`` does not import Numba; the NumPy reference
is :meth:`loadersim.motion.ride_model.RideModel.simulate_reference` (``tests/motion/test_ride.py``).
"""

from __future__ import annotations

import numba
import numpy as np

_inline = numba.njit(cache=True, nogil=True, inline="always")


@_inline
def configuration(g, k, c, load, x, u, j):  # pragma: no cover
    """Bit mask of the contacts in touch at state ``x`` and input ``u[:, j]``."""
    nq = x.shape[0] // 2
    conf = 0
    for i in range(3):
        d = u[i, j]
        dd = u[3 + i, j]
        for m in range(nq):
            d -= g[m, i] * x[m]
            dd -= g[m, i] * x[nq + m]
        spring = load[i] + k[i] * d
        if spring > 0.0 and spring + c[i] * dd > 0.0:
            conf |= 1 << i
    return conf


@_inline
def affine(A, B, e, conf, x, u, j, out):  # pragma: no cover
    """out = A[conf] x + B[conf] u[:, j] + e[conf] (a step of the state or an output)."""
    nx, nu = x.shape[0], u.shape[0]
    for r in range(A.shape[1]):
        acc = e[conf, r]
        for m in range(nx):
            acc += A[conf, r, m] * x[m]
        for m in range(nu):
            acc += B[conf, r, m] * u[m, j]
        out[r] = acc


@numba.njit(cache=True, nogil=True)
def contact_loop(
    step, sub, n_sub, out, g, k, c, load, u, x, y, off, xs, limit, stop
):  # pragma: no cover
    """The switched recursion, compiled (see :meth:`RideModel.simulate_reference`).

    ``step`` and ``sub`` are the tuples ``(Ad, Bd, ed)`` of the eight contact
    configurations over one sample and over one of its ``n_sub`` sub-steps; ``out``
    is ``(Cy, Dy, cy)``. The configuration ``s`` at the start of a sample gives the
    output ``y = Cy[s] x + Dy[s] u + cy[s]`` and the step ``x <- Ad[s] x + Bd[s] u
    + ed[s]``; if the configuration at the end differs, the sample is taken again in
    sub-steps, each with its own configuration, which places the instant of
    lift-off or landing within a sub-step. ``off`` counts the samples with each
    contact lost at their start. Updates ``x`` in place; if ``xs`` has a column per
    sample, the state at each sample is stored in it. If the machine's pitch or roll
    (states 1, 2) exceeds ``limit`` [rad] in magnitude (or is not finite), the loop
    stops there and ``stop`` gets (sample, 1 or 2).
    """
    nx = step[0].shape[1]
    keep = xs.shape[1] == u.shape[1]
    xn = np.empty(nx)
    xt = np.empty(nx)
    for j in range(u.shape[1]):
        if keep:
            xs[:, j] = x
        for i in (1, 2):
            if not abs(x[i]) <= limit:
                stop[0] = j
                stop[1] = i
                return
        conf = switched_step(step, sub, n_sub, out, g, k, c, load, x, u, j, y[:, j], xn, xt)
        for i in range(3):
            if not (conf >> i) & 1:
                off[i] += 1


@_inline
def switched_step(step, sub, n_sub, out, g, k, c, load, x, u, j, y, xn, xt):  # pragma: no cover
    """One sample of the switched recursion: the output ``y`` (5,) at state ``x``, then ``x``
    advanced in place (``xn``, ``xt``: scratch of the state's size); returns the
    configuration at the sample's start (see :func:`contact_loop`)."""
    Ad, Bd, ed = step
    As, Bs, es = sub
    Cy, Dy, cy = out
    conf = configuration(g, k, c, load, x, u, j)
    affine(Cy, Dy, cy, conf, x, u, j, y)
    affine(Ad, Bd, ed, conf, x, u, j, xn)
    if configuration(g, k, c, load, xn, u, j) != conf:
        xt[:] = x
        for _ in range(n_sub):
            cs = configuration(g, k, c, load, xt, u, j)
            affine(As, Bs, es, cs, xt, u, j, xn)
            xt[:] = xn
    x[:] = xn
    return conf
