"""Checks of the matrices of a numerical substructure: square, finite, symmetric, definite; dense or sparse.

The sparse checks never densify a matrix: symmetry from the entries of A − Aᵀ,
definiteness from Gershgorin's discs when they suffice (diagonally dominant
matrices: lumped and consistent masses, shear-frame stiffness, Rayleigh
damping), else from the pivots of a sparse LDLᵀ factorisation.

Examples
--------
>>> import numpy as np
>>> check_symmetric("K", np.array([[2.0, -1.0], [-1.0, 2.0]]))
>>> check_symmetric("K", np.array([[2.0, -1.0], [0.0, 2.0]]))
Traceback (most recent call last):
...
stst.errors.ParameterError: K: expected a symmetric matrix, got K[0,1] = -1 but K[1,0] = 0
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from stst.errors import Described, ParameterError, check_finite_array

__all__ = [
    "SYMMETRY_RTOL",
    "square_matrix",
    "check_symmetric",
    "symmetric_eigenvalues",
    "sparse_square_matrix",
    "sparse_scale",
    "check_sparse_symmetric",
    "gershgorin_margin",
    "ldl_pivots_positive",
    "check_sparse_definite",
]

SYMMETRY_RTOL = 1e-9
"""Relative asymmetry (to the largest entry) accepted as round-off."""


def square_matrix(name: str, matrix: object) -> np.ndarray:
    """``matrix`` as a finite square 2-D array, or a ParameterError naming ``name``.

    Examples
    --------
    >>> square_matrix("M", [[1.0, 0.0], [0.0, 1.0]]).shape
    (2, 2)
    """
    array = check_finite_array(name, matrix)
    if array.ndim != 2 or array.shape[0] != array.shape[1]:
        raise ParameterError(name, "a square 2-D matrix", Described(f"shape {array.shape}"))
    return array


def check_symmetric(name: str, matrix: np.ndarray) -> None:
    """Refuse a matrix whose asymmetry exceeds :data:`SYMMETRY_RTOL` of its largest entry.

    Examples
    --------
    >>> check_symmetric("M", np.eye(2))
    """
    scale = max(float(np.max(np.abs(matrix))), np.finfo(float).tiny)
    asym = float(np.max(np.abs(matrix - matrix.T)))
    if asym > SYMMETRY_RTOL * scale:
        i, j = np.unravel_index(np.argmax(np.abs(matrix - matrix.T)), matrix.shape)
        raise ParameterError(
            name,
            "a symmetric matrix",
            Described(f"{name}[{i},{j}] = {matrix[i, j]:g} but {name}[{j},{i}] = {matrix[j, i]:g}"),
        )


def symmetric_eigenvalues(matrix: np.ndarray) -> np.ndarray:
    """Eigenvalues of the symmetric part of ``matrix``, ascending.

    Examples
    --------
    >>> symmetric_eigenvalues(np.diag([3.0, 1.0])).tolist()
    [1.0, 3.0]
    """
    return np.linalg.eigvalsh(0.5 * (matrix + matrix.T))


def sparse_square_matrix(name: str, matrix: object) -> scipy.sparse.csr_array:
    """``matrix`` (sparse or dense) as a finite square CSR array with sorted, summed entries.

    Examples
    --------
    >>> sparse_square_matrix("K", np.eye(3)).nnz
    3
    """
    if scipy.sparse.issparse(matrix):
        array = scipy.sparse.csr_array(matrix, dtype=float)
        if not np.all(np.isfinite(array.data)):
            raise ParameterError(name, "finite values", Described("a sparse matrix with NaN or inf entries"))
    else:
        array = scipy.sparse.csr_array(square_matrix(name, matrix))
    if array.ndim != 2 or array.shape[0] != array.shape[1]:
        raise ParameterError(name, "a square 2-D matrix", Described(f"shape {array.shape}"))
    array.sum_duplicates()
    array.eliminate_zeros()
    array.sort_indices()
    return array


def sparse_scale(matrix: scipy.sparse.csr_array) -> float:
    """The largest absolute entry (at least the smallest normal float).

    Examples
    --------
    >>> sparse_scale(scipy.sparse.csr_array(np.array([[0.0, -4.0], [2.0, 0.0]])))
    4.0
    """
    return max(float(np.abs(matrix.data).max(initial=0.0)), np.finfo(float).tiny)


def check_sparse_symmetric(name: str, matrix: scipy.sparse.csr_array) -> None:
    """:func:`check_symmetric` for a sparse matrix, from the entries of A − Aᵀ.

    Examples
    --------
    >>> check_sparse_symmetric("C", scipy.sparse.csr_array(np.eye(2)))
    """
    diff = (matrix - matrix.T).tocoo()
    if diff.nnz == 0:
        return
    worst = int(np.argmax(np.abs(diff.data)))
    if abs(diff.data[worst]) > SYMMETRY_RTOL * sparse_scale(matrix):
        i, j = int(diff.row[worst]), int(diff.col[worst])
        raise ParameterError(
            name,
            "a symmetric matrix",
            Described(f"{name}[{i},{j}] = {matrix[i, j]:g} but {name}[{j},{i}] = {matrix[j, i]:g}"),
        )


def gershgorin_margin(matrix: scipy.sparse.csr_array) -> np.ndarray:
    """a_ii − Σ_{j≠i} |a_ij| per row: every eigenvalue is ≥ the smallest (Gershgorin).

    Examples
    --------
    >>> gershgorin_margin(scipy.sparse.csr_array(np.array([[2.0, -1.0], [-1.0, 2.0]]))).tolist()
    [1.0, 1.0]
    """
    diag = matrix.diagonal()
    return diag - (np.asarray(abs(matrix).sum(axis=1)).ravel() - np.abs(diag))


def ldl_pivots_positive(matrix: scipy.sparse.csr_array) -> bool:
    """Whether the symmetric ``matrix`` is positive definite: all LDLᵀ pivots > 0.

    A sparse LU with a symmetric fill-reducing ordering and no pivoting
    (``diag_pivot_thresh=0``) is the LDLᵀ factorisation of P A Pᵀ; a symmetric
    matrix is positive definite iff all its pivots are positive (Sylvester).
    A zero pivot (SuperLU: singular) or a row exchange means it is not.

    Examples
    --------
    >>> ldl_pivots_positive(scipy.sparse.csr_array(np.array([[2.0, 3.0], [3.0, 2.0]])))
    False
    """
    try:
        lu = scipy.sparse.linalg.splu(
            matrix.tocsc(),
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
    except RuntimeError:
        return False
    return bool(np.array_equal(lu.perm_r, lu.perm_c) and np.all(lu.U.diagonal() > 0))


def check_sparse_definite(name: str, matrix: scipy.sparse.csr_array, strict: bool) -> None:
    """Refuse a sparse symmetric matrix that is not positive definite (``strict``) or semi-definite.

    Examples
    --------
    >>> check_sparse_definite("M", scipy.sparse.csr_array(np.diag([1.0, 2.0])), strict=True)
    >>> check_sparse_definite("M", scipy.sparse.csr_array(np.diag([1.0, -2.0])), strict=True)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: M: expected a positive definite matrix, got a matrix with an LDLᵀ pivot <= 0
    """
    # Dense criterion: positive definite (strict), or lowest eigenvalue >= -1e-9·max|a_ij|.
    # Sparse: first Gershgorin (O(nnz), enough for diagonally dominant matrices: lumped and
    # consistent masses, shear-frame stiffness, Rayleigh damping), else the LDLᵀ pivots of
    # A (strict) or of A + 1e-9·max|a_ij|·I (semi-definite), which decide the same question.
    tolerance = 0.0 if strict else 1e-9 * sparse_scale(matrix)
    margin = float(gershgorin_margin(matrix).min(initial=np.inf))
    if (margin > 0) if strict else (margin >= -tolerance):
        return
    shifted = matrix + tolerance * scipy.sparse.eye_array(matrix.shape[0], format="csr")
    if not ldl_pivots_positive(shifted):
        what = "a positive definite matrix" if strict else "a positive semi-definite matrix"
        raise ParameterError(name, what, Described("a matrix with an LDLᵀ pivot <= 0"))
