# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 05 · Comparing a predicted shape with measured joint angles
#
# **Goal.** Read a table of per-joint angles, as the ModTen robot estimates them in situ from
# its accelerometers, predict the same pose with the statics model, and compare the two
# shapes the way the paper does: the position RMSE of the whole robot (the paper: 0.0255 m
# for a free planar curl, 0.0395 m for a curl blocked by an obstacle).
#
# **Assumptions.**
# - **The bundled `examples/measured_curl.csv` is synthetic, not a measurement**: the paper
#   published no per-joint angles. It was made by solving the 10-module robot with joint
#   stiffnesses from the paper's *published* trend (2 N·mm/deg at a 3 mm neck to 8 at 7 mm)
#   under tendon T1 at 2 N and 4 N, then adding seeded noise of 2° per direction axis (its
#   header says all this and gives the command that regenerates it). It teaches the
#   workflow, it validates nothing.
# - Joint angles follow the ModTen convention: per joint, azimuth θ about the previous
#   segment's +z from +x and colatitude λ (the bend), with no twist.
# - Both shapes go through the same forward kinematics (the statics model's), so the
#   comparison measures the angles, not two different kinematic models.
# - The robot lies on the floor, so gravity is off (as in `modten10.toml`), and tendons are
#   frictionless.
#
# **Units.** SI inside (m, rad, N, N·m/rad); the CSV is in degrees, reports in mm and deg,
# each named so.

# %%
import time
_t0 = time.perf_counter()

import matplotlib.pyplot as plt
import numpy as np

from modten_design import bundled_path

# the bundled data: the repository's folders, or the installed package's copies
FEA_DATA = bundled_path("fea_data")
EXAMPLES = bundled_path("examples")

# %% [markdown]
# ## 1. Read the measured angles
#
# `read_measured_angles` reads the CSV (degrees; columns `pose, joint, theta_deg,
# lambda_deg`) and returns radians, one row per pose. Its comment lines are worth reading.

# %%
from modten_design.conventions import read_measured_angles

csv_path = EXAMPLES / "measured_curl.csv"
print("".join(line + "\n" for line in csv_path.read_text().splitlines()
              if line.startswith("#")))
measured = read_measured_angles(csv_path)
print("poses:", measured.poses, "| joints:", measured.n_joints)
for label in measured.poses:
    th, la = measured.pose(label)
    print(f"{label}: λ = {np.round(np.degrees(la), 1).tolist()} deg")

# %% [markdown]
# ## 2. Predict the same poses
#
# The poses are "T1 at 2 N" and "T1 at 4 N". `solve_shape` finds the static equilibrium
# under those tensions. Two versions of the robot:
#
# - **A**, the file as it is: its joints are given by their necks, so their stiffness comes
#   from the package's law fitted to *our* FE data (notebook 01);
# - **B**, the same robot with the stiffness of the published 2 → 8 N·mm/deg trend (a power
#   law through those two points), i.e. the stiffness the synthetic "measurement" was made
#   with.
#
# B should match to within the noise; A shows what a wrong stiffness law costs.

# %%
from modten_design.robot import load_robot
from modten_design.stiffness import PUBLISHED_RANGE
from modten_design.units import MM, NMM_PER_DEG

robot_a = load_robot(EXAMPLES / "modten10.toml")
(d3, d7), (k3, k7) = PUBLISHED_RANGE["neck_mm"], PUBLISHED_RANGE["k_nmm_per_deg"]
n_pub = np.log(k7 / k3) / np.log(d7 / d3)
k_pub = k3 * (robot_a.necks / MM / d3) ** n_pub * NMM_PER_DEG
robot_b = robot_a.with_stiffnesses(k_pub)

print(f"{'module':>6} {'neck mm':>8} {'A: our FE law':>14} {'B: published':>13}  [N·mm/deg]")
for i, (dn, ka, kb) in enumerate(zip(robot_a.necks, robot_a.stiffnesses(),
                                     robot_b.stiffnesses()), start=1):
    print(f"{i:6d} {dn / MM:8.1f} {ka / NMM_PER_DEG:14.3f} {kb / NMM_PER_DEG:13.3f}")

# %%
from modten_design.errors import ConvergenceError
from modten_design.statics import solve_shape

import re


def load_of(label):
    """The pose labels say the load: "T1_4N" is tendon T1 at 4 N."""
    m = re.fullmatch(r"(\w+?)_([0-9.]+)N", label)
    if m is None:
        raise ValueError(f"pose label {label!r} does not name a tendon load")
    return {m.group(1): float(m.group(2))}


shapes = {"A": {}, "B": {}}
for name, robot in (("A", robot_a), ("B", robot_b)):
    for label in measured.poses:
        try:
            s = solve_shape(robot, tensions=load_of(label))
        except ConvergenceError as exc:       # never returned as if converged
            # here the soft joints fold to ~95°, where T1's inner holes meet (the span's
            # length goes to 0) and the residual cannot drop below ~3e-10; the segment
            # faces would collide long before (the model has no self-contact). A looser
            # tol (N·m and N) shows that degenerate shape; it is not a physical answer.
            print(f"{name} {label}: ConvergenceError: {exc}; retrying with tol=1e-8 "
                  "(degenerate: holes meet)")
            s = solve_shape(robot, tensions=load_of(label), tol=1e-8)
        shapes[name][label] = s
        print(f"{name} {label}: converged {s.converged}, stable {s.stable}, "
              f"residual {s.residual:.1e}, largest bend {np.degrees(s.lam.max()):.1f}°, "
              f"tip {np.round(s.tip / MM, 1).tolist()} mm")
        for w in s.warnings:
            print("    warning:", w)

# %% [markdown]
# ## 3. Compare
#
# `compare_shape` runs the measured angles through the same forward kinematics and reports
# the position RMSE over the pivots and the tip (`shape_rmse`: root mean square of the point
# distances), the tip error, and the per-joint direction errors.

# %%
from modten_design.conventions import PAPER_RMSE_FREE, compare_shape

results = {}
print(f"{'robot':>5} {'pose':>6} {'RMSE mm':>8} {'tip mm':>7} {'dir RMSE °':>10}")
for name, robot in (("A", robot_a), ("B", robot_b)):
    for label, s in shapes[name].items():
        c = compare_shape(robot, s, *measured.pose(label))
        results[name, label] = c
        print(f"{name:>5} {label:>6} {c.rmse / MM:8.1f} {c.tip_error / MM:7.1f} "
              f"{np.degrees(c.direction_rmse):10.2f}")
print(f"\npaper, free curl (its pose estimator vs motion capture): "
      f"{PAPER_RMSE_FREE / MM:.1f} mm")

# %% [markdown]
# ## 4. Look at it
#
# Predicted shapes (lines) and the measured shape (dots) in the bending plane. For the
# published-stiffness robot the two lie on top of each other up to the noise; with our FE
# law the soft tip section curls far more than the "measurement", its joints bend far past
# the 30° up to which the law is known (the solver's warnings above say so), and at 4 N the
# curled tip may even pass through the segments below it: the statics model has no
# self-contact between segments. A converged equilibrium is not automatically a physical one.

# %%
from modten_design.conventions import robot_frames

def plane_xz(points):
    return points[:, 0] / MM, points[:, 2] / MM

fig, axes = plt.subplots(1, len(measured.poses), figsize=(5.5 * len(measured.poses), 5))
for ax, label in zip(np.atleast_1d(axes), measured.poses):
    meas = robot_frames(robot_b, *measured.pose(label))
    ax.plot(*plane_xz(meas.points()), "ko", ms=5, label="measured (synthetic)")
    for name, style in (("A", "C3--"), ("B", "C0-")):
        if label in shapes[name]:
            c = results[name, label]
            ax.plot(*plane_xz(shapes[name][label].points()), style, lw=2,
                    label=f"{name}: RMSE {c.rmse / MM:.0f} mm")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title(f"pose {label}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
plt.show()

# %%
label = measured.poses[-1]
c = results["B", label]
fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.5))
joints = np.arange(1, measured.n_joints + 1)
a1.bar(joints, np.degrees(c.direction_error))
a1.set_xlabel("joint (1 = base)")
a1.set_ylabel("direction error [deg]")
a1.set_title(f"B, pose {label}: per-joint direction error")
a2.plot(np.arange(1, len(c.point_errors) + 1), c.point_errors / MM, "o-")
a2.set_xlabel("point (pivots 1..n, then the tip)")
a2.set_ylabel("position error [mm]")
a2.set_title("errors accumulate toward the tip")
for a in (a1, a2):
    a.grid(alpha=0.3)
plt.show()

# %% [markdown]
# ## 5. How big is the noise's share?
#
# The "measurement" is the B prediction plus direction noise of 2° per axis
# (`perturb_angles`). Redoing that with other seeds shows the RMSE that noise alone produces
# on this robot: B's RMSE above should sit inside that spread, A's far outside it. The same
# reasoning on real data tells you whether a model error is larger than the sensing error.

# %%
from modten_design.conventions import perturb_angles

label = measured.poses[-1]
s = shapes["B"][label]
noise_rmse = []
for seed in range(20):
    th, la = perturb_angles(s.theta, s.lam, np.radians(2.0), seed=100 + seed)
    noise_rmse.append(compare_shape(robot_b, s, th, la).rmse)
noise_rmse = np.array(noise_rmse)
print(f"noise alone, pose {label}: RMSE {noise_rmse.mean() / MM:.1f} ± "
      f"{noise_rmse.std() / MM:.1f} mm over 20 seeds "
      f"(range {noise_rmse.min() / MM:.1f}–{noise_rmse.max() / MM:.1f} mm)")
print(f"B vs the file: {results['B', label].rmse / MM:.1f} mm")
if ("A", label) in results:
    print(f"A vs the file: {results['A', label].rmse / MM:.1f} mm")

# %% [markdown]
# ## What to take away
#
# - Compare shapes through one kinematic model; report the RMSE over the points, and the
#   per-joint direction errors that explain it.
# - On this synthetic file the statics model with the right stiffness reproduces the pose to
#   within the sensing noise, of the order of the paper's 25 mm; our FE law does not, because
#   its stiffness trend differs from the published one (notebook 01). On real measurements the
#   same comparison is how a stiffness law would be validated or calibrated.
# - The paper's RMSE is its *pose estimator* against motion capture; here both shapes come
#   from angles, so the numbers are of the same kind but not the same experiment.

# %%
print(f"notebook ran in {time.perf_counter() - _t0:.1f} s")
