"""The MuJoCo cross-check of an as-built :class:`~loadersim.mechanism.assembly.Assembly`.

:class:`MujocoAssembly` is :class:`~loadersim.testing.crosscheck.MujocoPlatform` on
the model of the assembly's joint centres and hinge axes
(:func:`~loadersim.testing.mjcf.mjcf_from_assembly`), put in the configuration that
:func:`~loadersim.mechanism.loop_closure.assembly_forward` solves: its hinge angles
are the solved rocker angles, the ball's quaternion the platform's orientation
relative to rocker 2. MuJoCo's constraint residual ``efc_pos`` then checks the
solution, and the forces come from MuJoCo's inverse dynamics projected on its own
constraint null space, with its own velocity and acceleration kinematics
(``docs/assembly.md``).
"""

from __future__ import annotations

from .._core._checks import check_array
from ..errors import InputError
from ..mechanism.loop_closure import assembly_forward
from .crosscheck import MujocoPlatform
from .mjcf import LINK_MASS_KG, mjcf_from_assembly

__all__ = ["MujocoAssembly"]


class MujocoAssembly(MujocoPlatform):
    """MuJoCo model of an as-built assembly and its inverse dynamics.

    Parameters
    ----------
    asm : Assembly
    link_mass : float, default :data:`~loadersim.testing.mjcf.LINK_MASS_KG` [kg]
        Mass of the (massless in loadersim's model) rockers, cylinders and pistons.
    tol : float, default 1e-14 [m]
        Loop-closure tolerance of the solved poses (a few ulps of the points).
    """

    def __init__(self, asm, *, link_mass: float = LINK_MASS_KG, tol: float = 1e-14):
        self.asm = asm
        self.tol = tol
        super().__init__(asm.nominal, link_mass=link_mass)

    def model_xml(self, link_mass, links) -> str:
        """The assembly's MJCF (:func:`mjcf_from_assembly`); ``links`` is None here."""
        return mjcf_from_assembly(self.asm, link_mass=link_mass)

    def qpos_from_s(self, s):
        """Joint positions at actuator lengths s (2,) [m] from the as-built loop closure.

        Raises
        ------
        WorkspaceError
            If the loop does not close at s.
        """
        s = check_array(s, "s", 2)
        if s.shape != (2,):
            raise InputError(f"s must have shape (2,) for one state, got {s.shape}")
        pose = assembly_forward(self.asm, s, tol=self.tol)
        pose.raise_unassembled()
        return self.qpos_from_pose(pose.points, pose.R, tuple(pose.rocker), s)
