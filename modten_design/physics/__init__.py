"""The one physics model (casadi): kinematics, tendon paths, energy, contact geometry.

Each formula lives in one module, written for casadi and numpy where both are needed:
rotations (log/exp maps, twist), geometry (segment and box distances), tendons (spans, hole
paths, capstan friction), contact (candidates and normals), parameters (the vector ``p``);
``model`` assembles the energy, residual and Jacobians.
"""
# every module below needs casadi; imported first, so that require() can check it
import casadi as _casadi  # noqa: F401

from ..versions import require as _require

# the first use of the model: an unsupported casadi or numpy is one line here, not an error
# deep inside a formula (both are imported by now, so this reads their __version__)
_require("numpy")
_require("casadi")

from .model import (  # noqa: F401
    ModelSpec,
    Model,
    build_model,
)
from .contact import (  # noqa: F401
    BOX_SAMPLES,
)
from .rotations import (  # noqa: F401
    rotation_vector,
    exp_map,
    twist_angles,
    euler_rotation,
)
from .geometry import (  # noqa: F401
    segment_distance,
    segment_parameters,
    box_signed_distance,
)
from .tendons import (  # noqa: F401
    tendon_paths,
    taut_pull,
)
from .cache import (  # noqa: F401
    PerObjectCache,
)

__all__ = [
    'ModelSpec',
    'Model',
    'build_model',
    'BOX_SAMPLES',
    'rotation_vector',
    'exp_map',
    'twist_angles',
    'euler_rotation',
    'segment_distance',
    'segment_parameters',
    'box_signed_distance',
    'tendon_paths',
    'taut_pull',
    'PerObjectCache',
]
