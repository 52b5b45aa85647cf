"""Helpers shared by the CLI subcommands: JSON output, ``NAME=VALUE`` options, safe writes."""
from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
from pathlib import Path

from ..errors import ParameterError

__all__ = ["print_json", "parse_assignments", "parse_vector", "atomic_write",
           "check_writable", "RawDefaultsFormatter"]


class RawDefaultsFormatter(argparse.RawDescriptionHelpFormatter,
                           argparse.ArgumentDefaultsHelpFormatter):
    """Keeps the example block of an epilog as written and shows defaults."""


def _clean(obj):
    """Make numpy scalars/arrays JSON-serialisable; NaN/inf become null."""
    import numpy as np
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def print_json(obj) -> None:
    """Print ``obj`` as JSON on stdout (numpy values converted, non-finite as null)."""
    print(json.dumps(_clean(obj), indent=2))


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
            raise ParameterError(f"{option} {name}: value must be a number, got {value!r}") from None
        if not math.isfinite(number):
            raise ParameterError(f"{option} {name}: value must be finite, got {value!r}")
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
    return values


def check_writable(path, force: bool = False) -> Path:
    """Refuse to overwrite an existing file unless ``force``; return the path."""
    path = Path(path)
    if path.exists() and not force:
        raise FileExistsError(f"{path} exists")
    return path


def atomic_write(path, data: bytes | str, *, force: bool = False) -> Path:
    """Write ``data`` to ``path`` through a temporary file and a rename.

    A reader never sees a half-written file, and an existing file is kept unless ``force``.
    """
    path = check_writable(path, force)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, mode) as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
