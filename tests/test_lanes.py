"""SIMD lanes (modten_design.codegen.lanes, lanes_driver): an SX Function evaluated on four
cases at once gives each lane what casadi gives for that case (bit for bit where the same
IEEE operations run; sine and cosine within a few ulp where glibc's vector maths is used),
and the lanes' Newton along chains finds the equilibria of the scalar driver and of casadi's
virtual machine, handing a case it cannot finish to the scalar Newton."""
import ctypes
import math
import os
import shutil

import casadi as ca
import numpy as np
import pytest

from modten_design.codegen import auto
from modten_design.codegen import lanes as L
from modten_design.codegen import native as N
from modten_design.codegen.compiler import compile_library
from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon
from modten_design.statics import solve_shape, solve_shapes
from modten_design.statics.pathorder import hilbert_order

pytestmark = pytest.mark.skipif(shutil.which(os.environ.get("CC") or "gcc") is None,
                                reason="no C compiler")
W = L.WIDTH


@pytest.fixture(scope="module")
def cache():
    from modten_design.codegen import default_codegen_dir
    folder = default_codegen_dir()
    os.makedirs(folder, mode=0o700, exist_ok=True)
    prev = auto.configure(reset=True, cache_dir=str(folder))
    yield str(folder)
    auto.configure(reset=True, **prev)


def every_operation():
    """A Function using every operation the lanes know, guarded where its domain ends."""
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 2)
    a, b, c = x[0], x[1], x[2]
    pos = a * a + 1.5
    out = [a + b, a - b, a * b, a / (pos + b * b), -a, a ** 2, 2 * b, 1 / pos, ca.sqrt(pos),
           ca.sin(a), ca.cos(b), ca.tan(0.3 * c), ca.exp(0.1 * a), ca.log(pos), ca.fabs(b),
           ca.asin(0.5 * ca.tanh(a)), ca.acos(0.5 * ca.tanh(b)), ca.atan(c), ca.floor(a),
           ca.ceil(b), ca.sign(c), ca.atan2(a, b), pos ** p[0], ca.fmin(a, b), ca.fmax(a, c),
           ca.copysign(a, b), a < b, a <= b, a == b, a != c, ca.logic_not(a < b),
           ca.logic_and(a < b, b < c), ca.logic_or(a < b, b < c),
           ca.if_else(a < p[1], b, 0), ca.if_else(b < p[1], c * c, a),
           ca.if_else(a < b, np.inf, -np.inf) * 0 + 1e300]
    f = ca.Function("every", [x, p], [ca.vertcat(*out)])
    return f, len(out)


def lane_library(fn, cache):
    """ctypes call of the lanes form of ``fn`` (one input list, one output)."""
    src = (L.PRELUDE % {"w": W} + L.lane_source(fn, "lanes_every") +
           "CASADI_SYMBOL_EXPORT void every_lanes(const double* const* a, double* const* r)"
           " { lanes_every(a, r); }\n")
    lib = ctypes.CDLL(compile_library(fn, flags=("-O3", "-march=native", "-ffp-contract=off",
                                                 "-fno-math-errno"),
                                      cache_dir=cache, extra=src))
    call = lib.every_lanes
    call.restype, call.argtypes = None, [ctypes.c_void_p, ctypes.c_void_p]
    return call


def test_every_operation_gives_each_lane_what_casadi_gives(cache, rng):
    fn, n_out = every_operation()
    assert L.lanes_apply(fn)
    call = lane_library(fn, cache)
    X = rng.normal(size=(W, 3)) * 2
    X[1, 1] = X[1, 0]                              # equality in one lane
    Pm = np.column_stack([rng.uniform(0.5, 2, W), rng.normal(size=W)])
    xi = np.ascontiguousarray(X.T.ravel())         # lane-interleaved: entry j of lane l
    pi = np.ascontiguousarray(Pm.T.ravel())        # at j * W + l
    out = np.zeros(n_out * W)
    args = (ctypes.c_void_p * 2)(xi.ctypes.data, pi.ctypes.data)
    res = (ctypes.c_void_p * 1)(out.ctypes.data)
    call(args, res)
    got = out.reshape(n_out, W).T
    want = np.array([np.asarray(fn(X[l], Pm[l])).ravel() for l in range(W)])
    trig = [9, 10]                                 # sin, cos: the vector maths library
    exact = [i for i in range(n_out) if i not in trig]
    np.testing.assert_array_equal(got[:, exact], want[:, exact])
    # libmvec: within 4 ulp of the correctly rounded value (casadi: within 1)
    np.testing.assert_allclose(got[:, trig], want[:, trig], rtol=5 * 2.0 ** -52, atol=0)


def test_an_operation_without_a_lane_form_is_refused():
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [ca.erf(x)])
    assert not L.lanes_apply(f)
    with pytest.raises(ValueError, match="no lane form"):
        L.lane_source(f, "f_lanes")


def make_robot(n, k=0.3):
    m = Module(JointSpec(0.024, stiffness=k), SegmentSpec(0.035, 0.03, 0.016))
    tendons = tuple(Tendon(f"T{j + 1}", 0.011, math.radians(a), n - 1)
                    for j, a in enumerate((0, 90, 180, 270)))
    return Robot("lanes", (m,) * n, tendons, gravity=(0.0, 2.0, 9.81))


@pytest.fixture(scope="module")
def chain_case(cache):
    """A 5-module robot's native Newton with lanes, 300 cases along their Hilbert path."""
    from modten_design.physics import build_model
    robot = make_robot(5)
    model = build_model(robot)
    kkt = model.system((False,) * 4, False)["KKT"]
    nn = N.NativeNewton(kkt, flags=auto.NATIVE_FLAGS, cache_dir=cache, forward=model.forward)
    rng = np.random.default_rng(5)
    T = np.column_stack([rng.uniform(0, 3, 300), rng.uniform(0, 3, 300), np.zeros(300),
                         rng.uniform(0, 0.5, 300)])
    T = T[hilbert_order(T)]
    P = np.repeat(model.params(robot, gravity=robot.gravity)[None], len(T), 0)
    P[:, model.layout["tension"]] = T
    return robot, model, nn, T, P


def test_lane_chains_find_the_scalar_chains_equilibria(chain_case):
    robot, model, nn, T, P = chain_case
    fo = model.forward
    assert nn.lanes and nn.lanes_forward_nnz == tuple(fo.nnz_out(i) for i in range(fo.n_out()))
    assert nn.lanes_forward_size == sum(nn.lanes_forward_nnz)
    Z0 = np.zeros((len(T), nn.nz))
    out = {}
    for lanes in (True, False):
        nn.lanes = lanes
        try:
            st, its, res, Z = nn.solve_chain_batch(Z0, P, 1e-10, 25, 0.5, threads=1)
        finally:
            nn.lanes = True
        assert (st == N.CONVERGED).all() and (res <= 1e-10).all()
        out[lanes] = Z, nn.last_evaluations
    np.testing.assert_allclose(out[True][0], out[False][0], rtol=0, atol=1e-11)
    # a case costs one factorisation and a few residuals, in lanes as in the scalar chain
    full, resid = out[True][1].mean(axis=0)
    assert full == 1 and resid < 3
    # and the lanes' forward map is casadi's
    flat = nn.forward_batch(out[True][0], P)
    for k in (0, 77, 299):
        fo = model.forward(out[True][0][k], P[k])
        want = np.concatenate([np.array(fo[i].nonzeros()) for i in range(len(fo))])
        np.testing.assert_allclose(flat[k], want, rtol=1e-14, atol=1e-15)
    # made at the end of each solve, in the chain: the same numbers
    fused = np.full_like(flat, np.nan)
    nn.solve_chain_batch(Z0, P, 1e-10, 25, 0.5, forward=fused)
    np.testing.assert_array_equal(fused, flat)
    # some outputs only, some rows only: those rows get those outputs' nonzeros
    pick = [i % 3 == 0 for i in range(len(nn.lanes_forward_nnz))]
    rows = np.array([5, 2, 299, 17, 100])
    part = np.full((len(T), sum(n for n, f in zip(nn.lanes_forward_nnz, pick) if f)), -1.0)
    nn.forward_batch(out[True][0], P, out=part, rows=rows, want=pick)
    cols = np.concatenate([np.arange(o, o + n) for o, n, f in zip(
        np.cumsum((0,) + nn.lanes_forward_nnz[:-1]), nn.lanes_forward_nnz, pick) if f])
    np.testing.assert_array_equal(part[rows], flat[rows][:, cols])
    assert (np.delete(part, rows, axis=0) == -1).all()


def test_thread_counts_change_nothing_and_tips_are_the_single_solves(chain_case):
    robot, model, nn, T, P = chain_case
    rng = np.random.default_rng(8)
    n = 2 * N.CHAIN + 77
    T = np.column_stack([rng.uniform(0, 3, n), rng.uniform(0, 3, n), np.zeros(n), np.zeros(n)])
    one = solve_shapes(robot, T, compiled=True, threads=1)          # three chains
    two = solve_shapes(robot, T, compiled=True, threads=2)
    three = solve_shapes(robot, T, compiled=True, threads=3)
    assert one.success and two.success and three.success
    for other in (two, three):
        np.testing.assert_array_equal(one.state, other.state)
        np.testing.assert_array_equal(one.tip, other.tip)
    for k in range(0, len(T), 97):
        s = solve_shape(robot, tensions=dict(zip(robot.tendon_names, T[k])), compiled=False,
                        tol=1e-13)
        assert np.abs(s.tip - one.tip[k]).max() < 1e-10
        np.testing.assert_allclose(one.frames[k], s.frames, rtol=0, atol=1e-9)
        np.testing.assert_allclose(one.lam[k], s.lam, rtol=0, atol=1e-9)


def test_a_case_the_lanes_cannot_finish_goes_to_the_scalar_newton(chain_case):
    # one case far beyond what the joints hold, in the middle of a lane's stretch: it
    # fails alone (the scalar Newton tried it), its neighbours converge as before
    robot, model, nn, T, P = chain_case
    Pb = P.copy()
    k = 40
    Pb[k, model.layout["tension"]] = [400.0, 0, 0, 0]
    Pb[k + 100, model.layout["tension"]] *= 1.5      # a long step: still converges
    st, its, res, Z = nn.solve_chain_batch(np.zeros((len(T), nn.nz)), Pb, 1e-10, 25, 0.5)
    assert st[k] != N.CONVERGED
    assert (np.delete(st, k) == N.CONVERGED).all()
    ev = nn.last_evaluations
    assert ev[k, 0] > 1                               # the scalar Newton's own evaluations
    ref = solve_shapes(robot, T[k + 1:k + 2], compiled=False)
    np.testing.assert_allclose(Z[k + 1, :model.q_size], ref.state[0, :model.q_size],
                               rtol=0, atol=1e-9)


def test_an_unphysical_equilibrium_is_reported_as_such_among_good_cases():
    # a very soft joint under a large tension folds past where the tendon's holes cross:
    # the lanes may converge to that equilibrium, the batch must not call it converged
    robot = make_robot(1, k=0.01)
    T = np.column_stack([np.linspace(0.05, 0.6, 12), np.full(12, 0.02), np.zeros(12),
                         np.zeros(12)])
    T[7, 0] = 5.0
    lanes = solve_shapes(robot, T, compiled=True)
    vm = solve_shapes(robot, T, compiled=False)
    assert not lanes.planar
    np.testing.assert_array_equal(lanes.status, vm.status)
    assert lanes.status[7] == 2 and "unphysical" in lanes.message(7)
    assert np.isnan(lanes.tip[7]).all() and not lanes.converged[7]
    assert lanes.converged.sum() == 11
    np.testing.assert_allclose(lanes.tip[lanes.converged], vm.tip[vm.converged], atol=1e-10)


def test_bad_orders_rows_and_outputs_are_refused(chain_case):
    robot, model, nn, T, P = chain_case
    Z0 = np.zeros((len(T), nn.nz))
    for order in (np.arange(len(T) - 1), np.full(len(T), len(T)), np.full(len(T), -1),
                  np.r_[0, np.arange(len(T) - 1)]):
        with pytest.raises(ValueError, match="order of 300 row indices, each once"):
            nn.solve_chain_batch(Z0, P, 1e-10, 25, 0.5, order=order)
    with pytest.raises(ValueError, match="rows in 0...299"):
        nn.forward_batch(Z0, P, rows=[0, 300])
    with pytest.raises(ValueError, match="want must flag each"):
        nn.forward_batch(Z0, P, want=[True])


def test_cold_native_cases_from_straight_find_the_chains_equilibria(chain_case):
    # warm=False: every case from straight in the scalar native Newton, no path
    robot, model, nn, T, P = chain_case
    cold = solve_shapes(robot, T[:40], compiled=True, warm=False)
    warm = solve_shapes(robot, T[:40], compiled=True)
    assert cold.success and warm.success and cold.compiled
    np.testing.assert_allclose(cold.tip, warm.tip, rtol=0, atol=1e-10)
