"""casadi Functions called with numpy arrays: through casadi's virtual machine with
preallocated buffers (:class:`BufferedFunction`) or as compiled C (:class:`CompiledFunction`).

Machinery only: no physics here.  Both return the same numbers (to rounding).
"""
from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from .compiler import compile_library

__all__ = ["BufferedFunction", "CompiledFunction"]

_F64 = np.dtype(np.float64)


class _NumpyIO:
    """Inputs and outputs of a casadi Function in two preallocated float arrays.

    Each call copies the inputs into the input arena, evaluates, copies the output arena
    once and returns views of that fresh copy shaped as the outputs (dense; sparse outputs
    are scattered into zeros).  The returned arrays never alias a later call's.  A lock
    makes concurrent calls from several threads safe (they take turns).
    """

    def _setup_io(self, fn):
        import threading
        self._lock = threading.Lock()
        self.fn = fn
        self._sizes = [fn.nnz_in(i) for i in range(fn.n_in())]
        slots_in = [max(n, 1) for n in self._sizes]
        self._in = np.zeros(sum(slots_in))
        self._in_offsets = np.concatenate([[0], np.cumsum(slots_in)[:-1]]).astype(int)
        self._in_views = [self._in[o:o + n] for o, n in zip(self._in_offsets, slots_in)]
        self._in_exact = [self._in[o:o + n] for o, n in zip(self._in_offsets, self._sizes)]
        nnz = [fn.nnz_out(i) for i in range(fn.n_out())]
        slots_out = [max(n, 1) for n in nnz]
        self._out = np.zeros(sum(slots_out))
        self._out_offsets = np.concatenate([[0], np.cumsum(slots_out)[:-1]]).astype(int)
        self._out_views = [self._out[o:o + n] for o, n in zip(self._out_offsets, slots_out)]
        self._unpack = [_unpacker(fn, i, int(o)) for i, o in enumerate(self._out_offsets)]
        self._sparse_out = any(0 < n < fn.sparsity_out(i).numel() for i, n in enumerate(nnz))
        self._shaped = None

    def _load(self, inputs):
        # the common case first: 1-D float64 arrays of the right sizes (one check each)
        for x, view, size in zip(inputs, self._in_exact, self._sizes):
            if type(x) is not np.ndarray or x.shape != (size,) or x.dtype is not _F64:
                break
            view[:] = x
        else:
            if len(inputs) == len(self._sizes):
                return
        for i, x in enumerate(inputs):
            size = self._sizes[i]
            if type(x) is not np.ndarray or x.ndim != 1 or x.dtype != np.float64:
                x = np.asarray(x, dtype=float).ravel()
            if x.size != size:
                raise ParameterError(f"input {i} of {self.fn.name()} must have "
                                     f"{size} values, got {x.size}")
            if size:
                self._in_views[i][:] = x

    def _results(self):
        flat = self._out.copy()
        return [unpack(flat) for unpack in self._unpack]

    # ------------------------------------------------------------------ zero-copy calls
    def private(self):
        """A copy of this evaluator with buffers of its own, for one thread's exclusive use
        with :meth:`views` (the solver's hot loop keeps one per thread)."""
        raise NotImplementedError

    def _load_first(self, inputs):
        for i, x in enumerate(inputs[:-1]):
            size = self._sizes[i]
            if type(x) is not np.ndarray or x.shape != (size,) or x.dtype is not _F64:
                x = np.asarray(x, dtype=float).ravel()
                if x.size != size:
                    raise ParameterError(f"input {i} of {self.fn.name()} must have "
                                         f"{size} values, got {x.size}")
            self._in_exact[i][:] = x

    def views(self, *inputs):
        """Evaluate and return the outputs as views of the output buffer (no copies, no
        lock): valid until the next call, for a :meth:`private` copy used by one thread.
        A last input None keeps the last input of the previous call (a solver's parameters
        across its Newton steps).  Sparse outputs are scattered into fresh arrays."""
        if inputs[-1] is None:            # the last input as in the previous call
            self._load_first(inputs)
        else:
            self._load(inputs)
        self._run()
        shaped = self._shaped
        if shaped is None:
            shaped = self._shaped = [unpack(self._out) for unpack in self._unpack]
            if self._sparse_out:
                self._shaped = False
        if shaped is False:
            return [unpack(self._out) for unpack in self._unpack]
        return shaped


def _unpacker(fn, i, offset):
    """flat output arena -> dense ``(rows, cols)`` array of output i."""
    sp = fn.sparsity_out(i)
    rows, cols = sp.size1(), sp.size2()
    nnz = fn.nnz_out(i)
    if nnz == 0:                      # nothing to copy: one shared empty array
        empty = np.zeros((rows, cols))
        empty.setflags(write=False)
        return lambda flat: empty
    if nnz == rows * cols:            # dense: the nonzeros are column-major
        stop = offset + nnz
        if cols == 1:
            return lambda flat: flat[offset:stop].reshape(rows, 1)
        return lambda flat: flat[offset:stop].reshape(cols, rows).T
    r, c = sp.get_triplet()
    idx = np.asarray(r, int) * cols + np.asarray(c, int)
    stop = offset + nnz

    def scatter(flat):
        dense = np.zeros(rows * cols)
        dense[idx] = flat[offset:stop]
        return dense.reshape(rows, cols)
    return scatter




class CompiledFunction(_NumpyIO):
    """A casadi Function compiled to C (``casadi.CodeGenerator`` + the system C compiler) and
    called through ctypes: the same numbers as the casadi virtual machine, about 4× faster
    per evaluation than :class:`BufferedFunction` (10-module KKT system: ~7 µs against
    ~30 µs on the 2-core benchmark machine, benchmarks/bench_statics.py).

    ``f(*inputs)`` takes dense float arrays (the inputs' sizes) and returns the outputs as
    dense numpy arrays of the outputs' shapes.  The shared library is cached on disk by the
    hash of its C source (:func:`compile_library`), so each structure is compiled once per
    machine (at -O1: about 2 s for the 10-module KKT system, 4 s with twist, 9 s for 30
    modules).  Safe to construct in a background thread (no chdir, no files in the working
    directory).
    """

    def __init__(self, fn, *, flags=("-O1",), cache_dir=None, library=None):
        import ctypes

        # library: the path of ``fn``'s library built elsewhere (a build process): loaded
        # without generating the source again
        lib_path = library or compile_library(fn, flags=flags, cache_dir=cache_dir)
        self.library = lib_path             #: the shared library's path
        self._bind(fn, ctypes.CDLL(lib_path))

    def _bind(self, fn, lib):
        """Buffers and the call's argument arrays for the loaded library ``lib``."""
        import ctypes
        name = fn.name()
        self._lib = lib
        self._fn = getattr(lib, name)
        sz = [ctypes.c_longlong() for _ in range(4)]
        getattr(lib, f"{name}_work")(*[ctypes.byref(x) for x in sz])
        n_arg, n_res, n_iw, n_w = [x.value for x in sz]
        DP = ctypes.POINTER(ctypes.c_double)
        self._setup_io(fn)
        self._iw = np.zeros(max(n_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(n_w, 1))
        self._arg = (DP * max(n_arg, fn.n_in()))()
        self._res = (DP * max(n_res, fn.n_out()))()
        for i, v in enumerate(self._in_views):
            self._arg[i] = v.ctypes.data_as(DP)
        for i, v in enumerate(self._out_views):
            self._res[i] = v.ctypes.data_as(DP)
        self._iwp = self._iw.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong))
        self._wp = self._w.ctypes.data_as(DP)

    def __call__(self, *inputs):
        with self._lock:
            self._load(inputs)
            if self._fn(self._arg, self._res, self._iwp, self._wp, 0) != 0:
                raise RuntimeError(f"{self.fn.name()} failed")
            return self._results()

    def _run(self):
        if self._fn(self._arg, self._res, self._iwp, self._wp, 0) != 0:
            raise RuntimeError(f"{self.fn.name()} failed")

    def private(self):
        twin = CompiledFunction.__new__(CompiledFunction)
        twin.library = self.library
        twin._bind(self.fn, self._lib)             # the same library, buffers of its own
        return twin


class BufferedFunction(_NumpyIO):
    """A casadi Function evaluated by casadi's virtual machine through ``Function.buffer``:
    inputs and outputs live in preallocated numpy arrays, so a call costs the evaluation
    itself and no conversion to and from ``casadi.DM`` (about half of ``Function.call``'s
    time for the KKT system of a 10-module robot).

    ``f(*inputs)`` takes dense float arrays (the inputs' sizes) and returns the outputs as
    dense numpy arrays of the outputs' shapes, exactly the numbers of ``fn.call``.
    """

    def __init__(self, fn):
        self._buf, self._eval = fn.buffer()
        self._setup_io(fn)
        for i, v in enumerate(self._in_views):
            self._buf.set_arg(i, memoryview(v))
        for i, v in enumerate(self._out_views):
            self._buf.set_res(i, memoryview(v))

    def __call__(self, *inputs):
        with self._lock:
            self._load(inputs)
            self._eval()
            return self._results()

    def _run(self):
        self._eval()

    def private(self):
        return BufferedFunction(self.fn)
