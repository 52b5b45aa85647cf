"""Estimators recover joint angles on simulated data within their stated accuracy."""
import numpy as np
import pytest

from modten_design.conventions import direction
from modten_design.errors import DataError
from modten_design.sensing import (Nuisances, PhysicsEstimator, SensingSpec, UnitCalibration,
                                   draw_units, fit_unit, joint_field,
                                   random_tilts, read_samples, simulate_rig, write_samples)
from modten_design.sensing.joint import angles_of

DEG = np.pi / 180
SPEC = SensingSpec()


def direction_error(th, la, th_true, la_true):
    d, e = direction(th, la), direction(th_true, la_true)
    return np.arccos(np.clip(np.sum(d * e, axis=-1), -1, 1))


def _rig_readings(tmp_path, units, joint, waypoints, seed, nuisances=Nuisances()):
    cols, truth = simulate_rig(SPEC, units, [joint], waypoints=waypoints, seed=seed,
                               nuisances=nuisances)
    order = np.lexsort((truth[:, 2], truth[:, 1], truth[:, 0]))
    path = write_samples(tmp_path / f"rig{seed}.csv", *cols)
    return read_samples(path), truth[order]


def test_the_physics_estimator_inverts_the_exact_model():
    rng = np.random.default_rng(0)
    q = random_tilts(200, 45 * DEG, rng)
    unit = UnitCalibration(gain=1.03, coil_tilt=np.array([0.02, -0.01]),
                           mount=np.array([0.01, 0.02, 0.0]))
    f = joint_field(SPEC, q, unit)
    est = PhysicsEstimator(SPEC, {3: unit}).estimate(f, np.full(200, 3))
    assert est.success.all()
    th, la = angles_of(q)
    assert direction_error(est.theta, est.lam, th, la).max() < 1e-7
    assert np.all(est.sigma > 0) and np.all(est.sigma < 1 * DEG)


def test_the_reported_uncertainty_matches_the_scatter():
    rng = np.random.default_rng(1)
    q = np.repeat(random_tilts(1, 20 * DEG, rng), 400, axis=0)
    noise = 0.1e-6
    f = joint_field(SPEC, q, UnitCalibration()) + rng.normal(0, noise, (400, 3))
    est = PhysicsEstimator(SPEC).estimate(f, np.ones(400, int))
    scatter = np.sqrt(np.mean(np.sum((est.q - q) ** 2, axis=1)))
    assert scatter == pytest.approx(np.median(est.sigma), rel=0.25)


def test_a_field_too_weak_for_the_model_is_refused():
    f = joint_field(SPEC, np.zeros((3, 2))) * np.array([[1.0], [0.05], [1.0]])
    with pytest.raises(DataError, match="reading 2: the debiased field is .* too weak"):
        PhysicsEstimator(SPEC).estimate(f, np.ones(3, int))


def test_calibration_from_a_short_wobble_gain_and_soft_iron(tmp_path):
    """Without tilts the fit recovers the gain and soft iron and the held-out angles."""
    nu = Nuisances(coil_tilt=0.0, mount=0.0, rest_tilt=0.0)
    units = draw_units(1, nu, np.random.default_rng(2))
    cal, _ = _rig_readings(tmp_path, units, 1, 20, seed=3, nuisances=nu)
    fit = fit_unit(SPEC, cal.field, cal.accel, cal.t)
    assert fit.success
    q = random_tilts(50, 30 * DEG, np.random.default_rng(5))
    b_fit, b_true = joint_field(SPEC, q, fit.unit), joint_field(SPEC, q, units.units[0])
    # the gain and the soft iron's trace are one factor: compare the fields they make
    assert np.abs(b_fit - b_true).max() < 0.01 * np.abs(b_true).max()
    test, truth = _rig_readings(tmp_path, units, 1, 60, seed=4, nuisances=nu)
    est = PhysicsEstimator(SPEC, {1: fit.unit}).estimate(test.field, test.joint)
    err = direction_error(est.theta, est.lam, truth[:, 3], truth[:, 4])
    nominal = PhysicsEstimator(SPEC).estimate(test.field, test.joint)
    err0 = direction_error(nominal.theta, nominal.lam, truth[:, 3], truth[:, 4])
    # the noise floor (the true unit) is ~0.3°; the rig's rest tilt and the coil's tilt
    # trade against each other a little (see calibrate's docstring)
    assert np.sqrt(np.mean(err ** 2)) < 0.8 * DEG < np.sqrt(np.mean(err0 ** 2))


@pytest.mark.slow
def test_calibration_with_every_nuisance(tmp_path):
    """Crooked boards, tilted coils, a tilted rig: ≤ 1° RMS on held-out poses (uncalibrated:
    several degrees); the board's turn about the axis stays at its prior (unobservable)."""
    units = draw_units(1, Nuisances(), np.random.default_rng(1))
    cal, _ = _rig_readings(tmp_path, units, 1, 60, seed=1)
    fit = fit_unit(SPEC, cal.field, cal.accel, cal.t)
    assert fit.success
    assert fit.sigma["mount_z"] > 0.8 * 2 * DEG          # the prior's 2°: not observed
    assert fit.sigma["mount_x"] < 0.7 * 5 * DEG          # the tilts are seen
    test, truth = _rig_readings(tmp_path, units, 1, 150, seed=7)
    est = PhysicsEstimator(SPEC, {1: fit.unit}).estimate(test.field, test.joint)
    err = direction_error(est.theta, est.lam, truth[:, 3], truth[:, 4])
    nominal = PhysicsEstimator(SPEC).estimate(test.field, test.joint)
    err0 = direction_error(nominal.theta, nominal.lam, truth[:, 3], truth[:, 4])
    assert np.sqrt(np.mean(err ** 2)) < 1 * DEG < 2 * DEG < np.sqrt(np.mean(err0 ** 2))


def test_a_tilted_rig_sees_the_boards_turn(tmp_path):
    """Upright, gravity lies along the coil's axis and a board's turn about its axis is
    invisible; on a rig tilted 60° the fit recovers it."""
    from dataclasses import replace
    units = draw_units(1, Nuisances(), np.random.default_rng(4))
    u = replace(units.units[0], mount=np.array([0.01, -0.02, 3 * DEG]))
    units = type(units)((u,), units.hard_iron)
    tilt = np.array([60 * DEG, 0.0])
    cols, _ = simulate_rig(SPEC, units, [1], waypoints=30, seed=5, rig_tilt=tilt)
    r = read_samples(write_samples(tmp_path / "rig.csv", *cols))
    fit = fit_unit(SPEC, r.field, r.accel, r.t, rig_tilt=tilt + u.rest_tilt)
    assert fit.success
    assert fit.sigma["mount_z"] < 0.3 * DEG
    assert abs(fit.unit.mount[2] - 3 * DEG) < 0.5 * DEG


def test_the_table_step_agrees_with_gauss_newton():
    rng = np.random.default_rng(6)
    q = random_tilts(100, 40 * DEG, rng)
    unit = UnitCalibration(gain=0.97, coil_tilt=np.array([0.01, 0.02]))
    f = joint_field(SPEC, q, unit) * 1.02 + rng.normal(0, 0.1e-6, (100, 3))
    est = PhysicsEstimator(SPEC, {2: unit})
    a = est.estimate(f, np.full(100, 2))
    b = est.estimate(f, np.full(100, 2), method="table")
    assert np.abs(a.q - b.q).max() < 0.02 * DEG
    np.testing.assert_allclose(b.sigma, a.sigma, rtol=0.05)
