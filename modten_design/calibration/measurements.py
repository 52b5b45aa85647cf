"""Measurement sets for calibration: poses, their loads, and what was measured.

A measurement-set file is TOML with the unit in every key name (``tensions_n``, ``pulls_mm``,
``theta_deg``, ``position_mm``, ``sd_mm``).  Each ``[[pose]]`` states its loads and what was
measured in it::

    angle_sd_deg = 1.0                  # defaults for every pose
    marker_sd_mm = 0.5

    [[pose]]
    name = "T1 at 2 N"
    tensions_n = { T1 = 2.0 }           # force control, N
    theta_deg = [0.0, 0.0, 0.0]         # per-joint angles (the ModTen convention)
    lambda_deg = [4.1, 4.3, 8.0]
    joints = [1, 2, 3]                  # optional: which joints (1-based); missing ones are fine

    [[pose]]
    name = "pulled"
    pulls_mm = { T1 = 6.0, T2 = -3.0 }  # displacement control, signed (< 0 releases) ...
    pull_zero = "motor"                 # ... from the motor's zero ("taut": from the straight,
                                        #     just-taut tendon, the solver's convention)
    angles_csv = "measured.csv"         # or the measured-angle CSV, and which of its poses
    csv_pose = "2"

    [[pose.marker]]                     # motion capture
    module = 3                          # 1-based, or "tip"
    offset_mm = 35.0                    # along the segment's axis from its lower face, or a
                                        # point [x, y, z] in that face's frame
    position_mm = [52.1, 0.0, 160.3]    # in the measurement frame (the base frame up to a
    sd_mm = 0.5                         # fitted base rotation)

A pose may also give ``gravity_m_s2`` (gravity in the measurement frame, which is the
robot's base frame up to a fitted base rotation: how the base was oriented in that pose;
default the robot file's gravity), ``tip_force_n`` and ``sliding = "in" | "out"`` (the
direction the tendons slid, for capstan friction).  Repeated poses are simply poses with the same
loads.  Every error names the file and the key, and a key without its unit suffix is refused
with the suffixed name.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..tomlfile import check_keys, check_shapes, load_toml, number, numbers
from ..units import DEG, MM

__all__ = ["JointAngleData", "Marker", "Pose", "MeasurementSet", "load_measurements",
           "measurements_from_dict", "check_measurements", "PULL_ZEROS"]

#: What a pull is measured from: "taut" (the straight, just-taut tendon: the solver's
#: convention) or "motor" (the motor's zero; the tendon's zero offset then applies).
PULL_ZEROS = ("taut", "motor")

_TOP = {"name", "description", "robot", "angle_sd_deg", "marker_sd_mm", "pull_zero",
        "gravity_m_s2", "sliding", "pose", "generated_by", "priors"}
_POSE = {"name", "tensions_n", "pulls_mm", "pull_zero", "gravity_m_s2", "tip_force_n",
         "sliding", "theta_deg", "lambda_deg", "joints", "angle_sd_deg", "angles_csv",
         "csv_pose", "marker", "marker_sd_mm"}
_MARKER = {"name", "module", "offset_mm", "position_mm", "sd_mm"}
#: The shape of every container key, checked before any value; a new key adds its line here.
_TOP_SHAPES = {"pose": "array of tables", "gravity_m_s2": "list", "priors": "table"}
_POSE_SHAPES = {"tensions_n": "table", "pulls_mm": "table", "gravity_m_s2": "list",
                "tip_force_n": "list", "theta_deg": "list", "lambda_deg": "list",
                "joints": "list", "marker": "array of tables"}
_MARKER_SHAPES = {"position_mm": "list"}
#: keys written without their unit -> the key meant
_UNITLESS = {"tensions": "tensions_n", "tension": "tensions_n", "tensions_N": "tensions_n",
             "pulls": "pulls_mm", "pull": "pulls_mm", "theta": "theta_deg",
             "lambda": "lambda_deg", "lam": "lambda_deg", "angle_sd": "angle_sd_deg",
             "marker_sd": "marker_sd_mm", "gravity": "gravity_m_s2", "tip_force": "tip_force_n",
             "offset": "offset_mm", "position": "position_mm", "sd": "sd_mm",
             "sigma": "sd_mm", "x": "position_mm", "pos": "position_mm"}


@dataclass(frozen=True)
class JointAngleData:
    """Measured per-joint angles of one pose: ``joints`` 0-based, ``theta``/``lam`` rad,
    ``sd`` rad (per tangent axis of the joint's direction)."""

    joints: tuple
    theta: np.ndarray
    lam: np.ndarray
    sd: float
    origin: str = "theta_deg/lambda_deg"    # the key (or CSV file) they came from, for messages
    listed: bool = False                    # the joints were listed (``joints = [...]``)

    def __repr__(self) -> str:
        return (f"JointAngleData(joints {', '.join(str(j + 1) for j in self.joints)}; "
                f"sd {self.sd / DEG:.3g}°)")


@dataclass(frozen=True)
class Marker:
    """A measured point: ``module`` 0-based, ``offset`` (3,) m in the segment's lower-face
    frame (None: the centre of its top face), ``position`` (3,) m, ``sd`` (3,) m."""

    module: int
    offset: np.ndarray | None
    position: np.ndarray
    sd: np.ndarray
    name: str = ""

    def __repr__(self) -> str:
        where = "top face" if self.offset is None else \
            "offset (" + ", ".join(f"{v / MM:.1f}" for v in self.offset) + ") mm"
        return (f"Marker(module {self.module + 1}, {where}, at ("
                + ", ".join(f"{v / MM:.1f}" for v in self.position)
                + f") mm ± {self.sd.max() / MM:.2g} mm)")


@dataclass(frozen=True)
class Pose:
    """One measured pose: its loads (SI) and measurements.

    ``tensions`` N and ``pulls`` m by tendon name; ``pull_zero`` one of :data:`PULL_ZEROS`;
    ``gravity`` (3,) m/s² in the measurement frame or None (the robot's); ``tip_force`` (3,) N or
    None; ``sliding`` "in"/"out"; ``angles`` :class:`JointAngleData` or None; ``markers``.
    """

    name: str
    tensions: dict
    pulls: dict
    pull_zero: str
    gravity: np.ndarray | None
    tip_force: np.ndarray | None
    sliding: str
    angles: JointAngleData | None
    markers: tuple
    where: str = field(default="", repr=False)

    def __repr__(self) -> str:
        loads = [f"{k} {v:.4g} N" for k, v in self.tensions.items()] + \
            [f"{k} pulled {v / MM:.4g} mm ({self.pull_zero} zero)" for k, v in self.pulls.items()]
        what = []
        if self.angles is not None:
            what.append(f"{len(self.angles.joints)} joint angles")
        if self.markers:
            what.append(f"{len(self.markers)} markers")
        return f"Pose({self.name!r}: {', '.join(loads) or 'gravity'}; {', '.join(what)})"

    def load_case(self):
        """The pose's loads as a :class:`~modten_design.inverse.LoadCase` (no targets: what
        was measured is compared by the calibration's residuals), so a pose's equilibrium is
        prepared as every load case's is (:func:`~modten_design.inverse.cases.prepare_case`).
        Pulls stay as measured (from ``pull_zero``); a fitted zero offset is applied in the
        parameter map."""
        from ..inverse.targets import LoadCase
        return LoadCase(self.name, tensions=dict(self.tensions) or None,
                        pulls=dict(self.pulls) or None,
                        gravity=True if self.gravity is None else tuple(self.gravity),
                        tip_force=None if self.tip_force is None else tuple(self.tip_force),
                        sliding=self.sliding)

    @property
    def n_values(self) -> int:
        """Number of measured scalars (2 per joint direction, 3 per marker)."""
        return (2 * len(self.angles.joints) if self.angles is not None else 0) + \
            3 * len(self.markers)


@dataclass(frozen=True)
class MeasurementSet:
    """Measured poses of one robot (``source``: the file, for messages); ``priors``: the
    set's ``[priors]``, fit name -> (mean, sd) in the parameter's shown unit."""

    name: str
    poses: tuple
    source: str = "<dict>"
    description: str = ""
    priors: dict = field(default_factory=dict)

    @property
    def n_poses(self) -> int:
        return len(self.poses)

    def subset(self, keep) -> "MeasurementSet":
        """The set with only the poses at indices ``keep``."""
        return MeasurementSet(self.name, tuple(self.poses[i] for i in keep), self.source,
                              self.description, self.priors)

    def __repr__(self) -> str:
        na = sum(1 for p in self.poses if p.angles is not None)
        nm = sum(len(p.markers) for p in self.poses)
        return (f"MeasurementSet({self.name!r}, {self.n_poses} poses: {na} with joint angles, "
                f"{nm} markers; from {self.source})")


# ----------------------------------------------------------------------------- reading
def _keys(table, allowed, where, source):
    if isinstance(table, dict):
        for key in table:
            if key not in allowed and key in _UNITLESS and _UNITLESS[key] in allowed:
                raise ParameterError(f"{source}: key {key!r} in {where} has no unit: write "
                                     f"{_UNITLESS[key]!r}")
    check_keys(table, allowed, where, source)


def _named_values(table, key, where, source, scale, *, nonneg=True):
    value = table[key]
    if not isinstance(value, dict):
        raise ParameterError(f"{source}: {key} in {where} must be a table tendon name -> "
                             f"value, got {value!r}")
    out = {}
    for name, v in value.items():
        x = number(v, f"{key}.{name}", where, source, nonneg=nonneg)
        out[str(name)] = x * scale
    return out


def _choice(value, key, where, source, options):
    if value not in options:
        raise ParameterError(f"{source}: {key} in {where} must be one of "
                             f"{', '.join(repr(o) for o in options)}, got {value!r}")
    return value


def _angles(pose, where, source, base_dir, default_sd):
    has_inline = "theta_deg" in pose or "lambda_deg" in pose
    if has_inline and "angles_csv" in pose:
        raise ParameterError(f"{source}: give theta_deg/lambda_deg or angles_csv in {where}, "
                             "not both")
    if "csv_pose" in pose and "angles_csv" not in pose:
        raise ParameterError(f"{source}: csv_pose in {where} needs angles_csv")
    sd_deg = pose.get("angle_sd_deg", default_sd)
    if not (has_inline or "angles_csv" in pose):
        if "joints" in pose:
            raise ParameterError(f"{source}: joints in {where} needs theta_deg and lambda_deg")
        return None
    if sd_deg is None:
        raise ParameterError(f"{source}: {where} measures joint angles but gives no "
                             "angle_sd_deg (in the pose or at the top)")
    sd = number(sd_deg, "angle_sd_deg", where, source, positive=True) * DEG
    if has_inline:
        for key in ("theta_deg", "lambda_deg"):
            if key not in pose:
                raise ParameterError(f"{source}: missing key {key!r} in {where} (joint angles "
                                     "need both theta_deg and lambda_deg)")
        th, la = pose["theta_deg"], pose["lambda_deg"]
        for key, v in (("theta_deg", th), ("lambda_deg", la)):
            if not isinstance(v, list) or not v:
                raise ParameterError(f"{source}: {key} in {where} must be a non-empty list of "
                                     f"numbers, got {v!r}")
        if len(th) != len(la):
            raise ParameterError(f"{source}: theta_deg and lambda_deg in {where} have "
                                 f"{len(th)} and {len(la)} values (one per joint each)")
        th = np.array([number(v, f"theta_deg[{k}]", where, source) for k, v in enumerate(th)])
        la = np.array([number(v, f"lambda_deg[{k}]", where, source) for k, v in enumerate(la)])
        if np.any(la < 0) or np.any(la > 180):
            raise ParameterError(f"{source}: lambda_deg in {where} must lie in [0, 180] deg")
        if "joints" in pose:
            joints = pose["joints"]
            if not isinstance(joints, list) or len(joints) != len(th) or any(
                    isinstance(j, bool) or not isinstance(j, int) or j < 1 for j in joints):
                raise ParameterError(f"{source}: joints in {where} must list {len(th)} "
                                     f"integers >= 1 (1-based, one per angle), got {joints!r}")
            if len(set(joints)) != len(joints):
                raise ParameterError(f"{source}: joints in {where} lists a joint twice: "
                                     f"{joints}")
            return JointAngleData(tuple(j - 1 for j in joints), th * DEG, la * DEG, sd,
                                  listed=True), None
        return JointAngleData(tuple(range(len(th))), th * DEG, la * DEG, sd), None
    from ..conventions import read_measured_angles
    csv = pose["angles_csv"]
    if not isinstance(csv, str) or not csv:
        raise ParameterError(f"{source}: angles_csv in {where} must be a file name")
    path = Path(csv) if Path(csv).is_absolute() else Path(base_dir) / csv
    meas = read_measured_angles(path)           # DataError names the CSV, line and column
    label = pose.get("csv_pose")
    try:
        th, la = meas.pose(None if label is None else str(label))
    except ParameterError as exc:
        raise ParameterError(f"{source}: csv_pose in {where}: {exc}") from None
    if "joints" in pose:
        raise ParameterError(f"{source}: joints in {where} cannot be used with angles_csv (the "
                             "CSV numbers its joints)")
    return JointAngleData(tuple(range(len(th))), th, la, sd, f"angles_csv {str(path)!r}"), \
        str(path)


def _marker(m, where, source, default_sd):
    _keys(m, _MARKER, where, source)
    for key in ("module", "position_mm"):
        if key not in m:
            raise ParameterError(f"{source}: missing key {key!r} in {where}")
    module = m["module"]
    if module == "tip":
        module = -1
    elif isinstance(module, bool) or not isinstance(module, int) or module < 1:
        raise ParameterError(f"{source}: module in {where} must be an integer >= 1 (1-based) "
                             f"or \"tip\", got {module!r}")
    else:
        module -= 1
    pos = np.array(numbers(m["position_mm"], "position_mm", where, source)) * MM
    off = None
    if "offset_mm" in m:
        o = m["offset_mm"]
        if isinstance(o, list):
            off = np.array(numbers(o, "offset_mm", where, source)) * MM
        else:
            off = np.array([0.0, 0.0, number(o, "offset_mm", where, source)]) * MM
    sd = m.get("sd_mm", default_sd)
    if sd is None:
        raise ParameterError(f"{source}: {where} gives no sd_mm (in the marker, the pose's "
                             "marker_sd_mm or the top-level marker_sd_mm)")
    if isinstance(sd, list):
        sd = np.array(numbers(sd, "sd_mm", where, source)) * MM
        if np.any(sd <= 0):
            raise ParameterError(f"{source}: sd_mm in {where} must be > 0")
    else:
        sd = np.full(3, number(sd, "sd_mm", where, source, positive=True) * MM)
    return Marker(module, off, pos, sd, str(m.get("name", "")))


def measurements_from_dict(d: dict, source: str = "<dict>", base_dir=None,
                           robot=None) -> MeasurementSet:
    """A :class:`MeasurementSet` from the parsed TOML (see the module docstring); with
    ``robot``, also :func:`check_measurements` against it."""
    if not isinstance(d, dict):
        raise ParameterError(f"{source}: a measurement set must be a table")
    _keys(d, _TOP, "the top-level table", source)
    check_shapes(d, _TOP_SHAPES, "the top-level table", source)
    for k, pose in enumerate(d.get("pose", []), 1):
        check_shapes(pose, _POSE_SHAPES, f"[[pose]] #{k}", source)
        for j, m in enumerate(pose.get("marker", []), 1):
            check_shapes(m, _MARKER_SHAPES, f"[[pose]] #{k} [[pose.marker]] #{j}", source)
    base_dir = Path(".") if base_dir is None else Path(base_dir)
    name = d.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise ParameterError(f"{source}: name must be a string, got {name!r}")
    top_sd = d.get("angle_sd_deg")
    top_msd = d.get("marker_sd_mm")
    for key, v in (("angle_sd_deg", top_sd), ("marker_sd_mm", top_msd)):
        if v is not None:
            number(v, key, "the top-level table", source, positive=True)
    top_zero = d.get("pull_zero")
    if top_zero is not None:
        _choice(top_zero, "pull_zero", "the top-level table", source, PULL_ZEROS)
    top_g = numbers(d["gravity_m_s2"], "gravity_m_s2", "the top-level table", source) \
        if "gravity_m_s2" in d else None
    top_slide = _choice(d.get("sliding", "in"), "sliding", "the top-level table", source,
                        ("in", "out"))
    poses_in = d.get("pose")
    if not isinstance(poses_in, list) or not poses_in:
        raise ParameterError(f"{source}: no [[pose]] tables (a measurement set lists its poses "
                             "as [[pose]])")
    poses, names = [], set()
    for k, pose in enumerate(poses_in, 1):
        where = f"[[pose]] #{k}"
        if not isinstance(pose, dict):
            raise ParameterError(f"{source}: {where} must be a table")
        _keys(pose, _POSE, where, source)
        pname = pose.get("name", f"pose {k}")
        if not isinstance(pname, str) or not pname:
            raise ParameterError(f"{source}: name in {where} must be a non-empty string")
        where = f"[[pose]] {pname!r}"
        if pname in names:
            raise ParameterError(f"{source}: pose name {pname!r} used twice (repeated poses "
                                 "need their own names)")
        names.add(pname)
        tensions = _named_values(pose, "tensions_n", where, source, 1.0) \
            if "tensions_n" in pose else {}
        pulls = _named_values(pose, "pulls_mm", where, source, MM, nonneg=False) \
            if "pulls_mm" in pose else {}       # signed commands (a release is < 0)
        both = set(tensions) & set(pulls)
        if both:
            raise ParameterError(f"{source}: tendon {sorted(both)[0]!r} in {where} has both a "
                                 "tension and a pull")
        zero = pose.get("pull_zero", top_zero)
        if pulls and zero is None:
            raise ParameterError(f"{source}: pulls_mm in {where} needs a stated zero: "
                                 "pull_zero = \"taut\" (from the straight, just-taut tendon) or "
                                 "\"motor\" (from the motor's zero)")
        zero = _choice(zero if zero is not None else "taut", "pull_zero", where, source,
                       PULL_ZEROS)
        g = np.array(numbers(pose["gravity_m_s2"], "gravity_m_s2", where, source)) \
            if "gravity_m_s2" in pose else (None if top_g is None else np.array(top_g))
        tip = np.array(numbers(pose["tip_force_n"], "tip_force_n", where, source)) \
            if "tip_force_n" in pose else None
        loaded = any(v > 0 for v in tensions.values()) or bool(pulls) or (
            tip is not None and np.any(tip != 0)) or (
            "gravity_m_s2" in pose and np.any(g != 0))
        if not loaded:
            raise ParameterError(f"{source}: {where} has no loads: give tensions_n, pulls_mm "
                                 "(with pull_zero), gravity_m_s2 or tip_force_n")
        slide = _choice(pose.get("sliding", top_slide), "sliding", where, source, ("in", "out"))
        got = _angles(pose, where, source, base_dir, top_sd)
        angles = got[0] if got else None
        msd = pose.get("marker_sd_mm", top_msd)
        raw = pose.get("marker", [])
        if not isinstance(raw, list):
            raise ParameterError(f"{source}: marker in {where} must be [[pose.marker]] tables")
        markers = tuple(_marker(m, f"{where} [[pose.marker]] #{j}", source, msd)
                        for j, m in enumerate(raw, 1))
        if angles is None and not markers:
            raise ParameterError(f"{source}: {where} measures nothing: give theta_deg and "
                                 "lambda_deg, angles_csv, or [[pose.marker]] tables")
        poses.append(Pose(pname, tensions, pulls, zero, g, tip, slide, angles, markers, where))
    desc = d.get("description", "")
    priors = {}
    for key, v in d.get("priors", {}).items():
        where = "[priors]"
        vals = numbers(v, key, where, source, 2)
        if not vals[1] > 0:
            raise ParameterError(f"{source}: {key} in {where} must be [mean, sd] with sd > 0 "
                                 f"(the parameter's shown unit), got {v!r}")
        priors[str(key)] = (vals[0], vals[1])
    ms = MeasurementSet(name, tuple(poses), str(source), str(desc), priors)
    return ms if robot is None else check_measurements(ms, robot)


def load_measurements(path, robot=None) -> MeasurementSet:
    """Read a measurement-set TOML file (see the module docstring); with ``robot``, also check
    its tendons, joints and modules against the robot (:func:`check_measurements`).

    Raises
    ------
    ParameterError, DataError
        One line naming the file and the key (or the CSV's line and column).
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"measurement file {str(path)!r} does not exist")
    return measurements_from_dict(load_toml(path), source=str(path), base_dir=path.parent,
                                  robot=robot)


def check_measurements(ms: MeasurementSet, robot) -> MeasurementSet:
    """Check a measurement set against ``robot``: known tendons, joints within 1..n, a full
    set of angles where no ``joints`` list is given, markers on existing modules.

    Returns ``ms`` with ``"tip"`` markers resolved to the last module.
    """
    n = robot.n_modules
    src = ms.source
    known = set(robot.tendon_names)
    poses = []
    for pose in ms.poses:
        where = pose.where or f"[[pose]] {pose.name!r}"
        for key, values in (("tensions_n", pose.tensions), ("pulls_mm", pose.pulls)):
            for name in values:
                if name not in known:
                    raise ParameterError(
                        f"{src}: unknown tendon {name!r} in {key} of {where}; the robot has "
                        f"{', '.join(robot.tendon_names) or 'no tendons'}")
        a = pose.angles
        if a is not None:
            bad = [j + 1 for j in a.joints if j >= n]
            if a.listed and bad:
                raise ParameterError(f"{src}: joints in {where}: unknown joint {bad[0]} (the "
                                     f"robot has joints 1..{n})")
            if not a.listed and len(a.joints) != n:
                raise ParameterError(
                    f"{src}: {a.origin} in {where} gives {len(a.joints)} joints, the robot has "
                    f"{n} (list the measured ones in joints = [...])")
        markers = []
        for j, m in enumerate(pose.markers, 1):
            if m.module >= n:
                raise ParameterError(f"{src}: module in {where} [[pose.marker]] #{j}: unknown "
                                     f"module {m.module + 1} (the robot has modules 1..{n})")
            markers.append(m if m.module >= 0 else Marker(n - 1, m.offset, m.position, m.sd,
                                                          m.name))
        poses.append(Pose(pose.name, pose.tensions, pose.pulls, pose.pull_zero, pose.gravity,
                          pose.tip_force, pose.sliding, a, tuple(markers), pose.where))
    return MeasurementSet(ms.name, tuple(poses), ms.source, ms.description, ms.priors)
