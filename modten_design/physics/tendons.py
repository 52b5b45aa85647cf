"""Tendons: holes, routed lengths and their derivatives, capstan friction.

Holes at (r cos φ, r sin φ) on the base's top face and on both faces of every segment; the
routed length ℓ is the sum of the straight spans across the joint gaps up to the tendon's end
module (the spans inside a rigid segment are constant).  For one hole pair at distance
a = h/2 from the pivot, ℓ = 2(a cos(β/2) − r sin(β/2)) and the moment arm is
−∂ℓ/∂β = r cos(β/2) + a sin(β/2).
"""
from __future__ import annotations

import numpy as np

__all__ = ["span_sx", "joint_tendon_terms_sx", "capstan_forces_sx", "tendon_paths",
           "taut_pull"]


def taut_pull(command, zero, pretension, compliance):
    """Pull-in from the straight, just-taut tendon of a displacement command, m.

    A servo's command ``u`` (m, signed: > 0 pulls in, < 0 releases) is measured from the
    tendon's zero ``z`` (m), where the straight robot's tendon carries its ``pretension``
    T0 (N) through the axial compliance c = 1/k (m/N).  The tendon's length constraint
    ``Σ h − ℓ(q) − pull + c T = 0`` (with T ≥ 0) then takes

        pull = u − z + c T0,

    so at u = z the straight tendon carries T0, and a released tendon goes slack below
    u = z − T0/k.  numpy or casadi arguments (elementwise).
    """
    return command - zero + pretension * compliance


def tendon_paths(robot, frames) -> dict:
    """Polylines of the tendons through their holes, name -> ``(k, 3)`` m: the base's top
    face, then the lower and top faces of every segment up to the tendon's end module.

    frames : (n, 4, 4) the segments' lower-face frames (``Shape.frames``).
    """
    frames = np.asarray(frames, dtype=float)
    out = {}
    for t in robot.tendons:
        h = t.hole()          # on the face, in the face's frame
        pts = [h]
        for i in range(t.end_module + 1):
            F = frames[i]
            pts.append(F[:3, 3] + F[:3, :3] @ h)
            pts.append(F[:3, 3] + F[:3, :3] @ (h + [0.0, 0.0, robot.modules[i].segment.length]))
        out[t.name] = np.array(pts)
    return out


def span_sx(coef, x, y, r, a):
    """Straight tendon span across one joint, m.

    Holes at v1 = (x, y, a) on the upper face (rotated by Rel) and v2 = (x, y, −a) on the
    lower face, in the pivot's frame; Rel = I + s1 [w]× + s2 [w]×² with ``coef = (s1, s2, w)``.
    |Rel v1 − v2|² = 2(r² + a²) − 2 v2ᵀ Rel v1, and v2ᵀ[w]×v1 = w·(v1 × v2),
    v2ᵀ[w]×²v1 = (w·v1)(w·v2) − |w|² v1·v2.
    """
    import casadi as ca
    s1, s2, w = coef
    d12 = r * r - a * a
    wc = 2 * a * (w[1] * x - w[0] * y)          # w · (v1 × v2), v1 × v2 = (−2ay, 2ax, 0)
    wxy = w[0] * x + w[1] * y
    wv1, wv2 = wxy + w[2] * a, wxy - w[2] * a
    bil = d12 + s1 * wc + s2 * (wv1 * wv2 - ca.dot(w, w) * d12)
    return ca.sqrt(2 * (r * r + a * a) - 2 * bil)


def joint_tendon_terms_sx(cd, w, spans):
    """Gradient (3,) and Hessian (3, 3) in the rotation vector w of Σ T ℓ over the spans
    crossing one joint, ``spans`` = [(T, x, y, r, a)]: :func:`span_sx` differentiated by hand
    and summed before the outer products (far fewer operations than automatic
    differentiation of all spans).

    With t = |w|², Rel = I + s1(t)[w]× + s2(t)[w]×² (``cd`` = s1, s1', s1'', s2, s2', s2''
    at t), a span is s = √(2(r² + a²) − 2 B), B = d + s1 c + s2 P with d = r² − a²,
    c = g_c·w (g_c = 2a(−y, x, 0)), P = (g₁·w)(g₂·w) − t d (g₁ = (x, y, a), g₂ = (x, y, −a)):
    ∇B = 2(s1' c + s2' P) w + s1 g_c + s2 ∇P,  ∇P = (g₁·w) g₂ + (g₂·w) g₁ − 2 d w,
    ∇²B = 4(s1'' c + s2'' P) wwᵀ + 2(s1' c + s2' P) I + w uᵀ + u wᵀ + s2 ∇²P with
    u = 2 s1' g_c + 2 s2' ∇P, ∇²P = g₁g₂ᵀ + g₂g₁ᵀ − 2d I;  ∇s = −∇B / s and
    ∇²s = −∇²B / s − ∇B ∇Bᵀ / s³.
    """
    import casadi as ca
    s1, s1p, s1pp, s2, s2p, s2pp = cd
    t = ca.dot(w, w)
    g = ca.SX.zeros(3)
    outer = ca.SX.zeros(3, 3)
    k_ww = k_I = k_hp = 0          # Σ κ (…) with κ = −T / s
    hxx = hxy = hyy = hzz = 0      # Σ κ ∇²P entries (the z row/column has only zz)
    u = ca.SX.zeros(3)
    for T, x, y, r, a in spans:
        d12 = r * r - a * a
        gc = ca.vertcat(-2 * a * y, 2 * a * x, 0)
        g1, g2 = ca.vertcat(x, y, a), ca.vertcat(x, y, -a)
        c = ca.dot(gc, w)
        v1, v2 = ca.dot(g1, w), ca.dot(g2, w)
        P = v1 * v2 - t * d12
        gP = v1 * g2 + v2 * g1 - 2 * d12 * w
        B = d12 + s1 * c + s2 * P
        gB = 2 * (s1p * c + s2p * P) * w + s1 * gc + s2 * gP
        span = ca.sqrt(2 * (r * r + a * a) - 2 * B)
        kappa = -T / span
        g = g + kappa * gB
        outer = outer - (kappa / span ** 2) * ca.mtimes(gB, gB.T)
        k_ww = k_ww + kappa * (s1pp * c + s2pp * P)
        k_I = k_I + kappa * (s1p * c + s2p * P)
        u = u + kappa * (2 * s1p * gc + 2 * s2p * gP)
        hxx, hxy, hyy = hxx + kappa * 2 * x * x, hxy + kappa * 2 * x * y, hyy + kappa * 2 * y * y
        hzz = hzz - kappa * 2 * a * a
        k_hp = k_hp + kappa * d12
    HP = ca.vertcat(ca.horzcat(hxx, hxy, 0), ca.horzcat(hxy, hyy, 0), ca.horzcat(0, 0, hzz)) \
        - 2 * k_hp * ca.SX.eye(3)
    H = (4 * k_ww * ca.mtimes(w, w.T) + 2 * k_I * ca.SX.eye(3) + ca.mtimes(w, u.T)
         + ca.mtimes(u, w.T) + s2 * HP - outer)
    return g, H




def capstan_forces_sx(spec, q, rels, mu, tr, ta, h):
    """Per tendon, the generalised force per newton of motor-side tension with capstan
    friction at the holes: Σ_i f_i ∇ℓ_i, f_i = exp(−μ Σ wrap angles from the base's hole
    to span i's lower hole).  At each hole the tendon turns between the face's axis and
    the span (wrap β = angle between them, smoothed by 1e-8 rad at β = 0); μ < 0 models a
    tendon sliding out (tension growing toward the anchor)."""
    import casadi as ca
    ez = ca.SX([0, 0, 1])
    out = []
    for j, end in enumerate(spec.tendon_ends):
        x, y = tr[j] * ca.cos(ta[j]), tr[j] * ca.sin(ta[j])
        wrap = 0
        G = ca.SX.zeros(q.numel())
        for i in range(end + 1):
            a = h[i] / 2
            sv = ca.mtimes(rels[i], ca.vertcat(x, y, a)) - ca.vertcat(x, y, -a)
            su = ca.mtimes(rels[i].T, sv)          # the span in the upper frame
            span = ca.norm_2(sv)
            beta_low = ca.atan2(ca.sqrt(sv[0] ** 2 + sv[1] ** 2 + (1e-8 * span) ** 2),
                                ca.dot(ez, sv))
            beta_up = ca.atan2(ca.sqrt(su[0] ** 2 + su[1] ** 2 + (1e-8 * span) ** 2),
                               ca.dot(ez, su))
            wrap = wrap + beta_low
            G = G + ca.exp(-mu[j] * wrap) * ca.gradient(span, q)
            wrap = wrap + beta_up
        out.append(G)
    return out
