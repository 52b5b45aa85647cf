"""Tests of design_necks: targets from known necks, the closed form, keep-outs, catalogs,
unreachable targets, the tolerance report.  Small robots, no gravity (a standing stack of
soft joints buckles), an explicit power law so the tests do not depend on the bundled FEA."""
import itertools
import math

import numpy as np
import pytest

from modten_design.design import closed_form_stiffness, design_necks, strain_bend_limit
from modten_design.inverse import DirectionTarget, KeepOut, LoadCase, PointTarget, WaypointsTarget
from modten_design.errors import ParameterError
from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Sphere, Tendon
from modten_design.statics import solve_shape
from modten_design.stiffness import StiffnessLaw
from modten_design.units import DEG, MM

# k = 0.347 d^1.6 N·mm/deg (d in mm): ~2 N·mm/deg at 3 mm, ~8 at 7 mm (the published trend)
LAW = StiffnessLaw("power", (0.347, 1.6), (3.0 * MM, 7.0 * MM))


def make_robot(necks_mm, n_tendons=4):
    mods = tuple(Module(JointSpec(0.024, neck_diameter=d * MM), SegmentSpec(0.035, 0.03, 0.016))
                 for d in necks_mm)
    n = len(mods)
    tendons = [Tendon(f"T{j + 1}", 0.011, j * math.pi / 2, n - 1) for j in range(n_tendons)]
    return Robot("test", mods, tuple(tendons), gravity=(0, 0, 0), stiffness_law=LAW)


def seg_point_distance(a, b, x):
    d = b - a
    t = np.clip((x - a) @ d / (d @ d), 0, 1)
    return float(np.linalg.norm(a + t * d - x))


def test_targets_from_known_necks_are_met():
    true = make_robot([6.5, 5.5, 4.5, 3.5])
    loads = {"bend_x": {"T1": 2.0}, "bend_xy": {"T1": 1.5, "T2": 1.0}}
    cases = []
    for name, t in loads.items():
        s = solve_shape(true, tensions=t)
        cases.append(LoadCase(name, tensions=t, gravity=False,
                              targets=(PointTarget(3, s.tip), PointTarget(1, s.tops[1]))))
    d = design_necks(true.with_necks(np.full(4, 5 * MM)), cases, tolerance_report=False)
    assert d.success, d.reason
    # independent check: our own forward solve of the returned robot
    for case, res in zip(cases, d.cases):
        s = solve_shape(d.robot, tensions=case.tensions, gravity=False)
        for t in case.targets:
            assert np.linalg.norm(s.tops[t.module] - t.point) <= 0.5 * MM
        np.testing.assert_allclose(s.tip, res.shape.tip, atol=1e-9)
    assert d.stats["statics_solves"] > 0 and d.stats["iterations"] > 0
    js = d.to_dict()
    assert js["success"] and len(js["necks_mm"]) == 4 and "tip_mm" in js["cases"][0]


def test_closed_form_single_tendon_is_exact_and_reproduced():
    true = make_robot([7.0, 5.0, 4.0, 3.0])
    T = {"T1": 1.5}
    s = solve_shape(true, tensions=T)
    assert s.planar
    k = closed_form_stiffness(true, s.q, T, gravity=False)
    np.testing.assert_allclose(k, true.stiffnesses(), rtol=1e-8)
    # the optimiser, started at mid-range, reproduces the closed-form necks
    case = LoadCase("shape", tensions=T, gravity=False,
                    targets=tuple(PointTarget(i, s.tops[i]) for i in range(4)))
    template = true.with_necks(np.full(4, 5 * MM))
    d = design_necks(template, [case], init=np.full(4, 5 * MM), tolerance_report=False)
    np.testing.assert_allclose(d.necks / MM, LAW.neck_for(k) / MM, atol=2e-3)
    assert d.success
    # and the closed form is the initial guess when every module is pinned
    d2 = design_necks(template, [case], tolerance_report=False)
    assert d2.stats["init"] == "closed form"
    np.testing.assert_allclose(d2.necks / MM, [7.0, 5.0, 4.0, 3.0], atol=1e-4)


def test_closed_form_rejects_straight_joint():
    r = make_robot([5.0, 5.0])
    with pytest.raises(ParameterError, match="straight"):
        closed_form_stiffness(r, [0.1, 0.0], {"T1": 1.0}, gravity=False)


def test_keepout_respected_in_independent_forward_solve():
    true = make_robot([6.0, 5.0, 4.0, 3.5])
    T = {"T1": 2.0}
    s = solve_shape(true, tensions=T)
    # a sphere right where the free design's third segment passes (it would penetrate)
    a, b = s.frames[2][:3, 3], s.tops[2]
    normal = np.cross([0, 1.0, 0], b - a)
    normal /= np.linalg.norm(normal)
    centre = 0.5 * (a + b) + normal * (0.016 + 0.010 - 0.004)
    sphere = Sphere(centre, 0.010)
    margin = 1.0 * MM
    free_gap = seg_point_distance(a, b, centre) - 0.010 - 0.016
    assert free_gap < margin          # the unconstrained design violates the keep-out
    case = LoadCase("reach", tensions=T, gravity=False,
                    targets=(PointTarget(3, s.tip), KeepOut(sphere, margin, "ball")))
    d = design_necks(true.with_necks(np.full(4, 5 * MM)), [case], tolerance_report=False)
    check = solve_shape(d.robot, tensions=T, gravity=False)
    gaps = [seg_point_distance(check.frames[i][:3, 3], check.tops[i], centre) - 0.010 - 0.016
            for i in range(4)]
    assert min(gaps) >= margin - 1e-3 * MM          # 1 µm
    ko = [e for e in d.cases[0].errors if e.kind == "keepout"][0]
    assert ko.met and ko.detail["clearance_mm"] == pytest.approx(min(gaps) / MM, abs=1e-6)


def two_tendon_task():
    """A 4-module robot at 5 mm and two cases, one tendon each, whose tip targets come from
    necks 7/7/4/4 mm (on the 1 mm catalog)."""
    true = make_robot([7.0, 7.0, 4.0, 4.0])
    cases = []
    for name, t in {"a": {"T1": 2.5}, "b": {"T2": 2.0}}.items():
        s = solve_shape(true, tensions=t)
        cases.append(LoadCase(name, tensions=t, gravity=False,
                              targets=(PointTarget(3, s.tip),)))
    return true.with_necks(np.full(4, 5 * MM)), cases


def test_catalog_uses_only_catalog_values_and_at_most_m_types():
    catalog = np.array([3.0, 4.0, 5.0, 6.0, 7.0]) * MM
    robot, cases = two_tendon_task()
    d = design_necks(robot, cases, catalog=catalog, max_types=2,
                     tolerance_report=False, discrete="both")
    assert all(np.any(np.isclose(v, catalog, rtol=0, atol=1e-12)) for v in d.necks)
    assert len(set(d.necks.tolist())) <= 2
    assert d.catalog_choice is not None and len(d.catalog_choice) == 4
    assert d.success, d.reason
    comp = d.stats["comparison"]
    assert "local" in comp and "bonmin" in comp
    # each compared with its own tensions re-tuned: the kept one is the better of the two
    runs = [r for r in comp.values() if r.objective is not None]
    assert d.stats.objective == pytest.approx(min(r.objective for r in runs), rel=1e-6,
                                              abs=1e-12)


def test_sections_tie_necks():
    true = make_robot([6.0, 6.0, 4.0, 4.0])
    s = solve_shape(true, tensions={"T1": 2.0})
    case = LoadCase("c", tensions={"T1": 2.0}, gravity=False,
                    targets=(PointTarget(3, s.tip), PointTarget(1, s.tops[1])))
    d = design_necks(true.with_necks(np.full(4, 5 * MM)), [case], sections=[(0, 1), (2, 3)],
                     tolerance_report=False)
    assert d.necks[0] == d.necks[1] and d.necks[2] == d.necks[3]
    assert d.success


def test_unreachable_target_reports_failure_with_best_design():
    r = make_robot([5.0, 5.0, 5.0])
    far = np.array([0.5, 0.0, 0.1])            # beyond the 177 mm robot's reach
    case = LoadCase("far", tensions={"T1": 1.0}, gravity=False,
                    targets=(PointTarget(2, far, name="tip"),))
    d = design_necks(r, [case], tolerance_report=False)
    assert not d.success
    assert "tip" in d.reason and "missed" in d.reason
    assert d.cases[0].max_error > 0.3          # the error is reported, not hidden
    assert np.all((d.necks >= 3 * MM - 1e-12) & (d.necks <= 7 * MM + 1e-12))
    # the best design bends as far as it can: the softest necks
    np.testing.assert_allclose(d.necks, 3 * MM, atol=0.01 * MM)


def test_direction_and_waypoints_targets():
    true = make_robot([6.0, 5.0, 4.0])
    s = solve_shape(true, tensions={"T1": 2.0})
    mid = 0.5 * (s.pivots[1] + s.tops[1])
    case = LoadCase("c", tensions={"T1": 2.0}, gravity=False,
                    targets=(DirectionTarget(2, s.frames[2][:3, 2]),
                             WaypointsTarget(np.array([mid, s.tip]))))
    d = design_necks(true.with_necks(np.full(3, 5 * MM)), [case], tolerance_report=False)
    assert d.success, d.reason
    err = {e.kind: e for e in d.cases[0].errors}
    assert err["direction"].value <= 1 * DEG and err["waypoints"].value <= 0.5 * MM


def test_tolerance_report_linearisation_matches_forward_solve():
    true = make_robot([6.0, 5.0, 4.0])
    s = solve_shape(true, tensions={"T1": 2.0})
    case = LoadCase("c", tensions={"T1": 2.0}, gravity=False,
                    targets=(PointTarget(2, s.tip),))
    d = design_necks(true.with_necks(np.full(3, 5 * MM)), [case], monte_carlo=8)
    rep = d.tolerance
    assert rep.sensitivity.shape == (1, 3)
    # linear worst case bounds the Monte Carlo maximum (small tolerance: nearly linear)
    assert rep.mc_max_error[0] <= rep.linear_worst[0] * 1.05 + 1e-9
    # one neck moved by +0.1 mm: the tip error follows the sensitivity to first order
    d1 = d.necks.copy()
    d1[2] += 0.1 * MM
    s1 = solve_shape(d.robot.with_necks(d1), tensions={"T1": 2.0}, gravity=False)
    moved = np.linalg.norm(s1.tip - case.targets[0].point)
    assert moved == pytest.approx(rep.sensitivity[0, 2] * 0.1 * MM, rel=0.1, abs=2e-5)


def test_strain_bend_limit_is_positive_and_large():
    lim = strain_bend_limit(make_robot([3.0, 7.0]))
    assert np.all(lim > 30 * DEG)      # the 30° FEA range binds first for the reference joint


def test_bad_arguments_name_the_key():
    r = make_robot([5.0, 5.0])
    case = LoadCase("c", tensions={"T1": 1.0}, targets=(PointTarget(1, [0, 0, 0.1]),))
    with pytest.raises(ParameterError, match="catalog"):
        design_necks(r, [case], catalog=[])
    with pytest.raises(ParameterError, match="neck_range"):
        design_necks(r, [case], neck_range=(2 * MM, 7 * MM))
    with pytest.raises(ParameterError, match="module 3"):
        design_necks(r, [LoadCase("c", tensions={"T1": 1.0},
                                  targets=(PointTarget(2, [0, 0, 0.1]),))])
    with pytest.raises(ParameterError, match="T9"):
        design_necks(r, [LoadCase("c", tensions={"T9": 1.0}, targets=())])


# ------------------------------------------------------------------ robustness
# A 3-module planar robot, one tendon whose tension the optimiser chooses: many (necks, T)
# pairs put the tip on the target, and they differ in how much a ±0.1 mm print error moves it
# (k ∝ d^1.6, so a stiff neck changes k less, relatively, per 0.1 mm).  Necks are kept in
# 3.1-6.9 mm so every perturbed design stays inside the law's range (no extrapolation in the
# independent check).
TOL_BOX = 0.1 * MM
GL_NODES, GL_WEIGHTS = np.polynomial.legendre.leggauss(3)   # on [-1, 1], weights sum to 2


@pytest.fixture(scope="module")
def robust_designs():
    true = make_robot([6.0, 5.0, 4.0], n_tendons=1)
    s = solve_shape(true, tensions={"T1": 2.0})
    case = LoadCase("reach", free_tensions={"T1": (0.5, 6.0)}, gravity=False,
                    targets=(PointTarget(2, s.tip, name="tip"),))
    start = true.with_necks(np.full(3, 5 * MM))
    out = {}
    for robust in (None, "expected", "worst"):
        out[robust] = design_necks(start, [case], robust=robust, monte_carlo=16,
                                   neck_range=(3.1 * MM, 6.9 * MM))
    return case, out


def tip_errors(design, case, offsets):
    """Tip error (m) of the design with its necks moved by each row of ``offsets`` (m):
    an independent forward solve of the perturbed robot at the design's own tension."""
    tensions = design.free_tensions[case.name]
    goal = case.targets[0].point
    out = []
    for o in np.atleast_2d(offsets):
        shape = solve_shape(design.robot.with_necks(design.necks + o), tensions=tensions,
                            gravity=False)
        out.append(float(np.linalg.norm(shape.tip - goal)))
    return np.array(out)


def worst_case_error(design, case):
    """Largest tip error over the 8 corners of the ±0.1 mm box (forward solves)."""
    corners = np.array(list(itertools.product([-1.0, 1.0], repeat=3))) * TOL_BOX
    return float(tip_errors(design, case, corners).max())


def rms_error(design, case):
    """√E[e²] for independent uniform neck errors in ±0.1 mm: tensor 3-point Gauss-Legendre
    quadrature of forward solves (exact for a response polynomial of degree <= 5 per neck)."""
    pts = np.array(list(itertools.product(GL_NODES, repeat=3))) * TOL_BOX
    w = np.prod(np.array(list(itertools.product(GL_WEIGHTS, repeat=3))), axis=1) / 8
    return float(math.sqrt(w @ tip_errors(design, case, pts) ** 2))


def test_robust_worst_lowers_the_worst_case_error(robust_designs):
    case, d = robust_designs
    nominal, worst = d[None], d["worst"]
    assert nominal.success and worst.success, (nominal.reason, worst.reason)
    e_nom = tip_errors(nominal, case, np.zeros(3))[0]
    e_rob = tip_errors(worst, case, np.zeros(3))[0]
    assert e_nom < 0.01 * MM                   # the nominal design hits the target
    assert e_rob <= 0.5 * MM                   # the robust one trades some of it ...
    wc_nom, wc_rob = worst_case_error(nominal, case), worst_case_error(worst, case)
    assert wc_rob < 0.9 * wc_nom               # ... for a smaller worst case (measured 0.74x)
    # and it is the best of the three on its own criterion
    assert wc_rob <= worst_case_error(d["expected"], case)
    assert worst.stats["robust_scenarios"] >= 5 and "robust_rounds" in worst.stats


def test_robust_expected_lowers_the_rms_error(robust_designs):
    case, d = robust_designs
    nominal, expected = d[None], d["expected"]
    assert expected.success, expected.reason
    rms_nom, rms_exp = rms_error(nominal, case), rms_error(expected, case)
    assert rms_exp < 0.9 * rms_nom             # measured 0.83x
    assert rms_exp <= rms_error(d["worst"], case)
    assert tip_errors(expected, case, np.zeros(3))[0] <= 0.5 * MM


@pytest.mark.parametrize("which", [None, "expected", "worst"])
def test_tolerance_report_agrees_with_perturbed_forward_solves(robust_designs, which):
    case, d = robust_designs
    des = d[which]
    rep = des.tolerance
    e0 = tip_errors(des, case, np.zeros(3))[0]
    assert rep.nominal[0] == pytest.approx(e0, abs=1e-9)
    # sensitivity: own central differences (0.05 mm steps) of the tip vector, column norms
    h = 0.05 * MM
    cols = []
    for i in range(3):
        dp = np.zeros(3)
        dp[i] = h
        tips = []
        for o in (dp, -dp):
            tips.append(solve_shape(des.robot.with_necks(des.necks + o), gravity=False,
                                    tensions=des.free_tensions[case.name]).tip)
        cols.append(np.linalg.norm(tips[0] - tips[1]) / (2 * h))
    np.testing.assert_allclose(rep.sensitivity[0], cols, rtol=0.02, atol=1e-6)
    # the linearised worst case and RMS against forward solves over the box (the response is
    # mildly nonlinear over ±0.1 mm: 5 %)
    wc = worst_case_error(des, case)
    assert rep.linear_worst[0] == pytest.approx(wc, rel=0.05)
    assert rep.linear_rms[0] == pytest.approx(rms_error(des, case), rel=0.05)
    assert rep.mc_max_error[0] <= wc * 1.02    # samples inside the box never beat its corners


def test_orthogonal_corners_are_balanced():
    from modten_design.design.robust import orthogonal_corners

    for n, samples in ((3, 4), (10, 4), (5, 20)):
        S = orthogonal_corners(n, samples, np.random.default_rng(1))
        m = len(S)
        assert m >= max(samples, n + 1) and set(np.unique(S)) == {-1.0, 1.0}
        np.testing.assert_allclose(S.sum(axis=0), 0.0, atol=1e-12)
        np.testing.assert_allclose(S.T @ S, m * np.eye(n), atol=1e-12)


def test_worst_corner_search_matches_enumeration():
    from modten_design.design.robust import worst_corner

    rng = np.random.default_rng(3)
    for _ in range(5):
        A, b = rng.normal(size=(3, 10)), rng.normal(size=3)
        s_ex, v_ex = worst_corner(b, A, rng)
        s_fl, v_fl = worst_corner(b, A, rng, exhaustive_n=0)
        r = b + A @ s_ex
        assert v_ex == pytest.approx(r @ r, rel=1e-12)
        assert v_fl <= v_ex * (1 + 1e-12) and v_fl >= 0.98 * v_ex


def objective_errors(design, case, offsets):
    """√Σ‖e‖² over the case's point targets (m), per row of neck offsets (forward solves)."""
    tensions = design.free_tensions[case.name]
    out = []
    for o in np.atleast_2d(offsets):
        sh = solve_shape(design.robot.with_necks(design.necks + o), tensions=tensions,
                         gravity=False)
        out.append(math.sqrt(sum(float(np.sum((sh.tops[t.module] - t.point) ** 2))
                                 for t in case.targets)))
    return np.array(out)


@pytest.mark.parametrize("seed", [0, 2])
def test_robust_options_deliver_on_five_modules_for_any_seed(seed):
    # Regression: with 4 random corners (the first implementation) seed 0 gave robust designs
    # worse than the nominal one (worst 2.62 vs 2.38 mm, RMS 0.86 vs 0.63 mm) that also
    # missed the target nominally (0.7 mm); balanced corners and cutting planes fix it.
    n = 5
    true = make_robot([6.0, 5.5, 5.0, 4.5, 4.0], n_tendons=1)
    s = solve_shape(true, tensions={"T1": 2.0})
    case = LoadCase("reach", free_tensions={"T1": (0.5, 6.0)}, gravity=False,
                    targets=(PointTarget(4, s.tip), PointTarget(2, s.tops[2])))
    start = true.with_necks(np.full(n, 5 * MM))
    kw = dict(seed=seed, neck_range=(3.1 * MM, 6.9 * MM), tolerance_report=False)
    d = {r: design_necks(start, [case], robust=r, **kw) for r in (None, "expected", "worst")}
    corners = np.array(list(itertools.product([-1.0, 1.0], repeat=n))) * TOL_BOX
    x, w = np.polynomial.legendre.leggauss(2)            # exact to degree 3 per neck
    pts = np.array(list(itertools.product(x, repeat=n))) * TOL_BOX
    wts = np.prod(np.array(list(itertools.product(w, repeat=n))), axis=1) / 2 ** n

    def worst(des):
        return objective_errors(des, case, corners).max()

    def rms(des):
        return math.sqrt(wts @ objective_errors(des, case, pts) ** 2)

    for r in ("expected", "worst"):
        assert d[r].success, d[r].reason
        assert objective_errors(d[r], case, np.zeros(n))[0] <= 0.5 * MM
    assert worst(d["worst"]) < 0.9 * worst(d[None])       # measured 1.86 vs 2.38 mm
    assert rms(d["expected"]) < 0.9 * rms(d[None])        # measured 0.52 vs 0.63 mm


def test_robust_worst_survives_the_catalog_rounding():
    # the catalog search compares candidates by the robust objective (forward solves at the
    # NLP's corners), not the nominal one
    n = 5
    true = make_robot([6.0, 5.5, 5.0, 4.5, 4.0], n_tendons=1)
    s = solve_shape(true, tensions={"T1": 2.0})
    case = LoadCase("reach", free_tensions={"T1": (0.5, 6.0)}, gravity=False,
                    targets=(PointTarget(4, s.tip), PointTarget(2, s.tops[2])))
    start = true.with_necks(np.full(n, 5 * MM))
    catalog = np.arange(3.5, 6.51, 0.5) * MM
    kw = dict(catalog=catalog, discrete="local", tolerance_report=False)
    nominal = design_necks(start, [case], **kw)
    worst = design_necks(start, [case], robust="worst", **kw)
    assert all(np.any(np.isclose(v, catalog, rtol=0, atol=1e-12)) for v in worst.necks)
    assert worst.success, worst.reason
    corners = np.array(list(itertools.product([-1.0, 1.0], repeat=n))) * TOL_BOX
    wc_nom = objective_errors(nominal, case, corners).max()
    wc_rob = objective_errors(worst, case, corners).max()
    assert wc_rob < 0.92 * wc_nom                         # measured 2.06 vs 2.41 mm


# ------------------------------------------------------------------ segment lengths (item 3)
# Every module's top face is a target, so the segment lengths are pinned by the targets (the
# distance between consecutive top faces depends on the bend and on the length): the template's
# uniform 35 mm segments cannot reach, only lengths from the set can.
LENGTH_SET = np.array([25.0, 30.0, 35.0, 40.0, 45.0]) * MM


def mixed_length_robot(necks_mm, lengths_mm):
    r = make_robot(necks_mm)
    return r.with_segment_lengths(np.asarray(lengths_mm) * MM)


def all_tops_cases(true, loads):
    cases = []
    for name, t in loads.items():
        s = solve_shape(true, tensions=t)
        cases.append(LoadCase(name, tensions=t, gravity=False,
                              targets=tuple(PointTarget(i, s.tops[i])
                                            for i in range(true.n_modules))))
    return cases


def test_segment_lengths_from_a_set_meet_targets_of_a_mixed_robot(tmp_path):
    from modten_design.robot import load_robot, save_robot

    true = mixed_length_robot([6.5, 5.5, 4.5, 3.5], [45.0, 25.0, 40.0, 30.0])
    cases = all_tops_cases(true, {"bend_x": {"T1": 2.0}, "bend_xy": {"T1": 1.5, "T2": 1.0}})
    template = true.with_segment_lengths(np.full(4, 35 * MM)).with_necks(np.full(4, 5 * MM))
    fixed = design_necks(template, cases, tolerance_report=False)
    assert not fixed.success and fixed.max_error > 5 * MM     # the necks alone cannot do it
    d = design_necks(template, cases, segment_lengths=LENGTH_SET, tolerance_report=False)
    assert d.success, d.reason
    # lengths only from the set, reported, and carried by the designed robot
    assert all(np.any(np.isclose(v, LENGTH_SET, rtol=0, atol=1e-12)) for v in d.segment_lengths)
    np.testing.assert_allclose(LENGTH_SET[d.length_choice], d.segment_lengths, rtol=0, atol=0)
    np.testing.assert_allclose(d.segment_lengths / MM, [45.0, 25.0, 40.0, 30.0], atol=1e-12)
    assert d.to_dict()["segment_lengths_mm"] == pytest.approx([45.0, 25.0, 40.0, 30.0])
    # independent forward solves of the returned robot meet every target to 0.5 mm
    for case in cases:
        s = solve_shape(d.robot, tensions=case.tensions, gravity=False)
        for t in case.targets:
            assert np.linalg.norm(s.tops[t.module] - t.point) <= 0.5 * MM
    # save_robot writes the chosen lengths
    back = load_robot(save_robot(d.robot, tmp_path / "designed.toml"))
    np.testing.assert_allclose([m.segment.length for m in back.modules], d.segment_lengths,
                               rtol=0, atol=1e-12)
    st = d.stats["lengths"]
    assert st["designs"] <= 24 and len(st["candidates"]) == st["designs"]
    assert d.stats["statics_solves"] > 0


def test_segment_lengths_with_a_neck_catalog():
    catalog = np.array([4.0, 5.0, 6.0]) * MM
    true = mixed_length_robot([6.0, 5.0, 4.0], [45.0, 25.0, 35.0])
    cases = all_tops_cases(true, {"curl": {"T1": 2.0}})
    template = true.with_segment_lengths(np.full(3, 35 * MM)).with_necks(np.full(3, 5 * MM))
    d = design_necks(template, cases, segment_lengths=LENGTH_SET, catalog=catalog,
                     tolerance_report=False)
    assert d.success, d.reason
    assert all(np.any(np.isclose(v, catalog, rtol=0, atol=1e-12)) for v in d.necks)
    assert all(np.any(np.isclose(v, LENGTH_SET, rtol=0, atol=1e-12)) for v in d.segment_lengths)
    s = solve_shape(d.robot, tensions={"T1": 2.0}, gravity=False)
    for t in cases[0].targets:
        assert np.linalg.norm(s.tops[t.module] - t.point) <= 0.5 * MM


def test_no_length_set_can_reach_returns_failure_with_the_best_design():
    true = mixed_length_robot([6.0, 5.0, 4.0], [45.0, 25.0, 35.0])
    cases = all_tops_cases(true, {"curl": {"T1": 2.0}})
    short = np.array([20.0, 25.0, 30.0]) * MM          # the first segment needs 45 mm
    template = true.with_segment_lengths(np.full(3, 25 * MM)).with_necks(np.full(3, 5 * MM))
    d = design_necks(template, cases, segment_lengths=short, tolerance_report=False)
    assert not d.success and "missed" in d.reason
    assert d.max_error > 0.5 * MM and all(c.converged for c in d.cases)
    assert all(np.any(np.isclose(v, short, rtol=0, atol=1e-12)) for v in d.segment_lengths)
    # the best design: no other choice of lengths from the set does better (exhaustive, with
    # the necks designed for each of the 27 choices)
    best = min(design_necks(template.with_segment_lengths(short[list(c)]), cases,
                            tolerance_report=False).stats["objective"]
               for c in itertools.product(range(3), repeat=3))
    assert d.stats["objective"] <= best * (1 + 1e-6)


def test_segment_length_arguments_are_checked():
    r = make_robot([5.0, 5.0])
    case = LoadCase("c", tensions={"T1": 1.0}, targets=(PointTarget(1, [0, 0, 0.1]),))
    with pytest.raises(ParameterError, match="segment_lengths must hold"):
        design_necks(r, [case], segment_lengths=[])
    with pytest.raises(ParameterError, match="segment_lengths must be finite and > 0"):
        design_necks(r, [case], segment_lengths=[0.03, -0.01])
    with pytest.raises(ParameterError, match="max_length_designs"):
        design_necks(r, [case], segment_lengths=[0.03], max_length_designs=0)


def test_nonlinear_joint_robots_are_refused():
    """design_necks optimises linear springs; a robot with k3 > 0 is refused, not mis-designed."""
    m = Module(JointSpec(0.024, stiffness=0.1, stiffness_cubic=0.05), SegmentSpec(0.035, 0.03,
                                                                                0.016))
    robot = Robot("nl", (m, m), (Tendon("T1", 0.011, 0.0, 1),), gravity=(0, 0, 0))
    case = LoadCase("c", targets=[PointTarget(1, (0.01, 0.0, 0.1))], tensions={"T1": 1.0})
    with pytest.raises(ParameterError, match="nonlinear joint springs"):
        design_necks(robot, [case])


# ------------------------------------------------------------------ reports a designer can act on
def test_merge_types_groups_necks_within_the_print_tolerance():
    from hypothesis import given, settings, strategies as st

    from modten_design.design import merge_types

    tol = 0.1 * MM

    @settings(max_examples=200, deadline=None)
    @given(st.lists(st.floats(3.0, 7.0), min_size=1, max_size=12))
    def check(necks_mm):
        necks = np.array(necks_mm) * MM
        types, choice = merge_types(necks, tol)
        assert len(choice) == len(necks) and len(types) <= len(set(necks_mm))
        for k, t in enumerate(types):
            members = necks[np.array(choice) == k]
            assert members.size and members.max() - members.min() < tol
            assert np.all(np.abs(members - t) < tol / 2 + 1e-15)   # printed within ±δ/2
        # different types are apart: the next type starts at least δ above a type's smallest
        lows = sorted(necks[np.array(choice) == k].min() for k in range(len(types)))
        assert all(b - a >= tol - 1e-12 for a, b in zip(lows, lows[1:]))

    check()
    # the grasp design's ten "types": five differing by 0.002 mm are one
    types, choice = merge_types(np.array([6.979, 6.9786, 6.9787, 6.9794, 6.9807, 3.6597,
                                          3.2940, 3.3897, 3.5543, 3.5812]) * MM, tol)
    assert len(types) == 4 and len(set(choice[:5])) == 1


def test_design_reports_explain_themselves():
    true = make_robot([6.5, 5.5, 4.5, 3.5])
    s = solve_shape(true, tensions={"T1": 2.0})
    case = LoadCase("bend", tensions={"T1": 2.0}, gravity=False,
                    targets=(PointTarget(3, s.tip + [0.002, 0, 0], name="tip"),
                             DirectionTarget(3, s.frames[3][:3, 2], name="axis")))
    d = design_necks(true.with_necks(np.full(4, 5 * MM)), [case], tolerance_report=False)
    # the objective is the sum of its explained terms: weight·(error/tolerance)²
    terms = d.objective_terms()
    assert sum(t.value for t in terms) == pytest.approx(d.stats.objective, rel=1e-12)
    tip = [t for t in terms if t.target == "tip"][0]
    assert tip.value == pytest.approx((d.cases[0].errors[0].value / (0.5 * MM)) ** 2)
    text = d.explain_objective()
    assert "mm²" in text and "weight" in text and "tip" in text
    # result convention: success, message, nit and typed stats; a short repr in mm
    assert d.nit == d.stats.iterations > 0 and isinstance(d.message, str)
    assert d.stats["statics_solves"] == d.stats.statics_solves      # mapping access kept
    r = repr(d)
    assert len(r) < 800 and "mm" in r and "modules 1–4" in r
    assert len(repr(d.cases[0])) < 300 and "mm" in repr(d.cases[0])
    js = d.to_dict()
    for key in ("success", "reason", "necks_mm", "stiffness_nmm_per_deg", "catalog_choice",
                "types_mm", "segment_lengths_mm", "length_choice", "bend_limit_deg",
                "free_tensions_n", "cases", "tolerance", "stats", "message", "nit",
                "tensions_n", "objective"):
        assert key in js
    assert js["tensions_n"]["bend"]["T1"] == 2.0


def test_catalog_design_keeps_its_continuous_optimum():
    catalog = np.array([3.0, 4.0, 5.0, 6.0, 7.0]) * MM
    true = make_robot([6.5, 5.5, 4.5, 3.5])
    s = solve_shape(true, tensions={"T1": 2.0})
    case = LoadCase("c", tensions={"T1": 2.0}, gravity=False,
                    targets=(PointTarget(3, s.tip), PointTarget(1, s.tops[1])))
    d = design_necks(true.with_necks(np.full(4, 5 * MM)), [case], catalog=catalog,
                     discrete="local", tolerance_report=False)
    co = d.continuous
    assert co is not None and co.success
    np.testing.assert_allclose(co.necks / MM, [6.5, 5.5, 4.5, 3.5], atol=0.02)
    assert co.objective == pytest.approx(d.stats.continuous_objective)
    assert co.objective <= d.stats.objective
    assert d.to_dict()["continuous"]["necks_mm"] == pytest.approx((co.necks / MM).tolist())


def test_load_case_holds_every_load_and_the_optimiser_sees_them():
    """A tip force and a point force change the shape; a design whose targets come from a
    forward solve under them recovers the necks only if the NLP sees those loads."""
    from modten_design.statics import Loads

    true = make_robot([6.0, 5.0, 4.0])
    loads = Loads(tensions={"T1": 1.5}, gravity=False, tip_force=(0.0, 0.0, -0.5),
                  forces=[(1, (0.2, 0.1, 0.0))])
    case = LoadCase("loaded", loads=loads, targets=())
    assert case.loads is loads and case.tensions == {"T1": 1.5}
    s = solve_shape(true, tensions={"T1": 1.5}, gravity=False, tip_force=loads.tip_force,
                    forces=[(1, np.array([0.2, 0.1, 0.0]))])
    free = solve_shape(true, tensions={"T1": 1.5}, gravity=False)
    assert np.linalg.norm(s.tip - free.tip) > 5 * MM        # the extra loads matter
    case = LoadCase("loaded", loads=loads,
                    targets=tuple(PointTarget(i, s.tops[i]) for i in range(3)))
    d = design_necks(true.with_necks(np.full(3, 5 * MM)), [case], tolerance_report=False)
    assert d.success, d.message
    np.testing.assert_allclose(d.necks / MM, [6.0, 5.0, 4.0], atol=0.01)
    with pytest.raises(ParameterError, match="either as loads= or as keywords"):
        LoadCase("both", loads=loads, tensions={"T1": 1.0})


def test_options_object_gives_the_same_design_as_keywords():
    from modten_design.design import DesignOptions

    true = make_robot([6.0, 6.0, 4.0, 4.0])
    s = solve_shape(true, tensions={"T1": 2.0})
    case = LoadCase("c", tensions={"T1": 2.0}, gravity=False,
                    targets=(PointTarget(3, s.tip), PointTarget(1, s.tops[1])))
    start = true.with_necks(np.full(4, 5 * MM))
    a = design_necks(start, [case], sections=[(0, 1), (2, 3)], tolerance_report=False)
    b = design_necks(start, [case], options=DesignOptions(sections=[(0, 1), (2, 3)],
                                                          tolerance_report=False))
    np.testing.assert_array_equal(a.necks, b.necks)
    assert a.stats.objective == b.stats.objective
    with pytest.raises(ParameterError, match="unknown design option"):
        DesignOptions().with_(sectoins=[(0, 1)])


def test_design_chooses_a_free_pull():
    """A displacement-controlled tendon whose pull the design chooses (free_pulls, m).  With an
    inextensible tendon the pinned shape fixes the pull, and the stiffnesses only up to a
    common scale (k θ = T m: scaling every k scales the tendon's tension)."""
    true = make_robot([6.0, 5.0, 4.0], n_tendons=1)
    s = solve_shape(true, pulls={"T1": 4.0 * MM})
    case = LoadCase("pull", free_pulls={"T1": (0.0, 10.0 * MM)}, gravity=False,
                    targets=tuple(PointTarget(i, s.tops[i]) for i in range(3)))
    d = design_necks(true.with_necks(np.full(3, 5 * MM)), [case], tolerance_report=False)
    assert d.success, d.message
    assert d.cases[0].pulls["T1"] == pytest.approx(4.0 * MM, abs=0.01 * MM)
    k = d.stiffness / d.stiffness[0]
    np.testing.assert_allclose(k, true.stiffnesses() / true.stiffnesses()[0], rtol=2e-3)
