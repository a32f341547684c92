"""Best 4 Hz TVCM-VPF correlation over all plants of Eq. 10 (the claim of a Table 2 xfail).

``tests/test_sine_tests.py::test_tvc_correlation_at_4hz_of_the_issue`` is an expected
failure: with Table 1's gains *unchanged*, no plant W0 = Kv/(s(s²/ω0² + 2ξ0 s/ω0 + 1))
gives Table 2's 99.21 % correlation at 4 Hz while keeping the 2 Hz delay near the
paper's 7.53 ms. This script computes the best that any plant can do.

Quantity maximised: ``correlation_pct`` of the 4 Hz TVCM-VPF row of
:func:`stst.experiments.sine.run_sine_tests`, i.e. 100·Pearson(r, y) of a steady
2 mm sine, which equals 100·cos(ω τ) with τ the phase delay of the sampled loop
(:func:`stst.control.discrete_closed_loop` + :func:`stst.control.sine_response`, the
model the simulation is tested against to 0.05 ms). Fitted: Kv, ω0, ξ0 at
fs = 2048 Hz, with scipy.optimize.differential_evolution (global) polished by SLSQP.

Constraints (the issue tolerances of the other TVCM-VPF checks in the same file):

* the sampled loop is stable (spectral radius < 1);
* the 2 Hz delay is 7.53 ± 2 ms;
* the amplitude deviation is ≤ 2 % and the correlation ≥ 99 % at 0.5, 1 and 2 Hz
  (deviation also ≤ 2 % at 4 Hz).

Search box: 1 ≤ Kv < 50 (mm/s)/V (1 + Kv Kvf > 0 is needed for stability, Kvf = −0.02),
2π·1 Hz ≤ ω0 ≤ 2π·204.8 Hz (the table's 10-samples-per-period rule at 2048 Hz),
1e-4 ≤ ξ0 ≤ 1. A second search keeps only the stability and 2 Hz delay
constraints, to show what dropping the amplitude tolerance allows.
The optimum is checked by running the sine tests on it.

Run ``python benchmarks/table2_best_plant.py`` (15–25 s on one core).
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy import optimize

from stst.control import TABLE1_GAINS, TVCController, discrete_closed_loop, sine_response, spectral_radius
from stst.experiments.sine import PAPER_DELAY_2HZ_MS, run_sine_tests
from stst.table import PAPER_FS_HZ, PAPER_PLANT, PlantParameters, ShakingTable

FREQS = np.array([0.5, 1.0, 2.0, 4.0])
DELAY_TOL_MS = 2.0
MAX_DEVIATION_PCT = 2.0
MIN_CORRELATION_PCT = 99.0
KV_MAX = 1.0 / abs(TABLE1_GAINS.kvf)
OMEGA0_MAX = 2 * math.pi * PAPER_FS_HZ / 10.0
BOUNDS = [
    (1.0, KV_MAX * (1 - 1e-9)),
    (math.log(2 * math.pi), math.log(OMEGA0_MAX) - 1e-9),
    (math.log(1e-4), 0.0),
]


def plant(x) -> PlantParameters:
    kv, log_w0, log_xi = np.clip(x, [b[0] for b in BOUNDS], [b[1] for b in BOUNDS])
    return PlantParameters(float(kv), math.exp(log_w0), math.exp(log_xi))


_cache: dict[tuple, dict] = {}


def loop_metrics(x) -> dict:
    """Spectral radius, amplitude ratio, delay [ms] and correlation [%] of the sampled TVC loop."""
    key = tuple(np.round(np.asarray(x, dtype=float), 14))
    if key not in _cache:
        table = ShakingTable(plant(x), PAPER_FS_HZ)
        loop = discrete_closed_loop(table, TVCController(TABLE1_GAINS, PAPER_FS_HZ))
        ratio, delay = sine_response(loop, FREQS)
        _cache[key] = {
            "rho": spectral_radius(loop),
            "ratio": ratio,
            "delay_ms": 1e3 * delay,
            "corr_pct": 100.0 * np.cos(2 * np.pi * FREQS * delay),
        }
    return _cache[key]


def constraints(x, with_amplitude: bool) -> np.ndarray:
    """All ≥ 0 when feasible."""
    m = loop_metrics(x)
    g = [
        1.0 - 1e-9 - m["rho"],
        DELAY_TOL_MS - abs(m["delay_ms"][2] - PAPER_DELAY_2HZ_MS["tvcm-vpf"]),
    ]
    if with_amplitude:
        g += list(MAX_DEVIATION_PCT - 100 * np.abs(m["ratio"] - 1.0))
        g += list(m["corr_pct"][:3] - MIN_CORRELATION_PCT)
    return np.array(g)


def objective(x) -> float:
    return -loop_metrics(x)["corr_pct"][3]


def best_plant(with_amplitude: bool, seed: int = 1):
    """Global search (differential evolution), then an SLSQP polish from its best point."""
    nlc = optimize.NonlinearConstraint(lambda x: constraints(x, with_amplitude), 0.0, np.inf)
    de = optimize.differential_evolution(
        objective, BOUNDS, constraints=nlc, seed=seed, tol=1e-10, maxiter=200, polish=False
    )
    polished = optimize.minimize(
        objective,
        de.x,
        method="SLSQP",
        bounds=BOUNDS,
        constraints=[{"type": "ineq", "fun": lambda x: constraints(x, with_amplitude)}],
        options={"ftol": 1e-12, "maxiter": 200},
    )
    candidates = [de.x, polished.x]
    feasible = [x for x in candidates if np.all(constraints(x, with_amplitude) >= -1e-9)]
    return min(feasible, key=objective)


def describe(x) -> str:
    p, m = plant(x), loop_metrics(x)
    return (
        f"Kv = {p.kv:.4f} (mm/s)/V, omega0 = {p.omega0:.2f} rad/s, xi0 = {p.xi0:.3g}, "
        f"spectral radius {m['rho']:.9f}\n"
        f"    delay [ms] at 0.5/1/2/4 Hz: {np.array2string(m['delay_ms'], precision=2)}\n"
        f"    amplitude ratio:            {np.array2string(m['ratio'], precision=4)}"
    )


def simulated_4hz_correlation(x) -> tuple[float, float]:
    """Correlation at 4 Hz and delay at 2 Hz from the sine-test simulation itself."""
    rows = run_sine_tests(
        table=ShakingTable(plant(x), PAPER_FS_HZ), frequencies_hz=(2.0, 4.0), controllers=("tvcm-vpf",)
    )
    return rows[1].correlation_pct, rows[0].delay_ms


def main() -> None:
    start = time.perf_counter()
    ref = [PAPER_PLANT.kv, math.log(PAPER_PLANT.omega0), math.log(PAPER_PLANT.xi0)]
    print(f"calibrated plant (PAPER_PLANT): 4 Hz correlation {-objective(ref):.2f} %")
    x_all = best_plant(with_amplitude=True)
    corr_sim, delay_sim = simulated_4hz_correlation(x_all)
    print("best plant within the issue tolerances (2 Hz delay 7.53 +- 2 ms, deviation <= 2 %):")
    print("    " + describe(x_all))
    print(f"    simulated: 2 Hz delay {delay_sim:.2f} ms, 4 Hz correlation {corr_sim:.2f} %")
    x_delay = best_plant(with_amplitude=False)
    print("best plant with the 2 Hz delay tolerance only (no amplitude tolerance):")
    print("    " + describe(x_delay))
    print(f"    model: 4 Hz correlation {-objective(x_delay):.2f} %")
    print(f"BEST 4 Hz TVCM-VPF CORRELATION (issue tolerances): {corr_sim:.2f} %")
    print(f"[{time.perf_counter() - start:.1f} s]")


if __name__ == "__main__":
    main()
