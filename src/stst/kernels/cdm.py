"""The explicit CDM (paper Eqs. 2–4) compiled with numba, for dense and sparse substructures.

Importing this module imports numba (:class:`~stst.kernels.FastPathUnavailable`,
an ``ImportError``, when it is missing) and compiles each kernel on its first
call (cached on disk). The kernels work on plain arrays:

* :func:`cdm_step_dense` — one step d_{i+1} = A⁻¹ (F_i − B d_i − D d_{i−1})
  with a dense A⁻¹, B, D (what :func:`stst.integrators.cdm_coefficients` gives);
* :func:`cdm_step_sparse` — the same with B and D in CSR form (data, indices,
  indptr) and A as its band LDLᵀ factor from :func:`band_ldl`; O(nonzeros);
* :func:`cdm_step_sparse_ground` — the sparse step with the force
  F_i = −M ι a_g − e_I f_E formed inside (the step of a hybrid test);
* :func:`cdm_run_dense`, :func:`cdm_run_sparse` — a whole ground-acceleration
  record (no interface force), returning the history of chosen DOFs;
* :func:`cdm_run` — the convenience front end over :class:`CDMArrays`.

Factor of A (sparse path)
-------------------------
A = M/Δt² + C/(2Δt) is symmetric positive definite, so it is factorised once as
A = L D Lᵀ (L unit lower triangular with half-bandwidth p, from LAPACK's band
Cholesky), held as ``dinv`` = diag(D)⁻¹ (n,) and ``lower`` (n, p) with
``lower[i, k-1] = L[i, i-k]``. A solve is a forward and a backward sweep of p
multiply-adds per DOF; for a diagonal A (p = 0) it is ``r * dinv``, for a
shear frame (tridiagonal A, p = 1) one multiply-add each way, fused with the
products B d and D d_prev. Memory and time are O(n p): DOFs must be numbered
so that A is banded (a chain or a frame numbered floor by floor is).

Examples
--------
>>> import numpy as np
>>> from stst.structure import paper_frame
>>> from stst.integrators import CentralDifference
>>> arrays = cdm_arrays(paper_frame(), dt=1 / 2048)
>>> ag = np.full(200, 0.5)
>>> roof = cdm_run(arrays, ag, dofs=[2])[:, 0]
>>> cdm = CentralDifference(paper_frame(), dt=1 / 2048)
>>> ref = [cdm.step(a).d for a in ag]
>>> bool(np.allclose(roof, ref, rtol=1e-12, atol=0))
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse

from stst.errors import Described, ParameterError, check_choice, check_finite_array
from stst.kernels import cached_njit, require_numba

numba = require_numba()
njit = cached_njit(nogil=True)

__all__ = [
    "START_MODES",
    "CDMArrays",
    "band_ldl",
    "cdm_arrays",
    "cdm_run",
    "cdm_run_dense",
    "cdm_run_sparse",
    "cdm_step_dense",
    "cdm_step_sparse",
    "cdm_step_sparse_ground",
    "cdm_step_tridiagonal",
    "cdm_step_tridiagonal_ground",
    "cdm_run_tridiagonal",
    "tridiagonal_factor",
    "ldl_solve",
    "KERNELS",
]

START_MODES = ("taylor", "constant")
"""Start-ups of :func:`cdm_run`: the paper's d_{−1} = d_0 − Δt v_0 + ½Δt² a_0, or d_{−1} = d_0 (as OpenSees)."""

MAX_BAND = 256
"""Widest half-bandwidth of A that :func:`band_ldl` factorises (memory n × (p + 1))."""


@njit
def _dense_step(A_inv, B, D, d, d_prev, force, r, out):
    n = d.size
    for i in range(n):
        bd = B[i, 0] * d[0]
        for j in range(1, n):
            bd += B[i, j] * d[j]
        dd = D[i, 0] * d_prev[0]
        for j in range(1, n):
            dd += D[i, j] * d_prev[j]
        r[i] = (force[i] - bd) - dd
    for i in range(n):
        s = A_inv[i, 0] * r[0]
        for j in range(1, n):
            s += A_inv[i, j] * r[j]
        out[i] = s


@njit
def cdm_step_dense(A_inv, B, D, d, d_prev, force, out):
    """Write d_{i+1} = A⁻¹ (F_i − B d_i − D d_{i−1}) into ``out`` (dense n × n matrices).

    The operations of :func:`stst.integrators.cdm_step` in its order (each
    product's row summed from the first term, :func:`stst.arith.matvec`), so
    the two agree to the bit.
    """
    _dense_step(A_inv, B, D, d, d_prev, force, np.empty(d.size), out)


@njit
def ldl_solve(dinv, lower, x):
    """Solve A y = x in place with A = L D Lᵀ from :func:`band_ldl`."""
    n = x.size
    p = lower.shape[1]
    for i in range(n):
        s = x[i]
        for k in range(1, min(p, i) + 1):
            s -= lower[i, k - 1] * x[i - k]
        x[i] = s
    for i in range(n):
        x[i] *= dinv[i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(1, min(p, n - 1 - i) + 1):
            s -= lower[i + k, k - 1] * x[i + k]
        x[i] = s


@njit
def _sparse_step(dinv, lower, Bd, Bi, Bp, Dd, Di, Dp, d, d_prev, f_vec, f_scale, k_if, fe, out):
    # r_i = f_vec[i]·f_scale − [i = k_if]·fe − (B d)_i − (D d_prev)_i, then out = A⁻¹ r
    n = d.size
    p = lower.shape[1]
    if p == 0:
        for i in range(n):
            s = f_vec[i] * f_scale
            if i == k_if:
                s -= fe
            for q in range(Bp[i], Bp[i + 1]):
                s -= Bd[q] * d[Bi[q]]
            for q in range(Dp[i], Dp[i + 1]):
                s -= Dd[q] * d_prev[Di[q]]
            out[i] = s * dinv[i]
        return
    if p == 1:  # tridiagonal A: both sweeps one multiply-add per DOF, the forward one fused
        y_prev = 0.0
        for i in range(n):
            s = f_vec[i] * f_scale
            if i == k_if:
                s -= fe
            for q in range(Bp[i], Bp[i + 1]):
                s -= Bd[q] * d[Bi[q]]
            for q in range(Dp[i], Dp[i + 1]):
                s -= Dd[q] * d_prev[Di[q]]
            y = s - lower[i, 0] * y_prev
            out[i] = y * dinv[i]
            y_prev = y
        x = out[n - 1]
        for i in range(n - 2, -1, -1):
            x = out[i] - lower[i + 1, 0] * x
            out[i] = x
        return
    for i in range(n):
        s = f_vec[i] * f_scale
        if i == k_if:
            s -= fe
        for q in range(Bp[i], Bp[i + 1]):
            s -= Bd[q] * d[Bi[q]]
        for q in range(Dp[i], Dp[i + 1]):
            s -= Dd[q] * d_prev[Di[q]]
        out[i] = s
    ldl_solve(dinv, lower, out)


@njit
def cdm_step_sparse(
    dinv, lower, B_data, B_indices, B_indptr, D_data, D_indices, D_indptr, d, d_prev, force, out
):
    """Write d_{i+1} into ``out``: B, D as CSR arrays, A as its :func:`band_ldl` factor (dinv, lower)."""
    _sparse_step(
        dinv,
        lower,
        B_data,
        B_indices,
        B_indptr,
        D_data,
        D_indices,
        D_indptr,
        d,
        d_prev,
        force,
        1.0,
        -1,
        0.0,
        out,
    )


@njit
def cdm_step_sparse_ground(
    dinv,
    lower,
    B_data,
    B_indices,
    B_indptr,
    D_data,
    D_indices,
    D_indptr,
    Mi,
    ag,
    interface_dof,
    fe,
    d,
    d_prev,
    out,
):
    """:func:`cdm_step_sparse` with F_i = −M ι a_g − e_I f_E formed inside (``Mi`` = M ι)."""
    _sparse_step(
        dinv,
        lower,
        B_data,
        B_indices,
        B_indptr,
        D_data,
        D_indices,
        D_indptr,
        d,
        d_prev,
        Mi,
        -ag,
        interface_dof,
        fe,
        out,
    )


@njit
def tridiagonal_factor(a, b):
    """Twisted factorisation of the SPD tridiagonal A (diagonal ``a``, super-diagonal ``b``).

    Rows 0 … m−1 are eliminated downwards, rows n−1 … m+1 upwards, m = n // 2,
    and the two meet at row m, so that a solve is two independent recurrences
    (twice the speed of one LDLᵀ sweep, whose every step waits for the last).

    Returns
    -------
    piv : numpy.ndarray, shape (n,)
        Reciprocal pivots.
    lo, up : numpy.ndarray, shape (n,)
        Downward multipliers ``lo[i]`` (i = 1 … m) and upward ``up[i]`` (i = m … n−2), zero elsewhere.
    m : int
        The meeting row. A pivot ≤ 0 (A not positive definite) gives ``m = -1``.
    """
    n = a.size
    m = n // 2
    piv = np.empty(n)
    lo = np.zeros(n)
    up = np.zeros(n)
    prev = 0.0
    for i in range(m):
        p = a[i]
        if i > 0:
            lo[i] = b[i - 1] / prev
            p -= lo[i] * b[i - 1]
        if not p > 0:
            return piv, lo, up, -1
        piv[i] = 1.0 / p
        prev = p
    top = prev
    prev = 0.0
    for i in range(n - 1, m, -1):
        p = a[i]
        if i < n - 1:
            up[i] = b[i] / prev
            p -= up[i] * b[i]
        if not p > 0:
            return piv, lo, up, -1
        piv[i] = 1.0 / p
        prev = p
    g = a[m]
    if m > 0:
        lo[m] = b[m - 1] / top
        g -= lo[m] * b[m - 1]
    if m < n - 1:
        up[m] = b[m] / prev
        g -= up[m] * b[m]
    if not g > 0:
        return piv, lo, up, -1
    piv[m] = 1.0 / g
    return piv, lo, up, m


@njit
def _tri_step_small(piv, lo, up, m, Bd, Bs, Dd, Ds, f_vec, f_scale, k_if, fe, d, d_prev, out):
    # any n ≥ 1, with bounds tests: the right-hand side first, then the two-sided sweeps
    n = d.size
    for i in range(n):
        s = f_vec[i] * f_scale
        if i == k_if:
            s -= fe
        bd = Bd[i] * d[i]
        dd = Dd[i] * d_prev[i]
        if i > 0:
            bd += Bs[i - 1] * d[i - 1]
            dd += Ds[i - 1] * d_prev[i - 1]
        if i < n - 1:
            bd += Bs[i] * d[i + 1]
            dd += Ds[i] * d_prev[i + 1]
        out[i] = (s - bd) - dd
    y = 0.0
    for i in range(m):
        y = out[i] - lo[i] * y
        out[i] = y
    z = 0.0
    for k in range(n - 1, m, -1):
        z = out[k] - up[k] * z
        out[k] = z
    x = (out[m] - lo[m] * y - up[m] * z) * piv[m]
    out[m] = x
    xt = x
    for i in range(m - 1, -1, -1):
        xt = out[i] * piv[i] - lo[i + 1] * xt
        out[i] = xt
    xb = x
    for k in range(m + 1, n):
        xb = out[k] * piv[k] - up[k - 1] * xb
        out[k] = xb


@njit
def _tri_step(piv, lo, up, m, Bd, Bs, Dd, Ds, f_vec, f_scale, k_if, fe, d, d_prev, out):
    # r_i = f_vec[i]·f_scale − [i = k_if]·fe − (B d)_i − (D d_prev)_i in one pass (no recurrence,
    # so it vectorises), then out = A⁻¹ r by the twisted factor: rows 0 … m−1 downwards and
    # n−1 … m+1 upwards side by side (two independent recurrences), then from row m outwards.
    n = d.size
    if n < 4:
        _tri_step_small(piv, lo, up, m, Bd, Bs, Dd, Ds, f_vec, f_scale, k_if, fe, d, d_prev, out)
        return
    e = n - 1
    out[0] = (f_vec[0] * f_scale - (Bd[0] * d[0] + Bs[0] * d[1])) - (Dd[0] * d_prev[0] + Ds[0] * d_prev[1])
    for i in range(1, e):
        bd = Bs[i - 1] * d[i - 1] + Bd[i] * d[i] + Bs[i] * d[i + 1]
        dd = Ds[i - 1] * d_prev[i - 1] + Dd[i] * d_prev[i] + Ds[i] * d_prev[i + 1]
        out[i] = (f_vec[i] * f_scale - bd) - dd
    out[e] = (f_vec[e] * f_scale - (Bs[e - 1] * d[e - 1] + Bd[e] * d[e])) - (
        Ds[e - 1] * d_prev[e - 1] + Dd[e] * d_prev[e]
    )
    if 0 <= k_if < n:  # the interface row again, with its force first (the order of stst.integrators)
        k = k_if
        s = f_vec[k] * f_scale - fe
        bd = Bd[k] * d[k]
        dd = Dd[k] * d_prev[k]
        if k > 0:
            bd = Bs[k - 1] * d[k - 1] + bd
            dd = Ds[k - 1] * d_prev[k - 1] + dd
        if k < e:
            bd += Bs[k] * d[k + 1]
            dd += Ds[k] * d_prev[k + 1]
        out[k] = (s - bd) - dd
    both = n - 1 - m  # rows below m; the rows above are as many or one more
    y = 0.0
    z = 0.0
    k = e
    for i in range(both):
        y = out[i] - lo[i] * y
        out[i] = y
        z = out[k] - up[k] * z
        out[k] = z
        k -= 1
    for i in range(both, m):
        y = out[i] - lo[i] * y
        out[i] = y
    x = (out[m] - lo[m] * y - up[m] * z) * piv[m]
    out[m] = x
    xt = x
    xb = x
    k = m + 1
    for i in range(m - 1, m - 1 - both, -1):  # the two back substitutions side by side
        xt = out[i] * piv[i] - lo[i + 1] * xt
        out[i] = xt
        xb = out[k] * piv[k] - up[k - 1] * xb
        out[k] = xb
        k += 1
    for i in range(m - 1 - both, -1, -1):
        xt = out[i] * piv[i] - lo[i + 1] * xt
        out[i] = xt


@njit
def cdm_step_tridiagonal(piv, lo, up, m, B_diag, B_off, D_diag, D_off, d, d_prev, force, out):
    """:func:`cdm_step_sparse` for tridiagonal A, B, D (a shear frame): O(n), no index arrays.

    B is given by its diagonal ``B_diag`` (n,) and its off-diagonal
    ``B_off[i] = B[i, i+1] = B[i+1, i]`` (n − 1,) (M, C, K are symmetric), D
    likewise; A by its :func:`tridiagonal_factor` ``(piv, lo, up, m)``.
    """
    _tri_step(piv, lo, up, m, B_diag, B_off, D_diag, D_off, force, 1.0, -1, 0.0, d, d_prev, out)


@njit
def cdm_step_tridiagonal_ground(
    piv, lo, up, m, B_diag, B_off, D_diag, D_off, Mi, ag, interface_dof, fe, d, d_prev, out
):
    """:func:`cdm_step_tridiagonal` with F_i = −M ι a_g − e_I f_E formed inside (``Mi`` = M ι)."""
    _tri_step(piv, lo, up, m, B_diag, B_off, D_diag, D_off, Mi, -ag, interface_dof, fe, d, d_prev, out)


@njit
def cdm_run_tridiagonal(piv, lo, up, m, B_diag, B_off, D_diag, D_off, Mi, ag, d0, d_prev0, dofs):
    """:func:`cdm_run_dense` for tridiagonal A, B, D."""
    n_steps = ag.size
    history = np.empty((n_steps, dofs.size))
    d = d0.copy()
    d_prev = d_prev0.copy()
    out = np.empty(d.size)
    for i in range(n_steps):
        for j in range(dofs.size):
            history[i, j] = d[dofs[j]]
        if i == n_steps - 1:
            break
        _tri_step(piv, lo, up, m, B_diag, B_off, D_diag, D_off, Mi, -ag[i], -1, 0.0, d, d_prev, out)
        d_prev, d, out = d, out, d_prev
    return history


@njit
def cdm_run_dense(A_inv, B, D, Mi, ag, d0, d_prev0, dofs):
    """Integrate the record ``ag`` (F_i = −M ι a_{g,i}); rows d_0 … d_{N−1} at ``dofs``."""
    n_steps = ag.size
    history = np.empty((n_steps, dofs.size))
    d = d0.copy()
    d_prev = d_prev0.copy()
    out = np.empty(d.size)
    force = np.empty(d.size)
    work = np.empty(d.size)
    for i in range(n_steps):
        for j in range(dofs.size):
            history[i, j] = d[dofs[j]]
        if i == n_steps - 1:
            break
        for q in range(d.size):
            force[q] = Mi[q] * -ag[i]
        _dense_step(A_inv, B, D, d, d_prev, force, work, out)
        d_prev, d, out = d, out, d_prev
    return history


@njit
def cdm_run_sparse(
    dinv, lower, B_data, B_indices, B_indptr, D_data, D_indices, D_indptr, Mi, ag, d0, d_prev0, dofs
):
    """:func:`cdm_run_dense` for a sparse structure."""
    n_steps = ag.size
    history = np.empty((n_steps, dofs.size))
    d = d0.copy()
    d_prev = d_prev0.copy()
    out = np.empty(d.size)
    for i in range(n_steps):
        for j in range(dofs.size):
            history[i, j] = d[dofs[j]]
        if i == n_steps - 1:
            break
        _sparse_step(
            dinv,
            lower,
            B_data,
            B_indices,
            B_indptr,
            D_data,
            D_indices,
            D_indptr,
            d,
            d_prev,
            Mi,
            -ag[i],
            -1,
            0.0,
            out,
        )
        d_prev, d, out = d, out, d_prev
    return history


def band_ldl(A: object) -> tuple[np.ndarray, np.ndarray]:
    """Band LDLᵀ factor of a symmetric positive definite A: ``(dinv, lower)``.

    From LAPACK's band Cholesky A = Uᵀ U (``scipy.linalg.cholesky_banded``):
    D = diag(U)², L[i, j] = U[j, i] / U[j, j].

    Parameters
    ----------
    A : scipy.sparse matrix or array_like, shape (n, n)
        Half-bandwidth p ≤ :data:`MAX_BAND`.

    Returns
    -------
    dinv : numpy.ndarray, shape (n,)
        1 / D_ii.
    lower : numpy.ndarray, shape (n, p)
        ``lower[i, k-1] = L[i, i-k]`` (zero where i < k).

    Examples
    --------
    >>> import numpy as np
    >>> dinv, lower = band_ldl(np.array([[4.0, 2.0], [2.0, 5.0]]))   # L = [[1, 0], [0.5, 1]], D = (4, 4)
    >>> dinv.tolist(), lower.tolist()
    ([0.25, 0.25], [[0.0], [0.5]])
    """
    A = scipy.sparse.csr_array(A, dtype=float)
    n = A.shape[0]
    coo = A.tocoo()
    p = int(np.abs(coo.row - coo.col).max(initial=0))
    if p == 0:
        diag = A.diagonal()
        if np.any(diag <= 0):
            raise ParameterError("A", "a positive definite matrix", Described("a diagonal entry <= 0"))
        return 1.0 / diag, np.zeros((n, 0))
    if p > MAX_BAND:
        raise ParameterError(
            "A",
            f"a band matrix of half-bandwidth <= {MAX_BAND} (number the DOFs so that it is banded)",
            Described(f"half-bandwidth {p}"),
        )
    keep = coo.row <= coo.col
    ab = np.zeros((p + 1, n))
    ab[p + coo.row[keep] - coo.col[keep], coo.col[keep]] = coo.data[keep]
    try:
        cb = scipy.linalg.cholesky_banded(ab, lower=False, check_finite=False)
    except np.linalg.LinAlgError as exc:
        raise ParameterError(
            "A", "a positive definite matrix", Described("a failed Cholesky factorisation")
        ) from exc
    u = cb[p]
    lower = np.zeros((n, p))
    for k in range(1, p + 1):  # L[i, i-k] = U[i-k, i] / U[i-k, i-k] = cb[p-k, i] / u[i-k]
        lower[k:, k - 1] = cb[p - k, k:] / u[:-k]
    return 1.0 / u**2, lower


KERNELS = ("auto", "dense", "csr", "tridiagonal")
"""Choices of :func:`cdm_arrays`: the dense kernels, the CSR ones (any band) or the tridiagonal ones."""


@dataclass(frozen=True, eq=False)
class CDMArrays:
    """The arrays the compiled CDM kernels of one structure and step use.

    Attributes
    ----------
    dt : float
        Step [s].
    kind : {'dense', 'csr', 'tridiagonal'}
        Which kernels apply.
    A_inv, B, D : numpy.ndarray or None
        ``'dense'``: the coefficients of :func:`stst.integrators.cdm_coefficients`.
    dinv, lower, B_csr, D_csr : numpy.ndarray, tuple or None
        ``'csr'``: the :func:`band_ldl` factor of A and ``(data, indices, indptr)`` of B and D.
    tri : tuple or None
        ``'tridiagonal'``: ``(piv, lo, up, m, B_diag, B_off, D_diag, D_off)``, see
        :func:`cdm_step_tridiagonal`.
    Mi : numpy.ndarray
        M ι, so that the ground force is −Mi a_g.
    interface_dof : int
    structure : Structure

    Examples
    --------
    >>> import numpy as np
    >>> from stst.structure import uniform_shear_frame
    >>> arrays = cdm_arrays(uniform_shear_frame(1000, 357.5, 586_500.0), dt=1 / 1024)
    >>> arrays.kind, arrays.n_dof
    ('tridiagonal', 1000)
    >>> d, d_prev, out = np.zeros(1000), np.zeros(1000), np.empty(1000)
    >>> arrays.step_ground(0.0, 100.0, d, d_prev, out)    # 100 N at the roof, from rest
    >>> bool(out[-1] < 0 and abs(out[0]) < 1e-300)        # the roof moves, the base not yet
    True
    """

    dt: float
    kind: str
    Mi: np.ndarray
    interface_dof: int
    structure: object
    A_inv: np.ndarray | None = None
    B: np.ndarray | None = None
    D: np.ndarray | None = None
    dinv: np.ndarray | None = None
    lower: np.ndarray | None = None
    B_csr: tuple | None = None
    D_csr: tuple | None = None
    tri: tuple | None = None

    @property
    def n_dof(self) -> int:
        """Number of DOFs."""
        return self.Mi.size

    def step(self, d: np.ndarray, d_prev: np.ndarray, force: np.ndarray, out: np.ndarray) -> None:
        """One compiled step d_{i+1} → ``out`` from d_i, d_{i−1} and the net force."""
        if self.kind == "tridiagonal":
            cdm_step_tridiagonal(*self.tri, d, d_prev, force, out)
        elif self.kind == "csr":
            cdm_step_sparse(self.dinv, self.lower, *self.B_csr, *self.D_csr, d, d_prev, force, out)
        else:
            cdm_step_dense(self.A_inv, self.B, self.D, d, d_prev, force, out)

    def step_ground(self, ag: float, fe: float, d: np.ndarray, d_prev: np.ndarray, out: np.ndarray) -> None:
        """One compiled step with the force F = −M ι a_g − e_I f_E (formed inside the sparse kernels)."""
        if self.kind == "tridiagonal":
            cdm_step_tridiagonal_ground(*self.tri, self.Mi, ag, self.interface_dof, fe, d, d_prev, out)
        elif self.kind == "csr":
            cdm_step_sparse_ground(
                self.dinv,
                self.lower,
                *self.B_csr,
                *self.D_csr,
                self.Mi,
                ag,
                self.interface_dof,
                fe,
                d,
                d_prev,
                out,
            )
        else:
            force = self.Mi * -ag
            force[self.interface_dof] -= fe
            cdm_step_dense(self.A_inv, self.B, self.D, d, d_prev, force, out)


def _csr(matrix: scipy.sparse.csr_array) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    matrix = scipy.sparse.csr_array(matrix)
    matrix.sort_indices()
    return (
        np.ascontiguousarray(matrix.data, dtype=float),
        np.ascontiguousarray(matrix.indices),
        np.ascontiguousarray(matrix.indptr),
    )


def _bandwidth(matrix: scipy.sparse.csr_array) -> int:
    coo = matrix.tocoo()
    return int(np.abs(coo.row - coo.col).max(initial=0))


def _two_bands(matrix: scipy.sparse.csr_array) -> tuple[np.ndarray, np.ndarray]:
    off = matrix.diagonal(1) if matrix.shape[0] > 1 else np.zeros(0)
    return np.ascontiguousarray(matrix.diagonal()), np.ascontiguousarray(off)


def cdm_arrays(
    structure: object, dt: float, *, kernel: str = "auto", check_stability: bool = True
) -> CDMArrays:
    """Prepare the compiled CDM of ``structure`` at step ``dt`` (A factorised once).

    Parameters
    ----------
    structure : Structure
        Dense or sparse (see :class:`stst.structure.Structure`).
    dt : float
        Step [s].
    kernel : {'auto', 'dense', 'csr', 'tridiagonal'}
        ``'auto'``: dense kernels for a dense structure; for a sparse one the
        tridiagonal kernels when A, B and D are all tridiagonal (a shear frame
        or chain), the CSR kernels otherwise.
    check_stability : bool
        Refuse ``dt`` ≥ the stability limit (as :class:`stst.integrators.CentralDifference`).

    Returns
    -------
    CDMArrays

    Examples
    --------
    >>> from stst.structure import paper_frame, uniform_shear_frame
    >>> cdm_arrays(paper_frame(), 1 / 2048).kind
    'dense'
    >>> frame = uniform_shear_frame(50, 357.5, 586_500.0)
    >>> cdm_arrays(frame, 1 / 1024).kind, cdm_arrays(frame, 1 / 1024, kernel="csr").kind
    ('tridiagonal', 'csr')
    >>> cdm_arrays(frame, 0.05)
    Traceback (most recent call last):
    ...
    stst.errors.StabilityError: dt: expected dt < 2/omega_max = 0.024701 s, got 0.05
    """
    from stst.errors import StabilityError, check_positive
    from stst.integrators import cdm_matrices, stability_limit
    from stst.structure import Structure

    if not isinstance(structure, Structure):
        raise ParameterError("structure", "a stst.structure.Structure", Described(type(structure).__name__))
    dt = check_positive("dt", dt)
    check_choice("kernel", kernel, KERNELS)
    if check_stability:
        limit = stability_limit(structure)
        if dt >= limit:
            raise StabilityError("dt", f"dt < 2/omega_max = {limit:.6f} s", dt)
    M, C, K = structure.M, structure.C, structure.K
    if kernel == "dense" and structure.is_sparse:
        M, C, K = M.toarray(), C.toarray(), K.toarray()
    elif kernel in ("csr", "tridiagonal") and not structure.is_sparse:
        M, C, K = (scipy.sparse.csr_array(x) for x in (M, C, K))
    A, B, D = cdm_matrices(M, C, K, dt)
    Mi = np.ascontiguousarray(M @ structure.influence, dtype=float)
    common = {"dt": dt, "Mi": Mi, "interface_dof": structure.interface_dof, "structure": structure}
    if not scipy.sparse.issparse(A):
        return CDMArrays(
            kind="dense",
            A_inv=np.ascontiguousarray(np.linalg.inv(A)),
            B=np.ascontiguousarray(B),
            D=np.ascontiguousarray(D),
            **common,
        )
    narrow = max(_bandwidth(A), _bandwidth(B), _bandwidth(D)) <= 1
    if kernel == "tridiagonal" and not narrow:
        raise ParameterError("kernel", "'tridiagonal' only for tridiagonal M, C, K", kernel)
    if narrow and kernel != "csr":
        a = np.ascontiguousarray(A.diagonal())
        b = np.ascontiguousarray(A.diagonal(1)) if A.shape[0] > 1 else np.zeros(0)
        piv, lo, up, m = tridiagonal_factor(a, b)
        if m < 0:
            raise ParameterError("A", "a positive definite matrix", Described("a pivot <= 0"))
        return CDMArrays(kind="tridiagonal", tri=(piv, lo, up, m, *_two_bands(B), *_two_bands(D)), **common)
    dinv, lower = band_ldl(A)
    return CDMArrays(kind="csr", dinv=dinv, lower=lower, B_csr=_csr(B), D_csr=_csr(D), **common)


def cdm_run(
    arrays: CDMArrays,
    ag: object,
    *,
    dofs: object = None,
    d0: object = None,
    v0: object = None,
    start: str = "taylor",
) -> np.ndarray:
    """Integrate a ground-acceleration record with the compiled CDM (no interface force).

    Parameters
    ----------
    arrays : CDMArrays
        From :func:`cdm_arrays`.
    ag : array_like, shape (N,)
        Ground acceleration [m/s²] at t_k = k Δt.
    dofs : array_like of int, optional
        DOFs to record; all by default.
    d0, v0 : array_like, shape (n,), optional
        Initial displacement and velocity (zero by default).
    start : {'taylor', 'constant'}
        d_{−1} = d_0 − Δt v_0 + ½Δt² a_0 (the paper's, as
        :class:`stst.integrators.CentralDifference`), or d_{−1} = d_0 (OpenSees'
        ``CentralDifference``, which ignores v_0).

    Returns
    -------
    numpy.ndarray, shape (N, len(dofs))
        d_0 … d_{N−1} at ``dofs``, the rows of :func:`stst.integrators.response`.

    Examples
    --------
    >>> import numpy as np
    >>> from stst.structure import uniform_shear_frame
    >>> from stst.integrators import response
    >>> frame = uniform_shear_frame(20_000, 357.5, 586_500.0)
    >>> ag = np.full(1024, 0.5)                              # 1 s of a 0.5 m/s² step
    >>> roof = cdm_run(cdm_arrays(frame, 1 / 1024), ag, dofs=[-1])
    >>> roof.shape
    (1024, 1)
    >>> small = uniform_shear_frame(30, 357.5, 586_500.0)
    >>> ours = cdm_run(cdm_arrays(small, 1 / 1024), ag)
    >>> bool(np.allclose(ours, response(small, ag, 1 / 1024).d, rtol=0, atol=1e-12 * np.abs(ours).max()))
    True
    """
    from stst.integrators import cdm_start

    check_choice("start", start, START_MODES)
    ag = np.ascontiguousarray(check_finite_array("ag", ag, ndim=1))
    n = arrays.n_dof
    d0 = np.zeros(n) if d0 is None else check_finite_array("d0", d0, shape=(n,))
    v0 = np.zeros(n) if v0 is None else check_finite_array("v0", v0, shape=(n,))
    index = np.arange(n) if dofs is None else np.asarray(dofs, dtype=np.int64).ravel()
    if index.size == 0 or np.any(index < -n) or np.any(index >= n):
        raise ParameterError("dofs", f"DOF indices in [0, {n - 1}]", dofs)
    index = np.ascontiguousarray(index % n, dtype=np.int64)
    if start == "taylor" and ag.size:
        s = arrays.structure
        d_prev, _ = cdm_start(s.M, s.C, s.K, arrays.dt, d0, v0, -arrays.Mi * ag[0])
    else:
        d_prev = d0.copy()
    d0 = np.ascontiguousarray(d0, dtype=float)
    d_prev = np.ascontiguousarray(d_prev, dtype=float)
    if arrays.kind == "tridiagonal":
        return cdm_run_tridiagonal(*arrays.tri, arrays.Mi, ag, d0, d_prev, index)
    if arrays.kind == "csr":
        return cdm_run_sparse(
            arrays.dinv, arrays.lower, *arrays.B_csr, *arrays.D_csr, arrays.Mi, ag, d0, d_prev, index
        )
    return cdm_run_dense(arrays.A_inv, arrays.B, arrays.D, arrays.Mi, ag, d0, d_prev, index)
