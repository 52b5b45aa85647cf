"""Measured against predicted marker positions: of a calibration's own fit, of a held-out set
(:func:`~modten_design.calibration.predict`).

One panel per axis of the measurement frame (mm): predicted against measured, the identity
line, and the RMSE unaligned and after removing each marker's mean offset; a last panel the
error per pose in the set's order (a trajectory's drift or a mocap glitch shows there).
"""
from __future__ import annotations

import numpy as np

from ..units import MM

__all__ = ["plot_prediction", "plot_calibration"]


def plot_prediction(pred, *, title=None):
    """A matplotlib Figure of a :class:`~modten_design.calibration.Prediction`."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(14.0, 3.6))
    if not pred.rows:
        for ax in axes:
            ax.axis("off")
        axes[0].text(0.5, 0.5, "no markers measured", ha="center", va="center")
        return fig
    X = np.array([r[2] for r in pred.rows]) / MM
    E = np.array([r[3] for r in pred.rows]) / MM
    P = X + E
    for c, ax in enumerate(axes[:3]):
        ax.plot(X[:, c], P[:, c], ".", ms=2.5, alpha=0.6, color="C0")
        lo, hi = min(X[:, c].min(), P[:, c].min()), max(X[:, c].max(), P[:, c].max())
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.set_xlabel(f"measured {'xyz'[c]} [mm]")
        ax.set_ylabel(f"predicted {'xyz'[c]} [mm]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    d = np.linalg.norm(E, axis=1)
    axes[3].plot(np.arange(1, len(d) + 1), d, "-", lw=0.8, color="C3")
    axes[3].set_xlabel("marker row (the set's order)")
    axes[3].set_ylabel("error [mm]")
    axes[3].grid(alpha=0.3)
    r = pred.rmse
    fig.suptitle((title or f"{pred.robot.name} on {pred.measurements.name}")
                 + f": RMSE {r.position / MM:.2f} mm, mean-offset aligned "
                 f"{r.aligned / MM:.2f} mm ({len(pred.rows)} markers)", fontsize=10)
    fig.tight_layout()
    return fig


def plot_calibration(cal, *, max_poses: int = 12, columns: int = 4):
    """The fit's own predictions (:attr:`Calibration.fitted`), measured vs predicted; a set
    of joint angles alone: per pose (at most ``max_poses``, ``columns`` to a row) the
    joint-direction RMSE before and after the fit."""
    if cal.fitted.rows:
        return plot_prediction(cal.fitted, title=f"{cal.robot.name} fitted to "
                               f"{cal.measurements.name}")
    import matplotlib.pyplot as plt

    names = list(cal.rmse_after.per_pose)[:max_poses]
    before = np.degrees([cal.rmse_before.per_pose[n][1] for n in names])
    after = np.degrees([cal.rmse_after.per_pose[n][1] for n in names])
    nrow = -(-len(names) // columns)
    fig, axes = plt.subplots(nrow, 1, figsize=(max(5.0, 1.1 * columns + 2.0), 2.8 * nrow),
                             squeeze=False)
    for r, ax in enumerate(axes[:, 0]):
        sl = slice(r * columns, (r + 1) * columns)
        x = np.arange(len(names[sl]))
        ax.bar(x - 0.2, before[sl], 0.4, color="C3", label="start values")
        ax.bar(x + 0.2, after[sl], 0.4, color="C0", label="fitted")
        ax.set_xticks(x, [n[:16] for n in names[sl]], fontsize=7)
        ax.set_ylabel("RMSE [deg]")
        ax.grid(alpha=0.3, axis="y")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{cal.robot.name} fitted to {cal.measurements.name}: joint directions "
                 f"{np.degrees(cal.rmse_before.angle):.2f}° -> "
                 f"{np.degrees(cal.rmse_after.angle):.2f}°", fontsize=10)
    fig.tight_layout()
    return fig
