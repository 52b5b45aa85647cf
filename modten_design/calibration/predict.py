"""How well a robot file predicts measured poses: :func:`predict`, :class:`Prediction`,
:class:`FitRMSE`.

A calibration is judged on poses it never saw: ``predict(robot, measurements)`` solves every
pose of the set on the robot as written (its tendon zeros and pretensions, base frame and
marker offsets included) and compares the predicted markers with the measured ones:

* **unaligned** RMSE: the root-mean-square 3-D distance between predicted and measured
  marker positions;
* **mean-offset aligned** RMSE: the same after subtracting, per marker, the mean error over
  all poses (what remains when a constant frame offset is forgiven; the usual figure of
  motion-capture validations);
* per pose and marker, measured, predicted and the error, as rows for a CSV
  (:meth:`Prediction.write_csv`) and the measured-vs-predicted plot
  (:func:`modten_design.plotting.plot_prediction`).

Joint-angle measurements give the angle RMSE between predicted and measured directions.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..units import DEG, MM

__all__ = ["FitRMSE", "Prediction", "predict", "prediction_from", "rmse_of", "marker_table",
           "format_rmse"]


def format_rmse(pos, ang) -> str:
    parts = []
    if math.isfinite(pos):
        parts.append(f"{pos / MM:.2f} mm")
    if math.isfinite(ang):
        parts.append(f"{ang / DEG:.2f}°")
    return " / ".join(parts) or "n/a"


@dataclass(frozen=True)
class FitRMSE:
    """Root-mean-square errors of predicted against measured shapes.

    ``position`` m: the RMS 3-D distance over the markers; ``angle`` rad, the angle between
    predicted and measured joint directions; ``aligned`` m: ``position`` after removing
    each marker's mean error; ``per_pose`` name -> (position, angle); NaN where a pose has no
    such data (or, in a cross-validation, no prediction).
    """

    position: float
    angle: float
    per_pose: dict
    aligned: float = float("nan")

    def __repr__(self) -> str:
        al = f", aligned {self.aligned / MM:.2f} mm" if math.isfinite(self.aligned) else ""
        return f"FitRMSE({format_rmse(self.position, self.angle)}{al})"


def marker_table(ms, errs) -> list:
    """Rows (pose, marker key, measured (3,), error (3,)) of the poses with errors."""
    from .engine import marker_key
    rows = []
    for pose, e in zip(ms.poses, errs):
        if e is None:
            continue
        for k, mk in enumerate(pose.markers):
            rows.append((pose.name, marker_key(mk), np.asarray(mk.position, float),
                         np.asarray(e[3 * k:3 * k + 3], float)))
    return rows


def rmse_of(ms, errs, angs) -> FitRMSE:
    """FitRMSE of per-pose marker errors (3 per marker, m) and angle errors (rad); None
    entries (no prediction) are left out and reported NaN."""
    per = {}
    d2, nd, a2, na = 0.0, 0, 0.0, 0
    by_marker = {}
    for pose, e, a in zip(ms.poses, errs, angs):
        if e is None:
            per[pose.name] = (math.nan, math.nan)
            continue
        e = np.asarray(e, float).reshape(-1, 3)
        a = np.asarray(a, float).ravel()
        pd = float(np.sqrt(np.mean(np.sum(e ** 2, axis=1)))) if len(e) else math.nan
        pa = float(np.sqrt(np.mean(a ** 2))) if len(a) else math.nan
        per[pose.name] = (pd, pa)
        d2 += float(np.sum(e ** 2))
        nd += len(e)
        a2 += float(np.sum(a ** 2))
        na += len(a)
        for k, mk in enumerate(pose.markers):
            from .engine import marker_key
            by_marker.setdefault(marker_key(mk), []).append(e[k])
    aligned = math.nan
    if nd:
        tot = 0.0
        for vals in by_marker.values():
            v = np.array(vals)
            tot += float(np.sum((v - v.mean(axis=0)) ** 2))
        aligned = math.sqrt(tot / nd)
    return FitRMSE(math.sqrt(d2 / nd) if nd else math.nan,
                   math.sqrt(a2 / na) if na else math.nan, per, aligned)


@dataclass(frozen=True, eq=False)
class Prediction:
    """The result of :func:`predict` (scipy-style).

    Attributes
    ----------
    success : bool
        Every pose has an equilibrium.
    message : str
    rmse : FitRMSE
        ``rmse.position`` unaligned, ``rmse.aligned`` mean-offset aligned (m).
    offset : dict marker -> (3,) m
        Each marker's mean error (predicted − measured) over the poses.
    rows : list of (pose, marker, measured (3,) m, error (3,) m)
    robot, measurements
    """

    success: bool
    message: str
    rmse: FitRMSE
    offset: dict
    rows: list = field(repr=False)
    robot: object = field(default=None, repr=False)
    measurements: object = field(default=None, repr=False)

    def __repr__(self) -> str:
        return (f"Prediction({len(self.rows)} markers in {self.measurements.n_poses} poses: "
                f"RMSE {format_rmse(self.rmse.position, self.rmse.angle)}, aligned "
                f"{self.rmse.aligned / MM:.2f} mm)")

    def csv_text(self) -> str:
        """One row per pose and marker: measured, predicted and error, mm."""
        lines = ["pose,marker,measured_x_mm,measured_y_mm,measured_z_mm,predicted_x_mm,"
                 "predicted_y_mm,predicted_z_mm,error_mm"]
        for name, key, x, e in self.rows:
            pred = x + e
            cells = [_csv(name), _csv(key)] + [f"{v / MM:.6f}" for v in (*x, *pred)] + \
                [f"{np.linalg.norm(e) / MM:.6f}"]
            lines.append(",".join(cells))
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        r = self.rmse
        return {"success": self.success, "message": self.message,
                "rmse_mm": r.position / MM, "rmse_aligned_mm": r.aligned / MM,
                "rmse_angle_deg": r.angle / DEG,
                "offset_mm": {k: (np.asarray(v) / MM).tolist() for k, v in self.offset.items()},
                "poses": self.measurements.n_poses, "markers": len(self.rows)}


def _csv(text) -> str:
    text = str(text)
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text


def predict(robot, measurements, *, compiled="auto") -> Prediction:
    """Predict every pose of ``measurements`` on ``robot`` as written and compare.

    Parameters
    ----------
    robot : Robot
        E.g. a calibrated robot file (:func:`~modten_design.robot.load_robot`): its tendon
        zeros and pretensions, ``[base_frame]`` and ``[[marker]]`` offsets apply.
    measurements : MeasurementSet or path
    compiled : "auto", True or False

    Returns
    -------
    Prediction
    """
    from .engine import BatchProblem
    from .measurements import MeasurementSet, check_measurements, load_measurements

    if not isinstance(measurements, MeasurementSet):
        measurements = load_measurements(measurements)
    ms = check_measurements(measurements, robot)
    bp = BatchProblem(robot, ms, (), compiled=compiled if compiled != "auto" or
                      ms.n_poses <= 200 else True)
    _, _, errs, angs = bp.evaluate(np.zeros(0), jac=False)   # ConvergenceError names a pose
    return prediction_from(robot, ms, errs, angs)


def prediction_from(robot, ms, errs, angs) -> Prediction:
    """The :class:`Prediction` of per-pose marker and angle errors (None: no prediction)."""
    rows = marker_table(ms, errs)
    off = {}
    for _, key, _, e in rows:
        off.setdefault(key, []).append(e)
    offset = {k: np.mean(v, axis=0) for k, v in off.items()}
    missing = sum(e is None for e in errs)
    msg = f"predicted {ms.n_poses - missing} of {ms.n_poses} poses"
    return Prediction(missing == 0, msg, rmse_of(ms, errs, angs), offset, rows, robot, ms)
