"""The in-order products of :mod:`stst.arith` for compiled code: matrix–vector and dot products.

Each sum runs from its first term to its last with separately rounded products,
as :func:`stst.arith.matvec` and :func:`stst.arith.dot` form them, so that the
compiled loop of :mod:`stst.kernels.loop` and the Python blocks agree to the
bit. The functions are inlined into their callers (``inline="always"``, with
the loop's options: no fastmath, numpy's error model); the loop's cache is
named by a hash of this module too (:func:`stst.kernels.kernel_cache_dir`).

Examples
--------
>>> import numpy as np
>>> from stst.kernels.products import dot, matvec_into
>>> dot(np.array([0.1, 0.2, 0.3]), np.ones(3)) == (0.1 + 0.2) + 0.3
True
>>> out = np.empty(2)
>>> matvec_into(np.array([[1.0, 3.0], [2.0, 4.0]]), np.array([1.0, 1.0]), out)
>>> out.tolist()
[3.0, 7.0]
"""

from __future__ import annotations

from stst.kernels import cached_njit

inline = cached_njit(fastmath=False, nogil=True, error_model="numpy", inline="always")

__all__ = ["matvec_into", "sparse_matvec_into", "dot"]


@inline
def matvec_into(at, x, out, offset=0):
    """out = a x[offset:] from the transpose ``at`` (C-contiguous), each row summed in order (stst.arith.matvec)."""
    n, m = at.shape
    x0 = x[offset]
    for r in range(m):
        out[r] = at[0, r] * x0
    for c in range(1, n):
        xc = x[offset + c]
        for r in range(m):
            out[r] += at[c, r] * xc


@inline
def sparse_matvec_into(indptr, indices, data, x, out):
    """out = a x from a's compressed columns, summed column by column: equal to :func:`matvec_into`,
    whose skipped terms are exact zeros (0·x adds nothing to a finite sum)."""
    for r in range(out.size):
        out[r] = 0.0
    for c in range(indptr.size - 1):
        xc = x[c]
        for p in range(indptr[c], indptr[c + 1]):
            out[indices[p]] += data[p] * xc


@inline
def dot(row, x):
    """row · x summed in order from the first term (stst.arith.dot)."""
    if row.size == 0:
        return 0.0
    acc = row[0] * x[0]
    for c in range(1, row.size):
        acc += row[c] * x[c]
    return acc
