"""The shared harness of the statics benchmarks (bench_startup, bench_hotpath, bench_batch,
bench_mujoco, bench_chains, bench_statics): the robots and loads they time, interleaved
timing (wall and CPU, every kind in blocks taken in turn so that all see the same load of
a shared machine), MuJoCo's static Newton on the same MJCF, and the table + JSON output.

Every figure is printed beside its anchor measured in the same run (MuJoCo's warm and cold
static Newton, the previous path), and the ratios are what to read on a loaded machine.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy is imported

import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from importlib.resources import files  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from modten_design.robot import (JointSpec, Module, Robot, SegmentSpec, Tendon,  # noqa: E402
                                 load_robot)

RESULTS = Path(__file__).parent / "results"

K = np.array([0.45] * 3 + [0.26] * 3 + [0.14] * 4)       # N·m/rad per section (assumed)
GRAVITY = (0.0, 2.0, 9.81)                                # hanging, with a sideways part
LOADS = {"T1": 2.5, "T2": 0.8}


# ------------------------------------------------------------------ robots and loads
def example():
    """The 10-module example robot (stiffness per section 0.45/0.26/0.14 N·m/rad, in the
    published 2–8 N·mm/deg range), hanging with a sideways gravity component."""
    path = Path(str(files("modten_design.examples"))) / "modten10.toml"
    return load_robot(path).with_stiffnesses(K).with_(gravity=GRAVITY)


def uniform(n):
    """n equal modules, four tendons at 0/90/180/270°, the same gravity."""
    m = Module(JointSpec(0.024, stiffness=0.3), SegmentSpec(0.035, 0.03, 0.016))
    tendons = tuple(Tendon(f"T{j + 1}", 0.011, math.radians(a), n - 1)
                    for j, a in enumerate((0, 90, 180, 270)))
    return Robot(f"uniform{n}", (m,) * n, tendons, gravity=GRAVITY)


def perturbed(i, loads=LOADS):
    """The warm loop's loads: ``loads`` scaled by 1 + 1e-3 (i mod 7 − 3)."""
    return {k: v * (1 + 1e-3 * ((i % 7) - 3)) for k, v in loads.items()}


def batch_cases(n, seed=0):
    """n independent 3D load cases of the example: T1, T2 uniform in 0...4 N."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, 4, n), rng.uniform(0, 4, n), np.zeros(n),
                            np.zeros(n)])


# ------------------------------------------------------------------ timing
def interleaved(kinds, seconds, block_s=0.05, min_calls=3):
    """Time each ``kinds[name](i)`` for about ``seconds`` in all, in blocks of about
    ``block_s`` seconds of one kind (at least ``min_calls`` calls), the kinds taken in turn
    (rotated each round): every kind runs in a loop of its own (a 10 µs solve lives in
    caches another engine's block evicts; the first calls of a block pay for that) and all
    see the same machine load.  Returns ``{name: {"us": median wall µs a call, "cpu_us":
    CPU µs a call of this process (all its blocks), "calls": n}}``; on a loaded machine the
    CPU figures are the steadier (a wall median drops the calls a preemption hit, and long
    calls are hit more often)."""
    names = list(kinds)
    wall = {k: [] for k in names}
    cpu = {k: 0.0 for k in names}
    count = {k: 0 for k in names}
    rounds = max(1, math.ceil(seconds / (block_s * len(names))))
    i = 0
    for r in range(rounds):
        order = names[r % len(names):] + names[:r % len(names)]
        for name in order:
            fn = kinds[name]
            c0 = time.process_time()
            end = time.perf_counter() + block_s
            n = 0
            while n < min_calls or time.perf_counter() < end:
                t0 = time.perf_counter()
                fn(i)
                wall[name].append(time.perf_counter() - t0)
                i += 1
                n += 1
            cpu[name] += time.process_time() - c0
            count[name] += n
    return {k: {"us": 1e6 * statistics.median(wall[k]), "cpu_us": 1e6 * cpu[k] / count[k],
                "calls": count[k]} for k in names}


def timed(fn, repeat):
    """(median wall s, median CPU s, last result) of ``repeat`` calls ``fn(i)``."""
    times, cpus, out = [], [], None
    for i in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn(i)
        times.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    return statistics.median(times), statistics.median(cpus), out


# ------------------------------------------------------------------ MuJoCo anchor
class MujocoStatics:
    """MuJoCo's static Newton (``exchange.mujoco_equilibrium``: Newton on qfrc_smooth with a
    finite-difference Jacobian) on the MJCF export of ``robot`` (ball joints: compare with
    ``solve_shape(twist=True, torsion_stiffness=k)``); ``warm(i)`` starts from the
    equilibrium of ``loads``, ``cold(i)`` from straight, both under ``perturbed(i)``."""

    def __init__(self, robot, loads=LOADS):
        import mujoco

        from modten_design.exchange import mujoco_equilibrium, robot_to_mjcf
        self.mujoco, self.solve = mujoco, mujoco_equilibrium
        self.version = mujoco.__version__
        self.robot, self.loads = robot, loads
        self.m = mujoco.MjModel.from_xml_string(robot_to_mjcf(robot, loads))
        self.d = mujoco.MjData(self.m)
        mujoco.mj_resetDataKeyframe(self.m, self.d, 0)
        mujoco_equilibrium(self.m, self.d)
        self.q_eq = self.d.qpos.copy()
        self.cold_iterations = None

    def _ctrl(self, i):
        lo = perturbed(i, self.loads)
        return [lo.get(t.name, 0.0) for t in self.robot.tendons]

    def warm(self, i):
        ctrl = self._ctrl(i)
        self.d.qpos[:] = self.q_eq
        self.d.ctrl[:] = ctrl
        return self.solve(self.m, self.d)

    def cold(self, i):
        ctrl = self._ctrl(i)
        self.mujoco.mj_resetData(self.m, self.d)
        self.d.ctrl[:] = ctrl
        out = self.solve(self.m, self.d)
        self.cold_iterations = out[1]
        return out

    def joint_angles(self):
        from modten_design.exchange import mujoco_joint_angles
        self.mujoco.mj_resetDataKeyframe(self.m, self.d, 0)
        self.solve(self.m, self.d)
        return mujoco_joint_angles(self.m, self.d, self.robot.n_modules)


def axis_difference_deg(theta, lam, shape) -> float:
    """Largest angle between the joint axes (θ, λ) and those of ``shape``, degrees."""
    dm = np.column_stack([np.sin(lam) * np.cos(theta), np.sin(lam) * np.sin(theta),
                          np.cos(lam)])
    ds = np.column_stack([np.sin(shape.lam) * np.cos(shape.theta),
                          np.sin(shape.lam) * np.sin(shape.theta), np.cos(shape.lam)])
    return float(np.degrees(np.arccos(np.clip(np.sum(dm * ds, axis=1), -1, 1))).max())


# ------------------------------------------------------------------ output
def machine() -> dict:
    """What the figures were measured on (the load average says how busy it was)."""
    out = {"python": platform.python_version(), "processor": platform.machine(),
           "cpus": os.cpu_count(), "load_average": os.getloadavg(),
           "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS")}
    for mod in ("numpy", "casadi", "mujoco"):
        try:
            out[mod] = __import__(mod).__version__
        except ImportError:
            out[mod] = None
    return out


def table(title, columns, rows):
    """Print ``rows`` (dicts) under ``columns`` ((key, header, format) triples)."""
    heads = [h for _, h, _ in columns]
    cells = [[("" if r.get(k) is None else format(r[k], f) if f else str(r[k]))
              for k, _, f in columns] for r in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) if cells else len(h)
              for i, h in enumerate(heads)]
    print(f"\n{title}")
    print("  ".join(h.ljust(w) if i == 0 else h.rjust(w)
                    for i, (h, w) in enumerate(zip(heads, widths))))
    for c in cells:
        print("  ".join(x.ljust(w) if i == 0 else x.rjust(w)
                        for i, (x, w) in enumerate(zip(c, widths))))


def goal(rows, name, value, limit, le=True, unit=""):
    """Append a goal row {goal, measured, limit, comparison, unit, met} to ``rows``."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return
    met = value <= limit if le else value >= limit
    rows.append({"goal": name, "measured": value, "limit": limit,
                 "comparison": "<=" if le else ">=", "unit": unit, "met": bool(met)})


def print_goals(rows):
    table("goals", [("goal", "goal", ""), ("measured", "measured", ".4g"),
                    ("limit_text", "limit", ""), ("met_text", "met", "")],
          [dict(r, limit_text=f"{r['comparison']} {r['limit']:g} {r['unit']}",
                met_text="yes" if r["met"] else "NO") for r in rows])


def write(name, res, output=None) -> Path:
    """Write ``res`` (with the machine) as JSON to ``output`` or results/<name>.json."""
    out = Path(output) if output else RESULTS / f"{name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    res = {"machine": machine(), **res}
    out.write_text(json.dumps(res, indent=2, default=float) + "\n")
    print(f"wrote {out}")
    return out
