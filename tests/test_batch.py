"""solve_shapes: many load cases in lockstep agree with one solve_shape each."""
import math

import numpy as np
import pytest

from modten_design.errors import ConvergenceError, ParameterError
from modten_design.robot import JointSpec, Module, Plane, Robot, SegmentSpec, Tendon
from modten_design.statics import Loads, ShapeBatch, SolverOptions, solve_shape, solve_shapes

H, L, RSEG, RT = 0.024, 0.035, 0.016, 0.011
TOL = 1e-12          # both solvers converge far below the agreement checked (1e-10)


def make_robot(n=4, k=0.3, gravity=(0.0, 1.5, -9.81), obstacles=(), stiffness=None):
    ks = np.broadcast_to(k if stiffness is None else stiffness, (n,))
    mods = tuple(Module(JointSpec(H, stiffness=float(ks[i])), SegmentSpec(L, 0.03, RSEG))
                 for i in range(n))
    tendons = tuple(Tendon(f"T{j + 1}", RT, math.radians(a), n - 1)
                    for j, a in enumerate((0, 90, 180, 270)))
    return Robot("batch", mods, tendons, gravity=gravity, obstacles=obstacles)


def assert_agree(batch, shapes, index=None, atol=1e-10):
    for k, s in zip(range(len(shapes)) if index is None else index, shapes):
        assert batch.converged[k] and batch.status[k] == 0
        np.testing.assert_allclose(batch.tip[k], s.tip, rtol=0, atol=atol)
        np.testing.assert_allclose(batch.pivots[k], s.pivots, rtol=0, atol=atol)
        np.testing.assert_allclose(batch.tops[k], s.tops, rtol=0, atol=atol)
        np.testing.assert_allclose(batch.frames[k], s.frames, rtol=0, atol=atol)
        np.testing.assert_allclose(batch.lam[k], s.lam, rtol=0, atol=atol)
        bent = s.lam > 1e-6              # the azimuth of a straight joint is arbitrary
        np.testing.assert_allclose(batch.theta[k][bent], s.theta[bent], rtol=0, atol=1e-8)
        np.testing.assert_allclose(batch.tensions[k], [s.tensions[n] for n in
                                                       batch.tendon_names], atol=atol)
        assert batch.residual[k] <= TOL


@pytest.mark.parametrize("warm", [True, False])
def test_batch_agrees_with_single_solves_3d(warm):
    robot = make_robot(4, stiffness=[0.4, 0.3, 0.25, 0.2])
    rng = np.random.default_rng(3)
    cases = [{"T1": float(a), "T2": float(b), "T4": float(c)}
             for a, b, c in rng.uniform(0, 3, (60, 3)) * (rng.random((60, 3)) > 0.2)]
    batch = solve_shapes(robot, cases, tol=TOL, compiled=False, warm=warm)
    assert isinstance(batch, ShapeBatch) and batch.success and not batch.planar
    shapes = [solve_shape(robot, tensions=c, tol=TOL, compiled=False) for c in cases]
    assert_agree(batch, shapes)
    assert batch.nit.min() >= 0 and len(batch) == 60


def test_batch_compiled_agrees_with_the_vm(tmp_path):
    from modten_design.codegen import auto
    prev = auto.configure(cache_dir=str(tmp_path))
    try:
        robot = make_robot(2)
        cases = np.array([[t, 0.5 * t, 0.0, 0.2] for t in np.linspace(0, 3, 70)])
        # solved well below the default tolerance: the compiled path (Newton in C) and the
        # VM's lockstep Newton stop at different points within it, not at the same iterate
        vm = solve_shapes(robot, cases, tol=1e-13, compiled=False)
        cc = solve_shapes(robot, cases, tol=1e-13, compiled=True)
    finally:
        auto.configure(**prev)
    assert cc.compiled and not vm.compiled
    np.testing.assert_allclose(cc.tip, vm.tip, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cc.lam, vm.lam, rtol=0, atol=1e-12)


def test_antagonists_in_one_plane_are_solved_planar_and_mirror():
    # T1 and T3 alone bend the robot in the x–z plane, opposite ways: mirror images
    robot = make_robot(5, gravity=(0.0, 0.0, 0.0))
    ts = np.linspace(0.0, 4.0, 21)
    cases = [{"T1": float(t)} for t in ts] + [{"T3": float(t)} for t in ts]
    batch = solve_shapes(robot, cases, tol=TOL, compiled=False)
    assert batch.planar and batch.success
    a, b = batch.tip[:21], batch.tip[21:]
    np.testing.assert_allclose(a[:, 0], -b[:, 0], atol=1e-12)
    np.testing.assert_allclose(a[:, 2], b[:, 2], atol=1e-12)
    np.testing.assert_allclose(batch.tip[:, 1], 0.0, atol=1e-14)
    assert (np.diff(a[:, 0]) > 0).all()          # T1 (at +x) bends more toward +x
    shapes = [solve_shape(robot, tensions=c, tol=TOL, compiled=False) for c in cases[::5]]
    assert_agree(batch, shapes, index=range(0, len(cases), 5))


def test_pulls_find_tensions_and_slack_like_single_solves():
    # displacement control: the pulled tendon's tension is found; a tip force bending the
    # robot toward the tendon leaves it slack (exactly 0 N) under a short pull
    robot = make_robot(3, gravity=(0.0, 0.0, -9.81))
    pulls = [0.0, 0.5e-3, 1e-3, 2e-3, 3e-3, 5e-3]
    cases = [{"tensions": {"T2": 0.3}, "pulls": {"T1": p}} for p in pulls]
    kw = dict(tip_force=(0.1, 0.0, 0.0), tol=TOL, compiled=False)
    batch = solve_shapes(robot, cases, **kw)
    shapes = [solve_shape(robot, tensions={"T2": 0.3}, pulls={"T1": p}, **kw) for p in pulls]
    assert_agree(batch, shapes)
    t1 = batch.tension("T1")
    assert (t1[:3] == 0.0).all() and (t1[3:] > 0.1).all()       # slack, then taut
    assert (np.diff(t1) >= 0).all()


def test_moments_and_contact_take_the_general_path():
    robot = make_robot(3, obstacles=(Plane((0.025, 0.0, 0.0), (-1.0, 0.0, 0.0)),))
    cases = [{"T1": float(t), "T2": 0.3} for t in (0.5, 2.0, 4.0, 6.0)]
    kw = dict(moments=[(1, (0.0, 0.0, 0.004))], tol=TOL, compiled=False)
    batch = solve_shapes(robot, cases, **kw)
    shapes = [solve_shape(robot, tensions=c, **kw) for c in cases]
    assert_agree(batch, shapes)
    assert any(s.contacts for s in shapes)       # the case does test contact


def test_loads_objects_and_their_shared_loads():
    robot = make_robot(3)
    cases = [Loads(tensions={"T1": t}, gravity=(0.0, 0.0, -9.81), tip_force=(0.0, 0.1, 0.0))
             for t in (0.5, 1.0, 2.0)]
    batch = solve_shapes(robot, cases, tol=TOL, compiled=False)
    shapes = [solve_shape(robot, tensions={"T1": t}, gravity=(0.0, 0.0, -9.81),
                          tip_force=(0.0, 0.1, 0.0), tol=TOL, compiled=False)
              for t in (0.5, 1.0, 2.0)]
    assert_agree(batch, shapes)
    with pytest.raises(ParameterError, match=r"loads_batch\[1\] differs"):
        solve_shapes(robot, [cases[0], cases[1].replace(gravity=False)])


def test_unconverged_cases_are_reported_never_converged():
    # 300 N folds the 2-module robot past what the pivot model can hold: solve_shape fails
    robot = make_robot(2, k=0.05)
    big = {"T1": 300.0}
    with pytest.raises(ConvergenceError):
        solve_shape(robot, tensions=big, compiled=False)
    cases = [{"T1": 0.5}, big, {"T1": 1.0}]
    batch = solve_shapes(robot, cases, compiled=False)
    assert list(batch.converged) == [True, False, True]
    assert batch.status[1] != 0 and batch.message(1) != "converged"
    assert np.isnan(batch.tip[1]).all() and np.isfinite(batch.tip[[0, 2]]).all()
    assert "1 NOT converged" in repr(batch) and not batch.success


def test_few_iterations_without_fallback_never_claim_convergence():
    from modten_design.physics import build_model
    robot = make_robot(4)
    rng = np.random.default_rng(5)
    T = np.column_stack([rng.uniform(0, 4, 40), rng.uniform(0, 4, 40), np.zeros(40),
                         np.zeros(40)])
    batch = solve_shapes(robot, T, max_iter=1, fallback=False, warm=False, compiled=False)
    assert 0 < batch.converged.sum() < 40 or not batch.converged.any()
    model = build_model(robot)
    sysd = model.system((False,) * 4, False)
    for k in range(40):           # the residual at the returned state, evaluated anew
        p = model.params(robot, tensions=dict(zip(batch.tendon_names, T[k])))
        F = np.asarray(sysd["KKT"](batch.state[k], p)[0]).ravel()
        assert (np.abs(F).max() <= 1e-10) == bool(batch.converged[k])


def test_bad_input_names_the_case():
    robot = make_robot(2)
    with pytest.raises(ParameterError, match=r"unknown tendon|T9"):
        solve_shapes(robot, [{"T9": 1.0}])
    with pytest.raises(ParameterError, match=r"loads_batch\[1\] tensions\['T1'\]"):
        solve_shapes(robot, [{"T1": 1.0}, {"T1": -1.0}])
    with pytest.raises(ParameterError, match="empty"):
        solve_shapes(robot, [])
    with pytest.raises(ParameterError, match="array"):
        solve_shapes(robot, np.ones((3, 2)))
    with pytest.raises(ParameterError, match="same tendons"):
        solve_shapes(robot, [{"pulls": {"T1": 1e-3}}, {"T1": 1.0}])
    batch = solve_shapes(robot, [{"T1": 1.0}], compiled=False)
    with pytest.raises(ParameterError, match="module"):
        batch.points(module=3)
    np.testing.assert_allclose(batch.points(2), batch.tip)
    np.testing.assert_allclose(batch.points(1), batch.tops[:, 0])


def test_solver_options_object():
    robot = make_robot(3)
    cases = [{"T1": 1.0}, {"T2": 2.0}]
    opts = SolverOptions(twist=True, tol=TOL, compiled=False)
    batch = solve_shapes(robot, cases, options=opts)
    shapes = [solve_shape(robot, tensions=c, twist=True, tol=TOL, compiled=False)
              for c in cases]
    assert_agree(batch, shapes)
    with pytest.raises(ParameterError, match="twist"):
        solve_shapes(robot, cases, options=opts, twist=True)


@pytest.mark.parametrize("d", [1, 2, 3])
def test_affine_starts_are_exact_on_an_affine_field_or_the_nearest_case(d):
    # the predictor through d + 1 solved neighbours reproduces an affine z(x) exactly where
    # it applies (neighbours spanning the space, no far extrapolation), else takes the
    # nearest converged neighbour; a neighbour that did not converge is never used
    from modten_design.statics.lockstep import affine_starts, seed_waves
    rng = np.random.default_rng(d)
    X = rng.uniform(0, 1, (600, d))
    Z = X @ rng.normal(size=(d, 7)) + rng.normal(size=7)
    ok = rng.random(600) > 0.1
    exact_share = []
    for idx, nb in seed_waves(X, neighbours=d + 1)[1:]:
        assert nb.shape == (len(idx), d + 1)
        start = affine_starts(X, Z, ok, idx, nb)
        exact = np.abs(start - Z[idx]).max(axis=1) < 1e-9
        okn = ok[nb]
        first = nb[np.arange(len(idx)), np.argmax(okn, axis=1)]
        nearest = np.abs(start - Z[first]).max(axis=1) == 0
        none = ~okn.any(axis=1)
        assert (exact | nearest | (none & (start == 0).all(axis=1))).all()
        assert not (exact & ~okn.all(axis=1) & ~nearest).any()
        exact_share.append(exact.mean())
    assert min(exact_share) > 0.3          # most cases: 10 % of the neighbours failed here
