"""The README's main job: `modten demo` on the bundled data."""
import json


from modten_design.cli import main


def test_demo_writes_what_it_says(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "-o", str(out)]) == 0
    printed = capsys.readouterr()
    assert "[4/4]" in printed.err and str(out) in printed.out
    for name in ("stiffness_law.json", "k_vs_d.png", "shape_T1_1N.json", "shape_T1_1N.png",
                 "reach_switch_robot.toml", "report.md"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    stls = sorted((out / "joint_set").glob("*.stl"))
    assert stls, "the joint set has STL files"
    shape = json.loads((out / "shape_T1_1N.json").read_text())
    assert shape["converged"] is True and len(shape["joints"]) == 10
    # every file the report lists exists
    report = (out / "report.md").read_text()
    for line in report.splitlines():
        if line.startswith("- ") and "`" in line:
            assert (out / line.split("`")[1]).exists(), line


def test_demo_refuses_a_non_empty_folder(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("mine")
    assert main(["demo", "-o", str(tmp_path)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]
