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
    "CabLog": "cablog",
    "read_log": "cablog",
    "write_log": "cablog",
    "ActuatorModel": "control",
    "Controller": "control",
    "SensorModel": "control",
    "Trajectory": "control",
    "gains_from_bandwidth": "control",
    "PlatformMotion": "differential",
    "accelerations_from_epsilon": "differential",
    "jacobian_omega": "differential",
    "jacobian_v": "differential",
    "platform_motion": "differential",
    "rates_from_omega": "differential",
    "ActuatorPartInertia": "dynamics",
    "ActuatorSpaceDynamics": "dynamics",
    "ForceSplit": "dynamics",
    "Friction": "dynamics",
    "LinkInertia": "dynamics",
    "RockerInertia": "dynamics",
    "actuator_power": "dynamics",
    "actuator_space_dynamics": "dynamics",
    "force_split": "dynamics",
    "forward_dynamics": "dynamics",
    "inverse_dynamics": "dynamics",
    "mass_matrix": "dynamics",
    "POINT_NAMES": "geometry",
    "ActuatorLimits": "geometry",
    "Mechanism": "geometry",
    "Pose": "kinematics",
    "forward": "kinematics",
    "inverse": "kinematics",
    "pose_from_angles": "kinematics",
    "Plan": "planning",
    "PlanOptions": "planning",
    "plan": "planning",
    "JointReactions": "reactions",
    "joint_reactions": "reactions",
    "generate": "ride",
    "SimulationResult": "servo",
    "compare_feedforward": "servo",
    "simulate": "servo",
    "SweepResult": "sweep",
    "coverage": "workspace",
    "workspace_map": "workspace",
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
