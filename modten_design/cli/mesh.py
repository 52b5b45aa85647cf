"""``modten mesh``: printable joint meshes, joint sets and assembly previews.

Subcommands: ``joint`` (one joint to STL/3MF), ``catalog`` (the joints of a catalog file),
``set`` (the distinct joints of a robot or design file) and ``preview`` (a GLB of a solved
pose).  Each prints the print report (``--json`` for machines).  Lengths on the command line
are mm; the library gets metres.  Exit status 0 when every part passes the print check, 1 when
a part was written but fails it (the report says why), 2 on an error (nothing written).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from ..errors import ParameterError
from ..units import DEG, MM
from ._common import RawDefaultsFormatter, atomic_write, check_writable, lazy_help, \
    parse_assignments, print_json

#: Coarsest chord tolerance, mm (as a catalog's chord_tolerance_mm): a facet a millimetre
#: off the surface of a 3-7 mm neck makes another joint.
_MAX_CHORD_TOL_MM = 1.0

# option name -> HourglassJoint field (all mm on the command line)
_GEOMETRY_OPTIONS = {
    "end": "end_diameter", "length": "length", "bore": "bore_diameter",
    "tab_height": "tab_height", "tab_root": "tab_root_width", "tab_tip": "tab_tip_width",
    "tab_depth": "tab_depth", "nozzle": "nozzle_width",
}


def _reference(field: str) -> str:
    """The reference joint's value of ``field`` for --help (HourglassJoint's defaults)."""
    from ..joint import HourglassJoint
    value = HourglassJoint.__dataclass_fields__[field].default
    return f"reference joint: {value}" if isinstance(value, str) else \
        f"reference joint: {value / MM:g} mm"


def add_geometry_options(p, neck: str = "--neck"):
    g = p.add_argument_group("joint geometry (mm; not given: the reference joint of "
                             "modten_design.joint.reference_joint)")
    g.add_argument("--geometry", metavar="JOINT.toml",
                   help="a TOML file of HourglassJoint fields in mm (e.g. end_diameter_mm = 12)")
    for opt, field, text in (("--end", "end_diameter", "end diameter"),
                             ("--length", "length", "body length"),
                             ("--bore", "bore_diameter", "through-bore diameter (0: solid)"),
                             ("--tab-height", "tab_height", "dovetail tab height"),
                             ("--tab-root", "tab_root_width", "dovetail root width"),
                             ("--tab-tip", "tab_tip_width", "dovetail tip width"),
                             ("--tab-depth", "tab_depth", "dovetail depth (along y)"),
                             ("--nozzle", "nozzle_width", "printer nozzle width")):
        g.add_argument(opt, type=float, metavar="MM", help=lazy_help(
            lambda text=text, field=field: f"{text} ({_reference(field)})"))
    g.add_argument("--profile", choices=("arc", "cosine"),
                   help=lazy_help(lambda: f"meridian shape ({_reference('profile')})"))
    # the joint's field names in the library's messages -> these options (cli.as_typed)
    neck_dest = "neck" if neck == "--neck" else "necks"
    p.set_defaults(library_names={**{field: opt for opt, field in _GEOMETRY_OPTIONS.items()},
                                  "neck_diameter": neck_dest, "neck_mm": neck_dest})


def _add_mesh_options(p):
    g = p.add_argument_group("meshing and checks")
    g.add_argument("--chord-tol", type=float, default=0.01, metavar="MM",
                   help="largest distance of a facet from the true surface")
    g.add_argument("--no-marking", action="store_true",
                   help="do not engrave the neck diameter on the tabs")
    g.add_argument("--orientation", choices=("upright", "side"), default="upright",
                   help="print orientation for the overhang check")
    g.add_argument("--bend-limit-deg", type=float, default=None, metavar="DEG",
                   help="bend angle for the neck strain check (default: the robot file's "
                        "bend_limit_deg for 'set', else 30 = the paper's FEA range)")
    g.add_argument("--material", default="tpu95a",
                   help="material name (modten_design.joint.MATERIALS)")


def _read_toml(path: str) -> dict:
    from ..tomlfile import load_toml
    p = Path(path)
    if not p.exists():
        raise ParameterError(f"--geometry file {p} does not exist")
    return load_toml(p)            # unreadable, not UTF-8, not TOML: one line naming it


def geometry_changes(args) -> dict:
    """HourglassJoint keyword changes (m) from --geometry and the single options."""
    from ..joint import HourglassJoint

    changes = {}
    if args.geometry:
        from ..tomlfile import check_keys, table
        data, where = _read_toml(args.geometry), "the top-level table"
        if "joint" in data:            # the fields at the top, or in a [joint] table
            check_keys(data, {"joint"}, where, args.geometry)
            data, where = table(data["joint"], "joint", where, args.geometry), "[joint]"
        data = {k: v for k, v in data.items() if k != "neck_diameter_mm"}   # --neck gives it
        changes.update(HourglassJoint.changes_from_mm(data, source=args.geometry,
                                                      where=where))
    for opt, field in _GEOMETRY_OPTIONS.items():
        value = getattr(args, opt)
        if value is not None:
            if not math.isfinite(value):
                raise ParameterError(f"--{opt.replace('_', '-')} must be finite, got {value}")
            lo, strict = {"length": (1.0, False), "bore": (0.0, False)}.get(opt, (0.0, True))
            if value < lo or value > 1000.0 or (strict and value <= 0):
                rel = ">" if strict else ">="
                raise ParameterError(f"--{opt.replace('_', '-')} must be {rel} {lo:g} and "
                                     f"<= 1000 mm, got {value:g} (millimetres, not metres)")
            changes[field] = value * MM
    if args.profile:
        changes["profile"] = args.profile
    if args.geometry:              # the file's joint with the neck(s) asked for: name the file
        from ..errors import GeometryError
        from ..joint import reference_joint
        flag, necks = ("--neck", [args.neck]) if hasattr(args, "neck") else \
            ("--necks", _necks(args.necks))
        for neck in necks:
            try:
                reference_joint(neck, **changes)
            except GeometryError as exc:
                raise GeometryError(f"--geometry {args.geometry} with {flag} {neck:g}: "
                                    f"{exc}") from None
    return changes


def _necks(text):
    from ..fea.sweep import parse_necks
    return parse_necks(text)


def _material(name: str):
    from ..joint import MATERIALS
    if name not in MATERIALS:
        raise ParameterError(f"--material must be one of {sorted(MATERIALS)}, got {name!r}")
    return MATERIALS[name]


def _check_kwargs(args) -> dict:
    out = dict(material=_material(args.material), orientation=args.orientation)
    if args.bend_limit_deg is not None:
        if not math.isfinite(args.bend_limit_deg) or not 0 <= args.bend_limit_deg <= 180:
            raise ParameterError(f"--bend-limit-deg must be within 0..180, got "
                                 f"{args.bend_limit_deg}")
        out["bend_limit"] = args.bend_limit_deg * DEG
    return out


def _mesh_kwargs(args) -> dict:
    from ..limits import MIN_CHORD_TOL_MM
    if not (math.isfinite(args.chord_tol) and args.chord_tol > 0):
        raise ParameterError(f"--chord-tol must be > 0 mm, got {args.chord_tol}")
    if args.chord_tol < MIN_CHORD_TOL_MM:
        raise ParameterError(f"--chord-tol {args.chord_tol:g} mm is below the finest allowed, "
                             f"{MIN_CHORD_TOL_MM:g} mm (finer meshes take gigabytes)")
    if args.chord_tol > _MAX_CHORD_TOL_MM:
        raise ParameterError(f"--chord-tol {args.chord_tol:g} mm is above the coarsest allowed, "
                             f"{_MAX_CHORD_TOL_MM:g} mm (facets that far off the surface make "
                             "another joint: its neck is a few mm)")
    return dict(chord_tolerance=args.chord_tol * MM,
                marking=not getattr(args, "no_marking", False))


def _output_path(path: str) -> Path:
    from ..cad import MESH_FORMATS
    p = Path(path)
    if p.suffix.lower() not in MESH_FORMATS:
        raise ParameterError(f"-o must end in one of {MESH_FORMATS}, got {p.name!r}")
    return p


# ---------------------------------------------------------------------------------- joint
def _run_joint(args) -> int:
    from ..cad import export_mesh, mesh_joint
    from ..joint import reference_joint
    from ..cad import check_print

    out = _output_path(args.output)
    check_writable(out, args.force)
    joint = reference_joint(args.neck, **geometry_changes(args))
    notes = _law_range_warnings(args.neck)
    part = mesh_joint(joint, **_mesh_kwargs(args))
    report = check_print(part, **_check_kwargs(args))
    export_mesh(part, out, force=args.force)
    if args.json:
        print_json({"file": str(out), "joint_mm": joint.to_mm_dict(),
                    "report": report.to_dict(), "warnings": notes})
    else:
        print(f"wrote {out}")
        print(report.to_text())
        for w in notes:
            print(f"warning: {w}")
    return 0 if report.ok else 1


def _law_range_warnings(neck_mm: float) -> list:
    """A neck outside the bundled stiffness law's range (the necks of fea_data/) meshes and
    prints, but nobody knows its stiffness: say so."""
    from ..resources import bundled_path
    try:
        sweep = json.loads((bundled_path("fea_data") / "sweep.json").read_text())
        necks = [float(r["neck_mm"]) for r in sweep["necks"]]
    except (OSError, ValueError, KeyError, TypeError):
        return []
    lo, hi = min(necks), max(necks)
    if lo - 1e-9 <= neck_mm <= hi + 1e-9:
        return []
    return [f"neck {neck_mm:g} mm lies outside the stiffness law's range {lo:g}–{hi:g} mm (the "
            "bundled FEA data): the part is printable as checked, but its bending stiffness is "
            "not known; characterise it with 'modten fea sweep'"]


# ---------------------------------------------------------------------------------- catalog
def _run_catalog(args) -> int:
    from ..cad import export_mesh, load_catalog, mesh_joint
    from ..cad import check_print

    settings, joints = load_catalog(args.catalog)
    outdir = Path(args.output)
    fmt = args.format
    tol = settings.get("chord_tolerance_mm", args.chord_tol)
    mesh_kw = _mesh_kwargs(args)
    mesh_kw["chord_tolerance"] = float(tol) * MM
    if "marking" in settings:
        mesh_kw["marking"] = bool(settings["marking"]) and not args.no_marking
    paths = [outdir / f"joint_neck_{j.neck_diameter / MM:.2f}mm.{fmt}" for j in joints]
    for p in paths + [outdir / "catalog_report.json"]:
        check_writable(p, args.force)
    rows, ok = [], True
    for joint, path in zip(joints, paths):
        part = mesh_joint(joint, **mesh_kw)
        report = check_print(part, **_check_kwargs(args))
        export_mesh(part, path, force=args.force)
        ok &= report.ok
        rows.append({"file": str(path), "neck_mm": joint.neck_diameter / MM,
                     "report": report.to_dict()})
    summary = {"catalog": str(args.catalog), "name": settings.get("name", ""),
               "joints": rows, "ok": ok}
    atomic_write(outdir / "catalog_report.json", json.dumps(summary, indent=2, default=float),
                 force=args.force)
    if args.json:
        print_json(summary)
    else:
        print(f"{'neck mm':>8} {'measured':>9} {'volume %':>9} {'mass g':>7} {'strain':>7} "
              f"{'ok':>3}  file")
        for r in rows:
            rep = r["report"]
            print(f"{r['neck_mm']:8.2f} {rep['neck_measured_mm']:9.3f} "
                  f"{100 * rep['volume_error']:+9.3f} {rep['mass_g']:7.2f} "
                  f"{rep['peak_strain']:7.3f} {'yes' if rep['ok'] else 'NO':>3}  {r['file']}")
    return 0 if ok else 1


# ---------------------------------------------------------------------------------- set
def _run_set(args) -> int:
    from ..cad import write_joint_set

    plate = None
    if args.plate:
        from ._common import parse_vector
        plate = tuple(v * MM for v in parse_vector(args.plate, "--plate", n=2))
    result = write_joint_set(args.robot, args.output, fmt=args.format, plate=plate,
                             force=args.force, **_mesh_kwargs(args), **_check_kwargs(args))
    if args.json:
        print_json(result.to_dict())
    else:
        print(result.to_text())
    return 0 if result.ok else 1


# ---------------------------------------------------------------------------------- preview
def _run_preview(args) -> int:
    from ..cad import write_preview

    tensions = parse_assignments(args.tension, "--tension")
    result = write_preview(args.robot, args.output, tensions=tensions,
                           gravity=not args.no_gravity, force=args.force,
                           chord_tolerance=_mesh_kwargs(args)["chord_tolerance"])
    if args.json:
        print_json(result)
    else:
        print(f"wrote {result['file']}")
        for key in ("modules", "joints_meshed", "tip_mm", "max_bend_deg", "converged"):
            print(f"{key:>14}: {result[key]}")
        for w in result["warnings"]:
            print(f"warning: {w}")
    return 0


# ---------------------------------------------------------------------------------- parser
def register(subparsers) -> None:
    p = subparsers.add_parser(
        "mesh", help="printable joint meshes (STL/3MF), joint sets, assembly previews (GLB)",
        description=__doc__, formatter_class=RawDefaultsFormatter,
        epilog="example:\n  modten mesh joint --neck 4.5 -o joint.stl\n"
               "  modten mesh set examples/modten10.toml -o joints/\n"
               "  modten mesh preview examples/modten10.toml --tension T1=4 -o pose.glb")
    sub = p.add_subparsers(dest="mesh_command", metavar="WHAT")

    j = sub.add_parser("joint", help="one joint to STL or 3MF, with its print report",
                       formatter_class=RawDefaultsFormatter,
                       epilog="example:\n  modten mesh joint --neck 4.5 --bore 1.5 -o joint.3mf "
                              "--json")
    j.add_argument("--neck", type=float, required=True, metavar="MM", help="neck diameter")
    add_geometry_options(j)
    _add_mesh_options(j)
    j.add_argument("-o", "--output", required=True, metavar="FILE", help=".stl or .3mf")
    j.add_argument("--force", action="store_true", help="overwrite an existing file")
    j.add_argument("--json", action="store_true", help="print the report as JSON")
    j.set_defaults(func=_run_joint)

    c = sub.add_parser("catalog", help="every joint of a catalog TOML (cad/catalog.toml)",
                       formatter_class=RawDefaultsFormatter,
                       epilog="example:\n  modten mesh catalog cad/catalog.toml -o cad/stl/")
    c.add_argument("catalog", metavar="CATALOG.toml")
    _add_mesh_options(c)
    c.add_argument("-o", "--output", required=True, metavar="DIR")
    c.add_argument("--format", choices=("stl", "3mf"), default="stl")
    c.add_argument("--force", action="store_true", help="overwrite existing files")
    c.add_argument("--json", action="store_true", help="print the reports as JSON")
    c.set_defaults(func=_run_catalog)

    s = sub.add_parser("set", help="the distinct joints of a robot or design TOML, with counts",
                       formatter_class=RawDefaultsFormatter,
                       epilog="example:\n  modten mesh set examples/modten10.toml -o joints/ "
                              "--plate 220,220")
    s.add_argument("robot", metavar="ROBOT.toml")
    _add_mesh_options(s)
    s.add_argument("-o", "--output", required=True, metavar="DIR")
    s.add_argument("--format", choices=("stl", "3mf"), default="stl")
    s.add_argument("--plate", metavar="X,Y", help="also lay all joints out on build plates of "
                                                    "X x Y mm (one file per plate)")
    s.add_argument("--force", action="store_true", help="overwrite existing files")
    s.add_argument("--json", action="store_true", help="print the report as JSON")
    s.set_defaults(func=_run_set)

    v = sub.add_parser("preview", help="GLB of a solved pose: segments and joint meshes",
                       formatter_class=RawDefaultsFormatter,
                       epilog="example:\n  modten mesh preview examples/modten10.toml "
                              "--tension T1=4 -o pose.glb")
    v.add_argument("robot", metavar="ROBOT.toml")
    v.add_argument("--tension", action="append", metavar="NAME=N",
                   help="tendon tension in N (repeatable)")
    v.add_argument("--no-gravity", action="store_true", help="solve without gravity")
    v.add_argument("--chord-tol", type=float, default=0.05, metavar="MM",
                   help="joint mesh resolution (coarser than for printing)")
    v.add_argument("-o", "--output", required=True, metavar="FILE.glb")
    v.add_argument("--force", action="store_true", help="overwrite an existing file")
    v.add_argument("--json", action="store_true", help="print the summary as JSON")
    v.set_defaults(func=_run_preview)

    def _usage(args):
        p.print_help()
        return 2
    p.set_defaults(func=_usage)
