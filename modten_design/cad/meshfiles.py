"""Joint mesh files: STL and 3MF written and read, and joint catalogs.

3MF is written and read here (zip + XML, per the 3MF Core Specification 1.4,
https://github.com/3MFConsortium/spec_core): trimesh's own 3MF code needs networkx, which this
package does not depend on.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import GeometryError, ParameterError
from ..joint import HourglassJoint
from ..units import MM
from .mesh import JointMesh

__all__ = ["threemf_bytes", "read_3mf", "mesh_bytes", "export_mesh", "load_mesh",
           "load_catalog", "MESH_FORMATS"]

#: File formats :func:`export_mesh` writes, by suffix.
MESH_FORMATS = (".stl", ".3mf")

_3MF_NS = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
_3MF_TYPES = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">'
    '<Default Extension="rels" '
    'ContentType="application/vnd.openxmlformats-package.relationships+xml"/>'
    '<Default Extension="model" '
    'ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/></Types>')
_3MF_RELS = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">'
    '<Relationship Target="/3D/3dmodel.model" Id="rel0" '
    'Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/></Relationships>')


def threemf_bytes(meshes, *, names=None, title: str = "modten_design") -> bytes:
    """A 3MF document (bytes) holding one object per mesh, units mm.

    Parameters
    ----------
    meshes : sequence of trimesh.Trimesh
        Vertices in mm, placed where they are (no build transforms).
    names : sequence of str, optional
        Object names (default ``part1``, ``part2``...).
    title : str
        The model's Title metadata.
    """
    import io
    import zipfile
    from xml.sax.saxutils import escape, quoteattr

    names = list(names) if names is not None else [f"part{i + 1}" for i in range(len(meshes))]
    if len(names) != len(meshes):
        raise ParameterError(f"names has {len(names)} entries for {len(meshes)} meshes")
    parts = ['<?xml version="1.0" encoding="UTF-8"?>\n',
             f'<model unit="millimeter" xml:lang="en-US" xmlns="{_3MF_NS}">',
             f'<metadata name="Title">{escape(title)}</metadata>',
             '<metadata name="Application">modten_design</metadata><resources>']
    for k, (mesh, name) in enumerate(zip(meshes, names), start=1):
        parts.append(f'<object id="{k}" type="model" name={quoteattr(str(name))}><mesh>'
                     '<vertices>')
        parts.extend(f'<vertex x="{x:.9g}" y="{y:.9g}" z="{z:.9g}"/>'
                     for x, y, z in np.asarray(mesh.vertices, dtype=float))
        parts.append('</vertices><triangles>')
        parts.extend(f'<triangle v1="{a}" v2="{b}" v3="{c}"/>'
                     for a, b, c in np.asarray(mesh.faces, dtype=np.int64))
        parts.append('</triangles></mesh></object>')
    parts.append('</resources><build>')
    parts.extend(f'<item objectid="{k}"/>' for k in range(1, len(meshes) + 1))
    parts.append('</build></model>')
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("[Content_Types].xml", _3MF_TYPES)
        zf.writestr("_rels/.rels", _3MF_RELS)
        zf.writestr("3D/3dmodel.model", "".join(parts))
    return buf.getvalue()


def read_3mf(path) -> list:
    """The meshes of a 3MF file's build items, as ``trimesh.Trimesh`` (mm, transforms applied).

    Reads mesh objects of the core specification (no components, no extensions).
    """
    import zipfile
    import xml.etree.ElementTree as ET

    import trimesh

    from ..errors import DataError
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            rels = ET.fromstring(zf.read("_rels/.rels"))
            target = None
            for rel in rels:
                if rel.get("Type", "").endswith("/3dmodel"):
                    target = rel.get("Target", "").lstrip("/")
            root = ET.fromstring(zf.read(target or "3D/3dmodel.model"))
    except (zipfile.BadZipFile, KeyError, ET.ParseError) as exc:
        raise DataError(f"not a readable 3MF file: {exc}", path=path) from None
    ns = {"m": root.tag[1:].split("}")[0]} if root.tag.startswith("{") else {"m": ""}
    q = (lambda tag: f"m:{tag}") if ns["m"] else (lambda tag: tag)
    scale = {"millimeter": 1.0, "micron": 1e-3, "centimeter": 10.0, "meter": 1000.0,
             "inch": 25.4, "foot": 304.8}.get(root.get("unit", "millimeter"))
    if scale is None:
        raise DataError(f"unknown 3MF unit {root.get('unit')!r}", path=path)
    objects = {}
    for obj in root.iterfind(f"{q('resources')}/{q('object')}", ns):
        mesh = obj.find(q("mesh"), ns)
        if mesh is None:
            continue
        v = np.array([[float(e.get("x")), float(e.get("y")), float(e.get("z"))]
                      for e in mesh.iterfind(f"{q('vertices')}/{q('vertex')}", ns)])
        f = np.array([[int(e.get("v1")), int(e.get("v2")), int(e.get("v3"))]
                      for e in mesh.iterfind(f"{q('triangles')}/{q('triangle')}", ns)])
        objects[obj.get("id")] = (v * scale, f)
    out = []
    for item in root.iterfind(f"{q('build')}/{q('item')}", ns):
        if item.get("objectid") not in objects:
            raise DataError(f"build item refers to a missing mesh object "
                            f"{item.get('objectid')!r}", path=path)
        v, f = objects[item.get("objectid")]
        if item.get("transform"):
            m = np.array([float(x) for x in item.get("transform").split()]).reshape(4, 3)
            v = v @ m[:3] + m[3] * scale
        out.append(trimesh.Trimesh(vertices=v, faces=f, process=False))
    if not out:
        raise DataError("no mesh in the 3MF build", path=path)
    return out


def mesh_bytes(mesh, suffix: str, name: str = "joint") -> bytes:
    if suffix == ".stl":
        return mesh.export(file_type="stl")
    if suffix == ".3mf":
        return threemf_bytes([mesh], names=[name])
    raise ParameterError(f"mesh file must end in one of {MESH_FORMATS}, got {suffix!r}")


def export_mesh(mesh, path, *, force: bool = False) -> Path:
    """Write a mesh (mm) as binary STL or 3MF, chosen by the file's suffix, atomically.

    Parameters
    ----------
    mesh : trimesh.Trimesh or JointMesh
        Vertices in mm.
    path : str or Path
        Ends in ``.stl`` or ``.3mf``.
    force : bool, keyword-only
        Overwrite an existing file; without it a ``FileExistsError`` is raised.
    """
    from ..files import atomic_write

    name = "joint"
    if isinstance(mesh, JointMesh):
        name = f"joint neck {mesh.joint.neck_diameter / MM:.2f} mm"
        mesh = mesh.mesh
    path = Path(path)
    data = mesh_bytes(mesh, path.suffix.lower(), name)
    return atomic_write(path, data, force=force)


def load_mesh(path):
    """Read an STL or 3MF file back as one ``trimesh.Trimesh`` (mm)."""
    import trimesh

    path = Path(path)
    if path.suffix.lower() not in MESH_FORMATS:
        raise ParameterError(f"mesh file must end in one of {MESH_FORMATS}, got {path.name!r}")
    if not path.is_file():
        raise ParameterError(f"mesh file {path} does not exist")
    if path.suffix.lower() == ".3mf":
        meshes = read_3mf(path)
        return meshes[0] if len(meshes) == 1 else trimesh.util.concatenate(meshes)
    loaded = trimesh.load(path, force="mesh")
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise GeometryError(f"{path} holds no triangle mesh")
    return loaded


def load_catalog(path) -> tuple[dict, list[HourglassJoint]]:
    """Read a joint catalog TOML (see ``cad/catalog.toml``).

    Returns
    -------
    settings : dict
        The ``[catalog]`` table (``necks_mm`` list, optional ``chord_tolerance_mm``, ``name``).
    joints : list of HourglassJoint
        One per catalog neck, sharing the ``[geometry]`` table (keys in mm as in
        :meth:`HourglassJoint.to_mm_dict`, without ``neck_diameter_mm``).
    """
    from ..errors import DataError
    from ..limits import MAX_CATALOG, MIN_CHORD_TOL_MM
    from ..tomlfile import (boolean, check_keys, load_toml, number, number_list, string,
                            table)

    path = Path(path)
    if not path.exists():
        raise ParameterError(f"catalog file {path} does not exist")
    src = str(path)
    try:                                # strict types; a DataError naming the file and key
        data = load_toml(path)          # unreadable, not UTF-8, not TOML: one line
        check_keys(data, {"catalog", "geometry"}, "the top-level table", src)
        settings = dict(table(data.get("catalog", {}), "catalog", "the top-level table", src))
        check_keys(settings, {"name", "necks_mm", "chord_tolerance_mm", "marking",
                              "description"}, "[catalog]", src)
        for key in ("name", "description"):
            if key in settings:
                string(settings[key], key, "[catalog]", src)
        if "marking" in settings:
            boolean(settings["marking"], "marking", "[catalog]", src)
        if "chord_tolerance_mm" in settings:
            number(settings["chord_tolerance_mm"], "chord_tolerance_mm", "[catalog]", src,
                   lo=MIN_CHORD_TOL_MM, hi=1.0, why="finer meshes take gigabytes")
        if "necks_mm" not in settings:
            raise DataError("[catalog] needs a non-empty list necks_mm", path=path)
        necks = number_list(settings["necks_mm"], "necks_mm", "[catalog]", src,
                            max_len=MAX_CATALOG, positive=True, hi=1000.0, why="mm")
        geometry = dict(table(data.get("geometry", {}), "geometry", "the top-level table",
                              src))
    except ParameterError as exc:
        raise DataError(str(exc)) from None
    seen = [n for i, n in enumerate(necks) if any(abs(n - m) < 5e-3 for m in necks[:i])]
    if seen:
        raise DataError(f"necks_mm in [catalog] lists {seen[0]:g} mm twice (its files would "
                        "have one name)", path=path)

    if "neck_diameter_mm" in geometry:
        raise DataError("[geometry] must not set neck_diameter_mm: the necks come from "
                        "[catalog] necks_mm", path=path)
    joints = []
    for neck in necks:
        try:
            joints.append(HourglassJoint.from_mm_dict({**geometry, "neck_diameter_mm": neck},
                                                      source=src, where="[geometry]"))
        except (ParameterError, GeometryError) as exc:   # they name the file and table
            raise DataError(f"{exc} (with the neck {neck:g} mm of necks_mm)") from None
    return settings, joints
