"""Newton's method in C: a solve is one call into a compiled library, not a Python loop.

For a system Function ``(z, p) -> (F, ..., J, ...)`` whose Jacobian J = ∂F/∂z is symmetric
(F the gradient of an energy), :func:`driver_source` writes a short C driver that is
compiled into one library with the system and its residual Function
(:func:`~modten_design.codegen.compile_library`, ``also=``/``extra=``); :class:`NativeNewton`
calls it through ctypes, for one case or a batch.  The driver:

* phase A: F, J and the Cholesky factor of J at the start; the Newton step, then chord
  steps on the same factor (residual-only evaluations, a third of the cost) while each cuts
  ‖F‖ by 4 or more, down to tol/1000 (so a result agrees with a full Newton's to well below
  the tolerance);
* phase B, where the chord does not contract: the damped Newton of
  :func:`modten_design.statics.newton.newton` (full evaluation at every trial point, the
  step bounded to ``max_step`` in max-norm, step halving on ½‖F‖² with Armijo's 1e-4, the
  max-norm stopping test).

Why: on a 20-unknown system a Newton step is a few microseconds of arithmetic, while the
Python around each evaluation (buffers, LAPACK wrappers, the loop) costs several times that.

A Jacobian that is not positive definite (an unstable point on the way), a stalled line
search or the iteration limit end the driver with a status other than :data:`CONVERGED`:
no answer, the caller solves that case its own way.  Machinery only: what F means is the
caller's.
"""
from __future__ import annotations

import numpy as np

__all__ = ["CONVERGED", "ITERATION_LIMIT", "STALLED", "NOT_FINITE", "NOT_DEFINITE",
           "FAILED", "MAX_UNKNOWNS", "BATCH_STEP", "chol_solve_sx", "residual_function",
           "native_applies", "driver_source", "library_parts", "NativeNewton", "WarmNewton",
           "factor_size"]

#: Status codes of the C driver.
CONVERGED, ITERATION_LIMIT, STALLED, NOT_FINITE, NOT_DEFINITE, FAILED = range(6)

#: Largest system given a native Newton (the driver's dense n×n factor lives on the stack).
MAX_UNKNOWNS = 64
#: Cases per C call of a batch (~5 ms at 10 µs a case): Ctrl-C is seen between two calls.
BATCH_STEP = 512


def chol_solve_sx(A, rhs):
    """A⁻¹ rhs by a Cholesky factorisation written out in casadi expressions (A symmetric
    positive definite; otherwise NaN from the square root of a negative pivot).  The
    pivots' reciprocals are formed once: divisions are the slow, serial part."""
    import casadi as ca
    n = A.shape[0]
    Lm = [[None] * n for _ in range(n)]
    inv = [None] * n
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s = s - Lm[j][k] * Lm[j][k]
        inv[j] = 1.0 / ca.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s = s - Lm[i][k] * Lm[j][k]
            Lm[i][j] = s * inv[j]
    cols = []
    for c in range(rhs.shape[1]):
        y = [None] * n
        for i in range(n):
            s = rhs[i, c]
            for k in range(i):
                s = s - Lm[i][k] * y[k]
            y[i] = s * inv[i]
        x = [None] * n
        for i in range(n - 1, -1, -1):
            s = y[i]
            for k in range(i + 1, n):
                s = s - Lm[k][i] * x[k]
            x[i] = s * inv[i]
        cols.append(ca.vertcat(*x))
    return ca.horzcat(*cols)


#: The C driver, appended to the generated source after the sizes and sparsity patterns
#: of :func:`driver_source` (see the module's docstring for the algorithm).
DRIVER = r"""
/* ---- modten_design native Newton (codegen/native.py) ---- */
typedef struct { casadi_real *Fraw, *Jraw, *A, *d; casadi_int *iw; casadi_real *w;
                 casadi_int n_full, n_res; } mtd_work;

static casadi_real mtd_dot(const casadi_real* a, const casadi_real* b) {
  casadi_real s = 0; casadi_int i;
  for (i = 0; i < MTD_NZ; ++i) s += a[i] * b[i];
  return s;
}
static casadi_real mtd_maxabs(const casadi_real* a) {
  casadi_real m = 0; casadi_int i;
  for (i = 0; i < MTD_NZ; ++i) { casadi_real v = fabs(a[i]); if (!(v <= m)) m = v; }
  return m;
}
/* F alone (the residual Function) */
static int mtd_res(const casadi_real* z, const casadi_real* p, casadi_real* F, mtd_work* k) {
  const casadi_real* arg[MTD_SZ_ARG + 2]; casadi_real* res[MTD_SZ_RES + 2];
  casadi_int i;
  arg[0] = z; arg[1] = p; res[0] = k->Fraw; ++k->n_res;
  if (MTD_RES(arg, res, k->iw, k->w, 0)) return 1;
  for (i = 0; i < MTD_NZ; ++i) F[i] = 0;
  for (i = 0; i < MTD_NF; ++i) F[mtd_f_row[i]] = k->Fraw[i];
  return 0;
}
/* F and the Cholesky factor L of the symmetrised Jacobian (k->A, lower, row-major; k->d
   the pivots' reciprocals).  *definite = 0 when a pivot is not positive or not finite. */
static int mtd_full(const casadi_real* z, const casadi_real* p, casadi_real* F, mtd_work* k,
                    int* definite) {
  const casadi_real* arg[MTD_SZ_ARG + 2]; casadi_real* res[MTD_SZ_RES + 2];
  casadi_real* A = k->A; casadi_int i, j, c;
  for (i = 0; i < MTD_NOUT; ++i) res[i] = 0;
  arg[0] = z; arg[1] = p; res[MTD_IF] = k->Fraw; res[MTD_IJ] = k->Jraw; ++k->n_full;
  if (MTD_SYS(arg, res, k->iw, k->w, 0)) return 1;
  for (i = 0; i < MTD_NZ; ++i) F[i] = 0;
  for (i = 0; i < MTD_NF; ++i) F[mtd_f_row[i]] = k->Fraw[i];
  for (i = 0; i < MTD_NZ * MTD_NZ; ++i) A[i] = 0;
  for (i = 0; i < MTD_NJ; ++i) A[mtd_j_row[i] * MTD_NZ + mtd_j_col[i]] += 0.5 * k->Jraw[i];
  for (i = 0; i < MTD_NJ; ++i) A[mtd_j_col[i] * MTD_NZ + mtd_j_row[i]] += 0.5 * k->Jraw[i];
  *definite = 1;
  for (j = 0; j < MTD_NZ; ++j) {
    casadi_real s = A[j * MTD_NZ + j];
    for (c = 0; c < j; ++c) s -= A[j * MTD_NZ + c] * A[j * MTD_NZ + c];
    if (!(s > 0) || !isfinite(s)) { *definite = 0; return 0; }
    s = sqrt(s);
    A[j * MTD_NZ + j] = s;
    k->d[j] = 1.0 / s;
    for (i = j + 1; i < MTD_NZ; ++i) {
      casadi_real t = A[i * MTD_NZ + j];
      for (c = 0; c < j; ++c) t -= A[i * MTD_NZ + c] * A[j * MTD_NZ + c];
      A[i * MTD_NZ + j] = t * k->d[j];
    }
  }
  return 0;
}
/* s = -(L L^T)^{-1} F, then bounded to max_step in max-norm */
static void mtd_step(const mtd_work* k, const casadi_real* F, casadi_real* s,
                     casadi_real max_step) {
  const casadi_real* L = k->A; casadi_int i, c; casadi_real big;
  for (i = 0; i < MTD_NZ; ++i) {
    casadi_real t = -F[i];
    for (c = 0; c < i; ++c) t -= L[i * MTD_NZ + c] * s[c];
    s[i] = t * k->d[i];
  }
  for (i = MTD_NZ - 1; i >= 0; --i) {
    casadi_real t = s[i];
    for (c = i + 1; c < MTD_NZ; ++c) t -= L[c * MTD_NZ + i] * s[c];
    s[i] = t * k->d[i];
  }
  if (mtd_dot(s, s) > max_step * max_step) {
    big = mtd_maxabs(s);
    if (big > max_step) for (i = 0; i < MTD_NZ; ++i) s[i] *= max_step / big;
  }
}
/* The Newton of MTD_SOLVE and MTD_WARM.  z (in: the start, out: the last iterate), p,
   opt = {tol, max_iter, max_step, ...}, info = {iterations, residual max-norm, full
   evaluations, residual evaluations, the largest squared norm of z's blocks of `block`
   entries (block 1: max z_i^2)}; iw, w: the system's work arrays; A, d: the
   Cholesky factor and its pivots' reciprocals; *kept: in, 1 when A, d hold a positive
   definite factor (of an earlier point) to take chord steps on first; out, 1 when they
   hold one after a converged solve.  The chord steps go on to ||F||^2 <= ref_phi * NZ tol^2
   and max|F| <= ref_max tol.
   Returns 0 converged, 1 iteration limit, 2 line search stalled, 3 residual not finite,
   4 Jacobian not positive definite, 5 evaluation failed. */
#define MTD_END(code) { info[2] = k.n_full; info[3] = k.n_res; \
                        info[4] = mtd_blockmax(z, block); \
                        *kept = (code) == 0 && good; return code; }
static casadi_real mtd_blockmax(const casadi_real* z, casadi_int block) {
  casadi_real m = 0, s; casadi_int i, j;
  if (block < 1) block = 1;
  for (i = 0; i + block <= MTD_NZ; i += block) {
    for (s = 0, j = 0; j < block; ++j) s += z[i + j] * z[i + j];
    if (!(s <= m)) m = s;
  }
  return m;
}
static int mtd_newton(casadi_real* z, const casadi_real* p, const casadi_real* opt,
                      casadi_real* info, casadi_int* iw, casadi_real* w, casadi_real* A,
                      casadi_real* d, int* kept, casadi_real ref_phi, casadi_real ref_max,
                      casadi_int block) {
  casadi_real F[MTD_NZ], s[MTD_NZ], zt[MTD_NZ], Ft[MTD_NZ];
  casadi_real Fraw[MTD_NF + 1], Jraw[MTD_NJ + 1];
  casadi_real tol = opt[0], max_step = opt[2], gate, phi, phit, t, nf;
  casadi_int max_iter = (casadi_int) opt[1], it = 0, i;
  int definite, fresh = 1;                  /* fresh: the factor is the one at z */
  int good;                                 /* A, d hold a positive definite factor */
  mtd_work k;
  k.Fraw = Fraw; k.Jraw = Jraw; k.A = A; k.d = d; k.iw = iw; k.w = w;
  k.n_full = k.n_res = 0;
  info[2] = info[3] = 0;
  gate = MTD_NZ * tol * tol;
  if (*kept) {                              /* an earlier point's factor: chord first */
    *kept = 0;
    if (mtd_res(z, p, F, &k)) return 5;
    definite = good = 1; fresh = 0;
  } else {
    *kept = 0;
    if (mtd_full(z, p, F, &k, &definite)) return 5;
    good = definite;
  }
  phi = mtd_dot(F, F);
  /* phase A: the Newton step, then chord steps on the same factor */
  if (definite && isfinite(phi) && !(phi <= gate && mtd_maxabs(F) <= tol)) {
    mtd_step(&k, F, s, max_step);
    while (it < max_iter && !(phi <= ref_phi * gate && mtd_maxabs(F) <= ref_max * tol)) {
      for (i = 0; i < MTD_NZ; ++i) zt[i] = z[i] + s[i];
      if (mtd_res(zt, p, Ft, &k)) return 5;
      phit = mtd_dot(Ft, Ft);
      if (!(phit <= 0.0625 * phi)) break;    /* not contracting: Newton's turn */
      for (i = 0; i < MTD_NZ; ++i) { z[i] = zt[i]; F[i] = Ft[i]; }
      phi = phit; ++it; fresh = 0;
      mtd_step(&k, F, s, max_step);
    }
  }
  if (phi <= gate && (nf = mtd_maxabs(F)) <= tol) { info[0] = it; info[1] = nf; MTD_END(0) }
  /* phase B: damped Newton */
  if (!fresh) {
    if (mtd_full(z, p, F, &k, &definite)) return 5;
    good = definite;
  }
  phi = mtd_dot(F, F);
  for (; it < max_iter; ++it) {
    if (phi <= gate) {
      nf = mtd_maxabs(F);
      if (nf <= tol) { info[0] = it; info[1] = nf; MTD_END(0) }
    } else if (!isfinite(phi)) {
      nf = mtd_maxabs(F);
      if (!isfinite(nf)) { info[0] = it; info[1] = nf; MTD_END(3) }
    }
    if (!definite) { info[0] = it; info[1] = mtd_maxabs(F); MTD_END(4) }
    mtd_step(&k, F, s, max_step);
    t = 1.0;
    for (;;) {                               /* a trial's factor replaces z's: s is kept */
      for (i = 0; i < MTD_NZ; ++i) zt[i] = z[i] + t * s[i];
      if (mtd_full(zt, p, Ft, &k, &definite)) return 5;
      good = definite;
      phit = mtd_dot(Ft, Ft);
      if (phit <= (1.0 - 1e-4 * t) * phi && isfinite(phit)) break;
      t *= 0.5;
      if (t < 1e-6) { info[0] = it + 1; info[1] = mtd_maxabs(F); MTD_END(2) }
    }
    for (i = 0; i < MTD_NZ; ++i) { z[i] = zt[i]; F[i] = Ft[i]; }
    phi = phit;
  }
  nf = mtd_maxabs(F);
  info[0] = max_iter; info[1] = nf;
  MTD_END(nf <= tol ? 0 : 1)
}
/* One solve from z: opt = {tol, max_iter, max_step}, info (5); the chord steps go on to a
   thousandth of tol (a result agrees with a full Newton's far below the tolerance). */
CASADI_SYMBOL_EXPORT int MTD_SOLVE(casadi_real* z, const casadi_real* p,
                                   const casadi_real* opt, casadi_real* info,
                                   casadi_int* iw, casadi_real* w) {
  casadi_real A[MTD_NZ * MTD_NZ], d[MTD_NZ];
  int kept = 0;
  return mtd_newton(z, p, opt, info, iw, w, A, d, &kept, 1e-6, 1e-3, 1);
}
/* The hot path: a solve that keeps its factor for the next (fac = {A (NZ*NZ), d (NZ),
   the start z (NZ), flag}: flag 1 when A, d hold a positive definite factor).  From a kept
   factor the solve starts with chord steps (residual evaluations only); a step that does
   not cut ||F|| by 4 hands over to the damped Newton with a fresh factor; one that took
   more than two chord steps is dropped after the solve.  opt[3]: how far
   below tol the chord steps go (as MTD_SOLVE: 1e-3); opt[4]: the block size of info[4].
   A solve that does not converge
   leaves z as it was given (the caller's previous equilibrium). */
CASADI_SYMBOL_EXPORT int MTD_WARM(casadi_real* z, const casadi_real* p,
                                  const casadi_real* opt, casadi_real* info,
                                  casadi_int* iw, casadi_real* w, casadi_real* fac) {
  casadi_real* z0 = fac + MTD_NZ * MTD_NZ + MTD_NZ;
  int kept = z0[MTD_NZ] != 0, was_kept = kept, status; casadi_int i;
  for (i = 0; i < MTD_NZ; ++i) z0[i] = z[i];
  status = mtd_newton(z, p, opt, info, iw, w, fac, fac + MTD_NZ * MTD_NZ, &kept,
                      opt[3] * opt[3], opt[3], (casadi_int) opt[4]);
  /* an old factor that needed more than two chord steps has gone stale: the next solve
     starts with a fresh one (one full evaluation, then fast chord steps again) */
  if (was_kept && kept && info[2] == 0 && info[0] > 2) kept = 0;
  z0[MTD_NZ] = kept;
  if (status) for (i = 0; i < MTD_NZ; ++i) z[i] = z0[i];
  return status;
}
/* B cases: Z (B, NZ) row-major, P (B, NP); info (B, 5); status (B); opt as MTD_SOLVE's. */
CASADI_SYMBOL_EXPORT void MTD_BATCH(casadi_int B, casadi_real* Z, const casadi_real* P,
                                    const casadi_real* opt, casadi_real* info,
                                    casadi_int* status, casadi_int* iw, casadi_real* w) {
  casadi_int b;
  for (b = 0; b < B; ++b)
    status[b] = MTD_SOLVE(Z + b * MTD_NZ, P + b * MTD_NP, opt, info + 5 * b, iw, w);
}
/* B cases, each from its row of Z and the factor the case before it kept (fac as in
   MTD_WARM, carried along: cases ordered so that neighbours are alike need few steps). */
CASADI_SYMBOL_EXPORT void MTD_WARM_BATCH(casadi_int B, casadi_real* Z, const casadi_real* P,
                                         const casadi_real* opt, casadi_real* info,
                                         casadi_int* status, casadi_int* iw, casadi_real* w,
                                         casadi_real* fac) {
  casadi_int b;
  for (b = 0; b < B; ++b)
    status[b] = MTD_WARM(Z + b * MTD_NZ, P + b * MTD_NP, opt, info + 5 * b, iw, w, fac);
}
"""


def residual_function(system, *, residual=0):
    """casadi Function ``(z, p) -> F``: output ``residual`` of ``system`` alone (the
    driver's trial points cost a third of a full evaluation)."""
    import casadi as ca
    z = ca.SX.sym("z", system.size1_in(0))
    p = ca.SX.sym("p", system.size1_in(1))
    return ca.Function(f"{system.name()}res", [z, p], [system(z, p)[residual]],
                       {"cse": True})


def native_applies(system, *, residual=0, jacobian=2) -> bool:
    """Whether :func:`driver_source` serves ``system``: an SX Function ``(z, p) -> (...)``
    with a square Jacobian output, at most :data:`MAX_UNKNOWNS` unknowns."""
    nz = system.size1_in(0)
    return (0 < nz <= MAX_UNKNOWNS and system.is_a("SXFunction") and
            system.size1_out(residual) == nz and system.size2_out(residual) == 1 and
            system.size1_out(jacobian) == nz and system.size2_out(jacobian) == nz)


def _c_array(name, values) -> str:
    body = ", ".join(str(int(v)) for v in values) or "0"
    return f"static const casadi_int {name}[] = {{{body}}};\n"


def driver_source(system, res_fn, *, residual=0, jacobian=2) -> str:
    """The C driver for ``system`` and its residual Function ``res_fn`` (appended to their
    generated source): sizes and the outputs' sparsity patterns are baked in."""
    name = system.name()
    nz, np_ = system.size1_in(0), system.size1_in(1)
    spF = system.sparsity_out(residual)
    spJ = system.sparsity_out(jacobian)
    rF, _ = spF.get_triplet()
    rJ, cJ = spJ.get_triplet()
    head = (f"#define MTD_NZ {nz}\n#define MTD_NP {np_}\n"
            f"#define MTD_NF {spF.nnz()}\n#define MTD_NJ {spJ.nnz()}\n"
            f"#define MTD_NOUT {system.n_out()}\n"
            f"#define MTD_SZ_ARG {max(system.sz_arg(), res_fn.sz_arg())}\n"
            f"#define MTD_SZ_RES {max(system.sz_res(), res_fn.sz_res())}\n"
            f"#define MTD_IF {residual}\n#define MTD_IJ {jacobian}\n"
            f"#define MTD_SYS {name}\n#define MTD_RES {res_fn.name()}\n"
            f"#define MTD_SOLVE {name}_solve\n#define MTD_BATCH {name}_solve_batch\n"
            f"#define MTD_WARM {name}_solve_warm\n"
            f"#define MTD_WARM_BATCH {name}_solve_warm_batch\n")
    arrays = (_c_array("mtd_f_row", rF) + _c_array("mtd_j_row", rJ) +
              _c_array("mtd_j_col", cJ))
    return head + arrays + DRIVER


def library_parts(system, *, residual=0, jacobian=2):
    """(extra Functions, appended C) of the native-Newton library of ``system``: its
    residual Function and the driver, for :func:`~modten_design.codegen.compile_library`
    (``also=``, ``extra=``).  The library also holds ``system`` itself, so the same file
    serves :class:`~modten_design.codegen.CompiledFunction`."""
    res_fn = residual_function(system, residual=residual)
    return (res_fn,), driver_source(system, res_fn, residual=residual, jacobian=jacobian)


class NativeNewton:
    """The compiled Newton of a system Function (:func:`native_applies`), called through
    ctypes (the library is :func:`library_parts`' or one built elsewhere, ``library=``).

    ``solve(z, p, tol, max_iter, max_step)`` -> (status, iterations, residual, z) for one
    case; ``solve_batch(Z, P, ...)`` -> (status (B,), iterations (B,), residual (B,), Z) for
    many.  Each instance owns its buffers: one per thread (:meth:`private`).
    """

    def __init__(self, system, *, flags=("-O1",), cache_dir=None, library=None):
        import ctypes

        from .compiler import compile_library
        if library is None:
            also, extra = library_parts(system)
            library = compile_library(system, flags=flags, cache_dir=cache_dir, also=also,
                                      extra=extra)
        self.library = library
        self._bind(system.name(), system.size1_in(0), system.size1_in(1),
                   ctypes.CDLL(library))

    def _bind(self, name, nz, np_, lib):
        import ctypes
        self.name, self.nz, self.np = name, nz, np_
        self._lib = lib
        n_iw = n_w = 0
        for fn in (name, f"{name}res"):          # one work array serves both Functions
            sz = [ctypes.c_longlong() for _ in range(4)]
            getattr(lib, f"{fn}_work")(*[ctypes.byref(x) for x in sz])
            n_iw, n_w = max(n_iw, sz[2].value), max(n_w, sz[3].value)
        self._iw = np.zeros(max(n_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(n_w, 1))
        self._z = np.zeros(nz)
        self._p = np.zeros(np_)
        self._opt = np.zeros(3)
        self._info = np.zeros(5)
        solve = getattr(lib, f"{name}_solve")
        solve.restype = ctypes.c_int
        solve.argtypes = [ctypes.c_void_p] * 6
        batch = getattr(lib, f"{name}_solve_batch")
        batch.restype = None
        batch.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 7
        warm_batch = getattr(lib, f"{name}_solve_warm_batch")
        warm_batch.restype = None
        warm_batch.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 8
        self._solve, self._batch, self._warm_batch = solve, batch, warm_batch
        self._ptr = [a.ctypes.data for a in (self._z, self._p, self._opt, self._info,
                                             self._iw, self._w)]
        self._opt_key = None

    def private(self) -> "NativeNewton":
        """A twin on the same library with buffers of its own (for another thread)."""
        twin = NativeNewton.__new__(NativeNewton)
        twin.library = self.library
        twin._bind(self.name, self.nz, self.np, self._lib)
        return twin

    def _options(self, tol, max_iter, max_step):
        key = (tol, max_iter, max_step)
        if key != self._opt_key:
            self._opt[:] = (float(tol), float(max_iter), float(max_step))
            self._opt_key = key

    def solve(self, z, p, tol, max_iter, max_step):
        """Newton from ``z`` for parameters ``p`` (neither is changed): (status, iterations,
        residual max-norm, last iterate (a new array))."""
        self._options(tol, max_iter, max_step)
        self._z[:] = z
        self._p[:] = p
        status = self._solve(*self._ptr)
        return status, int(self._info[0]), float(self._info[1]), self._z.copy()

    def solve_batch(self, Z, P, tol, max_iter, max_step, threads=1):
        """Every row of ``Z`` (B, nz) from itself for the parameters of its row of ``P``
        (B, np): (status, iterations, residual, Z) arrays; ``Z`` is a new array.
        ``threads``: rows split over that many threads (None: the available cores; see
        :func:`~modten_design.codegen.parallel.thread_count`), each with a twin of this
        evaluator."""
        from .parallel import run_parts
        self._options(tol, max_iter, max_step)
        Z, P, info, status, ranges, twins = self._batch_buffers("solve_batch", Z, P, threads)

        def work(k, a, b):
            t = twins[k]
            t._options(tol, max_iter, max_step)
            t._batch(b - a, Z[a:].ctypes.data, P[a:].ctypes.data, t._ptr[2],
                     info[a:].ctypes.data, status[a:].ctypes.data, t._ptr[4], t._ptr[5])
        run_parts(work, ranges, step=BATCH_STEP)
        self.last_evaluations = info[:, 2:4].astype(int)    # (B, 2): full, residual
        return status, info[:, 0].astype(int), info[:, 1], Z

    def solve_warm_batch(self, Z, P, tol, max_iter, max_step, threads=1, refine=1e-3):
        """As :meth:`solve_batch`, but each thread carries one factorisation from case to
        case (``MTD_WARM_BATCH``): a case starts with chord steps on the factor of the case
        before it, so rows ordered along a path of alike cases need residual evaluations
        only.  ``refine``: how far below ``tol`` the chord steps go.  A case that fails
        keeps its row of ``Z``."""
        from .parallel import run_parts
        Z, P, info, status, ranges, twins = self._batch_buffers("solve_warm_batch", Z, P,
                                                                threads)
        opt = np.array([tol, max_iter, max_step, refine, 1.0], dtype=float)
        factors = np.zeros((max(len(ranges), 1), factor_size(self.nz)))

        def work(k, a, b):
            t = twins[k]
            t._warm_batch(b - a, Z[a:].ctypes.data, P[a:].ctypes.data, opt.ctypes.data,
                          info[a:].ctypes.data, status[a:].ctypes.data, t._ptr[4],
                          t._ptr[5], factors[k].ctypes.data)
        run_parts(work, ranges, step=BATCH_STEP)
        self.last_evaluations = info[:, 2:4].astype(int)
        return status, info[:, 0].astype(int), info[:, 1], Z

    def warm(self, *, tol=1e-10, max_iter=60, max_step=0.5, refine=1e-3,
             block=1) -> "WarmNewton":
        """A :class:`WarmNewton` on this library: buffers of its own, a kept factor."""
        return WarmNewton(self, tol=tol, max_iter=max_iter, max_step=max_step, refine=refine,
                          block=block)

    def _batch_buffers(self, name, Z, P, threads):
        """A batch's arrays, checked: its unknowns (a C-ordered copy, solved in place), its
        parameters, the (B, 5) info and (B,) status rows the C loop fills, the threads'
        ranges of cases and an evaluator twin for each range."""
        from .parallel import split, thread_count
        Z = np.array(Z, dtype=float, order="C")
        P = np.ascontiguousarray(P, dtype=float)
        B = len(Z)
        if Z.shape != (B, self.nz) or P.shape != (B, self.np):
            raise ValueError(f"{name} needs Z ({B}, {self.nz}) and P ({B}, {self.np}), "
                             f"got {Z.shape} and {P.shape}")
        ranges = split(B, thread_count(threads, B)) if B else []
        return (Z, P, np.zeros((B, 5)), np.zeros(B, dtype=np.int64), ranges,
                self._twins(len(ranges)))

    def _twins(self, k):
        """This evaluator and k − 1 twins (kept: one per part of a threaded batch)."""
        twins = self.__dict__.setdefault("_twin_list", [self])
        while len(twins) < k:
            twins.append(self.private())
        return twins


def factor_size(nz: int) -> int:
    """Length of a kept factor buffer of ``MTD_WARM`` for ``nz`` unknowns: the factor, its
    pivots' reciprocals, the start and a flag."""
    return nz * nz + 2 * nz + 1


class WarmNewton:
    """The native Newton of one library with preallocated buffers and a factorisation kept
    from one solve to the next (``MTD_WARM``): the hot path of a loop of alike solves.

    The caller writes the parameters into :attr:`p` (and, to start elsewhere, the start
    into :attr:`z`), calls :meth:`solve` and reads :attr:`z` and :attr:`info` (iterations,
    residual max-norm, full and residual evaluations, the largest squared norm of the
    blocks of ``block`` entries of z).  A solve that does not converge
    leaves :attr:`z` at its start.  Not thread-safe: one per thread.
    """

    __slots__ = ("z", "p", "opt", "info", "factor", "status", "_fn", "_args", "_iw", "_w",
                 "_lib")

    def __init__(self, newton, *, tol=1e-10, max_iter=60, max_step=0.5, refine=1e-3,
                 block=1):
        import ctypes
        twin = newton.private()             # work arrays of its own
        self._lib = twin._lib
        self._iw, self._w = twin._iw, twin._w
        self.z = np.zeros(newton.nz)
        self.p = np.zeros(newton.np)
        self.opt = np.array([tol, max_iter, max_step, refine, block], dtype=float)
        self.info = np.zeros(5)
        self.factor = np.zeros(factor_size(newton.nz))
        self.status = -1
        fn = getattr(self._lib, f"{newton.name}_solve_warm")
        fn.restype = ctypes.c_int
        fn.argtypes = None                   # pointers passed as prepared c_void_p
        self._fn = fn
        self._args = tuple(ctypes.c_void_p(a.ctypes.data) for a in
                           (self.z, self.p, self.opt, self.info, self._iw, self._w,
                            self.factor))

    def solve(self) -> int:
        """Newton from :attr:`z` for :attr:`p`; the status (0: converged)."""
        self.status = status = self._fn(*self._args)
        return status

    def forget(self) -> None:
        """Drop the kept factor: the next solve starts with a full evaluation."""
        self.factor[-1] = 0.0
