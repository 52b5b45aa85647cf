"""``modten design``: choose the neck diameters for a task file (shape programming)."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from ..units import DEG, MM, NMM_PER_DEG
from ..limits import MAX_SAMPLES
from ._common import (RawDefaultsFormatter, atomic_write, check_writable, count_arg,
                      current_plan, json_safe, print_json)

EXAMPLE = """example:
  modten design examples/reach_switch.toml -o out/reach
  modten design examples/grasp_sphere.toml --json --monte-carlo 50
  modten design examples/reach_switch.toml --robust yield --monte-carlo 200 -o out/robust
"""


def register(sub):
    p = sub.add_parser(
        "design", help="choose neck diameters so the robot meets a task's target shapes",
        formatter_class=RawDefaultsFormatter, epilog=EXAMPLE,
        description="Solve a design task (TOML: robot file, load cases, targets, limits, "
                    "catalog) with IPOPT over the necks and every case's equilibrium, then "
                    "check the design by independent forward solves.  Prints the necks per "
                    "module and the joint types to print (necks closer than the print "
                    "tolerance merged), each case's target errors and designed tensions, the "
                    "objective explained, the print-tolerance report and the time.  With -o "
                    "writes the designed robot TOML, the design (necks, tensions, errors) as "
                    "JSON, one PNG per case and, when the mesh generator is available, the "
                    "STL joint set of the joint types.  After printing, 'modten tensions "
                    "TASK.toml --robot ROBOT.toml' re-tunes the tensions.  Exit status 1 when "
                    "a target is not met.")
    p.add_argument("task", metavar="TASK.toml", help="task file")
    p.add_argument("-o", "--outdir", help="folder for the robot file, plots and joint set")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.add_argument("--monte-carlo", type=count_arg(MAX_SAMPLES), default=None, metavar="N",
                   help="forward-solved Monte Carlo samples of the print tolerance "
                        "(default: the task's)")
    p.add_argument("--robust", choices=("yield", "quantile", "expected", "worst"),
                   default=None, help="robust design under the print tolerance (default: "
                   "the task's; 'yield' maximises the share of prints meeting every target, "
                   "'quantile' minimises the 90 %% quantile of the largest error/tolerance)")
    p.add_argument("--robust-retune", action="store_true",
                   help="the robust design counts the prints after re-tuning the free "
                        "tensions to each (calibrate, then modten tensions)")
    p.add_argument("--target-yield", type=float, default=None, metavar="P",
                   help="asked yield in percent: below it the design is NOT MET and the "
                        "report gives the levers that would reach it")
    p.add_argument("--no-stl", action="store_true", help="do not write the joint set")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run)


def run(args):
    from ..design import design_task, load_task

    from ..errors import ParameterError

    task = load_task(args.task)
    over = {}
    if args.monte_carlo is not None:
        over["monte_carlo"] = args.monte_carlo
    if args.robust is not None:
        over["robust"] = args.robust
    if args.robust_retune:
        over["robust_retune"] = True
    if args.target_yield is not None:
        if not 0 < args.target_yield < 100:
            raise ParameterError(f"--target-yield must be a percentage between 0 and 100, "
                                 f"got {args.target_yield:g}")
        over["target_yield"] = args.target_yield / 100
    samples = over.get("monte_carlo", task.options.get("monte_carlo", 0))
    out = Path(args.outdir) if args.outdir else None
    files = []
    yield_png = None
    if out is not None:
        files = [out / f"{task.name}_robot.toml"] + [out / f"{task.name}_{c.name}.png"
                                                     for c in task.cases] + \
            [out / f"{task.name}_design.json"]
        yield_png = out / f"{task.name}_yield.png" if samples else None
        for f in files + [out / "manifest.json"] + ([yield_png] if yield_png else []):
            check_writable(f, args.force)
    t0 = time.perf_counter()

    def progress(msg):
        if not args.quiet:
            print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    design = design_task(task, progress=progress, **over)
    written = []
    if out is not None:
        from ..robot import save_robot
        robot = design.robot.with_(name=f"{task.robot.name}-{task.name}")
        # the folder is one result: the robot names the manifest written last, and is
        # refused by load_robot while the folder is not whole
        plan = current_plan()       # set by main(): the files are written together
        written.append(str(save_robot(robot, files[0], force=args.force,
                                      manifest="manifest.json" if plan else None)))
        # the designed tensions (and everything else the design reports) beside the robot
        written.append(str(atomic_write(files[-1], json.dumps(
            json_safe({"task": task.name, "robot_file": files[0].name, **design.to_dict()}),
            indent=2) + "\n", force=args.force)))
        import matplotlib
        matplotlib.use("Agg")
        from ..plotting.design import plot_design_case
        from ..plotting.save import save_figure
        for i, c in enumerate(task.cases):
            if design.cases[i].shape is None:
                continue
            save_figure(plot_design_case(design, i, case=c), files[1 + i], force=args.force)
            written.append(str(files[1 + i]))
        yr = design.yield_report
        if yield_png is not None and yr is not None and yr.errors is not None:
            from ..plotting.design import plot_yield
            save_figure(plot_yield(yr)[0], yield_png, force=args.force)
            written.append(str(yield_png))
        if not args.no_stl:
            try:
                from ..cad import write_joint_set
            except ImportError:
                write_joint_set = None
            if write_joint_set is not None:
                progress(f"writing the STL joint set ({len(design.types)} joint types)")
                write_joint_set(design.robot.with_necks(design.type_necks), out / "joints",
                                force=args.force)
                written.append(str(out / "joints"))
        if plan is not None:        # last: a folder without it is refused by load_robot
            plan.write_manifest(out / "manifest.json", {"command": "modten design",
                                                        "task": task.name}, force=args.force)
            written.append(str(out / "manifest.json"))
    elapsed = time.perf_counter() - t0
    if args.json:
        d = design.to_dict()
        d["task"] = task.name
        d["written"] = written
        d["time_s"] = elapsed
        d["retune_command"] = (f"modten tensions {args.task} --robot "
                               f"{files[0] if out is not None else 'DESIGNED_ROBOT.toml'}")
        print_json(d)
        return 0 if design.success else 1
    st = design.stats
    print(f"task {task.name}: {'SUCCESS' if design.success else 'NOT MET'} "
          f"({st.method}, {st.iterations} IPOPT iterations, "
          f"{st.statics_solves} statics solves, {elapsed:.2f} s)")
    if not design.success:
        print(f"reason: {design.message}")
    lengths = design.segment_lengths if design.length_choice is not None else None
    extra = f" {'segment_mm':>10}" if lengths is not None else ""
    print(f"{'module':>6} {'neck_mm':>8} {'k_nmm_per_deg':>14} {'type':>5} {'catalog':>8}{extra}")
    for i, d in enumerate(design.necks):
        cat = "" if design.catalog_choice is None else f"#{design.catalog_choice[i] + 1}"
        seg = f" {lengths[i] / MM:>10.2f}" if lengths is not None else ""
        print(f"{i + 1:>6} {d / MM:>8.3f} {design.stiffness[i] / NMM_PER_DEG:>14.3f} "
              f"{'#' + str(design.type_choice[i] + 1):>5} {cat:>8}{seg}")
    print(f"joint types to print ({len(design.types)}; necks closer than the print tolerance "
          f"±{design.print_tolerance / MM:g} mm merged):")
    for k, t in enumerate(design.types):
        mods = [i + 1 for i, c in enumerate(design.type_choice) if c == k]
        dev = max(abs(design.necks[i - 1] - t) for i in mods) / MM
        print(f"  #{k + 1} {t / MM:.3f} mm × {len(mods)}: module(s) "
              f"{', '.join(map(str, mods))} (designed within ±{dev:.3f} mm)")
    for c in design.cases:
        ten = ", ".join(f"{k} {v:.3f} N" for k, v in c.tensions.items())
        print(f"case {c.name}: max error {c.max_error_mm:.3f} mm, tensions {ten}")
        if c.shape is not None:
            print(f"  tip {[round(float(v), 2) for v in c.shape.tip / MM]} mm, largest bend "
                  f"{c.shape.lam.max() / DEG:.1f}° (limit {design.bend_limit / DEG:.1f}°)")
        for e in c.errors:
            extra = ""
            if e.kind == "keepout":
                extra = f" (clearance {e.detail['clearance_mm']:.2f} mm)"
            print(f"  {e.name:20s} {e.kind:10s} {e.value_user:9.3f} {e.unit_user} "
                  f"{'ok' if e.met else 'MISSED'}{extra}")
    print(design.explain_objective())
    if design.continuous is not None:
        co = design.continuous
        necks = ", ".join(f"{v / MM:.3f}" for v in co.necks)
        print(f"continuous optimum before rounding to the catalog: "
              f"{'meets every target' if co.success else 'NOT MET'}, objective "
              f"{co.objective:.4g}, max error {co.max_error / MM:.3f} mm / "
              f"{co.max_direction_error / DEG:.2f}°")
        if not design.success:
            print(f"  necks mm: {necks}")
            if co.free_tensions:
                print("  tensions: " + "; ".join(
                    f"{c}: " + ", ".join(f"{k} {v:.3f} N" for k, v in t.items())
                    for c, t in co.free_tensions.items()))
    if design.stats.stages:
        print("stages:")
        for line in design.stats.stages:
            print(f"  {line}")
    if design.tolerance is not None:
        print(design.tolerance.table())
    if design.yield_report is not None:
        print(design.yield_report.table())
    robot_file = files[0] if out is not None else "DESIGNED_ROBOT.toml"
    print(f"after printing (or calibrating) the robot, re-tune its tensions to this task: "
          f"modten tensions {args.task} --robot {robot_file}")
    for w in written:
        print(f"wrote {w}")
    print(f"time {elapsed:.2f} s")
    return 0 if design.success else 1
