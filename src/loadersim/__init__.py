"""loadersim: motion of a 2-DOF wheel-loader cab simulator platform.

The pipeline, one module a step: ``geometry`` (the design, :class:`Mechanism`) ->
``kinematics`` (closed-form position problems, Eq. 3.1) -> ``differential``
(velocities and accelerations, Eqs. 3.2-3.5) -> ``workspace`` (reach and
singularities) -> ``dynamics`` (Eqs. 3.6-3.7; ``reactions``, the bearing loads;
``statics``, the holding forces over the workspace) -> ``cablog``, ``ride`` (cab-motion
input: logs and a synthetic ride; ``spectra``, ``comfort``) -> ``planning`` (motion
planning; ``metrics``, ``sweep``) -> ``control``, ``servo`` (closed-loop simulation)
-> ``report``. ``paper`` holds the paper's own
expressions as printed, ``crosscheck`` an independent MuJoCo model (test only).

The names of ``__all__`` are imported on first use (:func:`__getattr__`), so that
``import loadersim`` itself is cheap: the command line installs its signal handling
before the numerical stack (NumPy, SciPy) is loaded, and a Ctrl-C at start-up is
then one line, not a traceback from inside an import.
"""

from __future__ import annotations

import importlib

from .errors import DesignError, InputError, LoadersimError, LogError, WorkspaceError

__version__ = "0.1.0.dev0"

#: The module each public name lives in (imported when the name is first used).
_HOME = {
    "CabLog": "motion.logs",
    "read_log": "motion.logread",
    "write_log": "motion.logs",
    "ActuatorModel": "control.models",
    "Controller": "control.controller",
    "SensorModel": "control.models",
    "Trajectory": "control.trajectory",
    "gains_from_bandwidth": "control.controller",
    "PlatformMotion": "mechanism.differential",
    "accelerations_from_epsilon": "mechanism.differential",
    "jacobian_omega": "mechanism.differential",
    "jacobian_v": "mechanism.differential",
    "platform_motion": "mechanism.differential",
    "rates_from_omega": "mechanism.differential",
    "ActuatorPartInertia": "mechanism.parameters",
    "ActuatorSpaceDynamics": "mechanism.dynamics",
    "ForceSplit": "mechanism.dynamics",
    "Friction": "mechanism.parameters",
    "LinkInertia": "mechanism.parameters",
    "RockerInertia": "mechanism.parameters",
    "actuator_power": "mechanism.dynamics",
    "actuator_space_dynamics": "mechanism.dynamics",
    "force_split": "mechanism.dynamics",
    "forward_dynamics": "mechanism.dynamics",
    "inverse_dynamics": "mechanism.dynamics",
    "mass_matrix": "mechanism.dynamics",
    "POINT_NAMES": "mechanism.geometry",
    "ActuatorLimits": "mechanism.geometry",
    "Mechanism": "mechanism.geometry",
    "Pose": "mechanism.kinematics",
    "forward": "mechanism.kinematics",
    "inverse": "mechanism.kinematics",
    "pose_from_angles": "mechanism.kinematics",
    "Plan": "planning.result",
    "PlanOptions": "planning.options",
    "plan": "planning.planner",
    "JointReactions": "mechanism.reactions",
    "joint_reactions": "mechanism.reactions",
    "generate": "motion.ride_generator",
    "SimulationResult": "control.simulation",
    "compare_feedforward": "control.servo",
    "simulate": "control.servo",
    "SweepResult": "planning.sweep",
    "coverage": "mechanism.workspace",
    "Assembly": "mechanism.assembly",
    "AssemblyPose": "mechanism.loop_closure",
    "assembly_forward": "mechanism.loop_closure",
    "AssemblyLoads": "mechanism.assembly_dynamics",
    "AssemblyRates": "mechanism.assembly_dynamics",
    "assembly_loads": "mechanism.assembly_dynamics",
    "assembly_rates": "mechanism.assembly_dynamics",
    "workspace_map": "mechanism.workspace",
}


def __getattr__(name: str):
    """Import the module a public name lives in, on its first use (PEP 562)."""
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{home}", __name__), name)
    globals()[name] = value  # later uses are plain attribute look-ups
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "POINT_NAMES",
    "ActuatorLimits",
    "ActuatorModel",
    "ActuatorPartInertia",
    "ActuatorSpaceDynamics",
    "Assembly",
    "AssemblyLoads",
    "AssemblyPose",
    "AssemblyRates",
    "CabLog",
    "Controller",
    "DesignError",
    "ForceSplit",
    "Friction",
    "InputError",
    "JointReactions",
    "LinkInertia",
    "LoadersimError",
    "LogError",
    "Mechanism",
    "Plan",
    "PlanOptions",
    "PlatformMotion",
    "Pose",
    "RockerInertia",
    "SensorModel",
    "SimulationResult",
    "SweepResult",
    "Trajectory",
    "WorkspaceError",
    "accelerations_from_epsilon",
    "actuator_power",
    "actuator_space_dynamics",
    "assembly_forward",
    "assembly_loads",
    "assembly_rates",
    "compare_feedforward",
    "coverage",
    "force_split",
    "forward",
    "forward_dynamics",
    "gains_from_bandwidth",
    "generate",
    "inverse",
    "inverse_dynamics",
    "jacobian_omega",
    "jacobian_v",
    "joint_reactions",
    "mass_matrix",
    "plan",
    "platform_motion",
    "pose_from_angles",
    "rates_from_omega",
    "read_log",
    "simulate",
    "workspace_map",
    "write_log",
]
