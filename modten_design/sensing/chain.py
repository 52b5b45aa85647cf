"""The whole robot: joint estimates chained to a shape, and every coil's field at every sensor.

Frames come from the physics model's forward kinematics (``Model.forward`` of
:mod:`modten_design.physics`, mapped over many poses), never re-derived here.  Joint j
(1-based) is sensed by coil j, in the segment below it (the base for joint 1), and the
magnetometer of segment j.  Coil j's centre is ``coil_below_joint`` below pivot j on the
lower segment's axis; the magnetometer sits ``sensor_point`` from pivot j in segment j.
With several coils on, sensor j also sees coil j + 1 in its own segment (a fixed field) and
the farther coils (which depend on the shape).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .field import coil_field_at
from .hardware import SensingSpec
from .joint import NOMINAL, coil_axis, coordinates_of, sensor_pose

__all__ = ["Kinematics", "RobotShape", "chain_shape", "robot_fields", "coil_contributions",
           "StaticsResidual", "statics_residual"]


class Kinematics:
    """Batched forward kinematics of a robot, from the physics model.

    Parameters
    ----------
    robot : modten_design.robot.Robot
    """

    def __init__(self, robot):
        from ..physics import build_model   # the one kinematic model (casadi)
        self.robot = robot
        self.n = int(robot.n_modules)
        model = build_model(robot, with_obstacles=False)
        # stiffness only enters the energy, not the kinematics
        self._p = np.asarray(model.params(robot, stiffness=np.ones(self.n)), float).ravel()
        self._forward = model.forward
        self._maps = {}

    def frames(self, q):
        """Rotations (m, n, 3, 3) of the segments (base ← segment), pivots (m, n, 3) and
        tips (m, 3), m, for tilt coordinates ``q`` (m, n, 2)."""
        q = np.asarray(q, float)
        if q.ndim != 3 or q.shape[1:] != (self.n, 2):
            raise ParameterError(f"q must have shape (poses, {self.n}, 2), got {q.shape}")
        m = q.shape[0]
        fn = self._maps.get(m)
        if fn is None:
            fn = self._maps[m] = self._forward.map(m) if m > 1 else self._forward
        out = fn(q.reshape(m, -1).T, np.tile(self._p[:, None], (1, m)))
        piv = np.asarray(out[0], float).reshape(3, m, self.n).transpose(1, 2, 0)
        rot = np.asarray(out[1], float).reshape(3, m, self.n, 3).transpose(1, 2, 0, 3)
        tip = np.asarray(out[5], float).reshape(3, m).T
        return rot, piv, tip


def _lower(rot):
    """Rotations of each joint's lower segment (the base's identity for joint 1)."""
    eye = np.broadcast_to(np.eye(3), rot.shape[:1] + (1, 3, 3))
    return np.concatenate([eye, rot[:, :-1]], axis=1)


def coil_contributions(kin: Kinematics, spec: SensingSpec, units, q) -> np.ndarray:
    """Every coil's field at every sensor, read in that sensor's axes.

    Parameters
    ----------
    kin : Kinematics
    spec : SensingSpec
    units : sequence of UnitCalibration, length n, or None (nominal)
        Joint j's unit pair: coil j's gain and tilt, board j's mount and soft iron.
    q : ndarray, shape (m, n, 2)
        Tilt coordinates of every joint, rad.

    Returns
    -------
    ndarray, shape (m, n, n, 3)
        ``[pose, sensor, coil]``, T.
    """
    rot, piv, _ = kin.frames(q)
    m, n = rot.shape[:2]
    low = _lower(rot)
    units = list(units) if units is not None else [NOMINAL] * n
    axes = np.stack([coil_axis(u) for u in units])                     # (n, 3) lower frame
    gains = np.broadcast_to(np.array([u.gain for u in units]), (m, n))
    centres = piv - spec.coil_below_joint * low[..., :, 2]              # (m, n, 3)
    caxis = np.einsum("mnij,nj->mni", low, axes)
    out = np.zeros((m, n, n, 3))
    for j in range(n):                                                  # sensor j
        _, read = sensor_pose(spec, units[j], np.eye(3))                # board -> reading
        x = piv[:, j] + np.einsum("mij,j->mi", rot[:, j], spec.sensor_point)
        B = coil_field_at(spec.coil, centres, caxis, x[:, None, :], gain=gains)
        out[:, j] = np.einsum("ij,mkj,mck->mci", read, rot[:, j], B)
    return out


def robot_fields(kin: Kinematics, spec: SensingSpec, units, q, on) -> np.ndarray:
    """Debiased readings of every sensor with the coils ``on`` (bool (n,) or (m, n)): the sum
    of their fields (:func:`coil_contributions`), T, shape (m, n, 3)."""
    c = coil_contributions(kin, spec, units, q)
    on = np.broadcast_to(np.asarray(on, bool), c.shape[:1] + c.shape[2:3])
    return np.einsum("mjci,mc->mji", c, on.astype(float))


@dataclass(frozen=True)
class RobotShape:
    """Shapes chained from joint estimates (SI).

    Attributes
    ----------
    theta, lam : ndarray, shape (m, n)
        rad.
    pivots : ndarray, shape (m, n, 3)
        m, base frame.
    tip : ndarray, shape (m, 3)
        m.
    sigma : ndarray, shape (m, n + 1)
        1-σ position uncertainty of each pivot and of the tip (RMS over the 3 axes × √3), m,
        from the joint covariances; NaN without them.
    """

    theta: np.ndarray
    lam: np.ndarray
    pivots: np.ndarray
    tip: np.ndarray
    sigma: np.ndarray

    def __repr__(self):
        s = np.nanmedian(self.sigma[:, -1]) * 1e3 if np.isfinite(self.sigma).any() else np.nan
        return (f"RobotShape({self.tip.shape[0]} poses of {self.theta.shape[1]} joints, "
                f"median tip σ {s:.1f} mm)")


def chain_shape(kin: Kinematics, theta, lam, cov=None) -> RobotShape:
    """Chain per-joint (θ, λ) (m, n) through the robot's kinematics.

    ``cov`` (m, n, 2, 2): covariance of each joint's tilt coordinates, rad²; it is propagated
    to the pivots and the tip by the kinematics' Jacobian (finite differences).
    """
    theta = np.atleast_2d(np.asarray(theta, float))
    lam = np.atleast_2d(np.asarray(lam, float))
    q = coordinates_of(theta, lam)
    _, piv, tip = kin.frames(q)
    m, n = theta.shape
    sigma = np.full((m, n + 1), np.nan)
    if cov is not None:
        cov = np.asarray(cov, float)
        h = 1e-6
        pts0 = np.concatenate([piv, tip[:, None]], axis=1)               # (m, n+1, 3)
        var = np.zeros((m, n + 1))
        for j in range(n):
            J = np.zeros((m, n + 1, 3, 2))
            for a in range(2):
                dq = q.copy()
                dq[:, j, a] += h
                _, p2, t2 = kin.frames(dq)
                J[..., a] = (np.concatenate([p2, t2[:, None]], axis=1) - pts0) / h
            var += np.einsum("mpia,mab,mpib->mp", J, cov[:, j], J)
        sigma = np.sqrt(var)
    return RobotShape(theta, lam, piv, tip, sigma)


@dataclass(frozen=True)
class StaticsResidual:
    """Sensed shapes against the statics prediction for the commanded tensions (SI).

    Attributes
    ----------
    tip_distance : ndarray, shape (m,)
        |sensed tip − predicted tip|, m.
    z : ndarray, shape (m,)
        That distance over the sensed tip's 1-σ (NaN without uncertainties).
    direction_difference : ndarray, shape (m, n)
        Angle between each sensed and predicted joint direction, rad.
    flagged : ndarray of bool, shape (m,)
        ``z > threshold``: contact or an external load the statics model does not have.
    converged : ndarray of bool, shape (m,)
        The statics solves.
    """

    tip_distance: np.ndarray
    z: np.ndarray
    direction_difference: np.ndarray
    flagged: np.ndarray
    converged: np.ndarray

    def __repr__(self):
        return (f"StaticsResidual({self.tip_distance.size} poses, {int(self.flagged.sum())} "
                f"flagged, median tip distance {np.median(self.tip_distance) * 1e3:.1f} mm)")


def statics_residual(robot, shape: RobotShape, tensions, *, threshold: float = 3.0
                     ) -> StaticsResidual:
    """Compare sensed shapes with the statics solver's for the commanded tensions.

    Parameters
    ----------
    robot : Robot
    shape : RobotShape
        Sensed shapes (with ``sigma`` from the joint covariances for the z-scores).
    tensions : sequence of dict, length m
        Tendon name -> N per pose, as commanded.
    threshold : float
        z-score above which a pose is flagged.
    """
    from ..conventions import direction
    from ..statics import solve_shapes
    tensions = list(tensions)
    if len(tensions) != shape.tip.shape[0]:
        raise ParameterError(f"tensions must give one case per sensed pose "
                             f"({shape.tip.shape[0]}), got {len(tensions)}")
    batch = solve_shapes(robot, tensions, compiled=False)
    tip = np.asarray(batch.tip, float)
    dist = np.linalg.norm(shape.tip - tip, axis=1)
    z = dist / shape.sigma[:, -1]
    c = np.clip(np.sum(direction(shape.theta, shape.lam)
                       * direction(np.asarray(batch.theta), np.asarray(batch.lam)), -1), -1, 1)
    conv = np.asarray(batch.converged, bool)
    return StaticsResidual(dist, z, np.arccos(c), np.nan_to_num(z, nan=0.0) > threshold, conv)
