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
TABLE_STEP = 0.5 * DEG    #: spacing of the table of method="table"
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

    def _table(self, joint: int):
        """A fine table of the unit's field and its Jacobian over the tilt coordinates
        (built on first use, :data:`TABLE_STEP` spacing)."""
        key = ("table", joint)
        t = self._grids.get(key)
        if t is None:
            k = int(np.ceil(GRID_BEND / TABLE_STEP))
            x = np.arange(-k, k + 1) * TABLE_STEP
            qx, qy = np.meshgrid(x, x)
            q = np.column_stack([qx.ravel(), qy.ravel()])
            q = q[np.hypot(q[:, 0], q[:, 1]) <= GRID_BEND]
            unit = self.unit(joint)
            b = joint_field(self.spec, q, unit)
            h = 1e-6
            J = np.stack([(joint_field(self.spec, q + h * e, unit) - b) / h
                          for e in np.eye(2)], axis=-1)
            t = self._grids[key] = (q, b, J)
        return t

    def _tables(self, joints: tuple):
        """The tables of ``joints`` stacked, with one k-d tree over (normalised field,
        joint × 10): a query finds the nearest point of the reading's own joint."""
        key = ("tables", joints)
        t = self._grids.get(key)
        if t is None:
            from scipy.spatial import cKDTree
            parts = [self._table(j) for j in joints]
            q = np.vstack([p[0] for p in parts])
            b = np.vstack([p[1] for p in parts])
            J = np.vstack([p[2] for p in parts])
            tag = np.concatenate([np.full(len(p[0]), 10.0 * j) for p, j in zip(parts, joints)])
            nb = b / np.linalg.norm(b, axis=1, keepdims=True)
            t = self._grids[key] = (q, b, J, cKDTree(np.column_stack([nb, tag])))
        return t

    def _table_step(self, joints, f):
        """Per reading: the nearest table point by field direction, then one linear
        least-squares step in (δq, s) with the scale's prior."""
        tq, tb, tJ, tree = self._tables(tuple(int(j) for j in np.unique(joints)))
        fn = f / np.linalg.norm(f, axis=1, keepdims=True)
        _, near = tree.query(np.column_stack([fn, 10.0 * joints]))
        b, J = tb[near], tJ[near]
        n = f.shape[0]
        w = np.array([1 / SIGMA_FIELD] * 3 + [1 / SCALE_SIGMA])
        # f ≈ (1 + s)(b + J δq) ≈ b + s b + J δq: unknowns (δq, s), prior s ~ 0
        A = np.zeros((n, 4, 3))
        A[:, :3, :2] = J
        A[:, :3, 2] = b
        A[:, 3, 2] = 1.0
        r = np.zeros((n, 4))
        r[:, :3] = f - b
        A *= w[None, :, None]
        r *= w[None, :]
        AtA = np.einsum("mka,mkb->mab", A, A)
        x = np.linalg.solve(AtA, np.einsum("mka,mk->ma", A, r)[..., None])[..., 0]
        return tq[near] + x[:, :2], np.linalg.inv(AtA)[:, :2, :2]

    def weakest_field(self, joint: int) -> float:
        """The weakest field the model predicts over the grid's bends, T."""
        return self._grid(int(joint))[2]

    def estimate(self, fields, joints, *, method: str = "newton", max_iter: int = 8,
                 describe=None) -> JointEstimates:
        """Estimate joint angles from debiased fields.

        Parameters
        ----------
        fields : ndarray, shape (n, 3)
            T, sensor axes.
        joints : ndarray of int, shape (n,)
            1-based joint of each reading.
        method : {"newton", "table"}
            Gauss–Newton on the field model (default), or one linear step from the nearest
            point of a precomputed 0.5° table of the field and its Jacobian (built on first
            use; a live robot's one reading at a time; agrees with "newton" to ~0.01°).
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
        if method not in ("newton", "table"):
            raise ParameterError(f"method must be newton or table, got {method!r}")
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
            if method == "newton":
                q0[idx] = gq[np.argmax((f[idx] / norm[:, None]) @ gb.T, axis=1)]
        q, cov = np.zeros((n, 2)), np.zeros((n, 2, 2))
        ok, nit = np.zeros(n, bool), 0
        if method == "table":
            q, cov = self._table_step(joints, f)
            ok[:] = np.linalg.norm(q, axis=1) <= GRID_BEND
            nit = 1
        for s in range(0, n if method == "newton" else 0, CHUNK):                 # pieces that stay in the cache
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
