"""``compiled="auto"``: how a structure's casadi Functions are evaluated, and the background
build that switches them from casadi's virtual machine to compiled C.

One registry object (:data:`registry`, an :class:`AutoCompiler`) owns all the state: per
structure an :class:`Evaluators` record (solve count, build state, the VM and compiled
callables).  Machinery only: it knows casadi Functions, not the physics.

Why a separate process: generating and compiling C takes seconds of CPU (and casadi's code
generator holds the interpreter lock), so a build in a thread of the solving process slowed
its solves 2-3x.  The build runs in ``python -m modten_design.codegen.build`` at the lowest
priority (``os.nice(19)``), in its own session; the solving process only polls it (a
``waitpid`` every 20 ms at most) and loads the finished library from the disk cache.  The
build process watches a pipe from its parent: when the parent goes (exit, SIGINT, SIGTERM,
even SIGKILL) it kills the compiler's process group and removes its temporary files.
"""
from __future__ import annotations

import atexit
import logging
import os
import threading
import time
import warnings

__all__ = ["AutoCompiler", "Evaluators", "registry", "configure", "threshold", "wait",
           "evaluators", "DEFAULT_AFTER", "MAX_SOURCE", "NATIVE_FLAGS"]

#: Solves of one structure before ``compiled="auto"`` builds its C library.
#:
#: Why 30: the build costs ~5 s of one core for the 10-module system (~9 s with twist,
#: ~30 s for 30 modules, with the native Newton) and saves ~0.1 ms per warm solve, so it
#: only pays for itself in loops (sweeps, optimisers: thousands of solves) or through the
#: disk cache in later processes.  30 VM solves cost only ~7 ms, and a CLI call, a plot or a unit test that
#: solves a structure a few times never starts a compiler.
DEFAULT_AFTER = 30

#: Largest C source auto-built (characters): bigger systems (≳ 40 modules) take gcc minutes
#: and GBs of memory; the gain is then a small part of the solve time (dense linear algebra
#: dominates), so they stay on the VM unless ``compiled=True`` asks.
MAX_SOURCE = 3_000_000

#: Compiler flags of a library with the native Newton (:mod:`.native`): the whole solve
#: runs in it, so it is worth optimising (the disk cache keys native code by the CPU).
#: No contraction into fused multiply-adds: the residual rounds as on casadi's virtual
#: machine, which matters where a solve sits at its rounding floor (a joint folded ~90°).
#: No errno from the maths functions (never read): the SIMD lanes' square roots vectorise.
NATIVE_FLAGS = ("-O3", "-march=native", "-ffp-contract=off", "-fno-math-errno")

_POLL_S = 0.02          # a solve looks at a running build at most this often
_log = logging.getLogger(__name__)


def threshold() -> int:
    """Solves before a build: :func:`configure`'s ``after``, else
    ``$MODTEN_AUTO_COMPILE_AFTER`` (≤ 0: never), else :data:`DEFAULT_AFTER`."""
    if registry.after is not None:
        return registry.after
    raw = os.environ.get("MODTEN_AUTO_COMPILE_AFTER", "").strip()
    try:
        return int(raw) if raw else DEFAULT_AFTER
    except ValueError:
        return DEFAULT_AFTER


def _vm(fn):
    """``fn`` on casadi's virtual machine, called with numpy arrays."""
    from .functions import BufferedFunction
    try:                        # numpy buffers: no casadi.DM conversions per call
        return BufferedFunction(fn)
    except (AttributeError, NotImplementedError, RuntimeError):   # casadi < 3.6
        return lambda *a: [o.full() for o in fn.call(list(a))]


class Evaluators:
    """How one structure's two Functions (the solver's system and the forward map) are
    evaluated.

    Attributes
    ----------
    count : int
        Solves with ``compiled="auto"`` so far.
    state : str
        ``"counting"``, ``"building"`` (a build process runs), ``"ready"``, ``"failed"``,
        ``"no compiler"`` (the compiler could not be run for an earlier structure),
        ``"too large"`` or ``"compile failed"`` (``compiled=True`` could not compile it: not
        tried again, no background build either).
    ready : (system, forward) callables or None
        The compiled pair ``compiled="auto"`` uses once built (one read per solve: a solve
        never mixes the two).
    vm, compiled : (system, forward) or None
    native : bool
        The system's library also holds the native Newton (:mod:`.native`).
    newton : NativeNewton or None
        That Newton, once the compiled pair is there (set before ``ready``).
    message : str
        Why a build failed.
    """

    __slots__ = ("system_fn", "forward_fn", "flags", "count", "state", "ready", "vm",
                 "compiled", "message", "native", "newton", "_build", "_next_poll")

    def __init__(self, system_fn, forward_fn, flags=("-O1",), native=False):
        self.system_fn, self.forward_fn, self.flags = system_fn, forward_fn, tuple(flags)
        self.native, self.newton = bool(native), None
        self.count = 0
        self.state = "counting"
        self.ready = self.vm = self.compiled = None
        self.message = ""
        self._build = None
        self._next_poll = 0.0

    def __repr__(self):
        return (f"Evaluators({self.system_fn.name()}, state={self.state!r}, "
                f"count={self.count})")


class _Build:
    """A running build process and the files it may leave."""

    def __init__(self, proc, cache_dir, inputs):
        self.proc, self.cache_dir, self.inputs = proc, cache_dir, inputs
        self.owner = os.getpid()        # a forked child must not stop its parent's build

    def temporary_files(self):
        import glob
        tag = f".{self.proc.pid}_"
        found = [p for p in glob.glob(os.path.join(self.cache_dir, "*.tmp.*")) if tag in p]
        return found + list(self.inputs)

    def stop(self, timeout=5.0):
        """Close the lifeline (the build kills its compiler and cleans up), wait, and kill
        the build's process group if it does not go; remove what is left."""
        import contextlib
        import signal
        proc = self.proc
        with contextlib.suppress(OSError):
            proc.stdin.close()
        try:
            proc.wait(timeout=timeout)
        except Exception:        # noqa: BLE001  timeout or interrupted: kill the group
            with contextlib.suppress(OSError):
                os.killpg(proc.pid, signal.SIGKILL)
            with contextlib.suppress(Exception):
                proc.wait(timeout=timeout)
        self.cleanup()

    def cleanup(self):
        import contextlib
        for path in self.temporary_files():
            with contextlib.suppress(OSError):
                os.remove(path)
        for stream in (self.proc.stdout, self.proc.stdin):
            with contextlib.suppress(Exception):
                stream.close()


class AutoCompiler:
    """The registry of :class:`Evaluators`, one per structure (keyed by the identities of
    its system and forward Functions, which it keeps alive: two callers pairing one system
    with different forward maps get their own), and of the compiled forward maps."""

    def __init__(self):
        self._lock = threading.Lock()
        self._entries = {}
        self._forward = {}          # (id(forward Function), flags) -> compiled callable
        self._mapped = {}           # (id(Function), n) -> (Function, its map over n)
        self._builds = []
        self.after = None           # None: threshold() reads the environment
        self.cache_dir = None       # None: the compiler's default folder
        self.broken_cc = set()      # compiler commands that could not be run
        self.noted = False          # the one-time debug note was logged

    # ------------------------------------------------------------------ lookup
    def entry(self, system_fn, forward_fn=None, flags=("-O1",), native=False) -> Evaluators:
        """The record of the structure whose system Function is ``system_fn`` (``native``:
        its library gets the native Newton, with :data:`NATIVE_FLAGS`, if nothing has been
        built for it yet; the caller vouches that the Jacobian is symmetric)."""
        key = (id(system_fn), id(forward_fn))
        e = self._entries.get(key)
        if e is None or (native and not e.native and e.state == "counting" and
                         e.compiled is None):
            with self._lock:
                e = self._entries.get(key)
                if native:
                    from .native import native_applies
                    native = native_applies(system_fn)
                if e is None:
                    e = self._entries[key] = Evaluators(
                        system_fn, forward_fn, NATIVE_FLAGS if native else flags, native)
                elif native and not e.native and e.state == "counting" and \
                        e.compiled is None:     # nothing built yet: build it with Newton
                    e.native, e.flags = True, NATIVE_FLAGS
        return e

    def mapped(self, fn, n):
        """``fn.map(n)`` (evaluated for n columns of inputs at once), made once."""
        hit = self._mapped.get((id(fn), n))
        if hit is None:
            hit = self._mapped[(id(fn), n)] = (fn, fn.map(n))
        return hit[1]

    def derived(self, fn, tag, build):
        """``build()``, made once per ``(fn, tag)`` (Functions derived from ``fn``)."""
        hit = self._mapped.get((id(fn), tag))
        if hit is None:
            hit = self._mapped[(id(fn), tag)] = (fn, build())
        return hit[1]

    def evaluators(self, system_fn, forward_fn, compiled="auto", *, weight=1,
                   flags=("-O1",), native=False):
        """(system, forward) as functions of numpy arrays returning dense numpy arrays:
        ``compiled`` "auto" (count ``weight`` solves, build in the background at the
        threshold, switch when ready), True (compile now, blocking; the virtual machine with
        a RuntimeWarning if that fails) or False (casadi's virtual machine).  ``flags``: the
        compiler's, fixed by the first call for a structure; ``native``: see
        :meth:`entry`."""
        e = self._entries.get((id(system_fn), id(forward_fn))) or self.entry(
            system_fn, forward_fn, flags, native)
        if compiled == "auto":
            ready = e.ready
            if ready is not None:
                return ready
            if e.state == "building":
                if time.monotonic() >= e._next_poll:
                    self._poll(e)
                    if e.ready is not None:
                        return e.ready
            elif e.compiled is not None:        # compiled=True built it already
                e.ready, e.state = e.compiled, "ready"
                return e.ready
            elif e.count == 0 and e.state == "counting" and threshold() > 0 and \
                    self._load_listed(e):       # an earlier process built it
                return e.ready
            else:
                self._count(e, weight)
        elif compiled:
            if e.compiled is None and e.state != "compile failed":
                self._compile_now(e)
            if e.compiled is not None:
                return e.compiled
        if e.vm is None:
            e.vm = (_vm(system_fn), _vm(forward_fn))
        return e.vm

    # ------------------------------------------------------------------ the library list
    def _list_path(self, e):
        """Where the libraries of ``e``'s two Functions are listed, when both came from the
        disk cache of Functions (:func:`~.fncache.known_digest`: their keys name what they
        compute), else None."""
        import hashlib

        from .compiler import cpu_tag, default_codegen_dir
        from .fncache import known_digest
        a, b = known_digest(e.system_fn), known_digest(e.forward_fn)
        if a is None or b is None:
            return None
        tag = f"{a}\n{b}\n{' '.join(e.flags)}\n{e.native}\n{cpu_tag(e.flags)}"
        if e.native:                # a list of libraries with an older driver is not theirs
            from .native_driver import DRIVER
            tag += "\n" + hashlib.sha1(DRIVER.encode()).hexdigest()
        name = hashlib.sha1(tag.encode()).hexdigest()[:20]
        return os.path.join(self.cache_dir or default_codegen_dir(), f"libs_{name}.json")

    def _list_libraries(self, e, libraries):
        """Note the libraries of ``e`` for later processes (a cache: failures are ignored)."""
        import json
        path = self._list_path(e)
        if path is None:
            return
        tmp = f"{path}.{os.getpid()}.tmp"
        try:
            with open(tmp, "w", encoding="utf-8") as fh:
                json.dump({"libraries": [str(x) for x in libraries]}, fh)
            os.replace(tmp, path)
        except OSError:
            import contextlib
            with contextlib.suppress(OSError):
                os.remove(tmp)

    def _load_listed(self, e) -> bool:
        """Load ``e``'s compiled pair from the libraries an earlier process listed (the
        first solve of a structure then runs compiled: what a command-line call pays);
        False when there is no such list or its libraries are gone."""
        import json
        try:
            path = self._list_path(e)
            if path is None or not os.path.exists(path):
                return False
            from .compiler import check_cache_folder
            check_cache_folder(os.path.dirname(path))
            with open(path, encoding="utf-8") as fh:
                libs = json.load(fh)["libraries"]
            if len(libs) != 2 or not all(os.path.exists(x) for x in libs):
                return False
            from .functions import CompiledFunction
            kkt = CompiledFunction(e.system_fn, library=libs[0])
            newton = None
            if e.native:
                from .native import NativeNewton
                newton = NativeNewton(e.system_fn, library=libs[0])
            key = (id(e.forward_fn), e.flags)
            fwd = self._forward.get(key) or CompiledFunction(e.forward_fn, library=libs[1])
        except Exception:        # noqa: BLE001  a stale or foreign list: count and build
            return False
        with self._lock:
            if e.state != "counting" or e.ready is not None:
                return e.ready is not None
            self._forward[key] = fwd
            e.newton = newton
            e.compiled = (kkt, fwd)
            e.ready = e.compiled
            e.state = "ready"
        return True

    def _compile_now(self, e):
        from .functions import CompiledFunction
        try:
            key = (id(e.forward_fn), e.flags)
            fwd = self._forward.get(key) or CompiledFunction(
                e.forward_fn, flags=e.flags, cache_dir=self.cache_dir)
            self._forward[key] = fwd
            if e.native:
                from .compiler import compile_library
                from .native import NativeNewton, library_parts
                also, extra = library_parts(e.system_fn, forward=e.forward_fn)
                lib = compile_library(e.system_fn, flags=e.flags, cache_dir=self.cache_dir,
                                      also=also, extra=extra)
                e.newton = NativeNewton(e.system_fn, library=lib)
                e.compiled = (CompiledFunction(e.system_fn, library=lib), fwd)
            else:
                e.compiled = (CompiledFunction(e.system_fn, flags=e.flags,
                                               cache_dir=self.cache_dir), fwd)
            self._list_libraries(e, (e.compiled[0].library, fwd.library))
        except (RuntimeError, OSError) as exc:
            e.state, e.message = "compile failed", str(exc)     # warned once, not retried
            warnings.warn(f"compiled=True: cannot compile the model ({exc}); using "
                          "casadi's virtual machine", RuntimeWarning, stacklevel=4)

    # ------------------------------------------------------------------ background build
    def _note(self, msg):
        if not self.noted:
            self.noted = True
            _log.debug("compiled='auto': %s; solving with casadi's virtual machine", msg)

    def _count(self, e, weight=1):
        """Count solves; start the background build at the threshold."""
        e.count += weight
        if e.state != "counting":          # failed, refused or not buildable
            return
        limit = threshold()
        if limit <= 0 or e.count < limit:
            return
        cc = os.environ.get("CC") or "gcc"
        with self._lock:
            if e.state != "counting":
                return
            if cc in self.broken_cc:
                e.state = "no compiler"
                return
            if any(b.proc.poll() is None for b in self._builds):
                return          # one build at a time: this one starts on a later solve
            try:
                e._build = self._start(e)
                e.state = "building"
                e._next_poll = time.monotonic() + _POLL_S
            except Exception as exc:      # noqa: BLE001  never reach a solve
                e.state, e.message = "failed", str(exc)
                self._note(f"cannot start the compiled-model build ({exc})")

    def _start(self, e):
        """Write both Functions to the cache folder and start the build process on them."""
        import subprocess
        import sys

        from .compiler import check_cache_folder, default_codegen_dir
        folder = self.cache_dir or default_codegen_dir()
        os.makedirs(folder, mode=0o700, exist_ok=True)
        check_cache_folder(folder)
        inputs = []
        tag = f"{os.getpid()}_{id(e)}"
        for fn in (e.system_fn, e.forward_fn):
            path = os.path.join(folder, f"{fn.name()}.{tag}.tmp.casadi")
            fn.save(path)
            inputs.append(path)
        env = dict(os.environ)
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        env["PYTHONPATH"] = os.pathsep.join([root] + ([env["PYTHONPATH"]]
                                                      if env.get("PYTHONPATH") else []))
        proc = subprocess.Popen(
            [sys.executable, "-m", "modten_design.codegen.build", "--cache-dir", folder,
             "--max-source", str(MAX_SOURCE), "--flags=" + " ".join(e.flags),
             *(["--native"] if e.native else []), *inputs],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            env=env, start_new_session=True, close_fds=True)
        build = _Build(proc, folder, inputs)
        self._builds.append(build)
        return build

    def _poll(self, e, timeout=0.0):
        """Finish ``e``'s build if its process is done (waits up to ``timeout`` s)."""
        import json
        import subprocess
        build = e._build
        e._next_poll = time.monotonic() + _POLL_S
        if build is None:
            return
        try:
            build.proc.wait(timeout=timeout) if timeout else None
        except subprocess.TimeoutExpired:
            return
        if build.proc.poll() is None:
            return
        with self._lock:
            if e._build is not build:
                return
            e._build = None
            if build in self._builds:
                self._builds.remove(build)
        try:
            report = json.loads(build.proc.stdout.read() or b"{}")
        except (ValueError, OSError):
            report = {}
        build.cleanup()
        cc = os.environ.get("CC") or "gcc"
        kind = report.get("status") or f"exit status {build.proc.returncode}"
        if kind == "ok":
            try:
                from .functions import CompiledFunction
                libs = report["libraries"]
                kkt = CompiledFunction(e.system_fn, library=libs[0])
                if e.native:
                    from .native import NativeNewton
                    e.newton = NativeNewton(e.system_fn, library=libs[0])
                key = (id(e.forward_fn), e.flags)
                fwd = self._forward.get(key) or CompiledFunction(e.forward_fn,
                                                                 library=libs[1])
                self._forward[key] = fwd
                e.compiled = (kkt, fwd)
                e.ready = e.compiled              # the atomic swap
                e.state = "ready"
                self._list_libraries(e, libs)
                return
            except Exception as exc:     # noqa: BLE001
                e.state, e.message = "failed", f"loading the library failed ({exc})"
        elif kind == "too large":
            e.state = "too large"
            return
        else:
            e.state = "failed"
            e.message = report.get("message") or kind
            if kind == "no compiler":
                self.broken_cc.add(cc)
        self._note(f"cannot build the compiled model ({e.message})")

    def wait(self, timeout=None) -> bool:
        """Wait for the running builds (benchmarks, tests); True when none runs any more."""
        end = None if timeout is None else time.monotonic() + timeout
        for e in list(self._entries.values()):
            while e.state == "building":
                left = 3600.0 if end is None else end - time.monotonic()
                if left <= 0:
                    return False
                self._poll(e, timeout=min(left, 0.5))
        return not any(e.state == "building" for e in self._entries.values())

    def stop_builds(self):
        """Stop every running build this process started (interpreter exit)."""
        for build in list(self._builds):
            if build.owner == os.getpid():
                build.stop()
        self._builds.clear()

    def reset(self):
        """Stop the builds and forget every record, the broken compilers and the note."""
        self.stop_builds()
        with self._lock:
            self._entries.clear()
            self._forward.clear()
            self._mapped.clear()
            self.broken_cc.clear()
            self.noted = False


#: The one registry of this process.
registry = AutoCompiler()
atexit.register(registry.stop_builds)


def evaluators(system_fn, forward_fn, compiled="auto", **kw):
    """``registry.evaluators(...)``: see :meth:`AutoCompiler.evaluators`."""
    return registry.evaluators(system_fn, forward_fn, compiled, **kw)


def wait(timeout=None) -> bool:
    """Wait for the background builds; True when none is running any more."""
    return registry.wait(timeout)


def configure(*, after=..., cache_dir=..., reset=False) -> dict:
    """Set the solves before a build (``after``, None: the environment or the default) and
    the library folder (``cache_dir``, None: the default); ``reset`` forgets every record
    first.  Returns the previous settings (pass them back to restore)."""
    prev = {"after": registry.after, "cache_dir": registry.cache_dir}
    if reset:
        registry.reset()
    if after is not ...:
        registry.after = None if after is None else int(after)
    if cache_dir is not ...:
        registry.cache_dir = None if cache_dir is None else str(cache_dir)
    return prev
