"""Controllers, analysis (Eqs. 11–18, Routh) and design against python-control and closed forms."""

from __future__ import annotations

import control
import numpy as np
import pytest

from stst.control import (
    PAPER_PID_GAINS,
    PAPER_PID_VFF_GAINS,
    TABLE1_GAINS,
    PIDController,
    PIDGains,
    TVCController,
    TVCGains,
    check_closed_loop_stability,
    closed_loop_tf,
    continuous_sine_response,
    discrete_closed_loop,
    equivalent_characteristics,
    feedforward_cancelling_slow_pole,
    gain_margin,
    gains_for_characteristics,
    plant_tf,
    routh,
    routh_first_column,
    sine_response,
    slow_pole,
    spectral_radius,
)
from stst.errors import ParameterError, StabilityError
from stst.table import PAPER_FS_HZ, PAPER_PLANT, PlantParameters, ShakingTable, paper_table, plant_polynomials
from stst.tracking import track

FS = PAPER_FS_HZ
FREQS = np.array([0.5, 1.0, 2.0, 4.0])


def test_tvc_law_sign_convention():
    # u = Kdr r + Kvr ṙ + Kar r̈ − (Kdf y + Kvf ẏ + Kaf ÿ), lab units; Kvf < 0 is VPF.
    g = TVCGains(1.0, -0.5, 0.25, 2.0, 3.0, 4.0)
    u = TVCController(g, FS).step((0.001, 0.002, 0.003), (0.004, 0.005, 0.006))
    assert u == pytest.approx(2 * 1 + 3 * 2 + 4 * 3 - (1 * 4 - 0.5 * 5 + 0.25 * 6))
    assert TABLE1_GAINS.kvf == -0.02 and TABLE1_GAINS.is_vpf


def test_pid_integrator_derivative_and_antiwindup():
    fs = 100.0
    pid = PIDController(PIDGains(kp=1.0, ki=10.0, kd=0.1, derivative_filter_s=0.01), fs)
    e = 1e-3  # 1 mm error step
    u0 = pid.step((e, 0, 0), (0, 0, 0))
    # closed form of the first sample: Kp + Ki Δt + Kd/(Tf + Δt)
    assert u0 == pytest.approx(1.0 + 0.1 + 0.1 / 0.02)
    sat = PIDController(PIDGains(kp=1.0, ki=100.0), fs, command_limit_v=2.0)
    for _ in range(200):
        u = sat.step((e, 0, 0), (0, 0, 0))
    assert u == 2.0
    # clamped integrator: after the error reverses the output leaves saturation within a few samples
    outs = [sat.step((-e, 0, 0), (0, 0, 0)) for _ in range(3)]
    assert outs[-1] < 2.0


@pytest.mark.parametrize(
    "gains",
    [
        PAPER_PID_GAINS,
        TABLE1_GAINS,
        PIDGains(0.4, 2.0, 0.002),
        PAPER_PID_VFF_GAINS,
        PIDGains(0.4, 2.0, 0.002, kvff=0.02),
    ],
)
def test_simulated_sine_equals_discrete_frequency_response(gains):
    # Reference: python-control frequency response of the sampled loop (ZOH plant +
    # controller as implemented). Tolerance from the issue: 0.1 % and 0.05 ms; the
    # transient after 2 s is below 1e-6 of the response for every loop here.
    table = paper_table(limits=None)  # compared with the linear loop: no interlock
    ctrl = PIDController(gains, FS) if isinstance(gains, PIDGains) else TVCController(gains, FS)
    loop = discrete_closed_loop(table, ctrl)
    ratio, delay = sine_response(loop, FREQS)
    from stst import metrics

    for f, r_model, d_model in zip(FREQS, ratio, delay, strict=True):
        n0, n1 = int(2 * FS), int(4 * FS)
        t = np.arange(n1) / FS
        w = 2 * np.pi * f
        d = 0.002 * np.sin(w * t)
        res = track(table, ctrl, d, 0.002 * w * np.cos(w * t), -(w**2) * d)
        amp, _ = metrics.sine_fit(res.d[n0:], FS, f)
        assert amp / 0.002 == pytest.approx(r_model, rel=1e-3)
        assert metrics.phase_delay(d[n0:], res.d[n0:], FS, f) == pytest.approx(d_model, abs=5e-5)


def _python_control_loop(plant, gains):
    """The continuous loop r → y assembled from blocks with python-control, independently of
    stst.control: W0 from Eq. 10 by hand, u = F(s) r − H(s) y, so y/r = F W0/(1 + H W0)."""
    import control

    w0 = control.tf([plant.kv], [1 / plant.omega0**2, 2 * plant.xi0 / plant.omega0, 1, 0])
    if isinstance(gains, PIDGains):  # P(+ velocity feedforward) only: Ki = Kd = 0 in these presets
        assert gains.ki == 0 and gains.kd == 0
        feedback, forward = control.tf([gains.kp], [1]), control.tf([gains.kvff, gains.kp], [1])
    else:
        feedback = control.tf([gains.kaf, gains.kvf, gains.kdf], [1])
        forward = control.tf([gains.kar, gains.kvr, gains.kdr], [1])
    return control.feedback(w0, feedback) * forward, w0, feedback


@pytest.mark.parametrize("gains", [PAPER_PID_GAINS, TABLE1_GAINS, PAPER_PID_VFF_GAINS])
def test_continuous_analysis_within_sampling_bound(gains):
    # Bound (stst.control.analysis docstring): |Δdelay| ≲ (Δt/2)|S|, |Δratio|/ratio ≲ (ωΔt/2)|S|,
    # S = 1/(1 + W0·C_feedback). Factor 1.5 covers the O((ωΔt)²) terms and the
    # linearisation of the hold as a pure Δt/2 delay.
    table = paper_table()
    ctrl = PIDController(gains, FS) if isinstance(gains, PIDGains) else TVCController(gains, FS)
    ratio_d, delay_d = sine_response(discrete_closed_loop(table, ctrl), FREQS)
    ratio_c, delay_c = continuous_sine_response(PAPER_PLANT, gains, FREQS)
    # Reference for the continuous analysis: the block-diagram loop of python-control. Both are
    # the same rational function evaluated at |s| ≤ 25 rad/s (well-conditioned): 1e-9.
    loop, w0_tf, fb_tf = _python_control_loop(PAPER_PLANT, gains)
    s = 1j * 2 * np.pi * FREQS
    h = np.asarray(loop(s)).reshape(-1)
    assert ratio_c == pytest.approx(np.abs(h), rel=1e-9)
    assert delay_c == pytest.approx(-np.angle(h) / (2 * np.pi * FREQS), abs=1e-9)
    # unit static gain (Kdr = Kdf; the P loop has an integrator in W0)
    assert float(loop.dcgain()) == pytest.approx(1.0, rel=1e-12)
    w0 = np.asarray(w0_tf(s)).reshape(-1)
    sens = np.abs(1 / (1 + w0 * np.asarray(fb_tf(s)).reshape(-1)))
    half = 0.5 / FS
    assert np.all(np.abs(delay_d - delay_c) <= 1.5 * half * sens + 1e-6)
    assert np.all(np.abs(ratio_d / ratio_c - 1) <= 1.5 * 2 * np.pi * FREQS * half * sens + 1e-6)


def test_slow_pole_is_a_pole_of_the_python_control_loop():
    # Reference: the poles python-control computes for the block-diagram loop (_python_control_loop);
    # stst's slow_pole is the real root of the Eq. 11 cubic: both are roots of a cubic with
    # well-separated roots, so 1e-9 relative.
    loop, _, _ = _python_control_loop(PAPER_PLANT, TABLE1_GAINS)
    poles = np.asarray(loop.poles())
    real = poles[np.abs(poles.imag) < 1e-9 * np.abs(poles)].real
    assert slow_pole(PAPER_PLANT, TABLE1_GAINS) == pytest.approx(real.max(), rel=1e-9)


def test_equivalent_characteristics_eqs_13_to_15_and_design_round_trip():
    p = PAPER_PLANT
    g = TABLE1_GAINS
    eq = equivalent_characteristics(p, g)
    factor = 1 + p.kv * g.kvf  # VPF: 1 − Kv|Kvf| (Eq. 16–18)
    assert eq.k0 == pytest.approx(p.kv * g.kdf / factor)
    assert eq.omega == pytest.approx(p.omega0 * np.sqrt(factor))
    assert eq.xi * eq.omega == pytest.approx(0.5 * p.kv * g.kaf * p.omega0**2 + p.xi0 * p.omega0)
    # VPF raises k0 and lowers ω compared with no velocity feedback
    plain = equivalent_characteristics(p, TVCGains(g.kdf, 0.0, g.kaf, g.kdr, g.kvr, g.kar))
    assert eq.k0 > plain.k0 and eq.omega < plain.omega
    back = gains_for_characteristics(p, eq.k0, eq.omega, eq.xi)
    assert (back.kdf, back.kvf, back.kaf) == pytest.approx((g.kdf, g.kvf, g.kaf), rel=1e-9)
    # feedforward zero on the slow pole: the closed loop then has that pole cancelled
    ff = feedforward_cancelling_slow_pole(p, g)
    assert -ff.kdr / ff.kvr == pytest.approx(slow_pole(p, g), rel=1e-12)
    h = closed_loop_tf(p, ff)
    assert float(h.dcgain()) == pytest.approx(1.0)
    # Table 1's own feedforward zero (−25.3 rad/s) vs the calibrated plant's slow pole: a check
    assert slow_pole(p, g) == pytest.approx(-g.kdr / g.kvr, rel=0.02)


def test_routh_matches_python_control_poles():
    rng = np.random.default_rng(3)
    for _ in range(50):
        g = TVCGains(rng.uniform(0.01, 1), rng.uniform(-0.03, 0.02), rng.uniform(-1e-4, 2e-4), 0.2, 0, 0)
        stable_poles = bool(np.all(closed_loop_tf(PAPER_PLANT, g).poles().real < 0))
        assert routh(PAPER_PLANT, g).stable == stable_poles
        _, den = closed_loop_tf(PAPER_PLANT, g).num[0][0], closed_loop_tf(PAPER_PLANT, g).den[0][0]
        assert bool(np.all(routh_first_column(den) > 0)) == stable_poles


def _critical_kdf(plant, g):
    # Routh boundary a2 a1 = a3 a0 solved for Kdf
    a3 = 1 / plant.omega0**2
    a2 = 2 * plant.xi0 / plant.omega0 + plant.kv * g.kaf
    a1 = 1 + plant.kv * g.kvf
    return a2 * a1 / (a3 * plant.kv)


@pytest.mark.parametrize(("scale", "stable"), [(0.9, True), (1.1, False)])
def test_both_sides_of_stability_boundary(scale, stable):
    kdf = scale * _critical_kdf(PAPER_PLANT, TABLE1_GAINS)
    g = TVCGains(kdf, TABLE1_GAINS.kvf, TABLE1_GAINS.kaf, kdf, 0.0, 0.0)
    table = paper_table(limits=None)  # the unstable side must be allowed to grow
    ctrl = TVCController(g, FS)
    assert routh(PAPER_PLANT, g).stable is stable
    assert (spectral_radius(discrete_closed_loop(table, ctrl)) < 1) is stable
    n = int(3 * FS)
    d = np.full(n, 0.001)
    if not stable:
        with pytest.raises(StabilityError, match="allow_unstable"):
            track(table, ctrl, d, np.zeros(n), np.zeros(n))
    res = track(table, ctrl, d, np.zeros(n), np.zeros(n), allow_unstable=True)
    # oscillation envelope over [1, 2) s vs [2, 3) s: the complex pair at ±10 % of the
    # critical gain has Re(s) ≈ ∓1.4 /s (python-control poles), a factor e^{∓1.4} per second
    middle = np.max(np.abs(res.d[n // 3 : 2 * n // 3] - 0.001))
    last = np.max(np.abs(res.d[2 * n // 3 :] - 0.001))
    assert (last < 0.5 * middle) if stable else (last > 2 * middle)


def test_wrong_gains_and_rates():
    with pytest.raises(ParameterError, match="kp"):
        PIDGains(kp=-1.0)
    with pytest.raises(ParameterError, match="kvff"):
        PIDGains(kp=1.0, kvff=-0.01)
    with pytest.raises(ParameterError, match="gains"):
        TVCGains.from_sequence([1, 2, 3])
    with pytest.raises(ParameterError, match="controller.fs"):
        discrete_closed_loop(paper_table(), TVCController(TABLE1_GAINS, 1000.0))
    with pytest.raises(StabilityError):
        gains_for_characteristics(PAPER_PLANT, 500.0, 50.0, 0.01)
    with pytest.raises(StabilityError):
        check_closed_loop_stability(ShakingTable(PAPER_PLANT, FS), PIDController(PIDGains(kp=5.0), FS))


@pytest.mark.parametrize("kp", [0.3, 0.5306, 1.0])
def test_gain_margin_of_p_loop_closed_form_and_boundary(kp):
    # Continuous P loop on Eq. 10: phase −180° at ω0, |L(jω0)| = Kv Kp/(2 ξ0 ω0), so the
    # gain margin is 2 ξ0 ω0/(Kv Kp). The hold lags by ω0Δt/2 ≈ 6° at ω0, which moves the
    # crossover slightly; 2 % covers it. Scaling Kp by the margin puts a pole on |z| = 1.
    p = PAPER_PLANT
    table = paper_table()
    gm = gain_margin(table, PIDController(PIDGains(kp=kp), FS))
    assert gm == pytest.approx(2 * p.xi0 * p.omega0 / (p.kv * kp), rel=0.02)
    edge = spectral_radius(discrete_closed_loop(table, PIDController(PIDGains(kp=kp * gm), FS)))
    assert edge == pytest.approx(1.0, abs=1e-6)


def test_velocity_feedforward_law_and_ideal_gain():
    # u = Kp e + Kvff ṙ, with ṙ in mm/s (units.py): 2 V/mm · 1 mm + 0.5 V/(mm/s) · 4 mm/s
    u = PIDController(PIDGains(kp=2.0, kvff=0.5), FS).step((0.001, 0.004, 0.0), (0.0, 0.0, 0.0))
    assert u == pytest.approx(2.0 + 2.0)
    assert PAPER_PID_VFF_GAINS.kp == PAPER_PID_GAINS.kp
    assert PAPER_PID_VFF_GAINS.kvff == pytest.approx(1 / PAPER_PLANT.kv)
    # the feedforward is added before the command limit
    lim = PIDController(PIDGains(kp=2.0, kvff=0.5), FS, command_limit_v=3.0)
    assert lim.step((0.001, 0.004, 0.0), (0.0, 0.0, 0.0)) == 3.0


def test_velocity_feedforward_removes_the_integrator_lag():
    # Closed form (pid.py docstring): for W0 ≈ Kv/s, y/r = (Kv Kvff s + Kv Kp)/(s + Kv Kp); the
    # plain P loop delays by ≈ 1/(Kv Kp) = 55 ms at low frequency, Kvff = 1/Kv makes y/r → 1.
    # The oil column (full Eq. 10) leaves a delay of order 2ξ0/ω0·(ω/(Kv Kp))² plus the hold's
    # Δt/2·|S| ≤ 0.24 ms: we require < 1 ms and < 2 % of the plain PID's up to 4 Hz.
    p = PAPER_PLANT
    table = paper_table()
    ratio_p, delay_p = sine_response(discrete_closed_loop(table, PIDController(PAPER_PID_GAINS, FS)), FREQS)
    ratio_v, delay_v = sine_response(
        discrete_closed_loop(table, PIDController(PAPER_PID_VFF_GAINS, FS)), FREQS
    )
    assert delay_p[0] == pytest.approx(1 / (p.kv * PAPER_PID_GAINS.kp), rel=0.02)
    assert np.all(np.abs(delay_v) < 1e-3) and np.all(np.abs(delay_v) < 0.02 * delay_p)
    assert np.all(np.abs(ratio_v - 1) < 0.01) and np.all(np.abs(ratio_v - 1) < np.abs(ratio_p - 1))
    # closed_loop_tf against the hand-written Eq. 10 loop: Kv(Kvff s + Kp)/(s R(s) + Kv Kp)
    s = 1j * 2 * np.pi * FREQS
    g = PAPER_PID_VFF_GAINS
    by_hand = (
        p.kv * (g.kvff * s + g.kp) / (s * (s**2 / p.omega0**2 + 2 * p.xi0 * s / p.omega0 + 1) + p.kv * g.kp)
    )
    h = np.asarray(closed_loop_tf(p, g)(s)).reshape(-1)
    assert h == pytest.approx(by_hand, rel=1e-9)
    # and the simulation shows it: 2 mm at 2 Hz, cross-correlation delay
    from stst import metrics

    n0, n1 = int(2 * FS), int(4 * FS)
    t = np.arange(n1) / FS
    w = 2 * np.pi * 2.0
    d = 0.002 * np.sin(w * t)
    res = track(table, PIDController(g, FS), d, 0.002 * w * np.cos(w * t), -(w**2) * d)
    assert metrics.phase_delay(d[n0:], res.d[n0:], FS, 2.0) == pytest.approx(delay_v[2], abs=5e-5)


def test_plant_tf_and_tvc_loop_are_built_on_plant_polynomials():
    # Eq. 10 once: plant_tf is plant_polynomials; the TVC loop (Eq. 11) equals
    # W0 F_r / (1 + W0 F_y) formed by python-control from plant_tf, to 1e-12.
    num, den = plant_polynomials(PAPER_PLANT)
    w0 = plant_tf(PAPER_PLANT)
    assert np.array_equal(w0.num[0][0], num) and np.array_equal(w0.den[0][0], den)
    g = TVCGains(0.2, -0.02, 6e-5, 0.2, 0.008, 1e-5)
    f_r = control.tf([g.kar, g.kvr, g.kdr], [1.0])
    f_y = control.tf([g.kaf, g.kvf, g.kdf], [1.0])
    by_hand = control.feedback(w0, f_y) * f_r
    s = 2j * np.pi * np.array([0.1, 1.0, 10.0, 50.0])
    h = np.asarray(closed_loop_tf(PAPER_PLANT, g)(s))
    assert h == pytest.approx(np.asarray(by_hand(s)), rel=1e-12)
    kv, om, xi0 = PAPER_PLANT.kv, PAPER_PLANT.omega0, PAPER_PLANT.xi0
    cubic = (1 / om**2, 2 * xi0 / om + kv * g.kaf, 1 + kv * g.kvf, kv * g.kdf)
    assert routh(PAPER_PLANT, g).coefficients == pytest.approx(cubic, rel=1e-15)


@pytest.mark.parametrize(("k0", "omega", "xi"), [(20.0, 70.0, 0.4), (5.0, 200.0, 1.5)])
def test_design_matches_the_closed_form_inversion_of_eqs_13_to_15(k0, omega, xi):
    # Closed form (design module docstring): 1 + Kv Kvf = (ω/ω0)², Kdf = k0 (ω/ω0)²/Kv,
    # Kaf = 2 (ξω − ξ0ω0)/(Kv ω0²); overdamped ξ = 1.5 included.
    p = PlantParameters(34.0, 125.66, 0.095)
    g = gains_for_characteristics(p, k0, omega, xi)
    ratio = (omega / p.omega0) ** 2
    expected = (
        (ratio - 1) / p.kv,
        k0 * ratio / p.kv,
        2 * (xi * omega - p.xi0 * p.omega0) / (p.kv * p.omega0**2),
    )
    assert (g.kvf, g.kdf, g.kaf) == pytest.approx(expected, rel=1e-12)
    eq = equivalent_characteristics(p, g)
    assert (eq.k0, eq.omega, eq.xi) == pytest.approx((k0, omega, xi), rel=1e-12)
