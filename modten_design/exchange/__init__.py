"""Exports to other tools: MuJoCo (MJCF) and ROS (URDF)."""
from .mjcf import (  # noqa: F401
    robot_to_mjcf,
    mujoco_equilibrium,
    mujoco_settle,
    mujoco_joint_angles,
    xml_name,
)
from .urdf import (  # noqa: F401
    robot_to_urdf,
)

__all__ = [
    'robot_to_mjcf',
    'mujoco_equilibrium',
    'mujoco_settle',
    'mujoco_joint_angles',
    'xml_name',
    'robot_to_urdf',
]
