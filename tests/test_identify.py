"""Calibration of the plant from sine tables and time histories."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from stst.control import PAPER_PID_GAINS, TABLE1_GAINS, PIDGains, make_controller
from stst.errors import ParameterError
from stst.identify import (
    BOUND_RTOL,
    PLANT_PARAMETERS,
    SineExperiment,
    SineTestData,
    assess_identifiability,
    calibrate_history,
    calibrate_sine,
    read_history_csv,
    sine_residuals,
    synthetic_sine_data,
)
from stst.table import PlantParameters, ShakingTable
from stst.tracking import track

TRUTH = PlantParameters(33.0, 2 * np.pi * 18, 0.12)
FS = 2048.0


def test_sine_fit_recovers_plant_and_kp_from_synthetic_data():
    # Reference: data generated from a known plant → the fit must return it (1e-4 relative,
    # limited by the optimiser's tolerances).
    f = [0.5, 1.0, 2.0, 4.0, 8.0]
    pid = synthetic_sine_data(TRUTH, PIDGains(kp=0.55), FS, f)
    tvc = synthetic_sine_data(TRUTH, TABLE1_GAINS, FS, [2.0])
    fit = calibrate_sine(
        [SineExperiment(PIDGains(kp=0.4), pid), SineExperiment(TABLE1_GAINS, tvc)],
        PlantParameters(30.0, 100.0, 0.3),
        FS,
        fit_pid_kp=True,
    )
    assert fit.success and fit.rms_normalised < 1e-4
    for name, value in TRUTH.to_dict().items():
        assert fit.parameters[name] == pytest.approx(value, rel=1e-4)
    assert fit.pid_gains.kp == pytest.approx(0.55, rel=1e-4)
    assert set(fit.pinned_by) == {"kv", "omega0", "xi0", "kp"}
    assert len(fit.residuals) == 12  # 5 + 5 PID, 1 + 1 TVC


def test_sine_table_csv(tmp_path):
    good = tmp_path / "good.csv"
    good.write_text("frequency_hz,amplitude_ratio,delay_ms\n1,0.95,48\n2,,45\n")
    data = SineTestData.from_csv(good)
    assert np.isnan(data.amplitude_ratio[1]) and data.delay_s[1] == pytest.approx(0.045)
    bad = tmp_path / "bad.csv"
    bad.write_text("frequency_hz,delay_ms\n1,48\n")
    with pytest.raises(ParameterError, match="amplitude_ratio"):
        SineTestData.from_csv(bad)


def test_history_fit_recovers_plant(tmp_path):
    t = np.arange(2048) / FS
    cmd = 0.002 * np.sin(2 * np.pi * 3 * t) * np.minimum(t / 0.2, 1)
    v, a = np.gradient(cmd, t), np.gradient(np.gradient(cmd, t), t)
    res = track(ShakingTable(TRUTH, FS), make_controller(PAPER_PID_GAINS, FS), cmd, v, a)
    path = tmp_path / "h.csv"
    rows = "\n".join(f"{ti},{c * 1e3},{y * 1e3}" for ti, c, y in zip(t, cmd, res.d, strict=True))
    path.write_text("time_s,command,response\n" + rows + "\n")
    h = read_history_csv(path, units="mm")
    fit = calibrate_history(
        h["time_s"], h["command"], h["response"], PAPER_PID_GAINS, PlantParameters(30.0, 100.0, 0.3)
    )
    # CSV round trip keeps ~15 digits; the fit returns the truth to 1e-4
    for name, value in TRUTH.to_dict().items():
        assert fit.parameters[name] == pytest.approx(value, rel=1e-4)
    missing = tmp_path / "m.csv"
    missing.write_text("time_s,command\n0,1\n")
    with pytest.raises(ParameterError, match="response"):
        read_history_csv(missing)


def test_calibration_input_errors():
    data = SineTestData([1.0], [1.0], [0.0])
    with pytest.raises(ParameterError, match="fit"):
        calibrate_sine([SineExperiment(TABLE1_GAINS, data)], TRUTH, FS, fit=("bogus",))
    with pytest.raises(ParameterError, match="fit_pid_kp"):
        calibrate_sine([SineExperiment(TABLE1_GAINS, data)], TRUTH, FS, fit_pid_kp=True)
    with pytest.raises(ParameterError, match="frequency_hz"):
        SineTestData([-1.0], [1.0], [0.0])


# --- identifiability --------------------------------------------------------------------------

FIVE_HZ = [0.5, 1.0, 2.0, 4.0, 8.0]


def _fd_std_errors(experiment, values, fs=FS, rel_step=1e-5):
    """Independent standard errors: central differences of :func:`sine_residuals` in the plant's own
    (linear) parameters, then cov = s²(JᵀJ)⁻¹ with s² = Σr²/(m − n) (Seber & Wild, *Nonlinear
    Regression*, 1989, eq. 2.24; what scipy.optimize.curve_fit returns with absolute_sigma=False)."""
    names = list(values)

    def r(p):
        plant = PlantParameters(*(p[names.index(k)] if k in names else values[k] for k in PLANT_PARAMETERS))
        return np.array([row.normalised for row in sine_residuals(experiment, plant, fs)])

    p0 = np.array([values[k] for k in names])
    columns = []
    for j in range(p0.size):
        h = np.zeros_like(p0)
        h[j] = rel_step * p0[j]
        columns.append((r(p0 + h) - r(p0 - h)) / (2 * h[j]))
    jac = np.column_stack(columns)
    res = r(p0)
    s2 = res @ res / (res.size - p0.size)
    return dict(zip(names, np.sqrt(np.diag(s2 * np.linalg.inv(jac.T @ jac))), strict=True))


def test_exact_data_are_identifiable_with_tiny_std_errors():
    # Reference: data computed from a known plant; exact data leave no scatter, so s² ≈ 0 and the
    # standard errors vanish (to round-off), while the Jacobian is well conditioned.
    data = synthetic_sine_data(TRUTH, TABLE1_GAINS, FS, FIVE_HZ)
    fit = calibrate_sine([SineExperiment(TABLE1_GAINS, data)], PlantParameters(30.0, 100.0, 0.3), FS)
    for name, value in TRUTH.to_dict().items():
        assert fit.parameters[name] == pytest.approx(value, rel=1e-8)
        assert fit.relative_std_errors[name] < 1e-8
    assert fit.identifiable == {"kv": True, "omega0": True, "xi0": True}
    assert fit.all_identifiable and not fit.none_identifiable
    assert fit.jacobian_rank == 3 and fit.condition_number < 1e3
    assert fit.warnings == [] and fit.reasons == {} and fit.at_bound == {}
    out = fit.to_dict()
    assert out["identifiable"] is True and out["reason"] is None
    assert all(c["identifiable"] for c in out["parameter_checks"].values())


def test_std_errors_agree_with_an_independent_finite_difference_covariance():
    # Noise of 0.3 σ (fixed seed) leaves s² = 0.017, so a covariance without the s² factor would be
    # 7.7× too large, and a wrong log-parameter chain rule p·σ(log p) would miss by a factor p.
    # References: central differences in the linear parameters (_fd_std_errors) and
    # scipy.optimize.curve_fit's pcov (absolute_sigma=False) on the same model. Tolerance 1e-3
    # relative (forward vs central differences; measured ≤ 3e-6).
    rng = np.random.default_rng(20240601)
    exact = synthetic_sine_data(TRUTH, TABLE1_GAINS, FS, FIVE_HZ)
    noisy = SineTestData(
        exact.frequency_hz,
        exact.amplitude_ratio + 0.3 * 0.01 * rng.standard_normal(5),
        exact.delay_s + 0.3 * 1e-3 * rng.standard_normal(5),
    )
    experiment = SineExperiment(TABLE1_GAINS, noisy)
    fit = calibrate_sine([experiment], PlantParameters(30.0, 100.0, 0.3), FS)
    assert fit.all_identifiable and 0.005 < fit.residual_variance < 0.05
    reference = _fd_std_errors(experiment, fit.parameters)

    def model(_, kv, omega0, xi0):
        rows = sine_residuals(experiment, PlantParameters(kv, omega0, xi0), FS)
        return np.array([r.model / (1.0 if r.quantity == "amplitude_ratio" else 1e3) for r in rows])

    measured = np.concatenate([noisy.amplitude_ratio, noisy.delay_s])
    sigma = np.concatenate([noisy.amplitude_sigma, noisy.delay_sigma_s])
    _, pcov = scipy.optimize.curve_fit(
        model,
        None,
        measured,
        p0=[fit.parameters[k] for k in PLANT_PARAMETERS],
        sigma=sigma,
        absolute_sigma=False,
    )
    for j, name in enumerate(PLANT_PARAMETERS):
        assert fit.std_errors[name] == pytest.approx(reference[name], rel=1e-3)
        assert fit.std_errors[name] == pytest.approx(np.sqrt(pcov[j, j]), rel=1e-3)
        assert fit.relative_std_errors[name] < 0.01  # below 1 %: identified


def test_overdamped_data_drive_xi0_to_its_bound():
    # Reference: a plant with ξ0 = 3 is outside the fit's range (0, 1]; the best fit must stop on the
    # bound ξ0 = 1 and say so instead of reporting ξ0 = 1.0 as a result.
    over = PlantParameters(33.0, 2 * np.pi * 18, 3.0, allow_unusual_damping=True)
    data = synthetic_sine_data(over, TABLE1_GAINS, FS, [*FIVE_HZ, 16.0])
    fit = calibrate_sine([SineExperiment(TABLE1_GAINS, data)], PlantParameters(30.0, 100.0, 0.3), FS)
    assert fit.parameters["xi0"] == pytest.approx(1.0, rel=1e-3)
    assert fit.at_bound == {"xi0": "upper"} and fit.causes == {"xi0": "bound"}
    assert fit.identifiable == {"kv": True, "omega0": True, "xi0": False}
    assert fit.reasons["xi0"] == "xi0 ended at its upper bound 1.0"
    assert fit.warnings.count("xi0 ended at its upper bound 1.0") == 1
    assert not fit.all_identifiable and not fit.none_identifiable


def test_one_low_frequency_test_cannot_separate_omega0_and_xi0():
    # Reference: far below the resonance the plant Kv·ω0²/(s(s² + 2ξ0ω0 s + ω0²)) is Kv/s, so a
    # single 0.01 Hz test pins Kv (through the delay) but neither ω0 nor ξ0: J has rank 2 of 3.
    data = synthetic_sine_data(TRUTH, PAPER_PID_GAINS, FS, [0.01])
    fit = calibrate_sine([SineExperiment(PAPER_PID_GAINS, data)], PlantParameters(30.0, 100.0, 0.3), FS)
    assert fit.jacobian_rank == 2 and fit.condition_number == np.inf
    assert fit.identifiable == {"kv": True, "omega0": False, "xi0": False}
    assert fit.parameters["kv"] == pytest.approx(TRUTH.kv, rel=1e-5)
    reason = "Jacobian rank 2 of 3: omega0 and xi0 cannot be separated"
    assert fit.reasons == {"omega0": reason, "xi0": reason}
    assert fit.warnings.count(reason) == 1  # one warning for both
    assert fit.std_errors["omega0"] == np.inf and fit.to_dict()["std_errors"]["omega0"] is None


def test_one_amplitude_datum_identifies_nothing_and_says_why_consistently():
    # Reference: at 0.01 Hz the amplitude ratio is 1 − O((ω/ω0)²), so one datum (σ = 1 %) moves by
    # about 1e-3 σ per unit of log Kv and less for ω0 and ξ0: a 1×3 Jacobian of rank 1 whose
    # strongest direction carries a relative standard error of the order of 1/1e-3 = 1000 × 100 %.
    # Where the fit stops in the 2-D null space is arbitrary, so Kv's share in it lies near the
    # 0.1 threshold and falls on either side on different processors (_WEAK_SHARE): the verdict
    # "nothing identified" is what the data fix; the reason given for each parameter must agree
    # with its cause, whichever it is.
    data = synthetic_sine_data(TRUTH, PAPER_PID_GAINS, FS, [0.01])
    amplitude_only = SineTestData([0.01], data.amplitude_ratio, [np.nan])
    none = calibrate_sine(
        [SineExperiment(PAPER_PID_GAINS, amplitude_only)], PlantParameters(30.0, 100.0, 0.3), FS
    )
    assert none.none_identifiable and none.to_dict()["identifiable"] is False
    assert none.jacobian_rank == 1 and none.condition_number == np.inf
    singular = [k for k, cause in none.causes.items() if cause == "singular"]
    assert set(none.causes) == set(PLANT_PARAMETERS) and len(singular) >= 2
    for name, cause in none.causes.items():
        if cause == "singular":
            assert none.reasons[name] == f"Jacobian rank 1 of 3: {_and_list(singular)} cannot be separated"
            assert none.std_errors[name] == np.inf
        else:
            assert cause == "std_error" and name not in singular
            relative = none.relative_std_errors[name]
            assert relative > 100.0  # far above MAX_RELATIVE_STD_ERROR = 1: 1e4 % or more
            assert none.reasons[name].startswith(f"{name} has a relative standard error of")


def _and_list(names):
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def test_a_parameter_outside_the_null_space_is_judged_by_its_standard_error():
    # Both sides of _WEAK_SHARE, far from it: a 1×3 Jacobian that depends on kv alone leaves kv with
    # no share in the null space (its relative standard error is 1/|J| = 1000 × 100 %, since m = n
    # gives s² = 1), while one with equal columns puts every parameter at share √(2/3) = 0.82.
    values = {"kv": 33.0, "omega0": 113.0, "xi0": 0.12}
    alone = assess_identifiability([[1e-3, 0.0, 0.0]], [0.0], values)
    assert alone.causes == {"kv": "std_error", "omega0": "singular", "xi0": "singular"}
    assert alone.relative_std_errors["kv"] == pytest.approx(1e3, rel=1e-12)
    assert alone.reasons["omega0"] == "Jacobian rank 1 of 3: omega0 and xi0 cannot be separated"
    equal = assess_identifiability([[1e-3, 1e-3, 1e-3]], [0.0], values)
    assert equal.causes == dict.fromkeys(values, "singular")
    assert equal.reasons["kv"] == "Jacobian rank 1 of 3: kv, omega0 and xi0 cannot be separated"


def test_assess_identifiability_against_closed_forms():
    # Reference: the covariance s²(JᵀJ)⁻¹ (Seber & Wild 1989, §2.1) evaluated directly.
    rng = np.random.default_rng(7)
    jac, res = rng.standard_normal((8, 3)), 0.1 * rng.standard_normal(8)
    values = {"kv": 34.0, "omega0": 120.0, "xi0": 0.1}
    check = assess_identifiability(jac, res, values)
    cov = res @ res / 5 * np.linalg.inv(jac.T @ jac)
    for j, (name, value) in enumerate(values.items()):
        assert check.std_errors[name] == pytest.approx(value * np.sqrt(cov[j, j]), rel=1e-12)
    assert check.jacobian_rank == 3 and all(check.identifiable.values())
    assert check.condition_number == pytest.approx(np.linalg.cond(jac), rel=1e-12)
    # two equal columns: rank 1 of 2
    same = assess_identifiability([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]], [0.0, 0.1, 0.0], {"a": 1.0, "b": 1.0})
    assert same.jacobian_rank == 1 and same.causes == {"a": "singular", "b": "singular"}
    assert same.reasons["a"] == "Jacobian rank 1 of 2: a and b cannot be separated"
    # nearly equal columns: full rank but ill-conditioned, and the weak direction is unknown
    eps = 1e-6  # condition number ≈ 2.4e6: above CONDITION_LIMIT, far from RANK_RTOL
    weak = assess_identifiability(
        [[1.0, 1.0], [1.0, 1.0 + eps], [1.0, 1.0 - eps]], [0.0, 0.0, 0.0], {"a": 1.0, "b": 1.0}
    )
    assert weak.jacobian_rank == 2 and weak.condition_number > 1e6
    assert weak.causes == {"a": "ill-conditioned", "b": "ill-conditioned"}
    assert "condition number" in weak.reasons["b"] and "not separable from a" in weak.reasons["b"]
    # a bound within BOUND_RTOL counts; one further away does not
    near = assess_identifiability([[1.0]], [0.0], {"kv": 1e6 * (1 - 0.5 * BOUND_RTOL)}, {"kv": (1e-6, 1e6)})
    far = assess_identifiability([[1.0]], [0.0], {"kv": 1e6 * (1 - 2 * BOUND_RTOL)}, {"kv": (1e-6, 1e6)})
    assert near.at_bound == {"kv": "upper"} and far.at_bound == {}


def test_assess_identifiability_input_errors():
    with pytest.raises(ParameterError, match=r"values: expected finite values > 0.*-1"):
        assess_identifiability([[1.0]], [0.0], {"kv": -1.0})
    with pytest.raises(ParameterError, match=r"jac: expected an \(m, 2\) array.*shape \(3, 1\)"):
        assess_identifiability([[1.0], [2.0], [3.0]], [0, 0, 0], {"a": 1.0, "b": 2.0})
    with pytest.raises(ParameterError, match=r"residuals: expected an array of shape \(3\)"):
        assess_identifiability(np.ones((3, 1)), [0.0], {"a": 1.0})
    with pytest.raises(ParameterError, match="values: expected a non-empty dict"):
        assess_identifiability(np.ones((3, 1)), [0.0, 0.0, 0.0], {})


def test_nan_rows_are_reported_not_hidden(tmp_path):
    data = synthetic_sine_data(TRUTH, PAPER_PID_GAINS, FS, FIVE_HZ)
    ratio, delay = data.amplitude_ratio.copy(), data.delay_s.copy()
    ratio[1] = np.nan
    ratio[3] = delay[3] = np.nan
    fit = calibrate_sine(
        [SineExperiment(PAPER_PID_GAINS, SineTestData(data.frequency_hz, ratio, delay))],
        PlantParameters(30.0, 100.0, 0.3),
        FS,
    )
    assert [(r["row"], r["missing"], r["fitted"]) for r in fit.nan_rows] == [
        (2, ["amplitude_ratio"], True),
        (4, ["amplitude_ratio", "delay_ms"], False),
    ]
    assert fit.warnings[0].startswith("NaN in sine table row 2 (1 Hz: amplitude_ratio), row 4 (4 Hz:")
    assert "row 4 gave no data at all" in fit.warnings[0]
    assert len(fit.residuals) == 7  # 10 values, 3 NaN
    # a NaN frequency, sigma or history value is refused with every row named (rows from 1)
    sine = tmp_path / "s.csv"
    sine.write_text("frequency_hz,amplitude_ratio,delay_ms\n1,0.9,48\n,,\n4,0.6,\n,0.5,20\n")
    with pytest.raises(ParameterError, match=r"frequency_hz: .*NaN or Inf in data rows 2, 4 of s\.csv"):
        SineTestData.from_csv(sine)
    hist = tmp_path / "h.csv"
    hist.write_text("time_s,command,response\n0,0,0\n0.1,1,nan\n0.2,2,\n0.3,3,3\n")
    with pytest.raises(ParameterError, match=r"response: .*data rows 2, 3 of h\.csv"):
        read_history_csv(hist)
    text = tmp_path / "t.csv"
    text.write_text("time_s,command,response\n0,0,0\n0.1,one,1\n")
    with pytest.raises(ParameterError, match=r"command: expected numbers, got 'one' in data row 2"):
        read_history_csv(text)
