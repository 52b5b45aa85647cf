"""The exception hierarchy of modten_design.

Every error the library raises on purpose is a :class:`ModtenError`, and each also subclasses
the matching builtin so that ``except ValueError`` keeps working for callers who do not know
this package.  The CLI turns any ``ModtenError`` into one line on stderr and exit status 2.
"""
from __future__ import annotations

__all__ = [
    "ModtenError",
    "ParameterError",
    "DataError",
    "GeometryError",
    "ConvergenceError",
    "OutputError",
    "OutputExistsError",
    "DependencyError",
]


class ModtenError(Exception):
    """Base class of all errors raised by modten_design."""


class ParameterError(ModtenError, ValueError):
    """An argument or a key of an input file has a wrong value, type or name."""


class DataError(ModtenError, ValueError):
    """A data file cannot be read: the message names the file, and the line or column."""

    def __init__(self, message: str, *, path=None, line: int | None = None,
                 column: str | None = None):
        where = []
        if path is not None:
            where.append(str(path))
        if line is not None:
            where.append(f"line {line}")
        if column is not None:
            where.append(f"column {column!r}")
        prefix = (", ".join(where) + ": ") if where else ""
        super().__init__(prefix + message)
        self.path = path
        self.line = line
        self.column = column


class GeometryError(ModtenError, ValueError):
    """A geometry cannot be built or printed (neck wider than the ends, wall too thin, ...)."""


class ConvergenceError(ModtenError, RuntimeError):
    """A solver did not converge; ``residual`` holds the residual norm it reached."""

    def __init__(self, message: str, *, residual: float | None = None, **info):
        if residual is not None and "residual" not in message:
            message = f"{message} (residual {residual:.3e})"
        super().__init__(message)
        self.residual = residual
        self.info = info


class OutputError(ModtenError, OSError):
    """An output cannot be written: a folder where a file belongs, a missing or read-only
    folder, two outputs naming one file.  Raised before the work starts where possible."""


class OutputExistsError(OutputError, FileExistsError):
    """An output file exists and overwriting it was not asked for (``force`` / ``--force``)."""


class DependencyError(ModtenError, ImportError):
    """A package modten_design needs is missing or of a release outside the supported range;
    the message names the package, the version found, the range and the command that installs
    a supported one."""
