"""Numerical substructures: mass, damping and stiffness matrices with an interface DOF.

A :class:`Structure` holds validated M, C, K (SI: kg, N·s/m, N/m), the index of
the interface degree of freedom where the experimental substructure acts, and the
influence vector of the ground acceleration. Builders assemble shear frames and
classical damping; :func:`modes` returns natural frequencies, mode shapes and
modal damping ratios; :func:`paper_frame` is the three-storey frame of the paper
(§4.2.2).

The equation of motion in relative coordinates d (floor minus ground) is

    M d̈ + C ḋ + K d = −M ι a_g − e_I F_E,

with ι the influence vector and e_I the unit vector of the interface DOF.

Large substructures: M, C and K may be ``scipy.sparse`` matrices (then all three
are held as CSR arrays, and nothing in the validation densifies them; see
:class:`Structure` for what is checked). :func:`uniform_shear_frame` builds a
sparse frame of any size; :func:`modes` takes ``n_modes`` to compute only the
lowest modes of a large one.

Examples
--------
>>> from stst.structure import paper_frame, modes
>>> frame = paper_frame()
>>> frame.n_dof, frame.interface_dof
(3, 2)
>>> [round(float(w), 2) for w in modes(frame).omega]
[17.93, 48.93, 71.81]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from stst.errors import (
    Described,
    ParameterError,
    check_choice,
    check_finite_array,
    check_nonnegative,
    check_positive,
)
from stst.matrix_checks import (
    check_sparse_definite,
    check_sparse_symmetric,
    check_symmetric,
    sparse_square_matrix,
    square_matrix,
    symmetric_eigenvalues,
)

__all__ = [
    "Structure",
    "ModalProperties",
    "shear_frame",
    "uniform_shear_frame",
    "uniform_shear_frame_omega",
    "rayleigh_damping",
    "modal_damping",
    "modes",
    "paper_frame",
]

_DENSE_MAX = 2000
"""Largest sparse structure that :func:`modes` (without ``n_modes``) and the dense-only tools densify."""


@dataclass(frozen=True)
class Structure:
    """A linear numerical substructure with one interface DOF.

    Parameters
    ----------
    M, C, K : array_like, shape (n, n)
        Mass [kg], damping [N·s/m] and stiffness [N/m] matrices. All must be
        finite, square, of the same size and symmetric; M positive definite,
        K and C positive semi-definite.

        ``scipy.sparse`` matrices are accepted (if any of the three is sparse,
        all three are stored as ``scipy.sparse.csr_array``); the checks are then
        done without densifying: finite stored entries; symmetry from the
        entries of M − Mᵀ (same relative tolerance 1e-9 as dense); positive
        diagonal of M; definiteness by Gershgorin's theorem when the matrix is
        diagonally dominant (lumped or consistent mass, shear-frame stiffness,
        Rayleigh damping), otherwise by the signs of the pivots of a sparse
        LDLᵀ factorisation (of K + 1e-9·max|K|·I for the semi-definite K and C,
        the dense tolerance).
    interface_dof : int, optional
        Index (0-based) of the DOF where the experimental substructure acts;
        the last DOF (the roof of a frame) by default.
    influence : array_like, shape (n,), optional
        Ground-acceleration influence vector ι; ones by default.
    labels : tuple of str, optional
        DOF names used in results; ``floor 1`` … by default.

    Raises
    ------
    ParameterError
        For any of the conditions above, naming the matrix and the offending entry.

    Examples
    --------
    >>> s = Structure(M=[[2.0]], C=[[0.1]], K=[[50.0]])
    >>> s.n_dof, s.interface_dof
    (1, 0)
    >>> Structure(M=[[1.0, 0], [0, 1.0]], C=[[0, 0], [0, 0]], K=[[2.0, -1], [-1.5, 1]])
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: K: expected a symmetric matrix, got K[0,1] = -1 but K[1,0] = -1.5
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    interface_dof: int = -1
    influence: np.ndarray | None = None
    labels: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        sparse = any(scipy.sparse.issparse(x) for x in (self.M, self.C, self.K))
        square = sparse_square_matrix if sparse else square_matrix
        M = square("M", self.M)
        C = square("C", self.C)
        K = square("K", self.K)
        n = M.shape[0]
        for name, matrix in (("C", C), ("K", K)):
            if matrix.shape != M.shape:
                raise ParameterError(
                    name, f"shape {M.shape} (the same as M)", Described(f"shape {matrix.shape}")
                )
        for name, matrix in (("M", M), ("C", C), ("K", K)):
            (check_sparse_symmetric if sparse else check_symmetric)(name, matrix)
        diag = M.diagonal() if sparse else np.diag(M)
        if np.any(diag <= 0):
            i = int(np.argmax(diag <= 0))
            raise ParameterError(
                "M", "positive masses on the diagonal", Described(f"M[{i},{i}] = {diag[i]:g}")
            )
        if sparse:
            check_sparse_definite("M", M, strict=True)
            check_sparse_definite("K", K, strict=False)
            check_sparse_definite("C", C, strict=False)
        else:
            if symmetric_eigenvalues(M).min() <= 0:
                raise ParameterError(
                    "M", "a positive definite matrix", Described("a matrix with an eigenvalue <= 0")
                )
            for name, matrix in (("K", K), ("C", C)):
                lowest = symmetric_eigenvalues(matrix).min()
                scale = max(float(np.abs(matrix).max()), np.finfo(float).tiny)
                if lowest < -1e-9 * scale:
                    raise ParameterError(
                        name, "a positive semi-definite matrix", Described(f"lowest eigenvalue {lowest:g}")
                    )
        dof = self.interface_dof
        if isinstance(dof, bool) or not isinstance(dof, int | np.integer) or not -n <= dof < n:
            raise ParameterError("interface_dof", f"an integer DOF index in [0, {n - 1}]", dof)
        influence = (
            np.ones(n)
            if self.influence is None
            else check_finite_array("influence", self.influence, shape=(n,))
        )
        labels = tuple(self.labels) or tuple(f"floor {i + 1}" for i in range(n))
        if len(labels) != n:
            raise ParameterError("labels", f"{n} labels", Described(f"{len(labels)} labels"))
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "interface_dof", int(dof) % n)
        object.__setattr__(self, "influence", influence)
        object.__setattr__(self, "labels", labels)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return self.M.shape[0]

    @property
    def is_sparse(self) -> bool:
        """Whether M, C and K are held as ``scipy.sparse.csr_array``."""
        return scipy.sparse.issparse(self.M)

    @property
    def lumped_mass(self) -> bool:
        """Whether M is diagonal (lumped masses); a consistent mass matrix is not.

        Examples
        --------
        >>> paper_frame().lumped_mass
        True
        """
        if self.is_sparse:
            coo = self.M.tocoo()
            return bool(np.all(coo.row == coo.col))
        return bool(np.count_nonzero(self.M - np.diag(np.diag(self.M))) == 0)

    @property
    def total_mass(self) -> float:
        """Mass that the ground acceleration drives, ιᵀ M ι [kg]."""
        if self.is_sparse:
            return float(self.influence @ (self.M @ self.influence))
        return float(self.influence @ self.M @ self.influence)

    def dense(self) -> Structure:
        """This structure with dense M, C, K (itself when already dense).

        Examples
        --------
        >>> s = uniform_shear_frame(3, 1.0, 100.0, damping_ratio=0.0)
        >>> s.is_sparse, s.dense().is_sparse
        (True, False)
        """
        if not self.is_sparse:
            return self
        return Structure(
            self.M.toarray(),
            self.C.toarray(),
            self.K.toarray(),
            self.interface_dof,
            self.influence,
            self.labels,
        )

    @property
    def interface_vector(self) -> np.ndarray:
        """Unit vector e_I of the interface DOF."""
        e = np.zeros(self.n_dof)
        e[self.interface_dof] = 1.0
        return e

    def with_added_mass(self, mass: float, dof: int | None = None) -> Structure:
        """Return a copy with a lumped ``mass`` [kg] added at ``dof`` (the interface by default).

        Examples
        --------
        >>> s = Structure(M=[[2.0]], C=[[0.0]], K=[[50.0]])
        >>> float(s.with_added_mass(1.0).M[0, 0])
        3.0
        """
        mass = check_nonnegative("mass", mass)
        index = self.interface_dof if dof is None else dof
        if not 0 <= index < self.n_dof:
            raise ParameterError("dof", f"an integer DOF index in [0, {self.n_dof - 1}]", dof)
        if self.is_sparse:
            n = self.n_dof
            M = self.M + scipy.sparse.csr_array(([mass], ([index], [index])), shape=(n, n))
        else:
            M = self.M.copy()
            M[index, index] += mass
        return Structure(M, self.C, self.K, self.interface_dof, self.influence, self.labels)


@dataclass(frozen=True)
class ModalProperties:
    """Natural frequencies, mass-normalised mode shapes and modal damping ratios.

    Attributes
    ----------
    omega : numpy.ndarray, shape (n,)
        Undamped natural circular frequencies [rad/s], ascending.
    shapes : numpy.ndarray, shape (n, n)
        Mode shapes as columns, mass-normalised (φᵀ M φ = I), each with a
        positive component at the interface DOF (or at its largest entry).
    zeta : numpy.ndarray, shape (n,)
        Modal damping ratios φᵀ C φ / (2 ω); exact for classical damping.

    Examples
    --------
    >>> m = modes(paper_frame())
    >>> [round(float(f), 2) for f in m.frequency_hz]
    [2.85, 7.79, 11.43]
    """

    omega: np.ndarray
    shapes: np.ndarray
    zeta: np.ndarray

    @property
    def frequency_hz(self) -> np.ndarray:
        """Natural frequencies [Hz]."""
        return self.omega / (2 * np.pi)

    @property
    def period_s(self) -> np.ndarray:
        """Natural periods [s] (infinite for rigid-body modes)."""
        with np.errstate(divide="ignore"):
            return np.where(self.omega > 0, 2 * np.pi / np.where(self.omega > 0, self.omega, 1.0), np.inf)


def _lowest_eigenpairs(K: object, M: object, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` lowest eigenpairs of K φ = λ M φ for sparse K, M (shift-invert Lanczos)."""
    n = M.shape[0]
    if not 0 < count < n:
        raise ParameterError("n_modes", f"an integer in [1, {n - 1}] for a sparse structure", count)
    K = scipy.sparse.csc_array(K)
    M = scipy.sparse.csc_array(M)
    try:  # shift σ = 0: the modes nearest zero are the lowest
        values, vectors = scipy.sparse.linalg.eigsh(K, k=count, M=M, sigma=0.0, which="LM")
    except RuntimeError:  # K singular (rigid-body modes): shift just below zero
        sigma = -1e-9 * float(np.max(K.diagonal() / M.diagonal()))
        values, vectors = scipy.sparse.linalg.eigsh(K, k=count, M=M, sigma=sigma, which="LM")
    order = np.argsort(values)
    values, vectors = values[order], vectors[:, order]
    vectors = vectors / np.sqrt(np.einsum("ij,ij->j", vectors, M @ vectors))
    return values, vectors


def modes(structure: Structure, n_modes: int | None = None) -> ModalProperties:
    """Modal analysis of ``structure`` by the generalised symmetric eigenproblem K φ = ω² M φ.

    Parameters
    ----------
    structure : Structure
    n_modes : int, optional
        Compute only the ``n_modes`` lowest modes: by shift-invert Lanczos
        (``scipy.sparse.linalg.eigsh``, σ = 0) for a sparse structure, by a
        subset of the dense eigensolver otherwise. All modes by default; a
        sparse structure with more than 2000 DOFs then needs ``n_modes``.

    Returns
    -------
    ModalProperties
        With ``n_modes`` columns of shapes when given.

    Examples
    --------
    >>> import numpy as np
    >>> s = Structure(M=[[4.0]], C=[[0.8]], K=[[100.0]])
    >>> m = modes(s)
    >>> float(m.omega[0]), float(m.zeta[0])
    (5.0, 0.02)
    >>> big = uniform_shear_frame(5000, 1000.0, 1e6, damping_ratio=0.0)
    >>> [round(float(w), 4) for w in modes(big, n_modes=2).omega]
    [0.0099, 0.0298]
    """
    n = structure.n_dof
    if n_modes is not None and (isinstance(n_modes, bool) or not isinstance(n_modes, int | np.integer)):
        raise ParameterError("n_modes", "an integer number of modes", n_modes)
    if structure.is_sparse and n_modes is None:
        if n > _DENSE_MAX:
            raise ParameterError(
                "n_modes",
                f"a number of modes to compute for a sparse structure of more than {_DENSE_MAX} DOFs",
                None,
            )
        structure = structure.dense()
    if structure.is_sparse:
        eigenvalues, shapes = _lowest_eigenpairs(structure.K, structure.M, int(n_modes))
    elif n_modes is not None:
        if not 0 < n_modes <= n:
            raise ParameterError("n_modes", f"an integer in [1, {n}]", n_modes)
        eigenvalues, shapes = scipy.linalg.eigh(
            structure.K, structure.M, subset_by_index=[0, int(n_modes) - 1]
        )
    else:
        eigenvalues, shapes = scipy.linalg.eigh(structure.K, structure.M)
    omega = np.sqrt(np.clip(eigenvalues, 0.0, None))
    for j in range(shapes.shape[1]):
        ref = shapes[structure.interface_dof, j]
        if abs(ref) < 1e-12 * np.abs(shapes[:, j]).max():
            ref = shapes[np.argmax(np.abs(shapes[:, j])), j]
        if ref < 0:
            shapes[:, j] = -shapes[:, j]
    if structure.is_sparse or n_modes is not None:
        modal_c = np.einsum("ij,ij->j", shapes, structure.C @ shapes)
    else:
        modal_c = np.einsum("ij,ik,kj->j", shapes, structure.C, shapes)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(omega > 0, modal_c / (2 * np.where(omega > 0, omega, 1.0)), 0.0)
    return ModalProperties(omega=omega, shapes=shapes, zeta=zeta)


def shear_frame(
    masses: object,
    stiffnesses: object,
    damping: np.ndarray | None = None,
    *,
    interface_dof: int = -1,
    sparse: bool = False,
) -> Structure:
    """Assemble a shear frame from storey masses and inter-storey stiffnesses.

    Storey 1 is connected to the ground by ``stiffnesses[0]``; storey j to storey
    j−1 by ``stiffnesses[j]``.

    Parameters
    ----------
    masses : array_like, shape (n,)
        Floor masses [kg], each > 0.
    stiffnesses : array_like, shape (n,)
        Inter-storey stiffnesses [N/m], each > 0.
    damping : array_like, shape (n, n), optional
        Damping matrix [N·s/m]; zero if omitted (see :func:`rayleigh_damping`
        and :func:`modal_damping`).
    interface_dof : int, optional
        Interface DOF, the roof by default.
    sparse : bool, optional
        Assemble ``scipy.sparse`` matrices (tridiagonal K, diagonal M).

    Returns
    -------
    Structure

    Examples
    --------
    >>> s = shear_frame([1.0, 1.0], [2.0, 1.0])
    >>> s.K
    array([[ 3., -1.],
           [-1.,  1.]])
    >>> shear_frame([1.0, 1.0], [2.0, 1.0], sparse=True).K.toarray().tolist()
    [[3.0, -1.0], [-1.0, 1.0]]
    """
    m = check_finite_array("masses", masses, ndim=1)
    k = check_finite_array("stiffnesses", stiffnesses, ndim=1)
    if k.shape != m.shape:
        raise ParameterError(
            "stiffnesses", f"{m.size} values (one per storey)", Described(f"{k.size} values")
        )
    for name, values in (("masses", m), ("stiffnesses", k)):
        if np.any(values <= 0):
            i = int(np.argmax(values <= 0))
            raise ParameterError(name, "values > 0", Described(f"{name}[{i}] = {values[i]:g}"))
    n = m.size
    if sparse:
        K = _chain_stiffness(k)
        C = scipy.sparse.csr_array((n, n)) if damping is None else damping
        return Structure(scipy.sparse.diags_array(m, format="csr"), C, K, interface_dof)
    K = np.zeros((n, n))
    for j in range(n):
        K[j, j] += k[j]
        if j > 0:
            K[j - 1, j - 1] += k[j]
            K[j - 1, j] -= k[j]
            K[j, j - 1] -= k[j]
    C = np.zeros((n, n)) if damping is None else damping
    return Structure(np.diag(m), C, K, interface_dof)


def _chain_stiffness(k: np.ndarray) -> scipy.sparse.csr_array:
    """Tridiagonal stiffness of a fixed-base chain of springs k[0] (to the ground), k[1], …"""
    main = k.copy()
    main[:-1] += k[1:]
    return scipy.sparse.diags_array([-k[1:], main, -k[1:]], offsets=[-1, 0, 1], format="csr")


UNIFORM_FRAME_DAMPING = ("rayleigh", "stiffness")
"""Damping models of :func:`uniform_shear_frame`."""

UNIFORM_FRAME_MASS = ("lumped", "consistent")
"""Mass models of :func:`uniform_shear_frame`."""


def uniform_shear_frame_omega(
    n_storeys: int, mass_kg: float, stiffness_n_m: float, mode: object
) -> np.ndarray:
    """Closed-form natural frequencies [rad/s] of a uniform lumped-mass shear frame.

    A fixed-free chain of n equal masses m and springs k has
    ω_j = 2 √(k/m) sin((2j − 1) π / (2 (2n + 1))), j = 1 … n (the discrete string
    with one fixed and one free end).

    Parameters
    ----------
    n_storeys : int
    mass_kg, stiffness_n_m : float
    mode : int or array_like of int
        1-based mode numbers.

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> round(float(uniform_shear_frame_omega(1, 4.0, 100.0, 1)), 12)   # one storey: √(k/m)
    5.0
    """
    j = np.asarray(mode, dtype=float)
    return 2 * np.sqrt(stiffness_n_m / mass_kg) * np.sin((2 * j - 1) * np.pi / (2 * (2 * n_storeys + 1)))


def uniform_shear_frame(
    n_storeys: int,
    mass_kg: float,
    stiffness_n_m: float,
    *,
    damping_ratio: float = 0.02,
    damping: str = "rayleigh",
    mass: str = "lumped",
    sparse: bool = True,
    interface_dof: int = -1,
) -> Structure:
    """A shear frame of ``n_storeys`` equal storeys, of any size (sparse by default).

    Every storey has the mass ``mass_kg`` and the inter-storey stiffness
    ``stiffness_n_m``; the interface DOF is the roof by default. K is
    tridiagonal, so the CDM's A = M/Δt² + C/(2Δt) is tridiagonal (or diagonal
    for an undamped lumped frame).

    Parameters
    ----------
    n_storeys : int
        Number of storeys (DOFs), ≥ 1 (≥ 2 for Rayleigh damping).
    mass_kg, stiffness_n_m : float
        Storey mass [kg] and inter-storey stiffness [N/m], > 0.
    damping_ratio : float
        ζ ≥ 0.
    damping : {'rayleigh', 'stiffness'}
        ``'rayleigh'``: C = α M + β K with ζ in modes 1 and 2;
        ``'stiffness'``: C = β K with ζ in mode 1.
    mass : {'lumped', 'consistent'}
        ``'lumped'``: diagonal M = m I; ``'consistent'``: the mass distributed
        along the height, each storey a shear-beam element of mass m with the
        consistent element matrix (m/6)[[2, 1], [1, 2]] (tridiagonal M; the
        first storey's lower node is the ground).
    sparse : bool
        ``scipy.sparse`` matrices (default) or dense ones.
    interface_dof : int
        Interface DOF, the roof by default.

    Returns
    -------
    Structure

    Notes
    -----
    The two lowest frequencies that fix α and β are the closed form
    :func:`uniform_shear_frame_omega` for a lumped frame, and shift-invert
    Lanczos (:func:`modes` with ``n_modes``) for a consistent one.

    Examples
    --------
    >>> s = uniform_shear_frame(10_000, 1000.0, 1e6)
    >>> s.n_dof, s.is_sparse, s.K.nnz, s.C.nnz
    (10000, True, 29998, 29998)
    >>> z = modes(s, n_modes=3).zeta
    >>> [round(float(x), 6) for x in z[:2]]
    [0.02, 0.02]
    """
    if isinstance(n_storeys, bool) or not isinstance(n_storeys, int | np.integer) or n_storeys < 1:
        raise ParameterError("n_storeys", "an integer >= 1", n_storeys)
    n = int(n_storeys)
    m = check_positive("mass_kg", mass_kg)
    k = check_positive("stiffness_n_m", stiffness_n_m)
    zeta = check_nonnegative("damping_ratio", damping_ratio)
    check_choice("damping", damping, UNIFORM_FRAME_DAMPING)
    check_choice("mass", mass, UNIFORM_FRAME_MASS)
    K = _chain_stiffness(np.full(n, k))
    if mass == "lumped":
        M = scipy.sparse.diags_array(np.full(n, m), format="csr")
    else:
        main = np.full(n, 4 * m / 6)
        main[-1] = 2 * m / 6
        off = np.full(n - 1, m / 6)
        M = scipy.sparse.diags_array([off, main, off], offsets=[-1, 0, 1], format="csr")
    wanted = 2 if damping == "rayleigh" else 1
    if zeta == 0:
        C = scipy.sparse.csr_array((n, n))
    else:
        if damping == "rayleigh" and n < 2:
            raise ParameterError("n_storeys", "at least 2 storeys for Rayleigh damping", n_storeys)
        if mass == "lumped":
            w = uniform_shear_frame_omega(n, m, k, np.arange(1, wanted + 1))
        elif n <= wanted + 1:
            w = np.sqrt(scipy.linalg.eigh(K.toarray(), M.toarray(), eigvals_only=True)[:wanted])
        else:
            w = np.sqrt(_lowest_eigenpairs(K, M, wanted)[0])
        if damping == "rayleigh":
            alpha, beta = 2 * zeta * w[0] * w[1] / (w[0] + w[1]), 2 * zeta / (w[0] + w[1])
            C = alpha * M + beta * K
        else:
            C = (2 * zeta / w[0]) * K
    if not sparse:
        M, C, K = M.toarray(), C.toarray(), K.toarray()
    return Structure(M, C, K, interface_dof)


def _modes_of(M: np.ndarray, K: np.ndarray, count: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    if scipy.sparse.issparse(M) or scipy.sparse.issparse(K):
        n = M.shape[0]
        if count is None or n <= count + 1:  # all modes wanted, or too few DOFs for Lanczos
            if n > _DENSE_MAX:
                raise ParameterError(
                    "M", f"a sparse matrix of at most {_DENSE_MAX} DOFs here", Described(f"{n} DOFs")
                )
            return _modes_of(scipy.sparse.csr_array(M).toarray(), scipy.sparse.csr_array(K).toarray())
        values, shapes = _lowest_eigenpairs(K, M, count)
        return np.sqrt(np.clip(values, 0.0, None)), shapes
    M = square_matrix("M", M)
    K = square_matrix("K", K)
    if K.shape != M.shape:
        raise ParameterError("K", f"shape {M.shape} (the same as M)", Described(f"shape {K.shape}"))
    eigenvalues, shapes = scipy.linalg.eigh(K, M)
    return np.sqrt(np.clip(eigenvalues, 0.0, None)), shapes


def rayleigh_damping(M: object, K: object, zeta: float, modes_used: tuple[int, int] = (0, 1)) -> np.ndarray:
    """Rayleigh damping C = α M + β K with ratio ``zeta`` in two modes.

    Parameters
    ----------
    M, K : array_like or scipy.sparse matrix, shape (n, n)
        Mass and stiffness matrices; for sparse ones only the needed lowest
        modes are computed (shift-invert Lanczos) and C is sparse.
    zeta : float
        Damping ratio (≥ 0) in both modes.
    modes_used : tuple of int, optional
        0-based indices of the two modes that get exactly ``zeta``.

    Returns
    -------
    numpy.ndarray, shape (n, n)

    Examples
    --------
    >>> s = shear_frame([1.0, 1.0], [2.0, 1.0])
    >>> C = rayleigh_damping(s.M, s.K, 0.05)
    >>> z = modes(Structure(s.M, C, s.K)).zeta
    >>> [round(float(x), 6) for x in z]
    [0.05, 0.05]
    """
    zeta = check_nonnegative("zeta", zeta)
    i, j = modes_used
    if scipy.sparse.issparse(M) or scipy.sparse.issparse(K):
        omega, _ = _modes_of(M, K, count=max(i, j) + 1 if min(i, j) >= 0 else None)
        M, K = scipy.sparse.csr_array(M, dtype=float), scipy.sparse.csr_array(K, dtype=float)
    else:
        M, K = np.asarray(M, float), np.asarray(K, float)
        omega, _ = _modes_of(M, K)
    if not (0 <= i < omega.size and 0 <= j < omega.size and i != j):
        raise ParameterError("modes_used", f"two different mode indices in [0, {omega.size - 1}]", modes_used)
    wi, wj = omega[i], omega[j]
    if wi <= 0 or wj <= 0:
        raise ParameterError("modes_used", "two modes with non-zero frequency", modes_used)
    alpha = 2 * zeta * wi * wj / (wi + wj)
    beta = 2 * zeta / (wi + wj)
    return alpha * M + beta * K


def modal_damping(M: object, K: object, zeta: object) -> np.ndarray:
    """Classical damping matrix with the given ratio in every mode.

    C = M Φ diag(2 ζ_j ω_j) Φᵀ M, with Φ mass-normalised.

    Parameters
    ----------
    M, K : array_like, shape (n, n)
        Mass and stiffness matrices.
    zeta : float or array_like, shape (n,)
        Damping ratio of each mode (one value for all modes, or one per mode).

    Returns
    -------
    numpy.ndarray, shape (n, n)
        Full (dense) in general; sparse M, K of at most 2000 DOFs are densified.

    Examples
    --------
    >>> s = shear_frame([1.0, 1.0, 1.0], [3.0, 2.0, 1.0])
    >>> C = modal_damping(s.M, s.K, [0.01, 0.02, 0.03])
    >>> [round(float(x), 9) for x in modes(Structure(s.M, C, s.K)).zeta]
    [0.01, 0.02, 0.03]
    """
    if scipy.sparse.issparse(M) or scipy.sparse.issparse(K):
        M, K = scipy.sparse.csr_array(M), scipy.sparse.csr_array(K)
        if M.shape[0] > _DENSE_MAX:
            raise ParameterError(
                "M",
                f"at most {_DENSE_MAX} DOFs (modal damping is a full matrix)",
                Described(f"{M.shape[0]} DOFs"),
            )
        M, K = M.toarray(), K.toarray()
    omega, shapes = _modes_of(M, K)
    ratios = (
        np.broadcast_to(np.asarray(zeta, dtype=float), omega.shape)
        if np.ndim(zeta) == 0
        else (check_finite_array("zeta", zeta, shape=(omega.size,)))
    )
    if np.any(~np.isfinite(ratios)) or np.any(ratios < 0):
        raise ParameterError("zeta", "finite damping ratios >= 0", zeta)
    Mm = np.asarray(M, float)
    return Mm @ shapes @ np.diag(2 * ratios * omega) @ shapes.T @ Mm


def paper_frame() -> Structure:
    """The three-storey shear frame of the paper (§4.2.2), interface at the roof.

    M_N = diag(400.06, 355.50, 357.50) kg, storey stiffness 586 500 N/m
    (K_N as printed), and the paper's full damping matrix C_N. Modes 17.93,
    48.93 and 71.81 rad/s.

    Returns
    -------
    Structure

    Examples
    --------
    >>> f = paper_frame()
    >>> round(f.total_mass, 2)
    1113.06
    >>> round(float(modes(f).zeta[0]) * 100, 2)   # first-mode damping ratio, %
    0.31
    """
    M = np.diag([400.06, 355.50, 357.50])
    K = np.array(
        [
            [1173000.0, -586500.0, 0.0],
            [-586500.0, 1173000.0, -586500.0],
            [0.0, -586500.0, 586500.0],
        ]
    )
    C = np.array(
        [
            [39.1548, 2.7212, 0.2753],
            [2.7212, 34.4612, 2.9367],
            [0.2753, 2.9367, 37.3788],
        ]
    )
    return Structure(M, C, K, interface_dof=2, labels=("floor 1", "floor 2", "roof"))
