"""Joint angles from gravity: the labels of a rig whose lower segment stands upright.

At rest the accelerometer reads the specific force ``+g`` up.  In the upper segment's frame
that is ``u = Rᵀ e_z``; for the project's minimal (no-twist) joint rotation
``R = Rz(θ) Ry(λ) Rz(−θ)`` (:mod:`modten_design.physics`), ``Rᵀ e_z =
(−sin λ cos θ, −sin λ sin θ, cos λ)``, so the joint's direction is ``d = (−u_x, −u_y, u_z)``
exactly (``method="exact"``).

The published labels (``method="published"``; the ModTen paper, §Data collection, with its
erratum) use θ = atan2(−r_x r_z, r_y), λ = arccos r_z on r = diag(1, −1, −1)·a in the rig's
sensor axes (:func:`modten_design.conventions.gravity_to_angles`).  That is exact for
roll–pitch (universal-joint) kinematics; under the minimal rotation it gives
tan θ_label = cos λ · tan θ (λ exact): 4.1° of azimuth at θ = 45°, λ = 30°.
"""
from __future__ import annotations

import numpy as np

from ..conventions import angles_from_direction, gravity_to_angles
from ..errors import ParameterError
from .hardware import DEFAULT_SENSOR_AXES, SensingSpec

__all__ = ["gravity_labels", "LABEL_METHODS"]

LABEL_METHODS = ("exact", "published")


def gravity_labels(accel, spec: SensingSpec | None = None, *, method: str = "exact"):
    """(θ, λ) of joints at rest from their accelerometer readings (lower segment upright).

    Parameters
    ----------
    accel : array_like, shape (..., 3)
        Specific force in the sensor axes (any unit; +g when upright).
    spec : SensingSpec, optional
        Its ``sensor_axes`` map the reading to the segment frame (default: the published
        rig's axes).
    method : {"exact", "published"}
        The exact inverse of the project's minimal-rotation kinematics, or the paper's formula.

    Returns
    -------
    theta, lam : ndarray, shape (...)
        rad.

    Examples
    --------
    >>> th, la = gravity_labels([0.0, 0.0, -9.81])      # upright: sensor z = −segment z
    >>> float(la)
    0.0
    """
    if method not in LABEL_METHODS:
        raise ParameterError(f"method must be one of {', '.join(LABEL_METHODS)}, got "
                             f"{method!r}")
    a = np.asarray(accel, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 3 or not np.all(np.isfinite(a)):
        raise ParameterError(f"accel must be finite, shape (..., 3), got shape {a.shape}")
    A = np.asarray(DEFAULT_SENSOR_AXES) if spec is None else spec.sensor_axes
    seg = a @ A                                 # Aᵀ a, row-wise: the segment frame
    norm = np.linalg.norm(seg, axis=-1)
    if np.any(norm < 1e-9):
        raise ParameterError("accel must be non-zero (a joint at rest reads gravity)")
    if method == "exact":
        d = np.stack([-seg[..., 0], -seg[..., 1], seg[..., 2]], axis=-1)
        return angles_from_direction(d)
    published = seg @ np.asarray(DEFAULT_SENSOR_AXES).T   # in the published rig's axes
    flat = published.reshape(-1, 3)
    th, la = gravity_to_angles(flat)
    return np.reshape(th, a.shape[:-1]), np.reshape(la, a.shape[:-1])
