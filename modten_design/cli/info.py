"""``modten info``: versions and the compiled solver's state, for bug reports."""
from __future__ import annotations

from ._common import RawDefaultsFormatter, print_json

EXAMPLE = """example:
  modten info            # paste this into a bug report
  modten info --json
"""


def register(sub):
    p = sub.add_parser(
        "info", help="print versions and the compiled solver's state (for bug reports)",
        formatter_class=RawDefaultsFormatter, epilog=EXAMPLE,
        description="Print modten_design's version, Python, the platform, every dependency's "
                    "installed release beside its supported range, and whether the compiled "
                    "solver can run here (compiler, cache folder).")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args):
    from ..sysinfo import show_versions, system_info

    if args.json:
        print_json(system_info())
    else:
        show_versions()
    return 0
