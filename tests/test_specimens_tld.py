"""TLD models: linear multimodal, shallow water, Yu et al. NSD (stst.specimens.tld_*)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from stst.errors import ParameterError, StabilityError
from stst.specimens import (
    NSDTLD,
    LinearTLD,
    ModelValidityWarning,
    ShallowWaterTLD,
    Tank,
    paper_tank,
    run_specimen,
)

DT = 1 / 2048  # the paper's controller rate


def sine_response(specimen, omega_modes, zeta_modes, f, dt, duration, amplitude):
    """Complex F/(m_w a) at f [Hz] from stepping a sine of acceleration from rest.

    The output of a linear system started from rest is the steady sinusoid plus
    the free decay of its modes; fitting both (least squares with the modes'
    known frequencies and damping) isolates the steady part without waiting for
    the ~13 s decay time of a 0.5 % damped mode.
    """
    t = np.arange(int(duration / dt)) * dt
    w = 2 * np.pi * f
    a = amplitude * np.sin(w * t)
    force = run_specimen(specimen, dt, 0 * t, 0 * t, a)
    columns = [np.sin(w * t), np.cos(w * t)]
    for wn, z in zip(omega_modes, zeta_modes, strict=True):
        env = np.exp(-z * wn * t)
        wd = wn * np.sqrt(1 - z**2)
        columns += [env * np.cos(wd * t), env * np.sin(wd * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(columns), force, rcond=None)
    # F = Re(H A e^{iωt}) with a = A sin ωt = Re(-i A e^{iωt}): F = |H|A sin(ωt + φ)
    return complex(coef[0], coef[1]) / (specimen.mass * amplitude)


def test_linear_model_first_mode_is_exact():
    # LinearTLD uses the closed-form ω_n; ω1 = 17.40 rad/s (PHYSICS.md §5).
    tld = LinearTLD(paper_tank())
    assert tld.omegas[0] == pytest.approx(17.40, abs=0.005)
    assert tld.omegas[0] == paper_tank().frequencies(1)[0]


def test_linear_model_steady_state_equals_modal_series():
    # Analytic modal series F/(m_w a) = 1 + Σ μ_n ω²/(ω_n² - ω² + 2iζ_nω_nω) (tank.py); the stepping is
    # exact for a piecewise-linear input, whose first-harmonic error is ~(ωΔt)²/12 < 3e-5 at 5 Hz,
    # so the 0.5 % of the issue is a loose bound; we ask 0.5 % on the complex ratio.
    tld = LinearTLD(paper_tank())
    for f in np.arange(0.5, 5.01, 0.5):
        measured = sine_response(tld, tld.omegas, tld.damping_ratios, f, DT, 6.0, 0.01)
        expected = complex(tld.frequency_response(f))
        assert abs(measured - expected) <= 0.005 * abs(expected), f


def test_both_models_tend_to_rigid_water_at_low_frequency():
    # F -> m_w a as ω -> 0 (quasi-static tilt); at 0.1 Hz the analytic excess is 0.07 % (linear)
    # and 0.1 % (shallow water, 81 % of the water in mode 1); 0.3 % bounds both plus fit error.
    tank = paper_tank()
    assert complex(LinearTLD(tank).frequency_response(0.0)) == 1.0
    with pytest.warns(ModelValidityWarning):
        sw = ShallowWaterTLD(tank, n_cells=20)
    lin = LinearTLD(tank)
    for model in (lin, sw):
        dt = 1 / 512
        t = np.arange(int(20.0 / dt)) * dt
        a = 0.05 * np.sin(2 * np.pi * 0.1 * t)
        force = run_specimen(model, dt, 0 * t, 0 * t, a)
        gain = np.linalg.lstsq(a[:, None], force, rcond=None)[0][0] / tank.water_mass
        assert gain == pytest.approx(1.0, abs=3e-3)


def test_linear_model_warns_once_when_waves_are_large():
    # Validity: |η_wall| <= 0.3 h; a resonant 0.5 m/s² sine exceeds it within a few cycles.
    tld = LinearTLD(paper_tank())
    t = np.arange(int(4.0 / DT)) * DT
    with pytest.warns(ModelValidityWarning, match="small-amplitude") as record:
        run_specimen(tld, DT, 0 * t, 0 * t, 0.5 * np.sin(tld.omegas[0] * t))
    assert len([w for w in record if issubclass(w.category, ModelValidityWarning)]) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error", ModelValidityWarning)
        run_specimen(tld, DT, 0 * t, 0 * t, 0.01 * np.sin(tld.omegas[0] * t))


def test_amplitude_dependent_damping_lowers_resonant_response():
    t = np.arange(int(6.0 / DT)) * DT
    peaks = []
    for beta in (0.0, 0.5):
        tld = LinearTLD(paper_tank(), amplitude_damping=beta, max_wave_ratio=10.0)
        a = 0.05 * np.sin(tld.omegas[0] * t)
        peaks.append(np.abs(run_specimen(tld, DT, 0 * t, 0 * t, a)).max())
    assert peaks[1] < 0.9 * peaks[0]


# --- shallow water ---------------------------------------------------------------------------


@pytest.fixture
def paper_sw():
    with pytest.warns(ModelValidityWarning, match="shallow-water range"):
        return ShallowWaterTLD(paper_tank())


def test_shallow_water_first_mode_within_one_percent(paper_sw):
    # With σ the continuum ω1 is exactly √(g k1 tanh(k1 h)) = 17.40 rad/s; N = 40 cells lower it by
    # sin(π/80)/(π/80) - 1 = -0.026 %; the issue asks 1 %.
    assert paper_sw.omega_1 == pytest.approx(17.401, abs=1e-3)
    assert paper_sw.natural_frequencies()[0] == pytest.approx(17.40, rel=0.01)
    # In the model the first mode holds 8/π² = 81 % of the water (PHYSICS.md §5), not 51 %.
    assert paper_sw.modal_mass_fractions()[0] == pytest.approx(8 / np.pi**2, abs=3e-3)


def test_shallow_water_free_decay_and_volume(paper_sw):
    # Free decay after a Hann-windowed resonant burst, small amplitude (|η| < 0.03 h):
    # (1) frequency of the wall-to-wall elevation difference = ω1 within 1 %;
    # (2) the linear energy ½gΣη² + ½σhΣu² decays as e^{-λt}, λ = 2ζω1 (every mode has the same λ),
    #     tolerance 2 % for the energy ripple and the O(η²) nonlinear damping;
    # (3) volume Σ η Δx stays 0 to round-off (flux-form continuity).
    sw, dt = paper_sw, 1 / 1024
    t = np.arange(int(25.0 / dt)) * dt
    burst = 3.0
    w = sw.natural_frequencies()[0]
    a = np.where(t < burst, 0.005 * np.sin(w * t) * np.sin(np.pi * t / burst) ** 2, 0.0)
    sw.reset(dt)
    energy, diff, volume = [], [], []
    for ak in a:
        sw.step(0.0, 0.0, ak)
        eta, u = sw.surface_elevation, sw.velocity
        energy.append(0.5 * sw.tank.gravity * np.sum(eta**2) + 0.5 * sw.sigma * sw.tank.depth * np.sum(u**2))
        diff.append(eta[0] - eta[-1])
        volume.append(eta.sum() * sw.dx)
    late = t > burst + 0.5
    x, tl = np.asarray(diff)[late], t[late]
    up = np.where((x[:-1] < 0) & (x[1:] >= 0))[0]
    crossings = tl[up] - x[up] * dt / (x[up + 1] - x[up])
    assert 2 * np.pi / np.mean(np.diff(crossings)) == pytest.approx(17.40, rel=0.01)
    rate = -np.polyfit(tl, np.log(np.asarray(energy)[late]), 1)[0]
    assert rate == pytest.approx(2 * sw.damping_ratio * sw.omega_1, rel=0.02)
    assert np.max(np.abs(volume)) < 1e-15 * sw.tank.length * sw.tank.depth * 1e3


def test_shallow_water_conserves_volume_with_breaking():
    # Large resonant motion with breaking switched on low (threshold 0.2 h): volume still to round-off.
    sw = ShallowWaterTLD(Tank(0.4, 0.6, 0.04), breaking_threshold=0.2)
    dt = 1 / 1024
    t = np.arange(int(20.0 / dt)) * dt
    a = 0.3 * np.sin(sw.natural_frequencies()[0] * t)
    sw.reset(dt)
    worst, peak = 0.0, 0.0
    for ak in a:
        sw.step(0.0, 0.0, ak)
        eta = sw.surface_elevation
        worst = max(worst, abs(eta.sum()) * sw.dx)
        peak = max(peak, np.abs(eta).max())
    assert peak > 0.2 * sw.tank.depth  # breaking really happened
    assert worst < 1e-16 * 1e3 * sw.tank.length * sw.tank.depth  # ~1000 ulps of the still volume / b


def test_shallow_water_small_amplitude_matches_its_linearisation():
    # Stepping vs the linearised discrete model's modal series (same cells, no Δt error): the time
    # step adds (ωΔt)²/24 and the nonlinearity O(η/h) ≈ 1e-3 at this amplitude; 1 % tolerance in units
    # of m_w a (1.5 Hz sits near the anti-resonance between modes 1 and 2, where |F| is only 0.03 m_w a).
    sw = ShallowWaterTLD(Tank(0.4, 0.6, 0.04), n_cells=20)
    omegas = sw.natural_frequencies()
    zetas = sw.damping_ratio * sw.omega_1 / omegas
    for f in (0.5, 1.0, 1.5):
        measured = sine_response(sw, omegas, zetas, f, 1 / 512, 8.0, 0.002)
        expected = complex(sw.frequency_response(f))
        assert abs(measured - expected) <= 0.01 * max(abs(expected), 1.0), f


def test_shallow_water_cfl_is_refused_with_limit_and_value(paper_sw):
    limit = paper_sw.max_dt()
    with pytest.raises(StabilityError, match=r"^dt: expected a sample period <= .* got 0\.01$"):
        paper_sw.reset(0.01)
    assert f"{limit:.4g}" in str(pytest.raises(StabilityError, paper_sw.reset, 0.01).value)
    paper_sw.reset(0.99 * limit)  # just inside: accepted
    ShallowWaterTLD(Tank(0.4, 0.6, 0.04), substeps=4).reset(0.01)  # substeps lift the limit


def test_shallow_water_depth_range():
    with pytest.raises(ParameterError, match="h/L = 2"):
        ShallowWaterTLD(Tank(0.05, 0.6, 0.1))
    with warnings.catch_warnings():
        warnings.simplefilter("error", ModelValidityWarning)
        ShallowWaterTLD(Tank(0.4, 0.6, 0.04))  # h/L = 0.1: inside, no warning


# --- NSD (Yu et al. 1999) -------------------------------------------------------------------


def test_nsd_power_laws_and_warnings():
    # κ = 1.075 Λ^0.007, ζ = 0.52 Λ^0.35 (defaults, unverified recollection), Λ = A/L.
    tank = Tank(0.4, 0.6, 0.04)
    nsd = NSDTLD(tank, amplitude=0.004)
    lam = 0.004 / 0.4
    assert nsd.frequency_ratio == pytest.approx(1.075 * lam**0.007, rel=1e-12)
    assert nsd.damping_ratio == pytest.approx(0.52 * lam**0.35, rel=1e-12)
    assert nsd.omega == pytest.approx(nsd.frequency_ratio * tank.frequencies(1)[0], rel=1e-12)
    with pytest.warns(ModelValidityWarning, match="softens"):
        NSDTLD(paper_tank(), amplitude=0.002)  # h/L = 0.44 > 0.337
    with pytest.warns(ModelValidityWarning, match="fitted range"):
        NSDTLD(tank, amplitude=1e-5)
    with pytest.raises(ParameterError, match="h/L"):
        NSDTLD(Tank(0.05, 0.6, 0.1), amplitude=0.002)
    with pytest.raises(ParameterError, match="amplitude"):
        NSDTLD(tank, amplitude=-0.002)


@pytest.mark.parametrize("mass_model", ["water", "first-mode"])
def test_nsd_stepping_matches_tmd_response(mass_model):
    # Equivalent TMD: F/(m_w a) = 1 + μ ω²/(ω_d² - ω² + 2iζω_dω); heavily damped, so a fit without the
    # transient terms still converges; 0.5 % as for the linear model.
    nsd = NSDTLD(Tank(0.4, 0.6, 0.04), amplitude=0.004, mass_model=mass_model)
    for f in (0.2, 1.0, 2.0):
        measured = sine_response(nsd, [nsd.omega], [nsd.damping_ratio], f, DT, 4.0, 0.01)
        assert abs(measured - complex(nsd.frequency_response(f))) <= 0.005 * abs(measured)
    assert complex(nsd.frequency_response(0.0)) == 1.0
