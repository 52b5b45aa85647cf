"""The ModTen pose conventions, measured-angle files and shape comparison."""
from .angles import (  # noqa: F401
    direction,
    angles_from_direction,
    tilt_rotation,
    minimal_rotation,
    gravity_to_angles,
)
from .compare import (  # noqa: F401
    PAPER_RMSE_FREE,
    PAPER_RMSE_OBSTRUCTED,
    shape_rmse,
    ShapeComparison,
    compare_shape,
)
from .example import (  # noqa: F401
    PAPER_DIRECTION_RMSE,
    synthesize_measurement,
    EXAMPLE_LOADS,
    EXAMPLE_COMMAND,
    example_robot,
    write_example_curl,
)
from .frames import (  # noqa: F401
    StackFrames,
    joint_coordinates,
    robot_frames,
)
from .measured import (  # noqa: F401
    MeasuredAngles,
    read_measured_angles,
    write_measured_angles,
    perturb_angles,
)
from .ros import (  # noqa: F401
    ROS_COIL_RADIUS,
    ROS_PLATFORM_Z_OFFSET,
    ROS_WORLD_FROM_COIL0,
    TfFrame,
    ros_tf_chain,
    ros_world_from_base,
)

__all__ = [
    'direction',
    'angles_from_direction',
    'tilt_rotation',
    'minimal_rotation',
    'gravity_to_angles',
    'PAPER_RMSE_FREE',
    'PAPER_RMSE_OBSTRUCTED',
    'shape_rmse',
    'ShapeComparison',
    'compare_shape',
    'PAPER_DIRECTION_RMSE',
    'synthesize_measurement',
    'EXAMPLE_LOADS',
    'EXAMPLE_COMMAND',
    'example_robot',
    'write_example_curl',
    'StackFrames',
    'joint_coordinates',
    'robot_frames',
    'MeasuredAngles',
    'read_measured_angles',
    'write_measured_angles',
    'perturb_angles',
    'ROS_COIL_RADIUS',
    'ROS_PLATFORM_Z_OFFSET',
    'ROS_WORLD_FROM_COIL0',
    'TfFrame',
    'ros_tf_chain',
    'ros_world_from_base',
]
