"""Printable joint solids: the hourglass joint as a closed, single-body triangle mesh.

The solid is built with manifold3d (exact, always-manifold booleans) from the ONE joint geometry,
:class:`~modten_design.joint.HourglassJoint`:

1. the meridian r(z) is sampled adaptively so that no chord strays more than the chord tolerance
   from the true profile, and revolved into a polygonal solid of revolution;
2. the two dovetail tabs (trapezoidal prisms) are united with it;
3. the bore (if any) is cut through the whole part;
4. the neck diameter is engraved as seven-segment digits (e.g. ``4.5``) into the +y face of both
   tabs.  The tabs sit in the segments' slots, outside the body ``0 <= z <= length`` whose
   bending makes the joint's stiffness, so the marking does not change the stiffness region.

Every polygonal circle (the revolution and the bore) is scaled so that its area equals the true
circle's area: each cross-section of the mesh then has the analytic area (and the neck its
analytic diameter, measured as the area-equivalent diameter), and the mesh's volume matches
``HourglassJoint.volume()`` minus the marking's analytic volume up to the meridian chords'
second-order error.  Vertices lie at most the chord tolerance off the true surface.

The mesh is handed over in millimetres (slicers expect mm), in the joint's own frame: axis +z,
lower end face at z = 0, upper end face at z = length, tabs outside.  SI stays in the API: the
chord tolerance and every length argument are metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError, ParameterError
from ..joint import HourglassJoint
from ..units import MM
from . import kernel

__all__ = [
    "JointMesh", "mesh_joint", "marking_text", "marking_volume", "meridian_polygon",
    "circle_segments", "DEFAULT_CHORD_TOLERANCE", "DEFAULT_MARKING_DEPTH",
]

#: Default chord tolerance, m.  0.01 mm keeps the mesh volume within 0.21 % of the analytic
#: solid for necks 2.5–8 mm (benchmarks/bench_cad.py; the error is first order in the
#: tolerance) at ~4000 triangles a joint; it is 1/20 of a 0.2 mm layer and far under the
#: ±0.2 mm tolerance of FDM printing (docs/references.md, "Printability").
DEFAULT_CHORD_TOLERANCE = 0.01 * MM

#: Depth of the engraved marking, m: 0.5 mm = 2–3 layers of 0.2 mm, deep enough to see and to
#: feel with a fingernail (assumed; not from a source).
DEFAULT_MARKING_DEPTH = 0.5 * MM

# Seven-segment glyphs: segments a (top), b (top right), c (bottom right), d (bottom),
# e (bottom left), f (top left), g (middle).
_GLYPHS = {
    "0": "abcdef", "1": "bc", "2": "abdeg", "3": "abcdg", "4": "bcfg", "5": "acdfg",
    "6": "acdefg", "7": "abc", "8": "abcdefg", "9": "abcdfg",
}


# ---------------------------------------------------------------------------------- helpers
def circle_segments(radius: float, chord_tolerance: float, *, minimum: int = 8) -> int:
    """Number of polygon sides so that a chord's sagitta on a circle stays within tolerance.

    Parameters
    ----------
    radius : float
        Circle radius, m.
    chord_tolerance : float
        Largest distance between a chord and the circle, m.
    minimum : int
        Fewest sides returned.

    Returns
    -------
    int
        ``n >= minimum`` with ``radius * (1 - cos(pi / n)) <= chord_tolerance``, rounded up to a
        multiple of 4 (the polygon keeps the x and y mirror symmetries).

    Examples
    --------
    >>> circle_segments(6e-3, 1e-5)
    56
    """
    if not chord_tolerance > 0:
        raise ParameterError(f"chord_tolerance must be > 0 m, got {chord_tolerance!r}")
    if radius <= chord_tolerance:
        return max(minimum, 4)
    n = math.ceil(math.pi / math.acos(1.0 - chord_tolerance / radius))
    n = max(n, minimum)
    return int(4 * math.ceil(n / 4))


def _area_scale(n: int) -> float:
    """Factor on a regular n-gon's circumradius that gives it the area of the circle."""
    a = 2.0 * math.pi / n
    return math.sqrt(a / math.sin(a))


def meridian_polygon(joint: HourglassJoint, chord_tolerance: float = DEFAULT_CHORD_TOLERANCE):
    """Adaptive samples of the outer profile, ``(m, 2)`` array of (z, r) in m.

    Each half of the body (end face to neck) is bisected until every chord stays within
    ``chord_tolerance`` of the true profile r(z).  The neck ``z = length/2`` and both end faces
    are always vertices, so the sampled neck radius is exact.

    Examples
    --------
    >>> from modten_design.joint import reference_joint
    >>> zr = meridian_polygon(reference_joint(5.0))
    >>> bool(abs(zr[len(zr) // 2, 1] - 2.5e-3) < 1e-15)
    True
    """
    if not chord_tolerance > 0:
        raise ParameterError(f"chord_tolerance must be > 0 m, got {chord_tolerance!r}")
    probe = np.linspace(0.0, 1.0, 9)[1:-1]

    def refine(a: float, b: float) -> list[float]:
        stack, out = [(a, b)], []
        while stack:
            lo, hi = stack.pop()
            z = lo + (hi - lo) * probe
            r = joint.radius(z)
            rlo, rhi = joint.radius(lo), joint.radius(hi)
            # distance of the true curve from the chord (lo, rlo)-(hi, rhi)
            dz, dr = hi - lo, rhi - rlo
            dev = np.abs((z - lo) * dr - (r - rlo) * dz) / math.hypot(dz, dr)
            if float(np.max(dev)) > chord_tolerance and (hi - lo) > 1e-9:
                mid = 0.5 * (lo + hi)
                stack.append((mid, hi))
                stack.append((lo, mid))
            else:
                out.append(lo)
        return sorted(out)

    c = joint.pivot_z
    lower = refine(0.0, c)
    # the profile is symmetric about the neck: mirror the lower half's samples
    z = np.array(lower + [c] + [joint.length - zz for zz in reversed(lower)])
    z[0], z[-1] = 0.0, joint.length
    return np.column_stack([z, joint.radius(z)])


def marking_text(joint: HourglassJoint) -> str:
    """The text engraved on the joint: its neck diameter in mm, e.g. ``"4.5"``.

    One decimal when the neck is a multiple of 0.1 mm (the catalog), else two (a designed
    neck such as 4.37 mm), so that two parts of a joint set never carry the same text.

    Examples
    --------
    >>> from modten_design.joint import reference_joint
    >>> marking_text(reference_joint(4.5)), marking_text(reference_joint(4.37))
    ('4.5', '4.37')
    """
    neck_mm = joint.neck_diameter / MM
    if abs(neck_mm * 10.0 - round(neck_mm * 10.0)) < 1e-6:
        return f"{neck_mm:.1f}"
    return f"{neck_mm:.2f}"


@dataclass(frozen=True)
class _Layout:
    """Seven-segment layout of a text on one tab face (all in m, face coordinates)."""

    text: str
    stroke: float
    boxes: tuple  # ((u0, u1, v0, v1), ...) in face coordinates, u along the text, v up


def _layout(joint: HourglassJoint, text: str) -> _Layout:
    """Fit seven-segment glyphs for ``text`` on a tab's +y face; GeometryError if too small.

    A glyph is 3 strokes wide and 5 high (so the land inside a "0" or "8" is one stroke), glyphs
    are one stroke apart, the decimal point is one stroke square.  The text is centred in the
    rectangle of the tab's root width and height, one nozzle width in from its edges, and the
    stroke is the largest that fits; it must be at least one nozzle width to print.
    """
    if joint.tab_height == 0:
        raise GeometryError("the marking is engraved on the dovetail tabs, and tab_height is 0: "
                            "pass marking=False")
    margin = joint.nozzle_width
    width = joint.tab_root_width - 2.0 * margin
    height = joint.tab_height - 2.0 * margin
    units = 0.0
    for i, ch in enumerate(text):
        if ch not in _GLYPHS and ch != ".":
            raise ParameterError(f"marking text can hold digits and '.', got {text!r}")
        units += 1.0 if ch == "." else 3.0
        if i < len(text) - 1:
            units += 1.0
    stroke = min(width / units, height / 5.0) if width > 0 and height > 0 else 0.0
    if stroke < joint.nozzle_width * (1.0 - 1e-9):
        raise GeometryError(
            f"the marking {text!r} does not fit on a dovetail tab of {joint.tab_root_width / MM:.3g}"
            f" x {joint.tab_height / MM:.3g} mm with strokes of at least the nozzle width "
            f"{joint.nozzle_width / MM:.3g} mm: pass marking=False or enlarge the tab")
    s = stroke
    u = -0.5 * units * s          # text centred on u = 0
    v0 = -2.5 * s                 # and on v = 0
    boxes = []
    for ch in text:
        if ch == ".":
            boxes.append((u, u + s, v0, v0 + s))
            u += 2.0 * s
            continue
        w, h = 3.0 * s, 5.0 * s
        seg = {
            "a": (0.0, w, h - s, h), "g": (0.0, w, 2 * s, 3 * s), "d": (0.0, w, 0.0, s),
            "f": (0.0, s, 3 * s, h - s), "b": (w - s, w, 3 * s, h - s),
            "e": (0.0, s, s, 2 * s), "c": (w - s, w, s, 2 * s),
        }
        for name in _GLYPHS[ch]:
            a0, a1, b0, b1 = seg[name]
            boxes.append((u + a0, u + a1, v0 + b0, v0 + b1))
        u += w + s
    return _Layout(text=text, stroke=s, boxes=tuple(boxes))


def marking_volume(joint: HourglassJoint, *, depth: float = DEFAULT_MARKING_DEPTH,
                   text: str | None = None) -> float:
    """Analytic volume the engraved marking removes from the part (both tabs), m³.

    The seven-segment strokes do not overlap, so the volume is the sum of the strokes' areas
    times the engraving depth, twice (one marking per tab).
    """
    layout = _layout(joint, marking_text(joint) if text is None else text)
    area = sum((u1 - u0) * (v1 - v0) for u0, u1, v0, v1 in layout.boxes)
    return 2.0 * area * depth


# ---------------------------------------------------------------------------------- the solid
@dataclass(frozen=True, eq=False)
class JointMesh:
    """A meshed joint and how it was made.

    Attributes
    ----------
    joint : HourglassJoint
        The geometry it was built from (SI).
    mesh : trimesh.Trimesh
        The closed triangle mesh, **mm**, in the joint's frame (axis +z, lower end face z = 0).
    chord_tolerance : float
        Largest distance of a polygon chord from the true surface, m.
    circular_segments : int
        Sides of the polygonal revolution.
    meridian_points : int
        Vertices of the sampled profile r(z).
    marking : str
        The engraved text ("" when unmarked).
    marking_depth : float
        Engraving depth, m (0 when unmarked).
    marking_volume : float
        Analytic volume removed by the marking, m³.
    """

    joint: HourglassJoint
    mesh: object
    chord_tolerance: float
    circular_segments: int
    meridian_points: int
    marking: str
    marking_depth: float
    marking_volume: float

    @property
    def expected_volume(self) -> float:
        """Analytic volume of the part: ``joint.volume()`` minus the marking, m³."""
        return self.joint.volume() - self.marking_volume

    @property
    def volume(self) -> float:
        """Volume of the mesh, m³."""
        return float(self.mesh.volume) * MM ** 3


def _check_tolerance(chord_tolerance: float, joint: HourglassJoint) -> float:
    try:
        tol = float(chord_tolerance)
    except (TypeError, ValueError):
        raise ParameterError(f"chord_tolerance must be a number (m), got {chord_tolerance!r}") \
            from None
    if not math.isfinite(tol) or not tol > 0:
        raise ParameterError(f"chord_tolerance must be > 0 m, got {chord_tolerance!r}")
    if tol > 0.25 * joint.neck_radius:
        raise ParameterError(
            f"chord_tolerance {tol / MM:.3g} mm is too coarse for a neck of "
            f"{joint.neck_diameter / MM:.3g} mm (at most a quarter of the neck radius)")
    return tol


def _build_manifold(joint: HourglassJoint, tol: float, marking: bool, depth: float):
    """The manifold3d solid in mm and some bookkeeping."""
    n = circle_segments(joint.end_radius, tol)
    f = _area_scale(n)
    zr = meridian_polygon(joint, tol) / MM
    # (r, z) polygon of the half-section, counter-clockwise, closed on the axis
    pts = [(0.0, zr[0, 0])] + [(f * r, z) for z, r in zr] + [(0.0, zr[-1, 0])]
    solid = kernel.revolve(pts, n)

    L, h = joint.length / MM, joint.tab_height / MM
    if joint.tab_height > 0:
        rw, tw, dp = joint.tab_root_width / MM, joint.tab_tip_width / MM, joint.tab_depth / MM
        # Let each tab reach a little into the body (continuing its flanks) so that the union
        # is a clean overlap rather than two coplanar faces; that part lies inside the body, so
        # the volume outside it is exactly the trapezoidal prism.
        eps = 0.0
        for trial in (0.2, 0.05, 0.01):
            z_in = trial
            w_in = rw - (tw - rw) * trial / h
            r_in = float(joint.radius(z_in * MM)) / MM * math.cos(math.pi / n) * f
            if math.hypot(w_in / 2, dp / 2) < r_in and trial < 0.5 * L:
                eps = trial
                break
        w_eps = rw - (tw - rw) * eps / h
        for base, sign in ((0.0, -1.0), (L, 1.0)):
            verts = []
            for zz, w in ((base + sign * h, tw), (base - sign * eps, w_eps)):
                for x in (-w / 2, w / 2):
                    for y in (-dp / 2, dp / 2):
                        verts.append((x, y, zz))
            solid = solid + kernel.hull(verts)

    if joint.bore_diameter > 0:
        nb = circle_segments(joint.bore_radius, tol)
        rb = joint.bore_radius / MM * _area_scale(nb)
        zlo, zhi = -h - 1.0, L + h + 1.0
        solid = solid - kernel.cylinder(zhi - zlo, rb, nb, z0=zlo)

    text, vol = "", 0.0
    if marking:
        text = marking_text(joint)
        layout = _layout(joint, text)
        dp = joint.tab_depth / MM
        dmm = depth / MM
        if joint.tab_depth / 2 - depth - joint.bore_radius < joint.nozzle_width:
            raise GeometryError(
                f"the marking depth {dmm:.3g} mm leaves a wall under the nozzle width "
                f"{joint.nozzle_width / MM:.3g} mm between the engraving and the bore "
                f"({joint.bore_diameter / MM:.3g} mm) in a tab {dp:.3g} mm deep")
        # the strokes touch along edges: unite them in 2D (Clipper, exact for touching
        # rectangles) and extrude once, rather than uniting touching boxes in 3D
        contours = [np.array([(u0, v0), (u1, v0), (u1, v1), (u0, v1)]) / MM
                    for u0, u1, v0, v1 in layout.boxes]
        prism = kernel.extrude_polygons(contours, dmm + 0.5)
        cutters = []
        for z_mid in (-0.5 * h, L + 0.5 * h):
            # (u, v, w) -> (x, y, z) = (-u, dp/2 - depth + w, z_mid + v): viewed from +y with
            # z up, the text runs along -x
            m = [[-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, dp / 2 - dmm], [0.0, 1.0, 0.0, z_mid]]
            cutters.append(prism.transform(np.array(m)))
        solid = solid - kernel.unite(cutters)
        text = layout.text
        vol = marking_volume(joint, depth=depth, text=text)
    return solid, n, len(zr), text, vol


def mesh_joint(joint: HourglassJoint, *, chord_tolerance: float = DEFAULT_CHORD_TOLERANCE,
               marking: bool = True, marking_depth: float = DEFAULT_MARKING_DEPTH) -> JointMesh:
    """Mesh a joint as a closed single-body solid for printing.

    Parameters
    ----------
    joint : HourglassJoint
        The geometry (m).  Unprintable geometries are refused by its constructor
        (:class:`~modten_design.errors.GeometryError`: neck under two nozzle widths, wall under
        the nozzle width, neck not smaller than the ends, ...).
    chord_tolerance : float, keyword-only
        Resolution: the largest distance between a facet and the true surface, m.
    marking : bool, keyword-only
        Engrave the neck diameter on both tabs.
    marking_depth : float, keyword-only
        Engraving depth, m.

    Returns
    -------
    JointMesh
        With ``.mesh`` a ``trimesh.Trimesh`` in mm.

    Raises
    ------
    GeometryError
        The marking does not fit or leaves a wall under the nozzle width; the boolean result is
        not one closed body (a bug: report it).
    ParameterError
        Bad ``chord_tolerance`` or ``marking_depth``.

    Examples
    --------
    >>> from modten_design.joint import reference_joint
    >>> jm = mesh_joint(reference_joint(4.5))
    >>> jm.mesh.is_watertight, jm.marking
    (True, '4.5')
    """
    import trimesh

    if not isinstance(joint, HourglassJoint):
        raise ParameterError(f"joint must be a HourglassJoint, got {type(joint).__name__}")
    tol = _check_tolerance(chord_tolerance, joint)
    depth = float(marking_depth) if marking else 0.0
    if marking and not (math.isfinite(depth) and 0 < depth < joint.tab_depth / 2):
        raise ParameterError(
            f"marking_depth must be within (0, tab_depth/2) = (0, {joint.tab_depth / 2 / MM:.3g})"
            f" mm, got {marking_depth!r} m")
    solid, n, m, text, vol = _build_manifold(joint, tol, bool(marking), depth)
    kernel.check_solid(solid)
    vertices, faces = kernel.solid_arrays(solid)
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    if kernel.body_count(solid) != 1:
        raise GeometryError("the joint solid is not a single body (a bug: please report)")
    return JointMesh(joint=joint, mesh=mesh, chord_tolerance=tol, circular_segments=n,
                     meridian_points=m, marking=text, marking_depth=depth,
                     marking_volume=vol)
