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
* the warm solve (``MTD_WARM``, the hot path) keeps the factor, its inverse (a chord step
  is then one product with it) and the last residual F with G = ∂F/∂p_S for the loads S
  it is affine in (:func:`linear_loads`: the tensions): from the last equilibrium under
  new loads the residual is F + G Δp, so the first chord step needs no evaluation.  A
  residual only predicted never passes the convergence test;
* phase B, where the chord does not contract: the damped Newton of
  :func:`modten_design.statics.newton.newton` (full evaluation at every trial point, the
  step bounded to ``max_step`` in max-norm, step halving on ½‖F‖² with Armijo's 1e-4, the
  max-norm stopping test).

Why: on a 20-unknown system a Newton step is a few microseconds of arithmetic, while the
Python around each evaluation (buffers, LAPACK wrappers, the loop) costs several times that.
The factorisation and the triangular solves run over contiguous rows, four at a time
(right-looking Cholesky with rank-4 updates, column-oriented substitutions) that the
compiler vectorises: written as dot products they were serial chains of dependent
additions, as slow as the evaluation itself (benchmarks/bench_hotpath.py prints the split).

A Jacobian that is not positive definite (an unstable point on the way), a stalled line
search or the iteration limit end the driver with a status other than :data:`CONVERGED`:
no answer, the caller solves that case its own way.  Machinery only: what F means is the
caller's.
"""
from __future__ import annotations

import math

import numpy as np

from .native_driver import DRIVER

__all__ = ["CONVERGED", "ITERATION_LIMIT", "STALLED", "NOT_FINITE", "NOT_DEFINITE",
           "FAILED", "BEYOND_BOUND", "MAX_UNKNOWNS", "BATCH_STEP", "CHAIN", "chol_solve_sx",
           "residual_function", "native_applies", "driver_source", "library_parts", "NativeNewton", "WarmNewton",
           "linear_loads", "linear_of", "MAX_LINEAR"]

#: Status codes of the C driver (BEYOND_BOUND: converged, but the hot entry's bound on
#: ``info[4]`` was not met).
(CONVERGED, ITERATION_LIMIT, STALLED, NOT_FINITE, NOT_DEFINITE, FAILED,
 BEYOND_BOUND) = range(7)

#: Largest system given a native Newton (the driver's dense n×n factor lives on the stack).
MAX_UNKNOWNS = 64
#: Cases per C call of a batch (~5 ms at 10 µs a case): Ctrl-C is seen between two calls.
BATCH_STEP = 512
#: Cases of one chain of :meth:`NativeNewton.solve_chain_batch`: it starts from straight (in
#: lanes, each of its stretches: a cold start costs a few full evaluations).
CHAIN = 256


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



#: At most this many parameters in the residual's load predictor (:func:`linear_loads`).
MAX_LINEAR = 16


def linear_loads(F, z, p) -> list:
    """Indices of the parameters ``p`` the residual ``F(z, p)`` (SX) is jointly affine in
    and that act along the whole chain (∂F/∂p_i nonzero in at least half of F's rows): the
    loads of a force-controlled structure (tensions, gravity, a tip
    force), not the per-joint coefficients.  Empty when there are more than
    :data:`MAX_LINEAR`.  From these, :func:`driver_source`'s warm solve predicts the
    residual at the last equilibrium under new loads without evaluating it."""
    import casadi as ca
    Jp = ca.jacobian(F, p)
    sp = Jp.sparsity()
    counts = np.diff(np.asarray(sp.colind()))
    half = (F.numel() + 1) // 2
    cand = [i for i in range(p.numel()) if counts[i] >= half and
            not ca.depends_on(Jp[:, i], p[i])]
    while cand:
        ps = ca.vertcat(*[p[i] for i in cand])
        keep = [i for i in cand if not ca.depends_on(Jp[:, i], ps)]
        if keep == cand:
            break
        cand = keep
    return cand if len(cand) <= MAX_LINEAR else []


def residual_function(system, *, residual=0, linear=None):
    """casadi Function ``(z, p) -> (F, G)``: output ``residual`` of ``system`` alone (the
    driver's trial points cost a third of a full evaluation) and G = ∂F/∂p[linear]
    (``linear``: the parameters F is jointly affine in, default :func:`linear_loads`;
    6 % more instructions on the 10-module example, with common subexpressions).  The
    indices are written into G's output name (:func:`linear_of` reads them back)."""
    import casadi as ca
    z = ca.SX.sym("z", system.size1_in(0))
    p = ca.SX.sym("p", system.size1_in(1))
    F = system(z, p)[residual]
    if linear is None:
        linear = linear_loads(F, z, p)
    linear = sorted(int(i) for i in linear)
    G = ca.jacobian(F, ca.vertcat(*[p[i] for i in linear])) if linear else \
        ca.SX(F.numel(), 0)
    return ca.Function(f"{system.name()}res", [z, p], [F, G], ["z", "p"],
                       ["F", "G_" + "_".join(map(str, linear))], {"cse": True})


def linear_of(res_fn) -> list:
    """The parameter indices of :func:`residual_function`'s G output (from its name)."""
    tail = res_fn.name_out(1)[2:]
    return [int(x) for x in tail.split("_")] if tail else []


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


def _column_major_dense(rows, cols, n) -> bool:
    """Whether triplets (rows, cols) list every entry of an n×n matrix column by column."""
    return (len(rows) == n * n and all(r == i % n for i, r in enumerate(rows)) and
            all(c == i // n for i, c in enumerate(cols)))


#: Largest system (casadi instructions of its full evaluation) whose library also gets the
#: SIMD-lane Newton (:mod:`.lanes_driver`): the lanes roughly double the compile time
#: (10 modules: 20 unknowns, 10,935 instructions, 4.7 s -> 12 s at -O3).
LANES_MAX_INSTRUCTIONS = 30000


def lanes_source(system, res_fn, forward, *, residual=0) -> str:
    """The SIMD-lane Newton and forward map of ``system`` (:mod:`.lanes_driver`), or "" where
    they do not apply (a sparse residual or Jacobian, an operation without a lane form, a
    system above :data:`LANES_MAX_INSTRUCTIONS`, a forward map of other parameters)."""
    from .lanes import PRELUDE, WIDTH, lane_source, lanes_apply
    from .lanes_driver import LANES_DRIVER
    nz, np_ = system.size1_in(0), system.size1_in(1)
    if (forward is None or system.n_instructions() > LANES_MAX_INSTRUCTIONS or
            system.sparsity_out(residual).nnz() != nz or forward.n_in() != 2 or
            forward.size1_in(1) != np_ or
            not all(lanes_apply(f) for f in (system, res_fn, forward))):
        return ""
    nnz = [forward.nnz_out(i) for i in range(forward.n_out())]
    name = system.name()
    lin = set(linear_of(res_fn))
    not_lin = ", ".join("0" if i in lin else "-1" for i in range(np_))
    head = (f"#define MTL_SYS mtl_sys\n#define MTL_RES mtl_res\n#define MTL_FWD mtl_fwd\n"
            f"#define MTL_CHAIN {name}_lanes_chain\n"
            f"#define MTL_FORWARD {name}_lanes_forward\n"
            f"#define MTL_FQ {forward.size1_in(0)}\n#define MTL_FNOUT {forward.n_out()}\n"
            f"#define MTL_NFO {sum(nnz)}\n"
            f"#define MTL_FWD_NNZ {', '.join(map(str, nnz))}\n"
            f"static const long long mtl_not_lin[] = {{{not_lin}}};\n")
    tail = (f"CASADI_SYMBOL_EXPORT casadi_int {name}_lanes_forward_size(void) "
            f"{{ return MTL_NFO; }}\n"
            # k = -1: the outputs; k = -2, -3, ...: the first, second, ... one's nonzeros
            f"CASADI_SYMBOL_EXPORT casadi_int {name}_lanes_forward_nnz(casadi_int k) "
            f"{{ static const casadi_int n[] = {{MTL_FWD_NNZ}}; "
            f"return k == -1 ? MTL_FNOUT : n[-2 - k]; }}\n")
    # compilers without GCC's vector extensions and __builtin_convertvector (GCC < 9)
    # build the library without the lanes: the batch then takes the scalar chains
    return ("#if defined(__clang__) || (defined(__GNUC__) && __GNUC__ >= 9)\n" +
            PRELUDE % {"w": WIDTH} + lane_source(system, "mtl_sys") +
            lane_source(res_fn, "mtl_res") + lane_source(forward, "mtl_fwd") + head +
            LANES_DRIVER + tail + "#endif\n")


def driver_source(system, res_fn, *, residual=0, jacobian=2, forward=None) -> str:
    """The C driver for ``system`` and its residual Function ``res_fn`` (appended to their
    generated source): sizes and the outputs' sparsity patterns are baked in; with
    ``forward`` (the structure's forward map), the SIMD-lane Newton and forward map too
    where they apply (:func:`lanes_source`)."""
    name = system.name()
    nz, np_ = system.size1_in(0), system.size1_in(1)
    spF = system.sparsity_out(residual)
    spJ = system.sparsity_out(jacobian)
    rF, _ = spF.get_triplet()
    rJ, cJ = spJ.get_triplet()
    lin = linear_of(res_fn)
    rG, cG = res_fn.sparsity_out(1).get_triplet()
    head = (f"#define MTD_NZ {nz}\n#define MTD_NP {np_}\n"
            f"#define MTD_NF {spF.nnz()}\n#define MTD_NJ {spJ.nnz()}\n"
            f"#define MTD_NOUT {system.n_out()}\n"
            f"#define MTD_DENSE {int(_column_major_dense(rJ, cJ, nz))}\n"
            f"#define MTD_SZ_ARG {max(system.sz_arg(), res_fn.sz_arg())}\n"
            f"#define MTD_SZ_RES {max(system.sz_res(), res_fn.sz_res())}\n"
            f"#define MTD_IF {residual}\n#define MTD_IJ {jacobian}\n"
            f"#define MTD_SYS {name}\n#define MTD_RES {res_fn.name()}\n"
            f"#define MTD_SOLVE {name}_solve\n#define MTD_BATCH {name}_solve_batch\n"
            f"#define MTD_WARM {name}_solve_warm\n"
            f"#define MTD_WARM_BATCH {name}_solve_warm_batch\n"
            f"#define MTD_CHAIN_BATCH {name}_solve_chain_batch\n"
            f"#define MTD_FACTOR_SIZE {name}_factor_size\n"
            f"#define MTD_HOT {name}_solve_hot\n"
            f"#define MTD_NL {len(lin)}\n#define MTD_NG {len(rG)}\n")
    arrays = (_c_array("mtd_f_row", rF) + _c_array("mtd_j_row", rJ) +
              _c_array("mtd_j_col", cJ) + _c_array("mtd_lin", lin) +
              _c_array("mtd_g_row", rG) + _c_array("mtd_g_col", cG))
    lanes = lanes_source(system, res_fn, forward, residual=residual) \
        if _column_major_dense(rJ, cJ, nz) else ""
    return head + arrays + DRIVER + lanes


def library_parts(system, *, residual=0, jacobian=2, forward=None):
    """(extra Functions, appended C) of the native-Newton library of ``system``: its
    residual Function and the driver, for :func:`~modten_design.codegen.compile_library`
    (``also=``, ``extra=``).  The library also holds ``system`` itself, so the same file
    serves :class:`~modten_design.codegen.CompiledFunction`; with ``forward``, the lanes
    (:func:`driver_source`)."""
    res_fn = residual_function(system, residual=residual)
    return (res_fn,), driver_source(system, res_fn, residual=residual, jacobian=jacobian,
                                    forward=forward)


class NativeNewton:
    """The compiled Newton of a system Function (:func:`native_applies`), called through
    ctypes (the library is :func:`library_parts`' or one built elsewhere, ``library=``).

    ``solve(z, p, tol, max_iter, max_step)`` -> (status, iterations, residual, z) for one
    case; ``solve_batch(Z, P, ...)`` -> (status (B,), iterations (B,), residual (B,), Z) for
    many.  Each instance owns its buffers: one per thread (:meth:`private`).
    """

    def __init__(self, system, *, flags=("-O1",), cache_dir=None, library=None,
                 forward=None):
        import ctypes

        from .compiler import compile_library
        if library is None:
            also, extra = library_parts(system, forward=forward)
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
        chain = getattr(lib, f"{name}_solve_chain_batch")
        chain.restype = None
        chain.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 9
        self._solve, self._batch, self._warm_batch = solve, batch, warm_batch
        self._chain_batch = chain
        #: Whether the library holds the SIMD-lane Newton and forward map (:mod:`.lanes`);
        #: ``lanes_forward_size``: the forward map's nonzeros a case.
        self.lanes, self.lanes_forward_size, self.lanes_forward_nnz = False, 0, ()
        if hasattr(lib, f"{name}_lanes_chain"):
            lc = getattr(lib, f"{name}_lanes_chain")
            lc.restype = ctypes.c_int
            lc.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 10
            lf = getattr(lib, f"{name}_lanes_forward")
            lf.restype = None
            lf.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 5
            size = getattr(lib, f"{name}_lanes_forward_size")
            size.restype, size.argtypes = ctypes.c_longlong, []
            nnz = getattr(lib, f"{name}_lanes_forward_nnz")
            nnz.restype, nnz.argtypes = ctypes.c_longlong, [ctypes.c_longlong]
            self._lanes_chain, self._lanes_forward = lc, lf
            self.lanes, self.lanes_forward_size = True, int(size())
            #: Nonzeros of each output of the lanes' forward map.
            self.lanes_forward_nnz = tuple(int(nnz(-2 - k)) for k in range(int(nnz(-1))))
        size = getattr(lib, f"{name}_factor_size")     # absent in an older driver: rebuild
        size.restype, size.argtypes = ctypes.c_longlong, []
        #: Length of a kept-factor buffer of the warm driver (``MTD_WARM``).
        self.factor_size = int(size())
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
        factors = np.zeros((max(len(ranges), 1), self.factor_size))

        def work(k, a, b):
            t = twins[k]
            t._warm_batch(b - a, Z[a:].ctypes.data, P[a:].ctypes.data, opt.ctypes.data,
                          info[a:].ctypes.data, status[a:].ctypes.data, t._ptr[4],
                          t._ptr[5], factors[k].ctypes.data)
        run_parts(work, ranges, step=BATCH_STEP)
        self.last_evaluations = info[:, 2:4].astype(int)
        return status, info[:, 0].astype(int), info[:, 1], Z

    def solve_chain_batch(self, Z, P, tol, max_iter, max_step, threads=1, refine=1e-3,
                          order=None, forward=None, want=None):
        """The cases (rows of ``P`` (B, np)) as paths of alike cases (``MTD_CHAIN_BATCH``,
        in SIMD lanes where the library has them): ``order`` (default: as given) cut into
        chains of :data:`CHAIN` cases, each from the row of ``Z`` of its first case; every
        later case of a chain starts from the end of the one before it moved along that
        case's tangent, with a factor of its own.  ``threads`` workers take the chains as
        each becomes free (whole chains: the result does not depend on the thread count).
        ``forward`` (lanes only, where the forward map's q is z): a C-ordered (B, width)
        array the forward map of each case is written into at the end of its solve, as
        :meth:`forward_batch` writes it (``want``: its outputs).  Returns as
        :meth:`solve_batch`, rows in the cases' own order; a case that fails keeps its
        start."""
        from .parallel import run_queue, thread_count
        B = len(Z)
        order = np.arange(B, dtype=np.int64) if order is None else \
            np.ascontiguousarray(order, dtype=np.int64)
        if order.shape != (B,) or (B and (order.min() < 0 or order.max() >= B or
                                          np.bincount(order, minlength=B).max() != 1)):
            raise ValueError(f"solve_chain_batch needs an order of {B} row indices, each "
                             "once")
        chains = [(a, min(B, a + CHAIN)) for a in range(0, B, CHAIN)]
        workers = min(len(chains), thread_count(threads, B)) if B else 1
        Z, P, info, status, _, _ = self._batch_buffers("solve_chain_batch", Z, P, 1)
        Z = Z[order]                            # in the chains' order while solved
        twins = self._twins(workers)
        opt = np.array([tol, max_iter, max_step, refine, 1.0], dtype=float)
        factors = np.zeros((workers, self.factor_size))
        lanes = self.lanes
        flags, width = self._forward_layout(want)
        if forward is not None:
            if not lanes or forward.shape != (B, width) or not forward.flags.c_contiguous \
                    or forward.dtype != np.float64:
                raise ValueError(f"forward must be a C-ordered ({B}, {width}) float array "
                                 "of a library with lanes")
        fout = [None if forward is None else forward.ctypes.data,
                None if flags is None else flags.ctypes.data]

        def work(k, chain):                     # one chain, by worker k
            a, b = chain
            t = twins[k]
            own = (Z[a:].ctypes.data, P.ctypes.data, opt.ctypes.data, info[a:].ctypes.data,
                   status[a:].ctypes.data)
            rows = order[a:b]
            if lanes:                           # its stretches side by side in SIMD lanes
                t._lanes_chain(b - a, *own, t._ptr[4], t._ptr[5], rows.ctypes.data, *fout)
            else:
                factors[k] = 0.0                # a chain starts afresh
                t._chain_batch(b - a, *own, t._ptr[4], t._ptr[5], factors[k].ctypes.data,
                               rows.ctypes.data)
        run_queue(work, chains, workers)        # chains of unequal cost: taken as due
        back = np.empty(B, dtype=np.intp)       # the chains' order -> the cases' own
        back[order] = np.arange(B)
        info, status, Z = info[back], status[back], Z[back]
        self.last_evaluations = info[:, 2:4].astype(int)
        return status, info[:, 0].astype(int), info[:, 1], Z

    def forward_batch(self, Q, P, threads=1, out=None, rows=None, want=None):
        """The structure's forward map (the one its library was built with, see
        :func:`lanes_source`) at every row of ``Q`` (B, nq) and ``P`` (B, np), in SIMD
        lanes: (B, nonzeros), per case the nonzeros of its outputs one output after
        another: all of them (:attr:`lanes_forward_size`), or those of the outputs flagged
        in ``want`` (a sequence of bools, one an output).  ``out``: where to write them;
        ``rows``: only those rows.  Only where :attr:`lanes`."""
        from .parallel import run_parts, split, thread_count
        if not self.lanes:
            raise ValueError("this library has no lane forward map")
        Q = np.ascontiguousarray(Q, dtype=float)
        P = np.ascontiguousarray(P, dtype=float)
        B = len(Q)
        flags, width = self._forward_layout(want)
        if out is None:
            out = np.empty((B, width))
        rows = np.arange(B, dtype=np.int64) if rows is None else \
            np.ascontiguousarray(rows, dtype=np.int64)
        if P.shape != (B, self.np) or Q.ndim != 2 or out.shape != (B, width) or \
                not out.flags.c_contiguous or \
                (len(rows) and (rows.min() < 0 or rows.max() >= B)):
            raise ValueError(f"forward_batch needs Q (B, nq), P ({B}, {self.np}), a "
                             f"C-ordered out ({B}, {width}) and rows in 0...{B - 1}, got "
                             f"{Q.shape}, {P.shape} and {out.shape}")
        ranges = split(len(rows), thread_count(threads, len(rows))) if len(rows) else []
        wp = None if flags is None else flags.ctypes.data

        def work(k, a, b):
            self._lanes_forward(b - a, Q.ctypes.data, P.ctypes.data, out.ctypes.data,
                                rows[a:b].ctypes.data, wp)
        run_parts(work, ranges, step=BATCH_STEP)
        return out

    def _forward_layout(self, want):
        """(output flags as a C array or None, nonzeros a case) of the lanes' forward map
        for ``want`` (None: every output)."""
        if want is None:
            return None, self.lanes_forward_size
        flags = np.asarray(want, dtype=np.int64)
        if len(flags) != len(self.lanes_forward_nnz):
            raise ValueError(f"want must flag each of the {len(self.lanes_forward_nnz)} "
                             f"outputs, got {len(flags)}")
        return flags, sum(n for n, f in zip(self.lanes_forward_nnz, flags) if f)

    def warm(self, *, tol=1e-10, max_iter=60, max_step=0.5, refine=1e-3,
             block=1, bound=math.inf) -> "WarmNewton":
        """A :class:`WarmNewton` on this library: buffers of its own, a kept factor."""
        return WarmNewton(self, tol=tol, max_iter=max_iter, max_step=max_step, refine=refine,
                          block=block, bound=bound)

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


class WarmNewton:
    """The native Newton of one library with preallocated buffers and a factorisation kept
    from one solve to the next (``MTD_WARM``): the hot path of a loop of alike solves.

    The caller writes the parameters into :attr:`p` (and, to start elsewhere, the start
    into :attr:`z`), calls :meth:`solve` and reads :attr:`z` and :attr:`info` (iterations,
    residual max-norm, full and residual evaluations, the largest squared norm of the
    blocks of ``block`` entries of z).  A solve that does not converge
    leaves :attr:`z` at its start.  ``bound``: a converged solve whose ``info[4]`` is not
    below it returns :data:`BEYOND_BOUND` (z at its end, the start in the kept buffer: see
    :meth:`restore_start`).  Not thread-safe: one per thread.

    The call is ``MTD_HOT`` (one argument: an array of the buffers' addresses), which costs
    a third of a ctypes call with the seven pointers of ``MTD_WARM``.
    """

    __slots__ = ("z", "p", "opt", "info", "factor", "status", "_fn", "_arg", "_ptrs", "_iw",
                 "_w", "_lib")

    def __init__(self, newton, *, tol=1e-10, max_iter=60, max_step=0.5, refine=1e-3,
                 block=1, bound=math.inf):
        import ctypes
        twin = newton.private()             # work arrays of its own
        self._lib = twin._lib
        self._iw, self._w = twin._iw, twin._w
        self.z = np.zeros(newton.nz)
        self.p = np.zeros(newton.np)
        self.opt = np.array([tol, max_iter, max_step, refine, block, bound], dtype=float)
        self.info = np.zeros(5)
        self.factor = np.zeros(newton.factor_size)
        self.status = -1
        fn = getattr(self._lib, f"{newton.name}_solve_hot")
        fn.restype = ctypes.c_int
        fn.argtypes = None                   # the address passed as a prepared c_void_p
        self._fn = fn
        self._ptrs = (ctypes.c_void_p * 7)(*[a.ctypes.data for a in
                                            (self.z, self.p, self.opt, self.info, self._iw,
                                             self._w, self.factor)])
        self._arg = ctypes.c_void_p(ctypes.addressof(self._ptrs))

    def solve(self) -> int:
        """Newton from :attr:`z` for :attr:`p`; the status (0: converged)."""
        self.status = status = self._fn(self._arg)
        return status

    def restore_start(self) -> None:
        """Back to the last solve's start (after :data:`BEYOND_BOUND`)."""
        n = len(self.z)
        self.z[:] = self.factor[n * n + n:n * n + 2 * n]

    def forget(self) -> None:
        """Drop the kept factor (and the residual kept with it): the next solve starts
        with a full evaluation."""
        n = len(self.z)
        self.factor[n * n + 2 * n] = 0.0
        self.factor[-1] = 0.0
