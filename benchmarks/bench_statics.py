"""Benchmark of solve_shape beside MuJoCo's own static solve of the same model.

Run:  python benchmarks/bench_statics.py [--quick]
Prints a table and writes benchmarks/results/statics.json.

Cases (median wall time per solve, one process, 2-core machine):
* 3D, the 10-module example robot (stiffness per section 0.45/0.26/0.14 N·m/rad, in the
  published 2–8 N·mm/deg range), hanging with a sideways gravity component, T1 = 2.5 N,
  T2 = 0.8 N: warm (started from the previous load case's shape, loads perturbed) and cold
  (from straight); casadi's virtual machine (compiled=False), the explicitly compiled model
  (compiled=True) and the default compiled="auto" after its switch: the structure is solved
  N times (N = the auto threshold, 30), the background build is waited for, then timed
  (rows "*_auto", labelled "default (auto-compiled after N solves)").
* planar: the same robot, T1 only, no gravity.
* N = 10 / 30 / 100 uniform modules, 3D (T1, T2, gravity), cold and warm.
* a sweep of 1,000 load cases (T1, T2 on a serpentine grid, warm started).
* long chains: a rod of 25 / 50 / 100 links (3D, gravity, world-fixed forces and moments at
  mid-length and tip), with and without twist, warm and cold, the growth 25 -> 100 reported;
  MuJoCo's static Newton on the same MJCF beside for the twist rows (forces at the segments'
  centres of mass, where xfrc_applied acts).
* the first solve of a structure in a new process (what a CLI call pays): the model built,
  built and stored, loaded from the store (``--first-only``: this row alone).
* MuJoCo 3.x on the exported MJCF (ball joints: twist with k_t = k_b, so compared with
  solve_shape(twist=True, torsion_stiffness=k)): Newton on qfrc_smooth with a finite-
  difference Jacobian (mujoco_equilibrium), and damped settling by mj_step.
Goals (the last table printed, and "goals" in the JSON): a warm 3D 10-module solve on the
default path <= 50 us and >= 100x MuJoCo's static Newton (twist model, interleaved); a batch
of 1,000 independent 3D 10-module cases <= 10 us a case; a 100-link rod with twist, gravity
and point wrenches <= 10 ms warm, growth 25 -> 100 reported; a 10,000-sample workspace map
<= 1 s; a foreground solve loop during a background build within 10 % of the loop without
it; batch and single solves within 1e-10 m.

OpenBLAS is pinned to one thread (unless OPENBLAS_NUM_THREADS is set): on a busy 2-core
machine its threads make a 200×200 Cholesky take ~140 ms instead of 0.4 ms.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy is imported

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from importlib.resources import files  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from modten_design.exchange import (mujoco_equilibrium, mujoco_joint_angles,  # noqa: E402
                                robot_to_mjcf)
from modten_design.robot import (JointSpec, Module, Robot, SegmentSpec, Tendon,  # noqa: E402
                                 load_robot)
from modten_design.codegen import auto  # noqa: E402
from modten_design.errors import ConvergenceError  # noqa: E402
from modten_design.statics import solve_shape  # noqa: E402

K = np.array([0.45] * 3 + [0.26] * 3 + [0.14] * 4)       # N·m/rad per section (assumed)
GRAVITY = (0.0, 2.0, 9.81)                                # hanging, with a sideways part
LOADS = {"T1": 2.5, "T2": 0.8}


def example():
    path = Path(str(files("modten_design.examples"))) / "modten10.toml"
    return load_robot(path).with_stiffnesses(K).with_(gravity=GRAVITY)


def uniform(n):
    m = Module(JointSpec(0.024, stiffness=0.3), SegmentSpec(0.035, 0.03, 0.016))
    tendons = tuple(Tendon(f"T{j + 1}", 0.011, math.radians(a), n - 1)
                    for j, a in enumerate((0, 90, 180, 270)))
    return Robot(f"uniform{n}", (m,) * n, tendons, gravity=GRAVITY)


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


def bench_mujoco(robot, repeat):
    """MuJoCo's static Newton beside ours on the same model, interleaved in blocks so both
    see the same machine load (the machine is shared)."""
    import mujoco
    m = mujoco.MjModel.from_xml_string(robot_to_mjcf(robot, LOADS))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco_equilibrium(m, d)
    q_eq = d.qpos.copy()
    kw = dict(twist=True, torsion_stiffness=K)
    ref = {c: solve_shape(robot, tensions=LOADS, compiled=c, **kw)
           for c in (False, True, "auto")}

    def loads(i):
        return {k: v * (1 + 1e-3 * ((i % 7) - 3)) for k, v in LOADS.items()}

    t = {k: [] for k in ("mj_warm", "mj_cold", "vm_warm", "vm_cold", "cc_warm", "cc_cold",
                         "auto_warm", "auto_cold")}
    its = 0
    # Blocks of BLOCK solves of one kind, the kinds in turn (rotated): every kind sees the
    # same machine load, and each runs as it does in use, in a loop of its own (one solve
    # after another of another engine would evict the caches a 20 µs solve lives in)
    BLOCK = 25
    order = [("mj", None), ("vm", False), ("cc", True), ("auto", "auto")]
    for r in range(max(1, repeat // BLOCK)):
        for tag, c in order[r % 4:] + order[:r % 4]:
            for kind in ("warm", "cold"):
                for j in range(BLOCK):
                    i = r * BLOCK + j
                    if tag == "mj":
                        ctrl = [loads(i).get(tn.name, 0.0) for tn in robot.tendons]
                        t0 = time.perf_counter()
                        if kind == "warm":
                            d.qpos[:] = q_eq
                        else:
                            mujoco.mj_resetData(m, d)
                        d.ctrl[:] = ctrl
                        _, k_its, _ = mujoco_equilibrium(m, d)
                        if kind == "cold":
                            its = k_its
                    else:
                        t0 = time.perf_counter()
                        solve_shape(robot, tensions=loads(i),
                                    q0=ref[c] if kind == "warm" else None, compiled=c, **kw)
                    t[f"{tag}_{kind}"].append(time.perf_counter() - t0)
    med = {k: 1e3 * statistics.median(v) for k, v in t.items()}
    # accuracy against our twist model
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco_equilibrium(m, d)
    th, lam, _ = mujoco_joint_angles(m, d, robot.n_modules)
    ours = ref[False]
    dm = np.column_stack([np.sin(lam) * np.cos(th), np.sin(lam) * np.sin(th), np.cos(lam)])
    ds = np.column_stack([np.sin(ours.lam) * np.cos(ours.theta),
                          np.sin(ours.lam) * np.sin(ours.theta), np.cos(ours.lam)])
    err = float(np.degrees(np.arccos(np.clip(np.sum(dm * ds, axis=1), -1, 1))).max())
    # settling by simulation, until within 0.01° of the static solution and at rest
    mujoco.mj_resetDataKeyframe(m, d, 0)
    t0 = time.perf_counter()
    steps = 0
    while steps < 100000:
        mujoco.mj_step(m, d)
        steps += 1
        if steps % 100 == 0:
            th2, lam2, _ = mujoco_joint_angles(m, d, robot.n_modules)
            if np.max(np.abs(lam2 - lam)) < math.radians(0.01) and np.max(np.abs(d.qvel)) < 1e-4:
                break
    settle = time.perf_counter() - t0
    return {"newton_warm_ms": med["mj_warm"], "newton_cold_ms": med["mj_cold"],
            "newton_iterations_cold": its, "ours_twist_vm_warm_ms": med["vm_warm"],
            "ours_twist_vm_cold_ms": med["vm_cold"], "ours_twist_compiled_warm_ms":
            med["cc_warm"], "ours_twist_compiled_cold_ms": med["cc_cold"],
            "ours_twist_auto_warm_ms": med["auto_warm"],
            "ours_twist_auto_cold_ms": med["auto_cold"],
            "max_axis_error_deg_vs_ours": err, "settle_ms": 1e3 * settle,
            "settle_steps": steps, "timestep_s": m.opt.timestep}


def rod(n):
    """A rod as a stack of n links (10 mm joints, 20 mm segments, k = 0.5 N·m/rad), hanging
    with a sideways gravity component."""
    m = Module(JointSpec(0.01, stiffness=0.5), SegmentSpec(0.02, 0.01, 0.008))
    return Robot(f"rod{n}", (m,) * n, (), gravity=GRAVITY)


def rod_loads(n, s=1.0):
    """World-fixed point forces (at the segments' centres of mass, where MuJoCo's
    xfrc_applied acts) and moments at mid-length and at the tip, N and N·m."""
    com = (0.0, 0.0, 0.01)
    return {"forces": [(n // 2 - 1, (0.2 * s, 0.1, 0.0), com), (n - 1, (0.0, 0.3 * s, 0.1), com)],
            "moments": [(n // 2 - 1, (0.0, 0.02 * s, 0.01)), (n - 1, (0.01, 0.0, 0.02 * s))]}


def bench_chain(n, twist, repeat, with_mujoco):
    """Long chain: warm (previous shape, loads perturbed by 1e-3) and cold (from straight)
    solves on the default path; MuJoCo's static Newton on the same MJCF beside (ball joints:
    twist with k_t = k_b), interleaved, where ``with_mujoco``."""
    robot = rod(n)
    kw = dict(twist=twist, torsion_stiffness=np.full(n, 0.5)) if twist else {}
    t0 = time.perf_counter()
    ref = solve_shape(robot, **rod_loads(n), **kw)
    first = time.perf_counter() - t0
    mj = None
    if with_mujoco:
        import mujoco
        m = mujoco.MjModel.from_xml_string(robot_to_mjcf(robot))
        d = mujoco.MjData(m)
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"segment{i + 1}")
               for i in range(n)]

        def mj_loads(sc):
            d.xfrc_applied[:] = 0.0
            lo = rod_loads(n, sc)
            for i, f, _ in lo["forces"]:
                d.xfrc_applied[ids[i], :3] += f
            for i, mv in lo["moments"]:
                d.xfrc_applied[ids[i], 3:] += mv
        mj_loads(1.0)
        mujoco_equilibrium(m, d)
        q_eq = d.qpos.copy()
        th, lam, _ = mujoco_joint_angles(m, d, n)
        dm = np.column_stack([np.sin(lam) * np.cos(th), np.sin(lam) * np.sin(th), np.cos(lam)])
        ds = np.column_stack([np.sin(ref.lam) * np.cos(ref.theta),
                              np.sin(ref.lam) * np.sin(ref.theta), np.cos(ref.lam)])
        mj = {"warm": [], "cold": [], "max_axis_error_deg_vs_ours": float(np.degrees(
            np.arccos(np.clip(np.sum(dm * ds, axis=1), -1, 1))).max())}
    prev = ref
    warm, cold, cpu = [], [], []
    its_w = its_c = 0
    for i in range(repeat):
        sc = 1 + 1e-3 * ((i % 7) - 3)
        t0, c0 = time.perf_counter(), time.process_time()
        prev = solve_shape(robot, **rod_loads(n, sc), q0=prev, **kw)
        warm.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        its_w = prev.nit
        if i < max(5, repeat // 3):
            t0 = time.perf_counter()
            its_c = solve_shape(robot, **rod_loads(n, sc), **kw).nit
            cold.append(time.perf_counter() - t0)
        # MuJoCo's finite-difference Newton costs seconds at 100 links: fewer repeats
        if mj is not None and i < (3 if n >= 100 else max(3, repeat // 4)):
            mj_loads(sc)
            t0 = time.perf_counter()
            d.qpos[:] = q_eq
            mujoco_equilibrium(m, d)
            mj["warm"].append(time.perf_counter() - t0)
            if i < (1 if n >= 100 else 3):
                t0 = time.perf_counter()
                mujoco.mj_resetData(m, d)
                mj_loads(sc)
                try:        # from straight it needs more than its default 50 steps
                    _, mj["cold_iterations"], _ = mujoco_equilibrium(m, d, max_iter=400)
                    mj["cold"].append(time.perf_counter() - t0)
                except ConvergenceError:
                    mj["cold_failed"] = True
    out = {"links": n, "twist": twist, "first_s": first,
           "warm_ms": 1e3 * statistics.median(warm), "cold_ms": 1e3 * statistics.median(cold),
           "warm_cpu_ms": 1e3 * statistics.median(cpu),
           "iterations_warm": its_w, "iterations_cold": its_c, "planar": ref.planar,
           "residual": ref.residual}
    if mj is not None:
        out["mujoco_newton_warm_ms"] = 1e3 * statistics.median(mj["warm"])
        out["mujoco_newton_cold_ms"] = (1e3 * statistics.median(mj["cold"]) if mj["cold"]
                                        else float("nan"))      # NaN: did not converge
        out["mujoco_newton_iterations_cold"] = mj.get("cold_iterations")
        out["max_axis_error_deg_vs_mujoco"] = mj["max_axis_error_deg_vs_ours"]
    return out


# ------------------------------------------------------------------ scale: batch, maps, build
def batch_cases(n, seed=0):
    """n independent 3D load cases of the example: T1, T2 uniform in 0...4 N."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, 4, n), rng.uniform(0, 4, n), np.zeros(n),
                            np.zeros(n)])


def bench_batch(robot, n, repeat, with_mujoco=True):
    """solve_shapes on n independent cases (compiled, libraries loaded first), beside
    solve_shape one case after another (warm from the previous) and MuJoCo's static Newton
    per case on the same MJCF (twist model), all in this run."""
    from modten_design.statics import solve_shapes
    T = batch_cases(n)
    from modten_design.codegen.parallel import available_cores
    out = {"cases": n, "threads": min(8, available_cores())}
    for tag, kw in (("", {}), ("_twist", dict(twist=True, torsion_stiffness=K))):
        t0 = time.perf_counter()
        first = solve_shapes(robot, T, compiled=True, **kw)       # builds/loads the libraries
        out[f"first_s{tag}"] = time.perf_counter() - t0
        times, cpu = [], []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            b = solve_shapes(robot, T, compiled=True, **kw)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        out[f"batch_us_per_case{tag}"] = 1e6 * statistics.median(times) / n
        # CPU time of this process: less sensitive to other jobs on a shared machine
        out[f"batch_cpu_us_per_case{tag}"] = 1e6 * statistics.median(cpu) / n
        out[f"batch_converged{tag}"] = int(b.converged.sum())
        out[f"batch_mean_nit{tag}"] = float(b.nit.mean())
        out[f"batch_alone{tag}"] = int(b.solved_alone.sum())
        # agreement with single solves on a subset
        err = 0.0
        for k in range(0, n, max(1, n // 20)):
            s = solve_shape(robot, tensions=dict(zip(robot.tendon_names, T[k])), compiled=True,
                            tol=1e-12, **kw)
            err = max(err, float(np.abs(s.tip - first.tip[k]).max()))
        out[f"max_tip_difference_to_single_m{tag}"] = err
    prev = None
    t0, c0 = time.perf_counter(), time.process_time()
    for row in T:
        prev = solve_shape(robot, tensions=dict(zip(robot.tendon_names, row)), q0=prev,
                           compiled=True)
    out["single_warm_us_per_case"] = 1e6 * (time.perf_counter() - t0) / n
    out["single_warm_cpu_us_per_case"] = 1e6 * (time.process_time() - c0) / n
    if with_mujoco:
        try:
            import mujoco
        except ImportError:
            return out
        m = mujoco.MjModel.from_xml_string(robot_to_mjcf(robot, LOADS))
        d = mujoco.MjData(m)
        k = min(n, 200)
        t0, c0 = time.perf_counter(), time.process_time()
        for row in T[:k]:
            mujoco.mj_resetData(m, d)
            d.ctrl[:] = row[:m.nu]
            mujoco_equilibrium(m, d)
        out["mujoco_newton_cold_us_per_case"] = 1e6 * (time.perf_counter() - t0) / k
        out["mujoco_newton_cold_cpu_us_per_case"] = 1e6 * (time.process_time() - c0) / k
        t0 = time.perf_counter()
        for row in T[:k]:                                 # warm: from the previous case
            d.ctrl[:] = row[:m.nu]
            mujoco_equilibrium(m, d)
        out["mujoco_newton_warm_us_per_case"] = 1e6 * (time.perf_counter() - t0) / k
        out["mujoco_cases"] = k
    return out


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
    """The batch, workspace and background-build rows (printed and put in ``res``)."""
    robot = example()
    sc = res["scale"] = {}
    sc["background_build"] = bench_background_build(robot, 200 if quick else 400)
    sc["batch_1000"] = bench_batch(robot, 1000, 3 if quick else 7)
    flat = load_robot(Path(str(files("modten_design.examples"))) / "modten10.toml")
    sc["workspace_10000"] = bench_workspace(flat, 10000, 1 if quick else 3)
    bb, ba = sc["background_build"], sc["batch_1000"]
    print(f"background build (10-module 3D twist, fresh library folder): warm VM solve "
          f"median {bb['median_ms_build_paused'] or float('nan'):.3f} ms with the build "
          f"paused, {bb['median_ms_during_build'] or float('nan'):.3f} ms with it running, "
          f"alternating windows (x{bb['paired_ratio_running_over_paused'] or float('nan'):.3f}"
          f"); before/after it {bb['median_ms_before']:.3f} / {bb['median_ms_after']:.3f} ms "
          f"({bb['solves_during_build']} solves in {bb['build_s']:.1f} s, {bb['state']})")
    print(f"batch of {ba['cases']} independent 3D 10-module cases: "
          f"{ba['batch_us_per_case']:.1f} us a case (CPU {ba['batch_cpu_us_per_case']:.1f}; "
          f"{ba['batch_converged']} converged, mean "
          f"{ba['batch_mean_nit']:.2f} Newton steps); twist model "
          f"{ba['batch_us_per_case_twist']:.1f} us; one solve_shape after another "
          f"{ba['single_warm_us_per_case']:.1f} us (CPU {ba['single_warm_cpu_us_per_case']:.1f})"
          "; tips within "
          f"{max(ba['max_tip_difference_to_single_m'], ba['max_tip_difference_to_single_m_twist']):.1e}"
          " m of single solves")
    if "mujoco_newton_cold_us_per_case" in ba:
        print(f"  MuJoCo static Newton per case (same MJCF, twist model): "
              f"{ba['mujoco_newton_cold_us_per_case']:.0f} us cold (CPU "
              f"{ba['mujoco_newton_cold_cpu_us_per_case']:.0f}), "
              f"{ba['mujoco_newton_warm_us_per_case']:.0f} us warm; batch (twist) is "
              f"{ba['mujoco_newton_cold_us_per_case'] / ba['batch_us_per_case_twist']:.0f}x "
              "faster than MuJoCo cold")
    for tag, w in sc["workspace_10000"].items():
        print(f"workspace {tag} ({w['samples']} samples, 10 modules): {w['s']:.3f} s "
              f"(CPU {w['cpu_s']:.3f} s), "
              f"{w['kind']} {w['measure_mm']:.4g} {w['unit']}, {w['converged']} converged")


FIRST_SCRIPT = """
import sys, time
sys.path.insert(0, {here!r})
import bench_statics as B
from modten_design.statics import solve_shape
r = {{"example": B.example, "uniform100": lambda: B.uniform(100),
      "rod100": lambda: B.rod(100)}}[sys.argv[1]]()
kw = dict(B.rod_loads(100), twist=True) if sys.argv[1] == "rod100" else dict(tensions=B.LOADS)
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

    def row(name, value, limit, le=True, unit=""):
        if value is None:
            return
        met = value <= limit if le else value >= limit
        rows.append({"goal": name, "measured": value, "limit": limit,
                     "comparison": "<=" if le else ">=", "unit": unit, "met": bool(met)})
    C = res.get("cases", {})
    if "3d_10_auto" in C:
        row("warm 3D 10-module solve, default path", 1e3 * C["3d_10_auto"]["warm_ms"], 50.0,
            unit="us")
    sp = res.get("speedup_vs_mujoco_newton", {})
    if "warm_twist_auto" in sp:
        row("speed-up over MuJoCo static Newton, warm, default path", sp["warm_twist_auto"],
            100.0, le=False, unit="x")
    sc = res.get("scale", {})
    ba = sc.get("batch_1000")
    if ba:
        row("batch of 1,000 3D 10-module cases", ba["batch_us_per_case"], 10.0, unit="us/case")
        row("batch vs single solves (tip)", max(ba["max_tip_difference_to_single_m"],
                                                ba["max_tip_difference_to_single_m_twist"]),
            1e-10, unit="m")
    ch = res.get("chains", {})
    if "rod_100_twist" in ch:
        row("100-link rod, twist, gravity, wrenches (warm)", ch["rod_100_twist"]["warm_ms"],
            10.0, unit="ms")
        row("same from straight (cold)", ch["rod_100_twist"]["cold_ms"], 10.0, unit="ms")
    ws = sc.get("workspace_10000")
    if ws:
        row("workspace map, 10,000 samples", max(w["s"] for w in ws.values()), 1.0, unit="s")
    bb = sc.get("background_build")
    if bb and bb.get("paired_ratio_running_over_paused"):
        row("foreground solves during a background build", bb[
            "paired_ratio_running_over_paused"], 1.10, unit="x of without")
    print(f"\n{'goal':<56} {'measured':>12} {'limit':>14} {'met':>4}")
    for r in rows:
        v = r["measured"]
        txt = f"{v:.3g}" if abs(v) < 1e-3 or abs(v) >= 1e4 else f"{v:.3f}"
        print(f"{r['goal']:<56} {txt:>12} {r['comparison'] + ' ' + format(r['limit'], 'g'):>9}"
              f" {r['unit']:<4} {'yes' if r['met'] else 'NO':>4}")
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no N = 100")
    ap.add_argument("-o", "--output", default=str(Path(__file__).parent / "results" /
                                                  "statics.json"))
    ap.add_argument("--first-only", action="store_true",
                    help="only the first solve in a new process (results/statics_first.json)")
    ap.add_argument("--scale-only", action="store_true",
                    help="only the batch, workspace and background-build rows "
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
    # long chains: rods of 25 / 50 / 100 links, gravity and point wrenches, with and without
    # twist; the cost should grow about linearly with the links (banded Newton)
    chains = res["chains"] = {}
    for twist in (False, True):
        for n in (25, 50, 100):
            chains[f"rod_{n}{'_twist' if twist else ''}"] = bench_chain(
                n, twist, 10 if args.quick else 30, with_mujoco=twist and not (
                    args.quick and n == 100))
    for tag in ("", "_twist"):
        a, b = chains[f"rod_25{tag}"], chains[f"rod_100{tag}"]
        res[f"chain_growth{tag}"] = {
            "warm_100_over_25": b["warm_ms"] / a["warm_ms"],
            "exponent_warm": math.log(b["warm_ms"] / a["warm_ms"]) / math.log(4),
            "exponent_cold": math.log(b["cold_ms"] / a["cold_ms"]) / math.log(4)}
    C["sweep_1000_compiled"] = bench_sweep(robot, 1000, compiled=True)
    C["sweep_1000_vm"] = bench_sweep(robot, 1000 if not args.quick else 200, compiled=False)
    try:
        C["mujoco_10"] = bench_mujoco(robot, max(20, rep // 2))
    except ImportError:
        C["mujoco_10"] = {"error": "mujoco not installed"}
    mj = C["mujoco_10"]
    if "newton_warm_ms" in mj:      # interleaved timings: the same machine load
        res["speedup_vs_mujoco_newton"] = {
            "warm_twist_compiled": mj["newton_warm_ms"] / mj["ours_twist_compiled_warm_ms"],
            "cold_twist_compiled": mj["newton_cold_ms"] / mj["ours_twist_compiled_cold_ms"],
            "warm_twist_vm": mj["newton_warm_ms"] / mj["ours_twist_vm_warm_ms"],
            "warm_twist_auto": mj["newton_warm_ms"] / mj["ours_twist_auto_warm_ms"],
            "cold_twist_auto": mj["newton_cold_ms"] / mj["ours_twist_auto_cold_ms"],
            "cold_twist_vm": mj["newton_cold_ms"] / mj["ours_twist_vm_cold_ms"],
            "settle_vs_warm_twist_compiled": mj["settle_ms"] / mj["ours_twist_compiled_warm_ms"],
        }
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
    if "newton_warm_ms" in mj:
        print(f"{'mujoco_10 Newton':<24} {mj['newton_warm_ms']:>9.3f} {mj['newton_cold_ms']:>9.3f}"
              f"  settle by mj_step {mj['settle_ms']:.1f} ms ({mj['settle_steps']} steps); "
              f"max axis difference to ours {mj['max_axis_error_deg_vs_ours']:.2e} deg")
        print(f"{'  interleaved: ours VM':<24} {mj['ours_twist_vm_warm_ms']:>9.3f} "
              f"{mj['ours_twist_vm_cold_ms']:>9.3f}")
        print(f"{'  interleaved: compiled':<24} {mj['ours_twist_compiled_warm_ms']:>9.3f} "
              f"{mj['ours_twist_compiled_cold_ms']:>9.3f}")
        print(f"{'  interleaved: default':<24} {mj['ours_twist_auto_warm_ms']:>9.3f} "
              f"{mj['ours_twist_auto_cold_ms']:>9.3f}  (auto-compiled after {n_auto} solves)")
        print("speed-up vs MuJoCo Newton: " + ", ".join(
            f"{k} {v:.1f}x" for k, v in res["speedup_vs_mujoco_newton"].items()))
    print(f"{'long chain':<24} {'warm ms':>9} {'cold ms':>9} {'its w/c':>8} {'first s':>8}"
          f" {'warm CPU ms':>11} {'MuJoCo Newton warm/cold ms':>27}")
    for name, r in res["chains"].items():
        mjs = (f"{r['mujoco_newton_warm_ms']:>12.2f} / {r['mujoco_newton_cold_ms']:<9.2f}"
               f" (axes within {r['max_axis_error_deg_vs_mujoco']:.1e} deg)"
               if "mujoco_newton_warm_ms" in r else "")
        print(f"{name:<24} {r['warm_ms']:>9.3f} {r['cold_ms']:>9.3f} "
              f"{r['iterations_warm']:>3}/{r['iterations_cold']:<4} {r['first_s']:>8.2f} "
              f"{r['warm_cpu_ms']:>11.3f} {mjs}")
    for tag in ("", "_twist"):
        g = res[f"chain_growth{tag}"]
        print(f"growth 25 -> 100 links{tag or ' (no twist)'}: warm x{g['warm_100_over_25']:.2f}"
              f" (cost ~ N^{g['exponent_warm']:.2f}; cold N^{g['exponent_cold']:.2f})")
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
