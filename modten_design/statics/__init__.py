"""Static equilibrium: the solver, the Shape result, stability and self-contact."""
from .loads import (  # noqa: F401
    Loads,
    SolverOptions,
    ResolvedLoads,
    gravity_vector,
)
from .batch import ShapeBatch, solve_shapes  # noqa: F401
from .reach import Workspace, workspace  # noqa: F401
from .hotpath import EquilibriumData, EquilibriumModel  # noqa: F401
from .solver import (  # noqa: F401
    Shape,
    Contact,
    SelfContact,
    solve_shape,
    planar_axis,
)

__all__ = [
    'Loads',
    'SolverOptions',
    'ResolvedLoads',
    'gravity_vector',
    'Shape',
    'Contact',
    'SelfContact',
    'solve_shape',
    'planar_axis',
    'ShapeBatch',
    'solve_shapes',
    'Workspace',
    'workspace',
    'EquilibriumModel',
    'EquilibriumData',
]
