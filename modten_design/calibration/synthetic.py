"""Synthetic measurement sets (a hidden robot, forward solves, noise) and their TOML text.

For tests, the notebook, the benchmark and the bundled example: the "measurements" come
from :func:`~modten_design.statics.solve_shape` of a robot with hidden parameter values,
independently of the calibration's own residuals.
"""
from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..units import DEG, MM
from .measurements import JointAngleData, Marker, MeasurementSet, Pose

__all__ = ["synthetic_measurements", "measurements_to_toml", "write_example_measurements",
           "EXAMPLE_TRUTH", "EXAMPLE_MEASUREMENTS_COMMAND"]

#: The hidden values of ``examples/measurements_example.toml`` (robot examples/modten10.toml):
#: section stiffness scales (sections 1-3, 4-6, 7-10), capstan μ, tendon zero offsets (m).
EXAMPLE_TRUTH = {"section_scale": (0.8, 1.15, 0.9), "friction": 0.08,
                 "tendon_zero": {"T1": 1.5e-3}}
EXAMPLE_MEASUREMENTS_COMMAND = (
    "python -c \"from modten_design.calibration.synthetic import "
    "write_example_measurements; write_example_measurements("
    "'examples/measurements_example.toml', force=True)\"")


def synthetic_measurements(robot, loads, *, angle_sd=None, markers=(), marker_sd=None,
                           friction=None, tendon_zero=None, base_rotation=None,
                           joints=None, seed: int = 0, name: str = "synthetic",
                           description: str = "") -> MeasurementSet:
    """Measure ``robot`` (the hidden truth) in the poses ``loads``.

    Parameters
    ----------
    robot : Robot
        The truth: its stiffness, geometry and tendons are what a calibration should find.
    loads : sequence of dict
        Per pose: ``name``, ``tensions`` (N) or ``pulls`` (m, from ``pull_zero``: "taut" or
        "motor"), ``gravity`` (3,) m/s² in the base frame (default the robot's),
        ``sliding``.
    angle_sd : float, optional
        Joint-angle noise per tangent axis, rad (:func:`perturb_angles`); None: no angles.
    markers : sequence of (module 0-based, offset (3,) m or None)
        Markers measured in every pose (None offset: the top face's centre).
    marker_sd : float, m
    friction : float, optional
        True capstan μ.
    tendon_zero : dict name -> m, optional
        True zero offsets: a pull from the motor's zero is ``pull − offset`` from taut.
    base_rotation : (3,) rad, optional
        True mounting error (R = Rz Ry Rx): markers are seen through R, gravity acts as Rᵀg.
    joints : sequence of 0-based joints, optional
        Only these joints' angles are "measured" (default all).
    seed : int
    """
    from ..conventions import perturb_angles
    from ..statics import solve_shape
    from .params import base_rotation as rot

    if markers and not (marker_sd and marker_sd > 0):
        raise ParameterError("marker_sd must be > 0 (m) when markers are measured")
    rng = np.random.default_rng(seed)
    R = rot(list(base_rotation)) if base_rotation is not None else np.eye(3)
    zero = dict(tendon_zero or {})
    poses = []
    for k, ld in enumerate(loads):
        pname = ld.get("name", f"pose {k + 1}")
        tensions = dict(ld.get("tensions", {}))
        pulls = dict(ld.get("pulls", {}))
        pull_zero = ld.get("pull_zero", "taut")
        true_pulls = {nm: max(v - (zero.get(nm, 0.0) if pull_zero == "motor" else 0.0), 0.0)
                      for nm, v in pulls.items()}
        g = np.asarray(ld.get("gravity", robot.gravity), float)
        sliding = ld.get("sliding", "in")
        shape = solve_shape(robot, tensions=tensions or None, pulls=true_pulls or None,
                            gravity=R.T @ g, contact=False, planar=False,
                            friction=friction if friction else None, sliding=sliding)
        angles = None
        if angle_sd is not None:
            th, la = perturb_angles(shape.theta, shape.lam, angle_sd, seed=seed * 1000 + k)
            js = tuple(range(robot.n_modules)) if joints is None else tuple(joints)
            angles = JointAngleData(js, th[list(js)], la[list(js)], float(angle_sd),
                                    listed=joints is not None)
        mks = []
        for i, off in markers:
            o = np.array([0.0, 0.0, robot.modules[i].segment.length]) if off is None \
                else np.asarray(off, float)
            F = shape.frames[i]
            x = R @ (F[:3, 3] + F[:3, :3] @ o)
            mks.append(Marker(int(i), None if off is None else o,
                              x + rng.normal(0.0, marker_sd, 3), np.full(3, marker_sd)))
        poses.append(Pose(pname, tensions, pulls, pull_zero,
                          g if "gravity" in ld else None, None, sliding, angles, tuple(mks)))
    return MeasurementSet(name, tuple(poses), "<synthetic>", description)


def _num(x) -> str:
    return repr(round(float(x), 6))


def _vec(v, scale) -> str:
    return "[" + ", ".join(_num(x / scale) for x in v) + "]"


def measurements_to_toml(ms: MeasurementSet, comments=()) -> str:
    """The TOML text of a measurement set (units in the keys), ``comments`` at the top."""
    out = [f"# {c}".rstrip() for c in comments]
    out.append(f"name = \"{ms.name}\"")
    if ms.description:
        out.append(f"description = \"{ms.description}\"")
    for pose in ms.poses:
        out += ["", "[[pose]]", f"name = \"{pose.name}\""]
        if pose.tensions:
            out.append("tensions_n = { " + ", ".join(f"{k} = {_num(v)}"
                                                     for k, v in pose.tensions.items()) + " }")
        if pose.pulls:
            out.append("pulls_mm = { " + ", ".join(f"{k} = {_num(v / MM)}"
                                                   for k, v in pose.pulls.items()) + " }")
            out.append(f"pull_zero = \"{pose.pull_zero}\"")
        if pose.gravity is not None:
            out.append(f"gravity_m_s2 = {_vec(pose.gravity, 1.0)}")
        if pose.sliding != "in":
            out.append(f"sliding = \"{pose.sliding}\"")
        a = pose.angles
        if a is not None:
            if a.listed:
                out.append("joints = [" + ", ".join(str(j + 1) for j in a.joints) + "]")
            out.append(f"theta_deg = {_vec(a.theta, DEG)}")
            out.append(f"lambda_deg = {_vec(a.lam, DEG)}")
            out.append(f"angle_sd_deg = {_num(a.sd / DEG)}")
        for m in pose.markers:
            out += ["", "[[pose.marker]]", f"module = {m.module + 1}"]
            if m.name:
                out.append(f"name = \"{m.name}\"")
            if m.offset is not None:
                out.append(f"offset_mm = {_vec(m.offset, MM)}")
            out.append(f"position_mm = {_vec(m.position, MM)}")
            out.append(f"sd_mm = {_num(m.sd[0] / MM)}")
    return "\n".join(out) + "\n"


def write_example_measurements(path, *, force: bool = False):
    """Write the bundled synthetic example (:data:`EXAMPLE_TRUTH` hidden in
    examples/modten10.toml; joint angles with 0.5° noise per axis at six tension levels of
    T1 and T3, two of them with a tip marker; two pulls of T1 from the motor's zero seen by
    markers on modules 5 and 10, 0.5 mm noise)."""
    from ..files import atomic_write
    from ..resources import bundled_path
    from ..robot import load_robot
    from ..units import MM

    robot = load_robot(bundled_path("examples") / "modten10.toml")
    secs = np.repeat(EXAMPLE_TRUTH["section_scale"], [3, 3, 4])
    truth = robot.with_stiffnesses(robot.stiffnesses() * secs)
    tens = [{"name": f"T1 {t} N", "tensions": {"T1": t}} for t in (0.2, 0.4, 0.6, 0.8)] + \
        [{"name": f"T3 {t} N released", "tensions": {"T3": t}, "sliding": "out"}
         for t in (0.3, 0.6)]
    a = synthetic_measurements(truth, tens, angle_sd=0.5 * DEG,
                               friction=EXAMPLE_TRUTH["friction"], seed=7)
    pulls = [{"name": f"T1 pulled {p} mm", "pulls": {"T1": p * MM}, "pull_zero": "motor"}
             for p in (5.0, 8.0)]
    b = synthetic_measurements(truth, pulls, markers=[(4, None), (9, None)],
                               marker_sd=0.5 * MM, friction=EXAMPLE_TRUTH["friction"],
                               tendon_zero=EXAMPLE_TRUTH["tendon_zero"], seed=8)
    ms = MeasurementSet("modten10-synthetic", a.poses + b.poses, "<synthetic>",
                        "SYNTHETIC: forward solves of examples/modten10.toml with hidden "
                        "parameters plus noise, not a real robot")
    text = measurements_to_toml(ms, comments=(
        "SYNTHETIC measurement set (not a real robot): examples/modten10.toml with hidden",
        "section stiffness scales 0.8, 1.15, 0.9 (sections 1-3, 4-6, 7-10), capstan friction",
        "mu = 0.08 and a 1.5 mm zero offset of T1's motor, measured by forward solves",
        "(modten_design.calibration.synthetic_measurements) plus noise: joint angles 0.5 deg per",
        "axis, markers 0.5 mm.  Generated by:",
        "  " + EXAMPLE_MEASUREMENTS_COMMAND,
        "Try: modten calibrate examples/modten10.toml examples/measurements_example.toml \\",
        "       --fit section_scale,friction,tendon_zero",
        "Units are in the key names; modules and joints are 1-based."))
    return atomic_write(path, text, force=force)
