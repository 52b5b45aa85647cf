"""Single solves, sweeps, workspace maps, background builds and first solves of the statics.

Run:  python benchmarks/bench_statics.py [--quick] [--first-only | --scale-only]
Prints tables and writes benchmarks/results/statics.json.

The other statics benchmarks share this one's harness (benchmarks/harness.py) and each
measures one thing: bench_startup.py (command-line calls), bench_hotpath.py (the control
loop's warm solve beside solve_shape and MuJoCo), bench_batch.py (independent cases),
bench_mujoco.py (our solvers beside MuJoCo's on the same MJCF), bench_chains.py (long
chains).

Cases here (median wall time per solve, one process, 2-core machine):
* 3D, the 10-module example robot, T1 = 2.5 N, T2 = 0.8 N, hanging with a sideways
  gravity component: warm (from the previous load case's shape, loads perturbed) and cold
  (from straight); casadi's virtual machine (compiled=False), compiled (compiled=True) and
  the default compiled="auto" after its switch (rows "*_auto").
* planar: the same robot, T1 only, no gravity; N = 10 / 30 / 100 uniform modules, 3D.
* a sweep of 1,000 load cases (T1, T2 on a serpentine grid, warm started).
* a 10,000-sample workspace map; a foreground solve loop during a background build.
* the first solve of a structure in a new process (``--first-only``: this row alone).
Goals (the last table, "goals" in the JSON): a warm 3D 10-module solve on the default path
<= 50 us; a 10,000-sample workspace map <= 1 s; a foreground solve loop during a background
build within 10 % of the loop without it.
"""
from __future__ import annotations

import os

import harness as H  # noqa: E402  (first: it pins OpenBLAS to one thread before numpy)

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from importlib.resources import files  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from modten_design.robot import load_robot  # noqa: E402
from modten_design.codegen import auto  # noqa: E402
from modten_design.statics import solve_shape  # noqa: E402

K, GRAVITY, LOADS = H.K, H.GRAVITY, H.LOADS
example, uniform = H.example, H.uniform


def switch_to_auto(robot, loads, **kw):
    """Solve ``robot``'s structure with the default compiled="auto" until its background
    build starts (the threshold's number of solves), wait for it; the switch's record."""
    from modten_design.physics import build_model
    n = auto.threshold()
    t0 = time.perf_counter()
    for i in range(n):
        solve_shape(robot, tensions=loads, **kw)
    t1 = time.perf_counter()
    done = auto.wait(timeout=600)
    model = build_model(robot, twist=kw.get("twist", False))
    sysd = model.system((False,) * len(robot.tendons), False)
    entry = auto.registry.entry(sysd["KKT"], model.forward)
    return {"solves_before_build": n, "vm_solves_s": t1 - t0,
            "build_wait_s": time.perf_counter() - t1, "finished": done,
            "state": entry.state}


def timed(fn, repeat):
    times = []
    out = None
    for i in range(repeat):
        t = time.perf_counter()
        out = fn(i)
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def bench_solver(robot, loads, repeat, **kw):
    first_t = time.perf_counter()
    ref = solve_shape(robot, tensions=loads, **kw)
    first = time.perf_counter() - first_t

    def perturbed(i):
        return {k: v * (1 + 1e-3 * ((i % 7) - 3)) for k, v in loads.items()}

    state = {"prev": ref}

    def warm(i):
        s = solve_shape(robot, tensions=perturbed(i), q0=state["prev"], **kw)
        state["prev"] = s
        return s

    cpu0 = time.process_time()
    t_warm, s_warm = timed(warm, repeat)
    # CPU time of this process per warm solve: what a solve costs on a machine shared
    # with other jobs, whose wall-clock medians also hold waiting for a core
    cpu_warm = (time.process_time() - cpu0) / repeat
    t_cold, s_cold = timed(lambda i: solve_shape(robot, tensions=perturbed(i), **kw), repeat)
    return {"first_s": first, "warm_ms": 1e3 * t_warm, "cold_ms": 1e3 * t_cold,
            "warm_cpu_ms": 1e3 * cpu_warm,
            "iterations_warm": s_warm.iterations, "iterations_cold": s_cold.iterations,
            "planar": ref.planar, "residual": ref.residual}


def bench_sweep(robot, n_cases, **kw):
    side = int(math.ceil(math.sqrt(n_cases)))
    t1 = np.linspace(0.0, 4.0, side)
    cases = []
    for a, x in enumerate(t1):
        row = np.linspace(0.0, 4.0, side)
        for y in (row if a % 2 == 0 else row[::-1]):
            cases.append({"T1": float(x), "T2": float(y)})
    cases = cases[:n_cases]
    prev = None
    t = time.perf_counter()
    for c in cases:
        prev = solve_shape(robot, tensions=c, q0=prev, **kw)
    total = time.perf_counter() - t
    return {"cases": len(cases), "total_s": total, "per_case_ms": 1e3 * total / len(cases)}


# ------------------------------------------------------------------ scale: batch, maps, build
def bench_workspace(robot, samples, repeat):
    """workspace() of the example: antagonists T1/T3 (planar) and T1/T2 (3D)."""
    from modten_design.statics import workspace
    out = {}
    for tag, box in (("planar", {"T1": (0.0, 1.5), "T3": (0.0, 1.5)}),
                     ("3d", {"T1": (0.0, 1.5), "T2": (0.0, 1.5)})):
        workspace(robot, box, samples=64)                     # libraries built/loaded
        times, cpu = [], []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            ws = workspace(robot, box, samples=samples)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        out[tag] = {"samples": ws.n_samples, "s": statistics.median(times),
                    "cpu_s": statistics.median(cpu), "kind": ws.kind,
                    "measure_mm": ws.measure_mm(), "unit": ws.unit,
                    "converged": int(ws.converged.sum())}
    return out


def _descendants(pid):
    """pid and every process below it (Linux /proc), for pausing a build with its
    compiler."""
    children = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children.get(p, [])
    return out


def _signal_all(pids, name):
    import signal
    for p in pids:
        try:
            os.kill(p, getattr(signal, name))
        except OSError:
            pass


def bench_background_build(robot, rounds=400):
    """A foreground loop of warm VM solves before, during and after the background build of
    the same structure (a fresh library folder, so the compiler really runs): median times.
    During the build, windows of 20 solves alternate with the build's processes paused
    (SIGSTOP) and running: the paired ratio compares them under the same machine load.
    """
    import shutil
    import tempfile
    folder = tempfile.mkdtemp(prefix="modten_bench_cg_")
    kw = dict(twist=True, torsion_stiffness=K)
    prev_settings = auto.configure(reset=True, cache_dir=folder, after=10 ** 9)
    try:
        ref = solve_shape(robot, tensions=LOADS, compiled=False, **kw)

        def loop(k, compiled):
            times = []
            for i in range(k):
                loads = {n: v * (1 + 1e-3 * ((i % 7) - 3)) for n, v in LOADS.items()}
                t0 = time.perf_counter()
                solve_shape(robot, tensions=loads, q0=ref, compiled=compiled, **kw)
                times.append(time.perf_counter() - t0)
            return times

        before = loop(rounds, False)
        auto.configure(after=1)
        solve_shape(robot, tensions=LOADS, **kw)                  # starts the build
        from modten_design.physics import build_model
        model = build_model(robot, twist=True)
        entry = auto.registry.entry(model.system((False,) * 4, False)["KKT"], model.forward)
        # paired windows: the build paused (SIGSTOP to its processes) and running, in turn,
        # so both see the same load of the shared machine
        during, paused, t_start = [], [], time.perf_counter()
        build = entry._build
        while entry.state == "building":
            procs = _descendants(build.proc.pid) if build is not None else []
            _signal_all(procs, "SIGSTOP")
            try:
                paused += loop(20, False)
            finally:
                _signal_all(procs, "SIGCONT")
            during += loop(20, "auto")
        build_s = time.perf_counter() - t_start
        state = entry.state
        after = loop(rounds, False)
    finally:
        auto.configure(reset=True, **prev_settings)
        shutil.rmtree(folder, ignore_errors=True)
    base = statistics.median(before + after)
    pair = (statistics.median(during) / statistics.median(paused)) if paused and during \
        else None
    return {"paired_ratio_running_over_paused": pair,
            "median_ms_build_paused": 1e3 * statistics.median(paused) if paused else None,
            "median_ms_without_build": 1e3 * base,
            "median_ms_before": 1e3 * statistics.median(before),
            "median_ms_after": 1e3 * statistics.median(after),
            "median_ms_during_build": 1e3 * statistics.median(during) if during else None,
            "ratio_during_over_without": statistics.median(during) / base if during else None,
            "solves_during_build": len(during), "build_s": build_s, "state": state}


def bench_scale(res, quick):
    """The workspace and background-build rows (printed and put in ``res``; the batch has
    its own benchmark, bench_batch.py)."""
    robot = example()
    sc = res["scale"] = {}
    sc["background_build"] = bench_background_build(robot, 200 if quick else 400)
    flat = load_robot(Path(str(files("modten_design.examples"))) / "modten10.toml")
    sc["workspace_10000"] = bench_workspace(flat, 10000, 1 if quick else 3)
    bb = sc["background_build"]
    print(f"background build (10-module 3D twist, fresh library folder): warm VM solve "
          f"median {bb['median_ms_build_paused'] or float('nan'):.3f} ms with the build "
          f"paused, {bb['median_ms_during_build'] or float('nan'):.3f} ms with it running, "
          f"alternating windows (x{bb['paired_ratio_running_over_paused'] or float('nan'):.3f}"
          f"); before/after it {bb['median_ms_before']:.3f} / {bb['median_ms_after']:.3f} ms "
          f"({bb['solves_during_build']} solves in {bb['build_s']:.1f} s, {bb['state']})")
    for tag, w in sc["workspace_10000"].items():
        print(f"workspace {tag} ({w['samples']} samples, 10 modules): {w['s']:.3f} s "
              f"(CPU {w['cpu_s']:.3f} s), "
              f"{w['kind']} {w['measure_mm']:.4g} {w['unit']}, {w['converged']} converged")


FIRST_SCRIPT = """
import sys, time
sys.path.insert(0, {here!r})
import harness as B
from bench_chains import rod, rod_loads
from modten_design.statics import solve_shape
r = {{"example": B.example, "uniform100": lambda: B.uniform(100),
      "rod100": lambda: rod(100)}}[sys.argv[1]]()
kw = dict(rod_loads(100), twist=True) if sys.argv[1] == "rod100" else dict(tensions=B.LOADS)
t = time.perf_counter()
solve_shape(r, compiled=False, **kw)
print(time.perf_counter() - t)
"""


def bench_first_solve():
    """The first solve of a structure in a new process (what a CLI call pays): the model
    built (store off), built and stored (first process), loaded from the store (later
    processes); a private, empty library folder."""
    import subprocess
    import sys
    import tempfile
    script = FIRST_SCRIPT.format(here=str(Path(__file__).parent))
    out = {}
    for case in ("example", "uniform100", "rod100"):
        with tempfile.TemporaryDirectory() as folder:
            row = {}
            for tag, store in (("built_s", "0"), ("stored_s", "1"), ("loaded_s", "1")):
                env = dict(os.environ, MODTEN_CODEGEN_DIR=folder, MODTEN_STORE_MODELS=store)
                run = subprocess.run([sys.executable, "-c", script, case], env=env,
                                     capture_output=True, text=True, check=True)
                row[tag] = float(run.stdout.split()[-1])
            out[case] = row
    print(f"{'first solve in a new process':<30} {'built s':>8} {'stored s':>9} {'loaded s':>9}")
    for case, row in out.items():
        print(f"{case:<30} {row['built_s']:>8.3f} {row['stored_s']:>9.3f} {row['loaded_s']:>9.3f}")
    return out


def goals(res) -> list:
    """(goal, measured, limit, met) rows of the speed goals from the results ``res``."""
    rows = []
    C = res.get("cases", {})
    if "3d_10_auto" in C:
        H.goal(rows, "warm 3D 10-module solve, default path",
               1e3 * C["3d_10_auto"]["warm_ms"], 50.0, unit="us")
    sc = res.get("scale", {})
    ws = sc.get("workspace_10000")
    if ws:
        H.goal(rows, "workspace map, 10,000 samples", max(w["s"] for w in ws.values()), 1.0,
               unit="s")
    bb = sc.get("background_build")
    if bb and bb.get("paired_ratio_running_over_paused"):
        H.goal(rows, "foreground solves during a background build",
               bb["paired_ratio_running_over_paused"], 1.10, unit="x of without")
    H.print_goals(rows)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no N = 100")
    ap.add_argument("-o", "--output", default=str(Path(__file__).parent / "results" /
                                                  "statics.json"))
    ap.add_argument("--first-only", action="store_true",
                    help="only the first solve in a new process (results/statics_first.json)")
    ap.add_argument("--scale-only", action="store_true",
                    help="only the workspace and background-build rows "
                         "(results/statics_scale.json)")
    args = ap.parse_args(argv)
    if args.first_only:
        res = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                           "load_average": os.getloadavg()},
               "first_solve": bench_first_solve()}
        out = Path(args.output).with_name("statics_first.json")
        out.write_text(json.dumps(res, indent=2) + "\n")
        print(f"wrote {out}")
        return
    if args.scale_only:
        res = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                           "load_average": os.getloadavg()}}
        bench_scale(res, args.quick)
        res["goals"] = goals(res)
        out = Path(args.output).with_name("statics_scale.json")
        out.write_text(json.dumps(res, indent=2) + "\n")
        print(f"wrote {out}")
        return
    rep = 30 if args.quick else 200
    robot = example()
    res = {"machine": {"python": platform.python_version(), "processor": platform.machine(),
                       "cpus": os.cpu_count(),
                       "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
                       "load_average": os.getloadavg()}, "cases": {}}
    C = res["cases"]
    # first, before compiled=True has built anything in this process: the auto switch
    twk = dict(twist=True, torsion_stiffness=K)
    res["auto_compile_after"] = auto.threshold()
    res["auto_switch"] = {"3d_10": switch_to_auto(robot, LOADS),
                          "3d_10_twist": switch_to_auto(robot, LOADS, **twk)}
    C["3d_10_auto"] = bench_solver(robot, LOADS, rep)
    C["3d_10_twist_auto"] = bench_solver(robot, LOADS, rep, **twk)
    C["3d_10_vm"] = bench_solver(robot, LOADS, rep, compiled=False)
    C["3d_10_compiled"] = bench_solver(robot, LOADS, rep, compiled=True)
    C["3d_10_twist_vm"] = bench_solver(robot, LOADS, rep, twist=True, torsion_stiffness=K,
                                       compiled=False)
    C["3d_10_twist_compiled"] = bench_solver(robot, LOADS, rep, twist=True,
                                             torsion_stiffness=K, compiled=True)
    flat = robot.with_(gravity=(0.0, 0.0, 0.0))
    C["planar_10_vm"] = bench_solver(flat, {"T1": 2.5}, rep, compiled=False)
    C["planar_10_compiled"] = bench_solver(flat, {"T1": 2.5}, rep, compiled=True)
    for n in ((10, 30) if args.quick else (10, 30, 100)):
        C[f"3d_uniform_{n}_vm"] = bench_solver(uniform(n), LOADS, max(5, rep // (n // 10)),
                                               compiled=False)
    C["sweep_1000_compiled"] = bench_sweep(robot, 1000, compiled=True)
    C["sweep_1000_vm"] = bench_sweep(robot, 1000 if not args.quick else 200, compiled=False)
    n_auto = res["auto_compile_after"]
    print(f"{'case':<24} {'warm ms':>9} {'cold ms':>9} {'its w/c':>8} {'first s':>8} "
          f"{'warm CPU ms':>11}")
    for name, r in C.items():
        if "warm_ms" in r:
            label = f"  default (auto-compiled after {n_auto} solves)" if "auto" in name else ""
            print(f"{name:<24} {r['warm_ms']:>9.3f} {r['cold_ms']:>9.3f} "
                  f"{r['iterations_warm']:>3}/{r['iterations_cold']:<4} {r['first_s']:>8.2f} "
                  f"{r['warm_cpu_ms']:>11.3f}{label}")
    for name in ("sweep_1000_compiled", "sweep_1000_vm"):
        r = C[name]
        print(f"{name:<24} {r['cases']} cases: {r['total_s']:.3f} s, "
              f"{r['per_case_ms']:.3f} ms per case")
    for name, sw in res["auto_switch"].items():
        print(f"auto switch {name}: {sw['solves_before_build']} VM solves "
              f"({sw['vm_solves_s'] * 1e3:.1f} ms incl. building the model), then waited "
              f"{sw['build_wait_s']:.2f} s for "
              f"the background build ({sw['state']}; a quick load if already in the disk "
              "cache)")
    bench_scale(res, args.quick)
    res["first_solve"] = bench_first_solve()
    res["goals"] = goals(res)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
