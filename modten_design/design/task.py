"""Design tasks in TOML: a robot file, load cases with targets, limits and manufacturing options.

Units are in the key names (mm, deg, N); modules are 1-based as in robot files ("tip" = the
last module).  A task file::

    robot = "modten10.toml"           # relative to the task file
    description = "..."

    [design]                          # all optional
    tolerance_mm = 0.5                # a length target is met within it
    direction_tolerance_deg = 1.0
    print_tolerance_mm = 0.1          # ±, for the tolerance report and the robust option
    monte_carlo = 0                   # forward-solved prints in the tolerance and yield reports
    robust = "yield"                  # or "quantile", "expected", "worst"; omit: nominal
    robust_quantile_percent = 90      # the quantile robust = "quantile" minimises
    target_yield_percent = 90         # asked yield: below it the design is NOT MET
    robust_retune = false             # robust for the prints after re-tuning the tensions
    robust_samples = 4
    discrete = "auto"                 # catalogs: "auto" (default), "local", "bonmin", "both"
    seed = 0
    init_mm = [7.0, 5.0, 3.5]         # initial necks, one per module (default: closed form,
                                      # the robot's necks or mid-range)

    [limits]
    tension_n = 20.0                  # free and displacement-controlled tensions
    bend_deg = 30.0                   # default: robot bend limit and the neck strain limit

    [manufacturing]
    neck_range_mm = [3.0, 7.0]        # printable; inside the stiffness law's range
    catalog_mm = [3.0, 3.5, 4.0]      # only these necks
    max_types = 3                     # at most this many distinct necks
    sections = [[1, 2, 3], [4, 5, 6]] # modules sharing one neck
    segment_lengths_mm = [25.0, 35.0, 45.0]  # choose each segment's length from these too
    max_length_designs = 24           # budget of neck designs for the length search

    [[case]]
    name = "reach"
    gravity = false                   # or true (the robot's) or [gx, gy, gz] m/s²
    tensions_n = { T1 = 3.0 }
    pulls_mm = { T2 = 4.0 }
    free_tensions_n = { T3 = [0.0, 10.0] }
    tip_force_n = [0.0, 0.0, 0.0]

    [[case.target]]                   # or a top-level [[target]] with case = "reach"
    kind = "point"                    # point | waypoints | direction | touch | keepout | wrap
    module = "tip"
    point_mm = [200.0, 0.0, 450.0]
    weight = 1.0

Target keys: point (module, point_mm); waypoints (points_mm = [[x, y, z], ...]);
direction (module, direction); touch (module, point_mm); keepout (obstacle = {kind = ...,
robot-file obstacle keys}, margin_mm); wrap (obstacle, modules = [...]).  Obstacles use the
robot file's keys: sphere center_mm, radius_mm; box center_mm, half_extents_mm,
rotation_deg; capsule a_mm, b_mm, radius_mm; plane point_mm, normal.

Every error names the file, the table and the key.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..limits import MAX_CATALOG, MAX_ITER, MAX_ROBUST_SAMPLES, MAX_SAMPLES, MAX_TARGETS
from ..tomlfile import (check_keys, check_shapes, integer, load_toml, number, number_list,
                        numbers, string, tables)
from ..errors import ParameterError
from ..units import DEG, MM

__all__ = ["Task", "load_task", "task_from_dict", "design_task", "tensions_task"]

_TOP = {"robot", "name", "description", "design", "limits", "manufacturing", "case", "target",
        "stiffness"}
_DESIGN = {"tolerance_mm", "direction_tolerance_deg", "print_tolerance_mm", "monte_carlo",
           "robust", "robust_samples", "discrete", "seed", "max_iter", "init_mm",
           "robust_quantile_percent", "target_yield_percent", "robust_retune"}
_LIMITS = {"tension_n", "bend_deg"}
_STIFFNESS = {"law_file", "kind"}
_MANUF = {"neck_range_mm", "catalog_mm", "max_types", "sections", "segment_lengths_mm",
          "max_length_designs"}
_CASE = {"name", "gravity", "tensions_n", "pulls_mm", "free_tensions_n", "tip_force_n",
         "target", "description"}
#: The shape of every container key, checked before any value (and before the robot file is
#: read); a new key adds its line here.
_TOP_SHAPES = {"design": "table", "limits": "table", "manufacturing": "table",
               "stiffness": "table", "case": "array of tables", "target": "array of tables"}
_CASE_SHAPES = {"tensions_n": "table", "pulls_mm": "table", "free_tensions_n": "table",
                "tip_force_n": "list", "target": "array of tables"}
_TARGET = {
    "point": {"module", "point_mm"},
    "waypoints": {"points_mm"},
    "direction": {"module", "direction"},
    "touch": {"module", "point_mm"},
    "keepout": {"obstacle", "margin_mm"},
    "wrap": {"obstacle", "modules"},
}
_TARGET_COMMON = {"kind", "name", "weight", "case", "description"}
_REQUIRED = {"point": ("module", "point_mm"), "waypoints": ("points_mm",),
             "direction": ("module", "direction"), "touch": ("point_mm",),
             "keepout": ("obstacle",), "wrap": ("obstacle", "modules")}
@dataclass(frozen=True, eq=False)
class Task:
    """A parsed design task.

    Attributes
    ----------
    name : str
    path : Path or None
    robot : Robot
    robot_path : Path or None
    cases : tuple of LoadCase
    options : dict
        Keyword arguments for :func:`~modten_design.design.design_necks`.
    description : str
    """

    name: str
    path: Path | None
    robot: object
    robot_path: Path | None
    cases: tuple
    options: dict = field(default_factory=dict)
    description: str = ""


_check = check_keys


def _num(v, key, where, source, *, positive=False, nonneg=False):
    return number(v, key, where, source, positive=positive, nonneg=nonneg)


def _vec(v, key, where, source, n=3):
    return np.array(numbers(v, key, where, source, n))


def _int(v, key, where, source, lo=None):
    if isinstance(v, bool) or not isinstance(v, int) or (lo is not None and v < lo):
        raise ParameterError(f"{source}: {key} in {where} must be an integer"
                             f"{f' >= {lo}' if lo is not None else ''}, got {v!r}")
    return v


def _module(v, key, where, source, n):
    if v == "tip":
        return n - 1
    if isinstance(v, bool) or not isinstance(v, int):
        raise ParameterError(f"{source}: {key} in {where} must be a module number 1..{n} or "
                             f"\"tip\", got {v!r}")
    if not 1 <= v <= n:
        raise ParameterError(f"{source}: {key} in {where} must be within 1..{n} (the robot has "
                             f"{n} modules), got {v}")
    return v - 1


def _obstacle(o, where, source):
    from ..robot import obstacle_from_toml
    return obstacle_from_toml(o, f"the obstacle of {where}", source)


def _target(t, where, source, n):
    from ..inverse.targets import (DirectionTarget, KeepOut, PointTarget, TouchTarget,
                          WaypointsTarget, WrapTarget)

    if not isinstance(t, dict):
        raise ParameterError(f"{source}: {where} must be a table")
    kind = t.get("kind")
    if not isinstance(kind, str) or kind not in _TARGET:
        raise ParameterError(f"{source}: kind in {where} must be one of {', '.join(_TARGET)}, "
                             f"got {kind!r}")
    _check(t, _TARGET[kind] | _TARGET_COMMON, where, source)
    for key in _REQUIRED[kind]:
        if key not in t:
            raise ParameterError(f"{source}: missing key {key!r} in {where} ({kind} target)")
    name = t.get("name", "")
    if not isinstance(name, str):
        raise ParameterError(f"{source}: name in {where} must be a string")
    w = _num(t.get("weight", 1.0), "weight", where, source, positive=True)
    if kind == "point":
        return PointTarget(_module(t["module"], "module", where, source, n),
                           _vec(t["point_mm"], "point_mm", where, source) * MM, w, name)
    if kind == "touch":
        return TouchTarget(_module(t.get("module", "tip"), "module", where, source, n),
                           _vec(t["point_mm"], "point_mm", where, source) * MM, w, name)
    if kind == "direction":
        d = _vec(t["direction"], "direction", where, source)
        if not np.linalg.norm(d) > 0:
            raise ParameterError(f"{source}: direction in {where} must be non-zero")
        return DirectionTarget(_module(t["module"], "module", where, source, n), d, w, name)
    if kind == "waypoints":
        pts = t["points_mm"]
        if not isinstance(pts, list) or not pts:
            raise ParameterError(f"{source}: points_mm in {where} must be a non-empty list of "
                                 "[x, y, z]")
        return WaypointsTarget(np.array([_vec(p, "points_mm", where, source) for p in pts])
                               * MM, w, name)
    if kind == "keepout":
        return KeepOut(_obstacle(t["obstacle"], where, source),
                       _num(t.get("margin_mm", 0.0), "margin_mm", where, source,
                            nonneg=True) * MM, name)
    mods = t["modules"]
    if not isinstance(mods, list) or not mods:
        raise ParameterError(f"{source}: modules in {where} must be a non-empty list of module "
                             "numbers")
    return WrapTarget(_obstacle(t["obstacle"], where, source),
                      tuple(_module(m, "modules", where, source, n) for m in mods), w, name)


def _named(d, key, where, source, robot, *, scale=1.0, pair=False):
    if key not in d:
        return {}
    table = d[key]
    if not isinstance(table, dict):
        raise ParameterError(f"{source}: {key} in {where} must be a table {{T1 = ...}}")
    out = {}
    for nm, v in table.items():
        if nm not in robot.tendon_names:
            raise ParameterError(f"{source}: unknown tendon {nm!r} in {key} of {where}; the "
                                 f"robot has {', '.join(robot.tendon_names) or 'no tendons'}")
        if pair:
            if not isinstance(v, list) or len(v) != 2:
                raise ParameterError(f"{source}: {key}.{nm} in {where} must be [lo, hi]")
            lo_, hi_ = (_num(x, f"{key}.{nm}", where, source, nonneg=True) for x in v)
            if lo_ > hi_:
                raise ParameterError(f"{source}: {key}.{nm} in {where} needs lo <= hi, got "
                                     f"{v}")
            out[nm] = (lo_ * scale, hi_ * scale)
        else:
            out[nm] = _num(v, f"{key}.{nm}", where, source, nonneg=True) * scale
    return out


def task_from_dict(d: dict, source: str = "<task>", base_dir=None) -> Task:
    """Build a :class:`Task` from the parsed TOML (see the module docstring)."""
    from ..inverse.targets import LoadCase
    from ..robot import load_robot

    if not isinstance(d, dict):
        raise ParameterError(f"{source}: a task must be a table")
    _check(d, _TOP, "the top-level table", source)
    check_shapes(d, _TOP_SHAPES, "the top-level table", source)
    for j, c in enumerate(d.get("case", []), 1):
        check_shapes(c, _CASE_SHAPES, f"[[case]] #{j}", source)
    base = Path(base_dir) if base_dir is not None else Path(".")
    if "robot" not in d:
        raise ParameterError(f"{source}: missing key 'robot' (the robot file, relative to the "
                             "task) in the top-level table")
    if not isinstance(d["robot"], str):
        raise ParameterError(f"{source}: robot in the top-level table must be a file name")
    rpath = base / d["robot"]
    if not rpath.is_file():
        raise ParameterError(f"{source}: robot file {d['robot']!r} (key 'robot') not found at "
                             f"{rpath}")
    robot = load_robot(rpath)
    n = robot.n_modules
    opts: dict = {}

    stiff = d.get("stiffness", {})
    _check(stiff, _STIFFNESS, "[stiffness]", source)
    if "law_file" in stiff:
        from ..stiffness import StiffnessLaw
        law = StiffnessLaw.load(base / string(stiff["law_file"], "law_file", "[stiffness]",
                                              source, nonempty=True))
        robot = robot.with_(stiffness_law=law)
    elif "kind" in stiff:
        from ..stiffness import default_law
        kind = string(stiff["kind"], "kind", "[stiffness]", source,
                      choices=("quadratic", "power", "series", "auto"))
        robot = robot.with_(stiffness_law=default_law(kind))

    des = d.get("design", {})
    _check(des, _DESIGN, "[design]", source)
    if "tolerance_mm" in des:
        opts["tolerance"] = _num(des["tolerance_mm"], "tolerance_mm", "[design]", source,
                                 positive=True) * MM
    if "direction_tolerance_deg" in des:
        opts["direction_tolerance"] = _num(des["direction_tolerance_deg"],
                                           "direction_tolerance_deg", "[design]", source,
                                           positive=True) * DEG
    if "print_tolerance_mm" in des:
        opts["print_tolerance"] = _num(des["print_tolerance_mm"], "print_tolerance_mm",
                                       "[design]", source, nonneg=True) * MM
    for key, top in (("monte_carlo", MAX_SAMPLES), ("robust_samples", MAX_ROBUST_SAMPLES),
                     ("seed", None), ("max_iter", MAX_ITER)):
        if key in des:
            # sizes that cost memory or time have a limit, checked before any work
            opts[key] = integer(des[key], key, "[design]", source, lo=0, hi=top,
                                why="a larger value would exhaust memory or time")
    if "init_mm" in des:
        v = des["init_mm"]
        if not isinstance(v, list) or len(v) != n:
            raise ParameterError(f"{source}: init_mm in [design] must list {n} necks (mm), one "
                                 "per module")
        opts["init"] = np.array([_num(x, "init_mm", "[design]", source, positive=True)
                                 for x in v]) * MM
    if "robust" in des:
        if des["robust"] not in ("yield", "quantile", "expected", "worst"):
            raise ParameterError(f"{source}: robust in [design] must be \"yield\", "
                                 f"\"quantile\", \"expected\" or \"worst\", got "
                                 f"{des['robust']!r}")
        opts["robust"] = des["robust"]
    if "robust_retune" in des:
        if not isinstance(des["robust_retune"], bool):
            raise ParameterError(f"{source}: robust_retune in [design] must be true or false, "
                                 f"got {des['robust_retune']!r}")
        opts["robust_retune"] = des["robust_retune"]
    for key, opt in (("robust_quantile_percent", "robust_quantile"),
                     ("target_yield_percent", "target_yield")):
        if key in des:
            v = _num(des[key], key, "[design]", source, positive=True)
            if not v < 100:
                raise ParameterError(f"{source}: {key} in [design] must be a percentage "
                                     f"between 0 and 100, got {v:g}")
            opts[opt] = v / 100
    if "discrete" in des:
        if des["discrete"] not in ("auto", "local", "bonmin", "both"):
            raise ParameterError(f"{source}: discrete in [design] must be \"local\", "
                                 f"\"bonmin\" or \"both\", got {des['discrete']!r}")
        opts["discrete"] = des["discrete"]

    lim = d.get("limits", {})
    _check(lim, _LIMITS, "[limits]", source)
    if "tension_n" in lim:
        opts["tension_limit"] = _num(lim["tension_n"], "tension_n", "[limits]", source,
                                     positive=True)
    if "bend_deg" in lim:
        opts["bend_limit"] = number(lim["bend_deg"], "bend_deg", "[limits]", source,
                                    positive=True, hi=180.0,
                                    why="a joint cannot bend back past 180°") * DEG

    man = d.get("manufacturing", {})
    _check(man, _MANUF, "[manufacturing]", source)
    law = robot.law()
    llo, lhi = law.range_mm
    if "neck_range_mm" in man:
        r = man["neck_range_mm"]
        if not isinstance(r, list) or len(r) != 2:
            raise ParameterError(f"{source}: neck_range_mm in [manufacturing] must be [lo, hi]")
        lo, hi = (_num(x, "neck_range_mm", "[manufacturing]", source, positive=True) for x in r)
        if not lo < hi:
            raise ParameterError(f"{source}: neck_range_mm in [manufacturing] needs lo < hi, "
                                 f"got {r}")
        if lo < llo - 1e-9 or hi > lhi + 1e-9:
            raise ParameterError(f"{source}: neck_range_mm in [manufacturing] {lo:g}–{hi:g} mm "
                                 f"lies outside the stiffness law's range {llo:g}–{lhi:g} mm")
        opts["neck_range"] = (lo * MM, hi * MM)
    if "catalog_mm" in man:
        c = man["catalog_mm"]
        if not isinstance(c, list):
            raise ParameterError(f"{source}: catalog_mm in [manufacturing] must be a list (mm)")
        if not c:
            raise ParameterError(f"{source}: catalog_mm in [manufacturing] is empty: give at "
                                 "least one neck (mm)")
        vals = number_list(c, "catalog_mm", "[manufacturing]", source, max_len=MAX_CATALOG,
                           positive=True)
        rlo, rhi = (v / MM for v in opts.get("neck_range", (llo * MM, lhi * MM)))
        for v in vals:
            if v < rlo - 1e-9 or v > rhi + 1e-9:
                raise ParameterError(f"{source}: catalog_mm in [manufacturing] has {v:g} mm, "
                                     f"outside the usable range {rlo:g}–{rhi:g} mm (stiffness "
                                     "law and neck_range_mm)")
        opts["catalog"] = np.array(vals) * MM
    if "max_types" in man:
        opts["max_types"] = _int(man["max_types"], "max_types", "[manufacturing]", source,
                                 lo=1)
    if "sections" in man:
        secs = man["sections"]
        if not isinstance(secs, list) or not all(isinstance(s, list) and s for s in secs):
            raise ParameterError(f"{source}: sections in [manufacturing] must be a list of "
                                 "non-empty lists of module numbers")
        seen = set()
        out = []
        for s in secs:
            mods = tuple(_module(m, "sections", "[manufacturing]", source, n) for m in s)
            if seen & set(mods):
                raise ParameterError(f"{source}: sections in [manufacturing] list module "
                                     f"{min(seen & set(mods)) + 1} twice")
            seen |= set(mods)
            out.append(mods)
        opts["sections"] = out
    if "segment_lengths_mm" in man:
        c = man["segment_lengths_mm"]
        if not isinstance(c, list):
            raise ParameterError(f"{source}: segment_lengths_mm in [manufacturing] must be a "
                                 "list of printable segment lengths (mm)")
        if not c:
            raise ParameterError(f"{source}: segment_lengths_mm in [manufacturing] is empty: "
                                 "give at least one segment length (mm)")
        opts["segment_lengths"] = np.array([_num(x, "segment_lengths_mm", "[manufacturing]",
                                                 source, positive=True) for x in c]) * MM
    if "max_length_designs" in man:
        if "segment_lengths_mm" not in man:
            raise ParameterError(f"{source}: max_length_designs in [manufacturing] needs "
                                 "segment_lengths_mm (the set of lengths to choose from)")
        opts["max_length_designs"] = _int(man["max_length_designs"], "max_length_designs",
                                          "[manufacturing]", source, lo=1)

    cases_raw = d.get("case", [])
    if not isinstance(cases_raw, list) or not cases_raw:
        raise ParameterError(f"{source}: the task needs at least one [[case]]")
    parsed = []
    names = []
    for j, c in enumerate(cases_raw, 1):
        where = f"[[case]] #{j}"
        _check(c, _CASE, where, source)
        name = c.get("name")
        if not isinstance(name, str) or not name:
            raise ParameterError(f"{source}: missing key 'name' in {where}")
        if name in names:
            raise ParameterError(f"{source}: case name {name!r} used twice ([[case]] #{j})")
        names.append(name)
        where = f"[[case]] {name!r}"
        g = c.get("gravity", True)
        if isinstance(g, bool):
            grav = g
        else:
            grav = _vec(g, "gravity", where, source)
        targets = []
        for k, t in enumerate(tables(c.get("target", []), "target", where, source,
                                     max_len=MAX_TARGETS), 1):
            if isinstance(t, dict) and "case" in t and t["case"] != name:
                raise ParameterError(f"{source}: case in {where} [[case.target]] #{k} is "
                                     f"{t['case']!r}, not {name!r}")
            targets.append(_target(t, f"{where} [[case.target]] #{k}", source, n))
        parsed.append(dict(name=name, tensions=_named(c, "tensions_n", where, source, robot),
                           pulls=_named(c, "pulls_mm", where, source, robot, scale=MM),
                           free=_named(c, "free_tensions_n", where, source, robot, pair=True),
                           gravity=grav,
                           tip=(_vec(c["tip_force_n"], "tip_force_n", where, source)
                                if "tip_force_n" in c else None),
                           targets=targets))
    for k, t in enumerate(tables(d.get("target", []), "target", "the top-level table", source,
                                 max_len=MAX_TARGETS), 1):
        where = f"[[target]] #{k}"
        if not isinstance(t, dict) or "case" not in t:
            raise ParameterError(f"{source}: missing key 'case' in {where} (the case it belongs "
                                 "to)")
        if t["case"] not in names:
            raise ParameterError(f"{source}: case {t['case']!r} in {where} is not a [[case]] of "
                                 f"this task (cases: {', '.join(names)})")
        parsed[names.index(t["case"])]["targets"].append(_target(t, where, source, n))
    limit = opts.get("tension_limit")
    for p in parsed:       # refused here, not as an ill-posed problem inside IPOPT
        for tendon, (lo_t, _hi) in p["free"].items():
            if limit is not None and lo_t > limit:
                raise ParameterError(
                    f"{source}: free_tensions_n.{tendon} in [[case]] {p['name']!r} starts at "
                    f"{lo_t:g} N, above the tension limit tension_n = {limit:g} N in [limits]")
    cases = []
    for p in parsed:
        try:
            cases.append(LoadCase(p["name"], tensions=p["tensions"], pulls=p["pulls"],
                                  free_tensions=p["free"], gravity=p["gravity"],
                                  tip_force=p["tip"], targets=tuple(p["targets"])))
        except ParameterError as exc:
            raise ParameterError(f"{source}: [[case]] {p['name']!r}: {exc}") from None
        if not p["targets"]:
            raise ParameterError(f"{source}: [[case]] {p['name']!r} has no targets")
    name = string(d.get("name", Path(source).stem if source else "task"), "name",
                  "the top-level table", source, printable=True)
    description = string(d.get("description", ""), "description", "the top-level table",
                         source)
    return Task(str(name), Path(source) if source else None, robot, rpath, tuple(cases), opts,
                description)


def load_task(path) -> Task:
    """Read a task TOML file (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"task file {str(path)!r} does not exist")
    d = load_toml(path)
    return task_from_dict(d, source=str(path), base_dir=path.parent)


def design_task(task: Task, *, progress=None, **overrides):
    """Run :func:`~modten_design.design.design_necks` on a task (``overrides`` win)."""
    from .design import design_necks

    opts = {**task.options, **overrides}
    return design_necks(task.robot, task.cases, progress=progress, **opts)


def tensions_task(task: Task, *, robot=None, retune="all", progress=None):
    """Run :func:`~modten_design.inverse.find_tensions` on a task: its cases, limits and
    tolerances, on ``robot`` (default the task's; e.g. the designed, printed or calibrated
    robot, which must have the task robot's modules and tendons)."""
    from ..inverse.tensions import find_tensions

    if robot is None:
        robot = task.robot
    elif robot.n_modules != task.robot.n_modules or \
            robot.tendon_names != task.robot.tendon_names:
        raise ParameterError(
            f"robot {robot.name!r} has {robot.n_modules} modules and tendons "
            f"{', '.join(robot.tendon_names)}; the task's robot has {task.robot.n_modules} "
            f"and {', '.join(task.robot.tendon_names)}")
    o = task.options
    kw = {k: o[k] for k in ("tension_limit", "tolerance", "direction_tolerance", "bend_limit")
          if k in o}
    return find_tensions(robot, task.cases, retune=retune, progress=progress, **kw)
