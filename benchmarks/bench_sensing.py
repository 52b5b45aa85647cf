"""Benchmark of magnetic proprioception on a synthetic 10-module robot with nuisances.

The robot of examples/modten10.toml with the default [sensing] hardware; every unit pair
drawn with the default nuisances (modten_design.sensing.Nuisances: 5 % coil gain, 2° coil
tilt, 2° board mounting about each axis, 2 % soft iron, 30 µT hard iron, a 50 µT Earth field
with drift, 3 % coil heating, 0.3 µT noise, 0.15 µT quantisation, a 0.5° rig tilt).  Fitted
from simulated rig sets written to and read back from CSV (joint 1: 500 waypoints, the
published training approach; every joint: a 60-waypoint calibration wobble); scored on held-out
robot poses (statics shapes of random tendon tensions, one coil at a time) against the truth:
joint direction error, tip RMSE, and the paper's position RMSE over the pivots and the tip.
The same units calibrated on a rig tilted 60° ("rig60", beyond the paper: gravity off the
coil's axis makes the boards' turn observable).  Then the coil schedules: rates for 10 and 30 modules (the default 10 ms bus per sensor, which
reproduces the paper's ~80 ms a joint, and a 1 ms bus), and the accuracy of each on the same
held-out poses with the fitted physics estimator.

Prints a table and writes benchmarks/results/sensing.json.

Run: python benchmarks/bench_sensing.py  [--quick]
Goals: tip RMSE <= 8 mm free-space (the paper: 25.5 mm), joint direction error <= 1°,
fit <= 2 min on 2 cores, estimate <= 1 ms per robot reading, a schedule >= 10 Hz.
"""
import json
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from modten_design.conventions import direction
from modten_design.resources import bundled_path
from modten_design.robot import load_robot
from modten_design.sensing import (Kinematics, Nuisances, SensingSpec, angles_of, chain_shape,
                                   draw_units, fit_model, read_samples, simulate_rig,
                                   simulate_robot, write_samples)
from modten_design.sensing import PhysicsEstimator, UnitCalibration
from modten_design.sensing.schedules import (SCHEDULES, estimate_schedule, own_coil_fields,
                                             schedule, schedule_period, simulate_schedule)
from modten_design.sensing.simulate import statics_poses

QUICK = "--quick" in sys.argv
OUT = Path(__file__).resolve().parent / "results" / "sensing.json"
DEG = np.pi / 180


def direction_rms(th, la, th0, la0):
    c = np.clip(np.sum(direction(th, la) * direction(th0, la0), axis=-1), -1, 1)
    return float(np.degrees(np.sqrt(np.mean(np.arccos(c) ** 2))))


def timed(fn):
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t, time.process_time() - c


def main():
    robot = load_robot(bundled_path("examples") / "modten10.toml")
    n = robot.n_modules
    spec = SensingSpec()
    nu = Nuisances()
    rng = np.random.default_rng(2026)
    units = draw_units(n, nu, rng)
    kin = Kinematics(robot)
    tmp = Path(tempfile.mkdtemp(prefix="bench_sensing_"))
    wp_train, wp_cal, n_poses = (150, 30, 30) if QUICK else (500, 60, 120)
    cols, _ = simulate_rig(spec, units, [1], waypoints=wp_train, seed=1)
    write_samples(tmp / "train.csv", *cols)
    cols, _ = simulate_rig(spec, units, range(1, n + 1), waypoints=wp_cal, seed=2)
    write_samples(tmp / "cal.csv", *cols)
    q = statics_poses(robot, n_poses, rng)
    m = q.shape[0]
    write_samples(tmp / "robot.csv", *simulate_robot(spec, units, kin, q, seed=3))
    train, cal, held = (read_samples(tmp / f) for f in ("train.csv", "cal.csv", "robot.csv"))
    th0, la0 = angles_of(q)
    truth = chain_shape(kin, th0, la0)

    results = {"machine": f"{os.cpu_count()} cores, shared with other jobs (loaded)",
               "robot": robot.name, "modules": n, "held_out_poses": m,
               "train_waypoints": wp_train, "cal_waypoints_per_joint": wp_cal,
               "max_bend_deg": float(np.degrees(la0.max())), "estimators": {}}
    for labels in ("exact", "published"):
        model, wall, cpu = timed(lambda: fit_model(spec, train, cal, label_method=labels))
        for name in ("physics", "learned"):
            est_fn = model.estimator(name)
            est_fn.estimate(held.field[:n], held.joint[:n])           # warm (grids)
            est, ewall, ecpu = timed(lambda: model.estimate(held, name))
            th = est.theta.reshape(m, n)
            la = est.lam.reshape(m, n)
            shape = chain_shape(kin, th, la)
            tip = np.linalg.norm(shape.tip - truth.tip, axis=1)
            pts = np.concatenate([shape.pivots, shape.tip[:, None]], axis=1)
            pts0 = np.concatenate([truth.pivots, truth.tip[:, None]], axis=1)
            pos = np.sqrt(np.mean(np.sum((pts - pts0) ** 2, axis=-1)))
            one = held.where(np.arange(len(held)) < n)
            _, swall, scpu = timed(lambda: model.estimate(one, name))
            results["estimators"][f"{name}/{labels}"] = {
                "direction_rms_deg": direction_rms(th, la, th0, la0),
                "direction_p95_deg": float(np.degrees(np.percentile(np.arccos(np.clip(np.sum(
                    direction(th, la) * direction(th0, la0), -1), -1, 1)), 95))),
                "tip_rmse_mm": float(np.sqrt(np.mean(tip ** 2)) * 1e3),
                "position_rmse_mm": float(pos * 1e3),
                "held_out_score_deg": model.scores.get(name),
                "fit_wall_s": wall, "fit_cpu_s": cpu,
                "estimate_ms_per_reading_batch": ewall / m * 1e3,
                "estimate_cpu_ms_per_reading_batch": ecpu / m * 1e3,
                "estimate_ms_single_reading": swall * 1e3,
                "estimate_cpu_ms_single_reading": scpu * 1e3,
                "default": model.default == name}
        if labels == "exact":
            physics = model.physics
            # the live path: one linear step from a precomputed 0.5° table
            _, build, _ = timed(lambda: model.estimate(held.where(np.arange(len(held)) < n),
                                                       method="table"))
            est, ewall, ecpu = timed(lambda: model.estimate(held, method="table"))
            th, la = est.theta.reshape(m, n), est.lam.reshape(m, n)
            one = held.where(np.arange(len(held)) < n)
            singles = [timed(lambda: model.estimate(one, method="table"))[1:]
                       for _ in range(20)]
            results["table"] = {
                "build_wall_s": build, "direction_rms_deg": direction_rms(th, la, th0, la0),
                "estimate_ms_per_reading_batch": ewall / m * 1e3,
                "estimate_cpu_ms_per_reading_batch": ecpu / m * 1e3,
                "estimate_ms_single_reading": float(np.median([w for w, _ in singles]) * 1e3),
                "estimate_cpu_ms_single_reading": float(np.median([c for _, c in singles])
                                                        * 1e3)}
    # beyond the paper: the same units calibrated on a rig tilted 60° (the boards' turn
    # becomes observable); physics only
    tilt = np.array([60 * DEG, 0.0])
    cols, _ = simulate_rig(spec, units, [1], waypoints=wp_train, rig_tilt=tilt, seed=11)
    write_samples(tmp / "train60.csv", *cols)
    cols, _ = simulate_rig(spec, units, range(1, n + 1), waypoints=wp_cal, rig_tilt=tilt,
                           seed=12)
    write_samples(tmp / "cal60.csv", *cols)
    model60, wall, cpu = timed(lambda: fit_model(spec, read_samples(tmp / "train60.csv"),
                                                 read_samples(tmp / "cal60.csv"),
                                                 learned=False, rig_tilt=tilt))
    est, ewall, ecpu = timed(lambda: model60.estimate(held))
    th, la = est.theta.reshape(m, n), est.lam.reshape(m, n)
    shape = chain_shape(kin, th, la)
    pts = np.concatenate([shape.pivots, shape.tip[:, None]], axis=1)
    pts0 = np.concatenate([truth.pivots, truth.tip[:, None]], axis=1)
    results["estimators"]["physics/rig60"] = {
        "direction_rms_deg": direction_rms(th, la, th0, la0),
        "direction_p95_deg": float(np.degrees(np.percentile(np.arccos(np.clip(np.sum(
            direction(th, la) * direction(th0, la0), -1), -1, 1)), 95))),
        "tip_rmse_mm": float(np.sqrt(np.mean(np.sum((shape.tip - truth.tip) ** 2, 1))) * 1e3),
        "position_rmse_mm": float(np.sqrt(np.mean(np.sum((pts - pts0) ** 2, -1))) * 1e3),
        "held_out_score_deg": model60.scores.get("physics"),
        "fit_wall_s": wall, "fit_cpu_s": cpu,
        "estimate_ms_per_reading_batch": ewall / m * 1e3,
        "estimate_cpu_ms_per_reading_batch": ecpu / m * 1e3,
        "estimate_ms_single_reading": float("nan"),
        "estimate_cpu_ms_single_reading": float("nan"), "default": True,
        "board_turn_sigma_deg": float(np.median([f["mount_turn_sigma_deg"]
                                                 for f in model60.fits.values()]))}
    # what the crooked boards leave: each board's turn about its axis
    results["mount_turn_deg_rms"] = float(np.degrees(np.sqrt(np.mean(
        [u.mount[2] ** 2 for u in units.units]))))

    # the error budget: the estimator knowing every unit exactly (the noise floor), and
    # knowing all but each board's turn about its axis (what the rig cannot see)
    oracle = {j + 1: u for j, u in enumerate(units.units)}
    no_turn = {j: UnitCalibration(u.gain, u.coil_tilt, np.array([*u.mount[:2], 0.0]),
                                  u.soft_iron, u.rest_tilt) for j, u in oracle.items()}
    budget = {}
    for key, us in (("true_units", oracle), ("true_units_but_board_turn", no_turn)):
        e = PhysicsEstimator(spec, us).estimate(held.field, held.joint)
        th, la = e.theta.reshape(m, n), e.lam.reshape(m, n)
        shape = chain_shape(kin, th, la)
        budget[key] = {"direction_rms_deg": direction_rms(th, la, th0, la0),
                       "tip_rmse_mm": float(np.sqrt(np.mean(np.sum(
                           (shape.tip - truth.tip) ** 2, axis=1))) * 1e3)}
    results["error_budget"] = budget

    own = own_coil_fields(spec, units.units, kin, seed=5)
    sched = {}
    for name in SCHEDULES:
        row = {}
        for modules in (10, 30):
            for bus_ms in (10.0, 1.0):
                s = replace(spec, read_per_sensor=bus_ms * 1e-3)
                row[f"rate_hz_{modules}_bus{bus_ms:g}ms"] = 1.0 / schedule_period(
                    s, schedule(name, modules))
        sc = schedule(name, n)
        f = simulate_schedule(spec, units.units, kin, q, sc, seed=4)
        (qe, _), wall, _ = timed(lambda: estimate_schedule(physics, kin, f, sc, own=own))
        te, le = angles_of(qe)
        shape = chain_shape(kin, te, le)
        row["direction_rms_deg_10"] = direction_rms(te, le, th0, la0)
        row["tip_rmse_mm_10"] = float(np.sqrt(np.mean(np.sum((shape.tip - truth.tip) ** 2,
                                                             axis=1))) * 1e3)
        row["solve_ms_per_reading"] = wall / m * 1e3
        sched[name] = row
    results["schedules"] = sched
    results["paper"] = {"tip_rmse_mm_free": 25.5, "tip_rmse_mm_obstacle": 39.5,
                        "rate_hz_10": 1.2}

    print(f"{robot.name}: {n} modules, {m} held-out statics poses (bends up to "
          f"{results['max_bend_deg']:.0f}°), machine loaded: wall and CPU times")
    print(f"{'estimator/labels':>18} {'dir_rms_deg':>11} {'dir_p95':>8} {'tip_rmse_mm':>11} "
          f"{'pos_rmse_mm':>11} {'fit_s':>6} {'fit_cpu':>7} {'ms/read':>8} {'cpu':>6} "
          f"{'single_ms':>9}")
    for k, r in results["estimators"].items():
        print(f"{k:>18} {r['direction_rms_deg']:>11.2f} {r['direction_p95_deg']:>8.2f} "
              f"{r['tip_rmse_mm']:>11.1f} {r['position_rmse_mm']:>11.1f} "
              f"{r['fit_wall_s']:>6.1f} {r['fit_cpu_s']:>7.1f} "
              f"{r['estimate_ms_per_reading_batch']:>8.2f} "
              f"{r['estimate_cpu_ms_per_reading_batch']:>6.2f} "
              f"{r['estimate_ms_single_reading']:>9.1f}")
    t = results["table"]
    print(f"physics, method='table' (0.5° table, built in {t['build_wall_s']:.1f} s): "
          f"direction {t['direction_rms_deg']:.2f}° RMS, {t['estimate_ms_per_reading_batch']:.2f}"
          f" ms a reading in a batch, {t['estimate_ms_single_reading']:.2f} ms wall / "
          f"{t['estimate_cpu_ms_single_reading']:.2f} ms CPU for one reading alone")
    print(f"boards' turn about their axis (unobservable in the rig): "
          f"{results['mount_turn_deg_rms']:.2f}° RMS")
    for k, r in budget.items():
        print(f"error budget, physics with {k.replace('_', ' ')}: direction "
              f"{r['direction_rms_deg']:.2f}° RMS, tip {r['tip_rmse_mm']:.1f} mm RMSE")
    print(f"{'schedule':>14} {'Hz@10':>6} {'Hz@30':>6} {'Hz@10 1ms':>9} {'Hz@30 1ms':>9} "
          f"{'dir_rms_deg':>11} {'tip_rmse_mm':>11}")
    for k, r in sched.items():
        print(f"{k:>14} {r['rate_hz_10_bus10ms']:>6.2f} {r['rate_hz_30_bus10ms']:>6.2f} "
              f"{r['rate_hz_10_bus1ms']:>9.2f} {r['rate_hz_30_bus1ms']:>9.2f} "
              f"{r['direction_rms_deg_10']:>11.2f} {r['tip_rmse_mm_10']:>11.1f}")
    if not QUICK:
        OUT.parent.mkdir(exist_ok=True)
        OUT.write_text(json.dumps(results, indent=1) + "\n")
        print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
