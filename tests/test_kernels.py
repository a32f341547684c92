"""The compiled loop against the Python reference loop of HybridTest.

Reference: ``HybridTest(engine="python")``, the blocks' own methods. The compiled loop forms the
same products in the same order (stst.arith), so the signals agree to round-off; the tolerance
1e-12 of each signal's peak is the issue's. Cases cover every table (ideal with commanded or
differenced derivatives, the servo table with each of its options), controller, profile,
latency, lead and specimen model with a kernel, and a run the interlock aborts; for the nonlinear
tanks also their warnings, records and refusals.
"""

import warnings

import numpy as np
import pytest

from stst.control import PAPER_PID_GAINS, PAPER_PID_VFF_GAINS, TABLE1_GAINS, PIDGains, make_controller
from stst.envelope import TableLimits
from stst.errors import ParameterError, StabilityError
from stst.experiments import earthquake
from stst.hybrid import HybridTest
from stst.ideal_table import IdealTable
from stst.kernels import FastPathNotice
from stst.motions import integrate, sine_motion, synthetic_motion
from stst.specimens import (
    NSDTLD,
    CallableSpecimen,
    ForceMeasurementTable,
    LinearOscillator,
    LinearTLD,
    ModelValidityWarning,
    MultimodalTLD,
    Replicated,
    RigidMass,
    Scaled,
    Tank,
    paper_measurement_table,
    paper_tank,
)
from stst.structure import paper_frame
from stst.table import Sensor, TableSensors, paper_table

pytest.importorskip("numba", reason="the compiled loop needs numba (pip install 'stst[fast]')")
pytestmark = pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")

FS = 2048.0
GROUND = integrate(synthetic_motion(seed=4, duration=2.0, pga=1.0))


def assert_same(reference, fast, tol=1e-12):
    ref, got = reference.summary, fast.summary
    assert ref["status"] == got["status"]
    assert ref["peak_table_displacement_m"] == pytest.approx(got["peak_table_displacement_m"], rel=tol)
    if ref["abort"] is not None:
        assert {k: v for k, v in ref["abort"].items() if k != "value"} == {
            k: v for k, v in got["abort"].items() if k != "value"
        }
        assert ref["abort"]["value"] == pytest.approx(got["abort"]["value"], rel=tol)
    for group in ("fast", "slow"):
        ref, got = reference[group], fast[group]
        assert ref.signals.keys() == got.signals.keys()
        for name, (values, unit) in ref.signals.items():
            other, other_unit = got.signals[name]
            assert unit == other_unit and values.shape == other.shape, name
            scale = max(float(np.max(np.abs(values))), 1e-300)
            assert float(np.max(np.abs(values - other))) <= tol * scale, (group, name)


def paper_specimen():
    """The paper's linear tanks with ideal sensors (seeded noise on both loops: tests/test_sensor_noise.py)."""
    return earthquake.paper_specimen(tld_model="linear", measurement="ideal")


def both(structure, specimen, table, controller=None, **options):
    runs = []
    for engine in ("python", "compiled"):
        test = HybridTest(structure, specimen, table, controller, engine=engine, **options)
        runs.append(test.run(GROUND))
    return runs


def tvc():
    return make_controller(TABLE1_GAINS, FS)


SPECIMENS = {
    "rigid mass": lambda: RigidMass(30.0),
    "linear tld": lambda: LinearTLD(paper_tank(), n_modes=4),
    "paper specimen": paper_specimen,
    "amplitude-damped tld": lambda: Replicated(LinearTLD(paper_tank(), n_modes=3, amplitude_damping=2.0), 4),
    "nsd tld": lambda: NSDTLD(Tank(0.4, 0.6, 0.04), amplitude=0.004),
    "tmd on the table": lambda: LinearOscillator(20.0, 20.0 * 17.9**2, 30.0),
    "grounded oscillator": lambda: LinearOscillator(20.0, 2e4, 50.0, attachment="ground"),
    "measurement table with errors": lambda: Scaled(
        ForceMeasurementTable(
            Replicated(RigidMass(5.0), 3),
            m_top=40.0,
            shell_mass=6.0,
            accel_bias=0.01,
            sensor_scale=1.01,
            m_top_estimate=38.0,
            subtract_shells=True,
        ),
        2.5,
    ),
    # the nonlinear Moiseev-type tank: bare (it breaks under GROUND), × 4, on the measurement table,
    # and as the paper's specimen (× 6)
    "multimodal tld": lambda: MultimodalTLD(paper_tank()),
    "replicated multimodal tld": lambda: Replicated(MultimodalTLD(paper_tank(), n_modes=4, substeps=3), 4),
    "multimodal tld on the measurement table": lambda: ForceMeasurementTable(
        Replicated(MultimodalTLD(paper_tank(), n_modes=2), 4), m_top=45.0, shell_mass=16.0
    ),
    "paper specimen of multimodal tanks": lambda: paper_measurement_table(
        MultimodalTLD(paper_tank()), subtract_shells=True
    ),
}


@pytest.mark.parametrize("name", list(SPECIMENS))
def test_every_specimen_model_on_the_servo_table(name):
    assert_same(*both(paper_frame(), SPECIMENS[name](), paper_table(), tvc(), dt=1 / 1024))


@pytest.mark.parametrize("profile", ["quadratic", "cubic", "linear", "hold"])
@pytest.mark.parametrize("derivatives", ["commanded", "differenced"])
def test_every_profile_on_the_ideal_table(profile, derivatives):
    if profile in ("linear", "hold") and derivatives == "commanded":
        pytest.skip("displacement-only targets need differenced derivatives on an ideal table")
    table = IdealTable(FS, derivatives)
    assert_same(*both(paper_frame(), paper_specimen(), table, dt=1 / 256, profile=profile))


@pytest.mark.parametrize(
    "gains",
    [
        TABLE1_GAINS,
        PAPER_PID_GAINS,
        PAPER_PID_VFF_GAINS,
        PIDGains(kp=0.5, ki=2.0, kd=0.002, derivative_filter_s=0.002),
    ],
    ids=["tvc", "pid", "pid-vff", "pid-i-d"],
)
def test_every_controller_with_latency_and_lead(gains):
    runs = both(
        paper_frame(),
        paper_specimen(),
        paper_table(),
        make_controller(gains, FS, command_limit_v=8.0),
        dt=1 / 512,
        latency_samples=3,
        lead_s=0.004,
        profile="cubic",
    )
    assert_same(*runs)


def test_every_option_of_the_servo_table():
    sensors = TableSensors(Sensor(resolution=1e-6), Sensor(resolution=1e-5), Sensor(resolution=1e-3))
    table = paper_table(
        valve_time_constant_s=0.002,
        delay_samples=2,
        command_limit_v=9.0,
        command_resolution_v=1e-3,
        velocity_limit_m_s=0.05,
        stroke_limit_m=0.004,
        table_mass_kg=500.0,
        sensors=sensors,
        limits=None,
    )
    assert_same(*both(paper_frame(), paper_specimen(), table, tvc(), dt=1 / 1024))


@pytest.mark.parametrize("kind", ["servo", "ideal"])
def test_an_aborted_run_and_its_ramp(kind):
    limits = TableLimits(stroke_m=0.004, velocity_m_s=0.3)
    if kind == "servo":
        python, compiled = both(
            paper_frame(), paper_specimen(), paper_table(limits=limits), tvc(), dt=1 / 1024
        )
    else:
        python, compiled = both(paper_frame(), paper_specimen(), IdealTable(FS, limits=limits), dt=1 / 1024)
    assert compiled.summary["status"] == "aborted"
    assert_same(python, compiled)


@pytest.mark.parametrize(
    "profile, lead_s, limits, check, quantity",
    [
        # the held profile jumps by v·Δt at each step: beyond v_max/fs once |v| > v_max/n = 0.05 m/s
        ("hold", 0.0, TableLimits(stroke_m=0.25, velocity_m_s=0.4), "target_discontinuous", "displacement"),
        # a led command beyond a 4 mm stroke, refused before it is given
        ("quadratic", 0.01, TableLimits(stroke_m=0.004), "target_out_of_range", "displacement"),
    ],
)
def test_a_step_refused_before_it_is_commanded(profile, lead_s, limits, check, quantity):
    # Reference: the Python loop's TableLimits.check_commands; the compiled loop refuses the same
    # step with the same value and ramps from the same last command (to round-off, as every signal)
    python, compiled = both(
        paper_frame(), paper_specimen(), paper_table(limits=limits), tvc(), dt=1 / 256, profile=profile,
        lead_s=lead_s,
    )  # fmt: skip
    trip = python.summary["abort"]
    assert trip["limit"] == check and trip["quantity"] == quantity
    assert trip["time_s"] * 256 == round(trip["time_s"] * 256)  # at the start of a step
    assert_same(python, compiled)


def test_progress_is_reported_per_second_and_ends_at_the_total():
    seen = []
    HybridTest(paper_frame(), RigidMass(5.0), IdealTable(FS), dt=1 / 256, engine="compiled").run(
        GROUND, progress=lambda done, total: seen.append((done, total))
    )
    assert seen == [(256, 512), (512, 512)]


def test_a_block_without_kernel_falls_back_with_a_notice():
    specimen = CallableSpecimen(lambda t, d, v, a: 3.0 * a, mass=3.0)
    with pytest.warns(FastPathNotice, match="the Python loop runs this test: the specimen CallableSpecimen"):
        fallback = HybridTest(paper_frame(), specimen, IdealTable(FS), dt=1 / 256).run(GROUND)
    with warnings.catch_warnings():
        warnings.simplefilter("error", FastPathNotice)
        compiled = HybridTest(paper_frame(), RigidMass(3.0), IdealTable(FS), dt=1 / 256).run(GROUND)
    assert_same(fallback, compiled)  # a callable 3 a is the rigid mass of 3 kg
    with pytest.raises(
        ParameterError, match="engine: expected 'auto' or 'python' .the specimen CallableSpecimen"
    ):
        HybridTest(paper_frame(), specimen, IdealTable(FS), dt=1 / 256, engine="compiled")


def assert_same_stt(reference, fast, tol=1e-12):
    assert reference.summary["status"] == fast.summary["status"]
    ref, got = reference["fast"], fast["fast"]
    assert ref.signals.keys() == got.signals.keys()
    for name, (values, _) in ref.signals.items():
        other = got.signals[name][0]
        assert values.shape == other.shape, name
        scale = max(float(np.max(np.abs(values))), 1e-300)
        assert float(np.max(np.abs(values - other))) <= tol * scale, name


@pytest.mark.parametrize("gains", [TABLE1_GAINS, PAPER_PID_GAINS], ids=["tvc", "pid"])
@pytest.mark.parametrize("limits", [None, TableLimits(stroke_m=0.001)], ids=["free", "aborted"])
def test_the_stt_on_the_compiled_loop(gains, limits):
    from stst.experiments.earthquake import paper_whole_structure
    from stst.reference import shaking_table_test

    whole = paper_whole_structure(n_modes=3)
    runs = [
        shaking_table_test(
            whole,
            paper_table(limits=limits, table_mass_kg=3000.0),
            make_controller(gains, FS),
            GROUND,
            engine=engine,
        )
        for engine in ("python", "compiled")
    ]
    assert runs[1].summary["status"] == ("ok" if limits is None else "aborted")
    assert_same_stt(*runs)


@pytest.mark.parametrize("substeps", [1, 3])
def test_the_shallow_water_tank_on_the_compiled_loop(substeps):
    # a shallow tank (h/L = 0.075) strongly enough driven to break: the nonlinear branch is covered
    from stst.specimens import ShallowWaterTLD, Tank

    tank = ShallowWaterTLD(Tank(0.4, 0.3, 0.03), n_cells=24, substeps=substeps, breaking_threshold=0.2)
    specimen = Scaled(Replicated(tank, 4), 6.0)
    python, compiled = both(paper_frame(), specimen, paper_table(), tvc(), dt=1 / 1024)
    assert_same(python, compiled)


def test_a_shallow_water_tank_beyond_its_courant_limit_is_refused_the_same_way():
    # cells so fine that the wave speed alone uses 0.895 of the Courant number: the water's own
    # velocity then takes it past 1 during the run, and both loops refuse with the same message
    from stst.specimens import ShallowWaterTLD, Tank

    probe = ShallowWaterTLD(Tank(0.4, 0.3, 0.03))
    cells = int(0.4 / (probe.breaking_frequency_factor * probe.celerity / FS / 0.895))
    errors = []
    for engine in ("python", "compiled"):
        tank = ShallowWaterTLD(Tank(0.4, 0.3, 0.03), n_cells=cells)
        test = HybridTest(paper_frame(), tank, IdealTable(FS), dt=1 / 1024, engine=engine)
        with pytest.raises(StabilityError, match="Courant number") as caught:
            test.run(GROUND)
        errors.append(str(caught.value))
    assert errors[0] == errors[1]


def run_recorded(make_specimen, table, controller=None, ground=GROUND):
    """Each loop on a new ``make_specimen()``: its result (or StabilityError), model-validity warnings, specimen."""
    outcomes = []
    for engine in ("python", "compiled"):
        specimen = make_specimen()
        test = HybridTest(paper_frame(), specimen, table, controller, dt=1 / 1024, engine=engine)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                outcome = test.run(ground)
            except StabilityError as error:
                outcome = error
        messages = [str(c.message) for c in caught if issubclass(c.category, ModelValidityWarning)]
        outcomes.append((outcome, messages, specimen))
    return outcomes


def test_the_multimodal_tank_breaking_and_at_the_lid_warns_and_records_the_same():
    # A wall wave beyond the breaking onset (the breaking damping acts) and up to a low lid: the
    # compiled loop hands the run back to the tank, which warns (in the same order, with the same
    # numbers) and records as its own step does.
    (python, warned, one), (compiled, warned_too, other) = run_recorded(
        lambda: MultimodalTLD(paper_tank(), lid_clearance=0.02), paper_table(), tvc()
    )
    assert_same(python, compiled)
    # in time order: the low lid is reached (1.846 s) before breaking damping reaches 10 % of the laminar (1.864 s)
    assert len(warned) == 2 and "reaches the lid" in warned[0] and "breaking onset" in warned[1]
    assert warned_too == warned
    assert one.lid_contacts > 1
    assert np.array_equal(one.state, other.state)
    for name in ("max_wall_elevation", "lid_contacts", "lid_contact_time", "wall_elevation"):
        assert getattr(one, name) == getattr(other, name), name
    assert one.step(0.0, 0.0, 0.5) == other.step(0.0, 0.0, 0.5)  # both go on from the same sample


def test_an_aborted_run_of_the_multimodal_tank_hands_back_the_ramp_too():
    # the tank goes on sloshing through the interlock's ramp to rest, on both loops
    (python, warned, one), (compiled, warned_too, other) = run_recorded(
        lambda: MultimodalTLD(paper_tank(), n_modes=3), paper_table(limits=TableLimits(stroke_m=0.004)), tvc()
    )
    assert compiled.summary["status"] == "aborted"
    assert_same(python, compiled)
    assert warned_too == warned
    assert np.array_equal(one.state, other.state) and one.max_wall_elevation == other.max_wall_elevation


def test_a_diverging_multimodal_tank_is_refused_the_same_way():
    # Without breaking damping, forced at its resonance, the wave reaches the bottom (warned) and the
    # modal system diverges: both loops warn the same, then raise the tank's StabilityError.
    def tank():
        return MultimodalTLD(paper_tank(), breaking_damping=0.0)

    ground = integrate(sine_motion(1.0, float(tank().omegas[0]) / (2 * np.pi), 2.0, 1 / 512))
    (python, warned, one), (compiled, warned_too, other) = run_recorded(tank, IdealTable(FS), ground=ground)
    assert isinstance(python, StabilityError) and "the modal system diverged" in str(python)
    assert str(compiled) == str(python)
    assert warned_too == warned and any("reaches the bottom" in m for m in warned)
    assert np.array_equal(one.state, other.state, equal_nan=True)
