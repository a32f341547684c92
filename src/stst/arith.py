"""Small products in a fixed order, so that the Python blocks and the compiled kernels agree to the bit.

A BLAS product (``A @ x``) may sum in any order and fuse multiply–adds, and two
BLAS builds (numpy's and the one numba links) need not agree in the last bit;
in a lightly damped hybrid loop such one-ulp differences are amplified by the
CDM's second difference. The blocks therefore form their per-sample products
here, summing each row from its first term to its last with separately rounded
products, and :mod:`stst.kernels.loop` does exactly the same in compiled loops.

Examples
--------
>>> import numpy as np
>>> a = np.array([[1.0, 2.0], [3.0, 4.0]])
>>> matvec(a, np.array([1.0, 1.0])).tolist()
[3.0, 7.0]
>>> dot(np.array([0.1, 0.2, 0.3]), np.ones(3)) == (0.1 + 0.2) + 0.3
True
"""

from __future__ import annotations

import numpy as np

__all__ = ["matvec", "dot", "total", "foh_update"]


def matvec(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``a @ x`` with each row summed in order: ((a₀x₀ + a₁x₁) + a₂x₂) + …

    Parameters
    ----------
    a : numpy.ndarray, shape (m, n)
    x : numpy.ndarray, shape (n,)

    Returns
    -------
    numpy.ndarray, shape (m,)

    Examples
    --------
    >>> matvec(np.eye(2), np.array([2.0, 3.0])).tolist()
    [2.0, 3.0]
    """
    if a.shape[1] == 0:
        return np.zeros(a.shape[0])
    return np.cumsum(a * x, axis=1)[:, -1]


def dot(row: np.ndarray, x: np.ndarray) -> float:
    """``row · x`` summed in order from the first term (0.0 for empty vectors).

    Examples
    --------
    >>> dot(np.array([1.0, -1.0]), np.array([2.0, 3.0]))
    -1.0
    """
    if row.size == 0:
        return 0.0
    return float(np.cumsum(row * x)[-1])


def total(x: np.ndarray) -> float:
    """The sum of ``x`` from its first term to its last (0.0 when empty); numpy's sum is pairwise.

    Examples
    --------
    >>> total(np.array([1e16, 1.0, -1e16]))
    0.0
    """
    if x.size == 0:
        return 0.0
    return float(np.cumsum(x)[-1])


def foh_update(
    phi: np.ndarray, g0: np.ndarray, g1: np.ndarray, x: np.ndarray, u_prev: float, u: float
) -> np.ndarray:
    """One exact first-order-hold step ``Φ x + G₀ u_{k−1} + G₁ u_k`` (see :func:`stst.specimens.foh_matrices`).

    Examples
    --------
    >>> foh_update(np.eye(1), np.ones(1), np.ones(1), np.ones(1), 1.0, 2.0).tolist()
    [4.0]
    """
    return matvec(phi, x) + g0 * u_prev + g1 * u
