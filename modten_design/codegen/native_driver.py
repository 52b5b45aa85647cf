"""The C text of the native Newton driver (:mod:`modten_design.codegen.native`): appended
to the generated source of a system Function after the sizes and sparsity patterns that
:func:`~modten_design.codegen.native.driver_source` writes.  See that module for the
algorithm; machinery only."""

__all__ = ["DRIVER"]

#: The C driver, appended to the generated source after the sizes and sparsity patterns
#: of :func:`driver_source` (see the module's docstring for the algorithm).
DRIVER = r"""
/* ---- modten_design native Newton (codegen/native.py) ---- */
typedef struct { casadi_real *Fraw, *Jraw, *A, *d, *G; const casadi_real* Ki;
                 casadi_int *iw; casadi_real *w; casadi_int n_full, n_res; } mtd_work;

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
/* F alone (the residual Function; with G = dF/dp[mtd_lin] into k->G unless it is 0) */
static int mtd_res(const casadi_real* z, const casadi_real* p, casadi_real* F, mtd_work* k) {
  const casadi_real* arg[MTD_SZ_ARG + 2]; casadi_real* res[MTD_SZ_RES + 2];
  casadi_int i;
  arg[0] = z; arg[1] = p; res[0] = k->Fraw; res[1] = k->G; ++k->n_res;
  if (MTD_RES(arg, res, k->iw, k->w, 0)) return 1;
  for (i = 0; i < MTD_NZ; ++i) F[i] = 0;
  for (i = 0; i < MTD_NF; ++i) F[mtd_f_row[i]] = k->Fraw[i];
  return 0;
}
/* F and the Cholesky factor of the symmetrised Jacobian A = L L^T: k->A holds U = L^T in
   its upper triangle (row-major: U[j][i] at A[j*NZ + i], i >= j) and L in its lower one,
   k->d the pivots' reciprocals.  Right-looking (rows scaled, then subtracted from the rows
   below): every inner loop runs over contiguous independent entries (the compiler
   vectorises them).  *definite = 0 when a pivot is not positive or not finite. */
static int mtd_full(const casadi_real* z, const casadi_real* p, casadi_real* F, mtd_work* k,
                    int* definite) {
  const casadi_real* arg[MTD_SZ_ARG + 2]; casadi_real* res[MTD_SZ_RES + 2];
  casadi_real* A = k->A; casadi_int i, j, j0, c;
  for (i = 0; i < MTD_NOUT; ++i) res[i] = 0;
  arg[0] = z; arg[1] = p; res[MTD_IF] = k->Fraw; res[MTD_IJ] = k->Jraw; ++k->n_full;
  k->Ki = 0;                                /* an inverse of the factor replaced */
  if (MTD_SYS(arg, res, k->iw, k->w, 0)) return 1;
  for (i = 0; i < MTD_NZ; ++i) F[i] = 0;
  for (i = 0; i < MTD_NF; ++i) F[mtd_f_row[i]] = k->Fraw[i];
  /* the upper triangle of A = (J + J^T) / 2 (J column-major: Jraw[c * NZ + r] = J[r][c]
     where it is dense; else scattered from its triplets) */
#if MTD_DENSE
  for (j = 0; j < MTD_NZ; ++j) {
    const casadi_real* col = k->Jraw + j * MTD_NZ;   /* J[., j], i.e. J^T[j][.] */
    for (i = j; i < MTD_NZ; ++i) A[j * MTD_NZ + i] = 0.5 * k->Jraw[i * MTD_NZ + j] +
                                                     0.5 * col[i];
  }
#else
  for (i = 0; i < MTD_NZ * MTD_NZ; ++i) A[i] = 0;
  for (i = 0; i < MTD_NJ; ++i)
    if (mtd_j_row[i] <= mtd_j_col[i])
      A[mtd_j_row[i] * MTD_NZ + mtd_j_col[i]] += 0.5 * k->Jraw[i];
  for (i = 0; i < MTD_NJ; ++i)
    if (mtd_j_col[i] <= mtd_j_row[i])
      A[mtd_j_col[i] * MTD_NZ + mtd_j_row[i]] += 0.5 * k->Jraw[i];
#endif
  *definite = 1;
  /* in blocks of 4 rows: each row of the block finished and scaled in turn (u: local
     copies, no aliasing), then one rank-4 update of the rows below (a quarter of the
     short loops) */
  for (j0 = 0; j0 < MTD_NZ; j0 += 4) {
    casadi_real u[4][MTD_NZ];
    casadi_int nb = MTD_NZ - j0 < 4 ? MTD_NZ - j0 : 4, a, b;
    for (a = 0; a < nb; ++a) {
      casadi_real* rj = A + (j0 + a) * MTD_NZ;
      casadi_real s, dj;
      j = j0 + a;
      s = rj[j];
      if (!(s > 0) || !isfinite(s)) { *definite = 0; return 0; }
      s = sqrt(s);
      rj[j] = s;
      k->d[j] = dj = 1.0 / s;
      for (c = j + 1; c < MTD_NZ; ++c) u[a][c] = rj[c] *= dj;
      for (b = a + 1; b < nb; ++b) {
        casadi_real ui = u[a][j0 + b]; casadi_real* ri = A + (j0 + b) * MTD_NZ;
        for (c = j0 + b; c < MTD_NZ; ++c) ri[c] -= ui * u[a][c];
      }
    }
    if (nb == 4)
      for (i = j0 + 4; i < MTD_NZ; ++i) {
        casadi_real* ri = A + i * MTD_NZ;
        casadi_real u0 = u[0][i], u1 = u[1][i], u2 = u[2][i], u3 = u[3][i];
        for (c = i; c < MTD_NZ; ++c)
          ri[c] -= (u0 * u[0][c] + u1 * u[1][c]) + (u2 * u[2][c] + u3 * u[3][c]);
      }
  }
  for (j = 0; j < MTD_NZ; ++j)              /* L = U^T into the lower triangle */
    for (i = j + 1; i < MTD_NZ; ++i) A[i * MTD_NZ + j] = A[j * MTD_NZ + i];
  return 0;
}
/* s = -(L L^T)^{-1} F (with the kept inverse: one product), then bounded to max_step in
   max-norm: both substitutions column-oriented over contiguous rows, 4 at a time */
static void mtd_step(const mtd_work* k, const casadi_real* F, casadi_real* s,
                     casadi_real max_step) {
  const casadi_real* A = k->A; casadi_int i, c; casadi_real big;
  if (k->Ki) {                              /* s = -K^{-1} F, row by row of K^{-1} */
    casadi_real acc[MTD_NZ];
    for (c = 0; c < MTD_NZ; ++c) acc[c] = 0;
    for (i = 0; i < MTD_NZ; ++i) {
      const casadi_real* ri = k->Ki + i * MTD_NZ; casadi_real f = F[i];
      for (c = 0; c < MTD_NZ; ++c) acc[c] -= ri[c] * f;
    }
    for (c = 0; c < MTD_NZ; ++c) s[c] = acc[c];
  } else {                                  /* x: local, so no aliasing with A */
    casadi_real x[MTD_NZ], y[4];
    casadi_int i0, nb, a, b;
    for (i = 0; i < MTD_NZ; ++i) x[i] = -F[i];
    /* U^T x = -F in blocks of 4 rows of U: the block's 4 unknowns one by one, then one
       pass over the entries after it (4 rows at once: a quarter of the short loops) */
    for (i0 = 0; i0 < MTD_NZ; i0 += 4) {
      nb = MTD_NZ - i0 < 4 ? MTD_NZ - i0 : 4;
      for (a = 0; a < nb; ++a) {
        const casadi_real* ri = A + (i0 + a) * MTD_NZ;
        y[a] = x[i0 + a] *= k->d[i0 + a];
        for (b = a + 1; b < nb; ++b) x[i0 + b] -= ri[i0 + b] * y[a];
      }
      if (nb == 4) {
        const casadi_real *r0 = A + i0 * MTD_NZ, *r1 = r0 + MTD_NZ, *r2 = r1 + MTD_NZ,
                          *r3 = r2 + MTD_NZ;
        for (c = i0 + 4; c < MTD_NZ; ++c)
          x[c] -= (r0[c] * y[0] + r1[c] * y[1]) + (r2[c] * y[2] + r3[c] * y[3]);
      }
    }
    /* U x = y over L's rows (L = U^T below the diagonal), blocks of 4 from the end */
    for (i0 = MTD_NZ; i0 > 0; i0 -= nb) {
      nb = i0 < 4 ? i0 : 4;
      i = i0 - nb;                            /* the block: rows i .. i0 - 1 */
      for (a = nb - 1; a >= 0; --a) {
        const casadi_real* ri = A + (i + a) * MTD_NZ;
        y[a] = x[i + a] *= k->d[i + a];
        for (b = 0; b < a; ++b) x[i + b] -= ri[i + b] * y[a];
      }
      if (nb == 4) {
        const casadi_real *r0 = A + i * MTD_NZ, *r1 = r0 + MTD_NZ, *r2 = r1 + MTD_NZ,
                          *r3 = r2 + MTD_NZ;
        for (c = 0; c < i; ++c)
          x[c] -= (r0[c] * y[0] + r1[c] * y[1]) + (r2[c] * y[2] + r3[c] * y[3]);
      }
    }
    for (i = 0; i < MTD_NZ; ++i) s[i] = x[i];
  }
  if (mtd_dot(s, s) > max_step * max_step) {
    big = mtd_maxabs(s);
    if (big > max_step) for (i = 0; i < MTD_NZ; ++i) s[i] *= max_step / big;
  }
}
/* K^{-1} = L^{-T} L^{-1} from the factor (k->A, k->d) into Ki (NZ*NZ, symmetric): Y = L^{-1}
   row by row (row i: (e_i - sum_{c<i} L[i][c] Y[c]) / L[i][i]), then K^{-1} = Y^T Y as a
   sum of the rows' outer products.  About NZ^3/3 multiply-adds over contiguous rows: a
   few chord steps' worth, after which a step is one product with K^{-1}. */
static void mtd_inverse(const casadi_real* A, const casadi_real* d, casadi_real* Ki) {
  casadi_real Y[MTD_NZ * MTD_NZ]; casadi_int i, a, b;
  for (i = 0; i < MTD_NZ * MTD_NZ; ++i) Y[i] = Ki[i] = 0;
  for (i = 0; i < MTD_NZ; ++i) {
    casadi_real* yi = Y + i * MTD_NZ;
    yi[i] = 1;
    for (a = 0; a < i; ++a) {
      casadi_real l = A[i * MTD_NZ + a]; const casadi_real* ya = Y + a * MTD_NZ;
      for (b = 0; b <= a; ++b) yi[b] -= l * ya[b];
    }
    for (b = 0; b <= i; ++b) yi[b] *= d[i];
  }
  for (i = 0; i < MTD_NZ; ++i) {
    const casadi_real* yi = Y + i * MTD_NZ;
    for (a = 0; a <= i; ++a) {
      casadi_real y = yi[a]; casadi_real* ka = Ki + a * MTD_NZ;
      for (b = 0; b <= i; ++b) ka[b] += y * yi[b];
    }
  }
}
/* The Newton of MTD_SOLVE and MTD_WARM.  z (in: the start, out: the last iterate), p,
   opt = {tol, max_iter, max_step, ...}, info = {iterations, residual max-norm, full
   evaluations, residual evaluations, the largest squared norm of z's blocks of `block`
   entries (block 1: max z_i^2)}; iw, w: the system's work arrays; A, d: the
   Cholesky factor and its pivots' reciprocals; *kept: in, 1 when A, d hold a positive
   definite factor (of an earlier point) to take chord steps on first; out, 1 when they
   hold one after a converged solve.  The chord steps go on to ||F||^2 <= ref_phi * NZ tol^2
   and max|F| <= ref_max tol.  G: 0, or where the residual evaluations write dF/dp[mtd_lin];
   F0: 0, or (with *kept) the residual at z predicted from them (MTD_WARM); Fend: 0, or
   where the last residual goes; *g_ok: out, 1 when G holds dF/dp[mtd_lin] at the last z;
   Ki: 0, or (with *kept) the inverse of the kept factor, for its chord steps.
   Returns 0 converged, 1 iteration limit, 2 line search stalled, 3 residual not finite,
   4 Jacobian not positive definite, 5 evaluation failed. */
#define MTD_END(code) { info[2] = k.n_full; info[3] = k.n_res; \
                        info[4] = mtd_blockmax(z, block); *g_ok = gz; \
                        if (Fend) for (i = 0; i < MTD_NZ; ++i) Fend[i] = F[i]; \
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
                      casadi_int block, casadi_real* G, const casadi_real* F0,
                      casadi_real* Fend, int* g_ok, const casadi_real* Ki) {
  casadi_real F[MTD_NZ], s[MTD_NZ], zt[MTD_NZ], Ft[MTD_NZ];
  casadi_real Fraw[MTD_NF + 1], Jraw[MTD_NJ + 1];
  casadi_real tol = opt[0], max_step = opt[2], gate, phi, phit, t, nf;
  casadi_int max_iter = (casadi_int) opt[1], it = 0, i;
  int definite, fresh = 1;                  /* fresh: the factor is the one at z */
  int good;                                 /* A, d hold a positive definite factor */
  int gz = 0;                               /* G holds dF/dp[mtd_lin] at z */
  mtd_work k;
  k.Fraw = Fraw; k.Jraw = Jraw; k.A = A; k.d = d; k.G = G; k.iw = iw; k.w = w;
  k.Ki = *kept ? Ki : 0;
  k.n_full = k.n_res = 0;
  info[2] = info[3] = 0;
  *g_ok = 0;
  gate = MTD_NZ * tol * tol;
  if (*kept) {                              /* an earlier point's factor: chord first */
    *kept = 0;
    if (F0) {                               /* the residual at z known (MTD_WARM) */
      for (i = 0; i < MTD_NZ; ++i) F[i] = F0[i];
      gz = G != 0;
    } else {
      if (mtd_res(z, p, F, &k)) return 5;
      gz = G != 0;
    }
    definite = good = 1; fresh = 0;
  } else {
    *kept = 0;
    if (mtd_full(z, p, F, &k, &definite)) return 5;
    good = definite;
  }
  phi = mtd_dot(F, F);
  /* phase A: the Newton step, then chord steps on the same factor */
  if (definite && isfinite(phi) && !(phi <= gate && mtd_maxabs(F) <= tol)) {
    while (it < max_iter && !(phi <= ref_phi * gate && mtd_maxabs(F) <= ref_max * tol)) {
      mtd_step(&k, F, s, max_step);
      for (i = 0; i < MTD_NZ; ++i) zt[i] = z[i] + s[i];
      if (mtd_res(zt, p, Ft, &k)) return 5;
      phit = mtd_dot(Ft, Ft);
      if (!(phit <= 0.0625 * phi)) { gz = 0; break; }   /* not contracting: Newton's turn */
      for (i = 0; i < MTD_NZ; ++i) { z[i] = zt[i]; F[i] = Ft[i]; }
      phi = phit; ++it; fresh = 0; gz = G != 0;
    }
  }
  if (phi <= gate && (nf = mtd_maxabs(F)) <= tol) { info[0] = it; info[1] = nf; MTD_END(0) }
  /* phase B: damped Newton */
  gz = 0;                                   /* full evaluations write no G */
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
  int kept = 0, g_ok;
  return mtd_newton(z, p, opt, info, iw, w, A, d, &kept, 1e-6, 1e-3, 1, 0, 0, 0, &g_ok, 0);
}
/* The hot path: a solve that keeps its factor for the next (fac, MTD_FAC_SIZE entries: the
   factor A (NZ*NZ) and d (NZ), the start z (NZ), flag 1 when A, d hold a positive definite
   factor; then the last residual F (NZ), G = dF/dp[mtd_lin] there (MTD_NG), the last p
   (NP) and z (NZ), flag 1 when those four belong together; the factor's inverse (NZ*NZ)
   and flag 1 when it is the kept factor's).  The chord steps on a kept factor are products
   with its inverse (made once a new factor is kept).  From a kept factor the
   solve starts with chord steps (residual evaluations only); a step that does not cut
   ||F|| by 4 hands over to the damped Newton with a fresh factor; one that took more than
   two chord steps is dropped after the solve.  Where z is the last solve's equilibrium and
   p differs from its p only in mtd_lin (the parameters F is affine in, e.g. tensions), the
   residual at z is F + G (p - p_last) (exact but for rounding): no evaluation to start
   with.  A residual only predicted never passes the convergence test: there a
   residual is evaluated.  opt[3]: how far below tol the chord steps go (as MTD_SOLVE:
   1e-3); opt[4]: the block size of info[4].  A solve that does not converge leaves z as
   it was given (the caller's previous equilibrium). */
#define MTD_FAC_F (MTD_NZ * MTD_NZ + 2 * MTD_NZ + 1)
#define MTD_FAC_G (MTD_FAC_F + MTD_NZ)
#define MTD_FAC_P (MTD_FAC_G + MTD_NG)
#define MTD_FAC_Z (MTD_FAC_P + MTD_NP)
#define MTD_FAC_OK (MTD_FAC_Z + MTD_NZ)
#define MTD_FAC_KI (MTD_FAC_OK + 1)
#define MTD_FAC_KIOK (MTD_FAC_KI + MTD_NZ * MTD_NZ)
#define MTD_FAC_SIZE (MTD_FAC_KIOK + 1)
CASADI_SYMBOL_EXPORT casadi_int MTD_FACTOR_SIZE(void) { return MTD_FAC_SIZE; }
CASADI_SYMBOL_EXPORT int MTD_WARM(casadi_real* z, const casadi_real* p,
                                  const casadi_real* opt, casadi_real* info,
                                  casadi_int* iw, casadi_real* w, casadi_real* fac) {
  casadi_real* z0 = fac + MTD_NZ * MTD_NZ + MTD_NZ;
  casadi_real *Fl = fac + MTD_FAC_F, *G = fac + MTD_FAC_G, *pl = fac + MTD_FAC_P,
              *zl = fac + MTD_FAC_Z;
  casadi_real Fp[MTD_NZ], dp[MTD_NL + 1], tol = opt[0];
  int kept = z0[MTD_NZ] != 0, was_kept = kept, status, predict, same = 1, g_ok;
  casadi_int i, j;
  predict = kept && fac[MTD_FAC_OK] != 0 && MTD_NL > 0;
  for (i = 0; predict && i < MTD_NZ; ++i) predict = z[i] == zl[i];
  for (i = 0, j = 0; predict && i < MTD_NP; ++i) {
    if (j < MTD_NL && mtd_lin[j] == i) { dp[j] = p[i] - pl[i]; same &= dp[j] == 0; ++j; }
    else predict = p[i] == pl[i];
  }
  if (predict) {
    for (i = 0; i < MTD_NZ; ++i) Fp[i] = Fl[i];
    for (i = 0; i < MTD_NG; ++i) Fp[mtd_g_row[i]] += G[i] * dp[mtd_g_col[i]];
    /* a changed residual that would pass the test as predicted is evaluated instead */
    if (!same && mtd_dot(Fp, Fp) <= MTD_NZ * tol * tol && mtd_maxabs(Fp) <= tol)
      predict = 0;
  }
  for (i = 0; i < MTD_NZ; ++i) z0[i] = z[i];
  status = mtd_newton(z, p, opt, info, iw, w, fac, fac + MTD_NZ * MTD_NZ, &kept,
                      opt[3] * opt[3], opt[3], (casadi_int) opt[4], MTD_NL ? G : 0,
                      predict ? Fp : 0, Fl, &g_ok,
                      fac[MTD_FAC_KIOK] != 0 ? fac + MTD_FAC_KI : 0);
  /* an old factor that needed more than two chord steps has gone stale: the next solve
     starts with a fresh one (one full evaluation, then fast chord steps again) */
  if (was_kept && kept && info[2] == 0 && info[0] > 2) kept = 0;
  z0[MTD_NZ] = kept;
  if (!kept) fac[MTD_FAC_KIOK] = 0;
  else if (info[2] > 0 || fac[MTD_FAC_KIOK] == 0) {     /* a new factor kept */
    mtd_inverse(fac, fac + MTD_NZ * MTD_NZ, fac + MTD_FAC_KI);
    fac[MTD_FAC_KIOK] = 1;
  }
  fac[MTD_FAC_OK] = status == 0 && g_ok;
  if (status == 0 && g_ok) {
    for (i = 0; i < MTD_NP; ++i) pl[i] = p[i];
    for (i = 0; i < MTD_NZ; ++i) zl[i] = z[i];
  }
  if (status) for (i = 0; i < MTD_NZ; ++i) z[i] = z0[i];
  return status;
}
/* The hot path in one call of one argument (what a call through ctypes costs grows with
   its arguments): a = {z, p, opt, info, iw, w, fac} of MTD_WARM; opt[5]: a bound on
   info[4].  A converged solve whose info[4] is not below it returns 6 with z at its end
   and the start kept in fac (the caller checks that shape its own way). */
CASADI_SYMBOL_EXPORT int MTD_HOT(void** a) {
  casadi_real* info = (casadi_real*) a[3];
  int status = MTD_WARM((casadi_real*) a[0], (const casadi_real*) a[1],
                        (const casadi_real*) a[2], info, (casadi_int*) a[4],
                        (casadi_real*) a[5], (casadi_real*) a[6]);
  if (status == 0 && !(info[4] < ((const casadi_real*) a[2])[5])) return 6;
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
/* B cases along a path of alike cases, each with a factor of its own: case 0 from its row
   of Z, every later one from the end of the case before it moved along that case's
   tangent (the Newton step of its factor for the residual predicted under the new loads,
   F + G dp over mtd_lin: no evaluation), then the Newton of MTD_SOLVE from there (a full
   evaluation, then chord steps).  fac: MTD_FAC_SIZE entries (as MTD_WARM's).  A case that
   fails keeps its start; the next one then starts from there without a tangent.  Z, info,
   status: in the chain's order (row b: its case b); rows: the cases' row indices into P
   (0: 0 ... B-1).  (Each worker writes rows of its own: no cache line is shared.) */
#define MTD_ROW(b) (rows ? rows[b] : (b))
CASADI_SYMBOL_EXPORT void MTD_CHAIN_BATCH(casadi_int B, casadi_real* Z, const casadi_real* P,
                                          const casadi_real* opt, casadi_real* info,
                                          casadi_int* status, casadi_int* iw, casadi_real* w,
                                          casadi_real* fac, const casadi_int* rows) {
  casadi_real *A = fac, *d = fac + MTD_NZ * MTD_NZ, *Fl = fac + MTD_FAC_F,
              *G = fac + MTD_FAC_G, *pl = fac + MTD_FAC_P;
  casadi_real Fp[MTD_NZ], s[MTD_NZ], z0[MTD_NZ], tol = opt[0], refine = opt[3];
  casadi_int b, i, j;
  int kept, g_ok, ok;
  mtd_work k;
  k.A = A; k.d = d; k.Ki = 0;
  for (b = 0; b < B; ++b) {
    casadi_real* z = Z + b * MTD_NZ;
    const casadi_real* p = P + MTD_ROW(b) * MTD_NP;
    if (b > 0) for (i = 0; i < MTD_NZ; ++i) z[i] = z[i - MTD_NZ];
    for (i = 0; i < MTD_NZ; ++i) z0[i] = z[i];
    ok = fac[MTD_FAC_OK] != 0 && MTD_NL > 0;     /* z: the last equilibrium, its F, G kept */
    for (i = 0, j = 0; ok && i < MTD_NP; ++i) {
      if (j < MTD_NL && mtd_lin[j] == i) { s[j] = p[i] - pl[i]; ++j; }
      else ok = p[i] == pl[i];
    }
    if (ok) {                                 /* the tangent: the step for F + G dp */
      for (i = 0; i < MTD_NZ; ++i) Fp[i] = Fl[i];
      for (i = 0; i < MTD_NG; ++i) Fp[mtd_g_row[i]] += G[i] * s[mtd_g_col[i]];
      mtd_step(&k, Fp, s, opt[2]);
      for (i = 0; i < MTD_NZ; ++i) z[i] += s[i];
    }
    kept = 0;
    status[b] = mtd_newton(z, p, opt, info + 5 * b, iw, w, A, d, &kept, refine * refine,
                           refine, 1, MTD_NL ? G : 0, 0, Fl, &g_ok, 0);
    ok = status[b] == 0 && g_ok && kept;      /* kept: A holds a positive definite factor */
    fac[MTD_FAC_OK] = ok;
    if (ok) for (i = 0; i < MTD_NP; ++i) pl[i] = p[i];
    if (status[b]) for (i = 0; i < MTD_NZ; ++i) z[i] = z0[i];
  }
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
