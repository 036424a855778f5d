"""Robot descriptions: robot files -> Pinocchio models (kinematics) and, via fabricctl.sim, MuJoCo models."""

from fabricctl.robots.description import (
    CollisionPoint,
    CollisionPointConfig,
    JointLimitsConfig,
    Robot,
    RobotFile,
    TcpConfig,
    load_robot,
    package_dirs,
    resolve_uri,
)
from fabricctl.robots.kinematics import Kinematics, UnknownFrameError

__all__ = [
    "CollisionPoint",
    "CollisionPointConfig",
    "JointLimitsConfig",
    "Kinematics",
    "Robot",
    "RobotFile",
    "TcpConfig",
    "UnknownFrameError",
    "load_robot",
    "package_dirs",
    "resolve_uri",
]
