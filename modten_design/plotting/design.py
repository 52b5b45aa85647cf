"""Plots of a designed robot: each load case's forward-solved shape against its targets.

Lengths in mm.  Functions take ``ax=None`` and return the Axes; they never call ``show``.
"""
from __future__ import annotations

import numpy as np

from ..units import MM

__all__ = ["plot_design_case", "plot_design"]


def plot_design_case(design, index: int = 0, ax=None, *, case=None, view: str = "auto"):
    """Draw case ``index`` of ``design``: the shape (with obstacles, tendons, contacts) and
    its targets (points ×, waypoints +, touch points ★, directions as arrows).

    Parameters
    ----------
    design : Design
    index : int
        Case index in ``design.cases``.
    case : LoadCase, optional
        The load case (for the targets' geometry); without it only the shape is drawn.
    view : {"auto", "3d", "planar"}

    Returns
    -------
    matplotlib Axes
    """
    import matplotlib.pyplot as plt

    from .shape import plot_shape, projector

    res = design.cases[index]
    shape = res.shape
    obstacles = case.obstacles() if case is not None else ()
    robot = design.robot.with_(obstacles=obstacles)
    if view == "auto":
        view = "planar" if shape.planar else "3d"
    three = view == "3d"
    if ax is None:
        fig = plt.figure(figsize=(6.5, 6.5))
        ax = fig.add_subplot(111, projection="3d" if three else None)
    title = (f"{design.robot.name} / {res.name}: max error {res.max_error_mm:.2f} mm"
             + ("" if design.success else " (not met)"))
    plot_shape(robot, shape, ax=ax, view=view, title=title)
    P, e = projector(shape, three)

    if case is not None:
        for t in case.targets:
            if t.kind == "point":
                ax.plot(*P(t.point), "x", color="tab:red", ms=10, mew=2)
            elif t.kind == "touch":
                ax.plot(*P(t.point), "*", color="tab:red", ms=14)
            elif t.kind == "waypoints":
                ax.plot(*P(t.points), "+", color="tab:red", ms=10, mew=2)
            elif t.kind == "direction":
                a = shape.tops[t.module]
                b = a + 40 * MM * t.direction
                ax.plot(*P(np.array([a, b])), "--", color="tab:red", lw=1.5)
    ax.plot([], [], "x", color="tab:red", label="targets")
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_design(design, cases=None, *, axes=None):
    """One panel per case (planar views side by side).  Returns the list of Axes."""
    import matplotlib.pyplot as plt

    k = len(design.cases)
    if axes is None:
        fig = plt.figure(figsize=(6.0 * k, 6.0))
        axes = []
        for i in range(k):
            three = not design.cases[i].shape.planar
            axes.append(fig.add_subplot(1, k, i + 1, projection="3d" if three else None))
    for i, ax in enumerate(axes):
        plot_design_case(design, i, ax, case=None if cases is None else cases[i])
    return axes
