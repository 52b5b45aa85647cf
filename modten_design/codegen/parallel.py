"""Compiled evaluations over the rows of a batch on several cores, in threads.

A call into a compiled library through ctypes releases the interpreter lock, so threads
run the C of a batch in parallel; each thread works on its own rows with an evaluator of
its own (the evaluators' ``private()`` twins own their buffers).  Machinery only.
"""
from __future__ import annotations

import os
import threading

__all__ = ["available_cores", "thread_count", "split", "run_parts"]

_POOL = None
_POOL_LOCK = threading.Lock()
#: Rows a thread gets at least (handing a part to the pool costs ~50 µs, a row ~10 µs).
MIN_ROWS_PER_THREAD = 16


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS tells it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def thread_count(threads, rows) -> int:
    """Threads for ``rows`` rows: ``threads`` (None: the available cores, at most 8),
    fewer where a thread would get under :data:`MIN_ROWS_PER_THREAD` rows."""
    if threads is None:
        threads = min(8, available_cores())
    return max(1, min(int(threads), rows // MIN_ROWS_PER_THREAD))


def split(rows, parts):
    """``parts`` contiguous (start, stop) ranges covering ``range(rows)``."""
    edges = [rows * k // parts for k in range(parts + 1)]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def _pool():
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            from concurrent.futures import ThreadPoolExecutor
            _POOL = ThreadPoolExecutor(max_workers=min(8, available_cores()),
                                       thread_name_prefix="modten-batch")
        return _POOL


def run_parts(work, ranges):
    """``work(k, start, stop)`` for every range, the first in this thread and the others in
    the shared pool; returns the results in order (an exception is raised after every part
    has finished, so no part is left writing into the caller's arrays)."""
    if len(ranges) == 1:
        return [work(0, *ranges[0])]
    pool = _pool()
    futures = [pool.submit(work, k, a, b) for k, (a, b) in enumerate(ranges) if k]
    first_exc = None
    try:
        out = [work(0, *ranges[0])]
    except BaseException as exc:        # noqa: BLE001  re-raised once the others are done
        out, first_exc = [None], exc
    for f in futures:
        try:
            out.append(f.result())
        except BaseException as exc:    # noqa: BLE001
            out.append(None)
            first_exc = first_exc or exc
    if first_exc is not None:
        raise first_exc
    return out
