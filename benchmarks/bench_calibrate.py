"""Benchmark of calibrate: the 10-module robot of examples/modten10.toml, 20 measured poses
(joint angles with 0.5° noise per axis, from forward solves of hidden parameters: three
section stiffness scales 0.8 / 1.15 / 0.9 and capstan μ = 0.08), 4 parameters fitted.

Beside it, in the same run and from the same start: the same fit by ``method="nlp"`` (the
shared equilibrium-constrained NLP, IPOPT), and the same weighted least-squares cost
minimised by scipy's derivative-free Powell over forward solves (the approach of
derivative-free simulators' calibration), with the same bounds, warm-started solves and
residuals (only the derivatives are missing).

Prints a table and writes benchmarks/results/calibrate.json.

Run: python benchmarks/bench_calibrate.py
Goal: the calibration (without cross-validation) <= 5 s on 2 cores.
"""
import json
import os
import time
from pathlib import Path

import numpy as np

from modten_design.calibration import calibrate, expand_fit, synthetic_measurements
from modten_design.calibration.problem import CalibrationProblem
from modten_design.resources import bundled_path
from modten_design.robot import load_robot
from modten_design.units import DEG

TRUTH = {"section_scale_1": 0.8, "section_scale_2": 1.15, "section_scale_3": 0.9,
         "friction": 0.08}
FIT = ["section_scale", "friction"]
SIGMA = 0.5 * DEG


def measurements(robot):
    scales = np.repeat([TRUTH[f"section_scale_{s}"] for s in (1, 2, 3)], [3, 3, 4])
    truth = robot.with_stiffnesses(robot.stiffnesses() * scales)
    loads = [{"name": f"T1 {t:.2f} N", "tensions": {"T1": t}}
             for t in np.linspace(0.1, 0.8, 8)]
    loads += [{"name": f"T3 {t:.2f} N out", "tensions": {"T3": t}, "sliding": "out"}
              for t in np.linspace(0.15, 0.6, 6)]
    loads += [{"name": f"T2 {t:.2f} N", "tensions": {"T2": t}}
              for t in np.linspace(0.15, 0.6, 6)]
    return synthetic_measurements(truth, loads, angle_sd=SIGMA, friction=TRUTH["friction"],
                                  seed=2026)


def powell(robot, ms):
    """scipy Powell on ½‖r‖² over forward solves (no derivatives)."""
    from scipy.optimize import minimize

    params = expand_fit(robot, FIT)
    pb = CalibrationProblem(robot, ms, params)
    typ = np.array([p.typical for p in params])
    bounds = [(p.lower / t, p.upper / t) for p, t in zip(params, typ)]
    x0 = np.array([p.start for p in params]) / typ

    def cost(x):
        try:
            r = pb.residuals(x * typ, jac=False)[0]
        except Exception:       # noqa: BLE001  a failed solve: a large cost, as Powell needs
            return 1e30
        return 0.5 * float(r @ r)

    t0 = time.perf_counter()
    res = minimize(cost, x0, method="Powell", bounds=bounds,
                   options={"xtol": 1e-6, "ftol": 1e-10, "maxfev": 4000})
    dt = time.perf_counter() - t0
    return res, res.x * typ, dt, pb.solves, [p.name for p in params]


def main():
    robot = load_robot(bundled_path("examples") / "modten10.toml")
    ms = measurements(robot)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    t0 = time.perf_counter()
    cal = calibrate(robot, ms, FIT, cv=False)
    t_fit = time.perf_counter() - t0
    t0 = time.perf_counter()
    cal_nlp = calibrate(robot, ms, FIT, cv=False, method="nlp")
    t_nlp = time.perf_counter() - t0
    t0 = time.perf_counter()
    cal_cv = calibrate(robot, ms, FIT, cv=True)
    t_cv = time.perf_counter() - t0
    res, x_pw, t_pw, solves_pw, names = powell(robot, ms)
    cost_gn = 0.5 * cal.chi2_reduced * (sum(p.n_values for p in ms.poses) - len(names))

    rows = [("parameter", "truth", "Gauss-Newton", "± s.e.", "NLP", "Powell")]
    for j, n in enumerate(names):
        rows.append((n, f"{TRUTH[n]:.4f}", f"{cal.values[n]:.4f}", f"{cal.std_errors[n]:.4f}",
                     f"{cal_nlp.values[n]:.4f}", f"{x_pw[j]:.4f}"))
    print(f"calibrate: 10 modules, {ms.n_poses} poses, {len(names)} parameters, "
          f"{cores} cores")
    for r in rows:
        print(f"{r[0]:<18} {r[1]:>8} {r[2]:>13} {r[3]:>8} {r[4]:>8} {r[5]:>9}")
    print(f"{'method':<34} {'time s':>8} {'evaluations':>12} {'cost':>10}")
    print(f"{'calibrate (exact derivatives)':<34} {t_fit:>8.2f} {cal.nfev:>12} "
          f"{cost_gn:>10.2f}")
    print(f"{'calibrate method=nlp (IPOPT)':<34} {t_nlp:>8.2f} {cal_nlp.nit:>12} "
          f"{'':>10}")
    print(f"{'calibrate + leave-one-pose-out CV':<34} {t_cv:>8.2f} {'':>12} {'':>10}")
    print(f"{'scipy Powell (derivative-free)':<34} {t_pw:>8.2f} {res.nfev:>12} "
          f"{res.fun:>10.2f}")
    print(f"RMSE {cal.rmse_before.angle / DEG:.2f}° -> {cal.rmse_after.angle / DEG:.2f}°, "
          f"CV {cal_cv.cv.angle / DEG:.2f}° (noise: √2·{SIGMA / DEG:.1f}° = "
          f"{np.sqrt(2) * SIGMA / DEG:.2f}°); identifiable: {cal.identifiable}")
    print(f"goal: calibration <= 5 s: {'met' if t_fit <= 5.0 else 'MISSED'}; "
          f"{t_pw / t_fit:.1f}x faster than Powell")
    out = Path(__file__).parent / "results" / "calibrate.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({
        "goal_s": 5.0, "cores": cores, "poses": ms.n_poses, "parameters": names,
        "truth": TRUTH,
        "calibrate": {"time_s": t_fit, "nfev": cal.nfev, "nit": cal.nit, "cost": cost_gn,
                      "values": cal.values, "std_errors": cal.std_errors,
                      "identifiable": cal.identifiable,
                      "rmse_before_deg": cal.rmse_before.angle / DEG,
                      "rmse_after_deg": cal.rmse_after.angle / DEG},
        "calibrate_nlp": {"time_s": t_nlp, "nit": cal_nlp.nit, "values": cal_nlp.values,
                          "success": cal_nlp.success},
        "calibrate_with_cv": {"time_s": t_cv, "cv_rmse_deg": cal_cv.cv.angle / DEG},
        "powell": {"time_s": t_pw, "nfev": int(res.nfev), "forward_solves": solves_pw,
                   "cost": float(res.fun), "values": dict(zip(names, x_pw.tolist())),
                   "success": bool(res.success)},
    }, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
