"""Joint angles from gravity: the exact inverse of the project's kinematics, and the
published formula's azimuth error under the minimal rotation (tan θ_label = cos λ tan θ)."""
import numpy as np
import pytest

from modten_design.conventions import robot_frames
from modten_design.robot import JointSpec, Module, Robot, SegmentSpec
from modten_design.sensing import SensingSpec, gravity_labels, joint_accel, coordinates_of

DEG = np.pi / 180
SPEC = SensingSpec()


def _rig_robot():
    m = Module(JointSpec(0.024, stiffness=0.2), SegmentSpec(0.035, 0.03, 0.016))
    return Robot("rig", (m,), gravity=(0, 0, -9.81))


def _accel_from_physics(theta, lam):
    """The accelerometer of the upper segment, from the physics model's frames."""
    robot = _rig_robot()
    out = []
    for th, la in zip(theta, lam):
        R = robot_frames(robot, [th], [la]).frames[0, :3, :3]      # base <- segment 1
        out.append(SPEC.sensor_axes @ R.T @ np.array([0, 0, 9.81]))
    return np.array(out)


def test_the_exact_labels_invert_the_physics_kinematics():
    rng = np.random.default_rng(0)
    theta = rng.uniform(-np.pi, np.pi, 25)
    lam = rng.uniform(0.5 * DEG, 60 * DEG, 25)
    th, la = gravity_labels(_accel_from_physics(theta, lam), SPEC)
    np.testing.assert_allclose(la, lam, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (th - theta))), 0, atol=1e-11)
    # and the sensing package's own accelerometer model is the same
    a = joint_accel(SPEC, coordinates_of(theta, lam), g=9.81)
    np.testing.assert_allclose(a, _accel_from_physics(theta, lam), atol=1e-12)


def test_the_published_formula_is_off_in_azimuth_by_cos_lambda():
    theta = np.linspace(-170, 170, 35) * DEG
    for lam_deg in (10.0, 30.0):
        lam = np.full_like(theta, lam_deg * DEG)
        th, la = gravity_labels(_accel_from_physics(theta, lam), SPEC, method="published")
        np.testing.assert_allclose(la, lam, atol=1e-12)
        # the paper's labels: tan θ_label = cos λ tan θ (same quadrant)
        expect = np.arctan2(np.cos(lam) * np.sin(theta), np.cos(theta))
        np.testing.assert_allclose(th, expect, atol=1e-12)
    worst = np.arctan(np.tan(45 * DEG)) - np.arctan(np.cos(30 * DEG) * np.tan(45 * DEG))
    assert worst / DEG == pytest.approx(4.11, abs=0.01)      # 4.1° at λ = 30°


def test_the_published_formula_is_exact_for_roll_pitch_kinematics():
    """With R = Rx(φ) Ry(ψ) (a universal joint) the paper's atan2(−r_x r_z, r_y) recovers the
    direction of the upper axis that its roll/pitch derivation defines."""
    rng = np.random.default_rng(1)
    for _ in range(10):
        phi, psi = rng.uniform(-0.4, 0.4, 2)
        cx, sx, cy, sy = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
        Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        R = Rx @ Ry
        a = SPEC.sensor_axes @ R.T @ np.array([0, 0, 9.81])
        th, la = gravity_labels(a, SPEC, method="published")
        r = np.diag([1, -1, -1]) @ a / 9.81
        assert float(th) == pytest.approx(np.arctan2(-r[0] * r[2], r[1]), abs=1e-12)
        assert float(la) == pytest.approx(np.arccos(R[2, 2]), abs=1e-12)


def test_unknown_method_and_bad_input():
    from modten_design.errors import ParameterError
    with pytest.raises(ParameterError, match="method"):
        gravity_labels([0, 0, -9.81], method="roll")
    with pytest.raises(ParameterError, match="non-zero"):
        gravity_labels([0, 0, 0])
