"""Calibration as the shared equilibrium-constrained NLP (``calibrate(..., method="nlp")``).

The same weighted least squares as the implicit-function method (:mod:`.calibrate`), posed on
:class:`~modten_design.inverse.EquilibriumNLP` like neck design and tension finding: the fitted
values are one :class:`~modten_design.inverse.ParameterBlock` (scaled by each parameter's
typical size), mapped onto the model's parameter blocks by :func:`~.params.parameter_map`;
every pose's equilibrium (prepared as a load case by
:func:`~modten_design.inverse.cases.prepare_case`) is a block of equality constraints; the
residuals are :meth:`CalibrationProblem.residual_expressions`, the definitions the implicit
method evaluates; the priors are the block's penalty.  IPOPT solves for the parameters and
every pose's equilibrium at once.

Pulled tendons are taken as taut (their length constraint is an equality, with a tension
≥ 0); the implicit method's forward solves also handle a tendon that goes slack.
"""
from __future__ import annotations

import math

import numpy as np

from ..inverse.nlp import EquilibriumNLP, NLPLimits, NLPObjective, ParameterBlock
from .params import parameter_map

__all__ = ["calibration_nlp", "fit_nlp"]

#: Name of the parameter block of the fitted values.
BLOCK = "theta"


def calibration_nlp(problem, poses, theta0) -> EquilibriumNLP:
    """The EquilibriumNLP of ``problem`` (a :class:`CalibrationProblem`) over ``poses``
    (indices), the block started at ``theta0`` (SI)."""
    import casadi as ca

    params = problem.params
    typ = np.array([p.typical for p in params])
    lo = np.array([p.lower for p in params]) / typ
    hi = np.array([p.upper for p in params]) / typ
    pmap = parameter_map(problem.model, problem.robot0, params)
    layout = problem.model.layout
    poses = list(poses)

    def theta_of(x):
        return x * ca.DM(typ)

    def apply(blocks, pc, ci, x):
        flags = ca.DM(problem.prep[poses[ci]]["flags"])
        p = pmap(theta_of(x), ca.DM(pc.p), flags)[0]
        out = dict(blocks)
        for name, sl in layout.items():
            if name != "tension" and sl.stop > sl.start and ca.depends_on(p[sl], x):
                out[name] = p[sl]
        return out

    priors = [(j, p.prior) for j, p in enumerate(params) if p.prior is not None]

    def penalty(x):
        th = theta_of(x)
        return sum(((th[j] - mean) / sd) ** 2 for j, (mean, sd) in priors)

    def residuals(ci, q, p, blocks):
        r = problem.residual_expressions(poses[ci], q, p, theta_of(blocks[BLOCK]))[0]
        return r

    block = ParameterBlock(BLOCK, lo, hi, np.clip(np.asarray(theta0, float) / typ, lo, hi),
                           apply, penalty if priors else None)
    return EquilibriumNLP([problem.cases[i] for i in poses], limits=NLPLimits(math.pi),
                          objective=NLPObjective(1.0, 1.0), parameters=[block],
                          residuals=residuals)


def fit_nlp(problem, theta0, poses, max_iter) -> tuple:
    """IPOPT on :func:`calibration_nlp` from ``theta0`` and the poses' forward shapes there;
    returns (θ SI, NLPSolution)."""
    from ..errors import ConvergenceError

    poses = list(poses)
    theta0 = np.asarray(theta0, float)
    shapes = []
    for i in poses:
        shape = problem.solve(theta0, i)
        if shape is None:
            raise ConvergenceError(f"calibration: no equilibrium for pose "
                                   f"{problem.ms.poses[i].name!r} at the start values")
        shapes.append(shape)
    nlp = calibration_nlp(problem, poses, theta0)
    typ = np.array([p.typical for p in problem.params])
    sol = nlp.solve(nlp.x0(shapes, params={BLOCK: theta0 / typ}), max_iter=max_iter)
    x = np.clip(sol.x, nlp.lbx, nlp.ubx)
    return nlp.params(x)[BLOCK] * typ, sol
