"""The equilibrium-constrained NLP every inverse problem of the package is built on.

Neck design, tension finding and calibration are one mathematical object: load cases whose
equilibria (the equations :func:`~modten_design.statics.solve_shape` solves, written once in
:mod:`modten_design.physics`) are equality constraints, and an objective that compares the
shapes with targets.  Only the decision variables differ; the caller chooses them:

* :class:`NeckVariables`: neck diameters (per group of modules), the joint stiffness through
  the stiffness law ``k(d)``; optionally several *scenarios* (neck offsets, the print
  tolerance's corners) that each copy every load case;
* :class:`LengthVariables`: segment lengths, relaxed continuously;
* the free tendons of every case (``LoadCase.free_tensions`` in N, ``free_pulls`` in mm);
* :class:`ParameterBlock`: any other block of the model's parameter vector (a stiffness
  scale, friction, tendon offsets...), mapped by a function the caller gives.

Decisions per case and scenario: the joint coordinates, the tensions of
displacement-controlled tendons and the contact forces of wrap objects.  Keep-out obstacles,
bend and tension limits are inequality constraints.  The objective is
``Σ weight · (error / tolerance)²`` over the targets (``OBJECTIVE_TERMS``, one function per
target kind), summed over scenarios with weights or maximised over them (``robust="worst"``);
a calibration adds the squares of its measured residuals (``residuals=``) and its priors
(the parameter block's penalty).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..interrupts import raise_if_interrupted
from ..units import MM

__all__ = ["EquilibriumNLP", "NeckVariables", "LengthVariables", "ParameterBlock",
           "NLPLimits", "NLPObjective", "NLPSolution", "OBJECTIVE_TERMS", "COMPLEMENTARITY",
           "keepout_bound", "touch_distance"]

#: Complementarity relaxation of contact force times gap, N·m (wrap targets).
COMPLEMENTARITY = 1e-9
#: Weight of the small pull toward a centre that makes flat directions of the objective
#: well posed (necks, lengths: mm²).
REGULARISATION = 1e-6


@dataclass(frozen=True)
class NeckVariables:
    """Neck diameters in mm per group of modules, bounded; ``center_mm`` (per group) is the
    point the regularisation pulls toward."""

    groups: tuple
    law: object
    lo_mm: float
    hi_mm: float
    center_mm: np.ndarray


@dataclass(frozen=True)
class LengthVariables:
    """Segment lengths in mm, one per module, in ``lo_mm``–``hi_mm`` (a continuous
    relaxation); a segment's centre of mass keeps its fraction ``com_fraction`` of the length
    and the mass stays (as :meth:`Robot.with_segment_lengths`)."""

    lo_mm: float
    hi_mm: float
    start_mm: np.ndarray
    com_fraction: np.ndarray


@dataclass(frozen=True)
class ParameterBlock:
    """Further decision variables (e.g. model parameters to calibrate).

    ``apply(blocks, pc, case_index, x)`` gets the dict of parameter blocks already symbolic
    (``Model.with_params`` names: ``k_bend``, ``tension``, ``friction``, ...) and the symbols
    ``x`` of this block, and returns the dict updated; ``penalty(x)`` (optional) is added to
    the objective (a prior).
    """

    name: str
    lower: np.ndarray
    upper: np.ndarray
    start: np.ndarray
    apply: Callable
    penalty: Callable | None = None


@dataclass(frozen=True)
class NLPLimits:
    """Largest joint bend (rad) and tension (N) in every case and scenario."""

    bend: float
    tension: float = math.inf


@dataclass(frozen=True)
class NLPObjective:
    """Scales of the target terms (m, rad), the soft-min temperature of waypoint targets
    (mm²) and a small weight on the free loads' squares (N², mm²: the least effort among
    equally good tensions; 0 in neck design)."""

    tolerance: float
    direction_tolerance: float
    softmin_tau: float = 1.0
    load_regularisation: float = 0.0


@dataclass(frozen=True)
class NLPSolution:
    """One IPOPT solve: the decision vector, objective and solver statistics."""

    x: np.ndarray
    f: float
    success: bool
    status: str
    nit: int


# ----------------------------------------------------------------- objective terms per kind
def _point(f, t, j, ctx):
    import casadi as ca
    e = ctx.top[:, t.module] - ca.DM(t.point)
    return f + t.weight * ca.sumsqr(e) / ctx.tol ** 2


def _direction(f, t, j, ctx):
    import casadi as ca
    e = ctx.rot[:, 3 * t.module + 2] - ca.DM(t.direction)
    return f + t.weight * ca.sumsqr(e) / ctx.dtol ** 2


def keepout_bound(pc, c, margin) -> float:
    """The lower bound on keep-out candidate ``c``'s gap (m) that guarantees a clearance of
    ``margin`` for the whole capsule of its segment.

    2 µm inside the margin (IPOPT's feasibility is ~1e-8 m).  A box is sampled at
    ``BOX_SAMPLES`` points of the segment's axis, ``h`` apart; about its minimum ``D`` at
    ``s*`` the distance to the box obeys φ(s) ≤ √(D² + (s − s*)²) (the nearest point of the
    box held fixed), and a sample lies within h/2 of s*, so sampled axis distances of at least
    √((r + m)² + (h/2)²) guarantee D ≥ r + m (r the capsule radius, m the margin): 0.45 mm
    more than the margin for a 35 mm segment of radius 16 mm.  Without it a capsule passing a
    box edge between two samples ended 0.17 mm inside the margin in the forward check.
    """
    from ..physics import BOX_SAMPLES

    lim = margin + 2e-3 * MM
    o, i = pc.model.contact_info[c]
    if pc.robot.obstacles[o].kind == "box":
        seg = pc.robot.modules[i].segment
        half = 0.5 * seg.length / (BOX_SAMPLES - 1)
        lim = math.sqrt((seg.radius + lim) ** 2 + half ** 2) - seg.radius
    return lim


def touch_distance(a, b, x):
    """Distance (casadi) of the point ``x`` to the segment ``a``–``b``, m (smoothed by
    1e-9 m: differentiable on the segment)."""
    import casadi as ca
    d = b - a
    s = ca.fmin(ca.fmax(ca.dot(x - a, d) / ca.dot(d, d), 0), 1)
    return ca.sqrt(ca.sumsqr(a + s * d - x) + 1e-18)


def _touch(f, t, j, ctx):
    import casadi as ca
    dist = touch_distance(ctx.lower[:, t.module], ctx.top[:, t.module], ca.DM(t.point))
    r = float(ctx.pc.robot.modules[t.module].segment.radius)
    return f + t.weight * (dist - r) ** 2 / ctx.tol ** 2


def _waypoints(f, t, j, ctx):
    import casadi as ca
    pts = [ca.SX.zeros(3)]
    for i in range(ctx.pc.model.n):
        pts += [ctx.pivots[:, i], ctx.top[:, i]]
    tau = ctx.tau
    for x in t.points:
        xd = ca.DM(x)
        d2 = []
        for a, b in zip(pts[:-1], pts[1:]):
            d = b - a
            s = ca.fmin(ca.fmax(ca.dot(xd - a, d) / ca.dot(d, d), 0), 1)
            d2.append(ca.sumsqr(a + s * d - xd) / MM ** 2)
        d2 = ca.vertcat(*d2)
        mn = ca.mmin(d2)
        soft = mn - tau * ca.log(ca.sum1(ca.exp(-(d2 - mn) / tau)))
        f += t.weight * soft * MM ** 2 / ctx.tol ** 2
    return f


def _wrap(f, t, j, ctx):
    gap = ctx.gap()
    for jj, cands in ctx.pc.wrap_target_cand:
        if jj == j:
            for c in cands:
                f += t.weight * gap[c] ** 2 / ctx.tol ** 2
    return f


def _keepout(f, t, j, ctx):
    return f            # a constraint (gap >= margin), not a term


#: kind -> ``term(f, target, index, ctx) -> f + its term`` (``ctx``: the case's symbolic
#: kinematics: ``top``, ``lower``, ``rot``, ``pivots``, ``gap()``, scales ``tol``, ``dtol``).
OBJECTIVE_TERMS = {"point": _point, "direction": _direction, "touch": _touch,
                   "waypoints": _waypoints, "wrap": _wrap, "keepout": _keepout}


class _Kinematics:
    """The symbolic forward kinematics of one case in one scenario (for the terms)."""

    def __init__(self, pc, q, p, tol, dtol, tau):
        out = pc.model.forward(q, p)
        self.pivots, self.rot, self.lower, self.top = out[0], out[1], out[2], out[3]
        self.pc, self.q, self.p = pc, q, p
        self.tol, self.dtol, self.tau = tol, dtol, tau
        self._gap = None

    def gap(self):
        if self._gap is None:
            self._gap = self.pc.model.gaps(self.q, self.p)[0]
        return self._gap


# ----------------------------------------------------------------- the NLP
class EquilibriumNLP:
    """The casadi NLP over the chosen decisions and, per scenario and case, ``z = (q, T_d,
    λ)``.

    Parameters
    ----------
    cases : list of PreparedCase
    limits : NLPLimits
    objective : NLPObjective
    necks : NeckVariables, optional
        Without it the stiffness is the prepared robot's (fixed).
    lengths : LengthVariables, optional
    parameters : sequence of ParameterBlock
    scenarios : sequence of (n,) neck offsets in mm, optional
        Copies of every case with the necks moved (default: the nominal one only).
    robust : None, "expected" or "worst"
        "worst": minimise the largest scenario objective (an epigraph variable); otherwise
        their weighted mean (``weights``, default equal).
    residuals : callable, optional
        ``residuals(case_index, q, p, params) -> casadi vector``: further weighted residuals
        of a case (``q`` its equilibrium's coordinates, ``p`` its parameter vector with every
        block applied, ``params`` the parameter blocks' symbols by name) whose squares join
        the objective: a calibration's measured data.
    """

    def __init__(self, cases, *, limits: NLPLimits, objective: NLPObjective, necks=None,
                 lengths=None, parameters=(), scenarios=None, robust=None, weights=None,
                 residuals=None):
        import casadi as ca

        self.pcs = pcs = list(cases)
        n = pcs[0].model.n
        scenarios = [np.zeros(n)] if scenarios is None else list(scenarios)
        bend, tmax = limits.bend, limits.tension
        tol, dtol, tau = objective.tolerance, objective.direction_tolerance, \
            objective.softmin_tau
        X, lbx, ubx = [], [], []
        g_all, lbg, ubg = [], [], []
        off = 0
        # ---- necks (mm per group)
        self.groups = tuple(necks.groups) if necks is not None else ()
        ng = len(self.groups)
        G = np.zeros((n, ng))
        for gi, mods in enumerate(self.groups):
            G[list(mods), gi] = 1.0
        self.G, self.ng = G, ng
        self.neck_slice = slice(0, ng)
        xs = d_mm = None
        if necks is not None:
            xs = ca.SX.sym("d_mm", ng)
            d_mm = ca.mtimes(ca.DM(G), xs)
            X.append(xs)
            lbx.append(np.full(ng, necks.lo_mm))
            ubx.append(np.full(ng, necks.hi_mm))
            off += ng
        # ---- segment lengths (mm per module)
        self.len_slice, self.l0_mm, xl = None, None, None
        if lengths is not None:
            xl = ca.SX.sym("l_mm", n)
            X.append(xl)
            lbx.append(np.full(n, lengths.lo_mm))
            ubx.append(np.full(n, lengths.hi_mm))
            self.len_slice = slice(off, off + n)
            self.l0_mm = np.asarray(lengths.start_mm, float)
            com_frac = ca.DM(np.asarray(lengths.com_fraction, float))
            off += n
        # ---- further parameter blocks
        self.param_slices, self._param_start, psyms = {}, {}, []
        for blk in parameters:
            k = len(np.atleast_1d(blk.start))
            xp = ca.SX.sym(blk.name, k)
            X.append(xp)
            lbx.append(np.asarray(blk.lower, float).reshape(k))
            ubx.append(np.asarray(blk.upper, float).reshape(k))
            self.param_slices[blk.name] = slice(off, off + k)
            psyms.append((blk, xp))
            self._param_start[blk.name] = np.asarray(blk.start, float).reshape(k)
            off += k
        # ---- free loads per case: tensions (N), then pulls (mm)
        self.free_slices, self.pull_slices, tfs, pfs = [], [], [], []
        for ci, pc in enumerate(pcs):
            nf, npl = len(pc.free), len(pc.free_pulls)
            Tf = ca.SX.sym(f"Tf{ci}", nf)
            tfs.append(Tf)
            X.append(Tf)
            lbx.append(np.array([pc.case.free_tensions[nm][0] for nm in pc.free]))
            ubx.append(np.array([min(pc.case.free_tensions[nm][1], tmax) for nm in pc.free]))
            self.free_slices.append(slice(off, off + nf))
            off += nf
            Pf = ca.SX.sym(f"Pf{ci}", npl)
            pfs.append(Pf)
            if npl:
                X.append(Pf)
                lbx.append(np.array([pc.case.free_pulls[nm][0] / MM for nm in pc.free_pulls]))
                ubx.append(np.array([pc.case.free_pulls[nm][1] / MM for nm in pc.free_pulls]))
            self.pull_slices.append(slice(off, off + npl))
            off += npl
        # ---- per scenario and case: equilibrium, limits, contacts
        self.blocks = []        # (scenario, case, q slice, T_d slice, λ slice)
        terms_per_scen = []
        for si, delta_mm in enumerate(scenarios):
            terms = 0
            for ci, pc in enumerate(pcs):
                m = pc.model
                nq, nd, nc = m.q_size, pc.sysd["nd"], pc.sysd["nc"]
                z = ca.SX.sym(f"z{si}_{ci}", nq + nd + nc)
                X.append(z)
                lb = np.full(nq + nd + nc, -np.inf)
                ub = np.full(nq + nd + nc, np.inf)
                if m.spec.planar:
                    lb[:nq], ub[:nq] = -bend, bend
                lb[nq:nq + nd], ub[nq:nq + nd] = 0.0, tmax
                lb[nq + nd:], ub[nq + nd:] = 0.0, np.inf
                for c, _ in pc.keep_cand:
                    lb[nq + nd + c] = ub[nq + nd + c] = 0.0
                lbx.append(lb)
                ubx.append(ub)
                self.blocks.append((si, ci, slice(off, off + nq), slice(off + nq, off + nq + nd),
                                    slice(off + nq + nd, off + nq + nd + nc)))
                off += nq + nd + nc
                blocks = {}
                if necks is not None:
                    blocks["k_bend"] = necks.law.stiffness(
                        (d_mm + ca.DM(np.asarray(delta_mm))) * MM)
                T = ca.SX(ca.DM(pc.p[m.layout["tension"]]))
                if pc.free:
                    Tf = tfs[ci]
                    T = ca.vertcat(*[Tf[pc.free.index(nm)] if nm in pc.free else T[j]
                                     for j, nm in enumerate(pc.robot.tendon_names)])
                blocks["tension"] = T
                if pc.free_pulls:
                    P = ca.SX(ca.DM(pc.p[m.layout["pull"]]))
                    Pf = pfs[ci]
                    P = ca.vertcat(*[Pf[pc.free_pulls.index(nm)] * MM if nm in pc.free_pulls
                                     else P[j] for j, nm in enumerate(pc.robot.tendon_names)])
                    blocks["pull"] = P
                if xl is not None:
                    blocks["segment_length"] = xl * MM
                    blocks["com"] = com_frac * xl * MM
                for blk, xp in psyms:
                    blocks = blk.apply(blocks, pc, ci, xp)
                p = m.with_params(pc.p, **blocks)
                F, C, _, _ = pc.sysd["KKT"](z, p)
                q = z[:nq]
                g_all.append(F)
                lbg.append(np.zeros(nq))
                ubg.append(np.zeros(nq))
                if nd:
                    g_all.append(C[:nd])
                    lbg.append(np.zeros(nd))
                    ubg.append(np.zeros(nd))
                if nc:
                    gap = C[nd:]
                    lam = z[nq + nd:]
                    lo_g = np.zeros(nc)
                    for c, margin in pc.keep_cand:
                        lo_g[c] = keepout_bound(pc, c, margin)
                    g_all.append(gap)
                    lbg.append(lo_g)
                    ubg.append(np.full(nc, np.inf))
                    if pc.wrap_cand:
                        idx = pc.wrap_cand
                        g_all.append(lam[idx] * gap[idx])
                        lbg.append(np.full(len(idx), -np.inf))
                        ubg.append(np.full(len(idx), COMPLEMENTARITY))
                if not m.spec.planar:
                    for i in range(n):
                        g_all.append(q[2 * i] ** 2 + q[2 * i + 1] ** 2)
                        lbg.append([-np.inf])
                        ubg.append([bend ** 2])
                ctx = _Kinematics(pc, q, p, tol, dtol, tau)
                fc = 0
                for j, t in enumerate(pc.case.targets):
                    fc = OBJECTIVE_TERMS[t.kind](fc, t, j, ctx)
                if residuals is not None:
                    fc = fc + ca.sumsqr(residuals(ci, q, p, {b.name: xp for b, xp in psyms}))
                terms = terms + fc
            terms_per_scen.append(terms)
        self.scenario_terms = terms_per_scen
        if robust == "worst" and len(scenarios) > 1:
            t = ca.SX.sym("t")
            X.append(t)
            lbx.append([0.0])
            ubx.append([np.inf])
            for e in terms_per_scen:
                g_all.append(t - e)
                lbg.append([0.0])
                ubg.append([np.inf])
            f = t
        else:
            w = np.full(len(scenarios), 1.0 / len(scenarios)) if weights is None else \
                np.asarray(weights, float)
            f = sum(float(wi) * e for wi, e in zip(w, terms_per_scen))
        if xs is not None:
            f = f + REGULARISATION * ca.sumsqr(xs - ca.DM(necks.center_mm))
        if xl is not None:
            f = f + REGULARISATION * ca.sumsqr(xl - ca.DM(self.l0_mm))
        for blk, xp in psyms:
            if blk.penalty is not None:
                f = f + blk.penalty(xp)
        eps = objective.load_regularisation
        if eps > 0:
            for Tf, Pf in zip(tfs, pfs):
                f = f + eps * (ca.sumsqr(Tf) + ca.sumsqr(Pf))
        self.x = ca.vertcat(*X)
        self.lbx, self.ubx = np.concatenate(lbx), np.concatenate(ubx)
        self.g = ca.vertcat(*g_all)
        self.lbg = np.concatenate([np.ravel(v) for v in lbg])
        self.ubg = np.concatenate([np.ravel(v) for v in ubg])
        self.f = f
        self.nx = self.x.numel()
        self._solvers = {}

    # ------------------------------------------------------------------ solving
    def solver(self, max_iter=500):
        """The (cached) IPOPT solver of this NLP."""
        import casadi as ca

        if max_iter not in self._solvers:
            nlp = {"x": self.x, "f": self.f, "g": self.g}
            opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                    "ipopt.max_iter": max_iter, "ipopt.tol": 1e-10,
                    "ipopt.acceptable_tol": 1e-7, "ipopt.mu_strategy": "adaptive"}
            self._solvers[max_iter] = ca.nlpsol("equilibrium_nlp", "ipopt", nlp, opts)
        return self._solvers[max_iter]

    def solve(self, x0, lbx=None, ubx=None, max_iter=500) -> NLPSolution:
        """Solve from ``x0`` (clipped into the bounds); ``lbx``/``ubx`` override the bounds
        (e.g. to fix the necks)."""
        s = self.solver(max_iter=max_iter)
        lbx = self.lbx if lbx is None else lbx
        ubx = self.ubx if ubx is None else ubx
        x0 = np.clip(x0, lbx, ubx)
        r = s(x0=x0, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        st = s.stats()
        raise_if_interrupted(st)       # casadi returns Ctrl-C as a status: never a result
        return NLPSolution(np.asarray(r["x"]).ravel(), float(r["f"]),
                           bool(st.get("success", False)), str(st.get("return_status", "")),
                           int(st.get("iter_count", 0)))

    def x0(self, shapes, *, necks_mm=None, tensions=None, pulls_mm=None, params=None):
        """A start: the necks (mm per group), forward-solved shapes per case (or None), the
        free tensions (N) and pulls (mm) per case, parameter blocks by name."""
        x = np.zeros(self.nx)
        if necks_mm is not None:
            x[:self.ng] = necks_mm
        if self.len_slice is not None:
            x[self.len_slice] = self.l0_mm
        for name, sl in self.param_slices.items():
            x[sl] = (params or {}).get(name, self._param_start[name])
        for ci, sl in enumerate(self.free_slices):
            if tensions is not None:
                x[sl] = tensions[ci]
        for ci, sl in enumerate(self.pull_slices):
            if pulls_mm is not None and sl.stop > sl.start:
                x[sl] = pulls_mm[ci]
        for si, ci, sq, sd, sl in self.blocks:
            st = shapes[ci]
            if st is None:
                continue
            nq = sq.stop - sq.start
            if len(st.state) == (sl.stop - sq.start):
                x[sq.start:sl.stop] = st.state
            else:
                x[sq] = st.q[:nq]
        if self.nx > self.blocks[-1][4].stop:
            x[-1] = 1.0
        return x

    # ------------------------------------------------------------------ reading x
    def necks_mm(self, x) -> np.ndarray:
        """Neck per group, mm."""
        return np.asarray(x[self.neck_slice])

    def tensions(self, x) -> list:
        """Free tensions per case, N (arrays in ``PreparedCase.free`` order)."""
        return [x[sl] for sl in self.free_slices]

    def pulls_mm(self, x) -> list:
        """Free pulls per case, mm (arrays in ``PreparedCase.free_pulls`` order)."""
        return [x[sl] for sl in self.pull_slices]

    def params(self, x) -> dict:
        return {name: x[sl] for name, sl in self.param_slices.items()}

    def shape_state(self, x, case_index, scenario=0) -> np.ndarray:
        """The optimiser's ``z = (q, T_d, λ)`` of one case and scenario."""
        for si, ci, sq, sd, sl in self.blocks:
            if si == scenario and ci == case_index:
                return x[sq.start:sl.stop]
        raise IndexError(case_index)
