"""The batched least-squares fit: trust-region Gauss–Newton on all poses at once, coarse to
fine, with a progress bar; K-fold cross-validation.

:func:`fit_batched` minimises Σ r² (data residuals of :class:`~.engine.BatchProblem`,
priors and gauge pins, :mod:`.gauges`) with scipy's bounded ``least_squares`` (``trf``,
exact Jacobian).  Large sets are fitted coarse to fine: first on every s-th pose (at most
:data:`COARSE_POSES`, in the data's order so that neighbours stay neighbours), then on all
poses from there, each pose's equilibrium started from its nearest coarse pose's (the
poses of a trajectory lie close to one another), so the full set needs only a few
Gauss–Newton steps.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ConvergenceError
from .gauges import prior_rows

__all__ = ["fit_batched", "COARSE_POSES", "LOSSES", "kfold_cv"]

#: Poses of the coarse fit of a large set (a set up to 1.5 × this is fitted at once).
COARSE_POSES = 240
#: Loss functions of the fit (scipy's names): squares, or Huber's (residuals in units of
#: the stated sd, quadratic up to ``HUBER_SCALE`` sd: robust to mocap outliers).
LOSSES = ("linear", "huber")
HUBER_SCALE = 3.0


class _Objective:
    """r(x), J(x) on the scaled parameters x = θ / typical, cached per x; counts and
    reports evaluations to a progress bar."""

    def __init__(self, bp, params, gauges, typ, bar):
        self.bp, self.params, self.gauges, self.typ, self.bar = bp, params, gauges, typ, bar
        self.key = None
        self.nfev = 0

    def __call__(self, x):
        from ..interrupts import raise_if_interrupted
        raise_if_interrupted()          # Ctrl-C stops the fit here: nothing is written
        key = x.tobytes()
        if key != self.key:
            theta = x * self.typ
            try:
                r, J, _, _ = self.bp.evaluate(theta)
                pr, pJ = prior_rows(self.params, self.gauges, theta)
                r = np.concatenate([r, pr])
                J = np.vstack([J, pJ]) * self.typ
            except ConvergenceError:
                m = self.size
                r, J = np.full(m, np.nan), np.full((m, len(x)), np.nan)
            self.size = len(r)
            self.key, self.rJ = key, (r, J)
            self.nfev += 1
            if self.bar is not None:
                self.bar.update(1)
                if np.isfinite(r).all():
                    self.bar.set_postfix_str(f"rms {math.sqrt(np.mean(r ** 2)):.3g} sd")
        return self.rJ


def fit_batched(bp, theta0, params, gauges, *, max_nfev, loss="linear", bar=None):
    """(θ, scipy result) of the fit of ``bp`` (a :class:`BatchProblem`) from θ₀."""
    from scipy.optimize import least_squares

    typ = np.array([p.typical for p in params])
    lo = np.array([p.lower for p in params]) / typ
    hi = np.array([p.upper for p in params]) / typ
    obj = _Objective(bp, params, gauges, typ, bar)
    x0 = np.clip(np.asarray(theta0, float) / typ, lo, hi)
    r0 = obj(x0)[0]                           # raises if the start has no equilibrium
    if not np.isfinite(r0).all():
        raise ConvergenceError("calibration: no equilibrium for every pose at the start "
                               "values")
    res = least_squares(lambda x: obj(x)[0], x0, jac=lambda x: obj(x)[1], bounds=(lo, hi),
                        method="trf", x_scale=1.0, xtol=1e-10, ftol=1e-10, gtol=1e-10,
                        max_nfev=max_nfev, loss=loss,
                        f_scale=HUBER_SCALE if loss == "huber" else 1.0)
    res.nfev_total = obj.nfev
    return res.x * typ, res


def coarse_indices(n, target=COARSE_POSES):
    """Every s-th of ``n`` poses (None when the set is small enough to fit at once)."""
    if n <= 1.5 * target:
        return None
    step = int(math.ceil(n / target))
    return np.arange(0, n, step)


def seed_from(fine, coarse, idx):
    """Start each pose of ``fine`` from the state of its nearest pose (by index) of
    ``coarse``, which holds the poses ``idx`` of the same set."""
    states = coarse.states()
    near = np.clip(np.searchsorted(idx, np.arange(fine.ms.n_poses)), 0, len(idx) - 1)
    lower = np.clip(near - 1, 0, len(idx) - 1)
    pick = np.where(np.abs(idx[lower] - np.arange(fine.ms.n_poses)) <
                    np.abs(idx[near] - np.arange(fine.ms.n_poses)), lower, near)
    fine.seed([states[i] for i in pick], coarse)


def kfold_cv(make_problem, ms, theta, params, gauges, k, *, max_nfev, loss, seed=0):
    """K-fold cross-validation: each fold's poses predicted by a fit to the others (from
    the full fit's values).  Returns (per-pose marker errors list (None where unpredicted),
    angle errors, fold of each pose)."""
    n = ms.n_poses
    order = np.random.default_rng(seed).permutation(n)
    folds = np.array_split(order, k)
    errs, angs = [None] * n, [None] * n
    fold_of = np.zeros(n, int)
    for f, test in enumerate(folds):
        train = np.setdiff1d(np.arange(n), test)
        fold_of[test] = f
        try:
            bp = make_problem(ms.subset(train))
            th, _ = fit_batched(bp, theta, params, gauges, max_nfev=max_nfev, loss=loss)
            held = make_problem(ms.subset(test))
            _, _, e, a = held.evaluate(th, jac=False)
        except ConvergenceError:
            continue
        for j, i in enumerate(test):
            errs[i], angs[i] = e[j], a[j]
    return errs, angs, fold_of
