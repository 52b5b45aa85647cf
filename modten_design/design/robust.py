"""Robust designs under the print tolerance: balanced corners of the ±δ box, the worst
corner of a linear model, the cutting-plane refinement of ``robust="worst"`` and the robust
objective the catalog search compares candidates by.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..inverse.evaluate import vector_jacobian
from ..units import MM

__all__ = ["orthogonal_corners", "worst_corner", "scenarios_for", "RobustInfo",
           "refine_worst_case", "SearchObjective"]


def scenarios_for(n, robust, samples, rng, delta_mm):
    """The NLP's scenarios (neck offsets in mm: the nominal first) and their weights.

    "expected": 2/3 on the nominal and 1/3 spread evenly on the corners: for a response
    linear in the necks this weighted mean of the squared errors equals their expectation
    under independent uniform ±δ (E δ_i² = δ²/3; Σ s = 0, Σ s sᵀ = m I).
    """
    scen, weights = [np.zeros(n)], None
    if robust in ("expected", "worst"):
        corners = orthogonal_corners(n, int(samples), rng)
        scen += list(corners * delta_mm)
        if robust == "expected":
            weights = [2.0 / 3.0] + [1.0 / (3.0 * len(corners))] * len(corners)
    return scen, weights


def orthogonal_corners(n, samples, rng):
    """Corners of the tolerance box as rows ``s`` in {±1}^n, ``(m, n)``.

    Columns of a Sylvester–Hadamard matrix of order ``2^⌈log2(n + 1)⌉`` without its all-ones
    column (chosen and sign-flipped by ``rng``), repeated with fresh columns until there are at
    least ``samples`` rows: Σ s = 0 and Σ s sᵀ = m I, so the corners are balanced (no neck is
    biased to one side, no two necks are correlated) whatever their number.
    """
    order = 1
    while order < n + 1:
        order *= 2
    H = np.array([[1.0]])
    while H.shape[0] < order:
        H = np.block([[H, H], [H, -H]])
    out = []
    while not out or len(out) * order < samples:
        cols = rng.choice(np.arange(1, order), n, replace=False)
        out.append(H[:, cols] * rng.choice([-1.0, 1.0], n))
    return np.concatenate(out)


def worst_corner(b, A, rng, exhaustive_n=14, starts=16):
    """The corner ``s`` in {±1}^n maximising ‖b + A s‖² and that value.

    Exhaustive up to ``exhaustive_n`` necks (the maximum of a convex quadratic over a box is
    at a corner); beyond, single-flip ascent from the sign patterns of Aᵀb, of the leading
    singular vectors and of random starts.
    """
    n = A.shape[1]
    if n <= exhaustive_n:
        S = np.array(list(itertools.product([-1.0, 1.0], repeat=n)))
        R = b[None, :] + S @ A.T
        v = np.einsum("ij,ij->i", R, R)
        i = int(np.argmax(v))
        return S[i], float(v[i])
    cand = [np.sign(A.T @ b + 1e-300)]
    _, _, vt = np.linalg.svd(A, full_matrices=False)
    cand += [np.sign(vt[0] + 1e-300), -np.sign(vt[0] + 1e-300)]
    cand += [rng.choice([-1.0, 1.0], n) for _ in range(starts)]
    best_s, best_v = None, -1.0
    for s in cand:
        s = np.where(s == 0, 1.0, s)
        r = b + A @ s
        v = float(r @ r)
        improved = True
        while improved:
            improved = False
            for i in range(n):
                r2 = r - 2 * s[i] * A[:, i]
                v2 = float(r2 @ r2)
                if v2 > v + 1e-15 * max(1.0, v):
                    s[i], r, v, improved = -s[i], r2, v2, True
        if v > best_v:
            best_s, best_v = s.copy(), v
    return best_s, best_v


@dataclass(frozen=True)
class RobustInfo:
    """The cutting-plane rounds of ``robust="worst"``."""

    rounds: int
    scenarios: int
    worst_objective: float


def refine_worst_case(problem, cand, nlp, scenarios, d0g, rng, max_rounds=10):
    """Cutting-plane refinement of the worst case over the whole ±δ box.

    The minimax NLP only sees its scenario corners; after each solve the worst corner of the
    box for the current design is found on the linear model (Jacobian of the target vectors by
    central differences of forward solves) and, if it is not a scenario yet, added
    (``scenarios`` grows in place) and the NLP solved again.  The design kept is the one with
    the smallest forward-solved objective at its own worst corner (so a round never makes the
    result worse).  Returns ``(candidate, last NLP, RobustInfo)``.
    """
    o = problem.options
    tol, dtol = o.tolerance, o.direction_tolerance
    delta = o.print_tolerance
    delta_mm = delta / MM
    best = None
    weight = [t.weight for pc in problem.prepared for t in pc.case.targets]
    for rnd in range(max_rounds + 1):
        necks = cand.necks
        ft = cand.free.tension_dict(problem.prepared)
        fp = cand.free.pull_dict(problem.prepared)
        q0 = [r.shape for r in cand.evaluation.cases]

        def at(d, ft=ft, fp=fp, q0=q0):
            return problem.check.at(d, ft, q0, fp)

        v0, spans, J = vector_jacobian(lambda d: at(d).cases, necks, cand.evaluation.cases)
        # the objective's weights and scales (keep-outs are constraints in every scenario)
        scale = np.zeros(v0.size)
        for (a, b_, e), w in zip(spans, weight):
            if e.kind != "keepout":
                scale[a:b_] = math.sqrt(w) / (tol if e.unit == "m" else dtol)
        s, _ = worst_corner(v0 * scale, J * scale[:, None] * delta, rng)
        worst_obj = at(necks + s * delta).objective
        if best is None or worst_obj < best[0]:
            best = (worst_obj, cand)
        problem.say(f"worst case round {rnd}: forward objective at the worst corner "
                    f"{worst_obj:.4g}, {len(scenarios)} scenarios")
        if rnd == max_rounds or any(np.allclose(s * delta_mm, c) for c in scenarios):
            break
        scenarios.append(s * delta_mm)
        nlp = problem.build_nlp(scenarios, "worst", d0g)
        dg2, fr2, sol2 = problem.run_nlp(nlp, cand.necks_g, cand.free)
        if not sol2.success:
            break
        cand = problem.candidate(nlp, dg2, fr2, sol2)
        if not cand.converged:
            break
    return best[1], nlp, RobustInfo(rnd, len(scenarios), best[0])


@dataclass(eq=False)
class SearchObjective:
    """The objective the catalog search compares designs by: the forward-solved nominal one,
    or with ``robust`` the same weighted mean ("expected") or maximum ("worst") over the
    NLP's scenario corners, each a forward solve, so rounding keeps the robustness."""

    problem: object
    G: np.ndarray
    scenarios: list
    robust: str | None
    weights: list | None

    def __call__(self, necks_g, free, q0=None):
        p = self.problem
        ev = p.evaluate(self.G, necks_g, free, q0)
        if not self.robust or not all(r.converged for r in ev.cases):
            return ev
        d = self.G @ necks_g
        ft, fp = free.tension_dict(p.prepared), free.pull_dict(p.prepared)
        vals = [ev.objective]
        for off in self.scenarios[1:]:
            vals.append(p.check.at(d + off * MM, ft, [r.shape for r in ev.cases],
                                   fp).objective)
        if self.robust == "worst":
            return ev._replace(objective=max(vals))
        w = self.weights if self.weights is not None else np.full(len(vals), 1.0 / len(vals))
        return ev._replace(objective=float(np.dot(w, vals)))
