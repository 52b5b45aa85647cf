"""Damped Newton with an active set for the static equilibrium, on a dense or a banded
linear system.

The unknowns are ``z = [q; T_d; λ]`` (coordinates, tensions of displacement-controlled
tendons, contact forces).  An active constraint's row is its value (slack or gap, scaled to
N), an inactive one's row pins its multiplier at 0; the active set changes until tension,
contact force, slack and gap all have their signs (tension · slack = 0, force · gap = 0).

Dense: LU of the full Jacobian (LAPACK ``dgesv``: ~2 µs at n = 20 against ~15 µs for
``np.linalg.solve``, whose Python-level checks dominate small systems).

Banded, for long chains without constraints: the Jacobian of a chain has blocks
J[j, k] = −B_jᵀ U_k (j < k) and −L_jᵀ B_k (j > k) around its diagonal blocks D_j
(:meth:`~modten_design.physics.Model.chain_system`): semiseparable.  With the sums
y_j = Σ_{k>j} U_k x_k and w_j = Σ_{k<j} B_k x_k as extra unknowns, J x = b becomes the
block-tridiagonal system

    w_j − w_{j−1} − B_{j−1} x_{j−1} = 0,   D_j x_j − B_jᵀ y_j − L_jᵀ w_j = b_j,
    y_j − y_{j+1} − U_{j+1} x_{j+1} = 0,

of bandwidth about dof + 6, solved by banded LU (LAPACK ``dgbsv``) in O(n) operations.
"""
from __future__ import annotations

import math
import threading

import numpy as np

__all__ = ["solve_dense", "is_positive_definite", "DenseSystem", "BandedSystem", "Final",
           "newton", "solve_active", "chain_to_dense"]

_LAPACK = []
_LOCAL = threading.local()          # per thread: private twins of the evaluators
_max, _abs = np.maximum.reduce, np.abs         # no Python wrapper around the reductions


def _lapack():
    """(dgesv, dpotrf, dgbsv) from scipy's LAPACK wrappers, imported on first use."""
    if not _LAPACK:
        from scipy.linalg.lapack import dgbsv, dgesv, dpotrf
        _LAPACK.extend((dgesv, dpotrf, dgbsv))
    return _LAPACK


def solve_dense(J, b):
    """x with J x = b (LU with partial pivoting); least squares if J is singular.  ``b`` is
    overwritten (callers pass a fresh array)."""
    _, _, x, info = (_LAPACK or _lapack())[0](J, b, 0, 1)   # overwrite_a=0, overwrite_b=1
    if info == 0:
        return x
    return np.linalg.lstsq(J, b, rcond=None)[0]


def is_positive_definite(Hs) -> bool:
    """Hs (symmetric) positive definite beyond round-off: Cholesky of Hs − 1e-10 s I
    succeeds, s the largest |diagonal| entry."""
    scale = max(1e-300, float(np.abs(Hs.diagonal()).max()))
    A = Hs.copy()
    A.flat[::len(A) + 1] -= 1e-10 * scale
    # numpy's LAPACK (dpotrf, the lower triangle): a light command judging one shape's
    # stability need not import scipy.linalg (~0.3 s)
    try:
        np.linalg.cholesky(A)
    except np.linalg.LinAlgError:
        return False
    return True


class Final:
    """The Newton system's last evaluation at the solution (for the shape's stability)."""

    __slots__ = ("J", "gens", "C", "JC", "dof", "again")

    def __init__(self, J=None, C=None, JC=None, gens=None, dof=0, again=None):
        self.J, self.C, self.JC, self.gens, self.dof = J, C, JC, gens, dof
        self.again = again

    def dense_jacobian(self) -> np.ndarray:
        if self.J is None and self.again is not None:
            call, z, p = self.again
            self.J = np.array(call(z, p)[2])
        elif self.J is None:
            self.J = chain_to_dense(*self.gens, self.dof)
        return self.J


def private_views(call):
    """``call``'s zero-copy evaluation for this thread, ``[call, views, loaded p]``: the
    ``views`` of a private twin with buffers of its own
    (:meth:`~modten_design.codegen.CompiledFunction.private`), or ``call`` itself for an
    evaluator without one.  The outputs are valid until the twin's next call, so a solve
    copies what it keeps (:meth:`DenseSystem.final`)."""
    twins = getattr(_LOCAL, "twins", None)
    if twins is None:
        twins = _LOCAL.twins = {}
    entry = twins.get(id(call))
    if entry is None or entry[0] is not call:
        twin = call.private() if hasattr(call, "private") else None
        # [1]: the evaluation; [2]: the parameters its buffer holds (None: not known)
        entry = twins[id(call)] = [call, call if twin is None else twin.views, None]
    return entry


class DenseSystem:
    """The KKT Function ``(z, p) -> (F, C, J_F, J_C)`` of a model with an active set."""

    banded = False

    def __init__(self, call, nq, nz, sc):
        self.call, self.nq, self.nz, self.sc = call, nq, nz, sc
        self._twin = private_views(call)

    def eval(self, z, p, active):
        """(rows, Jacobian, constraint values C, raw J_C); views of the evaluator's
        buffers, valid until the next evaluation."""
        twin = self._twin
        if p is twin[2]:
            F, C, JF, JC = twin[1](z, None)        # the parameters are loaded already
        else:
            F, C, JF, JC = twin[1](z, p)
            if twin[0] is not twin[1]:             # a twin keeps its inputs
                twin[2] = p
        F = F.ravel()
        nq = self.nq
        if self.nz == nq:
            return F, JF, None, None
        C = C.ravel()
        rows = np.where(active, self.sc * C, z[nq:])
        Fs = np.concatenate([F, rows])
        J = np.empty((self.nz, self.nz))
        J[:nq] = JF
        JCd = JC * self.sc[:, None]
        inact = ~active
        JCd[inact] = 0.0
        k = np.nonzero(inact)[0]
        JCd[k, nq + k] = 1.0
        J[nq:] = JCd
        return Fs, J, C, JC

    solve = staticmethod(solve_dense)

    def final(self, ev, z=None, p=None) -> Final:
        """The last evaluation, copied out of the evaluator's buffers; without constraints
        only ``z`` and ``p`` are kept and the Jacobian is evaluated again if asked for (the
        stability test: most solves never need it)."""
        if self.nz == self.nq and z is not None:
            return Final(again=(self.call, z, p))
        copy = lambda a: None if a is None else np.array(a)  # noqa: E731
        return Final(J=np.array(ev[1]), C=copy(ev[2]), JC=copy(ev[3]))


class BandedSystem:
    """The chain Function ``(q, p) -> (F, D, B, U, L)`` (no constraints), solved banded."""

    banded = True

    def __init__(self, call, n, dof):
        self.call, self.nq, self.nz = call, n * dof, n * dof
        self._views = private_views(call)[1] if call is not None else None
        self.n, self.dof = n, dof
        self._diag_cols = np.arange(n * dof)
        self._diag_rows = self._diag_cols % dof
        s = dof + 6
        self.N = N = n * s
        w0 = np.arange(n)[:, None] * s                 # first row of block j
        wr = w0 + np.arange(3)                         # (n, 3) w rows
        xr = w0 + 3 + np.arange(dof)                   # (n, dof) x rows
        yr = w0 + 3 + dof + np.arange(3)               # (n, 3) y rows
        self.x_rows = xr.ravel()
        # constant entries: identities on w and y, −1 to the neighbours' w and y
        const = [(wr.ravel(), wr.ravel(), 1.0), (yr.ravel(), yr.ravel(), 1.0),
                 (wr[1:].ravel(), wr[:-1].ravel(), -1.0), (yr[:-1].ravel(), yr[1:].ravel(), -1.0)]
        # variable entries, in the order of the generators' arrays (3, n, dof) / (dof, n, dof)
        ii3, kk3 = np.meshgrid(np.arange(3), np.arange(dof), indexing="ij")   # (3, dof)
        jj = np.arange(n)[None, :, None]
        a3 = ii3[:, None, :]                 # (3, 1, dof) row-in-3 index
        b3 = kk3[:, None, :]                 # (3, 1, dof) column-in-dof index
        # −B_{j−1} at (w_j, x_{j−1}): j = 1..n−1, source B[:, j−1]
        rB1 = (jj[:, :-1] + 1) * s + a3
        cB1 = jj[:, :-1] * s + 3 + b3
        # −B_jᵀ at (x_j, y_j): entry (row x_j[b], col y_j[a]) = −B[a, j, b]
        rB2 = jj * s + 3 + b3
        cB2 = jj * s + 3 + dof + a3
        # −L_jᵀ at (x_j, w_j): (row x_j[b], col w_j[a]) = −L[a, j, b]
        rL = jj * s + 3 + b3
        cL = jj * s + a3
        # −U_{j+1} at (y_j, x_{j+1}): j = 0..n−2, source U[:, j+1]
        rU = jj[:, 1:] * s - s + 3 + dof + a3
        cU = jj[:, 1:] * s + 3 + b3
        # D_j at (x_j, x_j): D[r, j, c] -> (x_j[r], x_j[c])
        rr, cc = np.meshgrid(np.arange(dof), np.arange(dof), indexing="ij")
        rD = jj * s + 3 + rr[:, None, :]
        cD = jj * s + 3 + cc[:, None, :]
        rows = [r for r, _, _ in const] + [rB1, rB2, rL, rU, rD]
        cols = [c for _, c, _ in const] + [cB1, cB2, cL, cU, cD]
        allr = np.concatenate([np.ravel(r) for r in rows])
        allc = np.concatenate([np.ravel(c) for c in cols])
        self.kl = kl = int(max(1, (allr - allc).max()))
        self.ku = ku = int(max(1, (allc - allr).max()))
        self.ldab = ldab = 2 * kl + ku + 1
        # storage: abT (N, ldab) C-ordered = ab (ldab, N) in Fortran order; A[i, j] sits at
        # ab[kl + ku + i − j, j]
        flat = lambda r, c: (np.asarray(c) * ldab + kl + ku + np.asarray(r) - np.asarray(c))  # noqa: E731
        self._template = np.zeros((N, ldab))
        for r, c, v in const:
            self._template.flat[flat(r, c).ravel()] = v
        self._iB1, self._iB2 = flat(rB1, cB1), flat(rB2, cB2)
        self._iL, self._iU, self._iD = flat(rL, cL), flat(rU, cU), flat(rD, cD)

    def eval(self, z, p, active):
        F, D, B, U, L = self._views(z, p)
        return F.ravel(), (D, B, U, L), None, None

    def merit_weights(self, gens):
        """Row weights of the line search's merit ½‖w∘F‖²: the inverse diagonal of the
        Jacobian.  Why: a long chain's rows differ in scale by orders of magnitude (a base
        joint carries the moment of every link above it), and the plain ½‖F‖² then halves
        good Newton steps again and again (a 100-link rod with twist from straight: 16
        steps and 38 evaluations plain, 11 and 15 weighted).  The Newton step is a descent
        direction for any such fixed weighting, so Armijo's test holds as before."""
        D = gens[0]
        d = np.abs(D[self._diag_rows, self._diag_cols])
        return 1.0 / np.maximum(d, 1e-12 * max(float(d.max()), 1e-300))

    def solve(self, gens, b):
        D, B, U, L = gens
        n, dof = self.n, self.dof
        ab = self._template.copy()
        B3 = B.reshape(3, n, dof)
        ab.flat[self._iB1] = -B3[:, :-1]
        ab.flat[self._iB2] = -B3
        ab.flat[self._iL] = -L.reshape(3, n, dof)
        ab.flat[self._iU] = -U.reshape(3, n, dof)[:, 1:]
        ab.flat[self._iD] = D.reshape(dof, n, dof)
        rhs = np.zeros(self.N)
        rhs[self.x_rows] = b
        _, _, x, info = _lapack()[2](self.kl, self.ku, ab.T, rhs, overwrite_ab=1,
                                     overwrite_b=1)
        if info != 0:                   # singular: least squares on the dense form
            return np.linalg.lstsq(chain_to_dense(D, B, U, L, dof), b, rcond=None)[0]
        return x[self.x_rows]

    def final(self, ev, z=None, p=None) -> Final:
        return Final(gens=tuple(np.array(g) for g in ev[1]), dof=self.dof)


def chain_to_dense(D, B, U, L, dof) -> np.ndarray:
    """The dense Jacobian from :meth:`~modten_design.physics.Model.chain_system`'s
    generators (for the stability test of a long chain: O(n²), only when asked)."""
    nq = B.shape[1]
    n = nq // dof
    blk = np.arange(nq) // dof
    upper = -(B.T @ U)                  # (j, k) = −B_jᵀ U_k
    lower = -(L.T @ B)                  # (j, k) = −L_jᵀ B_k
    J = np.where(blk[:, None] < blk[None, :], upper, lower)
    for j in range(n):
        s = slice(dof * j, dof * (j + 1))
        J[s, s] = D[:, s]
    return J


def newton(system, z, p, active, tol, max_iter, max_step, ev=None):
    """Damped Newton for one active set: a backtracking line search on ½‖F‖² (weighted rows
    where the system says so: :meth:`BandedSystem.merit_weights`), steps bounded to
    ``max_step`` rad in q.  Returns (z, iterations, residual, ok, last evaluation)."""
    nq = system.nq
    free = nq == system.nz
    evaluate, solve = system.eval, system.solve
    weights = getattr(system, "merit_weights", None)
    if ev is None:
        ev = evaluate(z, p, active)
    Fs = ev[0]
    # ‖F‖∞ ≤ tol needs F·F ≤ n tol²: the max-norm is taken only when it may pass (one dot
    # product per step otherwise), so the test is exactly ‖F‖∞ ≤ tol
    gate = Fs.size * tol * tol
    phi = float(Fs @ Fs)
    for it in range(max_iter):
        if phi <= gate:
            nf = float(_max(_abs(Fs)))
            if nf <= tol:
                return z, it, nf, True, ev
        elif not math.isfinite(phi):
            nf = float(_max(_abs(Fs)))
            if not math.isfinite(nf):
                return z, it, nf, False, ev
        dz = solve(ev[1], -Fs)
        if nq:
            d = dz if free else dz[:nq]
            if float(d @ d) > max_step * max_step:      # ‖d‖∞ ≤ ‖d‖₂: only then look
                big = float(_max(_abs(d)))
                if big > max_step:
                    dz *= max_step / big
        w = weights(ev[1]) if weights is not None else None
        merit = phi if w is None else float((Fs * w) @ (Fs * w))
        t = 1.0
        while True:
            zn = z + dz if t == 1.0 else z + t * dz
            evn = evaluate(zn, p, active)
            Fn = evn[0]
            phin = float(Fn @ Fn)
            mn = phin if w is None else float((Fn * w) @ (Fn * w))
            if mn <= (1.0 - 1e-4 * t) * merit and math.isfinite(mn):
                break
            t *= 0.5
            if t < 1e-6:
                return z, it + 1, float(_max(_abs(Fs))), False, ev
        z, ev, Fs, phi = zn, evn, Fn, phin
    nf = float(_max(_abs(Fs))) if Fs.size else 0.0
    return z, max_iter, nf, nf <= tol, ev


def solve_active(system, z, p, active, tol, max_iter, max_step):
    """Active-set loop around :func:`newton`: tension/contact force ≥ 0, slack/gap ≥ 0.
    Returns (z, iterations, residual, ok, active, last evaluation)."""
    nq = system.nq
    total = 0
    seen = set()
    res = float("inf")
    ev = None
    for _ in range(40):
        z, its, res, ok, ev = newton(system, z, p, active, tol, max_iter, max_step)
        total += its
        C = ev[2]
        if not ok or C is None:
            return z, total, res, ok, active, ev
        mult = z[nq:]
        release = active & (mult < -1e-10)
        add = ~active & (C < -1e-11)
        if not release.any() and not add.any():
            return z, total, res, True, active, ev
        seen.add(active.tobytes())
        new = (active & ~release) | add
        if new.tobytes() in seen:        # cycling: change one constraint at a time
            new = active.copy()
            if add.any():
                new[int(np.argmin(np.where(add, C, np.inf)))] = True
            else:
                new[int(np.argmin(np.where(release, mult, np.inf)))] = False
        active = new
        z = z.copy()
        z[nq:][~active] = 0.0
    return z, total, res, False, active, ev
