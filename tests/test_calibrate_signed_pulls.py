"""Signed displacement commands: a tendon's zero, its pretension and its axial stiffness.

pull-in from taut = u − zero + pretension/k (physics.taut_pull); below
u = zero − pretension/k a released tendon is slack.  Checked against the symmetric closed
form (three tendons at 120° pulled alike keep the robot straight, each at
T = max(0, T0 + k (u − zero))), against the same robot written with zero 0 and no
pretension and the command shifted, and through the robot file and ``modten shape``.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from modten_design.cli import main
from modten_design.errors import ParameterError
from modten_design.robot import (JointSpec, Module, Robot, SegmentSpec, Tendon, load_robot,
                                 robot_from_dict, save_robot)
from modten_design.statics import solve_shape, solve_shapes
from modten_design.units import MM, NMM_PER_DEG

K_AXIAL = 1.0 / MM          # 1 N/mm
T0 = 4.0                    # N


def section(zero=(0.0, 0.0, 0.0), pretension=T0, k=K_AXIAL, n=4):
    mod = Module(JointSpec(5 * MM, stiffness=4 * NMM_PER_DEG), SegmentSpec(5 * MM, 0.004,
                                                                           7 * MM))
    tendons = tuple(Tendon(f"T{j + 1}", 6 * MM, 2 * math.pi * j / 3, n - 1, k, zero[j],
                           pretension) for j in range(3))
    return Robot("three", (mod,) * n, tendons, gravity=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("u_mm", [0.0, 1.5, -2.0, -3.9, -4.1, -8.0])
def test_equal_commands_keep_the_robot_straight_at_the_closed_form_tension(u_mm):
    z = 0.3 * MM
    robot = section(zero=(z, z, z))
    u = u_mm * MM
    s = solve_shape(robot, pulls={nm: u for nm in robot.tendon_names}, contact=False)
    expect = max(0.0, T0 + K_AXIAL * (u - z))
    for nm in robot.tendon_names:
        assert s.tensions[nm] == pytest.approx(expect, abs=1e-9)
    np.testing.assert_allclose(s.lam, 0.0, atol=1e-9)
    if expect == 0.0:                          # slack: exactly zero, not negative
        assert all(v == 0.0 for v in s.tensions.values())


def test_zero_and_pretension_are_a_shift_of_the_command():
    """The robot with (zero, pretension) under commands u is the robot without them under
    u − zero + T0/k: the same shape and tensions (one formula)."""
    zero = (0.5 * MM, -0.7 * MM, 1.1 * MM)
    a = section(zero=zero, pretension=T0)
    b = section(zero=(0.0, 0.0, 0.0), pretension=0.0)
    u = {"T1": 2.0 * MM, "T2": -3.0 * MM, "T3": -1.0 * MM}
    sa = solve_shape(a, pulls=u, contact=False)
    sb = solve_shape(b, pulls={nm: v - zero[j] + T0 / K_AXIAL
                               for j, (nm, v) in enumerate(u.items())}, contact=False)
    np.testing.assert_allclose(sa.tip, sb.tip, atol=1e-12)
    for nm in u:
        assert sa.tensions[nm] == pytest.approx(sb.tensions[nm], abs=1e-9)
    assert sa.lam.max() > 0.03                 # it did bend
    # a batch takes the same signed commands
    batch = solve_shapes(a, [{"pulls": u}, {"pulls": dict(zip(u, zero))}], contact=False)
    np.testing.assert_allclose(batch.tip[0], sa.tip, atol=1e-9)
    for nm in u:                # every tendon at its own zero: straight, at the pretension
        np.testing.assert_allclose(batch.tension(nm)[1], T0, atol=1e-9)


def test_a_released_tendon_goes_slack_and_the_others_bend_the_robot_away():
    """One tendon released far below zero − T0/k while the other two hold their zero:
    slack (exactly 0 N); the other two bend the robot away from it (which lengthens its
    path: released just below the threshold it would still be taut)."""
    robot = section()
    thr = -T0 / K_AXIAL
    lo = solve_shape(robot, pulls={"T1": thr - 6 * MM, "T2": 0.0, "T3": 0.0},
                     contact=False)
    assert lo.tensions["T1"] == 0.0 and lo.slacks["T1"] > 0
    assert lo.tensions["T2"] > 0 and lo.tensions["T3"] > 0
    assert lo.tip[0] < -1 * MM                 # away from T1 (at +x)
    near = solve_shape(robot, pulls={"T1": thr - 0.5 * MM, "T2": 0.0, "T3": 0.0},
                       contact=False)
    assert near.tensions["T1"] > 0


def test_the_robot_file_keeps_zero_and_pretension(tmp_path):
    robot = section(zero=(0.25 * MM, 0.0, -0.5 * MM))
    path = save_robot(robot, tmp_path / "r.toml")
    text = path.read_text()
    assert "zero_mm = 0.25" in text and "pretension_n = 4.0" in text
    back = load_robot(path)
    for a, b in zip(robot.tendons, back.tendons):
        assert b.zero == pytest.approx(a.zero, abs=1e-15)
        assert b.pretension == a.pretension
    u = {"T1": -2.0 * MM, "T2": 1.0 * MM, "T3": 1.0 * MM}
    np.testing.assert_allclose(solve_shape(back, pulls=u, contact=False).tip,
                               solve_shape(robot, pulls=u, contact=False).tip, atol=1e-12)
    # modten shape takes the signed command in mm
    assert main(["shape", str(path), "--pull", "T1=-2", "--pull", "T2=1", "--pull", "T3=1",
                 "--no-contact", "--json"]) == 0


def test_shape_cli_prints_the_released_tension(tmp_path, capsys):
    path = save_robot(section(), tmp_path / "r.toml")
    assert main(["shape", str(path), "--pull", "T1=-2", "--pull", "T2=-2", "--pull",
                 "T3=-2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    tens = out["tensions_n"] if "tensions_n" in out else out["tensions"]
    assert tens["T1"] == pytest.approx(T0 - 2.0, abs=1e-6)


def test_bad_tendon_keys_are_refused_naming_the_key():
    base = {"n_modules": 2, "gravity": [0.0, 0.0, 0.0],
            "defaults": {"joint_length_mm": 5.0, "segment_length_mm": 5.0,
                         "segment_mass_g": 4.0, "segment_radius_mm": 7.0,
                         "stiffness_nmm_per_deg": 4.0}}
    t = {"name": "T1", "radius_mm": 6.0, "angle_deg": 0.0}
    with pytest.raises(ParameterError, match="pretension_n .*needs stiffness_n_per_mm"):
        robot_from_dict({**base, "tendon": [{**t, "pretension_n": 2.0}]})
    with pytest.raises(ParameterError, match="pretension_n"):
        robot_from_dict({**base, "tendon": [{**t, "stiffness_n_per_mm": 1.0,
                                             "pretension_n": -1.0}]})
    with pytest.raises(ParameterError, match="zero_mm"):
        robot_from_dict({**base, "tendon": [{**t, "zero_mm": "3"}]})
    with pytest.raises(ParameterError, match="pretension"):
        Tendon("T1", 0.008, 0.0, 1, None, 0.0, 1.0)
    with pytest.raises(ParameterError, match="pulls"):
        solve_shape(section(), pulls={"T1": -2.0}, contact=False)     # metres, not mm
