"""``modten tensions``: the tendon tensions or pulls that put a robot onto a task's targets."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import ParameterError
from ..units import MM
from ._common import RawDefaultsFormatter, atomic_write, check_writable, print_json

EXAMPLE = """example:
  modten tensions examples/reach_switch.toml
  modten tensions examples/reach_switch.toml --robot out/reach_switch_robot.toml -o retuned.toml
  modten tensions examples/grasp_sphere.toml --json --retune free
"""


def register(sub):
    p = sub.add_parser(
        "tensions", help="find the tendon tensions or pulls that meet a task's targets",
        formatter_class=RawDefaultsFormatter, epilog=EXAMPLE,
        description="Inverse statics: keep the robot's necks (the printed, measured or "
                    "calibrated robot) and choose, per load case of the task file, the "
                    "tension of every force-controlled tendon and the pull of every "
                    "displacement-controlled one within the limits ([limits] tension_n) so "
                    "that the targets are met; checked by independent forward solves.  "
                    "Re-tunes a printed robot to its task.  Prints the tensions per case and "
                    "the target errors; -o writes them to a TOML file.  Exit status 1 when a "
                    "target is not met.")
    p.add_argument("task", metavar="TASK.toml", help="task file (targets, loads, limits)")
    p.add_argument("--robot", metavar="ROBOT.toml",
                   help="robot file to use instead of the task's (e.g. the designed robot, "
                        "or one calibrated after printing)")
    p.add_argument("--retune", choices=("all", "free"), default="all",
                   help="all: every tendon a case names is chosen; free: only its "
                        "free_tensions_n")
    p.add_argument("-o", "--output", metavar="OUT.toml", help="write the tensions found")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run)


def _toml_table(values: dict) -> str:
    return "{ " + ", ".join(f"{k} = {v!r}" for k, v in values.items()) + " }"


def tensions_toml(result, task_name: str, robot_name: str) -> str:
    """The tensions found as a TOML file (N, mm), one ``[[case]]`` per load case."""
    lines = [f"# tensions found by modten tensions for task {task_name!r} on robot "
             f"{robot_name!r}", f"task = {task_name!r}", f"robot = {robot_name!r}",
             f"success = {'true' if result.success else 'false'}",
             f"max_error_mm = {result.max_error_mm!r}", ""]
    for c in result.cases:
        pulls = {k: v / MM for k, v in result.pulls.get(c.name, {}).items()}
        ten = {k: v for k, v in result.tensions.get(c.name, {}).items() if k not in pulls}
        lines += ["[[case]]", f"name = {c.name!r}", f"tensions_n = {_toml_table(ten)}"]
        if pulls:
            lines.append(f"pulls_mm = {_toml_table(pulls)}")
        lines += [f"max_error_mm = {c.max_error_mm!r}",
                  f"success = {'true' if c.success else 'false'}", ""]
    return "\n".join(lines)


def run(args):
    from ..design import load_task, tensions_task

    task = load_task(args.task)
    robot = None
    if args.robot is not None:
        from ..robot import load_robot
        if not Path(args.robot).is_file():
            raise ParameterError(f"robot file {args.robot!r} (--robot) does not exist")
        robot = load_robot(args.robot)
    out = Path(args.output) if args.output else None
    if out is not None:
        check_writable(out, args.force)
    t0 = time.perf_counter()

    def progress(msg):
        if not args.quiet:
            print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    try:
        result = tensions_task(task, robot=robot, retune=args.retune, progress=progress)
    except ParameterError as exc:
        where = f"--robot {args.robot}: " if robot is not None and "task's robot" in str(exc) \
            else ""
        raise ParameterError(f"{where}{exc}") from None
    robot = robot or task.robot
    written = []
    if out is not None:
        written.append(str(atomic_write(out, tensions_toml(result, task.name, robot.name),
                                        force=args.force)))
    status = 0 if result.success else 1
    if args.json:
        d = result.to_dict()
        d.update(task=task.name, robot=robot.name, written=written)
        print_json(d)
        return status
    print(f"task {task.name} on robot {robot.name}: "
          f"{'SUCCESS' if result.success else 'NOT MET'} ({result.nit} IPOPT iterations, "
          f"{result.statics_solves} statics solves, {result.time_s:.2f} s)")
    print(result.message)
    for c in result.cases:
        pulls = result.pulls.get(c.name, {})
        loads = [f"{k} {v:.4f} N" for k, v in result.tensions.get(c.name, {}).items()
                 if k not in pulls]
        loads += [f"{k} pull {v / MM:.4f} mm ({result.tensions[c.name].get(k, 0.0):.4f} N)"
                  for k, v in pulls.items()]
        print(f"case {c.name}: {', '.join(loads) or 'no tendon load'}")
        for e in c.errors:
            print(f"  {e.name:20s} {e.kind:10s} {e.value_user:9.3f} {e.unit_user} "
                  f"{'ok' if e.met else 'MISSED'}")
    for w in written:
        print(f"wrote {w}")
    return status
