"""The ``modten`` command line.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (called with the parsed
arguments, returns an exit status).  Modules whose names start with ``_`` are helpers.
The CLI only parses, converts units at the edge, calls the library and prints; a
:class:`~modten_design.errors.ModtenError` becomes one line on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from ..errors import ModtenError

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors are one line on stderr and exit status 2."""

    def error(self, message):  # pragma: no cover - exercised through main()
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="modten",
        description="Stiffness design and shape programming for modular tendon-driven "
                    "continuum robots (ModTen).",
        epilog="Run 'modten COMMAND --help' for a command's options and an example.",
    )
    from .. import __version__
    parser.add_argument("--version", action="version", version=f"modten_design {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``modten`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        status = args.func(args)
    except ModtenError as exc:
        print(f"modten {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except FileExistsError as exc:
        print(f"modten {args.command}: error: {exc} (use --force to overwrite)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print("modten: interrupted", file=sys.stderr)
        return 130
    return 0 if status is None else int(status)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
