"""Every reader checks the shape of its input before its values, with the file and key path
in the message; the CLI names the options as typed.  (The property tests of the same promise
are in test_readers_hypothesis.py; the command-line corpus in test_cli_fuzz.py.)"""
from __future__ import annotations

import argparse
import json

import pytest

from modten_design.errors import DataError, GeometryError, ParameterError
from modten_design.tomlfile import check_shapes, expect_shape, key_path


@pytest.mark.parametrize("value, shape, got", [
    (5, "table", "got 5"), ([1, 2], "table", "got a list [1, 2]"), ("x", "table", "got 'x'"),
    (True, "list", "got True"), ({"a": 1}, "list", "got a table {'a': 1}"),
    ({}, "array of tables", "got a table {}"), (7, "array of tables", "got 7")])
def test_a_wrong_shape_names_the_file_the_key_path_and_what_was_found(value, shape, got):
    with pytest.raises(ParameterError) as info:
        expect_shape(value, shape, key_path("joint", "[robot]"), "g.toml")
    article = "an" if shape.startswith("a") else "a"
    assert str(info.value) == f"g.toml: robot.joint: expected {article} {shape}, {got}"


def test_an_array_of_tables_is_checked_item_by_item_and_numbered_from_one():
    with pytest.raises(DataError, match=r"^s\.json: tables #2: expected a table, got 3$"):
        check_shapes({"tables": [{}, 3]}, {"tables": "array of tables"}, "the file", "s.json",
                     error=DataError)
    check_shapes({"other": 5}, {"tables": "array of tables"}, "the file", "s.json")  # absent


def test_the_robot_reader_checks_every_container_before_a_value():
    from modten_design.robot import robot_from_dict
    # a bad value earlier in the file does not hide a wrong shape: the shape comes first
    d = {"name": 5, "defaults": {"joint_length_mm": "x"}, "tendon": {"name": "T1"}}
    with pytest.raises(ParameterError, match=r"^r\.toml: tendon: expected an array of tables, "
                                             r"got a table"):
        robot_from_dict(d, source="r.toml")
    for key in ("calibration", "joint_geometry", "defaults"):
        with pytest.raises(ParameterError, match=rf"^r\.toml: {key}: expected a table, got 5$"):
            robot_from_dict({key: 5}, source="r.toml")
    with pytest.raises(ParameterError, match=r"^r\.toml: stiffness\.law: expected a table"):
        robot_from_dict({"stiffness": {"law": [1]}}, source="r.toml")


def test_joint_geometry_messages_name_the_file_and_table(tmp_path):
    from modten_design.joint import HourglassJoint
    with pytest.raises(ParameterError, match=r"^g\.toml: unknown key 'end_diam_mm' in \[joint\] "
                                             r"\(did you mean 'end_diameter_mm'\?\)"):
        HourglassJoint.changes_from_mm({"end_diam_mm": 12}, source="g.toml", where="[joint]")
    with pytest.raises(ParameterError, match=r"^g\.toml: length_mm in \[joint\] must be a "
                                             r"number, got True"):
        HourglassJoint.changes_from_mm({"length_mm": True}, source="g.toml", where="[joint]")
    with pytest.raises(GeometryError, match=r"^r\.toml: \[joint_geometry\]: neck_diameter"):
        HourglassJoint.from_mm_dict({"neck_diameter_mm": 5.0, "end_diameter_mm": 4.0},
                                    source="r.toml", where="[joint_geometry]")


def test_a_geometry_file_is_checked_against_the_neck_asked_for(tmp_path):
    from modten_design.cli.mesh import geometry_changes
    g = tmp_path / "g.toml"
    g.write_text("[joint]\nbore_diameter_mm = 1.5\n")        # a bore the 1 mm placeholder
    args = argparse.Namespace(geometry=str(g), neck=4.5, profile=None,  # refused before
                              **{o: None for o in ("end", "length", "bore", "tab_height",
                                                   "tab_root", "tab_tip", "tab_depth",
                                                   "nozzle")})
    assert geometry_changes(args) == {"bore_diameter": pytest.approx(1.5e-3)}
    g.write_text("end_diameter_mm = 3.0\n")
    with pytest.raises(GeometryError, match=r"--geometry .*g\.toml with --neck 4\.5: "
                                            r"neck_diameter"):
        geometry_changes(args)


def test_fea_table_metadata_and_sweep_manifests_are_shape_checked(tmp_path):
    from modten_design.stiffness import read_fea, read_fea_table
    t = tmp_path / "neck_5.0mm.csv"
    body = "angle_deg,moment_nmm\n0,0\n3,1\n"
    t.write_text("# geometry: 5\n" + body)
    with pytest.raises(DataError, match=r"neck_5\.0mm\.csv: # geometry: expected a table, "
                                        r"got 5"):
        read_fea_table(t)
    t.write_text("# fixed_end_moment_nmm: {\"a\": 1}\n" + body)
    with pytest.raises(DataError, match=r"# fixed_end_moment_nmm: expected a list"):
        read_fea_table(t)
    t.write_text("# geometry: " + "[" * 5000 + "\n" + body)   # too deep for JSON: kept as text
    with pytest.raises(DataError, match=r"# geometry: expected a table, got '\[\[\["):
        read_fea_table(t)
    t.write_text(body)
    for manifest, match in [({"failed": 5}, r"failed: expected an array of tables, got 5"),
                            ({"failed": [1]}, r"failed #1: expected a table, got 1"),
                            ({"tables": {"file": "x"}}, r"tables: expected an array of tables"),
                            ({"necks": ["neck_5.0mm.csv"]}, r"necks #1: expected a table")]:
        (tmp_path / "sweep.json").write_text(json.dumps(manifest))
        with pytest.raises(DataError, match=r"sweep\.json: " + match):
            read_fea(tmp_path)


def test_library_argument_names_become_the_options_typed(capsys):
    from modten_design.cli import as_typed, build_parser
    parser = build_parser()
    argv = ["fea", "sweep", "--necks", "4", "--step-deg", "0", "-o", "fo"]
    args = parser.parse_args(argv)
    assert as_typed("step_deg must be > 0, got 0.0", parser, args, argv) == \
        "--step-deg must be > 0, got 0.0"
    assert as_typed("max_angle_deg / step_deg gives 3e+10 steps (raise step_deg)", parser,
                    args, argv) == "--max-angle-deg / --step-deg gives 3e+10 steps (raise " \
                                   "--step-deg)"
    assert as_typed("output fo exists and is not a folder", parser, args, argv) == \
        "-o fo exists and is not a folder"
    # the library's other names of an option only where the option was typed
    assert as_typed("neck_diameter (4 mm) must be smaller than end_diameter (3 mm)", parser,
                    args, argv) == "--necks (4 mm) must be smaller than end_diameter (3 mm)"
    # a file's message, or a name inside a file name or a key path, is left alone
    for text in ("r.toml: step_deg in [x] must be > 0", "step_deg.toml: not valid TOML",
                 "the step_deg of the solver"):
        assert as_typed(text, parser, args, argv) == text


def test_a_robot_files_joint_geometry_must_make_each_of_its_necks():
    """The template is checked with the robot's own necks, not a placeholder: a 3 mm bore
    suits a 5 mm neck and is refused, naming the file, the table and the neck, once a section
    has a 3 mm neck."""
    from modten_design.robot import robot_from_dict
    d = {"defaults": {"joint_length_mm": 24.0, "segment_length_mm": 35.0,
                      "segment_mass_g": 30.0, "segment_radius_mm": 16.0},
         "section": [{"count": 2, "neck_mm": 5.0}], "joint_geometry": {"bore_diameter_mm": 3.0}}
    assert robot_from_dict(d).joint_geometry.bore_diameter == pytest.approx(3e-3)
    d["section"].append({"count": 1, "neck_mm": 3.0})
    with pytest.raises(GeometryError, match=r"^r\.toml: \[joint_geometry\]: bore_diameter .* "
                                            r"\(with the robot's 3 mm neck\)$"):
        robot_from_dict(d, source="r.toml")
