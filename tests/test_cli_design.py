"""`stst design`, `stst calibrate`, `stst paper sine`."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from stst.cli import app

runner = CliRunner()


def test_design_json_table1_is_stable_and_vpf():
    res = runner.invoke(app, ["design", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["stable"] and out["gains"]["kvf"] == -0.02
    # Eq. 13 with Kvf < 0 (Eq. 16): k0 = Kv Kdf / (1 + Kv Kvf)
    kv = out["plant"]["kv"]
    assert out["equivalent"]["k0"] == pytest.approx(kv * 0.2 / (1 - 0.02 * kv))


def test_design_target_and_errors():
    res = runner.invoke(app, ["design", "--target", "20,70,0.4", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["equivalent"]["omega"] == pytest.approx(70.0)
    bad = runner.invoke(app, ["design", "--plant", "-3,100,0.1"])
    assert bad.exit_code == 2 and "kv" in bad.output
    assert runner.invoke(app, ["design"]).exit_code == 0


def test_calibrate_table(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("frequency_hz,amplitude_ratio,delay_ms\n1,0.96,48\n2,0.86,44.3\n4,0.67,35.8\n")
    res = runner.invoke(app, ["calibrate", "--table", str(path), "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert len(out["residuals"]) == 6 and out["success"]
    bad = tmp_path / "b.csv"
    bad.write_text("frequency_hz,delay_ms\n1,48\n")
    res = runner.invoke(app, ["calibrate", "--table", str(bad)])
    assert res.exit_code == 2 and "amplitude_ratio" in res.output
    assert runner.invoke(app, ["calibrate", "--table", str(path)]).exit_code == 0


def test_paper_sine_json_shape():
    res = runner.invoke(app, ["paper", "sine", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    keys = {"frequency_hz", "controller", "amplitude_deviation_pct", "correlation_pct", "delay_ms", "status"}
    assert len(out["table2"]) == 8 and all(set(r) == keys for r in out["table2"])
    assert all(r["status"] == "ok" for r in out["table2"])  # 2 mm sines stay far inside the envelope
    assert {r["controller"] for r in out["table2"]} == {"pid", "tvcm-vpf"}
    assert len(out["paper"]["table2"]) == 8
    assert runner.invoke(app, ["paper", "sine"]).exit_code == 0
