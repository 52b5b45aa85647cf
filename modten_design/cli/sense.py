"""``modten sense``: magnetic proprioception — fit, estimate, simulate, schedule."""
from __future__ import annotations

from ._common import RawDefaultsFormatter, count_arg, print_json

EXAMPLE = """examples:
  modten sense simulate examples/modten10.toml -o sim/
  modten sense fit sim/train.csv --cal sim/cal.csv -o model.json
  modten sense estimate model.json sim/robot.csv --robot examples/modten10.toml -o est.csv
  modten sense schedule examples/modten10.toml
See docs/sensing.md for the [sensing] table and the CSV columns.
"""


def register(sub):
    p = sub.add_parser("sense", help="joint angles and shape from the coils and magnetometers",
                       formatter_class=RawDefaultsFormatter, epilog=EXAMPLE,
                       description="Magnetic proprioception (docs/sensing.md): fit estimators "
                                   "from rig wobbles, estimate joint angles and the shape from "
                                   "robot readings, simulate data sets, compare coil "
                                   "schedules.")
    s = p.add_subparsers(dest="sense_command", metavar="SUBCOMMAND", required=True)

    f = s.add_parser("fit", help="fit both estimators from rig sets (labels from gravity)",
                     formatter_class=RawDefaultsFormatter, epilog=EXAMPLE)
    f.add_argument("train", metavar="TRAIN.csv", help="training wobble (one joint's rig set)")
    f.add_argument("--cal", metavar="CAL.csv", help="each joint's short calibration wobble")
    f.add_argument("--robot", metavar="ROBOT.toml", help="robot file with the [sensing] table "
                                                         "(default: the published hardware)")
    f.add_argument("--labels", choices=("exact", "published"), default="exact",
                   help="gravity labels: the exact inverse of the minimal rotation, or the "
                        "paper's atan2(-rx rz, ry)")
    f.add_argument("--rig-tilt-deg", type=float, metavar="DEG",
                   help="the rig tilted on purpose by DEG about the lower segment's x axis "
                        "(60 makes the boards' turn observable; default: upright)")
    f.add_argument("--no-learned", action="store_true", help="fit the physics estimator only")
    f.add_argument("--onnx", metavar="FILE", help="also export the MLP as ONNX (needs onnx)")
    f.add_argument("-o", "--output", required=True, metavar="MODEL.json")
    f.add_argument("--force", action="store_true", help="overwrite outputs")
    f.set_defaults(func=run_fit)

    e = s.add_parser("estimate", help="joint angles (and the tip) from sensor readings",
                     formatter_class=RawDefaultsFormatter, epilog=EXAMPLE)
    e.add_argument("model", metavar="MODEL.json")
    e.add_argument("samples", metavar="SAMPLES.csv")
    e.add_argument("--robot", metavar="ROBOT.toml",
                   help="chain every waypoint to a shape (adds tip_x_mm, tip_y_mm, tip_z_mm)")
    e.add_argument("--estimator", choices=("physics", "learned"),
                   help="default: the model's (the better on held-out data)")
    e.add_argument("--method", choices=("newton", "table"), default="newton",
                   help="the physics estimator's inversion: Gauss-Newton, or one step from a "
                        "0.5 deg table (built first, ~1 s a joint; then ~0.1 ms a reading)")
    e.add_argument("-o", "--output", required=True, metavar="EST.csv")
    e.add_argument("--plot", metavar="FILE", help="picture of the shapes (needs --robot; "
                                                  ".png, .svg, .pdf, .jpg)")
    e.add_argument("--view", default="xz", choices=("xz", "yz", "xy"),
                   help="the picture's view of the base frame")
    e.add_argument("--force", action="store_true", help="overwrite outputs")
    e.set_defaults(func=run_estimate)

    m = s.add_parser("simulate", help="write rig and robot sets with realistic nuisances",
                     formatter_class=RawDefaultsFormatter, epilog=EXAMPLE)
    m.add_argument("robot", metavar="ROBOT.toml")
    m.add_argument("-o", "--output", required=True, metavar="FOLDER",
                   help="writes train.csv, cal.csv, robot.csv, truth.csv")
    m.add_argument("--train-waypoints", type=count_arg(100000, 8), default=300)
    m.add_argument("--cal-waypoints", type=count_arg(100000, 8), default=40)
    m.add_argument("--poses", type=count_arg(100000, 1), default=40,
                   help="robot poses (statics shapes for random tensions)")
    m.add_argument("--ideal", action="store_true", help="no nuisances and no noise")
    m.add_argument("--rig-tilt-deg", type=float, metavar="DEG",
                   help="rig sets from a rig tilted by DEG about the lower segment's x axis")
    m.add_argument("--seed", type=count_arg(2 ** 31), default=0)
    m.add_argument("--force", action="store_true", help="overwrite outputs")
    m.set_defaults(func=run_simulate)

    c = s.add_parser("schedule", help="rate of each coil schedule (and its accuracy)",
                     formatter_class=RawDefaultsFormatter, epilog=EXAMPLE)
    c.add_argument("robot", metavar="ROBOT.toml")
    c.add_argument("--accuracy", action="store_true",
                   help="also simulate each schedule (known units, noise only) on 20 poses")
    c.add_argument("--json", action="store_true", help="print JSON")
    c.set_defaults(func=run_schedule)


def _spec(robot_path):
    from ..sensing import SensingSpec, load_sensing
    return load_sensing(robot_path) if robot_path else SensingSpec()


def _rig_tilt(deg):
    import math

    from ..errors import ParameterError
    if deg is None:
        return None
    if not math.isfinite(deg) or not 0.0 <= deg <= 90.0:
        raise ParameterError(f"--rig-tilt-deg must be within 0–90, got {deg}")
    return [math.radians(deg), 0.0]


def run_fit(args):
    from ..files import check_writable
    from ..sensing import read_samples
    from ..sensing.model import fit_model

    check_writable(args.output, args.force, "-o")
    if args.onnx:
        check_writable(args.onnx, args.force, "--onnx")
        try:
            import onnx  # noqa: F401
        except ImportError:
            from ..errors import ParameterError
            raise ParameterError("--onnx: ONNX export needs the onnx package, which is not "
                                 "installed (pip install onnx)") from None
    spec = _spec(args.robot)
    train = read_samples(args.train, mag_range=spec.mag_range)
    cal = read_samples(args.cal, mag_range=spec.mag_range) if args.cal else None
    model = fit_model(spec, train, cal, label_method=args.labels, learned=not args.no_learned,
                      rig_tilt=_rig_tilt(args.rig_tilt_deg))
    if args.onnx:
        if model.learned is None:
            from ..errors import ParameterError
            raise ParameterError("--onnx needs the learned estimator (drop --no-learned)")
        model.learned.export_onnx(args.onnx)
    model.save(args.output, force=args.force)
    print(f"calibrated joints {sorted(model.physics.units)} from {args.train}"
          + (f" and {args.cal}" if args.cal else ""))
    for name, v in model.scores.items():
        print(f"  {name}: held-out direction RMS {v:.2f} deg (labels without the fitted "
              "board tilt)")
    for j, fit in sorted(model.fits.items(), key=lambda kv: int(kv[0])):
        print(f"  joint {j}: labels moved {fit['label_shift_deg']:.2f} deg by the fitted "
              f"mounting, field residual {fit['field_rms_ut']:.2f} uT, board's turn about its "
              f"axis sigma {fit['mount_turn_sigma_deg']:.1f} deg (prior 2.0: unobserved)")
    print(f"default estimator: {model.default}")
    print(f"wrote {args.output}" + (f" and {args.onnx}" if args.onnx else ""))
    return 0


def run_estimate(args):
    import numpy as np

    from ..errors import DataError
    from ..files import atomic_write, check_writable
    from ..sensing import estimates_csv, load_sensing, read_samples
    from ..sensing.model import load_model

    check_writable(args.output, args.force, "-o")
    if args.plot:
        if not args.robot:
            from ..errors import ParameterError
            raise ParameterError("--plot draws the shapes: it needs --robot ROBOT.toml")
        from ..plotting.save import check_figure_path
        check_figure_path(args.plot, args.force)
    model = load_model(args.model)
    robot = None
    if args.robot:
        from ..robot import load_robot
        robot = load_robot(args.robot)
        model.check_hardware(load_sensing(args.robot), args.robot)
    r = read_samples(args.samples, mag_range=model.spec.mag_range)
    tips = None
    if robot is not None:
        n = robot.n_modules
        if max(r.joints) > n:
            raise DataError(f"joint {max(r.joints)} is not a joint of robot {robot.name!r} "
                            f"(it has {n})", path=args.samples)
        keys = np.column_stack([r.run, r.waypoint])
        uniq, inv = np.unique(keys, axis=0, return_inverse=True)
        counts = np.bincount(inv.ravel(), minlength=len(uniq))
        bad = np.flatnonzero(counts != n)
        if bad.size:
            run, wp = uniq[bad[0]]
            raise DataError(f"run {run}, waypoint {wp} has {counts[bad[0]]} of the robot's "
                            f"{n} joints: a shape needs every joint", path=args.samples)
    est = model.estimate(r, args.estimator, method=args.method)
    if robot is not None:
        from ..sensing import Kinematics, chain_shape
        order = np.lexsort((r.joint, inv.ravel()))
        th = est.theta[order].reshape(-1, n)
        la = est.lam[order].reshape(-1, n)
        cov = est.cov[order].reshape(-1, n, 2, 2) if np.isfinite(est.cov).all() else None
        shape = chain_shape(Kinematics(robot), th, la, cov)
        tips = shape.tip[inv.ravel()]
    atomic_write(args.output, estimates_csv(r.run, r.waypoint, r.joint, est.theta, est.lam,
                                            tips), force=args.force)
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        from ..plotting.save import save_figure
        from ..plotting.sensing import plot_sensed_shapes
        ax = plot_sensed_shapes(shape, view=args.view)
        save_figure(ax.figure, args.plot, force=args.force)
    print(f"{len(r)} readings of joints {list(r.joints)} by the {est.estimator} estimator: "
          f"{est.message}")
    if np.isfinite(est.sigma).any():
        print(f"  median direction sigma {np.degrees(np.nanmedian(est.sigma)):.2f} deg")
    if tips is not None:
        sig = shape.sigma[:, -1]
        if np.isfinite(sig).any():
            print(f"  {len(shape.tip)} shapes; median tip sigma {np.nanmedian(sig) * 1e3:.1f} mm")
    print(f"wrote {args.output}" + (f" and {args.plot}" if args.plot else ""))
    return 0


def run_simulate(args):
    import numpy as np

    from ..files import atomic_write, check_writable
    from ..robot import load_robot
    from ..sensing import (Kinematics, Nuisances, draw_units, estimates_csv, load_sensing,
                           samples_csv, simulate_rig, simulate_robot)
    from ..sensing.simulate import statics_poses
    from ._common import output_folder

    folder = output_folder(args.output)
    paths = {k: check_writable(folder / f"{k}.csv", args.force, "-o")
             for k in ("train", "cal", "robot", "truth")}
    robot = load_robot(args.robot)
    spec = load_sensing(args.robot)
    nu = Nuisances.none() if args.ideal else Nuisances()
    rng = np.random.default_rng(args.seed)
    n = robot.n_modules
    units = draw_units(n, nu, rng)
    tilt = _rig_tilt(args.rig_tilt_deg)
    train, _ = simulate_rig(spec, units, [1], waypoints=args.train_waypoints, nuisances=nu,
                            rig_tilt=tilt, seed=args.seed + 1)
    cal, _ = simulate_rig(spec, units, range(1, n + 1), waypoints=args.cal_waypoints,
                          nuisances=nu, rig_tilt=tilt, seed=args.seed + 2)
    q = statics_poses(robot, args.poses, rng)
    kin = Kinematics(robot)
    rob = simulate_robot(spec, units, kin, q, nuisances=nu, seed=args.seed + 3)
    from ..sensing import angles_of, chain_shape
    th, la = angles_of(q)
    tips = chain_shape(kin, th, la).tip
    m = q.shape[0]
    wp = np.repeat(np.arange(1, m + 1), n)
    truth = estimates_csv(np.ones(m * n), wp, np.tile(np.arange(1, n + 1), m), th.ravel(),
                          la.ravel(), np.repeat(tips, n, axis=0))
    for key, text in (("train", samples_csv(*train)), ("cal", samples_csv(*cal)),
                      ("robot", samples_csv(*rob)), ("truth", truth)):
        atomic_write(paths[key], text, force=args.force)
    print(f"{robot.name}: {n} joints, {'no nuisances' if args.ideal else 'with nuisances'} "
          f"(seed {args.seed})")
    where = f"a rig tilted {args.rig_tilt_deg:g}°" if tilt else "the upright rig"
    print(f"  train.csv: joint 1 on {where}, {args.train_waypoints} waypoints")
    print(f"  cal.csv: every joint on {where}, {args.cal_waypoints} waypoints each")
    print(f"  robot.csv: {m} statics poses, one coil at a time; truth.csv: their angles, tips")
    print(f"wrote {folder}")
    return 0


def run_schedule(args):
    import numpy as np

    from ..robot import load_robot
    from ..sensing import load_sensing
    from ..sensing.schedules import SCHEDULES, schedule, schedule_period

    robot = load_robot(args.robot)
    spec = load_sensing(args.robot)
    sizes = sorted({robot.n_modules, 10, 30})
    rows = []
    for name in SCHEDULES:
        for n in sizes:
            period = schedule_period(spec, schedule(name, n))
            rows.append({"schedule": name, "modules": n, "period_ms": period * 1e3,
                         "rate_hz": 1.0 / period})
    acc = {}
    if args.accuracy:
        acc = _schedule_accuracy(robot, spec)
    if args.json:
        print_json({"robot": robot.name, "read_ms_per_sensor": spec.read_per_sensor * 1e3,
                    "schedules": rows, "direction_rms_deg": acc})
        return 0
    print(f"{robot.name}: {spec.coil_settle * 1e3:g} ms coil settling, "
          f"{spec.samples_per_phase} sample(s) at {spec.mag_rate:g} Hz, "
          f"{spec.read_per_sensor * 1e3:g} ms bus per sensor")
    print(f"{'schedule':>14} {'modules':>8} {'period_ms':>10} {'rate_hz':>8}"
          + (f" {'direction_rms_deg':>18}" if acc else ""))
    for r in rows:
        a = acc.get(r["schedule"]) if r["modules"] == robot.n_modules else None
        print(f"{r['schedule']:>14} {r['modules']:>8} {r['period_ms']:>10.0f} "
              f"{r['rate_hz']:>8.2f}" + (f" {a:>18.2f}" if a is not None else ""))
    del np
    return 0


def _schedule_accuracy(robot, spec):
    import numpy as np

    from ..sensing import (Kinematics, Nuisances, PhysicsEstimator, angles_of, draw_units,
                           random_tilts)
    from ..sensing.schedules import SCHEDULES, estimate_schedule, schedule, simulate_schedule
    from ..conventions import direction
    n = robot.n_modules
    rng = np.random.default_rng(0)
    units = draw_units(n, Nuisances(), rng)
    est = PhysicsEstimator(spec, {j + 1: u for j, u in enumerate(units.units)})
    kin = Kinematics(robot)
    q = np.stack([random_tilts(n, min(robot.bend_limit, 0.5), rng) for _ in range(20)])
    th, la = angles_of(q)
    out = {}
    for name in SCHEDULES:
        s = schedule(name, n)
        qe, _ = estimate_schedule(est, kin, simulate_schedule(spec, units.units, kin, q, s), s)
        te, le = angles_of(qe)
        c = np.clip(np.sum(direction(te, le) * direction(th, la), axis=-1), -1, 1)
        out[name] = float(np.degrees(np.sqrt(np.mean(np.arccos(c) ** 2))))
    return out
