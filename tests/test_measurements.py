"""The measurement-set file: what it reads, and one clear line for every bad file."""
from __future__ import annotations

import math

import numpy as np
import pytest

from modten_design.cli import main
from modten_design.errors import ModtenError
from modten_design.calibration import load_measurements
from modten_design.robot import load_robot
from modten_design.resources import bundled_path

EXAMPLES = bundled_path("examples")
ROBOT = EXAMPLES / "modten10.toml"

GOOD = """
angle_sd_deg = 1.0
marker_sd_mm = 0.5

[[pose]]
name = "a"
tensions_n = { T1 = 0.4 }
theta_deg = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
lambda_deg = [1, 1, 1, 2, 2, 2, 5, 5, 5, 5]

[[pose]]
name = "a again"                  # a repeated pose
tensions_n = { T1 = 0.4 }
joints = [2, 7]                   # missing joints are normal
theta_deg = [0, 1]
lambda_deg = [1.1, 5.2]

[[pose]]
name = "tip only"
pulls_mm = { T3 = 4.0 }
pull_zero = "motor"
sliding = "out"
[[pose.marker]]
module = "tip"
position_mm = [-60.0, 0.0, 560.0]

[[pose]]
name = "from the csv"
tensions_n = { T1 = 1.0 }
angles_csv = "{csv}"
csv_pose = "T1_2N"
[[pose.marker]]
module = 5
offset_mm = [0.0, 16.0, 10.0]
position_mm = [1.0, 2.0, 3.0]
sd_mm = [0.5, 0.5, 1.0]
"""


def write(tmp_path, text, name="m.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_good_file_reads_in_si_units(tmp_path):
    robot = load_robot(ROBOT)
    path = write(tmp_path, GOOD.replace("{csv}", str(EXAMPLES / "measured_curl.csv")))
    ms = load_measurements(path, robot)
    assert ms.n_poses == 4
    a, again, tip, csv = ms.poses
    assert a.tensions == {"T1": 0.4} and a.angles.joints == tuple(range(10))
    assert a.angles.lam[3] == pytest.approx(math.radians(2.0))
    assert a.angles.sd == pytest.approx(math.radians(1.0))
    assert again.angles.joints == (1, 6)
    assert tip.pulls == {"T3": pytest.approx(4e-3)} and tip.pull_zero == "motor"
    assert tip.sliding == "out" and tip.angles is None
    assert tip.markers[0].module == 9 and tip.markers[0].offset is None     # "tip" resolved
    assert tip.markers[0].sd == pytest.approx([5e-4] * 3)
    assert csv.angles.theta.shape == (10,)
    m = csv.markers[0]
    assert m.module == 4 and m.offset == pytest.approx([0, 0.016, 0.010])
    assert m.sd == pytest.approx([5e-4, 5e-4, 1e-3])


BAD = {
    "unknown joint": ("""
        [[pose]]
        tensions_n = { T1 = 0.4 }
        joints = [3, 11]
        theta_deg = [0, 0]
        lambda_deg = [1, 1]
        angle_sd_deg = 1.0
        """, "unknown joint 11"),
    "unknown module": ("""
        [[pose]]
        tensions_n = { T1 = 0.4 }
        [[pose.marker]]
        module = 12
        position_mm = [0, 0, 0]
        sd_mm = 1.0
        """, "unknown module 12"),
    "unknown tendon": ("""
        [[pose]]
        tensions_n = { T9 = 0.4 }
        [[pose.marker]]
        module = 2
        position_mm = [0, 0, 0]
        sd_mm = 1.0
        """, "unknown tendon 'T9'"),
    "wrong count": ("""
        [[pose]]
        tensions_n = { T1 = 0.4 }
        theta_deg = [0, 0, 0]
        lambda_deg = [1, 1, 1]
        angle_sd_deg = 1.0
        """, "gives 3 joints, the robot has 10"),
    "mismatched lists": ("""
        [[pose]]
        tensions_n = { T1 = 0.4 }
        theta_deg = [0, 0, 0]
        lambda_deg = [1, 1]
        angle_sd_deg = 1.0
        """, "have 3 and 2 values"),
    "nan": ("""
        [[pose]]
        tensions_n = { T1 = 0.4 }
        [[pose.marker]]
        module = 2
        position_mm = [0, nan, 0]
        sd_mm = 1.0
        """, "position_mm"),
    "nan tension": ("""
        [[pose]]
        tensions_n = { T1 = nan }
        [[pose.marker]]
        module = 2
        position_mm = [0, 0, 0]
        sd_mm = 1.0
        """, "must be finite"),
    "unit missing": ("""
        [[pose]]
        tensions = { T1 = 0.4 }
        """, "key 'tensions' in [[pose]] #1 has no unit: write 'tensions_n'"),
    "unit missing on a marker": ("""
        [[pose]]
        tensions_n = { T1 = 0.4 }
        [[pose.marker]]
        module = 2
        position = [0, 0, 0]
        sd_mm = 1.0
        """, "'position' in [[pose]] 'pose 1' [[pose.marker]] #1 has no unit: write 'position_mm'"),
    "no loads": ("""
        [[pose]]
        name = "idle"
        [[pose.marker]]
        module = 2
        position_mm = [0, 0, 0]
        sd_mm = 1.0
        """, "[[pose]] 'idle' has no loads"),
    "zero loads": ("""
        [[pose]]
        name = "idle"
        tensions_n = { T1 = 0.0 }
        [[pose.marker]]
        module = 2
        position_mm = [0, 0, 0]
        sd_mm = 1.0
        """, "has no loads"),
    "pull without a zero": ("""
        [[pose]]
        pulls_mm = { T1 = 3.0 }
        [[pose.marker]]
        module = 2
        position_mm = [0, 0, 0]
        sd_mm = 1.0
        """, "needs a stated zero"),
    "nothing measured": ("""
        [[pose]]
        tensions_n = { T1 = 0.4 }
        """, "measures nothing"),
    "no sd": ("""
        [[pose]]
        tensions_n = { T1 = 0.4 }
        [[pose.marker]]
        module = 2
        position_mm = [0, 0, 0]
        """, "gives no sd_mm"),
    "no poses": ("""
        angle_sd_deg = 1.0
        """, "no [[pose]] tables"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_files_one_line_naming_file_and_key_exit_2_nothing_written(case, tmp_path, capsys):
    import textwrap
    text, expected = BAD[case]
    path = write(tmp_path, textwrap.dedent(text))
    out = tmp_path / "calibrated.toml"
    plot = tmp_path / "fit.png"
    status = main(["calibrate", str(ROBOT), str(path), "--fit", "stiffness_scale",
                   "-o", str(out), "--plot", str(plot)])
    err = capsys.readouterr().err.strip()
    assert status == 2
    assert len(err.splitlines()) == 1, err
    assert str(path) in err and expected in err, err
    assert not out.exists() and not plot.exists()


def test_a_bad_csv_row_names_the_csv_line(tmp_path):
    csv = write(tmp_path, "joint,theta_deg,lambda_deg\n1,0,1\n2,x,1\n", "angles.csv")
    path = write(tmp_path, f"""
[[pose]]
tensions_n = {{ T1 = 0.4 }}
angles_csv = "{csv.name}"
angle_sd_deg = 1.0
""")
    with pytest.raises(ModtenError, match=r"angles\.csv, line 3, column 'theta_deg'"):
        load_measurements(path, load_robot(ROBOT))


def test_the_bundled_example_reads_and_says_it_is_synthetic():
    robot = load_robot(ROBOT)
    path = EXAMPLES / "measurements_example.toml"
    text = path.read_text()
    assert "SYNTHETIC" in text and "write_example_measurements" in text
    ms = load_measurements(path, robot)
    assert ms.n_poses == 8
    assert all(np.isfinite(p.angles.theta).all() for p in ms.poses if p.angles is not None)


def _random_set(data):
    """A random measurement set for the 10-module robot (hypothesis strategies)."""
    from hypothesis import strategies as st
    from modten_design.calibration import JointAngleData, Marker, MeasurementSet, Pose
    n_poses = data.draw(st.integers(1, 4))
    num = st.floats(-500, 500, allow_nan=False, width=32)
    poses = []
    for k in range(n_poses):
        kind = data.draw(st.sampled_from(["tension", "pull"]))
        tensions = {"T1": data.draw(st.floats(0.01, 5.0))} if kind == "tension" else {}
        pulls = {"T3": data.draw(st.floats(0.0, 10.0)) * 1e-3} if kind == "pull" else {}
        joints = tuple(sorted(data.draw(st.sets(st.integers(0, 9), min_size=1, max_size=10))))
        full = joints == tuple(range(10)) and data.draw(st.booleans())
        angles = None
        if data.draw(st.booleans()):
            th = np.radians([data.draw(st.floats(-179, 179)) for _ in joints])
            la = np.radians([data.draw(st.floats(0, 90)) for _ in joints])
            angles = JointAngleData(joints, th, la, math.radians(data.draw(
                st.floats(0.1, 5))), listed=not full)
        markers = tuple(Marker(data.draw(st.integers(0, 9)), None,
                               np.array([data.draw(num) for _ in range(3)]) * 1e-3,
                               np.full(3, data.draw(st.floats(0.1, 3)) * 1e-3))
                        for _ in range(data.draw(st.integers(0 if angles else 1, 3))))
        poses.append(Pose(f"p{k}", tensions, pulls, "motor" if pulls else "taut", None, None,
                          data.draw(st.sampled_from(["in", "out"])), angles, markers))
    return MeasurementSet("random", tuple(poses))


def test_writer_and_reader_round_trip(tmp_path):
    """Any measurement set written by measurements_to_toml reads back to the same values
    (to the writer's 6 decimals)."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
    from modten_design.calibration import measurements_to_toml

    robot = load_robot(ROBOT)
    path = tmp_path / "rt.toml"

    @settings(max_examples=40, deadline=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(st.data())
    def check(data):
        ms = _random_set(data)
        path.write_text(measurements_to_toml(ms))
        back = load_measurements(path, robot)
        assert back.n_poses == ms.n_poses
        for a, b in zip(ms.poses, back.poses):
            assert a.name == b.name and a.sliding == b.sliding and a.pull_zero == b.pull_zero
            assert b.tensions == pytest.approx(a.tensions, abs=1e-6)
            assert b.pulls == pytest.approx(a.pulls, abs=1e-9)
            assert (a.angles is None) == (b.angles is None)
            if a.angles is not None:
                assert b.angles.joints == a.angles.joints
                assert np.allclose(b.angles.theta, a.angles.theta, atol=1e-7)
                assert np.allclose(b.angles.lam, a.angles.lam, atol=1e-7)
                assert b.angles.sd == pytest.approx(a.angles.sd, rel=1e-5)
            assert len(a.markers) == len(b.markers)
            for m, mb in zip(a.markers, b.markers):
                assert mb.module == m.module
                assert np.allclose(mb.position, m.position, atol=1e-9)
                assert np.allclose(mb.sd, m.sd, rtol=1e-5)

    check()
