"""Compiled evaluations over the rows of a batch on several cores, in threads.

A call into a compiled library through ctypes releases the interpreter lock, so threads
run the C of a batch in parallel; each thread works on its own rows with an evaluator of
its own (the evaluators' ``private()`` twins own their buffers).  Machinery only.
"""
from __future__ import annotations

import os
import threading

__all__ = ["available_cores", "thread_count", "split", "run_parts", "thread_twin"]

_POOL = None
_POOL_LOCK = threading.Lock()
_LOCAL = threading.local()          # per thread: id(evaluator) -> (evaluator, its twin)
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


def thread_twin(evaluator):
    """This thread's twin of ``evaluator`` (``evaluator.private()``: buffers of its own),
    made once per thread and evaluator and kept while the evaluator lives."""
    twins = getattr(_LOCAL, "twins", None)
    if twins is None:
        twins = _LOCAL.twins = {}
    hit = twins.get(id(evaluator))
    if hit is None or hit[0] is not evaluator:
        if len(twins) > 256:            # evaluators come and go with their structures
            twins.clear()
        hit = twins[id(evaluator)] = (evaluator, evaluator.private())
    return hit[1]


def _pool():
    """The shared thread pool of this process (a forked child gets a pool of its own: the
    parent's threads do not exist in it, and work handed to their queue would never run)."""
    global _POOL
    with _POOL_LOCK:
        if _POOL is None or _POOL[0] != os.getpid():
            from concurrent.futures import ThreadPoolExecutor
            _POOL = (os.getpid(), ThreadPoolExecutor(max_workers=min(8, available_cores()),
                                                     thread_name_prefix="modten-batch"))
        return _POOL[1]


def run_parts(work, ranges, *, step=None):
    """``work(k, start, stop)`` for every range, the first in this thread and the others in
    the shared pool; returns the results in order.

    ``step``: each range is worked through in pieces of at most ``step`` rows (``work``
    called once per piece, results dropped), so that an interrupt (Ctrl-C arrives in the
    main thread, between two pieces) or an error in one part stops the others after their
    current piece.  An exception is raised after every part has stopped, so no part is
    left writing into the caller's arrays."""
    import threading
    stop = threading.Event()

    def run(k, a, b):
        if step is None:
            return work(k, a, b)
        try:
            for s in range(a, b, step):
                if stop.is_set():
                    return None
                work(k, s, min(b, s + step))
        except BaseException:
            stop.set()
            raise
        return None

    if len(ranges) == 1:
        return [run(0, *ranges[0])]
    pool = _pool()
    futures = [pool.submit(run, k, a, b) for k, (a, b) in enumerate(ranges) if k]
    first_exc = None
    try:
        out = [run(0, *ranges[0])]
    except BaseException as exc:        # noqa: BLE001  re-raised once the others are done
        stop.set()
        out, first_exc = [None], exc
    for f in futures:
        while True:
            try:
                out.append(f.result())
                break
            except BaseException as exc:    # noqa: BLE001  (an interrupt while waiting)
                stop.set()
                first_exc = first_exc or exc
                if f.done():
                    out.append(None)
                    break
    if first_exc is not None:
        raise first_exc
    return out


def run_queue(work, items, workers) -> None:
    """``work(k, item)`` for every item, taken in order by ``workers`` workers as each
    becomes free (worker 0 in this thread, the others in the shared pool; ``k``: the
    worker, for its own buffers): parts of unequal cost keep every core busy to the end.
    An interrupt or an error in one worker stops the others after their current item; it
    is raised once every worker has stopped."""
    import threading
    items = list(items)
    lock, stop = threading.Lock(), threading.Event()
    state = {"next": 0}

    def worker(k, a, b):
        try:
            while not stop.is_set():
                with lock:
                    i = state["next"]
                    if i >= len(items):
                        return
                    state["next"] = i + 1
                work(k, items[i])
        except BaseException:
            stop.set()
            raise

    n = max(1, min(int(workers), len(items)))
    if items:
        run_parts(worker, [(k, k + 1) for k in range(n)])

