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


def solve_continuous(problem: DesignProblem, nlp, d0g, free0: FreeLoads) -> Candidate:
    """The continuous NLP from ``d0g``; if IPOPT fails, two more starts (a quarter and
    three quarters into the neck range), keeping the best forward-checked design."""
    say = problem.say
    say("solving the continuous problem (IPOPT)")
    dg, free, sol = problem.run_nlp(nlp, d0g, free0)
    problem.notes.setdefault("ipopt_status", sol.status)
    problem.notes.setdefault("nlp_objective", sol.f)
    best = problem.candidate(nlp, dg, free, sol)
    if not sol.success:
        lo, hi, ng = problem.lo, problem.hi, len(problem.groups)
        for start in (np.full(ng, lo + 0.25 * (hi - lo)), np.full(ng, lo + 0.75 * (hi - lo))):
            say("IPOPT did not converge; restarting from another initial guess")
            dg2, fr2, sol2 = problem.run_nlp(nlp, start, free0)
            c2 = problem.candidate(nlp, dg2, fr2, sol2)
            if c2.evaluation.objective < best.evaluation.objective:
                best = c2
            if sol2.success:
                break
    return best
