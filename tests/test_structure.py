"""Numerical substructure: validation, builders, modal analysis, the paper's frame."""

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sp

from stst.errors import ParameterError
from stst.structure import (
    Structure,
    modal_damping,
    modes,
    paper_frame,
    rayleigh_damping,
    shear_frame,
    uniform_shear_frame,
    uniform_shear_frame_omega,
)


def test_paper_frame_modes_match_the_paper():
    # Reference: paper §4.2.2 / PHYSICS.md §1: 17.93, 48.93, 71.81 rad/s, first-mode damping 0.31 %.
    # The paper prints two decimals, so the tolerance is half a unit of the last digit.
    m = modes(paper_frame())
    np.testing.assert_allclose(m.omega, [17.93, 48.93, 71.81], atol=0.005)
    np.testing.assert_allclose(m.frequency_hz, [2.85, 7.79, 11.43], atol=0.005)
    assert m.zeta[0] == pytest.approx(0.0031, abs=0.00005)


def test_mode_shapes_are_mass_normalised_and_orthogonal():
    # Invariant of the generalised eigenproblem: Φᵀ M Φ = I and Φᵀ K Φ = diag(ω²), to round-off.
    f = paper_frame()
    m = modes(f)
    np.testing.assert_allclose(m.shapes.T @ f.M @ m.shapes, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(m.shapes.T @ f.K @ m.shapes, np.diag(m.omega**2), rtol=1e-10, atol=1e-6)
    assert np.all(m.shapes[f.interface_dof] > 0)


def test_shear_frame_stiffness_assembly():
    # Closed form for a 3-storey shear frame with storey stiffnesses k1, k2, k3.
    s = shear_frame([1.0, 2.0, 3.0], [30.0, 20.0, 10.0])
    np.testing.assert_array_equal(s.K, [[50, -20, 0], [-20, 30, -10], [0, -10, 10]])
    np.testing.assert_array_equal(s.M, np.diag([1.0, 2.0, 3.0]))
    assert s.interface_dof == 2


def test_paper_frame_is_a_uniform_shear_frame():
    # The paper's K_N is a shear frame with storey stiffness 586 500 N/m.
    f = paper_frame()
    np.testing.assert_array_equal(shear_frame(np.diag(f.M), [586500.0] * 3).K, f.K)


def test_rayleigh_damping_gives_the_ratio_in_both_modes():
    # Rayleigh: ζ_j = α/(2ω_j) + βω_j/2 equals ζ exactly in the two chosen modes.
    f = paper_frame()
    C = rayleigh_damping(f.M, f.K, 0.02, modes_used=(0, 2))
    z = modes(Structure(f.M, C, f.K)).zeta
    np.testing.assert_allclose(z[[0, 2]], 0.02, rtol=1e-10)
    assert z[1] < 0.02  # between the anchor modes the Rayleigh ratio is lower


def test_modal_damping_is_classical_and_exact():
    f = paper_frame()
    C = modal_damping(f.M, f.K, [0.01, 0.02, 0.05])
    m = modes(Structure(f.M, C, f.K))
    np.testing.assert_allclose(m.zeta, [0.01, 0.02, 0.05], rtol=1e-10)
    offdiag = m.shapes.T @ C @ m.shapes
    np.testing.assert_allclose(offdiag - np.diag(np.diag(offdiag)), 0.0, atol=1e-9)


def test_added_mass_lowers_the_first_frequency():
    f = paper_frame()
    heavier = f.with_added_mass(51.8)
    assert heavier.M[2, 2] == pytest.approx(357.5 + 51.8)
    assert modes(heavier).omega[0] < modes(f).omega[0]


EYE = np.eye(2)
ZERO = np.zeros((2, 2))
K_OK = np.array([[2.0, -1.0], [-1.0, 1.0]])


@pytest.mark.parametrize(
    ("kwargs", "name", "fragment"),
    [
        (dict(M=EYE, C=ZERO, K=[[2.0, -1.0], [-0.5, 1.0]]), "K", "symmetric"),
        (dict(M=np.diag([1.0, -2.0]), C=ZERO, K=K_OK), "M", "positive masses"),
        (dict(M=np.diag([1.0, 0.0]), C=ZERO, K=K_OK), "M", "positive masses"),
        (dict(M=np.eye(3), C=ZERO, K=K_OK), "C", "same as M"),
        (dict(M=EYE, C=ZERO, K=np.ones((2, 3))), "K", "square"),
        (dict(M=EYE, C=ZERO, K=[[1.0, 2.0], [2.0, 1.0]]), "K", "semi-definite"),
        (dict(M=EYE, C=ZERO, K=[[1.0, np.nan], [np.nan, 1.0]]), "K", "NaN"),
        (dict(M=EYE, C=ZERO, K=K_OK, interface_dof=2), "interface_dof", "[0, 1]"),
        (dict(M=EYE, C=ZERO, K=K_OK, interface_dof=1.5), "interface_dof", "integer"),
        (dict(M=EYE, C=ZERO, K=K_OK, influence=[1.0]), "influence", "shape"),
    ],
)
def test_bad_structures_are_refused_with_a_clear_message(kwargs, name, fragment):
    with pytest.raises(ParameterError) as info:
        Structure(**kwargs)
    assert info.value.name == name
    assert fragment in str(info.value)
    assert str(info.value).startswith(f"{name}: expected ")


def test_bad_shear_frame_input():
    with pytest.raises(ParameterError, match=r"masses: expected values > 0, got masses\[1\] = -1"):
        shear_frame([1.0, -1.0], [1.0, 1.0])
    with pytest.raises(ParameterError, match="stiffnesses: expected 2 values"):
        shear_frame([1.0, 1.0], [1.0])
    with pytest.raises(ParameterError, match="zeta"):
        rayleigh_damping(EYE, K_OK, -0.1)


# --- sparse substructures -------------------------------------------------------------------


def sparse_copy(structure):
    return Structure(
        sp.csr_array(structure.M),
        sp.csr_array(structure.C),
        sp.csr_array(structure.K),
        structure.interface_dof,
    )


def test_sparse_paper_frame_keeps_its_matrices_and_modes():
    # The same matrices held sparse: identical entries, and the same modes as the dense frame
    # (both by the dense eigensolver, so to round-off).
    f = paper_frame()
    s = sparse_copy(f)
    assert s.is_sparse and not f.is_sparse and s.lumped_mass
    for a, b in ((s.M, f.M), (s.C, f.C), (s.K, f.K)):
        np.testing.assert_array_equal(a.toarray(), b)
    np.testing.assert_allclose(modes(s).omega, modes(f).omega, rtol=1e-13)
    assert s.total_mass == pytest.approx(f.total_mass, rel=1e-15)
    heavier = s.with_added_mass(51.8)
    assert heavier.is_sparse and heavier.M[2, 2] == pytest.approx(357.5 + 51.8)


def test_sparse_validation_never_densifies(monkeypatch):
    # Every check works on the stored entries: forbid toarray() while a 20,000-DOF frame is built.
    def refuse(self, *args, **kwargs):
        raise AssertionError("densified")

    monkeypatch.setattr(sp.csr_array, "toarray", refuse)
    monkeypatch.setattr(sp.csr_array, "todense", refuse)
    frame = uniform_shear_frame(20_000, 357.5, 586_500.0, mass="consistent")
    assert frame.n_dof == 20_000 and not frame.lumped_mass


SP_EYE = sp.eye_array(3, format="csr")
SP_K = sp.csr_array(np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]]))
# Symmetric, positive diagonal, not diagonally dominant: Gershgorin cannot decide, the LDLᵀ does.
NOT_PD = sp.csr_array(
    np.array([[2.0, 1.5, 0.0], [1.5, 2.0, 1.5], [0.0, 1.5, 2.0]])
)  # eigenvalue 2 − 1.5√2 < 0
PD = sp.csr_array(
    np.array([[2.0, 1.2, 0.0], [1.2, 2.0, 1.2], [0.0, 1.2, 2.0]])
)  # eigenvalues 2 ± 1.2√2, 2 > 0


@pytest.mark.parametrize(
    ("kwargs", "name", "fragment"),
    [
        (
            dict(M=SP_EYE, C=0 * SP_EYE, K=sp.csr_array(np.array([[2.0, -1.0], [-1.0, 1.0]]))),
            "K",
            "same as M",
        ),
        (
            dict(M=SP_EYE, C=0 * SP_EYE, K=SP_K + sp.csr_array(([0.5], ([0], [1])), shape=(3, 3))),
            "K",
            "K[0,1] = -0.5",
        ),
        (dict(M=sp.diags_array([1.0, -1.0, 1.0]).tocsr(), C=0 * SP_EYE, K=SP_K), "M", "positive masses"),
        (dict(M=NOT_PD, C=0 * SP_EYE, K=SP_K), "M", "positive definite"),
        (dict(M=SP_EYE, C=0 * SP_EYE, K=NOT_PD), "K", "semi-definite"),
        (dict(M=SP_EYE, C=-0.1 * SP_EYE, K=SP_K), "C", "semi-definite"),
        (
            dict(
                M=SP_EYE, C=0 * SP_EYE, K=sp.csr_array(np.array([[np.nan, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]))
            ),
            "K",
            "NaN",
        ),
    ],
)
def test_bad_sparse_structures_are_refused_like_dense_ones(kwargs, name, fragment):
    with pytest.raises(ParameterError) as info:
        Structure(**kwargs)
    assert info.value.name == name and fragment in str(info.value)


def test_sparse_definiteness_decided_beyond_gershgorin():
    # PD is not diagonally dominant either, but positive definite: accepted (as M and as K).
    s = Structure(PD, 0 * SP_EYE, PD)
    assert s.n_dof == 3 and not s.lumped_mass
    # A semi-definite K (a free chain: a rigid-body mode) is accepted, as in the dense check.
    free = sp.csr_array(np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]]))
    assert Structure(SP_EYE, 0 * SP_EYE, free).n_dof == 3


@pytest.mark.parametrize("mass", ["lumped", "consistent"])
def test_uniform_frame_modes_match_dense_eigh(mass):
    # Reference: scipy.linalg.eigh of the densified K φ = ω² M φ (LAPACK). The sparse modes come
    # from shift-invert Lanczos with ARPACK's default tolerance (machine precision), so the
    # frequencies agree to 1e-10 and the mass-normalised shapes to 1e-8 (eigenvectors are
    # less well conditioned than eigenvalues: the gap between modes enters).
    frame = uniform_shear_frame(300, 357.5, 586_500.0, mass=mass)
    sparse_modes = modes(frame, n_modes=6)
    values, shapes = scipy.linalg.eigh(frame.K.toarray(), frame.M.toarray(), subset_by_index=[0, 5])
    np.testing.assert_allclose(sparse_modes.omega, np.sqrt(values), rtol=1e-10)
    shapes = shapes * np.sign(shapes[-1])  # the sign convention of modes(): positive at the roof
    np.testing.assert_allclose(sparse_modes.shapes, shapes, atol=1e-8 * np.abs(shapes).max())
    phi = sparse_modes.shapes
    np.testing.assert_allclose(phi.T @ (frame.M @ phi), np.eye(6), atol=1e-10)
    # Rayleigh damping puts exactly ζ = 2 % in modes 1 and 2 (α, β from those two frequencies).
    np.testing.assert_allclose(sparse_modes.zeta[:2], 0.02, rtol=1e-8)
    if mass == "lumped":
        # Closed form of the fixed-free chain: ω_j = 2√(k/m) sin((2j − 1)π / (2(2n + 1))).
        closed = uniform_shear_frame_omega(300, 357.5, 586_500.0, np.arange(1, 7))
        np.testing.assert_allclose(sparse_modes.omega, closed, rtol=1e-10)


def test_uniform_frame_builders_agree_with_shear_frame():
    # The same tridiagonal K and diagonal M as the general shear-frame builder, sparse or dense.
    u = uniform_shear_frame(5, 2.0, 30.0, damping_ratio=0.0)
    g = shear_frame([2.0] * 5, [30.0] * 5, sparse=True)
    np.testing.assert_array_equal(u.K.toarray(), g.K.toarray())
    np.testing.assert_array_equal(u.M.toarray(), shear_frame([2.0] * 5, [30.0] * 5).M)
    dense = uniform_shear_frame(5, 2.0, 30.0, damping="stiffness", sparse=False)
    assert not dense.is_sparse
    assert modes(dense).zeta[0] == pytest.approx(0.02, rel=1e-10)  # C = βK with ζ in mode 1
    C = rayleigh_damping(u.M, u.K, 0.05)  # sparse in, sparse out, from the two lowest modes only
    assert sp.issparse(C)
    np.testing.assert_allclose(modes(Structure(u.M, C, u.K)).zeta[:2], 0.05, rtol=1e-10)


def test_large_sparse_modes_need_a_mode_count():
    frame = uniform_shear_frame(3000, 357.5, 586_500.0, damping_ratio=0.0)
    with pytest.raises(ParameterError, match="n_modes: expected a number of modes"):
        modes(frame)
    with pytest.raises(ParameterError, match="n_storeys"):
        uniform_shear_frame(0, 1.0, 1.0)
    with pytest.raises(ParameterError, match="damping"):
        uniform_shear_frame(3, 1.0, 1.0, damping="modal")
