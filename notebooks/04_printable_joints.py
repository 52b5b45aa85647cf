# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 04 · From a design to printable joints
#
# **Goal.** Take the neck diameters of a robot (or of a design) to files a slicer accepts:
# mesh one joint, check that the mesh is printable and has the neck we asked for, make the
# whole joint set of the 10-module robot with counts and a build plate, and render it.
#
# **Assumptions.**
# - Every joint is the package's one parametric hourglass (`HourglassJoint`): a solid of
#   revolution with a circular-arc waist, 12 mm ends, a 24 mm body and dovetail tabs. The
#   paper did not publish its joint, so this reference geometry is a reconstruction
#   (`modten_design.joint.reference_joint`).
# - FDM printing in TPU 95A at 100 % infill with a 0.4 mm nozzle: walls ≥ one nozzle width,
#   overhangs over 45° from vertical need support, the neck is bent across the layers (the
#   weak direction), so its peak strain at the bend limit (30°) is checked against the
#   across-layer elongation at break (docs/references.md, "Printability").
# - The print tolerance (±0.1 mm on a neck, as in notebooks 01 and 03) is not modelled in the
#   mesh; notebook 01 shows what it does to the stiffness, notebook 03 to a design.
#
# **Units.** The API is SI (m, rad). Meshes are in **mm**, because slicers expect mm; the
# print report's fields carry their unit in their name (`neck_measured_mm`, `mass_g`).

# %%
import time
_t0 = time.perf_counter()

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from modten_design import bundled_path

# the bundled data: the repository's folders, or the installed package's copies
FEA_DATA = bundled_path("fea_data")
EXAMPLES = bundled_path("examples")

# %% [markdown]
# ## 1. One joint: geometry first
#
# The geometry knows its own analytic properties: the volume of the part (body and both
# dovetail tabs, before the neck marking is engraved) and its mass, the overhang of its
# waist for an upright print, and the beam-theory peak strain at a bend angle.

# %%
from modten_design.joint import reference_joint
from modten_design.units import DEG, MM

joint = reference_joint(4.5)
print(joint)
print(f"analytic volume (body + tabs) {joint.volume() / MM**3:.1f} mm³, "
      f"mass {joint.mass() * 1e3:.2f} g, "
      f"waist overhang {joint.max_overhang_deg():.1f}° from vertical, "
      f"peak neck strain at 30°: {joint.peak_surface_strain(30 * DEG):.3f}")

# the meridian r(z): the profile that is revolved
z, r = joint.meridian(64).T
fig, ax = plt.subplots(figsize=(3, 4))
ax.plot(r / MM, z / MM, "k")
ax.plot(-r / MM, z / MM, "k")
ax.set_aspect("equal")
ax.set_xlabel("r [mm]")
ax.set_ylabel("z [mm]")
ax.set_title("meridian, neck 4.5 mm")
plt.show()

# %% [markdown]
# Unprintable geometries never get this far: the constructor refuses them with a
# `GeometryError` that says what is wrong.

# %%
from modten_design.errors import GeometryError

for bad in (dict(neck_mm=0.6), dict(neck_mm=13.0)):
    try:
        reference_joint(**bad)
    except GeometryError as exc:
        print(f"{bad}: GeometryError: {exc}")

# %% [markdown]
# ## 2. Mesh it
#
# `mesh_joint` revolves the profile (sampled so that no facet strays more than the chord
# tolerance from the true surface), unites the dovetail tabs and engraves the neck diameter
# on both tabs, with manifold3d's exact booleans. The result is a `JointMesh` holding a
# `trimesh.Trimesh` in mm.

# %%
from modten_design.cad import mesh_joint
from modten_design.plotting.joint import plot_joint_mesh

t = time.perf_counter()
jm = mesh_joint(joint)
print(f"meshed in {time.perf_counter() - t:.2f} s: {len(jm.mesh.faces)} triangles, "
      f"{jm.circular_segments} sides, chord tolerance {jm.chord_tolerance / MM:.3f} mm, "
      f"marking {jm.marking!r}")
# the one analytic volume of section 1, less the engraved marking, against the mesh
print(f"mesh volume {jm.volume / MM**3:.1f} mm³ vs the analytic {joint.volume() / MM**3:.1f}"
      f" mm³ less the marking {jm.marking_volume / MM**3:.1f} mm³ = "
      f"{jm.expected_volume / MM**3:.1f} mm³ ({jm.volume / jm.expected_volume - 1:+.3%})")
fig = plt.figure(figsize=(5, 5))
plot_joint_mesh(jm, ax=fig.add_subplot(projection="3d"))
plt.show()

# %% [markdown]
# ## 3. Check it for printing
#
# `check_print` measures the *mesh*, not the parameters: topology (watertight, wound, one
# body), the neck diameter measured back by slicing, the thinnest wall by ray casting, the
# overhangs for a print orientation, the volume and mass, and the strain check. Hard failures
# go to `problems`, things a slicer can live with (support) to `warnings`.

# %%
from modten_design.cad import check_print

report = check_print(jm)
print(report.to_text())
assert report.ok and abs(report.neck_error_mm) < 0.05

# %% [markdown]
# The overhang warning comes from the tabs' flat undersides and the flaring waist. Printed on
# its side, the waist becomes a bridge: compare the two orientations. (Which to choose also
# depends on the layer direction: upright, the bending strain runs across the layers.)

# %%
for orientation in ("upright", "side"):
    rep = check_print(jm, orientation=orientation)
    print(f"{orientation:>8}: max overhang {rep.max_overhang_deg:5.1f}°, body "
          f"{rep.body_max_overhang_deg:5.1f}°, {rep.overhang_area_mm2:6.1f} mm² over 45°")

# %% [markdown]
# ## 4. The joint set of a robot
#
# A robot file lists necks per module (here the 10-module robot of the paper, three sections
# of 7, 5 and 3.5 mm; a design from notebook 03 gives the same kind of file). `joint_set`
# groups them into distinct parts with counts; `write_joint_set` meshes and checks each part,
# writes one STL per part, a build-plate layout and a JSON report. Everything goes into a
# temporary folder.

# %%
import json
import tempfile

from modten_design.cad import joint_set, write_joint_set
from modten_design.robot import load_robot

robot = load_robot(EXAMPLES / "modten10.toml")
print(joint_set(robot).to_text())

tmp = tempfile.TemporaryDirectory()
outdir = Path(tmp.name)
t = time.perf_counter()
jset = write_joint_set(robot, outdir, plate=(180 * MM, 180 * MM))
print(f"\nwritten in {time.perf_counter() - t:.2f} s")
print(jset.to_text())
print("files:", sorted(p.name for p in outdir.iterdir()))
report = json.loads(Path(jset.report_file).read_text())
print("report: total", report["total_joints"], "joints,", report["distinct"], "distinct, ok:",
      report["ok"])

# %% [markdown]
# The STL can be read back to check that what a slicer will see is what we checked.

# %%
from modten_design.cad import load_mesh

part = jset.parts[0]
back = load_mesh(part.file)
rep = check_print(back, part.joint)
print(f"{Path(part.file).name}: watertight {back.is_watertight}, "
      f"neck measured {rep.neck_measured_mm:.3f} mm, ok {rep.ok}")

plate = load_mesh(jset.plates[0]["file"])
fig = plt.figure(figsize=(6, 5))
plot_joint_mesh(plate, ax=fig.add_subplot(projection="3d"), title="build plate 1",
                elev=55, azim=-60)
plt.show()

# %% [markdown]
# ## 5. Render the assembly in a pose
#
# `preview_scene` builds a 3D scene of a solved shape: segments as cylinders, each joint's
# mesh bent with the pose, tendons as thin tubes; the joints are coloured by neck. (It is a
# picture: the mesh is coarser than for printing. `write_preview` saves the same scene as GLB
# for any glTF viewer.)

# %%
from modten_design.cad import preview_scene
from modten_design.plotting.joint import plot_scene
from modten_design.statics import solve_shape

shape = solve_shape(robot, tensions={"T1": 1.0})
print(f"T1 = 1 N: converged {shape.converged}, largest bend "
      f"{np.degrees(shape.lam.max()):.1f}°")
scene = preview_scene(robot, shape)
fig = plt.figure(figsize=(6, 6))
plot_scene(scene, ax=fig.add_subplot(projection="3d"),
           title="modten-10 under T1 = 1 N", elev=5, azim=-90)
plt.show()

# %%
tmp.cleanup()   # the temporary folder and its STLs go away

# %% [markdown]
# ## What to take away
#
# - The mesh is checked by measuring it: the neck is sliced back out, not assumed.
# - A joint set is a list of distinct parts with counts and the modules they go in; the
#   files are named by neck, and the neck is engraved on the part.
# - Overhang and layer direction pull in different directions; the report gives both.

# %%
print(f"notebook ran in {time.perf_counter() - _t0:.1f} s")
