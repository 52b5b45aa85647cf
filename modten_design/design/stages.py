"""The neck-design pipeline's shared state and its first stage.

A design runs as stages on one :class:`DesignProblem`: the continuous NLP (with restarts),
the robust refinement (:mod:`.robust`), tying to ``max_types`` types, the catalog
(:mod:`.catalog`) or segment lengths (:mod:`.lengths`), and the forward check.  Each stage
takes and returns a :class:`Candidate`; the problem counts the work.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ConvergenceError
from ..inverse.cases import FreeLoads, case_pulls, case_tensions, forward_solve
from ..inverse.evaluate import Evaluation, ForwardCheck
from ..inverse.nlp import EquilibriumNLP, NeckVariables, NLPLimits, NLPObjective, NLPSolution
from ..units import MM
from .options import DesignOptions
from .starts import Attempt, neck_starts, screen_tensions

__all__ = ["DesignProblem", "Candidate", "solve_continuous", "groups_from"]


@dataclass(eq=False)
class Candidate:
    """A design on the way: neck per group (m), free loads, its forward check."""

    G: np.ndarray
    necks_g: np.ndarray
    free: FreeLoads
    evaluation: Evaluation
    solution: NLPSolution | None = None

    @property
    def necks(self) -> np.ndarray:
        return self.G @ self.necks_g

    @property
    def converged(self) -> bool:
        return all(r.converged for r in self.evaluation.cases)


def groups_from(n, sections):
    """Neck groups: the sections (0-based modules), then every other module alone."""
    from ..errors import ParameterError

    seen = {}
    groups = []
    for sec in sections or ():
        mods = tuple(sorted(int(i) for i in sec))
        for i in mods:
            if not 0 <= i < n:
                raise ParameterError(f"sections: module {i + 1} is not in 1..{n}")
            if i in seen:
                raise ParameterError(f"sections: module {i + 1} is in two sections")
            seen[i] = len(groups)
        groups.append(mods)
    for i in range(n):
        if i not in seen:
            groups.append((i,))
    return groups


@dataclass(eq=False)
class DesignProblem:
    """What every stage of one neck design shares.

    ``robot`` is the template with its stiffness law; ``prepared`` its load cases;
    ``lo``/``hi`` the usable neck range (m); ``check`` the forward check (and the statics
    counter); ``iterations``/``nlp_solves`` count the IPOPT work.
    """

    robot: object
    prepared: list
    law: object
    groups: list
    lo: float
    hi: float
    options: DesignOptions
    bend_limit: float
    check: ForwardCheck
    say: object = None
    iterations: int = 0
    nlp_solves: int = 0
    notes: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.say is None:
            self.say = lambda msg: None

    @property
    def counter(self) -> list:
        return self.check.counter

    def with_groups(self, groups) -> "DesignProblem":
        """The same problem with other neck groups (the work counted so far carried on)."""
        return replace(self, groups=list(groups), notes={})

    def group_matrix(self, groups=None) -> np.ndarray:
        groups = self.groups if groups is None else groups
        G = np.zeros((self.robot.n_modules, len(groups)))
        for gi, mods in enumerate(groups):
            G[list(mods), gi] = 1.0
        return G

    def build_nlp(self, scenarios, robust, center_g, weights=None, lengths=None):
        o = self.options
        necks = NeckVariables(tuple(self.groups), self.law, self.lo / MM, self.hi / MM,
                              np.asarray(center_g) / MM)
        return EquilibriumNLP(self.prepared, necks=necks, lengths=lengths,
                              limits=NLPLimits(self.bend_limit, o.tension_limit),
                              objective=NLPObjective(o.tolerance, o.direction_tolerance),
                              scenarios=scenarios, robust=robust, weights=weights)

    def warm_shapes(self, G, necks_g, free: FreeLoads, robot=None):
        """Forward solves of every case at these necks (None where a solve fails)."""
        robot = self.robot if robot is None else robot
        d = G @ necks_g
        ft, fp = free.tension_dict(self.prepared), free.pull_dict(self.prepared)
        shapes = []
        for pc in self.prepared:
            ten = case_tensions(pc.case, ft.get(pc.case.name, {}))
            pulls = case_pulls(pc.case, fp.get(pc.case.name, {}))
            try:
                shapes.append(forward_solve(pc, robot.with_necks(d), ten, pulls=pulls,
                                            counter=self.counter))
            except ConvergenceError:
                shapes.append(None)
        return shapes

    def x0(self, nlp, necks_g, free: FreeLoads, shapes=None):
        if shapes is None:
            shapes = self.warm_shapes(nlp.G, necks_g, free)
        return nlp.x0(shapes, necks_mm=necks_g / MM, tensions=free.tensions,
                      pulls_mm=free.pulls_mm)

    def run_nlp(self, nlp, necks_g, free: FreeLoads, fix=None):
        """One IPOPT solve from forward-solved warm starts; ``fix``: necks per group held."""
        x0 = self.x0(nlp, necks_g, free)
        lbx, ubx = nlp.lbx.copy(), nlp.ubx.copy()
        if fix is not None:
            lbx[:nlp.ng] = ubx[:nlp.ng] = fix / MM
            x0[:nlp.ng] = fix / MM
        sol = nlp.solve(x0, lbx, ubx, max_iter=self.options.max_iter)
        self.iterations += sol.nit
        self.nlp_solves += 1
        dg = np.clip(nlp.necks_mm(sol.x) * MM, self.lo, self.hi)  # IPOPT relaxes bounds ~1e-8
        return dg, FreeLoads(nlp.tensions(sol.x), nlp.pulls_mm(sol.x)), sol

    def evaluate(self, G, necks_g, free: FreeLoads, q0=None) -> Evaluation:
        return self.check.at(G @ necks_g, free.tension_dict(self.prepared), q0,
                             free.pull_dict(self.prepared))

    def candidate(self, nlp, necks_g, free, solution=None) -> Candidate:
        return Candidate(nlp.G, necks_g, free, self.evaluate(nlp.G, necks_g, free), solution)


def _attempt(cand, sol, start) -> Attempt:
    ev = cand.evaluation
    return Attempt(start, sol.status, bool(sol.success), int(sol.nit), bool(ev.success),
                   float(ev.objective), max((c.max_error for c in ev.cases), default=0.0),
                   max((c.max_direction_error for c in ev.cases), default=0.0),
                   (cand.necks / MM).round(4).tolist())


def _better(a: Candidate, b: Candidate) -> bool:
    """``a`` beats ``b``: it meets the targets and ``b`` does not, or a lower objective."""
    ea, eb = a.evaluation, b.evaluation
    if ea.success != eb.success:
        return bool(ea.success)
    return ea.objective < eb.objective


def _tension_words(pcs, free) -> str:
    t = free.tension_dict(pcs)
    return ", ".join(f"{nm} {v:.3g} N" for d in t.values() for nm, v in d.items())


def solve_continuous(problem: DesignProblem, nlp, d0g, free0: FreeLoads,
                     source: str = "the initial necks") -> Candidate:
    """The continuous NLP from screened starts, keeping the best forward-checked design.

    1. At the initial necks ``d0g`` the free tensions are screened by forward solves
       (:func:`.starts.screen_tensions`): a start whose shape pierces a keep-out leaves
       IPOPT in ``Infeasible_Problem_Detected`` or in a poor local minimum.
    2. When IPOPT fails there or its design misses a target, up to two more starts: the
       best of :data:`.starts.NECK_STARTS` screened neck starts.
    Every solve is an :class:`.starts.Attempt` in ``problem.notes["attempts"]``.
    """
    say = problem.say
    pcs = problem.prepared
    if any(pc.free for pc in pcs):
        free_s, _ = screen_tensions(problem, nlp.G @ d0g, free0)
        start = f"{source} with {_tension_words(pcs, free_s)} (screened)"
    else:
        free_s, start = free0, source
    say(f"solving the continuous problem (IPOPT) from {start}")
    dg, free, sol = problem.run_nlp(nlp, d0g, free_s)
    best = problem.candidate(nlp, dg, free, sol)
    attempts = [_attempt(best, sol, start)]
    best_sol = sol
    if not (sol.success and best.evaluation.success):
        say(f"{attempts[0].describe()}; screening other starts")
        for st in neck_starts(problem, nlp.G, free0)[:2]:
            dg2, fr2, sol2 = problem.run_nlp(nlp, st.necks_g, st.free)
            c2 = problem.candidate(nlp, dg2, fr2, sol2)
            attempts.append(_attempt(c2, sol2, f"{st.source}, {_tension_words(pcs, st.free)}"))
            say(attempts[-1].describe())
            if _better(c2, best):
                best, best_sol = c2, sol2
            if sol2.success and c2.evaluation.success:
                break
    problem.notes.setdefault("ipopt_status", best_sol.status)
    problem.notes.setdefault("nlp_objective", best_sol.f)
    problem.notes.setdefault("attempts", attempts)
    return best
