"""The table's envelope and interlock: trips, the ramp to rest, and how the loops record an abort.

References: the closed-form kinematics of a constant deceleration (stopping distance v²/2a, time
v/a) and of the minimum-jerk move (peak velocity 15Δ/8T, peak acceleration 10Δ/(√3 T²)); the
invariant that the interlock's command never moves faster than the velocity limit, so that no
step of the commanded displacement exceeds v_max/fs.
"""

import math

import numpy as np
import pytest

from stst.control import TABLE1_GAINS, make_controller
from stst.envelope import PAPER_TABLE_LIMITS, TableLimits, Trip, ramp_to_rest
from stst.errors import ParameterError
from stst.experiments.earthquake import outcome
from stst.hybrid import HybridTest
from stst.ideal_table import IdealTable
from stst.motions import integrate, sine_motion
from stst.reference import shaking_table_test
from stst.results import Result
from stst.specimens import RigidMass
from stst.structure import paper_frame
from stst.table import PAPER_FS_HZ, paper_table
from stst.tracking import track

FS = PAPER_FS_HZ
# 1 m/s² at 2 Hz: ±6.3 mm, ±0.08 m/s, so a 5 mm stroke is left within the first half period
GROUND = integrate(sine_motion(1.0, 2.0, 2.0, 1 / 256))
SMALL = TableLimits(stroke_m=0.005, velocity_m_s=0.6, acceleration_m_s2=15.0, valve_v=10.0)


def test_stop_phase_is_the_closed_form_constant_deceleration():
    limits = TableLimits(velocity_m_s=0.6, ramp_deceleration_m_s2=2.0, settle_s=0.0)
    d, v, a = ramp_to_rest(0.1, -0.4, limits, FS)
    t = np.arange(1, d.size + 1) / FS
    stopping = t <= 0.2  # v/a = 0.4/2
    np.testing.assert_allclose(d[stopping], 0.1 - 0.4 * t[stopping] + t[stopping] ** 2, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v[stopping], -0.4 + 2.0 * t[stopping], atol=1e-15)
    assert d.size == math.ceil(0.2 * FS)
    assert d[-1] == pytest.approx(0.1 - 0.4**2 / (2 * 2.0), abs=1e-12) and v[-1] == pytest.approx(
        0.0, abs=1e-12
    )


def test_return_phase_is_the_minimum_jerk_move_back_inside_the_stroke():
    limits = TableLimits(stroke_m=0.25, velocity_m_s=0.6, ramp_deceleration_m_s2=2.0, settle_s=0.1)
    d, v, a = ramp_to_rest(0.24, 0.6, limits, FS)
    d_stop = 0.24 + 0.6**2 / 4.0  # 0.33 m: beyond the stroke
    move = 0.25 - d_stop
    t_move = max(math.sqrt(10 / math.sqrt(3) * abs(move) / 2.0), 15 / 8 * abs(move) / 0.6)
    t = np.arange(1, d.size + 1) / FS
    back = (t > 0.3) & (t < 0.3 + t_move)
    # sampled peaks approach the closed-form ones within one sample of the curve's curvature
    assert np.max(np.abs(v[back])) == pytest.approx(15 / 8 * abs(move) / t_move, rel=1e-5)
    assert np.max(np.abs(a[back])) == pytest.approx(10 / math.sqrt(3) * abs(move) / t_move**2, rel=1e-3)
    assert d[-1] == 0.25 and v[-1] == 0.0 and a[-1] == 0.0
    # the settling hold, to the two samples that rounding the phases to the sampling grid can add
    assert np.sum(t >= 0.3 + t_move) == pytest.approx(0.1 * FS, abs=2)
    assert np.max(np.abs(np.diff(np.concatenate([[0.24], d])))) <= 0.6 / FS


@pytest.mark.parametrize("v0", [-2.0, -0.6, -0.01, 0.0, 0.3, 5.0])
@pytest.mark.parametrize("d0", [-0.3, 0.0, 0.249])
def test_ramp_never_moves_faster_than_the_velocity_limit(d0, v0):
    d, v, a = ramp_to_rest(d0, v0, PAPER_TABLE_LIMITS, FS)
    steps = np.abs(np.diff(np.concatenate([[d0], d])))
    assert steps.max() <= PAPER_TABLE_LIMITS.velocity_m_s / FS * (1 + 1e-12)
    assert np.abs(v).max() <= PAPER_TABLE_LIMITS.velocity_m_s
    assert np.abs(a).max() <= PAPER_TABLE_LIMITS.ramp_deceleration_m_s2 * (1 + 1e-9)
    assert abs(d[-1]) <= PAPER_TABLE_LIMITS.stroke_m and v[-1] == 0.0


def test_check_names_the_first_limit_left_and_nan_trips():
    limits = PAPER_TABLE_LIMITS
    assert limits.check(0.2, -0.5, 14.0, 9.9) is None
    assert limits.check(0.2, -0.7, 16.0, 11.0).limit == "velocity"
    assert limits.check(float("nan"), 0.0, 0.0, 0.0).limit == "stroke"
    assert TableLimits(valve_v=10.0).check(5.0, 5.0, 100.0, -10.01) == Trip("valve", -10.01, 10.0, "V")
    assert TableLimits().check(1e9, 1e9, 1e9, 1e9) is None


def test_a_steps_commands_are_refused_when_out_of_range_or_discontinuous():
    # Reference: the definitions of TableLimits.check_commands, with values on either side of each
    # bound by a factor (never at it): v_max/fs = 0.6/2048 m per sample, a_max·Δt = 15/256 m/s per sample
    limits, fs, dt = PAPER_TABLE_LIMITS, FS, 1 / 256
    rest = (0.0, 0.0, 0.0)

    def check(targets, commands=None):
        return limits.check_commands(rest, targets, targets if commands is None else commands, fs, dt)

    step = 0.6 / fs
    assert check([(0.5 * step, 0.0, 0.0), (1.0 * step, 0.0, 0.0)]) is None
    jump = check([(0.5 * step, 0.0, 0.0), (2.5 * step, 0.0, 0.0)])
    assert jump == Trip("target_discontinuous", 2 * step * fs, 0.6, "m/s", None, "displacement")
    assert check([(0.0, 0.5 * 15 * dt, 0.0)]) is None
    kick = check([(0.0, 2 * 15 * dt, 0.0)])
    assert kick.limit == "target_discontinuous" and kick.quantity == "velocity"
    assert kick.value == pytest.approx(30.0, rel=1e-12) and kick.unit == "m/s^2"
    # the range is the commands' (what the controller is given), the continuity the targets'
    led = check([(0.0, 0.0, 0.0)], [(0.3, 0.0, 0.0)])
    assert led.limit == "target_out_of_range" and led.value == 0.3 and led.limit_value == 0.25
    assert check([(0.0, 0.0, 0.0)], [(0.0, 0.0, 16.0)]).quantity == "acceleration"
    # NaN is refused, even against a limit that is not watched
    assert TableLimits(velocity_m_s=0.6).check_commands(rest, [rest], [(math.nan, 0, 0)], fs, dt).limit == (
        "target_out_of_range"
    )


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"stroke_m": 0.0}, "stroke_m: expected a finite number > 0, got 0.0"),
        ({"valve_v": -1.0}, "valve_v: expected a finite number > 0, got -1.0"),
        ({"settle_s": -0.1}, "settle_s: expected a finite number >= 0, got -0.1"),
        ({"ramp_deceleration_m_s2": float("nan")}, "ramp_deceleration_m_s2: expected a finite number > 0"),
    ],
)
def test_bad_limits_are_refused(kwargs, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
        TableLimits(**kwargs)


def _aborted_stst(table, controller):
    test = HybridTest(paper_frame(), RigidMass(20.0), table, controller, dt=1 / 256)
    return test.run(GROUND)


@pytest.mark.parametrize("kind", ["servo", "ideal"])
def test_an_aborted_stst_ramps_the_table_to_rest_without_a_jump(kind):
    if kind == "servo":
        result = _aborted_stst(paper_table(limits=SMALL), make_controller(TABLE1_GAINS, FS))
    else:
        result = _aborted_stst(IdealTable(FS, limits=SMALL), None)
    summary, fast, slow = result.summary, result["fast"], result["slow"]
    assert summary["status"] == "aborted"
    trip = summary["abort"]
    # the step whose commands would leave the 5 mm stroke is refused before any of them is given
    # (TableLimits.check_commands), at the start of its integration step
    assert trip["limit"] == "target_out_of_range" and trip["quantity"] == "displacement"
    assert abs(trip["value"]) > 0.005 and 0.0 < trip["time_s"] < 0.5
    assert trip["time_s"] * 256 == round(trip["time_s"] * 256)
    k = round(trip["time_s"] * FS)
    assert np.max(np.abs(fast["command_d"][:k])) <= 0.005  # the steps never commanded beyond the stroke
    # no jump: between any two samples the command moves at most one sample's travel at v_max
    assert np.max(np.abs(np.diff(fast["command_d"]))) <= SMALL.velocity_m_s / FS
    # the test stops: the NS ends with the step whose targets were refused (t_i = the trip's time),
    # the table ends at rest after the settling hold
    assert slow.time[-1] == trip["time_s"]
    assert fast.time[-1] > trip["time_s"] + SMALL.settle_s
    assert abs(fast["table_true_v"][-1]) < 1e-3 and abs(fast["command_v"][-1]) == 0.0
    assert summary["peak_table_displacement_m"] == pytest.approx(np.max(np.abs(fast["table_true_d"])))


def test_a_measured_trip_stops_the_stst_at_its_sample_and_ramps_from_the_last_command():
    # commands well inside a wide envelope, but a 0.2 V valve limit that the servo's drive passes:
    # the interlock trips on the measured sample (not on a step's commands) and ramps without a jump
    limits = TableLimits(stroke_m=0.25, velocity_m_s=0.6, acceleration_m_s2=15.0, valve_v=0.2)
    result = _aborted_stst(paper_table(limits=limits), make_controller(TABLE1_GAINS, FS))
    trip = result.summary["abort"]
    assert trip["limit"] == "valve" and abs(trip["value"]) > 0.2 and trip["quantity"] is None
    fast = result["fast"]
    k = round(trip["time_s"] * FS)
    assert abs(fast["valve_command"][k - 1]) > 0.2 >= np.max(np.abs(fast["valve_command"][: k - 1]))
    assert np.max(np.abs(np.diff(fast["command_d"]))) <= limits.velocity_m_s / FS
    assert abs(fast["command_v"][-1]) == 0.0


def test_without_limits_the_same_test_runs_to_the_end():
    result = _aborted_stst(paper_table(limits=None), make_controller(TABLE1_GAINS, FS))
    assert result.summary["status"] == "ok" and result.summary["abort"] is None
    assert result["fast"].time[-1] == pytest.approx(2.0)
    assert result.summary["peak_table_displacement_m"] > 0.005


def test_an_aborted_stt_and_tracking_run_ramp_the_same_way():
    stt = shaking_table_test(
        paper_frame(), paper_table(limits=SMALL), make_controller(TABLE1_GAINS, FS), GROUND
    )
    assert stt.summary["status"] == "aborted" and stt.summary["abort"]["limit"] == "stroke"
    assert np.max(np.abs(np.diff(stt["fast"]["command_d"]))) <= SMALL.velocity_m_s / FS
    assert abs(stt["fast"]["table_true_v"][-1]) < 1e-3
    t = np.arange(int(2 * FS)) / FS
    w = 2 * np.pi * 2.0
    run = track(
        paper_table(limits=SMALL),
        make_controller(TABLE1_GAINS, FS),
        0.01 * np.sin(w * t),
        0.01 * w * np.cos(w * t),
        -0.01 * w**2 * np.sin(w * t),
    )
    assert run.summary["status"] == "aborted" and run.d_ref.size == run.d.size == run.time.size
    assert np.max(np.abs(np.diff(run.d_ref))) <= SMALL.velocity_m_s / FS
    assert abs(run.v_true[-1]) < 1e-3


def test_a_controller_at_another_rate_is_refused_even_when_unstable_runs_are_allowed():
    with pytest.raises(ParameterError, match="controller.fs: expected the table's rate 2048 Hz, got 1024.0"):
        HybridTest(
            paper_frame(),
            RigidMass(20.0),
            paper_table(),
            make_controller(TABLE1_GAINS, 1024.0),
            dt=1 / 256,
            allow_unstable=True,
        )
    with pytest.raises(ParameterError, match="controller.fs"):
        track(paper_table(), make_controller(TABLE1_GAINS, 1024.0), [0.0], [0.0], [0.0], allow_unstable=True)


def test_outcome_judges_against_the_reference_not_the_command():
    ok = Result({}, summary={"status": "ok", "abort": None, "peak_table_displacement_m": 0.01})
    assert outcome(ok, 9.9, 1.0)["status"] == "ok"
    assert outcome(ok, 10.1, 1.0)["status"] == "diverged"
    assert outcome(ok, float("nan"), 1.0)["status"] == "diverged"
    tripped = Result(
        {},
        summary={
            "status": "aborted",
            "abort": Trip("valve", 11.0, 10.0, "V", 3.0).to_dict(),
            "peak_table_displacement_m": 0.05,
        },
    )
    judged = outcome(tripped, 0.0, 1.0, "STT")
    assert judged["status"] == "aborted" and judged["abort"]["run"] == "STT"


def test_a_trip_a_hair_beyond_its_limit_reads_apart_from_it():
    # 10.0004 V against 10 V at 4 significant digits would read "|10| V > 10 V": more digits are shown
    from stst.envelope import Trip

    assert Trip("valve", 10.0004, 10.0, "V", 0.5).describe().endswith("(|10.0004| V > 10 V)")
    assert Trip("valve", -12.5, 10.0, "V", 0.5).describe().endswith("(|-12.5| V > 10 V)")
