"""The paper's earthquake tests on the first 15 s of the records (Tables 3 and 4 of the paper).

References: the paper's Table 3 (TVCM-VPF tracks the table's acceleration far better than PID,
90.22 % against 67.73 %, and displacement at 99.88 %) and Table 4 (STST vs STT displacement
correlation 97.39 % and 92.03 %); the issue's criteria (≥ 90 %, ≥ 99 %, ≥ 97 %).
"""

import pytest

from stst.envelope import LIMIT_NAMES, PAPER_TABLE_LIMITS
from stst.experiments.earthquake import paper_motions, table3, table4

pytestmark = pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")

DURATION_S = 15.0


@pytest.fixture(scope="module")
def motions(motions_dir):
    return paper_motions(motions_dir)


@pytest.fixture(scope="module")
def rows3(motions):
    rows, _ = table3(motions["el_centro"], duration=DURATION_S)
    return {(r["controller"], r["compensation"], r["response"]): r for r in rows}


@pytest.fixture(scope="module")
def rows4(motions):
    rows, _ = table4(motions, controllers=("tvcm-vpf",), duration=DURATION_S)
    return {(r["earthquake"], r["compensation"], r["response"]): r for r in rows}


def test_table3_tvcm_vpf_tracks_acceleration(rows3):
    assert rows3[("tvcm-vpf", "none", "acceleration")]["correlation_pct"] >= 90.0
    assert rows3[("tvcm-vpf", "none", "displacement")]["correlation_pct"] >= 99.0


def test_table3_sine_calibrated_pid_stst_is_stopped_by_the_interlock(rows3):
    # the loop grows at +0.39 /s (stst.stability, the closing note of the stability map): a real table
    # trips; the row then has no metrics, only the trip
    for response in ("displacement", "acceleration"):
        row = rows3[("pid", "none", response)]
        assert row["status"] == "aborted" and row["correlation_pct"] is None
        assert row["abort"]["limit"] in LIMIT_NAMES and 0.0 < row["abort"]["time_s"] < DURATION_S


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
    reason="the PID calibrated on the sine tests lags 48 ms at 2 Hz; with it the STST loop is unstable and the "
    "interlock aborts the test (valve limit at about 9 s); the paper's 98.62 % implies a PID with velocity "
    "feedforward (pid-vff)",
)
def test_table3_sine_calibrated_pid_tracks_displacement_to_99(rows3):
    row = rows3[("pid", "none", "displacement")]
    assert row["status"] == "ok" and row["correlation_pct"] >= 99.0


@pytest.mark.parametrize("quake", ["el_centro", "taft"])
def test_table4_delay_compensated_stst_matches_the_stt(rows4, quake):
    assert rows4[(quake, "delay", "displacement")]["correlation_pct"] >= 97.0
    assert rows4[(quake, "delay", "acceleration")]["correlation_pct"] >= 97.0


@pytest.mark.xfail(
    strict=True,
    reason="the frame and the tanks' laminar damping (0.31 %, ~0.5 %) make the uncompensated STST drift with the "
    "table's 7.7 ms delay; with 5 % sloshing damping it reaches 98.5 % (see docs/experiments.md)",
)
def test_table4_uncompensated_stst_matches_the_stt(rows4):
    assert min(rows4[(q, "none", "displacement")]["correlation_pct"] for q in ("el_centro", "taft")) >= 97.0
