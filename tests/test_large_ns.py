"""Large numerical substructures through the compiled CDM kernels (stst.kernels.cdm).

Reference: the Python CDM of stst.integrators (CentralDifference / cdm_step, paper Eqs. 2–4),
dense and sparse, itself checked against closed forms, the exact solution and OpenSees in
test_integrators.py and test_opensees.py. One step is compared at 1e-12 relative (the issue's
tolerance; one step of either implementation rounds at the 1e-16 level, A being well
conditioned at these steps: A ≈ M/Δt²). Whole runs of kernels that round differently from the
Python path (its sparse factorisation is SuperLU's, the kernels' a band LDLᵀ or a twisted
tridiagonal factorisation) are compared within the CDM's round-off accumulation bound
N ε / (ω₁ Δt) of test_integrators.py; the dense kernel forms the Python products in their
order and is compared at 1e-12 (it agrees to the bit).
"""

import numpy as np
import pytest
import scipy.sparse as sp

from stst.integrators import CentralDifference, cdm_coefficients, cdm_step, response
from stst.motions import integrate, synthetic_motion
from stst.structure import Structure, modes, paper_frame, uniform_shear_frame

pytest.importorskip("numba", reason="the compiled CDM kernels need numba (pip install 'stst[fast]')")

from stst.kernels.cdm import (  # noqa: E402  (after the skip)
    band_ldl,
    cdm_arrays,
    cdm_run,
    cdm_step_dense,
    cdm_step_sparse,
    cdm_step_sparse_ground,
    cdm_step_tridiagonal,
    cdm_step_tridiagonal_ground,
    ldl_solve,
    tridiagonal_factor,
)

DT = 1 / 1024
STOREY = (357.5, 586_500.0)  # the paper's roof storey: kg, N/m


def ground(dt, seconds=2.0, seed=3):
    return integrate(synthetic_motion(seed=seed, duration=seconds).resampled(dt)).acceleration


def roundoff_bound(structure, dt, steps):
    w1 = modes(structure, n_modes=1).omega[0]
    return steps * np.finfo(float).eps / (w1 * dt)


def rel(x, y):
    return np.max(np.abs(x - y)) / np.max(np.abs(y))


def test_dense_kernels_are_the_python_cdm():
    # Paper frame: cdm_run with the paper's start-up against response(method="cdm").
    frame, dt = paper_frame(), 1 / 2048
    ag = ground(dt)
    reference = response(frame, ag, dt).d
    assert rel(cdm_run(cdm_arrays(frame, dt), ag), reference) <= 1e-12
    # one step with an interface force, the kernel against cdm_step
    A_inv, B, D = cdm_coefficients(frame.M, frame.C, frame.K, dt)
    rng = np.random.default_rng(1)
    d, d_prev, force = rng.standard_normal((3, 3)) * [[1e-3], [1e-3], [1e3]]
    out = np.empty(3)
    cdm_step_dense(A_inv, B, D, d, d_prev, force, out)
    assert rel(out, cdm_step(A_inv, B, D, d, d_prev, force)) <= 1e-12


@pytest.mark.parametrize(
    ("mass", "kernel"),
    [("lumped", "tridiagonal"), ("lumped", "csr"), ("consistent", "tridiagonal"), ("consistent", "csr")],
)
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 50, 51])
def test_sparse_step_is_the_python_step(n, mass, kernel):
    # One step from a random state with ground and interface forces, every size of the twisted
    # factorisation's special cases (n < 4, odd and even n).
    frame = uniform_shear_frame(n, *STOREY, mass=mass, damping="stiffness" if n == 1 else "rayleigh")
    arrays = cdm_arrays(frame, DT, kernel=kernel)
    assert arrays.kind == kernel
    A_inv, B, D = cdm_coefficients(frame.M, frame.C, frame.K, DT)
    rng = np.random.default_rng(n)
    d, d_prev = 1e-3 * rng.standard_normal((2, n))
    ag, fe = 0.7, 250.0
    force = -(frame.M @ frame.influence) * ag - frame.interface_vector * fe
    expected = cdm_step(A_inv, B, D, d, d_prev, force)
    out = np.empty(n)
    arrays.step_ground(ag, fe, d, d_prev, out)
    assert rel(out, expected) <= 1e-12
    arrays.step(d, d_prev, force, out)
    assert rel(out, expected) <= 1e-12


def test_sparse_kernel_with_a_wider_band():
    # Half-bandwidth 2 (springs to the next-but-one floor): the CSR kernel with a band LDLᵀ of A.
    n = 30
    K = 1e6 * sp.diags_array(
        [
            np.full(n - 2, -0.2),
            np.full(n - 1, -1.0),
            np.full(n, 3.0),
            np.full(n - 1, -1.0),
            np.full(n - 2, -0.2),
        ],
        offsets=[-2, -1, 0, 1, 2],
        format="csr",
    )
    frame = Structure(sp.diags_array(np.full(n, 1000.0), format="csr"), 1e-3 * K, K)
    arrays = cdm_arrays(frame, DT)
    assert arrays.kind == "csr" and arrays.lower.shape == (n, 2)
    ag = ground(DT)
    assert rel(cdm_run(arrays, ag), response(frame, ag, DT).d) <= roundoff_bound(frame, DT, ag.size)


def test_factorisations_solve_their_systems():
    # Against numpy's dense solve: the twisted tridiagonal factor (B = D = 0 makes the step a
    # solve) and the band LDLᵀ, on random SPD matrices (diagonally dominant).
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 4, 7, 100, 101):
        off = rng.uniform(-1, 1, n - 1)
        diag = 2.5 + rng.uniform(0, 1, n)
        A = np.diag(diag) + np.diag(off, 1) + np.diag(off, -1)
        r = rng.standard_normal(n)
        piv, lo, up, m = tridiagonal_factor(diag, off)
        zero, zero_off = np.zeros(n), np.zeros(max(n - 1, 0))
        out = np.empty(n)
        cdm_step_tridiagonal(piv, lo, up, m, zero, zero_off, zero, zero_off, np.zeros(n), np.zeros(n), r, out)
        np.testing.assert_allclose(out, np.linalg.solve(A, r), rtol=1e-12, atol=1e-14)
        dinv, lower = band_ldl(sp.csr_array(A))
        x = r.copy()
        ldl_solve(dinv, lower, x)
        np.testing.assert_allclose(x, np.linalg.solve(A, r), rtol=1e-12, atol=1e-14)
    assert tridiagonal_factor(np.array([1.0, 1.0]), np.array([2.0]))[3] == -1  # indefinite: refused


def test_2000_dof_frame_integrates_with_the_compiled_step():
    # A 2,000-storey sparse frame, 1 s of ground motion and an interface force at the roof, stepped
    # with the compiled kernel one step at a time (as a hybrid test does), against the Python
    # CentralDifference on the same sparse structure (its targets, Eqs. 2, 3, 6, too).
    frame = uniform_shear_frame(2000, *STOREY)
    arrays = cdm_arrays(frame, DT)
    assert arrays.kind == "tridiagonal"
    ag = ground(DT, seconds=1.0)
    fe = 500.0 * np.sin(2 * np.pi * 2.0 * np.arange(ag.size) * DT)
    cdm = CentralDifference(frame, DT)
    n, k = frame.n_dof, frame.interface_dof
    force0 = -arrays.Mi * ag[0] - frame.interface_vector * fe[0]
    from stst.integrators import cdm_start

    d_prev, _ = cdm_start(frame.M, frame.C, frame.K, DT, np.zeros(n), np.zeros(n), force0)
    d, out = np.zeros(n), np.empty(n)
    roof, roof_ref, a_roof, a_ref = [], [], [], []
    for i in range(ag.size):
        cdm_step_tridiagonal_ground(*arrays.tri, arrays.Mi, ag[i], k, fe[i], d, d_prev, out)
        targets = cdm.step(ag[i], fe[i])
        roof.append(out[k])
        roof_ref.append(targets.d_next)
        a_roof.append((out[k] - 2 * d[k] + d_prev[k]) / DT**2)
        a_ref.append(targets.a)
        d_prev, d, out = d, out, d_prev
    bound = roundoff_bound(frame, DT, ag.size)
    assert np.max(np.abs(roof)) > 1e-4  # it moved (0.3 m/s² of ground motion, 1 s)
    assert rel(np.array(roof), np.array(roof_ref)) <= bound
    assert rel(np.array(a_roof), np.array(a_ref)) <= bound
    # the whole-record kernel gives the same history as the step kernel (no interface force)
    history = cdm_run(arrays, ag, dofs=[k, 0])
    assert history.shape == (ag.size, 2)
    assert rel(history[:, 0], response(frame, ag, DT).d[:, k]) <= bound


def test_csr_kernel_of_the_paper_frame_and_the_constant_start():
    # The paper frame held sparse (full C: A has half-bandwidth 2) through the CSR kernel; and
    # start="constant" (d_{-1} = d_0, OpenSees' start-up) differs from the paper's Taylor start-up
    # by the free vibration of the velocity error Δt a_g(0)/2, so only when a_g(0) ≠ 0.
    frame = Structure(*(sp.csr_array(x) for x in (paper_frame().M, paper_frame().C, paper_frame().K)), 2)
    dt = 1 / 2048
    ag = ground(dt) + 0.5
    arrays = cdm_arrays(frame, dt)
    assert arrays.kind == "csr"
    taylor = cdm_run(arrays, ag, dofs=[2])[:, 0]
    assert rel(taylor, response(frame, ag, dt).d[:, 2]) <= roundoff_bound(frame, dt, ag.size)
    constant = cdm_run(arrays, ag, dofs=[2], start="constant")[:, 0]
    w1 = modes(frame).omega[0]
    gap = np.max(np.abs(constant - taylor))
    assert 0 < gap <= 2 * dt * abs(ag[0]) / (2 * w1)


def test_sparse_ground_step_kernel_signature():
    # cdm_step_sparse_ground forms F = −M ι a_g − e_I f_E: the same as cdm_step_sparse with that F.
    frame = uniform_shear_frame(9, *STOREY, mass="consistent")
    arrays = cdm_arrays(frame, DT, kernel="csr")
    rng = np.random.default_rng(2)
    d, d_prev = 1e-3 * rng.standard_normal((2, 9))
    a, b = np.empty(9), np.empty(9)
    cdm_step_sparse_ground(
        arrays.dinv, arrays.lower, *arrays.B_csr, *arrays.D_csr, arrays.Mi, 0.3, 8, 40.0, d, d_prev, a
    )
    force = -arrays.Mi * 0.3 - frame.interface_vector * 40.0
    cdm_step_sparse(arrays.dinv, arrays.lower, *arrays.B_csr, *arrays.D_csr, d, d_prev, force, b)
    np.testing.assert_array_equal(a, b)
