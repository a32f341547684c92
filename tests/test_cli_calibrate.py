"""``stst calibrate``: what it prints and its exit status when the data cannot identify the plant."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from stst.cli import app
from stst.control import PAPER_PID_GAINS, TABLE1_GAINS
from stst.identify import synthetic_sine_data
from stst.table import PlantParameters

runner = CliRunner()
FS = 2048.0
TRUTH = PlantParameters(33.0, 2 * np.pi * 18, 0.12)
FREQUENCIES = [0.5, 1.0, 2.0, 4.0, 8.0]


def _cell(value: float, scale: float = 1.0) -> str:
    return "" if np.isnan(value) else repr(float(value) * scale)


def _write_table(path, frequency_hz, ratio, delay_s):
    lines = ["frequency_hz,amplitude_ratio,delay_ms"]
    lines += [
        f"{f!r},{_cell(a)},{_cell(d, 1e3)}" for f, a, d in zip(frequency_hz, ratio, delay_s, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _table(tmp_path, plant, gains, frequencies, name="sine.csv"):
    d = synthetic_sine_data(plant, gains, FS, frequencies)
    return _write_table(tmp_path / name, [float(f) for f in d.frequency_hz], d.amplitude_ratio, d.delay_s)


def test_exact_table_identifies_everything(tmp_path):
    # Reference: data computed from TRUTH (stst.identify.synthetic_sine_data), CSV round trip.
    path = _table(tmp_path, TRUTH, PAPER_PID_GAINS, FREQUENCIES)
    result = runner.invoke(app, ["calibrate", "--table", path, "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["identifiable"] is True and out["reason"] is None and out["warnings"] == []
    for name, value in TRUTH.to_dict().items():
        check = out["parameter_checks"][name]
        assert check["identifiable"] is True and check["reason"] is None
        assert check["value"] == pytest.approx(value, rel=1e-8)
        assert check["relative_std_error"] < 1e-8
    assert out["jacobian_rank"] == 3 and out["condition_number"] < 1e3
    plain = runner.invoke(app, ["calibrate", "--table", path])
    assert plain.exit_code == 0 and plain.stderr == "" and "not identifiable" not in plain.stdout


def test_overdamped_table_flags_xi0_at_its_bound_and_exits_0(tmp_path):
    # Reference: ξ0 = 3 lies outside the fit's (0, 1]; the fit stops at ξ0 = 1 (tests/test_identify.py).
    over = PlantParameters(33.0, 2 * np.pi * 18, 3.0, allow_unusual_damping=True)
    path = _table(tmp_path, over, TABLE1_GAINS, [*FREQUENCIES, 16.0])
    args = ["calibrate", "--table", path, "--controller", "tvc"]
    result = runner.invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["identifiable"] is False
    assert out["reason"] == "xi0 ended at its upper bound 1.0"
    xi0 = out["parameter_checks"]["xi0"]
    assert xi0 == {**xi0, "identifiable": False, "cause": "bound", "at_bound": "upper"}
    assert xi0["reason"] == "xi0 ended at its upper bound 1.0"
    assert out["parameter_checks"]["kv"]["identifiable"] is True
    assert out["at_bound"] == {"xi0": "upper"}
    assert "xi0 ended at its upper bound 1.0" in out["warnings"]
    assert result.stderr.splitlines().count("warning: xi0 ended at its upper bound 1.0") == 1
    plain = runner.invoke(app, args)
    assert plain.exit_code == 0, plain.output
    assert plain.stderr.splitlines() == [
        "warning: xi0 ended at its upper bound 1.0",
        "warning: kv and omega0 were estimated with xi0 at the bound",
    ]
    row = next(line for line in plain.stdout.splitlines() if line.strip("│ ").startswith("xi0"))
    assert "not identifiable (at bound)" in row and "1.0 " not in row.replace("│", " ")


def test_one_low_frequency_test_warns_for_omega0_and_xi0(tmp_path):
    # Reference: at 0.01 Hz the plant acts as Kv/s; ω0 and ξ0 have no effect (Jacobian rank 2 of 3).
    path = _table(tmp_path, TRUTH, PAPER_PID_GAINS, [0.01])
    result = runner.invoke(app, ["calibrate", "--table", path, "--json"])
    assert result.exit_code == 0, result.output  # Kv is still identified
    out = json.loads(result.stdout)
    reason = "Jacobian rank 2 of 3: omega0 and xi0 cannot be separated"
    assert out["reason"] == reason and out["jacobian_rank"] == 2
    assert [n for n, c in out["parameter_checks"].items() if not c["identifiable"]] == ["omega0", "xi0"]
    assert out["std_errors"]["omega0"] is None  # infinite
    plain = runner.invoke(app, ["calibrate", "--table", path])
    assert plain.exit_code == 0 and plain.stderr.splitlines().count(f"warning: {reason}") == 1
    assert plain.stdout.count("not identifiable (singular fit)") == 2


def test_nothing_identifiable_exits_1_with_an_error_line(tmp_path):
    # The amplitude ratio alone at 0.01 Hz is 1 for any plant: nothing can be identified.
    d = synthetic_sine_data(TRUTH, PAPER_PID_GAINS, FS, [0.01])
    path = _write_table(tmp_path / "amp.csv", [0.01], d.amplitude_ratio, [np.nan])
    result = runner.invoke(app, ["calibrate", "--table", path, "--json"])
    assert result.exit_code == 1
    out = json.loads(result.stdout)
    assert out["identifiable"] is False
    assert not any(c["identifiable"] for c in out["parameter_checks"].values())
    lines = result.stderr.strip().splitlines()
    errors = [line for line in lines if line.startswith("error:")]
    assert len(errors) == 1 and lines[-1] == errors[0]
    assert errors[0].startswith("error: no parameter is identifiable")
    assert (
        "kv has a relative standard error" in errors[0] and "omega0 and xi0 cannot be separated" in errors[0]
    )
    assert all(line.startswith("warning: ") for line in lines[:-1])
    assert "cannot be separated" not in "".join(lines[:-1])  # the reasons are in the error line only
    plain = runner.invoke(app, ["calibrate", "--table", path])
    assert plain.exit_code == 1 and plain.stderr.strip().splitlines()[-1] == errors[0]
    assert plain.stdout.count("not identifiable") == 3


def test_nan_rows_are_reported(tmp_path):
    d = synthetic_sine_data(TRUTH, PAPER_PID_GAINS, FS, FREQUENCIES)
    ratio, delay = d.amplitude_ratio.copy(), d.delay_s.copy()
    ratio[1] = np.nan
    ratio[3] = delay[3] = np.nan
    path = _write_table(tmp_path / "nan.csv", FREQUENCIES, ratio, delay)
    result = runner.invoke(app, ["calibrate", "--table", path, "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert [(r["row"], r["missing"]) for r in out["nan_rows"]] == [
        (2, ["amplitude_ratio"]),
        (4, ["amplitude_ratio", "delay_ms"]),
    ]
    assert out["warnings"][0].startswith("NaN in sine table row 2 (1 Hz: amplitude_ratio), row 4")
    assert len(out["residuals"]) == 7
    plain = runner.invoke(app, ["calibrate", "--table", path])
    assert plain.stderr.splitlines() == [f"warning: {out['warnings'][0]}"]
    # a row without a frequency, or a NaN in a history, is bad input (exit 2) naming the rows
    blank = tmp_path / "blank.csv"
    blank.write_text("frequency_hz,amplitude_ratio,delay_ms\n1,0.95,55\n,,\n2,0.83,50\n")
    bad = runner.invoke(app, ["calibrate", "--table", str(blank)])
    assert bad.exit_code == 2
    assert bad.stderr.strip() == (
        "error: frequency_hz: expected a finite value in every row, got NaN or Inf in data row 2 of blank.csv"
    )
    history = tmp_path / "h.csv"
    history.write_text("time_s,command,response\n0,0,0\n0.001,1,\n0.002,2,nan\n0.003,3,3\n")
    bad = runner.invoke(app, ["calibrate", "--history", str(history)])
    assert bad.exit_code == 2 and "response" in bad.stderr and "data rows 2, 3 of h.csv" in bad.stderr
