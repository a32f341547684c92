"""Stability of the whole hybrid loop: the one-step map against the loop it describes."""

import numpy as np
import pytest

from stst.compensation import InverseCompensation, PolynomialExtrapolation
from stst.control import PAPER_PID_GAINS, TABLE1_GAINS, make_controller, spectral_radius
from stst.errors import ParameterError
from stst.hybrid import HybridTest
from stst.ideal_table import IdealTable
from stst.motions import GroundMotion, integrate
from stst.specimens import LinearOscillator, LinearTLD, Replicated, RigidMass, paper_tank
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


def free_response(
    table,
    controller,
    tld,
    *,
    dt=1 / FS,
    latency=0,
    profile="quadratic",
    lead=0.0,
    seconds=4.0,
    pulse_s=0.1,
    count=24,
    compensation=None,
):
    """The roof's free vibration (at 1/dt) in the reference loop (engine='python') after a ground pulse.

    The pulse is one sine cycle of 0.01 m/s², small enough to keep the tanks linear; the interlock is
    the caller's to switch off (``paper_table(limits=None)``) so that a growing test runs on.
    """
    acc = np.zeros(int(round(seconds * FS)) + 1)
    k = int(round(pulse_s * FS))
    acc[:k] = 0.01 * np.sin(np.arange(k) * 2 * np.pi / k)  # one full cycle: the ground ends at rest
    ground = integrate(GroundMotion(acc, 1 / FS), baseline="none")
    test = HybridTest(
        paper_frame(),
        Replicated(tld, count),
        table,
        controller,
        dt=dt,
        profile=profile,
        latency_samples=latency,
        lead_s=lead,
        compensation=compensation,
        allow_unstable=True,
        engine="python",
    )
    return test.run(ground)["slow"]["d_roof"]


def least_damped_mode(d, n_pairs, dt=1 / FS, start_s=1.5, every_s=1 / 64):
    """Growth rate [1/s] and frequency [Hz] of the slowest-decaying component of a free response d (at 1/dt).

    Linear prediction (Prony): a sum of ``n_pairs`` damped oscillations sampled every h = ``every_s``
    obeys x[k] = Σ_{i=1..2n} c_i x[k-i], and the roots z of z^{2n} - Σ c_i z^{2n-i} are the modes'
    e^{(σ ± iω)h}. Its error is not a beat of the second mode (as a fit to the envelope's peaks
    would have) but the residual of the prediction, returned third: it is round-off when the tail is
    exactly such a sum. Returns (σ, ω/2π, relative residual).
    """
    step = int(round(every_s / dt))
    h = step * dt
    x = d[int(round(start_s / dt)) :: step]
    p = 2 * n_pairs
    past = np.column_stack([x[p - i - 1 : x.size - i - 1] for i in range(p)])
    coef, *_ = np.linalg.lstsq(past, x[p:], rcond=None)
    residual = np.linalg.norm(past @ coef - x[p:]) / np.linalg.norm(x[p:])
    roots = np.roots(np.concatenate([[1.0], -coef]))
    z = roots[np.argmax(np.abs(roots))]
    return np.log(np.abs(z)) / h, np.abs(np.angle(z)) / h / (2 * np.pi), residual


# HybridTest/loop_matrix options of each case (servo: the TVCM-VPF table; steps: Δt in samples of
# 1/fs; sloshing damping 0.5 % unless given), and the map's ln(ρ)/Δt [1/s]. Every case is on one side
# of ρ = 1 by at least 0.08 1/s.
GROWTH_CASES = {
    # ideal table: stable without latency (-0.0530 1/s); 32 samples (15.6 ms) late it grows: +0.1346
    "ideal-late": {"latency": 32, "zeta": 0.005},
    # the same with cubic targets: their end acceleration 2a_i - a_{i-1} goes through the delay line: +0.1280
    "ideal-late-cubic": {"latency": 32, "zeta": 0.005, "profile": "cubic"},
    # ideal table, Δt = 16/fs = 1/128 s, the table following the parabola along each step: -0.0968
    "ideal-coarse": {"steps": 16, "zeta": 0.01},
    # the same along the cubic, whose acceleration ramps over the step: -0.0812
    "ideal-coarse-cubic": {"steps": 16, "zeta": 0.01, "profile": "cubic"},
    # TVCM-VPF table 8 samples late, more damped tanks: stable, -0.0866
    "servo-late": {"servo": True, "latency": 8, "zeta": 0.02},
    # the same led 20 ms along the parabola (over-compensated): +0.0969
    "servo-late-led": {"servo": True, "latency": 8, "zeta": 0.02, "lead": 0.02},
    # led 20 ms along the cubic, whose jerk term then counts: +0.1844
    "servo-late-led-cubic": {"servo": True, "latency": 8, "zeta": 0.02, "lead": 0.02, "profile": "cubic"},
    # Δt = 8/fs = 1/256 s (the real-time rehearsal's) on the TVCM-VPF table, 8 commands per step: -0.1409
    "servo-coarse": {"servo": True, "steps": 8, "zeta": 0.02},
    # the same along the cubic: -0.1405
    "servo-coarse-cubic": {"servo": True, "steps": 8, "zeta": 0.02, "profile": "cubic"},
    # and 4 samples late: -0.1132
    "servo-coarse-late": {"servo": True, "steps": 8, "latency": 4, "zeta": 0.02},
    # and led 20 ms along the parabola: +0.1500
    "servo-coarse-led": {"servo": True, "steps": 8, "zeta": 0.02, "lead": 0.02},
    # ideal table at Δt = 8/fs, 32 samples late: +0.1521
    "ideal-coarse-late": {"steps": 8, "latency": 32, "zeta": 0.005},
    # other linear units, from the form they declare (specimen_form): a 100 kg rigid mass on the
    # TVCM-VPF table, 8 samples late: -0.2681
    "servo-mass-late": {"servo": True, "latency": 8, "unit": "mass"},
    # a 100 kg oscillator on the table at 6.2 Hz (1.5e5 N/m, 200 N s/m): +0.8997
    "servo-oscillator": {"servo": True, "unit": "oscillator"},
    # FIR delay compensation on the late command, from the weights the block declares: the TVCM-VPF
    # table 8 samples late, compensated 7.7 ms by the order-2 polynomial: -0.1186
    "servo-late-polynomial": {"servo": True, "latency": 8, "zeta": 0.02, "compensation": "polynomial"},
    # and by the inverse compensation: -0.1523
    "servo-late-inverse": {"servo": True, "latency": 8, "zeta": 0.02, "compensation": "inverse"},
}

COMPENSATIONS = {  # blocks at 1/fs, delay 7.7 ms (the table's at 2 Hz)
    "polynomial": lambda: PolynomialExtrapolation(1 / FS, 0.0077, order=2),
    "inverse": lambda: InverseCompensation(1 / FS, 0.0077),
}

UNITS = {  # a unit of its own instead of the tanks, fed back once, and its lightly damped mode pairs
    "mass": (lambda: RigidMass(100.0), 1, 3),
    "oscillator": (lambda: LinearOscillator(100.0, 1.5e5, 200.0), 1, 4),
}


@pytest.mark.parametrize("case", GROWTH_CASES)
def test_latency_and_cubic_targets_growth_rate_matches_the_simulated_test(case):
    # Independent reference: HybridTest's Python loop run with the same frame, 24 linear tanks, table,
    # controller, Δt, latency, profile and lead, free after a 0.1 s ground pulse. Its least-damped
    # component (Prony fit over 1.5-4 s to the 6 lightly damped mode pairs of 3 storeys and 3 sloshing
    # modes) must grow at ln(ρ)/Δt of the map's spectral radius. Every case is on one side of ρ = 1 by
    # at least 0.08 1/s, 800 times the tolerance. Tolerance 1e-4 1/s: the fit recovers the rate to
    # about 3e-8 1/s (its residual, asserted below 1e-8, is round-off: every other eigenvalue of the
    # loop decays at 26 1/s or faster, e^-39 by 1.5 s), while one sample more latency moves the rate
    # by 0.0066-0.0125 1/s, and cubic instead of quadratic targets by 0.0066 (ideal table, late),
    # 0.0156 (Δt = 1/128 s) or 0.0875 1/s (led): 60 times more. (On a servo table without lead the
    # two profiles differ only by jerk·Δt²/6 in the velocity target: "servo-late" stands for both.)
    options = GROWTH_CASES[case]
    servo, zeta, lead = options.get("servo", False), options.get("zeta", 0.005), options.get("lead", 0.0)
    latency, profile, dt = (
        options.get("latency", 0),
        options.get("profile", "quadratic"),
        options.get("steps", 1) / FS,
    )
    if "unit" in options:
        make, count, pairs = UNITS[options["unit"]]
        tld = make()
    else:
        tld, count, pairs = tank(zeta), 24, 3 + tank(zeta).omegas.size
    if servo:
        # the map ignores the envelope; the simulated test runs with the interlock off
        table, ctrl = paper_table(limits=None), make_controller(TABLE1_GAINS, FS)
        extra = {"table": paper_table(), "controller": ctrl, "lead_s": lead}
    else:
        table, ctrl, extra = IdealTable(FS), None, {}
    block = COMPENSATIONS[options["compensation"]] if "compensation" in options else None
    extra["compensation"] = None if block is None else block()
    phi = loop_matrix(paper_frame(), tld, count, dt, profile=profile, latency_samples=latency, **extra)
    eig = np.linalg.eigvals(phi)
    z = eig[np.argmax(np.abs(eig))]
    rate = np.log(spectral_radius(phi)) / dt
    assert abs(rate) > 0.08  # clearly stable or clearly unstable
    d = free_response(
        table,
        ctrl,
        tld,
        dt=dt,
        latency=latency,
        profile=profile,
        lead=lead,
        count=count,
        compensation=None if block is None else block(),
    )
    sim_rate, sim_hz, residual = least_damped_mode(d, n_pairs=pairs, dt=dt)
    assert residual < 1e-8  # the tail is a sum of free modes: the fit's premise holds
    assert sim_rate == pytest.approx(rate, abs=1e-4)
    # and it is the same mode: frequency to 1e-3 Hz (the fit gives it to about 1e-8 Hz)
    assert sim_hz == pytest.approx(abs(np.angle(z)) / dt / (2 * np.pi), abs=1e-3)


@pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")  # the run grows 2-fold a sample
def test_cubic_targets_led_far_ahead_diverge_at_the_nyquist_rate_as_the_map_says():
    # The cubic's jerk, extrapolated 30 ms (61 samples) ahead along the profile, is a high-gain
    # difference of successive acceleration targets: the map puts a real eigenvalue at -2.03 (growth
    # 1452 1/s, the sign alternating every sample), where the parabola led as far grows at 0.45 1/s.
    # Reference: the simulated test (Python loop, interlock off), whose roof displacement's envelope
    # ratio over 30-80 ms gives the rate. That mode outgrows the next one (+0.68 1/s) by e^43 by the
    # window's start, so the ratio is exact to round-off: tolerance 1e-6 relative (measured 1e-10),
    # where one sample of latency would halve the rate.
    tld, ctrl = tank(0.02), make_controller(TABLE1_GAINS, FS)
    options = {"table": paper_table(), "controller": ctrl, "lead_s": 0.03}
    rate = (
        np.log(spectral_radius(loop_matrix(paper_frame(), tld, 24, 1 / FS, profile="cubic", **options))) * FS
    )
    parabola = np.log(spectral_radius(loop_matrix(paper_frame(), tld, 24, 1 / FS, **options))) * FS
    assert rate > 1000 and parabola < 1
    d = free_response(
        paper_table(limits=None), ctrl, tld, profile="cubic", lead=0.03, seconds=0.08, pulse_s=0.01
    )
    k1, k2 = int(0.03 * FS), int(0.08 * FS)
    assert np.log(abs(d[k2] / d[k1])) * FS / (k2 - k1) == pytest.approx(rate, rel=1e-6)
    assert np.sign(d[k1]) != np.sign(d[k1 + 1])  # alternating: the Nyquist-rate mode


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
    with pytest.raises(ParameterError, match="whole multiple"):  # Δt must be whole controller samples
        loop_matrix(
            paper_frame(),
            tank(),
            24,
            1.5 / FS,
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
