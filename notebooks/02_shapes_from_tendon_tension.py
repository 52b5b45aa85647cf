# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 02 · Predicting shapes from tendon tension
#
# **Goal.** Predict the static shape of a tendon-driven stack of hourglass joints from the
# tendon tensions: first one joint against a hand calculation, then planar curls of the
# 10-module ModTen robot, a 3D shape, the effect of gravity, tendons under displacement
# control that go slack, and contact with an obstacle.
#
# **Assumptions** (the model of `modten_design.physics`, solved by `statics.solve_shape`).
# - Each soft joint is a ball joint at its centre with constant length and no twist (the
#   paper's pivot model; motion capture put the next segment on a hemisphere to 0.5 mm).
# - Each joint is a linear rotational spring, M = kθ, with k from the stiffness law of
#   notebook 01 (known up to 30°; the solver warns beyond).
# - Segments are rigid; tendons are frictionless and run straight between holes at their
#   routing radius on the segment faces; a tendon can pull, never push.
# - Loads are static: tendon tension (or pull-in length), gravity, point forces; contacts
#   are frictionless and without penetration. Segments do not collide with each other.
#
# **Units.** SI inside: m, rad, N, N·m/rad, m/s². Plots and printed tables use mm and deg.

# %%
import time
_t0 = time.perf_counter()

import matplotlib.pyplot as plt
import numpy as np

from modten_design import bundled_path

# the bundled data: the repository's folders, or the installed package's copies
FEA_DATA = bundled_path("fea_data")
EXAMPLES = bundled_path("examples")

# %%
from modten_design.plotting.shape import plot_shape
from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon, load_robot
from modten_design.statics import solve_shape
from modten_design.units import DEG, MM, NMM_PER_DEG


def plot_family(shapes, labels, ax, title=""):
    """The backbones of several planar shapes in their x–z plane (mm)."""
    for s, label in zip(shapes, labels):
        p = s.points() / MM
        ax.plot(p[:, 0], p[:, 2], "o-", ms=3, label=label)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


# %% [markdown]
# ## 1. One joint, by hand and by the solver
#
# A tendon at radius r passes through holes at a distance a = h/2 from the pivot on both
# sides of a joint of length h. Bent by θ toward the tendon, its straight run between the
# holes has the moment arm m(θ) = r cos(θ/2) + a sin(θ/2) (docs/references.md,
# "Tendon mechanics"), so the equilibrium is **kθ = T m(θ)**, one equation we can solve with a
# scalar root finder. The solver must agree to round-off.

# %%
from scipy.optimize import brentq

k, r, h = 0.2, 11 * MM, 24 * MM            # N·m/rad, m, m
one = Robot("one joint",
            (Module(JointSpec(h, stiffness=k), SegmentSpec(35 * MM, 0.030, 16 * MM)),),
            (Tendon("T1", r, 0.0, end_module=0),), gravity=(0, 0, 0))
print(f"{'T N':>5} {'solver θ deg':>13} {'by hand θ deg':>14} {'difference rad':>15}")
for T in (0.5, 2.0, 5.0, 10.0):
    s = solve_shape(one, tensions={"T1": T})
    by_hand = brentq(lambda t: k * t - T * (r * np.cos(t / 2) + h / 2 * np.sin(t / 2)),
                     0.0, np.pi)
    print(f"{T:5.1f} {s.lam[0] / DEG:13.6f} {by_hand / DEG:14.6f} {s.lam[0] - by_hand:15.1e}")
    assert abs(s.lam[0] - by_hand) < 1e-9

# %% [markdown]
# ## 2. The 10-module robot: planar curls
#
# `examples/modten10.toml` is the paper's robot: 10 modules in three sections of decreasing
# stiffness (necks 7, 5 and 3.5 mm, from base to tip; which necks the paper used is not
# published, the file says what it assumes), four tendons at ±x, ±y, and no gravity (it lies
# on the floor, as in the paper's experiments). Pulling T1 curls it in the x–z plane; the
# solver sees the symmetry and solves with one angle per joint. Each solve starts from the
# previous shape (`q0=`), a warm start.

# %%
robot = load_robot(EXAMPLES / "modten10.toml")
k = robot.stiffnesses()
print(f"{robot.name}: {robot.n_modules} modules, tendons {robot.tendon_names}, "
      f"gravity {robot.gravity} m/s²")
print("necks mm:      ", np.round(robot.necks / MM, 2).tolist())
print("k N·mm/deg:    ", np.round(k / NMM_PER_DEG, 3).tolist())

tensions = [0.25, 0.5, 1.0, 1.5]
curls, prev = [], None
t = time.perf_counter()
for T in tensions:
    prev = solve_shape(robot, tensions={"T1": T}, q0=prev)
    curls.append(prev)
print(f"{len(curls)} shapes in {time.perf_counter() - t:.2f} s; planar: "
      f"{[s.planar for s in curls]}; all converged: {all(s.converged for s in curls)}")

fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5))
plot_family(curls, [f"T1 = {T} N" for T in tensions], a1, "curl under T1")
for s, T in zip(curls, tensions):
    a2.plot(np.arange(1, robot.n_modules + 1), s.lam / DEG, "o-", label=f"T1 = {T} N")
a2.axhline(30, color="k", ls=":", label="30°: end of the FE data")
a2.set_xlabel("joint (1 = base)")
a2.set_ylabel("bend λ [deg]")
a2.set_title("where the robot bends")
a2.grid(alpha=0.3)
a2.legend(fontsize=8)
plt.show()
for w in curls[-1].warnings:
    print("warning:", w)

# %% [markdown]
# The bend concentrates in the soft tip section: the tendon's moment is nearly the same at
# every joint (T times the arm), so each joint bends by about T·m/k. That is the lever shape
# programming uses (notebook 03): the distribution of stiffness along the robot decides the
# shape one tendon makes. `plot_shape` draws one shape with its tendons and their tensions.

# %%
plot_shape(robot, curls[2], title="T1 = 1 N, tendons drawn through their holes")
plt.show()

# %% [markdown]
# ## 3. A 3D shape
#
# Two tendons at right angles, both anchored at the tip, only bend the robot in a tilted
# plane (azimuth atan(T2/T1)). A real 3D shape needs tendons that end at different modules:
# we add a tendon `S1` at +x that ends on module 5, and pull it together with T2 (+y, to
# the tip). The lower half bends toward +x, the whole robot toward +y.

# %%
tilted = solve_shape(robot, tensions={"T1": 1.0, "T2": 0.5})
print(f"T1 = 1 N, T2 = 0.5 N: joint azimuths {np.round(tilted.theta / DEG, 2).tolist()} deg "
      f"(atan(0.5) = {np.degrees(np.arctan(0.5)):.2f} deg)")

robot3 = robot.with_(tendons=robot.tendons + (Tendon("S1", 11 * MM, 0.0, end_module=4),))
spatial = solve_shape(robot3, tensions={"S1": 1.5, "T2": 0.5})
print(f"S1 = 1.5 N, T2 = 0.5 N: planar {spatial.planar}; azimuth per joint "
      f"{np.round(spatial.theta / DEG, 1).tolist()} deg")
print(f"tip at {np.round(spatial.tip / MM, 1).tolist()} mm")
fig = plt.figure(figsize=(6, 6))
plot_shape(robot3, spatial, ax=fig.add_subplot(projection="3d"),
           title="S1 (to module 5) and T2 (to the tip)")
plt.show()

# %% [markdown]
# ## 4. Gravity
#
# The 30 g segments are heavy for these joints. Three ways to hold the robot:
#
# - **standing** (gravity −z in the base frame): the straight shape is an equilibrium, but
#   the solver finds it **unstable** (the smallest eigenvalue of the stiffness matrix is
#   negative): the stack buckles under its own weight;
# - **held horizontally** (gravity −x): it does not just sag, it folds over at the base
#   joints, which carry the largest moment, and hangs down: these joints cannot hold the
#   robot out (the paper's robot lies on the floor);
# - **hanging** (gravity +z): gravity straightens it, and the same T1 curls only the tip.

# %%
g = 9.81
standing = solve_shape(robot, gravity=(0, 0, -g))
print(f"standing: straight {np.allclose(standing.lam, 0, atol=1e-9)}, stable {standing.stable}, "
      f"min eigenvalue {standing.min_eigenvalue:.3f} N·m/rad")
print("   ", standing.stability_note)
sag = solve_shape(robot, gravity=(-g, 0, 0))
hang_free = solve_shape(robot, gravity=(0, 0, g), tensions={"T1": 1.0})
print(f"horizontal: tip {np.round(sag.tip / MM, 0).tolist()} mm, base joint bent "
      f"{sag.lam[0] / DEG:.1f}°, stable {sag.stable}")
for w in sag.warnings:
    print("    warning:", w)
print(f"hanging, T1 = 1 N: tip {np.round(hang_free.tip / MM, 0).tolist()} mm "
      f"(no gravity: {np.round(curls[2].tip / MM, 0).tolist()} mm)")

fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5))
# held horizontally, "up" in the world is +x of the base frame: draw it so
p = sag.points() / MM
a1.plot(p[:, 2], p[:, 0], "o-", ms=3, label="gravity −x, no tension")
a1.plot([0, robot.total_length() / MM], [0, 0], "k:", label="straight")
a1.annotate("g", xy=(300, -250), xytext=(300, -120), ha="center",
            arrowprops=dict(arrowstyle="->"))
a1.set_aspect("equal", adjustable="datalim")
a1.set_xlabel("z, along the base axis (horizontal) [mm]")
a1.set_ylabel("x, up [mm]")
a1.set_title("held horizontally: the robot sags")
a1.grid(alpha=0.3)
a1.legend(fontsize=8)
plot_family([curls[2], hang_free], ["T1 = 1 N, no gravity", "T1 = 1 N, hanging (gravity +z)"],
            a2, "hanging: gravity (along +z here) straightens it")
plt.show()

# %% [markdown]
# ## 5. Displacement control and slack tendons
#
# Servos usually set a tendon's *length*, not its tension. With `pulls=` a tendon is pulled
# in by a length (from the straight, just-taut state) and the solver finds its tension, with
# the rule that a tendon cannot push: tension ≥ 0, slack ≥ 0, and one of them is zero.
#
# Pull T1 in by up to 20 mm and T2 (at +y, on the neutral axis of the x–z curl) by 1 mm.
# T2's straight runs across the joints shorten as the robot curls, so at some point T2's
# 1 mm is used up: it goes slack, its tension is exactly zero, and the solver reports how
# much slack it has.

# %%
pulls_mm = np.linspace(1.0, 20.0, 12)
rows, prev = [], None
for p_mm in pulls_mm:
    prev = solve_shape(robot, pulls={"T1": p_mm * MM, "T2": 1.0 * MM}, q0=prev)
    rows.append((prev.tensions["T1"], prev.tensions["T2"], prev.slacks["T2"],
                 prev.lam.max()))
rows = np.array(rows)
fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
a1.plot(pulls_mm, rows[:, 0], "o-", label="T1")
a1.plot(pulls_mm, rows[:, 1], "s-", label="T2 (pulled 1 mm)")
a1.set_xlabel("T1 pull-in [mm]")
a1.set_ylabel("tension found [N]")
a1.legend()
a2.plot(pulls_mm, rows[:, 2] / MM, "s-", color="C1")
a2.set_xlabel("T1 pull-in [mm]")
a2.set_ylabel("T2 slack [mm]")
for a in (a1, a2):
    a.grid(alpha=0.3)
plt.show()
slack = rows[:, 2] > 0
print(f"T2 goes slack from a T1 pull of {pulls_mm[slack][0]:.1f} mm; its tension there: "
      f"{rows[slack][0, 1]:.1e} N")

# %% [markdown]
# A consistency check: force control with the tensions that displacement control found must
# give the same shape.

# %%
s_pull = solve_shape(robot, pulls={"T1": 10 * MM, "T2": 1 * MM})
s_force = solve_shape(robot, tensions={k: v for k, v in s_pull.tensions.items() if v > 0})
print("tensions found:", {k: round(v, 4) for k, v in s_pull.tensions.items()})
print(f"tip difference: {np.linalg.norm(s_pull.tip - s_force.tip) / MM:.2e} mm")
assert np.allclose(s_pull.tip, s_force.tip, atol=1e-6)

# %% [markdown]
# ## 6. Contact with an obstacle
#
# Put a sphere of 12 cm diameter (the size of the paper's grasp demo) in the way of the
# curl. Contacts are frictionless: the obstacle pushes along its normal, only when touching,
# and never lets a segment (a capsule of the segment's radius) in. The solver reports each
# contact's segment and force; `plot_shape` draws them as red arrows.

# %%
from modten_design.robot import Sphere

ball = Sphere(center=(150 * MM, 0.0, 300 * MM), radius=60 * MM)
blocked_robot = robot.with_(obstacles=(ball,))
T = 2.0
free = solve_shape(robot, tensions={"T1": T})
blocked = solve_shape(blocked_robot, tensions={"T1": T})
print(f"T1 = {T} N: free tip {np.round(free.tip / MM, 0).tolist()} mm, "
      f"blocked tip {np.round(blocked.tip / MM, 0).tolist()} mm")
for c in blocked.contacts:
    print(f"  contact on segment {c.module + 1}: {c.magnitude:.3f} N, gap {c.gap:.1e} m")

fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5.5))
plot_shape(robot, free, ax=a1, view="planar", title=f"free, T1 = {T} N")
plot_shape(blocked_robot, blocked, ax=a2, view="planar", force_scale=200.0,
           title=f"blocked by a 120 mm sphere, T1 = {T} N")
plt.show()

# %% [markdown]
# ## What to take away
#
# - The solver is checked against a hand calculation where one exists; trust grows from there.
# - One tendon, one stiffness distribution, one family of shapes: the softest section bends
#   most. Tendons ending at different modules make 3D shapes.
# - Read `stable` and `warnings`: an equilibrium can be unstable (the standing robot) or lie
#   beyond the range the stiffness law was fitted to.
# - Under displacement control the tensions are outputs, and slack is exactly zero tension.

# %%
print(f"notebook ran in {time.perf_counter() - _t0:.1f} s")
