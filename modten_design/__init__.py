"""modten_design: stiffness design and shape programming for modular tendon-driven
continuum robots built from 3D-printed hourglass joints (the ModTen robot).

Everything inside is SI with radians; values in other units carry the unit in their name.
Heavy dependencies (casadi, scikit-fem, trimesh, manifold3d, matplotlib) are imported inside
the modules that use them, so ``import modten_design`` stays quick.
"""
from __future__ import annotations

__version__ = "0.1.0"

from .errors import (ConvergenceError, DataError, GeometryError, ModtenError,  # noqa: F401
                     ParameterError)

__all__ = [
    "__version__",
    "ModtenError", "ParameterError", "DataError", "GeometryError", "ConvergenceError",
]
