"""Plots of a designed robot: each load case's forward-solved shape against its targets, all
cases of one design in the same fixed view of the base frame.

Lengths in mm.  Functions take ``ax=None`` and return the Axes; they never call ``show``.
"""
from __future__ import annotations

import numpy as np

from ..units import MM
from .frame import resolve_view
from .shape import RED, axes_for, draw_arrow, plot_shape

__all__ = ["plot_design_case", "plot_design", "design_view", "plot_yield"]

#: Length of a drawn target direction, m.
_DIRECTION_LENGTH = 40 * MM

#: How each target kind is drawn: plot style and legend text (the legend shows these marks).
_MARKS = {"point": (dict(marker="x", ms=10, mew=2), "target point"),
          "touch": (dict(marker="*", ms=14, mew=1), "point to touch"),
          "waypoints": (dict(marker="+", ms=10, mew=2), "waypoints")}


def design_view(design, view="auto"):
    """The one :class:`~.frame.View` every case of ``design`` is drawn in (``"auto"``: the
    robot's plane when all forward-solved shapes lie in it, else 3D)."""
    shapes = [c.shape for c in design.cases if c.shape is not None]
    return resolve_view(view, design.robot, shapes)


def plot_design_case(design, index: int = 0, ax=None, *, case=None, view="auto"):
    """Draw case ``index`` of ``design``: the shape (with obstacles, tendons, contacts, joints
    by neck) and its targets where they are (points ×, waypoints +, points to touch ★,
    directions as dashed arrows).

    Parameters
    ----------
    design : Design
    index : int
        Case index in ``design.cases``.
    case : LoadCase, optional
        The load case (for the targets' geometry); without it only the shape is drawn.
    view : see :func:`~.shape.plot_shape`
        "auto" is :func:`design_view`: the same for every case of the design.

    Returns
    -------
    matplotlib Axes
    """
    res = design.cases[index]
    shape = res.shape
    obstacles = case.obstacles() if case is not None else ()
    robot = design.robot.with_(obstacles=obstacles)
    v = design_view(design, view)
    if ax is not None and isinstance(view, str) and view == "auto" and \
            v.three != (getattr(ax, "name", "") == "3d"):
        v = resolve_view("planar" if v.three else "3d", design.robot)
    ax, v = axes_for(v, robot, [shape], ax, figsize=(6.5, 6.5))
    title = (f"{design.robot.name} / {res.name}: max error {res.max_error_mm:.3f} mm"
             + ("" if design.success else " (not met)"))
    plot_shape(robot, shape, ax=ax, view=v, title=title, legend=False)

    if case is not None:
        shown = set()
        for t in case.targets:
            if t.kind in _MARKS:
                style, text = _MARKS[t.kind]
                pts = t.points if t.kind == "waypoints" else t.point
                ax.plot(*v.project(pts), ls="none", color=RED, **style,
                        label=None if t.kind in shown else text)
                shown.add(t.kind)
            elif t.kind == "direction":
                a = shape.tops[t.module]
                draw_arrow(ax, v, a, a + _DIRECTION_LENGTH * np.asarray(t.direction), ls="--",
                           lw=1.5)
                if "direction" not in shown:
                    ax.plot([], [], ls="--", color=RED, marker=">", ms=6,
                            label=f"target direction ({_DIRECTION_LENGTH / MM:.0f} mm arrow)")
                shown.add("direction")
    ax.legend(loc="best", fontsize="x-small")
    return ax


def plot_design(design, cases=None, *, axes=None, view="auto"):
    """One panel per case, all in the same view (:func:`design_view`).  Returns the Axes."""
    import matplotlib.pyplot as plt

    v = design_view(design, view)
    k = len(design.cases)
    if axes is None:
        fig = plt.figure(figsize=(6.0 * k, 6.0))
        axes = [fig.add_subplot(1, k, i + 1, projection="3d" if v.three else None)
                for i in range(k)]
    for i, ax in enumerate(axes):
        plot_design_case(design, i, ax, case=None if cases is None else cases[i], view=v)
    return axes


def plot_yield(report, axes=None):
    """The error distribution of every target over the printed samples of a
    :class:`~modten_design.design.YieldReport` (histograms; after re-tuning the free
    tensions in a second colour), with the target's tolerance and the error reached at 90 %
    yield marked.  Lengths in mm, directions in degrees.  Returns the Axes (one per target
    other than keep-outs that never miss)."""
    import matplotlib.pyplot as plt

    if report.errors is None:
        raise ValueError("the yield report has no forward-solved samples (monte_carlo = 0)")
    rows = [j for j in range(len(report.labels))
            if report.kinds[j] != "keepout" or np.any(report.errors[:, j] > 0)]
    if axes is None:
        fig, axes = plt.subplots(1, len(rows), figsize=(4.2 * len(rows), 3.4), squeeze=False)
        axes = list(axes[0])
    for ax, j in zip(axes, rows):
        deg = report.units[j] == "rad"
        c = 180.0 / np.pi if deg else 1.0 / MM
        unit = "deg" if deg else "mm"
        e = report.errors[:, j] * c
        e = e[np.isfinite(e)]
        top = max(float(np.max(e, initial=0.0)), report.tolerances[j] * c * 1.2, 1e-9)
        bins = np.linspace(0.0, top, 30)
        ax.hist(e, bins=bins, color="0.55", label="as designed")
        if report.retune_errors is not None:
            er = report.retune_errors[:, j] * c
            ax.hist(er[np.isfinite(er)], bins=bins, histtype="step", lw=1.6, color="C0",
                    label="tensions re-tuned")
        ax.axvline(report.tolerances[j] * c, color=RED, lw=1.5, label="tolerance")
        ax.axvline(report.p90[j] * c, color="k", ls="--", lw=1.0, label="90 % of prints")
        ax.set_xlabel(f"{report.labels[j]} error, {unit}")
        ax.set_ylabel("prints")
        ax.legend(fontsize="x-small")
    axes[0].set_title(f"yield {100 * report.yield_rate:.0f} % of {report.samples} prints "
                      f"(±{report.print_tolerance / MM:g} mm necks)", fontsize="small",
                      loc="left")
    return axes
