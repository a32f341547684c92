"""The paper's sine tests (Table 2) on the calibrated virtual table."""

from __future__ import annotations

import pytest

from stst.control import PAPER_PID_GAINS
from stst.experiments.sine import PAPER_TABLE2, calibrate_paper_table, run_sine_tests
from stst.table import PAPER_PLANT


@pytest.fixture(scope="module")
def rows():
    return {(r.frequency_hz, r.controller): r for r in run_sine_tests()}


def test_simulation_equals_sampled_loop_frequency_response(rows):
    # Reference: python-control frequency response of the same sampled loop; issue tolerance.
    for r in rows.values():
        assert r.amplitude_ratio == pytest.approx(r.model_amplitude_ratio, rel=1e-3)
        assert r.phase_delay_ms == pytest.approx(r.model_delay_ms, abs=0.05)
        # the cross-correlation delay agrees with the phase delay for a steady sine
        assert r.delay_ms == pytest.approx(r.phase_delay_ms, abs=0.01)


def test_pid_matches_paper_criteria(rows):
    # Paper §4.3: 48.41 ms at 2 Hz (issue tolerance ±5 ms); Table 2 at 4 Hz: 33.7 %, 65.32 %.
    assert rows[(2.0, "pid")].delay_ms == pytest.approx(48.41, abs=5.0)
    assert rows[(4.0, "pid")].amplitude_deviation_pct >= 20.0
    assert rows[(4.0, "pid")].correlation_pct <= 80.0


def test_tvc_delay_and_low_frequency_accuracy(rows):
    # Paper §4.3: 7.53 ms at 2 Hz (issue tolerance ±2 ms); Table 2 at 0.5 and 1 Hz.
    assert rows[(2.0, "tvcm-vpf")].delay_ms == pytest.approx(7.53, abs=2.0)
    for f in (0.5, 1.0):
        assert rows[(f, "tvcm-vpf")].amplitude_deviation_pct <= 2.0
        assert rows[(f, "tvcm-vpf")].correlation_pct >= 99.0
    assert rows[(2.0, "tvcm-vpf")].correlation_pct >= 99.0
    # TVCM-VPF beats PID at every frequency on all three metrics (the paper's conclusion)
    for f in (0.5, 1.0, 2.0, 4.0):
        pid, tvc = rows[(f, "pid")], rows[(f, "tvcm-vpf")]
        assert tvc.amplitude_deviation_pct < pid.amplitude_deviation_pct
        assert tvc.correlation_pct > pid.correlation_pct
        assert abs(tvc.delay_ms) < abs(pid.delay_ms)


def test_tvc_column_of_table2_on_the_calibrated_plant(rows):
    # The plant is fitted to this column (paper Table 2, TVCM-VPF; §4.3 delay 7.53 ms at 2 Hz).
    # Issue tolerances: amplitude deviation ≤ 2 %, correlation ≥ 99 %, 2 Hz delay 7.53 ± 2 ms.
    for f in (0.5, 1.0, 2.0, 4.0):
        assert rows[(f, "tvcm-vpf")].amplitude_deviation_pct <= 2.0
    for f in (0.5, 1.0, 2.0):
        assert rows[(f, "tvcm-vpf")].correlation_pct >= 99.0
    assert rows[(2.0, "tvcm-vpf")].delay_ms == pytest.approx(7.53, abs=2.0)
    # 4 Hz: Pearson = cos(ω τ) for a steady sine, and the loop's delay grows from 7.7 ms
    # at 2 Hz to 8.2 ms at 4 Hz, so 97.9 %; ≥ 97.5 % guards the calibration (see below).
    assert rows[(4.0, "tvcm-vpf")].correlation_pct >= 97.5


@pytest.mark.xfail(
    strict=True,
    reason="Table 2's 99.21 % at 4 Hz means a delay of 5.0 ms (arccos(0.9921)/ω), shorter than "
    "the 7.53 ms at 2 Hz; with Table 1 gains no plant of Eq. 10 gets there: best over all stable "
    "plants with the 2 Hz delay within 7.53 +- 2 ms and amplitude deviation <= 2 %: 98.45 % "
    "(benchmarks/table2_best_plant.py; with the delay tolerance alone 99.63 %, only at the "
    "stability edge and with 17 % amplification at 4 Hz)",
)
def test_tvc_correlation_at_4hz_of_the_issue(rows):
    assert rows[(4.0, "tvcm-vpf")].correlation_pct >= 99.0


def test_pid_column_is_a_prediction_with_reported_residuals():
    # The calibration fits Kp to the PID 2 Hz delay only; the PID amplitude and correlation
    # columns are reported as predictions (one ratio and one delay per frequency).
    cal = calibrate_paper_table()
    assert [(r.controller, r.quantity) for r in cal.predictions] == (
        [("pid", "amplitude_ratio")] * 4 + [("pid", "delay_ms")] * 4
    )
    fitted = {(r.controller, r.quantity, r.frequency_hz) for r in cal.residuals}
    assert ("pid", "delay_ms", 2.0) in fitted
    assert not any(r.controller == "pid" and r.quantity == "amplitude_ratio" for r in cal.residuals)
    # the PID tuning datum (gain margin ≥ 2) is met to its 1 % σ
    margin = next(r for r in cal.residuals if r.quantity == "min_gain_margin")
    assert margin.model == pytest.approx(2.0, rel=0.01)


def test_preset_is_the_calibration_result():
    # The stored preset must be what calibrate_paper_table() returns (to 0.1 %).
    cal = calibrate_paper_table()
    assert cal.success
    for name, value in PAPER_PLANT.to_dict().items():
        assert cal.parameters[name] == pytest.approx(value, rel=1e-3)
    assert cal.pid_gains.kp == pytest.approx(PAPER_PID_GAINS.kp, rel=1e-3)
    assert len(PAPER_TABLE2) == 8
