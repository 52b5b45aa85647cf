"""Joint stiffness: M = kθ per neck, and a diameter law k(d) with its inverse.

The paper fits a line through the origin to each joint's FEA moment–angle curve (M = kθ,
0–30°) and a quadratic to k against the neck diameter.  This module does both, adds laws with
a physical shape (a notch hinge scales as k ∝ dⁿ, n ≈ 3.5–4, docs/references.md; a compliance in
series with it flattens the trend), compares them by leave-one-out error, and inverts a law to
give the neck for a wanted stiffness.  For the opt-in nonlinear joint spring it also fits
laws k1(d), k3(d) to the per-joint cubic fits M = k1 θ + k3 θ³ (:func:`fit_cubic_stiffness_law`).

Inside everything is SI: neck diameters in m, stiffness in N·m/rad.  The JSON files and the
CLI speak N·mm/deg and mm, named so.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError, ParameterError
from .tables import FeaCurve, FeaSweep, read_fea
from ..units import MM, NMM_PER_DEG

__all__ = ["JointFit", "StiffnessLaw", "LawComparison", "fit_joint_stiffness",
           "fit_stiffness_law", "compare_laws", "LAW_KINDS", "PUBLISHED_RANGE"]

#: The law kinds: coefficients act on d in mm and give k in N·mm/deg (the JSON convention).
#:   quadratic: k = c0 + c1 d + c2 d²              (the paper's fit; an interpolant only)
#:   power:     k = c dⁿ                            (notch hinge, docs/references.md)
#:   series:    1/k = 1/(c dⁿ) + 1/ks               (hinge in series with a fixed compliance)
LAW_KINDS = ("quadratic", "power", "series")

#: The only published stiffness figures (the ModTen project page, docs/references.md):
#: "across neck diameters of 3 to 7 mm the fitted stiffness rises from roughly 2 to 8 N·mm/deg".
PUBLISHED_RANGE = {"neck_mm": (3.0, 7.0), "k_nmm_per_deg": (2.0, 8.0),
                   "source": "ModTen project page, https://ansue1234.github.io/ModTenV1/"}


# =========================================================================== per-joint fit
@dataclass(frozen=True)
class JointFit:
    """Linear fit M = kθ of one joint's moment–angle curve (through the origin).

    Attributes
    ----------
    neck_diameter : float
        m.
    stiffness : float
        k, N·m/rad (least squares through the origin, the paper's method).
    stderr : float
        Standard error of k, N·m/rad.
    r2 : float
        Coefficient of determination of M = kθ (centred: 1 − SS_res / Σ(M − M̄)²).
    points : int
        Number of (θ, M) points used.
    k1, k3 : float
        Fit of M = k1 θ + k3 θ³ (N·m/rad, N·m/rad³); NaN with fewer than 3 points.
    nonlinearity : float
        k3 θ_max² / k1: the relative size of the cubic term at the largest angle.  A joint
        that stiffens by 10 % at 30° shows ≈ 0.1; NaN with fewer than 3 points.
    max_angle : float
        Largest |θ| in the data, rad.
    source : str
    """

    neck_diameter: float
    stiffness: float
    stderr: float
    r2: float
    points: int
    k1: float
    k3: float
    nonlinearity: float
    max_angle: float
    source: str = ""

    @property
    def neck_mm(self) -> float:
        return self.neck_diameter / MM

    @property
    def k_nmm_per_deg(self) -> float:
        return self.stiffness / NMM_PER_DEG

    def to_dict(self) -> dict:
        """The CLI's JSON record (edge units in the key names)."""
        return {"neck_mm": round(self.neck_mm, 9), "k_nmm_per_deg": self.k_nmm_per_deg,
                "k_nm_per_rad": self.stiffness, "r2": self.r2, "points": self.points,
                "stderr_nmm_per_deg": self.stderr / NMM_PER_DEG,
                "nonlinearity": self.nonlinearity, "source": self.source}


def _fit_curve(curve: FeaCurve) -> JointFit:
    theta, moment = np.asarray(curve.angle, float), np.asarray(curve.moment, float)
    n = theta.size
    sxx = float(theta @ theta)
    if sxx == 0.0:
        raise DataError("all angles are zero: no stiffness can be fitted",
                        path=curve.source or None)
    k = float(theta @ moment) / sxx
    res = moment - k * theta
    ss_res = float(res @ res)
    dm = moment - moment.mean()
    ss_tot = float(dm @ dm)
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else (1.0 if ss_res == 0 else 0.0)
    stderr = math.sqrt(ss_res / (n - 1) / sxx) if n > 1 else float("nan")
    k1 = k3 = nonlin = float("nan")
    if n >= 3 and np.unique(np.abs(theta[theta != 0])).size >= 2:
        A = np.column_stack([theta, theta ** 3])
        (k1, k3), *_ = np.linalg.lstsq(A, moment, rcond=None)
        k1, k3 = float(k1), float(k3)
        nonlin = k3 * float(np.max(np.abs(theta))) ** 2 / k1 if k1 != 0 else float("nan")
    return JointFit(neck_diameter=curve.neck_diameter, stiffness=k, stderr=stderr, r2=r2,
                    points=n, k1=k1, k3=k3, nonlinearity=nonlin,
                    max_angle=float(np.max(np.abs(theta))), source=curve.source)


def fit_joint_stiffness(data) -> list[JointFit]:
    """Fit M = kθ through the origin to each neck's curve.

    Parameters
    ----------
    data : FeaSweep, FeaCurve, path or list of paths
        Curves, or files/folders readable by :func:`modten_design.stiffness.read_fea`.

    Returns
    -------
    list of JointFit, sorted by neck diameter.

    Examples
    --------
    >>> import numpy as np
    >>> from modten_design.stiffness import FeaCurve
    >>> th = np.radians(np.arange(0, 31, 3.0))
    >>> fit = fit_joint_stiffness(FeaCurve(0.005, th, 0.2 * th))[0]
    >>> round(fit.stiffness, 6), fit.points
    (0.2, 11)
    """
    if isinstance(data, FeaCurve):
        curves = [data]
    elif isinstance(data, FeaSweep):
        curves = list(data.curves)
    elif isinstance(data, (list, tuple)) and data and all(isinstance(c, FeaCurve) for c in data):
        curves = list(data)
    else:
        curves = list(read_fea(*(data if isinstance(data, (list, tuple)) else [data])).curves)
    if not curves:
        raise DataError("no moment–angle curves to fit")
    return sorted((_fit_curve(c) for c in curves), key=lambda f: f.neck_diameter)


# =========================================================================== diameter laws
def _is_symbolic(x) -> bool:
    mod = type(x).__module__ or ""
    return mod.startswith("casadi")


def _eval_nmm_deg(kind: str, c, x):
    """k in N·mm/deg of law ``kind`` with coefficients ``c`` at neck ``x`` in mm.

    Written with arithmetic only so that it also works on casadi symbols.
    """
    if kind == "quadratic":
        return c[0] + c[1] * x + c[2] * x * x
    if kind == "power":
        return c[0] * x ** c[1]
    if kind == "series":
        hinge = c[0] * x ** c[1]
        return hinge * c[2] / (hinge + c[2])
    raise ParameterError(f"unknown law kind {kind!r}; expected one of {LAW_KINDS}")


def _jac_nmm_deg(kind: str, c, x):
    """∂k/∂c (N·mm/deg per coefficient) at x mm, shape (len(x), len(c))."""
    x = np.asarray(x, float)
    if kind == "quadratic":
        return np.column_stack([np.ones_like(x), x, x * x])
    if kind == "power":
        p = x ** c[1]
        return np.column_stack([p, c[0] * p * np.log(x)])
    hinge = c[0] * x ** c[1]
    dk_dh = (c[2] / (hinge + c[2])) ** 2
    dk_dks = (hinge / (hinge + c[2])) ** 2
    return np.column_stack([dk_dh * x ** c[1], dk_dh * hinge * np.log(x), dk_dks])


@dataclass(frozen=True)
class StiffnessLaw:
    """A law k(d) for the bending stiffness of a joint against its neck diameter.

    Coefficients act on d in mm and give k in N·mm/deg (see :data:`LAW_KINDS`); the public
    methods take and return SI.

    Attributes
    ----------
    kind : str
    coefficients : tuple of float
    range : (float, float)
        The neck diameters the law was fitted over, m; evaluation and inversion stay inside.
    covariance : ndarray or None
        Covariance of the coefficients from the fit.
    dof : int
        Degrees of freedom of the fit (points − coefficients).
    residual_std : float
        Standard deviation of the fit residuals, N·m/rad.
    loo_rmse : float
        Leave-one-out RMS prediction error over the fitted necks, N·m/rad (NaN if not computed).
    data : tuple of (neck m, k N·m/rad, stderr N·m/rad)
        The per-joint points the law was fitted to.
    source : str
        Where the data came from.
    """

    kind: str
    coefficients: tuple
    range: tuple
    covariance: np.ndarray | None = None
    dof: int = 0
    residual_std: float = float("nan")
    loo_rmse: float = float("nan")
    data: tuple = ()
    source: str = ""
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        if self.kind not in LAW_KINDS:
            raise ParameterError(f"kind must be one of {LAW_KINDS}, got {self.kind!r}")
        expected = 3 if self.kind in ("quadratic", "series") else 2
        if len(self.coefficients) != expected:
            raise ParameterError(f"a {self.kind} law has {expected} coefficients, got "
                                 f"{len(self.coefficients)}")
        lo, hi = self.range
        if not (0 < lo < hi):
            raise ParameterError(f"range must satisfy 0 < lo < hi (m), got {self.range}")

    # ------------------------------------------------------------------ evaluation
    @property
    def range_mm(self) -> tuple:
        return (self.range[0] / MM, self.range[1] / MM)

    def _check_range(self, d, name="neck_diameter"):
        lo, hi = self.range
        tol = 1e-9 * hi
        d = np.asarray(d, float)
        if not np.all(np.isfinite(d)):
            raise ParameterError(f"{name} must be finite, got {d}")
        if np.any(d <= 0):
            raise ParameterError(f"{name} must be > 0, got {np.min(d) / MM:g} mm")
        if np.any(d < lo - tol) or np.any(d > hi + tol):
            bad = d[(d < lo - tol) | (d > hi + tol)].ravel()[0]
            raise ParameterError(
                f"{name} must be within the law's range {lo / MM:g}–{hi / MM:g} mm, got "
                f"{bad / MM:g} mm")

    def stiffness(self, neck_diameter, *, extrapolate: bool = False):
        """k at neck diameter(s) ``neck_diameter`` (m), N·m/rad.

        Works on floats, arrays and casadi symbols (symbols are not range-checked: bound
        them by :attr:`range`).  Outside the fitted range raises ParameterError unless
        ``extrapolate``.
        """
        if _is_symbolic(neck_diameter):
            return _eval_nmm_deg(self.kind, self.coefficients, neck_diameter / MM) * NMM_PER_DEG
        d = np.asarray(neck_diameter, dtype=float)
        if not extrapolate:
            self._check_range(d)
        k = _eval_nmm_deg(self.kind, self.coefficients, d / MM) * NMM_PER_DEG
        return float(k) if k.ndim == 0 else k

    def slope(self, neck_diameter):
        """dk/dd at ``neck_diameter`` (m), N·m/rad per m (central difference of the law)."""
        d = np.asarray(neck_diameter, float)
        h = 1e-6 * MM
        f = lambda x: _eval_nmm_deg(self.kind, self.coefficients, x / MM) * NMM_PER_DEG  # noqa
        return (f(d + h) - f(d - h)) / (2 * h)

    def is_monotone(self) -> bool:
        """True if k(d) strictly increases over the whole fitted range."""
        if "monotone" not in self._cache:
            d = np.linspace(*self.range, 2001)
            self._cache["monotone"] = bool(np.all(self.slope(d) > 0))
        return self._cache["monotone"]

    @property
    def stiffness_range(self) -> tuple:
        """(k at the lowest neck, k at the highest neck), N·m/rad."""
        return (self.stiffness(self.range[0]), self.stiffness(self.range[1]))

    def neck_for(self, stiffness) -> float | np.ndarray:
        """The neck diameter (m) that gives stiffness ``stiffness`` (N·m/rad).

        Unique inside the fitted range because the law must be monotone there.

        Raises
        ------
        ParameterError
            The law is not monotone over its range, or ``stiffness`` lies outside the
            stiffness the range covers.
        """
        from scipy.optimize import brentq

        if not self.is_monotone():
            raise ParameterError(
                f"the {self.kind} law is not monotone over {self.range_mm[0]:g}–"
                f"{self.range_mm[1]:g} mm: a stiffness does not map to a unique neck; use "
                "another law kind")
        k = np.asarray(stiffness, dtype=float)
        if not np.all(np.isfinite(k)):
            raise ParameterError(f"stiffness must be finite, got {stiffness}")
        klo, khi = self.stiffness_range
        tol = 1e-12 * khi
        if np.any(k < klo - tol) or np.any(k > khi + tol):
            bad = k[(k < klo - tol) | (k > khi + tol)].ravel()[0]
            raise ParameterError(
                f"stiffness must be within the law's range {klo / NMM_PER_DEG:.4g}–"
                f"{khi / NMM_PER_DEG:.4g} N·mm/deg (necks {self.range_mm[0]:g}–"
                f"{self.range_mm[1]:g} mm), got {bad / NMM_PER_DEG:.4g} N·mm/deg")
        lo, hi = self.range
        f = lambda d, kk: _eval_nmm_deg(self.kind, self.coefficients, d / MM) * NMM_PER_DEG - kk  # noqa
        out = np.array([lo if abs(kk - klo) <= tol else hi if abs(kk - khi) <= tol else
                        brentq(f, lo, hi, args=(kk,), xtol=1e-15, rtol=1e-14)
                        for kk in np.clip(k.ravel(), klo, khi)])
        return float(out[0]) if k.ndim == 0 else out.reshape(k.shape)

    def band(self, neck_diameter, level: float = 0.95):
        """Confidence band of the law at ``neck_diameter`` (m): (lower, upper) N·m/rad.

        Delta method on the coefficients' covariance, Student-t with the fit's degrees of
        freedom.  Without a covariance (a law built by hand) the band is the law itself.
        """
        from scipy.stats import t as student_t

        d = np.asarray(neck_diameter, float)
        k = _eval_nmm_deg(self.kind, self.coefficients, d / MM)
        if self.covariance is None or self.dof <= 0:
            return k * NMM_PER_DEG, k * NMM_PER_DEG
        J = _jac_nmm_deg(self.kind, self.coefficients, np.atleast_1d(d / MM))
        var = np.einsum("ij,jk,ik->i", J, np.asarray(self.covariance), J)
        half = student_t.ppf(0.5 + level / 2, self.dof) * np.sqrt(np.maximum(var, 0))
        half = half.reshape(k.shape) if np.ndim(k) else float(half[0])
        return (k - half) * NMM_PER_DEG, (k + half) * NMM_PER_DEG

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict:
        """The JSON form: N·mm/deg and mm, named so (see :data:`LAW_KINDS`)."""
        meaning = {
            "quadratic": "k[N*mm/deg] = c0 + c1*d[mm] + c2*d[mm]^2",
            "power": "k[N*mm/deg] = c0 * d[mm]^c1",
            "series": "1/k[N*mm/deg] = 1/(c0 * d[mm]^c1) + 1/c2",
        }[self.kind]
        return {
            "kind": self.kind,
            "formula": meaning,
            "coefficients_nmm_per_deg": [float(c) for c in self.coefficients],
            "range_mm": [round(r, 9) for r in self.range_mm],
            "covariance": None if self.covariance is None else
            np.asarray(self.covariance).tolist(),
            "dof": self.dof,
            "residual_std_nmm_per_deg": self.residual_std / NMM_PER_DEG,
            "loo_rmse_nmm_per_deg": self.loo_rmse / NMM_PER_DEG,
            "monotone": self.is_monotone(),
            "points": [{"neck_mm": round(d / MM, 9), "k_nmm_per_deg": k / NMM_PER_DEG,
                        "stderr_nmm_per_deg": s / NMM_PER_DEG} for d, k, s in self.data],
            "source": self.source,
        }

    @classmethod
    def from_dict(cls, data: dict, *, path=None) -> "StiffnessLaw":
        """Inverse of :meth:`to_dict`; errors name the key (and the file if given)."""
        from ..tomlfile import integer, number, numbers, string, table, tables

        # strict types (a string is never a number or a list), the file and key named
        src, where = str(path) if path is not None else "stiffness law", "the stiffness law"

        def need(key):
            if key not in data:
                raise DataError(f"missing key {key!r} in a stiffness law", path=path)
            return data[key]

        def opt(key):
            v = data.get(key)
            return float("nan") if v is None else number(v, key, where, src, nonneg=True)
        try:
            table(data, "the law", "the file", src)
            kind = string(need("kind"), "kind", where, src, choices=LAW_KINDS)
            n = 2 if kind == "power" else 3
            coeffs = tuple(numbers(need("coefficients_nmm_per_deg"),
                                   "coefficients_nmm_per_deg", where, src, n,
                                   max_magnitude=1e12))
            lo, hi = (v * MM for v in numbers(need("range_mm"), "range_mm", where, src, 2,
                                              positive=True, hi=1000.0, why="mm"))
            cov = data.get("covariance")
            if cov is not None:
                if not isinstance(cov, list) or len(cov) != n:
                    raise ParameterError(f"{src}: covariance in {where} must be {n} rows of "
                                         f"{n} numbers or null, got {cov!r:.60}")
                cov = np.array([numbers(row, "covariance", where, src, n, max_magnitude=1e300)
                                for row in cov])
            points = tables(data.get("points", []), "points", where, src)
            pts = tuple((number(p.get("neck_mm"), "points.neck_mm", where, src,
                                positive=True) * MM,
                         number(p.get("k_nmm_per_deg"), "points.k_nmm_per_deg", where, src)
                         * NMM_PER_DEG,
                         number(p.get("stderr_nmm_per_deg", 0.0), "points.stderr_nmm_per_deg",
                                where, src, nonneg=True) * NMM_PER_DEG) for p in points)
            law = cls(kind=kind, coefficients=coeffs, range=(lo, hi), covariance=cov,
                      dof=integer(data.get("dof", 0), "dof", where, src, lo=0),
                      residual_std=opt("residual_std_nmm_per_deg") * NMM_PER_DEG,
                      loo_rmse=opt("loo_rmse_nmm_per_deg") * NMM_PER_DEG, data=pts,
                      source=string(data.get("source", ""), "source", where, src))
        except ParameterError as exc:
            text = str(exc)
            raise DataError(text if text.startswith(src) else f"{src}: {text}") from None
        # a spring everywhere in its range: k > 0 and finite (not only at the fitted points)
        d = np.linspace(lo, hi, 201)
        k = _eval_nmm_deg(kind, coeffs, d / MM)
        bad = ~(np.isfinite(k) & (k > 0))
        if np.any(bad):
            raise DataError(f"the {kind} law gives a stiffness <= 0 (or not finite) at a neck "
                            f"of {d[bad][0] / MM:.4g} mm inside its range_mm "
                            f"{lo / MM:g}–{hi / MM:g}", path=path)
        return law

    def save(self, path, *, force: bool = False) -> Path:
        """Write the law as JSON (atomically; an existing file is kept unless ``force``)."""
        from ..files import atomic_write
        return atomic_write(path, json.dumps(self.to_dict(), indent=2) + "\n", force=force)

    @classmethod
    def load(cls, path) -> "StiffnessLaw":
        """Read a law written by :meth:`save`."""
        from ..files import load_json
        path = Path(path)
        if not path.is_file():
            raise DataError("no such stiffness law file", path=path)
        data = load_json(path, "stiffness law file")   # UTF-8, no NaN/Infinity, one line
        if not isinstance(data, dict):
            raise DataError("a stiffness law file holds a JSON object", path=path)
        return cls.from_dict(data, path=path)


# =========================================================================== fitting laws
def _points(joints) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(joints, StiffnessLaw):
        raise ParameterError("expected per-joint fits, got a StiffnessLaw")
    joints = list(joints)
    if joints and not isinstance(joints[0], JointFit):
        joints = fit_joint_stiffness(joints)
    d = np.array([j.neck_diameter for j in joints]) / MM
    k = np.array([j.stiffness for j in joints]) / NMM_PER_DEG
    s = np.array([j.stderr for j in joints]) / NMM_PER_DEG
    return d, k, s


def _least_squares(kind, d, k):
    """Coefficients and covariance of law ``kind`` fitted to k(d) (mm, N·mm/deg)."""
    from scipy.optimize import least_squares

    if kind == "quadratic":
        A = np.column_stack([np.ones_like(d), d, d * d])
        c, *_ = np.linalg.lstsq(A, k, rcond=None)
        J = A
    else:
        # log–log line gives the power law's start; the series law starts from it with a
        # large series stiffness
        slope, icpt = np.polyfit(np.log(d), np.log(k), 1)
        c0 = [math.exp(icpt), slope] if kind == "power" else [math.exp(icpt), slope,
                                                               10 * k.max()]
        if kind == "series":
            c0[1] = max(c0[1], 1.0)
        lower = [1e-12, 0.0] + ([1e-9] if kind == "series" else [])
        upper = [np.inf, 8.0] + ([np.inf] if kind == "series" else [])
        c0 = np.clip(c0, np.array(lower) * 1.0001, np.where(np.isfinite(upper), upper, 1e300))
        res = least_squares(lambda c: _eval_nmm_deg(kind, c, d) - k, c0, bounds=(lower, upper),
                            x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=20000)
        c = res.x
        J = _jac_nmm_deg(kind, c, d)
    r = _eval_nmm_deg(kind, c, d) - k
    dof = d.size - len(c)
    cov = None
    if dof > 0:
        s2 = float(r @ r) / dof
        try:
            cov = np.linalg.inv(J.T @ J) * s2
        except np.linalg.LinAlgError:
            cov = np.linalg.pinv(J.T @ J) * s2
    return np.asarray(c, float), cov, r, dof


def fit_stiffness_law(joints, kind: str = "quadratic", *, loo: bool = True,
                      source: str = "") -> StiffnessLaw:
    """Fit a diameter law to per-joint stiffnesses.

    Parameters
    ----------
    joints : list of JointFit, or anything :func:`fit_joint_stiffness` takes
    kind : {"quadratic", "power", "series", "auto"}
        ``"auto"`` takes the law with the smallest leave-one-out error among the laws that
        are monotone over the data range.
    loo : bool
        Compute the leave-one-out error (one refit per point).

    Examples
    --------
    >>> from modten_design.units import NMM_PER_DEG
    >>> js = [JointFit(d * 1e-3, (0.5 + 0.1 * d + 0.1 * d * d) * NMM_PER_DEG, 0, 1, 11,
    ...                 0, 0, 0, 0.5) for d in (3, 4, 5, 6, 7)]
    >>> law = fit_stiffness_law(js)
    >>> [round(c, 4) for c in law.coefficients]
    [0.5, 0.1, 0.1]
    """
    if kind == "auto":
        return compare_laws(joints, source=source).best
    if kind not in LAW_KINDS:
        raise ParameterError(f"kind must be one of {LAW_KINDS + ('auto',)}, got {kind!r}")
    d, k, s = _points(joints)
    need = 3 if kind in ("quadratic", "series") else 2
    if d.size < need:
        raise DataError(f"a {kind} law needs at least {need} necks, got {d.size}")
    if np.any(k <= 0) and kind != "quadratic":
        bad = ", ".join(f"{x:g} mm" for x in d[k <= 0])
        raise DataError(f"a {kind} law needs positive stiffnesses; the joints at {bad} have "
                        f"k <= 0 (negative moments?)", path=source or None)
    if np.unique(d).size != d.size:
        raise DataError("the same neck diameter appears twice")
    c, cov, r, dof = _least_squares(kind, d, k)
    loo_rmse = float("nan")
    if loo and d.size > need:
        errs = []
        for i in range(d.size):
            keep = np.arange(d.size) != i
            ci, *_ = _least_squares(kind, d[keep], k[keep])
            errs.append(float(_eval_nmm_deg(kind, ci, d[i])) - k[i])
        loo_rmse = math.sqrt(float(np.mean(np.square(errs)))) * NMM_PER_DEG
    return StiffnessLaw(
        kind=kind, coefficients=tuple(float(x) for x in c),
        range=(float(d.min()) * MM, float(d.max()) * MM), covariance=cov, dof=dof,
        residual_std=(math.sqrt(float(r @ r) / dof) if dof > 0 else 0.0) * NMM_PER_DEG,
        loo_rmse=loo_rmse,
        data=tuple((float(a) * MM, float(b) * NMM_PER_DEG, float(e) * NMM_PER_DEG)
                   for a, b, e in zip(d, k, s)),
        source=source)


@dataclass(frozen=True)
class LawComparison:
    """Several laws fitted to the same data, and the one that predicts best."""

    laws: tuple
    best: StiffnessLaw

    def table(self) -> str:
        """A text table: kind, residual std, leave-one-out RMSE (N·mm/deg), monotone."""
        rows = [f"{'law':<10} {'resid std':>10} {'LOO RMSE':>10}  monotone  [N·mm/deg]"]
        for law in self.laws:
            mark = "  <- best" if law is self.best else ""
            rows.append(f"{law.kind:<10} {law.residual_std / NMM_PER_DEG:>10.4f} "
                        f"{law.loo_rmse / NMM_PER_DEG:>10.4f}  {str(law.is_monotone()):<8}"
                        f"{mark}")
        return "\n".join(rows)

    def to_dict(self) -> list:
        return [{"kind": law.kind,
                 "residual_std_nmm_per_deg": law.residual_std / NMM_PER_DEG,
                 "loo_rmse_nmm_per_deg": law.loo_rmse / NMM_PER_DEG,
                 "monotone": law.is_monotone(), "best": law is self.best}
                for law in self.laws]


def compare_laws(joints, kinds=LAW_KINDS, *, source: str = "") -> LawComparison:
    """Fit each law kind that the data can support and rank them by leave-one-out error.

    The best law is the monotone one with the smallest leave-one-out RMSE (residual std
    breaks ties, e.g. when too few points leave no leave-one-out error).
    """
    d, *_ = _points(joints)
    laws = []
    for kind in kinds:
        need = 3 if kind in ("quadratic", "series") else 2
        if d.size >= need:
            laws.append(fit_stiffness_law(joints, kind, source=source))
    if not laws:
        raise DataError(f"at least 2 necks are needed to fit a law, got {d.size}")
    ranked = sorted(laws, key=lambda L: (not L.is_monotone(),
                                         L.loo_rmse if math.isfinite(L.loo_rmse) else math.inf,
                                         L.residual_std))
    return LawComparison(laws=tuple(laws), best=ranked[0])
