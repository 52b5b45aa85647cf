"""Tests of the TOML task files and the ``modten design`` CLI."""
import json
from pathlib import Path

import numpy as np
import pytest

from modten_design.errors import ParameterError
from modten_design.design import load_task

ROOT = Path(__file__).resolve().parent.parent

ROBOT = """
name = "three"
gravity = [0.0, 0.0, 0.0]
[stiffness]
law_file = "law.json"
[defaults]
joint_length_mm = 24.0
segment_length_mm = 35.0
segment_mass_g = 30.0
segment_radius_mm = 16.0
neck_mm = 5.0
[[section]]
count = 3
[[tendon]]
name = "T1"
radius_mm = 11.0
angle_deg = 0.0
"""

LAW = {"kind": "power", "coefficients_nmm_per_deg": [0.347, 1.6], "range_mm": [3.0, 7.0]}


def write_task(tmp_path, body, manufacturing=""):
    (tmp_path / "law.json").write_text(json.dumps(LAW))
    (tmp_path / "robot.toml").write_text(ROBOT)
    text = f'robot = "robot.toml"\n{manufacturing}\n{body}'
    p = tmp_path / "task.toml"
    p.write_text(text)
    return p


CASE = """
[[case]]
name = "curl"
gravity = false
tensions_n = { T1 = 1.0 }
[[case.target]]
kind = "point"
module = "tip"
point_mm = [%s]
"""


def tip_target_mm():
    """The tip of the 6/5/4 mm robot under 1 N (a reachable target)."""
    from modten_design.robot import load_robot  # noqa: F401
    from modten_design.statics import solve_shape
    from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon
    from modten_design.stiffness import StiffnessLaw
    law = StiffnessLaw.from_dict(LAW)
    mods = tuple(Module(JointSpec(0.024, neck_diameter=d), SegmentSpec(0.035, 0.03, 0.016))
                 for d in (6e-3, 5e-3, 4e-3))
    r = Robot("x", mods, (Tendon("T1", 0.011, 0.0, 2),), gravity=(0, 0, 0), stiffness_law=law)
    return solve_shape(r, tensions={"T1": 1.0}).tip * 1e3


def test_example_tasks_parse():
    t = load_task(ROOT / "examples" / "reach_switch.toml")
    assert [c.name for c in t.cases] == ["press", "rest"]
    assert len(t.options["catalog"]) == 9 and t.options["max_types"] == 3
    assert t.robot.n_modules == 10
    kinds = [x.kind for x in t.cases[0].targets]
    assert kinds == ["touch", "direction", "keepout"]
    np.testing.assert_allclose(t.cases[0].targets[0].point, [0.2875, 0.0, 0.3564])
    g = load_task(ROOT / "examples" / "grasp_sphere.toml")
    assert any(x.kind == "wrap" for c in g.cases for x in c.targets)


def test_top_level_target_joins_its_case(tmp_path):
    body = CASE % "10, 0, 150" + """
[[target]]
case = "curl"
kind = "direction"
module = 2
direction = [1, 0, 0]
"""
    t = load_task(write_task(tmp_path, body))
    assert [x.kind for x in t.cases[0].targets] == ["point", "direction"]
    assert t.cases[0].targets[1].module == 1          # 1-based in the file


@pytest.mark.parametrize("body, manufacturing, match", [
    (CASE.replace('module = "tip"', "module = 4") % "0, 0, 100", "", r"module in .*1\.\.3"),
    (CASE.replace("T1 = 1.0", "T9 = 1.0") % "0, 0, 100", "", r"unknown tendon 'T9'.*tensions_n"),
    (CASE % "0, 0, 100" + '\n[[target]]\ncase = "nope"\nkind = "point"\nmodule = 1\n'
     'point_mm = [0, 0, 1]\n', "", r"case 'nope' in \[\[target\]\] #1"),
    (CASE % "0, 0, 100", "[manufacturing]\ncatalog_mm = []", r"catalog_mm in \[manufacturing\]"
     r" is empty"),
    (CASE % "0, 0, 100", "[manufacturing]\nneck_range_mm = [2.0, 7.0]",
     r"neck_range_mm in \[manufacturing\].*outside the stiffness law's range 3–7"),
    (CASE % "0, 0, 100", "[manufacturing]\ncatalog_mm = [3.0, 7.5]",
     r"catalog_mm in \[manufacturing\] has 7.5 mm"),
    (CASE.replace("point_mm", "piont_mm") % "0, 0, 100", "", r"did you mean 'point_mm'"),
    (CASE.replace('kind = "point"', 'kind = "blob"') % "0, 0, 100", "", r"kind in .*blob"),
    (CASE % "0, 0", "", r"point_mm in .* list of 3 numbers"),
    (CASE % "0, 0, 100", "[manufacturing]\nsegment_lengths_mm = []",
     r"segment_lengths_mm in \[manufacturing\] is empty"),
    (CASE % "0, 0, 100", "[manufacturing]\nsegment_lengths_mm = 35.0",
     r"segment_lengths_mm in \[manufacturing\] must be a list"),
    (CASE % "0, 0, 100", "[manufacturing]\nsegment_lengths_mm = [25.0, -5.0]",
     r"segment_lengths_mm in \[manufacturing\] must be > 0"),
    (CASE % "0, 0, 100", "[manufacturing]\nsegment_length_mm = [25.0, 35.0]",
     r"unknown key 'segment_length_mm' in \[manufacturing\] \(did you mean "
     r"'segment_lengths_mm'"),
    (CASE % "0, 0, 100", "[manufacturing]\nmax_length_designs = 5",
     r"max_length_designs in \[manufacturing\] needs segment_lengths_mm"),
    (CASE % "0, 0, 100", "[manufacturing]\nsegment_lengths_mm = [25.0]\nmax_length_designs = 0",
     r"max_length_designs in \[manufacturing\] must be an integer >= 1"),
])
def test_bad_task_files_name_the_key(tmp_path, body, manufacturing, match):
    with pytest.raises(ParameterError, match=match):
        load_task(write_task(tmp_path, body, manufacturing))


def test_missing_robot_file_named(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text('robot = "nothere.toml"\n' + CASE % "0, 0, 100")
    with pytest.raises(ParameterError, match="nothere.toml"):
        load_task(p)


def test_cli_design_json_and_outputs(tmp_path, capsys):
    from modten_design.cli import main
    tip = ", ".join(f"{v:.6f}" for v in tip_target_mm())
    p = write_task(tmp_path, CASE % tip)
    out = tmp_path / "out"
    status = main(["design", str(p), "--json", "-o", str(out), "--no-stl", "--quiet"])
    d = json.loads(capsys.readouterr().out)
    assert status == 0 and d["success"] is True
    assert len(d["necks_mm"]) == 3 and d["cases"][0]["name"] == "curl"
    assert d["cases"][0]["max_error_mm"] <= 0.5 and len(d["cases"][0]["tip_mm"]) == 3
    assert (out / "task_robot.toml").is_file() and (out / "task_curl.png").is_file()
    from modten_design.robot import load_robot
    r = load_robot(out / "task_robot.toml")
    np.testing.assert_allclose(r.necks * 1e3, d["necks_mm"], atol=1e-9)
    # a second run refuses to overwrite
    assert main(["design", str(p), "-o", str(out), "--no-stl", "--quiet"]) == 2


def test_cli_unreachable_exit_status(tmp_path, capsys):
    from modten_design.cli import main
    p = write_task(tmp_path, CASE % "400, 0, 50")
    status = main(["design", str(p), "--quiet"])
    text = capsys.readouterr().out
    assert status == 1 and "NOT MET" in text and "missed" in text


def test_task_segment_lengths_design_and_saved_robot(tmp_path, capsys):
    """segment_lengths_mm in [manufacturing]: parsed to m, the lengths come from the set, the
    JSON reports them and the written robot file carries them."""
    from modten_design.cli import main
    from modten_design.robot import load_robot

    tip = ", ".join(f"{v:.6f}" for v in tip_target_mm())
    p = write_task(tmp_path, CASE % tip, "[manufacturing]\n"
                   "segment_lengths_mm = [25.0, 35.0, 45.0]\nmax_length_designs = 6")
    t = load_task(p)
    np.testing.assert_allclose(t.options["segment_lengths"], [0.025, 0.035, 0.045], rtol=0,
                               atol=1e-15)
    assert t.options["max_length_designs"] == 6
    out = tmp_path / "out"
    status = main(["design", str(p), "--json", "-o", str(out), "--no-stl", "--quiet"])
    d = json.loads(capsys.readouterr().out)
    assert status == 0 and d["success"] is True and d["cases"][0]["max_error_mm"] <= 0.5
    assert all(v in (25.0, 35.0, 45.0) for v in d["segment_lengths_mm"])
    assert d["stats"]["lengths"]["designs"] <= 6
    r = load_robot(out / "task_robot.toml")
    np.testing.assert_allclose([m.segment.length / 1e-3 for m in r.modules],
                               d["segment_lengths_mm"], atol=1e-9)


def test_task_segment_lengths_in_the_text_table(tmp_path, capsys):
    from modten_design.cli import main

    tip = ", ".join(f"{v:.6f}" for v in tip_target_mm())
    p = write_task(tmp_path, CASE % tip, "[manufacturing]\n"
                   "segment_lengths_mm = [25.0, 35.0, 45.0]\nmax_length_designs = 4")
    assert main(["design", str(p), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "segment_mm" in text


def test_cli_design_writes_its_tensions_and_points_to_the_tensions_command(tmp_path, capsys):
    """The design output records the designed tensions (a JSON file beside the robot file),
    explains its objective, lists the joint types to print and names the re-tune command,
    which reproduces the designed tension on the designed robot."""
    from modten_design.cli import main

    tip = ", ".join(f"{v:.6f}" for v in tip_target_mm())
    body = (CASE % tip).replace("tensions_n = { T1 = 1.0 }",
                                "free_tensions_n = { T1 = [0.2, 3.0] }")
    p = write_task(tmp_path, body)
    out = tmp_path / "out"
    assert main(["design", str(p), "-o", str(out), "--no-stl", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "objective" in text and "mm²" in text and "joint types to print" in text
    assert f"modten tensions {p} --robot {out / 'task_robot.toml'}" in text
    saved = json.loads((out / "task_design.json").read_text())
    designed = saved["tensions_n"]["curl"]["T1"]
    assert saved["robot_file"] == "task_robot.toml" and 0.2 <= designed <= 3.0
    assert main(["tensions", str(p), "--robot", str(out / "task_robot.toml"), "--json",
                 "--quiet"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["tensions_n"]["curl"]["T1"] == pytest.approx(designed, abs=1e-3)
