"""Sensed shapes (:class:`~modten_design.sensing.RobotShape`) in a fixed view of the base
frame, each tip with its 1-σ circle.  Lengths in mm; takes ``ax=None``, returns the Axes."""
from __future__ import annotations

import numpy as np

from ..errors import ParameterError

__all__ = ["plot_sensed_shapes"]

_AXES = {"xz": (0, 2), "yz": (1, 2), "xy": (0, 1)}


def plot_sensed_shapes(shape, ax=None, *, view: str = "xz", max_poses: int = 20,
                       title: str | None = None):
    """Draw up to ``max_poses`` sensed shapes (base, pivots, tip) projected on ``view``
    ("xz", "yz" or "xy" of the base frame), with each tip's 1-σ as a circle."""
    import matplotlib.pyplot as plt
    if view not in _AXES:
        raise ParameterError(f"view must be one of {', '.join(_AXES)}, got {view!r}")
    a, b = _AXES[view]
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 6.0))
    m = shape.tip.shape[0]
    for k in np.linspace(0, m - 1, min(m, max_poses)).astype(int):
        pts = np.vstack([np.zeros(3), shape.pivots[k], shape.tip[k]]) * 1e3
        line, = ax.plot(pts[:, a], pts[:, b], "-o", ms=2.5, lw=1.2)
        s = shape.sigma[k, -1] * 1e3
        if np.isfinite(s):
            ax.add_patch(plt.Circle((pts[-1, a], pts[-1, b]), s, fill=False,
                                    color=line.get_color(), lw=0.8))
    ax.set_aspect("equal")
    ax.set_xlabel(f"{view[0]}, mm (base frame)")
    ax.set_ylabel(f"{view[1]}, mm")
    ax.set_title(title or f"{m} sensed shapes (tip circles: 1 σ)")
    return ax
