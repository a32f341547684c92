"""Specimen interface and composition (stst.specimens.base)."""

from __future__ import annotations

import numpy as np
import pytest

from stst.errors import ParameterError
from stst.specimens import (
    Assembly,
    CallableSpecimen,
    LinearTLD,
    Replicated,
    RigidMass,
    Scaled,
    foh_matrices,
    paper_tank,
    run_specimen,
)


def test_rigid_mass_sign_convention():
    # Contract: force of the table ON the specimen, +x: a rigid mass gives F = m a.
    s = RigidMass(3.0)
    s.reset(0.01)
    assert s.step(0.1, 0.2, -2.0) == -6.0


def test_composition():
    # Replicated: n physical units (force and mass × n); Scaled: force × factor, mass unchanged;
    # the paper: 4 tanks on the table, × 6 -> 24.
    s = Scaled(Replicated(RigidMass(2.0), 4), 6)
    s.reset(0.01)
    assert s.step(0, 0, 1.0) == pytest.approx(48.0)
    assert s.mass == pytest.approx(8.0)
    both = Assembly([RigidMass(1.0), Replicated(RigidMass(2.0), 2)])
    both.reset(0.01)
    assert both.step(0, 0, 2.0) == pytest.approx(10.0) and both.mass == pytest.approx(5.0)


@pytest.mark.parametrize(
    "build, name",
    [
        (lambda: Replicated(RigidMass(1.0), 0), "n"),
        (lambda: Replicated(RigidMass(1.0), 2.5), "n"),
        (lambda: Scaled(RigidMass(1.0), -6), "factor"),
        (lambda: Scaled(object(), 6), "specimen"),
        (lambda: Assembly([]), "specimens"),
        (lambda: RigidMass(-1.0), "mass"),
        (lambda: CallableSpecimen(3.0, mass=1.0), "force"),
    ],
)
def test_bad_parameters_are_named(build, name):
    with pytest.raises(ParameterError, match=f"^{name}"):
        build()


def test_reset_validates_dt():
    with pytest.raises(ParameterError, match="dt"):
        RigidMass(1.0).reset(0.0)


def test_callable_specimen_time_and_reset():
    # t = k dt since the last reset.
    times = []
    s = CallableSpecimen(lambda t, d, v, a: times.append(t) or 0.0, mass=1.0)
    s.reset(0.5)
    s.step(0, 0, 0)
    s.step(0, 0, 0)
    s.reset(0.5)
    s.step(0, 0, 0)
    assert times == [0.0, 0.5, 0.0]


def test_foh_matrices_exact_for_ramp():
    # x' = -x + u, x(0) = 0, u ramping 0 -> 1 over dt: x(dt) = dt - 1 + e^{-dt} (closed form).
    dt = 0.3
    phi, g0, g1 = foh_matrices([[-1.0]], [[1.0]], dt)
    assert phi[0, 0] == pytest.approx(np.exp(-dt), rel=1e-14)
    assert g1[0, 0] == pytest.approx((dt - 1 + np.exp(-dt)) / dt, rel=1e-13)
    assert g0[0, 0] + g1[0, 0] == pytest.approx(1 - np.exp(-dt), rel=1e-13)  # held u = 1


def test_run_specimen_matches_scipy_lsim_of_the_modal_equations():
    # Independent reference: scipy.signal.lsim of the modal equations written out here
    # (q̈_n + 2ζ_n ω_n q̇_n + ω_n² q_n = −a, F = m_0 a − Σ m_n(ω_n² q_n + 2ζ_n ω_n q̇_n)), whose
    # linear input interpolation is, like the specimen's FOH step, exact for a piecewise-linear
    # table acceleration. Both are exact, so they agree to round-off (measured 2e-15): 1e-12 of the
    # peak force; a zero-order hold would be off by 7e-3.
    from scipy import signal

    tld = LinearTLD(paper_tank())
    dt = 1 / 1024
    rng = np.random.default_rng(5)
    a = np.convolve(rng.standard_normal(2000), np.ones(20) / 20, mode="same")  # broadband, 10 modes
    force = run_specimen(tld, dt, np.zeros_like(a), np.zeros_like(a), a)
    w, z = tld.omegas, tld.damping_ratios
    m_n = tld.mass * tld.mass_fractions
    n = w.size
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(w**2), -np.diag(2 * z * w)]])
    B = np.r_[np.zeros(n), -np.ones(n)][:, None]
    C = -np.r_[m_n * w**2, 2 * m_n * z * w][None, :]
    D = [[tld.mass - m_n.sum()]]
    _, expected, _ = signal.lsim((A, B, C, D), a, np.arange(a.size) * dt)
    np.testing.assert_allclose(force, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)))
    assert np.max(np.abs(force - tld.mass * a)) > 0.1 * np.max(np.abs(force))  # the sloshing matters
    with pytest.raises(ParameterError, match="acceleration"):
        run_specimen(tld, dt, a, a, a[:-1])
