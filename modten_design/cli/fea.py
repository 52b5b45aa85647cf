"""``modten fea``: open FE characterisation of hourglass joints (scikit-fem).

``modten fea sweep`` bends one joint per neck diameter to 30° (the paper's protocol) and
writes one moment–angle table per neck (``neck_4.5mm.csv``, the ``fea_data`` format) plus
``sweep.json`` with the provenance and a summary.  The work is
:func:`modten_design.fea.sweep`; this module only parses the options and prints.
"""
from __future__ import annotations

import math
import shlex
import sys
from pathlib import Path

from ..errors import ParameterError
from ._common import RawDefaultsFormatter, print_json


def __getattr__(name):
    # the sweep's helpers, loaded on use so that building the CLI parser stays light
    if name in ("MOMENT_DEFINITION", "parse_necks", "table_name"):
        from ..fea.sweep import MOMENT_DEFINITION, parse_necks, table_name
        return {"MOMENT_DEFINITION": MOMENT_DEFINITION, "parse_necks": parse_necks,
                "table_name": table_name}[name]
    raise AttributeError(name)


def _material(text: str, model: str, poisson: float):
    """``(material, fit)``: a material name of MATERIALS (fit None), or a D412-style CSV fitted
    (its :class:`~modten_design.fea.HyperelasticFit`)."""
    from ..joint import MATERIALS
    if text in MATERIALS:
        return MATERIALS[text], None
    p = Path(text)
    if p.suffix.lower() in (".csv", ".txt", ".tsv") or p.exists():
        if p.is_dir():
            raise ParameterError(f"--material {p} is a folder, not a uniaxial CSV file")
        if p.exists() and not p.is_file():
            raise ParameterError(f"--material {p} is not a regular file")
        if not p.is_file():
            raise ParameterError(f"--material file {p} does not exist")
        from ..fea import fit_uniaxial_csv
        fit = fit_uniaxial_csv(p, model=model, poisson=poisson)
        return fit.model, fit
    raise ParameterError(f"--material must be one of {sorted(MATERIALS)} or a uniaxial CSV "
                         f"file, got {text!r}")


def register(sub):
    from .mesh import add_geometry_options

    p = sub.add_parser("fea", help="open FE characterisation of joints (scikit-fem)",
                       formatter_class=RawDefaultsFormatter,
                       description="Open FE characterisation of hourglass joints "
                                   "(scikit-fem): 'modten fea sweep' bends one joint per neck "
                                   "to 30 deg (the paper's protocol) and writes one "
                                   "moment-angle table per neck plus sweep.json.",
                       epilog="example:\n  modten fea sweep --necks 3:7:0.5 --quality fine "
                              "-o fea_data/")
    s = p.add_subparsers(dest="fea_command", metavar="SUBCOMMAND")
    w = s.add_parser(
        "sweep", help="moment-angle curves for a range of neck diameters",
        formatter_class=RawDefaultsFormatter,
        description="Bend one joint per neck diameter: lower face fixed, upper face rotated "
                    "rigidly in steps to the maximum angle; write the reaction moment at "
                    "every step (one CSV per neck) and sweep.json.",
        epilog="example:\n  modten fea sweep --necks 3:7:0.5 --quality fine --bc pivot "
               "-o fea_data/\n  modten fea sweep --necks 4,5 --bore 1.5 --quality coarse "
               "-o /tmp/bored/\n  modten fea sweep --necks 3:7:1 --bc face --jobs 2 -o face/"
               "\n  modten fea sweep --necks 3:7:1 --bc tendon --preload-n 5 -o robot/")
    w.add_argument("--necks", required=True, metavar="START:STOP:STEP|LIST",
                   help="neck diameters in mm, e.g. 3:7:0.5 (inclusive) or 3,5,7")
    add_geometry_options(w, neck="--necks")
    g = w.add_argument_group("material")
    g.add_argument("--material", default="tpu95a", metavar="NAME|FILE.csv",
                   help="a name of modten_design.joint.MATERIALS (neo-Hookean from its E "
                        "and nu), or a uniaxial tension CSV (stretch|strain|strain_pct, "
                        "stress_mpa|stress_kpa|stress_pa) to fit")
    g.add_argument("--model", default="neo-hookean", choices=("neo-hookean", "mooney-rivlin"),
                   help="hyperelastic model fitted to a CSV --material")
    g.add_argument("--poisson", type=float, default=0.47,
                   help="small-strain Poisson's ratio for the bulk modulus of a fitted CSV")
    a = w.add_argument_group("analysis")
    a.add_argument("--quality", default="fine", choices=("coarse", "medium", "fine", "xfine"),
                   help="mesh resolution")
    a.add_argument("--bc", default="pivot", choices=("pivot", "face", "moment", "tendon"),
                   help="pivot: face rotates about the joint centre (the statics model); "
                        "face: face rotates about its own centroid, translations held (an "
                        "FE package's remote displacement at the face); moment: pure moment "
                        "(face translation free); tendon: the robot load case (face free, "
                        "loaded by the tendons crossing the joint)")
    a.add_argument("--centre-mm", default=None, metavar="X,Z",
                   help="rotation centre for --bc pivot/face, mm from the fixed face's centre "
                        "(default 0,L/2 for pivot, 0,L for face)")
    a.add_argument("--tendon-radius-mm", type=float, default=11.0, metavar="MM",
                   help="tendon routing radius of --bc tendon")
    a.add_argument("--preload-n", type=float, default=0.0, metavar="N",
                   help="total tension of the neutral-plane tendons of --bc tendon")
    a.add_argument("--max-angle-deg", type=float, default=30.0, metavar="DEG",
                   help="largest bend angle")
    a.add_argument("--step-deg", type=float, default=3.0, metavar="DEG",
                   help="angle between recorded steps")
    a.add_argument("--substeps", type=int, default=1, help="load increments per step")
    a.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="necks solved at once, one per process")
    w.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    w.add_argument("--force", action="store_true", help="overwrite existing tables")
    w.add_argument("--no-progress", action="store_true",
                   help="no progress on stderr (bars on a terminal, one plain line per neck "
                        "otherwise)")
    w.add_argument("--json", action="store_true", help="print the summary as JSON")
    w.set_defaults(func=run_sweep)
    p.set_defaults(func=lambda args: (p.print_help(sys.stderr), 2)[1])


def _centre(text):
    if text is None:
        return None
    try:
        parts = [float(p) for p in str(text).split(",")]
    except ValueError:
        parts = []
    if len(parts) != 2 or not all(map(math.isfinite, parts)):
        raise ParameterError(f"--centre-mm expects X,Z in mm, got {text!r}")
    return parts


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _progress(args):
    """Progress bars on a terminal; in a log or a pipe (where bars are escape codes) one plain
    line per finished neck; nothing with --no-progress."""
    if args.no_progress:
        return False
    if _is_terminal(sys.stderr):
        return True

    def plain(neck_mm, done, total):
        if done >= total:
            print(f"neck {neck_mm:g} mm: {total} step(s) done", file=sys.stderr, flush=True)
    return plain


def _fit_text(fit, path) -> str:
    m = fit.model
    lo, hi = fit.stretch_range
    return (f"material: {m.kind} fitted to {path}: C10 = {m.c10 / 1e6:.4g} MPa, "
            f"C01 = {m.c01 / 1e6:.4g} MPa, K = {m.bulk_modulus / 1e6:.4g} MPa "
            f"(E = {m.youngs_modulus / 1e6:.4g} MPa, nu = {m.poisson:.3g}); R² = "
            f"{fit.r_squared:.4f}, RMS residual {fit.rms_residual / 1e6:.3g} MPa over "
            f"{fit.n_points} points, stretch {lo:.3g}–{hi:.3g}")


def run_sweep(args) -> int:
    from ..fea import sweep
    from ..fea.sweep import parse_necks
    from .mesh import geometry_changes

    necks = parse_necks(args.necks)
    if args.jobs < 1:
        raise ParameterError(f"--jobs must be >= 1, got {args.jobs}")
    command = "modten " + " ".join(shlex.quote(a) for a in sys.argv[1:]) \
        if Path(sys.argv[0]).name in ("modten", "__main__.py") else None
    material, fit = _material(args.material, args.model, args.poisson)
    if fit is not None:
        # the fitted constants before the long run, and why they may be unusable
        out = sys.stderr if args.json else sys.stdout
        print(_fit_text(fit, args.material), file=out)
        for w in fit.stability_warnings:
            print(f"warning: {w}", file=sys.stderr)
    result = sweep(necks, args.output, quality=args.quality, bc=args.bc,
                   centre_mm=_centre(args.centre_mm), tendon_radius_mm=args.tendon_radius_mm,
                   preload_n=args.preload_n,
                   material=material,
                   geometry=geometry_changes(args), max_angle_deg=args.max_angle_deg,
                   step_deg=args.step_deg, substeps=args.substeps, jobs=args.jobs,
                   force=args.force, progress=_progress(args), command=command)
    if args.json:
        print_json(result.report)
    else:
        print(f"{'neck_mm':>8} {'k_fit N*mm/deg':>15} {'M(max) N*mm':>12} {'time s':>7}  file")
        for row in result.necks:
            print(f"{row['neck_mm']:8.2f} {row['k_fit_nmm_per_deg']:15.4f} "
                  f"{row['moment_max_nmm']:12.3f} {row['wall_time_s']:7.1f}  {row['file']}")
        print(f"{result.message} to {result.manifest.parent}")
    return 0


__all__ = ["register", "run_sweep"]   # parse_necks, table_name, MOMENT_DEFINITION: lazily
