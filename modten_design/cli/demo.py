"""``modten demo``: the main job on the bundled data (law, shape, design, STL joints)."""
from __future__ import annotations

import sys
import time

from ._common import RawDefaultsFormatter

EXAMPLE = """example:
  modten demo                 # writes ./modten_demo/
  modten demo -o /tmp/demo --force
"""


def register(sub):
    p = sub.add_parser("demo", help="run the whole workflow on the bundled data",
                       formatter_class=RawDefaultsFormatter, epilog=EXAMPLE,
                       description="Fit the stiffness law from the bundled FEA tables, predict "
                                   "the 10-module robot's shape under a tendon load, design "
                                   "the necks for the reach-the-switch task, write its joint "
                                   "set as STL, the plots and a short report.")
    p.add_argument("-o", "--outdir", default="modten_demo", help="output folder")
    p.add_argument("--force", action="store_true",
                   help="write into a non-empty folder, overwriting the demo's files")
    p.set_defaults(func=run)


def run(args):
    from ..demo import run_demo

    t0 = time.perf_counter()
    report = run_demo(args.outdir, force=args.force,
                      progress=lambda line: print(line, file=sys.stderr, flush=True))
    print(f"modten demo: wrote {len(report.files)} results to {report.outdir}/ in "
          f"{time.perf_counter() - t0:.1f} s")
    for label, path in report.files.items():
        print(f"  {label:<24} {path}")
    return 0
