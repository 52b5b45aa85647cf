"""Calibrating a servo-driven robot of the kind users bring: 3 sections, 9 signed
displacement-controlled tendons with pretension and compliance, a mocap frame that is not
the robot's, a marker on a stalk (modten_design.calibration.servo).

The hidden truth is recovered within its standard errors; the gauge (a section's common
tendon zero = its pretension) is named and pinned, and is exactly a gauge of the physics;
the written robot file alone reproduces the fit's predictions to 1e-6 mm for every fit
family; held-out validation and ``modten predict`` agree.  Tests use 3 modules per section
(the same structure, quick); the 30-module robot is in a ``slow`` test and the benchmark.
"""
from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from modten_design.calibration import (calibrate, measurements_to_toml, predict,
                                       servo_measurements, servo_robot)
from modten_design.calibration.servo import SERVO_PRETENSION, SERVO_STIFFNESS, SERVO_TRUTH
from modten_design.cli import main
from modten_design.errors import ParameterError
from modten_design.robot import load_robot, save_robot
from modten_design.statics import solve_shape, solve_shapes
from modten_design.units import DEG, MM

FIT = "section_scale,tendon_zero,base_frame,marker_offset"
#: the quick robot (3 modules per section) knows its marker: with 9 joints the marker's
#: sideways offset and the tendon zeros are too alike for the condition limit
FIT_SMALL = "section_scale,tendon_zero,base_frame"


def truth_values(names):
    t = SERVO_TRUTH
    out = {f"section_scale_{s + 1}": v for s, v in enumerate(t["section_scale"])}
    out.update({f"tendon_zero_T{j + 1}": v * MM for j, v in enumerate(t["tendon_zero_mm"])})
    out.update({f"base_translation_{a}": v * MM for a, v in zip("xyz",
                                                              t["base_translation_mm"])})
    out.update({f"base_rotation_{a}": v * DEG for a, v in zip("xyz", t["base_rotation_deg"])})
    out.update({f"marker_offset_tip_{a}": v * MM for a, v in zip("xyz",
                                                               t["marker_offset_mm"])})
    return {n: out[n] for n in names}


@pytest.fixture(scope="module")
def small():
    truth = servo_robot(truth=True, per_section=3)
    nominal = servo_robot(per_section=3).with_(markers=truth.markers)
    return nominal, truth, servo_measurements(truth, 100, seed=3), \
        servo_measurements(truth, 40, seed=1003, name="val")


@pytest.fixture(scope="module")
def fitted(small):
    nominal, truth, train, val = small
    # on the compiled library (1 s warm; the suite's "auto" is casadi's virtual machine, 5 s):
    # the same fit, test_the_compiled_fit_is_the_virtual_machines
    return calibrate(nominal, train, FIT_SMALL, cv=2, validate=val, compiled=True)


def test_the_compiled_fit_is_the_virtual_machines(small):
    """The fit on the compiled library is the one on casadi's virtual machine (the same
    iterates to rounding), so a test may run either."""
    nominal, _, train, _ = small
    ms = train.subset(range(20))
    vm, comp = (calibrate(nominal, ms, FIT_SMALL, cv=False, max_nfev=3, compiled=c)
                for c in (False, True))
    assert vm.nfev == comp.nfev == 3 and list(vm.values) == list(comp.values)
    assert vm.rmse_after.position < 0.5 * vm.rmse_before.position     # it fitted
    assert comp.rmse_after.position == pytest.approx(vm.rmse_after.position, rel=1e-9)
    for name, v in vm.values.items():
        assert comp.values[name] == pytest.approx(v, rel=1e-9, abs=1e-12), name
        assert comp.std_errors[name] == pytest.approx(vm.std_errors[name], rel=1e-6), name


def test_the_fit_recovers_the_truth_within_its_standard_errors(fitted):
    cal = fitted
    assert cal.success and cal.identifiable
    for name, truth in truth_values(cal.names).items():
        v, s = cal.values[name], cal.std_errors[name]
        assert math.isfinite(s) and s > 0, name
        assert abs(v - truth) <= 3 * s, f"{name}: {v:.5g} ± {s:.3g}, truth {truth:.5g}"
    # the residuals are the noise (0.5 mm per axis: 0.87 mm in 3-D), before and after
    assert cal.rmse_before.position > 10 * MM
    assert cal.rmse_after.position < 1.1 * math.sqrt(3) * 0.5 * MM
    assert cal.cv.position < 1.25 * math.sqrt(3) * 0.5 * MM and cal.cv_folds == 2
    v = cal.validation.rmse
    assert v.position < 1.25 * math.sqrt(3) * 0.5 * MM and v.aligned <= v.position


def test_the_gauges_are_named_and_pinned(fitted):
    names = [g.name for g in fitted.gauges]
    assert names == [f"common zero of tendons T{3 * s + 1}–T{3 * s + 3} = pretension of "
                     f"section {s + 1}" for s in range(3)]
    for s in range(3):          # held at the file's zeros (0): the truth's section means
        z = [fitted.values[f"tendon_zero_T{3 * s + j + 1}"] for j in range(3)]
        assert abs(np.mean(z)) < 1e-8
    assert any(w.startswith("gauge: common zero of tendons T1–T3") for w in fitted.warnings)


def test_the_common_zero_of_a_section_is_exactly_its_pretension(small):
    """The physics behind the gauge: shifting a section's three zeros by δ and raising its
    tendons' pretension by k δ leaves every shape unchanged (pull-in from taut
    u − zero + T0/k)."""
    _, truth, train, _ = small
    d = 1.5 * MM
    shifted = truth.with_(tendons=tuple(
        replace(t, zero=t.zero + d, pretension=t.pretension + SERVO_STIFFNESS / MM * d)
        if t.end_module == 2 else t for t in truth.tendons))
    cases = [{"pulls": dict(p.pulls)} for p in train.poses[:12]]
    a = solve_shapes(truth, cases, contact=False, planar=False)
    b = solve_shapes(shifted, cases, contact=False, planar=False)
    np.testing.assert_allclose(a.tip, b.tip, atol=1e-10)
    # but a common zero alone is not a gauge of the shape at all: it moves the tip a little
    alone = truth.with_(tendons=tuple(replace(t, zero=t.zero + d) if t.end_module == 2
                                      else t for t in truth.tendons))
    c = solve_shapes(alone, cases, contact=False, planar=False)
    assert np.abs(c.tip - a.tip).max() > 1e-6


def test_a_prior_moves_a_gauge_out_of_the_pins(small):
    nominal, _, train, _ = small
    cal = calibrate(nominal, train.subset(range(40)), FIT_SMALL, cv=False,
                    priors={"tendon_zero_T1": (0.6 * MM, 0.05 * MM)}, max_nfev=4)
    names = [g.name for g in cal.gauges]
    assert not any("T1" in n for n in names)
    assert any("T4–T6" in n for n in names) and any("T7–T9" in n for n in names)


FAMILIES = [("section_scale", "tendon_zero", "base_frame", "marker_offset"),
            ("stiffness_scale", "pretension", "tendon_compliance", "mass_scale"),
            ("joint_scale", "tendon_radius", "tendon_angle", "base_rotation"),
            ("section_scale", "friction", "base_translation", "rest_curvature")]
#: families the servo robot cannot take, each with the test that writes and reads it back
ELSEWHERE = {"neck": "test_a_fitted_neck_is_written_and_read_back"}


def test_the_round_trip_covers_every_fit_family():
    """Every family the code knows (params.FIT_GROUPS, aliases expanded) is in a round trip:
    a new family without one fails here."""
    from modten_design.calibration.params import ALIASES, FIT_GROUPS
    covered = {g for fam in FAMILIES for f in fam for g in ALIASES.get(f, (f,))}
    assert covered | set(ELSEWHERE) == set(FIT_GROUPS)
    assert not covered & set(ELSEWHERE)
    assert all(name in globals() for name in ELSEWHERE.values())


def _sliding_mixed(ms):
    """Every other pose slid out (capstan friction acts the other way there)."""
    return replace(ms, poses=tuple(replace(p, sliding="out") if k % 2 else p
                                   for k, p in enumerate(ms.poses)))


def assert_the_file_reproduces(cal, ms, path):
    """solve_shape on the file read back (its base frame, markers, μ with each pose's
    sliding) gives the fit's own marker predictions to 1e-6 mm; predict() on it the fit's
    RMSE.  Returns the robot read back."""
    back = load_robot(path)
    R, t = back.base_pose()
    poses = {p.name: p for p in ms.poses}
    assert len(cal.fitted.rows) == sum(len(p.markers) for p in ms.poses)
    for name, key, measured, err in cal.fitted.rows:
        pose, site = poses[name], back.marker(key)
        s = solve_shape(back, tensions=dict(pose.tensions) or None,
                        pulls=dict(pose.pulls) or None, sliding=pose.sliding, contact=False,
                        planar=False, tol=1e-13)
        F = s.frames[site.module]
        x = R @ (F[:3, 3] + F[:3, :3] @ np.asarray(site.offset)) + t
        np.testing.assert_allclose(x, measured + err, atol=1e-9, rtol=0)   # 1e-6 mm
    assert predict(back, ms).rmse.position == pytest.approx(cal.rmse_after.position,
                                                             rel=1e-6)
    return back


@pytest.mark.parametrize("families", FAMILIES, ids=["+".join(f) for f in FAMILIES])
def test_the_written_robot_file_alone_reproduces_the_fit(small, tmp_path, families):
    """Every fitted value lands in the robot file: solve_shape on the file read back, its
    base frame and marker offset, give the fit's own predictions to 1e-6 mm."""
    from modten_design.calibration import write_calibrated_robot
    nominal, _, train, _ = small
    ms = _sliding_mixed(train.subset(range(8)))
    cal = calibrate(nominal, ms, list(families), cv=False, max_nfev=3)
    back = assert_the_file_reproduces(cal, ms, write_calibrated_robot(cal, tmp_path / "c.toml"))
    if "rest_curvature" in families:    # the file's joints carry the fitted rest angles
        for s in range(3):
            for i in range(3 * s, 3 * s + 3):
                assert back.modules[i].joint.rest_angle == pytest.approx(
                    (cal.values[f"rest_curvature_{s + 1}_x"],
                     cal.values[f"rest_curvature_{s + 1}_y"]), rel=1e-5, abs=1e-12)
        straight = back.with_(modules=tuple(replace(m, joint=replace(m.joint,
                                                                     rest_angle=(0.0, 0.0)))
                                            for m in back.modules))
        assert predict(straight, ms).rmse.position != pytest.approx(
            cal.rmse_after.position, rel=1e-6)
    if "friction" in families:      # the fitted μ is the file's, and it matters
        mu = cal.values["friction"]
        assert mu > 1e-4 and all(t.friction == pytest.approx(mu, rel=1e-5)
                                 for t in back.tendons)
        frictionless = back.with_(tendons=tuple(replace(t, friction=0.0)
                                                for t in back.tendons))
        assert predict(frictionless, ms).rmse.position != pytest.approx(
            cal.rmse_after.position, rel=1e-6)


def test_a_fitted_neck_is_written_and_read_back(tmp_path):
    """The neck family (joints given by a neck diameter and the stiffness law): the file's
    joints carry the fitted stiffness and neck, and reproduce the fit (force control)."""
    from modten_design.calibration import synthetic_measurements, write_calibrated_robot
    from modten_design.resources import bundled_path
    from modten_design.robot import MarkerSite, save_robot
    robot = load_robot(bundled_path("examples") / "modten10.toml")
    loads = [{"name": f"T1 {t} N", "tensions": {"T1": t}} for t in (0.2, 0.5)]
    loads += [{"name": "T3 0.4 N out", "tensions": {"T3": 0.4}, "sliding": "out"}]
    ms = synthetic_measurements(robot, loads, markers=[(9, None), (4, None)],
                                marker_sd=0.5 * MM, seed=2)
    cal = calibrate(robot, ms, ["neck_3", "neck_7"], cv=False, max_nfev=3)
    path = write_calibrated_robot(cal, tmp_path / "c.toml")
    back = load_robot(path)
    for i in (2, 6):
        assert back.modules[i].joint.neck_diameter == pytest.approx(
            cal.values[f"neck_{i + 1}"], rel=1e-5)
    # the markers sat on top faces (no [[marker]] in the file): the same sites added
    sites = tuple(MarkerSite(f"module{i + 1}", i, (0.0, 0.0, robot.modules[i].segment.length))
                  for i in (9, 4))
    assert_the_file_reproduces(cal, ms, save_robot(back.with_(markers=sites),
                                                   tmp_path / "sites.toml"))


def test_signed_commands_in_a_measurement_file_and_the_cli(small, tmp_path, capsys):
    nominal, _, train, val = small
    r = save_robot(nominal, tmp_path / "robot.toml")
    m = tmp_path / "train.toml"
    m.write_text(measurements_to_toml(train.subset(range(30))))
    v = tmp_path / "val.toml"
    v.write_text(measurements_to_toml(val.subset(range(10))))
    assert "-" in m.read_text().split("pulls_mm")[1][:200]       # releases are written
    out, csv, png = tmp_path / "cal.toml", tmp_path / "val.csv", tmp_path / "val.png"
    assert main(["calibrate", str(r), str(m), "--fit", FIT_SMALL, "--cv", "2", "--validate", str(v),
                 "--csv", str(csv), "--plot", str(png), "-o", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["gauges"]) == 3 and d["cv_folds"] == 2
    assert d["validation"]["rmse_mm"] < 1.5
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("pose,marker,measured_x_mm") and len(rows) == 11
    assert png.stat().st_size > 10_000
    assert main(["predict", str(out), str(v), "--json"]) == 0
    p = json.loads(capsys.readouterr().out)
    assert p["rmse_mm"] == pytest.approx(d["validation"]["rmse_mm"], rel=1e-6)
    assert p["rmse_aligned_mm"] <= p["rmse_mm"]
    assert main(["predict", str(out), str(v)]) == 0
    assert "after removing each marker's mean offset" in capsys.readouterr().out


@pytest.mark.parametrize("argv, match", [
    (["--prior", "tendon_zero_T1=0"], "--prior expects NAME=MEAN,SD"),
    (["--prior", "tendon_zeroo_T1=0,1"], "unknown parameter"),
    (["--prior", "section_scale_1=1,-1"], "sd > 0"),
    (["--prior", "tendon_zero_T1=0,1"], "not fitted"),
    (["--cv", "3", "--no-cv"], "--cv K or --no-cv"),
])
def test_bad_calibrate_options_are_one_line_and_exit_2(small, tmp_path, capsys, argv, match):
    nominal, _, train, _ = small
    r = save_robot(nominal, tmp_path / "robot.toml")
    m = tmp_path / "train.toml"
    m.write_text(measurements_to_toml(train.subset(range(4))))
    assert main(["calibrate", str(r), str(m), "--fit", "section_scale"] + argv) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


def test_bad_library_arguments_name_them(small):
    nominal, _, train, _ = small
    ms = train.subset(range(4))
    for kw, match in ((dict(cv=1), "cv must be"), (dict(loss="cauchy"), "loss must be"),
                      (dict(gauges="ignore"), "gauges must be"),
                      (dict(progress="yes"), "progress must be")):
        with pytest.raises(ParameterError, match=match):
            calibrate(nominal, ms, "section_scale", **kw)
    with pytest.raises(ParameterError, match="method='nlp'"):
        calibrate(nominal, ms, "base_frame", method="nlp")
    with pytest.raises(ParameterError, match="pretension"):
        calibrate(nominal.with_(tendons=tuple(replace(t, stiffness=None, pretension=0.0)
                                              for t in nominal.tendons)), ms, "pretension")


def test_huber_loss_forgives_mocap_glitches(small):
    nominal, truth, _, _ = small
    ms = servo_measurements(truth, 60, seed=5, outlier_fraction=0.1)
    fit = "section_scale,base_frame"
    plain = calibrate(nominal, ms, fit, cv=False)
    robust = calibrate(nominal, ms, fit, cv=False, loss="huber")
    err = lambda c: max(abs(c.values[f"section_scale_{s + 1}"]  # noqa: E731
                            - SERVO_TRUTH["section_scale"][s]) for s in range(3))
    assert err(robust) < err(plain)


@pytest.mark.slow
def test_the_30_module_robot_recovers_its_truth():
    nominal, truth = servo_robot(), servo_robot(truth=True)
    cal = calibrate(nominal, servo_measurements(truth, 200, seed=0), FIT, cv=False)
    assert cal.identifiable and len(cal.gauges) == 3
    for name, t in truth_values(cal.names).items():
        assert abs(cal.values[name] - t) <= 3 * cal.std_errors[name], name
    assert SERVO_PRETENSION > 0


def test_priors_in_the_set_file(small, tmp_path):
    from modten_design.calibration import load_measurements
    nominal, _, train, _ = small
    text = measurements_to_toml(train.subset(range(40)))
    head, rest = text.split("\n[[pose]]", 1)
    rest = "[[pose]]" + rest
    path = tmp_path / "m.toml"
    path.write_text(head + "\n[priors]\ntendon_zero_T1 = [0.6, 0.05]   # mm\n" + rest)
    ms = load_measurements(path, nominal)
    assert ms.priors == {"tendon_zero_T1": (0.6, 0.05)}
    cal = calibrate(nominal, ms, FIT_SMALL, cv=False, max_nfev=4)
    assert cal.parameters[3].prior == pytest.approx((0.6 * MM, 0.05 * MM))
    assert not any("T1" in g.name for g in cal.gauges)
    path.write_text(head + "\n[priors]\ntendon_zero_T1 = [0.6, 0.0]\n" + rest)
    with pytest.raises(ParameterError, match=r"tendon_zero_T1 in \[priors\].*sd > 0"):
        load_measurements(path)
    path.write_text(head + "\n[priors]\ntendon_zeroo_T1 = [0.6, 1.0]\n" + rest)
    with pytest.raises(ParameterError, match="unknown parameter 'tendon_zeroo_T1'"):
        calibrate(nominal, load_measurements(path), FIT_SMALL, cv=False)


def test_an_interrupted_calibration_writes_nothing(small, tmp_path, monkeypatch, capsys):
    """Ctrl-C in the middle of the fit (here: at the optimiser's third evaluation) ends the
    command with 130 and no calibrated file, CSV or plot."""
    from modten_design.calibration import engine
    nominal, _, train, val = small
    r = save_robot(nominal, tmp_path / "robot.toml")
    m = tmp_path / "train.toml"
    m.write_text(measurements_to_toml(train.subset(range(12))))
    calls = {"n": 0}
    real = engine.BatchProblem.evaluate

    def interrupted(self, theta, **kw):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(self, theta, **kw)
    monkeypatch.setattr(engine.BatchProblem, "evaluate", interrupted)
    out, csv = tmp_path / "cal.toml", tmp_path / "fit.csv"
    assert main(["calibrate", str(r), str(m), "--fit", FIT_SMALL, "--no-cv", "-o", str(out),
                 "--csv", str(csv)]) == 130
    assert "interrupted; nothing written" in capsys.readouterr().err
    assert not out.exists() and not csv.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.toml", "train.toml"]


def test_the_batched_jacobian_is_exact(small):
    """The batched residuals and Jacobian (engine: ∂E/∂θ through one compiled Function, one
    batched solve) against the per-pose path (problem: ∂E/∂p ∂p/∂θ per pose) and against
    central differences of the batched residuals (signed pulls, slack-free, base frame and
    marker offset included)."""
    from modten_design.calibration import expand_fit
    from modten_design.calibration.engine import BatchProblem
    from modten_design.calibration.problem import CalibrationProblem
    nominal, _, train, _ = small
    ms = train.subset(range(6))
    markers = {"tip": (nominal.markers[0].module, np.asarray(nominal.markers[0].offset))}
    params = expand_fit(nominal, FIT, pulled=nominal.tendon_names, markers=markers)
    th = np.array([p.start for p in params])
    th[0] *= 1.05
    th[4] += 0.3 * MM
    bp = BatchProblem(nominal, ms, params)
    r, J, _, _ = bp.evaluate(th)
    sub = [p for p in params if p.group not in ("base_translation", "marker_offset")]
    cols = [j for j, p in enumerate(params) if p in sub]
    r2, J2, _ = CalibrationProblem(nominal, ms, sub).residuals(th[cols], priors=False)
    rb, Jb, _, _ = BatchProblem(nominal, ms, sub).evaluate(th[cols])
    np.testing.assert_allclose(rb, r2, atol=1e-9)
    np.testing.assert_allclose(Jb, J2, atol=1e-8 * np.abs(J2).max())
    for j in (0, 4, len(params) - 7, len(params) - 1):   # scale, zero, translation, marker
        h = 1e-6 * params[j].typical
        tp, tm = th.copy(), th.copy()
        tp[j] += h
        tm[j] -= h
        fd = (bp.evaluate(tp, jac=False)[0] - bp.evaluate(tm, jac=False)[0]) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, atol=1e-4 * np.abs(fd).max(),  # FD, solves
                                   err_msg=params[j].name)               # to 1e-10


@pytest.mark.slow
def test_the_1600_pose_command_exits_0_recovers_the_truth_and_its_file_reproduces(tmp_path,
                                                                                 capsys):
    """The issue's acceptance command on the 1,600-pose synthetic set (the 30-module robot,
    ``python -m modten_design.calibration.servo OUT``): ``modten calibrate robot_frames.toml
    train.toml --fit section_scale,tendon_zero`` (default options: 5-fold CV) exits 0 with
    the three gauges named and pinned, every value within 3 standard errors of the hidden
    truth, and the written file alone reproduces the fit's per-pose predictions (its CSV)
    to 1e-6 mm and its RMSE."""
    import csv as csvlib
    from modten_design.calibration import load_measurements, write_servo_sets
    files = write_servo_sets(tmp_path / "sets", n_train=1600, n_val=400)
    out, fit_csv = tmp_path / "cal.toml", tmp_path / "fit.csv"
    status = main(["calibrate", str(files["robot_frames"]), str(files["train"]), "--fit",
                   "section_scale,tendon_zero", "-o", str(out), "--csv", str(fit_csv),
                   "--json", "--no-progress"])
    d = json.loads(capsys.readouterr().out)
    assert status == 0 and d["success"] and d["identifiable"] and d["cv_folds"] == 5
    assert [g["name"] for g in d["gauges"]] == [
        f"common zero of tendons T{3 * s + 1}–T{3 * s + 3} = pretension of section {s + 1}"
        for s in range(3)]
    shown = {p["name"]: (p["value"], p["std_error"]) for p in d["parameters"]}
    truth = truth_values(list(shown))
    for name, t in truth.items():
        v, s = shown[name]
        t = t / MM if name.startswith("tendon_zero") else t
        assert math.isfinite(s) and abs(v - t) <= 3 * s, f"{name}: {v:.5g} ± {s:.3g}, {t}"
    back = load_robot(out)
    train = load_measurements(files["train"])
    R, t = back.base_pose()
    site = back.marker("tip")
    rows = list(csvlib.DictReader(fit_csv.open()))
    assert len(rows) == 1600
    poses = {p.name: p for p in train.poses}
    for row in rows[::97]:
        s = solve_shape(back, pulls=dict(poses[row["pose"]].pulls), contact=False,
                        planar=False, tol=1e-11)
        F = s.frames[site.module]
        x = (R @ (F[:3, 3] + F[:3, :3] @ np.asarray(site.offset)) + t) / MM
        np.testing.assert_allclose(x, [float(row[f"predicted_{a}_mm"]) for a in "xyz"],
                                   atol=1e-6, rtol=0)
    assert main(["predict", str(out), str(files["train"]), "--json"]) == 0
    p = json.loads(capsys.readouterr().out)
    assert p["rmse_mm"] == pytest.approx(d["rmse_after"]["position_mm"], rel=1e-6)


def test_a_batch_solve_after_a_calibration_of_the_same_structure():
    """The calibration engine and the statics' batch solver pair one equilibrium system with
    different forward maps: a compiled batch solve (blocks of 64 cases, as the engine's)
    after a compiled calibration of a robot of the same structure (its own here: 4 modules
    per section) gets its own evaluators and the VM's answers."""
    from modten_design.calibration import servo_measurements, servo_robot
    from modten_design.calibration.servo import commands
    truth = servo_robot(truth=True, per_section=4)
    # measured on a pre-bent twin (another structure): the calibration meets the straight
    # structure's system first
    ms = servo_measurements(servo_robot(truth=True, per_section=4, prebent=True), 8, seed=2)
    nominal = servo_robot(per_section=4).with_(markers=truth.markers)
    calibrate(nominal, ms, "section_scale", cv=False, max_nfev=2, compiled=True)
    cases = [{"pulls": dict(zip(truth.tendon_names, u))} for u in commands(80, seed=4)]
    a = solve_shapes(truth, cases, contact=False, planar=False, compiled=True)
    b = solve_shapes(truth, cases, contact=False, planar=False, compiled=False)
    np.testing.assert_allclose(a.tip, b.tip, atol=1e-10)
