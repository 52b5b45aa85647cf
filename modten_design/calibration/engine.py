"""All poses at once: batched equilibria and their exact Jacobian for a calibration.

A calibration's residuals need, per pose, the equilibrium z = (q, T_d) at the fitted values
θ and its derivative dz/dθ.  This module does both for every pose in a few C calls instead
of a Python loop over poses:

* the poses' parameter vectors p(θ) by one mapped casadi Function (:func:`.params.
  parameter_map`);
* the equilibria by the statics' lockstep Newton (:mod:`modten_design.statics.lockstep`,
  the active-set KKT rows of :func:`~modten_design.statics.solve_shape`, batched), started
  from the previous θ's states moved along their tangents ``z + dz/dθ Δθ`` (two Newton
  steps where a cold start takes five to eight);
* per pose one compiled Function (mapped over blocks of poses) of the residuals r and the
  sensitivities ``∂E/∂θ``, ``∂r/∂z``, ``∂r/∂θ`` (E the equilibrium rows), built from the
  physics model's own KKT Function and forward map — no formula repeated here;
* ``dz/dθ = −(∂E/∂z)⁻¹ ∂E/∂θ`` by one batched LAPACK solve over all poses (the KKT
  Jacobian of the active rows, as the Newton used it), ``J = ∂r/∂z dz/dθ + ∂r/∂θ``.

Residuals (one definition, :func:`residual_expressions`): per marker (predicted − measured
position) / sd in the measurement frame, the prediction ``R_b (lower + R_i offset) + t_b``
through the base frame (fitted or the robot file's) and the marker's offset (fitted, the
robot file's ``[[marker]]``, or the set's); per measured joint the predicted direction's two
components across the measured one / sd.
"""
from __future__ import annotations

import hashlib

import numpy as np

from ..errors import ConvergenceError

__all__ = ["BatchProblem", "marker_key", "marker_offset", "residual_expressions", "pose_data",
           "pose_signature"]

#: Poses per call of the mapped Functions: blocks of CHUNK; off the compiled library, one
#: block of the first of SMALL_CHUNKS that holds a smaller group (a mapped Function evaluates
#: every column, the padding too: six poses in a block of 64 cost casadi's virtual machine ten
#: times their own; compiled, the padding is cheap and one library serves every group).
CHUNK = 64
SMALL_CHUNKS = (4, 16)


def chunk_for(poses: int) -> int:
    """The block size of a group of ``poses`` poses."""
    return next((n for n in SMALL_CHUNKS if poses <= n), CHUNK)


#: signature -> casadi Function (the same object for every problem of one structure, so
#: that its compiled library is loaded once per process)
_FUNCTIONS: dict = {}


def _shared(key, build):
    fn = _FUNCTIONS.get(key)
    if fn is None:
        if len(_FUNCTIONS) >= 64:
            _FUNCTIONS.pop(next(iter(_FUNCTIONS)))
        fn = _FUNCTIONS[key] = build()
    return fn


def marker_key(marker) -> str:
    """The name a marker is known by across poses (its ``name``, else ``module<k>``)."""
    return marker.name or f"module{marker.module + 1}"


def marker_offset(robot, marker) -> np.ndarray:
    """Where a measured marker sits on its segment, m (lower-face frame): the robot file's
    ``[[marker]]`` of that name, else the set's ``offset_mm``, else the top face's centre."""
    site = robot.marker(marker_key(marker))
    if site is not None:
        return np.asarray(site.offset, float)
    if marker.offset is not None:
        return np.asarray(marker.offset, float)
    return np.array([0.0, 0.0, robot.modules[marker.module].segment.length])


#: id(Function) -> (the Function, its digest): a problem per CV fold asks again for the same
#: Functions' digests, and serialising a 10-module system takes 50 ms
_DIGESTS: dict = {}


def _digest(fn) -> str:
    hit = _DIGESTS.get(id(fn))
    if hit is None or hit[0] is not fn:
        if len(_DIGESTS) >= 64:
            _DIGESTS.pop(next(iter(_DIGESTS)))
        hit = _DIGESTS[id(fn)] = (fn, hashlib.sha256(fn.serialize().encode()).hexdigest()[:16])
    return hit[1]


def residual_expressions(model, robot, params, q, p, theta, data, markers, joints):
    """casadi (r, marker errors (3 per marker, m), joint-direction errors) of one pose.

    ``data`` per marker: measured position (3), sd (3), offset (3) (the one used when the
    offset is not fitted); per measured joint: e1, e2, measured direction (3 each), sd.
    ``markers``: (module, key) per marker; ``joints``: 0-based measured joints.
    """
    import casadi as ca
    from ..physics import euler_rotation

    out = model.forward(q, p)
    dirs, rots, lowers = out[6], out[1], out[2]
    ang = list(robot.base_rotation)
    tr = list(robot.base_translation)
    offsets = {}
    for j, par in enumerate(params):
        if par.group == "base_rotation":
            ang[par.index] = theta[j]
        elif par.group == "base_translation":
            tr[par.index] = theta[j]
        elif par.group == "marker_offset":
            offsets.setdefault(par.target, {})[par.index] = theta[j]
    Rb = euler_rotation(ca.vertcat(*ang))
    tb = ca.vertcat(*tr)
    rows, pres, angs = [], [], []
    k = 0
    for module, key in markers:
        pos, sd, off0 = data[k:k + 3], data[k + 3:k + 6], data[k + 6:k + 9]
        k += 9
        fitted = offsets.get(key, {})
        off = ca.vertcat(*[fitted.get(c, off0[c]) for c in range(3)])
        R = rots[:, 3 * module:3 * module + 3]
        x = ca.mtimes(Rb, lowers[:, module] + ca.mtimes(R, off)) + tb
        res = x - pos
        pres.append(res)
        rows += [res[c] / sd[c] for c in range(3)]
    for j in joints:
        e1, e2, dm, sd = data[k:k + 3], data[k + 3:k + 6], data[k + 6:k + 9], data[k + 9]
        k += 10
        D = dirs[:, j]
        c1, c2 = ca.dot(e1, D), ca.dot(e2, D)
        rows += [c1 / sd, c2 / sd]
        angs.append(ca.atan2(ca.sqrt(c1 ** 2 + c2 ** 2), ca.dot(dm, D)))
    cat = lambda v: ca.vertcat(*v) if v else ca.SX(0, 1)  # noqa: E731
    return cat(rows), cat(pres), cat(angs)


def pose_data(robot, pose) -> np.ndarray:
    """The data vector :func:`residual_expressions` reads for one pose (markers: measured
    position, sd, offset; joints: the measured direction's basis and sd)."""
    from ..conventions import tilt_rotation
    out = []
    for mm in pose.markers:
        out += [*mm.position, *mm.sd, *marker_offset(robot, mm)]
    a = pose.angles
    if a is not None:
        R = tilt_rotation(a.theta, a.lam)
        for k in range(len(a.joints)):
            out += [*R[k, :, 0], *R[k, :, 1], *R[k, :, 2], a.sd]
    return np.asarray(out, float)


def pose_signature(pose):
    """(markers (module, key), measured joints) of a pose: the shape of its residuals."""
    return (tuple((mm.module, marker_key(mm)) for mm in pose.markers),
            tuple(pose.angles.joints) if pose.angles is not None else ())


class _Group:
    """Poses sharing one structure: displacement mask, marker set, measured joints."""

    def __init__(self, key, poses):
        self.mask, self.markers, self.joints = key
        self.poses = np.asarray(poses, int)


class BatchProblem:
    """Residuals r(θ) and their Jacobian over all poses of a checked measurement set.

    Parameters
    ----------
    robot : Robot
        The nominal robot (its obstacles are left out: measured poses are taken as free).
    measurements : MeasurementSet (checked against ``robot``)
    params : sequence of FitParameter
    compiled : "auto", True or False
        How the Functions are evaluated (:mod:`modten_design.codegen.auto`).
    threads : int or None
        Threads of the compiled batch evaluations.
    """

    def __init__(self, robot, measurements, params, *, compiled=True, threads=None):
        from ..physics import build_model
        from .pmap import parameter_map, pose_flags

        self.robot0 = robot = robot.with_(obstacles=())
        self.ms = ms = measurements
        self.params = tuple(params)
        self.k = len(self.params)
        self.compiled = compiled
        self.threads = threads
        groups = {p.group for p in self.params}
        # the capstan terms when μ is fitted or the robot file has one (Tendon.friction)
        mu = {t.name: t.friction for t in robot.tendons if t.friction > 0}
        self.friction = "friction" in groups or bool(mu)
        self.model = model = build_model(robot, with_obstacles=False, friction=self.friction,
                                         rest=True if "rest_curvature" in groups else None)
        self.n, self.m = robot.n_modules, len(robot.tendons)
        L = model.layout
        N = ms.n_poses
        self.P0 = np.zeros((N, model.p_size))
        self.F = np.zeros((N, 1 + self.m))
        names = robot.tendon_names
        keys = {}
        data = []
        Rb0, tb0 = robot.base_pose()
        for i, pose in enumerate(ms.poses):
            g = np.asarray(robot.gravity, float) if pose.gravity is None else \
                Rb0.T @ np.asarray(pose.gravity, float)
            # gravity enters the map in the measurement frame (R_b g_base): the fitted base
            # rotation turns it back
            sign = 1.0 if pose.sliding == "in" else -1.0
            p = model.params(robot, tensions=dict(pose.tensions), pulls=dict(pose.pulls),
                             gravity=Rb0 @ g, tip_force=pose.tip_force,
                             friction={nm: sign * v for nm, v in mu.items()})
            if pose.pull_zero == "taut":
                p[L["tendon_zero"]] = 0.0
                p[L["pretension"]] = 0.0
            self.P0[i] = p
            self.F[i] = pose_flags(robot, pose)
            mask = tuple(nm in pose.pulls for nm in names)
            mk = tuple((mm.module, marker_key(mm)) for mm in pose.markers)
            js = tuple(pose.angles.joints) if pose.angles is not None else ()
            keys.setdefault((mask, mk, js), []).append(i)
            data.append(self._pose_data(pose))
        self.groups = [_Group(key, idx) for key, idx in keys.items()]
        self.data = data
        psig = (model.spec, tuple((p.group, p.index, p.members, p.target)
                                  for p in self.params), robot.base_rotation,
                id(robot.stiffness_law), id(robot.cubic_law))
        self.pmap_fn = _shared(("pmap",) + psig,
                               lambda: parameter_map(model, robot, self.params))
        self.Z = [None] * len(self.groups)      # per group: states (b, nz)
        self.A = [None] * len(self.groups)      # active constraints (b, nd)
        self.S = [None] * len(self.groups)      # dz/dθ (b, nz, k) at theta_S
        self.theta_S = None
        self._built = {}
        self.solves = 0

    def _pose_data(self, pose):
        return pose_data(self.robot0, pose)

    # ----------------------------------------------------------------- the Functions
    def _evaluators(self, g):
        """(P map, lockstep system, sensitivity call, forward call) of group ``g``."""
        hit = self._built.get(id(g))
        if hit is not None:
            return hit
        from ..codegen import auto, cached_function
        from ..statics.lockstep import BATCH_FLAGS, Lockstep, Mapped
        import casadi as ca

        model, k = self.model, self.k
        reg = auto.registry
        sysd = model.system(g.mask, False)
        kkt = sysd["KKT"]
        nq, nd, nz = model.q_size, sysd["nd"], sysd["nz"]
        B = len(g.poses)
        n = CHUNK if self.compiled is True else chunk_for(B)
        fwd = reg.mapped(model.forward, CHUNK)
        kkt_m = reg.mapped(kkt, n)
        kc, _ = reg.evaluators(kkt_m, fwd, self.compiled, weight=B, flags=BATCH_FLAGS)
        P0 = self.P0[g.poses]
        kref = float(np.median(P0[0, model.layout["k_bend"]]))
        rt = [t.radius for j, t in enumerate(self.robot0.tendons) if g.mask[j]]
        sc = np.full(nd, kref / float(np.median(rt)) ** 2) if nd else np.zeros(0)
        system = Lockstep(Mapped(kc, kkt_m, n), nq, nz, sc, False)
        nd_data = len(self.data[g.poses[0]])
        pm = self.pmap_fn
        sig = (tuple((p.group, p.index, p.members, p.target) for p in self.params),
               g.markers, g.joints, nd_data, _digest(kkt), _digest(pm))

        def build():
            z = ca.SX.sym("z", nz)
            th = ca.SX.sym("theta", k)
            p0 = ca.SX.sym("p_pose", model.p_size)
            fl = ca.SX.sym("flags", 1 + self.m)
            d = ca.SX.sym("data", nd_data)
            p = pm(th, p0, fl)
            F, C = kkt(z, p)[:2]        # the Jacobian outputs are pruned
            E = ca.vertcat(F, C)
            r, pres, angs = residual_expressions(model, self.robot0, self.params, z[:nq], p,
                                                 th, d, g.markers, g.joints)
            return ca.Function("calibration_sens", [z, th, p0, fl, d],
                               [ca.jacobian(E, th), r, ca.jacobian(r, z), ca.jacobian(r, th),
                                pres, angs], {"cse": True})

        sens = _shared(("sens", id(pm)) + sig, lambda: cached_function(
            ("calibration.sens",) + sig, build, cache_dir=reg.cache_dir, min_build_s=0.5))
        sens_m = reg.mapped(sens, n)
        sc_call, _ = reg.evaluators(sens_m, fwd, self.compiled, weight=B, flags=BATCH_FLAGS)
        pm_m = reg.mapped(pm, n)
        pm_call, _ = reg.evaluators(pm_m, fwd, self.compiled, weight=B, flags=BATCH_FLAGS)
        hit = self._built[id(g)] = (system, Mapped(sc_call, sens_m, n),
                                    Mapped(pm_call, pm_m, n), nq, nd, nz)
        return hit

    # ----------------------------------------------------------------- evaluation
    def evaluate(self, theta, *, jac=True, tol=1e-10, max_iter=25):
        """(r, J, per-pose marker errors (list of (b, 3·markers) arrays), angle errors) at
        θ over all poses (pose order); J None unless ``jac``.  Raises ConvergenceError
        naming a pose without an equilibrium."""
        from ..statics.lockstep import solve_lockstep

        theta = np.asarray(theta, float)
        k = self.k
        N = self.ms.n_poses
        r_rows = [None] * N
        J_rows = [None] * N
        errs = [None] * N
        angs = [None] * N
        dtheta = None if self.theta_S is None else theta - self.theta_S
        newS = []
        for gi, g in enumerate(self.groups):
            system, sens, pmap, nq, nd, nz = self._evaluators(g)
            b = len(g.poses)
            TH = np.repeat(theta[None], b, axis=0)
            D = np.array([self.data[i] for i in g.poses])
            P0, Fl = self.P0[g.poses], self.F[g.poses]
            Z = self.Z[gi]
            if Z is None:
                Z = np.zeros((b, nz))
                A = np.zeros((b, nd), bool)
                fresh = True
            else:
                A = self.A[gi].copy()
                fresh = False
                if dtheta is not None and self.S[gi] is not None:
                    Z = Z + np.einsum("bzk,k->bz", self.S[gi], dtheta)
                    Z[:, nq:] = np.where(A, np.maximum(Z[:, nq:], 0.0), 0.0)
            P = pmap(TH, P0, Fl)[0][:, 0, :]
            if fresh and nd:
                C0 = system.eval(Z, P, A)[2]
                A = (Z[:, nq:] > 0) | (C0 < 0)
            idx = np.arange(b)
            ok, its, res = solve_lockstep(system, Z, P, A, idx, tol, max_iter, 0.5)
            self.solves += int(its.sum())
            if not ok.all():                    # again from straight, ramping the loads
                bad = idx[~ok]
                ok[bad] = self._continuation(system, Z, P, A, bad, nq, nd, tol, max_iter)
                if not ok.all():
                    i = int(g.poses[idx[~ok][0]])
                    raise ConvergenceError(
                        f"calibration: no equilibrium for pose {self.ms.poses[i].name!r} at "
                        + ", ".join(f"{p.name}={v:.4g}" for p, v in zip(self.params, theta)))
            self.Z[gi], self.A[gi] = Z, A
            out = sens(Z, TH, P0, Fl, D, threads=self.threads)
            Bt, r, Rz, Rt, pres, ang = (out[0], out[1][:, 0, :], out[2], out[3],
                                        out[4][:, 0, :], out[5][:, 0, :])
            if jac:
                Bt = Bt.transpose(0, 2, 1)                       # (b, nz, k)
                Rz = Rz.transpose(0, 2, 1)                       # (b, nr, nz)
                Rt = Rt.transpose(0, 2, 1)                       # (b, nr, k)
                Fs, Jz, _ = system.eval(Z, P, A)
                if nd:      # active rows scaled as the Newton's; inactive rows are T = 0
                    Bt[:, nq:, :] *= (system.sc[None, :, None] * A[:, :, None])
                Sz = -np.linalg.solve(Jz, Bt)                    # dz/dθ (b, nz, k)
                J = np.einsum("brz,bzk->brk", Rz, Sz) + Rt
                newS.append(Sz)
            for j, i in enumerate(g.poses):
                r_rows[i] = r[j]
                errs[i] = pres[j]
                angs[i] = ang[j]
                if jac:
                    J_rows[i] = J[j]
        if jac:
            self.S = newS
            self.theta_S = theta.copy()
        r = np.concatenate(r_rows)
        J = np.concatenate(J_rows).reshape(len(r), k) if jac else None
        return r, J, errs, angs

    def _continuation(self, system, Z, P, A, bad, nq, nd, tol, max_iter):
        """Solve cases ``bad`` from straight with the commands, tensions and gravity
        ramped from zero in eighths (as ``solve_shape``'s continuation); ok per case."""
        from ..statics.lockstep import solve_lockstep
        L = self.model.layout
        ref = P[bad].copy()
        for name in ("pull", "tension", "gravity", "tip_force"):
            ref[:, L[name]] = 0.0
        Zb = np.zeros((len(bad), Z.shape[1]))
        Ab = np.zeros((len(bad), nd), bool)
        sub = np.arange(len(bad))
        ok = np.ones(len(bad), bool)
        for a in np.linspace(0.0, 1.0, 9):
            Pa = ref + a * (P[bad] - ref)
            if a == 0.0 and nd:
                Ab = system.eval(Zb, Pa, Ab)[2] < 0
            o, _, _ = solve_lockstep(system, Zb, Pa, Ab, sub[ok], tol, 2 * max_iter, 0.25)
            ok[sub[ok]] = o
            if not ok.any():
                break
        Z[bad], A[bad] = Zb, Ab
        return ok

    def seed(self, states, other=None):
        """Start the next evaluation from these per-pose states (pose order), e.g. a
        coarse fit's; ``other``: the problem they come from (its tangents are reused)."""
        for gi, g in enumerate(self.groups):
            nq = self.model.q_size
            Z = np.array([states[i] for i in g.poses], float)
            self.Z[gi] = Z
            self.A[gi] = Z[:, nq:] > 0
            self.S[gi] = None
        self.theta_S = None

    def states(self):
        """Per pose its equilibrium state z (pose order), from the last evaluation."""
        out = [None] * self.ms.n_poses
        for gi, g in enumerate(self.groups):
            for j, i in enumerate(g.poses):
                out[i] = self.Z[gi][j]
        return out
