"""A structure's casadi Functions kept on disk across processes.

Building the symbolic model of a large structure is most of its first solve in a new
process: a 100-module robot with four tendons takes ~1.7 s for the model and the solver's
chain system on the 2-core benchmark machine, while loading both back from casadi's
serialisation takes ~0.17 s (10 modules: ~0.2 s against ~0.02 s).  :func:`stored_function`
keys a Function by everything it depends on: the structure (:class:`~.model.ModelSpec`),
what is built from it, the casadi version and a digest of this package's source, so a
changed formula never loads an old Function.  The files live in the compiled-model cache
folder (``$MODTEN_CODEGEN_DIR``), private to the user; ``MODTEN_STORE_MODELS=0`` turns the
store off.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["stored_function", "source_digest", "enabled"]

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


def stored_function(spec, what, build):
    """The casadi Function ``build()`` makes for structure ``spec`` (``what``: a tuple of
    plain values naming it), from the disk store when an earlier process made it."""
    if not enabled():
        return build()
    try:
        digest = source_digest()
    except OSError:                 # sources not readable (a frozen install): no store
        return build()
    from ..codegen import auto, cached_function
    return cached_function(("physics.Model", digest, spec, what), build,
                           cache_dir=auto.registry.cache_dir)
