"""modten sense: the four commands work, and bad input is one line, exit 2, nothing written."""
from pathlib import Path

import numpy as np
import pytest

from modten_design.cli import main
from modten_design.sensing import (Nuisances, SensingSpec, draw_units, simulate_rig,
                                   write_samples)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "modten10.toml"
TWO = """name = "two"
gravity = [0.0, 0.0, 0.0]
n_modules = 2
[defaults]
joint_length_mm = 24.0
segment_length_mm = 35.0
segment_mass_g = 30.0
segment_radius_mm = 16.0
stiffness_nmm_per_deg = 2.0
[[tendon]]
name = "T1"
radius_mm = 11.0
angle_deg = 0.0
end_module = 2
"""


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    d = tmp_path_factory.mktemp("sense")
    spec = SensingSpec()
    units = draw_units(3, Nuisances(), np.random.default_rng(0))
    cols, _ = simulate_rig(spec, units, [1], waypoints=24, samples=3, seed=1)
    write_samples(d / "train.csv", *cols)
    cols, _ = simulate_rig(spec, units, [1, 2, 3], waypoints=12, samples=3, seed=2)
    write_samples(d / "cal.csv", *cols)
    robot = d / "two.toml"
    robot.write_text(TWO)
    assert main(["sense", "fit", str(d / "train.csv"), "--cal", str(d / "cal.csv"), "-o",
                 str(d / "model.json")]) == 0
    return d


def _fails(capsys, argv, output, match):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err, err
    assert not Path(output).exists()


def test_fit_estimate_and_the_tips(fitted, capsys):
    d = fitted
    out = d / "est.csv"
    assert main(["sense", "estimate", str(d / "model.json"), str(d / "cal.csv"), "-o",
                 str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "run,waypoint,joint,theta_deg,lambda_deg" and len(lines) == 1 + 36
    assert "wrote" in capsys.readouterr().out


def test_simulate_then_estimate_a_robot(tmp_path, fitted, capsys):
    robot = fitted / "two.toml"
    sim = tmp_path / "sim"
    assert main(["sense", "simulate", str(robot), "-o", str(sim), "--poses", "4",
                 "--train-waypoints", "8", "--cal-waypoints", "8"]) == 0
    assert sorted(p.name for p in sim.iterdir()) == ["cal.csv", "robot.csv", "train.csv",
                                                      "truth.csv"]
    est = tmp_path / "est.csv"
    png = tmp_path / "shapes.png"
    assert main(["sense", "estimate", str(fitted / "model.json"), str(sim / "robot.csv"),
                 "--robot", str(robot), "-o", str(est), "--plot", str(png)]) == 0
    head = est.read_text().splitlines()[0]
    assert head.endswith("tip_x_mm,tip_y_mm,tip_z_mm")
    assert png.read_bytes()[:4] == b"\x89PNG"
    out = tmp_path / "e2.csv"
    _fails(capsys, ["sense", "estimate", str(fitted / "model.json"), str(sim / "robot.csv"),
                    "-o", str(out), "--plot", str(tmp_path / "p.png")], out, "needs --robot")


def test_schedule_prints_the_rates(capsys):
    assert main(["sense", "schedule", str(EXAMPLE)]) == 0
    out = capsys.readouterr().out
    assert "one-at-a-time       10        800     1.25" in out      # the paper's 1.2 Hz


def test_a_waypoint_without_off_phase(fitted, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(ln for ln in (fitted / "cal.csv").read_text().splitlines()
                             if not ln.startswith("1,3,2,off")) + "\n")
    out = tmp_path / "est.csv"
    _fails(capsys, ["sense", "estimate", str(fitted / "model.json"), str(bad), "-o",
                    str(out)], out, "run 1, waypoint 3, joint 2 has no 'off' phase")


def test_joints_the_robot_does_not_have(fitted, tmp_path, capsys):
    out = tmp_path / "est.csv"
    _fails(capsys, ["sense", "estimate", str(fitted / "model.json"), str(fitted / "cal.csv"),
                    "--robot", str(fitted / "two.toml"), "-o", str(out)], out,
           "joint 3 is not a joint of robot 'two'")


@pytest.mark.parametrize("value, match", [("nan", "must be finite"),
                                          ("4900.0", "4900 µT is saturated")])
def test_nan_and_saturated_readings(fitted, tmp_path, capsys, value, match):
    lines = (fitted / "cal.csv").read_text().splitlines()
    cells = lines[5].split(",")
    cells[7] = value
    lines[5] = ",".join(cells)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "m.json"
    _fails(capsys, ["sense", "fit", str(bad), "-o", str(out)], out,
           "line 6, column 'mag_y_ut': " + match)


def test_a_field_too_weak_for_the_model(fitted, tmp_path, capsys):
    lines = (fitted / "cal.csv").read_text().splitlines()
    header, rows = lines[0], lines[1:]
    # every 'on' sample reads what its 'off' samples read: the coil never switched on
    off = {}
    for ln in rows:
        c = ln.split(",")
        if c[3] == "off":
            off[tuple(c[:3])] = c[6:9]
    fixed = []
    for ln in rows:
        c = ln.split(",")
        if c[3] == "on":
            c[6:9] = off[tuple(c[:3])]
        fixed.append(",".join(c))
    bad = tmp_path / "weak.csv"
    bad.write_text("\n".join([header] + fixed) + "\n")
    out = tmp_path / "est.csv"
    _fails(capsys, ["sense", "estimate", str(fitted / "model.json"), str(bad), "-o",
                    str(out)], out, "too weak for the model")


def test_a_model_of_another_coil(fitted, tmp_path, capsys):
    robot = tmp_path / "other.toml"
    robot.write_text(TWO + "\n[sensing]\ncoil_turns = 250\n")
    out = tmp_path / "est.csv"
    _fails(capsys, ["sense", "estimate", str(fitted / "model.json"), str(fitted / "cal.csv"),
                    "--robot", str(robot), "-o", str(out)], out, "another coil design")


def test_not_a_model_file(fitted, tmp_path, capsys):
    out = tmp_path / "est.csv"
    _fails(capsys, ["sense", "estimate", str(fitted / "cal.csv"), str(fitted / "cal.csv"),
                    "-o", str(out)], out, "not valid JSON")


def test_onnx_export_says_what_it_needs(fitted, tmp_path, capsys):
    try:
        import onnx  # noqa: F401
        pytest.skip("onnx is installed: the export itself is tested instead")
    except ImportError:
        pass
    out = tmp_path / "m.json"
    _fails(capsys, ["sense", "fit", str(fitted / "train.csv"), "--onnx",
                    str(tmp_path / "m.onnx"), "-o", str(out)], out, "needs the onnx package")
