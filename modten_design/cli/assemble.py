"""``modten assemble``: selective assembly of measured printed joints onto a design."""
from __future__ import annotations

import json
import math
from pathlib import Path

from ..errors import ParameterError
from ..units import MM
from ._common import RawDefaultsFormatter, atomic_write, check_writable, print_json

EXAMPLE = """example:
  modten design examples/reach_switch.toml -o out/reach
  modten assemble examples/reach_switch.toml out/reach/reach_switch_design.json parts.toml
  modten assemble examples/reach_switch.toml out/reach/reach_switch_design.json parts.toml \\
      --json -o out/reach/assembly.json
"""


def register(sub):
    p = sub.add_parser(
        "assemble", help="assign measured printed joints to the modules of a design",
        formatter_class=RawDefaultsFormatter, epilog=EXAMPLE,
        description="Selective assembly: print spares, measure every joint (its neck, or its "
                    "stiffness from a bench test) into a parts file (docs/formats.md), and "
                    "let the tool choose which part goes to which module so that the "
                    "design's targets are met best (a linear assignment on the exact "
                    "first-order model of the design, then pairwise swaps on its full "
                    "quadratic).  Prints the assignment, the target errors of the parts "
                    "taken in file order and as assigned (forward-solved), and the expected "
                    "objective of a random assignment.  Exit status 1 when the assembled "
                    "robot misses a target.")
    p.add_argument("task", metavar="TASK.toml", help="the task file the design was made for")
    p.add_argument("design", metavar="DESIGN.json",
                   help="the design (modten design -o writes TASK_design.json)")
    p.add_argument("parts", metavar="PARTS.toml", help="the measured parts")
    p.add_argument("-o", "--output", metavar="OUT.json", help="write the assembly as JSON")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.add_argument("--seed", type=int, default=0, help="seed of the random assignments")
    p.set_defaults(func=run)


def read_design_json(path, n_modules: int) -> dict:
    """The necks (m), free tensions (case -> {tendon: N}) and type choice of a design JSON."""
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"design file {str(path)!r} does not exist")
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ParameterError(f"{path}: not a design JSON file ({exc})") from None
    if not isinstance(d, dict):
        raise ParameterError(f"{path}: a design JSON file holds an object")
    necks = d.get("necks_mm")
    if not isinstance(necks, list) or len(necks) != n_modules or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            and v > 0 for v in necks):
        raise ParameterError(f"{path}: necks_mm must list {n_modules} positive numbers (mm), "
                             "one per module of the task's robot")
    free = d.get("free_tensions_n", {})
    if not isinstance(free, dict) or not all(
            isinstance(t, dict) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                        for v in t.values()) for t in free.values()):
        raise ParameterError(f"{path}: free_tensions_n must map case -> {{tendon: N}}")
    types = d.get("type_choice")
    if types is not None and (not isinstance(types, list) or len(types) != n_modules or
                              not all(isinstance(v, int) and v >= 0 for v in types)):
        raise ParameterError(f"{path}: type_choice must list {n_modules} type indices")
    return {"necks": [v * MM for v in necks], "free_tensions": free, "type_choice": types}


def run(args):
    from ..design import load_task
    from ..design.assembly import assign_parts, load_parts

    task = load_task(args.task)
    n = task.robot.n_modules
    des = read_design_json(args.design, n)
    parts = load_parts(args.parts)
    out = Path(args.output) if args.output else None
    if out is not None:
        check_writable(out, args.force)
    cases = {c.name for c in task.cases}
    unknown = sorted(set(des["free_tensions"]) - cases)
    if unknown:
        raise ParameterError(f"{args.design}: free_tensions_n names case {unknown[0]!r}, not "
                             f"a case of {args.task}")
    o = task.options
    robot = task.robot.with_(stiffness_law=o.get("law") or task.robot.law()).with_necks(
        des["necks"])
    kw = {k: o[k] for k in ("tolerance", "direction_tolerance", "bend_limit", "tension_limit")
          if k in o}
    a = assign_parts(robot, task.cases, parts, free_tensions=des["free_tensions"],
                     type_choice=des["type_choice"], seed=args.seed, **kw)
    if out is not None:
        atomic_write(out, json.dumps({"task": task.name, **a.to_dict()}, indent=2) + "\n",
                     force=args.force)
    if args.json:
        print_json({"task": task.name, **a.to_dict(),
                    "written": [str(out)] if out is not None else []})
    else:
        print(f"task {task.name}: {len(parts)} measured parts for {n} modules")
        print(a.table())
        if out is not None:
            print(f"wrote {out}")
    return 0 if a.success else 1
