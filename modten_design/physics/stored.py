"""A structure's casadi Functions kept on disk across processes.

Building the symbolic model of a large structure is most of its first solve in a new
process: a 100-module robot with four tendons takes ~1.7 s for the model and the solver's
chain system on the 2-core benchmark machine, while loading both back from casadi's
serialisation takes ~0.17 s (10 modules: ~0.2 s against ~0.02 s).  :func:`stored_function`
keys a Function by everything it depends on: the structure (:class:`~.model.ModelSpec`),
what is built from it, the casadi version and a digest of this package's source, so a
changed formula never loads an old Function.  The files live in a folder per source
version inside the compiled-model cache folder (``$MODTEN_CODEGEN_DIR``), private to the
user, and only the last few versions are kept; ``MODTEN_STORE_MODELS=0`` turns the store
off.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["stored_function", "source_digest", "enabled", "store_folder", "KEEP_VERSIONS"]

_DIGEST = []


def source_digest() -> str:
    """A digest of the physics package's source files (the formulas the Functions hold)."""
    if not _DIGEST:
        h = hashlib.sha1()
        for path in sorted(Path(__file__).parent.glob("*.py")):
            h.update(path.name.encode())
            h.update(path.read_bytes())
        _DIGEST.append(h.hexdigest()[:16])
    return _DIGEST[0]


def enabled() -> bool:
    """The store is on unless ``$MODTEN_STORE_MODELS`` is ``0``."""
    return os.environ.get("MODTEN_STORE_MODELS", "1").strip() != "0"


#: Stores of other source versions kept beside this one (the most recently used): a
#: developer's edits, or two installed versions, each leave one (a test run stores ~120 MB).
KEEP_VERSIONS = 3
_PRUNED = set()


def store_folder(digest) -> str:
    """This source version's folder, ``<library folder>/models-<digest>``; the first call in
    a process marks it used and removes the stores of all but the :data:`KEEP_VERSIONS`
    most recently used other versions (a cache: what is removed is built again if asked)."""
    import shutil

    from ..codegen import auto, default_codegen_dir
    base = Path(auto.registry.cache_dir or default_codegen_dir())
    folder = base / f"models-{digest}"
    if str(folder) not in _PRUNED:
        _PRUNED.add(str(folder))
        try:
            base.mkdir(mode=0o700, parents=True, exist_ok=True)
            folder.mkdir(mode=0o700, exist_ok=True)
            os.utime(folder)
            others = sorted((p for p in base.glob("models-*") if p != folder and p.is_dir()),
                            key=lambda p: p.stat().st_mtime, reverse=True)
            for old in others[KEEP_VERSIONS:]:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass                    # a store that cannot be kept tidy is no error
    return str(folder)


def stored_function(spec, what, build):
    """The casadi Function ``build()`` makes for structure ``spec`` (``what``: a tuple of
    plain values naming it), from the disk store when an earlier process made it."""
    if not enabled():
        return build()
    try:
        digest = source_digest()
    except OSError:                 # sources not readable (a frozen install): no store
        return build()
    from ..codegen import cached_function
    return cached_function(("physics.Model", digest, spec, what), build,
                           cache_dir=store_folder(digest))
