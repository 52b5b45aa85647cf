"""The solid-modelling kernel (manifold3d), one call per operation the joints need.

Every manifold3d call of the package goes through here, so that a change of its API between
releases is met in one place and the rest of ``cad/`` reads the same on every supported release.
The releases differ where it matters to us:

- manifold3d 3.x takes ``circular_segments=`` for revolutions and cylinders; 4.0 renamed
  it ``quality=`` (an int there is still the number of segments in a full circle).  Both take the
  count as the second (revolve) and fourth (cylinder) positional argument, so it is passed
  positionally here.
- ``CrossSection(contours, FillRule.NonZero)`` is gone in 4.0, whose constructor always unites
  with the positive fill rule; every contour given here is counter-clockwise, for which the
  positive and non-zero rules agree.
- 4.0 raises ``ManifoldError`` from an operation on an invalid input, where earlier releases
  returned a solid whose ``status()`` was not ``NoError``: both become a ``GeometryError``.

Lengths are millimetres (the mesh's unit); the callers convert.
"""
from __future__ import annotations

import numpy as np

from ..errors import GeometryError
from ..versions import SUPPORTED, parse_version, require, untested_api

__all__ = ["revolve", "cylinder", "hull", "extrude_polygons", "unite", "solid_from_mesh",
           "solid_arrays", "check_solid", "ray_hits", "body_count"]


def _mf():
    """manifold3d, after checking that its release is a supported one."""
    import manifold3d

    require("manifold3d")
    return manifold3d


def _errors(mf) -> tuple:
    return tuple(e for e in (getattr(mf, "ManifoldError", None),) if e is not None)


def revolve(polygon, segments: int):
    """The solid of revolution of one (r, z) polygon about the z axis, in ``segments`` facets.

    Parameters
    ----------
    polygon : (n, 2) array
        Counter-clockwise (r, z) polygon, mm, r >= 0.
    segments : int
        Facets around the full circle.
    """
    mf = _mf()
    section = mf.CrossSection([np.asarray(polygon, dtype=float)])
    return _call(mf, mf.Manifold.revolve, section, int(segments))


def cylinder(height: float, radius: float, segments: int, *, z0: float = 0.0):
    """A ``segments``-gon prism of circumradius ``radius`` along +z from ``z0``, mm."""
    mf = _mf()
    solid = _call(mf, mf.Manifold.cylinder, float(height), float(radius), float(radius),
                  int(segments))
    return solid.translate([0.0, 0.0, float(z0)])


def hull(points):
    """The convex hull of (n, 3) points, mm."""
    mf = _mf()
    return _call(mf, mf.Manifold.hull_points, np.asarray(points, dtype=float))


def extrude_polygons(contours, height: float):
    """The union of counter-clockwise (x, y) polygons, extruded along +z by ``height``, mm."""
    mf = _mf()
    section = mf.CrossSection([np.asarray(c, dtype=float) for c in contours])
    return _call(mf, mf.Manifold.extrude, section, float(height))


def unite(solids):
    """The union of several solids in one batched boolean."""
    mf = _mf()
    return _call(mf, mf.Manifold.batch_boolean, list(solids), mf.OpType.Add)


def solid_from_mesh(vertices, faces):
    """A manifold3d solid from a closed triangle mesh (mm); ``GeometryError`` if not manifold."""
    mf = _mf()
    mesh = mf.Mesh(vert_properties=np.ascontiguousarray(vertices, dtype=np.float32),
                   tri_verts=np.ascontiguousarray(faces, dtype=np.uint32))
    return _call(mf, mf.Manifold, mesh)


def check_solid(solid, what: str = "the joint") -> None:
    """Raise ``GeometryError`` when a (lazily evaluated) solid carries an error status."""
    mf = _mf()
    try:
        status = solid.status()
    except _errors(mf) as exc:  # pragma: no cover - 4.0 may raise on evaluation
        raise GeometryError(f"manifold3d could not build {what}: {exc}") from None
    if status != mf.Error.NoError:
        raise GeometryError(f"manifold3d could not build {what}: {status}")


def solid_arrays(solid) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) float64 mm, faces (m, 3) int64) of a solid, in double precision where
    the release offers it."""
    mf = _mf()
    try:
        out = solid.to_mesh64() if hasattr(solid, "to_mesh64") else solid.to_mesh()
    except _errors(mf) as exc:
        raise GeometryError(f"manifold3d could not build the solid: {exc}") from None
    vertices = np.asarray(out.vert_properties, dtype=float)[:, :3]
    faces = np.asarray(out.tri_verts, dtype=np.int64)
    return vertices, faces


def body_count(solid) -> int:
    """How many separate bodies a solid has."""
    return len(solid.decompose())


def ray_hits(solid, origin, end) -> list[tuple[float, np.ndarray]]:
    """Where the segment origin → end crosses the surface: (fraction along it, facet normal),
    nearest first.  (Ray casts came with manifold3d 3.5, the supported floor.)"""
    hits = solid.ray_cast(list(map(float, origin)), list(map(float, end)))
    return sorted(((float(h.distance), np.asarray(h.normal, dtype=float)) for h in hits),
                  key=lambda t: t[0])


def _version(module) -> str:
    v = getattr(module, "version", None)
    if callable(v):
        v = v()
    if isinstance(v, tuple):
        v = ".".join(map(str, v))
    return str(v or getattr(module, "__version__", "?"))


def _call(mf, fn, *args):
    try:
        return fn(*args)
    except _errors(mf) as exc:
        raise GeometryError(f"manifold3d: {exc}") from None
    except (TypeError, AttributeError) as exc:
        # a signature that no longer fits: say so in one line on a release newer than the
        # tested ones, where it is most likely an API change; a bug of ours otherwise
        if parse_version(_version(mf)) > parse_version(SUPPORTED["manifold3d"].tested):
            raise untested_api("manifold3d", exc) from None
        raise
