"""Closed forms: the stiffnesses that make a planar shape an equilibrium, the initial necks
they give the NLP, and the strain bend limit of a neck.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..units import MM

__all__ = ["closed_form_stiffness", "closed_form_init", "planar_angles_from_points",
           "strain_bend_limit", "STRAIN_SAFETY"]

#: Safety factor on the across-layer elongation at break for the strain bend limit (assumed).
STRAIN_SAFETY = 2.0


def strain_bend_limit(robot, *, safety: float = STRAIN_SAFETY, material=None) -> np.ndarray:
    """Bend limit of every joint from its peak neck strain, rad ``(n,)``.

    Beam-theory peak surface strain (``HourglassJoint.peak_surface_strain``) against the
    across-layer elongation at break of the material (an upright print bends across its
    layers, the weak direction) divided by ``safety``.
    """
    from ..joint import TPU_95A, reference_joint

    mat = material or TPU_95A
    geo = robot.joint_geometry
    out = np.empty(robot.n_modules)
    necks = robot.necks
    for i in range(robot.n_modules):
        d = necks[i] if np.isfinite(necks[i]) else 5 * MM
        j = geo.with_neck(float(d)) if geo is not None else reference_joint(float(d) / MM)
        per_rad = j.peak_surface_strain(1.0)
        out[i] = mat.elongation_at_break / safety / per_rad
    return out


def closed_form_stiffness(robot, q, tensions, *, gravity=True) -> np.ndarray:
    """Joint stiffnesses that make the planar shape ``q`` an equilibrium, N·m/rad ``(n,)``.

    Single tendon, single target shape: k_i = [T m_i(θ*) − τ_g,i(θ*)] / θ_i*.
    The tendon and gravity torques are taken from the model with the joints' own stiffness set
    to zero (the same equations :func:`~modten_design.statics.solve_shape` solves), so the
    formula is exact for any number of tendons at fixed tensions when the loads are planar.

    Parameters
    ----------
    robot : Robot
    q : (n,) rad
        Signed planar joint angles about the planar axis (``Shape.q`` of a planar solve).
    tensions : dict tendon -> N
    gravity : bool or (3,) m/s²

    Raises
    ------
    ParameterError
        Not planar, a joint angle of zero (k undetermined), or a negative stiffness.
    """
    from ..physics import build_model
    from ..statics import gravity_vector, planar_axis

    g = gravity_vector(gravity, robot.gravity)
    u = planar_axis(robot, dict(tensions), {}, g, None, [], [], False)
    if u is None:
        raise ParameterError("closed_form_stiffness needs planar loads (tendons in one plane)")
    q = np.asarray(q, float).reshape(-1)
    if q.size != robot.n_modules:
        raise ParameterError(f"q must have {robot.n_modules} angles, got {q.size}")
    if np.any(np.abs(q) < 1e-9):
        raise ParameterError("q has a straight joint: its stiffness is not determined")
    model = build_model(robot, planar=True, with_obstacles=False)
    p = model.params(robot, tensions=dict(tensions), gravity=g, planar_axis=u,
                     stiffness=np.zeros(robot.n_modules))
    r = model.residual(q, p).full().ravel()
    k = -r / q
    if np.any(k <= 0):
        raise ParameterError(f"the target shape needs a negative stiffness at joint(s) "
                             f"{', '.join(str(i + 1) for i in np.nonzero(k <= 0)[0])}")
    return k


def planar_angles_from_points(robot, tops, axis) -> np.ndarray | None:
    """Sequential inverse kinematics: signed planar angles whose top faces best match
    ``tops`` (n, 3) m, or None if the points are not in the bending plane."""
    n = robot.n_modules
    R = np.eye(3)
    prev_top = np.zeros(3)
    q = np.zeros(n)
    u = np.asarray(axis)
    for i in range(n):
        h = robot.modules[i].joint.length
        l = robot.modules[i].segment.length  # noqa: E741
        piv = prev_top + R[:, 2] * h / 2
        v = tops[i] - piv
        if np.linalg.norm(v) < 1e-12:
            return None
        v = v / np.linalg.norm(v)
        a = R[:, 2]
        ang = math.atan2(float(np.cross(a, v) @ u), float(a @ v))
        # rotation about u by ang
        K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        Rel = np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K
        R = R @ Rel
        q[i] = ang
        prev_top = piv + R[:, 2] * (h / 2 + l)
        if np.linalg.norm(prev_top - tops[i]) > 1e-3 * (h + l):
            return None
    return q


def closed_form_init(robot, pcs, law, lo, hi):
    """Necks from the closed form when one case pins every module's top face (planar)."""
    for pc in pcs:
        c = pc.case
        if pc.axis is None or c.free_tensions or c.pulls or c.tip_force is not None or \
                c.free_pulls or c.forces or c.moments or pc.friction:
            continue
        pts = {t.module: t.point for t in c.targets if t.kind == "point"}
        if len(pts) != robot.n_modules:
            continue
        q = planar_angles_from_points(robot, np.array([pts[i] for i in range(robot.n_modules)]),
                                       pc.axis)
        if q is None or np.any(np.abs(q) < 1e-6):
            continue
        try:
            k = closed_form_stiffness(robot, q, c.tensions, gravity=pc.gravity)
        except ParameterError:
            continue
        klo, khi = law.stiffness(lo), law.stiffness(hi)
        return law.neck_for(np.clip(k, klo, khi))
    return None
