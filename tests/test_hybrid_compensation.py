"""Delay compensation in the paper's STST (``HybridTest(compensation=...)``), each method on a known answer.

The setup is the paper's STST (its frame, four linear TLD tanks on the force
measurement table with ideal sensors, × 6, the paper's table under TVCM-VPF,
Δt = 1/2048 s) under the synthetic El Centro stand-in at 0.70 m/s². The known
answers replace the table by a transfer system whose delay is known exactly:

* a pure k-sample delay (an ideal table behind ``latency_samples = k``): the
  polynomial extrapolation of order n, k samples ahead (Horiuchi et al. 1999),
  gives the table Σ c_i x[j − k − i] exactly, and its error is at most
  Π(k + m)/(n + 1)! times the largest (n+1)-th difference of the target over
  the last k samples (the discrete Lagrange remainder: for a sine of amplitude
  A, at most Π(k + m)/(n + 1)! (ωT)^{n+1} A);
* a first-order lag x_m[k+1] = x_m[k] + (x_c[k] − x_m[k])/α: the inverse
  compensation (Chen & Ricles 2009) leaves exactly one sample of lag;
* a gain A and a k-sample delay: the adaptive time series compensator (Chae et
  al. 2013) converges to a0 = 1/A, a1 = τ/A, a2 = (τ² + τT)/(2A).

On a pure delay nothing filters what a compensator adds at high frequencies
(its gain at the Nyquist frequency is Σ|c_i|: 577 for order 2, 16 samples
ahead), and the impulsive part of the tanks' water, fed back through the
roof, closes an unstable loop with it unless Σ|c_i| stays below about 16; so
the long leads on the pure delays carry a 1 g mass instead of the tanks. The
paper's table filters those frequencies: there every method runs with the
tanks.
"""

import math
import warnings

import numpy as np
import pytest

from stst import metrics
from stst.compensation import AdaptiveTimeSeries, ExplicitLead, PolynomialExtrapolation, extrapolation_weights
from stst.control import TABLE1_GAINS, make_controller
from stst.errors import ParameterError
from stst.experiments.earthquake import TABLE4_PGA_M_S2, identified_delay, paper_motions, paper_specimen
from stst.hybrid import HybridTest
from stst.ideal_table import IdealTable
from stst.kernels import FastPathNotice
from stst.motions import integrate
from stst.specimens import RigidMass
from stst.structure import paper_frame
from stst.table import TableMeasurement, paper_table

FS = 2048.0
T = 1.0 / FS
GROUND = integrate(paper_motions(None)["el_centro"].scaled_to_pga(TABLE4_PGA_M_S2))
DURATION = 6.0


def _stst(table, controller=None, specimen=None, duration=DURATION, **options):
    """The paper's STST (linear tanks, ideal sensors, or ``specimen``) on ``table``, on the Python loop."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the linear tanks' validity warning at 0.70 m/s²
        test = HybridTest(
            paper_frame(),
            paper_specimen(tld_model="linear", measurement="ideal") if specimen is None else specimen,
            table,
            controller,
            dt=T,
            engine="python",
            **options,
        )
        return test.run(GROUND, duration=duration)


class _PassThrough:
    """A controller whose drive is the commanded displacement itself."""

    def __init__(self, fs):
        self.fs, self.dt = fs, 1.0 / fs

    def reset(self):
        pass

    def step(self, target, measurement):
        return float(target[0])


class _SampledTable:
    """A servo table reduced to a known discrete transfer from the held command to the next sample's displacement.

    ``next_displacement(drives, previous)`` gives x_m[j+1] from the drives u[0 … j]
    and x_m[j]; the velocity and acceleration are the displacement's backward
    differences. Held commands: the transfer system is a servo one (not immediate).
    """

    limits = None

    def __init__(self, next_displacement):
        self.fs, self.dt = FS, T
        self._next = next_displacement
        self.reset()

    def reset(self):
        self._drives = []
        self.measurement = TableMeasurement(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def step(self, valve, reaction=0.0):
        self._drives.append(valve)
        d = self._next(self._drives, self.measurement.displacement)
        v = (d - self.measurement.displacement) * self.fs
        a = (v - self.measurement.velocity) * self.fs
        self.measurement = TableMeasurement(d, v, a, d, v, a)
        return self.measurement


def _on_sampled_table(next_displacement, **options):
    return _stst(_SampledTable(next_displacement), _PassThrough(FS), allow_unstable=True, **options)


def _delay(x, y):
    """The delay of ``y`` behind ``x`` [s], by least squares: y ≈ g (x − τ ẋ), ẋ the central differences."""
    velocity = np.gradient(x, T)
    gain, lead = np.linalg.lstsq(np.column_stack([x, velocity]), y, rcond=None)[0]
    return -lead / gain


def _light():
    """A specimen too light to close a loop through a compensator: 1 g against the roof's 357.5 kg."""
    return RigidMass(0.001)


# --- polynomial extrapolation (Horiuchi et al. 1999) on a pure k-sample delay ---------------------


@pytest.mark.parametrize("order", [1, 2, 3])
def test_polynomial_on_a_pure_delay_is_the_extrapolation_of_the_target_to_its_closed_form_error(order):
    lag = 16  # 7.8 ms, about the TVCM-VPF table's delay at 2 Hz
    plain = _stst(IdealTable(FS), specimen=_light(), latency_samples=lag)["fast"]
    run = _stst(
        IdealTable(FS),
        specimen=_light(),
        latency_samples=lag,
        compensation="polynomial",
        compensation_options={"delay": lag * T, "order": order},
    )
    fast = run["fast"]
    x, y = fast["target_d"].copy(), fast["table_d"]
    np.testing.assert_array_equal(y, fast["command_d"])  # an ideal table: the table is its command
    # the block sits after the latency: the table is Σ c_i x[j − k − i], the targets before t_1 at rest
    x[0] = 0.0  # the first sample is the ground's state at t_0, not commanded
    weights = extrapolation_weights(float(lag), order)
    wanted = np.convolve(np.concatenate([np.zeros(lag), x]), weights)[: x.size]
    np.testing.assert_allclose(y[1:], wanted[1:], rtol=0, atol=1e-12 * np.max(np.abs(x)))
    for signal in ("v", "a"):  # velocity and acceleration through the same weights
        z = fast[f"target_{signal}"].copy()
        z[0] = 0.0
        late = np.convolve(np.concatenate([np.zeros(lag), z]), weights)[: z.size]
        np.testing.assert_allclose(fast[f"command_{signal}"][1:], late[1:], atol=1e-9 * np.max(np.abs(z)))
    # 1 − z^{−k} Σ c_i z^{−i} = (1 − z^{−1})^{n+1} K(z), K ≥ 0 of k taps summing to Π(k + m)/(n + 1)!: the error
    # is at most that constant times the largest (n+1)-th difference of the target over the last k samples
    # (for a sine of amplitude A, (2 sin(ωT/2))^{n+1} A ≤ (ωT)^{n+1} A: the Lagrange remainder)
    constant = math.prod(lag + m for m in range(order + 1)) / math.factorial(order + 1)
    difference = np.abs(np.diff(x, order + 1, prepend=np.zeros(order + 1)))
    local = np.lib.stride_tricks.sliding_window_view(np.concatenate([np.zeros(lag - 1), difference]), lag)
    bound = constant * local.max(axis=1)
    error = np.abs(y - x)
    assert np.all(error[1:] <= bound[1:] * (1 + 1e-9) + 1e-15)
    uncompensated = np.abs(plain["table_d"] - plain["target_d"])
    assert np.max(bound) < 0.1 * np.max(uncompensated)
    assert _delay(x, plain["table_d"]) == pytest.approx(lag * T, rel=0.01)
    assert abs(_delay(x, y)) < 0.2 * T


def test_a_long_lead_over_a_pure_delay_destabilises_the_tanks_loop():
    lag, options = 16, {"delay": 16 * T, "order": 2}
    plain = _stst(IdealTable(FS), latency_samples=lag, duration=1.0)["fast"]["table_d"]
    led = _stst(IdealTable(FS), latency_samples=lag, duration=1.0, compensation="polynomial",
                compensation_options=options)["fast"]["table_d"]  # fmt: skip
    assert not np.max(np.abs(led)) < 1e6 * np.max(np.abs(plain))  # grown by orders of magnitude (or inf)
    short = _stst(IdealTable(FS), latency_samples=4, duration=1.0, compensation="polynomial",
                  compensation_options={"delay": 4 * T, "order": 1})["fast"]  # fmt: skip
    assert np.max(np.abs(short["table_d"] - short["target_d"])) < 0.01 * np.max(np.abs(short["target_d"]))


# --- inverse compensation (Chen & Ricles 2009) on a first-order lag --------------------------------


def test_inverse_compensation_of_a_first_order_lag_leaves_exactly_one_sample():
    delay = 0.005  # the actuator reaches the command in α = δ/T ≈ 10.2 samples
    alpha = delay / T

    def lagged(drives, previous):
        return previous + (drives[-1] - previous) / alpha

    plain = _on_sampled_table(lagged)["fast"]
    fast = _on_sampled_table(lagged, compensation="inverse", compensation_options={"delay": delay})["fast"]
    x, y = fast["target_d"], fast["table_d"]
    # x_m[j+1] = x_t[j] exactly: the measurement one sample after the command is the target
    np.testing.assert_allclose(y[1:], x[:-1], rtol=0, atol=1e-12 * np.max(np.abs(x)))
    assert _delay(x, y) == pytest.approx(T, rel=0.01)
    assert _delay(plain["target_d"], plain["table_d"]) == pytest.approx(alpha * T, rel=0.05)


# --- adaptive time series compensator (Chae et al. 2013) on a gain and a delay ---------------------


def test_ats_converges_to_the_gain_and_the_delay_of_the_table():
    gain, lag = 0.95, 16
    tau = lag * T

    def delayed(drives, previous):  # x_m[j] = A u[j − k]: the next sample sees u[j + 1 − k]
        return gain * drives[-lag] if len(drives) >= lag else 0.0

    block = AdaptiveTimeSeries(T, 0.5 * tau)  # half the delay as the initial estimate
    run = _on_sampled_table(delayed, specimen=_light(), compensation=block)
    a0, a1, a2 = block.coefficients
    assert a0 == pytest.approx(1 / gain, rel=0.005)
    assert a1 == pytest.approx(tau / gain, rel=0.03)
    assert a2 == pytest.approx((tau**2 + tau * T) / (2 * gain), rel=0.1)
    fast = run["fast"]
    late = slice(int(3.0 * FS), None)  # adapted: the table follows the target
    assert abs(_delay(fast["target_d"][late], fast["table_d"][late])) < 0.05 * T
    assert run.config["compensation"]["name"] == "ats"


# --- on the paper's table under TVCM-VPF ------------------------------------------------------------


@pytest.fixture(scope="module")
def tvcm_vpf():
    delay = identified_delay("tvcm-vpf")  # 7.7 ms at 2 Hz, from the sampled closed loop
    ats = AdaptiveTimeSeries(T, 0.0)  # starts as no compensation and adapts
    runs = {"none": _stst(paper_table(), make_controller(TABLE1_GAINS, FS))}
    for name, compensation, options in (
        ("polynomial", "polynomial", {"delay": delay, "order": 2}),
        ("inverse", "inverse", {"delay": delay}),
        ("ats", ats, None),
    ):
        runs[name] = _stst(
            paper_table(),
            make_controller(TABLE1_GAINS, FS),
            compensation=compensation,
            compensation_options=options,
        )
    return delay, runs, ats


def _tracking(run):
    fast = run["fast"]
    x, y = fast["target_d"], fast["table_d"]
    return _delay(x, y), metrics.normalised_rms_error(x, y)


def test_each_method_removes_the_tracking_delay_of_the_paper_table(tvcm_vpf):
    delay, runs, _ = tvcm_vpf
    lag, error = _tracking(runs["none"])
    assert lag == pytest.approx(delay, rel=0.02)  # the sine test's delay at 2 Hz
    for name in ("polynomial", "ats"):
        lag_c, error_c = _tracking(runs[name])
        assert abs(lag_c) < 0.2 * T and error_c < error / 15, name
    lag_c, error_c = _tracking(runs["inverse"])  # the first-order model leaves one sample
    assert lag_c == pytest.approx(T, abs=0.1 * T) and error_c < error / 5
    for run in runs.values():
        assert run.summary["status"] == "ok"


def test_ats_adapts_to_the_delay_of_the_paper_table(tvcm_vpf):
    delay, runs, ats = tvcm_vpf
    a0, a1, _ = ats.coefficients
    assert a0 == pytest.approx(1.0, abs=0.002)  # the TVCM-VPF loop has unit gain at low frequencies
    assert a1 / a0 == pytest.approx(delay, rel=0.02)  # from 0 to the sine test's 2 Hz delay
    assert runs["ats"].config["compensation"]["options"]["delay"] == 0.0


# --- the engines and the configuration ------------------------------------------------------------


def _small(**options):
    return HybridTest(paper_frame(), RigidMass(10.0), IdealTable(FS), dt=1 / 256, **options)


@pytest.mark.parametrize(
    ("name", "options"),
    [("polynomial", {"delay": 0.0077, "order": 2}), ("inverse", {"delay": 0.0077})],
)
def test_an_fir_compensation_runs_compiled_and_equals_the_python_loop_to_the_bit(name, options):
    # Reference: the Python loop (stst.compensation._FIR on the late command, summed in order); the
    # compiled loop filters the command with the block's declared weights (compensation_form). The
    # paper's table and TVCM-VPF, the paper's tanks, a latency of 2 samples: every signal, every bit.
    # Each run has its own specimen: the measurement table's seeded sensor noise is drawn from its generator

    def run(engine):
        test = HybridTest(
            paper_frame(), paper_specimen(10, tld_model="linear"), paper_table(), make_controller(TABLE1_GAINS, FS), dt=1 / 256,
            latency_samples=2, compensation=name, compensation_options=options, engine=engine,
        )  # fmt: skip
        with warnings.catch_warnings():
            warnings.simplefilter("error", FastPathNotice)  # the compiled loop, or the test fails
            return test.run(GROUND, duration=2.0)

    compiled, python = run("compiled"), run("python")
    assert compiled.summary["status"] == python.summary["status"] == "ok"
    for group in ("slow", "fast"):
        for signal in python[group].signals:
            np.testing.assert_array_equal(compiled[group][signal], python[group][signal], err_msg=signal)
    assert not np.array_equal(python["fast"]["command_d"], python["fast"]["target_d"])  # it compensated


def test_ats_runs_on_the_python_loop_and_says_why():
    options = {"compensation": "ats", "compensation_options": {"delay": 0.005}}
    with pytest.warns(
        FastPathNotice, match="the compensation AdaptiveTimeSeries has no compiled kernel .refitted"
    ):
        run = _small(**options).run(GROUND, duration=0.5)
    python = _small(engine="python", **options).run(GROUND, duration=0.5)
    np.testing.assert_array_equal(run["fast"]["command_d"], python["fast"]["command_d"])
    with pytest.raises(ParameterError, match="engine: expected 'auto' or 'python' .the compensation"):
        _small(engine="compiled", **options)


def test_a_block_is_reset_at_every_run_and_recorded():
    block = PolynomialExtrapolation(T, 0.004, order=3)
    test = _small(engine="python", compensation=block)
    first, second = (test.run(GROUND, duration=0.5) for _ in range(2))
    np.testing.assert_array_equal(first["fast"]["command_d"], second["fast"]["command_d"])
    assert first.config["compensation"] == {"name": "polynomial", "options": {"delay": 0.004, "order": 3}}
    assert _small(engine="python").run(GROUND, duration=0.5).config["compensation"] is None


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            {"compensation": "lead"},
            "compensation: expected one of 'polynomial', 'inverse', 'ats' .the explicit",
        ),
        ({"compensation": "smith"}, "compensation: expected one of"),
        ({"compensation_options": {"delay": 0.01}}, "compensation_options: expected none without"),
        (
            {"compensation": "inverse", "compensation_options": [0.01]},
            "compensation_options: expected a mapping",
        ),
        (
            {"compensation": "inverse", "compensation_options": {"delay": 0.01, "order": 2}},
            "options of 'inverse'",
        ),
        ({"compensation": "polynomial"}, "delay: expected the delay"),
        ({"compensation": "polynomial", "compensation_options": {"delay": 0.01, "order": -1}}, "order"),
        (
            {"compensation": "ats", "compensation_options": {"delay": 0.01}, "lead_s": 0.01},
            "lead_s: expected 0",
        ),
        ({"compensation": ExplicitLead(T, 0.01)}, "compensation: expected a block that needs no next target"),
        (
            {"compensation": PolynomialExtrapolation(0.01, 0.01)},
            "compensation: expected a block at dt = 1/fs",
        ),
        ({"compensation": object()}, "compensation: expected a PolynomialExtrapolation"),
        (
            {"compensation": PolynomialExtrapolation(T, 0.01), "compensation_options": {"order": 1}},
            "compensation_options: expected none with a block",
        ),
    ],
)
def test_bad_compensations_are_refused_naming_the_parameter(options, message):
    with pytest.raises(ParameterError, match=message):
        _small(**options)
