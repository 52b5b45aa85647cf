"""An order of load cases along a path through load space: the Hilbert curve.

:func:`~modten_design.statics.batch.solve_shapes` solves independent cases one after
another along this order, each from the equilibrium of the case before it (the native
Newton's chain: a case then costs about two residual evaluations).  A Hilbert curve visits
the cells of a grid so that cells next on the curve are neighbours in space, in any
dimension, at the cost of a sort: consecutive cases are close in load space, with no long
jumps back as in a row-by-row or Z order.

The index is computed by J. Skilling's transpose form ("Programming the Hilbert curve",
AIP Conference Proceedings 707, 381-387, 2004): the cell's coordinates are turned, level
by level, into the curve's index written as d interleaved binary numbers, then read off
as one integer.  Vectorised over the cases (a loop over levels and dimensions only).
"""
from __future__ import annotations

import numpy as np

__all__ = ["hilbert_order"]


def hilbert_order(X, bits=None) -> np.ndarray:
    """Indices of the rows of ``X`` (B, d) along a Hilbert curve through their bounding box
    (each column scaled to its own range, the box cut into 2**bits cells a side; equal
    cells keep the rows' order).  d = 0 or one row: ``arange``; d = 1: a sort."""
    X = np.asarray(X, float)
    B = len(X)
    if X.ndim != 2:
        raise ValueError(f"X must be (cases, d), got shape {X.shape}")
    d = X.shape[1]
    if B < 2 or d == 0:
        return np.arange(B)
    if d == 1:
        return np.argsort(X[:, 0], kind="stable")
    if bits is None:                    # about one case a cell, twice as fine a side
        bits = int(np.ceil(np.log2(B) / d)) + 1
    bits = max(1, min(int(bits), 63 // d))
    Xt = np.ascontiguousarray(X.T)      # (d, B): reductions along rows are the fast ones
    lo = Xt.min(axis=1)
    span = Xt.max(axis=1) - lo
    span[span == 0] = 1.0
    top = (1 << bits) - 1
    cells = np.minimum((Xt - lo[:, None]) / span[:, None] * (1 << bits), top).astype(np.int64)
    A = list(cells)
    # axes to transpose: undo the excess work, level by level from the top (m: all ones
    # where coordinate i has the level's bit)
    for level in range(bits - 1, 0, -1):
        P = (1 << level) - 1
        for i in range(d):
            m = -((A[i] >> level) & 1)
            if i == 0:
                A[0] ^= m & P
                continue
            t = (A[0] ^ A[i]) & P & ~m
            A[0] ^= (m & P) | t
            A[i] ^= t
    for i in range(1, d):               # Gray encode
        A[i] ^= A[i - 1]
    t = np.zeros(B, np.int64)
    for level in range(bits - 1, 0, -1):
        t ^= -((A[d - 1] >> level) & 1) & ((1 << level) - 1)
    # the index: the bits level by level from the top, dimension 0 first, all at once
    T = np.stack(A) ^ t                                          # (d, B)
    levels = np.arange(bits - 1, -1, -1)
    digits = (T[None, :, :] >> levels[:, None, None]) & 1        # (bits, d, B)
    weight = np.left_shift(1, np.arange(bits * d - 1, -1, -1, dtype=np.int64))
    key = weight @ digits.reshape(bits * d, B)
    return np.argsort(key, kind="stable")
