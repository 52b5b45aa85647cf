"""Shared checks for the TOML input files (robot, task, catalog and geometry files).

Every message names the file (``source``), the table (``where``) and the key, and says what
was expected and what was found.  The types are strict: a string is never a number or a list,
a bool is never a number, a scalar is never a table; numbers are finite and below
:data:`MAX_MAGNITUDE` unless a key allows more.
"""
from __future__ import annotations

import difflib
import math
import sys
import unicodedata
from pathlib import Path

from .errors import ParameterError

__all__ = ["load_toml", "check_keys", "number", "numbers", "integer", "string", "boolean",
           "table", "tables", "number_list", "expect_shape", "check_shapes", "key_path",
           "MAX_MAGNITUDE"]

#: Largest magnitude any plain number of an input file may have (a plausibility bound: no
#: length, mass, force or stiffness of a printed robot comes near it, in any unit of a key).
MAX_MAGNITUDE = 1e9


def load_toml(path: Path) -> dict:
    """Parse a TOML file; a missing, unreadable or non-UTF-8 file or a syntax error becomes one
    ParameterError naming the file."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    path = Path(path)
    if path.is_dir():
        raise ParameterError(f"{path}: is a folder, not a TOML file")
    if path.exists() and not path.is_file():   # /dev/zero, a pipe: reading never ends
        raise ParameterError(f"{path}: not a regular file")
    if path.is_file() and path.stat().st_size > 64 << 20:
        raise ParameterError(f"{path}: {path.stat().st_size >> 20} MiB, larger than any input "
                             "file (64 MiB at most)")
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ParameterError(f"{path}: no such file") from None
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read: {exc.strerror or type(exc).__name__}") \
            from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{path}: not UTF-8 text (byte {exc.start}); save it as UTF-8") \
            from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ParameterError(f"{path}: not valid TOML: nested too deeply") from None


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


#: The container shapes :func:`expect_shape` checks, with the article of their name.
_SHAPES = {"table": ("a table", dict), "list": ("a list", (list, tuple)),
           "array of tables": ("an array of tables", list)}


def key_path(key, where: str = "") -> str:
    """The key path of ``key`` inside the table ``where``, as a user reads it.

    ``where`` is how the readers name a table in their messages (``[defaults]``,
    ``[[tendon]] #2``, ``the top-level table``: a name starting with "the" is the whole
    file); the path drops the TOML brackets:
    ``key_path("law", "[stiffness]") == "stiffness.law"``, ``key_path("joint") == "joint"``.

    Examples
    --------
    >>> key_path("radius_mm", "[[tendon]] #2")
    'tendon #2.radius_mm'
    >>> key_path("stiffness", "the top-level table")
    'stiffness'
    """
    where = str(where).strip()
    if where == "" or where.startswith("the "):     # "the top-level table", "the file"
        return str(key)
    return f"{where.replace('[', '').replace(']', '')}.{key}"


def expect_shape(value, shape: str, path: str, source: str, *, error=ParameterError):
    """Refuse ``value`` unless it has ``shape`` ("table", "list" or "array of tables").

    The one shape check of every reader: it runs before any value is looked at, and the
    message names the file and the key path, ``g.toml: joint: expected a table, got 5``.
    The items of an array of tables are checked too (``tendon #2: expected a table``).

    Parameters
    ----------
    value : object
        What the parser gave for the key.
    shape : {"table", "list", "array of tables"}
    path : str
        The key path (:func:`key_path`), or a table's name for the whole file.
    source : str
        The file (or ``"<dict>"``).
    error : type
        The ModtenError subclass raised (ParameterError; DataError for data files).

    Returns
    -------
    object
        ``value``, unchanged.

    Examples
    --------
    >>> expect_shape(5, "table", "joint", "g.toml")
    Traceback (most recent call last):
    ...
    modten_design.errors.ParameterError: g.toml: joint: expected a table, got 5
    """
    name, kind = _SHAPES[shape]
    if isinstance(value, bool) or not isinstance(value, kind):
        got = _show(value) if not isinstance(value, (dict, list, tuple)) else \
            f"{_SHAPE_OF.get(type(value), type(value).__name__)} {_show(value)}"
        raise error(f"{source}: {path}: expected {name}, got {got}")
    if shape == "array of tables":
        for i, item in enumerate(value, 1):
            if not isinstance(item, dict):
                raise error(f"{source}: {path} #{i}: expected a table, got {_show(item)}")
    return value


def check_shapes(table: dict, shapes: dict, where: str, source: str, *,
                 error=ParameterError) -> None:
    """:func:`expect_shape` for every key of ``shapes`` (key -> shape) that ``table`` holds.

    A reader declares the shape of each of its container keys once (``{"tendon": "array of
    tables", "gravity": "list", ...}``) and calls this before it reads a value, so that a
    new key only needs its line in that map.
    """
    expect_shape(table, "table", key_path("", where).rstrip(".") or "the file", source,
                 error=error)
    for key, shape in shapes.items():
        if key in table:
            expect_shape(table[key], shape, key_path(key, where), source, error=error)


_SHAPE_OF = {dict: "a table", list: "a list", tuple: "a list"}


def check_keys(table, allowed, where: str, source: str) -> None:
    """Refuse a table that is not a table, or that holds a key outside ``allowed``."""
    expect_shape(table, "table", key_path("", where).rstrip(".") or "the file", source)
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParameterError(f"{source}: unknown key {_show(key)} in {where}{hint}; "
                                 f"allowed: {', '.join(sorted(allowed))}")


def number(value, key: str, where: str, source: str, *, positive=False, nonneg=False,
           lo=None, hi=None, why: str = "", max_magnitude: float = MAX_MAGNITUDE) -> float:
    """A finite number (not a bool, not a string), optionally > 0, ≥ 0 or within [lo, hi].

    ``why`` is added to a range message (the reason of the bound).
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        hint = " (write it without quotes)" if isinstance(value, str) and _numeric(value) \
            else ""
        raise ParameterError(f"{source}: {key} in {where} must be a number, got "
                             f"{_show(value)}{hint}")
    try:
        v = float(value)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v):
        raise ParameterError(f"{source}: {key} in {where} must be finite, got {_show(value)}")
    if positive and not v > 0:
        raise ParameterError(f"{source}: {key} in {where} must be > 0, got {_show(value)}")
    if nonneg and v < 0:
        raise ParameterError(f"{source}: {key} in {where} must be >= 0, got {_show(value)}")
    reason = f" ({why})" if why else ""
    if lo is not None and v < lo:
        raise ParameterError(f"{source}: {key} in {where} must be >= {lo:g}{reason}, got {v:g}")
    if hi is not None and v > hi:
        raise ParameterError(f"{source}: {key} in {where} must be <= {hi:g}{reason}, got {v:g}")
    if abs(v) > max_magnitude:
        raise ParameterError(f"{source}: {key} in {where} is {v:g}, beyond any plausible value "
                             f"(|value| <= {max_magnitude:g})")
    return v


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def numbers(value, key: str, where: str, source: str, n: int = 3, **checks) -> list[float]:
    """A list of ``n`` finite numbers (each checked as :func:`number`)."""
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ParameterError(f"{source}: {key} in {where} must be a list of {n} numbers, got "
                             f"{_show(value)}")
    return [number(v, key, where, source, **checks) for v in value]


def number_list(value, key: str, where: str, source: str, *, min_len: int = 1,
                max_len: int | None = None, **checks) -> list[float]:
    """A list of finite numbers, at least ``min_len`` and at most ``max_len`` long."""
    if not isinstance(value, (list, tuple)):
        raise ParameterError(f"{source}: {key} in {where} must be a list of numbers, got "
                             f"{_show(value)}")
    if len(value) < min_len:
        raise ParameterError(f"{source}: {key} in {where} needs at least {min_len} "
                             f"number(s), got {len(value)}")
    if max_len is not None and len(value) > max_len:
        raise ParameterError(f"{source}: {key} in {where} may hold at most {max_len} numbers, "
                             f"got {len(value)}")
    return [number(v, key, where, source, **checks) for v in value]


def integer(value, key: str, where: str, source: str, *, lo=None, hi=None,
            why: str = "") -> int:
    """An integer (not a bool, not a float, not a string) within [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(f"{source}: {key} in {where} must be an integer, got "
                             f"{_show(value)}")
    reason = f" ({why})" if why else ""
    if lo is not None and value < lo:
        raise ParameterError(f"{source}: {key} in {where} must be >= {lo}{reason}, got {value}")
    if hi is not None and value > hi:
        raise ParameterError(f"{source}: {key} in {where} must be <= {hi}{reason}, got {value}")
    return value


def string(value, key: str, where: str, source: str, *, choices=None,
           nonempty: bool = False, printable: bool = False) -> str:
    """A string, optionally one of ``choices``, non-empty, or free of control characters."""
    if not isinstance(value, str):
        raise ParameterError(f"{source}: {key} in {where} must be a string, got {_show(value)}")
    if nonempty and not value.strip():
        raise ParameterError(f"{source}: {key} in {where} must be a non-empty string")
    if printable:
        bad = next((c for c in value if unicodedata.category(c)[0] == "C"), None)
        if bad is not None:
            raise ParameterError(f"{source}: {key} in {where} holds the control character "
                                 f"{bad!r}; use printable characters")
    if choices is not None and value not in choices:
        raise ParameterError(f"{source}: {key} in {where} must be one of "
                             f"{', '.join(map(repr, choices))}, got {_show(value)}")
    return value


def boolean(value, key: str, where: str, source: str) -> bool:
    """true or false (not 0/1, not a string)."""
    if not isinstance(value, bool):
        raise ParameterError(f"{source}: {key} in {where} must be true or false, got "
                             f"{_show(value)}")
    return value


def table(value, key: str, where: str, source: str) -> dict:
    """A table (``[key]`` or ``key = {...}``), not a scalar or a list."""
    return expect_shape(value, "table", key_path(key, where), source)


def tables(value, key: str, where: str, source: str, *, max_len: int | None = None) -> list:
    """An array of tables (``[[key]]``): a list whose items are all tables."""
    expect_shape(value, "array of tables", key_path(key, where), source)
    if max_len is not None and len(value) > max_len:
        raise ParameterError(f"{source}: {key} in {where} has {len(value)} entries; at most "
                             f"{max_len} are allowed")
    return value
