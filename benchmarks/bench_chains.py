"""Long chains: the cost of a static solve as the links grow, beside MuJoCo, in one run.

Run:  python benchmarks/bench_chains.py [--quick]
Prints a table and writes benchmarks/results/chains.json.

A rod of 25 / 50 / 100 links (10 mm joints, 20 mm segments, k = 0.5 N·m/rad; 3D, gravity
(0, 2, 9.81), world-fixed forces and moments at mid-length and at the tip), with and
without twist, warm (from the previous shape, loads scaled by 1e-3) and cold (from
straight), on the default path (the banded Newton from 48 / 90 unknowns); the growth
25 -> 100 links; MuJoCo's static Newton on the same MJCF beside the twist rows (forces at
the segments' centres of mass, where xfrc_applied acts).

Goal: a 100-link rod with twist, gravity and point wrenches <= 10 ms warm and cold.
"""
from __future__ import annotations

import argparse
import math
import statistics
import time

import harness as H
import numpy as np

from modten_design.errors import ConvergenceError
from modten_design.exchange import mujoco_equilibrium, mujoco_joint_angles, robot_to_mjcf
from modten_design.robot import JointSpec, Module, Robot, SegmentSpec
from modten_design.statics import solve_shape


def rod(n):
    """A rod as a stack of n links (10 mm joints, 20 mm segments, k = 0.5 N·m/rad), hanging
    with a sideways gravity component."""
    m = Module(JointSpec(0.01, stiffness=0.5), SegmentSpec(0.02, 0.01, 0.008))
    return Robot(f"rod{n}", (m,) * n, (), gravity=H.GRAVITY)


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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no MuJoCo at 100")
    ap.add_argument("-o", "--output", help="JSON file (default results/chains.json)")
    args = ap.parse_args(argv)
    chains = {}
    for twist in (False, True):
        for n in (25, 50, 100):
            chains[f"rod_{n}{'_twist' if twist else ''}"] = bench_chain(
                n, twist, 10 if args.quick else 30,
                with_mujoco=twist and not (args.quick and n == 100))
    growth = {}
    for tag in ("", "_twist"):
        a, b = chains[f"rod_25{tag}"], chains[f"rod_100{tag}"]
        growth[tag or "no twist"] = {
            "warm_100_over_25": b["warm_ms"] / a["warm_ms"],
            "exponent_warm": math.log(b["warm_ms"] / a["warm_ms"]) / math.log(4),
            "exponent_cold": math.log(b["cold_ms"] / a["cold_ms"]) / math.log(4)}
    rows = [dict(r, name=k, mj_warm=r.get("mujoco_newton_warm_ms"),
                 mj_cold=r.get("mujoco_newton_cold_ms"),
                 x_mj=(r["mujoco_newton_warm_ms"] / r["warm_ms"]
                       if "mujoco_newton_warm_ms" in r else None))
            for k, r in chains.items()]
    H.table("long chains (median wall per solve; MuJoCo static Newton on the same MJCF)",
            [("name", "chain", ""), ("warm_ms", "warm ms", ".3f"), ("cold_ms", "cold ms", ".3f"),
             ("warm_cpu_ms", "warm CPU ms", ".3f"), ("iterations_warm", "its warm", "d"),
             ("iterations_cold", "its cold", "d"), ("mj_warm", "MuJoCo warm ms", ".2f"),
             ("mj_cold", "MuJoCo cold ms", ".2f"), ("x_mj", "x MuJoCo warm", ".0f")], rows)
    for tag, g in growth.items():
        print(f"growth 25 -> 100 links, {tag}: warm x{g['warm_100_over_25']:.2f} (cost ~ "
              f"N^{g['exponent_warm']:.2f}; cold N^{g['exponent_cold']:.2f})")
    goals = []
    H.goal(goals, "100-link rod, twist, gravity, wrenches (warm)",
           chains["rod_100_twist"]["warm_ms"], 10.0, unit="ms")
    H.goal(goals, "same from straight (cold)", chains["rod_100_twist"]["cold_ms"], 10.0,
           unit="ms")
    H.print_goals(goals)
    H.write("chains", {"chains": chains, "growth": growth, "goals": goals}, args.output)


if __name__ == "__main__":
    main()
