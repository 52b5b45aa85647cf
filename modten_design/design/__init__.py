"""Neck design: the necks (and segment lengths) that make a robot reach its targets.

The pipeline (:mod:`.design`) runs stages (:mod:`.stages`) on the shared equilibrium NLP of
:mod:`modten_design.inverse`: a closed-form start (:mod:`.closed_form`), the continuous
optimum, robust refinement (:mod:`.robust`), catalog necks (:mod:`.catalog`), segment lengths
(:mod:`.lengths`), the print-tolerance report (:mod:`.tolerance`), the yield under print
tolerance (:mod:`.yields`, on the exact sensitivities of :mod:`.sensitivity`), the sampled
robust stage (:mod:`.robust_yield`) and selective assembly (:mod:`.assembly`); the design
task file (:mod:`.task`) and its options (:mod:`.options`); the results (:mod:`.results`).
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
from .yields import (  # noqa: F401
    YieldReport,
    yield_report,
    print_offsets,
)
from .assembly import (  # noqa: F401
    MeasuredPart,
    Assembly,
    load_parts,
    assign_parts,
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
    'YieldReport',
    'yield_report',
    'print_offsets',
    'MeasuredPart',
    'Assembly',
    'load_parts',
    'assign_parts',
    'Task',
    'load_task',
    'task_from_dict',
    'design_task',
    'tensions_task',
]
