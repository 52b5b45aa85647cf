"""Helpers shared by the CLI subcommands: JSON output, ``NAME=VALUE`` options, safe writes.

Every command runs inside one :class:`~modten_design.files.OutputPlan` (set up by
``main``): :func:`check_writable` declares an output there before the work starts (two
options naming one file are refused), and every write is renamed into place only when the
command ends normally.
"""
from __future__ import annotations

import argparse
import json
import math

from ..errors import ParameterError
from ..files import atomic_write, check_writable, current_plan, json_safe  # noqa: F401
from ..interrupts import raise_if_interrupted
from ..tomlfile import MAX_MAGNITUDE

__all__ = ["print_json", "parse_assignments", "parse_vector", "atomic_write",
           "check_writable", "current_plan", "RawDefaultsFormatter", "count_arg",
           "finite_arg", "output_folder", "lazy_help"]


def count_arg(limit: int, lo: int = 0):
    """An argparse ``type`` for a count: an integer within ``lo..limit`` (one usage line
    naming the option otherwise)."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if not lo <= value <= limit:
            raise argparse.ArgumentTypeError(f"must be within {lo}..{limit}, got {value}")
        return value
    parse.__name__ = "count"
    return parse


def finite_arg(text):
    """An argparse ``type``: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


finite_arg.__name__ = "number"


def output_folder(path, option: str = "-o"):
    """Declare a folder that will receive outputs (checked now: not a file, writable)."""
    plan = current_plan()
    if plan is None:
        from ..files import OutputPlan
        return OutputPlan().declare_folder(path, option)
    return plan.declare_folder(path, option)


class RawDefaultsFormatter(argparse.RawDescriptionHelpFormatter,
                           argparse.ArgumentDefaultsHelpFormatter):
    """Keeps the example block of an epilog as written and shows defaults, but not the
    non-values None, [] and False ("not given", an empty repeatable option, an unset flag):
    such options say in their help what happens without them."""

    def _format_action(self, action):
        if callable(action.help):       # a help text made only when shown (lazy_help)
            action.help = action.help()
        return super()._format_action(action)

    def _get_help_string(self, action):
        if action.default is None or action.default is False or action.default == []:
            return action.help
        return super()._get_help_string(action)


def lazy_help(make):
    """A help text ``make()`` computed only when the help is shown (needs
    :class:`RawDefaultsFormatter`): registering a command must not import the library."""
    return make


def print_json(obj) -> None:
    """Print ``obj`` as JSON on stdout (numpy values converted, non-finite as null); never
    after an interrupt that a library swallowed (the result would not be one)."""
    raise_if_interrupted()
    print(json.dumps(json_safe(obj), indent=2))


def parse_assignments(items, option: str) -> dict[str, float]:
    """Parse repeated ``NAME=VALUE`` options into a dict of floats."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ParameterError(f"{option} expects NAME=VALUE, got {item!r}")
        try:
            number = float(value)
        except ValueError:
            raise ParameterError(f"{option} {name}: value must be a number, got "
                                 f"{value!r}") from None
        if not math.isfinite(number):
            raise ParameterError(f"{option} {name}: value must be finite, got {value!r}")
        if abs(number) > MAX_MAGNITUDE:
            raise ParameterError(f"{option} {name}: {number:g} is beyond any plausible value "
                                 f"(|value| <= {MAX_MAGNITUDE:g})")
        if name in out:
            raise ParameterError(f"{option} given twice for {name!r}")
        out[name] = number
    return out


def parse_vector(text: str, option: str, n: int = 3) -> list[float]:
    """Parse ``"FX,FY,FZ"`` into ``n`` finite floats."""
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != n:
        raise ParameterError(f"{option} expects {n} comma-separated numbers, got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ParameterError(f"{option} expects numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise ParameterError(f"{option} values must be finite, got {text!r}")
    if any(abs(v) > MAX_MAGNITUDE for v in values):
        raise ParameterError(f"{option} values are beyond any plausible value (|value| <= "
                             f"{MAX_MAGNITUDE:g}), got {text!r}")
    return values
