"""Rotations of the joint model, each formula written once: casadi (symbolic, for the model)
and numpy (for results, exports and meshes) where both are needed.

exp([w]×) = I + a K + b K² with a = sin θ/θ, b = (1 − cos θ)/θ² (θ = |w|, K = [w]×); its left
Jacobian J_l = I + b K + c K², c = (θ − sin θ)/θ³ (δR Rᵀ = [J_l δw]×).  The twist ψ of a
joint splits its rotation as Rel = R_min(d) R_z(ψ), d = Rel e_z, R_min the minimal rotation
taking +z to d.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["rotation_vector", "exp_map", "twist_angles", "skew_sx", "exp_coefficients_sx",
           "axis_rotation_sx", "joint_local_sx", "exp_coefficient_derivatives_sx",
           "twist_angle_sx", "euler_rotation"]


def euler_rotation(angles):
    """R = Rz(a_z) Ry(a_y) Rx(a_x) of three angles (rad): numpy (3, 3) for numbers, casadi
    for symbols (the robot file's ``rotation_deg`` order: a frame's orientation in its
    parent)."""
    import casadi as ca

    symbolic = (ca.SX, ca.MX)
    # by type, not by trying numpy: how numpy fails on a casadi symbol differs between
    # releases (TypeError, casadi's own Exception, AttributeError 'full')
    if isinstance(angles, symbolic) or (isinstance(angles, (list, tuple))
                                        and any(isinstance(a, symbolic) for a in angles)):
        ax, ay, az = angles[0], angles[1], angles[2]
        c, s = ca.cos, ca.sin
        rows = lambda m: ca.vertcat(*[ca.horzcat(*r) for r in m])  # noqa: E731
    else:
        ax, ay, az = (float(a) for a in np.asarray(angles, float).reshape(3))
        c, s = math.cos, math.sin
        rows = np.array
    rx = rows([[1, 0, 0], [0, c(ax), -s(ax)], [0, s(ax), c(ax)]])
    ry = rows([[c(ay), 0, s(ay)], [0, 1, 0], [-s(ay), 0, c(ay)]])
    rz = rows([[c(az), -s(az), 0], [s(az), c(az), 0], [0, 0, 1]])
    if rows is np.array:
        return rz @ ry @ rx
    return ca.mtimes(rz, ca.mtimes(ry, rx))


# ------------------------------------------------------------------ numpy
def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis × angle, rad) of a 3×3 rotation matrix, ``(3,)`` (the log map).

    Near a half turn (θ > π − 1e-6) the axis comes from the symmetric part, (R + I)/2 = a aᵀ
    for θ = π: its largest column, normalised, with the sign of the skew part where that is
    still resolvable.
    """
    R = np.asarray(R, float)
    c = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    th = math.acos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-6:
        return 0.5 * v                       # sin θ/θ = 1 − θ²/6: error < 1e-13
    if th > math.pi - 1e-6:
        A = 0.5 * (R + np.eye(3))
        axis = A[:, int(np.argmax(np.diag(A)))]
        axis = axis / np.linalg.norm(axis)
        if axis @ v < 0:
            axis = -axis
        return axis * th
    return v * th / (2 * math.sin(th))


def exp_map(w: np.ndarray) -> np.ndarray:
    """Rotation matrices of rotation vectors, ``(m, 3) -> (m, 3, 3)`` (Rodrigues)."""
    w = np.atleast_2d(np.asarray(w, float))
    angle = np.linalg.norm(w, axis=1)
    small = angle < 1e-12
    axis = np.where(small[:, None], 0.0, w / np.where(small, 1.0, angle)[:, None])
    K = np.zeros((len(w), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3)[None] + s * K + (1 - c) * (K @ K)


def twist_angles(rel: np.ndarray) -> np.ndarray:
    """Twist ψ of relative rotations ``(n, 3, 3)``: rel = R_min(d) R_z(ψ), rad ``(n,)``.

    d = rel e_z; R_min = I + K + K²/(1 + d_z) with K = [(−d_y, d_x, 0)]×; ψ is the angle of
    the first column of R_minᵀ rel (NaN for a joint folded back, d_z = −1).
    """
    d = rel[:, :, 2]
    c = d[:, 2]
    f = 1.0 / (1.0 + np.maximum(c, -1 + 1e-12))
    # rows of R_min(d)ᵀ (R_min = I + K + K²/(1+c), K = [(−d_y, d_x, 0)]×)
    r0 = np.column_stack([1 - d[:, 0] ** 2 * f, -d[:, 0] * d[:, 1] * f, -d[:, 0]])
    r1 = np.column_stack([-d[:, 0] * d[:, 1] * f, 1 - d[:, 1] ** 2 * f, -d[:, 1]])
    ex = rel[:, :, 0]
    psi = np.arctan2(np.sum(r1 * ex, axis=1), np.sum(r0 * ex, axis=1))
    psi[c <= -1 + 1e-12] = np.nan
    return psi


# ------------------------------------------------------------------ casadi
def skew_sx(w):
    """[w]× of a casadi 3-vector."""
    import casadi as ca
    return ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]),
                      ca.horzcat(-w[1], w[0], 0))


def exp_coefficients_sx(t2):
    """a = sin θ/θ, b = (1 − cos θ)/θ², c = (θ − sin θ)/θ³ as functions of t2 = θ².

    Taylor series below θ = 0.1 (truncation error < 1e-17), closed forms above.
    """
    import casadi as ca
    small = t2 < 1e-2
    t2s = ca.if_else(small, 1.0, t2)
    th = ca.sqrt(t2s)
    a_t = 1 - t2 / 6 + t2 ** 2 / 120 - t2 ** 3 / 5040 + t2 ** 4 / 362880
    b_t = 0.5 - t2 / 24 + t2 ** 2 / 720 - t2 ** 3 / 40320 + t2 ** 4 / 3628800
    c_t = 1 / 6 - t2 / 120 + t2 ** 2 / 5040 - t2 ** 3 / 362880 + t2 ** 4 / 39916800
    a_e = ca.sin(th) / th
    a = ca.if_else(small, a_t, a_e)
    b = ca.if_else(small, b_t, 2 * ca.sin(th / 2) ** 2 / t2s)
    c = ca.if_else(small, c_t, (1 - a_e) / t2s)
    return a, b, c


def axis_rotation_sx(u, angle):
    """Rotation by ``angle`` about the unit axis ``u`` (casadi)."""
    import casadi as ca
    K = skew_sx(u)
    return ca.SX.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * ca.mtimes(K, K)


def joint_local_sx():
    """casadi Function (w, v) -> (Rel, J_l, ∂(J_lᵀ v)/∂w, a, b) of one joint.

    Rel = exp([w]×) = I + aK + bK²; J_l = I + bK + cK² is the left Jacobian of exp:
    δRel Relᵀ = [J_l δw]×.
    """
    import casadi as ca
    ws, vs = ca.SX.sym("w", 3), ca.SX.sym("v", 3)
    a, b, c = exp_coefficients_sx(ca.dot(ws, ws))
    K = skew_sx(ws)
    K2 = ca.mtimes(K, K)
    Rel = ca.SX.eye(3) + a * K + b * K2
    Jl = ca.SX.eye(3) + b * K + c * K2
    JTv = vs - b * ca.cross(ws, vs) + c * ca.cross(ws, ca.cross(ws, vs))
    D = ca.jacobian(JTv, ws)
    return ca.Function("joint_local", [ws, vs], [Rel, Jl, D, a, b])


def exp_coefficient_derivatives_sx():
    """casadi Function t -> (a, a', a'', b, b', b'') of :func:`exp_coefficients_sx` in
    t = θ²."""
    import casadi as ca
    t = ca.SX.sym("t")
    a, b, _ = exp_coefficients_sx(t)
    da, db = ca.jacobian(a, t), ca.jacobian(b, t)
    return ca.Function("coef_d", [t], [a, da, ca.jacobian(da, t), b, db, ca.jacobian(db, t)])


def twist_angle_sx(rel):
    """Twist ψ of one relative rotation (casadi 3×3): the formula of :func:`twist_angles`."""
    import casadi as ca
    d, ex = rel[:, 2], rel[:, 0]
    f = 1 / (1 + d[2])
    c0 = (1 - d[0] ** 2 * f) * ex[0] - d[0] * d[1] * f * ex[1] - d[0] * ex[2]
    c1 = -d[0] * d[1] * f * ex[0] + (1 - d[1] ** 2 * f) * ex[1] - d[1] * ex[2]
    return ca.atan2(c1, c0)
