"""The physics-based estimator: invert the calibrated field model for each joint's angles.

Per reading, Gauss–Newton on the tilt coordinates q = (ω_x, ω_y) (no singularity when
straight) and a field scale s (the coil's heating; a weak prior holds it near 1), started
from the nearest point of a precomputed grid of the unit's normalised field, vectorised over
all readings of a joint.  The covariance of q is σ²(JᵀJ)⁻¹ with σ the field noise
(:data:`~modten_design.sensing.calibrate.SIGMA_FIELD`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import DataError, ParameterError
from ..units import DEG
from .calibrate import SIGMA_FIELD
from .hardware import SensingSpec
from .field import coil_field_at
from .joint import (NOMINAL, UnitCalibration, angles_of, coil_axis, joint_field, rotations,
                    sensor_pose)

__all__ = ["JointEstimates", "PhysicsEstimator", "GRID_BEND"]

GRID_BEND = 60 * DEG      #: the starting grid covers bends up to this
SCALE_SIGMA = 0.03        #: prior 1-σ of a reading's field scale
CHUNK = 1024              #: readings solved together
WEAK = 0.25               #: a field below this share of the model's weakest is refused


@dataclass(frozen=True)
class JointEstimates:
    """Joint angles estimated from readings (scipy-style; SI, rad).

    Attributes
    ----------
    joint : ndarray of int, shape (n,)
        1-based.
    theta, lam : ndarray, shape (n,)
    q : ndarray, shape (n, 2)
        Tilt coordinates.
    cov : ndarray, shape (n, 2, 2)
        Covariance of ``q``, rad² (NaN where the estimator gives none).
    sigma : ndarray, shape (n,)
        1-σ direction uncertainty, rad.
    success : ndarray of bool, shape (n,)
    message : str
    nit : int
    estimator : str
    """

    joint: np.ndarray
    theta: np.ndarray
    lam: np.ndarray
    q: np.ndarray
    cov: np.ndarray
    sigma: np.ndarray
    success: np.ndarray
    message: str
    nit: int
    estimator: str = "physics"

    def __repr__(self):
        s = np.nanmedian(self.sigma) / DEG if np.isfinite(self.sigma).any() else np.nan
        return (f"JointEstimates({self.estimator}: {self.theta.size} readings, "
                f"{int(self.success.sum())} converged, median σ {s:.2f}°)")


@dataclass
class PhysicsEstimator:
    """Per-joint calibrated field models, inverted by least squares.

    Parameters
    ----------
    spec : SensingSpec
    units : dict
        1-based joint -> :class:`UnitCalibration`; joints without one use ``generic``.
    generic : UnitCalibration
    """

    spec: SensingSpec
    units: dict = field(default_factory=dict)
    generic: UnitCalibration = NOMINAL
    _grids: dict = field(default_factory=dict, repr=False)

    name = "physics"

    def unit(self, joint: int) -> UnitCalibration:
        return self.units.get(int(joint), self.generic)

    def _grid(self, joint: int):
        g = self._grids.get(joint)
        if g is None:
            r = np.linspace(0.0, GRID_BEND, 21)[1:]
            a = np.linspace(-np.pi, np.pi, 48, endpoint=False)
            rr, aa = np.meshgrid(r, a)
            q = np.vstack([[0.0, 0.0], np.column_stack([(rr * np.cos(aa)).ravel(),
                                                        (rr * np.sin(aa)).ravel()])])
            b = joint_field(self.spec, q, self.unit(joint))
            nb = np.linalg.norm(b, axis=1)
            g = self._grids[joint] = (q, b / nb[:, None], float(nb.min()))
        return g

    def weakest_field(self, joint: int) -> float:
        """The weakest field the model predicts over the grid's bends, T."""
        return self._grid(int(joint))[2]

    def estimate(self, fields, joints, *, max_iter: int = 8, describe=None) -> JointEstimates:
        """Estimate joint angles from debiased fields.

        Parameters
        ----------
        fields : ndarray, shape (n, 3)
            T, sensor axes.
        joints : ndarray of int, shape (n,)
            1-based joint of each reading.
        describe : callable, optional
            ``describe(i)`` names reading i in messages (e.g. ``Readings.describe``).

        Raises
        ------
        DataError
            For a field weaker than :data:`WEAK` × the model's weakest: the coil did not
            switch on, or the model is of another coil.
        """
        f = np.asarray(fields, float)
        joints = np.asarray(joints, int)
        if f.ndim != 2 or f.shape[1] != 3 or joints.shape != (f.shape[0],):
            raise ParameterError("fields must be (n, 3) and joints (n,)")
        n = f.shape[0]
        q0 = np.zeros((n, 2))
        for j in np.unique(joints):
            idx = np.flatnonzero(joints == j)
            gq, gb, weakest = self._grid(int(j))
            norm = np.linalg.norm(f[idx], axis=1)
            bad = np.flatnonzero(norm < WEAK * weakest)
            if bad.size:
                i = idx[bad[0]]
                name = describe(i) if describe else f"reading {i + 1}"
                raise DataError(f"{name}: the debiased field is {norm[bad[0]] * 1e6:.2f} µT, "
                                f"too weak for the model (its weakest is {weakest * 1e6:.1f} "
                                "µT): was the coil on, and is the model of this coil?")
            q0[idx] = gq[np.argmax((f[idx] / norm[:, None]) @ gb.T, axis=1)]
        q, cov = np.zeros((n, 2)), np.zeros((n, 2, 2))
        ok, nit = np.zeros(n, bool), 0
        for s in range(0, n, CHUNK):                 # pieces that stay in the cache
            sl = slice(s, s + CHUNK)
            q[sl], _, cov[sl], ok[sl], it = self._solve(joints[sl], f[sl], q0[sl], max_iter)
            nit = max(nit, it)
        theta, lam = angles_of(q)
        sigma = np.sqrt(np.clip(np.trace(cov, axis1=1, axis2=2), 0, None))
        msg = "converged" if ok.all() else f"{int((~ok).sum())} readings did not converge"
        return JointEstimates(joints.copy(), theta, lam, q, cov, sigma, ok, msg, nit,
                              self.name)

    def _statics(self, joints):
        """Per reading: the coil's axis and gain and the board's fixed reading matrix."""
        uniq, inv = np.unique(joints, return_inverse=True)
        axes = np.stack([coil_axis(self.unit(j)) for j in uniq])
        gains = np.array([self.unit(j).gain for j in uniq])
        reads = np.stack([sensor_pose(self.spec, self.unit(j), np.eye(3))[1] for j in uniq])
        return axes[inv], gains[inv], reads[inv]

    def _model(self, statics, x):
        axes, gains, reads = statics
        R = rotations(x[:, :2])
        p = R @ self.spec.sensor_point
        centre = np.array([0.0, 0.0, -self.spec.coil_below_joint])
        B = coil_field_at(self.spec.coil, centre, axes, p, gain=gains * np.exp(x[:, 2]))
        return np.einsum("mij,mkj,mk->mi", reads, R, B)

    def _solve(self, joints, f, q0, max_iter):
        statics = self._statics(joints)
        m = f.shape[0]
        x = np.column_stack([q0, np.zeros(m)])
        h = 1e-6
        w = np.array([1 / SIGMA_FIELD] * 3 + [1 / SCALE_SIGMA])
        done = np.zeros(m, bool)
        it = 0
        for it in range(1, max_iter + 1):
            b0 = self._model(statics, x)
            r = np.concatenate([b0 - f, x[:, 2:3]], axis=1) * w
            J = np.zeros((m, 4, 3))
            for a in range(3):
                dx = x.copy()
                dx[:, a] += h
                J[:, :3, a] = (self._model(statics, dx) - b0) / h
            J[:, 3, 2] = 1.0
            J *= w[None, :, None]
            JtJ = np.einsum("mka,mkb->mab", J, J)
            step = -np.linalg.solve(JtJ, np.einsum("mka,mk->ma", J, r)[..., None])[..., 0]
            # limit a step to 10° of tilt
            big = np.linalg.norm(step[:, :2], axis=1)
            step *= np.minimum(1.0, (10 * DEG) / np.maximum(big, 1e-300))[:, None]
            x = x + np.where(done[:, None], 0.0, step)
            done |= np.linalg.norm(step[:, :2], axis=1) < 1e-9
            if done.all():
                break
        cov = np.linalg.inv(JtJ)[:, :2, :2]
        return x[:, :2], x[:, 2], cov, done, it
