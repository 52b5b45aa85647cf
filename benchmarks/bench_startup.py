"""What a command-line call costs, end to end, beside the interpreter it runs in.

Run:  python benchmarks/bench_startup.py [--quick]
Prints a table and writes benchmarks/results/startup.json.

Each command runs in a new process (``python -m modten_design.cli ...``, as the ``modten``
script does), several times; the median wall time and the children's CPU time are
reported beside the anchors measured in the same run: the bare interpreter (``python -c
pass``) and ``import numpy``.  ``modten shape`` runs

* cold: an empty compiled-model cache (``$MODTEN_CODEGEN_DIR``): the stiffness law is
  fitted (scipy.optimize), the model built and stored, the solve on casadi's virtual
  machine;
* warm: the same cache after one process solved the structure with ``compiled=True``
  (the law and the model Functions stored, the C libraries built and listed): the first
  solve loads the library and runs compiled.

Goals: ``modten --help`` <= 0.15 s; ``modten shape examples/modten10.toml --tension T1=1``
<= 0.5 s warm.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import harness as H

ROOT = Path(__file__).resolve().parent.parent
SHAPE = ["shape", "examples/modten10.toml", "--tension", "T1=1"]
WARM_UP = """
from modten_design.robot import load_robot
from modten_design.statics import solve_shape
solve_shape(load_robot("examples/modten10.toml"), tensions={"T1": 1.0}, compiled=True)
"""


def run(cmd, env, repeat):
    """(median wall s, median CPU s of the child, last stdout) of ``repeat`` runs."""
    wall, cpu, out = [], [], ""
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
        wall.append(time.perf_counter() - t)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {proc.stderr.strip()}")
        out = proc.stdout
    return statistics.median(wall), statistics.median(cpu), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("-o", "--output", help="JSON file (default results/startup.json)")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 9
    py = [sys.executable]
    cli = py + ["-m", "modten_design.cli"]
    rows = []
    with tempfile.TemporaryDirectory() as cold_dir, tempfile.TemporaryDirectory() as warm_dir:
        base = dict(os.environ)
        cold = dict(base, MODTEN_CODEGEN_DIR=cold_dir)
        warm = dict(base, MODTEN_CODEGEN_DIR=warm_dir)
        subprocess.run(py + ["-c", WARM_UP], env=warm, cwd=ROOT, check=True)
        t_cold, c_cold, out_cold = run(cli + SHAPE, cold, 1)       # once: then it is warm
        cases = [("python -c pass (anchor)", py + ["-c", "pass"], base),
                 ("python -c 'import numpy' (anchor)", py + ["-c", "import numpy"], base),
                 ("modten --help", cli + ["--help"], base),
                 ("modten shape --help", cli + ["shape", "--help"], base),
                 ("modten shape ... --tension T1=1, warm cache", cli + SHAPE, warm)]
        for name, cmd, env in cases:
            w, c, out = run(cmd, env, repeat)
            rows.append({"command": name, "s": w, "cpu_s": c})
            if "warm" in name:
                out_warm = out
        rows.append({"command": "modten shape ... --tension T1=1, cold (empty cache, once)",
                     "s": t_cold, "cpu_s": c_cold})
    anchor = rows[0]["s"]
    for r in rows:
        r["x_python"] = r["s"] / anchor
    H.table("command-line calls, end to end (median wall; CPU of the child)",
            [("command", "command", ""), ("s", "wall s", ".3f"), ("cpu_s", "CPU s", ".3f"),
             ("x_python", "x bare python", ".1f")], rows)
    same = out_cold.splitlines()[1:] == out_warm.splitlines()[1:]
    print(f"warm and cold shape outputs the same but the first line (iterations, residual "
          f"of the compiled Newton): {same}")
    goals = []
    by = {r["command"]: r for r in rows}
    H.goal(goals, "modten --help", by["modten --help"]["s"], 0.15, unit="s")
    H.goal(goals, "modten shape, warm compiled cache",
           by["modten shape ... --tension T1=1, warm cache"]["s"], 0.5, unit="s")
    # CPU: what the call costs when it need not wait for a core (a shared machine)
    H.goal(goals, "modten --help, CPU", by["modten --help"]["cpu_s"], 0.15, unit="s")
    H.goal(goals, "modten shape, warm compiled cache, CPU",
           by["modten shape ... --tension T1=1, warm cache"]["cpu_s"], 0.5, unit="s")
    H.print_goals(goals)
    H.write("startup", {"rows": rows, "outputs_agree": same, "goals": goals}, args.output)


if __name__ == "__main__":
    main()
