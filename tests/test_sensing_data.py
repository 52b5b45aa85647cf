"""The [sensing] table and the sensor CSV: defaults, round trips, and bad input refused with
one message naming the file and the key, line or column."""
import re
from pathlib import Path

import numpy as np
import pytest

from modten_design.errors import DataError, ParameterError
from modten_design.sensing import (COLUMNS, SENSING_KEYS, Nuisances, SensingSpec, draw_units,
                                   load_sensing, read_samples, samples_csv, sensing_from_dict,
                                   simulate_rig, write_samples)

ROOT = Path(__file__).resolve().parents[1]
HEADER = ",".join(COLUMNS)


def test_the_defaults_are_the_documented_hardware():
    spec = sensing_from_dict({})
    assert spec == spec and repr(spec).startswith("SensingSpec(CoilSpec(radius 4.5–9.5 mm")
    np.testing.assert_allclose(spec.sensor_point, [3e-3, 0, 16e-3])
    np.testing.assert_allclose(spec.sensor_axes, [[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    assert spec.mag_range == pytest.approx(4900e-6) and spec.coil.height == pytest.approx(0.012)
    again = sensing_from_dict(spec.to_file_dict())
    assert again.to_file_dict() == spec.to_file_dict()


@pytest.mark.parametrize("key, value, match", [
    ("coil_turns", 2.5, "coil_turns"), ("coil_current_a", -1.0, "coil_current_a"),
    ("coil_outer_radius_mm", 3.0, "coil_outer_radius_mm"),
    ("sensor_axes", [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "sensor_axes"),
    ("coil_height_mm", "12", "coil_height_mm"), ("coil_below_joint_mm", 5.0, "coil_below"),
    ("coil_diameter_mm", 19.0, "unknown key"), ("mag_rate_hz", float("nan"), "mag_rate_hz")])
def test_a_bad_sensing_value_names_the_file_and_key(key, value, match):
    with pytest.raises(ParameterError, match=match) as info:
        sensing_from_dict({key: value}, source="r.toml")
    assert "r.toml" in str(info.value)


def test_a_robot_file_with_a_sensing_table(tmp_path):
    from modten_design.robot import load_robot
    text = (ROOT / "examples" / "modten10.toml").read_text()
    path = tmp_path / "r.toml"
    path.write_text(text + "\n[sensing]\ncoil_turns = 250\ncoil_current_a = 0.4\n")
    assert load_robot(path).n_modules == 10
    spec = load_sensing(path)
    assert spec.coil.turns == 250 and spec.coil.current == pytest.approx(0.4)
    path.write_text(text + "\n[sensing]\ncoil_turns = 0\n")
    with pytest.raises(ParameterError, match=r"r\.toml.*coil_turns"):
        load_sensing(path)
    assert load_sensing(ROOT / "examples" / "modten10.toml").coil.turns == 300


def test_the_page_lists_every_key_and_column():
    page = (ROOT / "docs" / "sensing.md").read_text()
    keys = set(re.findall(r"^\| `([a-z_0-9]+)` \|", page, flags=re.M))
    assert set(SENSING_KEYS) <= keys
    assert HEADER in page
    formats = (ROOT / "docs" / "formats.md").read_text()
    assert "docs/sensing.md" in formats or "sensing.md" in formats


def _rig(tmp_path, waypoints=6):
    spec = SensingSpec()
    units = draw_units(2, Nuisances(), np.random.default_rng(0))
    cols, truth = simulate_rig(spec, units, [1, 2], waypoints=waypoints, samples=3)
    path = write_samples(tmp_path / "rig.csv", *cols)
    return path, cols, truth


def test_samples_round_trip_into_readings(tmp_path):
    path, cols, truth = _rig(tmp_path)
    r = read_samples(path)
    assert len(r) == 12 and r.joints == (1, 2)
    mag = cols[6]
    first = np.array(cols[3]) == "on"
    sel = (np.array(cols[2]) == 1) & (np.array(cols[1]) == 1)
    expect = mag[sel & first].mean(0) - mag[sel & ~first].mean(0)
    np.testing.assert_allclose(r.field[0], expect, atol=0.006e-6)    # 0.01 µT printed


def _edit(path, line_no, column, value):
    lines = path.read_text().splitlines()
    cells = lines[line_no - 1].split(",")
    cells[COLUMNS.index(column)] = value
    lines[line_no - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("column, value, match", [
    ("mag_x_ut", "nan", r"line 3, column 'mag_x_ut': must be finite"),
    ("mag_y_ut", "4900", r"line 3, column 'mag_y_ut'.*saturated"),
    ("mag_z_ut", "-5000.5", "saturated"),
    ("phase", "of", r"column 'phase': must be off or on"),
    ("joint", "0", "joints count from 1"),
    ("acc_x_ms2", "abc", "must be a number")])
def test_bad_samples_name_the_line_and_column(tmp_path, column, value, match):
    path, _, _ = _rig(tmp_path)
    _edit(path, 3, column, value)
    with pytest.raises(DataError, match=match) as info:
        read_samples(path)
    assert str(path) in str(info.value)


def test_a_waypoint_without_an_off_phase(tmp_path):
    path, _, _ = _rig(tmp_path)
    lines = path.read_text().splitlines()
    kept = [ln for ln in lines if not (ln.startswith("1,2,1,off,"))]
    path.write_text("\n".join(kept) + "\n")
    with pytest.raises(DataError, match="run 1, waypoint 2, joint 1 has no 'off' phase"):
        read_samples(path)


def test_a_wrong_header(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text(HEADER.replace("t_s", "time") + "\n")
    with pytest.raises(DataError, match="missing column"):
        read_samples(path)
    path.write_text(HEADER + "\n")
    with pytest.raises(DataError, match="no samples"):
        read_samples(path)


def test_the_writer_text_is_the_reader_format():
    text = samples_csv([1], [1], [1], ["off"], [1], np.array([0.0]), np.zeros((1, 3)),
                       np.array([[0, 0, -9.81]]))
    assert text.splitlines()[0] == HEADER
