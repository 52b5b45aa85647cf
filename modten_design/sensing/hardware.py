"""The sensing hardware of a robot: coil, magnetometer placement, sensor axes, timing.

The robot file's ``[sensing]`` table (keys with their unit in the name, ``docs/sensing.md``)
becomes a :class:`SensingSpec`, SI inside.  Defaults are the published ModTen hardware where it
is published (coil 12 mm tall, 19 mm diameter, 27 AWG; the rig's sensor axes; a 100 Hz
magnetometer; ~20 ms settling; ~80 ms a joint) and stated assumptions where it is not (inner
radius, turns, current, sensor placement, bus time).  The magnetometer's range and resolution
are the ICM-20948's (AK09916: ±4,900 µT, 0.15 µT/LSB; docs/references.md,
"Magnetic sensing").
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..tomlfile import check_keys, integer, load_toml, number
from ..units import MM

__all__ = ["CoilSpec", "SensingSpec", "SENSING_KEYS", "sensing_from_dict", "load_sensing",
           "DEFAULT_SENSOR_AXES"]

#: The published rig's sensor axes in the segment frame (rows: sensor x, y, z):
#: sensor x = segment y, sensor y = segment x, sensor z = −segment z.
DEFAULT_SENSOR_AXES = ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, -1.0))

#: key -> (default in the file's unit, meaning); the order is that of docs/sensing.md
SENSING_KEYS = {
    "coil_inner_radius_mm": (4.5, "inner radius of the winding (assumed)"),
    "coil_outer_radius_mm": (9.5, "outer radius of the winding (paper: 19 mm diameter)"),
    "coil_height_mm": (12.0, "height of the winding (paper: 12 mm)"),
    "coil_turns": (300, "number of turns (assumed: 27 AWG in a 5 × 12 mm window)"),
    "coil_current_a": (0.5, "coil current when on (assumed)"),
    "coil_below_joint_mm": (20.0, "coil centre below the joint centre, on the lower axis"),
    "sensor_above_joint_mm": (16.0, "magnetometer above the joint centre, upper axis"),
    "sensor_offset_x_mm": (3.0, "magnetometer off the upper axis along the segment's +x"),
    "sensor_axes": (DEFAULT_SENSOR_AXES, "rows: sensor x, y, z in the segment frame"),
    "mag_rate_hz": (100.0, "magnetometer output rate (AK09916 continuous mode 4)"),
    "coil_settle_ms": (20.0, "wait after switching a coil on"),
    "ambient_settle_ms": (20.0, "wait after switching the coils off"),
    "samples_per_phase": (1, "magnetometer samples averaged per phase when sensing live"),
    "read_ms_per_sensor": (10.0, "bus time to command and read one sensor"),
    "mag_range_ut": (4900.0, "magnetometer full scale (AK09916: ±4,900 µT)"),
    "mag_resolution_ut": (0.15, "magnetometer resolution (AK09916: 0.15 µT/LSB)"),
}


@dataclass(frozen=True)
class CoilSpec:
    """A cylindrical coil, a uniform thick winding (SI).

    Attributes
    ----------
    inner_radius, outer_radius, height : float
        Winding window, m (``inner_radius == outer_radius`` is a thin solenoid).
    turns : int
    current : float
        A.
    """

    inner_radius: float = 4.5 * MM
    outer_radius: float = 9.5 * MM
    height: float = 12.0 * MM
    turns: int = 300
    current: float = 0.5

    def __post_init__(self):
        for name in ("inner_radius", "outer_radius", "height", "current"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ParameterError(f"coil {name} must be a positive number, got {v!r}")
        if self.outer_radius < self.inner_radius:
            raise ParameterError(f"coil outer_radius ({self.outer_radius / MM:g} mm) must be >= "
                                 f"inner_radius ({self.inner_radius / MM:g} mm)")
        if isinstance(self.turns, bool) or not isinstance(self.turns, (int, np.integer)) \
                or self.turns < 1:
            raise ParameterError(f"coil turns must be a positive integer, got {self.turns!r}")

    @property
    def ampere_turns(self) -> float:
        """N·I, A."""
        return self.turns * self.current

    def to_mm_dict(self) -> dict:
        """The file's keys (mm, A) of this coil."""
        return {"coil_inner_radius_mm": self.inner_radius / MM,
                "coil_outer_radius_mm": self.outer_radius / MM,
                "coil_height_mm": self.height / MM, "coil_turns": int(self.turns),
                "coil_current_a": self.current}

    def design_key(self) -> tuple:
        """What makes two coils the same design (geometry, turns, current; µm, mA)."""
        d = self.to_mm_dict()
        return tuple(round(float(v), 3) for v in d.values())

    def __repr__(self):
        return (f"CoilSpec(radius {self.inner_radius / MM:g}–{self.outer_radius / MM:g} mm, "
                f"height {self.height / MM:g} mm, {self.turns} turns, {self.current:g} A)")


@dataclass(frozen=True)
class SensingSpec:
    """The sensing hardware of every joint (SI).

    Attributes
    ----------
    coil : CoilSpec
    coil_below_joint : float
        Coil centre below the joint centre along the lower segment's axis, m.
    sensor_above_joint, sensor_offset_x : float
        Magnetometer position in the upper segment: along its axis above the joint centre, and
        along its +x, m.
    sensor_axes : ndarray, shape (3, 3)
        Rows: the sensor's x, y, z axes in the segment frame (a rotation, det = +1); a vector
        ``v`` in the segment frame reads ``sensor_axes @ v``.
    mag_rate, coil_settle, ambient_settle, read_per_sensor : float
        Hz, s, s, s.
    samples_per_phase : int
    mag_range, mag_resolution : float
        T.
    """

    coil: CoilSpec = field(default_factory=CoilSpec)
    coil_below_joint: float = 20.0 * MM
    sensor_above_joint: float = 16.0 * MM
    sensor_offset_x: float = 3.0 * MM
    sensor_axes: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_SENSOR_AXES))
    mag_rate: float = 100.0
    coil_settle: float = 0.020
    ambient_settle: float = 0.020
    samples_per_phase: int = 1
    read_per_sensor: float = 0.010
    mag_range: float = 4900e-6
    mag_resolution: float = 0.15e-6

    def __post_init__(self):
        A = np.asarray(self.sensor_axes, dtype=float)
        if A.shape != (3, 3) or not np.allclose(A @ A.T, np.eye(3), atol=1e-6) \
                or np.linalg.det(A) < 0:
            raise ParameterError("sensor_axes must be a rotation (orthonormal rows, det +1), "
                                 f"got {A.tolist()}")
        object.__setattr__(self, "sensor_axes", A)

    @property
    def sensor_point(self) -> np.ndarray:
        """Magnetometer position in the upper segment's frame at the joint centre, m."""
        return np.array([self.sensor_offset_x, 0.0, self.sensor_above_joint])

    def to_file_dict(self) -> dict:
        """The ``[sensing]`` keys (file units) of this spec."""
        d = self.coil.to_mm_dict()
        d.update(coil_below_joint_mm=self.coil_below_joint / MM,
                 sensor_above_joint_mm=self.sensor_above_joint / MM,
                 sensor_offset_x_mm=self.sensor_offset_x / MM,
                 sensor_axes=self.sensor_axes.tolist(), mag_rate_hz=self.mag_rate,
                 coil_settle_ms=self.coil_settle * 1e3,
                 ambient_settle_ms=self.ambient_settle * 1e3,
                 samples_per_phase=int(self.samples_per_phase),
                 read_ms_per_sensor=self.read_per_sensor * 1e3,
                 mag_range_ut=self.mag_range * 1e6,
                 mag_resolution_ut=self.mag_resolution * 1e6)
        return d

    def __repr__(self):
        return (f"SensingSpec({self.coil!r}, coil {self.coil_below_joint / MM:g} mm below and "
                f"sensor {self.sensor_above_joint / MM:g} mm above the joint, "
                f"{self.sensor_offset_x / MM:g} mm off-axis)")


#: plausibility bounds per key (file units): beyond them a value is a slip
_BOUNDS = {
    "coil_inner_radius_mm": dict(positive=True, hi=200.0),
    "coil_outer_radius_mm": dict(positive=True, hi=200.0),
    "coil_height_mm": dict(positive=True, hi=500.0),
    "coil_current_a": dict(positive=True, hi=20.0, why="more than a MOSFET-switched coil takes"),
    "coil_below_joint_mm": dict(positive=True, hi=1000.0),
    "sensor_above_joint_mm": dict(positive=True, hi=1000.0),
    "sensor_offset_x_mm": dict(lo=-100.0, hi=100.0),
    "mag_rate_hz": dict(positive=True, hi=1e5),
    "coil_settle_ms": dict(nonneg=True, hi=1e4),
    "ambient_settle_ms": dict(nonneg=True, hi=1e4),
    "read_ms_per_sensor": dict(nonneg=True, hi=1e4),
    "mag_range_ut": dict(positive=True, hi=1e6),
    "mag_resolution_ut": dict(positive=True, hi=1e3),
}


def sensing_from_dict(d: dict | None, source: str = "<dict>") -> SensingSpec:
    """A :class:`SensingSpec` from a ``[sensing]`` table (file units; missing keys default).

    Raises
    ------
    ParameterError
        Naming ``source`` and the key, for an unknown key or a bad value.
    """
    where = "[sensing]"
    d = {} if d is None else d
    check_keys(d, set(SENSING_KEYS), where, source)
    v = {}
    for key, (default, _) in SENSING_KEYS.items():
        value = d.get(key, default)
        if key in ("coil_turns", "samples_per_phase"):
            v[key] = integer(value, key, where, source, lo=1, hi=100000)
        elif key == "sensor_axes":
            v[key] = _axes(value, source)
        else:
            v[key] = number(value, key, where, source, **_BOUNDS[key])
    if v["coil_outer_radius_mm"] < v["coil_inner_radius_mm"]:
        raise ParameterError(f"{source}: coil_outer_radius_mm in {where} must be >= "
                             f"coil_inner_radius_mm ({v['coil_inner_radius_mm']:g}), got "
                             f"{v['coil_outer_radius_mm']:g}")
    if v["coil_below_joint_mm"] <= v["coil_height_mm"] / 2:
        raise ParameterError(f"{source}: coil_below_joint_mm in {where} must exceed half the "
                             f"coil height ({v['coil_height_mm'] / 2:g} mm: the coil stays below "
                             f"the joint), got {v['coil_below_joint_mm']:g}")
    coil = CoilSpec(v["coil_inner_radius_mm"] * MM, v["coil_outer_radius_mm"] * MM,
                    v["coil_height_mm"] * MM, v["coil_turns"], v["coil_current_a"])
    return SensingSpec(coil=coil, coil_below_joint=v["coil_below_joint_mm"] * MM,
                       sensor_above_joint=v["sensor_above_joint_mm"] * MM,
                       sensor_offset_x=v["sensor_offset_x_mm"] * MM,
                       sensor_axes=v["sensor_axes"], mag_rate=v["mag_rate_hz"],
                       coil_settle=v["coil_settle_ms"] * 1e-3,
                       ambient_settle=v["ambient_settle_ms"] * 1e-3,
                       samples_per_phase=v["samples_per_phase"],
                       read_per_sensor=v["read_ms_per_sensor"] * 1e-3,
                       mag_range=v["mag_range_ut"] * 1e-6,
                       mag_resolution=v["mag_resolution_ut"] * 1e-6)


def _axes(value, source: str) -> np.ndarray:
    key = "sensor_axes in [sensing]"
    if not isinstance(value, (list, tuple)) or len(value) != 3 or any(
            not isinstance(r, (list, tuple)) or len(r) != 3 for r in value):
        raise ParameterError(f"{source}: {key} must be 3 rows of 3 numbers, got {value!r}")
    rows = [[number(x, "sensor_axes", "[sensing]", source) for x in r] for r in value]
    A = np.array(rows, dtype=float)
    if not np.allclose(A @ A.T, np.eye(3), atol=1e-6) or np.linalg.det(A) < 0:
        raise ParameterError(f"{source}: {key} must be a rotation (orthonormal rows, det +1; "
                             f"e.g. [[0, 1, 0], [1, 0, 0], [0, 0, -1]]), got {rows}")
    return A


def load_sensing(path) -> SensingSpec:
    """The ``[sensing]`` table of a robot file (defaults where the file has none).

    Parameters
    ----------
    path : path
        A robot TOML file (``docs/formats.md``; ``[sensing]``: ``docs/sensing.md``).
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"robot file {str(path)!r} does not exist")
    d = load_toml(path)
    table = d.get("sensing") if isinstance(d, dict) else None
    if table is not None and not isinstance(table, dict):
        raise ParameterError(f"{path}: [sensing] must be a table")
    return sensing_from_dict(table, source=str(path))

