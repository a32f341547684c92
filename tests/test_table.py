"""Shaking table plant (Eq. 10) as a stepping block."""

from __future__ import annotations

import control
import numpy as np
import pytest

from stst.errors import ParameterError
from stst.table import (
    PAPER_PLANT,
    PlantParameters,
    Sensor,
    ShakingTable,
    TableSensors,
    continuous_matrices,
    paper_table,
    plant_polynomials,
)
from stst.units import m_to_mm, mm_to_m

PLANT = PlantParameters(34.0, 2 * np.pi * 20, 0.1)
FS = 2048.0


def run_open_loop(table, u):
    out = [table.measurement]
    for uk in u:
        out.append(table.step(uk))
    return np.array(out)


def test_zoh_step_matches_python_control_c2d():
    # Reference: python-control's exact ZOH of W0(s) (Eq. 10); both exact → 1e-9 relative.
    table = ShakingTable(PLANT, FS)
    u = np.sin(np.arange(500) * 0.05)
    y = run_open_loop(table, u)[:, 0]
    w0 = control.tf([PLANT.kv], [1 / PLANT.omega0**2, 2 * PLANT.xi0 / PLANT.omega0, 1, 0])
    resp = control.forced_response(control.c2d(w0, 1 / FS, "zoh"), np.arange(501) / FS, np.r_[u, 0])
    # python-control goes tf → ss → c2d: agreement to 1e-9 of the peak response
    assert np.max(np.abs(y - mm_to_m(resp.outputs))) <= 1e-9 * np.max(np.abs(y))


def test_constant_command_gives_velocity_kv_u():
    # Closed form: W0 → Kv/s at low frequency, so 1 V gives Kv mm/s in steady state.
    table = ShakingTable(PLANT, FS)
    run_open_loop(table, np.ones(4096))
    m = table.measurement
    assert m.true_velocity == pytest.approx(mm_to_m(PLANT.kv), rel=1e-6)
    assert m.true_acceleration == pytest.approx(0.0, abs=1e-9)


def test_reaction_force_needs_table_mass_and_matches_static_spring():
    # Closed form: a constant force F on the oil spring k_h = m ω0² deflects the table by −F/k_h.
    free = ShakingTable(PLANT, FS)
    mass = 500.0
    table = ShakingTable(PLANT, FS, table_mass_kg=mass)
    for _ in range(8192):
        m = table.step(0.0, 1000.0)
    assert m.true_displacement == pytest.approx(-1000.0 / (mass * PLANT.omega0**2), rel=1e-6)
    free.reset()
    for _ in range(10):
        assert free.step(0.0, 1000.0).true_displacement == 0.0


def test_delay_shifts_response_by_whole_samples():
    base, delayed = ShakingTable(PLANT, FS), ShakingTable(PLANT, FS, delay_samples=3)
    u = np.random.default_rng(1).standard_normal(200)
    y0 = run_open_loop(base, u)[:, 0]
    y3 = run_open_loop(delayed, u)[:, 0]
    assert np.allclose(y3[3:], y0[:-3], rtol=0, atol=1e-15)
    assert np.all(y3[:4] == 0.0)


def test_valve_lag_step_and_sine_response_match_closed_forms():
    # Closed forms for a first-order valve lag τ_v behind a 2-sample transport delay.
    tau, delay = 0.005, 2
    dt = 1 / FS
    # (1) Step: the valve opening u_v (state 3) is 1 − e^{−(k−2)Δt/τ_v} at sample k ≥ 2, exactly
    #     (a held input through a first-order lag, discretised exactly): round-off, 1e-12.
    table = ShakingTable(PLANT, FS, valve_time_constant_s=tau, delay_samples=delay)
    uv = [table.state[3]]
    for _ in range(200):
        table.step(1.0)
        uv.append(table.state[3])
    k = np.arange(201)
    expected = np.where(k >= delay, 1 - np.exp(-(k - delay) * dt / tau), 0.0)
    np.testing.assert_allclose(uv, expected, rtol=0, atol=1e-12)
    # (2) Sine at 10 Hz: the sampled steady state is W(jω)·ZOH(jω)·e^{−jω·2Δt} with
    #     W = Kv/(s(s²/ω0² + 2ξ0 s/ω0 + 1)(τ_v s + 1)) and ZOH = (1 − e^{−jωΔt})/(jωΔt), evaluated
    #     by hand. Neglected: the aliased images (|W| at ω ± 2π·fs, ~1e-10 relative) and the
    #     transient left after 1.5 s (e^{−ξ0 ω0 · 1.5 s} ≈ 7e-9), hence 1e-8 on the complex gain
    #     (measured 3e-11).
    f = 10.0
    w = 2 * np.pi * f
    n = int(2.5 * FS)
    t = np.arange(n) * dt
    table.reset()
    y = run_open_loop(table, np.sin(w * t))[:n, 0]
    late = t >= 1.5
    # least squares on [sin, cos, 1]: the integrator of W0 leaves a constant offset
    basis = np.column_stack([np.sin(w * t[late]), np.cos(w * t[late]), np.ones(late.sum())])
    (b_sin, b_cos, _), *_ = np.linalg.lstsq(basis, m_to_mm(y[late]), rcond=None)
    measured = b_sin + 1j * b_cos  # y = Im(G e^{jωt}) = Re(G) sin ωt + Im(G) cos ωt
    s = 1j * w
    oil = s**2 / PLANT.omega0**2 + 2 * PLANT.xi0 * s / PLANT.omega0 + 1
    zoh = (1 - np.exp(-s * dt)) / (s * dt)
    by_hand = PLANT.kv / (s * oil * (tau * s + 1)) * zoh * np.exp(-s * delay * dt)
    assert abs(measured - by_hand) <= 1e-8 * abs(by_hand)
    # the check sees the lag: the same formula without it is off by |ω τ_v| = 31 %
    assert abs(measured - by_hand * (tau * s + 1)) > 0.3 * abs(by_hand)


def test_limits_saturate_and_are_counted():
    table = ShakingTable(PLANT, FS, command_limit_v=1.0, velocity_limit_m_s=0.01, stroke_limit_m=0.005)
    for _ in range(4096):
        m = table.step(10.0)
    assert m.true_displacement == pytest.approx(0.005)
    assert table.limit_events["command"] == 4096
    assert table.limit_events["stroke"] > 0
    # flow limit: the steady velocity is the 10 mm/s limit (10 V would give 340 mm/s)
    flow = ShakingTable(PLANT, FS, velocity_limit_m_s=0.01)
    for _ in range(4096):
        m = flow.step(10.0)
    assert m.true_velocity == pytest.approx(0.01, rel=1e-6)
    assert flow.limit_events["velocity"] == 4096


def test_command_quantisation():
    a = ShakingTable(PLANT, FS, command_resolution_v=0.1)
    b = ShakingTable(PLANT, FS)
    assert a.step(0.26).true_velocity == pytest.approx(b.step(0.3).true_velocity, rel=1e-12)


def test_sensor_noise_is_seeded_and_quantised():
    sensors = TableSensors(displacement=Sensor(noise_std=1e-5, resolution=1e-6))
    runs = []
    for _ in range(2):
        t = ShakingTable(PLANT, FS, sensors=sensors, rng=np.random.default_rng(7))
        runs.append([t.step(0.1).displacement for _ in range(50)])
    assert runs[0] == runs[1]
    d = np.array(runs[0])
    assert np.allclose(d / 1e-6, np.round(d / 1e-6), atol=1e-6)
    with pytest.raises(ParameterError, match="rng"):
        ShakingTable(PLANT, FS, sensors=sensors)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"kv": -1.0, "omega0": 100.0, "xi0": 0.1}, "kv"),
        ({"kv": 30.0, "omega0": -100.0, "xi0": 0.1}, "omega0"),
        ({"kv": 30.0, "omega0": 100.0, "xi0": 0.0}, "xi0"),
        ({"kv": 30.0, "omega0": 100.0, "xi0": 1.2}, "xi0"),
    ],
)
def test_bad_plant_parameters(kwargs, name):
    with pytest.raises(ParameterError, match=f"^{name}:"):
        PlantParameters(**kwargs)


def test_damping_override_and_sample_rate_check():
    assert PlantParameters(30.0, 100.0, 1.5, allow_unusual_damping=True).xi0 == 1.5
    with pytest.raises(ParameterError, match="^fs:.*samples per period"):
        ShakingTable(PAPER_PLANT, fs=100.0)
    with pytest.raises(ParameterError, match="delay_samples"):
        ShakingTable(PAPER_PLANT, 2048.0, delay_samples=1.5)
    with pytest.raises(ParameterError, match="bogus"):
        paper_table(bogus=1)


def assert_same_tf(a, b, c, d, ref_num, ref_den):
    # C (sI − A)⁻¹ B + D equals ref_num/ref_den to 1e-12 relative at 40 points s = jω up to
    # 1e4 rad/s (beyond Nyquist at 2048 Hz), more than the degree of either: the rational
    # functions are equal. (scipy's ss2tf loses ~1e-10 of the numerator to cancellation.)
    s = 1j * np.geomspace(1e-1, 1e4, 40)
    h = np.array([(c @ np.linalg.solve(si * np.eye(a.shape[0]) - a, b) + d)[0, 0] for si in s])
    ref = np.polyval(ref_num, s) / np.polyval(ref_den, s)
    assert np.max(np.abs(h - ref) / np.abs(ref)) <= 1e-12


@pytest.mark.parametrize("tau", [0.0, 0.002])
def test_continuous_matrices_realise_plant_polynomials(tau):
    # Eq. 10 once: the state space of the table has x/u = W0(s) of plant_polynomials,
    # times the valve lag 1/(τ s + 1); and x/F_r = −1000/(m_t ω0² (s²/ω0² + 2ξ0 s/ω0 + 1)).
    mass = 500.0
    A, B, C, D = continuous_matrices(PAPER_PLANT, tau, mass)
    num, den = plant_polynomials(PAPER_PLANT)
    lag = [tau, 1.0] if tau > 0 else [1.0]
    assert_same_tf(A, B[:, :1], C[:1], D[:1, :1], num, np.polymul(den, lag))
    k_h = mass * PAPER_PLANT.omega0**2
    oil = np.polydiv(den, [1.0, 0.0])[0]  # Eq. 10's oil column, without the valve integrator
    assert_same_tf(A, B[:, 1:], C[:1], D[:1, 1:], [-m_to_mm(1.0) / k_h], oil)
