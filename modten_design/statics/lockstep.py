"""Newton in lockstep over a batch of load cases (the machinery of
:func:`~modten_design.statics.batch.solve_shapes`).

The system Function is mapped over blocks of :data:`CHUNK` cases (``Function.map``) and
evaluated through :mod:`modten_design.codegen.auto`.  Two paths:

* symmetric systems (force control, no contact, loads with a potential): one fused Function
  returns per case the residual, the Newton step and the tangent dz/dT, all in C, by a
  Cholesky factorisation of the symmetric Hessian written out in casadi (no pivoting is
  needed for a positive definite matrix; a case whose Hessian is not positive definite gets
  NaN and goes to the general path).  Python only sees (cases, unknowns) arrays;
* the general path: the active-set KKT rows of ``solve_shape`` with batched numpy LU.
"""
from __future__ import annotations

import threading

import numpy as np

from ..codegen import BufferedFunction
from ..codegen.native import chol_solve_sx
from ..codegen.parallel import run_parts, split, thread_count

__all__ = ["CHUNK", "SMALL_CHUNK", "BATCH_FLAGS", "MIN_STEP", "MAX_LOCKSTEP_ITER", "Mapped",
           "Lockstep", "cho_solve", "residual_only", "newton", "solve_lockstep", "seed_waves",
           "affine_starts", "fused_step", "FusedNewton"]

#: Cases per call of the mapped Functions (their compiled libraries are built for it); the
#: step with tangents serves the small first waves of warm starts, in smaller blocks.
CHUNK = 64
SMALL_CHUNK = 16
#: Smallest line-search step tried, and the Newton iterations, before a case is left to
#: ``solve_shape`` alone (continuation): a case that needs more rarely converges in lockstep.
MIN_STEP = 1e-4
MAX_LOCKSTEP_ITER = 25
#: Compiler flags of the batch libraries: native code (the disk cache keys it by the CPU),
#: rounding as on casadi's virtual machine (no fused multiply-adds).
BATCH_FLAGS = ("-O3", "-march=native", "-ffp-contract=off")

def _classify(F, dz, tol, last):
    """Which live cases stop now: (stop, done, general, residual max-norm).  ``done``:
    converged; ``general``: finite residual but no Newton step (the Hessian was not positive
    definite: the general path takes them); the rest stop when non-finite or on the last
    iteration."""
    nf = np.abs(F).max(axis=1)
    fin = np.isfinite(nf)
    done = fin & (nf <= tol)
    gen = fin & ~done & ~np.isfinite(dz).all(axis=1)
    return done | ~fin | gen | last, done, gen, nf


#: (id(evaluator), thread) -> (evaluator, its private twins' views), shared by the Mapped
#: of a structure across the batches one thread runs
_KEPT_TWINS: dict = {}


class Mapped:
    """A Function mapped over blocks of ``chunk`` cases (``fn = f.map(chunk)``), called with
    (b, k) arrays: the last block is padded with copies of the last case."""

    def __init__(self, call, fn, chunk=None):
        self.call, self.fn = call, fn
        self.chunk = n = chunk or CHUNK
        self.shapes = [(fn.size1_out(i), fn.size2_out(i) // n) for i in range(fn.n_out())]

    def __call__(self, *inputs, threads=1):
        """The outputs for the rows of ``inputs``; ``threads`` > 1 splits the blocks over
        threads when the evaluator is compiled (its twins release the interpreter lock)."""
        n = self.chunk
        b = len(inputs[0])
        pad = -b % n
        if pad:
            inputs = [np.concatenate([x, np.repeat(x[-1:], pad, axis=0)]) for x in inputs]
        if b + pad == n:
            res = self.call(*[np.ascontiguousarray(x).ravel() for x in inputs])
            return [r.T.reshape(n, cols, rows)[:b] for r, (rows, cols) in zip(res, self.shapes)]
        outs = [np.empty((b + pad, cols, rows)) for rows, cols in self.shapes]
        blocks = (b + pad) // n
        threaded = hasattr(self.call, "private") and not isinstance(self.call, BufferedFunction)
        parts = min(thread_count(threads, b), blocks) if threaded else 1
        calls = self._twins(parts)

        def work(k, first, last):
            call = calls[k]
            for s in range(first * n, last * n, n):
                res = call(*[np.ascontiguousarray(x[s:s + n]).ravel() for x in inputs])
                for o, r, (rows, cols) in zip(outs, res, self.shapes):
                    # (rows, cols·n) column-major blocks -> (n, cols, rows), one copy
                    o[s:s + n] = r.T.reshape(n, cols, rows)
        run_parts(work, split(blocks, parts))
        return [o[:b] for o in outs]

    def _twins(self, k):
        """k evaluations for the parts of a call: zero-copy ``views`` of private twins
        (each thread its own buffers; the outputs are copied out at once), or the shared
        evaluator itself where it has none."""
        twins = self.__dict__.get("_twin_list")
        if twins is None:
            private = getattr(self.call, "private", None)
            if private is None:
                twins = [self.call]
            else:       # kept per evaluator and calling thread: batch after batch of a
                # structure makes no new twins, and batches in two threads share none
                key = (id(self.call), threading.get_ident())
                kept = _KEPT_TWINS.get(key)
                if kept is None or kept[0] is not self.call:
                    if len(_KEPT_TWINS) > 64:
                        _KEPT_TWINS.clear()
                    kept = _KEPT_TWINS[key] = (self.call, [])
                twins = kept[1]
            self._twin_list = twins
        while len(twins) < k:
            twins.append(self.call.private().views)
        return twins


class Lockstep:
    """The active-set KKT rows of :func:`~modten_design.statics.solve_shape`, for many
    cases at once."""

    def __init__(self, call, nq, nz, sc, symmetric):
        self.call, self.nq, self.nz, self.sc, self.symmetric = call, nq, nz, sc, symmetric

    def eval(self, Z, P, A):
        """Z (b, nz), P (b, np), A (b, nz - nq) active -> (Fs (b, nz), J (b, nz, nz),
        C (b, nz - nq))."""
        F, C, JF, JC = self.call(Z, P)
        nq, nz = self.nq, self.nz
        F = F[:, 0, :]
        if nz == nq:
            return F, JF.transpose(0, 2, 1), None
        C = C[:, 0, :]
        JF = JF.transpose(0, 2, 1)
        JC = JC.transpose(0, 2, 1)
        rows = np.where(A, self.sc * C, Z[:, nq:])
        Fs = np.concatenate([F, rows], axis=1)
        JCd = JC * self.sc[None, :, None]
        eye = np.eye(nz - nq)
        JCd = np.where(A[:, :, None], JCd, np.concatenate(
            [np.zeros((nz - nq, nq)), eye], axis=1)[None])
        return Fs, np.concatenate([JF, JCd], axis=1), C

    def step(self, J, Fs):
        """Newton steps dz with J dz = −Fs for every case (b, nz)."""
        if self.symmetric:
            try:
                Lc = np.linalg.cholesky(J)
                return -cho_solve(Lc, Fs)
            except np.linalg.LinAlgError:
                pass
        try:
            return np.linalg.solve(J, -Fs[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            out = np.empty_like(Fs)
            for k in range(len(Fs)):
                out[k] = np.linalg.lstsq(J[k], -Fs[k], rcond=None)[0]
            return out


def cho_solve(L, b):
    """x with L Lᵀ x = b for every case: L (b, n, n) lower, b (b, n)."""
    n = b.shape[1]
    y = np.empty_like(b)
    for i in range(n):
        y[:, i] = (b[:, i] - np.einsum("kj,kj->k", L[:, i, :i], y[:, :i])) / L[:, i, i]
    x = np.empty_like(b)
    for i in range(n - 1, -1, -1):
        x[:, i] = (y[:, i] - np.einsum("kj,kj->k", L[:, i + 1:, i], x[:, i + 1:])) / L[:, i, i]
    return x


def newton(sys_, Z, P, A, idx, tol, max_iter, max_step):
    """Damped Newton in lockstep on cases ``idx``; returns (ok (b,), its (b,), res (b,),
    C (b, nc) at the last point).  Z is updated in place."""
    nq = sys_.nq
    b = len(idx)
    its = np.zeros(b, int)
    res = np.full(b, np.inf)
    ok = np.zeros(b, bool)
    Cout = np.zeros((b, sys_.nz - nq))
    live = np.arange(b)
    z, p, a = Z[idx], P[idx], A[idx]
    Fs, J, C = sys_.eval(z, p, a)
    for it in range(max_iter + 1):
        nf = np.abs(Fs).max(axis=1) if Fs.shape[1] else np.zeros(len(live))
        fin = np.isfinite(nf)
        done = fin & (nf <= tol)
        stop = done | ~fin | (it == max_iter)
        if stop.any():
            g = live[stop]
            ok[g], res[g], its[g] = done[stop], nf[stop], it
            Z[idx[g]] = z[stop]
            if C is not None:
                Cout[g] = C[stop]
            keep = ~stop
            live, z, p, a, Fs, J = live[keep], z[keep], p[keep], a[keep], Fs[keep], J[keep]
            C = C[keep] if C is not None else None
        if not len(live):
            break
        dz = sys_.step(J, Fs)
        big = np.abs(dz[:, :nq]).max(axis=1) if nq else np.zeros(len(live))
        dz *= np.minimum(1.0, max_step / np.maximum(big, 1e-300))[:, None]
        phi = (Fs * Fs).sum(axis=1)
        zt = z + dz                         # the full step first, for every case
        Ft, Jt, Ct = sys_.eval(zt, p, a)
        phit = (Ft * Ft).sum(axis=1)
        acc = np.isfinite(phit) & (phit <= (1.0 - 1e-4) * phi)
        failed = np.zeros(len(live), bool)
        if acc.all():                       # the usual case: no copies
            zn, Fn, Jn, Cn = zt, Ft, Jt, Ct
        else:
            zn, Fn, Jn, Cn = zt, Ft, Jt, Ct
            pend = np.nonzero(~acc)[0]
            t = np.full(len(pend), 0.5)
            while len(pend):
                zt = z[pend] + t[:, None] * dz[pend]
                Ft, Jt, Ct = sys_.eval(zt, p[pend], a[pend])
                phit = (Ft * Ft).sum(axis=1)
                acc = np.isfinite(phit) & (phit <= (1.0 - 1e-4 * t) * phi[pend])
                g = pend[acc]
                zn[g], Fn[g], Jn[g] = zt[acc], Ft[acc], Jt[acc]
                if Cn is not None:
                    Cn[g] = Ct[acc]
                pend, t = pend[~acc], 0.5 * t[~acc]
                small = t < MIN_STEP
                failed[pend[small]] = True
                pend, t = pend[~small], t[~small]
        if failed.any():                    # line search stuck: not converged
            g = live[failed]
            nf = np.abs(Fs[failed]).max(axis=1)
            ok[g], res[g], its[g] = False, nf, it + 1
            Z[idx[g]] = z[failed]
            keep = ~failed
            live, zn, p, a, Fn, Jn = live[keep], zn[keep], p[keep], a[keep], Fn[keep], Jn[keep]
            Cn = Cn[keep] if Cn is not None else None
        z, Fs, J, C = zn, Fn, Jn, Cn
    return ok, its, res, Cout


def solve_lockstep(sys_, Z, P, A, idx, tol, max_iter, max_step):
    """The active-set loop of solve_shape around :func:`_newton`, in lockstep: (ok, its,
    res) per case of ``idx``; Z, A updated in place."""
    nq = sys_.nq
    b = len(idx)
    ok_all = np.zeros(b, bool)
    its_all = np.zeros(b, int)
    res_all = np.full(b, np.inf)
    todo = np.arange(b)
    for _ in range(40):
        if not len(todo):
            break
        ok, its, res, C = newton(sys_, Z, P, A, idx[todo], tol, max_iter, max_step)
        its_all[todo] += its
        res_all[todo] = res
        if sys_.nz == nq:
            ok_all[todo] = ok
            break
        cases = idx[todo]
        mult = Z[cases, nq:]
        act = A[cases]
        release = act & (mult < -1e-10)
        add = ~act & (C < -1e-11)
        changed = ok & (release.any(axis=1) | add.any(axis=1))
        ok_all[todo] = ok & ~changed
        g = cases[changed]
        A[g] = (act[changed] & ~release[changed]) | add[changed]
        zc = Z[g]
        zc[:, nq:][~A[g]] = 0.0
        Z[g] = zc
        todo = todo[changed]
    return ok_all, its_all, res_all


def seed_waves(X, first=16, factor=4, neighbours=1):
    """Order of warm starts: (cases, nearest solved case or −1) per wave.  ``X`` (B, d): the
    cases' loads scaled to unit range.  The first wave (cold) is spread over the load space
    (farthest-point sampling from the lightest case), each later wave ``factor`` times larger
    (a fixed pseudo-random draw), the last all the rest.  ``neighbours`` k > 1: the k
    nearest solved cases, nearest first, as (cases, k) arrays (−1 where there is none)."""
    k = neighbours
    B = len(X)
    if B <= 2 * first:
        none = np.full(B, -1) if k == 1 else np.full((B, k), -1)
        return [(np.arange(B), none)]
    seeds = [int(np.argmin(np.abs(X).sum(axis=1)))]
    diff = X - X[seeds[0]]
    d2 = np.einsum("ij,ij->i", diff, diff)
    for _ in range(first - 1):
        far = int(np.argmax(d2))
        seeds.append(far)
        np.subtract(X, X[far], out=diff)
        np.minimum(d2, np.einsum("ij,ij->i", diff, diff), out=d2)
    seeds = np.array(seeds)
    free = np.ones(B, bool)
    free[seeds] = False
    rest = np.nonzero(free)[0]
    # a fixed pseudo-random order (Knuth's multiplicative hash: no generator to seed)
    rest = rest[np.argsort((rest.astype(np.uint64) * np.uint64(2654435761)) %
                           np.uint64(1 << 32), kind="stable")]
    levels, start, size = [seeds], 0, first * (factor - 1)
    while start + size < len(rest) // 2:
        levels.append(rest[start:start + size])
        start += size
        size *= factor
    levels.append(rest[start:])
    waves = [(seeds, np.full(len(seeds), -1) if k == 1 else np.full((len(seeds), k), -1))]
    solved = seeds
    from scipy.spatial import cKDTree
    for lev in levels[1:]:
        near = cKDTree(X[solved]).query(X[lev], k=min(k, len(solved)))[1]
        near = solved[near]
        if k > 1 and near.ndim == 1:
            near = near[:, None]
        if k > 1 and near.shape[1] < k:
            near = np.concatenate([near, np.full((len(lev), k - near.shape[1]), -1)], axis=1)
        waves.append((lev, near))
        solved = np.concatenate([solved, lev])
    return waves


def affine_starts(X, Z, ok, idx, nb):
    """Starts for the cases ``idx`` from their solved neighbours ``nb`` ((b, d + 1) indices
    into X, Z, nearest first, from :func:`seed_waves` with ``k = d + 1``): the affine map
    z(x) = z₀ + A (x − x₀) through the neighbours, evaluated at the case, a predictor whose
    error is second order in the distance (as a tangent's) without any derivative.  Where
    a neighbour did not converge (``ok`` False), the neighbours do not span the load space
    (X (B, d), scaled) or the case lies far outside them, the nearest converged one's z;
    zeros where none converged."""
    d = X.shape[1]
    b = len(idx)
    start = np.zeros((b, Z.shape[1]))
    okn = (nb >= 0) & ok[np.maximum(nb, 0)]
    first = np.argmax(okn, axis=1)
    has = okn.any(axis=1)
    near = nb[np.arange(b), first]
    start[has] = Z[near[has]]
    full = okn.all(axis=1) if nb.shape[1] == d + 1 and d else np.zeros(b, bool)
    if not full.any():
        return start
    g = np.nonzero(full)[0]
    n0 = nb[g, 0]
    dX = X[nb[g, 1:]] - X[n0][:, None, :]            # (g, d, d): rows = neighbours
    h = X[idx[g]] - X[n0]                            # (g, d)
    if d == 2:                      # the common case (two tendons varied): closed form
        a, b_, c, e = dX[:, 0, 0], dX[:, 0, 1], dX[:, 1, 0], dX[:, 1, 1]
        det = a * e - b_ * c
        span = np.hypot(a, b_) * np.hypot(c, e)
    else:
        det = np.linalg.det(dX)
        span = np.prod(np.linalg.norm(dX, axis=2), axis=1)
    well = np.abs(det) > 1e-3 * np.maximum(span, 1e-300)     # not (nearly) collinear
    g, dX, h, n0, det = g[well], dX[well], h[well], n0[well], det[well]
    if not len(g):
        return start
    # z = z₀ + wᵀ ΔZ with ΔXᵀ w = h
    if d == 2:
        a, b_, c, e = dX[:, 0, 0], dX[:, 0, 1], dX[:, 1, 0], dX[:, 1, 1]
        w = np.column_stack([(e * h[:, 0] - c * h[:, 1]) / det,
                             (a * h[:, 1] - b_ * h[:, 0]) / det])
    else:
        w = np.linalg.solve(np.transpose(dX, (0, 2, 1)), h[:, :, None])[:, :, 0]
    inside = np.abs(w).sum(axis=1) <= 3.0            # no far extrapolation
    g, w, n0 = g[inside], w[inside], n0[inside]
    dZ = Z[nb[g, 1:]] - Z[n0][:, None, :]
    start[g] = Z[n0] + np.einsum("bk,bkn->bn", w, dZ)
    return start


# =========================================================================== fused path
def fused_step(kkt, tension, tangent=True):
    """casadi Function ``step(z, p) -> (F, dz, S)`` of a force-controlled system without
    constraints: residual, Newton step −J⁻¹F and tangent S = dz/dT = −J⁻¹ ∂F/∂T (tension
    block ``tension``, a slice of p; without ``tangent`` S is a 1×1 zero and the step
    costs a quarter less).  None when the system is not an SX Function."""
    import casadi as ca
    try:
        z, p = ca.SX.sym("z", kkt.size1_in(0)), ca.SX.sym("p", kkt.size1_in(1))
        F, _, J, _ = kkt(z, p)
    except Exception:        # noqa: BLE001  an MX system: the general path
        return None
    if not tangent:
        X = chol_solve_sx(0.5 * (J + J.T), F)
        return ca.Function("KKTstep0", [z, p], [F, -X[:, 0], ca.SX.zeros(1, 1)],
                           {"cse": True})
    G = ca.jacobian(F, p[tension])
    X = chol_solve_sx(0.5 * (J + J.T), ca.horzcat(F, G))
    return ca.Function("KKTstep", [z, p], [F, -X[:, 0], -X[:, 1:]], {"cse": True})


def residual_only(kkt):
    """casadi Function ``res(z, p) -> F`` (the residual alone: trial points of the line
    search are checked at a sixth of the cost of a step)."""
    import casadi as ca
    z, p = ca.SX.sym("z", kkt.size1_in(0)), ca.SX.sym("p", kkt.size1_in(1))
    return ca.Function("KKTres", [z, p], [kkt(z, p)[0]], {"cse": True})


class FusedNewton:
    """Lockstep damped Newton of symmetric systems on the fused step Function; with
    ``check`` (the residual alone) trial points are judged on the residual, and the step is
    evaluated only where one is still needed."""

    def __init__(self, call, nq, check=None):
        self.call, self.nq, self.check = call, nq, check

    def _trial(self, zt, p, tangent):
        """(F, dz, S) at zt; dz and S NaN where only the residual was evaluated."""
        if tangent or self.check is None:
            F, dz, S = self.call(zt, p)
            return F[:, 0, :], dz[:, 0, :], S
        F = self.check(zt, p)[0][:, 0, :]
        return F, None, None

    def run(self, Z, P, idx, tol, max_iter, max_step, tangent=True):
        """Cases ``idx`` from Z: (ok, its, res, general, S) per case; Z updated in place.
        ``general``: the Hessian was not positive definite on the way (general path).
        ``tangent``: S is wanted at the solutions (else zeros; cheaper)."""
        if not tangent and self.check is not None:
            return self._run_checked(Z, P, idx, tol, max_iter, max_step)
        b = len(idx)
        ok = np.zeros(b, bool)
        general = np.zeros(b, bool)
        its = np.zeros(b, int)
        res = np.full(b, np.inf)
        live = np.arange(b)
        z, p = Z[idx], P[idx]
        F, dz, S = self.call(z, p)
        F, dz = F[:, 0, :], dz[:, 0, :]
        S_out = np.zeros((b,) + S.shape[1:])
        for it in range(max_iter + 1):
            stop, done, gen, nf = _classify(F, dz, tol, it == max_iter)
            if stop.any():
                g = live[stop]
                ok[g], res[g], its[g], general[g] = done[stop], nf[stop], it, gen[stop]
                Z[idx[g]] = z[stop]
                S_out[g] = S[stop]
                keep = ~stop
                live, z, p, F, dz, S = live[keep], z[keep], p[keep], F[keep], dz[keep], S[keep]
            if not len(live):
                break
            big = np.abs(dz).max(axis=1)
            dz = dz * np.minimum(1.0, max_step / np.maximum(big, 1e-300))[:, None]
            phi = (F * F).sum(axis=1)
            zt = z + dz
            Ft, dzt, St = self.call(zt, p)
            Ft, dzt = Ft[:, 0, :], dzt[:, 0, :]
            phit = (Ft * Ft).sum(axis=1)
            acc = np.isfinite(phit) & (phit <= (1.0 - 1e-4) * phi)
            failed = np.zeros(len(live), bool)
            if not acc.all():
                pend = np.nonzero(~acc)[0]
                t = np.full(len(pend), 0.5)
                while len(pend):
                    zp = z[pend] + t[:, None] * dz[pend]
                    Fp, dzp, Sp = self.call(zp, p[pend])
                    Fp, dzp = Fp[:, 0, :], dzp[:, 0, :]
                    php = (Fp * Fp).sum(axis=1)
                    a = np.isfinite(php) & (php <= (1.0 - 1e-4 * t) * phi[pend])
                    g = pend[a]
                    zt[g], Ft[g], dzt[g], St[g] = zp[a], Fp[a], dzp[a], Sp[a]
                    pend, t = pend[~a], 0.5 * t[~a]
                    small = t < MIN_STEP
                    failed[pend[small]] = True
                    pend, t = pend[~small], t[~small]
            if failed.any():
                g = live[failed]
                ok[g], res[g], its[g] = False, np.abs(F[failed]).max(axis=1), it + 1
                Z[idx[g]] = z[failed]
                keep = ~failed
                live, zt, p, Ft, dzt, St = (live[keep], zt[keep], p[keep], Ft[keep],
                                            dzt[keep], St[keep])
            z, F, dz, S = zt, Ft, dzt, St
        return ok, its, res, general, S_out

    def _run_checked(self, Z, P, idx, tol, max_iter, max_step):
        """:meth:`run` without tangents: trial points by the residual alone."""
        b = len(idx)
        ok = np.zeros(b, bool)
        general = np.zeros(b, bool)
        its = np.zeros(b, int)
        res = np.full(b, np.inf)
        z, p = Z[idx], P[idx]
        F, dz, S = self.call(z, p)
        F, dz = F[:, 0, :], dz[:, 0, :]
        S_out = np.zeros((b,) + S.shape[1:])
        live = np.arange(b)
        for it in range(max_iter + 1):
            stop, done, gen, nf = _classify(F, dz, tol, it == max_iter)
            if stop.any():
                g = live[stop]
                ok[g], res[g], its[g], general[g] = done[stop], nf[stop], it, gen[stop]
                Z[idx[g]] = z[stop]
                keep = ~stop
                live, z, p, F, dz = live[keep], z[keep], p[keep], F[keep], dz[keep]
            if not len(live):
                break
            big = np.abs(dz).max(axis=1)
            dz = dz * np.minimum(1.0, max_step / np.maximum(big, 1e-300))[:, None]
            phi = (F * F).sum(axis=1)
            zn, Fn = z.copy(), F.copy()
            pend = np.arange(len(live))
            t = np.ones(len(live))
            failed = np.zeros(len(live), bool)
            while len(pend):
                zt = z[pend] + t[:, None] * dz[pend]
                Ft = self.check(zt, p[pend])[0][:, 0, :]
                pht = (Ft * Ft).sum(axis=1)
                a = np.isfinite(pht) & (pht <= (1.0 - 1e-4 * t) * phi[pend])
                g = pend[a]
                zn[g], Fn[g] = zt[a], Ft[a]
                pend, t = pend[~a], 0.5 * t[~a]
                small = t < MIN_STEP
                failed[pend[small]] = True
                pend, t = pend[~small], t[~small]
            if failed.any():
                g = live[failed]
                ok[g], res[g], its[g] = False, np.abs(F[failed]).max(axis=1), it + 1
                Z[idx[g]] = z[failed]
            # accepted points: converged ones are done at the next pass; the others need
            # their step (the full evaluation)
            need = ~failed & (np.abs(Fn).max(axis=1) > tol)
            dzn = np.full_like(zn, np.nan)
            dzn[~failed & ~need] = 0.0
            if need.any():
                Fs_, dzs, _ = self.call(zn[need], p[need])
                Fn[need], dzn[need] = Fs_[:, 0, :], dzs[:, 0, :]
            keep = ~failed
            live, z, p, F, dz = live[keep], zn[keep], p[keep], Fn[keep], dzn[keep]
        return ok, its, res, general, S_out
