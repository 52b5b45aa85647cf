"""Open FE characterisation of a joint: moment against bend angle, with scikit-fem.

The model follows the paper's ANSYS protocol (seed, "Joint Design and Bending Stiffness
Characterization"): a 3D, static, geometrically nonlinear analysis of one joint body; the lower
end face ``z = 0`` is fixed, the upper end face ``z = L`` is rotated rigidly in steps up to 30°
and the reaction moment is recorded every 3°.  The dovetail tabs and the segments are treated
as rigid, so only the body of revolution ``0 ≤ z ≤ L`` is meshed (:mod:`.mesh`, half model
y ≥ 0 with u_y = 0 on y = 0; moments doubled); the material and the tangent are in
:mod:`.assembly`, the boundary conditions in :mod:`.bc`:

``"pivot"``  the face rotates about the joint centre (0, 0, L/2), its position prescribed;
``"face"``   the face rotates about its own centroid (0, 0, L), translations held (an FE
             package's remote displacement with its default remote point);
``"moment"`` the face's translation is free and nothing else loads it: a pure moment;
``"tendon"`` the robot load case: the face's translation is free and the tendons crossing
             the joint load it (compression ≈ T, moment ≈ T·r, the span's lateral force);
             the bending tendon's tension is solved for so that the face reaches each angle.

The moment reported is the one conjugate to the imposed rotation, M = dW/dθ, about the y axis
through the rotation centre, for the whole joint; for ``"tendon"`` it is the tendons' moment
about the joint centre with the pivot model's kinematics, the moment the statics model gives
its joint spring (``conjugate_moment`` keeps the FE one).

Solver
    Newton's method with the exact tangent at each angle step (SuperLU on the reduced system;
    for ``"tendon"`` a bordered system with the tension as one more unknown), warm-started by a
    tangent predictor and then secant extrapolation of the previous steps, with backtracking
    when a trial state inverts an element or raises the residual.  A step that does not
    converge is cut in half (``max_cuts`` times) and then raises
    :class:`~modten_design.errors.ConvergenceError` naming the angle and the residual reached;
    nothing is returned for that curve.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..limits import MAX_SUBSTEPS
from ..errors import ConvergenceError, ParameterError
from ..joint import TPU_95A
from ..units import DEG
from .assembly import Assembler, InvertedElement, material_model, solve_linear
from .bc import BCS, FaceConstraints, TendonLoad, rotation_centre, rotation_pole
from .mesh import HexMesh, hex_mesh

__all__ = ["BendingCurve", "LinearBending", "BCS", "solve_bending", "solve_linear_bending",
           "default_angles"]


@dataclass(frozen=True)
class BendingCurve:
    """Moment–angle curve of one joint from :func:`solve_bending`.

    Attributes
    ----------
    angle : ndarray, shape (n,)
        Imposed rotations of the upper face about y, rad (the first is 0).
    moment : ndarray, shape (n,)
        Moment conjugate to the rotation, M = dW/dθ, whole joint, N·m (``"tendon"``: the
        tendons' moment about the joint centre in the pivot model, see the module docstring).
    axial_force : ndarray, shape (n,)
        Resultant z force on the upper face, N (0 under the ``"moment"`` BC).
    shear_force : ndarray, shape (n,)
        Resultant x force on the upper face, N (0 under the ``"moment"`` BC).
    fixed_end_moment : ndarray, shape (n,)
        Reaction moment at the fixed face z = 0 about the y axis through its centre, whole
        joint, N·m, signed to equal ``moment`` under a pure moment (what "the reaction
        moment at the fixed end" of the paper's protocol would read).
    energy : ndarray, shape (n,)
        Stored strain energy of the whole joint, J (∫M dθ up to discretisation, except under
        ``"tendon"`` where the tendons do work too).
    iterations : ndarray of int, shape (n,)
        Newton iterations used to reach each angle (summed over sub-steps).
    residual : ndarray, shape (n,)
        Final reduced residual norm at each angle, N.
    bc : str
    converged : bool
        Always True: a curve that does not converge raises instead.
    mesh : dict
        Mesh description (:meth:`HexMesh.describe`).
    material : dict
    solver : dict
    wall_time : float
        s.
    conjugate_moment : ndarray, shape (n,)
        dW/dθ-type moment of the face reactions about the rotation centre, N·m (= ``moment``
        except under ``"tendon"``).
    pivot : ndarray, shape (n, 2)
        Where the upper face's rotation centre effectively sits, (x, z) m: the fixed point of
        its rigid motion (the prescribed centre for the held BCs; NaN at θ = 0 otherwise).
    tension : ndarray, shape (n,)
        Bending tendon tension, N (``"tendon"``; zeros otherwise).
    centre : tuple
        Rotation centre (x, z) of the face constraint, m.
    tendon_radius, preload : float
        Routing radius (m) and neutral-plane preload (N) of ``"tendon"`` (NaN, 0 otherwise).
    """

    angle: np.ndarray
    moment: np.ndarray
    axial_force: np.ndarray
    shear_force: np.ndarray
    fixed_end_moment: np.ndarray
    energy: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    bc: str
    converged: bool
    mesh: dict
    material: dict
    solver: dict
    wall_time: float
    conjugate_moment: np.ndarray = None
    pivot: np.ndarray = None
    tension: np.ndarray = None
    centre: tuple = (0.0, 0.0)
    tendon_radius: float = float("nan")
    preload: float = 0.0

    def secant_stiffness(self) -> np.ndarray:
        """M/θ at each nonzero angle, N·m/rad."""
        nz = self.angle != 0
        return self.moment[nz] / self.angle[nz]

    def fitted_stiffness(self) -> float:
        """Least-squares k of M = kθ through the origin (the paper's fit), N·m/rad."""
        return float(self.angle @ self.moment / (self.angle @ self.angle))

    def __repr__(self):
        k = self.fitted_stiffness() * DEG * 1e3
        return (f"BendingCurve(bc={self.bc!r}, {self.angle.size} angles to "
                f"{math.degrees(self.angle[-1]):g} deg, k_fit={k:.4g} N*mm/deg, "
                f"M(max)={self.moment[-1] * 1e3:.4g} N*mm)")


def default_angles(max_angle: float = 30 * DEG, step: float = 3 * DEG) -> np.ndarray:
    """0, step, …, max_angle (the paper's protocol: 0–30° every 3°), rad."""
    from ..limits import MAX_FEA_STEPS
    if not (math.isfinite(step) and step > 0 and math.isfinite(max_angle)):
        raise ParameterError(f"step_deg must be a finite angle > 0 and max_angle_deg finite, "
                             f"got step {step} rad, max_angle {max_angle} rad")
    if abs(max_angle) > math.pi:
        raise ParameterError(f"max_angle_deg is {math.degrees(max_angle):g}: a joint bends at "
                             "most 180 deg")
    if abs(max_angle) / step > MAX_FEA_STEPS:      # before any array: 1e-9 deg would be GiB
        raise ParameterError(f"max_angle_deg / step_deg gives {abs(max_angle) / step:.3g} "
                             f"steps; at most {MAX_FEA_STEPS} are allowed (raise step_deg)")
    n = int(round(abs(max_angle) / step))
    if n < 1 or not math.isclose(n * step, abs(max_angle), rel_tol=1e-9):
        raise ParameterError(f"max_angle_deg must be a whole number (>= 1) of step_deg, got "
                             f"{math.degrees(max_angle):g} and {math.degrees(step):g} deg")
    return np.sign(max_angle) * step * np.arange(n + 1)


def _prepare(profile, quality, mesh):
    if mesh is None:
        return hex_mesh(profile, quality)
    if not isinstance(mesh, HexMesh):
        raise ParameterError(f"mesh must be a HexMesh, got {type(mesh).__name__}")
    return mesh


class _NotConverged(Exception):
    def __init__(self, residual):
        super().__init__(residual)
        self.residual = residual


class BendingProblem:
    """Residual and Newton step of one BC on the unknowns s: the reduced displacements w and,
    for the tendon load, the bending tendon's tension as the last entry."""

    def __init__(self, asm: Assembler, tendon: TendonLoad | None):
        self.asm, self.tendon = asm, tendon
        self.n = asm.n_red + (tendon is not None)
        self.length = asm.jmesh.length
        self.ti = asm.faces.translation_index

    def split(self, s):
        if self.tendon is None:
            return s, 0.0
        return s[:-1], float(s[-1])

    def residual(self, s, theta):
        """(reduced residual, internal force); the moment balance of the face is scaled by
        1/L so that every entry is a force."""
        w, T = self.split(s)
        f = self.asm.internal_force(self.asm.displacement(w, theta))
        r = self.asm.reduce(f)
        if self.tendon is None:
            return r, f
        F, M, *_ = self.tendon.loads(theta, w[self.ti], T)
        r[self.ti] -= F
        rm = (float(f @ self.asm.prescribed_rate(theta)) - M) / self.length
        return np.append(r, rm), f

    def step(self, s, theta, r):
        """δs with J(s, θ) δs = −r."""
        import scipy.sparse as sp
        w, T = self.split(s)
        u = self.asm.displacement(w, theta)
        if self.tendon is None:
            _, K = self.asm.assemble(u)
            return solve_linear(K, -r)
        n, ti, L = self.asm.n_red, self.ti, self.length
        _, K, Kg = self.asm.assemble(u, self.asm.prescribed_rate(theta))
        _, _, dFdt, dMdt, dFdT, dMdT = self.tendon.loads(theta, w[ti], T)
        A = (K - sp.csr_matrix((dFdt.ravel(), (np.repeat(ti, 2), np.tile(ti, 2))),
                               shape=(n, n))).tocsr()
        b = np.zeros(n)
        b[ti] = -dFdT
        c = self.asm.reduce(Kg)
        c[ti] -= dMdt
        c /= L
        d = -dMdT / L
        X = solve_linear(A, np.column_stack([-r[:n], b]))
        dT = (-r[n] - c @ X[:, 0]) / (d - c @ X[:, 1])
        return np.append(X[:, 0] - X[:, 1] * dT, dT)

    def predict(self, s0, theta0, theta1):
        """s0 + δs, the linearised response to the face's move from θ0 to θ1."""
        r0, _ = self.residual(s0, theta0)
        eps = 1e-6
        re, _ = self.residual(s0, theta0 + eps * (theta1 - theta0))
        return s0 + self.step(s0, theta0, r0 + (re - r0) / eps)


def _validated_angles(angles):
    angles = default_angles() if angles is None else np.asarray(angles, dtype=float).ravel()
    if angles.size < 2 or angles[0] != 0.0 or not np.all(np.isfinite(angles)):
        raise ParameterError("angles must start at 0, be finite and hold at least 2 values")
    d = np.diff(angles)
    if not (np.all(d > 0) or np.all(d < 0)):
        raise ParameterError("angles must be strictly monotone")
    return angles


def solve_bending(profile, material=TPU_95A, *, angles=None, bc: str = "pivot",
                  centre=None, tendon_radius: float = 11e-3, preload: float = 0.0,
                  quality="fine", mesh: HexMesh | None = None, substeps: int = 1,
                  max_iterations: int = 20, rtol: float = 1e-9, max_cuts: int = 3,
                  callback=None) -> BendingCurve:
    """Bend a joint by rotating its upper face rigidly; return the moment–angle curve.

    Parameters
    ----------
    profile : HourglassJoint, Cylinder or alike
        Geometry (``radius(z)``, ``length``, ``bore_radius``), m.
    material : Material or hyperelastic model
        A :class:`~modten_design.joint.Material` becomes the neo-Hookean solid with its
        E and ν (:func:`modten_design.fea.from_material`).
    angles : array_like, shape (n,), optional
        Output angles, rad, starting at 0 and monotone (default 0–30° every 3°).
    bc : {"pivot", "face", "moment", "tendon"}
        See the module docstring.
    centre : (x, z), optional
        Rotation centre of the upper face for ``"pivot"``/``"face"``, m (default (0, L/2)
        and (0, L)); z is measured from the fixed face.
    tendon_radius : float
        Routing radius r of the tendons for ``"tendon"``, m (the reference robot's 11 mm).
    preload : float
        Total tension of the neutral-plane tendons for ``"tendon"``, N.
    quality : str or MeshSpec
        Mesh resolution (ignored if ``mesh`` is given).
    mesh : HexMesh, optional
        A mesh from :func:`hex_mesh` (to reuse it).
    substeps : int
        Load increments between output angles.
    max_iterations : int
        Newton iterations allowed per increment.
    rtol : float
        Convergence: reduced residual norm ≤ rtol × norm of the reaction forces.
    max_cuts : int
        Times a failing increment is halved before giving up.
    callback : callable, optional
        ``callback(index, angle, moment)`` after each converged output angle.

    Returns
    -------
    BendingCurve

    Raises
    ------
    ConvergenceError
        An increment did not converge: the message names the angle (deg) and the residual.
    GeometryError, ParameterError
        Bad geometry or options.
    """
    import scipy

    if bc not in BCS:
        raise ParameterError(f"bc must be one of {BCS}, got {bc!r}")
    if not (isinstance(substeps, int) and 1 <= substeps <= MAX_SUBSTEPS):
        raise ParameterError(f"substeps must be an integer within 1..{MAX_SUBSTEPS}, got "
                             f"{substeps!r}")
    if not (isinstance(max_iterations, int) and max_iterations >= 1):
        raise ParameterError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    angles = _validated_angles(angles)
    t0 = time.perf_counter()
    jmesh = _prepare(profile, quality, mesh)
    rotation_centre(bc, jmesh.length, centre)  # validate before the assembly
    asm = Assembler(jmesh, material, bc, centre)
    faces = asm.faces
    tendon = None
    if bc == "tendon":
        tendon = TendonLoad(tendon_radius, preload, jmesh.length, faces.centre_xz,
                            side=1 if angles[-1] > 0 else -1)
    prob = BendingProblem(asm, tendon)
    model = asm.model
    scale = model.shear_modulus * jmesh.length ** 2  # a force scale, N

    def newton(theta, s0):
        s = s0.copy()
        try:
            r, f = prob.residual(s, theta)
        except InvertedElement:
            raise _NotConverged(float("inf")) from None
        rnorm = float("inf")
        for it in range(max_iterations + 1):
            fref = max(float(np.linalg.norm(f[asm.rmap < 0])), 1e-12 * scale)
            rnorm = float(np.linalg.norm(r))
            if rnorm <= rtol * fref:
                return s, f, it, rnorm
            if it == max_iterations or not math.isfinite(rnorm):
                break
            ds = prob.step(s, theta, r)
            alpha, accepted = 1.0, False
            for _ in range(8):
                try:
                    rt, ft = prob.residual(s + alpha * ds, theta)
                    nt = float(np.linalg.norm(rt))
                    if nt < rnorm or (alpha == 1.0 and nt < 10.0 * rnorm):
                        accepted = True
                        break
                except InvertedElement:
                    pass
                alpha *= 0.5
            if not accepted:
                break
            s = s + alpha * ds
            r, f = rt, ft
        raise _NotConverged(rnorm)

    s = np.zeros(prob.n)
    if tendon is not None and preload > 0:  # the straight joint under the preload first
        try:
            s, f0, _, _ = newton(0.0, s)
        except _NotConverged as exc:
            raise ConvergenceError(f"Newton did not converge at bend angle 0 deg under the "
                                   f"preload {preload:g} N (bc 'tendon'); no curve returned",
                                   residual=exc.residual, angle=0.0) from None
    else:
        f0 = np.zeros(asm.ndof)
    history = [(0.0, s.copy())]
    out = {k: [] for k in ("m", "mc", "fix", "en", "fz", "fx", "it", "res", "piv", "T")}

    def record(theta, s, f, it, rn):
        w, T = prob.split(s)
        mc = 2.0 * float(f @ asm.prescribed_rate(theta))  # half model: double
        m = tendon.pivot_model_moment(theta, T) if tendon is not None else mc
        out["m"].append(m)
        out["mc"].append(mc)
        out["fix"].append(2.0 * faces.fixed_end_moment(f))
        out["en"].append(2.0 * asm.energy(asm.displacement(w, theta)))
        out["fz"].append(2.0 * float(f[asm.top & (asm.comp == 2)].sum()))
        out["fx"].append(2.0 * float(f[asm.top & (asm.comp == 0)].sum()))
        out["it"].append(it)
        out["res"].append(rn)
        out["T"].append(T)
        out["piv"].append(rotation_pole(theta, faces.centre_xz, faces.translation(w))
                          if faces.translation_index is not None else faces.centre_xz.copy())
        return m

    record(0.0, s, f0, 0, 0.0)
    for k in range(1, angles.size):
        total_it = 0
        target = angles[k]
        start = angles[k - 1]
        n_inc = substeps
        cuts = 0
        done = False
        while not done:
            thetas = start + (target - start) * np.arange(1, n_inc + 1) / n_inc
            try:
                local = list(history[-2:])
                for th in thetas:
                    (ta, sa), (tb, sb) = (local[-2], local[-1]) if len(local) > 1 else \
                        (local[-1], local[-1])
                    if tb != ta:  # secant extrapolation of the last two states
                        guess = sb + (sb - sa) * (th - tb) / (tb - ta)
                    else:  # first increment: tangent predictor from the last state
                        try:
                            guess = prob.predict(sb, tb, th)
                        except InvertedElement:
                            guess = sb
                    try:
                        sn, f, it, rn = newton(th, guess)
                    except _NotConverged:
                        sn, f, it, rn = newton(th, sb)  # retry from the last state
                    total_it += it
                    local.append((th, sn))
                history.extend(local[-n_inc:])
                done = True
            except _NotConverged as exc:
                cuts += 1
                if cuts > max_cuts:
                    raise ConvergenceError(
                        f"Newton did not converge at bend angle {math.degrees(th):.4g} deg "
                        f"(bc {bc!r}, {max_iterations} iterations, step halved {max_cuts} "
                        f"times); no curve returned", residual=exc.residual,
                        angle=th) from None
                n_inc *= 2
        m = record(target, history[-1][1], f, total_it, rn)
        if callback is not None:
            callback(k, float(target), m)
        del history[:-2]

    import casadi
    arr = {k: np.array(v) for k, v in out.items()}
    return BendingCurve(
        angle=angles.copy(), moment=arr["m"], axial_force=arr["fz"], shear_force=arr["fx"],
        energy=arr["en"], fixed_end_moment=arr["fix"], iterations=arr["it"].astype(int),
        residual=arr["res"], bc=bc, converged=True, mesh=jmesh.describe(),
        material=model.to_dict(),
        solver={"method": "Newton, exact tangent (casadi AD of W), SuperLU (scipy splu, "
                          "COLAMD), backtracking line search"
                          + (", bordered system for the tendon tension" if tendon else ""),
                "rtol": rtol, "max_iterations": max_iterations, "substeps": substeps,
                "max_cuts": max_cuts, "formulation": "total Lagrangian, displacement only",
                "scikit-fem": _version("scikit-fem"), "scipy": scipy.__version__,
                "numpy": np.__version__, "casadi": casadi.__version__},
        wall_time=time.perf_counter() - t0, conjugate_moment=arr["mc"], pivot=arr["piv"],
        tension=arr["T"], centre=tuple(float(x) for x in faces.centre_xz),
        tendon_radius=float(tendon_radius) if tendon else float("nan"),
        preload=float(preload) if tendon else 0.0)


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version(dist)
    except PackageNotFoundError:  # pragma: no cover
        return "unknown"


@dataclass(frozen=True)
class LinearBending:
    """Small-angle stiffness from a linear-elastic solve (:func:`solve_linear_bending`).

    Attributes
    ----------
    stiffness : float
        M/θ of the whole joint about the rotation centre, N·m/rad.
    bc : str
    mesh : dict
    fixed_end_stiffness : float
        Fixed-end reaction moment per radian (about the fixed face's centre), N·m/rad.
    """

    stiffness: float
    bc: str
    mesh: dict = field(default_factory=dict)
    fixed_end_stiffness: float = float("nan")


def solve_linear_bending(profile, material=TPU_95A, *, bc: str = "pivot", centre=None,
                         quality="fine", mesh: HexMesh | None = None) -> LinearBending:
    """Linear-elastic bending stiffness with scikit-fem's own ``linear_elasticity`` form.

    Same mesh and boundary conditions as :func:`solve_bending`, linearised: the upper face
    gets the infinitesimal rotation u = θ e_y × (X − c); k = M/θ.  This is an independent
    assembly (skfem's form, not this module's tangent) used to check the small-angle limit.

    Parameters
    ----------
    profile, material, bc, centre, quality, mesh
        As for :func:`solve_bending` (``bc`` one of "pivot", "face", "moment"); ``material``
        must give E and ν (a Material, or a hyperelastic model whose small-strain constants
        are used).

    Returns
    -------
    LinearBending
    """
    from skfem import Basis, ElementHex2, ElementVector, asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    if bc not in BCS or bc == "tendon":
        raise ParameterError(f"bc must be one of {tuple(b for b in BCS if b != 'tendon')} "
                             f"(the tendon load case is nonlinear: use solve_bending), "
                             f"got {bc!r}")
    jmesh = _prepare(profile, quality, mesh)
    model = material_model(material)
    basis = Basis(jmesh.mesh, ElementVector(ElementHex2()), intorder=5)
    lam, mu = lame_parameters(model.youngs_modulus, model.poisson)
    K = asm(linear_elasticity(lam, mu), basis).tocsr()
    X = basis.doflocs  # (3, ndof): skfem's vector dofs are interleaved 3n + c
    if not np.array_equal(basis.nodal_dofs[:, :2].T.ravel(), np.arange(6)):  # pragma: no cover
        raise RuntimeError("unexpected skfem vector dof numbering")
    faces = FaceConstraints(X, jmesh.length, bc, centre)
    g = faces.prescribed_rate(0.0)
    P = faces.expansion()
    Kr = (P.T @ K @ P).tocsr()
    w = solve_linear(Kr, -(P.T @ (K @ g)))
    u = g + P @ w
    f = K @ u
    k = 2.0 * float(f @ g)  # half model: double
    return LinearBending(stiffness=k, bc=bc, mesh=jmesh.describe(),
                         fixed_end_stiffness=2.0 * faces.fixed_end_moment(f))
