"""``modten stiffness``: fit M = kθ per neck and a law k(d); find the neck for a stiffness."""
from __future__ import annotations

from pathlib import Path

from ..errors import DataError, ParameterError
from ..units import NMM_PER_DEG
from ._common import RawDefaultsFormatter, check_writable, print_json

FIT_EXAMPLE = """example:
  modten stiffness fit fea_data/ --law quadratic -o law.json --plot k_vs_d.png
  modten stiffness fit neck_3.0mm.csv neck_5.0mm.csv neck_7.0mm.csv --json
"""
NECK_EXAMPLE = """example:
  modten stiffness neck 1.5 --law law.json
  modten stiffness neck 1.5 --law fea_data/ --kind power --json
"""


#: the law kinds offered (:data:`modten_design.stiffness.LAW_KINDS`, spelled here so that
#: ``modten --help`` need not import the fitting code; a test keeps the two equal)
LAW_KINDS = ("quadratic", "power", "series")


def register(sub):
    p = sub.add_parser("stiffness", help="FEA tables -> k per neck -> law k(d) -> neck for k",
                       description="Joint bending stiffness from FEA moment-angle tables.")
    s = p.add_subparsers(dest="stiffness_command", metavar="ACTION", parser_class=type(p))
    s.required = True

    f = s.add_parser("fit", help="fit M = k*theta per neck and a diameter law k(d)",
                     formatter_class=RawDefaultsFormatter, epilog=FIT_EXAMPLE,
                     description="Fit k per neck (least squares through the origin) and a law "
                                 "k(d) over the necks; prints a table, the law and a "
                                 "comparison of the law kinds.")
    f.add_argument("paths", nargs="+", metavar="PATH", help="FEA table files or folders")
    f.add_argument("--law", default="quadratic", choices=LAW_KINDS + ("auto",),
                   help="law kind ('auto': best monotone law by leave-one-out error)")
    f.add_argument("-o", "--output", metavar="LAW.json", help="write the law as JSON")
    f.add_argument("--plot", metavar="FILE", help="write a k(d) plot (.png, .svg, .pdf)")
    f.add_argument("--json", action="store_true", help="print JSON instead of tables")
    f.add_argument("--force", action="store_true", help="overwrite existing output files")
    f.set_defaults(func=run_fit)

    n = s.add_parser("neck", help="the neck diameter for a wanted stiffness",
                     formatter_class=RawDefaultsFormatter, epilog=NECK_EXAMPLE,
                     description="Invert a stiffness law: the neck (mm) giving K N*mm/deg.")
    n.add_argument("k", type=float, metavar="K", help="wanted stiffness, N*mm/deg")
    n.add_argument("--law", metavar="LAW.json|PATH",
                   help="a law file, or FEA tables to fit (default: the bundled fea_data)")
    n.add_argument("--kind", default="auto", choices=LAW_KINDS + ("auto",),
                   help="law kind when --law names FEA tables")
    n.add_argument("--json", action="store_true", help="print JSON")
    n.set_defaults(func=run_neck)


def _law_from(arg, kind):
    from ..stiffness import StiffnessLaw, default_law, fit_joint_stiffness, fit_stiffness_law
    if arg is None:
        return default_law(kind)
    path = Path(arg)
    if path.is_file() and path.suffix.lower() == ".json":
        return StiffnessLaw.load(path)
    if not path.exists():
        raise DataError("no such law file or FEA folder", path=path)
    return fit_stiffness_law(fit_joint_stiffness(path), kind, source=str(path))


def run_fit(args):
    from ..stiffness import compare_laws, fit_joint_stiffness, fit_stiffness_law
    # check outputs before computing, so that nothing is half-written on refusal
    for out, option in ((args.output, "-o"), (args.plot, "--plot")):
        if out:
            check_writable(out, args.force, option)    # one file for two options: refused
    if args.plot:
        from ..plotting.save import check_figure_path
        check_figure_path(args.plot, args.force)      # a known picture format
    joints = fit_joint_stiffness([Path(p) for p in args.paths])
    source = ", ".join(args.paths)
    comparison = compare_laws(joints, source=source)
    if args.law == "auto":
        law = comparison.best
    else:
        law = next((L for L in comparison.laws if L.kind == args.law), None)
        if law is None:
            law = fit_stiffness_law(joints, args.law, source=source)  # raises with the reason
    if args.output:
        law.save(args.output, force=args.force)
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        from ..plotting.save import save_figure
        from ..plotting.stiffness import plot_stiffness_law
        ax = plot_stiffness_law(law, joints, others=comparison.laws)
        save_figure(ax, args.plot, force=args.force, dpi=150)
    if args.json:
        # the schema: "joints" with exactly these keys, the law with its extras
        keys = ("neck_mm", "k_nmm_per_deg", "k_nm_per_rad", "r2", "points")
        law_json = law.to_dict()
        law_json["fits"] = [j.to_dict() for j in joints]       # stderr, nonlinearity, source
        law_json["comparison"] = comparison.to_dict()
        print_json({"joints": [{k: j.to_dict()[k] for k in keys} for j in joints],
                    "law": law_json})
        return 0
    print(f"{'neck [mm]':>9} {'k [N·mm/deg]':>13} {'k [N·m/rad]':>12} {'R²':>8} "
          f"{'points':>6} {'nonlin.':>8}")
    for j in joints:
        print(f"{j.neck_mm:>9.3f} {j.k_nmm_per_deg:>13.4f} {j.stiffness:>12.5f} "
              f"{j.r2:>8.5f} {j.points:>6d} {j.nonlinearity:>8.3f}")
    c = law.coefficients
    if law.kind == "quadratic":
        formula = f"k = {c[0]:.5g} + {c[1]:.5g}·d + {c[2]:.5g}·d²"
    elif law.kind == "power":
        formula = f"k = {c[0]:.5g}·d^{c[1]:.4g}"
    else:
        formula = f"1/k = 1/({c[0]:.5g}·d^{c[1]:.4g}) + 1/{c[2]:.5g}"
    print(f"\nlaw ({law.kind}, d in mm, k in N·mm/deg, valid {law.range_mm[0]:g}–"
          f"{law.range_mm[1]:g} mm): {formula}")
    if not law.is_monotone():
        print("warning: this law is not monotone over its range; it cannot be inverted")
    print("\n" + comparison.table())
    nonlinear = [j for j in joints if j.nonlinearity == j.nonlinearity
                 and abs(j.nonlinearity) > 0.1]
    if nonlinear:
        print(f"\nnote: {len(nonlinear)} joint(s) deviate more than 10 % from M = kθ at their "
              "largest angle (nonlin. column)")
    for label, out in (("law", args.output), ("plot", args.plot)):
        if out:
            print(f"wrote {label}: {out}")
    return 0


def run_neck(args):
    law = _law_from(args.law, args.kind)
    k = args.k * NMM_PER_DEG
    if not k > 0:
        raise ParameterError(f"K must be > 0 N*mm/deg, got {args.k}")
    neck = law.neck_for(k)
    if args.json:
        print_json({"neck_mm": neck * 1e3, "k_nmm_per_deg": args.k, "law": law.kind,
                    "range_mm": list(law.range_mm)})
    else:
        print(f"neck {neck * 1e3:.3f} mm for k = {args.k:g} N·mm/deg ({law.kind} law, "
              f"{law.range_mm[0]:g}–{law.range_mm[1]:g} mm)")
    return 0
