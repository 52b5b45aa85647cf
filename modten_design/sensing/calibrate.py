"""Per-unit calibration from a rig wobble: the physics model's parameters of one joint.

In the rig the lower segment stands upright and the joint is still at each waypoint, so the
accelerometer sees gravity and the magnetometer the coil.  One least-squares problem fits,
together, every waypoint's joint angles (and a field scale: the coil warms as it works) and
the unit's parameters (:class:`~modten_design.sensing.joint.UnitCalibration`): coil gain and
axis tilt, the board's mounting rotation, the magnetometer's soft iron, the rig's rest tilt.
Both sensors share the board, so the mounting rotation acts on both: the accelerometer alone
would take a crooked board for a bent joint; the coil's field, fixed to the lower segment,
tells them apart.  Weak Gaussian priors (:data:`PRIORS`) keep the problem well posed.

What it cannot see: the board's turn about the segment axis (``mount[2]``).  An upright rig
is symmetric about the vertical, and so is the coil's field about the lower axis: turning the
board by ψ reads like the joint turned to θ − ψ, broken only by the magnetometer's 3 mm
offset and the coil's small tilt.  The fit reports its posterior σ (close to the prior's): that
turn remains as an azimuth bias of the joint, a direction error of about λ·ψ.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DataError, ParameterError
from ..units import DEG
from .hardware import SensingSpec
from .joint import UnitCalibration, coordinates_of, joint_accel, joint_field
from .labels import gravity_labels

__all__ = ["UnitFit", "fit_unit", "PRIORS", "PARAM_NAMES", "unit_from_params"]

PARAM_NAMES = ("log_gain", "coil_tilt_x", "coil_tilt_y", "mount_x", "mount_y", "mount_z",
               "soft_xx", "soft_yy", "soft_xy", "soft_xz", "soft_yz", "rest_x", "rest_y")
#: 1-σ of the priors of the unit's parameters (SI, rad)
PRIORS = np.array([0.3, 3 * DEG, 3 * DEG, 3 * DEG, 3 * DEG, 2 * DEG, 0.05, 0.05, 0.05,
                   0.05, 0.05, 1 * DEG, 1 * DEG])
SCALE_PRIOR = 0.003         #: 1-σ of a waypoint's field scale beyond the drift
DRIFT_PRIOR = 0.05          #: 1-σ of the gain's linear drift over the wobble (heating)
SIGMA_FIELD = 0.1e-6        #: assumed noise of a debiased field (mean of ~10 samples), T
SIGMA_ACCEL = 0.01          #: assumed noise of a mean accelerometer reading, m/s²
MAX_RESIDUAL = 1.0e-6      #: a fit leaving more field residual (RMS, T) has failed
NU = len(PARAM_NAMES)


def params_from_unit(unit: UnitCalibration) -> np.ndarray:
    """The parameter vector (:data:`PARAM_NAMES`) of a calibration (inverse of
    :func:`unit_from_params`; the soft iron's trace goes into the gain)."""
    S = np.asarray(unit.soft_iron, float)
    scale = np.trace(S) / 3.0
    E = S / scale - np.eye(3)
    return np.concatenate([[np.log(unit.gain * scale)], unit.coil_tilt, unit.mount,
                           [E[0, 0], E[1, 1], E[0, 1], E[0, 2], E[1, 2]], unit.rest_tilt])


def unit_from_params(x) -> UnitCalibration:
    """The calibration of a parameter vector in :data:`PARAM_NAMES`' order."""
    x = np.asarray(x, float)
    xx, yy, xy, xz, yz = x[6:11]
    S = np.eye(3) + np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, -xx - yy]])
    return UnitCalibration(gain=float(np.exp(x[0])), coil_tilt=x[1:3].copy(),
                           mount=x[3:6].copy(), soft_iron=S, rest_tilt=x[11:13].copy())


@dataclass(frozen=True)
class UnitFit:
    """The calibration of one joint's unit pair (scipy-style result).

    Attributes
    ----------
    joint : int
        1-based.
    unit : UnitCalibration
    sigma : dict
        Posterior 1-σ of each parameter (:data:`PARAM_NAMES`), SI/rad.
    q : ndarray, shape (m, 2)
        The waypoints' fitted tilt coordinates, rad.
    label_shift_deg : float
        RMS angle between the raw gravity labels and the fitted joint directions, deg (the
        crooked board and rig, seen by the fit).
    rms_field : float
        RMS field residual, T.
    success : bool
    message : str
    nit : int
    """

    joint: int
    unit: UnitCalibration
    sigma: dict
    q: np.ndarray
    label_shift_deg: float
    rms_field: float
    success: bool
    message: str
    nit: int

    def __repr__(self):
        s = self.sigma
        return (f"UnitFit(joint {self.joint}, {self.unit!r}, field residual "
                f"{self.rms_field * 1e6:.2f} µT RMS, labels moved {self.label_shift_deg:.2f}° "
                f"RMS, mount turn σ {s['mount_z'] / DEG:.2f}° (unobservable: prior "
                f"{PRIORS[5] / DEG:.1f}°), success={self.success})")


def fit_unit(spec: SensingSpec, field, accel, t=None, *, joint: int = 1,
             label_method: str = "exact", rig_tilt=None, rig_sigma: float = 0.05 * DEG,
             start: "UnitFit | None" = None, max_nfev: int = 200) -> UnitFit:
    """Fit one unit pair's calibration from its rig wobble.

    Parameters
    ----------
    spec : SensingSpec
    field : ndarray, shape (m, 3)
        Debiased fields of the waypoints, T (sensor axes).
    accel : ndarray, shape (m, 3)
        Mean accelerometer readings, m/s².
    t : ndarray, shape (m,), optional
        Times of the readings, s: the coil's gain may drift linearly over them (heating).
    joint : int
        The joint (for messages and the result).
    label_method : {"exact", "published"}
        How the starting angles are read from gravity (the fit moves them).
    start : UnitFit, optional
        A previous fit of the same wobble to start from (its angles and parameters).
    rig_tilt : ndarray, shape (2,), optional
        The rig's rest tilt (rotation vector x, y), rad, known to ``rig_sigma``: a rig tilted
        on purpose (a wedge) makes the board's turn about its axis observable, since gravity
        is then no longer along the coil's axis.  Without it the rig stands upright (prior
        :data:`PRIORS`).  :func:`~modten_design.sensing.model.fit_model` takes it from the mean of
        every unit's first fit in the same rig: the rig's tilt trades against the coil's, and
        one rig shared by many units pins it down.

    Raises
    ------
    DataError
        With fewer than 8 waypoints (13 unit parameters need more than a handful).
    """
    field = np.asarray(field, float)
    accel = np.asarray(accel, float)
    m = field.shape[0]
    if m < 8:
        raise DataError(f"joint {joint}: a calibration needs at least 8 waypoints, got {m}")
    if field.shape != (m, 3) or accel.shape != (m, 3):
        raise ParameterError("field and accel must both have shape (m, 3)")
    if rig_tilt is not None and np.linalg.norm(rig_tilt) > 1 * DEG:
        th, la = corrected_labels(spec, UnitCalibration(rest_tilt=np.asarray(rig_tilt, float)),
                                  accel)
    else:
        th, la = gravity_labels(accel, spec, method=label_method)
    q0 = coordinates_of(th, la)
    g = float(np.median(np.linalg.norm(accel, axis=1)))

    centre, priors = np.zeros(NU), PRIORS.copy()
    if rig_tilt is not None:
        centre[11:13] = np.asarray(rig_tilt, float)
        priors[11:13] = rig_sigma
    t = np.zeros(m) if t is None else np.asarray(t, float)
    span = max(float(np.ptp(t)), 1e-9)
    tau = (t - t.mean()) / span                  # −½ … ½ over the wobble

    def unpack(x):
        ls = x[NU + 2 * m:NU + 3 * m] + x[-1] * tau
        return unit_from_params(x[:NU]), x[NU:NU + 2 * m].reshape(m, 2), ls

    def residuals(x):
        cal, q, ls = unpack(x)
        rm = (joint_field(spec, q, cal, gain=np.exp(ls)) - field) / SIGMA_FIELD
        ra = (joint_accel(spec, q, cal, g=g) - accel) / SIGMA_ACCEL
        return np.concatenate([rm.ravel(), ra.ravel(), (x[:NU] - centre) / priors,
                               x[NU + 2 * m:NU + 3 * m] / SCALE_PRIOR, x[-1:] / DRIFT_PRIOR])

    n_res = 6 * m + NU + m + 1
    n_x = NU + 3 * m + 1
    # scipy's optimiser only where a fit runs: `modten sense` and the package's sensing
    # import (0.4 s of scipy.optimize) do not need it until then
    from scipy.optimize import least_squares
    from scipy.sparse import lil_matrix
    sp = lil_matrix((n_res, n_x), dtype=int)
    for k in range(m):
        rows = list(range(3 * k, 3 * k + 3)) + list(range(3 * m + 3 * k, 3 * m + 3 * k + 3))
        for r in rows:
            sp[r, NU + 2 * k] = sp[r, NU + 2 * k + 1] = 1
            sp[r, :NU] = 1
        for r in range(3 * k, 3 * k + 3):
            sp[r, NU + 2 * m + k] = 1
            sp[r, n_x - 1] = 1
        sp[6 * m + NU + k, NU + 2 * m + k] = 1
    for i in range(NU):
        sp[6 * m + i, i] = 1
    sp[n_res - 1, n_x - 1] = 1
    x0 = np.concatenate([centre, q0.ravel(), np.zeros(m + 1)])
    if start is not None and start.q.shape == (m, 2):
        x0[:NU] = params_from_unit(start.unit)
        x0[11:13] = centre[11:13]
        x0[NU:NU + 2 * m] = start.q.ravel()
    x_scale = np.concatenate([priors, np.full(2 * m, 1 * DEG), np.full(m, SCALE_PRIOR),
                              [DRIFT_PRIOR]])
    sol = least_squares(residuals, x0, jac_sparsity=sp.tocsr(), x_scale=x_scale,
                        max_nfev=max_nfev, xtol=1e-6, ftol=1e-6)
    cal, q, _ = unpack(sol.x)
    J = sol.jac.toarray() if hasattr(sol.jac, "toarray") else np.asarray(sol.jac)
    dof = max(n_res - n_x, 1)
    chi2 = float(np.sum(sol.fun[:6 * m] ** 2)) / dof
    try:
        cov = np.linalg.inv(J.T @ J) * max(chi2, 1.0)
        sig = np.sqrt(np.clip(np.diag(cov)[:NU], 0, None))
    except np.linalg.LinAlgError:
        sig = np.full(NU, np.nan)
    # how far the fit moved the gravity labels (the crooked board and rig)
    d_lab = np.stack([np.sin(la) * np.cos(th), np.sin(la) * np.sin(th), np.cos(la)], -1)
    from .joint import rotations
    d_fit = rotations(q)[..., :, 2]
    shift = np.degrees(np.sqrt(np.mean(np.arccos(np.clip(np.sum(d_lab * d_fit, -1), -1, 1))
                                       ** 2)))
    rms = float(np.sqrt(np.mean((sol.fun[:3 * m] * SIGMA_FIELD) ** 2)))
    ok = bool(sol.success) and sol.status > 0
    message = str(sol.message)
    if rms > MAX_RESIDUAL:
        ok = False
        message = (f"the model does not explain this wobble: field residual {rms * 1e6:.2f} µT "
                   f"RMS (noise ~{SIGMA_FIELD * 1e6:.1f} µT): another coil, a loose board, or "
                   "a wrong rig tilt")
    return UnitFit(int(joint), cal, dict(zip(PARAM_NAMES, sig.tolist())), q, float(shift),
                   rms, ok, message, int(sol.nfev))


def corrected_labels(spec: SensingSpec, unit: UnitCalibration, accel, *, iterations: int = 10):
    """Gravity labels with a unit's fitted board mounting and rig tilt removed.

    Solves ``joint_accel(q, unit) = accel`` for each reading's tilt coordinates by
    Gauss–Newton from the exact labels (the board's turn about the axis, which the fit does
    not see, stays in).  Returns (θ, λ), rad, shape (m,).
    """
    from .joint import angles_of
    from .simulate import random_tilts
    a = np.asarray(accel, float)
    g = np.linalg.norm(a, axis=1)
    # start: the nearest of a grid of bends up to 70° (in a tilted rig the upright labels
    # are tens of degrees off)
    grid = np.vstack([np.zeros((1, 2)), random_tilts(4000, 70 * DEG,
                                                     np.random.default_rng(0))])
    ga = joint_accel(spec, grid, unit, g=1.0)
    q = grid[np.argmax((a / g[:, None]) @ ga.T, axis=1)]
    h = 1e-7
    for _ in range(iterations):
        r = joint_accel(spec, q, unit, g=1.0) - a / g[:, None]
        J = np.stack([(joint_accel(spec, q + h * e, unit, g=1.0)
                       - joint_accel(spec, q, unit, g=1.0)) / h
                      for e in np.eye(2)], axis=-1)
        step = np.linalg.solve(np.einsum("mka,mkb->mab", J, J),
                               np.einsum("mka,mk->ma", J, r)[..., None])[..., 0]
        q = q - step
    return angles_of(q)
