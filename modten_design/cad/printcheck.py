"""Print checks of a joint mesh: is it a printable, single closed body with the requested neck?

:func:`check_print` measures the mesh itself (not the parameters it came from):

- topology: watertight, consistently wound, one body, ``is_volume`` (what slicers need,
  docs/references.md, "Printability");
- the neck diameter, measured back by slicing the mesh across its axis (area-equivalent
  diameter of the outer contour, minimum over the body) against the requested one;
- the thinnest wall, by casting a ray from every facet inward along its normal (the distance to
  the far side), against the nozzle width;
- overhangs for the print orientation (facet angle from vertical, flagged above 45°,
  docs/references.md, "Printability"; facets resting on the bed are not overhangs);
- volume and mass at 100 % infill in the material, and the bounding box;
- the beam-theory peak strain at the neck at the bend limit against the material's across-layer
  elongation at break (``HourglassJoint.peak_surface_strain``, docs/references.md, "TPU data sheets").

The result is a frozen :class:`PrintReport` with ``to_dict()`` (JSON-ready, units in the keys)
and ``to_text()`` (a table).  Hard failures go to ``problems`` (``ok`` is False); flags that a
slicer can live with (overhangs needing support) go to ``warnings``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..joint import HourglassJoint
from ..joint import TPU_95A, Material
from ..units import DEG, MM
from . import kernel

__all__ = ["PrintReport", "check_print", "section_area", "count_bodies", "measure_neck", "wall_thickness",
           "overhang_angles", "ORIENTATIONS", "DEFAULT_BEND_LIMIT"]

#: Bend limit for the strain check, rad: 30°, the largest bend of the paper's FEA protocol
#: (docs/references.md, "ModTen paper"); the joints were characterised up to there.
DEFAULT_BEND_LIMIT = 30.0 * DEG

#: Overhang limit of FDM printing from vertical (docs/references.md, "Printability"), rad.
OVERHANG_LIMIT = 45.0 * DEG

#: Tolerance on the measured neck diameter, m (within 0.05 mm of the request: half the
#: ±0.1 mm print tolerance the designs assume).
NECK_TOLERANCE = 0.05 * MM

#: Tolerance on the mesh volume against the analytic solid, relative (0.5 %).
VOLUME_RTOL = 5e-3

#: Print orientations: rotation from the part frame (axis +z) to the printer frame (build +z).
#: "upright": axis vertical; "side": axis horizontal with the marked +y faces of the tabs up.
ORIENTATIONS = {
    "upright": np.eye(3),
    "side": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}


# ---------------------------------------------------------------------------------- measurements
def section_area(mesh, z_mm: float) -> tuple[float, float]:
    """Outer and inner (bore) area of a mesh's section by the plane ``z = z_mm``, mm².

    The section is computed by intersecting every triangle with the plane (numpy only); each
    piece of contour is oriented by its facet's outward normal, so that Green's formula gives
    positive area for the counter-clockwise outer contour and negative for a bore.  Pieces are
    split by the sign of their contribution about the z axis, which is exact for sections that
    are star-shaped about the axis (any section of a solid of revolution).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Closed, consistently wound mesh, mm.
    z_mm : float
        Height of the cutting plane, mm.

    Returns
    -------
    outer, inner : float
        mm²; the material area is ``outer - inner``.
    """
    tri = np.asarray(mesh.triangles, dtype=float)
    d = tri[:, :, 2] - float(z_mm)
    pos = d >= 0.0
    npos = pos.sum(axis=1)
    hit = (npos == 1) | (npos == 2)
    if not np.any(hit):
        return 0.0, 0.0
    tri, d, pos = tri[hit], d[hit], pos[hit]
    normals = np.asarray(mesh.face_normals, dtype=float)[hit]
    # the lone vertex (the one on its own side) and the two others
    lone = np.where(pos.sum(axis=1) == 1, np.argmax(pos, axis=1), np.argmin(pos, axis=1))
    idx = np.arange(len(tri))
    a = tri[idx, lone]
    da = d[idx, lone]
    b = tri[idx, (lone + 1) % 3]
    db = d[idx, (lone + 1) % 3]
    c = tri[idx, (lone + 2) % 3]
    dc = d[idx, (lone + 2) % 3]
    p = a + (b - a) * (da / (da - db))[:, None]
    q = a + (c - a) * (da / (da - dc))[:, None]
    # orient each piece along ez x n (counter-clockwise around the material seen from +z)
    tangent = np.column_stack([-normals[:, 1], normals[:, 0]])
    flip = np.einsum("ij,ij->i", (q - p)[:, :2], tangent) < 0
    p2, q2 = np.where(flip[:, None], q, p), np.where(flip[:, None], p, q)
    contrib = 0.5 * (p2[:, 0] * q2[:, 1] - p2[:, 1] * q2[:, 0])
    return float(contrib[contrib > 0].sum()), float(-contrib[contrib < 0].sum())


def measure_neck(mesh, length_mm: float, *, samples: int = 49) -> tuple[float, float]:
    """Neck diameter measured on the mesh: the smallest area-equivalent outer diameter.

    The body ``0 < z < length_mm`` is sliced at ``samples`` heights, then again finely around
    the narrowest one.

    Returns
    -------
    diameter_mm, z_mm : float
        The area-equivalent diameter ``sqrt(4 A / pi)`` of the narrowest outer contour and its
        height, mm.
    """
    def diam(z):
        outer, _ = section_area(mesh, z)
        return math.sqrt(4.0 * outer / math.pi)

    zs = np.linspace(0.0, length_mm, samples + 2)[1:-1]
    zs = np.append(zs, 0.5 * length_mm)
    ds = np.array([diam(z) for z in zs])
    k = int(np.argmin(ds))
    step = length_mm / (samples + 1)
    fine = np.linspace(max(zs[k] - step, 1e-9), min(zs[k] + step, length_mm - 1e-9), 21)
    dfine = np.array([diam(z) for z in fine])
    j = int(np.argmin(dfine))
    if dfine[j] < ds[k]:
        return float(dfine[j]), float(fine[j])
    return float(ds[k]), float(zs[k])


def count_bodies(mesh) -> int:
    """Number of edge-connected pieces of a triangle mesh (scipy connected components)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(mesh.faces)
    if n == 0:
        return 0
    adj = np.asarray(mesh.face_adjacency, dtype=np.int64).reshape(-1, 2)
    graph = coo_matrix((np.ones(len(adj)), (adj[:, 0], adj[:, 1])), shape=(n, n))
    return int(connected_components(graph, directed=False)[0])


def wall_thickness(mesh, *, opposite_within: float = 30.0 * DEG) -> np.ndarray:
    """Local wall thickness at every facet, mm (manifold3d ray casts).

    From each facet's centroid a ray runs inward along the normal; where it leaves the
    material through a facet facing the opposite way (normals antiparallel within
    ``opposite_within``) the distance is the wall's thickness there.  Rays that leave through
    a facet meeting theirs at a steeper angle are at a wedge (e.g. the rim where a flaring end
    meets the end face), not across a wall, and get ``inf``: measured that way every sharp
    edge would read as an arbitrarily thin wall, depending on the triangulation.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Closed mesh, mm.
    opposite_within : float, keyword-only
        Largest angle between the exit facet's normal and the reversed start normal, rad.

    Returns
    -------
    (n_faces,) float array, mm (inf where no wall was crossed).
    """
    solid = kernel.solid_from_mesh(mesh.vertices, mesh.faces)
    centroids = np.asarray(mesh.triangles_center, dtype=float)
    normals = np.asarray(mesh.face_normals, dtype=float)
    reach = float(np.linalg.norm(mesh.extents)) * 2.0
    start = 1e-4  # mm: start just inside the facet so that it is not hit itself
    cos_lim = math.cos(opposite_within)
    out = np.full(len(centroids), np.inf)
    origins = centroids - start * normals
    ends = centroids - reach * normals
    for i in range(len(centroids)):
        hits = kernel.ray_hits(solid, origins[i], ends[i])
        if not hits:
            continue
        distance, normal = hits[0]
        if -float(np.dot(normal, normals[i])) >= cos_lim:
            out[i] = start + distance * (reach - start)
    return out


def overhang_angles(mesh, orientation: str = "upright") -> tuple[np.ndarray, np.ndarray]:
    """Facet overhang angles from vertical for a print orientation, rad.

    A vertical wall is 0, a horizontal ceiling π/2; upward-facing facets are 0.  Facets lying
    on the build plate (the lowest plane, facing down) are not overhangs and get 0.

    Returns
    -------
    angles : (n_faces,) float array, rad
    on_bed : (n_faces,) bool array
    """
    if orientation not in ORIENTATIONS:
        raise ParameterError(f"orientation must be one of {tuple(ORIENTATIONS)}, "
                             f"got {orientation!r}")
    rot = ORIENTATIONS[orientation]
    normals = np.asarray(mesh.face_normals, dtype=float) @ rot.T
    verts = np.asarray(mesh.vertices, dtype=float) @ rot.T
    zf = verts[np.asarray(mesh.faces)][:, :, 2]
    zmin = float(verts[:, 2].min())
    on_bed = np.all(np.abs(zf - zmin) < 1e-6, axis=1) & (normals[:, 2] < -0.999)
    angles = np.arcsin(np.clip(-normals[:, 2], 0.0, 1.0))
    angles[on_bed] = 0.0
    return angles, on_bed


# ---------------------------------------------------------------------------------- the report
@dataclass(frozen=True)
class PrintReport:
    """What :func:`check_print` found.  Lengths in the fields' units (``_mm``, ``_deg``...).

    ``ok`` is True when ``problems`` is empty; ``warnings`` hold flags (overhangs) that do not
    make a part unprintable but need support or care.
    """

    watertight: bool
    winding_consistent: bool
    is_volume: bool
    bodies: int
    triangles: int
    neck_requested_mm: float
    neck_measured_mm: float
    neck_z_mm: float
    min_wall_mm: float
    min_wall_at_mm: tuple
    body_min_wall_mm: float
    nozzle_mm: float
    orientation: str
    max_overhang_deg: float
    body_max_overhang_deg: float
    overhang_area_mm2: float
    volume_mm3: float
    expected_volume_mm3: float
    mass_g: float
    material: str
    bbox_min_mm: tuple
    bbox_max_mm: tuple
    bend_limit_deg: float
    peak_strain: float
    elongation_at_break: float
    marking: str
    problems: tuple = field(default=())
    warnings: tuple = field(default=())

    @property
    def ok(self) -> bool:
        return not self.problems

    @property
    def single_body(self) -> bool:
        return self.bodies == 1

    @property
    def neck_error_mm(self) -> float:
        return self.neck_measured_mm - self.neck_requested_mm

    @property
    def volume_error(self) -> float:
        """Relative difference of the mesh volume from the analytic one."""
        return self.volume_mm3 / self.expected_volume_mm3 - 1.0

    @property
    def bbox_mm(self) -> tuple:
        return tuple(float(b - a) for a, b in zip(self.bbox_min_mm, self.bbox_max_mm))

    def to_dict(self) -> dict:
        """JSON-ready dict (units in the keys)."""
        out = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            out[name] = list(value) if isinstance(value, tuple) else value
        out.update(ok=self.ok, single_body=self.single_body, neck_error_mm=self.neck_error_mm,
                   volume_error=self.volume_error, bbox_mm=list(self.bbox_mm))
        return out

    def to_text(self) -> str:
        """A two-column table for people."""
        yes = lambda b: "yes" if b else "NO"  # noqa: E731
        bx = " x ".join(f"{v:.2f}" for v in self.bbox_mm)
        rows = [
            ("watertight / wound / volume", f"{yes(self.watertight)} / "
             f"{yes(self.winding_consistent)} / {yes(self.is_volume)}"),
            ("bodies", f"{self.bodies}"),
            ("triangles", f"{self.triangles}"),
            ("neck requested / measured", f"{self.neck_requested_mm:.3f} / "
             f"{self.neck_measured_mm:.3f} mm (at z = {self.neck_z_mm:.2f} mm)"),
            ("thinnest wall", f"{self.min_wall_mm:.3f} mm in the whole part (at "
             f"{', '.join(f'{v:.1f}' for v in self.min_wall_at_mm)} mm), "
             f"{self.body_min_wall_mm:.3f} mm in the bending body alone; nozzle "
             f"{self.nozzle_mm:.2f} mm"),
            (f"overhang ({self.orientation})", f"max {self.max_overhang_deg:.1f} deg, body "
             f"{self.body_max_overhang_deg:.1f} deg; {self.overhang_area_mm2:.1f} mm2 over 45 deg"),
            ("volume mesh / analytic", f"{self.volume_mm3:.1f} / {self.expected_volume_mm3:.1f}"
             f" mm3 ({100 * self.volume_error:+.3f} %)"),
            ("mass", f"{self.mass_g:.2f} g ({self.material}, 100 % infill)"),
            ("bounding box", f"{bx} mm"),
            ("peak neck strain", f"{self.peak_strain:.3f} at {self.bend_limit_deg:.0f} deg "
             f"(elongation at break {self.elongation_at_break:.2f})"),
            ("marking", self.marking or "none"),
            ("verdict", "OK" if self.ok else "NOT PRINTABLE"),
        ]
        width = max(len(r[0]) for r in rows)
        lines = [f"{a:<{width}}  {b}" for a, b in rows]
        lines += [f"problem: {p}" for p in self.problems]
        lines += [f"warning: {w}" for w in self.warnings]
        return "\n".join(lines)


def check_print(part, joint: HourglassJoint | None = None, *, material: Material = TPU_95A,
                bend_limit: float = DEFAULT_BEND_LIMIT, orientation: str = "upright",
                expected_volume: float | None = None) -> PrintReport:
    """Check a joint mesh for printing.

    Parameters
    ----------
    part : JointMesh or trimesh.Trimesh
        The part, mm.  A :class:`~modten_design.cad.JointMesh` brings its joint and analytic
        volume; a bare mesh needs ``joint``.
    joint : HourglassJoint, optional
        The requested geometry (SI), if ``part`` is a bare mesh.
    material : Material, keyword-only
        For the mass and the elongation at break.
    bend_limit : float, keyword-only
        Largest bend the joint will see, rad (default 30°, the paper's FEA range).
    orientation : {"upright", "side"}, keyword-only
        Print orientation (see :data:`ORIENTATIONS`).
    expected_volume : float, optional, keyword-only
        Analytic volume, m³ (default: from the JointMesh, else ``joint.volume()``).

    Returns
    -------
    PrintReport

    Examples
    --------
    >>> from modten_design.cad import mesh_joint
    >>> from modten_design.joint import reference_joint
    >>> report = check_print(mesh_joint(reference_joint(5.0)))
    >>> report.ok, round(report.neck_measured_mm, 3)
    (True, 5.0)
    """
    from .mesh import DEFAULT_CHORD_TOLERANCE, JointMesh

    marking = ""
    slack = DEFAULT_CHORD_TOLERANCE
    if isinstance(part, JointMesh):
        slack = part.chord_tolerance
        joint = part.joint if joint is None else joint
        if expected_volume is None:
            expected_volume = part.expected_volume
        marking = part.marking
        mesh = part.mesh
    else:
        mesh = part
        if joint is None:
            raise ParameterError("joint is required when part is a bare mesh")
    if not isinstance(joint, HourglassJoint):
        raise ParameterError(f"joint must be a HourglassJoint, got {type(joint).__name__}")
    if not (math.isfinite(bend_limit) and bend_limit >= 0):
        raise ParameterError(f"bend_limit must be a finite angle >= 0 rad, got {bend_limit!r}")
    if expected_volume is None:
        expected_volume = joint.volume()

    problems, warnings = [], []
    watertight = bool(mesh.is_watertight)
    wound = bool(mesh.is_winding_consistent)
    is_volume = bool(mesh.is_volume)
    bodies = count_bodies(mesh)
    if not watertight:
        problems.append("mesh is not watertight")
    if not wound:
        problems.append("facet winding is not consistent")
    if not is_volume:
        problems.append("mesh does not enclose a volume (trimesh is_volume)")
    if bodies != 1:
        problems.append(f"mesh has {bodies} bodies, a print needs exactly one")

    length_mm = joint.length / MM
    neck_mm, neck_z = measure_neck(mesh, length_mm)
    requested = joint.neck_diameter / MM
    if abs(neck_mm - requested) > NECK_TOLERANCE / MM:
        problems.append(f"measured neck {neck_mm:.3f} mm differs from the requested "
                        f"{requested:.3f} mm by more than {NECK_TOLERANCE / MM:.2f} mm")

    nozzle = joint.nozzle_width / MM
    thick = wall_thickness(mesh) if watertight else np.full(len(mesh.faces), np.nan)
    centroids = np.asarray(mesh.triangles_center)
    in_body = (centroids[:, 2] > 1e-6) & (centroids[:, 2] < length_mm - 1e-6)
    if np.any(np.isfinite(thick)):
        k = int(np.argmin(thick))
        min_wall, at = float(thick[k]), tuple(float(v) for v in centroids[k])
        body_wall = float(thick[in_body].min()) if np.any(in_body) else float("inf")
        # both surfaces of a wall may lie a chord tolerance off the true surface
        if min_wall < nozzle - 2.0 * slack / MM - 1e-9:
            problems.append(f"thinnest wall {min_wall:.3f} mm (at {at[0]:.2f}, {at[1]:.2f}, "
                            f"{at[2]:.2f} mm) is under the nozzle width {nozzle:.2f} mm")
    else:
        min_wall, at, body_wall = float("nan"), (float("nan"),) * 3, float("nan")
        problems.append("wall thickness could not be measured (no ray crossed a wall)")

    angles, _ = overhang_angles(mesh, orientation)
    areas = np.asarray(mesh.area_faces)
    over = angles > OVERHANG_LIMIT + 1e-9
    max_over = math.degrees(float(angles.max())) if len(angles) else 0.0
    lateral = in_body & (np.abs(np.asarray(mesh.face_normals)[:, 2]) < 0.999)
    body_over = math.degrees(float(angles[lateral].max())) if np.any(lateral) else 0.0
    over_area = float(areas[over].sum())
    if np.any(over):
        warnings.append(f"{over_area:.1f} mm2 of facets overhang more than 45 deg "
                        f"(up to {max_over:.0f} deg) printed {orientation}: they need support")

    volume = float(mesh.volume)
    expected_mm3 = expected_volume / MM ** 3
    if abs(volume / expected_mm3 - 1.0) > VOLUME_RTOL:
        problems.append(f"mesh volume {volume:.1f} mm3 differs from the analytic "
                        f"{expected_mm3:.1f} mm3 by more than {100 * VOLUME_RTOL:.1f} %")
    mass_g = volume * MM ** 3 * material.density * 1e3

    strain = joint.peak_surface_strain(bend_limit)
    if strain > material.elongation_at_break:
        problems.append(f"peak neck strain {strain:.3f} at {math.degrees(bend_limit):.0f} deg "
                        f"exceeds the elongation at break {material.elongation_at_break:.2f} "
                        f"of {material.name}")

    lo, hi = mesh.bounds
    return PrintReport(
        watertight=watertight, winding_consistent=wound, is_volume=is_volume, bodies=bodies,
        triangles=int(len(mesh.faces)), neck_requested_mm=requested, neck_measured_mm=neck_mm,
        neck_z_mm=neck_z, min_wall_mm=min_wall, min_wall_at_mm=at, body_min_wall_mm=body_wall,
        nozzle_mm=nozzle, orientation=orientation, max_overhang_deg=max_over,
        body_max_overhang_deg=body_over, overhang_area_mm2=over_area, volume_mm3=volume,
        expected_volume_mm3=expected_mm3, mass_g=mass_g, material=material.name,
        bbox_min_mm=tuple(float(v) for v in lo), bbox_max_mm=tuple(float(v) for v in hi),
        bend_limit_deg=math.degrees(bend_limit), peak_strain=float(strain),
        elongation_at_break=material.elongation_at_break, marking=marking,
        problems=tuple(problems), warnings=tuple(warnings))
