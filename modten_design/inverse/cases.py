"""Load cases prepared for one robot structure: the model, its parameter vector, the planar
axis, the contact candidates of wrap and keep-out obstacles; the forward solve of a case; and
the free tendons' values per case (:class:`FreeLoads`), shared by neck design and tension
finding.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..units import MM
from .targets import LoadCase

__all__ = ["PreparedCase", "prepare_case", "forward_solve", "case_tensions", "case_pulls",
           "resolved_loads", "check_targets", "FreeLoads"]


@dataclass(eq=False)
class PreparedCase:
    """A load case prepared for one robot structure.

    ``free`` / ``free_pulls`` name the tendons whose tension / pull is a decision of the NLP
    (in the robot's tendon order: ``free_idx`` / ``pull_idx``); ``wrap_cand`` are the contact
    candidates of wrap objects, ``wrap_target_cand`` per wrap target (its index, the
    candidates of its modules), ``keep_cand`` (candidate, margin) of keep-outs.
    """

    case: LoadCase
    robot: object           # the robot with the case's obstacles
    model: object
    sysd: dict
    p: np.ndarray
    axis: object            # planar axis or None
    mask: tuple             # displacement-controlled tendons (fixed or free pulls)
    gravity: np.ndarray
    tip_force: object
    free: list
    free_idx: list
    wrap_cand: list
    wrap_target_cand: list
    keep_cand: list
    forces: list
    moments: list
    friction: dict
    free_pulls: list
    pull_idx: list


def resolved_loads(case: LoadCase, robot):
    """The case's fixed loads checked against ``robot`` (:meth:`Loads.resolve`): gravity
    vector, tip force, forces with their points, moments, signed friction."""
    try:
        return case.loads.resolve(robot)
    except ParameterError as exc:
        raise ParameterError(f"case {case.name!r}: {exc}") from None


def prepare_case(robot, case: LoadCase, *, planar=None, friction=None) -> PreparedCase:
    """Build the model and parameter vector of ``case`` for ``robot``'s structure.

    ``planar``: None finds the case's plane of symmetry (a planar model when it has one),
    False always builds the 3-D model (calibration: the parameters may break the symmetry).
    ``friction``: None builds the friction terms when the case has friction, True always
    (a fitted μ enters the ``friction`` block later).  The one path from a load case to
    its equilibrium's model and parameters, for design, tension finding and calibration.
    """
    from ..physics import build_model
    from ..statics import planar_axis

    obstacles = case.obstacles()
    rc = robot.with_(obstacles=obstacles)
    loads = resolved_loads(case, robot)
    g, tipf = loads.gravity, loads.tip_force
    fl, ml, mu = loads.forces, loads.moments, loads.friction
    ten = dict(case.tensions)
    for nm, (lo, hi) in case.free_tensions.items():
        ten[nm] = max(hi, 1e-3)      # counts as loaded for the planarity test
    pulls = dict(case.pulls)
    for nm, (lo, hi) in case.free_pulls.items():
        robot.tendon(nm)
        if hi > robot.total_length():
            raise ParameterError(
                f"case {case.name!r}: free pull {nm!r} up to {hi:g} m is longer than the "
                f"robot ({robot.total_length():g} m): pulls are in metres in the API (mm only "
                "in files and the CLI)")
        pulls[nm] = hi
    u = planar_axis(rc, ten, pulls, g, tipf, fl, ml, bool(obstacles)) \
        if planar is None else None
    model = build_model(rc, planar=u is not None, with_obstacles=bool(obstacles),
                        force_modules=[f[0] for f in fl], moment_modules=[m[0] for m in ml],
                        friction=bool(mu) if friction is None else bool(friction))
    p = model.params(rc, tensions=dict(case.tensions), pulls=pulls, gravity=g,
                     tip_force=tipf, planar_axis=u, forces=fl, moments=ml, friction=mu)
    names = rc.tendon_names
    mask = tuple(nm in pulls for nm in names)
    sysd = model.system(mask, bool(obstacles))
    n_wrap = sum(1 for t in case.targets if t.kind == "wrap")
    wrap_cand, keep_cand, wrap_target_cand = [], [], []
    keep = [t for t in case.targets if t.kind == "keepout"]
    for c, (o, i) in enumerate(model.contact_info if obstacles else ()):
        if o < n_wrap:
            wrap_cand.append(c)
        else:
            keep_cand.append((c, keep[o - n_wrap].margin))
    w = 0
    for j, t in enumerate(case.targets):
        if t.kind == "wrap":
            cands = [c for c, (o, i) in enumerate(model.contact_info)
                     if o == w and i in t.modules]
            wrap_target_cand.append((j, cands))
            w += 1
    free = list(case.free_tensions)
    free_pulls = list(case.free_pulls)
    return PreparedCase(case, rc, model, sysd, p, u, mask, g, tipf, free,
                        [names.index(nm) for nm in free], wrap_cand, wrap_target_cand,
                        keep_cand, fl, ml, mu, free_pulls,
                        [names.index(nm) for nm in free_pulls])


def case_tensions(case: LoadCase, free_values: dict) -> dict:
    """The case's fixed tensions with the chosen free ones (clipped into their bounds: IPOPT
    may return a value a rounding error outside them, e.g. -1e-8 N for a bound of 0)."""
    t = dict(case.tensions)
    t.update({k: min(max(float(v), case.free_tensions[k][0]), case.free_tensions[k][1])
              for k, v in free_values.items() if k in case.free_tensions})
    return t


def case_pulls(case: LoadCase, free_values: dict) -> dict:
    """The case's fixed pulls with the chosen free ones (m; clipped into their bounds)."""
    t = dict(case.pulls)
    t.update({k: min(max(float(v), case.free_pulls[k][0]), case.free_pulls[k][1])
              for k, v in free_values.items() if k in case.free_pulls})
    return t


def forward_solve(pc: PreparedCase, robot, tensions, *, pulls=None, q0=None, counter=None):
    """Forward solve of a prepared case for ``robot``'s necks (solve_shape, contact on)."""
    from ..statics import solve_shape

    # Keep-out obstacles exert no force on a design that respects them (a shape with every
    # gap >= 0 and zero contact forces is also the equilibrium with contact), so they are
    # checked geometrically on the contact-free shape; wrap objects push: contact on.
    wrap = [t.obstacle for t in pc.case.targets if t.kind == "wrap"]
    rc = robot.with_(obstacles=tuple(wrap))
    if counter is not None:
        counter[0] += 1
    if q0 is not None and getattr(q0, "key", None) is not None and not wrap and \
            len(q0.q) != len(q0.state):
        q0 = q0.q
    return solve_shape(rc, tensions=tensions,
                       pulls=dict(pc.case.pulls) if pulls is None else pulls,
                       gravity=pc.gravity, tip_force=pc.tip_force, contact=bool(wrap),
                       planar=pc.axis is not None, q0=q0,
                       forces=[tuple(f) for f in pc.forces] or None,
                       moments=[tuple(m) for m in pc.moments] or None,
                       friction=pc.case.friction, sliding=pc.case.sliding)


def check_targets(robot, cases):
    """Every target's modules and every named tendon exist (ParameterError otherwise)."""
    n = robot.n_modules
    for c in cases:
        for t in c.targets:
            mods = list(getattr(t, "modules", ())) + ([t.module] if hasattr(t, "module") else [])
            for m in mods:
                if not (isinstance(m, (int, np.integer)) and 0 <= m < n):
                    raise ParameterError(f"case {c.name!r}: target {t.name!r} module "
                                         f"{m + 1 if isinstance(m, int) else m} is not in 1..{n}")
        for nm in c.tendons:
            robot.tendon(nm)


@dataclass(frozen=True)
class FreeLoads:
    """The free tendons' values per case: tensions (N) and pulls (mm), arrays in the
    prepared cases' ``free`` / ``free_pulls`` order."""

    tensions: list
    pulls_mm: list

    @classmethod
    def midpoints(cls, pcs) -> "FreeLoads":
        return cls([np.array([0.5 * sum(pc.case.free_tensions[nm]) for nm in pc.free])
                    for pc in pcs],
                   [np.array([0.5 * sum(pc.case.free_pulls[nm]) / MM for nm in pc.free_pulls])
                    for pc in pcs])

    def tension_dict(self, pcs) -> dict:
        """case -> {tendon: N} for the cases with free tensions."""
        return {pc.case.name: dict(zip(pc.free, map(float, self.tensions[ci])))
                for ci, pc in enumerate(pcs) if pc.free}

    def pull_dict(self, pcs) -> dict:
        """case -> {tendon: m} for the cases with free pulls."""
        return {pc.case.name: {nm: float(v) * MM for nm, v in zip(pc.free_pulls,
                                                                  self.pulls_mm[ci])}
                for ci, pc in enumerate(pcs) if pc.free_pulls}
