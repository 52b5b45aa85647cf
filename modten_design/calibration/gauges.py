"""Gauges: combinations of fitted parameters the data cannot see, found and pinned.

A calibration's Jacobian J (residuals by parameters, columns normalised) has a near-null
direction wherever a combination of parameters moves no prediction.  The common one in
displacement-controlled robots: once all tendons of a section are taut, shifting their
zeros together equals a change of that section's pretension (the pull-in from taut is
u − zero + T0/k, :func:`~modten_design.physics.taut_pull`), and a common tension barely
bends the section.  The tool finds such directions and pins them by a documented rule
instead of stopping the fit:

* **common zero of a section** (the zeros of every pulled tendon anchored on one module
  fitted, their pretension not): the mean of those zeros is held at its start value
  (the robot file's zeros: the pretension stays the file's) by a tight prior, sd
  :data:`PIN_SD_ZERO`;
* **zero against pretension of one tendon** (both fitted): exactly one combination, the
  zero is held at its start;
* any other weak direction v (singular value of the normalised J below the largest /
  :data:`~.calibrate.CONDITION_LIMIT`): the combination vᵀ D (θ − θ₀) (D the column norms:
  the change of the weighted residuals along v) is held at 0 with sd :data:`PIN_SD`, so the
  pinned combination moves the predictions by less than a thousandth of a measurement's
  standard deviation.  It is named by its largest components.

A user who knows better gives a prior (mean, sd) on a parameter: the gauge is then no
longer weak and is not pinned.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..units import MM

__all__ = ["Gauge", "find_gauges", "PIN_SD", "PIN_SD_ZERO", "prior_rows"]

#: sd of a generic pin, in units of the weighted residuals (unit-free).
PIN_SD = 1e-3
#: sd of the pinned mean zero of a section's tendons, m (1 µm).
PIN_SD_ZERO = 1e-3 * MM


@dataclass(frozen=True)
class Gauge:
    """A pinned combination: ``c · θ`` held at ``mean`` with sd ``sd`` (SI)."""

    name: str
    rule: str
    c: np.ndarray
    mean: float
    sd: float

    def __repr__(self) -> str:
        return f"Gauge({self.name}: {self.rule})"


def prior_rows(params, gauges, theta):
    """(r, J) rows of the parameters' priors and the gauges' pins at θ (``params`` may be
    empty to get the pins alone)."""
    k = len(theta)
    rows, J = [], []
    for j, par in enumerate(params):
        if par.prior is not None:
            mean, sd = par.prior
            rows.append((theta[j] - mean) / sd)
            e = np.zeros(k)
            e[j] = 1.0 / sd
            J.append(e)
    for g in gauges:
        rows.append((g.c @ theta - g.mean) / g.sd)
        J.append(g.c / g.sd)
    return np.asarray(rows, float), np.asarray(J, float).reshape(len(rows), k)


def _tendon_label(names):
    """"T1–T3" for a run T1, T2, T3, else "T1, T4, T7"."""
    if len(names) >= 3:
        try:
            nums = [int(nm.lstrip("T")) for nm in names]
            if all(nm.startswith("T") for nm in names) and \
                    nums == list(range(nums[0], nums[0] + len(nums))):
                return f"{names[0]}–{names[-1]}"
        except ValueError:
            pass
    return ", ".join(names)


def _weak_space(B, smax, limit, k):
    """Rows (w, k) spanning the directions of B (normalised columns) whose singular value is
    below smax / limit (with a zero row for every missing rank)."""
    s, Vt = np.linalg.svd(B, full_matrices=True)[1:]
    s_full = np.zeros(k)
    s_full[:len(s)] = s
    return Vt[s_full < smax / limit]


def _candidates(params, robot, theta0):
    """The known physical gauges as pins: (name, rule, c, mean, sd)."""
    k = len(params)
    zeros = {p.index: j for j, p in enumerate(params) if p.group == "tendon_zero"}
    pres = {p.index: j for j, p in enumerate(params) if p.group == "pretension"}
    out = []
    for t, jz in zeros.items():              # one tendon: zero against pretension (exact)
        if t in pres:
            c = np.zeros(k)
            c[jz] = 1.0
            nm = robot.tendons[t].name
            out.append((f"zero of {nm} = pretension of {nm} / its stiffness",
                        f"{params[jz].name} held at its start ({theta0[jz] / MM:.4g} mm)", c,
                        float(theta0[jz]), PIN_SD_ZERO))
    by_end = {}
    for t, j in zeros.items():               # a section's common zero
        if t not in pres and params[j].prior is None:
            by_end.setdefault(robot.tendons[t].end_module, []).append((t, j))
    sections = _section_numbers(robot)
    for end, members in sorted(by_end.items()):
        if len(members) < 2:
            continue
        idx = [j for _, j in members]
        names = [robot.tendons[t].name for t, _ in members]
        c = np.zeros(k)
        c[idx] = 1.0 / len(idx)
        mean = float(c @ theta0)
        where = f"section {sections[end]}" if end in sections else f"module {end + 1}"
        out.append((f"common zero of tendons {_tendon_label(names)} = pretension of {where}",
                    f"their mean zero held at its start ({mean / MM:.4g} mm): a common "
                    "tension acts on the shape only as a small change of the stiffness of "
                    "the joints the tendons cross; fit pretension or give a prior to move it",
                    c, mean, PIN_SD_ZERO))
    return out


def find_gauges(J, params, robot, theta0, *, limit, generic=True):
    """The gauges of J (data rows and the user's priors) at θ₀: list of :class:`Gauge`.

    The weak subspace of the column-normalised J is found by its SVD; a known physical
    gauge (:func:`_candidates`) is pinned when its pin acts on that subspace (its
    normalised row has a component ≥ 0.3 there: pinning it removes a weak direction); the
    directions still weak after those pins get the generic pin (``generic`` False: they
    are left to the identifiability report)."""
    k = len(params)
    theta0 = np.asarray(theta0, float)
    pr, pJ = prior_rows(params, (), theta0)
    A = np.vstack([J, pJ]) if len(pr) else J
    norms = np.linalg.norm(A, axis=0)
    dead = not np.all(norms > 1e-12 * max(float(norms.max(initial=0.0)), 1e-300))
    norms = np.where(norms > 0, norms, 1.0)
    An = A / norms
    smax = float(np.linalg.svd(An, compute_uv=False)[0]) if An.size else 0.0
    out, rows = [], []

    def stacked():
        return np.vstack([An] + [smax * r[None] for r in rows]) if rows else An

    W = _weak_space(An, smax, limit, k)
    for name, rule, c, mean, sd in _candidates(params, robot, theta0):
        if not len(W):
            break
        ch = c / norms
        ch = ch / np.linalg.norm(ch)
        if np.linalg.norm(W @ ch) >= 0.3:
            out.append(Gauge(name, rule, c, mean, sd))
            rows.append(ch)
            W = _weak_space(stacked(), smax, limit, k)
    if not generic or dead:     # a parameter without any effect is reported, not pinned
        return out
    while len(W) and len(out) <= k:
        v = W[-1]
        v = v * np.sign(v[np.argmax(np.abs(v))])
        big = np.argsort(-np.abs(v))
        terms = [f"{v[j]:+.2f} {params[j].name}" for j in big[:4] if abs(v[j]) >= 0.1]
        c = v * norms
        out.append(Gauge("weak combination " + " ".join(terms).lstrip("+"),
                         "held at its start (its effect on the weighted residuals within "
                         f"{PIN_SD:g})", c, float(c @ theta0), PIN_SD))
        rows.append(v)
        W = _weak_space(stacked(), smax, limit, k)
    return out


def _section_numbers(robot) -> dict:
    """end module (0-based) -> 1-based section number, sections being the runs of tendons
    anchored on the same module, base to tip."""
    ends = sorted({t.end_module for t in robot.tendons})
    return {e: i + 1 for i, e in enumerate(ends)}
