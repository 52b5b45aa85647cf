"""Tension finding (inverse statics): with the necks fixed, the tendon tensions or pulls that
bring a robot onto its targets.

The same equilibrium-constrained NLP as neck design (:class:`~.nlp.EquilibriumNLP`) with
other decisions: per case, the tension of every chosen force-controlled tendon and the pull of
every chosen displacement-controlled tendon, each within its limits; the stiffness is the
robot's own.  The answer is checked by independent forward solves, as designs are.  This is
what re-tunes a printed (or calibrated) robot to a task after printing.

The objective in the loads is not convex: a reach-around's tip sweeps past its switch, and
the minimum that meets every target can be narrower than 0.1 N.  So IPOPT is a local
refinement of a global look by forward solves: per case, a log-spaced grid over the box of
its loads (one or two loads; coordinate-wise passes for more), each solve continued from the
last shape, a finer grid around the best coarse minima; IPOPT then starts from the best few
of them (and the case's own loads), and the best forward-checked result is kept: never worse
than the best start.

Example
-------
>>> import math
>>> from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon
>>> from modten_design.statics import solve_shape
>>> from modten_design.inverse import LoadCase, PointTarget
>>> mods = tuple(Module(JointSpec(0.024, stiffness=k), SegmentSpec(0.035, 0.03, 0.016))
...              for k in (0.4, 0.3, 0.2))
>>> robot = Robot("three", mods, (Tendon("T1", 0.011, 0.0, 2),), gravity=(0, 0, 0))
>>> goal = solve_shape(robot, tensions={"T1": 1.2}).tip
>>> r = find_tensions(robot, [LoadCase("reach", tensions={"T1": 0.5},
...                                    targets=(PointTarget(2, goal),))])
>>> r.success, round(r.tensions["reach"]["T1"], 4)
(True, 1.2)
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..units import DEG, MM
from .cases import FreeLoads, check_targets, prepare_case
from .evaluate import evaluate_design
from .nlp import EquilibriumNLP, NLPLimits, NLPObjective
from .targets import DEFAULT_DIRECTION_TOLERANCE, DEFAULT_TOLERANCE, LoadCase

__all__ = ["find_tensions", "TensionResult", "RETUNE"]

#: Which tendons of a case are chosen: "all" (every tendon the case names: fixed tensions and
#: pulls become free within the limits, their values the start; a case with keep-outs only
#: keeps its loads) or "free" (only the case's free tensions and pulls).
RETUNE = ("all", "free")
#: Weight of the loads' squares (N², mm²) in the objective: among equally good loads the
#: least effort (antagonistic tendons otherwise co-contract freely); far below the targets'
#: scale (an error of 1 µm at 0.5 mm tolerance weighs 4e-6).
LOAD_REGULARISATION = 1e-8
#: Upper bound of a tension when no tension limit is given, N (a bound IPOPT never reaches).
_UNBOUNDED = 1e6


@dataclass(frozen=True, eq=False)
class TensionResult:
    """Result of :func:`find_tensions`.

    Attributes
    ----------
    success : bool
        IPOPT converged and the independent forward solve meets every target and limit.
    message : str
        Why not (the residual errors in mm / degrees), or a one-line summary.
    nit : int
        IPOPT iterations.
    tensions : dict case -> {tendon: N}
        The tensions found (force-controlled tendons) and, for pulled tendons, the tension
        the forward solve gives.
    pulls : dict case -> {tendon: m}
        The pulls found (displacement-controlled tendons).
    cases : list of CaseResult
        The forward-solved shapes and target errors at the loads found.
    objective : float
        Σ weight·(error/tolerance)² of the forward solve (penalties included).
    max_error : float
        Largest length-target error, m.
    max_direction_error : float
        Largest direction error, rad.
    statics_solves, time_s, ipopt_status
    load_cases : list of LoadCase
        The input cases with the loads found as fixed loads (ready to solve or to design).
    """

    success: bool
    message: str
    nit: int
    tensions: dict
    pulls: dict
    cases: list
    objective: float
    max_error: float
    max_direction_error: float
    statics_solves: int = 0
    time_s: float = 0.0
    ipopt_status: str = ""
    load_cases: list = field(default_factory=list, repr=False)

    @property
    def max_error_mm(self) -> float:
        return self.max_error / MM

    def to_dict(self) -> dict:
        """The JSON form of ``modten tensions --json`` (N, mm, deg)."""
        return {"success": bool(self.success), "message": self.message, "nit": int(self.nit),
                "tensions_n": {c: dict(v) for c, v in self.tensions.items()},
                "pulls_mm": {c: {k: v / MM for k, v in d.items()}
                             for c, d in self.pulls.items()},
                "objective": float(self.objective), "max_error_mm": self.max_error / MM,
                "max_direction_error_deg": self.max_direction_error / DEG,
                "statics_solves": int(self.statics_solves), "time_s": float(self.time_s),
                "ipopt_status": self.ipopt_status,
                "cases": [c.to_dict() for c in self.cases]}

    def __repr__(self):
        lines = [f"TensionResult({'success' if self.success else 'NOT MET'}, {self.nit} IPOPT "
                 f"iterations, max error {self.max_error_mm:.3f} mm / "
                 f"{self.max_direction_error / DEG:.2f}°)"]
        for c in self.cases:
            loads = [f"{k} {v:.3f} N" for k, v in self.tensions.get(c.name, {}).items()
                     if k not in self.pulls.get(c.name, {})]
            loads += [f"{k} pull {v / MM:.3f} mm ({self.tensions[c.name].get(k, 0.0):.3f} N)"
                      for k, v in self.pulls.get(c.name, {}).items()]
            lines.append(f"  case {c.name}: {', '.join(loads) or 'no tendon load'}; max error "
                         f"{c.max_error_mm:.3f} mm{'' if c.success else ' (not met)'}")
        if not self.success:
            lines.append(f"  message: {self.message}")
        return "\n".join(lines)


def _free_case(case: LoadCase, robot, retune, tension_limit, pull_limit) -> LoadCase:
    """``case`` with the tendons to choose as free tensions / pulls, bounded by the limits."""
    th = tension_limit if math.isfinite(tension_limit) else _UNBOUNDED
    ph = pull_limit if pull_limit is not None else robot.total_length()
    for k, (lo, hi) in case.free_pulls.items():
        if hi > robot.total_length():
            raise ParameterError(
                f"case {case.name!r}: free pull {k!r} up to {hi:g} m is longer than the robot "
                f"({robot.total_length():g} m): pulls are in metres in the API (mm only in "
                "files and the CLI)")
    free_t = {k: (lo, min(hi, th)) for k, (lo, hi) in case.free_tensions.items()}
    free_p = {k: (lo, min(hi, ph)) for k, (lo, hi) in case.free_pulls.items()}
    fixed_t, fixed_p = case.tensions, case.pulls
    # a case with keep-outs only (a released robot that must stay clear) keeps its loads:
    # it has nothing to reach
    if retune == "all" and any(t.kind != "keepout" for t in case.targets):
        free_t.update({k: (0.0, th) for k in fixed_t})
        free_p.update({k: (0.0, ph) for k in fixed_p})
        fixed_t, fixed_p = {}, {}
    for k, (lo, hi) in list(free_t.items()) + list(free_p.items()):
        if lo > hi:
            raise ParameterError(f"case {case.name!r}: tendon {k!r} has a lower bound {lo:g} "
                                 f"above the limit {hi:g}")
    loads = case.loads.replace(tensions=fixed_t, pulls=fixed_p)
    return LoadCase(case.name, loads=loads, free_tensions=free_t, free_pulls=free_p,
                    targets=case.targets)


def _start(case: LoadCase, pc) -> tuple:
    """Start values: the case's own loads (clipped into the bounds), else mid-bounds."""
    t = np.array([np.clip(case.tensions.get(nm, 0.5 * sum(pc.case.free_tensions[nm])),
                          *pc.case.free_tensions[nm]) for nm in pc.free])
    p = np.array([np.clip(case.pulls.get(nm, 0.5 * sum(pc.case.free_pulls[nm])),
                          *pc.case.free_pulls[nm]) / MM for nm in pc.free_pulls])
    return t, p


#: Points of the scan of a case's free loads over their box (forward solves): per axis of a
#: full grid when the case chooses one or two loads, per axis of coordinate-wise passes when
#: it chooses more.  Log-spaced: a tension's effect on the shape scales with its size, and
#: the reach-around objective has minima narrower than 0.1 N near 1 N.
SCAN_POINTS = {1: 40, 2: 12}
#: Points per axis of the finer grid between the neighbours of each coarse minimum.
SCAN_REFINE = {1: 17, 2: 7}
SCAN_POINTS_COORDINATE = 16
SCAN_PASSES = 2
#: Lowest nonzero point of a scan from zero, as a fraction of the top of the box.
SCAN_FLOOR = 1e-2
#: Top of the scan of a load with no finite limit: this times the load that bends the
#: stiffest joint the tendon crosses to the bend limit (more only presses it into the limit).
SCAN_REACH = 1.5
#: Starts IPOPT refines: the best distinct local minima of the scan.
N_STARTS = 3


def _scan_box(pc, robot, bend_limit) -> list:
    """(lo, hi) per free load of a case (N, then mm), the top cut to :data:`SCAN_REACH`."""
    k = np.asarray(robot.stiffnesses(), float)
    box = []
    for nm in pc.free:
        lo, hi = pc.case.free_tensions[nm]
        t = robot.tendon(nm)
        reach = SCAN_REACH * float(k[:t.end_module + 1].max()) * bend_limit / max(t.radius,
                                                                                  1e-6)
        box.append((lo, max(lo, min(hi, reach))))
    for nm in pc.free_pulls:
        lo, hi = pc.case.free_pulls[nm]
        t = robot.tendon(nm)
        reach = SCAN_REACH * (t.end_module + 1) * t.radius * bend_limit
        box.append((lo / MM, max(lo, min(hi, reach)) / MM))
    return box


def _grid(lo, hi, n) -> np.ndarray:
    """``n`` log-spaced points from ``lo`` to ``hi`` (``lo`` itself first when it is 0)."""
    if not hi > lo:
        return np.array([lo])
    floor = max(lo, SCAN_FLOOR * hi)
    if lo < floor:
        return np.concatenate([[lo], np.geomspace(floor, hi, n - 1)])
    return np.geomspace(lo, hi, n)


def _local_minima(objs: np.ndarray) -> list:
    """Grid indices whose objective is no larger than any axis neighbour's, best first."""
    out = []
    for idx in np.ndindex(*objs.shape):
        f = objs[idx]
        if not math.isfinite(f):
            continue
        ok = True
        for a in range(objs.ndim):
            for step in (-1, 1):
                j = list(idx)
                j[a] += step
                if 0 <= j[a] < objs.shape[a] and objs[tuple(j)] < f:
                    ok = False
        if ok:
            out.append(idx)
    return sorted(out, key=lambda i: objs[i])


def _scan_case(check_case, ci, v0, box) -> list:
    """Multistart candidates ``(objective, values, shape)`` of one case, best first: its
    start, and the best local minima of a scan of forward solves over its box (a grid for
    one or two loads, coordinate-wise passes for more).  Each solve starts from the previous
    shape of the sweep: a continuation along the load, the branch a robot follows when its
    tendons are pulled in."""
    ev = check_case(ci, v0, None)
    start = (ev.objective, v0, ev.cases[0].shape)
    if ev.success or not box:
        return [start]          # the start meets every target: IPOPT only refines it
    d = len(box)
    found = [start]
    if d in SCAN_POINTS:
        axes = [_grid(lo, hi, SCAN_POINTS[d]) for lo, hi in box]
        coarse = _grid_scan(check_case, ci, axes)
        found += coarse[:N_STARTS]
        # the valleys of a reach-around are narrower than the coarse steps: a finer grid
        # between the neighbours of each coarse minimum
        for _, v, _ in coarse[:N_STARTS]:
            fine = []
            for a, x in enumerate(v):
                i = int(np.argmin(np.abs(axes[a] - x)))
                lo, hi = axes[a][max(i - 1, 0)], axes[a][min(i + 1, len(axes[a]) - 1)]
                fine.append(np.linspace(lo, hi, SCAN_REFINE[d]) if hi > lo else np.array([x]))
            found += _grid_scan(check_case, ci, fine)[:1]
    else:
        best = start
        for _ in range(SCAN_PASSES):
            for a, (lo, hi) in enumerate(box):
                prev = best[2]
                for x in _grid(lo, hi, SCAN_POINTS_COORDINATE):
                    v = best[1].copy()
                    v[a] = x
                    ev = check_case(ci, v, prev)
                    prev = ev.cases[0].shape
                    if ev.objective < best[0]:
                        best = (ev.objective, v, prev)
        found.append(best)
    return sorted(found, key=lambda c: c[0])


def _grid_scan(check_case, ci, axes) -> list:
    """Forward solves over the grid ``axes`` (one solve warm-started from the last): its
    local minima ``(objective, values, shape)``, best first."""
    objs = np.full([len(a) for a in axes], math.inf)
    shapes, prev = {}, None
    for idx in np.ndindex(*objs.shape):
        v = np.array([axes[a][i] for a, i in enumerate(idx)])
        ev = check_case(ci, v, prev)
        objs[idx] = ev.objective
        prev = shapes[idx] = ev.cases[0].shape
    return [(objs[idx], np.array([axes[a][i] for a, i in enumerate(idx)]), shapes[idx])
            for idx in _local_minima(objs)]


def _multistarts(cands, pcs) -> list:
    """Joint starts over the cases (the k-th best of every case's candidates), distinct."""
    starts = []
    for k in range(max(len(c) for c in cands)):
        pick = [c[min(k, len(c) - 1)] for c in cands]
        t = [v[1][:len(pc.free)] for v, pc in zip(pick, pcs)]
        p = [v[1][len(pc.free):] for v, pc in zip(pick, pcs)]
        free = FreeLoads(t, p)
        if not any(_same(free, s[0]) for s in starts):
            starts.append((free, [v[2] for v in pick], sum(v[0] for v in pick)))
    return sorted(starts, key=lambda s: s[2])


def _same(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a.tensions + a.pulls_mm,
                                                   b.tensions + b.pulls_mm))


def find_tensions(robot, cases, *, retune="all", tension_limit=math.inf, pull_limit=None,
                  tolerance=DEFAULT_TOLERANCE,
                  direction_tolerance=DEFAULT_DIRECTION_TOLERANCE, bend_limit=None,
                  max_iter=500, progress=None) -> TensionResult:
    """The tendon tensions or pulls that best bring ``robot`` (necks fixed) onto the targets.

    Parameters
    ----------
    robot : Robot
        The robot as it is (printed, measured or calibrated): its stiffness is kept.
    cases : sequence of LoadCase
        Targets and the other loads (gravity, tip force, forces, moments, friction) per case.
    retune : "all" or "free"
        "all": every tendon a case names is chosen (its given tension or pull is the start),
        except in cases with keep-out targets only (nothing to reach: their loads stay);
        "free": only the case's ``free_tensions`` / ``free_pulls``.
    tension_limit : N
        Upper bound of every tension (chosen ones and those of pulled tendons).
    pull_limit : m, optional
        Upper bound of a chosen pull (default: the robot's length).
    tolerance, direction_tolerance : m, rad
        Targets are met within them; the objective is Σ weight·(error/tolerance)².
    bend_limit : rad, optional
        Largest bend of any joint (default ``robot.bend_limit``).
    max_iter : int
        IPOPT iterations.
    progress : callable(str), optional

    Returns
    -------
    TensionResult
        ``success`` False (with the residual errors in ``message``) when a target is out of
        reach within the limits: the best loads found are still returned.
    """
    t_start = time.perf_counter()
    say = progress or (lambda msg: None)
    cases = list(cases)
    if not cases:
        raise ParameterError("cases must hold at least one LoadCase")
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise ParameterError(f"case names must be unique, got {names}")
    if retune not in RETUNE:
        raise ParameterError(f"retune must be 'all' or 'free', got {retune!r}")
    tension_limit = float(tension_limit)
    if not tension_limit > 0:
        raise ParameterError(f"tension_limit must be > 0 (N), got {tension_limit!r}")
    if pull_limit is not None and not (math.isfinite(pull_limit) and pull_limit > 0):
        raise ParameterError(f"pull_limit must be finite and > 0 (m), got {pull_limit!r}")
    check_targets(robot, cases)
    free_cases = [_free_case(c, robot, retune, tension_limit, pull_limit) for c in cases]
    if not any(fc.free_tensions or fc.free_pulls for fc in free_cases):
        raise ParameterError("no tendon to choose: the cases name no tendon (retune='all') or "
                             "no free tension or pull (retune='free')")
    bl = robot.bend_limit if bend_limit is None else float(bend_limit)
    pcs = [prepare_case(robot, fc) for fc in free_cases]
    counter = [0]
    say(f"building the NLP: {len(pcs)} case(s), "
        f"{sum(len(pc.free) + len(pc.free_pulls) for pc in pcs)} tendon load(s) to choose")
    nlp = EquilibriumNLP(pcs, limits=NLPLimits(bl, tension_limit),
                         objective=NLPObjective(tolerance, direction_tolerance,
                                                load_regularisation=LOAD_REGULARISATION))

    def check(free, q0=None):
        return evaluate_design(robot, None, tolerance=tolerance,
                               direction_tolerance=direction_tolerance,
                               free_tensions=free.tension_dict(pcs),
                               free_pulls=free.pull_dict(pcs), bend_limit=bl,
                               tension_limit=tension_limit, counter=counter, prepared=pcs,
                               q0=q0)

    def check_case(ci, values, q0):
        pc = pcs[ci]
        nf = len(pc.free)
        free = FreeLoads([np.asarray(values[:nf])], [np.asarray(values[nf:])])
        return evaluate_design(robot, None, tolerance=tolerance,
                               direction_tolerance=direction_tolerance,
                               free_tensions=free.tension_dict([pc]),
                               free_pulls=free.pull_dict([pc]), bend_limit=bl,
                               tension_limit=tension_limit, counter=counter, prepared=[pc],
                               q0=None if q0 is None else [q0])

    say("scanning the loads over their limits (forward solves)")
    cands = []
    for ci, (c, pc) in enumerate(zip(cases, pcs)):
        t0, p0 = _start(c, pc)
        cands.append(_scan_case(check_case, ci, np.concatenate([t0, p0]),
                                _scan_box(pc, robot, bl)))
    best, nit = None, 0          # never worse than the best forward-checked start
    for free0, shapes0, _ in _multistarts(cands, pcs)[:N_STARTS + 1]:
        ev0 = check(free0, shapes0)
        if best is None or ev0.objective < best[1].objective:
            best = (None, ev0, free0)
        say("solving for the tensions (IPOPT)")
        sol = nlp.solve(nlp.x0([r.shape for r in ev0.cases],
                               tensions=free0.tensions, pulls_mm=free0.pulls_mm),
                        max_iter=max_iter)
        nit += sol.nit
        x = np.clip(sol.x, nlp.lbx, nlp.ubx)      # IPOPT relaxes its bounds by ~1e-8
        free = FreeLoads(nlp.tensions(x), nlp.pulls_mm(x))
        ev = check(free)
        if ev.objective < best[1].objective or (best[0] is None and
                                                 ev.objective <= best[1].objective):
            best = (sol, ev, free)
        if best[0] is not None and best[0].success and best[1].success:
            break
    sol, ev, free = best
    status = "" if sol is None else sol.status
    tensions = {}
    for fc, c in zip(free_cases, ev.cases):
        got = c.shape.tensions if c.shape is not None else c.tensions
        tensions[c.name] = {k: float(got.get(k, 0.0)) for k in fc.tendons}
    pulls = {c.name: {k: float(v) for k, v in c.pulls.items()} for c in ev.cases}
    lens = [c.max_error for c in ev.cases]
    dirs = [c.max_direction_error for c in ev.cases]
    ok = bool(ev.success and (sol is None or sol.success))
    if ok:
        message = (f"every target met (max error {max(lens, default=0) / MM:.3f} mm, "
                   f"{max(dirs, default=0) / DEG:.2f}°)")
    elif ev.success:
        message = f"IPOPT stopped with {status}, although the forward check meets every target"
    else:
        message = ev.message
    out_cases = []
    for c, r in zip(cases, ev.cases):
        ten = {k: v for k, v in tensions[c.name].items() if k not in pulls[c.name]}
        out_cases.append(LoadCase(c.name, loads=c.loads.replace(tensions=ten,
                                                                pulls=pulls[c.name]),
                                  targets=c.targets))
    return TensionResult(ok, message, nit, tensions, pulls, ev.cases, ev.objective,
                         max(lens, default=0.0), max(dirs, default=0.0), counter[0],
                         time.perf_counter() - t_start, status or "scan only", out_cases)
