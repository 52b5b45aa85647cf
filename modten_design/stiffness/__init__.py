"""Joint stiffness: FEA moment-angle tables, k per neck, and diameter laws k(d)."""
from .law import (  # noqa: F401
    JointFit,
    StiffnessLaw,
    LawComparison,
    fit_joint_stiffness,
    fit_stiffness_law,
    compare_laws,
    LAW_KINDS,
    PUBLISHED_RANGE,
)
from .default import default_law  # noqa: F401
from .cubic import (  # noqa: F401
    CubicStiffnessLaw,
    fit_cubic_stiffness_law,
    default_cubic_law,
    CUBIC_KINDS,
)
from .paper import (  # noqa: F401
    paper_law,
    paper_scale,
)
from .manifest import (  # noqa: F401
    check_sweep_folder,
)
from .tables import (  # noqa: F401
    FeaCurve,
    FeaSweep,
    read_fea,
    read_fea_table,
    write_fea_table,
    fea_table_text,
    TABLE_SUFFIXES,
)

__all__ = [
    'JointFit',
    'StiffnessLaw',
    'LawComparison',
    'fit_joint_stiffness',
    'fit_stiffness_law',
    'compare_laws',
    'default_law',
    'LAW_KINDS',
    'PUBLISHED_RANGE',
    'CubicStiffnessLaw',
    'fit_cubic_stiffness_law',
    'default_cubic_law',
    'CUBIC_KINDS',
    'FeaCurve',
    'FeaSweep',
    'read_fea',
    'read_fea_table',
    'write_fea_table',
    'TABLE_SUFFIXES',
    'fea_table_text',
    'paper_law',
    'paper_scale',
    'check_sweep_folder',
]
