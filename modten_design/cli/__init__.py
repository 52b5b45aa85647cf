"""The ``modten`` command line.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (called with the parsed
arguments, returns an exit status).  Modules whose names start with ``_`` are helpers.
The CLI only parses, converts units at the edge, calls the library and prints; a
:class:`~modten_design.errors.ModtenError` becomes one line on stderr and exit status 2.
"""
from ._main import as_typed, build_parser, main  # noqa: F401

__all__ = ["main", "build_parser", "as_typed"]
