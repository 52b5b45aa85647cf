"""The result of a neck design: :class:`Design`, its statistics and how its objective is made."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from ..inverse.evaluate import PENALTY
from ..inverse.targets import DEFAULT_DIRECTION_TOLERANCE, DEFAULT_TOLERANCE, PRINT_TOLERANCE
from ..units import DEG, MM, NMM_PER_DEG
from .tolerance import ToleranceReport

__all__ = ["Design", "DesignStats", "CatalogRun", "LengthSearch", "ContinuousOptimum",
           "ObjectiveTerm", "merge_types"]


def _plain(obj):
    """Dataclasses and numpy values as JSON-ready dicts, lists and floats."""
    if hasattr(obj, "to_dict"):
        return obj.to_dict()
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


class _Mapping:
    """Read access by field name (``stats["iterations"]``), kept for scripts written when
    these statistics were a dict; a field that is None counts as absent."""

    def __getitem__(self, key):
        if key not in {f.name for f in fields(self)}:
            raise KeyError(key)
        return getattr(self, key)

    def __contains__(self, key):
        return key in {f.name for f in fields(self)} and getattr(self, key) is not None

    def get(self, key, default=None):
        return getattr(self, key) if key in self else default

    def to_dict(self) -> dict:
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)
                if getattr(self, f.name) is not None}


@dataclass(frozen=True)
class CatalogRun(_Mapping):
    """One catalog method's result: objective (forward-solved), time, statics solves, necks."""

    objective: float | None
    time_s: float
    statics_solves: int = 0
    necks_mm: list | None = None
    note: str | None = None


@dataclass(frozen=True)
class LengthSearch(_Mapping):
    """The segment-length search: the set, the relaxed lengths, the candidates designed."""

    set_mm: list
    template_mm: list
    choice_mm: list
    designs: int
    stopped: str
    candidates: list
    relaxed_mm: list | None = None
    relaxed_necks_mm: list | None = None
    relaxed_status: str | None = None
    relaxed_objective: float | None = None
    relaxed_iterations: int | None = None


@dataclass(frozen=True)
class DesignStats(_Mapping):
    """How a design was found.

    iterations: IPOPT iterations of every NLP solve; nlp_solves; statics_solves: forward
    solves (checks, sensitivities, searches, tolerance report); time_s; method; init: where the
    initial necks came from; ipopt_status and nlp_objective of the continuous solve kept;
    attempts: every continuous IPOPT solve (its start, status and forward check,
    :class:`~.starts.Attempt`); stages: what each stage did and what was used when it failed,
    in plain words; continuous_objective and objective: forward-solved objectives of the
    continuous optimum and of the final design; comparison: per catalog method; robust_*:
    the cutting planes of ``robust="worst"``; robust_search: the sampled robust stage
    (:mod:`.robust_yield`); lengths: the segment-length search.
    """

    iterations: int = 0
    nlp_solves: int = 0
    statics_solves: int = 0
    time_s: float = 0.0
    method: str = "continuous"
    init: str = ""
    ipopt_status: str = ""
    nlp_objective: float | None = None
    continuous_objective: float | None = None
    objective: float | None = None
    comparison: dict | None = None
    robust_rounds: int | None = None
    robust_scenarios: int | None = None
    robust_worst_objective: float | None = None
    lengths: LengthSearch | None = None
    attempts: list | None = None
    stages: list | None = None
    robust_search: dict | None = None

    def __repr__(self):
        obj = "" if self.objective is None else f", objective {self.objective:.4g}"
        return (f"DesignStats({self.method}: {self.iterations} IPOPT iterations in "
                f"{self.nlp_solves} NLP solve(s), {self.statics_solves} statics solves, "
                f"{self.time_s:.2f} s, start {self.init!r}{obj})")


@dataclass(frozen=True)
class ContinuousOptimum:
    """The continuous optimum a catalog design was rounded from (forward-checked)."""

    necks: np.ndarray
    objective: float
    success: bool
    message: str
    max_error: float
    max_direction_error: float
    free_tensions: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"necks_mm": (np.asarray(self.necks) / MM).tolist(),
                "objective": float(self.objective), "success": bool(self.success),
                "message": self.message, "max_error_mm": self.max_error / MM,
                "max_direction_error_deg": self.max_direction_error / DEG,
                "free_tensions_n": {c: dict(v) for c, v in self.free_tensions.items()}}


@dataclass(frozen=True)
class ObjectiveTerm:
    """One target's share of the objective: ``weight · (error / scale)²``."""

    case: str
    target: str
    kind: str
    weight: float
    error: float            # m or rad
    unit: str               # "m" or "rad"
    scale: float            # the tolerance the error is divided by (m or rad)
    value: float

    def to_dict(self) -> dict:
        conv = 1 / MM if self.unit == "m" else 1 / DEG
        unit = "mm" if self.unit == "m" else "deg"
        return {"case": self.case, "target": self.target, "kind": self.kind,
                "weight": self.weight, f"error_{unit}": self.error * conv,
                f"scale_{unit}": self.scale * conv, "value": self.value}


def merge_types(necks, tolerance=PRINT_TOLERANCE):
    """Necks closer than the print tolerance as one printed type.

    Sorted necks are grouped greedily: a group holds every neck less than ``tolerance``
    above its smallest, and prints at its mid-range (so each neck is printed within
    ``tolerance / 2`` of its designed value).  Returns ``(types (k,) m, choice (n,) index)``.
    """
    necks = np.asarray(necks, float)
    order = np.argsort(necks, kind="stable")
    groups, cur = [], []
    for i in order:
        if cur and necks[i] - necks[cur[0]] >= max(tolerance - 1e-12, 1e-12):
            groups.append(cur)
            cur = []
        cur.append(int(i))
    if cur:
        groups.append(cur)
    types = np.array([0.5 * (necks[g].min() + necks[g].max()) for g in groups])
    choice = np.empty(len(necks), int)
    for k, g in enumerate(groups):
        choice[g] = k
    return types, choice.tolist()


@dataclass(frozen=True, eq=False)
class Design:
    """Result of :func:`~modten_design.design.design_necks`.

    Attributes
    ----------
    robot : Robot
        The designed robot (necks set; stiffness from the law).
    necks : ndarray (n,)
        Neck diameters, m.
    stiffness : ndarray (n,)
        k(d), N·m/rad.
    catalog_choice : list of int or None
        Per module, the index of its neck in the catalog.
    types : list of float
        Distinct printed necks, m: necks closer than the print tolerance are one type
        (:func:`merge_types`); ``type_choice`` gives each module's type.
    cases : list of CaseResult
        From an independent forward solve of the final design.
    success : bool
    message : str
        Why not (empty on success).
    tolerance : ToleranceReport or None
    stats : DesignStats
    bend_limit : float
        Bend limit used, rad.
    free_tensions : dict case -> {tendon: N}
        The designed tensions of the free tendons.
    length_choice : list of int or None
        With ``segment_lengths``: per module, the index of its segment length in the sorted
        set of printable lengths (the lengths themselves: :attr:`segment_lengths`).
    type_choice : list of int
    continuous : ContinuousOptimum or None
        With a catalog: the continuous optimum it was rounded from.
    target_tolerance, direction_tolerance, print_tolerance : float
        The scales of the objective (m, rad) and the neck print tolerance (m).
    yield_report : YieldReport or None
        The share of prints meeting every target under the print tolerance, its confidence
        interval, the tolerance at 90 % yield per target, the driving necks, the yield after
        re-tuning the free tensions and the levers (:mod:`.yields`).
    """

    robot: object
    necks: np.ndarray
    stiffness: np.ndarray
    catalog_choice: list | None
    types: list
    cases: list
    success: bool
    message: str
    tolerance: ToleranceReport | None
    stats: DesignStats
    bend_limit: float
    free_tensions: dict = field(default_factory=dict)
    length_choice: list | None = None
    type_choice: list | None = None
    continuous: ContinuousOptimum | None = None
    target_tolerance: float = DEFAULT_TOLERANCE
    direction_tolerance: float = DEFAULT_DIRECTION_TOLERANCE
    print_tolerance: float = PRINT_TOLERANCE
    yield_report: object = None

    @property
    def reason(self) -> str:
        """The message (older name)."""
        return self.message

    @property
    def nit(self) -> int:
        """IPOPT iterations of every NLP solve."""
        return self.stats.iterations

    @property
    def necks_mm(self) -> np.ndarray:
        return self.necks / MM

    @property
    def type_necks(self) -> np.ndarray:
        """Each module's printed type neck, ``(n,)`` m (within ±print_tolerance/2 of
        :attr:`necks`)."""
        return np.asarray(self.types, float)[self.type_choice]

    @property
    def segment_lengths(self) -> np.ndarray:
        """The designed robot's segment lengths, ``(n,)`` m."""
        return np.array([m.segment.length for m in self.robot.modules])

    @property
    def max_error(self) -> float:
        return max((c.max_error for c in self.cases), default=0.0)

    @property
    def tensions(self) -> dict:
        """Every case's tendon tensions as designed (fixed and free, and the forward solve's
        tension of pulled tendons), case -> {tendon: N}."""
        out = {}
        for c in self.cases:
            t = {k: float(v) for k, v in c.tensions.items()}
            if c.shape is not None:
                t.update({k: float(c.shape.tensions.get(k, 0.0)) for k in c.pulls})
            out[c.name] = t
        return out

    @property
    def pulls(self) -> dict:
        """Every case's pulls of displacement-controlled tendons (fixed and free), case ->
        {tendon: m}."""
        return {c.name: {k: float(v) for k, v in c.pulls.items()} for c in self.cases if c.pulls}

    def objective_terms(self) -> list:
        """The forward-solved objective target by target (keep-outs are constraints, in the
        penalty instead)."""
        out = []
        for c in self.cases:
            for e in c.errors:
                if e.kind == "keepout":
                    continue
                scale = self.direction_tolerance if e.unit == "rad" else self.target_tolerance
                w = float(e.weight)
                out.append(ObjectiveTerm(c.name, e.name, e.kind, w, e.value, e.unit, scale,
                                         w * (e.value / scale) ** 2))
        return out

    def explain_objective(self) -> str:
        """What the objective number means, in mm², degrees² and weights."""
        terms = self.objective_terms()
        total = self.stats.objective if self.stats.objective is not None else math.nan
        tol, dtol = self.target_tolerance / MM, self.direction_tolerance / DEG
        lines = [f"objective {total:.4g} = Σ weight·(error/tolerance)² over the targets "
                 f"(tolerance {tol:g} mm, {dtol:g}°; 1 = one target off by its tolerance)"]
        mm2 = sum(t.weight * (t.error / MM) ** 2 for t in terms if t.unit == "m")
        deg2 = sum(t.weight * (t.error / DEG) ** 2 for t in terms if t.unit == "rad")
        lines.append(f"  = Σ weight·error² {mm2:.4g} mm² / ({tol:g} mm)² + {deg2:.4g} deg² / "
                     f"({dtol:g}°)²")
        for t in terms:
            conv, unit = (1 / MM, " mm") if t.unit == "m" else (1 / DEG, "°")
            lines.append(f"  {t.case}/{t.target}: weight {t.weight:g} × ({t.error * conv:.3f}"
                         f"{unit} / {t.scale * conv:g}{unit})² = {t.value:.4g}")
        rest = total - sum(t.value for t in terms)
        if math.isfinite(rest) and rest > 1e-9 * max(1.0, abs(total)):
            lines.append(f"  + {rest:.4g} penalty (keep-out, bend or tension limit, "
                         f"instability: {PENALTY:g} per unit of violation)")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The JSON form of ``modten design --json`` (mm, deg, N·mm/deg at this edge)."""
        return {
            "success": bool(self.success),
            "message": self.message,
            "reason": self.message,
            "nit": int(self.nit),
            "necks_mm": self.necks_mm.tolist(),
            "stiffness_nmm_per_deg": (self.stiffness / NMM_PER_DEG).tolist(),
            "catalog_choice": self.catalog_choice,
            "types_mm": [t / MM for t in self.types],
            "type_choice": self.type_choice,
            "segment_lengths_mm": (self.segment_lengths / MM).tolist(),
            "length_choice": self.length_choice,
            "bend_limit_deg": self.bend_limit / DEG,
            "free_tensions_n": {c: dict(v) for c, v in self.free_tensions.items()},
            "tensions_n": self.tensions,
            "pulls_mm": {c: {k: v / MM for k, v in d.items()} for c, d in self.pulls.items()},
            "cases": [c.to_dict() for c in self.cases],
            "tolerance": None if self.tolerance is None else self.tolerance.to_dict(),
            "yield": None if self.yield_report is None else self.yield_report.to_dict(),
            "objective": {"value": self.stats.objective,
                          "tolerance_mm": self.target_tolerance / MM,
                          "direction_tolerance_deg": self.direction_tolerance / DEG,
                          "terms": [t.to_dict() for t in self.objective_terms()]},
            "continuous": None if self.continuous is None else self.continuous.to_dict(),
            "stats": self.stats.to_dict(),
        }

    def __repr__(self):
        mods = ", ".join(f"{v:.2f}" for v in self.necks_mm)
        types = ", ".join(f"{t / MM:.2f}" for t in self.types)
        head = (f"Design({'success' if self.success else 'NOT MET'}, {self.stats.method}, "
                f"{self.nit} IPOPT iterations, {self.stats.statics_solves} statics solves, "
                f"{self.stats.time_s:.2f} s)")
        lines = [head, f"  necks mm (modules 1–{len(self.necks)}): {mods}",
                 f"  types mm: {types}"]
        for c in self.cases:
            ten = ", ".join(f"{k} {v:.3f} N" for k, v in c.tensions.items())
            lines.append(f"  case {c.name}: max error {c.max_error_mm:.3f} mm / "
                         f"{c.max_direction_error / DEG:.2f}°"
                         f"{', ' + ten if ten else ''}{'' if c.success else ' (not met)'}")
        if not self.success:
            lines.append(f"  message: {self.message}")
        return "\n".join(lines)
