"""modten_design: stiffness design and shape programming for modular tendon-driven
continuum robots built from 3D-printed hourglass joints (the ModTen robot).

>>> import modten_design as mtd
>>> robot = mtd.load_robot(mtd.bundled_path("examples") / "modten10.toml")
>>> robot.n_modules
10

The top level holds the entry points a user types: load a robot, solve its shapes, design its
necks, find tensions, calibrate it, mesh its joints, export it; their result types; the
errors.  Everything else is in its sub-package (``mtd.stiffness``, ``mtd.inverse``,
``mtd.conventions``, ...: each lists its public names in ``__all__``), loaded on first use,
so ``import modten_design`` stays quick and imports none of casadi, scipy, scikit-fem,
trimesh, manifold3d or matplotlib.  ``docs/architecture.md`` shows which package owns what.

Everything inside is SI with radians; values in other units carry the unit in their name.
"""
import importlib as _importlib
import warnings as _warnings

from .errors import (ConvergenceError, DataError, DependencyError, GeometryError,  # noqa: F401
                     ModtenError, OutputError, OutputExistsError, ParameterError)
from .resources import bundled_path  # noqa: F401

__version__ = "0.3.0"

#: the top level: public name -> the sub-package that defines it (imported on first access)
_PUBLIC = {
    # load a robot and solve its shapes
    "load_robot": "robot", "Robot": "robot",
    "solve_shape": "statics", "solve_shapes": "statics", "Loads": "statics",
    "Shape": "statics", "ShapeBatch": "statics",
    # design the necks (from a task file or from load cases), find tensions, calibrate
    "design_necks": "design", "load_task": "design", "design_task": "design",
    "Design": "design",
    "find_tensions": "inverse", "TensionResult": "inverse",
    "calibrate": "calibration", "load_measurements": "calibration",
    "Calibration": "calibration",
    # printable joints and exports
    "mesh_joint": "cad", "JointMesh": "cad", "export_mesh": "cad",
    "robot_to_mjcf": "exchange", "robot_to_urdf": "exchange",
    # bug reports
    "show_versions": "sysinfo",
}

#: names the top level held up to version 0.2 (whose package said 0.1.0), now only in their sub-package: they still work for
#: one release, with a DeprecationWarning naming the new place
_MOVED = {name: package for package, names in {
    "robot": ("JointSpec", "SegmentSpec", "Module", "Tendon", "Plane", "Sphere", "Box", "Capsule",
              "save_robot", "robot_from_dict", "robot_to_dict", "DEFAULT_BEND_LIMIT",
              "torsion_ratio"),
    "stiffness": ("JointFit", "StiffnessLaw", "LawComparison", "fit_joint_stiffness",
                  "fit_stiffness_law", "compare_laws", "default_law", "LAW_KINDS",
                  "PUBLISHED_RANGE", "CubicStiffnessLaw", "fit_cubic_stiffness_law",
                  "default_cubic_law", "CUBIC_KINDS", "FeaCurve", "FeaSweep", "read_fea",
                  "read_fea_table", "write_fea_table", "TABLE_SUFFIXES"),
    "joint": ("HourglassJoint", "PROFILES", "reference_joint", "Material", "TPU_95A",
              "NINJAFLEX_85A", "ULTIMAKER_TPU_95A", "MATERIALS"),
    "fea": ("NeoHookean", "MooneyRivlin", "HyperelasticFit", "MODELS", "from_material",
            "uniaxial_stress", "fit_hyperelastic", "read_uniaxial_csv", "fit_uniaxial_csv",
            "Cylinder", "MeshSpec", "QUALITIES", "HexMesh", "BendingCurve", "LinearBending",
            "BCS", "hex_mesh", "solve_bending", "solve_linear_bending", "default_angles"),
    "physics": ("ModelSpec", "Model", "build_model", "BOX_SAMPLES", "rotation_vector",
                "twist_angles"),
    "statics": ("Contact", "SelfContact", "planar_axis", "workspace", "Workspace",
                "SolverOptions"),
    "conventions": ("ROS_COIL_RADIUS", "ROS_PLATFORM_Z_OFFSET", "ROS_WORLD_FROM_COIL0",
                    "PAPER_RMSE_FREE", "PAPER_RMSE_OBSTRUCTED", "direction",
                    "angles_from_direction", "minimal_rotation", "tilt_rotation",
                    "gravity_to_angles", "TfFrame", "ros_tf_chain", "ros_world_from_base",
                    "StackFrames", "joint_coordinates", "robot_frames", "MeasuredAngles",
                    "read_measured_angles", "write_measured_angles", "perturb_angles",
                    "synthesize_measurement", "PAPER_DIRECTION_RMSE", "ShapeComparison",
                    "shape_rmse", "compare_shape"),
    "inverse": ("PointTarget", "WaypointsTarget", "DirectionTarget", "TouchTarget", "KeepOut",
                "WrapTarget", "LoadCase", "TargetError", "CaseResult", "evaluate_design",
                "PRINT_TOLERANCE", "DEFAULT_TOLERANCE"),
    "design": ("ToleranceReport", "closed_form_stiffness", "strain_bend_limit", "Task",
               "task_from_dict", "DesignOptions", "tensions_task"),
    "cad": ("JointPart", "JointSet", "joint_set", "write_joint_set", "layout_plates",
            "bend_joint_mesh", "preview_scene", "tendon_paths", "write_preview", "module_joints",
            "NECK_ROUNDING", "PLATE_GAP", "marking_text", "marking_volume", "meridian_polygon",
            "circle_segments", "load_mesh", "threemf_bytes", "read_3mf", "load_catalog",
            "MESH_FORMATS", "DEFAULT_CHORD_TOLERANCE", "DEFAULT_MARKING_DEPTH", "PrintReport",
            "check_print", "section_area", "count_bodies", "measure_neck", "wall_thickness",
            "overhang_angles", "ORIENTATIONS"),
    "exchange": ("mujoco_equilibrium", "mujoco_settle", "mujoco_joint_angles"),
    "plotting": ("plot_shape", "plot_design", "plot_design_case", "plot_stiffness_law",
                 "plot_comparison", "save_figure"),
    "codegen": ("BufferedFunction", "CompiledFunction", "CompilerNotFoundError", "c_source",
                "compile_library", "default_codegen_dir"),
}.items() for name in names}

__all__ = ["__version__", "ModtenError", "ParameterError", "DataError", "GeometryError",
           "ConvergenceError", "OutputError", "OutputExistsError", "DependencyError",
           "bundled_path", *_PUBLIC]


def __getattr__(name: str):
    package = _PUBLIC.get(name)
    if package is not None:
        value = getattr(_importlib.import_module(f".{package}", __name__), name)
        globals()[name] = value          # later lookups skip __getattr__
        return value
    package = _MOVED.get(name)
    if package is not None:
        _warnings.warn(f"modten_design.{name} is deprecated and leaves the top level in the "
                       f"next release: use modten_design.{package}.{name} (from "
                       f"modten_design.{package} import {name})", DeprecationWarning,
                       stacklevel=2)
        return getattr(_importlib.import_module(f".{package}", __name__), name)
    if name.isidentifier() and not name.startswith("_"):
        try:    # a sub-package or module, imported on first use: mtd.stiffness.default_law
            return _importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module 'modten_design' has no attribute {name!r}")


def __dir__():
    import pkgutil
    return sorted(set(__all__) | {m.name for m in pkgutil.iter_modules(__path__) if m.ispkg})
