"""Robot dataclasses and the TOML format."""
import math

import numpy as np
import pytest

from modten_design import bundled_path
from modten_design.errors import ParameterError
from modten_design.robot import (JointSpec, Module, Robot, SegmentSpec, Tendon, load_robot,
                                 robot_from_dict, save_robot, torsion_ratio)
from modten_design.units import NMM_PER_DEG

EXAMPLE = bundled_path("examples") / "modten10.toml"


def test_example_is_the_papers_ten_module_robot():
    r = load_robot(EXAMPLE)
    assert r.n_modules == 10
    np.testing.assert_allclose(r.necks * 1e3, [7] * 3 + [5] * 3 + [3.5] * 4)
    assert r.tendon_names == ("T1", "T2", "T3", "T4")
    np.testing.assert_allclose([math.degrees(t.angle) for t in r.tendons], [0, 90, 180, 270])
    assert all(t.end_module == 9 for t in r.tendons)           # 1-based 10 in the file
    # 59 mm pivot-to-pivot pitch of the release's ROS chain (12 mm + 47 mm)
    np.testing.assert_allclose(r.pitch()[:-1], 0.059, atol=1e-15)
    np.testing.assert_allclose(r.modules[0].joint.pivot_offset, 0.012)
    assert math.isclose(r.bend_limit, math.radians(30))


def small_dict(**top):
    d = {"name": "r", "gravity": [0.0, 0.0, -9.81],
         "defaults": {"joint_length_mm": 24.0, "segment_length_mm": 35.0,
                      "segment_mass_g": 30.0, "segment_radius_mm": 16.0,
                      "stiffness_nmm_per_deg": 4.0},
         "section": [{"count": 2}, {"count": 1, "stiffness_nmm_per_deg": 2.0}],
         "tendon": [{"name": "T1", "radius_mm": 11.0, "angle_deg": 0.0}]}
    d.update(top)
    return d


def test_units_and_defaults():
    r = robot_from_dict(small_dict())
    np.testing.assert_allclose(r.stiffnesses(), np.array([4, 4, 2]) * NMM_PER_DEG)
    np.testing.assert_allclose(r.torsion_stiffnesses(), r.stiffnesses() * torsion_ratio())
    assert r.tendons[0].end_module == 2                         # default: the last module
    assert r.modules[0].segment.mass == pytest.approx(0.030)
    assert r.modules[0].segment.com == pytest.approx(0.0175)
    assert np.isnan(r.necks).all()


def test_given_stiffness_wins_over_the_neck():
    m = Module(JointSpec(0.024, neck_diameter=0.005, stiffness=0.3),
               SegmentSpec(0.035, 0.03, 0.016))
    r = Robot("r", (m,), ())
    assert r.stiffnesses()[0] == 0.3 and np.isnan(r.necks[0])


def test_save_and_load_round_trip(tmp_path):
    d = small_dict(obstacle=[{"kind": "sphere", "center_mm": [0, 150, 250], "radius_mm": 60},
                             {"kind": "box", "center_mm": [1, 2, 3],
                              "half_extents_mm": [4, 5, 6], "rotation_deg": [10, 20, 30]},
                             {"kind": "plane", "point_mm": [0, 0, -5], "normal": [0, 0, 1]},
                             {"kind": "capsule", "a_mm": [0, 0, 0], "b_mm": [1, 0, 0],
                              "radius_mm": 2}])
    r = robot_from_dict(d)
    path = save_robot(r, tmp_path / "r.toml")
    with pytest.raises(FileExistsError):
        save_robot(r, path)
    r2 = load_robot(path)
    np.testing.assert_allclose(r2.stiffnesses(), r.stiffnesses())
    assert r2.tendons == r.tendons
    assert r2.gravity == r.gravity
    for a, b in zip(r.obstacles, r2.obstacles):
        assert a.kind == b.kind
        for name in a.__dataclass_fields__:
            np.testing.assert_allclose(np.asarray(getattr(a, name)),
                                       np.asarray(getattr(b, name)), atol=1e-12)
    ex = load_robot(EXAMPLE)
    save_robot(ex, tmp_path / "ex.toml")
    ex2 = load_robot(tmp_path / "ex.toml")
    np.testing.assert_allclose(ex2.necks, ex.necks)


def test_copies():
    r = robot_from_dict(small_dict())
    k = r.with_stiffnesses([0.1, 0.2, 0.3])
    np.testing.assert_allclose(k.stiffnesses(), [0.1, 0.2, 0.3])
    np.testing.assert_allclose(r.stiffnesses(), np.array([4, 4, 2]) * NMM_PER_DEG)
    n = r.with_necks([0.004, 0.005, 0.006])
    np.testing.assert_allclose(n.necks, [0.004, 0.005, 0.006])
    s = r.with_segment_lengths([0.03, 0.04, 0.05])
    assert s.modules[2].segment.length == 0.05 and s.modules[2].segment.com == 0.025
    with pytest.raises(ParameterError, match="3 values"):
        r.with_stiffnesses([0.1, 0.2])


@pytest.mark.parametrize("mutate,match", [
    (lambda d: d["defaults"].update(segment_lenght_mm=1.0),
     r"unknown key 'segment_lenght_mm' in \[defaults\].*did you mean 'segment_length_mm'"),
    (lambda d: d["section"][1].update(nek_mm=3.0),
     r"unknown key 'nek_mm' in \[\[section\]\] #2.*did you mean 'neck_mm'"),
    (lambda d: d["tendon"][0].update(radius=3.0),
     r"unknown key 'radius' in \[\[tendon\]\] #1.*did you mean 'radius_mm'"),
    (lambda d: d.update(gravty=[0, 0, 0]),
     r"unknown key 'gravty' in the top-level table.*did you mean 'gravity'"),
    (lambda d: d["defaults"].pop("segment_mass_g"),
     r"missing key 'segment_mass_g' in \[\[section\]\] #1"),
    (lambda d: d["tendon"][0].pop("angle_deg"), r"missing key 'angle_deg' in \[\[tendon\]\]"),
    (lambda d: d["tendon"][0].update(end_module=4),
     r"end_module in \[\[tendon\]\] 'T1' must be within 1..3"),
    (lambda d: d["tendon"][0].update(radius_mm="x"), r"radius_mm .* must be a number"),
    (lambda d: d.update(obstacle=[{"kind": "cone"}]), r"kind in \[\[obstacle\]\] #1"),
    (lambda d: d.update(obstacle=[{"kind": "sphere", "center_mm": [0, 0, 0],
                                   "radius": 3}]),
     r"unknown key 'radius' in \[\[obstacle\]\] #1 \(sphere\)"),
    (lambda d: d["defaults"].update(joint_length_mm=float("nan")), r"joint_length_mm.*finite"),
])
def test_bad_robot_files_name_the_key_and_table(mutate, match):
    d = small_dict()
    mutate(d)
    with pytest.raises(ParameterError, match=match):
        robot_from_dict(d, source="bad.toml")


def test_bad_file(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        load_robot(tmp_path / "none.toml")
    p = tmp_path / "broken.toml"
    p.write_text("name = \n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_robot(p)


def test_tendon_past_the_last_module():
    m = Module(JointSpec(0.024, stiffness=0.3), SegmentSpec(0.035, 0.03, 0.016))
    with pytest.raises(ParameterError, match="past the last module"):
        Robot("r", (m, m), (Tendon("T1", 0.011, 0.0, 2),))
    with pytest.raises(ParameterError, match="used twice"):
        Robot("r", (m, m), (Tendon("T1", 0.011, 0.0, 1), Tendon("T1", 0.011, 1.0, 1)))


def test_stiffness_table_law_file_and_fea_data(tmp_path):
    from modten_design.stiffness import default_law
    fea = bundled_path("fea_data")
    if not any(fea.glob("*.csv")):
        pytest.skip("no bundled FEA tables")
    law = default_law()
    law.save(tmp_path / "law.json")
    text = EXAMPLE.read_text()
    (tmp_path / "a.toml").write_text(text + '\n[stiffness]\nlaw_file = "law.json"\n')
    r = load_robot(tmp_path / "a.toml")
    np.testing.assert_allclose(r.stiffnesses(), law.stiffness(r.necks), rtol=1e-12)
    (tmp_path / "b.toml").write_text(text + f'\n[stiffness]\nfea_data = "{fea}"\n'
                                     'kind = "quadratic"\n')
    r2 = load_robot(tmp_path / "b.toml")
    assert r2.law().kind == "quadratic"
    assert np.all(np.diff(r2.stiffnesses()[[0, 3, 6]]) < 0)     # thinner neck, softer
    (tmp_path / "c.toml").write_text(text + '\n[stiffness]\nlaw_fle = "x.json"\n')
    with pytest.raises(ParameterError, match=r"law_fle.*\[stiffness\].*law_file"):
        load_robot(tmp_path / "c.toml")


# ------------------------------------------------------------------ plausibility, strict types
@pytest.mark.parametrize("mutate, match", [
    (lambda d: d["tendon"][0].update(radius_mm=40.0),
     r"bad.toml: radius_mm in \[\[tendon\]\] 'T1' is 40 mm, outside module 1's segment"),
    (lambda d: d["defaults"].update(segment_com_mm=-5000.0),
     r"segment_com_mm in \[\[section\]\] #1 must be >= 0 \(the centre of mass lies inside"),
    (lambda d: d["defaults"].update(segment_com_mm=35.5), r"segment_com_mm .* <= 35"),
    (lambda d: d["defaults"].update(joint_length_mm=1e6),
     r"joint_length_mm .* <= 1000 \(a printed joint longer than any printer"),
    (lambda d: d["defaults"].update(joint_length_mm=True), r"joint_length_mm .* a number"),
    (lambda d: d["defaults"].update(joint_length_mm="24"),
     r"joint_length_mm .* a number, got '24' \(write it without quotes\)"),
    (lambda d: d["defaults"].update(joint_length_mm=1e300), r"joint_length_mm .* <= 1000"),
    (lambda d: d["tendon"][0].update(stiffness_n_per_mm=1e300), r"stiffness_n_per_mm .* plausible"),
    (lambda d: d.update(bend_limit_deg=1000.0), r"bend_limit_deg .* <= 180"),
    (lambda d: d["defaults"].update(stiffness_nmm_per_deg=1e10),
     r"stiffness_nmm_per_deg .* <= 1e\+06"),
    (lambda d: d["section"][0].update(count=100000000), r"count in \[\[section\]\] #1 .* <= "),
    (lambda d: d["tendon"][0].update(name="T\x01"), r"name in \[\[tendon\]\] #1 .* control"),
    (lambda d: d.update(name="r\x1b[0m"), r"name in the top-level table .* control"),
    (lambda d: d.update(stiffness={"kind": "bogus"}), r"bad.toml: kind in \[stiffness\] must"),
    (lambda d: d.update(stiffness={"fea_data": ["a"]}), r"fea_data in \[stiffness\] .* string"),
    (lambda d: d.update(stiffness=5), r"stiffness: expected a table, got 5"),
    (lambda d: d.update(tendon=5), r"tendon: expected an array of tables, got 5"),
    (lambda d: d.update(gravity=[0.0, 0.0, 1e5]), r"gravity .* <= 1000"),
])
def test_nonsense_is_refused_with_the_reason(mutate, match):
    d = small_dict()
    mutate(d)
    with pytest.raises(ParameterError, match=match):
        robot_from_dict(d, source="bad.toml")


def test_a_neck_outside_the_law_names_the_section():
    d = small_dict()
    d["defaults"].pop("stiffness_nmm_per_deg")
    d["section"] = [{"count": 2, "neck_mm": 5.0}, {"count": 1, "neck_mm": 2.5}]
    with pytest.raises(ParameterError, match=r"neck_mm in \[\[section\]\] #2 \(module 3\) is "
                                             r"2.5 mm, outside the stiffness law's range 3–7"):
        robot_from_dict(d, source="bad.toml")


def test_the_written_robot_carries_its_law(tmp_path):
    """A robot whose law came from a law file is reproduced by the written file alone."""
    from dataclasses import replace

    from modten_design.stiffness import default_law
    law = default_law("power")
    law = replace(law, coefficients=(law.coefficients[0] * 1.7, law.coefficients[1]))
    law.save(tmp_path / "law.json")
    d = small_dict()
    d["defaults"].pop("stiffness_nmm_per_deg")
    d["section"] = [{"count": 2, "neck_mm": 4.123456789}, {"count": 1, "neck_mm": 6.5}]
    d["stiffness"] = {"law_file": "law.json"}
    r = robot_from_dict(d, source="x.toml", base_dir=tmp_path)
    out = tmp_path / "out"
    path = save_robot(r, out / "r.toml")
    (tmp_path / "law.json").unlink()
    again = load_robot(path)
    assert again.law().kind == "power" and again.law().range == law.range
    np.testing.assert_allclose(again.stiffnesses(), r.stiffnesses(), rtol=1e-14)
    assert not np.allclose(again.stiffnesses(), r.with_(stiffness_law=None).stiffnesses())
    assert again.necks[0] == r.necks[0]                    # 15 digits survive the file


def test_a_nonlinear_robot_writes_its_cubic_terms(tmp_path):
    d = small_dict()
    d["defaults"].pop("stiffness_nmm_per_deg")
    d["section"] = [{"count": 3, "neck_mm": 5.0}]
    d["stiffness"] = {"nonlinear": True}
    r = robot_from_dict(d)
    assert r.nonlinear
    again = load_robot(save_robot(r, tmp_path / "n.toml"))
    np.testing.assert_allclose(again.cubic_stiffnesses(), r.cubic_stiffnesses(), rtol=1e-13)
    np.testing.assert_allclose(again.stiffnesses(), r.stiffnesses(), rtol=1e-13)


def test_an_inline_law_is_checked_like_a_law_file():
    d = small_dict()
    d["defaults"].pop("stiffness_nmm_per_deg")
    d["section"] = [{"count": 3, "neck_mm": 5.0}]
    good = {"kind": "quadratic", "coefficients_nmm_per_deg": [0.5, -0.2, 0.15],
            "range_mm": [3.0, 7.0]}
    assert robot_from_dict({**d, "stiffness": {"law": good}}).law().kind == "quadratic"
    for bad, match in [({"range_mm": "37"}, r"range_mm in \[stiffness.law\] must be a list"),
                       ({"coefficients_nmm_per_deg": "12"}, r"coefficients_nmm_per_deg"),
                       ({"coefficients_nmm_per_deg": [5.0, -2.0, 0.1]},
                        r"\[stiffness.law\]: the quadratic law gives a stiffness <= 0"),
                       ({"kind": "bogus"}, r"kind in \[stiffness.law\] must be one of")]:
        with pytest.raises(ParameterError, match=match):
            robot_from_dict({**d, "stiffness": {"law": {**good, **bad}}}, source="bad.toml")


def test_a_robot_in_a_results_folder_needs_the_whole_folder(tmp_path):
    from modten_design.files import OutputPlan, atomic_write
    r = robot_from_dict(small_dict())
    with OutputPlan() as plan:
        save_robot(r, tmp_path / "r.toml", manifest="manifest.json")
        atomic_write(tmp_path / "plot.png", b"png")
        plan.write_manifest(tmp_path / "manifest.json")
    assert load_robot(tmp_path / "r.toml").n_modules == 3
    (tmp_path / "plot.png").write_bytes(b"PNG")
    with pytest.raises(ParameterError, match=r"r.toml: the design folder .* disagrees"):
        load_robot(tmp_path / "r.toml")
    (tmp_path / "manifest.json").unlink()
    with pytest.raises(ParameterError, match=r"incomplete: its manifest manifest.json is "
                                             "missing"):
        load_robot(tmp_path / "r.toml")


def test_unreadable_robot_files_are_one_error(tmp_path):
    p = tmp_path / "r.toml"
    p.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(ParameterError, match=r"r.toml: not UTF-8 text"):
        load_robot(p)
    with pytest.raises(ParameterError, match="is a folder"):
        load_robot(tmp_path)


def test_the_api_is_as_strict_as_the_file():
    for bad in ("24", True, float("nan")):
        with pytest.raises(ParameterError, match="joint length"):
            JointSpec(bad, stiffness=0.3)
    with pytest.raises(ParameterError, match="segment mass"):
        SegmentSpec(0.035, "0.03", 0.016)
