"""``stst bench``: its output, its errors and its arithmetic on durations scripted by a fake clock.

The speeds themselves are never asserted. Every duration :mod:`stst.bench` measures is read
from :data:`stst.bench.clock`; here a :class:`ScriptedClock` stands in for it, so that each
timed run takes a duration the test chose, and the reported seconds, samples per second,
real-time factors, speed-up and "fastest of ``repeat``" are checked against numbers worked
out by hand from the script (the oracle), not from the code's own formulas. The scripted
durations are binary fractions (0.25, 0.125, ...), so that the instants, their differences
and the quotients below are exact in floating point and ``==`` is the right comparison.
"""

import json

import pytest
from typer.testing import CliRunner

from stst.cli import app


class ScriptedClock:
    """A fake of :data:`stst.bench.clock` whose timed runs take the scripted durations, in order.

    Run k starts at the instant k + 1 and stops at k + 1 + ``durations[k]`` (a gap of at least
    one second between runs, so that a difference taken across two runs cannot pass for a
    duration). Reading it more often than the script allows fails the test.

    Parameters
    ----------
    durations : sequence of float
        Duration of each timed run [s], in the order the runs are timed.

    Examples
    --------
    >>> clock = ScriptedClock([0.25, 0.125])
    >>> start = clock(); stop = clock(); stop - start
    0.25
    >>> clock.reads
    2
    """

    def __init__(self, durations):
        self.instants = []
        for k, duration in enumerate(durations):
            self.instants += [float(k + 1), k + 1 + duration]
        self.reads = 0

    def __call__(self) -> float:
        if self.reads >= len(self.instants):
            raise AssertionError(f"the clock was read more than the {len(self.instants)} scripted times")
        self.reads += 1
        return self.instants[self.reads - 1]


def _script(monkeypatch, durations) -> ScriptedClock:
    import stst.bench

    clock = ScriptedClock(durations)
    monkeypatch.setattr(stst.bench, "clock", clock)
    return clock


# 0.05 s of simulated time at 2048 Hz: int(0.05 · 2048) = 102 samples, i.e. 102/2048 s simulated
SAMPLES = 102


def test_bench_json_reports_the_scripted_fastest_run_of_each_case(monkeypatch):
    # Reference: the script. cdm runs 0.25, 0.125, 0.375 s → fastest 0.125 s; linear-tld runs
    # 0.5, 0.0625, 0.25 s → fastest 0.0625 s. Then by hand: samples/s = 102/0.125 = 816 and
    # 102/0.0625 = 1632; real-time factor = (102/2048 s)/0.125 s = 0.3984375 and
    # (102/2048)/0.0625 = 0.796875. All exact (binary fractions): compared with ==.
    clock = _script(monkeypatch, [0.25, 0.125, 0.375, 0.5, 0.0625, 0.25])
    out = CliRunner().invoke(
        app,
        ["bench", "--case", "cdm", "--case", "linear-tld", "--seconds", "0.05", "--repeat", "3", "--json"],
    )
    assert out.exit_code == 0, out.output
    assert clock.reads == 12  # each case timed exactly --repeat times (2 reads a run), nothing else
    data = json.loads(out.stdout)
    assert data["seconds_simulated"] == 0.05 and data["repeat"] == 3
    rows = {r["case"]: r for r in data["benchmarks"]}
    assert [r["case"] for r in data["benchmarks"]] == ["cdm", "linear-tld"]
    expected = {
        "cdm": {"samples": SAMPLES, "seconds": 0.125, "samples_per_s": 816.0, "real_time_factor": 0.3984375},
        "linear-tld": {
            "samples": SAMPLES,
            "seconds": 0.0625,
            "samples_per_s": 1632.0,
            "real_time_factor": 0.796875,
        },
    }
    for case, numbers in expected.items():
        assert {k: rows[case][k] for k in numbers} == numbers, case


def test_bench_table_prints_the_scripted_rates(monkeypatch):
    # Reference: the script, one run of 0.125 s → "816" samples/s (format ",.0f") and
    # 0.3984375 × real time printed as "0.4" (format ".1f"); a run of 1/64 s gives
    # 102 · 64 = 6,528 samples/s and 3.1875 × real time, printed "3.2".
    _script(monkeypatch, [0.125, 0.015625])
    out = CliRunner().invoke(
        app, ["bench", "--case", "cdm", "--case", "linear-tld", "--seconds", "0.05", "--repeat", "1"]
    )
    assert out.exit_code == 0, out.output
    assert "stst bench: 0.05 s simulated per case, best of 1" in out.stdout
    (cdm,) = [line for line in out.stdout.splitlines() if " cdm " in line]
    (tld,) = [line for line in out.stdout.splitlines() if " linear-tld " in line]
    assert [c.strip() for c in cdm.split("│")[3:5]] == ["816", "0.4"]
    assert [c.strip() for c in tld.split("│")[3:5]] == ["6,528", "3.2"]


@pytest.mark.parametrize(
    "durations",
    [(0.125, 0.25, 0.375), (0.25, 0.125, 0.375), (0.375, 0.25, 0.125)],
    ids=["fastest-first", "fastest-middle", "fastest-last"],
)
def test_run_benchmarks_keeps_the_fastest_of_repeat(monkeypatch, durations):
    # Reference: the script; wherever the 0.125 s run sits among the three, it is the one
    # reported (not the first, the last or the mean, 0.25 s): 102/0.125 = 816 samples/s.
    import stst.bench

    clock = _script(monkeypatch, durations)
    calls = []
    rows = stst.bench.run_benchmarks(
        ["cdm"], seconds=0.05, repeat=3, progress=lambda done, total: calls.append((done, total))
    )
    assert clock.reads == 6 and calls == [(1, 1)]
    (row,) = rows
    assert (row["seconds"], row["samples_per_s"], row["real_time_factor"]) == (0.125, 816.0, 0.3984375)


def test_bench_refuses_an_unknown_case():
    out = CliRunner().invoke(app, ["bench", "--case", "warp"])
    assert out.exit_code == 2 and "cases: expected names from" in out.output


def test_bench_json_adds_the_numerical_substructure_keys_at_the_top(monkeypatch):
    # The measurements themselves take minutes (see benchmarks/README.md); here stand-ins
    # check where the CLI puts them, and that choosing cases leaves them out unless --ns is given.
    import stst.bench

    fake = dict.fromkeys(stst.bench.NS_KEYS, 1.0) | {"ns_note": None, "large_ns_note": None}
    monkeypatch.setattr(stst.bench, "ns_benchmarks", lambda repeat=3, search=True: fake)
    loop = dict.fromkeys(stst.bench.LOOP_KEYS, 2.0) | {"loop_note": None}
    monkeypatch.setattr(stst.bench, "loop_benchmarks", lambda repeat=3: loop)
    monitor = dict.fromkeys(stst.bench.MONITOR_KEYS, 3.0)
    monkeypatch.setattr(stst.bench, "monitor_benchmark", lambda repeat=3: monitor)
    args = ["bench", "--case", "cdm", "--seconds", "0.05", "--repeat", "1", "--json"]
    plain = json.loads(CliRunner().invoke(app, args).stdout)
    assert not set(stst.bench.NS_KEYS) & set(plain)
    out = CliRunner().invoke(app, [*args, "--ns"])
    assert out.exit_code == 0, out.output
    data = json.loads(out.stdout)
    assert {k: data[k] for k in stst.bench.NS_KEYS} == dict.fromkeys(stst.bench.NS_KEYS, 1.0)
    assert {k: data[k] for k in stst.bench.LOOP_KEYS} == dict.fromkeys(stst.bench.LOOP_KEYS, 2.0)
    assert {k: data[k] for k in stst.bench.MONITOR_KEYS} == dict.fromkeys(stst.bench.MONITOR_KEYS, 3.0)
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


def test_large_frame_step_is_the_median_of_the_scripted_steps(monkeypatch):
    # Reference: the script, in units u = 2⁻²⁰ s: steps of 4, 1, 2, 6, 9, 7 u. With min_steps = 3
    # and seconds = 10 u the loop stops after the 4th step (3 steps: 7 u < 10 u, 4 steps: 13 u ≥ 10 u);
    # the median of 4, 1, 2, 6 u is 3 u = 3 · 2⁻²⁰ · 1e6 µs (stopping after 3 would give 2 u,
    # after 5 steps 4 u). rel 1e-12: the one rounding of the conversion to µs.
    pytest.importorskip("numba", reason="the compiled CDM step needs numba")
    import stst.bench

    u = 2.0**-20
    clock = _script(monkeypatch, [4 * u, 1 * u, 2 * u, 6 * u, 9 * u, 7 * u])
    step_us = stst.bench._large_frame_step_us(10, min_steps=3, seconds=10 * u)
    assert clock.reads == 8
    assert step_us == pytest.approx(3 * u * 1e6, rel=1e-12)


def test_opensees_comparison_says_why_it_cannot_run(monkeypatch, tmp_path):
    pytest.importorskip("numba", reason="the compiled CDM needs numba")
    import stst.bench

    monkeypatch.setenv("STST_SHARED", str(tmp_path))
    result = stst.bench._opensees_comparison(repeat=1)
    assert "ns_time_ratio_vs_opensees" not in result and "not found" in result["ns_note"]


def test_loop_benchmarks_report_the_scripted_fastest_runs(monkeypatch):
    # Reference: the script, in the order loop_benchmarks times its runs (the warm-up runs that
    # compile the kernels are not timed): shallow-water loop 0.5, 0.25, 0.75 s → fastest
    # 0.25 s; compiled loop 0.0625, 0.03125, 0.125 s → fastest 0.03125 s; Python reference loop
    # timed once, 1 s. With 0.5 s simulated, by hand: shallow-water factor 0.5/0.25 = 2,
    # compiled factor 0.5/0.03125 = 16, speed-up 1/0.03125 = 32 (exact: binary fractions).
    pytest.importorskip("numba")
    import stst.bench

    monkeypatch.setattr(stst.bench, "LOOP_SECONDS", 0.5)  # the arithmetic and the runs, not the speed
    clock = _script(monkeypatch, [0.5, 0.25, 0.75, 0.0625, 0.03125, 0.125, 1.0])
    result = stst.bench.loop_benchmarks(repeat=3)
    assert clock.reads == 14
    assert set(stst.bench.LOOP_KEYS) <= result.keys() and result["loop_note"] is None
    assert {
        k: result[k]
        for k in (
            "loop_seconds_shallow_water",
            "realtime_factor_shallow_water",
            "loop_seconds_compiled",
            "realtime_factor",
            "loop_seconds_reference",
            "speedup_vs_reference",
        )
    } == {
        "loop_seconds_shallow_water": 0.25,
        "realtime_factor_shallow_water": 2.0,
        "loop_seconds_compiled": 0.03125,
        "realtime_factor": 16.0,
        "loop_seconds_reference": 1.0,
        "speedup_vs_reference": 32.0,
    }
    # Correctness, not timing: the compiled and the Python loop ran the same test (the issue's
    # tolerance 1e-12 relative to each signal's peak; here it is 0)
    assert result["fast_vs_reference_max_rel_diff"] <= 1e-12
