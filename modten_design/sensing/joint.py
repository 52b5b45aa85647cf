"""One joint's sensor: what its magnetometer and accelerometer read at given joint angles.

Frames are those of the physics model (:mod:`modten_design.physics`): a joint's relative
rotation is ``exp([ω]×)`` with the no-twist tilt coordinates ``q = (ω_x, ω_y)`` (the
minimal rotation taking +z to the upper axis; :func:`modten_design.physics.exp_map`), and
(θ, λ) are read from its third column with :func:`modten_design.conventions.angles_from_direction`.
The origin is the joint centre, the axes the lower segment's.

A unit's deviations from the nominal hardware (:class:`UnitCalibration`): the coil's gain and
the tilt of its axis in the lower segment; the board's mounting rotation in the upper segment
(the magnetometer and the accelerometer share one package, so one rotation for both); the
magnetometer's soft iron (a symmetric matrix near I acting on the field it sees; hard iron and
the Earth's field are constant offsets that the coil-off reading removes); and, in a rig, the
lower segment's tilt from upright (the rest bend of the rig's mount).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..conventions import angles_from_direction, joint_coordinates
from ..physics import exp_map
from .field import coil_field_at
from .hardware import SensingSpec

__all__ = ["UnitCalibration", "rotations", "joint_field", "joint_accel", "sensor_pose",
           "angles_of", "coordinates_of", "STANDARD_GRAVITY"]

STANDARD_GRAVITY = 9.80665   #: m/s² (CGPM 1901)


@dataclass(frozen=True)
class UnitCalibration:
    """A joint's coil + sensor pair as built (all small; SI, rad).

    Attributes
    ----------
    gain : float
        Coil field / nominal (current, turns).
    coil_tilt : ndarray, shape (2,)
        Rotation vector (x, y) of the coil's axis in the lower segment, rad.
    mount : ndarray, shape (3,)
        Rotation vector of the board in the upper segment, rad (its z part, the turn about the
        segment axis, is not observable in an upright rig: see :mod:`.calibrate`).
    soft_iron : ndarray, shape (3, 3)
        Symmetric matrix on the field in sensor axes.
    rest_tilt : ndarray, shape (2,)
        The rig's lower segment tilt from upright (rotation vector x, y), rad.
    """

    gain: float = 1.0
    coil_tilt: np.ndarray = field(default_factory=lambda: np.zeros(2))
    mount: np.ndarray = field(default_factory=lambda: np.zeros(3))
    soft_iron: np.ndarray = field(default_factory=lambda: np.eye(3))
    rest_tilt: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def to_dict(self) -> dict:
        """JSON-able (SI, rad)."""
        return {"gain": float(self.gain), "coil_tilt": np.asarray(self.coil_tilt).tolist(),
                "mount": np.asarray(self.mount).tolist(),
                "soft_iron": np.asarray(self.soft_iron).tolist(),
                "rest_tilt": np.asarray(self.rest_tilt).tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "UnitCalibration":
        return cls(gain=float(d["gain"]), coil_tilt=np.asarray(d["coil_tilt"], float),
                   mount=np.asarray(d["mount"], float),
                   soft_iron=np.asarray(d["soft_iron"], float),
                   rest_tilt=np.asarray(d["rest_tilt"], float))

    def __repr__(self):
        deg = 180 / np.pi
        return (f"UnitCalibration(gain {self.gain:.3f}, coil tilt "
                f"{np.linalg.norm(self.coil_tilt) * deg:.2f}°, mount "
                f"{np.round(np.asarray(self.mount) * deg, 2).tolist()}°)")


NOMINAL = UnitCalibration()


def rotation_matrices(w) -> np.ndarray:
    """exp_map of rotation vectors of any leading shape (..., 3) -> (..., 3, 3)."""
    w = np.asarray(w, dtype=float)
    return exp_map(w.reshape(-1, 3)).reshape(w.shape[:-1] + (3, 3))


def tilt_vector(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return np.concatenate([q, np.zeros(q.shape[:-1] + (1,))], axis=-1)


def rotations(q) -> np.ndarray:
    """Joint rotations (upper in lower) of tilt coordinates ``q`` (..., 2) -> (..., 3, 3)."""
    return rotation_matrices(tilt_vector(q))


def angles_of(q):
    """(θ, λ) of tilt coordinates ``q`` (..., 2), rad (the ModTen convention)."""
    R = rotations(q)
    return angles_from_direction(R[..., :, 2])


def coordinates_of(theta, lam) -> np.ndarray:
    """Tilt coordinates (..., 2) of per-joint (θ, λ) (the physics model's ``q``)."""
    theta, lam = np.broadcast_arrays(np.asarray(theta, float), np.asarray(lam, float))
    q = joint_coordinates(theta.ravel(), lam.ravel())
    return q.reshape(theta.shape + (2,))


def sensor_pose(spec: SensingSpec, cal: UnitCalibration, R):
    """Sensor position (lower frame, m) and the matrix taking a lower-frame field to the
    magnetometer's reading, for joint rotations ``R`` (..., 3, 3)."""
    p = R @ spec.sensor_point
    mount = rotation_matrices(np.asarray(cal.mount, float))
    # lower frame -> upper (Rᵀ) -> board (mountᵀ) -> sensor axes (A) -> soft iron (S)
    read = np.asarray(cal.soft_iron) @ spec.sensor_axes @ mount.T @ np.swapaxes(R, -1, -2)
    return p, read


def coil_axis(cal: UnitCalibration) -> np.ndarray:
    """The coil's axis in the lower segment."""
    return rotation_matrices(tilt_vector(np.asarray(cal.coil_tilt, float)))[:, 2]


def joint_field(spec: SensingSpec, q, cal: UnitCalibration = NOMINAL, *, gain=1.0,
                rotation=None) -> np.ndarray:
    """Debiased magnetometer reading (coil on − coil off) at joint coordinates ``q``.

    Parameters
    ----------
    spec : SensingSpec
    q : array_like, shape (..., 2)
        Tilt coordinates (ω_x, ω_y) of the joint, rad.
    cal : UnitCalibration
    gain : float or array, shape (...)
        Extra field scale (a coil's heating), on top of ``cal.gain``.
    rotation : ndarray (..., 3, 3), optional
        The joint rotations, if already computed from ``q``.

    Returns
    -------
    ndarray, shape (..., 3)
        T, in the sensor axes.
    """
    R = rotations(q) if rotation is None else rotation
    p, read = sensor_pose(spec, cal, R)
    centre = np.array([0.0, 0.0, -spec.coil_below_joint])
    B = coil_field_at(spec.coil, centre, coil_axis(cal), p,
                      gain=cal.gain * np.asarray(gain, float) * np.ones(p.shape[:-1]))
    return np.einsum("...ij,...j->...i", read, B)


def joint_accel(spec: SensingSpec, q, cal: UnitCalibration = NOMINAL, *,
                g: float = STANDARD_GRAVITY) -> np.ndarray:
    """Accelerometer reading (specific force, +g up) in a rig whose lower segment stands
    upright (tilted by ``cal.rest_tilt``), at joint coordinates ``q`` (..., 2): m/s², sensor
    axes, shape (..., 3)."""
    R = rotations(q)
    rest = rotation_matrices(tilt_vector(np.asarray(cal.rest_tilt, float)))
    up_lower = rest.T @ np.array([0.0, 0.0, g])
    mount = rotation_matrices(np.asarray(cal.mount, float))
    to_sensor = spec.sensor_axes @ mount.T @ np.swapaxes(R, -1, -2)
    return np.einsum("...ij,j->...i", to_sensor, up_lower)
