"""Stability of the whole hybrid loop: the one-step map against the loop it describes."""

import numpy as np
import pytest

from stst.control import PAPER_PID_GAINS, TABLE1_GAINS, make_controller, spectral_radius
from stst.errors import ParameterError
from stst.hybrid import HybridTest
from stst.motions import GroundMotion, integrate
from stst.specimens import LinearTLD, Replicated, paper_tank
from stst.stability import loop_matrix, stability_map
from stst.structure import paper_frame
from stst.table import paper_table

FS = 2048.0


def tank(zeta=None):
    return LinearTLD(paper_tank(), n_modes=3, damping_ratios=zeta)


def simulated_growth_rate(table, controller, seconds=12.0):
    # free response of the real loop after a short ground pulse: RMS of the roof in two late windows
    acc = np.zeros(int(seconds * FS))
    acc[:200] = np.sin(np.arange(200) * 2 * np.pi / 200)
    ground = integrate(GroundMotion(acc, 1 / FS), baseline="none")
    test = HybridTest(
        paper_frame(), Replicated(tank(), 24), table, controller, dt=1 / FS, allow_unstable=True
    )
    d = test.run(ground)["slow"]["d_roof"]
    t = np.arange(d.size) / FS
    early, late = (t > 4) & (t < 6), (t > 10) & (t < 12)
    return np.log(np.sqrt(np.mean(d[late] ** 2) / np.mean(d[early] ** 2))) / 6.0


@pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")  # the unstable run grows large
def test_pid_loop_growth_rate_matches_the_simulated_test():
    # Independent reference: HybridTest itself. With the sine-calibrated PID the coupled test is
    # unstable with one dominant mode, so the late free response grows at ln(ρ)·fs; the window
    # estimate is exact for a single mode up to the other modes' residue (< 2 % here).
    ctrl = make_controller(PAPER_PID_GAINS, FS)
    rate = (
        np.log(
            spectral_radius(
                loop_matrix(paper_frame(), tank(), 24, 1 / FS, table=paper_table(), controller=ctrl)
            )
        )
        * FS
    )
    assert rate > 0.3
    # the interlock would stop the growing test: switched off to watch the linear loop grow
    assert simulated_growth_rate(
        paper_table(limits=None), make_controller(PAPER_PID_GAINS, FS)
    ) == pytest.approx(rate, rel=0.02)


def test_the_map_says_where_the_paper_tests_can_run():
    frame, tvc = paper_frame(), make_controller(TABLE1_GAINS, FS)
    radius = lambda **kw: spectral_radius(loop_matrix(frame, kw.pop("tld", tank()), 24, 1 / FS, **kw))  # noqa: E731
    assert radius() < 1  # ideal table: the partitioned algorithm alone is stable
    assert radius(table=paper_table(), controller=tvc) > 1  # TVCM-VPF's 7.7 ms: slowly unstable
    assert radius(table=paper_table(), controller=tvc, lead_s=0.0077) < 1  # compensated: stable
    assert radius(table=paper_table(), controller=tvc, tld=tank(0.02)) < 1  # more sloshing damping: stable
    grid = stability_map(frame, tank, 24, 1 / FS, [0, 30], [0.0056, 0.05])
    assert grid[0, 0] < 1 and grid[1, 0] > 1 and grid[1, 1] < grid[1, 0]


def test_bad_input():
    with pytest.raises(ParameterError, match="lead_s"):
        loop_matrix(paper_frame(), tank(), 24, 1 / FS, lead_s=0.01)
    with pytest.raises(ParameterError, match="dt: expected 1/fs"):
        loop_matrix(
            paper_frame(),
            tank(),
            24,
            2 / FS,
            table=paper_table(),
            controller=make_controller(TABLE1_GAINS, FS),
        )
    with pytest.raises(ParameterError, match="profile"):
        loop_matrix(paper_frame(), tank(), 24, 1 / FS, profile="linear")
    with pytest.raises(ParameterError, match="table"):
        loop_matrix(
            paper_frame(),
            tank(),
            24,
            1 / FS,
            table=paper_table(table_mass_kg=5000.0),
            controller=make_controller(TABLE1_GAINS, FS),
        )
