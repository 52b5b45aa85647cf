"""The whole robot: the frames are the physics model's, every coil's field at every sensor
agrees with the one-joint model, uncertainties propagate, the joint solve undoes crosstalk,
and the statics residual flags a shape the commanded tensions do not explain."""
from pathlib import Path

import numpy as np
import pytest

from modten_design.conventions import robot_frames
from modten_design.robot import load_robot
from modten_design.sensing import (Kinematics, Nuisances, PhysicsEstimator, SensingSpec,
                                   angles_of, chain_shape, coil_contributions, draw_units,
                                   joint_field, random_tilts)
from modten_design.sensing.chain import statics_residual
from modten_design.sensing.schedules import (estimate_schedule, own_coil_fields, schedule,
                                             schedule_period, simulate_schedule)

ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot(ROOT / "examples" / "modten10.toml")
SPEC = SensingSpec()
DEG = np.pi / 180


@pytest.fixture(scope="module")
def kin():
    return Kinematics(ROBOT)


def _poses(m, seed=0, bend=25 * DEG):
    rng = np.random.default_rng(seed)
    return np.stack([random_tilts(ROBOT.n_modules, bend, rng) for _ in range(m)])


def test_the_chain_is_the_physics_models(kin):
    q = _poses(3)
    th, la = angles_of(q)
    shape = chain_shape(kin, th, la)
    for k in range(3):
        f = robot_frames(ROBOT, th[k], la[k])
        np.testing.assert_allclose(shape.tip[k], f.tip, atol=1e-12)
        np.testing.assert_allclose(shape.pivots[k], f.pivots, atol=1e-12)


def test_each_coil_alone_is_the_one_joint_model(kin):
    units = draw_units(ROBOT.n_modules, Nuisances(), np.random.default_rng(1)).units
    q = _poses(4, seed=2)
    c = coil_contributions(kin, SPEC, units, q)
    for j in range(ROBOT.n_modules):
        np.testing.assert_allclose(c[:, j, j], joint_field(SPEC, q[:, j], units[j]),
                                   rtol=1e-10, atol=1e-16)
    # the own segment's coil: a few hundred µT, the same whatever the shape
    own = np.linalg.norm(c[:, 0, 1], axis=-1)
    assert np.all((own > 200e-6) & (own < 600e-6))
    np.testing.assert_allclose(c[0, :-1, 1:].diagonal(axis1=0, axis2=1),
                               c[1, :-1, 1:].diagonal(axis1=0, axis2=1), rtol=1e-10)


def test_the_tip_uncertainty_of_one_uncertain_joint(kin):
    n = ROBOT.n_modules
    th, la = np.zeros((1, n)), np.zeros((1, n))
    cov = np.zeros((1, n, 2, 2))
    s = 0.5 * DEG
    cov[0, 0] = np.eye(2) * s ** 2
    shape = chain_shape(kin, th, la, cov)
    lever = shape.tip[0, 2] - shape.pivots[0, 0, 2]
    assert shape.sigma[0, -1] == pytest.approx(np.sqrt(2) * s * lever, rel=1e-4)
    assert shape.sigma[0, 0] == pytest.approx(0.0, abs=1e-12)    # the joint's own pivot


@pytest.mark.parametrize("name", ["all-on", "staggered-2"])
def test_the_joint_solve_undoes_the_other_coils(kin, name):
    units = draw_units(ROBOT.n_modules, Nuisances(), np.random.default_rng(3)).units
    est = PhysicsEstimator(SPEC, {j + 1: u for j, u in enumerate(units)})
    q = _poses(3, seed=4)
    sched = schedule(name, ROBOT.n_modules)
    f = simulate_schedule(SPEC, units, kin, q, sched, noise=0.0)
    own = own_coil_fields(SPEC, units, kin, noise=0.0)
    qe, _ = estimate_schedule(est, kin, f, sched, own=own, iterations=6)
    assert np.abs(qe - q).max() < 0.01 * DEG                         # Gauss–Seidel, linear
    alone, _ = estimate_schedule(est, kin, f, sched, own=own, iterations=1)
    assert np.abs(alone - q).max() > 100 * np.abs(qe - q).max()     # crosstalk is real


def test_the_published_rate_and_faster_schedules():
    n = ROBOT.n_modules
    assert 1 / schedule_period(SPEC, schedule("one-at-a-time", n)) == pytest.approx(1.25)
    rates = {s: 1 / schedule_period(SPEC, schedule(s, n))
             for s in ("all-on", "staggered-2", "staggered-3")}
    assert all(r > 2.5 for r in rates.values())


def test_the_statics_residual_flags_an_unexplained_shape(kin):
    from modten_design.statics import solve_shapes
    cases = [{"T1": 0.5, "T2": 0.0, "T3": 0.0, "T4": 0.0}] * 2
    b = solve_shapes(ROBOT, cases, compiled=False)
    th, la = np.array(b.theta), np.array(b.lam)
    th[1, 6:] += 0.4                   # the tip section pushed aside: contact
    cov = np.broadcast_to(np.eye(2) * (0.3 * DEG) ** 2, (2, ROBOT.n_modules, 2, 2))
    res = statics_residual(ROBOT, chain_shape(kin, th, la, cov), cases)
    assert res.converged.all()
    assert res.tip_distance[0] < 1e-9 and not res.flagged[0]
    assert res.flagged[1] and res.z[1] > 3
