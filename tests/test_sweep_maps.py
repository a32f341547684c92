"""Sweep maps, Sobol' indices, the design report and design questions (issue 13, items 2 and 3)."""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pandas as pd
import pytest
from scipy.stats import norm

pytest.importorskip("dask.distributed")
pytest.importorskip("pyarrow")

from stst.errors import ParameterError  # noqa: E402
from stst.sweep import read_results, run_sweep, sweep_from_dict  # noqa: E402
from stst.sweep.maps import growth_rate, map_surface, outcomes, stability_map_figure  # noqa: E402
from stst.sweep.question import answer_question  # noqa: E402
from stst.sweep.sobol import sobol_indices, sobol_table  # noqa: E402
from stst.sweep.spec import Question, apply_parameters  # noqa: E402

DT = 1 / 2048
# the paper's STST (TVCM-VPF, Table 1, 4 linear tanks × 6 on the measurement table) on the paper's plant
PAPER = {
    "test": {"kind": "stst", "dt_s": DT, "fs_hz": 2048.0, "duration_s": 1.0},
    "structure": {"preset": "paper-frame"},
    "specimen": {"model": "linear-tld", "n_modes": 4, "units_on_table": 4, "force_scale": 6.0, "measurement_table": True},
    "table": {"kind": "custom", "kv_mm_s_v": 34.0344, "omega0_rad_s": 429.668, "xi0": 0.0421599},
    "controller": {"kind": "tvc", "gains": "table1"},
    "motion": {"synthetic": True},
}  # fmt: skip
FAST = {
    "test": {"dt_s": 1 / 256, "duration_s": 0.25},
    "structure": {"preset": "paper-frame"},
    "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    "table": {"kind": "ideal"},
    "motion": {"synthetic": True},
}
U = {"uniform": {"low": 0.0, "high": 1.0}}


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c.scheduler_address


def _linked(page: Path) -> list[Path]:
    html = page.read_text(encoding="utf-8")
    return [page.parent / unquote(h) for h in re.findall(r'(?:href|src)="([^"#]+)"', html)]


def _envelope_rate(x: np.ndarray, dt: float, start: float, end: float, window: float = 2.0) -> float:
    """Slope of ln(max |x|) over consecutive windows of ``window`` s in [start, end): the growth rate [1/s]."""
    n = int(round(window / dt))
    k = np.arange(int(round(start / dt)), int(round(end / dt)) - n + 1, n)
    peaks = np.array([np.abs(x[i : i + n]).max() for i in k])
    return float(np.polyfit((k + n / 2) * dt, np.log(peaks), 1)[0])


def test_the_stability_map_agrees_with_simulated_runs_on_both_sides_of_its_boundary(cluster, tmp_path):
    # too much delay compensation destabilises the paper's loop (its second mode, 7.4 Hz, grows); the
    # table's damping ratio moves the boundary: a 3 × 3 map of lead × ξ0 that the boundary ρ = 1 crosses
    spec = sweep_from_dict(
        {
            "sweep": {"simulate": False},
            "base": PAPER,
            "parameters": {
                "test.lead_s": {"grid": {"start": 0.008, "stop": 0.010, "num": 3}},
                "table.xi0": {"list": [0.02, 0.042, 0.08]},
            },
        }
    )
    run_sweep(spec, tmp_path / "sweep", scheduler=cluster)
    table = read_results(tmp_path / "sweep")
    assert set(table["status"]) == {"built"}
    surface = map_surface(table["test.lead_s"], table["table.xi0"], growth_rate(table, DT))
    assert surface.kind == "grid" and surface.crosses()
    sign = np.sign(surface.z)
    across = np.zeros(sign.shape, dtype=bool)  # a neighbour on the other side of the boundary
    across[:, :-1] |= sign[:, :-1] != sign[:, 1:]
    across[:, 1:] |= sign[:, :-1] != sign[:, 1:]
    across[:-1, :] |= sign[:-1, :] != sign[1:, :]
    across[1:, :] |= sign[:-1, :] != sign[1:, :]
    cells = list(zip(*np.nonzero(across), strict=True))
    assert {sign[c] for c in cells} == {-1.0, 1.0}  # both sides

    # the free vibration after a 20 ms pulse of ground acceleration, simulated by the loop for 150 s
    t = np.arange(0.0, 151.0, 0.002)
    np.savetxt(
        tmp_path / "pulse.txt", np.column_stack([t, np.where(t < 0.02, np.sin(np.pi * t / 0.02), 0.0)])
    )
    base = apply_parameters(
        spec.base,
        {
            "test.duration_s": 150.0,
            "motion": {
                "file": str(tmp_path / "pulse.txt"),
                "units": "m/s2",
                "baseline": "none",
                "pga_m_s2": 0.1,
            },
        },
    )
    from stst.config import build, config_from_dict

    for i, j in cells:
        values = {"test.lead_s": float(surface.x[j]), "table.xi0": float(surface.y[i])}
        with warnings.catch_warnings():
            warnings.simplefilter(
                "ignore"
            )  # a growing run leaves the small-amplitude range of the tank model
            result = build(config_from_dict(apply_parameters(base, values), check_build=False)).run()
        slow = result["slow"]
        simulated = _envelope_rate(slow["interface_force"], slow.dt, 100.0, 150.0)
        mapped = surface.z[i, j]
        assert np.sign(simulated) == np.sign(mapped), (values, mapped, simulated)
        assert simulated == pytest.approx(mapped, rel=0.25, abs=0.003), values
    fig = stability_map_figure(table, "test.lead_s", "table.xi0", dt_s=DT)
    assert "no boundary" not in fig.axes[0].get_title()


def test_a_scattered_map_is_the_triangulation_of_its_points():
    import matplotlib.tri as mtri

    rng = np.random.default_rng(1)
    x, y = 0.008 + 0.002 * rng.random(200), 300 + 300 * rng.random(200)  # axes 5 orders of magnitude apart
    z = (x - 0.009) * 1e3 + (y - 450) / 150
    surface = map_surface(x, y, z)
    assert surface.kind == "scattered" and surface.crosses()
    interpolate = mtri.LinearTriInterpolator(
        mtri.Triangulation(surface.x, surface.y, surface.triangles), surface.z
    )
    px, py = 0.0085 + 0.001 * rng.random(50), 375 + 150 * rng.random(50)
    np.testing.assert_allclose(interpolate(px, py), (px - 0.009) * 1e3 + (py - 450) / 150, atol=1e-9)


def test_outcomes_split_refused_from_failed_runs():
    table = pd.DataFrame(
        {
            "status": ["ok", "failed", "failed", "diverged", "built"],
            "error": [None, "StabilityError: controller.gains: …", "RuntimeError: x", None, None],
        }
    )
    assert outcomes(table).tolist() == ["ok", "refused", "failed", "diverged", "built"]


def _ishigami(x1, x2, x3, a=7.0, b=0.1):
    return np.sin(x1) + a * np.sin(x2) ** 2 + b * x3**4 * np.sin(x1)


ISHIGAMI_S1 = [0.3139, 0.4424, 0.0]
ISHIGAMI_ST = [0.5576, 0.4424, 0.2437]


def _ishigami_sweep(n: int, seed: int = 0):
    pi = {"uniform": {"low": -np.pi, "high": np.pi}}
    spec = sweep_from_dict(
        {
            "sweep": {"runs": n * 8, "sampling": "saltelli", "seed": seed},
            "base": {},
            "parameters": {"x1": pi, "x2": pi, "x3": pi},
        },
        check=False,
    )
    x = pd.DataFrame(spec.parameters_of(range(spec.runs)))
    return spec, _ishigami(x["x1"].to_numpy(), x["x2"].to_numpy(), x["x3"].to_numpy())


def test_sobol_indices_of_the_ishigami_function_match_the_closed_form():
    # closed form for a = 7, b = 0.1 (Ishigami & Homma 1990); 4096 Saltelli blocks (32,768 runs): each
    # estimate within its own 95 % bootstrap half-width of the exact value, and within 0.02
    spec, y = _ishigami_sweep(4096)
    found = sobol_indices(y, 3, seed=0)
    for key, exact in (("S1", ISHIGAMI_S1), ("ST", ISHIGAMI_ST)):
        error = np.abs(found[key] - exact)
        assert (error <= found[f"{key}_conf"]).all() and (error < 0.02).all(), (key, found[key])
    # S13 = ST1 − S1 = 0.2437, the only interaction
    assert found["S2"][0, 2] == pytest.approx(0.2437, abs=0.03)
    assert abs(found["S2"][0, 1]) < 0.03 and abs(found["S2"][1, 2]) < 0.03
    table = pd.DataFrame({"run": range(spec.runs), "m": y})
    rows = sobol_table(table, spec, "m")
    assert [r["parameter"] for r in rows] == ["x1", "x2", "x3"]
    assert [r["S1"] for r in rows] == pytest.approx(found["S1"].tolist())


def test_the_saltelli_design_and_indices_are_salibs():
    pytest.importorskip("SALib")  # in the test extra
    from SALib.analyze import sobol as analyze
    from SALib.sample import sobol as sample

    spec, y = _ishigami_sweep(256, seed=5)
    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[0.0, 1.0]] * 3}
    theirs = sample.sample(problem, 256, seed=np.random.default_rng(5))
    np.testing.assert_allclose(spec.unit_samples(range(spec.runs)), theirs, rtol=0, atol=0)
    mine, ref = sobol_indices(y, 3), analyze.analyze(problem, y, seed=1)
    for key in ("S1", "ST", "S2"):
        np.testing.assert_allclose(mine[key], ref[key], rtol=0, atol=1e-12)


def test_a_crossed_design_gives_every_grid_point_the_same_samples():
    spec = sweep_from_dict(
        {"sweep": {"runs": 3 * 12, "crossed": True, "sampling": "saltelli"}, "base": {},
         "parameters": {"g": {"list": [1, 2, 3]}, "u": U, "v": U}},
        check=False,
    )  # fmt: skip
    rows = pd.DataFrame(spec.parameters_of(range(spec.runs)))
    per_point = [rows[rows["g"] == g][["u", "v"]].to_numpy() for g in (1, 2, 3)]
    assert all(np.array_equal(per_point[0], p) for p in per_point[1:])
    np.testing.assert_array_equal(per_point[0], spec.unit_samples(range(12)))  # U(0, 1): the unit samples
    assert spec.n_samples == 12 and spec.grid_size == 3


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"sweep": {"runs": 10, "sampling": "saltelli"}, "parameters": {"u": U}},
         "sweep.runs: expected N·(2D + 2) = N·4 runs for sampling 'saltelli' with D = 1 distributions, got 10"),
        ({"sweep": {"runs": 8, "sampling": "saltelli"}, "parameters": {"u": U, "g": {"list": [1, 2]}}},
         "sweep.crossed: expected true with sampling = 'saltelli' and grid or list parameters (each grid point takes the whole design), got False"),
        ({"sweep": {"sampling": "saltelli"}, "parameters": {"g": {"list": [1, 2]}}},
         "sweep.sampling: expected 'saltelli' with at least one distribution, got 'saltelli'"),
        ({"sweep": {"runs": 5, "crossed": True}, "parameters": {"u": U, "g": {"list": [1, 2]}}},
         "sweep.runs: expected a multiple of the 2 grid points (crossed = true), got 5"),
        ({"sweep": {"simulate": "no"}, "parameters": {"g": {"list": [1, 2]}}},
         "sweep.simulate: expected true or false, got 'no'"),
        ({"parameters": {"g": {"list": [1, 2]}}, "report": {"map": ["g", "g"]}},
         "report.map: expected two different parameters of the sweep [x, y], got ['g', 'g']"),
        ({"parameters": {"g": {"list": [1, 2]}, "s": {"list": ["a", "b"]}}, "report": {"map": ["g", "s"]}},
         "report.map: expected a numeric parameter of the sweep ('g'), got 's'"),
        ({"parameters": {"g": {"list": [1, 2]}}, "report": {"metric": "nrmse"}},
         "report.metric: expected one of 'duration_s', 'motion_pga_m_s2', 'peak_interface_d_m', 'peak_interface_abs_a_m_s2', 'peak_table_displacement_m', 'peak_table_a_m_s2', 'tracking_d_amplitude_deviation_pct', 'tracking_d_correlation_pct', 'tracking_d_nrmse_pct', 'tracking_a_amplitude_deviation_pct', 'tracking_a_correlation_pct', 'tracking_a_nrmse_pct', 'spectral_radius', 'growth_rate_per_s', got 'nrmse'"),
        ({"parameters": {"g": {"list": [1, 2]}}, "report": {"sobol": True}},
         "report.sobol: expected false unless sweep.sampling = 'saltelli', got True"),
        ({"parameters": {"g": {"list": [1, 2]}}, "question": {"kind": "largest", "parameter": "g"}},
         "question.kind: expected one of 'largest_stable', 'smallest_stable', got 'largest'"),
        ({"sweep": {"runs": 2}, "parameters": {"g": {"list": [1, 2]}, "u": U}, "question": {"kind": "largest_stable", "parameter": "u"}},
         "question.parameter: expected a numeric grid or list parameter of the sweep ('g'), got 'u'"),
        ({"parameters": {"g": {"list": [1, 2]}}, "question": {"kind": "largest_stable", "parameter": "g", "probability": 95}},
         "question.probability: expected a probability in (0, 1], got 95.0"),
        ({"parameters": {"g": {"list": [1, 2]}}, "question": {"kind": "largest_stable", "parameter": "g", "p": 0.9}},
         "question.p: expected one of 'kind', 'parameter', 'probability', got an unknown key"),
    ],
)  # fmt: skip
def test_bad_design_keys_are_refused_by_name(data, message):
    with pytest.raises(ParameterError) as err:
        sweep_from_dict({"base": {}, **data}, check=False)
    assert str(err.value) == message


def _cdm_radius(omega: float, dt: float, zeta: float = 0.02) -> float:
    """ρ of the central difference method's one-step map on a damped oscillator (stable iff ω·Δt < 2)."""
    from stst.integrators import cdm_coefficients

    a_inv, b, d = cdm_coefficients(np.eye(1), np.array([[2 * zeta * omega]]), np.array([[omega**2]]), dt)
    step = np.array([[-(a_inv @ b)[0, 0], -(a_inv @ d)[0, 0]], [1.0, 0.0]])
    return float(np.max(np.abs(np.linalg.eigvals(step))))


def test_the_design_question_finds_the_largest_stable_step_of_the_central_difference_method():
    # explicit CDM on an oscillator of uncertain ω (lognormal, median 50 rad/s, σ = 0.2) is stable iff
    # ω·Δt < 2: a Δt is stable with probability P(ω < 2/Δt), and the largest Δt stable with 95 %
    # probability is 2/ω_95, ω_95 = 50·exp(0.2·z_0.95) = 69.5 rad/s: 28.8 ms
    spec = sweep_from_dict(
        {
            "sweep": {"runs": 9 * 1024, "crossed": True, "sampling": "sobol", "simulate": False},
            "base": {},
            "parameters": {
                "test.dt_s": {"grid": {"start": 0.020, "stop": 0.036, "num": 9}},
                "structure.omega": {"lognormal": {"median": 50.0, "sigma": 0.2}},
            },
            "question": {"kind": "largest_stable", "parameter": "test.dt_s", "probability": 0.95},
        },
        check=False,
    )
    table = pd.DataFrame(spec.parameters_of(range(spec.runs)))
    table["status"], table["error"] = "built", None
    table["spectral_radius"] = [
        _cdm_radius(w, dt) for w, dt in zip(table["structure.omega"], table["test.dt_s"], strict=True)
    ]
    answer = answer_question(table, spec.question)
    limit = 2 / (50.0 * np.exp(0.2 * norm.ppf(0.95)))
    assert limit == pytest.approx(0.02879, abs=1e-5)
    assert answer["answer"] == pytest.approx(0.028)  # the largest candidate below 2/ω_95
    assert answer["contiguous"] and not answer["at_end"]
    for c in answer["candidates"]:
        exact = norm.cdf(np.log(2 / c["value"] / 50.0) / 0.2)
        assert c["fraction"] == pytest.approx(exact, abs=0.01) and c["runs"] == 1024
        assert c["ci_low"] <= c["fraction"] <= c["ci_high"]
    assert "is 0.028: " in answer["text"] and "the next candidate, 0.03," in answer["text"]


def test_the_smallest_stable_value_and_a_question_without_an_answer():
    u = np.linspace(0.0, 1.0, 200, endpoint=False) + 0.0025
    c = np.repeat([0.5, 0.9, 0.96, 0.99], u.size)
    table = pd.DataFrame(
        {"c": c, "status": "built", "error": None, "spectral_radius": 1.0 + np.tile(u, 4) - c}
    )
    answer = answer_question(table, Question("smallest_stable", "c", 0.95))  # stable iff u < c
    assert answer["answer"] == 0.96 and [x["fraction"] for x in answer["candidates"]] == [
        0.5,
        0.9,
        0.96,
        0.99,
    ]
    none = answer_question(table, Question("smallest_stable", "c", 0.999))
    assert none["answer"] is None and none["text"].startswith(
        "No candidate c is stable with probability ≥ 99.9 %"
    )
    table.loc[3, "spectral_radius"] = None
    with pytest.raises(
        ParameterError, match=r"^question: expected runs with a spectral radius .* got 1 of 800 runs"
    ):
        answer_question(table, Question("smallest_stable", "c", 0.95))


def test_one_command_answers_the_paper_lead_question_and_writes_the_report(cluster, tmp_path):
    from typer.testing import CliRunner

    from stst.cli import app

    sweep = tmp_path / "design.toml"
    sweep.write_text(
        """
[sweep]
runs = 32
crossed = true
sampling = "sobol"
simulate = false
[parameters]
"test.lead_s" = { list = [0.006, 0.008, 0.010, 0.012] }
"table.omega0_rad_s" = { lognormal = { median = 429.668, sigma = 0.179 } }
"table.xi0" = { lognormal = { median = 0.0421599, sigma = 0.182 } }
[question]
kind = "largest_stable"
parameter = "test.lead_s"
[report]
map = ["test.lead_s", "table.omega0_rad_s"]
"""
        + "".join(
            f"[base.{name}]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in section.items())
            for name, section in PAPER.items()
        )
    )
    out = tmp_path / "out"
    args = ["sweep", str(sweep), "--out", str(out), "--scheduler", cluster, "--report", "--json"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    answer = data["answer"]
    assert answer["answer"] == 0.008 and [c["fraction"] for c in answer["candidates"]] == [1.0, 1.0, 0.0, 0.0]
    page = Path(data["report"])
    assert page == out / "report.html"
    linked = _linked(page)
    assert {p.name for p in linked} == {"stability_map.png", "question.png", "results.parquet", "sweep.json"}
    assert all(p.is_file() for p in linked)
    html = page.read_text(encoding="utf-8")
    assert "The largest test.lead_s stable with probability ≥ 95 % is 0.008" in html
    assert "No accuracy map" in html  # not simulated
    # again on the finished folder: nothing runs, no cluster, the same answer
    again = CliRunner().invoke(app, ["sweep", str(sweep), "--out", str(out)])
    assert again.exit_code == 0, again.output
    assert "32 resumed" in again.stdout and "no cluster" in again.stdout and "is 0.008" in again.stdout


def test_the_report_of_a_saltelli_sweep_has_the_maps_and_the_sobol_indices(cluster, tmp_path):
    from stst.sweep.report import write_report

    spec = sweep_from_dict(
        {
            "sweep": {"runs": 16 * 6, "sampling": "saltelli", "batch_size": 48},
            "base": FAST,
            "parameters": {
                "specimen.mass_kg": {"uniform": {"low": 2.0, "high": 10.0}},
                "motion.pga_m_s2": {"uniform": {"low": 0.1, "high": 0.5}},
            },
            "report": {"metric": "peak_interface_d_m"},
        }
    )
    assert spec.report.sobol and spec.report.map == ("specimen.mass_kg", "motion.pga_m_s2")
    run_sweep(spec, tmp_path, scheduler=cluster)
    written = write_report(spec, tmp_path)
    names = ["stability_map.png", "accuracy_map.png", "sobol_indices.png", "report.html"]
    assert [p.name for p in written["files"]] == names  # a rigid mass has a one-step map: a stability map too
    assert all(p.is_file() for p in _linked(written["report"]))
    html = written["report"].read_text(encoding="utf-8")
    assert "Sobol&#x27; indices of peak_interface_d_m" in html and "No stability map" not in html
    rows = sobol_table(read_results(tmp_path), spec, "peak_interface_d_m")
    # the peak displacement scales with the PGA: it carries nearly all the variance
    by = {r["parameter"]: r for r in rows}
    assert by["motion.pga_m_s2"]["ST"] > 0.8 and by["specimen.mass_kg"]["ST"] < 0.2
    assert by["motion.pga_m_s2"]["blocks"] == 16


def test_the_design_example_is_a_valid_crossed_stability_question():
    # examples/sweep_design_lead.toml (docs/sweep.md: the worked example)
    from stst.sweep.spec import load_sweep

    spec = load_sweep(Path(__file__).resolve().parents[1] / "examples" / "sweep_design_lead.toml")
    assert spec.runs == 16 * 512 and spec.crossed and not spec.simulate and spec.sampling == "sobol"
    assert spec.question == Question("largest_stable", "test.lead_s", 0.95)
    assert spec.report.map == ("test.lead_s", "table.xi0")
    (leads,) = [p.values for p in spec.parameters if p.path == "test.lead_s"]
    assert leads[0] == pytest.approx(0.0075) and leads[-1] == pytest.approx(0.009) and len(leads) == 16
