"""Neck design: the necks (and segment lengths) that make a robot reach its targets.

The pipeline (:mod:`.design`) runs stages (:mod:`.stages`) on the shared equilibrium NLP of
:mod:`modten_design.inverse`: a closed-form start (:mod:`.closed_form`), the continuous
optimum, robust refinement (:mod:`.robust`), catalog necks (:mod:`.catalog`), segment lengths
(:mod:`.lengths`) and the print-tolerance report (:mod:`.tolerance`); the design task file
(:mod:`.task`) and its options (:mod:`.options`); the results (:mod:`.results`).
"""
from .closed_form import (  # noqa: F401
    closed_form_stiffness,
    strain_bend_limit,
)
from .tolerance import (  # noqa: F401
    ToleranceReport,
)
from .results import (  # noqa: F401
    Design,
    DesignStats,
    CatalogRun,
    LengthSearch,
    ContinuousOptimum,
    ObjectiveTerm,
    merge_types,
)
from .options import (  # noqa: F401
    DesignOptions,
)
from .design import (  # noqa: F401
    design_necks,
)
from .task import (  # noqa: F401
    Task,
    load_task,
    task_from_dict,
    design_task,
    tensions_task,
)

__all__ = [
    'closed_form_stiffness',
    'strain_bend_limit',
    'ToleranceReport',
    'Design',
    'DesignStats',
    'CatalogRun',
    'LengthSearch',
    'ContinuousOptimum',
    'ObjectiveTerm',
    'merge_types',
    'DesignOptions',
    'design_necks',
    'Task',
    'load_task',
    'task_from_dict',
    'design_task',
    'tensions_task',
]
