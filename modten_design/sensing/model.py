"""The fitted sensing model: both estimators, the hardware they belong to, and the model file.

:func:`fit_model` calibrates every joint found in the training and calibration sets (the
physics estimator), trains the MLP on the training set (the learned estimator) and corrects
it per joint on the calibration sets, then scores both on held-out waypoints of the
calibration sets against their gravity labels; the better one is the default.  The JSON file
keeps the coil design: a model is refused for a robot with another coil.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..conventions import direction
from ..errors import DataError, ParameterError
from ..files import atomic_write, load_json
from .calibrate import corrected_labels, fit_unit
from .data import Readings
from .hardware import SensingSpec, sensing_from_dict
from .joint import UnitCalibration
from .labels import LABEL_METHODS, gravity_labels
from .learned import LearnedEstimator
from .physics_estimator import PhysicsEstimator

__all__ = ["SensingModel", "fit_model", "load_model", "FORMAT"]

FORMAT = "modten-sensing-model"
VERSION = 1
HOLDOUT = 0.15          #: share of each calibration wobble's waypoints kept for scoring


@dataclass
class SensingModel:
    """Fitted estimators of a robot's joints (scipy-style: ``success``, ``message``).

    Attributes
    ----------
    spec : SensingSpec
    physics : PhysicsEstimator
    learned : LearnedEstimator or None
    default : str
        "physics" or "learned": the better on the held-out waypoints.
    label_method : str
    scores : dict
        estimator -> held-out direction RMS against the gravity labels with each board's
        fitted tilt removed (:func:`~modten_design.sensing.calibrate.corrected_labels`), deg.
    fits : dict
        joint -> summary of its calibration (label shift, residual, mount turn σ).
    success : bool
    message : str
    """

    spec: SensingSpec
    physics: PhysicsEstimator
    learned: LearnedEstimator | None = None
    default: str = "physics"
    label_method: str = "exact"
    scores: dict = field(default_factory=dict)
    fits: dict = field(default_factory=dict)
    success: bool = True
    message: str = ""

    def estimator(self, name: str | None = None):
        name = name or self.default
        if name == "physics":
            return self.physics
        if name == "learned":
            if self.learned is None:
                raise ParameterError("this model has no learned estimator (fitted with "
                                     "--no-learned)")
            return self.learned
        raise ParameterError(f"estimator must be physics or learned, got {name!r}")

    def estimate(self, readings: Readings, estimator: str | None = None, *,
                 method: str = "newton"):
        """Joint estimates of ``readings`` by the default (or the named) estimator;
        ``method`` is the physics estimator's ("newton" or "table")."""
        est = self.estimator(estimator)
        if est is self.physics:
            return est.estimate(readings.field, readings.joint, method=method,
                                describe=readings.describe)
        return est.estimate(readings.field, readings.joint, describe=readings.describe)

    def check_hardware(self, spec: SensingSpec, source: str) -> None:
        """Refuse a robot whose coil is not the model's."""
        if spec.coil.design_key() != self.spec.coil.design_key() or not np.allclose(
                spec.sensor_point, self.spec.sensor_point, atol=1e-6) or \
                abs(spec.coil_below_joint - self.spec.coil_below_joint) > 1e-6:
            raise ParameterError(f"{source}: the model was fitted for another coil design or "
                                 f"placement ({self.spec!r}); the robot has {spec!r}")

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "sensing": self.spec.to_file_dict(),
                "default": self.default, "label_method": self.label_method,
                "scores_deg": self.scores, "fits": self.fits,
                "physics": {"generic": self.physics.generic.to_dict(),
                            "units": {str(j): u.to_dict()
                                      for j, u in sorted(self.physics.units.items())}},
                "learned": None if self.learned is None else self.learned.to_dict()}

    def save(self, path, *, force: bool = False) -> Path:
        return atomic_write(path, json.dumps(self.to_dict(), indent=1) + "\n", force=force)

    def __repr__(self):
        s = ", ".join(f"{k} {v:.2f}°" for k, v in self.scores.items())
        return (f"SensingModel(joints {sorted(self.physics.units)}, default {self.default}, "
                f"held-out direction RMS: {s or 'not scored'})")


def load_model(path) -> SensingModel:
    """Read a model file; a DataError names the file and what is wrong."""
    d = load_json(path, "sensing model file")
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise DataError(f"not a sensing model (format {FORMAT!r} expected)", path=path)
    if d.get("version") != VERSION:
        raise DataError(f"model version {d.get('version')!r}; this version reads {VERSION}",
                        path=path)
    try:
        spec = sensing_from_dict(d["sensing"], source=str(path))
        ph = d["physics"]
        physics = PhysicsEstimator(spec, {int(j): UnitCalibration.from_dict(u)
                                          for j, u in ph["units"].items()},
                                   UnitCalibration.from_dict(ph["generic"]))
        learned = None if d.get("learned") is None else LearnedEstimator.from_dict(
            d["learned"])
        default = d["default"]
        if default not in ("physics", "learned") or (default == "learned" and not learned):
            raise ValueError(f"default estimator {default!r}")
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise DataError(f"a malformed sensing model ({type(exc).__name__}: {exc})",
                        path=path) from None
    return SensingModel(spec, physics, learned, default, d.get("label_method", "exact"),
                        d.get("scores_deg", {}), d.get("fits", {}))


def _split(n: int, rng):
    k = max(1, int(round(HOLDOUT * n))) if n >= 10 else 0
    idx = rng.permutation(n)
    return np.sort(idx[k:]), np.sort(idx[:k])


def fit_model(spec: SensingSpec, train: Readings, cal: Readings | None = None, *,
              label_method: str = "exact", learned: bool = True, rig_pass: bool = True,
              rig_tilt=None, seed: int = 0, **mlp_options) -> SensingModel:
    """Fit both estimators from rig sets.

    Parameters
    ----------
    spec : SensingSpec
    train : Readings
        The training wobble (the published approach: one joint's pair, many waypoints).
    cal : Readings, optional
        Each joint's short calibration wobble (per-unit calibration and the MLP's
        per-joint correction).
    label_method : {"exact", "published"}
        How gravity becomes labels.
    learned : bool
        Also train the MLP.
    rig_pass : bool
        With three or more units from the same rig, fit the rig's tilt once from all of them
        and refit each unit with it (twice the work, about half the calibration error).
    rig_tilt : ndarray, shape (2,), optional
        A rig tilted on purpose: the lower segment's rotation vector (x, y) from upright,
        rad, known to about 1°.  Gravity then no longer lies along the coil's axis and the
        boards' turn about their axes becomes observable (60°: to ~0.1°).  None: upright, as
        published.
    """
    if label_method not in LABEL_METHODS:
        raise ParameterError(f"label_method must be one of {LABEL_METHODS}, got "
                             f"{label_method!r}")
    rng = np.random.default_rng(seed)
    sets = [train] + ([cal] if cal is not None else [])
    jobs = []                                      # (readings, joint, fit rows, held rows)
    for readings in sets:
        for j in readings.joints:
            if j in {job[1] for job in jobs}:
                continue
            sel = np.flatnonzero(readings.joint == j)
            fit_idx, hold_idx = _split(sel.size, rng)
            jobs.append((readings, j, sel[fit_idx], sel[hold_idx]))
    # one rig for all units: its tilt is the mean of the units' first fits (each alone
    # trades it against its coil's tilt), then every unit is fitted again with it held
    nominal = None if rig_tilt is None else np.asarray(rig_tilt, float)
    held_tilt, sigma = nominal, 1.0 * np.pi / 180
    firsts = {}
    if rig_pass and len(jobs) >= 3:
        for k, (rd, j, rows, _) in enumerate(jobs):
            r = rd.where(rows)
            firsts[k] = fit_unit(spec, r.field, r.accel, r.t, joint=j,
                                 label_method=label_method, rig_tilt=nominal,
                                 rig_sigma=sigma)
        held_tilt = np.mean([f.unit.rest_tilt for f in firsts.values()], axis=0)
        sigma = 0.05 * np.pi / 180
    units, fits, held = {}, {}, []
    for k, (readings, j, fit_rows, hold_rows) in enumerate(jobs):
        r = readings.where(fit_rows)
        fit = fit_unit(spec, r.field, r.accel, r.t, joint=j, label_method=label_method,
                       rig_tilt=held_tilt, rig_sigma=sigma, start=firsts.get(k))
        if not fit.success:
            raise DataError(f"joint {j}: the calibration did not converge ({fit.message})",
                            path=readings.source)
        units[j] = fit.unit
        fits[str(j)] = {"label_shift_deg": round(fit.label_shift_deg, 3),
                        "field_rms_ut": round(fit.rms_field * 1e6, 3),
                        "mount_turn_sigma_deg": round(float(np.degrees(
                            fit.sigma["mount_z"])), 2),
                        "waypoints": int(fit_rows.size)}
        if hold_rows.size:
            held.append(readings.where(hold_rows))
    generic = UnitCalibration(gain=float(np.exp(np.mean([np.log(u.gain)
                                                         for u in units.values()]))))
    physics = PhysicsEstimator(spec, units, generic)
    net = None
    def labels(accel):
        if nominal is None:
            return gravity_labels(accel, spec, method=label_method)
        return corrected_labels(spec, UnitCalibration(rest_tilt=nominal), accel)

    if learned:
        th, la = labels(train.accel)
        net = LearnedEstimator.fit(train.field, direction(th, la), seed=seed, **mlp_options)
        if cal is not None:
            for j in cal.joints:
                sel = cal.joint == j
                th, la = labels(cal.accel[sel])
                net.fit_correction(j, cal.field[sel], direction(th, la))
    scores = {}
    if held:
        field_h = np.vstack([h.field for h in held])
        joint_h = np.concatenate([h.joint for h in held])
        # the held-out labels without each board's fitted tilt (the raw labels carry it: the
        # physics fit sees it, the MLP would learn it)
        truth = np.vstack([direction(*corrected_labels(spec, units[int(h.joint[0])],
                                                       h.accel)) for h in held])
        for est in (physics, net):
            if est is None:
                continue
            e = est.estimate(field_h, joint_h)
            c = np.clip(np.sum(direction(e.theta, e.lam) * truth, axis=1), -1, 1)
            scores[est.name] = float(np.degrees(np.sqrt(np.mean(np.arccos(c) ** 2))))
    default = min(scores, key=scores.get) if scores else "physics"
    return SensingModel(spec, physics, net, default, label_method, scores, fits, True,
                        f"calibrated joints {sorted(units)}; default {default}")
