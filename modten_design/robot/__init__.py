"""The robot: joint, segment, tendon and obstacle specs, and the robot file (TOML)."""
from .obstacles import (  # noqa: F401
    Plane,
    Sphere,
    Box,
    Capsule,
    OBSTACLE_TYPES,
    obstacle_from_toml,
    obstacle_to_toml,
    rotation_from_euler_deg,
    euler_deg_from_rotation,
)
from .robotfile import (  # noqa: F401
    load_robot,
    save_robot,
    robot_toml,
    robot_from_dict,
    robot_to_dict,
)
from .spec import (  # noqa: F401
    JointSpec,
    SegmentSpec,
    Module,
    Tendon,
    MarkerSite,
    Robot,
    DEFAULT_BEND_LIMIT,
    torsion_ratio,
)

__all__ = [
    'Plane',
    'Sphere',
    'Box',
    'Capsule',
    'OBSTACLE_TYPES',
    'obstacle_from_toml',
    'obstacle_to_toml',
    'rotation_from_euler_deg',
    'euler_deg_from_rotation',
    'load_robot',
    'save_robot',
    'robot_toml',
    'robot_from_dict',
    'robot_to_dict',
    'JointSpec',
    'SegmentSpec',
    'Module',
    'Tendon',
    'MarkerSite',
    'Robot',
    'DEFAULT_BEND_LIMIT',
    'torsion_ratio',
]
