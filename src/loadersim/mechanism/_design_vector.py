"""The design vector of the compiled kernels: its layout by name, its packer, the decorators.

Every compiled kernel (:mod:`loadersim.mechanism._kernels`,
:mod:`loadersim.mechanism._link_kernels`, :mod:`loadersim.control._fast_servo`) reads a
design as one float64 vector ``c``, through the indices ``C_*`` of the names in
:data:`DESIGN_LAYOUT`; :func:`constants` fills it by the same names. The link masses
(``Mechanism.links``) are part of it: zero for the paper's massless links, with the
flag ``links`` = 0.0, so that the kernels skip their terms.
"""

from __future__ import annotations

import numba
import numpy as np

from .generalized_force import DynamicsModel

__all__ = ["DESIGN_LAYOUT", "FK_LAYOUT", "constants", "fk_constants", "inline", "jit"]

jit = numba.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")
#: Inlined by Numba into their caller (constants such as q_ddot = 0 fold away).
inline = numba.njit(cache=True, fastmath=False, nogil=True, error_model="numpy", inline="always")

#: Layout of the design vector of :func:`constants`, the one place that fixes it: the
#: packer fills it by these names and every kernel reads it through the indices below.
DESIGN_LAYOUT = (
    "x0",  # x of the four-bar's plane [m]
    "a1x", "a1y", "a1z",  # A1 [m]
    "a2y", "a2z", "a3y", "a3z", "a4y", "a4z",  # A2, A3, A4 in the plane (y, z) [m]
    "d2", "d3", "b23",  # rocker and coupler lengths [m] (Eq. 3.2)
    "alpha_i", "beta_i", "sig_i",  # C4 - A2 = alpha_i r + beta_i perp(r); branch sign
    "bx", "by", "bz",  # B1 - O_p in platform axes [m]
    "kx", "ky", "kz",  # O_k - O_p in platform axes [m]
    "mass",  # m_p [kg]
    "i00", "i01", "i02", "i10", "i11", "i12", "i20", "i21", "i22",  # I_p [kg m^2]
    "s1_min", "s1_max", "s4_min", "s4_max",  # strokes [m]
    "links",  # 1.0 if the design has link masses (LinkInertia), else 0.0
    # Rockers 2, 3 (generalized_force.rocker_constants): centre - pivot = a r + b perp(r)
    # in the plane [-], J about x_r through the pivot [kg m^2], mass [kg].
    "r2_a", "r2_b", "r2_j", "r2_m",
    "r3_a", "r3_b", "r3_j", "r3_m",
    # Legs 1, 4: cylinder mass [kg] and its centre's distance from A1 (A4) [m], piston
    # mass [kg] and distance from B1 (C4) [m], I_c + I_p normal to the axis [kg m^2].
    "l1_mc", "l1_dc", "l1_mp", "l1_dp", "l1_i",
    "l4_mc", "l4_dc", "l4_mp", "l4_dp", "l4_i",
)  # fmt: skip
(
    C_X0,
    C_A1X, C_A1Y, C_A1Z,
    C_A2Y, C_A2Z, C_A3Y, C_A3Z, C_A4Y, C_A4Z,
    C_D2, C_D3, C_B23,
    C_ALPHA_I, C_BETA_I, C_SIG_I,
    C_BX, C_BY, C_BZ,
    C_KX, C_KY, C_KZ,
    C_MASS,
    C_I00, C_I01, C_I02, C_I10, C_I11, C_I12, C_I20, C_I21, C_I22,
    C_S1_MIN, C_S1_MAX, C_S4_MIN, C_S4_MAX,
    C_LINKS,
    C_R2_A, C_R2_B, C_R2_J, C_R2_M,
    C_R3_A, C_R3_B, C_R3_J, C_R3_M,
    C_L1_MC, C_L1_DC, C_L1_MP, C_L1_DP, C_L1_I,
    C_L4_MC, C_L4_DC, C_L4_MP, C_L4_DP, C_L4_I,
) = range(len(DESIGN_LAYOUT))  # fmt: skip
#: Layout of :func:`fk_constants`, the constants of the forward position problem.
FK_LAYOUT = ("c2", "sig_c", "alpha", "beta", "d3", "sig_3", "sig_1")
F_C2, F_SIG_C, F_ALPHA, F_BETA, F_D3, F_SIG_3, F_SIG_1 = range(len(FK_LAYOUT))


def _link_values(mech) -> dict[str, float]:
    """The link constants by the names of :data:`DESIGN_LAYOUT` (zeros: massless)."""
    mdl = DynamicsModel(mech, None)  # the design's links, as the NumPy dynamics take them
    lk = mdl.links
    vals = {"links": float(mech.links is not None)}
    for r, consts in (("r2", mdl.r2), ("r3", mdl.r3)):
        vals.update(
            zip((f"{r}_a", f"{r}_b", f"{r}_j", f"{r}_m"), consts or (0.0,) * 4, strict=True)
        )
    for i, cyl, pis in (("1", lk.cylinder1, lk.piston1), ("4", lk.cylinder4, lk.piston4)):
        for key, part in (("c", cyl), ("p", pis)):
            vals[f"l{i}_m{key}"] = part.mass if part else 0.0
            vals[f"l{i}_d{key}"] = part.distance if part else 0.0
        vals[f"l{i}_i"] = (cyl.inertia if cyl else 0.0) + (pis.inertia if pis else 0.0)
    return vals


def _design_values(mech) -> dict[str, float]:
    """The design's constants by the names of :data:`DESIGN_LAYOUT`."""
    k = mech._k
    vals = {"x0": k.x0, "d2": k.d2, "d3": k.d3, "b23": k.b23, "mass": mech.mass}
    vals.update(alpha_i=k.alpha_i, beta_i=k.beta_i, sig_i=k.sig_i)
    vals.update(zip(("a1x", "a1y", "a1z"), k.A1, strict=True))
    for n in ("A2", "A3", "A4"):
        vals.update(zip((n.lower() + "y", n.lower() + "z"), getattr(k, n), strict=True))
    vals.update(zip(("bx", "by", "bz"), k.b, strict=True))
    vals.update(zip(("kx", "ky", "kz"), k.kvec, strict=True))
    names = [f"i{i}{j}" for i in range(3) for j in range(3)]
    vals.update(zip(names, np.asarray(mech.inertia).ravel(), strict=True))
    vals.update(zip(("s1_min", "s1_max", "s4_min", "s4_max"), mech.stroke.ravel(), strict=True))
    vals.update(_link_values(mech))
    return vals


def constants(mech) -> np.ndarray:
    """The design's constants packed into one float64 vector, in :data:`DESIGN_LAYOUT` order."""
    vals = _design_values(mech)
    return np.array([vals[n] for n in DESIGN_LAYOUT], dtype=float)


def fk_constants(mech) -> np.ndarray:
    """Constants of the forward position problem, in :data:`FK_LAYOUT` order."""
    k = mech._k
    return np.array([getattr(k, n) for n in FK_LAYOUT], dtype=float)
