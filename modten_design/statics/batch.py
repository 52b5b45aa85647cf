"""Many independent load cases at once: :func:`solve_shapes` -> :class:`ShapeBatch`.

The cases share one structure (robot, model choices, the loads other than the tendons'), so
Newton runs in lockstep over the whole batch: the solver's system is evaluated for blocks of
cases by one call of a mapped casadi Function (``Function.map``; compiled C once built), the
Newton systems are solved together (batched Cholesky where the Jacobian is the symmetric
Hessian of an energy, batched LU otherwise), each case with its own backtracking line search
and active set.  Where the structure's native Newton is compiled (force control, no
contact), the whole Newton runs in C along a path through the cases (their order on a
Hilbert curve in load space, :mod:`.pathorder`, cut into chains of
:data:`~modten_design.codegen.native.CHAIN` cases that the threads take as each becomes
free; four stretches of a chain at once in SIMD lanes where the library has them): each
case starts from the equilibrium of the case before it moved along that case's tangent.  Otherwise cases
start from the solved case nearest in load space (seeds first, then waves of cases whose
nearest solved neighbour is ever closer): a path of cases warm-starts along itself, a grid
from its coarser levels.

Every case is then checked as :func:`~modten_design.statics.solve_shape` checks it (residual
at the final point, tendons that no longer bend their joints toward their side); a case the
lockstep Newton leaves unconverged is solved alone by ``solve_shape`` (line search, load
continuation), and reported unconverged only if that fails too: never a false ``converged``.

The result is arrays, not ``Shape`` objects; stability is not judged (solve a case with
``solve_shape`` for that).

Examples
--------
>>> from modten_design.robot import JointSpec, SegmentSpec, Module, Tendon, Robot
>>> m = Module(JointSpec(0.024, stiffness=0.2), SegmentSpec(0.035, 0.03, 0.016))
>>> robot = Robot("three", (m,) * 3, (Tendon("T1", 0.011, 0.0, 2),), gravity=(0, 0, 0))
>>> batch = solve_shapes(robot, [{"T1": t} for t in (1.0, 2.0, 3.0)], compiled=False)
>>> bool(batch.success), batch.lam.shape, round(float(batch.lam[2, 0]), 4)
(True, (3, 3), 0.1806)
"""
from __future__ import annotations

import numpy as np

from ..codegen.parallel import thread_twin
from ..errors import ConvergenceError, ParameterError
from .chainpath import LaneForward, solve_chains
from .loads import Loads
from .shapebatch import STATUS_CODES, ShapeBatch
from .lockstep import (BATCH_FLAGS, CHUNK, MAX_LOCKSTEP_ITER, SMALL_CHUNK, FusedNewton,
                       Lockstep, Mapped, fused_step, residual_only,
                       seed_waves, solve_lockstep)

__all__ = ["ShapeBatch", "solve_shapes"]

CONVERGED, NOT_CONVERGED, UNPHYSICAL = STATUS_CODES
#: The forward map's outputs a batch reports at once (frames are made on first use).
LEAN_OUTPUTS = ("pivots", "top", "tip", "dirs", "turn", "twist")

# =========================================================================== load cases
def _case_arrays(robot, loads_batch, shared):
    """(T (B, m) N, pulls (B, m) m, pulled mask (m,), shared Loads, cases tuple)."""
    names = robot.tendon_names
    index = {nm: j for j, nm in enumerate(names)}
    m = len(names)
    if isinstance(loads_batch, np.ndarray):
        arr = np.asarray(loads_batch, float)
        if arr.ndim != 2 or arr.shape[1] != m or not np.isfinite(arr).all() or (arr < 0).any():
            raise ParameterError(f"loads_batch as an array must be (cases, {m}) finite "
                                 f"tensions >= 0 N in the order {', '.join(names)}, got shape "
                                 f"{arr.shape}")
        return arr.copy(), np.zeros_like(arr), np.zeros(m, bool), shared, None
    try:
        cases = tuple(loads_batch)
    except TypeError:
        raise ParameterError("loads_batch must be a sequence of dicts tendon name -> N, of "
                             f"Loads, or a (cases, tendons) array; got "
                             f"{type(loads_batch).__name__}") from None
    if not cases:
        raise ParameterError("loads_batch is empty")
    B = len(cases)
    T, U = np.zeros((B, m)), np.zeros((B, m))
    pulled = np.zeros((B, m), bool)
    common = None
    for k, case in enumerate(cases):
        if isinstance(case, Loads):
            rest = case.replace(tensions=None, pulls=None)
            if common is None:
                common = rest
            elif rest != common:
                raise ParameterError(f"loads_batch[{k}] differs from loads_batch[0] in more "
                                     "than tensions and pulls (the batch shares one "
                                     "structure and the other loads)")
            tens, pulls = case.tensions, case.pulls
        elif isinstance(case, dict):
            if case and ("tensions" in case or "pulls" in case):
                tens, pulls = case.get("tensions") or {}, case.get("pulls") or {}
            else:
                tens, pulls = case, {}
        else:
            raise ParameterError(f"loads_batch[{k}] must be a dict tendon name -> N or a "
                                 f"Loads, got {type(case).__name__}")
        for what, values, out in (("tensions", tens, T), ("pulls", pulls, U)):
            for name, v in values.items():
                j = index.get(name)
                if j is None:
                    robot.tendon(name)              # raises naming the known tendons
                try:
                    out[k, j] = v
                except (TypeError, ValueError):
                    raise ParameterError(f"loads_batch[{k}] {what}[{name!r}] must be a "
                                         f"number, got {v!r}") from None
                if what == "pulls":
                    pulled[k, j] = True
    for what, arr in (("tensions", T), ("pulls", U)):
        bad = ~np.isfinite(arr) | ((arr < 0) if what == "tensions" else False)
        if bad.any():                   # pulls are signed commands (a release is < 0)
            k, j = map(int, np.argwhere(bad)[0])
            raise ParameterError(f"loads_batch[{k}] {what}[{names[j]!r}] must be finite"
                                 + (" and >= 0 (tendons only pull)" if what == "tensions"
                                    else "") + f", got {arr[k, j]}")
    if common is not None:
        if any(not isinstance(c, Loads) for c in cases):
            raise ParameterError("loads_batch mixes Loads and dicts: give one kind")
        shared = common
    mask = pulled[0]
    if (pulled != mask).any():
        raise ParameterError("loads_batch: every case must pull the same tendons "
                             "(displacement control is part of the structure)")
    length = robot.total_length()
    if (np.abs(U) > length).any():
        raise ParameterError(f"loads_batch: a pull is longer than the robot ({length:g} m): "
                             "pulls are in metres in the API")
    return T, U, mask, shared, cases


# =========================================================================== public
def solve_shapes(robot, loads_batch, *, gravity=True, tip_force=None, forces=(), moments=(),
                 contact=True, twist=False, torsion_stiffness=None, planar="auto", tol=1e-10,
                 max_iter=60, max_step=0.5, compiled="auto", warm=True,
                 fallback=True, options=None, threads=None) -> ShapeBatch:
    """Equilibrium shapes of ``robot`` for many independent load cases at once.

    Parameters
    ----------
    robot : Robot
    loads_batch : sequence or array
        The cases: dicts tendon name -> N (force control), dicts
        ``{"tensions": {...}, "pulls": {...}}`` (pulls in m), :class:`Loads` objects (equal
        but for their tensions and pulls), or a ``(cases, tendons)`` array of tensions, N,
        in the robot's tendon order.  Every case must pull the same tendons.
    gravity, tip_force, forces, moments, contact :
        The loads all cases share, as in :func:`~modten_design.statics.solve_shape`
        (ignored for :class:`Loads` cases, which carry their own).
    twist, torsion_stiffness, planar, tol, max_iter, max_step :
        As in ``solve_shape``; ``planar="auto"`` solves in a plane when every case is
        planar in the same plane.
    compiled : "auto", True or False
        "auto": casadi's virtual machine until the structure's batch library is built in
        the background (it starts after 30 cases; later batches use it); True: compile now
        (seconds, once per machine); False: never.
    warm : bool
        Start cases from a neighbour in load space (default: the case before on the path,
        or the nearest solved one), else all from straight.
    fallback : bool
        Solve cases the lockstep Newton leaves unconverged alone with ``solve_shape``.
    options : SolverOptions, optional
        ``twist``, ``torsion_stiffness``, ``planar``, ``tol``, ``max_iter``, ``max_step``
        and ``compiled`` at once (then not as keywords).
    threads : int, optional
        Threads for the compiled evaluations (the cases are split between them; each
        gets at least 16).  Default: the cores this process may use, at most 8; 1 keeps
        everything in the calling thread.

    Returns
    -------
    ShapeBatch
        ``converged`` False (with ``status``) where no physical equilibrium was found.
    """
    from ..physics import build_model
    from .solver import planar_axis, solve_shape

    if options is not None:
        from .loads import SolverOptions
        if not isinstance(options, SolverOptions):
            raise ParameterError(f"options must be a SolverOptions, got "
                                 f"{type(options).__name__}")
        given = dict(twist=twist, torsion_stiffness=torsion_stiffness, planar=planar,
                     tol=tol, max_iter=max_iter, max_step=max_step, compiled=compiled)
        defaults = dict(twist=False, torsion_stiffness=None, planar="auto", tol=1e-10,
                        max_iter=60, max_step=0.5, compiled="auto")
        both = [k for k, v in given.items() if v is not defaults[k] and v != defaults[k]]
        if both:
            raise ParameterError(f"{both[0]} given both in options and as a keyword")
        twist, torsion_stiffness, planar = (options.twist, options.torsion_stiffness,
                                            options.planar)
        tol, max_iter, max_step = options.tol, options.max_iter, options.max_step
        compiled = options.compiled
    if not (compiled == "auto" or isinstance(compiled, (bool, np.bool_))):
        raise ParameterError(f"compiled must be 'auto', True or False, got {compiled!r}")
    if threads is not None and (isinstance(threads, bool) or not
                                isinstance(threads, (int, np.integer)) or threads < 1):
        raise ParameterError(f"threads must be an integer >= 1 or None, got {threads!r}")
    if planar not in ("auto", True, False):
        raise ParameterError(f"planar must be 'auto', True or False, got {planar!r}")
    shared = Loads(gravity=gravity, tip_force=tip_force, forces=tuple(forces or ()),
                   moments=tuple(moments or ()), contact=contact)
    T, U, mask, shared, cases = _case_arrays(robot, loads_batch, shared)
    res_l = shared.resolve(robot)
    names = robot.tendon_names
    B, m = T.shape
    if torsion_stiffness is not None:
        kt = np.asarray(torsion_stiffness, float).reshape(-1)
        if kt.size != robot.n_modules or not np.isfinite(kt).all() or (kt <= 0).any():
            raise ParameterError(f"torsion_stiffness must be {robot.n_modules} finite values "
                                 f"> 0 (N·m/rad), got {torsion_stiffness!r}")
    else:
        kt = None

    # one plane for all cases, or 3D
    u = None
    if planar in ("auto", True):
        loaded = (T > 0) | mask[None, :]
        codes = loaded.astype(np.int64) @ (1 << np.arange(m, dtype=np.int64))
        codes = np.flatnonzero(np.bincount(codes, minlength=1 << m)) if m <= 16 else \
            np.unique(codes)            # the distinct sets of loaded tendons
        kinds = [tuple(bool(c >> j & 1) for j in range(m)) for c in codes]
        axes = [planar_axis(robot, {nm: 1.0 for nm, on in zip(names, kind) if on}, {},
                            res_l.gravity, res_l.tip_force, res_l.forces, res_l.moments,
                            res_l.contact) for kind in kinds]
        if all(a is not None for a in axes) and all(abs(abs(a @ axes[0]) - 1) < 1e-12
                                                    for a in axes):
            u = axes[0]
        if planar is True and u is None:
            raise ParameterError("planar=True but the cases are not all in one plane through "
                                 "the robot's axis")
    is_planar = u is not None
    model = build_model(robot, twist=twist, planar=is_planar,
                        force_modules=[f[0] for f in res_l.forces],
                        moment_modules=[mm[0] for mm in res_l.moments],
                        with_obstacles=res_l.contact, friction=bool(res_l.friction))
    p0 = model.params(robot, gravity=res_l.gravity, tip_force=res_l.tip_force,
                      forces=res_l.forces, moments=res_l.moments, planar_axis=u,
                      torsion_stiffness=kt, friction=res_l.friction)
    L = model.layout
    P = np.empty((B, len(p0)))
    P[:] = p0
    P[:, L["tension"]] = np.where(mask[None, :], 0.0, T)
    P[:, L["pull"]] = U
    sysd = model.system(tuple(bool(b) for b in mask), res_l.contact)
    nq, nd, nc, nz = model.q_size, sysd["nd"], sysd["nc"], sysd["nz"]
    sc = np.zeros(0)
    if nd + nc:                         # constraint rows scaled to N, as in solve_shape
        kref = float(np.median(p0[L["k_bend"]]))
        rt = [t.radius for j, t in enumerate(robot.tendons) if mask[j]]
        c_t = kref / float(np.median(rt)) ** 2 if rt else 1.0
        c_g = kref / (0.5 * robot.total_length()) ** 2
        sc = np.concatenate([np.full(nd, c_t), np.full(nc, c_g)])
    symmetric = nd + nc == 0 and model.has_potential and not model.spec.friction
    from ..codegen import CompiledFunction, auto
    reg = auto.registry
    # the forward outputs a batch reports (frames are made on first use, from the full map)
    lean = reg.derived(model.forward, "batch outputs", lambda: _lean_forward(model.forward))

    def evaluators(fn, chunk=CHUNK, forward=lean):
        """(mapped fn, mapped forward) through the auto machinery; B cases count B."""
        mf = reg.mapped(forward, CHUNK)
        mfn = reg.mapped(fn, chunk)
        cs, cf = auto.evaluators(mfn, mf, compiled, weight=B, flags=BATCH_FLAGS)
        return Mapped(cs, mfn, chunk), Mapped(cf, mf), isinstance(cs, CompiledFunction)

    kkt_fn = sysd["KKT"]
    lock_iter = min(max_iter, MAX_LOCKSTEP_ITER)
    tension = L["tension"]
    def on_disk(tag, build):
        """A Function derived from the system, built once per process, and kept on disk
        across processes (building the written-out Cholesky takes ~1 s at 10 modules)."""
        def make():
            from ..codegen import cached_function
            key = ("statics.batch", tag, tension.start, tension.stop, reg.derived(
                kkt_fn, "digest", lambda: _digest(kkt_fn)))
            return cached_function(key, build, cache_dir=reg.cache_dir, min_build_s=0.1)
        return reg.derived(kkt_fn, tag, make)

    native = _native_newton(kkt_fn, model.forward, compiled, B) if symmetric else None
    step_fn = on_disk("step", lambda: fused_step(kkt_fn, tension)) \
        if symmetric and native is None else None
    Z = np.zeros((B, nz))
    A = np.zeros((B, nd + nc), bool)
    X = np.concatenate([T, U], axis=1)
    Xt = np.ascontiguousarray(X.T)      # reductions along rows are the fast ones
    span = Xt.max(axis=1) - Xt.min(axis=1)
    X = X[:, span > 0] / span[span > 0]
    if native is None:
        waves = seed_waves(X) if warm else [(np.arange(B), np.full(B, -1))]
    ok = np.zeros(B, bool)
    its = np.zeros(B, int)
    res = np.full(B, np.inf)
    general = np.ones(B, bool)
    flat = None                        # the lanes' forward map of every case, if made
    if native is not None:             # the whole Newton in C
        fwd = LaneForward.of(native, model.forward, LEAN_OUTPUTS) if warm else None
        is_compiled = True
        if fwd is None:
            res_fn = reg.derived(kkt_fn, "residual", lambda: residual_only(kkt_fn))
            _, fwd, compiled_forward = evaluators(res_fn)
            if not warm:               # (the chains' results count as compiled throughout)
                is_compiled = compiled_forward
        if warm:                       # along a path of cases
            st, its, res, Z, flat = solve_chains(
                native, X, P, tol, lock_iter, max_step, threads,
                fwd if isinstance(fwd, LaneForward) else None)
        else:                          # every case from straight
            st, its, res, Zn = native.solve_batch(np.zeros((B, nz)), P, tol, lock_iter,
                                                  max_step, threads)
            Z = np.where((st == 0)[:, None], Zn, 0.0)   # a failed case: from straight again
        ok = st == 0
        general = ~ok
    elif step_fn is not None:          # fused path: tangent predictor from the neighbour
        step, fwd, is_compiled = evaluators(step_fn, SMALL_CHUNK)
        res_fn = reg.derived(kkt_fn, "residual", lambda: residual_only(kkt_fn))
        check = evaluators(res_fn)[0]
        fused = FusedNewton(step, nq, check)
        if len(waves) > 1:      # the last wave needs no tangents: a cheaper step
            step0_fn = on_disk("step0", lambda: fused_step(kkt_fn, tension, tangent=False))
            fused_last = FusedNewton(evaluators(step0_fn)[0], nq, check)
        S = np.zeros((B, m, nq))
        for w, (idx, src) in enumerate(waves):
            has = (src >= 0) & ok[np.maximum(src, 0)]
            if has.any():
                i, j = idx[has], src[has]
                Z[i] = Z[j] + np.einsum("bji,bj->bi", S[j], T[i] - T[j])
            last = w == len(waves) - 1
            o, i_, r_, g_, S_ = (fused_last if last and w else fused).run(
                Z, P, idx, tol, lock_iter, max_step, tangent=not last)
            ok[idx], its[idx], res[idx], general[idx] = o, i_, r_, g_
            if not last:
                S[idx] = S_
    gen = np.nonzero(general)[0]
    if len(gen):                       # the general path: active sets, LU
        kkt, fwd_general, compiled_general = evaluators(kkt_fn)
        if flat is None:               # (the lanes' forward map stays, if made)
            fwd, is_compiled = fwd_general, compiled_general
        sys_ = Lockstep(kkt, nq, nz, sc, symmetric)
        if nd + nc:
            C0 = kkt(Z[gen], P[gen])[1][:, 0, :]
            A[gen] = (Z[gen, nq:] > 0) | (C0 < 0)
        if step_fn is not None or native is not None:
            waves = [(gen, np.full(len(gen), -1))]
        for idx, src in waves:
            has = (src >= 0) & ok[np.maximum(src, 0)]
            if has.any():
                Z[idx[has]] = Z[src[has]]
                A[idx[has]] = A[src[has]]
            o, i_, r_ = solve_lockstep(sys_, Z, P, A, idx, tol, lock_iter, max_step)
            ok[idx], its[idx], res[idx] = o, its[idx] + i_, r_
    # forward map, the unphysical check, fallback
    status = np.where(ok, CONVERGED, NOT_CONVERGED)
    alone = np.zeros(B, bool)
    q = Z[:, :nq]
    if flat is not None:               # the lanes' forward map, again where Z moved
        again = np.nonzero(general)[0]
        if len(again):
            flat[again] = fwd.flat(q[again], P[again])
        out = fwd.unflatten(flat)
    else:       # in this thread: its blocks are short C calls between numpy copies, and
        # threads taking turns at the interpreter lock made it slower, not faster
        out = fwd(q, P)
    turn = _named_out(fwd, out, "turn", B)                        # (B, n, m)
    loaded = T > 0
    if nd:
        taut = np.zeros((B, m), bool)
        taut[:, mask] = A[:, :nd] & (Z[:, nq:nq + nd] > 1e-9)
        loaded = (T > 0) & ~mask[None, :] | taut
    crossed = ((turn <= 0) & loaded[:, None, :]).reshape(B, -1).any(axis=1)
    status[ok & crossed] = UNPHYSICAL
    shapes_alone = {}
    if fallback:
        for k in np.nonzero(status == NOT_CONVERGED)[0]:
            alone[k] = True
            tens = {nm: float(T[k, j]) for j, nm in enumerate(names) if not mask[j]}
            pulls = {nm: float(U[k, j]) for j, nm in enumerate(names) if mask[j]}
            try:
                s = solve_shape(robot, tensions=tens, pulls=pulls or None,
                                gravity=res_l.gravity, tip_force=res_l.tip_force,
                                forces=res_l.forces, moments=res_l.moments,
                                contact=res_l.contact, twist=twist, torsion_stiffness=kt,
                                planar=is_planar, tol=tol, max_iter=max_iter,
                                max_step=max_step, compiled=compiled,
                                friction=_unsigned(res_l.friction) or None,
                                sliding=_sliding(res_l.friction))
            except ConvergenceError as exc:
                status[k] = UNPHYSICAL if "unphysical" in str(exc) else NOT_CONVERGED
                r = getattr(exc, "residual", None)
                res[k] = np.inf if r is None else r
                continue
            if s.key[0] == model.spec and len(s.state) == nz:
                Z[k] = s.state
                shapes_alone[k] = s
                status[k], res[k], its[k] = CONVERGED, s.residual, its[k] + s.iterations
        if shapes_alone and flat is not None:
            again = np.array(sorted(shapes_alone))
            flat[again] = fwd.flat(Z[again, :nq], P[again])
            out = fwd.unflatten(flat)
        elif shapes_alone:
            out = fwd(Z[:, :nq], P)
    converged = status == CONVERGED
    # arrays of the result
    n = model.n
    pivots = _named_out(fwd, out, "pivots", B)           # (B, n, 3)
    tops = _named_out(fwd, out, "top", B)
    dirs = _named_out(fwd, out, "dirs", B)
    twist_a = _named_out(fwd, out, "twist", B).reshape(B, -1)[:, :n]
    tip = _named_out(fwd, out, "tip", B).reshape(B, 3)
    tensions = np.where(mask[None, :], 0.0, T)
    if nd:
        found = np.where(A[:, :nd], np.maximum(Z[:, nq:nq + nd], 0.0), 0.0)
        tensions[:, mask] = found
    bad = ~converged
    if bad.any():
        for arr in (dirs, twist_a, tip, tops, pivots, tensions):
            arr[bad] = np.nan
    q_final = Z[:, :nq].copy()

    def frames():
        """(R (B, n, 3, 3), lower (B, n, 3)) from the full forward map (first use; the
        lanes' outputs already hold it)."""
        if flat is not None:
            full = LaneForward.of(native, model.forward, ("rot", "lower"))
            fo = full(q_final, P, threads=threads)
        else:
            mf = reg.mapped(model.forward, CHUNK)
            full = Mapped(auto.evaluators(mf, mf, compiled, weight=0, flags=BATCH_FLAGS)[1],
                          mf)
            fo = full(q_final, P)
        lower = _named_out(full, fo, "lower", B).copy()
        R = fo[full.fn.index_out("rot")].reshape(B, n, 3, 3).transpose(0, 1, 3, 2).copy()
        R[bad] = lower[bad] = np.nan
        return R, lower
    return ShapeBatch(robot_name=robot.name, tendon_names=names, dirs=dirs,
                      twist=twist_a, tip=tip, tops=tops, pivots=pivots, frames=frames,
                      tensions=tensions, converged=converged, status=status, residual=res,
                      nit=its, state=Z, planar=is_planar, loads=cases if cases is not None
                      else T, solved_alone=alone,
                      compiled=is_compiled)


def _native_newton(kkt_fn, forward_fn, compiled, B):
    """The structure's native Newton (:mod:`modten_design.codegen.native`, the library the
    single solves use too) when it is compiled and built, else None; ``B`` cases count as
    B solves toward ``compiled="auto"``'s build."""
    from ..codegen import auto
    from ..codegen.native import native_applies
    if not native_applies(kkt_fn):
        return None
    reg = auto.registry
    e = reg.entry(kkt_fn, forward_fn, native=True)
    if not e.native:
        return None
    call = reg.evaluators(kkt_fn, forward_fn, compiled, weight=B, native=True)[0]
    if e.newton is None or e.compiled is None or call is not e.compiled[0]:
        return None
    return thread_twin(e.newton)       # buffers of its own: batches in threads are safe


def _lean_forward(forward):
    """The forward map with only the outputs a batch reports at once (no frames, centres of
    mass or tendon lengths): a third less to evaluate and copy per case."""
    import casadi as ca
    names = LEAN_OUTPUTS
    q = ca.SX.sym("q", forward.size1_in(0))
    p = ca.SX.sym("p", forward.size1_in(1))
    out = forward(q=q, p=p)
    return ca.Function("forward_lean", [q, p], [out[k] for k in names], ["q", "p"],
                       list(names))


def _named_out(fwd, out, name, B):
    """Output ``name`` of the mapped forward map as (B, cols, rows): per case its columns."""
    return out[fwd.fn.index_out(name)]


def _digest(fn) -> str:
    """A digest of a casadi Function's serialisation (what it computes)."""
    import hashlib
    return hashlib.sha1(fn.serialize().encode()).hexdigest()


def _unsigned(mu):
    return {k: abs(v) for k, v in mu.items()}


def _sliding(mu):
    return "out" if any(v < 0 for v in mu.values()) else "in"
