"""Every subcommand: --help with an example, and bad input gives one clear line and exit 2."""
import argparse
import json
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from modten_design.cli import build_parser, main


def _leaf_commands():
    """All runnable command paths, e.g. ('stiffness', 'fit'), found from the parser itself."""
    def walk(parser, path):
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            yield path
            return
        for name, child in subs[0].choices.items():
            yield from walk(child, path + (name,))
    yield from walk(build_parser(), ())


LEAVES = sorted(_leaf_commands())


def test_every_documented_command_exists():
    tops = {leaf[0] for leaf in LEAVES}
    assert tops >= {"demo", "stiffness", "fea", "shape", "design", "mesh", "export"}
    assert ("stiffness", "fit") in LEAVES and ("export", "mjcf") in LEAVES


@pytest.mark.parametrize("path", LEAVES, ids=lambda p: " ".join(p))
def test_help_has_an_example(path, capsys):
    with pytest.raises(SystemExit) as info:
        main(list(path) + ["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "example" in out.lower() and "modten " + " ".join(path) in out


# one bad invocation per command: a missing input file, or a bad value
BAD = {
    ("demo",): ["-o", "{file}"],                       # output is an existing file
    ("compare",): ["/nonexistent/robot.toml", "/nonexistent/measured.csv"],
    ("design",): ["/nonexistent/task.toml"],
    ("shape",): ["/nonexistent/robot.toml"],
    ("stiffness", "fit"): ["/nonexistent/table.csv"],
    ("stiffness", "neck"): ["nan-ish"],
    ("fea", "sweep"): ["--necks", "7:3:0.5", "-o", "{tmp}/out"],
    ("mesh", "joint"): ["--neck", "-1", "-o", "{tmp}/j.stl"],
    ("mesh", "catalog"): ["/nonexistent/catalog.toml", "-o", "{tmp}/cat"],
    ("mesh", "set"): ["/nonexistent/robot.toml", "-o", "{tmp}/set"],
    ("mesh", "preview"): ["/nonexistent/robot.toml", "-o", "{tmp}/p.glb"],
    ("export", "mjcf"): ["/nonexistent/robot.toml", "-o", "{tmp}/r.xml"],
    ("export", "urdf"): ["/nonexistent/robot.toml", "-o", "{tmp}/r.urdf"],
    ("workspace",): ["/nonexistent/robot.toml", "--tension", "T1=0:1"],
    ("calibrate",): ["/nonexistent/robot.toml", "/nonexistent/m.toml", "--fit",
                     "stiffness_scale"],
    ("tensions",): ["/nonexistent/task.toml"],
    ("info",): ["--frobnicate"],
    ("sense", "fit"): ["/nonexistent/train.csv", "-o", "{tmp}/m.json"],
    ("sense", "estimate"): ["/nonexistent/m.json", "/nonexistent/s.csv", "-o", "{tmp}/e.csv"],
    ("sense", "simulate"): ["/nonexistent/robot.toml", "-o", "{tmp}/sim"],
    ("sense", "schedule"): ["/nonexistent/robot.toml"],
    ("assemble",): ["/nonexistent/task.toml", "/nonexistent/design.json",
                    "/nonexistent/parts.toml"],
    ("predict",): ["/nonexistent/robot.toml", "/nonexistent/m.toml"],
}


def test_every_command_has_a_bad_input_case():
    assert set(LEAVES) <= set(BAD), set(LEAVES) - set(BAD)


@pytest.mark.parametrize("path", sorted(BAD), ids=lambda p: " ".join(p))
def test_bad_input_is_one_line_and_exit_2(path, tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    args = [a.replace("{tmp}", str(tmp_path)).replace("{file}", str(afile)) for a in BAD[path]]
    proc = subprocess.run([sys.executable, "-m", "modten_design.cli", *path, *args],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    err = proc.stderr.strip()
    assert err and "Traceback" not in err, err
    assert len(err.splitlines()) == 1, err
    # nothing but our own input file was left in the temporary folder
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_fea_sweep_with_progress_bars(tmp_path):
    """The default (progress bars on stderr) path runs on a plain install."""
    out = tmp_path / "fea"
    proc = subprocess.run([sys.executable, "-m", "modten_design.cli", "fea", "sweep", "--necks",
                           "4", "--quality", "coarse", "--max-angle-deg", "3", "-o", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "neck" in proc.stderr and (out / "neck_4.0mm.csv").is_file()


def test_compare_a_shape_with_itself_and_with_an_offset(tmp_path, capsys):
    """Measured angles written from the predicted shape give RMSE 0; bent ones do not."""
    import json
    from pathlib import Path

    import numpy as np

    from modten_design.conventions import write_measured_angles
    from modten_design.robot import load_robot
    from modten_design.statics import solve_shape

    robot_file = Path(__file__).resolve().parent.parent / "examples" / "modten10.toml"
    shape = solve_shape(load_robot(robot_file), tensions={"T1": 1.0})
    same = write_measured_angles(tmp_path / "same.csv", shape.theta, shape.lam)
    assert main(["compare", str(robot_file), str(same), "--tension", "T1=1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["rmse_mm"] == pytest.approx(0.0, abs=1e-3)   # the CSV rounds the degrees
    lam = shape.lam.copy()
    lam[0] += np.radians(2.0)                      # the base joint bent 2° more
    off = write_measured_angles(tmp_path / "off.csv", shape.theta, lam)
    assert main(["compare", str(robot_file), str(off), "--tension", "T1=1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # the CSV holds 4 decimals of a degree: the offset comes back to within half of the last one
    assert d["rmse_mm"] > 1.0 and d["lambda_error_deg"][0] == pytest.approx(-2.0, abs=5e-5)
    assert main(["compare", str(robot_file), str(off), "--tension", "T1=1"]) == 0
    assert "position RMSE" in capsys.readouterr().out


# ====================================================================== the adversarial pass
# Ten findings of an adversarial pass over the CLI, one test each (the bad-input corpus of
# test_cli_fuzz.py holds many more of the same kinds).

ROBOT_WITH_LAW = textwrap.dedent("""\
    name = "tri"
    gravity = [0.0, 0.0, -9.81]
    [defaults]
    joint_length_mm = 24.0
    segment_length_mm = 35.0
    segment_mass_g = 20.0
    segment_radius_mm = 16.0
    [[section]]
    count = 3
    neck_mm = 5.0
    [[tendon]]
    name = "T1"
    radius_mm = 11.0
    angle_deg = 0.0
    [[tendon]]
    name = "T2"
    radius_mm = 11.0
    angle_deg = 180.0
    [[obstacle]]
    kind = "plane"
    point_mm = [0.0, 0.0, -5.0]
    normal = [0.0, 0.0, 1.0]
    [stiffness]
    law_file = "law.json"
    """)
TASK_TWO_CASES = textwrap.dedent("""\
    robot = "robot.toml"
    [design]
    monte_carlo = 0
    [limits]
    tension_n = 10.0
    [[case]]
    name = "left"
    gravity = true
    free_tensions_n = { T1 = [0.0, 6.0] }
    [[case.target]]
    kind = "point"
    module = "tip"
    point_mm = [60.0, 0.0, 160.0]
    [[case]]
    name = "right"
    gravity = false
    tensions_n = { T2 = 1.5 }
    [[case.target]]
    kind = "point"
    module = 2
    point_mm = [-20.0, 0.0, 110.0]
    """)


def _law_file(folder):
    """A power law unlike the bundled default (stiffer), so a dropped law shows."""
    from dataclasses import replace

    from modten_design.stiffness import default_law
    law = default_law("power")
    law = replace(law, coefficients=(law.coefficients[0] * 2.5, law.coefficients[1]))
    law.save(folder / "law.json")


def _run(argv, capsys):
    try:
        status = main([str(a) for a in argv])
    except SystemExit as exc:
        status = exc.code
    out = capsys.readouterr()
    return status, out.out, out.err


def _fuzz_cases(*ids):
    from test_cli_fuzz import CASES
    by_id = {c.id: c for c in CASES}
    return [by_id[i] for i in ids]


def _holds(case, tmp_path, monkeypatch, capsys):
    from test_cli_fuzz import test_bad_input_holds_the_promise
    sub = tmp_path / case.id
    sub.mkdir()
    test_bad_input_holds_the_promise(case, sub, monkeypatch, capsys)


def test_finding_1_a_designed_robot_reproduces_its_design(tmp_path, capsys, monkeypatch):
    """Every case of a design re-solved from the written files alone gives the reported
    shape to 1e-6 mm (the robot's law_file is carried into the written robot)."""
    import numpy as np

    from modten_design.robot import load_robot
    from modten_design.statics import solve_shape
    from modten_design.units import MM

    _law_file(tmp_path)
    (tmp_path / "robot.toml").write_text(ROBOT_WITH_LAW)
    (tmp_path / "task.toml").write_text(TASK_TWO_CASES)
    out = tmp_path / "out"
    status, stdout, err = _run(["design", tmp_path / "task.toml", "-o", out, "--json",
                                "--no-stl", "--quiet"], capsys)
    assert status in (0, 1), err
    report = json.loads(stdout)
    # move the written folder away from the law file: the robot must not need it
    moved = tmp_path / "elsewhere"
    out.rename(moved)
    (tmp_path / "law.json").unlink()
    robot = load_robot(moved / "task_robot.toml")
    cases = report["cases"]
    assert len(cases) == 2
    for case, grav in zip(cases, (True, False)):
        shape = solve_shape(robot, tensions=case["tensions_n"], gravity=grav)
        np.testing.assert_allclose(shape.tip / MM, case["tip_mm"], atol=1e-6)
    # and the default law would have given another shape: the test can fail
    plain = load_robot(moved / "task_robot.toml").with_(stiffness_law=None)
    other = solve_shape(plain, tensions=cases[0]["tensions_n"], gravity=True)
    assert np.linalg.norm(other.tip / MM - np.array(cases[0]["tip_mm"])) > 1.0


def test_finding_2_a_swallowed_interrupt_is_never_a_result(tmp_path, capsys, monkeypatch):
    """casadi catches Ctrl-C inside IPOPT and returns a status: the command still ends as
    interrupted (130), prints no result and writes nothing."""
    import modten_design.design as design
    from modten_design import interrupts

    real = design.design_task

    def swallowed(*a, **kw):
        interrupts._state["signal"] = 2        # caught by our handler, swallowed by casadi
        return real(*a, **kw)
    monkeypatch.setattr(design, "design_task", swallowed)
    _law_file(tmp_path)
    (tmp_path / "robot.toml").write_text(ROBOT_WITH_LAW)
    (tmp_path / "task.toml").write_text(TASK_TWO_CASES)
    for extra in (["--json"], []):
        status, stdout, err = _run(["design", tmp_path / "task.toml", "-o", tmp_path / "out",
                                    "--no-stl", "--quiet", *extra], capsys)
        assert status == 130, err
        assert stdout == "" and "interrupted by SIGINT; nothing written" in err, (stdout, err)
        assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("case_id", ["mesh-joint-chord-tiny", "fea-sweep-step-tiny",
                                     "robot-count-huge", "fea-sweep-necks-tiny-step",
                                     "design-task-monte-carlo-huge"])
def test_finding_3_sizes_that_exhaust_memory_are_refused_first(case_id, tmp_path,
                                                               monkeypatch, capsys):
    _holds(*_fuzz_cases(case_id), tmp_path, monkeypatch, capsys)


@pytest.mark.parametrize("case_id", ["shape-plot-exists", "mesh-catalog-report-exists",
                                     "mesh-joint-exists", "mjcf-output-exists"])
def test_finding_4_no_overwrite_without_force(case_id, tmp_path, monkeypatch, capsys):
    _holds(*_fuzz_cases(case_id), tmp_path, monkeypatch, capsys)


@pytest.mark.parametrize("case_id", ["fea-table-output-and-plot-same", "fea-sweep-necks-repeated",
                                     "mesh-catalog-necks-repeated", "design-task-plot-exists"])
def test_finding_5_nothing_written_before_an_exit_2(case_id, tmp_path, monkeypatch, capsys):
    _holds(*_fuzz_cases(case_id), tmp_path, monkeypatch, capsys)


def test_finding_5_an_existing_joint_set_refuses_the_whole_design(tmp_path, capsys):
    _law_file(tmp_path)
    (tmp_path / "robot.toml").write_text(ROBOT_WITH_LAW)
    (tmp_path / "task.toml").write_text(TASK_TWO_CASES)
    joints = tmp_path / "out" / "joints"
    joints.mkdir(parents=True)
    (joints / "joint_set.json").write_text("{}")
    status, stdout, err = _run(["design", tmp_path / "task.toml", "-o", tmp_path / "out",
                                "--quiet"], capsys)
    assert status == 2 and len(err.strip().splitlines()) == 1 and "joint_set.json" in err, err
    assert sorted(p.name for p in (tmp_path / "out").rglob("*")) == ["joint_set.json",
                                                                      "joints"]


def test_finding_6_a_design_folder_without_its_manifest_is_refused(tmp_path, capsys):
    from modten_design.errors import ModtenError
    from modten_design.robot import load_robot
    _law_file(tmp_path)
    (tmp_path / "robot.toml").write_text(ROBOT_WITH_LAW)
    (tmp_path / "task.toml").write_text(TASK_TWO_CASES)
    out = tmp_path / "out"
    status, _, err = _run(["design", tmp_path / "task.toml", "-o", out, "--no-stl",
                           "--quiet"], capsys)
    assert status in (0, 1), err
    load_robot(out / "task_robot.toml")                     # whole: accepted
    manifest = out / "manifest.json"
    assert manifest.is_file(), sorted(out.iterdir())
    (out / "task_left.png").unlink()                        # as if cut short
    with pytest.raises(ModtenError, match="incomplete"):
        load_robot(out / "task_robot.toml")
    manifest.unlink()
    with pytest.raises(ModtenError, match="incomplete.*manifest"):
        load_robot(out / "task_robot.toml")
    status, _, err = _run(["shape", out / "task_robot.toml"], capsys)
    assert status == 2 and "incomplete" in err


@pytest.mark.parametrize("case_id", ["robot-not-utf8", "law-not-utf8", "mesh-geometry-not-utf8",
                                     "mesh-catalog-not-utf8", "fea-sweep-material-not-utf8",
                                     "design-task-target-scalar", "mesh-catalog-catalog-scalar",
                                     "robot-string-length", "robot-huge-length",
                                     "design-task-tension-below-free",
                                     "design-task-monte-carlo-option-negative",
                                     "shape-plot-format", "mjcf-unwritable", "robot-is-a-folder",
                                     "mesh-joint-folder", "urdf-parent-file"])
def test_finding_7_no_tracebacks(case_id, tmp_path, monkeypatch, capsys):
    _holds(*_fuzz_cases(case_id), tmp_path, monkeypatch, capsys)


@pytest.mark.parametrize("case_id", ["law-range-string-neck", "law-coefficients-string-neck",
                                     "robot-bool-length", "law-negative-inside-robot",
                                     "fea-table-radians-beyond-2pi", "robot-bend-limit-1000",
                                     "robot-tendon-outside", "robot-com-far-below",
                                     "robot-km-joint", "robot-tendon-name-control",
                                     "robot-stiffness-1e10"])
def test_finding_8_wrong_types_and_nonsense_refused(case_id, tmp_path, monkeypatch, capsys):
    _holds(*_fuzz_cases(case_id), tmp_path, monkeypatch, capsys)


def test_finding_8_xml_names_are_well_formed(tmp_path):
    """Names reach MJCF/URDF sanitised even from the API (the reader refuses them)."""
    import xml.etree.ElementTree as ET

    from modten_design.exchange import robot_to_mjcf, robot_to_urdf
    from modten_design.robot import robot_from_dict
    from test_cli_fuzz import ROBOT
    tomllib = __import__("tomllib" if sys.version_info >= (3, 11) else "tomli")
    robot = robot_from_dict(tomllib.loads(ROBOT))
    from dataclasses import replace
    robot = robot.with_(name="bad\x01\x1b[31mname", tendons=tuple(
        replace(t, name=t.name + "\x07") for t in robot.tendons))
    for text in (robot_to_mjcf(robot), robot_to_urdf(robot)):
        ET.fromstring(text.encode())                         # well-formed
        assert "\x01" not in text and "\x07" not in text


@pytest.mark.parametrize("case_id", ["robot-kind-bogus", "robot-neck-outside-law",
                                     "robot-fea-data-list", "fea-negative-moments-power",
                                     "mesh-joint-length-metres", "robot-law-file-missing"])
def test_finding_9_messages_name_the_place(case_id, tmp_path, monkeypatch, capsys):
    _holds(*_fuzz_cases(case_id), tmp_path, monkeypatch, capsys)


def test_finding_10_writes_are_atomic_and_honour_the_umask(tmp_path, capsys):
    """A plot replaced with --force is a new file renamed into place (a reader holding the
    old one keeps it whole), and every output gets the umask's mode."""
    robot = Path(__file__).resolve().parent.parent / "examples" / "modten10.toml"
    plot = tmp_path / "shape.png"
    old = os.umask(0o022)
    try:
        assert _run(["shape", robot, "--tension", "T1=1", "--plot", plot], capsys)[0] == 0
        first = plot.stat()
        held = open(plot, "rb")
        assert _run(["shape", robot, "--tension", "T1=2", "--plot", plot, "--force"],
                    capsys)[0] == 0
        second = plot.stat()
        assert first.st_ino != second.st_ino                 # renamed, not truncated
        assert held.read()[:8] == b"\x89PNG\r\n\x1a\n"        # the old file stayed whole
        held.close()
        assert stat.S_IMODE(second.st_mode) == 0o644
        assert _run(["export", "urdf", robot, "-o", tmp_path / "r.urdf"], capsys)[0] == 0
        assert stat.S_IMODE((tmp_path / "r.urdf").stat().st_mode) == 0o644
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    finally:
        os.umask(old)


def test_finding_8_a_picture_is_in_the_format_its_name_says(tmp_path, capsys):
    from modten_design.resources import bundled_path
    svg = tmp_path / "k.svg"
    assert _run(["stiffness", "fit", bundled_path("fea_data"), "--plot", svg], capsys)[0] == 0
    assert svg.read_bytes().lstrip().startswith((b"<?xml", b"<svg"))
