"""``stst bench``: measured, never asserted; here only its output and its errors."""

import json

import pytest
from typer.testing import CliRunner

from stst.cli import app


def test_bench_json_reports_each_case():
    out = CliRunner().invoke(
        app,
        ["bench", "--case", "cdm", "--case", "linear-tld", "--seconds", "0.05", "--repeat", "1", "--json"],
    )
    assert out.exit_code == 0, out.output
    data = json.loads(out.stdout)
    assert [r["case"] for r in data["benchmarks"]] == ["cdm", "linear-tld"]
    # 0.05 s at 2048 Hz is 102 samples; the rate is samples over the measured seconds
    row = data["benchmarks"][0]
    assert row["samples"] == 102 and row["samples_per_s"] == row["samples"] / row["seconds"]


def test_bench_refuses_an_unknown_case():
    out = CliRunner().invoke(app, ["bench", "--case", "warp"])
    assert out.exit_code == 2 and "cases: expected names from" in out.output


def test_bench_json_adds_the_numerical_substructure_keys_at_the_top(monkeypatch):
    # The measurements themselves take some ten seconds (see benchmarks/README.md); here a stand-in
    # checks where the CLI puts them, and that choosing cases leaves them out unless --ns is given.
    import stst.bench

    fake = dict.fromkeys(stst.bench.NS_KEYS, 1.0) | {"ns_note": None, "large_ns_note": None}
    monkeypatch.setattr(stst.bench, "ns_benchmarks", lambda repeat=3, search=True: fake)
    loop = dict.fromkeys(stst.bench.LOOP_KEYS, 2.0) | {"loop_note": None}
    monkeypatch.setattr(stst.bench, "loop_benchmarks", lambda repeat=3: loop)
    args = ["bench", "--case", "cdm", "--seconds", "0.05", "--repeat", "1", "--json"]
    plain = json.loads(CliRunner().invoke(app, args).stdout)
    assert not set(stst.bench.NS_KEYS) & set(plain)
    out = CliRunner().invoke(app, [*args, "--ns"])
    assert out.exit_code == 0, out.output
    data = json.loads(out.stdout)
    assert {k: data[k] for k in stst.bench.NS_KEYS} == dict.fromkeys(stst.bench.NS_KEYS, 1.0)
    assert {k: data[k] for k in stst.bench.LOOP_KEYS} == dict.fromkeys(stst.bench.LOOP_KEYS, 2.0)
    assert [r["case"] for r in data["benchmarks"]] == ["cdm"]
    table = CliRunner().invoke(app, ["bench", "--case", "cdm", "--seconds", "0.05", "--repeat", "1", "--ns"])
    assert table.exit_code == 0 and "largest frame stepping under 1/1024 s" in table.stdout
    assert "× real time, compiled loop" in table.stdout


def test_realtime_search_brackets_the_largest_frame(monkeypatch):
    # A step time proportional to the size, 5 ns per DOF: the largest real-time frame at 1/1024 s
    # is 976.5625 µs / 5 ns = 195,312 DOFs; doubling then bisection to 5 % must land within 5 % below.
    import stst.bench

    monkeypatch.setattr(stst.bench, "_large_frame_step_us", lambda n, **kw: 0.005 * n)
    best, measured = stst.bench._max_realtime_dofs(stst.bench.LARGE_NS_DT * 1e6)
    assert 0.95 * 195_312 <= best <= 195_312
    assert {10_000, 20_000, 40_000, 80_000, 160_000, 320_000} <= set(measured)


def test_opensees_comparison_says_why_it_cannot_run(monkeypatch, tmp_path):
    pytest.importorskip("numba", reason="the compiled CDM needs numba")
    import stst.bench

    monkeypatch.setenv("STST_SHARED", str(tmp_path))
    result = stst.bench._opensees_comparison(repeat=1)
    assert "ns_time_ratio_vs_opensees" not in result and "not found" in result["ns_note"]


def test_loop_benchmarks_time_the_compiled_loop_against_the_reference(monkeypatch):
    pytest.importorskip("numba")
    import stst.bench

    monkeypatch.setattr(stst.bench, "LOOP_SECONDS", 0.5)  # the keys and their meaning, not the speed
    result = stst.bench.loop_benchmarks(repeat=1)
    assert set(stst.bench.LOOP_KEYS) <= result.keys() and result["loop_note"] is None
    assert result["fast_vs_reference_max_rel_diff"] <= 1e-12  # the tolerance; here it is 0
    assert result["realtime_factor"] == pytest.approx(0.5 / result["loop_seconds_compiled"])
    assert result["speedup_vs_reference"] == pytest.approx(
        result["loop_seconds_reference"] / result["loop_seconds_compiled"]
    )
