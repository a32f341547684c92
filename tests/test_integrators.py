"""The explicit CDM (paper Eqs. 2–9): closed forms, its period error, stability, an exact reference."""

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sp

from stst.errors import StabilityError
from stst.integrators import CentralDifference, SparseInverse, period_error, response, stability_limit
from stst.motions import integrate, load_motion, synthetic_motion
from stst.profiles import profile_samples
from stst.structure import Structure, modes, paper_frame, uniform_shear_frame


def sdof(omega=2 * np.pi, zeta=0.0, m=1.0):
    return Structure(M=[[m]], C=[[2 * zeta * omega * m]], K=[[omega**2 * m]])


def free_vibration(structure, dt, steps, d0=1.0, v0=0.0):
    cdm = CentralDifference(structure, dt)
    cdm.reset(d0=[d0], v0=[v0])
    out = []
    for _ in range(steps):
        cdm.step(ag=0.0)
        out.append(cdm.d[0])
    return np.array(out)


def test_undamped_free_vibration_is_the_discrete_cosine():
    # Closed form of the CDM recurrence d_{n+1} = (2 − ω²Δt²) d_n − d_{n−1} with the start-up
    # d_{−1} = d_0 + ½Δt² a_0 = cos θ: d_n = cos(nθ), cos θ = 1 − ω²Δt²/2. Exact to round-off.
    omega, dt = 2 * np.pi, 0.05
    d = free_vibration(sdof(omega), dt, 400)
    theta = np.arccos(1 - (omega * dt) ** 2 / 2)
    np.testing.assert_allclose(d, np.cos(theta * np.arange(400)), atol=1e-10)


@pytest.mark.parametrize("omega_dt", [0.05, 0.3, 1.0, 1.9])
def test_period_error_matches_its_formula(omega_dt):
    # Reference: the CDM's numerical period T̄ = 2πΔt/θ with sin(θ/2) = ωΔt/2 (e.g. Hughes,
    # "The Finite Element Method", §9.3). Measured here from zero crossings of a long free run;
    # the crossing interpolation is linear, so compare with a tolerance of 1e-3 of a period.
    omega = 2 * np.pi
    dt = omega_dt / omega
    steps = int(60 / dt)
    d = free_vibration(sdof(omega), dt, steps)
    crossings = np.nonzero(np.diff(np.sign(d)) > 0)[0]
    t = np.array([(k + d[k] / (d[k] - d[k + 1])) * dt for k in crossings])
    measured = np.mean(np.diff(t))
    assert measured / (2 * np.pi / omega) - 1 == pytest.approx(period_error(omega, dt), abs=1e-3)
    # Leading term −(ωΔt)²/24; the next term of the arcsin series is ≈ 0.07 (ωΔt)² relative to it.
    if omega_dt <= 1.0:  # near the limit the series no longer applies
        assert period_error(omega, dt) == pytest.approx(-(omega_dt**2) / 24, rel=0.1 * omega_dt**2)


def test_damped_step_response_matches_the_closed_form():
    # Closed form for a unit step force on a damped SDOF (ζ = 5 %):
    # d = (F/k)[1 − e^{−ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t)].
    # The CDM's dominant error is its phase drift ω t (ωΔt)²/24; at t ≤ 5 s with ωΔt = 0.0314
    # that is < 1.3e-3 rad, so a bound of 2e-3 on the peak-normalised error.
    omega, zeta, dt = 2 * np.pi, 0.05, 0.005
    t = np.arange(1001) * dt
    r = response(sdof(omega, zeta), np.full(t.size, -1.0), dt)  # -m a_g = +1 N
    wd = omega * np.sqrt(1 - zeta**2)
    exact = 1 - np.exp(-zeta * omega * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    exact /= omega**2
    assert np.max(np.abs(r.d[:, 0] - exact)) / np.max(exact) < 2e-3
    # The exact (first-order-hold) integrator reproduces it to round-off.
    e = response(sdof(omega, zeta), np.full(t.size, -1.0), dt, method="exact")
    np.testing.assert_allclose(e.d[:, 0], exact, atol=1e-12)


def test_harmonic_steady_state_matches_the_closed_form():
    # Closed form: |X| = (F/k)/√((1−r²)² + (2ζr)²). The CDM error is O((ωΔt)²) in amplitude:
    # here (ωΔt)² = 1e-3, so a 3e-3 relative tolerance.
    omega, zeta, dt = 2 * np.pi, 0.05, 0.005
    w = 0.8 * omega
    t = np.arange(int(40 / dt)) * dt
    r = response(sdof(omega, zeta), -np.sin(w * t), dt)
    late = t > 30
    amplitude = np.sqrt(2 * np.mean(r.d[late, 0] ** 2))
    ratio = w / omega
    exact = (1 / omega**2) / np.sqrt((1 - ratio**2) ** 2 + (2 * zeta * ratio) ** 2)
    assert amplitude == pytest.approx(exact, rel=3e-3)


def test_step_beyond_the_stability_limit_is_refused_with_both_numbers():
    # Reference: PHYSICS.md §1, Δt < 2/ω_max = 0.02785 s for the paper's frame.
    frame = paper_frame()
    assert stability_limit(frame) == pytest.approx(2 / 71.81, rel=1e-4)
    with pytest.raises(StabilityError) as info:
        CentralDifference(frame, 0.028)
    assert "0.027851" in str(info.value) and "0.028" in str(info.value) and info.value.name == "dt"


def test_just_below_the_limit_stays_bounded():
    # |d_n| ≤ 1/sin θ for the CDM recurrence with |cos θ| < 1; with ωΔt = 0.999·2 it is bounded.
    omega = 10.0
    d = free_vibration(sdof(omega), 0.999 * 2 / omega, 5000)
    assert np.all(np.isfinite(d)) and np.max(np.abs(d)) < 30


def test_explicit_targets_are_equations_2_3_6():
    # Eqs. 2, 3, 6–8: the targets of interval i are built from d^I_{i−1}, d^I_i, d^I_{i+1}.
    frame = paper_frame()
    dt = 1 / 256
    rng = np.random.default_rng(3)
    ag = rng.standard_normal(50)
    cdm = CentralDifference(frame, dt)
    history, targets = [], []
    for i in range(50):
        targets.append(cdm.step(ag[i], fe=10.0 * np.sin(i)))
        history.append(targets[-1].d)
    d = np.array(history + [targets[-1].d_next])
    for i in range(1, 49):
        assert targets[i].v == pytest.approx((d[i + 1] - d[i - 1]) / (2 * dt), rel=1e-12, abs=1e-15)
        assert targets[i].a == pytest.approx((d[i + 1] - 2 * d[i] + d[i - 1]) / dt**2, rel=1e-9, abs=1e-12)
        assert targets[i].d_next == d[i + 1]


def test_quadratic_profile_ends_exactly_at_the_next_displacement():
    # Paper Eq. 5 with Eqs. 6–8 is the parabola through d_{i−1}, d_i, d_{i+1}: at τ = Δt it is
    # d_{i+1} (algebraic identity; round-off only).
    frame = paper_frame()
    dt = 1 / 100
    cdm = CentralDifference(frame, dt)
    rng = np.random.default_rng(7)
    for _ in range(200):
        tg = cdm.step(rng.standard_normal())
        end = tg.d + tg.v * dt + 0.5 * tg.a * dt**2
        assert end == pytest.approx(tg.d_next, rel=1e-12, abs=1e-14)
        # the profile's last sample is one controller period before the end of the interval
        d_samples, _, _ = profile_samples("quadratic", tg, dt, 20)
        tau = dt * 19 / 20
        assert d_samples[-1] == pytest.approx(tg.d + tg.v * tau + 0.5 * tg.a * tau**2, rel=1e-12, abs=1e-15)


def test_velocity_jump_at_each_knot():
    # PHYSICS.md §2: the velocity of the parabola at t_{i+1}, v_i + a_i Δt, differs from the next
    # central-difference velocity v_{i+1} by the third difference/(2Δt) ≈ (ωΔt)²/2·Aω for a
    # harmonic of amplitude A; the leading term is exact to O((ωΔt)²), hence 2 % here (ωΔt = 0.1).
    omega, dt = 10.0, 0.01
    cdm = CentralDifference(sdof(omega), dt)
    cdm.reset(d0=[1.0])
    targets = [cdm.step(0.0) for _ in range(400)]
    jumps = [abs(targets[i].v + targets[i].a * dt - targets[i + 1].v) for i in range(399)]
    assert max(jumps) == pytest.approx((omega * dt) ** 2 / 2 * omega, rel=0.02)


def test_stepping_block_matches_the_exact_ramp_response():
    # Independent reference: the closed form of a damped SDOF at rest under a load growing
    # linearly in time, F(t) = F1 t (split between the ground term −m a_g and the interface
    # force f_E, so both inputs of step() are exercised):
    #   d = (F1/k)[t − 2ζ/ω + e^{−ζωt}((2ζ/ω) cos ω_d t + ((2ζ² − 1)/ω_d) sin ω_d t)],
    #   v = (F1/k)[1 − e^{−ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t)],  a = (F1/k)(ω²/ω_d) e^{−ζωt} sin ω_d t.
    # The CDM reproduces the linear particular part exactly; on the free oscillation (amplitude
    # F1/(kω) e^{−ζωt}) it makes an amplitude error (ωΔt)²/8 and a phase drift ωt(ωΔt)²/24
    # (undamped closed form of the recurrence), so the pointwise bound
    # 1.1·(ωΔt)²(1/8 + ωt/24)e^{−ζωt} on d, v, a scaled by F1/(kω), F1/k, F1ω/k; the 10 % covers
    # the O(ζ(ωΔt)²) damping terms (measured: 0.91–0.93 of the unfactored bound for ζ ≤ 5 %).
    m, omega, zeta, dt, steps = 2.0, 2 * np.pi, 0.02, 0.01, 500
    k = m * omega**2
    structure = sdof(omega, zeta, m)
    t = np.arange(steps) * dt
    ag, fe = -0.5 * t, -3.0 * t  # F = −m a_g − f_E = (0.5 m + 3) t
    f1 = 0.5 * m + 3.0
    cdm = CentralDifference(structure, dt)
    d, v, a = (np.empty(steps) for _ in range(3))
    for i in range(steps):
        cdm.step(ag[i], fe[i])
        d[i], v[i], a[i] = cdm.d[0], cdm.v[0], cdm.a[0]
    wd = omega * np.sqrt(1 - zeta**2)
    decay = np.exp(-zeta * omega * t)
    free = decay * (2 * zeta / omega * np.cos(wd * t) + (2 * zeta**2 - 1) / wd * np.sin(wd * t))
    d_exact = f1 / k * (t - 2 * zeta / omega + free)
    v_exact = f1 / k * (1 - decay * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t)))
    a_exact = f1 / k * omega**2 / wd * decay * np.sin(wd * t)
    bound = 1.1 * (omega * dt) ** 2 * (1 / 8 + omega * t / 24) * decay
    ratios = [
        np.max(np.abs(x - x_exact) / (bound * scale))
        for x, x_exact, scale in (
            (d, d_exact, f1 / (k * omega)),
            (v, v_exact, f1 / k),
            (a, a_exact, f1 * omega / k),
        )
    ]
    # within the bound, and of its size (a wrong start-up or a first-order error would not be)
    assert all(0.5 < r <= 1.0 for r in ratios), ratios


def test_paper_frame_under_el_centro_agrees_with_the_exact_solution(motions_dir):
    # Independent reference: the exact first-order-hold state-space solution (matrix exponential).
    # Tolerance derived from the CDM's period error: the first mode (which dominates the roof
    # displacement) accumulates a phase drift ω₁T(ω₁Δt)²/24; the normalised RMS error of a drift
    # growing linearly from zero is below its final value, so that value is the bound.
    m = load_motion(motions_dir / "elcentro_1940_ns_peknold_dt002.AT2").scaled_to_pga(0.35)
    frame = paper_frame()
    w1 = modes(frame).omega[0]
    errors = {}
    for dt in (1 / 2048, 1 / 1024):
        ag = integrate(m.resampled(dt)).acceleration
        cdm = response(frame, ag, dt)
        exact = response(frame, ag, dt, method="exact")
        err = cdm.d[:, 2] - exact.d[:, 2]
        errors[dt] = np.sqrt(np.mean(err**2) / np.mean(exact.d[:, 2] ** 2))
        bound = w1 * m.duration * (w1 * dt) ** 2 / 24
        assert errors[dt] < bound
    # Second order: halving Δt divides the error by 4 (±10 %).
    assert errors[1 / 1024] / errors[1 / 2048] == pytest.approx(4.0, rel=0.1)


# --- sparse substructures -------------------------------------------------------------------


def sparse_copy(structure):
    return Structure(
        sp.csr_array(structure.M),
        sp.csr_array(structure.C),
        sp.csr_array(structure.K),
        structure.interface_dof,
    )


def roundoff_bound(structure, dt, steps):
    # Round-off accumulation in the CDM: each step rounds d_{i+1} by about ε|d|, a velocity error
    # ε|d|/Δt that the lowest mode turns into a free vibration of amplitude ε|d|/(ω₁Δt); N steps
    # add at most linearly. Two correct implementations that round differently (a dense inverse
    # vs a sparse factorisation) may therefore differ by N ε / (ω₁ Δt) relative to the peak.
    w1 = modes(structure.dense(), n_modes=1).omega[0]
    return steps * np.finfo(float).eps / (w1 * dt)


@pytest.mark.parametrize(
    ("name", "dt"), [("paper", 1 / 2048), ("frame50", 1 / 1024), ("frame50-consistent", 1 / 1024)]
)
def test_sparse_and_dense_central_difference_agree(name, dt):
    # Same algorithm, same start-up; the sparse path factorises A once (SuperLU) where the dense
    # one inverts it, so the two agree to round-off (bound above), with a prescribed interface force.
    structure = {
        "paper": sparse_copy(paper_frame()),
        "frame50": uniform_shear_frame(50, 357.5, 586_500.0),
        "frame50-consistent": uniform_shear_frame(50, 357.5, 586_500.0, mass="consistent"),
    }[name]
    ag = integrate(synthetic_motion(seed=1, duration=4.0).resampled(dt)).acceleration
    fe = 20.0 * np.sin(2 * np.pi * 3.0 * np.arange(ag.size) * dt)
    sparse = response(structure, ag, dt, fe=fe)
    dense = response(structure.dense(), ag, dt, fe=fe)
    for x, y in ((sparse.d, dense.d), (sparse.v, dense.v), (sparse.a, dense.a)):
        assert np.max(np.abs(x - y)) <= roundoff_bound(structure, dt, ag.size) * np.max(np.abs(y))


def test_sparse_step_targets_match_the_dense_ones():
    frame = uniform_shear_frame(50, 357.5, 586_500.0)
    a, b = CentralDifference(frame, 1 / 1024), CentralDifference(frame.dense(), 1 / 1024)
    for i in range(50):
        ta, tb = a.step(ag=0.5 * np.sin(0.1 * i), fe=3.0), b.step(ag=0.5 * np.sin(0.1 * i), fe=3.0)
        assert ta.d_next == pytest.approx(tb.d_next, rel=1e-12, abs=1e-18)
        assert ta.a == pytest.approx(tb.a, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("mass", ["lumped", "consistent"])
def test_stability_limit_of_a_sparse_frame_matches_the_dense_one(mass):
    # Reference: 2/ω_max from all eigenvalues of the densified problem (LAPACK eigh). The sparse
    # limit is bracketed by positive-definiteness certificates to a relative 1e-10 and is never
    # above the true limit (only the dense reference's own round-off, ~1e-15, may differ).
    frame = uniform_shear_frame(200, 357.5, 586_500.0, mass=mass)
    dense = 2 / np.sqrt(scipy.linalg.eigh(frame.K.toarray(), frame.M.toarray(), eigvals_only=True)[-1])
    limit = stability_limit(frame)
    assert dense * (1 - 1e-9) <= limit <= dense * (1 + 1e-13)
    assert stability_limit(frame.dense()) == pytest.approx(dense, rel=1e-12)


def test_sparse_cdm_refuses_a_step_beyond_its_limit():
    frame = uniform_shear_frame(1000, 357.5, 586_500.0)
    limit = stability_limit(frame)
    # lumped uniform chain: ω_max = 2√(k/m) sin((2n − 1)π / (2(2n + 1))) ≈ 2√(k/m)
    assert limit == pytest.approx(1 / np.sqrt(586_500.0 / 357.5), rel=1e-5)
    with pytest.raises(StabilityError, match="omega_max"):
        CentralDifference(frame, 1.01 * limit)


def test_sparse_inverse_is_the_inverse():
    # Diagonal A: the reciprocal; banded A: the SuperLU solve, against numpy's dense solve.
    rng = np.random.default_rng(0)
    frame = uniform_shear_frame(40, 357.5, 586_500.0, mass="consistent")
    A = frame.M / 1024.0**2 + frame.C * 512.0
    r = rng.standard_normal(40)
    np.testing.assert_allclose(SparseInverse(A) @ r, np.linalg.solve(A.toarray(), r), rtol=1e-12)
    diag = sp.diags_array(rng.uniform(1, 2, 40))
    assert SparseInverse(diag).diagonal
    # r · (1/a) rounds twice where r / a rounds once: within two units in the last place
    np.testing.assert_allclose(SparseInverse(diag) @ r, r / diag.diagonal(), rtol=2 * np.finfo(float).eps)
