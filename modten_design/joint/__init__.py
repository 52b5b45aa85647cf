"""The hourglass joint: one geometry shared by the FE and the CAD code, and its printed material."""
from .hourglass import (  # noqa: F401
    HourglassJoint,
    PROFILES,
    reference_joint,
)
from .material import (  # noqa: F401
    Material,
    TPU_95A,
    NINJAFLEX_85A,
    ULTIMAKER_TPU_95A,
    MATERIALS,
)

__all__ = [
    'HourglassJoint',
    'PROFILES',
    'reference_joint',
    'Material',
    'TPU_95A',
    'NINJAFLEX_85A',
    'ULTIMAKER_TPU_95A',
    'MATERIALS',
]
