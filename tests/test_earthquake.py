"""The paper's earthquake tests on the first 15 s of the records (Tables 3 and 4 of the paper).

References: the paper's Table 3 (TVCM-VPF tracks the table's acceleration far better than PID,
90.22 % against 67.73 %, and displacement at 99.88 %) and Table 4 (STST vs STT displacement
correlation 97.39 % and 92.03 %); the issue's criteria (≥ 90 %, ≥ 99 %, ≥ 97 %).
"""

import pytest

from stst.envelope import COMMAND_CHECKS, LIMIT_NAMES, PAPER_TABLE_LIMITS
from stst.experiments.earthquake import paper_motions, table3, table4

pytestmark = pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")

DURATION_S = 15.0


@pytest.fixture(scope="module")
def motions(motions_dir):
    return paper_motions(motions_dir)


@pytest.fixture(scope="module")
def table3_run(motions):
    return table3(motions["el_centro"], duration=DURATION_S)


@pytest.fixture(scope="module")
def rows3(table3_run):
    rows, _ = table3_run
    return {
        (r["controller"], r["compensation"], r["response"]): r for r in rows if r["tld_model"] == "multimodal"
    }


@pytest.fixture(scope="module")
def table4_run(motions):
    return table4(motions, controllers=("tvcm-vpf",), duration=DURATION_S)


@pytest.fixture(scope="module")
def rows4(table4_run):
    rows, _ = table4_run
    return {
        (r["earthquake"], r["compensation"], r["response"]): r for r in rows if r["tld_model"] == "multimodal"
    }


def test_table3_tvcm_vpf_tracks_acceleration(rows3):
    assert rows3[("tvcm-vpf", "none", "acceleration")]["correlation_pct"] >= 90.0
    assert rows3[("tvcm-vpf", "none", "displacement")]["correlation_pct"] >= 99.0


def test_table3_sine_calibrated_pid_stst_is_stopped_by_the_interlock_with_linear_tanks(table3_run):
    # with laminar damping and no breaking the loop grows at +0.39 /s (stst.stability): a real table
    # trips; the row then has no metrics, only the trip
    rows, _ = table3_run
    for row in (r for r in rows if (r["tld_model"], r["controller"]) == ("linear", "pid")):
        assert row["status"] == "aborted" and row["correlation_pct"] is None
        # a measured limit, or a step's commands refused before they were given (the growing loop's led
        # command reaches the velocity limit first when the delay compensation leads it)
        assert row["abort"]["limit"] in (*LIMIT_NAMES, *COMMAND_CHECKS)
        assert 0.0 < row["abort"]["time_s"] < DURATION_S


def test_table3_sine_calibrated_pid_runs_with_breaking_tanks_and_tracks_acceleration_as_the_paper(rows3):
    # the multimodal tanks break at these amplitudes; the breaking damping holds the wave near the onset and
    # the sine-calibrated PID's STST runs to the end; its acceleration correlation is that of the paper's
    # PID row (67.73 %) within 5 points (the paper's number is one laboratory measurement)
    row = rows3[("pid", "none", "acceleration")]
    assert row["status"] == "ok" and abs(row["correlation_pct"] - 67.73) < 5.0


def test_no_ok_row_leaves_the_stroke(rows3, rows4):
    for row in [*rows3.values(), *rows4.values()]:
        assert row["status"] in ("ok", "aborted", "diverged")
        if row["status"] == "ok":
            assert row["peak_table_displacement_m"] <= PAPER_TABLE_LIMITS.stroke_m
            assert row["correlation_pct"] is not None


def test_table3_pid_with_velocity_feedforward_tracks_displacement(rows3):
    assert rows3[("pid-vff", "none", "displacement")]["correlation_pct"] >= 99.0


@pytest.mark.xfail(
    strict=True,
    reason="the PID calibrated on the sine tests lags 43 ms in the STST (48 ms at 2 Hz): 95 % displacement "
    "correlation over 15 s, 92.6 % over the record, against the paper's 98.62 % (which implies about 34-41 ms "
    "on this record: stst.experiments.realism.pid_explanation)",
)
def test_table3_sine_calibrated_pid_tracks_displacement_to_99(rows3):
    row = rows3[("pid", "none", "displacement")]
    assert row["status"] == "ok" and row["correlation_pct"] >= 99.0


@pytest.mark.parametrize("quake", ["el_centro", "taft"])
def test_table4_delay_compensated_stst_matches_the_stt(rows4, quake):
    assert rows4[(quake, "delay", "displacement")]["correlation_pct"] >= 97.0
    assert rows4[(quake, "delay", "acceleration")]["correlation_pct"] >= 97.0


def test_table4_uncompensated_stst_matches_the_stt_during_the_strong_motion(rows4):
    # the paper's Table 4 (97.39 %) over the first 15 s; over the whole record the loop, unstable at small
    # amplitude with laminar sloshing damping (critical_tld_damping: 0.72 % needed), drifts in the record's
    # quieter part (90.5 % El Centro, 87.3 % Taft: stst paper)
    assert min(rows4[(q, "none", "displacement")]["correlation_pct"] for q in ("el_centro", "taft")) >= 97.0


def test_rows_name_their_tank_model_and_sensors(table3_run, table4_run):
    for rows, _ in (table3_run, table4_run):
        assert {r["tld_model"] for r in rows} == {"multimodal", "linear"}
        assert {r["measurement"] for r in rows} == {"laboratory"}


def test_the_multimodal_tanks_break_at_the_tests_amplitudes_but_stay_in_the_model(motions):
    # the tank is tuned to the frame and sloshes hard: at 0.35 and 0.70 m/s² its first mode reaches the
    # breaking onset (the only warning; the model's breaking damping is uncalibrated), but the wall wave
    # stays below the lid and the bottom stays wet, so the modal model still applies
    import warnings

    from stst.experiments.earthquake import run_stst
    from stst.motions import integrate

    for pga in (0.35, 0.70):
        ground = integrate(motions["el_centro"].scaled_to_pga(pga))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            run = run_stst(ground, duration=DURATION_S)
        messages = {str(w.message) for w in caught}
        assert messages and all("breaking onset" in m for m in messages)
        assert run.summary["status"] == "ok"


def test_stt_reference_reports_the_default_models_integration(table4_run):
    from stst.experiments.earthquake import stt_reference

    _, runs = table4_run
    ref = stt_reference(runs)
    assert ref["method"] == "RK4" and ref["rel_change_on_refinement"] <= 1e-3
    assert {r["tld_model"] for r in ref["runs"]} == {"multimodal", "linear"}


def test_pid_explanation_names_the_sine_calibrated_pid(table3_run):
    # the paper's 98.62 % displacement correlation implies, on this record, a delay near the sine-calibrated
    # PID's (43 ms in the run), far from the 0.1 ms of PID with velocity feedforward
    from stst.experiments.realism import pid_explanation

    pid = pid_explanation(*table3_run)
    by_name = {v["controller"]: v for v in pid["variants"]}
    assert pid["nearest"] == "pid" and by_name["pid-vff"]["status"] == "ok"
    assert abs(pid["implied_delay_ms"] - by_name["pid"]["delay_ms"]) < 10.0
