"""Tests of design_necks: targets from known necks, the closed form, keep-outs, catalogs,
unreachable targets, the tolerance report.  Small robots, no gravity (a standing stack of
soft joints buckles), an explicit power law so the tests do not depend on the bundled FEA."""
import math

import numpy as np
import pytest

from modten_design.design import (DirectionTarget, KeepOut, LoadCase, PointTarget,
                                  WaypointsTarget, closed_form_stiffness, design_necks,
                                  strain_bend_limit)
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


def test_catalog_uses_only_catalog_values_and_at_most_m_types():
    catalog = np.array([3.0, 4.0, 5.0, 6.0, 7.0]) * MM
    true = make_robot([7.0, 7.0, 4.0, 4.0])
    cases = []
    for name, t in {"a": {"T1": 2.5}, "b": {"T2": 2.0}}.items():
        s = solve_shape(true, tensions=t)
        cases.append(LoadCase(name, tensions=t, gravity=False,
                              targets=(PointTarget(3, s.tip),)))
    d = design_necks(true.with_necks(np.full(4, 5 * MM)), cases, catalog=catalog, max_types=2,
                     tolerance_report=False)
    assert all(np.any(np.isclose(v, catalog, rtol=0, atol=1e-12)) for v in d.necks)
    assert len(set(d.necks.tolist())) <= 2
    assert d.catalog_choice is not None and len(d.catalog_choice) == 4
    assert d.success, d.reason
    assert "local" in d.stats["comparison"] and "bonmin" in d.stats["comparison"]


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
