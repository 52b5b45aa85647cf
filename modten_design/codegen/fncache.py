"""casadi Functions kept on disk across processes: :func:`cached_function`.

Building the symbolic model of a large structure is the slow part of its first solve (a
50-link rod with twist: ~1 s for the model and ~1.5 s for the solver's system on the 2-core
benchmark machine), while loading the same Function back from casadi's serialisation takes
~0.2 s.  A caller that can name what it builds (a key of plain values: the structure, a
version) gets the Function from the private disk cache when another process has built it.
Machinery only: the key's meaning is the caller's.
"""
from __future__ import annotations

import hashlib
import os

__all__ = ["cached_function", "function_path", "known_digest"]

#: id(Function) -> (Function, digest of its key) for the Functions cached_function returned:
#: what they compute is named by the key, so a compiled library of them can be found again
#: in a later process without hashing their C source (:mod:`.auto`)
_KNOWN: dict = {}


def known_digest(fn):
    """The digest of the key ``fn`` was made or loaded under by :func:`cached_function`, or
    None for a Function made otherwise."""
    hit = _KNOWN.get(id(fn))
    return hit[1] if hit is not None and hit[0] is fn else None


def function_path(key, cache_dir=None) -> str:
    """Where the Function of ``key`` (its ``repr`` is hashed with the casadi version) is
    kept: ``<cache_dir>/fn_<hash>.casadi``."""
    from .compiler import default_codegen_dir
    return os.path.join(cache_dir or default_codegen_dir(), f"fn_{_digest(key)}.casadi")


def _digest(key) -> str:
    import casadi as ca
    return hashlib.sha1(f"casadi {ca.__version__}\n{key!r}".encode()).hexdigest()[:20]


def cached_function(key, build, *, cache_dir=None, min_build_s=0.0):
    """The casadi Function ``build()`` makes, from the disk cache when it is there.

    ``key`` must determine the Function completely (plain values whose ``repr`` is stable:
    tuples, strings, numbers, frozen dataclasses of them).  A Function that took less than
    ``min_build_s`` seconds to build is not stored (loading it would not pay).  A cache
    entry that cannot be read is rebuilt and replaced; the folder must be private to the
    user (as the compiled libraries').
    """
    import time

    import casadi as ca

    from .compiler import check_cache_folder
    path = function_path(key, cache_dir)
    if os.path.exists(path):
        try:
            check_cache_folder(os.path.dirname(path))
            return _remember(ca.Function.load(path), path)
        except Exception:        # noqa: BLE001  unreadable or foreign: build it again
            pass
    t0 = time.perf_counter()
    fn = build()
    if time.perf_counter() - t0 >= min_build_s:
        folder = os.path.dirname(path)
        try:
            os.makedirs(folder, mode=0o700, exist_ok=True)
            check_cache_folder(folder)
            tmp = f"{path}.{os.getpid()}.tmp.casadi"
            try:
                fn.save(tmp)
                os.replace(tmp, path)
            finally:
                if os.path.exists(tmp):
                    os.remove(tmp)
        except OSError:
            pass                    # a cache that cannot be written is no error
    return _remember(fn, path)


def _remember(fn, path):
    _KNOWN[id(fn)] = (fn, os.path.basename(path)[3:-7])      # fn_<digest>.casadi
    return fn
