"""modten_design: stiffness design and shape programming for modular tendon-driven
continuum robots built from 3D-printed hourglass joints (the ModTen robot).

>>> import modten_design as mtd
>>> robot = mtd.load_robot(mtd.bundled_path("examples") / "modten10.toml")
>>> robot.n_modules
10

Everything inside is SI with radians; values in other units carry the unit in their name.
The public names are importable from the top level and loaded on first use, so
``import modten_design`` stays quick and imports none of casadi, scikit-fem, trimesh,
manifold3d or matplotlib.  ``docs/architecture.md`` shows which package owns what.
"""
from __future__ import annotations

import importlib

from .errors import (ConvergenceError, DataError, GeometryError, ModtenError,  # noqa: F401
                     ParameterError)
from .resources import bundled_path  # noqa: F401

__version__ = "0.1.0"

#: public name -> the sub-package that defines it (imported on first access)
_LAZY = {
    # robot
    "JointSpec": "robot", "SegmentSpec": "robot", "Module": "robot", "Tendon": "robot",
    "Plane": "robot", "Sphere": "robot", "Box": "robot", "Capsule": "robot", "Robot": "robot",
    "load_robot": "robot", "save_robot": "robot", "robot_from_dict": "robot",
    "robot_to_dict": "robot", "DEFAULT_BEND_LIMIT": "robot", "torsion_ratio": "robot",
    # stiffness
    "JointFit": "stiffness", "StiffnessLaw": "stiffness", "LawComparison": "stiffness",
    "fit_joint_stiffness": "stiffness", "fit_stiffness_law": "stiffness",
    "compare_laws": "stiffness", "default_law": "stiffness", "LAW_KINDS": "stiffness",
    "PUBLISHED_RANGE": "stiffness", "CubicStiffnessLaw": "stiffness",
    "fit_cubic_stiffness_law": "stiffness", "default_cubic_law": "stiffness",
    "CUBIC_KINDS": "stiffness", "FeaCurve": "stiffness", "FeaSweep": "stiffness",
    "read_fea": "stiffness", "read_fea_table": "stiffness", "write_fea_table": "stiffness",
    "TABLE_SUFFIXES": "stiffness",
    # joint
    "HourglassJoint": "joint", "PROFILES": "joint", "reference_joint": "joint",
    "Material": "joint", "TPU_95A": "joint", "NINJAFLEX_85A": "joint",
    "ULTIMAKER_TPU_95A": "joint", "MATERIALS": "joint",
    # fea
    "NeoHookean": "fea", "MooneyRivlin": "fea", "HyperelasticFit": "fea", "MODELS": "fea",
    "from_material": "fea", "uniaxial_stress": "fea", "fit_hyperelastic": "fea",
    "read_uniaxial_csv": "fea", "fit_uniaxial_csv": "fea", "Cylinder": "fea", "MeshSpec": "fea",
    "QUALITIES": "fea", "HexMesh": "fea", "BendingCurve": "fea", "LinearBending": "fea",
    "BCS": "fea", "hex_mesh": "fea", "solve_bending": "fea", "solve_linear_bending": "fea",
    "default_angles": "fea",
    # physics
    "ModelSpec": "physics", "Model": "physics", "build_model": "physics",
    "BOX_SAMPLES": "physics", "rotation_vector": "physics", "twist_angles": "physics",
    # statics
    "Shape": "statics", "Contact": "statics", "SelfContact": "statics",
    "solve_shape": "statics", "planar_axis": "statics",
    "solve_shapes": "statics", "ShapeBatch": "statics", "workspace": "statics",
    "Workspace": "statics",
    "Loads": "statics", "SolverOptions": "statics",
    # conventions
    "ROS_COIL_RADIUS": "conventions", "ROS_PLATFORM_Z_OFFSET": "conventions",
    "ROS_WORLD_FROM_COIL0": "conventions", "PAPER_RMSE_FREE": "conventions",
    "PAPER_RMSE_OBSTRUCTED": "conventions", "direction": "conventions",
    "angles_from_direction": "conventions", "minimal_rotation": "conventions",
    "tilt_rotation": "conventions", "gravity_to_angles": "conventions",
    "TfFrame": "conventions", "ros_tf_chain": "conventions",
    "ros_world_from_base": "conventions", "StackFrames": "conventions",
    "joint_coordinates": "conventions", "robot_frames": "conventions",
    "MeasuredAngles": "conventions", "read_measured_angles": "conventions",
    "write_measured_angles": "conventions", "perturb_angles": "conventions",
    "synthesize_measurement": "conventions", "PAPER_DIRECTION_RMSE": "conventions",
    "ShapeComparison": "conventions", "shape_rmse": "conventions",
    "compare_shape": "conventions",
    # inverse
    "PointTarget": "inverse", "WaypointsTarget": "inverse", "DirectionTarget": "inverse",
    "TouchTarget": "inverse", "KeepOut": "inverse", "WrapTarget": "inverse",
    "LoadCase": "inverse", "TargetError": "inverse", "CaseResult": "inverse",
    "evaluate_design": "inverse", "PRINT_TOLERANCE": "inverse", "DEFAULT_TOLERANCE": "inverse",
    "find_tensions": "inverse", "TensionResult": "inverse",
    # design
    "ToleranceReport": "design", "Design": "design", "design_necks": "design",
    "closed_form_stiffness": "design", "strain_bend_limit": "design", "Task": "design",
    "load_task": "design", "task_from_dict": "design", "design_task": "design",
    "DesignOptions": "design", "tensions_task": "design",
    # calibration
    "calibrate": "calibration", "Calibration": "calibration",
    "load_measurements": "calibration",
    # cad
    "JointPart": "cad", "JointSet": "cad", "joint_set": "cad", "write_joint_set": "cad",
    "layout_plates": "cad", "bend_joint_mesh": "cad", "preview_scene": "cad",
    "tendon_paths": "cad", "write_preview": "cad", "module_joints": "cad",
    "NECK_ROUNDING": "cad", "PLATE_GAP": "cad", "JointMesh": "cad", "mesh_joint": "cad",
    "marking_text": "cad", "marking_volume": "cad", "meridian_polygon": "cad",
    "circle_segments": "cad", "export_mesh": "cad", "load_mesh": "cad", "threemf_bytes": "cad",
    "read_3mf": "cad", "load_catalog": "cad", "MESH_FORMATS": "cad",
    "DEFAULT_CHORD_TOLERANCE": "cad", "DEFAULT_MARKING_DEPTH": "cad", "PrintReport": "cad",
    "check_print": "cad", "section_area": "cad", "count_bodies": "cad", "measure_neck": "cad",
    "wall_thickness": "cad", "overhang_angles": "cad", "ORIENTATIONS": "cad",
    # exchange
    "robot_to_mjcf": "exchange", "mujoco_equilibrium": "exchange", "mujoco_settle": "exchange",
    "mujoco_joint_angles": "exchange", "robot_to_urdf": "exchange",
    "plot_shape": "plotting", "plot_design": "plotting", "plot_design_case": "plotting", "plot_stiffness_law": "plotting", "plot_comparison": "plotting", "save_figure": "plotting",  # noqa: E501
    # codegen
    "BufferedFunction": "codegen", "CompiledFunction": "codegen",
    "CompilerNotFoundError": "codegen", "c_source": "codegen", "compile_library": "codegen",
    "default_codegen_dir": "codegen",
    # bug reports
    "show_versions": "sysinfo",
}

__all__ = ["__version__", "ModtenError", "ParameterError", "DataError", "GeometryError",
           "ConvergenceError", "bundled_path", *_LAZY]


def __getattr__(name: str):
    package = _LAZY.get(name)
    if package is None:
        raise AttributeError(f"module 'modten_design' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{package}", __name__), name)
    globals()[name] = value          # later lookups skip __getattr__
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
