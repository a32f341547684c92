"""``stst paper`` end to end (runs capped at 1 s, synthetic motions): files, JSON keys, the report, and
its numbers against the paper's tables (the calibrated cells), physical bounds and the paper's claims."""

import json
import math
from html.parser import HTMLParser
from itertools import pairwise
from pathlib import Path

import pytest
from typer.testing import CliRunner

from stst.cli import app
from stst.envelope import PAPER_TABLE_LIMITS
from stst.experiments.paper import FIGURE_RUNS, MOTIONS_HINT
from stst.experiments.sine import run_sine_tests
from stst.results import load_hdf5

# The paper's numbers, read from its text (shared/paper, §4.3-4.4), not from the package:
# Table 2, frequency [Hz]: (amplitude deviation PID, TVCM-VPF [%], correlation PID, TVCM-VPF [%])
PAPER_TABLE2 = {
    0.5: (0.44, 0.37, 99.34, 99.98),
    1.0: (0.73, 0.55, 98.95, 99.84),
    2.0: (11.4, 0.53, 83.81, 99.36),
    4.0: (33.7, 0.83, 65.32, 99.21),
}
PAPER_DELAY_2HZ_MS = {"pid": 48.41, "tvcm-vpf": 7.53}  # Figure 7, 2 mm at 2 Hz
PAPER_TABLE3 = {  # (controller, response): (amplitude deviation, correlation) [%]
    ("pid", "displacement"): (1.71, 98.62),
    ("pid", "acceleration"): (6.47, 67.73),
    ("tvcm-vpf", "displacement"): (1.52, 99.88),
    ("tvcm-vpf", "acceleration"): (6.61, 90.22),
}
PAPER_TABLE4 = {  # (earthquake, response): (amplitude deviation, correlation) [%], TVCM-VPF
    ("el_centro", "displacement"): (4.48, 97.39),
    ("el_centro", "acceleration"): (11.38, 66.21),
    ("taft", "displacement"): (12.17, 92.03),
    ("taft", "acceleration"): (4.82, 65.47),
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    result = CliRunner().invoke(app, ["paper", "--out", str(out), "--duration", "1", "--json"])
    assert result.exit_code == 0, result.output
    assert f"note: {MOTIONS_HINT}" in result.stderr  # the one line on how to use the real records
    return json.loads(result.stdout), out


def test_json_has_the_issue_keys(run):
    data, _ = run
    assert {"table2", "table3", "table4", "dt_study", "motions"} <= data.keys()
    assert {"frequency_hz", "controller", "amplitude_deviation_pct", "correlation_pct", "delay_ms"} <= data[
        "table2"
    ][0].keys()
    assert {"controller", "response", "amplitude_deviation_pct", "correlation_pct"} <= data["table3"][
        0
    ].keys()
    assert {"earthquake", "response", "amplitude_deviation_pct", "correlation_pct"} <= data["table4"][
        0
    ].keys()
    assert {"dt_s", "targets", "roof_displacement_nrmse_pct", "roof_acceleration_nrmse_pct"} <= data[
        "dt_study"
    ][0].keys()
    assert {r["targets"] for r in data["dt_study"]} == {"explicit", "explicit-cubic", "displacement"}
    # issue 11: the tank model and the sensors of every row, how the STT was integrated, the evidence studies
    for row in data["table3"] + data["table4"]:
        assert row["tld_model"] in ("multimodal", "linear") and row["measurement"] == "laboratory"
    assert {"method", "rel_change_on_refinement"} <= data["stt_reference"].keys()
    assert {
        "critical_tld_damping",
        "instrumentation",
        "measurement_effect",
        "table3_table_dynamics",
    } <= data.keys()
    assert {"implied_delay_ms", "variants", "verdict"} <= data["pid_explanation"].keys()
    assert {r["earthquake"] for r in data["table4"]} == {"el_centro", "taft"}
    # without records the motions are synthetic, and say so
    assert all(m["source"].startswith("synthetic") for m in data["motions"].values())
    assert data["motions"]["el_centro"]["name"] == "synthetic stand-in for El Centro 1940 NS (seed 1)"
    assert data["synthetic"] is True and data["notes"] == [MOTIONS_HINT]


def test_every_row_says_how_its_run_ended(run):
    data, _ = run
    limits = data["table_limits"]
    assert {"stroke_m", "velocity_m_s", "acceleration_m_s2", "valve_v"} <= limits.keys()
    assert limits["stroke_m"] == PAPER_TABLE_LIMITS.stroke_m
    for row in data["table3"] + data["table4"]:
        assert row["status"] in ("ok", "aborted", "diverged")
        assert row["peak_table_displacement_m"] is not None
        if row["status"] == "ok":
            assert row["peak_table_displacement_m"] <= limits["stroke_m"]
        else:
            assert row["correlation_pct"] is None and row["amplitude_deviation_pct"] is None


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.targets = []

    def handle_starttag(self, tag, attrs):
        self.targets += [v for k, v in attrs if k in ("href", "src")]


def test_files_are_written(run):
    data, out = run
    assert (out / "report.html").is_file()
    assert len(list(out.glob("*.png"))) >= 5
    h5 = sorted((out / "results").glob("*.h5"))
    assert h5
    result = load_hdf5(h5[0])
    assert result.config["ideal_table"] is False and "fast" in result.groups
    html = (out / "report.html").read_text()
    for figure in out.glob("*.png"):
        assert figure.name in html
    assert "synthetic stand-in for El Centro 1940 NS" in html and "--motions DIR" in html
    # the report names every file it links, each link resolves, and it links every file written
    links = _Links()
    links.feed(html)
    assert links.targets and all((out / t).is_file() for t in links.targets)
    for target in links.targets:
        assert target in html.replace(f'href="{target}"', "").replace(f'src="{target}"', "")
    written = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()} - {"report.html"}
    assert written <= set(links.targets)
    assert set(data["files"]) == written | {"report.html"}
    # by default only the runs drawn in Figures 8-11 are saved
    assert {Path(f).stem for f in data["files"] if f.endswith(".h5")} == set(FIGURE_RUNS)


def test_a_missing_motions_folder_is_a_clear_error(tmp_path):
    result = CliRunner().invoke(app, ["paper", "--motions", str(tmp_path / "none"), "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "motions: expected a folder holding the records" in result.output


def _table2(data):
    return {(r["frequency_hz"], r["controller"]): r for r in data["table2"]}


def _row(rows, **keys):
    (row,) = [r for r in rows if all(r[k] == v for k, v in keys.items())]
    return row


def test_the_papers_tables_in_the_json_are_the_papers(run):
    # Reference: the paper's Tables 2-4 and Figure 7's delays, as transcribed above from its text;
    # the report prints these beside ours, so they must be the paper's to the digit.
    paper = run[0]["paper"]
    assert {
        r["frequency_hz"]: [r["amplitude_deviation_pct"], r["correlation_pct"], r["delay_ms"]]
        for r in paper["table2"]
        if r["controller"] == "pid"
    } == {f: [v[0], v[2], PAPER_DELAY_2HZ_MS["pid"] if f == 2.0 else None] for f, v in PAPER_TABLE2.items()}
    assert {
        r["frequency_hz"]: [r["amplitude_deviation_pct"], r["correlation_pct"], r["delay_ms"]]
        for r in paper["table2"]
        if r["controller"] == "tvcm-vpf"
    } == {
        f: [v[1], v[3], PAPER_DELAY_2HZ_MS["tvcm-vpf"] if f == 2.0 else None] for f, v in PAPER_TABLE2.items()
    }
    assert {
        (r["controller"], r["response"]): (r["amplitude_deviation_pct"], r["correlation_pct"])
        for r in paper["table3"]
    } == PAPER_TABLE3
    assert {
        (r["earthquake"], r["response"]): (r["amplitude_deviation_pct"], r["correlation_pct"])
        for r in paper["table4"]
    } == PAPER_TABLE4


def test_metrics_are_within_their_physical_bounds(run):
    # Physical bounds of the definitions (stst.metrics): an amplitude deviation |max|y| - max|r||/max|r|
    # is >= 0, a correlation 100·Pearson lies in [-100, 100], an NRMSE is >= 0; only 'ok' rows carry
    # metrics. Sines: a table is causal (delay > 0) and the loops lag by less than a quarter period
    # at every test frequency, so a steady sine correlates positively with its command. Tables 3
    # and 4 get the bounds only: in 1 s of a record the frame's response is still building up, and
    # with the 1 s records' small targets the laboratory sensors' noise can even make a correlation
    # negative (Table 3's accelerations, about -30 to -50 %); neither compares with the paper's values.
    data, _ = run
    for row in data["table2"]:
        assert row["status"] == "ok"
        assert row["amplitude_deviation_pct"] >= 0
        assert 0 < row["correlation_pct"] <= 100
        assert 0 < row["delay_ms"] / 1e3 * row["frequency_hz"] < 0.25
    for row in data["table3"] + data["table4"]:
        if row["status"] == "ok":
            assert row["amplitude_deviation_pct"] >= 0 and -100 <= row["correlation_pct"] <= 100
            assert row["peak_table_displacement_m"] > 0  # the table moved
    for row in data["dt_study"]:
        if row["status"] == "ok":
            assert row["roof_displacement_nrmse_pct"] >= 0 and row["roof_acceleration_nrmse_pct"] >= 0


def test_table2_is_not_capped_by_duration(run):
    # --duration caps the earthquake runs only (run_paper's docstring): the 1 s fixture's sine rows
    # are the full-length tests (metrics over 2-6 s), so their values compare with the paper's.
    # Reference: run_sine_tests run directly, at 2 Hz (0.5 s); equal to the last digit (same loop).
    direct = {(r.frequency_hz, r.controller): r.table2_dict() for r in run_sine_tests(frequencies_hz=(2.0,))}
    table2 = _table2(run[0])
    for key, row in direct.items():
        assert table2[key] == row


def test_table2_delays_at_2_hz_are_the_calibrated_ones(run):
    # Calibration targets (stst.experiments.sine.calibrate_paper_table): the paper's 2 Hz delays of
    # Figure 7, PID 48.41 ms (the only datum on Kp, σ = 1 ms) and TVCM-VPF 7.53 ms (σ = 0.5 ms).
    # Tolerance: one σ of each datum; the simulated cross-correlation delays are 48.43 and 7.71 ms.
    table2 = _table2(run[0])
    assert table2[(2.0, "pid")]["delay_ms"] == pytest.approx(PAPER_DELAY_2HZ_MS["pid"], abs=1.0)
    assert table2[(2.0, "tvcm-vpf")]["delay_ms"] == pytest.approx(PAPER_DELAY_2HZ_MS["tvcm-vpf"], abs=0.5)


def test_table2_tvcm_vpf_column_is_the_calibrated_one(run):
    # Calibration targets: the paper's TVCM-VPF column of Table 2, fitted as an amplitude ratio
    # 1 + dev/100 (σ = 0.5 %) and a phase delay arccos(corr)/ω (σ = 3 ms), jointly with the 2 Hz
    # delay, the slow pole and the PID gain margin. Tolerance: two σ per cell (the joint fit leaves
    # the 4 Hz correlation at 1.05 σ: 8.2 ms against the paper's 5.0 ms; the others within 0.8 σ).
    table2 = _table2(run[0])
    for f, (_, dev, _, corr) in PAPER_TABLE2.items():
        row = table2[(f, "tvcm-vpf")]
        assert row["amplitude_deviation_pct"] == pytest.approx(dev, abs=2 * 0.5)
        omega = 2 * math.pi * f
        delay = math.acos(row["correlation_pct"] / 100) / omega
        assert delay == pytest.approx(math.acos(corr / 100) / omega, abs=2 * 0.003)


def test_table2_correlation_is_that_of_a_delayed_sine(run):
    # Physical identity, for every row (the PID column is a prediction, not fitted): a linear loop's
    # steady response to a sine is a scaled sine delayed by τ, and over whole periods (the 2-6 s
    # window) Pearson(r, y) = cos(ωτ) exactly, with τ measured independently by cross-correlation.
    # Tolerance 1e-3 percentage points: the start-up transient has decayed by e^-18 at 2 s (slowest
    # closed-loop pole: -9.1 1/s, the P loop's) and the sub-sample refinement of τ is fine to well
    # below that (measured: 2e-6 pp at most).
    for row in run[0]["table2"]:
        expected = 100 * math.cos(2 * math.pi * row["frequency_hz"] * row["delay_ms"] / 1e3)
        assert row["correlation_pct"] == pytest.approx(expected, abs=1e-3)


def test_table2_pid_tracks_worse_as_the_frequency_rises(run):
    # Prediction of the PID column (not fitted): a P loop on the table is a low-pass with a nearly
    # constant lag (38-55 ms), so the amplitude deviation grows and the correlation cos(ωτ) falls
    # with frequency, as in the paper's column (0.44 -> 33.7 %, 99.34 -> 65.32 %). Ours deviates more
    # and correlates less at every frequency (Eq. 10 cannot match both columns, sine.py): only the
    # trend is asserted.
    table2 = _table2(run[0])
    devs = [table2[(f, "pid")]["amplitude_deviation_pct"] for f in PAPER_TABLE2]
    corrs = [table2[(f, "pid")]["correlation_pct"] for f in PAPER_TABLE2]
    assert all(a < b for a, b in pairwise(devs)) and all(a > b for a, b in pairwise(corrs))
    assert all(a < b for a, b in pairwise(v[0] for v in PAPER_TABLE2.values()))  # the paper's trend too


def test_tvcm_vpf_tracks_better_than_pid(run):
    # The paper's main claim (Tables 2 and 3): TVCM-VPF has the lower amplitude deviation and the
    # higher correlation. Table 2 (full-length sines): at every frequency, by a factor >= 30 in
    # deviation. Table 3 is 1 s here (the table moves about 1.2 mm in it): the displacement
    # rows still order as the paper's (PID's 48 ms lag against 7.7 ms: deviation 8.9 % vs 1.1 %,
    # 1 - correlation 0.065 % vs 0.015 %), but the acceleration target is so small (RMS 0.007 m/s²)
    # that the laboratory sensors' noise fed back dominates the measured table acceleration, so the
    # acceleration claim (paper: correlation 67.73 % -> 90.22 %) is checked on the same runs with
    # ideal sensors (measurement_effect; 65 % vs 96 %). The paper's own acceleration deviations do not
    # order (6.47 % vs 6.61 %): not asserted.
    data, _ = run
    table2 = _table2(data)
    for f in PAPER_TABLE2:
        pid, tvc = table2[(f, "pid")], table2[(f, "tvcm-vpf")]
        assert tvc["amplitude_deviation_pct"] < pid["amplitude_deviation_pct"] / 30
        assert tvc["correlation_pct"] > pid["correlation_pct"]
    for model in ("multimodal", "linear"):
        keys = {"tld_model": model, "compensation": "none", "response": "displacement"}
        pid, tvc = (
            _row(data["table3"], controller="pid", **keys),
            _row(data["table3"], controller="tvcm-vpf", **keys),
        )
        assert pid["status"] == tvc["status"] == "ok"
        assert tvc["amplitude_deviation_pct"] < pid["amplitude_deviation_pct"] / 2
        assert 100 - tvc["correlation_pct"] < (100 - pid["correlation_pct"]) / 2
    ideal = {
        r["controller"]: r["ideal"]
        for r in data["measurement_effect"]
        if (r["table"], r["compensation"], r["response"], r["metric"])
        == ("table3", "none", "acceleration", "correlation_pct")
    }
    assert ideal["tvcm-vpf"] > ideal["pid"] + 10


def test_dt_study_errors_grow_with_the_step(run):
    # Reference: convergence of the coupled integration (tests/test_hybrid.py: first order for the
    # paper's targets, second for the cubic ones; the integrators converge too), so every row's error
    # against the exact whole structure grows with Δt. On the ideal table that is strict. On the
    # servo table a Δt-independent floor, the table's own tracking error after delay compensation
    # (0.05-0.8 %), dominates at the two smallest steps, where neighbours may swap by a fraction of
    # it (0.762 % -> 0.760 % displacement-only): there each step may fall by at most 1 % of the
    # previous error, and the largest step's error must be at least twice the smallest's.
    # Orders of convergence are properties of the discretisation, visible in 1 s runs.
    series = {}
    for r in sorted(run[0]["dt_study"], key=lambda r: r["dt_s"]):
        assert r["status"] == "ok"
        series.setdefault((r["integrator"], r["table"], r["targets"]), []).append(r)
    assert ("cdm", "ideal", "displacement") in series and ("cdm", "tvcm-vpf", "displacement") in series
    for (_, table, _), rows in series.items():
        assert len(rows) >= 3
        for key in ("roof_displacement_nrmse_pct", "roof_acceleration_nrmse_pct"):
            e = [r[key] for r in rows]
            if table == "ideal":
                assert all(a < b for a, b in pairwise(e)), (key, e)
            else:
                assert all(b > 0.99 * a for a, b in pairwise(e)) and e[-1] > 2 * e[0], (key, e)
    # the cubic targets' second-order coupling beats the paper's at every step on the ideal table, and
    # the paper's explicit targets beat displacement-only ones wherever a step has several samples
    cubic, explicit, linear = (
        [r["roof_displacement_nrmse_pct"] for r in series[("cdm", "ideal", k)]]
        for k in ("explicit-cubic", "explicit", "displacement")
    )
    steps = [r["dt_s"] for r in series[("cdm", "ideal", "explicit")]]
    assert all(c < e for c, e in zip(cubic, explicit, strict=True))
    assert all(e < d for e, d, dt in zip(explicit, linear, steps, strict=True) if dt * 2048 >= 2)
