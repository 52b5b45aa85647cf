"""Plots.  The only sub-package that imports matplotlib (inside the functions, so importing
this package stays light); each function takes ``ax=None`` and returns the Axes, and none
calls ``plt.show()``.  One module per kind of picture.

Every picture is drawn in a fixed, stated view of the robot's base frame (:mod:`.frame`:
x–z, y–z, x–y, orthographic 3D or a chosen plane, never chosen from the shape), and every
picture file is written by :func:`save_figure` (the format of its suffix, atomically).
"""
import importlib as _importlib

from ..versions import require as _require

_require("matplotlib")

__all__ = ["plot_shape", "tendon_paths", "plot_design", "plot_design_case", "design_view",
           "plot_stiffness_law", "plot_joint_mesh", "plot_joint", "plot_scene",
           "plot_calibration", "plot_prediction", "plot_comparison", "View", "resolve_view", "default_view",
           "robot_plane", "VIEWS",
           "save_figure", "check_figure_path", "FIGURE_FORMATS"]

_WHERE = {"plot_shape": "shape", "tendon_paths": "shape", "plot_design": "design",
          "plot_design_case": "design", "design_view": "design",
          "plot_stiffness_law": "stiffness", "plot_joint_mesh": "joint", "plot_joint": "joint",
          "plot_scene": "joint", "plot_calibration": "calibration",
          "plot_prediction": "calibration",
          "plot_comparison": "compare", "View": "frame",
          "resolve_view": "frame", "default_view": "frame", "robot_plane": "frame",
          "VIEWS": "frame", "save_figure": "save", "check_figure_path": "save",
          "FIGURE_FORMATS": "save"}


def __getattr__(name):
    if name in _WHERE:
        value = getattr(_importlib.import_module(f".{_WHERE[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
