"""The shared core of the equilibrium-constrained inverse problems, and tension finding.

One NLP builder (:mod:`.nlp`) serves every inverse problem: load cases (:mod:`.targets`,
prepared in :mod:`.cases`) whose equilibria are constraints and an objective comparing shapes
with targets; the decision variables differ (necks, segment lengths, tensions or pulls, model
parameters).  :mod:`.evaluate` is the independent forward check; :mod:`.tensions` finds the
tendon tensions or pulls that reach targets on a given robot.  Neck design
(:mod:`modten_design.design`) and calibration (:mod:`modten_design.calibration`) build on it.
"""
from .targets import (  # noqa: F401
    PointTarget,
    WaypointsTarget,
    DirectionTarget,
    TouchTarget,
    KeepOut,
    WrapTarget,
    LoadCase,
    PRINT_TOLERANCE,
    DEFAULT_TOLERANCE,
    DEFAULT_DIRECTION_TOLERANCE,
)
from .evaluate import (  # noqa: F401
    TargetError,
    CaseResult,
    Evaluation,
    evaluate_design,
)
from .nlp import (  # noqa: F401
    EquilibriumNLP,
    NeckVariables,
    LengthVariables,
    ParameterBlock,
    NLPLimits,
    NLPObjective,
    NLPSolution,
    OBJECTIVE_TERMS,
)
from .tensions import (  # noqa: F401
    find_tensions,
    TensionResult,
)

__all__ = [
    'PointTarget',
    'WaypointsTarget',
    'DirectionTarget',
    'TouchTarget',
    'KeepOut',
    'WrapTarget',
    'LoadCase',
    'PRINT_TOLERANCE',
    'DEFAULT_TOLERANCE',
    'DEFAULT_DIRECTION_TOLERANCE',
    'TargetError',
    'CaseResult',
    'Evaluation',
    'evaluate_design',
    'EquilibriumNLP',
    'NeckVariables',
    'LengthVariables',
    'ParameterBlock',
    'NLPLimits',
    'NLPObjective',
    'NLPSolution',
    'OBJECTIVE_TERMS',
    'find_tensions',
    'TensionResult',
]
