"""``stst run``: a TOML test description run end to end through the command line."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest
import scipy.io
from typer.testing import CliRunner

import stst
from stst.cli import app
from stst.config import load_config, run_config
from stst.hybrid import HybridTest
from stst.results import load_hdf5

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

SHORT = """
[test]
dt_s = 0.00390625
duration_s = 2.0
seed = 2
[structure]
preset = "paper-frame"
[specimen]
model = "rigid-mass"
mass_kg = 20.0
[table]
kind = "paper"
[controller]
kind = "tvc"
[motion]
synthetic = true
"""


def write(tmp_path: Path, text: str = SHORT, name: str = "short.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")
def test_synthetic_example_end_to_end(tmp_path):
    out = tmp_path / "results"
    result = runner.invoke(app, ["run", str(EXAMPLES / "ideal_table_synthetic.toml"), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "roof displacement" in result.stdout and "correlation" in result.stdout
    saved = load_hdf5(out / "ideal_table_synthetic.h5")
    assert saved.config["stst_version"] == stst.__version__
    assert saved.config["test"]["dt_s"] == 0.00390625 and saved.config["table"]["kind"] == "ideal"
    assert saved.config["source"].endswith("ideal_table_synthetic.toml")
    assert saved["slow"].n_samples == 2561 and saved["fast"].n_samples == 20481
    assert saved.summary["tracking_d_correlation_pct"] == pytest.approx(100.0)
    with h5py.File(out / "ideal_table_synthetic.h5") as f:
        assert f.attrs["stst_version"] == stst.__version__
    assert [p.name for p in out.iterdir()] == ["ideal_table_synthetic.h5"]


def test_json_and_all_formats(tmp_path):
    out = tmp_path / "o"
    config = write(tmp_path)
    result = runner.invoke(
        app, ["run", str(config), "--out", str(out), "--format", "h5,csv,mat", "--json", "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    names = sorted(Path(p).name for p in data["files"])
    assert names == ["short.h5", "short.mat", "short_fast.csv", "short_slow.csv"]
    assert sorted(p.name for p in out.iterdir()) == names  # no temporary files left
    summary = data["summary"]
    assert summary["kind"] == "stst" and summary["interface"] == "roof"
    # Reference: the same configuration run through the Python API (deterministic, seeded), so
    # the JSON metrics equal its summary; JSON round-trips floats exactly, 1e-12 for safety.
    api = run_config(load_config(config))
    assert summary.keys() == api.summary.keys()
    numbers = {k for k, v in api.summary.items() if isinstance(v, float)}
    assert {k: summary[k] for k in numbers} == pytest.approx({k: api.summary[k] for k in numbers}, rel=1e-12)
    assert {k: v for k, v in summary.items() if k not in numbers} == {
        k: v for k, v in api.summary.items() if k not in numbers
    }
    # the metrics are those of the recorded arrays (definitions in docs: peak, 100·Pearson,
    # 100·|max|y| − max|r||/max|r|, 100·rms(y − r)/rms(r)), recomputed here with plain numpy
    fast, slow = api["fast"], api["slow"]
    assert summary["peak_interface_d_m"] == pytest.approx(np.max(np.abs(slow["d_roof"])), rel=1e-12)
    assert summary["peak_table_displacement_m"] == pytest.approx(
        np.max(np.abs(fast["table_true_d"])), rel=1e-12
    )
    assert summary["status"] == "ok" and summary["abort"] is None
    for short in ("d", "a"):
        r, y = fast[f"target_{short}"], fast[f"table_{short}"]
        peak = np.max(np.abs(r))
        assert summary[f"tracking_{short}_correlation_pct"] == pytest.approx(
            100 * np.corrcoef(r, y)[0, 1], rel=1e-9
        )
        assert summary[f"tracking_{short}_amplitude_deviation_pct"] == pytest.approx(
            100 * abs(np.max(np.abs(y)) - peak) / peak, rel=1e-9
        )
        assert summary[f"tracking_{short}_nrmse_pct"] == pytest.approx(
            100 * np.sqrt(np.mean((y - r) ** 2) / np.mean(r**2)), rel=1e-9
        )
    assert 90.0 < summary["tracking_d_correlation_pct"] <= 100.0
    # the files hold the run's arrays: HDF5 and MAT as doubles (exact), CSV written with
    # %.10g (relative rounding ≤ 5e-10, so 1e-9)
    saved = load_hdf5(out / "short.h5")
    assert saved.summary == summary
    mat = scipy.io.loadmat(out / "short.mat", simplify_cells=True)
    with h5py.File(out / "short.h5") as f:
        for group in (fast, slow):
            assert f[group.name].attrs["dt"] == group.dt
            table = pd.read_csv(out / f"short_{group.name}.csv")
            np.testing.assert_allclose(table["time [s]"], group.time, rtol=1e-9, atol=0)
            np.testing.assert_array_equal(np.ravel(mat[group.name]["time"]), group.time)
            for name, (values, unit) in group.signals.items():
                np.testing.assert_array_equal(f[group.name][name][()], values)
                assert f[group.name][name].attrs["units"] == unit
                np.testing.assert_allclose(table[f"{name} [{unit}]"], values, rtol=1e-9, atol=0)
                np.testing.assert_array_equal(np.ravel(mat[group.name][name]), values)
                assert mat[f"{group.name}_units"][name] == unit


def test_bad_config_exits_2_before_running(tmp_path, monkeypatch):
    def ran(*args, **kwargs):
        raise AssertionError("the test ran")

    monkeypatch.setattr(HybridTest, "run", ran)
    out = tmp_path / "o"
    config = write(tmp_path, SHORT.replace("dt_s = 0.00390625", "dt_s = 0.003"))
    result = runner.invoke(app, ["run", str(config), "--out", str(out)])
    assert result.exit_code == 2
    assert "error: test.dt_s: expected a whole multiple of 1/fs" in result.output
    assert not out.exists()
    result = runner.invoke(app, ["run", str(write(tmp_path)), "--out", str(out), "--format", "h5,xlsx"])
    assert result.exit_code == 2 and "--format: expected a comma-separated list" in result.output
    result = runner.invoke(app, ["run", str(tmp_path / "absent.toml"), "--out", str(out)])
    assert result.exit_code == 2 and "configuration file not found" in result.output


def test_interrupted_run_leaves_no_result_file(tmp_path, monkeypatch):
    original = HybridTest.run

    def interrupted(self, ground, duration=None, progress=None, observer=None):
        def stop_midway(done, total):
            if progress is not None:
                progress(done, total)
            if done == total // 2:
                raise RuntimeError("interrupted midway")

        return original(self, ground, duration, stop_midway, observer)

    monkeypatch.setattr(HybridTest, "run", interrupted)
    out = tmp_path / "o"
    out.mkdir()
    result = runner.invoke(app, ["run", str(write(tmp_path)), "--out", str(out)])
    assert result.exit_code != 0
    assert isinstance(result.exception, RuntimeError)
    assert list(out.iterdir()) == []


def test_interrupted_save_leaves_no_result_file(tmp_path, monkeypatch):
    calls = {"n": 0}
    create = h5py.Group.create_dataset

    def failing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 5:
            raise OSError("disk full")
        return create(self, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    out = tmp_path / "o"
    result = runner.invoke(app, ["run", str(write(tmp_path)), "--out", str(out), "--no-progress"])
    assert result.exit_code != 0 and calls["n"] > 5
    assert list(out.iterdir()) == []  # neither short.h5 nor a .partial


def test_help_lists_run():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0 and "run" in result.stdout


def test_an_aborted_test_says_so_keeps_its_files_and_exits_1(tmp_path):
    # a 7 mm stroke holds the ground's motion (peak 5.8 mm: the test starts) but not the interface's
    # (9.2 mm): the step that would command the table beyond it is refused before any of its samples
    # is given, and the interlock ramps to rest
    cfg = write(tmp_path, SHORT + "pga_m_s2 = 1.0\n[table.limits]\nstroke_m = 0.007\n")
    result = runner.invoke(app, ["run", str(cfg), "--out", str(tmp_path / "out"), "--json", "--no-progress"])
    assert result.exit_code == 1
    summary = json.loads(result.stdout)["summary"]
    assert summary["status"] == "aborted" and summary["abort"]["limit"] == "target_out_of_range"
    assert summary["tracking_d_correlation_pct"] is None
    when = f"short.toml: aborted at t = {summary['abort']['time_s']:.3f} s: target out of range"
    assert when + ": command displacement" in result.stderr and "never commanded" in result.stderr
    saved = load_hdf5(tmp_path / "out" / "short.h5")
    assert saved.summary["status"] == "aborted" and saved.summary["abort"] == summary["abort"]
