"""The C text of the native Newton in SIMD lanes (:mod:`modten_design.codegen.lanes`):
appended to a native library after the scalar driver (:mod:`.native_driver`, whose sizes,
sparsity patterns and ``mtd_newton`` it uses) and the lane forms of the system
(``MTL_SYS``), its residual Function (``MTL_RES``) and the forward map (``MTL_FWD``).

``MTL_CHAIN`` solves a chain of alike cases as :data:`~.lanes.WIDTH` sub-chains side by side:
lane l takes the l-th stretch of the chain, and each of its cases starts from the end of the
one before it moved along that case's tangent, as in ``MTD_CHAIN_BATCH``.  A step of the
lanes is one full evaluation of all of them, their Cholesky factors, the Newton step, then
chord steps (residual evaluations) until every lane has converged, each lane masked out once
it has; all of it vector arithmetic on the lanes' cases.  A lane whose case does not go
(a Jacobian not positive definite, a chord step that does not cut ||F|| by 4, a residual
not finite, the iteration limit) has that case solved by the scalar ``mtd_newton`` (damped
Newton after the chord) from the same start, and carries on from its result.  ``MTL_FORWARD``
evaluates the forward map of many cases, the lanes' width at a time.  Machinery only.
"""

__all__ = ["LANES_DRIVER"]

LANES_DRIVER = r"""
/* ---- modten_design native Newton in SIMD lanes (codegen/lanes_driver.py) ---- */
#define MTL_NN (MTD_NZ * MTD_NZ)
typedef struct {
  mtlv z[MTD_NZ], zs[MTD_NZ], zt[MTD_NZ], s[MTD_NZ], p[MTD_NP], F[MTD_NZ], Ft[MTD_NZ],
       G[MTD_NG + 1], Gt[MTD_NG + 1], A[MTL_NN], dinv[MTD_NZ],
       Fk[MTD_NZ], Gk[MTD_NG + 1], pk[MTD_NP];
  double As[MTL_NN], ds[MTD_NZ], Fs[MTD_NZ], Gs[MTD_NG + 1], zsc[MTD_NZ];
} mtl_state;

static mtlm mtl_all(void) { mtlm m = {0}; return m == 0; }
static mtlv mtl_sum_sq(const mtlv* a) {
  mtlv r = mtl_set(0.0); casadi_int i;
  for (i = 0; i < MTD_NZ; ++i) r += a[i] * a[i];
  return r;
}
static mtlv mtl_max_abs(const mtlv* a) {
  mtlv r = mtl_set(0.0); casadi_int i;
  for (i = 0; i < MTD_NZ; ++i) {      /* NaN wins, as in the scalar mtd_maxabs */
    mtlv v = mtl_fabs(a[i]);
    mtlm keep = v <= r;
    r = (mtlv) (((mtlm) r & keep) | ((mtlm) v & ~keep));
  }
  return r;
}
static mtlv mtl_pick(mtlm m, mtlv a, mtlv b) {       /* m ? a : b, lane by lane */
  return (mtlv) (((mtlm) a & m) | ((mtlm) b & ~m));
}
/* A holds the Jacobian J (column-major dense, as evaluated): its upper triangle becomes
   that of (J + J^T)/2 (in place: the lower one is read first), then its Cholesky factor
   U (A[j*NZ + i], i >= j) with dinv the pivots' reciprocals; returns the lanes whose
   pivots were all positive and finite.  (No separate copy of J: the lanes' state stays
   within the first-level cache.) */
static mtlm mtl_factor(mtl_state* S) {
  mtlv* A = S->A; casadi_int i, j, c;
  mtlm ok = mtl_all();
  for (j = 0; j < MTD_NZ; ++j)
    for (i = j; i < MTD_NZ; ++i)
      A[j * MTD_NZ + i] = 0.5 * A[i * MTD_NZ + j] + 0.5 * A[j * MTD_NZ + i];
  for (j = 0; j < MTD_NZ; ++j) {
    mtlv* rj = A + j * MTD_NZ;
    mtlv sv = rj[j], d;
    ok &= (sv > 0.0) & (sv < INFINITY);
    sv = mtl_pick(ok, sv, mtl_set(1.0));          /* a failed lane: kept finite */
    sv = mtl_sqrt(sv);
    rj[j] = sv;
    S->dinv[j] = d = 1.0 / sv;
    for (c = j + 1; c < MTD_NZ; ++c) rj[c] *= d;
    for (i = j + 1; i + 1 < MTD_NZ; i += 2) {     /* two rows a pass: rj read once */
      mtlv u0 = rj[i], u1 = rj[i + 1]; mtlv *r0 = A + i * MTD_NZ, *r1 = r0 + MTD_NZ;
      r0[i] -= u0 * rj[i];
      for (c = i + 1; c < MTD_NZ; ++c) { mtlv v = rj[c]; r0[c] -= u0 * v; r1[c] -= u1 * v; }
    }
    if (i < MTD_NZ) A[i * MTD_NZ + i] -= rj[i] * rj[i];
  }
  return ok;
}
/* s = -(U^T U)^{-1} F in the lanes of m (0 elsewhere), bounded to max_step in max-norm */
static void mtl_step(mtl_state* S, const mtlv* F, mtlv* s, mtlm m, double max_step) {
  const mtlv* A = S->A; mtlv x[MTD_NZ], big; casadi_int i, k;
  /* column by column (each unknown, once found, taken off the rest: independent updates,
     not one chain of dependent subtractions a row) */
  for (i = 0; i < MTD_NZ; ++i) x[i] = -F[i];
  for (k = 0; k < MTD_NZ; ++k) {                 /* U^T y = -F: column k of U^T, row k of U */
    const mtlv* rk = A + k * MTD_NZ;
    mtlv y = x[k] *= S->dinv[k];
    for (i = k + 1; i < MTD_NZ; ++i) x[i] -= rk[i] * y;
  }
  for (i = MTD_NZ - 1; i >= 0; --i) {            /* U x = y: column i of U */
    mtlv v = x[i] *= S->dinv[i];
    for (k = 0; k < i; ++k) x[k] -= A[k * MTD_NZ + i] * v;
  }
  big = mtl_max_abs(x);
  {
    mtlv scale = mtl_pick(big > max_step, max_step / big, mtl_set(1.0));
    for (i = 0; i < MTD_NZ; ++i) s[i] = mtl_keep(x[i] * scale, m);
  }
}
/* lane l of the lane-interleaved p := row (MTD_NP entries), given the row put there last
   (prev, or 0): where the two differ only in mtd_lin, only those entries are written and
   1 is returned (a chain's cases usually differ in their tensions alone) */
static int mtl_put_p(mtlv* p, int l, const casadi_real* row, const casadi_real* prev) {
  casadi_int i;
  long long diff = prev == 0;
  if (prev) {
    for (i = 0; i < MTD_NP; ++i) diff |= (long long) (row[i] != prev[i]) & mtl_not_lin[i];
  }
  if (diff) {
    for (i = 0; i < MTD_NP; ++i) p[i][l] = row[i];
    return 0;
  }
  for (i = 0; i < MTD_NL; ++i) p[mtd_lin[i]][l] = row[mtd_lin[i]];
  return 1;
}
static void mtl_forward_rows(const double* q, const double* p, casadi_real* out,
                             const casadi_int* rowidx, const int* act,
                             const casadi_int* want);
static void mtl_eval_full(mtl_state* S) {
  const double* arg[2]; double* res[MTD_NOUT];
  casadi_int i;
  for (i = 0; i < MTD_NOUT; ++i) res[i] = 0;
  arg[0] = (const double*) S->z; arg[1] = (const double*) S->p;
  res[MTD_IF] = (double*) S->F; res[MTD_IJ] = (double*) S->A;   /* J into A */
  MTL_SYS(arg, res);
}
static void mtl_eval_res(mtl_state* S) {
  const double* arg[2]; double* res[2];
  arg[0] = (const double*) S->zt; arg[1] = (const double*) S->p;
  res[0] = (double*) S->Ft; res[1] = (double*) S->Gt;
  MTL_RES(arg, res);
}
/* One chain of B cases as MTL_W stretches side by side (each stretch starts from its first
   case's row of Z).  Z, P, opt, info, status, iw, w, rows as MTD_CHAIN_BATCH's; out, want: 0, or the forward map of each case at its end, written as
   mtl_forward_rows does (from the lanes' own q = z and p: no gathering again; needs
   MTL_FQ == MTD_NZ). */
CASADI_SYMBOL_EXPORT int MTL_CHAIN(casadi_int B, casadi_real* Z, const casadi_real* P,
                                   const casadi_real* opt, casadi_real* info,
                                   casadi_int* status, casadi_int* iw, casadi_real* w,
                                   const casadi_int* rows, casadi_real* out,
                                   const casadi_int* want) {
  mtl_state state, *S = &state;              /* on the stack: ~50 KB at 20 unknowns */
  casadi_int first[MTL_W], len[MTL_W], prev[MTL_W], step, longest = 0, i, j, l,
             nres[MTL_W];
  double tol = opt[0], max_step = opt[2], refine = opt[3];
  casadi_int max_iter = (casadi_int) opt[1];
  double gate = MTD_NZ * tol * tol;
  int okk[MTL_W];
  memset(S, 0, sizeof(mtl_state));
  for (l = 0; l < MTL_W; ++l) {
    first[l] = B * l / MTL_W; len[l] = B * (l + 1) / MTL_W - first[l];
    if (len[l] > longest) longest = len[l];
    okk[l] = 0;
    for (i = 0; i < MTD_NZ; ++i)
      S->z[i][l] = len[l] ? Z[first[l] * MTD_NZ + i] : 0.0;
  }
  for (step = 0; step < longest; ++step) {
    casadi_int c[MTL_W], at[MTL_W], it = 0;
    mtlm live, run, conv, fail, act, tangent;
    mtlv phi, nf;
    for (l = 0; l < MTL_W; ++l) {       /* each lane's case (a spent lane repeats its last) */
      casadi_int cl = first[l] + (step < len[l] ? step : len[l] - 1);
      int same;
      at[l] = len[l] ? cl : 0;
      c[l] = MTD_ROW(at[l]);
      act[l] = len[l] > 0 && step < len[l] ? -1 : 0;
      /* okk: the case before converged with G, so its row is pk: the tangent applies where
         this case differs from it in mtd_lin alone */
      same = mtl_put_p(S->p, l, P + c[l] * MTD_NP, step ? P + prev[l] * MTD_NP : 0);
      prev[l] = c[l];
      tangent[l] = okk[l] && same && act[l] ? -1 : 0;
    }
    /* the start: the lane's last end moved along its tangent (F + G dp, no evaluation) */
    if (MTD_NL > 0) {
      mtlv dp[MTD_NL + 1], Fp[MTD_NZ];
      for (j = 0; j < MTD_NL; ++j)
        dp[j] = mtl_keep(S->p[mtd_lin[j]] - S->pk[mtd_lin[j]], tangent);
      for (i = 0; i < MTD_NZ; ++i) Fp[i] = S->Fk[i];
      for (i = 0; i < MTD_NG; ++i) Fp[mtd_g_row[i]] += S->Gk[i] * dp[mtd_g_col[i]];
      mtl_step(S, Fp, S->s, tangent, max_step);
      for (i = 0; i < MTD_NZ; ++i) S->z[i] += S->s[i];
    }
    for (i = 0; i < MTD_NZ; ++i) S->zs[i] = S->z[i];
    mtl_eval_full(S);
    live = mtl_factor(S) & act;
    phi = mtl_sum_sq(S->F);
    nf = mtl_max_abs(S->F);
    live &= phi < INFINITY;
    conv = live & (phi <= gate) & (nf <= tol);     /* converged at its start: no G there */
    run = live & ~conv;
    fail = act & ~live;
    for (l = 0; l < MTL_W; ++l) nres[l] = 0;
    while (it < max_iter) {
      mtlm any = run != 0, contract, acc, done;
      int k = 0;
      for (l = 0; l < MTL_W; ++l) k |= any[l] != 0;
      if (!k) break;
      mtl_step(S, S->F, S->s, run, max_step);
      for (i = 0; i < MTD_NZ; ++i) S->zt[i] = S->z[i] + S->s[i];
      mtl_eval_res(S);
      for (l = 0; l < MTL_W; ++l) nres[l] += run[l] != 0;
      {
        mtlv phit = mtl_sum_sq(S->Ft);
        contract = (phit <= 0.0625 * phi);
        acc = run & contract;
        fail |= run & ~contract;
        for (i = 0; i < MTD_NZ; ++i) {
          S->z[i] = mtl_pick(acc, S->zt[i], S->z[i]);
          S->F[i] = mtl_pick(acc, S->Ft[i], S->F[i]);
        }
        for (i = 0; i < MTD_NG; ++i) S->G[i] = mtl_pick(acc, S->Gt[i], S->G[i]);
        phi = mtl_pick(acc, phit, phi);
        nf = mtl_max_abs(S->F);
        done = acc & (phi <= refine * refine * gate) & (nf <= refine * tol);
        run = acc & ~done;
        conv |= done;
      }
      ++it;
    }
    fail |= run;                                    /* the iteration limit */
    {                                   /* what the converged lanes keep, all at once */
      mtlm good = conv & ~fail & act;
      for (i = 0; i < MTD_NZ; ++i) S->Fk[i] = mtl_pick(good, S->F[i], S->Fk[i]);
      for (i = 0; i < MTD_NG; ++i) S->Gk[i] = mtl_pick(good, S->G[i], S->Gk[i]);
      for (i = 0; i < MTD_NL; ++i)
        S->pk[mtd_lin[i]] = mtl_pick(good, S->p[mtd_lin[i]], S->pk[mtd_lin[i]]);
    }
    for (l = 0; l < MTL_W; ++l) {
      casadi_real* zrow = Z + at[l] * MTD_NZ;
      casadi_real* inf = info + 5 * at[l];
      if (!act[l]) continue;
      if (conv[l] && !fail[l]) {
        for (i = 0; i < MTD_NZ; ++i) zrow[i] = S->z[i][l];
        inf[0] = nres[l]; inf[1] = nf[l]; inf[2] = 1; inf[3] = nres[l]; inf[4] = 0;
        status[at[l]] = 0;
        okk[l] = nres[l] > 0;                       /* G known at z (kept above) */
      } else {                                      /* this case by the scalar Newton */
        int kept = 0, g_ok = 0, st;
        const casadi_real* prow = P + c[l] * MTD_NP;
        for (i = 0; i < MTD_NZ; ++i) S->zsc[i] = S->zs[i][l];
        st = mtd_newton(S->zsc, prow, opt, inf, iw, w, S->As, S->ds, &kept,
                        refine * refine, refine, 1, MTD_NL ? S->Gs : 0, 0, S->Fs, &g_ok, 0);
        inf[2] += 1; inf[3] += nres[l];             /* the lanes' evaluations too */
        status[at[l]] = st;
        okk[l] = st == 0 && g_ok && kept;
        for (i = 0; i < MTD_NZ; ++i) {
          double v = st == 0 ? S->zsc[i] : S->zs[i][l];
          zrow[i] = v; S->z[i][l] = v;
        }
        if (okk[l]) {
          for (i = 0; i < MTD_NZ; ++i) {
            S->Fk[i][l] = S->Fs[i]; S->dinv[i][l] = S->ds[i];
            for (j = i; j < MTD_NZ; ++j) S->A[i * MTD_NZ + j][l] = S->As[i * MTD_NZ + j];
          }
          for (i = 0; i < MTD_NG; ++i) S->Gk[i][l] = S->Gs[i];
          for (i = 0; i < MTD_NL; ++i) S->pk[mtd_lin[i]][l] = prow[mtd_lin[i]];
        }
      }
    }
#if MTL_FQ == MTD_NZ
    if (out) {
      int on[MTL_W];
      for (l = 0; l < MTL_W; ++l) on[l] = act[l] != 0;
      mtl_forward_rows((const double*) S->z, (const double*) S->p, out, c, on, want);
    }
#endif
  }
  return 0;
}
/* The forward map of the lanes' cases (q, p lane-interleaved) into the rows rowidx[l] of
   out (nw entries a row: the nonzeros of the outputs flagged in want, 0: all, one output
   after another), for the lanes of act */
static void mtl_forward_rows(const double* q, const double* p, casadi_real* out,
                             const casadi_int* rowidx, const int* act,
                             const casadi_int* want) {
  static const casadi_int nnz[] = {MTL_FWD_NNZ};
  double o[MTL_NFO * MTL_W];
  double* res[MTL_FNOUT];
  const double* arg[2];
  casadi_int l, i, k, off, nw = 0;
  for (k = 0, off = 0; k < MTL_FNOUT; off += nnz[k] * MTL_W, ++k) {
    int on = !want || want[k];
    res[k] = on ? o + off : 0;
    nw += on ? nnz[k] : 0;
  }
  arg[0] = q; arg[1] = p;
  MTL_FWD(arg, res);
  for (l = 0; l < MTL_W; ++l) {
    casadi_real* row = out + rowidx[l] * nw;
    if (!act[l]) continue;
    for (k = 0; k < MTL_FNOUT; ++k) {
      const double* ok = res[k];
      if (ok) for (i = 0; i < nnz[k]; ++i) *row++ = ok[i * MTL_W + l];
    }
  }
}
/* The forward map of B cases: Q (., MTL_FQ), P (., MTD_NP) row-major -> out as
   mtl_forward_rows writes it; rows: the cases' row indices (0: 0 ... B-1). */
CASADI_SYMBOL_EXPORT void MTL_FORWARD(casadi_int B, const casadi_real* Q,
                                      const casadi_real* P, casadi_real* out,
                                      const casadi_int* rows, const casadi_int* want) {
  double q[MTL_FQ * MTL_W];
  mtlv p[MTD_NP];
  casadi_int b, l, i, prev[MTL_W], cl[MTL_W];
  int act[MTL_W];
  for (b = 0; b < B; b += MTL_W) {
    for (l = 0; l < MTL_W; ++l) {
      cl[l] = MTD_ROW(b + l < B ? b + l : B - 1);
      act[l] = b + l < B;
      for (i = 0; i < MTL_FQ; ++i) q[i * MTL_W + l] = Q[cl[l] * MTL_FQ + i];
      mtl_put_p(p, l, P + cl[l] * MTD_NP, b ? P + prev[l] * MTD_NP : 0);
      prev[l] = cl[l];
    }
    mtl_forward_rows(q, (const double*) p, out, cl, act, want);
  }
}
"""
