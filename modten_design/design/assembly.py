"""Selective assembly: put measured printed joints where they do the least harm.

Print spares, measure every printed joint (its neck with calipers, or its stiffness from a
bench test), and let :func:`assign_parts` choose which part goes to which module.  A part
``p`` at module ``i`` moves that neck by ``δ = d_p − d_i`` from the design (a measured
stiffness counts as the neck the stiffness law gives it).  To first order the targets'
signed quantities are ``v = v₀ + Σ_i J_i δ_i`` (:mod:`.sensitivity`, exact derivatives at
the design), and the assembly minimises the objective of the design,
``‖W (v₀ + J δ)‖²`` (``W``: one over each target's tolerance).  Its cross terms
``J_iᵀJ_k δ_i δ_k`` make this a quadratic assignment problem, so:

1. the separable part (per module and part ``2 (W v₀)ᵀ W J_i δ + ‖W J_i‖² δ²``) is solved
   exactly as a linear assignment (``scipy.optimize.linear_sum_assignment``);
2. a local search then swaps two modules' parts, or a module's part for a spare, on the full
   quadratic, while any swap lowers it;
3. the chosen assembly and the naive one (parts taken in file order) are forward-solved
   (:class:`~modten_design.inverse.evaluate.ForwardCheck`); the expected objective of a
   random assignment is the mean over random eligible assignments on the linear model.

A part may name the design's joint type it was printed as (``type``, 1-based, as
``Design.types``): it then only goes to modules of that type.

The parts file (TOML, see ``docs/formats.md``)::

    [[part]]
    id = "J01"            # any text, unique
    neck_mm = 4.53        # measured neck diameter
    type = 2              # optional: the joint type it was printed as (1-based)

    [[part]]
    id = "J02"
    k_nmm_per_deg = 3.12  # or a measured stiffness, N·mm/deg
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..units import DEG, MM, NMM_PER_DEG
from .sensitivity import SensitivityModel, forward_errors

__all__ = ["MeasuredPart", "Assembly", "load_parts", "assign_parts", "RANDOM_ASSIGNMENTS"]

#: Random eligible assignments the expected objective of a random assembly is averaged over.
RANDOM_ASSIGNMENTS = 400

_PART_KEYS = {"id", "neck_mm", "k_nmm_per_deg", "type"}


@dataclass(frozen=True)
class MeasuredPart:
    """One printed, measured joint: its id, its neck (m) or its stiffness (N·m/rad), and the
    design's joint type it was printed as (0-based, or None for any)."""

    id: str
    neck: float | None = None
    stiffness: float | None = None
    type: int | None = None

    def effective_neck(self, law) -> float:
        """The neck (m) whose stiffness the part has (the measured neck itself, or the law's
        neck for the measured stiffness)."""
        if self.neck is not None:
            return float(self.neck)
        try:
            return float(law.neck_for(self.stiffness))
        except ParameterError as exc:
            raise ParameterError(f"part {self.id!r}: stiffness {self.stiffness / NMM_PER_DEG:g}"
                                 f" N·mm/deg: {exc}") from None


def load_parts(path) -> list:
    """Read a measured-parts TOML file (the module docstring; ``docs/formats.md``)."""
    from ..tomlfile import check_keys, integer, load_toml, number, string

    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"parts file {str(path)!r} does not exist")
    d = load_toml(path)
    src = str(path)
    check_keys(d, {"part"}, "the top-level table", src)
    rows = d.get("part")
    if not isinstance(rows, list) or not rows:
        raise ParameterError(f"{src}: no [[part]] tables (one per measured joint)")
    parts, seen = [], set()
    for k, row in enumerate(rows):
        where = f"[[part]] {k + 1}"
        check_keys(row, _PART_KEYS, where, src)
        if "id" not in row:
            raise ParameterError(f"{src}: {where}: missing key 'id'")
        pid = string(row["id"], "id", where, src, nonempty=True, printable=True)
        if pid in seen:
            raise ParameterError(f"{src}: {where}: id {pid!r} is used twice")
        seen.add(pid)
        has_n, has_k = "neck_mm" in row, "k_nmm_per_deg" in row
        if has_n == has_k:
            raise ParameterError(f"{src}: {where} ({pid!r}): give exactly one of neck_mm "
                                 "(measured neck) and k_nmm_per_deg (measured stiffness)")
        neck = number(row["neck_mm"], "neck_mm", where, src, positive=True, hi=50.0) * MM \
            if has_n else None
        k = number(row["k_nmm_per_deg"], "k_nmm_per_deg", where, src, positive=True,
                   hi=1e4) * NMM_PER_DEG if has_k else None
        typ = integer(row["type"], "type", where, src, lo=1) - 1 if "type" in row else None
        parts.append(MeasuredPart(pid, neck, k, typ))
    return parts


@dataclass(frozen=True, eq=False)
class Assembly:
    """Which measured part goes to which module, and what it does to the targets.

    Attributes
    ----------
    parts : list of str
        Per module (0-based index; modules are 1-based in the repr), the part's id.
    necks : ndarray (n,)
        The effective necks of the assembled parts, m.
    objective, naive_objective : float
        The forward-solved objective (Σ (error/tolerance)², keep-out and limit penalties
        included) of this assembly and of the parts taken in file order.
    expected_random, expected_after : float
        The first-order objective of a random eligible assignment (mean) and of this one.
    errors, naive_errors : ndarray (targets,)
        Forward-solved target errors, m or rad.
    labels, units : list of str
    success : bool
        The assembled robot meets every target.
    message : str
    nit : int
        Swaps of the local search.
    spares : list of str
        The parts left over.
    """

    parts: list
    necks: np.ndarray
    objective: float
    naive_objective: float
    expected_random: float
    expected_after: float
    errors: np.ndarray
    naive_errors: np.ndarray
    labels: list
    units: list
    success: bool
    message: str
    nit: int
    spares: list = field(default_factory=list)
    random_samples: int = RANDOM_ASSIGNMENTS

    def _fmt(self, j, v):
        return f"{v / DEG:.3g}°" if self.units[j] == "rad" else f"{v / MM:.3g} mm"

    def __repr__(self):
        return (f"Assembly({'met' if self.success else 'NOT MET'}: objective "
                f"{self.naive_objective:.4g} in file order -> {self.objective:.4g}; first "
                f"order: random {self.expected_random:.4g} -> {self.expected_after:.4g})")

    def to_dict(self) -> dict:
        conv = [1 / DEG if u == "rad" else 1 / MM for u in self.units]
        return {"success": bool(self.success), "message": self.message, "nit": int(self.nit),
                "assignment": [{"module": i + 1, "part": p, "neck_mm": float(d / MM)}
                               for i, (p, d) in enumerate(zip(self.parts, self.necks))],
                "spares": list(self.spares), "objective": self.objective,
                "objective_file_order": self.naive_objective,
                "expected_objective_random": self.expected_random,
                "expected_objective": self.expected_after,
                "random_samples": self.random_samples,
                "targets": [{"target": lab, "unit": "deg" if u == "rad" else "mm",
                             "error": float(e * c), "error_file_order": float(e0 * c)}
                            for lab, u, e, e0, c in zip(self.labels, self.units, self.errors,
                                                        self.naive_errors, conv)]}

    def table(self) -> str:
        lines = [f"{'module':>6} {'part':>10} {'neck_mm':>8}"]
        for i, (p, d) in enumerate(zip(self.parts, self.necks)):
            lines.append(f"{i + 1:>6} {p:>10} {d / MM:8.3f}")
        if self.spares:
            lines.append(f"spares: {', '.join(self.spares)}")
        lines.append(f"{'target':28s} {'file order':>12s} {'assigned':>12s}")
        for j, lab in enumerate(self.labels):
            lines.append(f"{lab[:28]:28s} {self._fmt(j, self.naive_errors[j]):>12s} "
                         f"{self._fmt(j, self.errors[j]):>12s}")
        lines.append(f"objective (Σ (error/tolerance)²): file order {self.naive_objective:.4g},"
                     f" assigned {self.objective:.4g}; first-order expectation of a random "
                     f"assignment {self.expected_random:.4g} ({self.random_samples} draws), "
                     f"of this one {self.expected_after:.4g}")
        lines.append(self.message or "the assembled robot meets every target")
        return "\n".join(lines)


def _eligible(parts, type_choice, n):
    E = np.ones((len(parts), n), bool)
    for p, part in enumerate(parts):
        if part.type is not None:
            if part.type >= max(type_choice) + 1:
                raise ParameterError(f"part {part.id!r}: type {part.type + 1} is not a joint "
                                     f"type of the design (1..{max(type_choice) + 1})")
            E[p] = np.asarray(type_choice) == part.type
    return E


def _quadratic(A, b):
    """The objective ‖b + A δ‖² of neck offsets δ (m)."""
    def f(delta):
        r = b + A @ delta
        return float(r @ r)
    return f


def assign_parts(robot, cases, parts, *, free_tensions=None, tolerance=0.5 * MM,
                 direction_tolerance=1.0 * DEG, bend_limit=None, tension_limit=math.inf,
                 type_choice=None, seed=0) -> Assembly:
    """Assign measured parts to the modules of the designed ``robot``.

    Parameters
    ----------
    robot : Robot
        The designed robot (its necks are the design; its stiffness law maps necks to k).
    cases : sequence of LoadCase
        The task's load cases (targets, keep-outs, fixed and free tensions).
    parts : sequence of MeasuredPart
        At least one eligible part per module; the others stay spares.
    free_tensions : dict case -> {tendon: N}, optional
        The design's free tensions (``Design.free_tensions``; default the lower bounds).
    tolerance, direction_tolerance : m, rad
    bend_limit, tension_limit : rad, N
    type_choice : list of int, optional
        Each module's joint type (``Design.type_choice``), for parts that name their type
        (default: necks closer than 0.1 mm are one type).
    seed : int
        Seed of the random assignments the expectation is averaged over.

    Returns
    -------
    Assembly
    """
    from scipy.optimize import linear_sum_assignment

    from ..inverse.cases import prepare_case
    from ..inverse.evaluate import ForwardCheck
    from .results import merge_types

    parts = list(parts)
    n = robot.n_modules
    if not parts or not all(isinstance(p, MeasuredPart) for p in parts):
        raise ParameterError("parts must be a non-empty sequence of MeasuredPart")
    law = robot.law()
    design = np.asarray(robot.necks, float)
    if type_choice is None:
        type_choice = merge_types(design)[1]
    E = _eligible(parts, type_choice, n)
    for i in range(n):
        if not E[:, i].any():
            raise ParameterError(f"no part fits module {i + 1} (type {type_choice[i] + 1})")
    if len(parts) < n:
        raise ParameterError(f"parts: {len(parts)} measured parts for {n} modules")
    dp = np.array([p.effective_neck(law) for p in parts])
    cases = list(cases)
    pcs = [prepare_case(robot, c) for c in cases]
    bl = robot.bend_limit if bend_limit is None else bend_limit
    check = ForwardCheck(robot, pcs, tolerance, direction_tolerance, bl, tension_limit)
    if free_tensions is None:
        free_tensions = {pc.case.name: {nm: lo for nm, (lo, _hi) in pc.case.free_tensions.items()}
                         for pc in pcs if pc.free}
    base = check.at(design, free_tensions)
    if not all(r.converged for r in base.cases):
        raise ParameterError(f"the designed robot has no equilibrium: {base.message}")
    S = SensitivityModel(pcs, law, tolerance, direction_tolerance, bl).at(
        design, free_tensions, base.cases)
    w = np.zeros(S.v0.size)
    for a, b, kind, _l, _u, sc, _e in S.spans:
        if kind not in ("keepout", "bend"):
            w[a:b] = 1.0 / sc
    A, b0 = S.J_neck * w[:, None], S.v0 * w
    f = _quadratic(A, b0)
    # 1. the separable part as a linear assignment (modules x parts)
    g, h = 2 * (A.T @ b0), np.sum(A ** 2, axis=0)
    D = dp[None, :] - design[:, None]
    cost = g[:, None] * D + h[:, None] * D ** 2
    big = 1e6 * (1.0 + np.max(np.abs(cost)))
    cost = np.where(E.T, cost, big)
    rows, cols = linear_sum_assignment(cost)
    assign = np.empty(n, int)
    assign[rows] = cols
    # 2. local search on the full quadratic: swaps, and spares in
    def offsets(a):
        return dp[a] - design

    best = f(offsets(assign))
    nit = 0
    improved = True
    while improved and nit < 10 * n * len(parts):
        improved = False
        for i in range(n):
            for k in range(n):
                if k <= i:
                    continue
                a2 = assign.copy()
                a2[i], a2[k] = a2[k], a2[i]
                if E[a2[i], i] and E[a2[k], k]:
                    v = f(offsets(a2))
                    if v < best - 1e-12 * max(1.0, best):
                        assign, best, improved, nit = a2, v, True, nit + 1
            for p in set(range(len(parts))) - set(assign.tolist()):
                if E[p, i]:
                    a2 = assign.copy()
                    a2[i] = p
                    v = f(offsets(a2))
                    if v < best - 1e-12 * max(1.0, best):
                        assign, best, improved, nit = a2, v, True, nit + 1
    # 3. the random expectation (linear model) and the forward checks
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(RANDOM_ASSIGNMENTS):
        free_parts = list(rng.permutation(len(parts)))
        a = np.empty(n, int)
        ok = True
        for i in rng.permutation(n):
            pick = next((p for p in free_parts if E[p, i]), None)
            if pick is None:
                ok = False
                break
            a[i] = pick
            free_parts.remove(pick)
        if ok:
            draws.append(f(offsets(a)))
    naive = _file_order(E, n)
    q0 = [r.shape for r in base.cases]
    ev = check.at(dp[assign], free_tensions, q0)
    ev0 = check.at(dp[naive], free_tensions, q0)

    def errs(e):
        fe = forward_errors(e.cases, bl)
        return np.full(len(S.spans), np.inf) if fe is None else fe

    return Assembly([parts[p].id for p in assign], dp[assign], float(ev.objective),
                    float(ev0.objective), float(np.mean(draws)) if draws else math.nan,
                    float(best), errs(ev), errs(ev0), S.labels, S.units, bool(ev.success),
                    ev.message, nit, [parts[p].id for p in range(len(parts))
                                      if p not in set(assign.tolist())], len(draws))


def _file_order(E, n):
    """Parts in file order: each module in turn takes the first eligible unused part."""
    used, out = set(), np.empty(n, int)
    for i in range(n):
        p = next((p for p in range(E.shape[0]) if E[p, i] and p not in used), None)
        if p is None:
            raise ParameterError(f"no part left for module {i + 1} in file order")
        out[i] = p
        used.add(p)
    return out
