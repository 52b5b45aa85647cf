# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 07 · Magnetic proprioception: joint angles from coils, the shape from all of them
#
# **Goal.** Sense the robot's own shape: simulate the coil and magnetometer readings of a
# 10-module ModTen robot, fit the two estimators (the physics model inverted by least
# squares, and the published MLP), estimate every joint's angles on held-out poses, chain them
# to the shape, and see what limits the accuracy and the rate.
#
# **Assumptions.**
# - Each segment carries a coil (12 mm tall, 19 mm diameter; the paper) and a board with an
#   ICM-20948; with only the coil below joint *j* on, the magnetometer above it sees a field
#   that depends on the joint's two angles. The hardware is the robot file's `[sensing]` table
#   (`docs/sensing.md`); its defaults mark what is assumed (turns, current, placement).
# - The coil is a finite thick solenoid (closed form in elliptic integrals; magpylib agrees to
#   1e-6). The joint is the project's no-twist minimal rotation about the joint centre
#   (the physics model's kinematics).
# - The data are simulated with nuisances the estimators do not know: unit-to-unit coil gain,
#   coil tilt, boards 2° crooked in their carriers, soft and hard iron, the Earth's field and
#   its drift, coil heating, noise and quantisation.
#
# **Units.** SI inside (T, m, rad); µT, mm and degrees in the files and the printouts, named
# in the variables (`tip_mm`, `err_deg`).

# %%
import time
_t0 = time.perf_counter()

import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from modten_design import bundled_path
from modten_design.conventions import direction
from modten_design.robot import load_robot
from modten_design.sensing import (Kinematics, Nuisances, SensingSpec, angles_of, chain_shape,
                                   coil_field, draw_units, fit_model, gravity_labels,
                                   joint_accel, coordinates_of, read_samples, simulate_rig,
                                   simulate_robot, write_samples)
from modten_design.sensing.schedules import SCHEDULES, schedule, schedule_period
from modten_design.sensing.simulate import statics_poses

robot = load_robot(bundled_path("examples") / "modten10.toml")
spec = SensingSpec()                     # the [sensing] defaults: the published hardware
print(spec)
n = robot.n_modules

# %% [markdown]
# ## The field a sensor sees
# The coil sits 20 mm below the joint centre, the magnetometer 16 mm above it: straight, about
# 36 mm apart. The field falls as the cube of the distance; its direction turns only about a
# third as fast as the joint bends.

# %%
z_mm = np.linspace(15, 80, 60)
b_ut = coil_field(spec.coil, np.column_stack([np.zeros_like(z_mm), np.zeros_like(z_mm),
                                              z_mm * 1e-3]))[:, 2] * 1e6
fig, ax = plt.subplots(figsize=(5, 3))
ax.semilogy(z_mm, b_ut)
ax.axvline(36, color="grey", ls=":")
ax.set_xlabel("distance on the coil's axis, mm")
ax.set_ylabel("B, µT")
ax.set_title("the coil's field (0.5 A, 300 turns)")
plt.show()

# %% [markdown]
# ## Labels from gravity, and the published formula's mismatch
# In a rig the lower segment stands upright, so the accelerometer of the upper one reads
# gravity. The exact inverse of the project's minimal rotation recovers (θ, λ) exactly; the
# paper's θ = atan2(−r_x r_z, r_y) is exact for roll–pitch kinematics and here gives
# tan θ_label = cos λ tan θ.

# %%
theta = np.radians(np.linspace(-180, 180, 361))
fig, ax = plt.subplots(figsize=(5, 3))
for lam_deg in (10, 20, 30):
    lam = np.full_like(theta, np.radians(lam_deg))
    acc = joint_accel(spec, coordinates_of(theta, lam))
    th_exact, _ = gravity_labels(acc, spec)
    th_pub, _ = gravity_labels(acc, spec, method="published")
    err_deg = np.degrees(np.angle(np.exp(1j * (th_pub - theta))))
    ax.plot(np.degrees(theta), err_deg, label=f"λ = {lam_deg}°")
    assert np.allclose(np.angle(np.exp(1j * (th_exact - theta))), 0, atol=1e-9)
ax.set_xlabel("true azimuth θ, deg")
ax.set_ylabel("published label − true, deg")
ax.legend()
plt.show()
print(f"largest published azimuth error at λ = 30°: {np.abs(err_deg).max():.1f}°")

# %% [markdown]
# ## Simulate, fit, estimate
# A training wobble of joint 1 on the rig (the published approach: one joint's data, reused
# for all), a short calibration wobble of every joint, and held-out robot poses: statics
# shapes for random tendon tensions, one coil at a time. Written as the CSV a real rig would
# write, then read back.

# %%
# 120 training waypoints, 16 a joint for the calibration, 20 held-out poses (the test suite,
# which only checks that the notebook runs, sets MODTEN_NOTEBOOK_QUICK=1: 40, 10 and 10, the
# same fits on fewer waypoints)
quick = bool(os.environ.get("MODTEN_NOTEBOOK_QUICK"))
n_train, n_cal, n_held = (40, 10, 10) if quick else (120, 16, 20)
rng = np.random.default_rng(7)
units = draw_units(n, Nuisances(), rng)
kin = Kinematics(robot)
folder = Path(tempfile.mkdtemp())
cols, _ = simulate_rig(spec, units, [1], waypoints=n_train, seed=1)
write_samples(folder / "train.csv", *cols)
cols, _ = simulate_rig(spec, units, range(1, n + 1), waypoints=n_cal, seed=2)
write_samples(folder / "cal.csv", *cols)
q_true = statics_poses(robot, n_held, rng)
write_samples(folder / "robot.csv", *simulate_robot(spec, units, kin, q_true, seed=3))
print(open(folder / "robot.csv").read().splitlines()[:3])

model = fit_model(spec, read_samples(folder / "train.csv"), read_samples(folder / "cal.csv"))
print(model)

# %% [markdown]
# Each joint's calibration moved its gravity labels by the board's fitted tilt; the turn
# of a board about its segment's axis stays at its prior: an upright rig is symmetric about
# the vertical, and so is the coil's field about the lower axis. (A rig tilted on purpose,
# `fit_model(..., rig_tilt=...)` or `modten sense fit --rig-tilt-deg 60`, breaks that
# symmetry and recovers the turn to ~0.1°: `docs/sensing.md`.)

# %%
for j, fit in list(model.fits.items())[:4]:
    print(f"joint {j}: labels moved {fit['label_shift_deg']:.2f}°, board turn σ "
          f"{fit['mount_turn_sigma_deg']:.1f}° (prior 2°)")

# %% [markdown]
# Both estimators on the held-out poses (20 here, 10 in the test suite;
# `benchmarks/bench_sensing.py` measures on 100).

# %%
held = read_samples(folder / "robot.csv")
th0, la0 = angles_of(q_true)
truth = chain_shape(kin, th0, la0)
m = q_true.shape[0]
for name in ("physics", "learned"):
    est = model.estimate(held, name)
    th, la = est.theta.reshape(m, n), est.lam.reshape(m, n)
    err_deg = np.degrees(np.arccos(np.clip(np.sum(direction(th, la) * direction(th0, la0),
                                                  axis=-1), -1, 1)))
    shape = chain_shape(kin, th, la)
    tip_mm = np.linalg.norm(shape.tip - truth.tip, axis=1) * 1e3
    print(f"{name:>8}: joint direction RMS {np.sqrt(np.mean(err_deg ** 2)):.2f}°, tip RMSE "
          f"{np.sqrt(np.mean(tip_mm ** 2)):.1f} mm (paper: 25.5 mm)")

# %% [markdown]
# ## The shape, with its uncertainty
# The physics estimator gives each joint a covariance; chained through the kinematics it
# becomes a position uncertainty along the robot.

# %%
est = model.estimate(held, "physics")
shape = chain_shape(kin, est.theta.reshape(m, n), est.lam.reshape(m, n),
                    est.cov.reshape(m, n, 2, 2))
k = int(np.argmax(np.linalg.norm(truth.tip[:, :2], axis=1)))        # the most bent pose
fig, ax = plt.subplots(figsize=(4, 5))
for s, style, label in ((truth, "k-o", "true"), (shape, "C1--s", "sensed")):
    pts = np.vstack([np.zeros(3), s.pivots[k], s.tip[k]]) * 1e3
    ax.plot(pts[:, 0], pts[:, 2], style, ms=3, label=label)
ax.set_aspect("equal")
ax.set_xlabel("x, mm")
ax.set_ylabel("z, mm")
ax.legend()
plt.show()
print(f"tip σ of that pose: {shape.sigma[k, -1] * 1e3:.1f} mm")

# %% [markdown]
# ## Schedules: how fast
# The paper reads one coil at a time: ~80 ms a joint, 1.25 Hz for 10 joints. With all coils
# on together each sensor also sees its own segment's coil (a fixed few hundred µT, measured
# once) and the neighbours' (known given the shape): the angles follow from a joint solve.

# %%
for name in SCHEDULES:
    rates = [1 / schedule_period(spec, schedule(name, k)) for k in (10, 30)]
    print(f"{name:>14}: {rates[0]:5.2f} Hz at 10 modules, {rates[1]:5.2f} Hz at 30 "
          f"(bus {spec.read_per_sensor * 1e3:g} ms a sensor)")
print(f"notebook ran in {time.perf_counter() - _t0:.0f} s")
