"""stst sweep: parameter generation, batching, failures, resume, and a separately started Dask cluster."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess

import numpy as np
import pytest
from scipy.stats import norm, qmc

pytest.importorskip("dask.distributed")
pytest.importorskip("pyarrow")

from stst.errors import ParameterError  # noqa: E402
from stst.sweep import load_sweep, read_results, run_batch, run_sweep, sweep_from_dict  # noqa: E402

BASE = {
    "test": {"dt_s": 1 / 256, "duration_s": 0.25},
    "structure": {"preset": "paper-frame"},
    "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    "table": {"kind": "ideal"},
    "motion": {"synthetic": True},
}
U = {"uniform": {"low": 0.2, "high": 0.4}}
N = {"normal": {"mean": 1.0, "std": 0.5}}
LN = {"lognormal": {"median": 2.0, "sigma": 0.3}}


def spec_of(parameters, check=False, **sweep):
    return sweep_from_dict({"sweep": sweep, "base": BASE, "parameters": parameters}, check=check)


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c.scheduler_address


@pytest.mark.parametrize("sampling", ["random", "lhs", "sobol"])
def test_parameters_depend_on_seed_and_k_only(sampling):
    spec = spec_of({"a": U, "b": N, "c": LN}, runs=40, seed=5, sampling=sampling, batch_size=7)
    whole = spec.parameters_of(range(40))
    pieces = [row for b in range(spec.n_batches) for row in spec.parameters_of(spec.batch(b))]
    assert pieces == whole
    assert [spec.run_parameters(k) for k in (33, 2, 17)] == [whole[33], whole[2], whole[17]]
    again = spec_of({"a": U, "b": N, "c": LN}, runs=40, seed=5, sampling=sampling, batch_size=40)
    assert again.parameters_of(range(40)) == whole
    other = spec_of({"a": U, "b": N, "c": LN}, runs=40, seed=6, sampling=sampling)
    assert other.parameters_of(range(40)) != whole
    if sampling != "lhs":  # random and Sobol: a longer sweep starts with the same runs
        longer = spec_of({"a": U, "b": N, "c": LN}, runs=80, seed=5, sampling=sampling)
        assert longer.parameters_of(range(40)) == whole


def test_distributions_match_scipy_qmc():
    sobol = spec_of({"a": U, "b": N, "c": LN}, runs=16, seed=3, sampling="sobol").parameters_of(range(16))
    u = qmc.Sobol(3, rng=3).random(16)
    np.testing.assert_allclose([r["a"] for r in sobol], 0.2 + 0.2 * u[:, 0])
    np.testing.assert_allclose([r["b"] for r in sobol], norm.ppf(u[:, 1], 1.0, 0.5))
    np.testing.assert_allclose([r["c"] for r in sobol], 2.0 * np.exp(0.3 * norm.ppf(u[:, 2])))
    lhs = spec_of({"a": U, "b": U}, runs=10, seed=4, sampling="lhs").parameters_of(range(10))
    u = qmc.LatinHypercube(2, rng=4).random(10)
    np.testing.assert_allclose([[r["a"], r["b"]] for r in lhs], 0.2 + 0.2 * u)
    for j in ("a", "b"):  # one point in each of the 10 strata
        assert sorted(int((r[j] - 0.2) / 0.02) for r in lhs) == list(range(10))
    rows = spec_of({"a": U}, runs=3, seed=9).parameters_of(range(3))
    assert [r["a"] for r in rows] == [
        0.2 + 0.2 * np.random.default_rng([9, k]).random(1)[0] for k in range(3)
    ]


def test_grid_and_list_form_a_factorial_design():
    spec = spec_of({"g": {"grid": {"start": 1.0, "stop": 3.0, "num": 3}}, "p": {"list": ["a", "b"]}})
    assert spec.runs == 6
    assert [(r["g"], r["p"]) for r in spec.parameters_of(range(6))] == [
        (1.0, "a"), (1.0, "b"), (2.0, "a"), (2.0, "b"), (3.0, "a"), (3.0, "b"),
    ]  # fmt: skip
    log = spec_of({"g": {"grid": {"start": 1.0, "stop": 100.0, "num": 3, "log": True}}})
    assert [r["g"] for r in log.parameters_of(range(3))] == pytest.approx([1.0, 10.0, 100.0])
    mixed = spec_of({"p": {"list": [1, 2]}, "a": U}, runs=4).parameters_of(range(4))
    assert [r["p"] for r in mixed] == [1, 2, 1, 2] and len({r["a"] for r in mixed}) == 4


@pytest.mark.parametrize(
    ("parameters", "sweep", "message"),
    [
        ({"a": U}, {}, "sweep.runs: expected a number of runs (required with a distribution), got nothing"),
        ({"a": {"uniform": {"low": 1.0, "high": 0.5}}}, {"runs": 2}, "parameters.a.uniform.high: expected a number > low = 1, got 0.5"),
        ({"a": {"normal": {"mean": 0.0, "std": -1.0}}}, {"runs": 2}, "parameters.a.normal.std: expected a finite number > 0, got -1.0"),
        ({"a": {"gird": [1, 2]}}, {}, "parameters.a.gird: expected one of 'grid', 'list', 'uniform', 'normal', 'lognormal', got an unknown key"),
        ({"a": {"list": [1, "x"]}}, {}, "parameters.a.list: expected values of one type (numbers, booleans or strings), got (1, 'x')"),
        ({"a": U}, {"runs": 2, "sampling": "halton"}, "sweep.sampling: expected one of 'random', 'lhs', 'sobol', 'saltelli', got 'halton'"),
        ({"a": U}, {"runs": 0}, "sweep.runs: expected an integer >= 1, got 0"),
    ],
)  # fmt: skip
def test_bad_sweep_files_name_the_key(parameters, sweep, message):
    with pytest.raises(ParameterError) as err:
        spec_of(parameters, **sweep)
    assert str(err.value) == message


def test_an_unknown_configuration_key_is_refused():
    with pytest.raises(
        ParameterError, match=r"^parameters\.specimen\.mas_kg: expected a key the base test accepts"
    ):
        spec_of({"specimen.mas_kg": {"list": [1.0]}}, check=True)
    spec = spec_of({"specimen.mass_kg": {"list": [1.0, -2.0]}}, check=True)  # a bad value is a run's failure
    assert spec.runs == 2


def test_a_refused_run_is_recorded_as_refused_and_the_others_complete(cluster, tmp_path):
    # a value the configuration refuses (a ParameterError) is a result of the sweep, not a failure
    spec = spec_of({"specimen.mass_kg": {"list": [5.0, -1.0, 8.0]}}, batch_size=2)
    outcome = run_sweep(spec, tmp_path, scheduler=cluster)
    table = read_results(tmp_path)
    assert outcome["runs"] == 3 and outcome["refused"] == 1 and outcome["failed"] == 0
    assert outcome["statuses"] == {"ok": 2, "refused": 1}
    assert table["status"].tolist() == ["ok", "refused", "ok"]
    assert "specimen.mass_kg" in table["error"][1]
    assert table["peak_interface_d_m"].notna().tolist() == [True, False, True]
    # a rigid mass on an ideal table has a one-step map (its declared UnitForm): the runs that ran have ρ
    assert table["spectral_radius"].notna().tolist() == [True, False, True]


def test_a_killed_sweep_resumes_with_each_run_once(cluster, tmp_path):
    spec = spec_of({"motion.pga_m_s2": U}, runs=7, batch_size=2, seed=2)
    run_sweep(spec, tmp_path, scheduler=cluster)
    full = read_results(tmp_path)
    # as if killed: two batches never written, one left as a partial temporary file, no final table
    (tmp_path / "runs" / "batch-00001.parquet").unlink()
    (tmp_path / "runs" / "batch-00003.parquet").rename(tmp_path / "runs" / ".batch-00003.parquet.99.tmp")
    (tmp_path / "results.parquet").unlink()
    done = []
    outcome = run_sweep(spec, tmp_path, scheduler=cluster, progress=lambda d, t: done.append(d))
    assert outcome["resumed"] == 4 and done[0] == 4 and done[-1] == 7
    resumed = read_results(tmp_path)
    assert resumed["run"].tolist() == list(range(7))
    cols = ["run", "motion.pga_m_s2", "status", "peak_interface_d_m", "tracking_a_nrmse_pct"]
    assert resumed[cols].equals(full[cols])
    other = spec_of({"motion.pga_m_s2": U}, runs=7, batch_size=2, seed=3)
    with pytest.raises(ParameterError, match="a folder of another sweep"):
        run_sweep(other, tmp_path, scheduler=cluster)


def test_the_linear_paper_test_has_a_spectral_radius():
    base = {
        "test": {"dt_s": 1 / 2048, "duration_s": 0.25},
        "structure": {"preset": "paper-frame"},
        "specimen": {"model": "linear-tld", "n_modes": 2, "units_on_table": 4, "force_scale": 6.0, "measurement_table": True},
        "table": {"kind": "paper"},
        "controller": {"kind": "tvc"},
        "motion": {"synthetic": True},
    }  # fmt: skip
    (row,) = run_batch(base, ".", [(0, {"controller.gains.kvf": -0.015})])
    assert row["status"] == "ok" and 0.99 < row["spectral_radius"] < 1.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_separately_started_scheduler_gives_the_same_table(cluster, tmp_path):
    dask = shutil.which("dask")
    if dask is None:
        pytest.skip("the dask command line (dask scheduler / dask worker) is not installed")
    address = f"tcp://127.0.0.1:{_free_port()}"
    port = address.rsplit(":", 1)[1]
    procs = [
        subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        procs.append(
            subprocess.Popen(
                [dask, "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        from dask.distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        spec = spec_of({"motion.pga_m_s2": U, "specimen.mass_kg": {"list": [4.0, 6.0]}}, runs=5, batch_size=2)
        remote = run_sweep(spec, tmp_path / "remote", scheduler=address)
        run_sweep(spec, tmp_path / "local", scheduler=cluster)
        assert remote["scheduler"] == address
        a, b = read_results(tmp_path / "remote"), read_results(tmp_path / "local")
        cols = [c for c in a.columns if c not in ("seconds", "warnings")]
        assert a[cols].equals(b[cols])
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()


def test_cli_sweep_json(tmp_path):
    from typer.testing import CliRunner

    from stst.cli import app

    base = tmp_path / "base.toml"
    base.write_text(
        '[test]\ndt_s = 0.00390625\nduration_s = 0.25\n[structure]\npreset = "paper-frame"\n'
        '[specimen]\nmodel = "rigid-mass"\nmass_kg = 5.0\n[table]\nkind = "ideal"\n[motion]\nsynthetic = true\n'
    )
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        '[sweep]\nbase = "base.toml"\n[parameters]\n"specimen.mass_kg" = { list = [4.0, 6.0] }\n'
    )
    assert load_sweep(sweep).runs == 2
    result = CliRunner().invoke(
        app, ["sweep", str(sweep), "--out", str(tmp_path / "o"), "--workers", "1", "--json"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    keys = {"runs", "statuses", "refused", "failed", "seconds", "runs_per_s", "scheduler", "results"}
    assert set(data) == keys and data["statuses"] == {"ok": 2}
    assert data["runs"] == 2 and data["failed"] == 0 and data["scheduler"] == "LocalCluster(1 worker process)"
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\nbase = "base.toml"\n[parameters]\n"specimen.mass_kg" = { lst = [4.0] }\n')
    result = CliRunner().invoke(app, ["sweep", str(bad)])
    assert result.exit_code == 2 and "parameters.specimen.mass_kg.lst: expected one of" in result.output


def test_the_paper_gains_example_is_a_valid_10000_run_sweep():
    # examples/sweep_paper_gains.toml (issue 13's example): 10,000 runs of a 30 s paper STST
    from pathlib import Path

    from stst.sweep.spec import load_sweep

    spec = load_sweep(Path(__file__).resolve().parents[1] / "examples" / "sweep_paper_gains.toml")
    assert spec.runs == 10_000 and spec.sampling == "sobol"
    assert sorted(p.path for p in spec.parameters) == [
        "controller.gains.kaf",
        "controller.gains.kvf",
        "specimen.damping_ratio",
    ]
