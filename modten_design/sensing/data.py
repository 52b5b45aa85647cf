"""Sensor data sets (CSV): one row per magnetometer sample, grouped into readings.

Columns (``docs/sensing.md``)::

    run,waypoint,joint,phase,sample,t_s,mag_x_ut,mag_y_ut,mag_z_ut,acc_x_ms2,acc_y_ms2,acc_z_ms2

``phase`` is ``off`` (all coils off: the ambient bias) or ``on`` (joint ``joint``'s coil on);
mag in µT, acc in m/s² (specific force, +g when upright), both in the sensor axes.  A reading
is one (run, waypoint, joint): the mean of its ``on`` samples minus the mean of its ``off``
samples (the debiased field), and the mean accelerometer over both phases.
"""
from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..files import atomic_write, read_text

__all__ = ["COLUMNS", "EST_COLUMNS", "Readings", "read_samples", "samples_csv",
           "write_samples", "estimates_csv"]

COLUMNS = ("run", "waypoint", "joint", "phase", "sample", "t_s", "mag_x_ut", "mag_y_ut",
           "mag_z_ut", "acc_x_ms2", "acc_y_ms2", "acc_z_ms2")
EST_COLUMNS = ("run", "waypoint", "joint", "theta_deg", "lambda_deg")
TIP_COLUMNS = ("tip_x_mm", "tip_y_mm", "tip_z_mm")
_INTS = ("run", "waypoint", "joint", "sample")
UT = 1e-6


@dataclass(frozen=True)
class Readings:
    """Readings of a data set, one per (run, waypoint, joint), sorted by them (SI).

    Attributes
    ----------
    run, waypoint, joint : ndarray of int, shape (n,)
        As in the file (1-based joints).
    field : ndarray, shape (n, 3)
        Debiased field (mean on − mean off), T, sensor axes.
    ambient : ndarray, shape (n, 3)
        Mean coil-off field, T.
    accel : ndarray, shape (n, 3)
        Mean accelerometer reading, m/s².
    t : ndarray, shape (n,)
        Time of the first ``on`` sample, s.
    source : str
    """

    run: np.ndarray
    waypoint: np.ndarray
    joint: np.ndarray
    field: np.ndarray
    ambient: np.ndarray
    accel: np.ndarray
    t: np.ndarray
    source: str = ""

    def __len__(self):
        return int(self.run.size)

    @property
    def joints(self) -> tuple:
        """The 1-based joints present."""
        return tuple(int(j) for j in np.unique(self.joint))

    def where(self, mask) -> "Readings":
        """The readings where ``mask`` holds."""
        m = np.asarray(mask)
        return Readings(self.run[m], self.waypoint[m], self.joint[m], self.field[m],
                        self.ambient[m], self.accel[m], self.t[m], self.source)

    def describe(self, i: int) -> str:
        return f"run {self.run[i]}, waypoint {self.waypoint[i]}, joint {self.joint[i]}"

    def __repr__(self):
        return (f"Readings({len(self)} readings of joints {list(self.joints)} from "
                f"{self.source or 'memory'})")


def read_samples(path, *, mag_range: float = 4900e-6) -> Readings:
    """Read a sensor data set and group it into readings.

    Parameters
    ----------
    path : path
    mag_range : float
        Magnetometer full scale, T: a component at or beyond it is saturated.

    Raises
    ------
    DataError
        Naming the file and line (and column) of the first bad entry: a missing or unknown
        column, a non-numeric, NaN or saturated value, a phase other than off/on, a joint < 1,
        a reading without an ``off`` or an ``on`` phase, no data.
    """
    path = Path(path)
    text = read_text(path, "sensor data file")
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines())
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise DataError(f"no header and no data (expected columns {','.join(COLUMNS)})",
                        path=path)
    hline, header = lines[0]
    names = [h.strip() for h in header.split(",")]
    missing = [c for c in COLUMNS if c not in names]
    unknown = [c for c in names if c not in COLUMNS]
    if missing or unknown or len(set(names)) != len(names):
        what = (f"missing column(s) {', '.join(missing)}" if missing else
                f"unknown column(s) {', '.join(unknown)}" if unknown else "a repeated column")
        raise DataError(f"{what}; expected {','.join(COLUMNS)}", path=path, line=hline)
    idx = {c: names.index(c) for c in COLUMNS}
    n = len(lines) - 1
    if n == 0:
        raise DataError("a header but no samples", path=path)
    ints = np.zeros((n, 4), dtype=np.int64)
    vals = np.zeros((n, 7))
    phase = np.zeros(n, dtype=bool)                 # True: on
    lim = mag_range / UT
    for k, (lineno, ln) in enumerate(lines[1:]):
        cells = [c.strip() for c in ln.split(",")]
        if len(cells) != len(names):
            raise DataError(f"{len(cells)} values, the header has {len(names)}", path=path,
                            line=lineno)
        for j, c in enumerate(_INTS):
            try:
                ints[k, j] = int(cells[idx[c]])
            except ValueError:
                raise DataError(f"must be an integer, got {cells[idx[c]]!r}", path=path,
                                line=lineno, column=c) from None
        if ints[k, 2] < 1:
            raise DataError(f"joints count from 1, got {ints[k, 2]}", path=path, line=lineno,
                            column="joint")
        p = cells[idx["phase"]]
        if p not in ("off", "on"):
            raise DataError(f"must be off or on, got {p!r}", path=path, line=lineno,
                            column="phase")
        phase[k] = p == "on"
        for j, c in enumerate(COLUMNS[5:]):
            try:
                v = float(cells[idx[c]])
            except ValueError:
                raise DataError(f"must be a number, got {cells[idx[c]]!r}", path=path,
                                line=lineno, column=c) from None
            if not np.isfinite(v):
                raise DataError(f"must be finite, got {cells[idx[c]]!r}", path=path,
                                line=lineno, column=c)
            if c.startswith("mag") and abs(v) >= lim:
                raise DataError(f"{v:g} µT is saturated (the magnetometer's range is "
                                f"±{lim:g} µT)", path=path, line=lineno, column=c)
            vals[k, j] = v
    return _group(path, lines, ints, vals, phase)


def _group(path, lines, ints, vals, phase) -> Readings:
    keys = ints[:, :3]
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    inv = inv.ravel()
    m = len(uniq)
    out = {"field": np.zeros((m, 3)), "ambient": np.zeros((m, 3)), "accel": np.zeros((m, 3)),
           "t": np.zeros(m)}
    order = np.argsort(inv, kind="stable")
    bounds = np.searchsorted(inv[order], np.arange(m + 1))
    for g in range(m):
        rows = order[bounds[g]:bounds[g + 1]]
        on, off = rows[phase[rows]], rows[~phase[rows]]
        r, w, j = uniq[g]
        if off.size == 0 or on.size == 0:
            which = "off" if off.size == 0 else "on"
            raise DataError(f"run {r}, waypoint {w}, joint {j} has no '{which}' phase (each "
                            f"reading needs coil-off samples, the ambient bias, and coil-on "
                            f"samples)", path=path, line=lines[1 + rows[0]][0])
        mag_on = vals[on, 1:4].mean(axis=0)
        mag_off = vals[off, 1:4].mean(axis=0)
        out["field"][g] = (mag_on - mag_off) * UT
        out["ambient"][g] = mag_off * UT
        out["accel"][g] = vals[rows, 4:7].mean(axis=0)
        out["t"][g] = vals[on, 0].min()
    return Readings(uniq[:, 0].copy(), uniq[:, 1].copy(), uniq[:, 2].copy(), **out,
                    source=str(path))


def samples_csv(run, waypoint, joint, phase, sample, t, mag, acc) -> str:
    """CSV text of raw samples (SI in: ``mag`` T (n, 3), ``acc`` m/s² (n, 3), ``t`` s;
    ``phase`` a sequence of "off"/"on")."""
    buf = io.StringIO()
    buf.write(",".join(COLUMNS) + "\n")
    mag = np.asarray(mag, float) / UT
    acc = np.asarray(acc, float)
    for k in range(len(run)):
        buf.write(f"{int(run[k])},{int(waypoint[k])},{int(joint[k])},{phase[k]},"
                  f"{int(sample[k])},{t[k]:.4f},{mag[k, 0]:.2f},{mag[k, 1]:.2f},"
                  f"{mag[k, 2]:.2f},{acc[k, 0]:.4f},{acc[k, 1]:.4f},{acc[k, 2]:.4f}\n")
    return buf.getvalue()


def write_samples(path, *args, force: bool = False) -> Path:
    """Write raw samples atomically (arguments as :func:`samples_csv`)."""
    return atomic_write(path, samples_csv(*args), force=force)


def estimates_csv(run, waypoint, joint, theta, lam, tips=None) -> str:
    """CSV text of joint estimates (``theta``, ``lam`` rad; ``tips`` (n, 3) m per reading or
    None), columns :data:`EST_COLUMNS` (+ :data:`TIP_COLUMNS`)."""
    cols = EST_COLUMNS + (TIP_COLUMNS if tips is not None else ())
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    deg = 180.0 / np.pi
    for k in range(len(run)):
        row = f"{int(run[k])},{int(waypoint[k])},{int(joint[k])},{theta[k] * deg:.4f}," \
              f"{lam[k] * deg:.4f}"
        if tips is not None:
            row += "," + ",".join(f"{v * 1e3:.3f}" for v in tips[k])
        buf.write(row + "\n")
    return buf.getvalue()
