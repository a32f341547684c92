"""Time integration of the numerical substructure: the paper's explicit central difference method.

The central difference method (CDM, paper Eqs. 2–4) advances

    d_{i+1} = (M/Δt² + C/(2Δt))⁻¹ [F_i − (K − 2M/Δt²) d_i − (M/Δt² − C/(2Δt)) d_{i−1} − F_{E,i}]

with F_i = −M ι a_{g,i} and F_{E,i} = e_I f_{E,i} the measured interface force.
Once d_{i+1} is known, at t_i, the explicit targets of the interval [t_i, t_{i+1}]
follow (Eqs. 6–8):

    d_EC,i = d^I_i,   v_EC,i = (d^I_{i+1} − d^I_{i−1}) / (2Δt),
    a_EC,i+1 = (d^I_{i+1} − 2 d^I_i + d^I_{i−1}) / Δt²,

which :mod:`stst.profiles` turns into commands at the controller's samples.
Start-up (i = 0): d_{−1} = d_0 − Δt v_0 + ½Δt² a_0 with a_0 from the equation of
motion, so that Eq. 2 and Eq. 3 reproduce v_0 and a_0 exactly.

The CDM is stable for Δt < 2/ω_max (for any classical damping); a larger step is
refused with :class:`~stst.errors.StabilityError`.

The numbers are plain functions (:func:`cdm_coefficients`, :func:`cdm_step`)
over arrays so that a compiled loop can call them; :class:`CentralDifference`
only holds the parameters and the two displacement vectors of state.

Sparse substructures (``scipy.sparse`` M, C, K, see :class:`~stst.structure.Structure`)
step in O(nonzeros): A is factorised once, as the reciprocal of its diagonal
when A is diagonal (lumped mass, mass-proportional or no damping), otherwise by
a sparse LDLᵀ (``scipy.sparse.linalg.splu`` with a symmetric ordering; A is
symmetric positive definite) whose triangular solves are applied each step —
see :class:`SparseInverse`. The compiled kernels (:mod:`stst.kernels.cdm`)
factor A as a band matrix instead. The stability limit of a sparse structure
is bracketed by positive-definiteness tests of σM − K, without eigenvalues
(:func:`stability_limit`).

Examples
--------
>>> import numpy as np
>>> from stst.structure import paper_frame
>>> cdm = CentralDifference(paper_frame(), dt=1 / 256)
>>> cdm.reset()
>>> targets = cdm.step(ag=0.1, fe=0.0)
>>> targets.d, targets.v            # at rest at t_0
(0.0, 0.0)
>>> round(targets.a, 6)             # a_EC,1 = a^I_0 = -a_g (relative coordinates)
-0.1
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.csgraph
import scipy.sparse.linalg

from stst.arith import matvec
from stst.discretise import foh_matrices
from stst.errors import (
    Described,
    ParameterError,
    StabilityError,
    check_choice,
    check_finite_array,
    check_positive,
)
from stst.forms import CDMForm
from stst.structure import Structure, modes

__all__ = [
    "StepTargets",
    "CentralDifference",
    "Response",
    "cdm_matrices",
    "cdm_coefficients",
    "cdm_step",
    "cdm_start",
    "SparseInverse",
    "stability_limit",
    "period_error",
    "response",
    "INTEGRATION_METHODS",
]

INTEGRATION_METHODS = ("cdm", "exact")
"""Methods of :func:`response`: the paper's CDM, or the exact solution for piecewise-linear loads."""


_BISECTION_RTOL = 1e-10
"""Relative width of the certified bracket of ω²_max that :func:`stability_limit` stops at."""

_BAND_MAX_ENTRIES = 50_000_000
"""Beyond n × (bandwidth + 1) entries the certificates use a sparse LDLᵀ instead of a band Cholesky."""


def _bandwidth(*matrices: scipy.sparse.csr_array) -> int:
    width = 0
    for matrix in matrices:
        coo = matrix.tocoo()
        if coo.nnz:
            width = max(width, int(np.abs(coo.row - coo.col).max()))
    return width


def _upper_band(matrix: scipy.sparse.csr_array, p: int) -> np.ndarray:
    """LAPACK upper band storage ``ab[p + i − j, j] = a_ij`` (i ≤ j) of a symmetric matrix."""
    coo = matrix.tocoo()
    keep = coo.row <= coo.col
    ab = np.zeros((p + 1, matrix.shape[0]))
    ab[p + coo.row[keep] - coo.col[keep], coo.col[keep]] = coo.data[keep]
    return ab


def _largest_sparse_eigenvalue(K: scipy.sparse.csr_array, M: scipy.sparse.csr_array) -> float:
    """A certified upper bound, within a relative 1e-10, of λ_max of K φ = λ M φ (K ⪰ 0, M ≻ 0).

    Sylvester's law of inertia: σ > λ_max exactly when σ M − K is positive
    definite, which a Cholesky factorisation decides (in O(n p²) for a band of
    half-width p, after a reverse Cuthill–McKee reordering when that narrows it).
    K_ii / M_ii ≤ λ_max (a Rayleigh quotient) starts the bracket, doubling
    finds a certified upper end, bisection narrows it; the upper end is returned.
    """
    from stst.matrix_checks import ldl_pivots_positive

    diag_k, diag_m = K.diagonal(), M.diagonal()
    low = float(np.max(diag_k / diag_m, initial=0.0))
    if low <= 0:  # a semi-definite K with a zero diagonal is zero
        return 0.0
    p = _bandwidth(K, M)
    if p > 16:
        perm = scipy.sparse.csgraph.reverse_cuthill_mckee(
            scipy.sparse.csr_array(abs(K) + abs(M)), symmetric_mode=True
        )
        K2, M2 = K[perm][:, perm], M[perm][:, perm]
        if _bandwidth(K2, M2) < p:
            K, M, p = K2, M2, _bandwidth(K2, M2)
    n = M.shape[0]
    if n * (p + 1) <= _BAND_MAX_ENTRIES:
        band_k, band_m = _upper_band(K, p), _upper_band(M, p)

        def above(sigma: float) -> bool:
            try:
                scipy.linalg.cholesky_banded(sigma * band_m - band_k, lower=False, check_finite=False)
            except np.linalg.LinAlgError:
                return False
            return True
    else:

        def above(sigma: float) -> bool:
            return ldl_pivots_positive(scipy.sparse.csr_array(sigma * M - K))

    high = 2.0 * low
    while not above(high):
        low, high = high, 2.0 * high
    while high - low > _BISECTION_RTOL * high:
        mid = 0.5 * (low + high)
        if above(mid):
            high = mid
        else:
            low = mid
    return high


def stability_limit(structure: Structure) -> float:
    """Largest stable CDM step 2/ω_max [s] of ``structure``.

    For a dense structure ω_max comes from all the eigenvalues of K φ = ω² M φ.
    For a sparse one no eigenvalue is computed: ω²_max is bracketed by Sylvester's
    law of inertia — σ > ω²_max exactly when σ M − K is positive definite, which
    a band Cholesky factorisation of σ M − K decides in O(n × bandwidth²)
    (after a reverse Cuthill–McKee reordering; a sparse LDLᵀ when the band is
    still too wide) — starting from the Rayleigh quotient max K_ii/M_ii ≤ ω²_max,
    doubling to a certified upper end and bisecting to a relative width of 1e-10.
    The certified upper end is used, so the limit is never above the true one
    and below it by at most 5e-11 relative. (Lanczos iteration, ``eigsh``, is
    slow here: the top of a long chain's spectrum is tightly clustered.)

    Parameters
    ----------
    structure : Structure

    Returns
    -------
    float
        ``inf`` when the structure has no elastic mode.

    Examples
    --------
    >>> from stst.structure import paper_frame, uniform_shear_frame
    >>> round(stability_limit(paper_frame()), 5)
    0.02785
    >>> round(stability_limit(uniform_shear_frame(100_000, 1000.0, 1e6, damping_ratio=0.0)), 6)   # ≈ 2/(2√(k/m))
    0.031623
    """
    if structure.is_sparse:
        lam = (
            _largest_sparse_eigenvalue(structure.K, structure.M)
            if structure.n_dof > 1
            else float(structure.K.diagonal()[0] / structure.M.diagonal()[0])
        )
        omega_max = float(np.sqrt(max(lam, 0.0)))
    else:
        omega_max = float(modes(structure).omega.max())
    return np.inf if omega_max == 0 else 2.0 / omega_max


def period_error(omega: float, dt: float) -> float:
    """Relative period elongation T̄/T − 1 of the undamped CDM.

    The CDM recurrence d_{n+1} = (2 − ω²Δt²) d_n − d_{n−1} has the discrete
    frequency Ω̄ with sin(Ω̄Δt/2) = ωΔt/2, hence
    T̄/T = (ωΔt/2) / arcsin(ωΔt/2) ≈ 1 − (ωΔt)²/24 (the CDM *shortens* the period).

    Parameters
    ----------
    omega : float
        Natural circular frequency [rad/s].
    dt : float
        Time step [s], with ωΔt < 2.

    Returns
    -------
    float

    Examples
    --------
    >>> e = period_error(2 * 3.141592653589793, 0.01)
    >>> round(e, 6), round(-(2 * 3.141592653589793 * 0.01) ** 2 / 24, 6)
    (-0.000165, -0.000164)
    """
    omega = check_positive("omega", omega)
    dt = check_positive("dt", dt)
    x = omega * dt / 2
    if x >= 1:
        raise StabilityError("dt", f"dt < 2/omega = {2 / omega:.6g} s", dt)
    return float(x / np.arcsin(x) - 1.0)


class SparseInverse:
    """A⁻¹ of a sparse symmetric positive definite A, factorised once and applied as ``A_inv @ r``.

    A diagonal A is kept as the reciprocal of its diagonal (one multiplication
    per DOF); any other A is factorised by SuperLU (``splu``) with a symmetric
    minimum-degree ordering and no pivoting — an LDLᵀ factorisation, stable
    because A is positive definite — and each product is two sparse triangular
    solves, O(nonzeros of the factor): for a banded A, O(n × bandwidth).

    Parameters
    ----------
    A : scipy.sparse matrix, shape (n, n)

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> inv = SparseInverse(sp.csr_array(np.array([[4.0, 1.0], [1.0, 3.0]])))
    >>> (inv @ np.array([5.0, 4.0])).round(12).tolist(), inv.diagonal
    ([1.0, 1.0], False)
    >>> SparseInverse(sp.diags_array([2.0, 4.0])) @ np.array([1.0, 1.0])
    array([0.5 , 0.25])
    """

    def __init__(self, A: object):
        A = scipy.sparse.csr_array(A, dtype=float)
        self.A = A
        self.shape = A.shape
        coo = A.tocoo()
        self.diagonal = bool(np.all(coo.row == coo.col))
        if self.diagonal:
            self.reciprocal = 1.0 / A.diagonal()
            self._lu = None
        else:
            self.reciprocal = None
            self._lu = scipy.sparse.linalg.splu(
                A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
            )

    def __matmul__(self, r: np.ndarray) -> np.ndarray:
        if self.diagonal:
            return self.reciprocal * r if np.ndim(r) == 1 else self.reciprocal[:, None] * r
        return self._lu.solve(np.asarray(r, dtype=float))


def cdm_matrices(M: object, C: object, K: object, dt: float) -> tuple:
    """A = M/Δt² + C/(2Δt), B = K − 2M/Δt², D = M/Δt² − C/(2Δt); CSR arrays when any input is sparse.

    The matrices of the CDM step before A is inverted or factorised
    (:func:`cdm_coefficients`).

    Parameters
    ----------
    M, C, K : numpy.ndarray or scipy.sparse matrix, shape (n, n)
    dt : float

    Returns
    -------
    tuple
        ``(A, B, D)``: dense arrays, or ``scipy.sparse.csr_array`` when any of
        M, C, K is sparse.

    Examples
    --------
    >>> import numpy as np
    >>> A, B, D = cdm_matrices(np.eye(1), np.eye(1), 4 * np.eye(1), 0.5)
    >>> float(A[0, 0]), float(B[0, 0]), float(D[0, 0])
    (5.0, -4.0, 3.0)
    >>> import scipy.sparse
    >>> type(cdm_matrices(scipy.sparse.eye(2), np.zeros((2, 2)), np.eye(2), 0.5)[0]).__name__
    'csr_array'
    """
    if any(scipy.sparse.issparse(x) for x in (M, C, K)):
        M, C, K = (scipy.sparse.csr_array(x, dtype=float) for x in (M, C, K))
        return (
            scipy.sparse.csr_array(M / dt**2 + C / (2 * dt)),
            scipy.sparse.csr_array(K - 2 * M / dt**2),
            scipy.sparse.csr_array(M / dt**2 - C / (2 * dt)),
        )
    return M / dt**2 + C / (2 * dt), K - 2 * M / dt**2, M / dt**2 - C / (2 * dt)


def cdm_coefficients(M: np.ndarray, C: np.ndarray, K: np.ndarray, dt: float) -> tuple[np.ndarray, ...]:
    """Precompute the CDM update matrices for step ``dt``.

    Returns ``(A_inv, B, D)`` with A = M/Δt² + C/(2Δt), B = K − 2M/Δt² and
    D = M/Δt² − C/(2Δt), so that d_{i+1} = A⁻¹ (F_i − B d_i − D d_{i−1}).

    Parameters
    ----------
    M, C, K : numpy.ndarray or scipy.sparse matrix, shape (n, n)
        When any is sparse, ``A_inv`` is a :class:`SparseInverse` (A factorised
        once) and B, D are ``scipy.sparse.csr_array``.
    dt : float

    Returns
    -------
    tuple of numpy.ndarray

    Examples
    --------
    >>> import numpy as np
    >>> A_inv, B, D = cdm_coefficients(np.eye(1), np.zeros((1, 1)), 4 * np.eye(1), 0.5)
    >>> float(A_inv[0, 0]), float(B[0, 0]), float(D[0, 0])
    (0.25, -4.0, 4.0)
    """
    A, B, D = cdm_matrices(M, C, K, dt)
    if scipy.sparse.issparse(A):
        return SparseInverse(A), B, D
    return np.linalg.inv(A), B, D


def cdm_step(
    A_inv: np.ndarray, B: np.ndarray, D: np.ndarray, d: np.ndarray, d_prev: np.ndarray, force: np.ndarray
) -> np.ndarray:
    """One CDM step, Eq. 4: return d_{i+1} from d_i, d_{i−1} and the net force F_i − F_{E,i}.

    Parameters
    ----------
    A_inv, B, D : numpy.ndarray, shape (n, n)
        From :func:`cdm_coefficients` (a :class:`SparseInverse` and CSR arrays
        for a sparse structure: the step then costs O(nonzeros)).
    d, d_prev : numpy.ndarray, shape (n,)
        d_i and d_{i−1}.
    force : numpy.ndarray, shape (n,)
        F_i − F_{E,i} [N].

    Returns
    -------
    numpy.ndarray, shape (n,)

    Examples
    --------
    >>> import numpy as np
    >>> co = cdm_coefficients(np.eye(1), np.zeros((1, 1)), np.eye(1), 0.1)
    >>> cdm_step(*co, np.array([1.0]), np.array([1.0]), np.zeros(1))   # (2 - ω²Δt²) d - d
    array([0.99])
    """
    if isinstance(A_inv, SparseInverse):
        return A_inv @ (force - B @ d - D @ d_prev)
    return matvec(A_inv, force - matvec(B, d) - matvec(D, d_prev))


def _solve_mass(M: object, rhs: np.ndarray) -> np.ndarray:
    if scipy.sparse.issparse(M):
        return SparseInverse(M) @ rhs
    return np.linalg.solve(M, rhs)


def cdm_start(
    M: np.ndarray, C: np.ndarray, K: np.ndarray, dt: float, d0: np.ndarray, v0: np.ndarray, force0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Start-up of the CDM: return (d_{−1}, a_0).

    a_0 = M⁻¹ (F_0 − F_{E,0} − C v_0 − K d_0) and d_{−1} = d_0 − Δt v_0 + ½Δt² a_0.

    Parameters
    ----------
    M, C, K : numpy.ndarray or scipy.sparse matrix, shape (n, n)
    dt : float
    d0, v0 : numpy.ndarray, shape (n,)
        Initial displacement [m] and velocity [m/s].
    force0 : numpy.ndarray, shape (n,)
        F_0 − F_{E,0} [N].

    Returns
    -------
    tuple of numpy.ndarray

    Examples
    --------
    >>> import numpy as np
    >>> d_m1, a0 = cdm_start(np.eye(1), np.zeros((1, 1)), np.eye(1), 0.1,
    ...                      np.array([1.0]), np.zeros(1), np.zeros(1))
    >>> float(a0[0]), round(float(d_m1[0]), 6)
    (-1.0, 0.995)
    """
    a0 = _solve_mass(M, force0 - C @ v0 - K @ d0)
    return d0 - dt * v0 + 0.5 * dt**2 * a0, a0


@dataclass(frozen=True)
class StepTargets:
    """Explicit interface targets of one integration interval [t_i, t_{i+1}] (paper Eqs. 6–8).

    Attributes
    ----------
    t : float
        t_i [s].
    d : float
        d_EC,i = d^I_i [m] (relative to the ground).
    v : float
        v_EC,i = v^I_i [m/s], central difference (Eq. 2).
    a : float
        a_EC,i+1 = a^I_i [m/s²], Eq. 6.
    d_next : float
        d^I_{i+1} [m], the displacement-only target of traditional STST.
    a_prev : float or None
        a^I_{i−1} [m/s²], the previous step's acceleration target (None at the
        first step); the cubic profile of :mod:`stst.profiles` uses it.

    Examples
    --------
    >>> StepTargets(t=0.0, d=0.0, v=0.1, a=0.0, d_next=0.001).d_next
    0.001
    """

    t: float
    d: float
    v: float
    a: float
    d_next: float
    a_prev: float | None = None


class CentralDifference:
    """The paper's explicit CDM as a stepping block for a hybrid test.

    Each :meth:`step` takes the ground acceleration a_{g,i} and the measured
    interface force f_{E,i} at t_i, computes d_{i+1} (Eq. 4), updates v_i, a_i
    (Eqs. 2, 3) and returns the interval's :class:`StepTargets`.

    Parameters
    ----------
    structure : Structure
        The numerical substructure, dense or sparse (then each step costs
        O(nonzeros), see :class:`SparseInverse`).
    dt : float
        Integration step Δt [s], below the stability limit 2/ω_max.

    Raises
    ------
    StabilityError
        If ``dt`` ≥ 2/ω_max; the message gives both numbers.

    Attributes
    ----------
    d, v, a : numpy.ndarray
        Full response vectors d_i, v_i, a_i of the last completed step.

    Examples
    --------
    >>> from stst.structure import paper_frame
    >>> CentralDifference(paper_frame(), dt=0.03)
    Traceback (most recent call last):
    ...
    stst.errors.StabilityError: dt: expected dt < 2/omega_max = 0.027851 s (omega_max = 71.81 rad/s), got 0.03
    """

    def __init__(self, structure: Structure, dt: float):
        if not isinstance(structure, Structure):
            raise ParameterError(
                "structure", "a stst.structure.Structure", Described(type(structure).__name__)
            )
        self.structure = structure
        self.dt = check_positive("dt", dt)
        limit = stability_limit(structure)
        if self.dt >= limit:
            omega_max = 2.0 / limit
            raise StabilityError(
                "dt", f"dt < 2/omega_max = {limit:.6f} s (omega_max = {omega_max:.2f} rad/s)", dt
            )
        self._A_inv, self._B, self._D = cdm_coefficients(structure.M, structure.C, structure.K, self.dt)
        self._Mi = structure.M @ structure.influence
        self._e = structure.interface_vector
        self.reset()

    def _force(self, ag: float, fe: float) -> np.ndarray:
        return -self._Mi * ag - self._e * fe

    def integrator_form(self) -> CDMForm:
        """The step's matrices, as the compiled loop steps them (:class:`~stst.forms.CDMForm`).

        Examples
        --------
        >>> from stst.structure import paper_frame
        >>> form = CentralDifference(paper_frame(), dt=1 / 256).integrator_form()
        >>> form.interface.tolist()   # the interface at the top storey's DOF
        [0.0, 0.0, 1.0]
        """
        return CDMForm(self._A_inv, self._B, self._D, self._Mi, self._e)

    def reset(self, d0: object = None, v0: object = None) -> None:
        """Restart at t_0 from ``d0``, ``v0`` (relative, zero by default).

        The start-up value d_{−1} is computed by the first :meth:`step`, from the
        ground acceleration and interface force it receives at t_0.

        Parameters
        ----------
        d0, v0 : array_like, shape (n,), optional
            Initial displacement [m] and velocity [m/s].
        """
        n = self.structure.n_dof
        self._d = np.zeros(n) if d0 is None else check_finite_array("d0", d0, shape=(n,))
        self._v0 = np.zeros(n) if v0 is None else check_finite_array("v0", v0, shape=(n,))
        self._d_prev = self._d
        self._i = 0
        self.d, self.v = self._d.copy(), self._v0.copy()
        self.a = np.zeros(n)

    @property
    def step_index(self) -> int:
        """Index i of the next step (the number of steps taken)."""
        return self._i

    def step(self, ag: float, fe: float = 0.0) -> StepTargets:
        """Advance one step from t_i with a_{g,i} and the measured interface force f_{E,i}.

        Parameters
        ----------
        ag : float
            Ground acceleration at t_i [m/s²].
        fe : float
            Measured interface force f_{E,i} [N] (the specimen's base shear).

        Returns
        -------
        StepTargets
        """
        force = self._force(ag, fe)
        if self._i == 0:
            s = self.structure
            self._d_prev, _ = cdm_start(s.M, s.C, s.K, self.dt, self._d, self._v0, force)
        d_next = cdm_step(self._A_inv, self._B, self._D, self._d, self._d_prev, force)
        dt = self.dt
        self.d = self._d
        self.v = (d_next - self._d_prev) / (2 * dt)
        self.a = (d_next - 2 * self._d + self._d_prev) / dt**2
        k = self.structure.interface_dof
        targets = StepTargets(
            t=self._i * dt,
            d=float(self._d[k]),
            v=float(self.v[k]),
            a=float(self.a[k]),
            d_next=float(d_next[k]),
            a_prev=None if self._i == 0 else self._a_prev,
        )
        self._a_prev = targets.a
        self._d_prev, self._d = self._d, d_next
        self._i += 1
        return targets


@dataclass(frozen=True)
class Response:
    """Relative response of a structure on a uniform time grid.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Time [s].
    d, v, a : numpy.ndarray, shape (N, n)
        Relative displacement [m], velocity [m/s] and acceleration [m/s²].
    ag : numpy.ndarray, shape (N,)
        Ground acceleration used [m/s²]; absolute acceleration is ``a + ag[:, None]``.

    Examples
    --------
    >>> import numpy as np
    >>> from stst.structure import Structure
    >>> r = response(Structure([[1.0]], [[0.0]], [[1.0]]), np.ones(3), 0.1)
    >>> r.absolute_acceleration.shape
    (3, 1)
    """

    t: np.ndarray
    d: np.ndarray
    v: np.ndarray
    a: np.ndarray
    ag: np.ndarray

    @property
    def absolute_acceleration(self) -> np.ndarray:
        """Absolute acceleration a + ι a_g [m/s²] (unit influence assumed), shape (N, n)."""
        return self.a + self.ag[:, None]


def _exact_response(structure: Structure, ag: np.ndarray, fe: np.ndarray, dt: float) -> Response:
    # State x = [d, v]; ẋ = A x + Bu u with u = [a_g, f_E] varying linearly over each step:
    # the exact first-order-hold map of stst.discretise.
    n = structure.n_dof
    Minv = np.linalg.inv(structure.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ structure.K, -Minv @ structure.C]])
    Bu = np.zeros((2 * n, 2))
    Bu[n:, 0] = -structure.influence
    Bu[n:, 1] = -Minv @ structure.interface_vector
    Phi, G0, G1 = foh_matrices(A, Bu, dt)
    u = np.column_stack([ag, fe])
    x = np.zeros((ag.size, 2 * n))
    for k in range(ag.size - 1):
        x[k + 1] = Phi @ x[k] + G0 @ u[k] + G1 @ u[k + 1]
    d, v = x[:, :n], x[:, n:]
    a = -(d @ (Minv @ structure.K).T + v @ (Minv @ structure.C).T) + u @ Bu[n:].T
    return Response(np.arange(ag.size) * dt, d, v, a, ag)


def _cdm_response(structure: Structure, ag: np.ndarray, fe: np.ndarray, dt: float) -> Response:
    cdm = CentralDifference(structure, dt)
    n = structure.n_dof
    d = np.zeros((ag.size, n))
    v = np.zeros((ag.size, n))
    a = np.zeros((ag.size, n))
    for i in range(ag.size):
        cdm.step(ag[i], fe[i])
        d[i], v[i], a[i] = cdm.d, cdm.v, cdm.a
    return Response(np.arange(ag.size) * dt, d, v, a, ag)


def response(
    structure: Structure,
    ag: object,
    dt: float,
    *,
    fe: object = None,
    method: str = "cdm",
) -> Response:
    """Response of ``structure`` at rest to a ground acceleration record, in one shot.

    Parameters
    ----------
    structure : Structure
    ag : array_like, shape (N,)
        Ground acceleration [m/s²] at t_k = k·dt.
    dt : float
        Sample interval of ``ag`` and integration step [s].
    fe : array_like, shape (N,), optional
        Prescribed interface force [N]; zero by default.
    method : {'cdm', 'exact'}
        ``'cdm'``: the paper's explicit CDM (Eqs. 2–4) with its start-up;
        ``'exact'``: the exact solution for loads varying linearly between samples
        (state-space matrix exponential), an independent reference (dense: a
        sparse structure is densified, up to 2000 DOFs).

    Returns
    -------
    Response

    Examples
    --------
    >>> import numpy as np
    >>> from stst.structure import Structure
    >>> sdof = Structure(M=[[1.0]], C=[[0.0]], K=[[(2 * np.pi) ** 2]])
    >>> ag = np.full(2001, -1.0)                     # a unit step of force per unit mass
    >>> r = response(sdof, ag, 0.001, method="exact")
    >>> round(float(r.d[500, 0] * (2 * np.pi) ** 2), 6)   # 1 - cos(ω t) at t = 0.5 s
    2.0
    """
    check_choice("method", method, INTEGRATION_METHODS)
    dt = check_positive("dt", dt)
    ag = check_finite_array("ag", ag, ndim=1)
    fe = np.zeros_like(ag) if fe is None else check_finite_array("fe", fe, shape=(ag.size,))
    if method == "cdm":
        return _cdm_response(structure, ag, fe, dt)
    if structure.is_sparse:  # the matrix exponential is dense: only for a small sparse structure
        if structure.n_dof > 2000:
            raise ParameterError(
                "method", "'cdm' for a sparse structure of more than 2000 DOFs", Described("'exact'")
            )
        structure = structure.dense()
    return _exact_response(structure, ag, fe, dt)
