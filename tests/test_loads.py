"""Loads and SolverOptions (validation, the old keywords), the Shape result (fields, repr), and
the fast paths of solve_shape (banded long chains, lazy fields, the crossed-span bound) giving
the same shapes as the dense, eager solve."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modten_design.errors import ParameterError
from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon
from modten_design.statics import Loads, Shape, SolverOptions, solve_shape

H, L, RSEG, RT = 0.024, 0.035, 0.016, 0.011


def make_robot(n=5, k=0.3, gravity=(0.0, 0.0, 0.0), angles=(0, 90, 180, 270)):
    mods = tuple(Module(JointSpec(H, stiffness=k * (1 + 0.05 * i)), SegmentSpec(L, 0.03, RSEG))
                 for i in range(n))
    tendons = tuple(Tendon(f"T{j + 1}", RT, math.radians(a), n - 1) for j, a in enumerate(angles))
    return Robot("test", mods, tendons, gravity=gravity)


def rod(n, gravity=(0.0, 2.0, 9.81), tendons=False):
    m = Module(JointSpec(0.01, stiffness=0.5), SegmentSpec(0.02, 0.01, 0.008))
    tt = (Tendon("T1", 0.006, 0.0, n - 1), Tendon("T2", 0.006, 2.0, n // 2)) if tendons else ()
    return Robot(f"rod{n}", (m,) * n, tt, gravity=gravity)


def wrenches(n):
    return dict(forces=[(n // 2 - 1, (0.2, 0.1, 0.0)), (n - 1, (0.0, 0.3, 0.1), (0.002, 0, 0.01))],
                moments=[(n // 2 - 1, (0.0, 0.02, 0.01)), (n - 1, (0.01, 0.0, 0.02))])


# ------------------------------------------------------------------ Loads
@pytest.mark.parametrize("kw, match", [
    (dict(tensions={"T1": -1.0}), r"tensions\['T1'\] must be >= 0"),
    (dict(tensions={"T1": math.nan}), r"tensions\['T1'\] must be finite"),
    (dict(tensions={"T1": "two"}), r"tensions\['T1'\] must be a number"),
    (dict(tensions={"T1": True}), r"tensions\['T1'\] must be a number"),
    (dict(tensions=[("T1", 1.0)]), r"tensions must be a dict"),
    (dict(tensions={1: 1.0}), r"tensions keys must be tendon names"),
    (dict(pulls={"T1": float("nan")}), r"pulls\['T1'\] must be finite"),
    (dict(tensions={"T1": 1.0}, pulls={"T1": 1e-3}), r"both a tension and a pull"),
    (dict(gravity=(0, 0)), r"gravity must be 3 finite numbers"),
    (dict(gravity=(0, 0, -9810.0)), r"gravity is in m/s²"),
    (dict(tip_force=(0, math.inf, 0)), r"tip_force must be 3 finite numbers"),
    (dict(forces=[(1, (1, 0, 0), (0, 0, 0), 4)]), r"forces\[0\] must be \(module, force"),
    (dict(forces=[(-1, (1, 0, 0))]), r"forces\[0\] module must be an integer >= 0"),
    (dict(forces=[(True, (1, 0, 0))]), r"forces\[0\] module"),
    (dict(forces=7), r"forces must be a sequence"),
    (dict(moments=[(0, (1, 0, 0), (0, 0, 0))]), r"moments\[0\] must be \(module, moment\)"),
    (dict(moments=[(0, (1, 0))]), r"moments\[0\] vector must be 3 finite numbers \(N·m\)"),
    (dict(friction=-0.1), r"friction must be a finite μ >= 0"),
    (dict(friction={"T1": -0.1}), r"friction\['T1'\] must be >= 0"),
    (dict(sliding="up"), r"sliding must be 'in' or 'out'"),
    (dict(contact="yes"), r"contact must be True or False"),
])
def test_loads_refuse_bad_values_naming_the_argument(kw, match):
    with pytest.raises(ParameterError, match=match):
        Loads(**kw)


def test_loads_against_a_robot_name_the_argument_and_hint_at_units():
    robot = make_robot(4)
    with pytest.raises(ParameterError, match="unknown tendon 'T9'.*T1, T2, T3, T4"):
        Loads(tensions={"T9": 1.0}).resolve(robot)
    with pytest.raises(ParameterError, match="unknown tendon 'X'"):
        Loads(pulls={"X": 1e-3}).resolve(robot)
    with pytest.raises(ParameterError, match=r"forces\[0\] module must be an integer in 0...3"):
        Loads(forces=[(4, (1, 0, 0))]).resolve(robot)
    with pytest.raises(ParameterError, match=r"moments\[1\] module"):
        Loads(moments=[(0, (0, 0, 1)), (9, (0, 0, 1))]).resolve(robot)
    # a pull given in mm: 4 "m" is longer than the 0.236 m robot
    with pytest.raises(ParameterError, match="pulls are in metres in the API "
                                             r"\(mm only in files and the CLI\)"):
        Loads(pulls={"T1": 4.0}).resolve(robot)
    with pytest.raises(ParameterError, match="points are in metres"):
        Loads(forces=[(0, (1, 0, 0), (0, 0, 35.0))]).resolve(robot)
    with pytest.raises(ParameterError, match="unknown tendon 'T7'"):
        Loads(friction={"T7": 0.1}).resolve(robot)


def test_loads_resolve_to_the_model_form():
    robot = make_robot(3, gravity=(0.0, 1.0, -9.81))
    r = Loads(tensions={"T1": 2}, forces=[(1, (1, 0, 0))], friction=0.2, sliding="out",
              gravity=True).resolve(robot)
    assert r.tensions == {"T1": 2.0} and isinstance(r.tensions["T1"], float)
    np.testing.assert_array_equal(r.gravity, robot.gravity)
    (i, f, pt), = r.forces
    assert i == 1 and list(f) == [1, 0, 0]
    assert list(pt) == [0.0, 0.0, L]                   # default: the segment's top face
    assert r.friction == {t.name: -0.2 for t in robot.tendons}   # sliding out: negative
    assert not r.contact                               # no obstacles
    assert list(Loads(gravity=False).resolve(robot).gravity) == [0, 0, 0]
    assert list(Loads(gravity=(0, 0, 1.5)).resolve(robot).gravity) == [0, 0, 1.5]


def test_loads_are_values():
    a = Loads(tensions={"T1": 2, "T2": 1.0}, moments=[(0, (0, 1, 0))])
    b = Loads(tensions={"T2": 1, "T1": 2.0}, moments=[(0, [0.0, 1.0, 0.0])])
    assert a == b and hash(a) == hash(b)
    assert a != a.replace(gravity=False)
    with pytest.raises(TypeError):
        a.tensions["T1"] = 5.0                        # read-only
    with pytest.raises(ParameterError, match="tensions"):
        a.replace(tensions={"T1": -2})                # replace validates again
    text = repr(Loads(pulls={"T1": 0.004}, gravity=False, forces=[(2, (1, 0, 0))]))
    assert "4 mm" in text and "gravity off" in text and "module(s) 3" in text


# ------------------------------------------------------------------ SolverOptions
@pytest.mark.parametrize("kw, match", [
    (dict(tol=0.0), "tol must be finite and > 0"),
    (dict(tol=math.nan), "tol must be finite and > 0"),
    (dict(max_iter=0), "max_iter must be an integer >= 1"),
    (dict(max_iter=2.5), "max_iter must be an integer"),
    (dict(max_iter=True), "max_iter must be an integer"),
    (dict(max_step=-1.0), r"max_step must be finite and > 0 \(rad\)"),
    (dict(compiled="yes"), "compiled must be 'auto', True or False"),
    (dict(planar="maybe"), "planar must be 'auto', True or False"),
    (dict(linear_solver="sparse"), "linear_solver must be 'auto', 'dense' or 'banded'"),
    (dict(torsion_stiffness=[0.1, -0.2]), "torsion_stiffness must be finite values > 0"),
    (dict(twist="no"), "twist must be True or False"),
    (dict(continuation=1), "continuation must be True or False"),
])
def test_solver_options_refuse_bad_values(kw, match):
    with pytest.raises(ParameterError, match=match):
        SolverOptions(**kw)


def test_old_keywords_and_the_grouped_objects_give_the_same_shape():
    robot = make_robot(5, gravity=(0.0, 1.0, -9.81))
    kw = dict(tensions={"T1": 2.0}, pulls={"T2": 0.002}, tip_force=(0.1, 0.0, 0.0))
    old = solve_shape(robot, **kw, twist=True, tol=1e-11)
    new = solve_shape(robot, Loads(**kw), options=SolverOptions(twist=True, tol=1e-11))
    positional = solve_shape(robot, {"T1": 2.0}, pulls={"T2": 0.002}, tip_force=(0.1, 0, 0),
                             twist=True, tol=1e-11)
    for s in (new, positional):
        np.testing.assert_array_equal(s.state, old.state)
        assert s.tensions == old.tensions


def test_an_argument_given_twice_is_named():
    robot = make_robot(3)
    with pytest.raises(ParameterError, match="tensions given both in loads and as a keyword"):
        solve_shape(robot, Loads(tensions={"T1": 1.0}), tensions={"T1": 2.0})
    with pytest.raises(ParameterError, match="tol given both in options and as a keyword"):
        solve_shape(robot, tensions={"T1": 1.0}, options=SolverOptions(), tol=1e-9)
    with pytest.raises(ParameterError, match="tensions given twice"):
        solve_shape(robot, {"T1": 1.0}, tensions={"T1": 2.0})
    with pytest.raises(ParameterError, match="loads must be a Loads"):
        solve_shape(robot, [1.0])
    with pytest.raises(ParameterError, match="options must be a SolverOptions"):
        solve_shape(robot, options={"tol": 1e-9})
    with pytest.raises(TypeError, match="unexpected keyword argument 'tension'"):
        solve_shape(robot, tension={"T1": 1.0})
    with pytest.raises(ParameterError, match="torsion_stiffness must be 3"):
        solve_shape(robot, twist=True, torsion_stiffness=[0.1, 0.2])
    with pytest.raises(ParameterError, match="linear_solver='banded' needs"):
        solve_shape(robot, pulls={"T1": 1e-3}, linear_solver="banded")


# ------------------------------------------------------------------ Shape
def test_shape_is_a_scipy_style_result_with_a_short_repr():
    robot = make_robot(6, gravity=(0.0, 0.0, -9.81))
    s = solve_shape(robot, tensions={"T1": 2.5, "T2": 0.5})
    assert s.success is True and s.converged is True
    assert s.nit == s.iterations >= 1 and isinstance(s.nit, int)
    assert s.residual <= 1e-10 and "converged" in s.message
    assert isinstance(s.stable, bool) and s.stability_note
    text = repr(s)
    lines = text.splitlines()
    assert 3 <= len(lines) <= 6 + len(s.warnings)
    k = int(np.argmax(s.lam))
    assert f"at joint {k + 1}" in text                       # 1-based
    assert f"{np.degrees(s.lam[k]):.1f}°" in text
    assert ", ".join(f"{x * 1e3:.1f}" for x in s.tip) + ") mm" in text
    assert "T1 2.5" in text and "T2 0.5" in text and "(N)" in text
    assert "array(" not in text
    with pytest.raises(AttributeError, match="read-only"):
        s.tip = np.zeros(3)


def test_lazy_fields_equal_the_model_evaluated_directly():
    from modten_design.physics import build_model
    robot = make_robot(5, gravity=(0.0, 1.0, -9.81))
    s = solve_shape(robot, tensions={"T1": 2.0, "T2": 1.0}, twist=True)
    model = build_model(robot, twist=True)
    p = model.params(robot, tensions={"T1": 2.0, "T2": 1.0})
    out = [o.full() for o in model.forward.call([s.q, p])]
    np.testing.assert_array_equal(s.pivots, out[0].T)
    np.testing.assert_array_equal(s.tip, out[5].ravel())
    np.testing.assert_array_equal(s.twist, out[9].ravel())
    d = out[6]
    np.testing.assert_array_equal(s.lam, np.arctan2(np.hypot(d[0], d[1]), d[2]))
    J = np.asarray(model.jacobian(s.q, p))
    np.testing.assert_allclose(s.hessian, 0.5 * (J + J.T), rtol=0, atol=1e-12)
    assert s.stable == bool(np.linalg.eigvalsh(0.5 * (J + J.T))[0] > 0)


# ------------------------------------------------------------------ fast paths
@pytest.mark.parametrize("n, twist, tendons, planar", [
    (26, True, False, False), (30, False, True, False), (24, True, True, False),
    (25, False, False, True)])
def test_banded_long_chain_gives_the_dense_shape(n, twist, tendons, planar):
    robot = rod(n, gravity=(0.0, 0.0, 9.81) if planar else (0.0, 2.0, 9.81), tendons=tendons)
    if planar:      # loads in the x–z plane: one angle per joint
        kw = dict(forces=[(n - 1, (0.3, 0.0, 0.1))], moments=[(n // 2, (0.0, 0.02, 0.0))])
    else:
        kw = wrenches(n)
    if tendons:
        kw["tensions"] = {"T1": 1.5, "T2": 0.7}
    dense = solve_shape(robot, twist=twist, linear_solver="dense", compiled=False, **kw)
    banded = solve_shape(robot, twist=twist, linear_solver="banded", compiled=False, **kw)
    auto = solve_shape(robot, twist=twist, compiled=False, **kw)      # the default choice
    assert dense.planar is banded.planar is planar
    for s in (banded, auto):
        for name in ("lam", "theta", "twist", "tip", "pivots"):
            np.testing.assert_allclose(getattr(s, name), getattr(dense, name), rtol=0,
                                       atol=1e-10, err_msg=name)
        assert s.stable == dense.stable
        np.testing.assert_allclose(s.hessian, dense.hessian, rtol=0,
                                   atol=1e-9 * np.abs(dense.hessian).max())
    warm = solve_shape(robot, twist=twist, q0=banded, compiled=False, **kw)
    np.testing.assert_allclose(warm.q, banded.q, rtol=0, atol=1e-10)


def test_weighted_line_search_of_long_chains_takes_fewer_steps(monkeypatch):
    # a long twisting rod from straight under gravity and world-fixed wrenches: rows of
    # very different scale; the merit weighted by the inverse Jacobian diagonal accepts
    # the Newton steps the plain ½‖F‖² keeps halving, and the equilibrium is the same
    from modten_design.statics.newton import BandedSystem
    n = 60
    robot = rod(n)
    kw = dict(wrenches(n), twist=True, linear_solver="banded", compiled=False)
    weighted = solve_shape(robot, **kw)
    monkeypatch.setattr(BandedSystem, "merit_weights", None)
    plain = solve_shape(robot, **kw)
    assert weighted.iterations < plain.iterations
    np.testing.assert_allclose(weighted.q, plain.q, rtol=0, atol=1e-10)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 9), dof=st.sampled_from([1, 2, 3]))
def test_banded_linear_solve_equals_the_dense_one(seed, n, dof):
    # random generators of the chain Jacobian: the banded embedding solves the same system
    from modten_design.statics.newton import BandedSystem, chain_to_dense
    rng = np.random.default_rng(seed)
    D = rng.normal(size=(dof, n * dof)) + 4 * np.tile(np.eye(dof), n)
    B, U, Lg = (rng.normal(size=(3, n * dof)) * 0.3 for _ in range(3))
    b = rng.normal(size=n * dof)
    J = chain_to_dense(D, B, U, Lg, dof)
    x = BandedSystem(None, n, dof).solve((D, B, U, Lg), b)
    np.testing.assert_allclose(J @ x, b, rtol=0, atol=1e-10 * max(1.0, np.abs(b).max()))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), h_mm=st.floats(4.0, 40.0), r_mm=st.floats(2.0, 30.0),
       frac=st.floats(0.0, 0.999))
def test_no_span_turns_below_the_safe_rotation(seed, h_mm, r_mm, frac):
    # the bound that lets a solve skip the crossed-span check: every joint rotated by less
    # than 90° − acos(2ar/(a² + r²)) in any direction (with twist) keeps every span's turn > 0
    from modten_design.physics import build_model
    from modten_design.statics.solver import Problem
    rng = np.random.default_rng(seed)
    n = 3
    m = Module(JointSpec(h_mm * 1e-3, stiffness=0.3), SegmentSpec(0.03, 0.01, 0.015))
    robot = Robot("bound", (m,) * n, tuple(
        Tendon(f"T{j}", r_mm * 1e-3, a, n - 1) for j, a in enumerate(rng.uniform(0, 6.3, 3))),
        gravity=(0, 0, 0))
    model = build_model(robot, twist=True)
    p = model.params(robot)
    safe = Problem(robot, model, (False,) * 3, False, False, p).turn_safe
    w = rng.normal(size=(n, 3))
    w *= (frac * safe / np.linalg.norm(w, axis=1))[:, None]
    turn = np.asarray(model.forward.call([w.ravel(), p])[8])
    assert (turn > 0).all()


def test_safe_rotation_of_the_reference_joint():
    # a = h/2 = 12 mm, r = 11 mm: 90° − acos(2·12·11/(12² + 11²)) = 85.02°, and a fold of
    # 90° away from the tendon does turn its span (the bound is close to tight there)
    from modten_design.physics import build_model
    from modten_design.statics.solver import Problem
    robot = make_robot(1, angles=(0,))
    model = build_model(robot)
    p = model.params(robot)
    safe = Problem(robot, model, (False,), False, False, p).turn_safe
    np.testing.assert_allclose(np.degrees(safe), 90 - np.degrees(np.arccos(264 / 265)),
                               atol=1e-4)
    away = np.array([0.0, -math.radians(95.0)])       # tilt vector: bend toward −x
    assert float(np.asarray(model.forward.call([away, p])[8])[0, 0]) < 0


def test_interleaved_robots_of_one_structure_and_threads_give_their_own_shapes():
    # robots of the same structure share the model and its evaluators (and a per-thread
    # twin that keeps the last parameters it was given): a chain of warm solves of one robot
    # must give the same numbers alone, interleaved with another robot's chain, and in a
    # thread beside another thread's chain
    import threading
    a = make_robot(5, k=0.3, gravity=(0.0, 1.0, -9.81))
    b = make_robot(5, k=0.7, gravity=(0.0, 1.0, -9.81))
    loads = [{"T1": 1.0 + 0.3 * i, "T2": 0.5} for i in range(6)] * 5

    def chain(robot, compiled):
        prev, out = None, []
        for t in loads:
            prev = solve_shape(robot, tensions=t, q0=prev, compiled=compiled)
            out.append(prev.state.copy())
        return out

    for compiled in (True, False):      # (compiled=True: a RuntimeWarning without gcc)
        alone = {"a": chain(a, compiled), "b": chain(b, compiled)}
        prev_a = prev_b = None
        for i, t in enumerate(loads):
            prev_a = solve_shape(a, tensions=t, q0=prev_a, compiled=compiled)
            prev_b = solve_shape(b, tensions=t, q0=prev_b, compiled=compiled)
            np.testing.assert_array_equal(prev_a.state, alone["a"][i])
            np.testing.assert_array_equal(prev_b.state, alone["b"][i])
    got = {}
    threads = [threading.Thread(target=lambda r=r, k=k: got.__setitem__(k, chain(r, False)))
               for r, k in ((a, "a"), (b, "b"))]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for key in ("a", "b"):
        for q, ref in zip(got[key], alone[key]):
            np.testing.assert_array_equal(q, ref)
    # and the chains are the robots' own equilibria
    for robot, key in ((a, "a"), (b, "b")):
        cold = solve_shape(robot, tensions=loads[-1], compiled=False)
        np.testing.assert_allclose(alone[key][-1], cold.state, rtol=0, atol=1e-8)


def test_repeated_tension_calls_check_their_values_like_loads():
    # the quick path of a repeated call: a bad value still raises as Loads does, another
    # set of slack tendons (a new planar decision) is solved afresh
    robot = make_robot(4)
    for _ in range(3):
        solve_shape(robot, tensions={"T1": 1.0, "T3": 0.0}, compiled=False)
    with pytest.raises(ParameterError, match=r"tensions\['T1'\] must be >= 0"):
        solve_shape(robot, tensions={"T1": -1.0, "T3": 0.0}, compiled=False)
    with pytest.raises(ParameterError, match=r"tensions\['T3'\] must be finite"):
        solve_shape(robot, tensions={"T1": 1.0, "T3": math.inf}, compiled=False)
    with pytest.raises(ParameterError, match="compiled must be"):
        solve_shape(robot, tensions={"T1": 1.0, "T3": 0.0}, compiled=1)
    s = solve_shape(robot, tensions={"T1": 1.0, "T3": 0.0}, compiled=False)
    assert s.planar                                   # T1 alone: planar
    s2 = solve_shape(robot, tensions={"T1": 1.0, "T3": 0.5}, compiled=False)
    assert s2.planar                                  # T1 and T3 opposite: still a plane
    fresh = solve_shape(robot, Loads(tensions={"T1": 1.0, "T3": 0.5}),
                        options=SolverOptions(compiled=False))
    np.testing.assert_array_equal(s2.state, fresh.state)


def test_a_shape_pickles_with_every_field():
    import pickle
    robot = make_robot(5, gravity=(0.0, 1.0, -9.81))
    s = solve_shape(robot, tensions={"T1": 2.0}, pulls={"T3": 0.001}, twist=True)
    t = pickle.loads(pickle.dumps(s))
    for name in ("theta", "lam", "twist", "pivots", "tip", "frames", "tops", "q", "state",
                 "hessian"):
        np.testing.assert_array_equal(getattr(t, name), getattr(s, name))
    assert t.tensions == s.tensions and t.slacks == s.slacks
    assert (t.stable, t.stability_note, t.warnings, t.nit, t.residual, t.planar) == \
        (s.stable, s.stability_note, s.warnings, s.nit, s.residual, s.planar)
    assert repr(t) == repr(s) and t.to_dict() == s.to_dict()
    warm = solve_shape(robot, tensions={"T1": 2.0}, pulls={"T3": 0.001}, twist=True, q0=t)
    np.testing.assert_allclose(warm.q, s.q, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kw", [dict(), dict(twist=True), dict(planar=True),
                                dict(force_modules=[2], moment_modules=[3, 5], twist=True)])
def test_chain_generators_give_the_model_jacobian(kw):
    # Model.chain_system's O(n) generators rebuild the dense Jacobian of the residual at a
    # random pose, blocks above and below the diagonal (moments: not symmetric)
    from modten_design.physics import build_model
    from modten_design.statics.newton import chain_to_dense
    robot = Robot("r", tuple(Module(JointSpec(H, stiffness=0.3 + 0.02 * i),
                                    SegmentSpec(L, 0.03, RSEG)) for i in range(6)),
                  (Tendon("T1", RT, 0.0, 5), Tendon("T2", RT, 1.0, 3)), gravity=(0, 2, -9.81))
    rng = np.random.default_rng(0)
    model = build_model(robot, **kw)
    fl = [(i, rng.normal(size=3), rng.normal(size=3) * 0.01) for i in kw.get("force_modules", [])]
    ml = [(i, rng.normal(size=3) * 0.1) for i in kw.get("moment_modules", [])]
    p = model.params(robot, tensions={"T1": 2.0, "T2": 1.0}, forces=fl, moments=ml,
                     planar_axis=(0, 1, 0) if kw.get("planar") else None)
    q = rng.normal(size=model.q_size) * 0.3
    F, D, B, U, Lg = [np.asarray(o) for o in model.chain_system()(q, p)]
    J = np.asarray(model.jacobian(q, p))
    np.testing.assert_allclose(chain_to_dense(D, B, U, Lg, model.spec.dof), J, rtol=0,
                               atol=1e-12 * np.abs(J).max())
    np.testing.assert_array_equal(F.ravel(), np.asarray(model.residual(q, p)).ravel())
