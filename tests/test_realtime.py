"""The real-time split on loopback: a table server (stst serve) in one process, the client in another.

References: the offline reference loop ``HybridTest._run_python``, which the two processes together
must reproduce to the last bit (the server runs the loop's table half with the same arithmetic in
the same order, the client its numerical half); the reactions documented in docs/realtime.md and
docs/protocol.md for late replies and for every fault; and the interlock's promise that the command
never jumps: between two samples the commanded displacement moves by at most one sample's travel at
the velocity limit, v_max/fs (stst.envelope.ramp_to_rest).

No verdict depends on how fast the machine is. Whether a REPLY misses its deadline depends on the
scheduling of a shared two-core virtual machine, more so under pytest-xdist or beside a busy
process, which can put the server seconds behind the client. So the tests check what each run
recorded rather than hope for no miss:

* the agreement test reads the misses from the client's timing log and checks the documented
  late-reply behaviour to the last bit. Up to the first missed step the run is the offline loop's
  (all of it when none missed). The whole run, client and server, is the offline loop's run again
  with, after each missed step i, the force the policy feeds back (hold: f_i; extrapolate:
  2 f_i - f_(i-1)) in place of the measured one. The summary's counts agree with the timing log.
  Where the run ended early, the documented reaction is checked instead, with that replay up to
  the last step the server ran: ``abort_after`` consecutive misses in the timing log, an ABORT
  (REPLY_TIMEOUT) and the ramp to rest; TARGETs dropped by the server's overflowing socket, when a
  busy machine put it far behind (its counters say so), STEP_ORDER and the ramp;
* the fault tests keep their safety assertions (trip reasons, command step <= v_max/fs, ramp to
  rest). Their runs are shorter than a socket's default buffer holds datagrams, so none is lost on
  loopback. Where the machine can change which documented reaction applies, they branch on what was
  recorded: whether the REPLY of the faulty step missed its deadline (the client's timing log), and
  whether the fault proxy forwarded a datagram ahead of the delayed one (``ProxyProcess.overtaken``);
* elsewhere a client that never gives up on misses (``abort_after``) and, where the watchdog is
  not what is tested, a long server watchdog keep a stall from ending a run that is meant to go
  on. The tests that kill a process give the client a grace of seconds, so that it keeps in step
  with a server that is behind, and read from the logs and counters whether something else
  stopped the run first.

Clocks remain only to bound waits (a hung process) and to pace polling, each said so where it is.
Each test starts its own server subprocess (some 2.5 s to import and build) on a port the system
picks, writes only under its tmp_path and runs a few seconds of real time.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from stst.cli import app
from stst.config import build, load_config
from stst.errors import ParameterError
from stst.hybrid import HybridTest
from stst.realtime import AbortReason, generate_key, load_key
from stst.realtime.bench import ServerProcess, paper_config
from stst.realtime.client import SOURCES, RealtimeClient, substitute
from stst.realtime.faults import FAULTS, ProxyProcess, scenario
from stst.realtime.runlog import read_log

pytestmark = pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")

DT = 1 / 256
FS = 2048.0
N = 8  # controller samples per step
V_MAX = 0.6  # the paper envelope's velocity limit [m/s] (paper_config)
STEP_BOUND = V_MAX / FS  # the largest command step the interlock allows [m]
CLI = [sys.executable, "-c", "from stst.cli import main; main()"]
NEVER = 10**6  # abort_after: misses never stop the client
# the server's watchdog where it is not under test, a bound on a hung client rather than a verdict:
# longer than any stall seen here, shorter than ServerProcess's 30 s wait for the server to end (after
# a trip the server lingers a watchdog's silence when the client's BYE was lost to a full socket)
LONG_WATCHDOG = ["--watchdog-s", "10"]
# the client's waits for WELCOME and for the server's BYE (which a TRIP precedes): bounds, not verdicts
WAITS = {"hello_timeout_s": 30.0, "bye_timeout_s": 30.0}
FAULT_STEP = 64  # the REPLY of this step and the TARGET 20 steps later are spoilt
FAULT_S = 0.5  # the fault runs' length: 128 steps, fewer datagrams than a socket's default buffer holds


@pytest.fixture
def key_file(tmp_path):
    return generate_key(tmp_path / "stst.key")


def _config(tmp_path, name="paper.toml", dt=DT, duration_s=2.0, **replace):
    text = paper_config(dt, duration_s)
    for old, new in replace.items():
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def _client(config, key_file, url, **options):
    options = WAITS | options
    return RealtimeClient(build(load_config(config)), config.read_bytes(), load_key(key_file), url, **options)


def _ramp_checks(fast):
    """The interlock's ramp is in the log, ends at rest, and no command step exceeds v_max/fs."""
    command_d = fast["command_d"].to_numpy()
    assert np.max(np.abs(np.diff(command_d))) <= STEP_BOUND
    ramping = fast["state"].to_numpy() == 3  # ServerState.RAMPING
    assert ramping.sum() > 100  # at least the 0.25 s settling at 2048 Hz
    assert fast["command_v"].to_numpy()[-1] == 0.0 and abs(command_d[-1]) <= 0.25


class _Substituting:
    """The offline loop's integrator, fed after each missed step i the late-reply policy's force.

    Written from docs/realtime.md, not from the client: f_(i+1) = f_i under ``'hold'``,
    2 f_i - f_(i-1) under ``'extrapolate'`` (f_1 = f_0 after a miss at step 0), where f are the
    forces fed back so far (:attr:`fed`), substituted ones included.
    """

    def __init__(self, integrator, missed, policy):
        self._integrator, self._missed, self._policy = integrator, missed, policy
        self.fed: list[float] = []

    def reset(self, *args, **kwargs):
        self.fed = []
        return self._integrator.reset(*args, **kwargs)

    def step(self, ag, fe):
        i = len(self.fed)
        if i >= 1 and self._missed[i - 1]:
            fe = (
                2.0 * self.fed[-1] - self.fed[-2]
                if self._policy == "extrapolate" and i >= 2
                else self.fed[-1]
            )
        self.fed.append(fe)
        return self._integrator.step(ag, fe)

    def __getattr__(self, name):  # d, v, a, ...
        return getattr(self._integrator, name)


def _offline(config, missed=None, policy="hold"):
    """The reference loop on ``config``; with ``missed``, replayed with the policy's forces (and what it fed)."""
    test = build(load_config(config))
    hybrid = HybridTest(
        test.frame, test.specimen, test.table, test.controller, dt=DT, allow_unstable=True, engine="python"
    )
    if missed is None:
        return hybrid.run(test.ground, duration=test.duration)
    hybrid.integrator = _Substituting(hybrid.integrator, missed, policy)
    return hybrid.run(test.ground, duration=test.duration), np.array(hybrid.integrator.fed)


def _runs(missed):
    """The number of consecutive misses ending at each step."""
    runs = np.zeros(len(missed), int)
    for i, miss in enumerate(missed):
        runs[i] = (runs[i - 1] + 1 if i else 1) if miss else 0
    return runs


@pytest.mark.parametrize(
    ("grace_s", "policy", "abort_after", "duration_s"),
    [(0.05, "hold", NEVER, 10.0), (0.0, "extrapolate", 10, 4.0)],
    ids=["grace-hold", "strict-extrapolate"],
)
def test_real_time_run_equals_the_offline_loop_to_the_last_bit(
    tmp_path, key_file, grace_s, policy, abort_after, duration_s
):
    # the paper's STST (TVCM-VPF, 4 tanks x 6, synthetic motion) at dt = 1/256 s, fs = 2048 Hz. With the
    # grace a miss is rare on this machine when idle; with the strict deadline some 5 % of the steps miss,
    # and the client's default abort_after bounds how far the extrapolation runs on through a stall
    config = _config(tmp_path, duration_s=duration_s)
    steps = round(duration_s / DT)
    with ServerProcess(config, key_file, log=tmp_path / "server.h5", options=LONG_WATCHDOG) as server:
        client = _client(
            config,
            key_file,
            server.url,
            late_policy=policy,
            grace_s=grace_s,
            abort_after=abort_after,
            log=tmp_path / "client.h5",
        )
        result = client.run()
    summary, timing, slow = result.summary, result["timing"], result["slow"]
    table, own = read_log(tmp_path / "server.h5"), read_log(tmp_path / "client.h5")
    sent = timing.n_samples  # TARGETs sent
    counters = server.summary["counters"]
    assert not any(v for k, v in counters.items() if k not in ("accepted", "lost")), counters
    assert not any(v for k, v in summary["counters"].items() if k != "accepted"), summary["counters"]
    assert table.finished and table.status == server.summary["status"]
    assert own.finished and own.status == summary["status"] and own.late_reply_policy == policy

    # the timing log: each step a REPLY (0) or a miss (1), bar the step at which the client learnt of a trip
    flags = timing["missed"]
    answered, missed = flags == 0.0, flags == 1.0
    assert np.all((answered | missed)[:-1]) and (answered[-1] or missed[-1] or summary["trip"] is not None)
    runs = _runs(missed)
    assert np.all(runs[:-1] < abort_after)  # else the client had stopped there
    gave_up = runs[-1] >= abort_after
    server_trip = server.summary["trip"]
    refused = server_trip is not None and server_trip["reason"] in (
        "TARGET_OUT_OF_RANGE",
        "TARGET_DISCONTINUOUS",
    )
    if counters["lost"]:  # the machine was too busy for the server, whose socket overflowed with waiting
        # TARGETs: documented, the next TARGET that came trips STEP_ORDER (never guessed), then the ramp
        trip, ran = server.summary["trip"], server.summary["steps_done"]
        assert server.summary["status"] == "aborted" and trip["reason"] == "STEP_ORDER"
        assert ran < trip["value"] < sent
        assert summary["status"] == "aborted" and summary["trip"]["reason"] == "STEP_ORDER"
        assert np.all(missed[ran:-1])  # nothing answered the steps the server never ran
        _ramp_checks(table.groups["fast"])
    elif gave_up:  # abort_after consecutive misses: documented, the client stops (ABORT REPLY_TIMEOUT)
        trip, ran = server.summary["trip"], server.summary["steps_done"]
        assert summary["status"] == "aborted" and summary["trip"]["reason"] == "REPLY_TIMEOUT"
        assert summary["trip"]["by"] == "client" and summary["steps_done"] == sent - 1
        assert server.summary["status"] == "aborted" and trip["reason"] == "ABORT"
        assert trip["value"] == float(AbortReason.REPLY_TIMEOUT) and ran == sent  # every TARGET ran
        _ramp_checks(table.groups["fast"])
    elif refused:  # the policy's forces after misses led to a step the envelope refuses: documented, the
        # server refuses it before any of its samples is commanded and ramps to rest; the offline loop fed
        # the same forces refuses the same step (the replay below)
        trip, ran = server.summary["trip"], server.summary["steps_done"]
        assert summary["status"] == "aborted" and summary["trip"]["reason"] == trip["reason"]
        # the offline loop itself stays inside the envelope; the client may have sent a TARGET or two more
        # before the TRIP reached it
        assert missed[:ran].any() and ran < sent
        _ramp_checks(table.groups["fast"])
    else:  # every TARGET reached the server, in order: the whole test ran
        assert summary["status"] == "ok" and summary["steps_done"] == sent == steps, summary["trip"]
        assert server.summary["status"] == "ok", server.summary["trip"]
        assert server.summary["steps_done"] == steps and server.summary["samples"] == steps * N
        # HELLO (repeated every 0.25 s until a WELCOME comes), the TARGETs, BYE
        assert counters["accepted"] >= 1 + steps + 1
        ran = steps
    substituted = missed & ~((np.arange(sent) == sent - 1) & gave_up)  # a force the policy fed back next
    assert summary["missed_deadlines"] == own.summary["missed_deadlines"] == missed.sum()
    assert np.all(timing["force_source"][answered] == 0.0)
    assert np.all(timing["force_source"][substituted] == SOURCES.index(policy))
    assert np.array_equal(np.isfinite(timing["round_trip_s"]), answered)  # no round trip for a miss
    assert summary["stale_replies"] <= missed.sum()  # a stale REPLY is a missed step's, read later
    for name in ("missed", "force_source"):
        assert np.array_equal(own.groups["timing"][name].to_numpy(), timing[name], equal_nan=True), name
    fast = {name: table.groups["fast"][name].to_numpy() for name in table.groups["fast"].columns}
    done = slow.n_samples  # the client's steps: ``sent``, and the last knot when every step ran
    if refused:  # the replay stops at the refused step, which the client integrated before the TRIP came
        done = ran + 1
    rows = len(fast["step"]) if ran == steps else ran * N  # the server's samples of the steps it ran

    # up to the first missed step (all of them when none missed) the run is the offline loop's, every bit
    offline = _offline(config)
    first = int(np.argmax(missed)) if missed.any() else steps  # f at first + 1 is the policy's
    for name in offline["slow"].signals:
        k = min(first + 1, done)
        assert np.array_equal(slow[name][:k], offline["slow"][name][:k]), name
    for name in offline["fast"].signals:  # target, command, table, forces: every sample
        k = min((first + 1) * N, rows)
        assert np.array_equal(fast[name][:k], offline["fast"][name][:k]), name

    # the whole run is the offline loop's with the policy's force after each miss, every bit
    replay, fed = _offline(config, np.concatenate([missed, np.zeros(steps - sent, bool)]), policy)
    if refused:  # the same step refused, for the same reason, at the same time
        abort = replay.summary["abort"]
        assert replay.summary["status"] == "aborted" and abort["limit"] == server_trip["reason"].lower()
        assert abort["time_s"] == server_trip["time_s"]
    else:
        assert replay.summary["status"] == "ok"
    fed = fed[:done]
    assert np.array_equal(slow["interface_force"][:done], fed)
    assert np.array_equal(own.groups["slow"]["interface_force"].to_numpy()[:done], fed)
    after_miss = np.concatenate([[False], missed])[:done]
    measured = replay["slow"]["interface_force"][:done]  # the force the table measured at each step
    assert np.array_equal(fed[~after_miss], measured[~after_miss])
    expected = [substitute(policy, fed, i) for i in np.flatnonzero(after_miss) - 1]
    assert np.array_equal(fed[after_miss], np.array(expected, dtype=float))  # as the client substitutes
    for name in replay["slow"].signals:
        if name != "interface_force":
            assert np.array_equal(slow[name][:done], replay["slow"][name][:done]), name
    for name in replay["fast"].signals:  # after a trip, the ramp follows the steps the server ran
        reference = replay["fast"][name]
        assert len(fast[name]) == len(reference) if ran == steps else len(fast[name]) > rows, name
        assert np.array_equal(fast[name][:rows], reference[:rows]), name


def test_an_ideal_table_session_starts_from_the_force_in_welcome_and_equals_the_offline_loop(
    tmp_path, key_file
):
    # Reference: the offline loop, whose first fed-back force is the table's measurement at t_0. An
    # ideal table starts with the ground's acceleration, so f_E,0 is not 0 there (-0.065 N for this
    # example); protocol version 2 carries it in WELCOME, and the client starts from it: up to the
    # first missed deadline (all of the run when none missed) every signal equals the offline loop's
    # to the bit (version 1 started from 0 N and differed from the first step, by 1e-8 m)
    example = Path(__file__).resolve().parents[1] / "examples" / "ideal_table_synthetic.toml"
    config = tmp_path / "ideal.toml"
    config.write_text(example.read_text().replace("duration_s = 10.0", "duration_s = 2.0"))
    with ServerProcess(config, key_file, options=LONG_WATCHDOG) as server:
        result = _client(config, key_file, server.url, grace_s=0.05, abort_after=NEVER).run()
    assert result.summary["status"] == "ok" and server.summary["status"] == "ok"
    offline = _offline(config)
    f0 = offline["slow"]["interface_force"][0]
    assert f0 != 0.0 and result["slow"]["interface_force"][0] == f0
    missed = result["timing"]["missed"] == 1.0
    k = int(np.argmax(missed)) + 1 if missed.any() else result["slow"].n_samples
    for name in offline["slow"].signals:
        assert np.array_equal(result["slow"][name][:k], offline["slow"][name][:k]), name


@pytest.mark.filterwarnings("ignore::stst.kernels.FastPathNotice")  # the offline reference runs in Python
def test_a_compensated_session_equals_the_offline_loop(tmp_path, key_file):
    # Reference: the offline loop with the same delay compensation block (ATS, Chae et al. 2013, fitted
    # to the measured table displacement on the table side): the server compensates each late command
    # against the latest measurement, as the offline loop does, so up to the first missed deadline (all
    # of the run when none missed) every signal equals the offline loop's to the bit
    compensated = 'profile = "quadratic"\ncompensation = "ats"\ncompensation_options = { delay = 0.0075 }'
    config = _config(tmp_path, duration_s=2.0, **{'profile = "quadratic"': compensated})
    with ServerProcess(config, key_file, log=tmp_path / "server.h5", options=LONG_WATCHDOG) as server:
        result = _client(config, key_file, server.url, grace_s=0.05, abort_after=NEVER).run()
    assert result.summary["status"] == "ok" and server.summary["status"] == "ok"
    test = build(load_config(config))  # the test as the builder makes it: its compensation block included
    assert type(test.hybrid.compensation.block).__name__ == "AdaptiveTimeSeries"
    offline = test.hybrid.run(test.ground, duration=test.duration)
    missed = result["timing"]["missed"] == 1.0
    first = int(np.argmax(missed)) if missed.any() else result["slow"].n_samples
    for name in offline["slow"].signals:
        assert np.array_equal(result["slow"][name][: first + 1], offline["slow"][name][: first + 1]), name
    fast = read_log(tmp_path / "server.h5").groups["fast"]
    k = (first + 1) * N
    for name in ("command_d", "command_v", "command_a", "table_d", "valve_command"):
        assert np.array_equal(fast[name].to_numpy()[:k], offline["fast"][name][:k]), name
    # and the compensation did something: the command is not the target
    assert not np.array_equal(offline["fast"]["command_d"], offline["fast"]["target_d"])


def test_the_server_refuses_another_test_and_then_runs_this_one(tmp_path, key_file):
    config = _config(tmp_path, duration_s=0.5)
    other_rate = _config(tmp_path, "rate.toml", dt=1 / 1024, duration_s=0.5)
    other_seed = _config(tmp_path, "seed.toml", duration_s=0.5, **{"seed = 0": "seed = 1"})
    wrong_key = generate_key(tmp_path / "other.key")
    with ServerProcess(config, key_file, options=LONG_WATCHDOG) as server:
        with pytest.raises(ParameterError, match="RATE_MISMATCH"):
            _client(other_rate, key_file, server.url).run()
        with pytest.raises(ParameterError, match="CONFIG_MISMATCH"):
            _client(other_seed, key_file, server.url).run()
        # never answered, however long the wait: the 1 s only bounds it
        with pytest.raises(ParameterError, match="no WELCOME within 1 s"):
            _client(config, wrong_key, server.url, hello_timeout_s=1.0).run()
        # 128 steps: fewer TARGETs than the server's socket holds, so none is lost however slow it is
        result = _client(config, key_file, server.url, grace_s=0.05, abort_after=NEVER).run()
    assert result.summary["status"] == "ok" and server.summary["status"] == "ok"
    assert result.summary["steps_done"] == server.summary["steps_done"] == 128
    assert server.summary["counters_other"]["unauthenticated"] >= 1


def _fault_run(tmp_path, key_file, kind):
    """A run through a proxy that spoils, by ``kind``, the REPLY of step 64 and the TARGET of step 84.

    The strict deadline and a client that never gives up: a miss the machine causes only adds a held
    force. The run's 128 steps are fewer datagrams than a socket's default buffer holds, so that none
    is lost on loopback, however far behind a busy machine puts the server or the proxy.
    """
    config = _config(tmp_path, duration_s=FAULT_S)
    plan = scenario(kind, step=FAULT_STEP, dt=DT)
    with ServerProcess(config, key_file, log=tmp_path / "server.h5", options=LONG_WATCHDOG) as server:
        with ProxyProcess(server.url, plan, load_key(key_file)) as proxy:
            result = _client(config, key_file, proxy.url, abort_after=NEVER).run()
    log = read_log(tmp_path / "server.h5")
    assert log.finished and server.summary is not None
    assert proxy.injected[kind] == len(plan)
    assert server.summary["max_command_step_m"] <= STEP_BOUND
    assert np.max(np.abs(np.diff(log.groups["fast"]["command_d"].to_numpy()))) <= STEP_BOUND
    return SimpleNamespace(
        client=result.summary,
        server=server.summary,
        log=log,
        timing=result["timing"],
        overtaken=proxy.overtaken,
    )


@pytest.mark.parametrize("kind", ["dropped", "corrupted"])
def test_a_lost_reply_is_held_and_a_lost_target_trips_the_server(tmp_path, key_file, kind):
    # REPLY of step 64 lost (dropped, or rejected for its tag): the client holds the force and goes on;
    # TARGET of step 84 lost: the server receives step 85 instead and trips STEP_ORDER, never guessing
    run = _fault_run(tmp_path, key_file, kind)
    client, server, missed = run.client, run.server, run.timing["missed"]
    target = FAULT_STEP + 20
    assert missed[FAULT_STEP] == 1.0 and run.timing["force_source"][FAULT_STEP] == SOURCES.index("hold")
    # TARGET 84 is never answered, nor any after it but with the trip, which the client learns at its
    # last step (85, or a later one where the trip came after a deadline) or, when the server was far
    # behind, after its last step
    assert np.all(missed[target:-1] == 1.0) and client["missed_deadlines"] >= 2
    if np.isnan(missed[-1]):  # learnt in the loop: that step not done
        assert client["steps_done"] == run.timing.n_samples - 1 >= target + 1
    else:
        assert missed[-1] == 1.0 and client["steps_done"] == run.timing.n_samples == 128
    assert server["trip"]["reason"] == "STEP_ORDER" and server["trip"]["value"] == target + 1
    assert server["steps_done"] == target
    assert client["status"] == "aborted" and client["trip"]["by"] == "server"
    assert client["trip"]["reason"] == "STEP_ORDER"
    rejected = "unauthenticated" if kind == "corrupted" else "lost"
    assert client["counters"][rejected] >= 1 and server["counters"][rejected] >= 1
    _ramp_checks(run.log.groups["fast"])


def test_delayed_datagrams_are_absorbed_or_refused_as_out_of_order(tmp_path, key_file):
    # the REPLY of step 64 is forwarded 1.5 steps late, the TARGET of step 84 half a step late
    run = _fault_run(tmp_path, key_file, "delayed")
    client, server, timing = run.client, run.server, run.timing
    if timing["missed"][FAULT_STEP]:  # documented: a miss, the force held; the REPLY then refused or stale
        assert timing["force_source"][FAULT_STEP] == SOURCES.index("hold")
        if run.overtaken["REPLY"]:  # REPLY 65 went ahead of it
            assert client["counters"]["out_of_order"] == 1
        else:
            assert client["counters"]["out_of_order"] == 0 and client["stale_replies"] >= 1
    else:  # the client, late itself, looked for REPLY 64 only once it was there, and took it
        assert run.overtaken["REPLY"] == 0 and client["counters"]["out_of_order"] == 0
        assert timing["slack_s"][FAULT_STEP] <= -(1.5 * DT - 1 / FS)  # read the delay or more after its step
    if run.overtaken["TARGET"]:  # the client, late, sent TARGET 85 within the delay: that came first
        assert server["trip"]["reason"] == "STEP_ORDER" and server["trip"]["value"] == FAULT_STEP + 21
        assert server["counters"]["lost"] == 1 and server["counters"]["out_of_order"] <= 1
        assert client["status"] == "aborted" and client["trip"]["reason"] == "STEP_ORDER"
        _ramp_checks(run.log.groups["fast"])
    else:  # documented: absorbed, the step's first samples commanded late; 84 came in its turn
        assert client["status"] == "ok" and server["status"] == "ok" and server["steps_done"] == 128
        assert server["counters"]["lost"] == 0 and server["counters"]["out_of_order"] == 0


@pytest.mark.parametrize("kind", ["replayed", "wrong_key"])
def test_replayed_and_forged_datagrams_are_refused_and_change_nothing(tmp_path, key_file, kind):
    run = _fault_run(tmp_path, key_file, kind)
    client, server = run.client, run.server
    reason = "replayed" if kind == "replayed" else "unauthenticated"
    assert client["counters"][reason] == 1 and server["counters"][reason] == 1
    assert client["status"] == "ok" and server["status"] == "ok" and server["steps_done"] == 128
    assert server["counters"]["lost"] == 0 and server["counters"]["out_of_order"] == 0


def test_a_target_beyond_the_envelope_is_never_commanded(tmp_path, key_file):
    run = _fault_run(tmp_path, key_file, "out_of_range")  # d = 1 m, stroke 0.25 m
    client, server = run.client, run.server
    assert server["trip"]["reason"] == "TARGET_OUT_OF_RANGE" and server["trip"]["value"] > 0.9
    assert client["trip"]["reason"] == "TARGET_OUT_OF_RANGE" and client["status"] == "aborted"
    assert server["steps_done"] == FAULT_STEP
    fast = run.log.groups["fast"]
    assert np.max(np.abs(fast["command_d"].to_numpy())) < 0.05  # the paper's case stays within some 15 mm
    assert np.all(fast["step"].to_numpy()[fast["state"].to_numpy() == 2] < FAULT_STEP)
    _ramp_checks(fast)


def test_a_force_beyond_the_servers_limit_trips_it(tmp_path, key_file):
    # the paper's case feeds back some 10-100 N (4 tanks x 6); a 5 N limit trips at some 0.54 s, before
    # the client has sent as many TARGETs as the server's socket holds: none is lost before the trip
    config = _config(tmp_path, duration_s=2.0)
    with ServerProcess(
        config, key_file, log=tmp_path / "server.h5", options=["--force-limit-n", "5", *LONG_WATCHDOG]
    ) as server:
        # a busy machine may miss replies: hold the force without aborting, so that only the trip ends the run
        result = _client(config, key_file, server.url, grace_s=0.05, abort_after=NEVER).run()
    trip = server.summary["trip"]
    assert trip["reason"] == "FORCE" and abs(trip["value"]) > 5.0 and trip["time_s"] < 2.0  # test time
    assert result.summary["status"] == "aborted" and result.summary["trip"]["reason"] == "FORCE"
    _ramp_checks(read_log(tmp_path / "server.h5").groups["fast"])


def _wait_for_rows(path, group, rows, process, timeout_s=60.0):
    """Poll a live run log (SWMR) until ``group`` holds ``rows`` rows (True) or ``process`` has ended (False)."""
    end = time.monotonic() + timeout_s  # bounds the polling loop (a hung process); not a verdict
    while time.monotonic() < end:
        if path.exists():
            try:
                if len(read_log(path).groups[group]) >= rows:
                    return True
            except (ParameterError, OSError, KeyError):  # created, not yet a readable log
                pass
        if process.poll() is not None:
            return False
        time.sleep(0.2)  # paces the polling; not a verdict
    raise AssertionError(
        f"{path.name}: fewer than {rows} rows, its writer still running, after {timeout_s} s"
    )


def _cli_client(config, key_file, url, out, log, *options, grace_s):
    argv = [*CLI, "run", str(config), "--out", str(out), "--realtime", "--controller", url]
    argv += ["--key-file", str(key_file), "--log", str(log), "--grace-s", grace_s, *options]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="no SIGKILL on this platform")
def test_a_killed_client_trips_the_server_watchdog_and_the_table_ramps_to_rest(tmp_path, key_file):
    config = _config(tmp_path, duration_s=10.0)
    server_log = tmp_path / "server.h5"
    # a 1 s watchdog, so that a stall of the server itself rarely trips it before the kill (when one
    # does, the reaction is the same); the 10 s grace keeps the client in step with a server that a
    # busy machine puts behind, so that no TARGET waits in its socket to be lost
    with ServerProcess(config, key_file, log=server_log, options=["--watchdog-s", "1"]) as server:
        client = _cli_client(
            config,
            key_file,
            server.url,
            tmp_path / "out",
            tmp_path / "client.h5",
            "--abort-after",
            str(NEVER),
            grace_s="10",
        )
        _wait_for_rows(server_log, "fast", 2048, server.process)  # a second of the run
        client.kill()
        client.wait(10)  # bounds the wait; not a verdict
    trip = server.summary["trip"]
    # the watchdog, or, where the client still ran ahead of the server far enough for its socket to
    # overflow (the counters say so), the documented reaction to a TARGET lost on the way
    expected = "STEP_ORDER" if server.summary["counters"]["lost"] else "WATCHDOG"
    assert server.summary["status"] == "aborted" and trip["reason"] == expected
    log = read_log(server_log)
    assert log.finished and log.status == "aborted"
    if expected == "WATCHDOG":
        assert log.summary["trip"]["value"] >= 1.0  # the watchdog
    _ramp_checks(log.groups["fast"])


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="no SIGKILL on this platform")
def test_a_killed_server_leaves_a_readable_log_and_the_client_aborts(tmp_path, key_file):
    config = _config(tmp_path, duration_s=10.0)
    server_log, client_log = tmp_path / "server.h5", tmp_path / "client.h5"
    # the 2 s grace keeps a busy machine's stalls from aborting the client before the kill (and the
    # client in step with the server), the long watchdog keeps a stalled client from tripping the
    # server; where the client still aborted first, the server's log says so
    with ServerProcess(config, key_file, log=server_log, options=LONG_WATCHDOG) as server:
        client = _cli_client(
            config, key_file, server.url, tmp_path / "out", client_log, "--late-policy", "abort", grace_s="2"
        )
        logged = _wait_for_rows(server_log, "fast", 2048, server.process)  # a second of the run
        server.kill()
        out, err = client.communicate(timeout=60)  # bounds the wait; not a verdict
    assert client.returncode == 1, err
    assert "REPLY_TIMEOUT" in err or "late or missing" in err
    own = read_log(client_log)
    assert own.finished and own.status == "aborted" and own.late_reply_policy == "abort"
    assert own.summary["trip"]["reason"] == "REPLY_TIMEOUT" and own.summary["trip"]["by"] == "client"
    table = read_log(server_log)
    fast = table.groups["fast"]
    assert np.max(np.abs(np.diff(fast["command_d"].to_numpy()))) <= STEP_BOUND
    assert len(table.groups["steps"]) <= len(own.groups["timing"])  # no step the client did not send
    if table.finished:  # the session had ended before the kill: the client's ABORT came first
        assert table.status == "aborted" and table.summary["trip"]["reason"] == "ABORT"
        assert table.summary["trip"]["value"] == float(AbortReason.REPLY_TIMEOUT)
        _ramp_checks(fast)
    else:  # killed: as it stood at its last flush, with at least the rows seen before the kill
        assert table.status == "incomplete"
        assert len(fast) >= 2048 or not logged
    assert (tmp_path / "out" / "paper.h5").is_file()  # the client's result, aborted, still saved


def test_the_late_reply_policies():
    forces = [1.0, 2.0, 4.0]
    assert substitute("hold", forces, 2) == 4.0
    assert substitute("extrapolate", forces, 2) == 6.0  # 2 f_i - f_(i-1)
    assert substitute("extrapolate", forces, 0) == 1.0  # nothing to extrapolate from: held


def test_fault_plans_put_the_reply_first_and_the_target_later():
    for kind in FAULTS:
        plan = scenario(kind, step=100, dt=DT)
        assert plan[0].step == 100 and [f.kind for f in plan] == [kind] * len(plan)
        if kind != "out_of_range":
            assert [f.message for f in plan] == ["REPLY", "TARGET"] and plan[1].step == 120


def test_cli_errors_are_one_line_and_exit_2(tmp_path, key_file, monkeypatch):
    config = _config(tmp_path, duration_s=0.5)
    runner = CliRunner()
    monkeypatch.delenv("STST_KEY", raising=False)
    cases = [
        (
            ["serve", str(config), "--key-file", str(key_file), "--bind", "0.0.0.0:0"],
            "bind: expected a loopback",
        ),
        (["serve", str(config), "--bind", "127.0.0.1:0"], "key_file: expected a key file"),
        (
            ["run", str(config), "--out", str(tmp_path), "--controller", "udp://127.0.0.1:1"],
            "--realtime with it",
        ),
        (
            ["run", str(config), "--out", str(tmp_path), "--realtime", "--key-file", str(key_file)],
            "--controller",
        ),
        (
            [
                "run",
                str(config),
                "--out",
                str(tmp_path),
                "--realtime",
                "--controller",
                "127.0.0.1",
                "--key-file",
                str(key_file),
            ],
            "controller: expected HOST:PORT",
        ),
        (["bench", "realtime", "--case", "cdm"], "no --case or --ns"),
        (["bench", "warp"], "mode: expected 'realtime'"),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for argv, message in cases:
            out = runner.invoke(app, argv)
            assert out.exit_code == 2, (argv, out.output)
            assert out.output.startswith("error: ") and message in out.output, out.output
