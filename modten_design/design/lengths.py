"""Segment (limb) lengths chosen from a set of printable lengths together with the necks.

The lengths are parameters of the model's equations, so the NLP first relaxes them
continuously (necks continuous, nominal loads); the relaxed lengths are rounded to the set and
a local search changes one module's length to a neighbouring value of the set at a time,
every candidate a full neck design checked by forward solves.
"""
from __future__ import annotations

import numpy as np

from ..inverse.nlp import LengthVariables
from ..units import MM
from .results import LengthSearch

__all__ = ["search_lengths"]


def search_lengths(problem, lset, d0g, free0, design_at, max_designs):
    """Choose each module's segment length from ``lset`` (sorted, m).

    ``problem``: the :class:`~.stages.DesignProblem` of the template; ``d0g``/``free0``: its
    start; ``design_at(robot, tolerance_report)`` designs the necks of a robot with given
    lengths (the whole neck pipeline) and returns its :class:`~.results.Design`.

    First improvement, candidates nearest the relaxed lengths first; a candidate that meets
    every target beats one that misses; the search ends when a candidate meets every target,
    no neighbour improves, or ``max_designs`` candidates were designed.  Returns ``(best
    design, the robot it was designed from, chosen indices, LengthSearch, work of the search:
    statics_solves, iterations, nlp_solves)``.
    """
    robot, say = problem.robot, problem.say
    n = robot.n_modules
    K = lset.size
    frac = np.array([m.segment.com / m.segment.length for m in robot.modules])
    l_tmpl = np.array([m.segment.length for m in robot.modules])
    l0 = np.clip(l_tmpl, lset[0], lset[-1])
    G = problem.group_matrix()
    relaxed = {}
    relaxed_iterations = 0
    if K > 1:
        say(f"segment lengths: relaxing {n} lengths in {lset[0] / MM:g}–{lset[-1] / MM:g} mm "
            "in the NLP")
        nlp = problem.build_nlp(None, None, d0g, lengths=LengthVariables(
            lset[0] / MM, lset[-1] / MM, l0 / MM, frac))
        start = robot.with_segment_lengths(l0)
        shapes = problem.warm_shapes(G, d0g, free0, robot=start)
        sol = nlp.solve(problem.x0(nlp, d0g, free0, shapes), max_iter=problem.options.max_iter)
        lr = np.clip(sol.x[nlp.len_slice] * MM, lset[0], lset[-1])
        dr = np.clip(G @ (nlp.necks_mm(sol.x) * MM), problem.lo, problem.hi)
        relaxed_iterations = sol.nit
        relaxed = dict(relaxed_mm=(lr / MM).tolist(), relaxed_necks_mm=(dr / MM).tolist(),
                       relaxed_status=sol.status, relaxed_objective=float(sol.f),
                       relaxed_iterations=sol.nit)
    else:
        lr = l0         # one length: nothing to relax
        dr = G @ d0g
    seen, robots = {}, {}

    def design(idx):
        key = tuple(int(i) for i in idx)
        if key not in seen:
            rb = robots[key] = robot.with_segment_lengths(lset[list(key)]).with_necks(dr)
            d = seen[key] = design_at(rb, False)
            say(f"segment lengths {', '.join(f'{v:g}' for v in lset[list(key)] / MM)} mm: "
                f"objective {d.stats.objective:.4g}{'' if d.success else ' (targets missed)'}")
        return seen[key]

    cur = [int(np.argmin(np.abs(lset - v))) for v in lr]
    best = design(cur)
    improved = not best.success
    while improved and len(seen) < max_designs:
        improved = False
        moves = []
        for i in range(n):
            for step in (-1, 1):
                j = cur[i] + step
                if 0 <= j < K:
                    a = list(cur)
                    a[i] = j
                    moves.append(a)
        moves.sort(key=lambda a: float(np.sum(np.abs(lset[a] - lr))))
        for a in moves:
            if tuple(a) in seen:
                continue        # evaluated before, and not better than the current best
            if len(seen) >= max_designs:
                improved = True     # moves left untried: stopped by the budget
                break
            d = design(a)
            fb = best.stats.objective
            # a design that meets every target beats one that misses (whatever the objective)
            if (d.success and not best.success) or d.stats.objective < fb - 1e-9 * max(1.0, fb):
                cur, best = a, d
                improved = not d.success     # a design that meets every target ends it
                break
    info = LengthSearch(
        set_mm=(lset / MM).tolist(), template_mm=(l_tmpl / MM).tolist(),
        choice_mm=(lset[cur] / MM).tolist(), designs=len(seen),
        stopped=("targets met" if best.success else "budget" if improved else "local minimum"),
        candidates=[{"lengths_mm": (lset[list(k)] / MM).tolist(),
                     "objective": float(v.stats.objective), "success": bool(v.success)}
                    for k, v in seen.items()], **relaxed)
    say(f"segment lengths chosen: {', '.join(f'{v:g}' for v in lset[cur] / MM)} mm after "
        f"{len(seen)} designs")
    work = dict(statics_solves=sum(v.stats.statics_solves for v in seen.values()),
                iterations=relaxed_iterations + sum(v.stats.iterations for v in seen.values()),
                nlp_solves=(K > 1) + sum(v.stats.nlp_solves for v in seen.values()))
    return best, robots[tuple(cur)], cur, info, work
