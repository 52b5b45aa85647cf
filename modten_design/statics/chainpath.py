"""The batch's native path: independent load cases solved along a path, all in C.

:func:`solve_chains` orders the cases on a Hilbert curve in load space
(:mod:`.pathorder`) and hands them to the native Newton's chains
(:meth:`~modten_design.codegen.native.NativeNewton.solve_chain_batch`: each case from the
equilibrium of the one before it moved along that case's tangent; in SIMD lanes where the
library has them), the forward map of each case made in C at the end of its solve
(:class:`LaneForward`).  Part of :func:`~modten_design.statics.batch.solve_shapes`.
"""
from __future__ import annotations

import weakref

import numpy as np

from .pathorder import hilbert_order

__all__ = ["LaneForward", "solve_chains"]

#: native evaluator -> {(id(forward Function), outputs): LaneForward}, gone with the evaluator
_KEPT: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


class LaneForward:
    """The forward map in the native library's SIMD lanes, called as a
    :class:`~modten_design.statics.lockstep.Mapped` is: per output a (B, cols, rows) array
    (per case its columns), None for the outputs not in ``names`` (default: all);
    :meth:`flat` / :meth:`unflatten` for the lanes' own layout."""

    def __init__(self, native, fn, names=None):
        self.native, self.fn = native, fn
        self.want = [names is None or fn.name_out(i) in names for i in range(fn.n_out())]
        self.width = sum(fn.nnz_out(i) for i in range(fn.n_out()) if self.want[i])
        self.parts = []
        for i in range(fn.n_out()):
            sp = fn.sparsity_out(i)
            r, c = sp.get_triplet()
            dense = sp.nnz() == sp.size1() * sp.size2()
            self.parts.append((sp.size1(), sp.size2(), sp.nnz(), None if dense else
                               (np.asarray(c), np.asarray(r))))

    @classmethod
    def of(cls, native, fn, names=None):
        """The lane forward map of ``native``'s library if it was built with ``fn`` (kept
        on the evaluator), else None."""
        names = None if names is None else tuple(names)
        kept = _KEPT.setdefault(native, {})
        lf = kept.get((id(fn), names))
        if lf is not None and lf.fn is fn:
            return lf
        if not native.lanes or tuple(fn.nnz_out(i) for i in range(fn.n_out())) != \
                native.lanes_forward_nnz:
            return None
        kept[(id(fn), names)] = lf = cls(native, fn, names)
        return lf

    def flat(self, q, P, threads=1, out=None, rows=None):
        """(B, nonzeros of the outputs wanted) at the rows of ``q``, ``P`` (into ``out`` if
        given; ``rows``: only those)."""
        return self.native.forward_batch(q, P, threads, out=out, rows=rows, want=self.want)

    def unflatten(self, flat):
        """Per output a (B, cols, rows) view of ``flat`` (None: not wanted)."""
        B, off, outs = len(flat), 0, []
        for (rows, cols, nnz, where), on in zip(self.parts, self.want):
            if not on:
                outs.append(None)
                continue
            block = flat[:, off:off + nnz]
            off += nnz
            if where is None:           # column-major nonzeros: the columns in a row
                outs.append(block.reshape(B, cols, rows))
            else:
                d = np.zeros((B, cols, rows))
                d[:, where[0], where[1]] = block
                outs.append(d)
        return outs

    def __call__(self, q, P, threads=1):
        return self.unflatten(self.flat(q, P, threads))


def solve_chains(native, X, P, tol, max_iter, max_step, threads, forward=None):
    """The cases (loads ``X`` (B, d) scaled, parameters ``P`` (B, np)) along their Hilbert
    order by ``native``'s chains from straight: (status, iterations, residual, Z, flat
    forward map or None), rows in the cases' own order.  ``forward``: a
    :class:`LaneForward`, evaluated in C for each case at the end of its solve."""
    B = len(P)
    order = hilbert_order(X)
    flat = None if forward is None else np.empty((B, forward.width))
    fused = forward is not None and forward.fn.size1_in(0) == native.nz
    st, its, res, Z = native.solve_chain_batch(np.zeros((B, native.nz)), P, tol, max_iter,
                                               max_step, threads, order=order,
                                               forward=flat if fused else None,
                                               want=forward.want if fused else None)
    if forward is not None and not fused:
        forward.flat(Z[:, :forward.fn.size1_in(0)], P, threads, out=flat)
    return st, its, res, Z, flat
