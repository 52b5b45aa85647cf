"""Writing results: never a half-written file, never an overwrite without asking.

Files are written to a temporary name in the target folder and renamed at the end, with the
permissions the user's umask gives any new file.

One command is one output transaction (:class:`OutputPlan`)::

    with OutputPlan(force=args.force) as plan:
        plan.declare(args.output, "-o")        # every path checked before the work starts
        law = fit(...)                         # the work
        law.save(args.output)                  # staged: a hidden temporary file
    # leaving the block renames every staged file into place (manifests last); an error or
    # an interrupt removes them instead: nothing is half-written.

While a plan is active, :func:`atomic_write` (and so every writer of the package) stages
into it.  A folder of results that must be whole carries a manifest written last
(:meth:`OutputPlan.write_manifest`); :func:`verify_manifest` refuses a folder whose manifest
is missing or disagrees with its files.
"""
from __future__ import annotations

import contextvars
import json
import math
import os
from pathlib import Path

from .errors import DataError, OutputError, OutputExistsError

__all__ = ["atomic_write", "check_writable", "json_safe", "OutputPlan", "current_plan",
           "write_manifest_data", "verify_manifest", "read_text", "load_json",
           "MANIFEST_KIND", "MAX_INPUT_BYTES"]

#: Largest input text file read (robot, task, law, tables): far beyond any real one.
MAX_INPUT_BYTES = 256 << 20

#: The ``kind`` of a manifest file written by :meth:`OutputPlan.write_manifest`.
MANIFEST_KIND = "modten_design output manifest"

_ACTIVE: contextvars.ContextVar = contextvars.ContextVar("modten_output_plan", default=None)


def json_safe(obj):
    """Make numpy scalars/arrays JSON-serialisable; NaN/inf become null."""
    import numpy as np
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


# =========================================================================== checks
def _label(path, option) -> str:
    return f"{option} {path}" if option else str(path)


def _check_path(path, force: bool, option=None) -> Path:
    """Refuse an output that cannot be written: empty name, a folder, an existing file
    without ``force``, a parent that is a file or a folder that cannot be written."""
    if isinstance(path, bool) or not isinstance(path, (str, os.PathLike)):
        raise OutputError(f"{option or 'output path'} must be a file name, got {path!r}")
    if str(path) == "" or "\0" in str(path):
        raise OutputError(f"{option or 'output path'} must be a file name, got {str(path)!r}")
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{_label(path, option)} is a folder, not a file")
    if path.exists() and not path.is_file():
        # a device, pipe or socket (-o /dev/null): renaming over it would replace it
        raise OutputError(f"{_label(path, option)} is not a regular file; give a file name")
    if (path.exists() or path.is_symlink()) and not force:
        raise OutputExistsError(f"{_label(path, option)} exists (use --force to overwrite)")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{_label(path, option)}: cannot overwrite (permission denied)")
    _check_folder(path.parent, option, path)
    return path


def _check_folder(folder: Path, option, target) -> None:
    """The nearest existing ancestor must be a folder we may write (missing ones are made)."""
    probe = Path(folder) if str(folder) else Path(".")
    while not probe.exists():
        if probe.is_symlink():
            raise OutputError(f"{_label(target, option)}: {probe} is a broken link")
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise OutputError(f"{_label(target, option)}: {probe} is a file, not a folder")
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"{_label(target, option)}: cannot write in the folder {probe} "
                          "(permission denied)")


def check_writable(path, force: bool = False, option: str | None = None) -> Path:
    """Check that ``path`` can be written (see :meth:`OutputPlan.declare`); return it.

    Inside an active :class:`OutputPlan` the path is also declared there, so that two
    options naming one file are refused before the work starts.
    """
    plan = _ACTIVE.get()
    if plan is not None:
        return plan.declare(path, option, force=force)
    return _check_path(path, force, option)


# =========================================================================== writing
def _umask() -> int:
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _stage(path: Path, data) -> str:
    """Write ``data`` to a hidden temporary file beside ``path``; return its name."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    import tempfile             # here: a command's --help need not load it
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        # mkstemp makes the file private (0600); give it the mode any new file would get
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        _unlink(tmp)
        raise
    return tmp


def _unlink(name) -> None:
    try:
        os.unlink(name)
    except FileNotFoundError:
        pass


def _make_parents(folder: Path) -> list:
    """mkdir -p, returning the folders it made (deepest last)."""
    made = []
    missing = []
    probe = folder
    while not probe.exists():
        missing.append(probe)
        if probe.parent == probe:
            break
        probe = probe.parent
    for f in reversed(missing):
        f.mkdir(exist_ok=True)
        made.append(f)
    return made


def _os_error(exc: OSError, path) -> OutputError:
    reason = exc.strerror or type(exc).__name__
    return OutputError(f"cannot write {path}: {reason}")


def atomic_write(path, data: bytes | str, *, force: bool = False) -> Path:
    """Write ``data`` to ``path`` through a temporary file and a rename.

    A reader never sees a half-written file, and an existing file is kept unless ``force``.
    Inside an active :class:`OutputPlan` the file is staged and renamed into place when the
    plan commits.
    """
    plan = _ACTIVE.get()
    if plan is not None:
        return plan.write(path, data, force=force)
    path = _check_path(path, force)
    made = []
    try:
        made = _make_parents(path.parent)
        tmp = _stage(path, data)
        try:
            os.replace(tmp, path)
        except BaseException:
            _unlink(tmp)
            raise
    except OSError as exc:
        _remove_folders(made)
        raise _os_error(exc, path) from None
    except BaseException:
        _remove_folders(made)
        raise
    return path


def _remove_folders(folders) -> None:
    for f in reversed(list(folders)):
        try:
            f.rmdir()
        except OSError:
            pass


def _digest(data: bytes) -> str:
    import hashlib
    return hashlib.sha256(data).hexdigest()


# =========================================================================== the plan
class OutputPlan:
    """The outputs of one command: declared and checked first, written together at the end.

    Parameters
    ----------
    force : bool
        Overwrite existing files (the command's ``--force``).

    Use it as a context manager.  On a clean exit every staged file is renamed into place
    (manifests last, with SIGINT/SIGTERM held back so that the renames are not split); on
    an exception, or when an interrupt was caught and swallowed by a library in between
    (:func:`modten_design.interrupts.raise_if_interrupted`), the staged files and the
    folders the plan made are removed and nothing changes on disk.
    """

    def __init__(self, *, force: bool = False):
        self.force = bool(force)
        self._declared: dict = {}      # resolved path -> (path, option)
        self._staged: dict = {}        # resolved path -> (path, tmp name, digest, size)
        self._manifests: list = []     # resolved paths written last
        self._made: list = []          # folders created for staged files
        self._token = None
        self.committed: list = []

    # ------------------------------------------------------------------ context
    def __enter__(self):
        self._token = _ACTIVE.set(self)
        return self

    def __exit__(self, exc_type, exc, tb):
        _ACTIVE.reset(self._token)
        if exc_type is None:
            try:
                self.commit()
            except BaseException:
                self.rollback()
                raise
        else:
            self.rollback()
        return False

    @staticmethod
    def _key(path: Path) -> str:
        return os.path.normcase(os.path.abspath(path))

    # ------------------------------------------------------------------ declaring
    def declare(self, path, option: str | None = None, *, force: bool | None = None) -> Path:
        """Check an output path now, before any work (see the module docstring).

        Refused (:class:`~modten_design.errors.OutputError` naming ``option`` and the
        path): an empty name, a folder, an existing file without ``force``, a parent that is
        a file or cannot be written, and one file named by two options.
        """
        force = self.force if force is None else bool(force)
        path = _check_path(path, force, option)
        key = self._key(path)
        if key in self._declared:
            first = self._declared[key][1]
            if option is not None and first is not None and first != option:
                raise OutputError(f"{first} and {option} name the same file {path}: give "
                                  "each output its own file")
            if first is None and option is not None:
                self._declared[key] = (path, option)
        else:
            self._declared[key] = (path, option)
        return path

    def declare_folder(self, folder, option: str | None = None) -> Path:
        """Check a folder that will receive outputs: not a file, and writable or makeable."""
        if isinstance(folder, bool) or not isinstance(folder, (str, os.PathLike)) or \
                str(folder) == "":
            raise OutputError(f"{option or 'output folder'} must be a folder name, got "
                              f"{folder!r}")
        folder = Path(folder)
        if folder.exists() and not folder.is_dir():
            raise OutputError(f"{_label(folder, option)} is a file, not a folder")
        _check_folder(folder, option, folder)
        return folder

    # ------------------------------------------------------------------ staging
    def write(self, path, data, *, force: bool | None = None) -> Path:
        """Stage ``data`` for ``path`` (renamed into place at commit); return ``path``."""
        force = self.force if force is None else bool(force) or self.force
        path = Path(path)
        key = self._key(path)
        if key in self._staged:
            raise OutputError(f"{path} would be written twice by this command: give each "
                              "output its own file")
        if key in self._declared:
            declared_path, option = self._declared[key]
            _check_path(path, force, option)
        else:
            _check_path(path, force)
        if isinstance(data, str):
            data = data.encode("utf-8")
        try:
            self._made += _make_parents(path.parent)
            tmp = _stage(path, data)
        except OSError as exc:
            raise _os_error(exc, path) from None
        self._staged[key] = (path, tmp, _digest(data), len(data), force)
        return path

    def write_manifest(self, path, info: dict | None = None, *, force: bool | None = None
                       ) -> Path:
        """Stage a manifest written after every other file: ``info`` plus ``files``, the
        name, size and SHA-256 of every staged file in the manifest's folder (and below)."""
        path = Path(path)
        self._manifests.append(self._key(path))
        folder = Path(os.path.abspath(path)).parent
        files = {}
        for key, (p, _tmp, digest, size, _f) in sorted(self._staged.items()):
            full = Path(os.path.abspath(p))
            try:
                rel = full.relative_to(folder)
            except ValueError:
                continue
            files[rel.as_posix()] = {"bytes": size, "sha256": digest}
        data = write_manifest_data(files, info)
        try:
            return self.write(path, data, force=force)
        except BaseException:
            self._manifests.pop()
            raise

    def staged(self) -> list:
        """The final paths staged so far, in order."""
        return [v[0] for v in self._staged.values()]

    # ------------------------------------------------------------------ ending
    def commit(self) -> list:
        """Rename every staged file into place (manifests last); return their paths."""
        from .interrupts import held_signals, raise_if_interrupted

        raise_if_interrupted()
        order = [k for k in self._staged if k not in self._manifests] + \
            [k for k in self._staged if k in self._manifests]
        with held_signals():
            # a file that appeared since it was checked is not overwritten without force
            for key in order:
                path, _tmp, _d, _s, force = self._staged[key]
                if not force and (path.exists() or path.is_symlink()):
                    raise OutputExistsError(f"{path} appeared while the command ran; nothing "
                                            "written (use --force to overwrite)")
            done = []
            for key in order:
                path, tmp, *_ = self._staged[key]
                try:
                    os.replace(tmp, path)
                except OSError as exc:
                    raise _os_error(exc, path) from None
                done.append(key)
                self.committed.append(path)
            for key in done:
                del self._staged[key]
            self._made = []
        return list(self.committed)

    def rollback(self) -> None:
        """Remove every staged temporary file and the folders made for them."""
        from .interrupts import held_signals

        with held_signals():
            for path, tmp, *_ in self._staged.values():
                _unlink(tmp)
            self._staged.clear()
            _remove_folders(self._made)
            self._made = []


def current_plan() -> OutputPlan | None:
    """The active :class:`OutputPlan`, or None."""
    return _ACTIVE.get()


# =========================================================================== manifests
def write_manifest_data(files: dict, info: dict | None = None) -> str:
    """The JSON text of a manifest listing ``files`` (name -> {bytes, sha256})."""
    body = {"kind": MANIFEST_KIND, "version": 1}
    body.update(json_safe(dict(info or {})))
    body["files"] = files
    return json.dumps(body, indent=2) + "\n"


def verify_manifest(path, *, what: str = "results folder") -> dict:
    """Check that a folder's manifest exists and agrees with its files; return it.

    Raises
    ------
    DataError
        The manifest is missing (the folder was not written to the end), unreadable, or a
        file it lists is missing or differs (size or SHA-256) from what was written.
    """
    path = Path(path)
    folder = path.parent
    if not path.is_file():
        raise DataError(f"the {what} {folder} is incomplete: its manifest {path.name} is "
                        "missing (the command that wrote it did not finish); write it again")
    data = load_json(path, what="manifest")
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, dict):
        raise DataError("not a manifest: no 'files' table", path=path)
    for name, entry in files.items():
        f = folder / name
        if not isinstance(entry, dict) or not f.is_file():
            raise DataError(f"the {what} {folder} is incomplete: {name} listed in "
                            f"{path.name} is missing")
        blob = f.read_bytes()
        if len(blob) != entry.get("bytes") or _digest(blob) != entry.get("sha256"):
            raise DataError(f"the {what} {folder} disagrees with its manifest: {name} "
                            f"changed since {path.name} was written")
    return data


# =========================================================================== reading
def read_text(path, what: str = "file") -> str:
    """The UTF-8 text of ``path`` (a BOM is dropped); one DataError naming the file for a
    missing, unreadable or non-UTF-8 file."""
    path = Path(path)
    if path.is_dir():
        raise DataError(f"this {what} is a folder, not a file", path=path)
    if not path.exists():
        raise DataError(f"{what} not found", path=path)
    if not path.is_file():      # /dev/zero, a pipe: reading would never end
        raise DataError(f"this {what} is not a regular file", path=path)
    if path.stat().st_size > MAX_INPUT_BYTES:
        raise DataError(f"this {what} is {path.stat().st_size / 2**20:.0f} MiB, larger than any "
                        f"input file ({MAX_INPUT_BYTES >> 20} MiB at most)", path=path)
    try:
        return path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataError(f"this {what} is not UTF-8 text (byte {exc.start})", path=path) \
            from None
    except OSError as exc:
        raise DataError(f"cannot read this {what}: {exc.strerror or type(exc).__name__}",
                        path=path) from None


def _no_constant(name):
    raise ValueError(f"{name} is not a number JSON allows")


def load_json(path, what: str = "JSON file"):
    """Parse a JSON file strictly: UTF-8, no NaN/Infinity, no number that overflows a float;
    errors are one DataError naming the file (and the line)."""
    text = read_text(path, what)

    def finite_float(s):
        v = float(s)
        if not math.isfinite(v):
            raise ValueError(f"{s} overflows a float")
        return v
    try:
        return json.loads(text, parse_constant=_no_constant, parse_float=finite_float)
    except json.JSONDecodeError as exc:
        raise DataError(f"not valid JSON ({exc.msg})", path=path, line=exc.lineno) from None
    except (ValueError, RecursionError) as exc:
        raise DataError(f"not valid JSON ({exc})", path=Path(path)) from None
