"""Joint sets and assembly previews for a robot (or a designed robot file).

- :func:`joint_set` groups a robot's joints into distinct printable parts (one per neck and
  length) with their counts and the modules they go in; :func:`write_joint_set` writes one
  mesh file per part, optionally every copy laid out on build plates of a given size, and a
  JSON report.
- :func:`preview_scene` builds a 3D scene of a solved shape (segments as cylinders, joints as
  their meshes bent with the pose) and :func:`write_preview` saves it as GLB for any glTF
  viewer.  glTF's unit is the metre (glTF 2.0 specification, "Coordinate System and Units"), so
  the preview is in metres; printable files stay in mm.

Which joint is printed for a module: the robot's ``joint_geometry`` template (default the
reference joint) with the module's neck and the module's joint length (the gap the pivot
model assumes, so that the part fits the robot).  A joint given only by its stiffness gets the
neck of the robot's stiffness law (``law.neck_for(k)``).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import GeometryError, ParameterError
from ..joint import HourglassJoint, reference_joint
from ..units import MM

__all__ = ["JointPart", "JointSet", "joint_set", "write_joint_set", "layout_plates",
           "bend_joint_mesh", "preview_scene", "tendon_paths", "write_preview", "module_joints",
           "NECK_ROUNDING", "PLATE_GAP"]

#: Necks are grouped (and printed) at 0.01 mm: 20x finer than the ±0.2 mm tolerance of FDM
#: printing (docs/references.md, "Printability"), so rounding a designed neck changes nothing
#: printable.
NECK_ROUNDING = 0.01 * MM

#: Gap between parts on a build plate, m (assumed: room for a brim line and the nozzle).
PLATE_GAP = 5.0 * MM


def _load(robot):
    if isinstance(robot, (str, Path)):
        from ..robot import load_robot
        return load_robot(robot)
    return robot


def module_joints(robot) -> list[HourglassJoint]:
    """The printable joint of every module of ``robot`` (SI), base to tip.

    Raises
    ------
    GeometryError
        A module's joint cannot be printed (its neck is refused by HourglassJoint), naming
        the module (1-based).
    """
    robot = _load(robot)
    template = getattr(robot, "joint_geometry", None)
    out = []
    law = None
    for i, module in enumerate(robot.modules):
        spec = module.joint
        neck = spec.neck_diameter
        if neck is None or (isinstance(neck, float) and math.isnan(neck)):
            if spec.stiffness is None:
                raise ParameterError(f"module {i + 1}: a joint needs a neck or a stiffness")
            law = law or robot.law()
            neck = float(law.neck_for(spec.stiffness))
        neck = round(neck / NECK_ROUNDING) * NECK_ROUNDING
        try:
            if template is None:
                joint = reference_joint(neck / MM, length=spec.length)
            else:
                joint = template.with_(neck_diameter=neck, length=spec.length)
        except (GeometryError, ParameterError) as exc:
            raise type(exc)(f"module {i + 1}: {exc}") from None
        out.append(joint)
    return out


@dataclass(frozen=True)
class JointPart:
    """One distinct printable joint of a set.

    Attributes
    ----------
    joint : HourglassJoint
    count : int
        How many the robot needs.
    modules : tuple of int
        The modules (1-based, as in robot files) that take it.
    file : str
        Where its mesh was written ("" before writing).
    report : PrintReport or None
    """

    joint: HourglassJoint
    count: int
    modules: tuple
    file: str = ""
    report: object = None

    @property
    def neck_mm(self) -> float:
        return self.joint.neck_diameter / MM


@dataclass(frozen=True)
class JointSet:
    """The joints of a robot: distinct parts, counts, files and plates."""

    robot: str
    parts: tuple
    plates: tuple = ()
    report_file: str = ""
    notes: tuple = field(default=())

    @property
    def total(self) -> int:
        return sum(p.count for p in self.parts)

    @property
    def ok(self) -> bool:
        return all(p.report is None or p.report.ok for p in self.parts)

    def to_dict(self) -> dict:
        return {
            "robot": self.robot, "total_joints": self.total, "distinct": len(self.parts),
            "ok": self.ok,
            "parts": [{"neck_mm": p.neck_mm, "count": p.count, "modules": list(p.modules),
                       "file": p.file, "joint_mm": p.joint.to_mm_dict(),
                       "report": None if p.report is None else p.report.to_dict()}
                      for p in self.parts],
            "plates": [dict(pl) for pl in self.plates],
            "report_file": self.report_file, "notes": list(self.notes),
        }

    def to_text(self) -> str:
        lines = [f"joint set of {self.robot}: {self.total} joints, {len(self.parts)} distinct"]
        lines.append(f"{'neck mm':>8} {'count':>5} {'mass g':>7} {'ok':>3}  modules / file")
        for p in self.parts:
            mass = f"{p.report.mass_g:7.2f}" if p.report is not None else f"{'':7}"
            ok = ("yes" if p.report.ok else "NO") if p.report is not None else ""
            mods = ",".join(str(m) for m in p.modules)
            lines.append(f"{p.neck_mm:8.2f} {p.count:5d} {mass} {ok:>3}  {mods}  {p.file}")
        for pl in self.plates:
            lines.append(f"plate {pl['index']}: {pl['parts']} parts -> {pl['file']}")
        for p in self.parts:
            if p.report is not None:
                for msg in p.report.problems:
                    lines.append(f"problem (neck {p.neck_mm:.2f} mm): {msg}")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def joint_set(robot) -> JointSet:
    """Group a robot's joints into distinct parts with counts (nothing meshed or written).

    Parameters
    ----------
    robot : Robot or path to a robot/design TOML

    Examples
    --------
    >>> from modten_design.robot import JointSpec, SegmentSpec, Module, Robot
    >>> seg = SegmentSpec(0.035, 0.03, 0.016)
    >>> mods = [Module(JointSpec(0.024, neck_diameter=d * 1e-3, stiffness=0.2), seg)
    ...         for d in (5.0, 5.0, 3.5)]
    >>> s = joint_set(Robot("r", tuple(mods)))
    >>> [(p.neck_mm, p.count, p.modules) for p in s.parts]
    [(3.5, 1, (3,)), (5.0, 2, (1, 2))]
    """
    robot = _load(robot)
    groups: dict = {}
    for i, joint in enumerate(module_joints(robot)):
        key = (round(joint.neck_diameter / NECK_ROUNDING), round(joint.length / NECK_ROUNDING))
        groups.setdefault(key, [joint, []])[1].append(i + 1)
    parts = tuple(JointPart(joint=j, count=len(m), modules=tuple(m))
                  for _, (j, m) in sorted(groups.items()))
    return JointSet(robot=getattr(robot, "name", "robot"), parts=parts)


def layout_plates(footprints, plate, *, gap: float = PLATE_GAP) -> list[list[tuple]]:
    """Shelf layout of rectangular footprints on build plates.

    Parameters
    ----------
    footprints : sequence of (width, depth)
        Each part's footprint, m.
    plate : (width, depth)
        Build plate size, m.
    gap : float, keyword-only
        Space between parts and from the plate's edge, m.

    Returns
    -------
    list of plates, each a list of ``(index, x, y)``: the part's index and the centre of its
    footprint on that plate, m (plate corner at the origin).

    Raises
    ------
    GeometryError
        A part does not fit on an empty plate.
    """
    pw, pd = (float(v) for v in plate)
    if not (pw > 0 and pd > 0 and math.isfinite(pw) and math.isfinite(pd)):
        raise ParameterError(f"plate must be two positive sizes (m), got {plate!r}")
    plates, current = [], []
    x = y = gap
    row = 0.0
    for k, (w, d) in enumerate(footprints):
        if w + 2 * gap > pw or d + 2 * gap > pd:
            raise GeometryError(f"a part of {w / MM:.1f} x {d / MM:.1f} mm does not fit on a "
                                f"{pw / MM:.0f} x {pd / MM:.0f} mm plate")
        if x + w + gap > pw:            # next row
            x, y = gap, y + row + gap
            row = 0.0
        if y + d + gap > pd:            # next plate
            plates.append(current)
            current, x, y, row = [], gap, gap, 0.0
        current.append((k, x + w / 2, y + d / 2))
        x += w + gap
        row = max(row, d)
    if current:
        plates.append(current)
    return plates


def write_joint_set(robot, outdir, *, fmt: str = "stl", plate=None,
                    chord_tolerance: float | None = None, marking: bool = True,
                    force: bool = False, **check) -> JointSet:
    """Mesh, check and write the distinct joints of a robot, one file per part.

    Parameters
    ----------
    robot : Robot or path to a robot/design TOML
    outdir : path
        Folder for ``joint_neck_<d>mm.<fmt>``, ``plate_<k>.<fmt>`` and ``joint_set.json``.
    fmt : {"stl", "3mf"}, keyword-only
    plate : (width, depth) m, optional, keyword-only
        Also lay every copy (the counts) upright on build plates of this size.
    chord_tolerance : float, optional, keyword-only
        Mesh resolution, m (default :data:`modten_design.cad.DEFAULT_CHORD_TOLERANCE`).
    marking : bool, keyword-only
    force : bool, keyword-only
        Overwrite existing files (otherwise ``FileExistsError`` before anything is written).
    **check
        Passed to :func:`modten_design.cad.check_print` (material, bend_limit,
        orientation).
    """
    import trimesh

    from .mesh import DEFAULT_CHORD_TOLERANCE, mesh_joint
    from .meshfiles import mesh_bytes, threemf_bytes
    from ..files import atomic_write, check_writable
    from .printcheck import check_print

    if fmt not in ("stl", "3mf"):
        raise ParameterError(f"fmt must be 'stl' or '3mf', got {fmt!r}")
    source = str(robot) if isinstance(robot, (str, Path)) else ""
    robot = _load(robot)
    if "bend_limit" not in check and getattr(robot, "bend_limit", None):
        check["bend_limit"] = robot.bend_limit
    tol = DEFAULT_CHORD_TOLERANCE if chord_tolerance is None else chord_tolerance
    base = joint_set(robot)
    outdir = Path(outdir)
    files = [outdir / f"joint_neck_{p.neck_mm:.2f}mm.{fmt}" for p in base.parts]
    if len(set(files)) != len(files):      # same neck, different lengths
        files = [outdir / f"joint_neck_{p.neck_mm:.2f}mm_len_{p.joint.length / MM:.1f}mm.{fmt}"
                 for p in base.parts]
    report_file = outdir / "joint_set.json"
    for f in files + [report_file]:
        check_writable(f, force)

    meshes, parts = [], []
    for p, f in zip(base.parts, files):
        jm = mesh_joint(p.joint, chord_tolerance=tol, marking=marking)
        rep = check_print(jm, **check)
        meshes.append(jm.mesh)
        parts.append(JointPart(joint=p.joint, count=p.count, modules=p.modules, file=str(f),
                               report=rep))

    plates_out = []
    plate_payloads = []
    if plate is not None:
        copies = [(k, m) for k, (part, m) in enumerate(zip(parts, meshes))
                  for _ in range(part.count)]
        prints = []
        for k, m in copies:
            ext = m.extents * MM
            prints.append((ext[0], ext[1]))
        layout = layout_plates(prints, plate)
        for n, content in enumerate(layout, start=1):
            placed, names = [], []
            for idx, x, y in content:
                k, m = copies[idx]
                moved = m.copy()
                lo, hi = moved.bounds
                moved.apply_translation([x / MM - 0.5 * (lo[0] + hi[0]),
                                         y / MM - 0.5 * (lo[1] + hi[1]), -lo[2]])
                placed.append(moved)
                names.append(f"joint neck {parts[k].neck_mm:.2f} mm")
            f = outdir / f"plate_{n}.{fmt}"
            check_writable(f, force)
            data = (threemf_bytes(placed, names=names, title=f"{base.robot} plate {n}")
                    if fmt == "3mf" else trimesh.util.concatenate(placed).export(
                        file_type="stl"))
            plate_payloads.append((f, data))
            plates_out.append({"index": n, "parts": len(content), "file": str(f),
                               "size_mm": [v / MM for v in plate]})

    for p, f, m in zip(parts, files, meshes):
        atomic_write(f, mesh_bytes(m, f.suffix, f"joint neck {p.neck_mm:.2f} mm"),
                     force=force)
    for f, data in plate_payloads:
        atomic_write(f, data, force=force)
    notes = [f"necks are rounded to {NECK_ROUNDING / MM:.2f} mm and each joint takes its "
             "module's joint length"]
    if source:
        notes.append(f"from {source}")
    result = JointSet(robot=base.robot, parts=tuple(parts), plates=tuple(plates_out),
                      report_file=str(report_file), notes=tuple(notes))
    from ..files import json_safe
    atomic_write(report_file, json.dumps(json_safe(result.to_dict()), indent=2), force=force)
    return result


# ---------------------------------------------------------------------------------- preview
def bend_joint_mesh(vertices_mm: np.ndarray, length: float, lower: np.ndarray,
                    upper: np.ndarray) -> np.ndarray:
    """Place a straight joint mesh between two faces of a bent pose, m.

    The joint's section at height z turns with the fraction t = z/length of the relative
    rotation (a slerp from the lower face's frame to the upper face's) and its centre follows
    ``pivot + R(t) (0, 0, z - length/2)``, so both end faces and their tabs land exactly on
    the faces they are glued to and the neck stays at the pivot.

    Parameters
    ----------
    vertices_mm : (m, 3)
        Vertices in the joint's frame, mm (axis +z, lower end face z = 0).
    length : float
        The joint's length, m.
    lower, upper : (4, 4)
        Frames of the face below the joint (previous segment's top face, or the base) and of
        the face above it (next segment's lower face), m.

    Returns
    -------
    (m, 3) vertices in the base frame, m.
    """
    v = np.asarray(vertices_mm, dtype=float) * MM
    Rl, Ru = lower[:3, :3], upper[:3, :3]
    from ..physics import exp_map, rotation_vector
    w = rotation_vector(Rl.T @ Ru)
    pivot = lower[:3, 3] + Rl @ np.array([0.0, 0.0, 0.5 * length])
    t = np.clip(v[:, 2] / length, 0.0, 1.0)
    R = Rl[None] @ exp_map(t[:, None] * w[None])
    local = np.column_stack([v[:, 0], v[:, 1], v[:, 2] - 0.5 * length])
    return pivot + np.einsum("nij,nj->ni", R, local)


def _face_frames(robot, shape):
    """(lower face, upper face) frames of every joint, m."""
    frames = np.asarray(shape.frames, dtype=float)
    out = []
    prev = np.eye(4)
    for i, module in enumerate(robot.modules):
        out.append((prev, frames[i]))
        top = frames[i].copy()
        top[:3, 3] = frames[i][:3, 3] + frames[i][:3, :3] @ np.array(
            [0.0, 0.0, module.segment.length])
        prev = top
    return out


def _colour(value: float, lo: float, hi: float) -> list:
    """A blue (thin neck) to orange (thick neck) RGBA colour."""
    t = 0.5 if hi <= lo else (value - lo) / (hi - lo)
    a, b = np.array([40, 90, 200]), np.array([240, 140, 30])
    return [int(x) for x in (1 - t) * a + t * b] + [255]


def tendon_paths(robot, shape) -> dict:
    """Polylines of the tendons through their holes for a shape, name -> ``(k, 3)`` m.

    The holes are where :mod:`modten_design.physics` puts them: at the tendon's radius and
    angle on the base's top face and on the lower and top faces of every segment up to its
    end module (taken from ``shape.frames``).
    """
    from ..physics import tendon_paths as paths
    return paths(robot, shape.frames)


def preview_scene(robot, shape, *, chord_tolerance: float = 0.05 * MM, marking: bool = False,
                  tendons: bool = True):
    """A ``trimesh.Scene`` (m) of a solved shape: base, segments, bent joints, tendons.

    Parameters
    ----------
    robot : Robot
    shape : statics.Shape
        Uses ``frames`` (each segment's lower-face frame).
    chord_tolerance : float, keyword-only
        Joint mesh resolution, m (coarser than for printing: it is a picture).
    marking : bool, keyword-only
        Engrave the joints' markings (off: invisible at this scale).
    tendons : bool, keyword-only
        Draw the tendons as thin tubes through their holes (:func:`tendon_paths`): red when
        under tension in ``shape.tensions``, grey when slack or at 0 N.
    """
    import trimesh

    from .mesh import mesh_joint

    frames = np.asarray(shape.frames, dtype=float)
    if frames.shape != (robot.n_modules, 4, 4):
        raise ParameterError(f"shape.frames must be ({robot.n_modules}, 4, 4), got "
                             f"{frames.shape}")
    joints = module_joints(robot)
    necks = [j.neck_diameter for j in joints]
    cache: dict = {}
    scene = trimesh.Scene()
    r0 = robot.modules[0].segment.radius
    base = trimesh.creation.cylinder(radius=1.3 * r0, height=0.004, sections=48)
    base.apply_translation([0.0, 0.0, -0.002])
    base.visual.face_colors = [90, 90, 90, 255]
    scene.add_geometry(base, node_name="base", geom_name="base")
    for i, (module, joint, (lower, upper)) in enumerate(zip(robot.modules, joints,
                                                            _face_frames(robot, shape))):
        key = (round(joint.neck_diameter / NECK_ROUNDING), round(joint.length / NECK_ROUNDING))
        if key not in cache:
            cache[key] = mesh_joint(joint, chord_tolerance=chord_tolerance,
                                    marking=marking).mesh
        jm = cache[key]
        bent = trimesh.Trimesh(vertices=bend_joint_mesh(jm.vertices, joint.length, lower,
                                                        upper),
                               faces=jm.faces.copy(), process=False)
        bent.visual.face_colors = _colour(joint.neck_diameter, min(necks), max(necks))
        scene.add_geometry(bent, node_name=f"joint_{i + 1}", geom_name=f"joint_{i + 1}")
        seg = module.segment
        cyl = trimesh.creation.cylinder(radius=seg.radius, height=seg.length, sections=48)
        cyl.apply_translation([0.0, 0.0, 0.5 * seg.length])
        cyl.apply_transform(frames[i])
        cyl.visual.face_colors = [200, 200, 205, 255]
        scene.add_geometry(cyl, node_name=f"segment_{i + 1}", geom_name=f"segment_{i + 1}")
    if tendons:
        tension = dict(getattr(shape, "tensions", None) or {})
        for name, pts in tendon_paths(robot, shape).items():
            pieces = [trimesh.creation.cylinder(radius=0.4 * MM, segment=[a, b], sections=8)
                      for a, b in zip(pts[:-1], pts[1:]) if np.linalg.norm(b - a) > 1e-9]
            if pieces:
                tube = trimesh.util.concatenate(pieces)
                taut = tension.get(name, 1.0) > 0.0
                tube.visual.face_colors = [220, 30, 30, 255] if taut else [150, 150, 150, 255]
                scene.add_geometry(tube, node_name=f"tendon_{name}", geom_name=f"tendon_{name}")
    return scene


def write_preview(robot, path, *, tensions=None, gravity: bool = True, force: bool = False,
                  chord_tolerance: float = 0.05 * MM, shape=None) -> dict:
    """Solve a robot's shape and write the assembly preview as GLB (m).

    Parameters
    ----------
    robot : Robot or path to a robot TOML
    path : path ending in ``.glb``
    tensions : dict name -> N, optional
    gravity : bool, keyword-only
    force : bool, keyword-only
        Overwrite an existing file.
    chord_tolerance : float, keyword-only
        Joint mesh resolution, m.
    shape : statics.Shape, optional, keyword-only
        A solved shape to show instead of solving.

    Returns
    -------
    dict: file, modules, joints_meshed, tip_mm, max_bend_deg, over_bend_limit (1-based
    modules bent beyond ``robot.bend_limit``), converged, warnings.
    """
    from ..files import atomic_write, check_writable

    path = Path(path)
    if path.suffix.lower() != ".glb":
        raise ParameterError(f"the preview file must end in .glb, got {path.name!r}")
    check_writable(path, force)
    robot = _load(robot)
    if shape is None:
        from ..statics import solve_shape
        shape = solve_shape(robot, tensions=tensions or {}, gravity=gravity)
    scene = preview_scene(robot, shape, chord_tolerance=chord_tolerance)
    atomic_write(path, scene.export(file_type="glb"), force=force)
    lam = np.asarray(shape.lam, dtype=float)
    limit = float(getattr(robot, "bend_limit", 0.0) or 0.0)
    over = [i + 1 for i, v in enumerate(lam) if limit and v > limit + 1e-12]
    warnings = []
    if over:
        warnings.append(f"joints {over} bend beyond the robot's bend limit "
                        f"{math.degrees(limit):.0f} deg (up to {math.degrees(lam.max()):.1f} "
                        "deg): outside the range the stiffness law and the strain check cover")
    return {"file": str(path), "modules": robot.n_modules,
            "joints_meshed": len(joint_set(robot).parts),
            "tip_mm": [round(float(v) / MM, 3) for v in shape.tip],
            "max_bend_deg": round(math.degrees(float(np.max(lam))), 3),
            "over_bend_limit": over, "converged": bool(shape.converged),
            "warnings": warnings}
