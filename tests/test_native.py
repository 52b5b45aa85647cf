"""The native Newton (modten_design.codegen.native): the whole solve in compiled C.

Checked against known solutions of small energies, against the Python Newton of
statics.newton on robots (cold and warm starts), and through solve_shape / solve_shapes:
the same equilibria as casadi's virtual machine, every failure handed back (never a false
convergence)."""
import math
import os
import shutil

import casadi as ca
import numpy as np
import pytest

from modten_design.codegen import auto
from modten_design.codegen import native as N
from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon
from modten_design.statics import solve_shape, solve_shapes

pytestmark = pytest.mark.skipif(shutil.which(os.environ.get("CC") or "gcc") is None,
                                reason="no C compiler")


@pytest.fixture(scope="module")
def cache():
    """The user's library cache (a second run of the suite finds the libraries built: the
    compiler is tested where a fresh folder matters, test_autocompile); the auto records
    forgotten before and after."""
    from modten_design.codegen import default_codegen_dir
    folder = default_codegen_dir()
    os.makedirs(folder, mode=0o700, exist_ok=True)
    prev = auto.configure(reset=True, cache_dir=str(folder))
    yield str(folder)
    auto.configure(reset=True, **prev)


def system_of(energy, n, m):
    """(z, p) -> (F, C, J, JC) of an energy (the solver's KKT layout, no constraints)."""
    z, p = ca.SX.sym("z", n), ca.SX.sym("p", m)
    E = energy(z, p)
    F = ca.gradient(E, z)
    return ca.Function("KKT", [z, p], [F, ca.SX.zeros(0), ca.jacobian(F, z),
                                       ca.SX.zeros(0, n)], {"cse": True})


def make_robot(n=6, k=0.3, gravity=(0.0, 2.0, 9.81)):
    m = Module(JointSpec(0.024, stiffness=k), SegmentSpec(0.035, 0.03, 0.016))
    tendons = tuple(Tendon(f"T{j + 1}", 0.011, math.radians(a), n - 1)
                    for j, a in enumerate((0, 90, 180, 270)))
    return Robot("native", (m,) * n, tendons, gravity=gravity)


def test_quadratic_energy_is_solved_exactly_in_one_step(cache, rng):
    n = 7
    M = rng.normal(size=(n, n))
    A = M @ M.T + n * np.eye(n)
    fn = system_of(lambda z, p: 0.5 * ca.mtimes([z.T, ca.DM(A), z]) - ca.dot(p, z), n, n)
    nn = N.NativeNewton(fn, cache_dir=cache)
    b = rng.normal(size=n)
    status, its, res, z = nn.solve(np.zeros(n), b, 1e-12, 20, 1e3)
    assert status == N.CONVERGED and its == 1 and res <= 1e-12
    np.testing.assert_allclose(z, np.linalg.solve(A, b), rtol=1e-12, atol=1e-14)


def test_nonlinear_energy_matches_its_analytic_minimum(cache):
    # E = Σ cosh(z_i) − p_i z_i: the minimum is z_i = asinh(p_i); far starts need the
    # bounded steps and the line search
    n = 5
    fn = system_of(lambda z, p: ca.sum1(ca.cosh(z)) - ca.dot(p, z), n, n)
    nn = N.NativeNewton(fn, cache_dir=cache)
    p = np.array([0.1, -2.0, 5.0, 30.0, -100.0])
    status, its, res, z = nn.solve(np.zeros(n), p, 1e-12, 100, 0.5)
    assert status == N.CONVERGED and res <= 1e-12
    np.testing.assert_allclose(z, np.arcsinh(p), rtol=1e-12)


@pytest.mark.parametrize("threads", [1, 2])
def test_both_batch_drivers_reach_the_analytic_minima(cache, rng, threads):
    """The plain batch (a fresh factor per case) and the warm batch (each thread carrying its
    factor from case to case, along a path of alike cases) on E = Σ cosh(z_i) − p_i z_i,
    whose minimum is z_i = asinh(p_i): same answers, and the warm one factorises less."""
    n, B = 4, 64
    fn = system_of(lambda z, p: ca.sum1(ca.cosh(z)) - ca.dot(p, z), n, n)
    nn = N.NativeNewton(fn, cache_dir=cache)
    P = np.cumsum(rng.uniform(0.0, 0.05, size=(B, n)), axis=0) + np.linspace(-1, 1, n)
    Z0 = np.zeros((B, n))
    st1, _, res1, z1 = nn.solve_batch(Z0, P, 1e-12, 100, 0.5, threads=threads)
    full_plain = nn.last_evaluations[:, 0].sum()
    st2, _, res2, z2 = nn.solve_warm_batch(np.arcsinh(P[:1]).repeat(B, 0), P, 1e-12, 100, 0.5,
                                           threads=threads)
    full_warm = nn.last_evaluations[:, 0].sum()
    assert (st1 == N.CONVERGED).all() and (st2 == N.CONVERGED).all()
    assert res1.max() <= 1e-12 and res2.max() <= 1e-12
    np.testing.assert_allclose(z1, np.arcsinh(P), rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(z2, np.arcsinh(P), rtol=1e-11, atol=1e-12)
    assert full_warm < full_plain
    with pytest.raises(ValueError, match="solve_warm_batch needs Z"):
        nn.solve_warm_batch(Z0[:, :2], P, 1e-12, 100, 0.5)


def test_failures_are_reported_not_converged(cache):
    n = 2
    # double well E = z⁴/4 − z²/2 − p z: at z = 0 the Hessian is −1 (not positive definite)
    well = N.NativeNewton(system_of(lambda z, p: ca.sum1(z ** 4 / 4 - z ** 2 / 2) -
                                    ca.dot(p, z), n, n), cache_dir=cache)
    status, its, res, z = well.solve(np.zeros(n), np.array([0.1, 0.2]), 1e-12, 50, 0.5)
    assert status == N.NOT_DEFINITE and res > 1e-12
    # the iteration limit
    cosh = N.NativeNewton(system_of(lambda z, p: ca.sum1(ca.cosh(z)) - ca.dot(p, z), n, n),
                          cache_dir=cache)
    status, its, res, _ = cosh.solve(np.zeros(n), np.array([50.0, 50.0]), 1e-12, 2, 0.5)
    assert status == N.ITERATION_LIMIT and its == 2 and res > 1e-12
    # a residual that is not finite at the start
    status, _, res, _ = cosh.solve(np.full(n, np.nan), np.ones(n), 1e-12, 20, 0.5)
    assert status in (N.NOT_FINITE, N.NOT_DEFINITE) and not res <= 1e-12
    # a start that is already a solution: no iteration
    status, its, res, z = cosh.solve(np.arcsinh([1.0, 2.0]), np.array([1.0, 2.0]), 1e-12, 20,
                                     0.5)
    assert status == N.CONVERGED and its == 0


def test_only_symmetric_sx_systems_of_bounded_size_apply():
    z, p = ca.SX.sym("z", 3), ca.SX.sym("p", 1)
    ok = ca.Function("KKT", [z, p], [z * p, ca.SX.zeros(0), ca.SX.eye(3) * p,
                                     ca.SX.zeros(0, 3)])
    assert N.native_applies(ok)
    rect = ca.Function("KKT", [z, p], [z * p, ca.SX.zeros(0), ca.SX.zeros(3, 4),
                                       ca.SX.zeros(0, 3)])
    assert not N.native_applies(rect)
    zb = ca.SX.sym("z", N.MAX_UNKNOWNS + 1)
    big = ca.Function("KKT", [zb, p], [zb, ca.SX.zeros(0), ca.SX.eye(zb.numel()),
                                       ca.SX.zeros(0, zb.numel())])
    assert not N.native_applies(big)
    zm, pm = ca.MX.sym("z", 3), ca.MX.sym("p", 1)
    mx = ca.Function("KKT", [zm, pm], [zm * pm, ca.MX(0, 1), ca.MX.eye(3) * pm, ca.MX(0, 3)])
    assert not N.native_applies(mx)


@pytest.mark.parametrize("twist", [False, True])
def test_native_newton_agrees_with_the_python_newton_on_a_robot(cache, twist):
    from modten_design.physics import build_model
    from modten_design.statics.newton import DenseSystem, newton
    from modten_design.codegen import CompiledFunction
    robot = make_robot(4)
    model = build_model(robot, twist=twist)
    kkt = model.system((False,) * 4, False)["KKT"]
    nn = N.NativeNewton(kkt, cache_dir=cache)
    py = DenseSystem(CompiledFunction(kkt, cache_dir=cache), model.q_size, model.q_size,
                     np.zeros(0))
    L = model.layout["tension"]
    prev = np.zeros(model.q_size)
    for k, T in enumerate(([2.0, 0.5, 0, 0], [2.1, 0.6, 0, 0], [0, 1.5, 3.0, 0.2])):
        p = model.params(robot, gravity=robot.gravity)
        p[L] = T
        for z0 in (np.zeros(model.q_size), prev):
            status, its, res, z = nn.solve(z0, p, 1e-10, 60, 0.5)
            zp, itp, resp, okp, _ = newton(py, z0.copy(), p, np.zeros(0, bool), 1e-14, 60, 0.5)
            assert status == N.CONVERGED and res <= 1e-10 and okp
            # the driver stops a thousand times below tol: the same point to rounding
            assert np.abs(z - zp).max() < 1e-12
        prev = z


def test_solve_shape_uses_the_native_newton_once_compiled(cache):
    robot = make_robot(3)
    loads = [{"T1": 1.0 + 0.3 * i, "T2": 0.2 * i} for i in range(6)]
    # both solved well below the default tolerance: two Newton variants agree to rounding
    vm = [solve_shape(robot, tensions=t, compiled=False, tol=1e-13) for t in loads]
    prev = None
    for t, ref in zip(loads, vm):
        s = solve_shape(robot, tensions=t, compiled=True, q0=prev, tol=1e-13)
        assert s.converged and s.residual <= 1e-13
        np.testing.assert_allclose(s.tip, ref.tip, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.lam, ref.lam, rtol=0, atol=1e-12)
        prev = s
    prob = prev._problem
    sys_call = prob.evaluators(True)[0]
    assert prob.native_ok and prob.native(sys_call) is not None
    assert prev.stable          # the stability test still sees the Hessian


def test_an_unstable_start_falls_back_to_the_python_newton(cache):
    # upright, soft and heavy: straight is not a minimum (the Hessian is indefinite there),
    # so the native driver hands the solve back; the shape is the VM's
    m = Module(JointSpec(0.024, stiffness=0.02), SegmentSpec(0.035, 0.3, 0.016))
    robot = Robot("upright", (m,) * 3, (Tendon("T1", 0.011, 0.0, 2),),
                  gravity=(0.0, 0.0, -9.81))
    from modten_design.physics import build_model
    model = build_model(robot)
    kkt = model.system((False,), False)["KKT"]
    p = model.params(robot, gravity=robot.gravity, tensions={"T1": 0.05})
    status, *_ = N.NativeNewton(kkt, cache_dir=cache).solve(np.zeros(model.q_size), p, 1e-10,
                                                           60, 0.5)
    assert status == N.NOT_DEFINITE
    kw = dict(tensions={"T1": 0.05}, planar=False)
    try:
        ref = solve_shape(robot, compiled=False, **kw)
    except Exception as exc:              # noqa: BLE001  the same outcome either way
        with pytest.raises(type(exc)):
            solve_shape(robot, compiled=True, **kw)
        return
    s = solve_shape(robot, compiled=True, **kw)
    np.testing.assert_allclose(s.tip, ref.tip, rtol=0, atol=1e-10)
    assert s.stable == ref.stable


def test_batch_native_agrees_with_single_solves_and_threads_change_nothing(cache, rng):
    robot = make_robot(4)
    T = np.column_stack([rng.uniform(0, 3, 300), rng.uniform(0, 3, 300), np.zeros(300),
                         np.zeros(300)])
    one = solve_shapes(robot, T, compiled=True, threads=1)
    two = solve_shapes(robot, T, compiled=True, threads=2)
    assert one.success and two.success
    np.testing.assert_array_equal(one.state, two.state)     # the same arithmetic per case
    np.testing.assert_array_equal(one.nit, two.nit)
    for k in range(0, 300, 37):
        s = solve_shape(robot, tensions=dict(zip(robot.tendon_names, T[k])), compiled=False,
                        tol=1e-13)
        assert np.abs(s.tip - one.tip[k]).max() < 1e-10


def test_batch_reports_failures_from_the_native_path(cache):
    # tensions far beyond what the joints hold: no physical equilibrium for those cases
    robot = make_robot(3, k=0.05)
    T = np.array([[0.5, 0, 0, 0], [400.0, 0, 0, 0], [1.0, 0.2, 0, 0]])
    b = solve_shapes(robot, T, compiled=True, fallback=False)
    assert b.converged[0] and b.converged[2] and not b.converged[1]
    assert np.isnan(b.tip[1]).all()


def test_threads_argument_is_checked():
    from modten_design.errors import ParameterError
    robot = make_robot(3)
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(ParameterError, match="threads"):
            solve_shapes(robot, [{"T1": 1.0}], threads=bad, compiled=False)


def test_native_code_is_cached_per_cpu():
    from modten_design.codegen.compiler import cpu_tag
    assert cpu_tag(("-O1",)) == ""
    tag = cpu_tag(("-O3", "-march=native"))
    assert tag.startswith("cpu ") and len(tag) > 10


def test_parts_stop_after_an_error_in_one_of_them():
    # run_parts: a failing piece stops the other parts after their current piece, and the
    # error is raised only once every part has stopped
    import threading
    import time as _time

    from modten_design.codegen.parallel import run_parts
    done = []
    lock = threading.Lock()

    def work(k, a, b):
        if k == 0 and a >= 20:
            raise ValueError("piece 20 failed")
        _time.sleep(0.002)
        with lock:
            done.append((k, a))

    with pytest.raises(ValueError, match="piece 20"):
        run_parts(work, [(0, 1000), (1000, 2000)], step=10)
    # part 1 ran a few pieces while part 0 got to its third, then stopped: far from all 100
    assert 0 < len([d for d in done if d[0] == 1]) < 50
    assert [a for k, a in done if k == 0] == [0, 10]


def test_a_queue_of_unequal_items_keeps_both_workers_busy_and_stops_on_an_error():
    # run_queue: a worker takes the next item when it is free, so one long item does not
    # hold the short ones back; an error stops the other worker after its current item
    import threading
    import time as _time

    from modten_design.codegen.parallel import run_queue
    took = {0: [], 1: []}
    lock = threading.Lock()

    def work(k, item):
        _time.sleep(0.05 if item == 0 else 0.002)
        with lock:
            took[k].append(item)
    run_queue(work, range(12), 2)
    assert sorted(took[0] + took[1]) == list(range(12))
    long_one = 0 if 0 in took[0] else 1
    assert len(took[1 - long_one]) >= 8          # the other did the short ones meanwhile

    def failing(k, item):
        if item == 3:
            raise ValueError("item 3 failed")
        _time.sleep(0.01)
    with pytest.raises(ValueError, match="item 3"):
        run_queue(failing, range(200), 2)


def test_threaded_batches_work_in_a_forked_child(cache):
    # the shared thread pool is per process: a child forked after the parent used it gets
    # its own (the parent's threads do not exist there; work queued to them would hang)
    import multiprocessing as mp
    robot = make_robot(3)
    T = np.column_stack([np.linspace(0, 2, 200), np.linspace(0, 1, 200), np.zeros(200),
                         np.zeros(200)])
    parent = solve_shapes(robot, T, compiled=True, threads=2)
    ctx = mp.get_context("fork")
    with ctx.Pool(1) as pool:
        child = pool.apply_async(_batch_tips, (robot, T)).get(timeout=120)
    np.testing.assert_array_equal(child, parent.tip)


def _batch_tips(robot, T):
    return solve_shapes(robot, T, compiled=True, threads=2).tip


def test_warm_driver_keeps_its_factor_and_restores_a_failed_start(cache, rng):
    # a quadratic energy has one Jacobian: from the kept factor a new load is one exact
    # chord step, with no full evaluation; a failure leaves the start in place
    n = 6
    M = rng.normal(size=(n, n))
    A = M @ M.T + n * np.eye(n)
    fn = system_of(lambda z, p: 0.5 * ca.mtimes([z.T, ca.DM(A), z]) - ca.dot(p, z), n, n)
    warm_nn = N.NativeNewton(fn, cache_dir=cache)
    warm = warm_nn.warm(tol=1e-10, refine=1e-3)    # 1e-13: above the rounding floor
    assert len(warm.factor) == warm_nn.factor_size
    for k in range(3):
        warm.p[:] = rng.normal(size=n)
        assert warm.solve() == N.CONVERGED
        np.testing.assert_allclose(warm.z, np.linalg.solve(A, warm.p), rtol=1e-11,
                                   atol=1e-13)
        full, res = warm.info[2], warm.info[3]
        assert (full, res) == ((1, 1) if k == 0 else (0, 2)), warm.info
        assert warm.info[4] == pytest.approx((warm.z ** 2).max(), rel=1e-12)   # block 1
    start = warm.z.copy()
    warm.opt[1] = 0                      # no iteration allowed: the iteration limit
    warm.p[:] += 1.0
    assert warm.solve() == N.ITERATION_LIMIT
    np.testing.assert_array_equal(warm.z, start)
    warm.opt[1] = 60
    warm.forget()
    assert warm.solve() == N.CONVERGED and warm.info[2] == 1
