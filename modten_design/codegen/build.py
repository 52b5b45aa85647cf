"""The background build of ``compiled="auto"``: ``python -m modten_design.codegen.build
--cache-dir DIR FN.casadi ...`` compiles saved casadi Functions into the disk cache at the
lowest priority and prints one JSON line, ``{"status": "ok", "libraries": [...]}`` (or
``"no compiler"``, ``"too large"``, ``"failed"`` with a ``message``).

The parent keeps this process's stdin open; when it closes (the parent exited, was
interrupted or killed) the compiler's process group is killed, the temporary files are
removed and this process exits.
"""
from __future__ import annotations

import argparse
import contextlib
import glob
import json
import os
import sys
import threading


def _cleanup(folder, inputs):
    """Stop the compiler runs and remove this process's temporary files and the inputs."""
    from .compiler import stop_compiler_runs
    stop_compiler_runs()
    tag = f".{os.getpid()}_"
    for path in [p for p in glob.glob(os.path.join(folder, "*.tmp.*")) if tag in p] + inputs:
        with contextlib.suppress(OSError):
            os.remove(path)


def _watch_parent(folder, inputs):
    """Block on stdin; at end of file the parent is gone: clean up and leave at once."""
    with contextlib.suppress(Exception):
        while sys.stdin.buffer.read(1 << 16):
            pass
    _cleanup(folder, inputs)
    os._exit(1)


def _sigterm(folder, inputs):
    def handler(signum, frame):
        _cleanup(folder, inputs)
        os._exit(1)
    return handler


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache-dir", required=True)
    ap.add_argument("--max-source", type=int, default=0, help="refuse larger C sources")
    ap.add_argument("--flags", default="-O1", help="compiler flags, space-separated")
    ap.add_argument("--native", action="store_true",
                    help="the first Function's library also holds the native Newton")
    ap.add_argument("inputs", nargs="+", help="casadi Functions saved with Function.save")
    args = ap.parse_args(argv)
    with contextlib.suppress(OSError, AttributeError):
        os.nice(19)                 # never compete with the solves that wait for us
    import signal
    signal.signal(signal.SIGTERM, _sigterm(args.cache_dir, args.inputs))
    threading.Thread(target=_watch_parent, args=(args.cache_dir, args.inputs),
                     daemon=True).start()
    import casadi as ca

    from .compiler import CompilerNotFoundError, c_source, compile_library
    report = {"status": "ok", "libraries": []}
    try:
        fns = [ca.Function.load(path) for path in args.inputs]
        for path in args.inputs:
            with contextlib.suppress(OSError):
                os.remove(path)
        if args.max_source and len(c_source(fns[0])) > args.max_source:
            report = {"status": "too large", "message": "C source above the auto limit"}
        else:
            for i, fn in enumerate(fns):
                also, extra = (), ""
                if i == 0 and args.native:
                    from .native import library_parts
                    also, extra = library_parts(fn, forward=fns[1] if len(fns) > 1
                                                else None)
                report["libraries"].append(compile_library(fn, cache_dir=args.cache_dir,
                                                              flags=tuple(args.flags.split()),
                                                              also=also, extra=extra))
    except CompilerNotFoundError as exc:
        report = {"status": "no compiler", "message": str(exc)}
    except Exception as exc:            # noqa: BLE001  reported to the parent, not raised
        report = {"status": "failed", "message": f"{type(exc).__name__}: {exc}"}
    sys.stdout.write(json.dumps(report) + "\n")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
