"""Calibration: exact derivatives, recovery of hidden parameters from noisy synthetic
measurements (independent forward solves), identifiability, the CLI and its file."""
from __future__ import annotations

import math

import numpy as np
import pytest

from modten_design.cli import main
from modten_design.errors import ParameterError
from modten_design.calibration import (calibrate, expand_fit, load_measurements,
                                       measurements_to_toml, synthetic_measurements)
from modten_design.calibration.problem import CalibrationProblem
from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon, load_robot
from modten_design.units import DEG, MM

SIGMA = 0.5 * DEG           # joint-angle noise per tangent axis
MARKER_SD = 0.5 * MM


def five(gravity=(0.0, 0.0, 0.0)):
    """Two stiff and three soft joints (two sections), an antagonistic tendon pair."""
    stiff = Module(JointSpec(0.024, stiffness=0.2), SegmentSpec(0.035, 0.03, 0.016))
    soft = Module(JointSpec(0.024, stiffness=0.06), SegmentSpec(0.035, 0.03, 0.016))
    return Robot("five", (stiff, stiff, soft, soft, soft),
                 (Tendon("T1", 0.011, 0.0, 4), Tendon("T3", 0.011, math.pi, 4)),
                 gravity=gravity)


def within_two_se(cal, name, truth):
    v, s = cal.values[name], cal.std_errors[name]
    assert math.isfinite(s) and s > 0, (name, s)
    assert abs(v - truth) <= 2 * s, f"{name}: {v:.5g} ± {s:.3g}, truth {truth:.5g}"


def test_the_jacobian_is_exact_through_the_equilibrium():
    """∂r/∂θ from the implicit function against central differences of forward solves, for
    every kind of parameter at once (markers, angles, pulls from the motor's zero, friction
    sliding out, gravity through a base rotation)."""
    robot = five(gravity=(0.0, 0.0, -9.81))
    loads = [{"name": "a", "tensions": {"T1": 1.0}},
             {"name": "b", "pulls": {"T3": 3 * MM}, "pull_zero": "motor", "sliding": "out"}]
    ms = synthetic_measurements(robot, loads, angle_sd=SIGMA, markers=[(2, None), (4, None)],
                                marker_sd=MARKER_SD, seed=5)
    params = expand_fit(robot, ["section_scale", "friction", "tendon_zero", "base_rotation",
                                "tendon_radius_T1", "tendon_angle_T3", "mass_scale",
                                "tendon_compliance_T3"], pulled=["T3"])
    pb = CalibrationProblem(robot, ms, params)
    theta = np.array([p.start + 0.3 * p.typical for p in params])
    theta[[p.group for p in params].index("friction")] = 0.05
    r, J, _ = pb.residuals(theta)
    for j, p in enumerate(params):
        h = 1e-3 * p.typical
        tp, tm = theta.copy(), theta.copy()
        tp[j] += h
        tm[j] -= h
        fd = (pb.residuals(tp, jac=False)[0] - pb.residuals(tm, jac=False)[0]) / (2 * h)
        scale = max(np.abs(J[:, j]).max(), 1e-9)
        assert np.abs(fd - J[:, j]).max() < 1e-4 * scale, p.name


def test_the_parameter_map_is_the_vector_the_solver_uses():
    """p(θ) of the derivative system equals Model.params of the robot the forward solve is
    given (so the exact derivatives are derivatives of the solved equations)."""
    robot = five()
    ms = synthetic_measurements(robot, [{"name": "a", "tensions": {"T1": 1.0}}],
                                angle_sd=SIGMA)
    params = expand_fit(robot, ["section_scale", "tendon_radius", "tendon_angle",
                                "tendon_compliance"])
    pb = CalibrationProblem(robot, ms, params)
    theta = np.array([p.start + 0.7 * p.typical for p in params])
    p, _ = pb.pose_params(theta, 0)
    ref = pb.model.params(pb.robot_at(theta), tensions={"T1": 1.0}, gravity=np.zeros(3))
    assert np.allclose(p, ref, rtol=1e-12, atol=1e-15)


def test_recovers_a_law_scale_from_joint_angles():
    """(a) the material is 20 % softer than the law: one scale, joint angles at 3 levels
    (the robot's obstacle, away from the measured poses, stays in the calibrated robot)."""
    from modten_design.robot import Sphere
    robot = five().with_(obstacles=(Sphere((0.5, 0.0, 0.1), 0.05),))
    truth = robot.with_stiffnesses(robot.stiffnesses() * 0.8)
    loads = [{"name": f"T1 {t}", "tensions": {"T1": t}} for t in (0.5, 1.0, 1.5)]
    ms = synthetic_measurements(truth, loads, angle_sd=SIGMA, seed=11)
    cal = calibrate(robot, ms, ["stiffness_scale"])
    assert cal.success and cal.identifiable
    within_two_se(cal, "stiffness_scale", 0.8)
    assert cal.rmse_after.angle < cal.rmse_before.angle
    # the direction error of isotropic noise σ per axis has RMS √2 σ
    assert cal.cv.angle < 2.0 * math.sqrt(2) * SIGMA
    assert cal.chi2_reduced == pytest.approx(1.0, abs=0.6)
    assert np.allclose(cal.robot.stiffnesses(), robot.stiffnesses() *
                       cal.values["stiffness_scale"])
    assert cal.robot.obstacles == robot.obstacles


def test_the_nlp_method_reaches_the_implicit_optimum_and_recovers_a_law_scale():
    """The same weighted least squares solved two ways: eliminating the equilibria by forward
    solves (implicit function, Gauss–Newton) and with every pose's equilibrium as
    constraints of the shared EquilibriumNLP (IPOPT).  Section scales and μ from joint
    angles, tendons pulled in and released, one pose's marker through a prior on the mass:
    the optima agree to 1e-3 of a standard error (the trust region stops on its step size
    ~1e-4 s.e. from IPOPT's point, where the gradient is ~1e-9), and so do the statistics
    (the same Jacobian at the optimum); a law scale alone is recovered within two standard
    errors."""
    robot = five(gravity=(0.0, 0.0, -9.81))
    truth = robot.with_stiffnesses(robot.stiffnesses() * np.array([1.3, 1.3, 0.75, 0.75, 0.75]))
    loads = [{"name": f"T1 {t}", "tensions": {"T1": t}} for t in (0.5, 1.0, 1.5)] + \
        [{"name": "T3 out", "tensions": {"T3": 0.8}, "sliding": "out"}]
    ms = synthetic_measurements(truth, loads, angle_sd=SIGMA, markers=[(4, None)],
                                marker_sd=MARKER_SD, friction=0.1, seed=11)
    fit = ["section_scale", "friction", "mass_scale"]
    priors = {"mass_scale": (1.0, 0.1)}
    a = calibrate(robot, ms, fit, priors=priors, cv=False)
    b = calibrate(robot, ms, fit, priors=priors, cv=False, method="nlp")
    assert a.success and b.success, (a.message, b.message)
    assert "IPOPT" in b.message
    for name in a.names:
        assert abs(a.values[name] - b.values[name]) < 1e-3 * a.std_errors[name], name
        assert b.std_errors[name] == pytest.approx(a.std_errors[name], rel=1e-3)
    assert np.allclose(a.correlation, b.correlation, atol=1e-3)
    assert b.rmse_after.angle == pytest.approx(a.rmse_after.angle, rel=1e-4)
    assert b.chi2_reduced == pytest.approx(a.chi2_reduced, rel=1e-4)

    # (a) with the NLP: one law scale from joint angles at three levels, with CV
    soft = five().with_stiffnesses(five().stiffnesses() * 0.8)
    ms = synthetic_measurements(soft, [{"name": f"T1 {t}", "tensions": {"T1": t}}
                                       for t in (0.5, 1.0, 1.5)], angle_sd=SIGMA, seed=11)
    cal = calibrate(five(), ms, ["stiffness_scale"], method="nlp")
    assert cal.success and cal.identifiable
    within_two_se(cal, "stiffness_scale", 0.8)
    assert cal.cv.angle < 2.0 * math.sqrt(2) * SIGMA


def test_an_unknown_method_is_refused():
    ms = synthetic_measurements(five(), [{"name": "a", "tensions": {"T1": 1.0}}],
                                angle_sd=SIGMA)
    with pytest.raises(ParameterError, match="method must be one of 'implicit', 'nlp'"):
        calibrate(five(), ms, ["stiffness_scale"], method="ipopt")


def test_recovers_section_scales_and_friction_at_several_tension_levels():
    """(b) two section scales and capstan μ from joint angles, tendons pulled in and
    released (friction acts the other way), four tension levels."""
    robot = five()
    scales = np.array([1.3, 1.3, 0.75, 0.75, 0.75])
    truth = robot.with_stiffnesses(robot.stiffnesses() * scales)
    loads = [{"name": f"T1 {t} in", "tensions": {"T1": t}} for t in (0.5, 1.0, 1.5, 2.0)] + \
        [{"name": f"T3 {t} out", "tensions": {"T3": t}, "sliding": "out"} for t in (0.8, 1.6)]
    ms = synthetic_measurements(truth, loads, angle_sd=SIGMA, friction=0.12, seed=21)
    cal = calibrate(robot, ms, ["section_scale", "friction"])
    assert cal.success and cal.identifiable, cal.warnings
    within_two_se(cal, "section_scale_1", 1.3)
    within_two_se(cal, "section_scale_2", 0.75)
    within_two_se(cal, "friction", 0.12)
    assert cal.cv.angle < 2.0 * math.sqrt(2) * SIGMA
    assert np.all(np.abs(np.diag(cal.correlation)) == 1.0)


def test_recovers_tendon_zero_offsets_from_markers_under_pulls():
    """(c) the motors' zeros are not the tendons' taut lengths: offsets from two markers
    per pose under pulls of both tendons."""
    robot = five()
    zero = {"T1": 1.2 * MM, "T3": -0.8 * MM}
    loads = [{"name": f"T1 {p} mm", "pulls": {"T1": p * MM}, "pull_zero": "motor"}
             for p in (3.0, 4.5, 6.0)] + \
        [{"name": f"T3 {p} mm", "pulls": {"T3": p * MM}, "pull_zero": "motor"}
         for p in (3.0, 5.0)]
    ms = synthetic_measurements(robot, loads, markers=[(2, None), (4, None)],
                                marker_sd=MARKER_SD, tendon_zero=zero, seed=5)
    cal = calibrate(robot, ms, ["tendon_zero"])
    assert cal.success and cal.identifiable
    within_two_se(cal, "tendon_zero_T1", zero["T1"])
    within_two_se(cal, "tendon_zero_T3", zero["T3"])
    # a marker's distance error under isotropic noise σ per axis has RMS √3 σ
    assert cal.cv.position < 2.0 * math.sqrt(3) * MARKER_SD
    assert cal.rmse_after.position < 0.2 * cal.rmse_before.position


def test_recovers_the_necks_as_printed():
    """Necks printed up to 0.1 mm off, seen through the stiffness law k(d)."""
    mods = tuple(Module(JointSpec(0.024, neck_diameter=d * MM), SegmentSpec(0.035, 0.03, 0.016))
                 for d in (6.0, 6.0, 4.0, 4.0, 4.0))
    robot = Robot("five-necks", mods, five().tendons, gravity=(0, 0, 0))
    printed = np.array([6.1, 5.9, 3.9, 4.1, 4.05]) * MM
    loads = [{"name": f"T1 {t}", "tensions": {"T1": t}} for t in (0.5, 1.0, 1.5)]
    ms = synthetic_measurements(robot.with_necks(printed), loads, angle_sd=SIGMA, seed=12)
    cal = calibrate(robot, ms, ["neck"], cv=False)
    assert cal.success and cal.identifiable
    for i, d in enumerate(printed):
        within_two_se(cal, f"neck_{i + 1}", d)
    fitted = np.array([cal.values[f"neck_{i + 1}"] for i in range(5)])
    assert np.allclose(cal.robot.stiffnesses(), robot.law().stiffness(fitted))
    assert np.allclose([m.joint.neck_diameter for m in cal.robot.modules], fitted)


def test_recovers_a_mounting_error_from_markers_under_gravity():
    """A base tilted by (1.5°, −2°, 3°) on a hanging robot: the markers are seen through the
    rotation and gravity acts along Rᵀg; fitted with the stiffness scale."""
    robot = five(gravity=(0.0, 0.0, 9.81))
    tilt = np.array([1.5, -2.0, 3.0]) * DEG
    loads = [{"name": f"T1 {t}", "tensions": {"T1": t}} for t in (0.5, 1.0)] + \
        [{"name": "T3", "tensions": {"T3": 0.8}}]
    ms = synthetic_measurements(robot, loads, markers=[(2, None), (4, None)],
                                marker_sd=MARKER_SD, base_rotation=tilt, seed=9)
    cal = calibrate(robot, ms, ["base_rotation", "stiffness_scale"])
    assert cal.success and cal.identifiable
    for axis, v in zip("xyz", tilt):
        within_two_se(cal, f"base_rotation_{axis}", v)
    within_two_se(cal, "stiffness_scale", 1.0)
    assert cal.cv.position < 2.0 * math.sqrt(3) * MARKER_SD
    assert np.allclose(cal.base_rotation @ cal.base_rotation.T, np.eye(3))


def test_standard_errors_match_the_scatter_over_noise_draws():
    """Over 16 noise draws the errors (fitted − hidden) / standard error of two section scales
    have mean ≈ 0 and spread ≈ 1: the uncertainty is neither over- nor under-confident (a
    mean of 16 standard normals has sd 0.25, the sd of 16 draws about 0.18)."""
    robot = five()
    truth = robot.with_stiffnesses(robot.stiffnesses() * np.array([1.2, 1.2, 0.8, 0.8, 0.8]))
    loads = [{"name": "a", "tensions": {"T1": 1.0}}, {"name": "b", "tensions": {"T3": 0.6}}]
    z = []
    for seed in range(100, 116):
        ms = synthetic_measurements(truth, loads, angle_sd=SIGMA, seed=seed)
        cal = calibrate(robot, ms, ["section_scale"], cv=False)
        z.append([(cal.values["section_scale_1"] - 1.2) / cal.std_errors["section_scale_1"],
                  (cal.values["section_scale_2"] - 0.8) / cal.std_errors["section_scale_2"]])
    z = np.array(z)
    assert np.all(np.abs(z.mean(axis=0)) < 0.8), z.mean(axis=0)
    assert np.all((z.std(axis=0) > 0.5) & (z.std(axis=0) < 1.6)), z.std(axis=0)


def test_noise_free_data_are_fitted_exactly():
    robot = five()
    truth = robot.with_stiffnesses(robot.stiffnesses() * 0.9)
    ms = synthetic_measurements(truth, [{"name": "a", "tensions": {"T1": 1.0}},
                                        {"name": "b", "tensions": {"T3": 0.7}}],
                                angle_sd=0.0, seed=1)
    # σ = 0 in the file would be refused; state 1e-3° so the residuals are weighted
    ms = load_measurements_from_text(measurements_to_toml(ms).replace(
        "angle_sd_deg = 0.0", "angle_sd_deg = 0.001"), robot)
    cal = calibrate(robot, ms, ["stiffness_scale"], cv=False)
    assert cal.values["stiffness_scale"] == pytest.approx(0.9, rel=1e-4)
    assert cal.rmse_after.angle < 1e-4 * DEG


def load_measurements_from_text(text, robot, tmp=None):
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "m.toml"
        p.write_text(text)
        return load_measurements(p, robot)


def test_an_unidentifiable_request_names_the_parameters_and_writes_no_file(tmp_path, capsys):
    """Per-joint stiffness from one tip marker of one pose: 3 numbers for 5 parameters."""
    robot = five()
    truth = robot.with_stiffnesses(robot.stiffnesses() * 0.8)
    ms = synthetic_measurements(truth, [{"name": "one", "tensions": {"T1": 1.0}}],
                                markers=[(4, None)], marker_sd=MARKER_SD, seed=3)
    cal = calibrate(robot, ms, ["joint_scale"], cv=False)
    assert not cal.identifiable
    text = " ".join(cal.warnings)
    for j in range(1, 6):
        assert f"joint_scale_{j}" in text
    assert any(math.isinf(s) for s in cal.std_errors.values())
    assert "not identifiable" in repr(cal)

    from modten_design.robot import save_robot
    rpath = save_robot(robot, tmp_path / "five.toml")
    mpath = tmp_path / "m.toml"
    mpath.write_text(measurements_to_toml(ms))
    out = tmp_path / "calibrated.toml"
    status = main(["calibrate", str(rpath), str(mpath), "--fit", "joint_scale", "--no-cv",
                   "-o", str(out)])
    printed = capsys.readouterr().out
    assert status == 1 and not out.exists()
    assert "NOT IDENTIFIABLE" in printed and "joint_scale_3" in printed
    assert "not written" in printed
    status = main(["calibrate", str(rpath), str(mpath), "--fit", "joint_scale", "--no-cv",
                   "-o", str(out), "--force-unidentifiable"])
    assert status == 1 and out.exists()
    assert "identifiable = false" in out.read_text()


def test_confounded_and_idle_parameters_are_reported():
    """Tendon radius and stiffness scale act almost only through their ratio under force
    control (a moment arm against a stiffness): identifiable, but a correlation warning and
    large standard errors; mass without gravity has no effect at all: not identifiable."""
    robot = five()
    truth = robot.with_stiffnesses(robot.stiffnesses() * 0.8)
    loads = [{"name": f"T1 {t}", "tensions": {"T1": t}} for t in (0.5, 1.0, 1.5)]
    ms = synthetic_measurements(truth, loads, angle_sd=SIGMA, seed=11)
    cal = calibrate(robot, ms, ["stiffness_scale", "tendon_radius_T1"], cv=False)
    assert any("strongly correlated" in w and "tendon_radius_T1" in w for w in cal.warnings)
    assert abs(cal.correlation[0, 1]) > 0.99
    assert cal.std_errors["stiffness_scale"] > 0.05        # ~10x the single-parameter fit
    cal = calibrate(robot, ms, ["stiffness_scale", "mass_scale"], cv=False)
    assert not cal.identifiable
    assert any("do not depend on mass_scale" in w for w in cal.warnings)
    assert math.isinf(cal.std_errors["mass_scale"])
    assert math.isfinite(cal.std_errors["stiffness_scale"])


def test_a_prior_bounds_what_the_data_do_not_determine():
    """With a Gaussian prior the idle mass scale is determined by the prior alone (its
    standard error is the prior's), and the data still fix the stiffness."""
    robot = five()
    truth = robot.with_stiffnesses(robot.stiffnesses() * 0.8)
    ms = synthetic_measurements(truth, [{"name": "a", "tensions": {"T1": 1.0}}],
                                angle_sd=SIGMA, seed=2)
    cal = calibrate(robot, ms, ["stiffness_scale", "mass_scale"],
                    priors={"mass_scale": (1.1, 0.05)}, cv=False)
    assert cal.identifiable
    assert cal.values["mass_scale"] == pytest.approx(1.1, abs=1e-6)
    assert cal.std_errors["mass_scale"] == pytest.approx(0.05, rel=0.3)
    within_two_se(cal, "stiffness_scale", 0.8)


def test_the_calibrated_robot_file_records_the_fit_and_loads_back(tmp_path, capsys):
    import json
    robot = five()
    truth = robot.with_stiffnesses(robot.stiffnesses() * 0.8)
    ms = synthetic_measurements(truth, [{"name": f"T1 {t}", "tensions": {"T1": t}}
                                        for t in (0.6, 1.2)], angle_sd=SIGMA, seed=4)
    from modten_design.robot import save_robot
    rpath = save_robot(robot, tmp_path / "five.toml")
    mpath = tmp_path / "m.toml"
    mpath.write_text(measurements_to_toml(ms))
    out, plot = tmp_path / "cal.toml", tmp_path / "fit.png"
    status = main(["calibrate", str(rpath), str(mpath), "--fit", "stiffness_scale", "-o",
                   str(out), "--plot", str(plot), "--json"])
    d = json.loads(capsys.readouterr().out)
    assert status == 0 and d["identifiable"] and d["names"] == ["stiffness_scale"]
    s = d["parameters"][0]["value"]
    back = load_robot(out)
    assert np.allclose(back.stiffnesses(), robot.stiffnesses() * s, rtol=1e-9)
    text = out.read_text()
    assert "[calibration]" in text and str(mpath) in text and "stiffness_scale_sd" in text
    assert plot.stat().st_size > 10_000
    # output paths are checked before the work: an existing file stops it at once
    status = main(["calibrate", str(rpath), str(mpath), "--fit", "stiffness_scale", "-o",
                   str(out)])
    assert status == 2 and "exists" in capsys.readouterr().err


def test_bad_fit_requests_name_the_known_parameters():
    robot = five()
    with pytest.raises(ParameterError, match="unknown parameter 'stifness_scale'.*did you "
                                             "mean 'stiffness_scale'"):
        expand_fit(robot, ["stifness_scale"])
    with pytest.raises(ParameterError, match="given by its stiffness"):
        expand_fit(robot, ["neck"])
    with pytest.raises(ParameterError, match="pull_zero"):
        expand_fit(robot, ["tendon_zero"])
    with pytest.raises(ParameterError, match="outside its bounds"):
        expand_fit(robot, ["friction"], start={"friction": 2.0})
