"""The live monitor of a real-time run, fed by its client (stst.monitor.client_tap; stst run --realtime --monitor).

References: the server's run log (every sample it commanded and measured, written by another
process), against which every row the page gets is checked to the last bit; numpy's percentiles
of the client's own timing rows, against which the link line is checked; the protocol's ABORT and
the interlock's ramp to rest (docs/realtime.md), for the page's abort.

Each session starts a server subprocess (some 2.5 s) and runs a second or two of real time. The
sessions allow a REPLY 50 ms late, never give up on misses and give the server a watchdog of a
minute (:data:`WATCHDOG_S`), so that this two-core machine's stalls only add held rows, which the
checks account for. The page's abort comes at a known step (the client is held there until the
page's thread has asked); the clock only bounds the waits for events (:data:`WAIT_S`), it never
judges how long they took.
"""

from __future__ import annotations

import json
import re
import threading
import time
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

from stst.cli import app
from stst.config import build, load_config
from stst.integrators import StepTargets
from stst.monitor import FrameBuffer, MonitorState
from stst.monitor.client_tap import LINK_WINDOW_S, ClientTap, profile_point
from stst.monitor.feed import percentiles
from stst.profiles import PROFILES, profile_at
from stst.realtime import AbortReason, generate_key, load_key
from stst.realtime.bench import ServerProcess, paper_config
from stst.realtime.client import RealtimeClient
from stst.realtime.runlog import read_log

pytestmark = [
    pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning"),
    pytest.mark.usefixtures("page_at_normal_priority"),  # the page gets CPU time on a loaded machine
]

DT = 1 / 256
N = 8  # samples per step at 2048 Hz
STEP_BOUND = 0.6 / 2048  # v_max/fs of paper_config's envelope [m]
WATCHDOG_S = 60.0
"""The server's watchdog: no stall of this machine trips it, so a session ends only as the test says."""
SERVER = ["--watchdog-s", f"{WATCHDOG_S:g}"]
"""The ``stst serve`` options of every session here."""
WAIT_S = 120.0
"""How long a wait for an event may last: it bounds the wait (an event that never comes); not a verdict."""

IDEAL = """
[test]
kind = "stst"
dt_s = 0.00390625
fs_hz = 2048.0
duration_s = {duration}
seed = 1
profile = "cubic"

[structure]
preset = "paper-frame"

[specimen]
model = "linear-tld"
units_on_table = 4
force_scale = 6.0

[table]
kind = "ideal"

[motion]
synthetic = true
pga_m_s2 = 0.35
"""


@pytest.fixture
def key_file(tmp_path):
    return generate_key(tmp_path / "stst.key")


def _paper(tmp_path, duration_s=2.0):
    path = tmp_path / "paper.toml"
    path.write_text(paper_config(DT, duration_s))
    return path


def _session(config, key_file, tmp_path, buffer, during=None, finish=True, tap_class=ClientTap):
    """Run one session on loopback with a ``tap_class``; (result, tap, server summary, server log).

    ``during(tap)`` runs on a thread of its own while the client runs (as the page's does).
    """
    test = build(load_config(config))
    tap = tap_class(buffer, test)
    with ServerProcess(config, key_file, log=tmp_path / "server.h5", options=SERVER) as server:
        client = RealtimeClient(
            test,
            config.read_bytes(),
            load_key(key_file),
            server.url,
            grace_s=0.05,
            abort_after=10**6,
            monitor=tap,
        )
        helper = None
        if during is not None:
            helper = threading.Thread(target=during, args=(tap,), daemon=True)
            helper.start()
        result = client.run()
        if helper is not None:
            helper.join(WAIT_S)  # bounds the wait; not a verdict
            assert not helper.is_alive()
    if finish:
        tap.finish(result)
    return result, tap, server.summary, read_log(tmp_path / "server.h5")


def _drain(buffer, fs):
    state, frames = MonitorState(fs=fs), []
    while (frame := buffer.take(timeout=0)) is not None:
        frames.append(frame)
        state.consume(frame)
    return state, frames


def _expected(log, result, rows):
    """What row i of the page must be, from the server's log: its target and measurement at sample
    (i + 1)·n (the measurement held over a missed REPLY), its measured force there, and the misses."""
    fast = log.groups["fast"]
    at = (np.arange(rows) + 1) * N
    target = np.column_stack([fast[f"target_{c}"].to_numpy()[at] for c in "dva"])
    measured = np.column_stack([fast[f"table_{c}"].to_numpy()[at] for c in "dva"])
    missed = np.asarray(result["timing"]["missed"])[:rows] == 1.0
    for i in np.flatnonzero(missed):
        measured[i] = measured[i - 1] if i else 0.0
    force = fast["specimen_force"].to_numpy()[at]
    return target, measured, force, missed


def _nrmse_pct(target, measured):
    e = measured[:, 0] - target[:, 0]
    return 100.0 * np.sqrt((e @ e) / (target[:, 0] @ target[:, 0]))


def test_every_step_reaches_the_page_as_the_server_measured_it(tmp_path, key_file):
    # the paper's servo table: row i's target is the command of step i+1's first sample
    buffer = FrameBuffer(maxsize=10_000)  # nothing dropped: every frame is checked
    result, tap, server, log = _session(_paper(tmp_path), key_file, tmp_path, buffer)
    summary = result.summary
    assert server is not None and server["status"] == "ok", server  # the server ran the session too
    assert summary["status"] == "ok" and summary["steps_done"] == 512
    state, frames = _drain(buffer, tap.fs)
    assert buffer.dropped == 0 and len(frames) == 512 // tap.every + 1
    assert state.samples == summary["steps_done"] and state.status == "ok" and state.trip is None
    assert [f.start for f in frames] == [0, *(f.done for f in frames[:-1])]  # contiguous rows

    target, measured, force, missed = _expected(log, result, state.samples)
    got = {
        name: np.concatenate([getattr(f, name) for f in frames]) for name in ("target", "measured", "force")
    }
    assert np.array_equal(got["target"], target)  # to the last bit, ground and profile
    assert np.array_equal(got["measured"], measured)
    assert np.array_equal(got["force"][~missed], force[~missed])  # the REPLY's force ...
    fed_back = np.asarray(result["slow"]["interface_force"])[1 : state.samples + 1]
    assert np.array_equal(got["force"], fed_back)  # ... as fed back (held over a miss)
    nrmse = state.numbers()["nrmse_d_pct"]
    assert f"{nrmse:.6f}" == f"{_nrmse_pct(target, measured):.6f}"

    # the link line: the last frame's percentiles are the result's, mid-run ones the last 2 s of steps
    p50, p99 = (f"{1e6 * summary[f'round_trip_{q}_s']:.0f} µs" for q in ("p50", "p99"))
    link = frames[-1].extra["link"]
    assert link.startswith(f"round trip p50 {p50}, p99 {p99} (whole run); ")
    assert f"deadline misses {summary['missed_deadlines']}" in link and "rejected none" in link
    assert f"stale replies {summary['stale_replies']}" in link
    round_trip = np.asarray(result["timing"]["round_trip_s"])
    window = round(LINK_WINDOW_S / DT)
    for frame in frames[5:-1:7]:
        shown = round_trip[max(0, frame.done - window) : frame.done]
        q = np.percentile(shown[np.isfinite(shown)], [50, 99])
        assert frame.extra["link"].startswith(
            f"round trip p50 {1e6 * q[0]:.0f} µs, p99 {1e6 * q[1]:.0f} µs (last 2 s); "
        ), frame.extra["link"]
    assert frames[-1].extra["watchdog"].startswith("policy hold, abort after 1000000 consecutive misses")


def test_a_one_frame_buffer_drops_frames_never_samples(tmp_path, key_file):
    # an ideal table (its row i is step i's own profile at the step's end) and the cubic profile
    config = tmp_path / "ideal.toml"
    config.write_text(IDEAL.format(duration=1.5))
    buffer = FrameBuffer(maxsize=1)  # the page takes no frame while the test runs
    result, tap, server, log = _session(config, key_file, tmp_path, buffer, finish=False)
    assert server is not None and server["status"] == "ok", server  # the server ran the session too
    assert result.summary["status"] == "ok"
    # a frame due every 13 steps (a counter): 384 // 13 offered, all but the first dropped
    assert buffer.offered == 384 // tap.every == 29 and buffer.dropped == buffer.offered - 1
    frames = [buffer.take(timeout=0)]  # the first frame ...
    tap.finish(result)
    frames.append(buffer.take(timeout=1.0))  # ... and every row since in the last
    assert buffer.take(timeout=0) is None
    state = MonitorState(fs=tap.fs)
    for frame in frames:
        state.consume(frame)
    rows = result.summary["steps_done"]
    assert frames[0].start == 0 and frames[1].start == frames[0].done
    assert state.samples == rows == 384 and state.status == "ok"
    target, measured, _, _ = _expected(log, result, rows)
    got = np.concatenate([f.target for f in frames])
    assert np.array_equal(got, target)
    assert np.array_equal(np.concatenate([f.measured for f in frames]), measured)
    assert f"{state.numbers()['nrmse_d_pct']:.6f}" == f"{_nrmse_pct(target, measured):.6f}"


class HeldAtStep(ClientTap):
    """A ClientTap that holds the client, once the TARGET of step :attr:`STEP` is sent, until the abort is asked for.

    It gives the page's thread (``press``, below) its moment: the abort then comes within a
    known step, whatever this machine's scheduler does.
    """

    STEP = 100  # some 0.4 s into the run

    def __init__(self, buffer, test):
        super().__init__(buffer, test)
        self.reached = threading.Event()

    def sent(self, i, targets):
        super().sent(i, targets)
        if i == self.STEP:
            self.reached.set()
            deadline = time.monotonic() + WAIT_S  # bounds the wait; not a verdict
            while self.abort_text is None and time.monotonic() < deadline:
                time.sleep(0.005)


def test_an_abort_from_the_page_stops_the_client_and_the_table_ramps_to_rest(tmp_path, key_file):
    from stst.monitor.abort import ABORT_TEXT, AbortControl

    accepted = []

    def press(tap):  # the page's thread: a valid request, while the client is held at step 100
        assert tap.reached.wait(WAIT_S)  # bounds the wait; not a verdict
        control = AbortControl.derived(load_key(key_file), tap.request_abort)
        session = control.session()
        accepted.append(control.submit(session, 1, control.tag(session.nonce, 1)))

    buffer = FrameBuffer(maxsize=10_000)
    result, tap, server, log = _session(
        _paper(tmp_path, 3.0), key_file, tmp_path, buffer, during=press, tap_class=HeldAtStep
    )
    summary = result.summary
    assert accepted == [True] and tap.abort_text == ABORT_TEXT
    # asked for during step 100: the client stops once that step is over, at its next one
    assert summary["status"] == "aborted" and summary["steps_done"] == 101
    trip = summary["trip"]
    assert trip["reason"] == "OPERATOR" and trip["by"] == "client" and trip["description"] == ABORT_TEXT
    assert trip["value"] == float(AbortReason.OPERATOR)
    assert server["status"] == "aborted" and server["trip"]["reason"] == "ABORT"
    assert server["trip"]["value"] == float(AbortReason.OPERATOR)
    assert "OPERATOR" in server["trip"]["description"]
    fast = log.groups["fast"]
    command_d = fast["command_d"].to_numpy()
    assert np.max(np.abs(np.diff(command_d))) <= STEP_BOUND
    assert (fast["state"].to_numpy() == 3).sum() > 100  # ServerState.RAMPING: the ramp ran
    assert fast["command_v"].to_numpy()[-1] == 0.0 and log.finished and log.status == "aborted"
    state, frames = _drain(buffer, tap.fs)
    assert state.status == "aborted" and state.trip == trip and state.samples == summary["steps_done"]


def _run(argv):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return CliRunner().invoke(app, argv)


def test_allow_abort_is_refused_on_an_offline_run(tmp_path):
    config = _paper(tmp_path, 0.5)
    for extra, message in (
        ([], "--allow-abort: expected --realtime --monitor (an offline run has no table to stop"),
        (["--monitor"], "--allow-abort: expected --realtime --monitor"),
        (["--realtime", "--controller", "udp://127.0.0.1:9"], "--allow-abort: expected --monitor with it"),
    ):
        out = _run(["run", str(config), "--out", str(tmp_path / "out"), "--allow-abort", *extra])
        assert out.exit_code == 2 and out.output.startswith("error: ") and message in out.output, out.output
    argv = ["run", str(config), "--out", str(tmp_path), "--realtime", "--monitor", "--monitor-speed", "2"]
    out = _run(argv)
    assert out.exit_code == 2 and "--monitor-speed" in out.output
    assert not (tmp_path / "out").exists()


def _press_abort(operator_url: str) -> None:
    """Press the page's abort button as a browser does: a page session, its nonce, the signed request."""
    from bokeh.client import pull_session

    from stst.monitor.abort import AbortControl

    url, _, fragment = operator_url.partition("#")
    signer = AbortControl(print, key=bytes.fromhex(fragment.removeprefix("abort=")))
    session = pull_session(url=url)
    try:
        gate = session.document.get_model_by_name("abort_gate")
        nonce = gate.tags[0]
        gate.tags = [nonce, 1, signer.tag(nonce, 1)]
        session.force_roundtrip()
    finally:
        session.close()


def test_run_realtime_with_the_monitor(tmp_path, key_file):
    pytest.importorskip("bokeh")
    config = _paper(tmp_path, 1.0)
    with ServerProcess(config, key_file, options=SERVER) as server:
        argv = _realtime_argv(config, key_file, server.url, tmp_path / "out")
        out = _run([*argv, "--allow-abort", "--json"])
    assert out.exit_code == 0, out.output
    url = r"http://127\.0\.0\.1:\d+/#abort=[0-9a-f]{64}"  # nobody presses the button
    assert re.search(rf"stst run --realtime --monitor: {url} \(abort enabled", out.stderr), out.stderr
    summary = json.loads(out.stdout)["summary"]
    assert summary["status"] == "ok" and summary["steps_done"] == 256
    assert (tmp_path / "out" / "paper.h5").is_file()
    assert server.summary["status"] == "ok"


def _realtime_argv(config, key_file, url, out):
    return [
        "run",
        str(config),
        "--out",
        str(out),
        "--realtime",
        "--controller",
        url,
        "--key-file",
        str(key_file),
        "--grace-s",
        "0.05",
        "--abort-after",
        "1000000",
        "--monitor",
        "--monitor-port",
        "0",
    ]


def test_the_pages_abort_button_stops_a_real_time_run(tmp_path, key_file):
    # the page in its own process (as stst run --realtime --monitor --allow-abort serves it): its button,
    # the tap it calls, the client's ABORT, the server's ramp; and the page shows every row
    pytest.importorskip("bokeh")
    from stst.monitor.abort import ABORT_TEXT, derive_key
    from stst.monitor.process import PageProcess

    config = _paper(tmp_path, 2.0)
    test = build(load_config(config))
    page = PageProcess(1 / DT, limits=test.hybrid.table.limits, abort_key=derive_key(load_key(key_file)))
    tap = ClientTap(page, test)
    page.on_abort = tap.request_abort
    page.start(timeout_s=WAIT_S)  # bounds the wait; not a verdict
    try:
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/#abort=[0-9a-f]{64}", page.operator_url)
        _press_abort(page.operator_url)  # before the run: a page session costs this machine 1-4 s of CPU
        deadline = time.monotonic() + WAIT_S  # bounds the wait for the page's request; not a verdict
        while tap.abort_text is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert tap.abort_text == ABORT_TEXT
        with ServerProcess(config, key_file, log=tmp_path / "server.h5", options=SERVER) as server:
            client = RealtimeClient(
                test, config.read_bytes(), load_key(key_file), server.url, grace_s=0.05, monitor=tap
            )
            result = client.run()
        tap.finish(result)
        summary = result.summary
        # the page's own state (the timeout bounds the wait; not a verdict)
        assert page.wait_shown(summary["steps_done"], "aborted", timeout_s=WAIT_S)
    finally:
        page.stop(timeout_s=WAIT_S)  # bounds the wait for the child's end; not a verdict
    assert summary["status"] == "aborted" and summary["steps_done"] == 1  # at its first step
    assert summary["trip"]["reason"] == "OPERATOR" and summary["trip"]["description"] == ABORT_TEXT
    assert server.summary["trip"]["reason"] == "ABORT"
    fast = read_log(tmp_path / "server.h5").groups["fast"]
    assert (fast["state"].to_numpy() == 3).sum() > 100 and fast["command_v"].to_numpy()[-1] == 0.0
    assert np.max(np.abs(np.diff(fast["command_d"].to_numpy()))) <= STEP_BOUND
    assert page.dropped == 0


def test_percentiles_are_numpys_to_the_last_bit():
    rng = np.random.default_rng(1)
    for n in [*range(1, 200), 511, 512, 2048]:
        x = rng.lognormal(size=n) * 1e-3  # round trips of some ms
        assert percentiles(x) == tuple(np.percentile(x, [50, 99])), n
    x[::3] = np.nan  # missed steps have none
    assert percentiles(x) == tuple(np.percentile(x[np.isfinite(x)], [50, 99]))
    assert percentiles(np.full(3, np.nan)) is None


def test_profile_point_is_profile_at_to_the_last_bit():
    rng = np.random.default_rng(2)
    dt, fs = 1 / 256, 2048.0
    taus = [0.0, 1 / fs, 7 / fs, 8 / fs]
    for kind in PROFILES:
        for _ in range(50):
            d, v, a, d_next, a_prev = rng.normal(scale=0.01, size=5)
            for previous in (None, a_prev):
                tg = StepTargets(t=0.0, d=d, v=v, a=a, d_next=d_next, a_prev=previous)
                reference = profile_at(kind, tg, dt, np.asarray(taus))
                for k, tau in enumerate(taus):
                    assert profile_point(kind, tg, dt, tau) == tuple(float(x[k]) for x in reference), kind
