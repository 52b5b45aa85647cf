"""Open FE characterisation of hourglass joints (scikit-fem): mesh, hyperelastic solve, sweeps."""
from ..versions import require as _require

_require("scikit-fem")
_require("scipy")

from .hyperelastic import (  # noqa: F401
    NeoHookean,
    MooneyRivlin,
    HyperelasticFit,
    MODELS,
    from_material,
    uniaxial_stress,
    fit_hyperelastic,
    read_uniaxial_csv,
    fit_uniaxial_csv,
)
from .mesh import (  # noqa: F401
    Cylinder,
    MeshSpec,
    QUALITIES,
    HexMesh,
    hex_mesh,
)
from .solve import (  # noqa: F401
    BendingCurve,
    LinearBending,
    BCS,
    solve_bending,
    solve_linear_bending,
    default_angles,
)
from .sweep import (  # noqa: F401
    sweep,
    SweepResult,
    parse_necks,
    table_name,
)

__all__ = [
    'NeoHookean',
    'MooneyRivlin',
    'HyperelasticFit',
    'MODELS',
    'from_material',
    'uniaxial_stress',
    'fit_hyperelastic',
    'read_uniaxial_csv',
    'fit_uniaxial_csv',
    'Cylinder',
    'MeshSpec',
    'QUALITIES',
    'HexMesh',
    'BendingCurve',
    'LinearBending',
    'BCS',
    'hex_mesh',
    'solve_bending',
    'solve_linear_bending',
    'default_angles',
    'sweep',
    'SweepResult',
    'parse_necks',
    'table_name',
]
