"""`stst design`, `stst calibrate`, `stst paper sine` against closed forms and the paper's Table 2.

The references are written here by hand from shared/design/PHYSICS.md §4 (equation numbers
are the paper's): the plant of Eq. 10, W0(s) = Kv / (s (s²/ω0² + 2ξ0 s/ω0 + 1)); the TVC law
u = Kdr r + Kvr ṙ + Kar r̈ − (Kdf y + Kvf ẏ + Kaf ÿ) and its closed loop (Eq. 11)

    y/r = Kv (Kar s² + Kvr s + Kdr) / [s³/ω0² + (2ξ0/ω0 + Kv Kaf) s² + (1 + Kv Kvf) s + Kv Kdf];

the equivalent second-order characteristics (Eqs. 13–15; Eqs. 16–18 with Kvf < 0, velocity
positive feedback) k0 = Kv Kdf/(1 + Kv Kvf), ω = ω0 √(1 + Kv Kvf), ξω = ½ Kv Kaf ω0² + ξ0 ω0;
Routh–Hurwitz on the cubic a3 s³ + a2 s² + a1 s + a0 (all aᵢ > 0 and a2 a1 > a3 a0) and its
roots by :func:`numpy.roots`. The CLI evaluates sine responses on the loop as sampled at fs
(zero-order hold); against the continuous Eq. 11 they differ by at most about (Δt/2)·|S| in
delay and (ωΔt/2)·|S| relative in amplitude, S = 1/(1 + W0 (Kaf s² + Kvf s + Kdf)) the
sensitivity (the sampling bound of :mod:`stst.control.analysis`), with a factor 1.5 for the
O((ωΔt)²) terms, as tests/test_control.py uses it. The sampled loop itself is built here too
(:func:`_sampled`): the state space of Eq. 10 held over each sample (exact zero-order hold,
:func:`scipy.linalg.expm`) and the TVC law evaluated on the state at each sample.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg
from typer.testing import CliRunner

from stst.cli import app

runner = CliRunner()

TABLE1 = {"kdf": 0.2, "kvf": -0.02, "kaf": 0.00006, "kdr": 0.2, "kvr": 0.0079, "kar": 0.0}
"""The paper's Table 1 (TVCM-VPF), V/mm, V/(mm/s), V/(mm/s²) (PHYSICS.md §4)."""

PAPER_PLANT = {"kv": 34.0344, "omega0": 429.667, "xi0": 0.0421599}
"""The CLI's default plant, :data:`stst.table.PAPER_PLANT` ((mm/s)/V, rad/s, -), as printed there."""

FS = 2048.0
SINE_HZ = np.array([0.5, 1.0, 2.0, 4.0])  # the frequencies `stst design` reports


def _gains_arg(g: dict) -> str:
    return ",".join(repr(float(g[k])) for k in ("kdf", "kvf", "kaf", "kdr", "kvr", "kar"))


def _cubic(p: dict, g: dict) -> np.ndarray:
    """Denominator of Eq. 11: [1/ω0², 2ξ0/ω0 + Kv Kaf, 1 + Kv Kvf, Kv Kdf]."""
    kv, w0, x0 = p["kv"], p["omega0"], p["xi0"]
    return np.array([1 / w0**2, 2 * x0 / w0 + kv * g["kaf"], 1 + kv * g["kvf"], kv * g["kdf"]])


def _routh(a: np.ndarray) -> dict:
    """Routh–Hurwitz margins of a cubic, named as ``stst design`` names them."""
    a3, a2, a1, a0 = a
    return {
        "a3 = 1/omega0^2": a3,
        "a2 = 2 xi0/omega0 + Kv Kaf": a2,
        "a1 = 1 + Kv Kvf": a1,
        "a0 = Kv Kdf": a0,
        "a2 a1 - a3 a0": a2 * a1 - a3 * a0,
    }


def _equivalent(p: dict, g: dict) -> tuple[float, float, float]:
    """(k0, ω, ξ) of Eqs. 13, 14, 15."""
    kv, w0, x0 = p["kv"], p["omega0"], p["xi0"]
    factor = 1 + kv * g["kvf"]
    k0 = float(kv * g["kdf"] / factor)  # Eq. 13
    omega = w0 * math.sqrt(factor)  # Eq. 14
    return k0, omega, (0.5 * kv * g["kaf"] * w0**2 + x0 * w0) / omega  # Eq. 15


def _slow_pole(p: dict, g: dict) -> float:
    """The real root of the Eq. 11 cubic nearest the origin (numpy.roots)."""
    roots = np.roots(_cubic(p, g))
    real = roots[np.abs(roots.imag) <= 1e-9 * np.abs(roots)].real
    return float(real[np.argmin(np.abs(real))])


def _continuous(p: dict, g: dict, f_hz: np.ndarray):
    """Amplitude ratio, delay [s] and |S| of the continuous loop of Eq. 11 at f_hz."""
    kv, w0, x0 = p["kv"], p["omega0"], p["xi0"]
    s = 2j * np.pi * f_hz
    plant_den = s * (s**2 / w0**2 + 2 * x0 * s / w0 + 1)  # Eq. 10: W0 = Kv / plant_den
    closed = np.polyval(_cubic(p, g), s)
    h = kv * (g["kar"] * s**2 + g["kvr"] * s + g["kdr"]) / closed
    return np.abs(h), -np.angle(h) / (2 * np.pi * f_hz), np.abs(plant_den / closed)


def _sampled(p: dict, g: dict, f_hz: np.ndarray, fs: float = FS):
    """Amplitude ratio and delay [s] of the loop sampled at fs, built by hand from Eq. 10.

    States x = (y, ẏ, ÿ): x' = A x + B u with d³y/dt³ = ω0² (Kv u − ẏ) − 2ξ0ω0 ÿ (Eq. 10); u
    is held over each sample (x_{k+1} = Ad x_k + Bd u_k, Ad and Bd from expm([[A, B], [0, 0]] Δt))
    and u_k = Kdr r_k + Kvr ṙ_k + Kar r̈_k − (Kdf, Kvf, Kaf)·x_k. For r = e^{jωt}, with ṙ = jω r
    and r̈ = −ω² r, the response is x_k = (z − Ad + Bd K)⁻¹ Bd F_r(jω) r_k, z = e^{jωΔt}.
    """
    kv, w0, x0 = p["kv"], p["omega0"], p["xi0"]
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -(w0**2), -2 * x0 * w0]])
    b = np.array([0.0, 0.0, kv * w0**2])
    block = np.zeros((4, 4))
    block[:3, :3], block[:3, 3] = a / fs, b / fs
    hold = scipy.linalg.expm(block)
    ad, bd = hold[:3, :3], hold[:3, 3]
    closed = ad - np.outer(bd, [g["kdf"], g["kvf"], g["kaf"]])
    ratio, delay = [], []
    for f in np.atleast_1d(f_hz):
        w = 2 * np.pi * f
        forward = g["kdr"] + 1j * w * g["kvr"] - w**2 * g["kar"]
        y = np.linalg.solve(np.exp(1j * w / fs) * np.eye(3) - closed, bd * forward)[0]
        ratio.append(abs(y))
        delay.append(-np.angle(y) / w)
    return np.array(ratio), np.array(delay)


def _design(*args: str) -> dict:
    res = runner.invoke(app, ["design", *args, "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def _rows(stdout: str) -> dict[str, str]:
    """The rows of a printed rich table: first cell → last cell."""
    rows = {}
    for line in stdout.splitlines():
        cells = [c.strip() for c in line.split("│")]
        if len(cells) >= 4:
            rows[cells[1]] = cells[-2]
    return rows


# ---------------------------------------------------------------------------------------------
# stst design


def test_design_table1_is_eq_11_with_eqs_13_to_18_and_routh():
    from stst.table import PAPER_PLANT as preset

    out = _design()
    p, g = PAPER_PLANT, TABLE1
    assert preset.to_dict() == p  # the numbers below were worked out on this plant
    assert out["plant"] == p and out["gains"] == g
    a = _cubic(p, g)
    # Eq. 11; rel 1e-12: the same few products and sums in another order
    assert out["closed_loop"]["den"] == pytest.approx(a.tolist(), rel=1e-12)
    assert out["closed_loop"]["num"] == pytest.approx([p["kv"] * g["kvr"], p["kv"] * g["kdr"]], rel=1e-12)
    k0, omega, xi = _equivalent(p, g)  # Eqs. 13–15; rel 1e-12 as above
    assert [out["equivalent"][k] for k in ("k0", "omega", "xi")] == pytest.approx([k0, omega, xi], rel=1e-12)
    # Eqs. 16–18: Kvf < 0 raises k0, lowers ω and raises ξ against Kvf = 0 (k0 = Kv Kdf, ω = ω0)
    k0_plain, omega_plain, xi_plain = _equivalent(p, {**g, "kvf": 0.0})
    assert k0 > k0_plain and omega < omega_plain == p["omega0"] and xi > xi_plain
    assert k0_plain == pytest.approx(p["kv"] * g["kdf"], rel=1e-15)
    # Routh–Hurwitz margins of the cubic; rel 1e-12 as above; all > 0: stable
    routh = out["routh"]["conditions"]
    assert routh.keys() == _routh(a).keys()
    assert list(routh.values()) == pytest.approx(list(_routh(a).values()), rel=1e-12)
    assert min(_routh(a).values()) > 0 and out["routh"]["stable"] is True and out["stable"] is True
    # the poles are the roots of the cubic (numpy.roots); rel 1e-9: two eigenvalue solvers on a
    # cubic with well-separated roots (|p| 25.6 and 221 rad/s)
    poles = sorted((complex(re, im) for re, im in out["poles"]), key=lambda z: (z.real, z.imag))
    roots = sorted((complex(z) for z in np.roots(a)), key=lambda z: (z.real, z.imag))
    assert np.allclose(poles, roots, rtol=1e-9, atol=0)
    assert all(z.real < 0 for z in roots)
    # the feedforward of §3.2: Kdr = Kdf (unit static gain), Kar = 0, zero −Kdr/Kvr on the slow pole
    slow = _slow_pole(p, g)
    assert out["slow_pole_rad_s"] == pytest.approx(slow, rel=1e-9)
    ff = out["feedforward_cancelling_slow_pole"]
    assert ff == pytest.approx({**g, "kdr": g["kdf"], "kvr": g["kdf"] / -slow, "kar": 0.0}, rel=1e-9)
    # Table 1's own Kvr = 0.0079 puts its zero at −25.3 rad/s: the preset plant was fitted to put
    # the slow pole there within σ = 0.5 rad/s (2 %), so Table 1's Kvr agrees within 2 %
    assert ff["kvr"] == pytest.approx(g["kvr"], rel=0.02)
    # the sampled loop at fs = 2048 Hz: stable; its sine response is the hand-built sampled loop
    # (rel 1e-9: 3 × 3 complex solves against the package's larger state space), and within the
    # sampling bound of the continuous Eq. 11
    assert out["discrete_spectral_radius"] < 1
    rows = out["sine_response"]
    assert [r["frequency_hz"] for r in rows] == SINE_HZ.tolist()
    ratio_d = np.array([r["amplitude_ratio"] for r in rows])
    delay_d = np.array([r["delay_ms"] for r in rows]) / 1e3
    ratio_s, delay_s = _sampled(p, g, SINE_HZ)
    assert ratio_d == pytest.approx(ratio_s, rel=1e-9) and delay_d == pytest.approx(delay_s, rel=1e-9)
    ratio_c, delay_c, sens = _continuous(p, g, SINE_HZ)
    half = 0.5 / FS
    assert np.all(np.abs(delay_d - delay_c) <= 1.5 * half * sens)
    assert np.all(np.abs(ratio_d / ratio_c - 1) <= 1.5 * 2 * np.pi * SINE_HZ * half * sens)


def test_design_sampled_response_follows_fs_and_approaches_eq_11():
    # Reference: the hand-built loop sampled at --fs 20480 Hz (rel 1e-9 as above), and the
    # continuous Eq. 11 within a sampling bound ten times tighter than at 2048 Hz.
    out = _design("--fs", "20480")
    ratio_d = np.array([r["amplitude_ratio"] for r in out["sine_response"]])
    delay_d = np.array([r["delay_ms"] for r in out["sine_response"]]) / 1e3
    ratio_s, delay_s = _sampled(PAPER_PLANT, TABLE1, SINE_HZ, fs=20480.0)
    assert ratio_d == pytest.approx(ratio_s, rel=1e-9) and delay_d == pytest.approx(delay_s, rel=1e-9)
    ratio_c, delay_c, sens = _continuous(PAPER_PLANT, TABLE1, SINE_HZ)
    half = 0.5 / 20480.0
    assert np.all(np.abs(delay_d - delay_c) <= 1.5 * half * sens)
    assert np.all(np.abs(ratio_d / ratio_c - 1) <= 1.5 * 2 * np.pi * SINE_HZ * half * sens)


def test_design_printed_table_shows_the_same_numbers_with_units():
    # Reference: the closed forms above, in the table's formats (.6g gains and Eqs. 13–15,
    # .4g Routh margins and poles); the sine rows repeat the --json numbers (.4f | .2f).
    p, g = PAPER_PLANT, TABLE1
    res = runner.invoke(app, ["design"])
    assert res.exit_code == 0, res.output
    rows = _rows(res.stdout)
    for name, value in g.items():
        assert rows[name] == f"{value:.6g}", name
    for name, value in zip(("k0", "omega", "xi"), _equivalent(p, g), strict=True):
        assert rows[name] == f"{value:.6g}", name
    for name, value in _routh(_cubic(p, g)).items():
        assert rows[f"Routh {name}"] == f"{value:.4g}", name
    assert rows["stable (Routh and sampled loop)"] == "True"
    slow = _slow_pole(p, g)
    assert rows["slow real pole [rad/s]"] == f"{slow:.4g}" == "-25.64"
    assert rows["Kvr cancelling it [V/(mm/s)]"] == f"{g['kdf'] / -slow:.4g}"
    for r in _design()["sine_response"]:
        cell = rows[f"{r['frequency_hz']:g} Hz: ratio | delay [ms]"]
        assert cell == f"{r['amplitude_ratio']:.4f} | {r['delay_ms']:.2f}"


def test_design_target_gains_reproduce_the_target_through_eqs_13_to_15():
    # Reference: the inversion of Eqs. 13–15 by hand (control/design.py docstring):
    # 1 + Kv Kvf = (ω/ω0)², Kdf = k0 (ω/ω0)²/Kv, Kaf = 2 (ξω − ξ0ω0)/(Kv ω0²); then Eqs. 13–15
    # applied to the returned gains give the target back. A plant other than the preset.
    p = {"kv": 30.0, "omega0": 300.0, "xi0": 0.08}
    k0, omega, xi = 15.0, 200.0, 0.7
    out = _design("--plant", "30,300,0.08", "--target", f"{k0},{omega},{xi}")
    g = out["gains"]
    r2 = (omega / p["omega0"]) ** 2
    # rel 1e-12: a polynomial difference over Kv against the same closed form
    assert g["kvf"] == pytest.approx((r2 - 1) / p["kv"], rel=1e-12)
    assert g["kdf"] == pytest.approx(k0 * r2 / p["kv"], rel=1e-12)
    kaf = 2 * (xi * omega - p["xi0"] * p["omega0"]) / (p["kv"] * p["omega0"] ** 2)
    assert g["kaf"] == pytest.approx(kaf, rel=1e-12)
    assert g["kvf"] < 0  # ω < ω0 needs velocity positive feedback (Eq. 16)
    assert _equivalent(p, g) == pytest.approx((k0, omega, xi), rel=1e-12)
    assert [out["equivalent"][k] for k in ("k0", "omega", "xi")] == pytest.approx([k0, omega, xi], rel=1e-12)
    # Routh on the designed cubic: a2 a1 − a3 a0 = (ω²/ω0⁴)(2ξω − k0) > 0 since k0 < 2ξω
    # (the equivalent system's own Routh condition, PHYSICS.md §4)
    margin = out["routh"]["conditions"]["a2 a1 - a3 a0"]
    assert margin == pytest.approx(omega**2 / p["omega0"] ** 4 * (2 * xi * omega - k0), rel=1e-9)
    assert out["stable"] is True
    # feedforward: Kdr = Kdf, Kar = 0, Kvr = Kdr/|p| on the slow real root of the designed cubic
    slow = _slow_pole(p, g)
    assert (g["kdr"], g["kar"]) == (g["kdf"], 0.0)
    assert g["kvr"] == pytest.approx(g["kdf"] / -slow, rel=1e-9)
    # so the closed loop's zero −Kdr/Kvr sits on that pole and the static gain Kv Kdr/(Kv Kdf) is 1
    assert -g["kdr"] / g["kvr"] == pytest.approx(slow, rel=1e-9)


def _critical_kdf(p: dict, g: dict) -> float:
    """Kdf on the Routh boundary a2 a1 = a3 a0 of the Eq. 11 cubic: a2 a1 / (a3 Kv)."""
    a3, a2, a1, _ = _cubic(p, g)
    return a2 * a1 / (a3 * p["kv"])


@pytest.mark.parametrize(("scale", "stable"), [(0.9, True), (1.02, False), (1.1, False)])
def test_design_reports_each_side_of_the_routh_boundary(scale, stable):
    # Reference: the Routh boundary of the cubic solved for Kdf by hand (≈ 3.88 V/mm here);
    # −10 %, +2 % and +10 % of it with Table 1's Kvf, Kaf and no feedforward velocity or
    # acceleration gain. Past the boundary the continuous loop is unstable and the report must
    # say so whatever the sampled loop's radius (the hold shifts the sampled loop's own
    # boundary, so just past Routh's, +2 %, is where a report on the radius alone would differ).
    p = PAPER_PLANT
    kdf = scale * _critical_kdf(p, TABLE1)
    g = {**TABLE1, "kdf": kdf, "kdr": kdf, "kvr": 0.0}
    args = ["--gains", _gains_arg(g)]
    out = _design(*args)
    a = _cubic(p, g)
    margin = float(_routh(a)["a2 a1 - a3 a0"])
    assert (margin > 0) is stable
    # rel 1e-9: the margin is a difference of two products 2–10 % apart (up to two digits lost)
    assert out["routh"]["conditions"]["a2 a1 - a3 a0"] == pytest.approx(margin, rel=1e-9)
    assert out["routh"]["stable"] is stable and out["stable"] is stable
    # the roots of the cubic (numpy.roots): the complex pair crosses into the right half-plane
    roots = np.roots(a)
    assert bool(np.all(roots.real < 0)) is stable
    poles = np.array([complex(re, im) for re, im in out["poles"]])
    assert bool(np.all(poles.real < 0)) is stable
    if stable:  # 10 % inside the boundary the sampled loop is stable too (tests/test_control.py)
        assert out["discrete_spectral_radius"] < 1
    # no feedforward is designed for an unstable loop
    assert (out["feedforward_cancelling_slow_pole"] is None) is not stable
    printed = _rows(runner.invoke(app, ["design", *args]).stdout)
    assert printed["stable (Routh and sampled loop)"] == str(stable)
    assert ("Kvr cancelling it [V/(mm/s)]" in printed) is stable


def test_design_sampled_loop_unstable_although_routh_is_satisfied():
    # Reference: at high frequency the acceleration feedback Kaf s² W0(s) ≈ Kv Kaf ω0²/s is an
    # integrator; closed at the samples behind a hold it has the pole z = 1 − Kv Kaf ω0² Δt,
    # outside the unit circle once Kv Kaf ω0² Δt > 2. Table 1 with Kaf = 8e-4 V/(mm/s²):
    # 34.0344 · 8e-4 · 429.667² / 2048 = 2.45, |z| = 1.45, while Routh (continuous) is satisfied.
    # rel 5 %: the approximation drops the terms of W0 of relative order (ω0Δt)² = 4.4 %.
    p, g = PAPER_PLANT, {**TABLE1, "kaf": 8e-4}
    k_dt = p["kv"] * g["kaf"] * p["omega0"] ** 2 / FS
    assert k_dt > 2
    out = _design("--gains", _gains_arg(g))
    assert min(_routh(_cubic(p, g)).values()) > 0 and out["routh"]["stable"] is True
    assert out["discrete_spectral_radius"] == pytest.approx(abs(1 - k_dt), rel=0.05)
    assert out["stable"] is False  # both analyses must pass
    # Table 1's Kaf = 6e-5 is far inside: Kv Kaf ω0² Δt = 0.18
    assert p["kv"] * TABLE1["kaf"] * p["omega0"] ** 2 / FS == pytest.approx(0.184, abs=1e-3)


def test_design_without_equivalent_system_when_1_plus_kv_kvf_is_negative():
    # Reference: Eq. 14 needs 1 + Kv Kvf > 0; with Kvf = −0.04, 1 + 34.0344 · (−0.04) = −0.361:
    # k0, ω, ξ undefined (NaN), Routh fails on a1, unstable.
    out = _design("--gains", "0.2,-0.04,0.00006,0.2,0,0")
    a1 = out["routh"]["conditions"]["a1 = 1 + Kv Kvf"]
    assert a1 == pytest.approx(1 - 0.04 * PAPER_PLANT["kv"], rel=1e-12) and a1 < 0
    assert all(math.isnan(v) for v in out["equivalent"].values())
    assert out["routh"]["stable"] is False and out["stable"] is False


def test_design_target_beyond_routh_is_refused_with_its_margin():
    # Reference: the designed cubic's margin (ω²/ω0⁴)(2ξω − k0) (see the target test) for
    # k0 = 100 > 2ξω = 56: −6.326e-06 on the preset plant, printed with .4g.
    k0, omega, xi = 100.0, 70.0, 0.4
    margin = omega**2 / PAPER_PLANT["omega0"] ** 4 * (2 * xi * omega - k0)
    res = runner.invoke(app, ["design", "--target", f"{k0},{omega},{xi}"])
    assert res.exit_code == 2
    assert "Routh condition" in res.stderr and f"a2 a1 - a3 a0 = {margin:.4g}" in res.stderr
    assert f"{margin:.4g}" == "-6.326e-06"


def test_design_refuses_bad_numbers():
    bad = runner.invoke(app, ["design", "--plant", "-3,100,0.1"])
    assert bad.exit_code == 2 and "kv" in bad.output
    short = runner.invoke(app, ["design", "--gains", "0.2,-0.02,0.00006,0.2,0.0079"])
    assert short.exit_code == 2 and "gains: expected 6 comma-separated numbers" in short.output


# ---------------------------------------------------------------------------------------------
# stst calibrate

TRUTH = {"kv": 30.0, "omega0": 300.0, "xi0": 0.08}
"""A plant other than the fit's start (the preset), ω0 = 47.7 Hz."""

CAL_HZ = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 40.0, 48.0, 56.0]
"""Up to past the resonance (ω0, ξ0 are seen only there); the phase stays above −π (no wrap)."""


def _closed_form_table(path, plant: dict, gains: dict, f_hz) -> str:
    ratio, delay, _ = _continuous(plant, gains, np.asarray(f_hz, dtype=float))
    assert np.all(2 * np.pi * np.asarray(f_hz) * delay < np.pi)  # delays are unambiguous phases
    lines = ["frequency_hz,amplitude_ratio,delay_ms"]
    lines += [f"{f!r},{float(a)!r},{float(d) * 1e3!r}" for f, a, d in zip(f_hz, ratio, delay, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_calibrate_recovers_a_plant_from_its_closed_form_sine_response(tmp_path):
    # Reference: data computed here from the continuous Eq. 11 (TRUTH under Table 1's gains);
    # the fit models the loop sampled at --fs, biased from the continuous one to first order in
    # Δt (the hold's Δt/2 delay, see the module docstring): the bias scales as 1/fs, some
    # 600/fs relative on ξ0 (pinned only by the few rows near the resonance), 30/fs on ω0 and
    # 1.3/fs on kv. At fs = 204.8 kHz the tolerances kv 1e-4, ω0 1e-3, ξ0 1e-2 relative leave a
    # factor ≥ 3; at 10 × fs the bias must be some 10 × smaller (first order): below a fifth.
    path = _closed_form_table(tmp_path / "sine.csv", TRUTH, TABLE1, CAL_HZ)
    errors = []
    for fs in ("204800", "2048000"):
        res = runner.invoke(app, ["calibrate", "--table", path, "--controller", "tvc", "--fs", fs, "--json"])
        assert res.exit_code == 0, res.output
        out = json.loads(res.stdout)
        assert out["success"] and out["identifiable"] is True and out["warnings"] == []
        errors.append({k: out["parameters"][k] / v - 1 for k, v in TRUTH.items()})
    coarse, fine = errors
    assert abs(coarse["kv"]) < 1e-4 and abs(coarse["omega0"]) < 1e-3 and abs(coarse["xi0"]) < 1e-2
    for name in ("omega0", "xi0"):  # kv's bias (6e-6) is within reach of the solver's tolerance
        assert abs(fine[name]) < 0.2 * abs(coarse[name]), name
    plain = runner.invoke(app, ["calibrate", "--table", path, "--controller", "tvc", "--fs", "204800"])
    assert plain.exit_code == 0, plain.output
    printed = {
        cells[1]: cells[2]
        for cells in ([c.strip() for c in line.split("│")] for line in plain.stdout.splitlines())
        if len(cells) > 3
    }
    for name, value in TRUTH.items():  # the same fit printed with .6g: rounding ≤ 5e-6 relative
        assert float(printed[name]) == pytest.approx(value * (1 + coarse[name]), rel=5e-6), name


def test_calibrate_refuses_a_table_without_amplitudes(tmp_path):
    bad = tmp_path / "b.csv"
    bad.write_text("frequency_hz,delay_ms\n1,48\n")
    res = runner.invoke(app, ["calibrate", "--table", str(bad)])
    assert res.exit_code == 2 and "amplitude_ratio" in res.output


# ---------------------------------------------------------------------------------------------
# stst paper sine

PAPER_TABLE2 = {  # (f, controller): (amplitude deviation %, correlation %, delay ms), paper Table 2
    (0.5, "pid"): (0.44, 99.34, None),
    (0.5, "tvcm-vpf"): (0.37, 99.98, None),
    (1.0, "pid"): (0.73, 98.95, None),
    (1.0, "tvcm-vpf"): (0.55, 99.84, None),
    (2.0, "pid"): (11.4, 83.81, 48.41),  # delays at 2 Hz: Figure 7
    (2.0, "tvcm-vpf"): (0.53, 99.36, 7.53),
    (4.0, "pid"): (33.7, 65.32, None),
    (4.0, "tvcm-vpf"): (0.83, 99.21, None),
}
PAPER_KP = 0.531459  # V/mm, the preset P gain (stst.control.PAPER_PID_GAINS)


@pytest.fixture(scope="module")
def sine_rows():
    """One run of the sine tests `stst paper sine` runs (its only input), shared by the tests here."""
    from stst.experiments.sine import run_sine_tests

    return run_sine_tests()


@pytest.fixture
def paper_sine(monkeypatch, sine_rows):
    """`stst paper sine` with the rows of :func:`sine_rows` (the same call, made once)."""
    import stst.experiments.sine

    monkeypatch.setattr(stst.experiments.sine, "run_sine_tests", lambda: sine_rows)
    return lambda *args: runner.invoke(app, ["paper", "sine", *args])


def test_paper_sine_json_against_eq_11_and_table_2(paper_sine):
    res = paper_sine("--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    # the paper's column is Table 2 as published
    paper = {(r["frequency_hz"], r["controller"]): r for r in out["paper"]["table2"]}
    assert {
        key: (r["amplitude_deviation_pct"], r["correlation_pct"], r["delay_ms"]) for key, r in paper.items()
    } == PAPER_TABLE2
    rows = {(r["frequency_hz"], r["controller"]): r for r in out["table2"]}
    assert rows.keys() == PAPER_TABLE2.keys()
    assert all(r["status"] == "ok" for r in rows.values())  # 2 mm sines stay far inside the envelope
    pid = {"kdf": PAPER_KP, "kvf": 0.0, "kaf": 0.0, "kdr": PAPER_KP, "kvr": 0.0, "kar": 0.0}  # P loop
    for (f, controller), r in rows.items():
        g = TABLE1 if controller == "tvcm-vpf" else pid
        w = 2 * np.pi * f
        # the steady state of the hand-built sampled loop: deviation 100·||H| − 1|, delay −arg H/ω.
        # Amplitude: the largest sample of a sine misses its peak by at most
        # |H| (1 − cos(ωΔt/2)) ≤ |H| (ωΔt/2)²/2 (the start-up transient is gone by t = 2 s: the
        # slowest decay, the P loop's oil-column pair at −9.05 ± 429j rad/s, leaves e^{−18} ≈ 1e-8
        # of it); delay: 1e-4 ms (1/5000 of a sample) for the sub-sample refinement of the
        # cross-correlation peak
        (ratio,), (delay,) = _sampled(PAPER_PLANT, g, np.array([f]))
        peak = 100 * ratio * (w / FS / 2) ** 2 / 2
        assert abs(r["amplitude_deviation_pct"] - 100 * abs(ratio - 1)) <= peak, (f, controller)
        assert r["delay_ms"] == pytest.approx(1e3 * delay, abs=1e-4), (f, controller)
        # and the continuous Eq. 11 within the sampling bound
        _, delay_c, sens = _continuous(PAPER_PLANT, g, np.array([f]))
        assert abs(r["delay_ms"] / 1e3 - delay_c[0]) <= 1.5 * (0.5 / FS) * sens[0], (f, controller)
        # Pearson(r, y) of two sines over whole periods is cos(ω·delay); 1e-4 % covers the
        # sub-sample refinement of the delay (both come from the same samples)
        assert r["correlation_pct"] == pytest.approx(100 * math.cos(w * r["delay_ms"] / 1e3), abs=1e-4)
        dev, corr, delay_ms = PAPER_TABLE2[(f, controller)]
        if controller == "tvcm-vpf":
            # the column the preset plant was fitted to (stst.experiments.sine): within 3 σ of
            # its data, σ = 0.5 % on the amplitude, 3 ms on the phase delay arccos(c)/ω
            assert abs(r["amplitude_deviation_pct"] - dev) <= 1.5, f
            phase_delay = math.acos(r["correlation_pct"] / 100) / w
            assert abs(phase_delay - math.acos(corr / 100) / w) <= 9e-3, f
        if delay_ms is not None:  # the 2 Hz delays, fitted: σ 0.5 ms (TVCM-VPF), 1 ms (PID); 3 σ
            assert abs(r["delay_ms"] - delay_ms) <= (1.5 if controller == "tvcm-vpf" else 3.0)
    # the paper's finding (Table 2): TVCM-VPF tracks better than PID at every frequency, and the
    # PID's deviation grows with frequency
    for f in (0.5, 1.0, 2.0, 4.0):
        vpf, p = rows[(f, "tvcm-vpf")], rows[(f, "pid")]
        assert vpf["amplitude_deviation_pct"] < p["amplitude_deviation_pct"]
        assert vpf["correlation_pct"] > p["correlation_pct"]
    pid_dev = [rows[(f, "pid")]["amplitude_deviation_pct"] for f in (0.5, 1.0, 2.0, 4.0)]
    assert pid_dev == sorted(pid_dev)


def test_paper_sine_prints_simulated_beside_paper(paper_sine, sine_rows):
    # Reference: the rows (.2f) and Table 2 as published, "simulated | paper", "—" where the
    # paper gives no delay
    res = paper_sine()
    assert res.exit_code == 0, res.output
    assert "Table 2 (simulated | paper); metrics over [2, 6) s" in res.stdout
    lines = res.stdout.splitlines()
    for row in sine_rows:
        dev, corr, delay_ms = PAPER_TABLE2[(row.frequency_hz, row.controller)]
        paper_delay = "—" if delay_ms is None else f"{delay_ms:.2f}"
        cells = [
            f"{row.frequency_hz:g}",
            row.controller,
            f"{row.amplitude_deviation_pct:.2f} | {dev:.2f}",
            f"{row.correlation_pct:.2f} | {corr:.2f}",
            f"{row.delay_ms:.2f} | {paper_delay}",
        ]
        assert any([c.strip() for c in line.split("│")][1:-1] == cells for line in lines), cells
