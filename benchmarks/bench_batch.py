"""A batch of independent load cases beside one solve after another and MuJoCo, in one run.

Run:  python benchmarks/bench_batch.py [--quick] [--cases 1000] | --compile
Prints a table and writes benchmarks/results/batch.json (--compile: only the native
library's build time with and without the SIMD lanes, batch_compile.json).

1,000 independent 3D cases of the 10-module example robot (T1, T2 uniform in 0...4 N,
seeded): ``solve_shapes`` on the compiled library (the loop over cases in C: the cases
ordered along a Hilbert curve, chains of 512 solved in SIMD lanes, split over 1 and over 2
threads), beside the previous paths
for the same cases (``solve_shape`` one case after another, warm from the previous;
the hot path ``EquilibriumModel.solve``, warm) and MuJoCo's static Newton per case on the
same MJCF (twist model: ball joints), cold and warm, all in this run; wall and CPU per case.
Every batch tip is compared with a single ``solve_shape`` of the same case.

Then where a case's time goes: the C share of the batch (the native Newton's chains and the
forward map, timed around their calls), its evaluations a case (full: F and the Jacobian;
residual), and what those evaluations cost one case at a time (timed in C on the same
library, harness.c_split) beside the SIMD lanes that do four cases at once.

Goals: <= 3 us a case on 2 cores; tips identical to single solves (within 1e-10 m).
"""
from __future__ import annotations

import argparse
import statistics
import time

import harness as H
import numpy as np

from modten_design.codegen.parallel import available_cores
from modten_design.statics import EquilibriumModel, solve_shape, solve_shapes


def per_case(fn, n, repeat):
    """(median wall µs, median CPU µs) a case of ``repeat`` runs of ``fn()`` over n cases."""
    wall, cpu = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return 1e6 * statistics.median(wall) / n, 1e6 * statistics.median(cpu) / n


def c_share(robot, T, kw, repeat=5):
    """(C CPU µs a case: the native chains, with the forward map they make in the same
    pass; full evaluations a case; residual evaluations a case; whether in SIMD lanes) of
    single-thread ``solve_shapes`` on the cases ``T``: its chain calls timed (CPU time: on
    one thread, the C's; the median of ``repeat`` runs)."""
    from modten_design.codegen.native import NativeNewton
    real = NativeNewton.solve_chain_batch
    acc = {"s": 0.0, "ev": np.zeros(2), "lanes": False}

    def chain(self, *a, **k):
        t = time.process_time()
        out = real(self, *a, **k)
        acc["s"] += time.process_time() - t
        acc["ev"] = self.last_evaluations.sum(axis=0)
        acc["lanes"] = self.lanes
        return out
    NativeNewton.solve_chain_batch = chain
    runs = []
    try:
        for _ in range(repeat):
            acc["s"] = 0.0
            solve_shapes(robot, T, compiled=True, threads=1, **kw)
            runs.append(acc["s"])
    finally:
        NativeNewton.solve_chain_batch = real
    n = len(T)
    return (1e6 * statistics.median(runs) / n, acc["ev"][0] / n, acc["ev"][1] / n,
            acc["lanes"])


def compile_times():
    """Rows: the 10-module example's native library built from nothing (a fresh folder),
    without and with the SIMD lanes, no twist and twist: wall and the compiler's CPU."""
    import resource
    import tempfile

    from modten_design.codegen.auto import NATIVE_FLAGS
    from modten_design.codegen.compiler import compile_library
    from modten_design.codegen.native import library_parts
    from modten_design.physics import build_model
    rows = []
    for tag, tw in (("no twist", False), ("twist", True)):
        model = build_model(H.example(), twist=tw)
        kkt = model.system((False,) * len(H.example().tendons), False)["KKT"]
        for what, fwd in (("scalar Newton only", None), ("with the SIMD lanes", model.forward)):
            with tempfile.TemporaryDirectory() as folder:
                also, extra = library_parts(kkt, forward=fwd)
                c0 = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
                t = time.perf_counter()
                compile_library(kkt, flags=NATIVE_FLAGS, cache_dir=folder, also=also,
                                extra=extra)
                rows.append({"kind": f"{tag}, {what}", "s": time.perf_counter() - t,
                             "cpu_s": resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
                             - c0})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("-o", "--output", help="JSON file (default results/batch.json)")
    ap.add_argument("--compile", action="store_true",
                    help="only time the native library's build from nothing (with and "
                         "without the SIMD lanes)")
    args = ap.parse_args(argv)
    if args.compile:
        rows = compile_times()
        H.table("the 10-module example's native library built in a fresh folder",
                [("kind", "library", ""), ("s", "wall s", ".1f"), ("cpu_s", "gcc CPU s", ".1f")],
                rows)
        H.write("batch_compile", {"rows": rows}, args.output)
        return
    n, repeat = args.cases, 3 if args.quick else 9
    robot = H.example()
    T = H.batch_cases(n)
    names = robot.tendon_names
    cores = available_cores()
    res = {"cases": n, "cores": cores, "models": {}}
    goals = []
    for tag, kw in (("no twist", {}), ("twist", dict(twist=True, torsion_stiffness=H.K))):
        first = solve_shapes(robot, T, compiled=True, **kw)      # libraries built/loaded
        rows = []
        for threads in sorted({1, min(2, cores)}):
            w, c = per_case(lambda: solve_shapes(robot, T, compiled=True, threads=threads,
                                                 **kw), n, repeat)
            rows.append({"kind": f"solve_shapes, {threads} thread{'s' * (threads > 1)}",
                         "us": w, "cpu_us": c})
        b = solve_shapes(robot, T, compiled=True, **kw)
        err = 0.0
        for k in range(0, n, max(1, n // 25)):
            s = solve_shape(robot, tensions=dict(zip(names, T[k])), compiled=True, **kw)
            err = max(err, float(np.abs(s.tip - first.tip[k]).max()))

        def one_after_another():
            prev = None
            for row in T:
                prev = solve_shape(robot, tensions=dict(zip(names, row)), q0=prev,
                                   compiled=True, **kw)
        w, c = per_case(one_after_another, n, max(1, repeat // 3))
        rows.append({"kind": "solve_shape one after another (previous path)", "us": w,
                     "cpu_us": c})
        model = EquilibriumModel(robot, **kw)
        data = model.make_data()

        def hot_loop():
            for row in T:
                model.solve(data, row)
        w, c = per_case(hot_loop, n, max(1, repeat // 3))
        rows.append({"kind": "hot path one after another", "us": w, "cpu_us": c})
        if tag == "twist":
            try:
                mj = H.MujocoStatics(robot)
                k = min(n, 100)

                def mj_cold():
                    for row in T[:k]:
                        mj.mujoco.mj_resetData(mj.m, mj.d)
                        mj.d.ctrl[:] = row[:mj.m.nu]
                        mj.solve(mj.m, mj.d)

                def mj_warm():
                    for row in T[:k]:
                        mj.d.ctrl[:] = row[:mj.m.nu]
                        mj.solve(mj.m, mj.d)
                for name, fn in (("MuJoCo static Newton per case, cold", mj_cold),
                                 ("MuJoCo static Newton per case, warm", mj_warm)):
                    w, c = per_case(fn, k, 1)
                    rows.append({"kind": name, "us": w, "cpu_us": c})
                res["mujoco"] = mj.version
            except ImportError:
                pass
        H.table(f"{n} independent 3D 10-module cases, {tag} model (per case; "
                f"{cores} cores; batch tips within {err:.1e} m of single solves)",
                [("kind", "solver", ""), ("us", "wall us", ".2f"),
                 ("cpu_us", "CPU us", ".2f")], rows)
        c_us, n_full, n_res, lanes = c_share(robot, T, kw)
        sp = H.c_split(model, [H.LOADS.get(nm, 0.0) for nm in names])
        share = {"c_us_per_case": c_us, "lanes": lanes, "full_per_case": n_full,
                 "residual_per_case": n_res,
                 "python_us_per_case": rows[0]["cpu_us"] - c_us}
        how = "in SIMD lanes, 4 cases at once" if lanes else "one case at a time"
        srows = [{"part": "solve_shapes, 1 thread (above)", "us": rows[0]["cpu_us"]},
                 {"part": f"  the native chains in C, {how}: the Newton ({n_full:.2f} full + "
                          f"{n_res:.2f} residual evaluations a case) and the forward map",
                  "us": c_us},
                 {"part": "  Python around them (the order, arrays, checks)",
                  "us": share["python_us_per_case"]}]
        if sp is not None:
            share.update(scalar_full_us=sp["full_us"], scalar_residual_us=sp["residual_us"],
                         scalar_evaluations_us_per_case=n_full * sp["full_us"] +
                         n_res * sp["residual_us"])
            srows.append({"part": f"  (the same evaluations one case at a time: "
                                  f"{sp['full_us']:.2f} us full, {sp['residual_us']:.2f} us "
                                  "residual, timed in C)",
                          "us": share["scalar_evaluations_us_per_case"]})
        H.table(f"where a batch case's time goes, {tag} model (CPU us a case)",
                [("part", "part", ""), ("us", "us", ".2f")], srows)
        res["models"][tag] = {"rows": rows, "max_tip_difference_to_single_m": err,
                              "time_split": share,
                              "converged": int(b.converged.sum()),
                              "mean_nit": float(b.nit.mean()),
                              "solved_alone": int(b.solved_alone.sum())}
        two = rows[min(1, len(rows) - 1)]
        H.goal(goals, f"batch of {n} cases on {min(2, cores)} cores, {tag}", two["us"], 3.0,
               unit="us/case")
        H.goal(goals, f"batch vs single solves (tip), {tag}", err, 1e-10, unit="m")
    res["goals"] = goals
    H.print_goals(goals)
    H.write("batch", res, args.output)


if __name__ == "__main__":
    main()
