"""``modten predict``: how well a robot file predicts measured poses (held-out validation)."""
from __future__ import annotations

from ._common import RawDefaultsFormatter, check_writable, print_json

EXAMPLE = """example:
  modten calibrate robot.toml train.toml --fit section_scale,tendon_zero,base_frame \\
      -o calibrated.toml
  modten predict calibrated.toml val.toml --csv val.csv --plot val.png

The robot file is used as written: its tendon zeros (zero_mm) and pretensions, its
[base_frame] and [[marker]] offsets apply; a marker of the set named as a [[marker]] of the
robot is predicted at the robot's offset.
exit status: 0 every pose predicted; 2 bad input; 1 a pose has no equilibrium.
"""


def register(sub):
    p = sub.add_parser(
        "predict", help="a robot file's tip RMSE on a measurement set (held-out poses)",
        formatter_class=RawDefaultsFormatter, epilog=EXAMPLE,
        description="Solve every pose of a measurement set on a robot file and compare the "
                    "predicted markers with the measured ones: RMSE of the 3-D distance, "
                    "unaligned and after removing each marker's mean offset (mm); per-pose "
                    "CSV and a measured-vs-predicted plot on request.")
    p.add_argument("robot", metavar="ROBOT.toml", help="robot file (e.g. a calibrated one)")
    p.add_argument("measurements", metavar="MEASUREMENTS.toml", help="measurement-set file")
    p.add_argument("--csv", metavar="CSV", help="per pose and marker: measured, predicted, "
                   "error (mm)")
    p.add_argument("--plot", metavar="PNG", help="measured vs predicted per axis, error per "
                   "pose")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--force", action="store_true", help="overwrite output files")
    p.set_defaults(func=run)


def run(args):
    from ..calibration import load_measurements, predict
    from ..errors import ConvergenceError
    from ..robot import load_robot

    if args.csv:
        check_writable(args.csv, args.force, "--csv")
    if args.plot:
        from ..plotting.save import check_figure_path
        check_figure_path(args.plot, args.force)
        check_writable(args.plot, args.force, "--plot")
    robot = load_robot(args.robot)
    ms = load_measurements(args.measurements, robot)
    try:
        pred = predict(robot, ms)
    except ConvergenceError as exc:
        print(f"modten predict: {exc}")
        return 1
    wrote = []
    if args.csv:
        from ._common import atomic_write
        atomic_write(args.csv, pred.csv_text(), force=args.force)
        wrote.append(args.csv)
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        from ..plotting.calibration import plot_prediction
        from ..plotting.save import save_figure
        save_figure(plot_prediction(pred), args.plot, force=args.force, dpi=110)
        wrote.append(args.plot)
    if args.json:
        d = pred.to_dict()
        d["wrote"] = wrote
        print_json(d)
        return 0
    r = pred.rmse
    print(f"{robot.name} on {ms.source}: {ms.n_poses} poses, {len(pred.rows)} markers")
    print(f"tip RMSE {r.position * 1e3:.2f} mm unaligned, {r.aligned * 1e3:.2f} mm after "
          "removing each marker's mean offset")
    for key, off in pred.offset.items():
        print(f"  mean offset of {key}: (" + ", ".join(f"{v * 1e3:.2f}" for v in off)
              + ") mm (predicted - measured)")
    if r.angle == r.angle:
        print(f"joint-direction RMSE {r.angle * 57.29577951308232:.2f} deg")
    for w in wrote:
        print(f"wrote {w}")
    return 0
