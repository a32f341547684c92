"""``stst stability``: the growth rates it prints are those of the simulated test they describe."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from stst.cli import app
from stst.control import TABLE1_GAINS, make_controller
from stst.hybrid import HybridTest
from stst.ideal_table import IdealTable
from stst.motions import GroundMotion, integrate
from stst.specimens import LinearTLD, Replicated, paper_tank
from stst.structure import paper_frame
from stst.table import paper_table

FS = 2048.0  # the CLI's Δt = 1/fs


def cli_growth_rate(*options, png=None):
    """The one cell of ``stst stability ... --json`` for one latency and one damping ratio [1/s]."""
    args = ["stability", *options, "--json"] + ([] if png is None else ["--png", str(png)])
    out = CliRunner().invoke(app, args)
    assert out.exit_code == 0, out.output
    data = json.loads(out.stdout)
    assert np.shape(data["growth_rate_per_s"]) == (1, 1)
    return data["growth_rate_per_s"][0][0]


def simulated_roof(
    table, controller, zeta, *, latency=0, profile="quadratic", lead=0.0, seconds=4.0, pulse_s=0.1, dt=1 / FS
):
    """The roof's free vibration in the reference loop (engine='python') after one sine cycle of ground pulse.

    The CLI's test: the paper's frame, 24 linear tanks of 5 modes at damping ratio ``zeta``. A small
    pulse (0.01 m/s²) keeps the tanks linear; a servo ``table`` is passed with its interlock off.
    """
    acc = np.zeros(int(round(seconds * FS)) + 1)
    k = int(round(pulse_s * FS))
    acc[:k] = 0.01 * np.sin(np.arange(k) * 2 * np.pi / k)
    tld = Replicated(LinearTLD(paper_tank(), n_modes=5, damping_ratios=zeta), 24)
    test = HybridTest(
        paper_frame(),
        tld,
        table,
        controller,
        dt=dt,
        profile=profile,
        latency_samples=latency,
        lead_s=lead,
        allow_unstable=True,
        engine="python",
    )
    return test.run(integrate(GroundMotion(acc, 1 / FS), baseline="none"))["slow"]["d_roof"]


def least_damped_rate(d, n_pairs, start_s=1.5, step=32, dt=1 / FS):
    """Growth rate [1/s] of the slowest-decaying component of a free response, and the fit's residual.

    Linear prediction (Prony), as in tests/test_stability.py: the tail of a sum of ``n_pairs``
    damped oscillations, sampled every ``step`` samples, obeys x[k] = Σ_{i=1..2n} c_i x[k-i]; the
    largest root z of the predictor's polynomial gives ln|z|·FS/step.
    """
    x = d[int(round(start_s / dt)) :: step]
    p = 2 * n_pairs
    past = np.column_stack([x[p - i - 1 : x.size - i - 1] for i in range(p)])
    coef, *_ = np.linalg.lstsq(past, x[p:], rcond=None)
    residual = np.linalg.norm(past @ coef - x[p:]) / np.linalg.norm(x[p:])
    return np.log(np.max(np.abs(np.roots(np.concatenate([[1.0], -coef]))))) / (dt * step), residual


def test_json_growth_rate_matches_the_simulated_test(tmp_path):
    # Ideal table 24 samples late, cubic targets, sloshing damping 2 %: the CLI says the test is
    # stable, -0.0890 1/s (clearly: 0.089 1/s below ρ = 1). Reference: the simulated test itself,
    # whose free response after a ground pulse is fitted over 1.5-4 s by its 8 lightly damped modes
    # (3 storeys, 5 sloshing modes). Tolerance 1e-4 1/s: the fit finds the rate to about 3e-7 1/s
    # (residual round-off, asserted; the map's next eigenvalues decay at 130 1/s), while one sample of
    # latency more or less moves it by 0.0066 1/s and quadratic targets by 0.0067 1/s.
    png = tmp_path / "map.png"
    rate = cli_growth_rate(
        "--table", "ideal", "--latency", "24", "--damping", "0.02", "--profile", "cubic", png=png
    )
    assert png.is_file() and png.stat().st_size > 0
    assert rate < -0.05
    d = simulated_roof(IdealTable(FS), None, 0.02, latency=24, profile="cubic")
    sim_rate, residual = least_damped_rate(d, n_pairs=8)
    assert residual < 1e-8
    assert rate == pytest.approx(sim_rate, abs=1e-4)


@pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")  # the run grows 2-fold a sample
def test_json_growth_rate_of_a_diverging_test_matches_the_simulated_test():
    # TVCM-VPF table, cubic targets led 30 ms: the jerk extrapolated so far ahead makes a mode at
    # the Nyquist rate that doubles every sample; the CLI's number is about +1441 1/s. Reference: the
    # simulated test (interlock off); its roof displacement's envelope ratio over 30-80 ms, when that
    # mode is e^43 above every other, is its growth rate to round-off: tolerance 1e-6 relative
    # (measured 1e-10).
    rate = cli_growth_rate(
        "--table", "tvcm-vpf", "--latency", "0", "--damping", "0.02", "--lead", "0.03", "--profile", "cubic"
    )
    assert rate > 1000
    ctrl = make_controller(TABLE1_GAINS, FS)
    d = simulated_roof(
        paper_table(limits=None), ctrl, 0.02, profile="cubic", lead=0.03, seconds=0.08, pulse_s=0.01
    )
    k1, k2 = int(0.03 * FS), int(0.08 * FS)
    assert rate == pytest.approx(np.log(abs(d[k2] / d[k1])) * FS / (k2 - k1), rel=1e-6)


def test_a_coarser_integration_step_matches_the_simulated_test():
    # Δt = 8/fs = 1/256 s on the TVCM-VPF table, 4 samples late, sloshing damping 2 %: stable, about
    # -0.113 1/s. Reference: the simulated test at that Δt (interlock off), its free response fitted
    # over 1.5-4 s (8 mode pairs, every 4th step): tolerance 1e-4 1/s, where one sample of latency
    # moves the rate by some 0.007 1/s
    rate = cli_growth_rate(
        "--table", "tvcm-vpf", "--latency", "4", "--damping", "0.02", "--dt-s", "0.00390625"
    )
    assert rate < -0.05
    ctrl = make_controller(TABLE1_GAINS, FS)
    d = simulated_roof(paper_table(limits=None), ctrl, 0.02, latency=4, dt=1 / 256)
    sim_rate, residual = least_damped_rate(d, n_pairs=8, step=4, dt=1 / 256)
    assert residual < 1e-8
    assert rate == pytest.approx(sim_rate, abs=1e-4)


def test_unknown_table_is_refused():
    out = CliRunner().invoke(app, ["stability", "--table", "magic"])
    assert out.exit_code == 2 and "table: expected one of 'ideal', 'pid', 'pid-vff', 'tvcm-vpf'" in out.output
