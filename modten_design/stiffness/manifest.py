"""The manifest of an FE sweep folder: which tables one complete sweep wrote.

A sweep (``modten fea sweep``, :func:`modten_design.fea.sweep`) is written as one
transaction: first the marker ``.sweep-in-progress``, then every table (each atomically),
then ``sweep.json`` LAST, listing every table with its size and SHA-256, then the marker is
removed.  A folder is therefore *a sweep* when it holds the marker or a ``sweep.json``, and a
sweep is readable only when it is complete: no marker, and a ``sweep.json`` whose tables are
exactly the folder's tables, byte for byte.  A folder with neither (tables made by hand or
exported from an FE tool) is read as it is.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..errors import DataError
from ..tomlfile import check_shapes

__all__ = ["MANIFEST", "MARKER", "MANIFEST_FORMAT", "table_entry", "check_sweep_folder"]

MANIFEST = "sweep.json"
MARKER = ".sweep-in-progress"
MANIFEST_FORMAT = "modten-fea-sweep/2"

#: The shape of the manifest's lists, checked before their entries are read.
_SHAPES = {"tables": "array of tables", "necks": "array of tables",
           "failed": "array of tables"}


def table_entry(path, data: bytes | str | None = None) -> dict:
    """``{"file", "bytes", "sha256"}`` of one table (of ``data``, or the file's bytes)."""
    p = Path(path)
    if data is None:
        data = p.read_bytes()
    elif isinstance(data, str):
        data = data.encode("utf-8")
    return {"file": p.name, "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def check_sweep_folder(folder, tables) -> None:
    """Refuse an incomplete sweep folder (see the module docstring).

    Parameters
    ----------
    folder : Path
    tables : list of Path
        The table files found directly in ``folder``.

    Raises
    ------
    DataError
        The folder holds the in-progress marker, or its ``sweep.json`` is unreadable, lists
        a table that is missing or differs, or misses a table of the folder.
    """
    folder = Path(folder)
    hint = "rerun the sweep (modten fea sweep ... --force) or use the tables one by one"
    if (folder / MARKER).exists():
        raise DataError(f"the folder is an incomplete FE sweep ({MARKER} is there: a sweep "
                        f"is running or stopped before it finished); {hint}", path=folder)
    mpath = folder / MANIFEST
    if not mpath.exists():
        return
    try:
        manifest = json.loads(mpath.read_text())
        if not isinstance(manifest, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError, RecursionError) as exc:
        raise DataError(f"the folder is an incomplete FE sweep: {MANIFEST} cannot be read "
                        f"({exc}); {hint}", path=folder) from None
    check_shapes(manifest, _SHAPES, "the file", str(mpath), error=DataError)
    failed = manifest.get("failed") or []
    if failed:
        raise DataError(f"the folder is an incomplete FE sweep: {MANIFEST} lists failed "
                        f"necks ({', '.join(str(f.get('neck_mm')) for f in failed)}); {hint}",
                        path=folder)
    found = {p.name for p in tables}
    if "tables" in manifest:             # format 2: every table with its size and hash
        listed = {}
        for e in manifest["tables"]:
            if not (isinstance(e, dict) and isinstance(e.get("file"), str)):
                raise DataError(f"the folder is an incomplete FE sweep: a bad 'tables' entry "
                                f"in {MANIFEST}: {e!r}; {hint}", path=folder)
            listed[e["file"]] = e
        for name, e in listed.items():
            p = folder / name
            if not p.is_file():
                raise DataError(f"the folder is an incomplete FE sweep: {name}, listed in "
                                f"{MANIFEST}, is missing; {hint}", path=folder)
            now = table_entry(p)
            if now["bytes"] != e.get("bytes") or now["sha256"] != e.get("sha256"):
                raise DataError(f"the folder is an incomplete FE sweep: {name} differs from "
                                f"the one {MANIFEST} lists (size or SHA-256); {hint}",
                                path=folder)
    else:                                # format 1 (older sweeps): the necks' files only
        listed = {r.get("file"): r for r in manifest.get("necks", [])}
        for name in listed:
            if not (folder / str(name)).is_file():
                raise DataError(f"the folder is an incomplete FE sweep: {name}, listed in "
                                f"{MANIFEST}, is missing; {hint}", path=folder)
    extra = sorted(found - set(listed))
    if extra:
        raise DataError(f"the folder is an incomplete FE sweep: {', '.join(extra)} "
                        f"{'is' if len(extra) == 1 else 'are'} not in {MANIFEST} (written "
                        f"after the sweep, or left from another one); {hint}", path=folder)
