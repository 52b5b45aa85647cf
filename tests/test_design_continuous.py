"""The continuous (IPOPT) stage on the bundled tasks, its screened starts, the keep-out bound
of the NLP and the exact sensitivities the yield report and the robust stage use."""
import math
from pathlib import Path

import numpy as np
import pytest

from modten_design.design import design_task, load_task
from modten_design.design.sensitivity import SensitivityModel, target_errors_from
from modten_design.inverse.cases import prepare_case
from modten_design.inverse.evaluate import ForwardCheck
from modten_design.inverse.cases import FreeLoads
from modten_design.inverse.evaluate import error_vector
from modten_design.physics import BOX_SAMPLES, box_signed_distance
from modten_design.robot import Box
from modten_design.units import DEG, MM

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def reach():
    return load_task(ROOT / "examples" / "reach_switch.toml")


def test_continuous_stage_meets_reach_switch(reach):
    # the flagship task without its catalog: IPOPT itself must meet it (it ended in
    # Infeasible_Problem_Detected from the robot's necks at the mid-range tension 2.6 N,
    # whose shape pierces the box by 61 mm)
    d = design_task(reach, catalog=None, max_types=None, tolerance_report=False)
    assert d.success, d.message
    first = d.stats.attempts[0]
    assert first.ipopt_success and first.met, first.describe()
    assert "screened" in first.start and "T1" in first.start
    assert d.stats.stages[0].startswith("continuous stage: IPOPT Solve_Succeeded")
    press = d.cases[0]
    assert press.max_error <= 0.5 * MM and press.max_direction_error <= 2 * DEG
    box = [e for e in press.errors if e.kind == "keepout"][0]
    assert box.detail["clearance_mm"] >= 5.0 - 1e-6


@pytest.fixture(scope="module")
def grasp():
    task = load_task(ROOT / "examples" / "grasp_sphere.toml")
    return task, design_task(task, tolerance_report=False)


def test_continuous_stage_meets_the_sphere_grasp(grasp):
    task, d = grasp
    assert d.success, d.message
    assert d.stats.attempts[0].ipopt_success and d.stats.attempts[0].met
    gaps = d.cases[0].errors[0].detail["gaps_mm"]
    assert max(abs(g) for g in gaps) <= 0.5


@pytest.mark.slow
def test_catalog_rounding_starts_from_a_continuous_optimum_that_meets(reach):
    d = design_task(reach, tolerance_report=False)
    assert d.continuous is not None and d.continuous.success
    assert "from the continuous optimum" in d.stats.stages[1]
    assert d.to_dict()["continuous"]["success"] is True


@pytest.mark.slow
def test_a_failing_start_is_reported_in_plain_words(reach):
    # one IPOPT iteration cannot converge: the report says so and names the start used
    d = design_task(reach, catalog=None, max_types=None, tolerance_report=False, max_iter=1)
    words = d.stats.stages[0]
    assert "Maximum_Iterations_Exceeded" in words
    assert "then" in words and "screened neck start" in words
    if not d.success:
        assert "no start gave a continuous design that meets every target" in words


def test_screened_tensions_keep_the_start_out_of_the_box(reach):
    from modten_design.design import design as dmod
    from modten_design.design.starts import screen_tensions

    robot = reach.robot.with_(stiffness_law=reach.robot.law())
    opts = dmod.DesignOptions().with_(**{k: v for k, v in reach.options.items()
                                         if k not in ("catalog", "max_types")})
    P = dmod._problem(robot, list(reach.cases), opts.checked(10, robot.law()), None)
    free0 = FreeLoads.midpoints(P.prepared)
    mid = P.check.at(robot.necks, free0.tension_dict(P.prepared))
    assert not mid.cases[0].success       # 2.6 N curls the tip into the box
    fr, _ = screen_tensions(P, robot.necks, free0)
    ev = P.check.at(robot.necks, fr.tension_dict(P.prepared))
    box = [e for e in ev.cases[0].errors if e.kind == "keepout"][0]
    assert box.met and ev.objective < mid.objective


def test_box_samples_miss_at_most_the_bound_the_nlp_adds():
    # the NLP's keep-out bound relies on: min over the samples of the axis distance to a box
    # <= sqrt(D² + (h/2)²), D the exact distance of the axis segment (numpy geometry)
    rng = np.random.default_rng(3)
    box = Box((0.0, 0.0, 0.0), (0.04, 0.05, 0.06))
    L = 0.035
    h = L / (BOX_SAMPLES - 1)
    worst = 0.0
    for _ in range(400):
        a = rng.uniform(-0.09, 0.09, 3)
        u = rng.normal(size=3)
        b = a + L * u / np.linalg.norm(u)
        fine = a + np.linspace(0, 1, 4001)[:, None] * (b - a)
        D = float(box_signed_distance(fine, box.center, box.half_extents, box.rotation).min())
        if D <= 1e-4:
            continue
        pts = a + np.linspace(0, 1, BOX_SAMPLES)[:, None] * (b - a)
        sampled = float(box_signed_distance(pts, box.center, box.half_extents,
                                            box.rotation).min())
        assert sampled <= math.sqrt(D ** 2 + (h / 2) ** 2) + 1e-9
        assert sampled >= D - 1e-9
        worst = max(worst, sampled - D)
    assert worst > 1e-5          # the samples do miss near edges: the bound is needed


def test_exact_sensitivities_match_forward_differences(reach):
    robot = reach.robot.with_(stiffness_law=reach.robot.law())
    pcs = [prepare_case(robot, c) for c in reach.cases]
    check = ForwardCheck(robot, pcs, 0.5 * MM, 2 * DEG, 30 * DEG)
    necks = np.array([7.0] * 3 + [5.0] * 3 + [3.5] * 4) * MM
    free = {"press": {"T1": 0.86}}
    base = check.at(necks, free)
    model = SensitivityModel(pcs, robot.law(), 0.5 * MM, 2 * DEG)
    S = model.at(necks, free, base.cases)
    # the signed quantities give the forward check's errors
    e_fwd = error_vector(base.cases)[0]
    e_lin = target_errors_from(S.v0, S.spans)
    touch = [j for j, s in enumerate(S.spans) if s[2] != "keepout"]
    np.testing.assert_allclose(e_lin[touch], e_fwd[touch], rtol=1e-6, atol=1e-9)
    q0 = [r.shape for r in base.cases]
    h = 1e-5 * MM
    for i in (0, 5, 9):
        dp, dm = necks.copy(), necks.copy()
        dp[i] += h
        dm[i] -= h
        vp = model.at(dp, free, check.at(dp, free, q0).cases).v0
        vm = model.at(dm, free, check.at(dm, free, q0).cases).v0
        np.testing.assert_allclose(S.J_neck[:, i], (vp - vm) / (2 * h), rtol=1e-4,
                                   atol=1e-4 * np.max(np.abs(S.J_neck[:, i])))
    ht = 1e-4
    vp = model.at(necks, {"press": {"T1": 0.86 + ht}},
                  check.at(necks, {"press": {"T1": 0.86 + ht}}, q0).cases).v0
    vm = model.at(necks, {"press": {"T1": 0.86 - ht}},
                  check.at(necks, {"press": {"T1": 0.86 - ht}}, q0).cases).v0
    np.testing.assert_allclose(S.J_free[:, 0], (vp - vm) / (2 * ht), rtol=1e-4,
                               atol=1e-4 * np.max(np.abs(S.J_free)))


def test_first_order_model_with_lift_off_matches_forward_prints_of_the_grasp(grasp):
    # the grasp's five contacts: a print may lift a segment off the sphere (its contact
    # force would turn negative); the first-order model solves that complementarity problem
    from modten_design.design.sensitivity import LinearModel, forward_errors
    from modten_design.design.yields import print_offsets

    task, d = grasp
    robot = task.robot.with_(stiffness_law=task.robot.law())
    pcs = [prepare_case(robot, c) for c in task.cases]
    bl = d.bend_limit
    check = ForwardCheck(robot, pcs, 0.5 * MM, 1 * DEG, bl)
    necks, free = d.necks, d.free_tensions
    base = check.at(necks, free)
    S = SensitivityModel(pcs, robot.law(), 0.5 * MM, 1 * DEG, bl).at(necks, free, base.cases)
    assert len(S.contacts) == 1 and np.all(S.contacts[0].lam0 > 0)
    off = print_offsets(10, 10, 0.1 * MM, seed=0)
    lin = LinearModel(S).errors(off)
    q0 = [r.shape for r in base.cases]
    fwd = np.array([forward_errors(check.at(necks + o, free, q0).cases, bl) for o in off])
    assert np.max(fwd[:, 0]) > 0.1 * MM       # prints do lose contacts
    np.testing.assert_allclose(lin[:, 0], fwd[:, 0], rtol=0.25, atol=0.03 * MM)
    # the bend beyond the limit to first order: within 0.2° (up to 2.5° beyond)
    np.testing.assert_allclose(lin[:, 1], fwd[:, 1], rtol=0.25, atol=0.2 * DEG)
