"""Calibrate the model from measured shapes: :func:`calibrate`.

A weighted least-squares fit of model parameters (:mod:`.params`: stiffness
scales, necks as built, tendon routing, capstan friction, tendon zero offsets and axial
compliance, segment mass, base rotation) to measured poses (:mod:`.measurements`: joint
angles and/or marker positions with their standard deviations).

Calibration is the third user of the shared equilibrium-constrained inverse problem, after
neck design and tension finding: every pose is a load case (:meth:`Pose.load_case`,
prepared by :func:`~modten_design.inverse.cases.prepare_case` as theirs are), the decisions
are model parameters mapped onto the model's parameter blocks (:func:`~.params.
parameter_map`), and the objective compares the shapes with the measurements
(:meth:`CalibrationProblem.residual_expressions`, one definition).  Two ways to solve it:

* ``method="implicit"`` (default): the equilibria eliminated by warm-started forward solves,
  a bounded trust-region Gauss–Newton/Levenberg–Marquardt (scipy's ``least_squares``,
  ``trf``) on the few parameters with the exact Jacobian ``J = ∂r/∂Y · dY/dθ + ∂r/∂θ``,
  ``dq/dθ = −(∂E/∂z)⁻¹ ∂E/∂p ∂p/∂θ`` (:mod:`.problem`).  A calibration has 3–5
  parameters against hundreds of equilibrium unknowns, so this leaves a tiny, well-scaled
  problem; the forward solver's active set also handles tendons that go slack.
* ``method="nlp"``: the equilibria as constraints of
  :class:`~modten_design.inverse.EquilibriumNLP` with the parameters as a
  :class:`~modten_design.inverse.ParameterBlock` (:mod:`.nlp`), by IPOPT.

Either way the statistics below come from the implicit Jacobian at the optimum.

Uncertainty: the covariance is (JᵀJ)⁻¹ of the residuals weighted by the stated standard
deviations, inflated by the reduced χ² when that exceeds 1 (the data scatter more than
stated).  Identifiability: the singular values of J with its columns normalised; a
parameter with no effect, fewer measured values than parameters, or a condition number
above :data:`CONDITION_LIMIT` makes ``identifiable=False`` and a warning naming the
parameters in the weak directions; their standard errors are then infinite rather than a
confident number.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConvergenceError, ParameterError
from ..units import DEG, MM
from .measurements import MeasurementSet, check_measurements, load_measurements
from .params import expand_fit
from .problem import CalibrationProblem, PoseStats

__all__ = ["Calibration", "FitRMSE", "calibrate", "CONDITION_LIMIT", "STRONG_CORRELATION",
           "METHODS"]

#: Correlation beyond which two fitted parameters get a warning (identifiable, but mostly
#: their combination is determined).
STRONG_CORRELATION = 0.99
#: Largest condition number of the column-normalised Jacobian of an identifiable fit
#: (1e4: a 1 % change of the data can move a weak combination of parameters by 100 %).
CONDITION_LIMIT = 1e4


@dataclass(frozen=True)
class FitRMSE:
    """Root-mean-square errors of predicted against measured shapes.

    ``position`` m over the markers and, for poses with all joint angles, the pivots and tip
    of the measured-angle chain (as ``modten compare``); ``angle`` rad, the angle between
    predicted and measured joint directions; ``per_pose`` name -> (position, angle); NaN
    where a pose has no such data.
    """

    position: float
    angle: float
    per_pose: dict

    def __repr__(self) -> str:
        return f"FitRMSE({_fmt_rmse(self.position, self.angle)})"


def _fmt_rmse(pos, ang) -> str:
    parts = []
    if math.isfinite(pos):
        parts.append(f"{pos / MM:.2f} mm")
    if math.isfinite(ang):
        parts.append(f"{ang / DEG:.2f}°")
    return " / ".join(parts) or "n/a"


@dataclass(frozen=True, eq=False)
class Calibration:
    """The result of :func:`calibrate` (scipy-style).

    Attributes
    ----------
    success : bool
        The optimiser converged and every pose has an equilibrium.
    message : str
    nit, nfev : int
        Jacobian and residual evaluations of the optimiser (``method="nlp"``: both the
        IPOPT iterations).
    parameters : tuple of FitParameter
    values, std_errors, start : dict name -> float, SI (``FitParameter.unit`` shows them)
    correlation : ndarray (k, k)
    covariance : ndarray (k, k), SI
    identifiable : bool
    condition : float
        Condition number of the column-normalised Jacobian at the optimum.
    singular_values : ndarray
        Of the column-normalised Jacobian, largest first.
    rmse_before, rmse_after : FitRMSE
    cv : FitRMSE or None
        Leave-one-pose-out cross-validation: each pose predicted by a fit to the others.
    chi2_reduced : float
        Σ r² / (values − parameters) of the data residuals at the optimum (≈ 1 when the
        stated standard deviations are right and the model fits).
    robot : Robot
        The robot with the fitted values (stiffness per joint explicit).
    measurements : MeasurementSet
    warnings : tuple of str
    """

    success: bool
    message: str
    nit: int
    nfev: int
    parameters: tuple
    values: dict
    std_errors: dict
    start: dict
    correlation: np.ndarray = field(repr=False)
    covariance: np.ndarray = field(repr=False)
    identifiable: bool = True
    condition: float = 1.0
    singular_values: np.ndarray = field(default=None, repr=False)
    rmse_before: FitRMSE = None
    rmse_after: FitRMSE = None
    cv: FitRMSE | None = None
    chi2_reduced: float = float("nan")
    robot: object = field(default=None, repr=False)
    measurements: MeasurementSet = field(default=None, repr=False)
    warnings: tuple = ()
    shapes_before: tuple = field(default=(), repr=False)
    shapes_after: tuple = field(default=(), repr=False)

    @property
    def base_rotation(self):
        """The fitted base rotation R (3, 3) (identity if not fitted): a point x of the base
        frame is at R x in the measurement frame."""
        from .params import base_rotation
        ang = [0.0, 0.0, 0.0]
        for p in self.parameters:
            if p.group == "base_rotation":
                ang[p.index] = self.values[p.name]
        return base_rotation(ang)

    @property
    def names(self) -> tuple:
        return tuple(p.name for p in self.parameters)

    def shown(self, name) -> tuple:
        """(value, standard error, unit) of a parameter in its shown unit (mm, deg, ...)."""
        par = next(p for p in self.parameters if p.name == name)
        return self.values[name] / par.factor, self.std_errors[name] / par.factor, par.unit

    def __repr__(self) -> str:
        vals = []
        for p in self.parameters[:6]:
            v, s, u = self.shown(p.name)
            sd = f" ± {s:.3g}" if math.isfinite(s) else " (not identifiable)"
            vals.append(f"{p.name} = {v:.4g}{sd}{' ' + u if u else ''}")
        if len(self.parameters) > 6:
            vals.append(f"... {len(self.parameters) - 6} more")
        cv = "" if self.cv is None else f", CV {_fmt_rmse(self.cv.position, self.cv.angle)}"
        return (f"Calibration(success={self.success}, identifiable={self.identifiable}, "
                f"nit={self.nit}; {', '.join(vals)}; RMSE "
                f"{_fmt_rmse(self.rmse_before.position, self.rmse_before.angle)} -> "
                f"{_fmt_rmse(self.rmse_after.position, self.rmse_after.angle)}{cv})")

    def to_dict(self) -> dict:
        """The JSON form of ``modten calibrate --json`` (shown units in the keys)."""
        def rm(r):
            if r is None:
                return None
            return {"position_mm": r.position / MM, "angle_deg": r.angle / DEG,
                    "per_pose": {k: {"position_mm": v[0] / MM, "angle_deg": v[1] / DEG}
                                 for k, v in r.per_pose.items()}}
        params = []
        for p in self.parameters:
            v, s, u = self.shown(p.name)
            params.append({"name": p.name, "unit": u, "value": v, "std_error": s,
                           "start": self.start[p.name] / p.factor,
                           "lower": p.lower / p.factor, "upper": p.upper / p.factor})
        return {"success": self.success, "message": self.message, "nit": self.nit,
                "nfev": self.nfev, "identifiable": self.identifiable,
                "condition": self.condition, "parameters": params,
                "correlation": self.correlation.tolist(), "names": list(self.names),
                "rmse_before": rm(self.rmse_before), "rmse_after": rm(self.rmse_after),
                "cv": rm(self.cv), "chi2_reduced": self.chi2_reduced,
                "measurements": self.measurements.source if self.measurements else None,
                "warnings": list(self.warnings)}


# ----------------------------------------------------------------------------- the fit
def _least_squares(problem, theta0, poses, max_nfev):
    """Bounded trust-region fit over ``poses``; returns (θ, scipy result)."""
    from scipy.optimize import least_squares

    typ = np.array([p.typical for p in problem.params])
    lo = np.array([p.lower for p in problem.params]) / typ
    hi = np.array([p.upper for p in problem.params]) / typ
    cache = {}

    def evaluate(x):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            try:
                r, J, _ = problem.residuals(x * typ, poses)
                cache[key] = (r, J * typ)
            except ConvergenceError:
                m = cache_size[0]
                cache[key] = (np.full(m, np.nan), np.full((m, len(x)), np.nan))
        return cache[key]

    x0 = np.clip(np.asarray(theta0, float) / typ, lo, hi)
    r0, _ = problem.residuals(x0 * typ, poses)[:2]      # raises if the start has no solve
    cache_size = [len(r0)]
    res = least_squares(lambda x: evaluate(x)[0], x0, jac=lambda x: evaluate(x)[1],
                        bounds=(lo, hi), method="trf", x_scale=1.0, xtol=1e-10, ftol=1e-10,
                        gtol=1e-10, max_nfev=max_nfev)
    return res.x * typ, res


#: How :func:`calibrate` solves the least squares (see its docstring).
METHODS = ("implicit", "nlp")


def _fit(problem, theta0, poses, method, max_nfev):
    """(θ, success, message, nit, nfev) of the weighted least squares over ``poses`` by
    ``method``; both minimise the same residuals (:meth:`CalibrationProblem.
    residual_expressions`) and priors."""
    if method == "nlp":
        from .nlp import fit_nlp
        theta, sol = fit_nlp(problem, theta0, poses, max_iter=max(50, 10 * max_nfev))
        return theta, sol.success, f"IPOPT: {sol.status}", sol.nit, sol.nit
    theta, res = _least_squares(problem, theta0, poses, max_nfev)
    return theta, bool(res.success), str(res.message), int(res.njev or 0), int(res.nfev)


def _pose_stats(problem, theta, poses, stats) -> list:
    """Per pose, the marker/direction sums plus, for poses with all joint angles, the points
    of the measured-angle chain (the position RMSE ``modten compare`` reports)."""
    from ..conventions import compare_shape

    robot = problem.robot_at(theta)
    out = []
    for i, st in zip(poses, stats):
        a = problem.ms.poses[i].angles
        st = PoseStats(st.pos2, st.n_pos, st.ang2, st.n_ang)
        if a is not None and len(a.joints) == problem.n and problem.shapes[i] is not None:
            order = np.argsort(a.joints)
            c = compare_shape(robot, problem.shapes[i], a.theta[order], a.lam[order])
            st.pos2 += float(np.sum(c.point_errors ** 2))
            st.n_pos += len(c.point_errors)
        out.append(st)
    return out


def _rmse(problem, poses, stats) -> FitRMSE:
    total = PoseStats()
    for st in stats:
        total = total + st
    return FitRMSE(total.position, total.angle,
                   {problem.ms.poses[i].name: (st.position, st.angle)
                    for i, st in zip(poses, stats)})


def _stats_rmse(problem, theta, poses, stats) -> FitRMSE:
    return _rmse(problem, poses, _pose_stats(problem, theta, poses, stats))


def _identifiability(J, params):
    """(identifiable, condition, singular values, warnings, null directions (k, r))."""
    k = J.shape[1]
    names = [p.name for p in params]
    norms = np.linalg.norm(J, axis=0)
    big = float(norms.max()) if norms.size else 0.0
    warns = []
    dead = [names[j] for j in range(k) if not norms[j] > 1e-12 * max(big, 1e-300)]
    Jn = J / np.where(norms > 0, norms, 1.0)
    s, Vt = np.linalg.svd(Jn, full_matrices=True)[1:]
    s_full = np.zeros(k)
    s_full[:len(s)] = s
    cond = float(s_full[0] / s_full[-1]) if s_full[-1] > 0 else math.inf
    weak = np.nonzero(s_full < s_full[0] / CONDITION_LIMIT)[0]
    null = Vt[weak].T if weak.size else np.zeros((k, 0))
    ok = not dead and not weak.size and J.shape[0] >= k
    if dead:
        warns.append(f"not identifiable: the data do not depend on {', '.join(dead)}")
    if J.shape[0] < k:
        warns.append(f"not identifiable: {J.shape[0]} measured values for {k} parameters")
    if weak.size:
        hit = set()
        for v in null.T:
            hit |= {j for j in range(k) if abs(v[j]) >= 0.25 and names[j] not in dead}
        involved = [names[j] for j in sorted(hit)]
        if involved:
            warns.append(
                f"not identifiable from these data: {', '.join(involved)} (the Jacobian's "
                f"condition number is {cond:.3g} > {CONDITION_LIMIT:.0g}; only combinations "
                "of them are determined: add poses, other load levels or measured joints, or "
                "fit fewer parameters)")
    return ok, cond, s_full, warns, null


def _covariance(J, null, dof_scale):
    """(covariance, std errors, correlation) with weak directions infinite."""
    k = J.shape[1]
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    keep = s > s[0] * 1e-12 if s.size else np.zeros(0, bool)
    inv = (Vt[keep].T / s[keep] ** 2) @ Vt[keep]
    # project the normalised weak directions out: their variance is unbounded
    bad = np.zeros(k, bool)
    for v in null.T:
        bad |= np.abs(v) >= 0.25
    if keep.sum() < k:
        for v in Vt[~keep]:
            bad |= np.abs(v) >= 0.25
    cov = inv * dof_scale
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    std[bad] = math.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std, std)
    corr[bad, :] = np.nan
    corr[:, bad] = np.nan
    np.fill_diagonal(corr, 1.0)
    return cov, std, corr


def calibrate(robot, measurements, fit, *, sections=None, start=None, bounds=None,
              priors=None, cv: bool = True, max_nfev: int = 60,
              compiled="auto", method: str = "implicit") -> Calibration:
    """Fit model parameters of ``robot`` to measured poses by weighted least squares.

    Parameters
    ----------
    robot : Robot
    measurements : MeasurementSet or path
        A measurement set (:func:`~modten_design.calibration.load_measurements`) or its file.
        The poses are taken to be free of contact (the robot's obstacles are left out of
        their solves and kept in the calibrated robot).
    fit : str or sequence of str
        What to fit: ``stiffness_scale``, ``section_scale``, ``joint_scale``, ``neck``,
        ``tendon_radius``, ``tendon_angle``, ``friction``, ``tendon_zero``,
        ``tendon_compliance``, ``mass_scale``, ``base_rotation``, or members such as
        ``section_scale_2`` or ``tendon_zero_T1`` (:func:`expand_fit`).
    sections : sequence of sequences of 1-based modules, optional
        The sections of ``section_scale`` (default: runs of equal joints).
    start, bounds, priors : dict name -> value / (lower, upper) / (mean, sd), SI, optional
        Keys are group or member names; a prior adds ((θ − mean)/sd)² to the objective.
    cv : bool
        Leave-one-pose-out cross-validation (one refit per pose, warm-started).
    max_nfev : int
        Residual evaluations of the optimiser.
    compiled : passed to :func:`~modten_design.statics.solve_shape`.
    method : "implicit" or "nlp"
        How the same weighted least squares is solved.  "implicit" (the default): the
        equilibria eliminated by warm-started forward solves, a bounded trust-region
        Gauss–Newton on the few parameters with the exact Jacobian from the implicit
        function theorem.  "nlp": the shared equilibrium-constrained NLP of design and
        tension finding (:mod:`.nlp`): the parameters and every pose's
        equilibrium solved at once by IPOPT.  Both reach the same optimum (a test holds
        them to 1e-3 of a standard error on a synthetic fit); the implicit method is the
        default because it is faster (``python benchmarks/bench_calibrate.py``, 10 modules,
        20 poses, 4 parameters, one run on 2 loaded cores: 3.3 s against 12.6 s, the NLP's
        time mostly building and differentiating 20 equilibria as constraints) and it
        handles tendons that go slack under a pull.  The
        statistics (standard errors, correlations, identifiability, cross-validation)
        come from the same Jacobian at the optimum for either method; each
        cross-validation fold is refitted by the chosen method.

    Returns
    -------
    Calibration

    Raises
    ------
    ParameterError, DataError
        Bad fit names, bounds or measurement files (naming the file and key).
    ConvergenceError
        A pose has no equilibrium at the start values.

    Examples
    --------
    >>> cal = calibrate(robot, "measurements.toml", ["stiffness_scale", "friction"])  # doctest: +SKIP
    >>> cal.values["stiffness_scale"], cal.std_errors["stiffness_scale"]  # doctest: +SKIP
    """
    if not isinstance(measurements, MeasurementSet):
        measurements = load_measurements(measurements)
    ms = check_measurements(measurements, robot)
    secs = None if sections is None else [[int(i) - 1 for i in s] for s in sections]
    pulled = sorted({nm for p in ms.poses if p.pull_zero == "motor" for nm in p.pulls})
    params = expand_fit(robot, fit, sections=secs, pulled=pulled, start=start, bounds=bounds,
                        priors=priors)
    if not isinstance(max_nfev, int) or max_nfev < 1:
        raise ParameterError(f"max_nfev must be an integer >= 1, got {max_nfev!r}")
    if method not in METHODS:
        raise ParameterError(f"method must be one of {', '.join(map(repr, METHODS))}, got "
                             f"{method!r}")
    problem = CalibrationProblem(robot, ms, params, compiled=compiled)
    k = len(params)
    allp = list(range(ms.n_poses))
    theta0 = np.array([p.start for p in params])
    _, _, stats0 = problem.residuals(theta0, allp, jac=False)
    before = _stats_rmse(problem, theta0, allp, stats0)
    shapes_before = tuple(problem.shapes)
    theta, success, message, nit, nfev = _fit(problem, theta0, allp, method, max_nfev)
    r, J, stats = problem.residuals(theta, allp)
    after = _stats_rmse(problem, theta, allp, stats)
    shapes_after = tuple(problem.shapes)
    n_data = sum(p.n_values for p in ms.poses)
    data_r = r[:n_data]
    dof = n_data - k
    chi2_red = float(data_r @ data_r / dof) if dof > 0 else float("nan")
    ok_id, cond, sv, warns, null = _identifiability(J, params)
    cov, std, corr = _covariance(J, null, max(1.0, chi2_red) if math.isfinite(chi2_red)
                                 else 1.0)
    for a in range(k):
        for b in range(a + 1, k):
            c = corr[a, b]
            if math.isfinite(c) and abs(c) > STRONG_CORRELATION:
                warns.append(f"{params[a].name} and {params[b].name} are strongly correlated "
                             f"({c:+.3f}): the data determine mainly a combination of them "
                             "(their standard errors say how little each alone)")
    for j, p in enumerate(params):
        span = p.upper - p.lower
        if min(theta[j] - p.lower, p.upper - theta[j]) < 1e-6 * span:
            warns.append(f"{p.name} ended at its bound ({theta[j] / p.factor:.4g}"
                         f"{' ' + p.unit if p.unit else ''}): its standard error assumes "
                         "an interior optimum")
    cv_rmse = None
    if cv and ms.n_poses >= 2:
        cv_rmse = _cross_validate(problem, theta, max_nfev, method)
    if not ok_id:
        message = "fitted, but " + "; ".join(w for w in warns if "identifiable" in w)
    return Calibration(
        success=bool(success), message=message, nit=int(nit), nfev=int(nfev),
        parameters=params, values={p.name: float(v) for p, v in zip(params, theta)},
        std_errors={p.name: float(s) for p, s in zip(params, std)},
        start={p.name: float(v) for p, v in zip(params, theta0)}, correlation=corr,
        covariance=cov, identifiable=ok_id, condition=cond, singular_values=sv,
        rmse_before=before, rmse_after=after, cv=cv_rmse, chi2_reduced=chi2_red,
        robot=problem.robot_at(theta).with_(obstacles=robot.obstacles), measurements=ms,
        warnings=tuple(warns),
        shapes_before=shapes_before, shapes_after=shapes_after)


def _cross_validate(problem, theta, max_nfev, method="implicit") -> FitRMSE:
    """Each pose predicted by a fit to the others (warm-started from the full fit)."""
    n = problem.ms.n_poses
    poses, stats = [], []
    for i in range(n):
        others = [j for j in range(n) if j != i]
        try:
            th_i = _fit(problem, theta, others, method, max_nfev)[0]
            out = problem.residuals(th_i, [i], jac=False, priors=False)
        except ConvergenceError:
            continue            # no prediction for this pose: left out of the pooled figure
        poses.append(i)
        stats += _pose_stats(problem, th_i, [i], out[2])
    problem.residuals(theta, None, jac=False)      # leave the warm starts at the full fit
    cv = _rmse(problem, poses, stats)
    for i in set(range(n)) - set(poses):
        cv.per_pose[problem.ms.poses[i].name] = (math.nan, math.nan)
    return cv
