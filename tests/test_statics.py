"""solve_shape against analytic references, invariants and bad input."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from modten_design.errors import ConvergenceError, ParameterError
from modten_design.physics import ModelSpec, Model
from modten_design.robot import (Capsule, JointSpec, Module, Plane, Robot, SegmentSpec, Sphere,
                                 Box, Tendon)
from modten_design.statics import solve_shape

H, L, RSEG, RT = 0.024, 0.035, 0.016, 0.011     # the example's geometry, m


def make_robot(n=5, k=0.3, mass=0.03, gravity=(0.0, 0.0, 0.0), angles=(0, 90, 180, 270),
               end=None, obstacles=(), stiffness=None):
    ks = np.broadcast_to(k if stiffness is None else stiffness, (n,))
    mods = tuple(Module(JointSpec(H, stiffness=float(ks[i])), SegmentSpec(L, mass, RSEG))
                 for i in range(n))
    tendons = tuple(Tendon(f"T{j + 1}", RT, math.radians(a), n - 1 if end is None else end)
                    for j, a in enumerate(angles))
    return Robot("test", mods, tendons, gravity=gravity, obstacles=obstacles)


# --------------------------------------------------------------------------- references
@pytest.mark.parametrize("kw", [dict(), dict(twist=True), dict(planar=False)])
def test_zero_load_is_straight(kw):
    robot = make_robot(6)
    s = solve_shape(robot, **kw)
    assert s.converged and s.stable
    np.testing.assert_allclose(s.lam, 0.0, atol=1e-14)
    z = [H / 2 + i * (H + L) for i in range(6)]
    np.testing.assert_allclose(s.pivots, np.column_stack([np.zeros(6), np.zeros(6), z]),
                               atol=1e-15)
    np.testing.assert_allclose(s.tip, [0, 0, 6 * (H + L)], atol=1e-15)


@pytest.mark.parametrize("planar", [True, False])
def test_one_joint_under_a_moment(planar):
    # a moment fixed in space about +y on the only segment: k θ = M exactly
    k, M = 0.25, 0.04
    robot = make_robot(1, k=k)
    s = solve_shape(robot, moments=[(0, (0.0, M, 0.0))], planar=planar)
    assert s.planar is planar
    np.testing.assert_allclose(s.lam[0], M / k, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.theta[0], 0.0, atol=1e-12)     # bends toward +x
    assert "no potential" in s.stability_note


def test_one_joint_under_a_tip_force():
    # a force F fixed in space along +x at the tip: k θ = F (h/2 + l) cos θ
    k, F = 0.2, 1.5
    s = solve_shape(make_robot(1, k=k), tip_force=(F, 0.0, 0.0))
    arm = H / 2 + L
    theta = brentq(lambda t: k * t - F * arm * math.cos(t), 0, 1.5, xtol=1e-15)
    np.testing.assert_allclose(s.lam[0], theta, atol=1e-12)


def exact_uniform(k, T, r=RT, a=H / 2):
    """Each joint of a uniform stack under one tendon: k θ = T (r cos(θ/2) + a sin(θ/2))."""
    return brentq(lambda t: k * t - T * (r * math.cos(t / 2) + a * math.sin(t / 2)), 0, 3,
                  xtol=1e-15)


@pytest.mark.parametrize("planar", ["auto", False])
@pytest.mark.parametrize("T", [0.5, 4.0, 12.0])
def test_uniform_stack_one_tendon_matches_exact_discrete_solution(T, planar):
    robot = make_robot(8, k=0.3, end=5)
    s = solve_shape(robot, tensions={"T2": T}, planar=planar)
    theta = exact_uniform(0.3, T)
    np.testing.assert_allclose(s.lam[:6], theta, rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.lam[6:], 0.0, atol=1e-12)       # beyond the anchor
    np.testing.assert_allclose(s.theta[:6], math.pi / 2, atol=1e-9)   # toward +y
    # the tendon's length is the sum of its spans 2(a cos(θ/2) − r sin(θ/2))
    np.testing.assert_allclose(s.tendon_lengths["T2"],
                               6 * 2 * (H / 2 * math.cos(theta / 2) - RT * math.sin(theta / 2)),
                               rtol=1e-12)


def test_mirrored_tendons_give_mirrored_shapes():
    rng = np.random.default_rng(4)
    robot = make_robot(6, gravity=(0.5, 0.0, -9.81), stiffness=rng.uniform(0.2, 0.5, 6))
    for _ in range(3):
        a, b, c = rng.uniform(0.5, 3.0, 3)
        s1 = solve_shape(robot, tensions={"T1": a, "T2": b, "T4": c})
        s2 = solve_shape(robot, tensions={"T1": a, "T2": c, "T4": b})    # y -> −y
        mirror = np.array([1.0, -1.0, 1.0])
        np.testing.assert_allclose(s2.pivots, s1.pivots * mirror, atol=1e-12)
        np.testing.assert_allclose(s2.tip, s1.tip * mirror, atol=1e-12)
        np.testing.assert_allclose(s2.theta, -s1.theta, atol=1e-9)
        np.testing.assert_allclose(s2.lam, s1.lam, atol=1e-12)


def test_two_orthogonal_small_loads_superpose():
    robot = make_robot(6, stiffness=np.linspace(0.4, 0.2, 6))
    eps = 0.02
    t0 = solve_shape(robot).tip
    d1 = solve_shape(robot, tensions={"T1": eps}).tip - t0
    d2 = solve_shape(robot, tip_force=(0.0, eps, 0.0)).tip - t0
    d12 = solve_shape(robot, tensions={"T1": eps}, tip_force=(0.0, eps, 0.0)).tip - t0
    err = np.linalg.norm(d12 - d1 - d2)
    assert np.linalg.norm(d1) > 1e-4 and np.linalg.norm(d2) > 1e-4
    assert err < 1e-3 * (np.linalg.norm(d1) + np.linalg.norm(d2))
    # and the mismatch is second order: halving the loads quarters it
    h1 = solve_shape(robot, tensions={"T1": eps / 2}).tip - t0
    h2 = solve_shape(robot, tip_force=(0.0, eps / 2, 0.0)).tip - t0
    h12 = solve_shape(robot, tensions={"T1": eps / 2}, tip_force=(0.0, eps / 2, 0.0)).tip - t0
    np.testing.assert_allclose(np.linalg.norm(h12 - h1 - h2) / err, 0.25, rtol=0.05)


def test_planar_and_3d_agree():
    robot = make_robot(7, gravity=(-9.81, 0.0, 0.0), stiffness=np.linspace(0.5, 0.2, 7))
    a = solve_shape(robot, tensions={"T1": 3.0})
    b = solve_shape(robot, tensions={"T1": 3.0}, planar=False)
    c = solve_shape(robot, tensions={"T1": 3.0}, planar=False, twist=True)
    assert a.planar and not b.planar
    for s in (b, c):
        np.testing.assert_allclose(s.pivots, a.pivots, atol=1e-12)
        np.testing.assert_allclose(s.lam, a.lam, atol=1e-10)
    np.testing.assert_allclose(c.twist, 0.0, atol=1e-10)


def test_warm_start_gives_the_same_shape():
    robot = make_robot(10, gravity=(0.0, -9.81, 0.0))
    cold = solve_shape(robot, tensions={"T1": 2.0, "T2": 1.0})
    warm = solve_shape(robot, tensions={"T1": 2.1, "T2": 1.0}, q0=cold)
    again = solve_shape(robot, tensions={"T1": 2.1, "T2": 1.0})
    np.testing.assert_allclose(warm.pivots, again.pivots, atol=1e-12)
    assert warm.iterations < again.iterations


def test_stability_flags_a_buckled_upright_robot():
    # heavy segments standing up: straight is an equilibrium but unstable; hanging is stable
    up = solve_shape(make_robot(10, k=0.2, gravity=(0, 0, -9.81)))
    down = solve_shape(make_robot(10, k=0.2, gravity=(0, 0, 9.81)))
    np.testing.assert_allclose(up.lam, 0.0, atol=1e-14)
    assert up.stable is False and up.min_eigenvalue < 0
    assert any("unstable" in w for w in up.warnings)
    assert down.stable is True and down.min_eigenvalue > 0


# --------------------------------------------------------------------------- model internals
@pytest.mark.parametrize("twist,planar", [(False, False), (True, False), (False, True)])
def test_model_jacobian_matches_finite_differences(twist, planar):
    robot = make_robot(4, gravity=(0.3, 0.0, -9.81), stiffness=[0.3, 0.2, 0.4, 0.25])
    spec = ModelSpec(4, (3, 3, 3, 3), (), (2,), (1,), twist, planar)
    model = Model(spec)
    py = 0.0 if planar else -0.2
    p = model.params(robot, tensions={"T1": 2.0, "T2": 0.0 if planar else 1.0},
                     tip_force=(0.1, 0.0 if planar else 0.2, -0.3),
                     forces=[(2, np.array([0.3, 0.0, 0.5]), np.array([0.01, 0.0, 0.02]))],
                     moments=[(1, np.array([0.0, 0.02, 0.0]) + [0.01 * (not planar), 0,
                                                                  py * 0.1])],
                     planar_axis=(0.0, 1.0, 0.0))
    rng = np.random.default_rng(1)
    q = rng.normal(size=model.q_size) * 0.4
    J = model.jacobian(q, p).full()
    Jfd = np.zeros_like(J)
    for j in range(model.q_size):
        dq = np.zeros(model.q_size)
        dq[j] = 1e-6
        Jfd[:, j] = (model.residual(q + dq, p).full().ravel()
                     - model.residual(q - dq, p).full().ravel()) / 2e-6
    np.testing.assert_allclose(J, Jfd, atol=1e-8)
    # without moments the residual is the gradient of the energy (finite differences)
    model2 = Model(ModelSpec(4, (3, 3, 3, 3), (), (2,), (), twist, planar))
    p2 = model2.params(robot, tensions={"T1": 2.0}, tip_force=(0.1, 0.0, -0.3),
                       forces=[(2, np.array([0.3, 0.0, 0.5]), np.array([0.01, 0.0, 0.02]))],
                       planar_axis=(0.0, 1.0, 0.0))
    r = model2.residual(q, p2).full().ravel()
    gfd = np.array([(float(model2.energy(q + e, p2)) - float(model2.energy(q - e, p2))) / 2e-6
                    for e in np.eye(model2.q_size) * 1e-6])
    np.testing.assert_allclose(r, gfd, atol=1e-8)
    Jh = model2.jacobian(q, p2).full()
    np.testing.assert_allclose(Jh, Jh.T, atol=1e-12)                 # a Hessian


@pytest.mark.parametrize("twist", [False, True])
def test_hand_written_tendon_derivatives_match_automatic_differentiation(twist):
    # the tendon terms of the residual and Jacobian are differentiated by hand in model.py;
    # casadi's automatic derivatives of the energy and of the residual are the reference,
    # at straight, in the Taylor branch (|ω| < 0.1), at its switch and beyond
    import casadi as ca
    robot = make_robot(5, gravity=(0.3, -1.0, -9.81), stiffness=[0.3, 0.2, 0.4, 0.25, 0.3],
                       end=None)
    robot = Robot("ends", robot.modules, tuple(
        Tendon(f"T{j + 1}", RT * (1 + 0.1 * j), math.radians(a), e)
        for j, (a, e) in enumerate(((0, 4), (80, 2), (190, 4), (275, 0)))),
        gravity=robot.gravity)
    model = Model(ModelSpec(5, (4, 2, 4, 0), (), (), (), twist, False))
    p = model.params(robot, tensions={"T1": 2.0, "T2": 1.5, "T3": 0.4, "T4": 3.0},
                     tip_force=(0.1, 0.2, -0.3))
    q = ca.SX.sym("q", model.q_size)
    grad = ca.Function("g", [q], [ca.gradient(model.energy(q, p), q)])
    jac = ca.Function("j", [q], [ca.jacobian(model.residual(q, p), q)])
    rng = np.random.default_rng(7)
    dirs = rng.normal(size=(4, model.q_size))
    for scale in (0.0, 1e-7, 0.02, 0.0999, 0.1001, 0.6):
        for d in dirs[:1] if scale == 0 else dirs:
            qv = d / np.abs(d).max() * scale
            r = model.residual(qv, p).full().ravel()
            J = model.jacobian(qv, p).full()
            np.testing.assert_allclose(r, grad(qv).full().ravel(), rtol=0, atol=1e-13)
            np.testing.assert_allclose(J, jac(qv).full(), rtol=0, atol=1e-11)
            np.testing.assert_allclose(J, J.T, rtol=0, atol=1e-13)


def test_rotation_parametrisation_matches_the_modten_convention():
    # tilt vector (ωx, ωy): λ = |ω|, θ = atan2(−ωx, ωy)
    robot = make_robot(1)
    spec = ModelSpec(1, (0, 0, 0, 0))
    model = Model(spec)
    p = model.params(robot)
    for wx, wy in [(0.3, 0.0), (0.0, 0.3), (-0.2, 0.1), (0.1, -0.4)]:
        d = model.forward(np.array([wx, wy]), p)[6].full().ravel()
        lam, th = math.hypot(wx, wy), math.atan2(-wx, wy)
        np.testing.assert_allclose(d, [math.sin(lam) * math.cos(th),
                                       math.sin(lam) * math.sin(th), math.cos(lam)],
                                   atol=1e-15)


# --------------------------------------------------------------------------- slack, contact
def test_antagonistic_pair_under_displacement_control_leaves_the_slack_one_at_zero():
    # a tip force bends the stack toward +x; both tendons are held at their straight length:
    # T3 (−x) is stretched and carries the load, T1 (+x) goes slack with exactly zero tension
    robot = make_robot(6)
    s = solve_shape(robot, pulls={"T1": 0.0, "T3": 0.0}, tip_force=(1.0, 0.0, 0.0))
    assert s.tensions["T1"] == 0.0
    assert s.slacks["T1"] > 1e-4
    assert s.tensions["T3"] > 1.0 and s.slacks["T3"] == 0.0
    np.testing.assert_allclose(s.tendon_lengths["T3"], 6 * H, atol=1e-12)  # held length
    # the same shape under force control with the reported tension
    f = solve_shape(robot, tensions={"T3": s.tensions["T3"]}, tip_force=(1.0, 0.0, 0.0))
    np.testing.assert_allclose(f.pivots, s.pivots, atol=1e-10)


def test_pull_gives_the_length_and_matches_force_control():
    robot = make_robot(6)
    s = solve_shape(robot, pulls={"T1": 0.004, "T2": 0.0})
    np.testing.assert_allclose(s.tendon_lengths["T1"], 6 * H - 0.004, atol=1e-12)
    assert s.tensions["T1"] > 0 and s.tensions["T2"] == 0.0
    f = solve_shape(robot, tensions={"T1": s.tensions["T1"]})
    np.testing.assert_allclose(f.lam, s.lam, atol=1e-10)
    np.testing.assert_allclose(f.lam, exact_uniform(0.3, s.tensions["T1"]), atol=1e-9)


def test_elastic_tendon_stretches_by_tension_over_stiffness():
    base = make_robot(6)
    ka = 2000.0      # N/m
    t1 = Tendon("T1", RT, 0.0, 5, stiffness=ka)
    robot = base.with_(tendons=(t1,) + base.tendons[1:])
    s = solve_shape(robot, pulls={"T1": 0.004})
    T = s.tensions["T1"]
    np.testing.assert_allclose(s.tendon_lengths["T1"], 6 * H - 0.004 + T / ka, atol=1e-12)
    stiff = solve_shape(base, pulls={"T1": 0.004})
    assert 0 < T < stiff.tensions["T1"]


@pytest.mark.parametrize("planar", ["auto", False])
def test_sphere_obstacle_is_not_penetrated_and_its_force_balances(planar):
    sphere = Sphere((0.21, 0.0, 0.17), 0.05)
    robot = make_robot(8, obstacles=(sphere,))
    free = solve_shape(robot, tensions={"T1": 6.0}, contact=False)
    gap_free = [np.linalg.norm(_closest(free, i, sphere.center) - sphere.center)
                - sphere.radius - RSEG for i in range(8)]
    assert min(gap_free) < -0.005            # without contact the robot would pass through
    s = solve_shape(robot, tensions={"T1": 6.0}, planar=planar)
    assert s.planar is (planar == "auto")
    assert s.contacts
    for i in range(8):
        gap = np.linalg.norm(_closest(s, i, sphere.center) - sphere.center) - sphere.radius \
            - RSEG
        assert gap > -1e-9
    for c in s.contacts:
        assert abs(c.gap) < 1e-9 and c.magnitude > 0
        np.testing.assert_allclose(np.linalg.norm(c.point - np.asarray(sphere.center)),
                                   sphere.radius, atol=1e-9)
    # the reported contact forces, applied as forces fixed in space, hold the same shape
    loads = []
    for c in s.contacts:
        F = s.frames[c.module]
        local = F[:3, :3].T @ (c.point - F[:3, 3])
        loads.append((c.module, c.force, local))
    loads.sort(key=lambda x: x[0])
    same = solve_shape(robot, tensions={"T1": 6.0}, forces=loads, contact=False, q0=s,
                       planar=planar)
    np.testing.assert_allclose(same.pivots, s.pivots, atol=1e-10)
    assert s.stable


def _closest(shape, i, c):
    a, b = shape.frames[i][:3, 3], shape.tops[i]
    d = b - a
    t = np.clip(np.dot(np.asarray(c) - a, d) / np.dot(d, d), 0, 1)
    return a + t * d


@pytest.mark.parametrize("obstacle", [
    Plane((0.0, 0.0, 0.0), (-1.0, 0.0, 0.0)),
    Box((0.20, 0.0, 0.25), (0.05, 0.05, 0.05)),
    Capsule((0.13, -0.1, 0.22), (0.13, 0.1, 0.22), 0.02),
])
def test_other_obstacles_block_the_robot(obstacle):
    if obstacle.kind == "plane":      # a wall at x = 0.04 m
        obstacle = Plane((0.04, 0.0, 0.0), (-1.0, 0.0, 0.0))
    robot = make_robot(8, obstacles=(obstacle,))
    s = solve_shape(robot, tensions={"T1": 6.0})
    free = solve_shape(robot, tensions={"T1": 6.0}, contact=False)
    assert s.contacts
    assert np.linalg.norm(s.tip - free.tip) > 0.01
    assert not any("penetration" in w for w in s.warnings)


# --------------------------------------------------------------------------- bad input
def test_bad_inputs():
    robot = make_robot(4)
    with pytest.raises(ParameterError, match="unknown tendon 'T9'"):
        solve_shape(robot, tensions={"T9": 1.0})
    with pytest.raises(ParameterError, match="tensions.*>= 0"):
        solve_shape(robot, tensions={"T1": -1.0})
    with pytest.raises(ParameterError, match="pulls.*longer than the robot"):
        solve_shape(robot, pulls={"T1": -10.0})     # signed, but metres (a unit slip)
    for bad in (math.nan, math.inf):
        with pytest.raises(ParameterError, match="finite"):
            solve_shape(robot, tensions={"T1": bad})
    with pytest.raises(ParameterError, match="tip_force"):
        solve_shape(robot, tip_force=(0.0, math.nan, 0.0))
    with pytest.raises(ParameterError, match="both a tension and a pull"):
        solve_shape(robot, tensions={"T1": 1.0}, pulls={"T1": 0.001})
    with pytest.raises(ParameterError, match="module"):
        solve_shape(robot, forces=[(4, (1.0, 0, 0))])
    with pytest.raises(ParameterError, match="past the last module"):
        Robot("r", robot.modules, (Tendon("T1", RT, 0.0, 4),))
    with pytest.raises(ParameterError, match="planar"):
        solve_shape(robot, tensions={"T1": 1.0, "T2": 1.0}, planar=True)


def test_impossible_load_raises_convergence_error():
    # a pull longer than all the joint gaps together: no shape can shorten the tendon so much
    robot = make_robot(4)
    with pytest.raises(ConvergenceError, match="residual") as info:
        solve_shape(robot, pulls={"T1": 0.2})
    assert info.value.residual > 1e-6


def test_compiled_model_gives_the_same_shape():
    robot = make_robot(2, gravity=(0.0, 1.0, -9.81))
    vm = solve_shape(robot, tensions={"T1": 2.0, "T2": 0.5})
    with __import__("warnings").catch_warnings():
        __import__("warnings").simplefilter("ignore", RuntimeWarning)   # no compiler: VM
        cc = solve_shape(robot, tensions={"T1": 2.0, "T2": 0.5}, compiled=True)
    np.testing.assert_allclose(cc.pivots, vm.pivots, atol=1e-14)
    np.testing.assert_allclose(cc.lam, vm.lam, atol=1e-13)


def test_capstan_friction_one_joint_matches_hand_solution():
    # one joint, tendon at +x: the span's tension is T exp(−μ β), β the angle between the
    # base axis and the span at the base's hole; k θ = T e^{−μβ(θ)} (r cos(θ/2) + a sin(θ/2))
    k, T, mu, a, r = 0.2, 3.0, 0.3, H / 2, RT
    robot = make_robot(1, k=k)

    def beta(t):
        sx = r * math.cos(t) + a * math.sin(t) - r
        sz = -r * math.sin(t) + a * math.cos(t) + a
        return math.atan2(abs(sx), sz)

    theta = brentq(lambda t: k * t - T * math.exp(-mu * beta(t))
                   * (r * math.cos(t / 2) + a * math.sin(t / 2)), 0, 2, xtol=1e-15)
    s = solve_shape(robot, tensions={"T1": T}, friction=mu)
    np.testing.assert_allclose(s.lam[0], theta, atol=1e-9)
    assert "capstan" in s.stability_note
    out = solve_shape(robot, tensions={"T1": T}, friction=mu, sliding="out")
    free = solve_shape(robot, tensions={"T1": T})
    assert s.lam[0] < free.lam[0] < out.lam[0]


def test_capstan_friction_decays_along_the_stack():
    robot = make_robot(6)
    free = solve_shape(robot, tensions={"T1": 3.0})
    zero = solve_shape(robot, tensions={"T1": 3.0}, friction=0.0)
    s = solve_shape(robot, tensions={"T1": 3.0}, friction=0.2)
    np.testing.assert_allclose(zero.lam, free.lam, atol=1e-12)
    assert np.all(np.diff(s.lam) < 0) and np.all(s.lam < free.lam)
    with pytest.raises(ParameterError, match="friction"):
        solve_shape(robot, tensions={"T1": 3.0}, friction=-0.1)


def test_off_plane_sphere_pushes_the_robot_sideways_without_penetration():
    sphere = Sphere((0.21, 0.02, 0.17), 0.05)
    robot = make_robot(8, obstacles=(sphere,))
    s = solve_shape(robot, tensions={"T1": 6.0})
    assert not s.planar and s.contacts
    assert s.tip[1] < -1e-3                        # deflected to −y, away from the centre
    for i in range(8):
        gap = np.linalg.norm(_closest(s, i, sphere.center) - sphere.center) - sphere.radius \
            - RSEG
        assert gap > -1e-9
    # global balance of the contact forces: the same shape under them as fixed forces
    loads = sorted(((c.module, c.force, s.frames[c.module][:3, :3].T
                     @ (c.point - s.frames[c.module][:3, 3])) for c in s.contacts),
                   key=lambda x: x[0])
    same = solve_shape(robot, tensions={"T1": 6.0}, forces=loads, contact=False, q0=s)
    np.testing.assert_allclose(same.pivots, s.pivots, atol=1e-10)


def test_unphysical_equilibria_are_refused():
    # a very soft joint under a large tension: the only equilibria of the pivot model have
    # the joint folded beyond where the tendon's holes cross
    with pytest.raises(ConvergenceError, match="unphysical|past the pivot model's reach"):
        solve_shape(make_robot(1, k=0.01), tensions={"T1": 5.0})
    # a strong pull is fine: the span shortens to 2(a cos(θ/2) − r sin(θ/2)) = h − pull,
    # and the perpendicular tendon held at its length goes slack
    s = solve_shape(make_robot(1, k=0.05), pulls={"T1": 0.02, "T2": 0.0})
    theta = brentq(lambda t: 2 * (H / 2 * math.cos(t / 2) - RT * math.sin(t / 2)) - 0.004,
                   0, 2, xtol=1e-15)
    np.testing.assert_allclose(s.lam[0], theta, atol=1e-10)
    assert s.lam[0] > math.radians(70) and s.tensions["T2"] == 0.0


def test_warm_start_across_parametrisations():
    robot = make_robot(6)
    planar = solve_shape(robot, tensions={"T1": 8.0})
    for kw in (dict(planar=False), dict(twist=True)):
        cold = solve_shape(robot, tensions={"T1": 8.0, "T2": 0.01}, **kw)
        warm = solve_shape(robot, tensions={"T1": 8.0, "T2": 0.01}, q0=planar, **kw)
        np.testing.assert_allclose(warm.pivots, cold.pivots, atol=1e-12)
        assert warm.iterations < cold.iterations
        back = solve_shape(robot, tensions={"T1": 8.0}, q0=warm)
        assert back.planar and back.iterations <= 3


# --------------------------------------------------------------------------- self-contact
def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def _pivot_chain(robot, lam, theta=None, twist=None):
    """Frames and top faces of the pivot model built by hand (independent of model.py):
    joint i turns the axis by λ_i toward azimuth θ_i (Rz(θ) Ry(λ) Rz(−θ)) then twists by ψ_i;
    pivot h/2 above the previous top face, lower face h/2 beyond it, top face l further."""
    n = robot.n_modules
    theta = np.zeros(n) if theta is None else theta
    twist = np.zeros(n) if twist is None else twist
    R, top = np.eye(3), np.zeros(3)
    frames, tops = np.zeros((n, 4, 4)), np.zeros((n, 3))
    for i, m in enumerate(robot.modules):
        h, ell = m.joint.length, m.segment.length
        pivot = top + R[:, 2] * h / 2
        R = R @ _rot_z(theta[i]) @ _rot_y(lam[i]) @ _rot_z(-theta[i]) @ _rot_z(twist[i])
        low = pivot + R[:, 2] * h / 2
        top = low + R[:, 2] * ell
        frames[i, :3, :3], frames[i, :3, 3], frames[i, 3, 3] = R, low, 1.0
        tops[i] = top
    return frames, tops, np.asarray(lam, float)


def _face_depth(h, r, lam):
    """Analytic overlap of the two face discs (radius r, h/2 from the pivot) of a joint bent
    by λ: height of the inner rim over the other face, cos(λ/2)(h cos(λ/2) − 2 r sin(λ/2))."""
    return -math.cos(lam / 2) * (h * math.cos(lam / 2) - 2 * r * math.sin(lam / 2))


def test_self_contact_folded_example_warns_without_changing_the_solve():
    from modten_design.robot import load_robot
    robot = load_robot("examples/modten10.toml")
    s = solve_shape(robot, tensions={"T1": 3.0})
    assert s.converged and s.stable          # unchanged: detection only, not a contact model
    assert any("bend limit" in w for w in s.warnings)
    warn = [w for w in s.warnings if w.startswith("self-contact")]
    assert len(warn) == 1 and "joint 10 folded until its faces meet" in warn[0]
    faces = [c for c in s.self_contacts if c.kind == "faces"]
    assert [c.second for c in faces] == [6, 7, 8, 9]          # the 3.5 mm section, ~90°
    for c in faces:
        np.testing.assert_allclose(c.depth, _face_depth(H, RSEG, s.lam[c.second]), rtol=1e-9)
        assert f"{c.depth / 1e-3:.2f} mm" in warn[0]
    caps = [c for c in s.self_contacts if c.kind == "capsules"]
    assert caps and all(c.second - c.first >= 2 and 0 < c.depth <= 2 * RSEG + 1e-12
                        for c in caps)
    assert "self-contact" in " ".join(s.to_dict()["warnings"])
    # well inside: T1 = 1 N curls the tip section by ~25° per joint, no contact
    s1 = solve_shape(robot, tensions={"T1": 1.0})
    assert s1.lam.sum() > math.pi / 2         # past the cheap straight-ish gate
    assert s1.self_contacts == () and not any("self-contact" in w for w in s1.warnings)


@pytest.mark.parametrize("theta_deg, twist_deg", [(0.0, 0.0), (37.0, 25.0)])
def test_self_contact_faces_at_the_analytic_angle(theta_deg, twist_deg):
    # two joints; the second folded just past / just short of 2 atan((h/2)/R), where the
    # face discs of a joint in the pivot model touch at their rims
    from modten_design.statics.selfcontact import self_contacts as _self_contacts
    robot = make_robot(2)
    crit = 2 * math.atan(H / 2 / RSEG)
    th, tw = np.radians([theta_deg] * 2), np.radians([twist_deg] * 2)
    for d, touching in ((1e-3, True), (-1e-3, False)):
        lam = np.array([0.3, crit + d])
        found = _self_contacts(robot, *_pivot_chain(robot, lam, th, tw))
        if touching:
            assert [(c.kind, c.first, c.second) for c in found] == [("faces", 0, 1)]
            np.testing.assert_allclose(found[0].depth, _face_depth(H, RSEG, lam[1]),
                                       rtol=1e-9)
        else:
            assert found == ()
    # the base's face: joint 1 folded past it too
    found = _self_contacts(robot, *_pivot_chain(robot, np.array([crit + 1e-3, 0.0])))
    assert [(c.kind, c.first, c.second) for c in found] == [("faces", -1, 0)]


def test_self_contact_faces_through_solve_shape():
    # a two-module robot loaded until its larger bend is 0.5° past / short of the angle
    robot = make_robot(2, k=0.1, angles=(0,))
    crit = 2 * math.atan(H / 2 / RSEG)

    def bend(t):
        return solve_shape(robot, tensions={"T1": t}).lam.max()

    for d, touching in ((math.radians(0.5), True), (-math.radians(0.5), False)):
        t = brentq(lambda t: bend(t) - (crit + d), 0.1, 10.0, xtol=1e-10)
        s = solve_shape(robot, tensions={"T1": t})
        assert s.converged
        assert bool(s.self_contacts) == touching
        assert any("faces meet" in w for w in s.warnings) == touching


def test_self_contact_capsules_against_sampling():
    # a curled ring of 9 modules at 50° each (below the face angle): segments come round to
    # meet non-adjacent ones; depths against brute-force sampled axis distances
    from modten_design.statics.selfcontact import self_contacts as _self_contacts
    robot = make_robot(9)
    for per_joint in (50.0, 40.0, 25.0):
        frames, tops, lam = _pivot_chain(robot, np.radians([per_joint] * 9),
                                         np.radians(np.arange(9) * 3.0))
        found = {(c.first, c.second): c.depth for c in _self_contacts(robot, frames, tops, lam)
                 if c.kind == "capsules"}
        u = np.linspace(0, 1, 401)[:, None]
        pts = frames[:, None, :3, 3] + u[None] * (tops - frames[:, :3, 3])[:, None]
        brute = {}
        for i in range(9):
            for j in range(i + 2, 9):
                dist = np.sqrt(((pts[i][:, None] - pts[j][None]) ** 2).sum(-1)).min()
                if 2 * RSEG - dist > 1e-4:
                    brute[(i, j)] = 2 * RSEG - dist
        assert set(brute) <= set(found)
        for key, dep in found.items():
            np.testing.assert_allclose(dep, brute.get(key, 0.0), atol=1e-4)
        if per_joint == 50.0:
            assert brute                   # the case does test overlaps
        if per_joint == 25.0:
            assert not found


def test_compiled_must_be_auto_or_bool():
    with pytest.raises(ParameterError, match="compiled"):
        solve_shape(make_robot(2), tensions={"T1": 1.0}, compiled="yes")


def test_compiled_cache_folder_writable_by_others_is_refused(tmp_path):
    # a library planted in a shared folder would be loaded into the process: refuse it
    import os
    from modten_design.codegen import compile_library
    from modten_design.physics import build_model
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o777)
    model = build_model(make_robot(2))
    with pytest.raises(PermissionError, match="MODTEN_CODEGEN_DIR"):
        compile_library(model.forward, cache_dir=str(shared))
    assert list(shared.iterdir()) == []
