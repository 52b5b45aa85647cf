"""The ``modten`` command line: the parser (every subcommand module's ``register``) and
:func:`main`, with its error, interrupt and output handling.  Re-exported by the package
(``modten_design.cli.main`` is the console script's entry point).
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import sys
from pathlib import Path

from ..errors import ModtenError

__all__ = ["main", "build_parser", "as_typed"]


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
    for name in _command_modules():
        module = importlib.import_module(f"{__package__}.{name}")
        module.register(sub)
    return parser


#: The parser main() uses, built on its first call: a process that calls main() many times
#: (the test suite: about 900 calls) built it each time, 16 ms of 233 add_argument calls.
#: Parsing keeps no state in it (argparse copies an appended list before it appends).
_PARSER: list = []


def _parser() -> argparse.ArgumentParser:
    if not _PARSER:
        _PARSER.append(build_parser())
    return _PARSER[0]


def _command_modules() -> list:
    """The subcommand modules of this package (``NAME.py`` or a package ``NAME/``; not
    ``_NAME``), sorted; read from the folder, not by pkgutil, which imports inspect (a
    tenth of what ``modten --help`` may take)."""
    names = set()
    for path in Path(__file__).parent.iterdir():
        if path.name.startswith(("_", ".")):
            continue
        if path.suffix == ".py" and path.stem.isidentifier():
            names.add(path.stem)
        elif path.is_dir() and (path / "__init__.py").is_file():
            names.add(path.name)
    return sorted(names)


def _show_compiles(name):
    """On a terminal, say when a command compiles a model (a minute, once, for a long
    robot) instead of sitting silent: the compiler's INFO records, one line each."""
    import logging
    logger = logging.getLogger("modten_design.codegen.compiler")
    if logger.handlers:                 # set up before (or by the caller): left alone
        return
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f"modten {name}: %(message)s"))
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)


def main(argv=None) -> int:
    """Entry point of the ``modten`` console script; returns the exit status.

    One command is one output transaction (:class:`~modten_design.files.OutputPlan`): its
    files are renamed into place only when it ends normally, and what it prints on stdout
    follows them.  A
    :class:`~modten_design.errors.ModtenError`, an unreadable input or unwritable output is
    one line on stderr and exit status 2; SIGINT/SIGTERM one line and 130/143; a closed
    stdout (``| head``) exit 141 without a traceback.  Nothing is written in these cases.
    """
    from ..files import OutputPlan
    from ..interrupts import Interrupted, handling_signals, interrupted

    parser = _parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    name = " ".join(p for p in (args.command, *(getattr(args, k, None) for k in
                                                  _SUBCOMMAND_KEYS)) if isinstance(p, str))
    plan = OutputPlan(force=bool(getattr(args, "force", False)))
    printed = io.StringIO()
    if sys.stderr.isatty():
        _show_compiles(name)
    try:
        with handling_signals():
            # stdout is held back until the files are in place: a report ("wrote ...",
            # "success") is never printed for results that an error or interrupt dropped
            with plan:
                with contextlib.redirect_stdout(printed):
                    status = args.func(args)
                failed = status == 2 and plan.staged()
                if failed:         # exit status 2 means an error: then nothing is written
                    plan.rollback()
            if failed:
                _say(f"modten {name}: error: the command failed; nothing written")
            else:
                sys.stdout.write(printed.getvalue())
                sys.stdout.flush()
    except Interrupted:
        return _interrupted(name, plan)
    except KeyboardInterrupt:
        _say(f"modten {name}: interrupted; nothing written")
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return 141
    except ModtenError as exc:
        if interrupted() is not None:      # e.g. a solver that failed because of it
            return _interrupted(name, plan)
        _say(f"modten {name}: error: {as_typed(_one_line(exc), parser, args, argv)}")
        return 2
    except FileExistsError as exc:
        _say(f"modten {name}: error: {_one_line(exc)}")
        return 2
    except MemoryError:
        _say(f"modten {name}: error: out of memory; nothing written (use smaller sizes)")
        return 2
    except OSError as exc:
        if interrupted() is not None:
            return _interrupted(name, plan)
        # a last guard: readers and writers name their files themselves
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        _say(f"modten {name}: error:{where} {exc.strerror or _one_line(exc)}; nothing written")
        return 2
    except Exception:
        # an interrupt raised inside a C extension's callback comes back as another error
        # (casadi: "SystemError: ... returned a result with an exception set"): still an
        # interrupt, never a traceback
        if interrupted() is not None:
            return _interrupted(name, plan)
        raise
    return 0 if status is None else int(status)


def _interrupted(name, plan) -> int:
    from ..interrupts import interrupted
    import signal
    signum = interrupted() or signal.SIGINT
    label = signal.Signals(signum).name
    done = "; the results were already complete" if plan.committed else "; nothing written"
    _say(f"modten {name}: interrupted by {label}{done}")
    return 128 + signum


#: argparse destinations of the second-level commands (``stiffness fit``, ``mesh joint``)
_SUBCOMMAND_KEYS = ("stiffness_command", "fea_command", "mesh_command", "export_command",
                    "calibrate_command", "workspace_command", "tensions_command")


def as_typed(message: str, parser, args, argv=None) -> str:
    """``message`` with the library's argument names turned into the options as typed.

    The library names its keyword arguments (``step_deg must be > 0``); the user typed an
    option (``--step-deg 0``).  A message that starts with the destination of one of the
    command's options is about the arguments: every destination in it becomes its option,
    spelled as on the command line (``-o`` or ``--output``; the long form if not given).
    Other messages (a file's key, a solver) are left as they are.  A command may name the
    library's other names of its options (``args.library_names``, e.g. ``{"end_diameter":
    "end"}``): those become the option too where the user typed it.
    """
    import re
    words, typed = _options_of(parser, args, sys.argv[1:] if argv is None else list(argv))
    for lib, dest in (getattr(args, "library_names", None) or {}).items():
        if dest in typed and lib not in words:
            words[lib] = words[dest]
    first = re.match(r"\w+", message)
    if not words or first is None or first.group(0) not in words or \
            message[first.end():first.end() + 1] in (".", "/", "-"):
        return message
    pattern = r"(?<![\w\-./'\"])(" + "|".join(map(re.escape, sorted(words, key=len,
                                                                     reverse=True))) + \
        r")(?![\w\-/'\"]|\.\w)"
    return re.sub(pattern, lambda m: words[m.group(1)], message)


def _options_of(parser, args, argv):
    """``{dest: option}`` of the options of the command ``args`` ran (its parsers' path), and
    the destinations of the options typed."""
    typed = {a.split("=", 1)[0] for a in argv if isinstance(a, str) and a.startswith("-")}
    out: dict = {}
    given: set = set()
    while parser is not None:
        child = None
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                child = action.choices.get(getattr(args, action.dest, None) or "")
            elif action.option_strings and action.dest not in ("help", "version"):
                spelt = [o for o in action.option_strings if o in typed]
                out[action.dest] = spelt[0] if spelt else max(action.option_strings, key=len)
                if spelt:
                    given.add(action.dest)
        parser = child
    return out, given


def _one_line(exc) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _say(line: str) -> None:
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # pragma: no cover - stderr closed too
        pass


def _silence_stdout() -> None:
    """After a closed pipe: point stdout at /dev/null so the exit flush stays quiet."""
    import os
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # pragma: no cover
        pass
