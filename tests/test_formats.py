"""docs/formats.md and the readers agree: every key the page lists is accepted by its reader,
and every key a reader accepts (or a writer writes) is on the page.

Each table of the page is marked ``<!-- keys: NAME -->``; its first column holds the keys in
backticks.  The key sets come from the readers' own constants, or, where a format is written
by the tool, from what the writer writes.
"""
import re
from pathlib import Path

import numpy as np
import pytest

from modten_design import bundled_path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "formats.md"


def _documented() -> dict:
    """NAME -> set of keys of the table marked ``<!-- keys: NAME -->``."""
    out, name = {}, None
    for line in DOC.read_text().splitlines():
        m = re.match(r"<!-- keys: ([\w.]+) -->", line.strip())
        if m:
            name = m.group(1)
            assert name not in out, f"table {name} marked twice"
            out[name] = set()
            continue
        if name is None:
            continue
        if line.startswith("|"):
            cell = line.split("|")[1].strip()
            key = re.match(r"`([^`]+)`", cell)
            if key:
                out[name].add(key.group(1))
        elif line.strip() and out[name]:
            name = None                      # the table ended
    return out


def _robot_keys():
    from modten_design.joint import reference_joint
    from modten_design.robot import obstacles, robotfile
    return {
        "robot.top": robotfile._TOP_KEYS,
        "robot.module": set(robotfile._MODULE_KEYS) | {"count"},
        "robot.tendon": robotfile._TENDON_KEYS,
        "robot.base_frame": robotfile._BASE_FRAME_KEYS,
        "robot.marker": robotfile._MARKER_KEYS,
        "robot.stiffness": robotfile._STIFFNESS_KEYS,
        "robot.law": robotfile._LAW_KEYS,
        "robot.joint_geometry": set(reference_joint(5.0).to_mm_dict()),
        "obstacle": set().union(*obstacles.OBSTACLE_KEYS.values()),
    }


def _task_keys():
    from modten_design.design import task
    return {
        "task.top": task._TOP, "task.stiffness": task._STIFFNESS, "task.design": task._DESIGN,
        "task.limits": task._LIMITS, "task.manufacturing": task._MANUF, "task.case": task._CASE,
        "task.target": task._TARGET_COMMON | set().union(*task._TARGET.values()),
    }


def _law_keys():
    from modten_design.stiffness import default_law
    d = default_law().to_dict()
    return {"law": set(d), "law.points": set(d["points"][0])}


def _table_keys():
    from modten_design.conventions import measured
    from modten_design.fea import hyperelastic
    from modten_design.stiffness.tables import fea_table_text
    header = next(ln for ln in fea_table_text(4.5, [0.0, 3.0], [0.0, 1.0]).splitlines()
                  if not ln.startswith("#"))
    # the metadata the sweep writes, as in the bundled tables
    bundled = (bundled_path("fea_data") / "neck_4.5mm.csv").read_text().splitlines()
    meta = {ln[2:].split(":", 1)[0] for ln in bundled if re.match(r"# [\w]+: ", ln)}
    return {
        "fea.columns": set(header.split(",")),
        "fea.metadata": meta,
        "measured.columns": set(measured._REQUIRED_COLUMNS) | set(measured._OPTIONAL_COLUMNS),
        "uniaxial.columns": set(hyperelastic._STRAIN_COLUMNS) | set(hyperelastic._STRESS_COLUMNS),
    }


def _measurement_keys():
    from modten_design.calibration import measurements
    return {"measurements.top": measurements._TOP, "measurements.pose": measurements._POSE,
            "measurements.marker": measurements._MARKER}


def _joint_set_keys():
    from modten_design.cad import check_print, joint_set, mesh_joint
    from modten_design.joint import reference_joint
    from modten_design.robot import load_robot
    robot = load_robot(bundled_path("examples") / "modten10.toml")
    d = joint_set(robot).to_dict()
    report = check_print(mesh_joint(reference_joint(4.5)))
    return {"jointset.top": set(d), "jointset.part": set(d["parts"][0]),
            "jointset.report": set(report.to_dict())}


def _parts_keys():
    from modten_design.design import assembly
    return {"parts.part": assembly._PART_KEYS}


READERS = {"robot": _robot_keys, "task": _task_keys, "law": _law_keys,
           "tables": _table_keys, "measurements": _measurement_keys,
           "joint set": _joint_set_keys, "parts": _parts_keys}


@pytest.mark.parametrize("group", list(READERS))
def test_the_page_lists_exactly_the_keys_of_the_readers(group):
    documented = _documented()
    for name, keys in READERS[group]().items():
        assert name in documented, f"docs/formats.md has no table marked {name}"
        missing = set(keys) - documented[name]
        extra = documented[name] - set(keys)
        assert not missing, f"{name}: accepted by the reader but not in docs/formats.md: " \
                            f"{sorted(missing)}"
        assert not extra, f"{name}: in docs/formats.md but not accepted by the reader: " \
                          f"{sorted(extra)}"


def test_every_table_of_the_page_is_checked():
    checked = set()
    for reader in READERS.values():
        checked |= set(reader())
    assert set(_documented()) == checked


def test_the_stated_gravity_default_is_the_readers():
    from modten_design.robot import robot_from_dict
    text = DOC.read_text()
    assert "without `gravity` stands **upright** under (0, 0, −9.81) m/s²" in text
    robot = robot_from_dict({"n_modules": 2, "defaults": {
        "joint_length_mm": 24.0, "segment_length_mm": 35.0, "segment_mass_g": 30.0,
        "segment_radius_mm": 16.0, "stiffness_nmm_per_deg": 2.0}})
    np.testing.assert_allclose(robot.gravity, [0.0, 0.0, -9.81])


def test_the_readme_links_the_page():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## File formats", 1)[1].split("\n## ", 1)[0]
    assert "docs/formats.md" in section


def test_reprs_speak_the_files_units_and_numbering():
    """A robot's repr says what its file says: mm, g, deg and 1-based modules, in a few lines."""
    from modten_design.robot import Box, load_robot
    robot = load_robot(bundled_path("examples") / "modten10.toml")
    text = repr(robot)
    assert len(text.splitlines()) <= 8 and len(text) < 1000
    assert "modules 1–3: joint length 24 mm, neck 7 mm" in text
    assert "modules 7–10" in text and "neck 3.5 mm" in text
    assert "segment length 35 mm, 30 g, radius 16 mm" in text
    assert "end_module=10" in text                       # the file's 1-based anchor
    assert "0.024" not in text and "0.035" not in text   # no SI dump
    tendon = robot.tendons[0]
    assert tendon.end_module == 9                        # 0-based inside, 1-based shown
    assert repr(tendon) == "Tendon('T1', radius 11 mm, angle 0°, end_module=10)"
    box = repr(Box((0.19, 0.0, 0.24), (0.045, 0.06, 0.09)))
    assert box == "Box(center (190, 0, 240) mm, half extents (45, 60, 90) mm)"
    k = repr(robot.with_stiffnesses([0.45] * 10).modules[0])
    assert "k 7.854 N·mm/deg" in k                       # 0.45 N·m/rad in N·mm/deg
