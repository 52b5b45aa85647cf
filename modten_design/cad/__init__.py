"""Printable joints: meshes, print checks, joint sets and assembly previews."""

from ..versions import require as _require

_require("trimesh")

from .assembly import (  # noqa: F401
    JointPart,
    JointSet,
    joint_set,
    write_joint_set,
    layout_plates,
    bend_joint_mesh,
    preview_scene,
    tendon_paths,
    write_preview,
    module_joints,
    NECK_ROUNDING,
    PLATE_GAP,
)
from .mesh import (  # noqa: F401
    JointMesh,
    mesh_joint,
    marking_text,
    marking_volume,
    meridian_polygon,
    circle_segments,
    DEFAULT_CHORD_TOLERANCE,
    DEFAULT_MARKING_DEPTH,
)
from .meshfiles import (  # noqa: F401
    export_mesh,
    load_mesh,
    threemf_bytes,
    read_3mf,
    load_catalog,
    MESH_FORMATS,
)
from .printcheck import (  # noqa: F401
    PrintReport,
    check_print,
    section_area,
    count_bodies,
    measure_neck,
    wall_thickness,
    overhang_angles,
    ORIENTATIONS,
    DEFAULT_BEND_LIMIT,
)

__all__ = [
    'JointPart',
    'JointSet',
    'joint_set',
    'write_joint_set',
    'layout_plates',
    'bend_joint_mesh',
    'preview_scene',
    'tendon_paths',
    'write_preview',
    'module_joints',
    'NECK_ROUNDING',
    'PLATE_GAP',
    'JointMesh',
    'mesh_joint',
    'marking_text',
    'marking_volume',
    'meridian_polygon',
    'circle_segments',
    'export_mesh',
    'load_mesh',
    'threemf_bytes',
    'read_3mf',
    'load_catalog',
    'MESH_FORMATS',
    'DEFAULT_CHORD_TOLERANCE',
    'DEFAULT_MARKING_DEPTH',
    'PrintReport',
    'check_print',
    'section_area',
    'count_bodies',
    'measure_neck',
    'wall_thickness',
    'overhang_angles',
    'ORIENTATIONS',
    'DEFAULT_BEND_LIMIT',
]
