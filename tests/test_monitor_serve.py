"""The live monitor of the real-time table server: ``stst serve --monitor`` and its feed, ServerTap.

References: the server's own run log (every sample it commanded, docs/realtime.md), against which
the frames the page's state receives must miss no sample and give the same NRMSE (docs/monitor.md:
frames are dropped, samples never); the interlock's ramp to rest (tests/test_realtime.py's checks)
for an abort from the page.

Each session runs the server on a thread of this process (the tap lives in the server's process)
and the client (stst.realtime.client) on the main thread, on loopback, with a generous grace, a
policy that never gives up and a watchdog of a minute (:data:`WATCHDOG_S`), so that this
two-core machine's stalls only make samples late: nothing here depends on timing but the order
of events. A page that falls behind is one that counts the tap's frames before it takes the
next, an abort "from the page" holds the server at a known row until the page's thread has
asked, and "never waits" is a stopped child process that reads nothing; the clock only bounds
the waits for these events (:data:`WAIT_S`), it never judges how long they took.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
import warnings
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from stst.cli import app
from stst.config import build, load_config
from stst.monitor import Frame, FrameBuffer, MonitorState
from stst.monitor.abort import ABORT_TEXT, AbortControl
from stst.monitor.process import PageProcess
from stst.monitor.server_tap import ServerTap
from stst.realtime import generate_key, load_key
from stst.realtime.bench import paper_config
from stst.realtime.client import RealtimeClient
from stst.realtime.runlog import read_log
from stst.realtime.server import TableServer

pytestmark = [
    pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning"),
    pytest.mark.usefixtures("page_at_normal_priority"),  # the page gets CPU time on a loaded machine
]

DT = 1 / 256
FS = 2048.0
WATCHDOG_S = 60.0
"""The sessions' watchdog: no stall of this machine trips it, so a session ends only as the test says."""
WAIT_S = 120.0
"""How long a wait for an event may last: it bounds the wait (an event that never comes); not a verdict."""
STEP_BOUND = 0.6 / FS  # the paper envelope's velocity limit over fs: the largest command step [m]
CLI = [sys.executable, "-c", "from stst.cli import main; main()"]
PAGE_LINE = re.compile(r"stst serve --monitor: (http://127\.0\.0\.1:\d+/)#abort=[0-9a-f]{64} \(abort enabled")


@pytest.fixture
def key_file(tmp_path):
    return generate_key(tmp_path / "stst.key")


def _config(tmp_path, duration_s):
    path = tmp_path / "paper.toml"
    path.write_text(paper_config(DT, duration_s))
    return path


def _wait(condition, timeout_s=WAIT_S):
    """Poll ``condition()`` until it is truthy (its value); fail if it never is within ``timeout_s``.

    The clock (time.monotonic) only bounds the wait: nothing is judged by how long it took.
    """
    deadline = time.monotonic() + timeout_s
    while not (value := condition()):
        assert time.monotonic() < deadline, f"not there after {timeout_s:g} s"
        time.sleep(0.01)
    return value


class Consumer:
    """The page's side without the page: takes frames into a MonitorState on a thread of its own.

    With ``lag`` it is a page that falls behind, by count rather than by time: after each frame it
    takes, it lets the tap offer ``lag`` more before it takes the next one (so that a one-frame
    buffer must drop frames in between), until :meth:`drain`.
    """

    def __init__(self, buffer, fs, limits, lag=0):
        self.buffer, self.lag = buffer, lag
        self.state = MonitorState(fs, limits)
        self.frames = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop.is_set():
            frame = self.buffer.take(timeout=0.02)
            if frame is not None:
                self.frames.append(frame)
                self.state.consume(frame)
                behind = self.buffer.offered + self.lag
                while self.buffer.offered < behind and not self.stop.is_set():
                    time.sleep(0.005)  # polls the tap's count of offers

    def drain(self):
        """Stop the thread, then take the frames left here."""
        self.stop.set()
        self.thread.join(WAIT_S)  # bounds the wait; not a verdict
        assert not self.thread.is_alive()
        while (frame := self.buffer.take(timeout=0)) is not None:
            self.frames.append(frame)
            self.state.consume(frame)


def _against(server, config, key_file, serve=None):
    """Run a client of ``config`` against ``server`` (serving on a thread: ``serve()``, default ``server.serve``).

    Returns (what ``serve`` returned, the client's result).
    """
    done = {}
    thread = threading.Thread(
        target=lambda: done.setdefault("summary", (serve or server.serve)()), daemon=True
    )
    thread.start()
    result = RealtimeClient(
        build(load_config(config)),
        config.read_bytes(),
        load_key(key_file),
        server.url,
        grace_s=0.05,
        abort_after=10**6,
    ).run()
    thread.join(WAIT_S)  # bounds the wait; not a verdict
    assert not thread.is_alive(), "the server did not end its session"
    return done["summary"], result


def _session(tmp_path, key_file, duration_s, maxsize=64, lag=0, tap_class=ServerTap, during=None):
    """One monitored session: the server (and its tap, a ``tap_class``) on a thread, the client here.

    ``during(server, tap)``, if given, runs on a third thread once the session has begun. Once
    the session is over the consumer takes what is left, then the tap sends its last frame
    (:meth:`ServerTap.finish`, into a buffer with room). Returns (server summary, client result,
    consumer, tap, buffer, log).
    """
    config = _config(tmp_path, duration_s)
    test = build(load_config(config))
    key = load_key(key_file)
    log_path = tmp_path / "server.h5"
    server = TableServer(
        test, config.read_bytes(), key, bind="127.0.0.1:0", watchdog_s=WATCHDOG_S, log=log_path
    )
    buffer = FrameBuffer(maxsize)
    tap = tap_class(buffer, server)
    consumer = Consumer(buffer, test.hybrid.fs, test.hybrid.table.limits, lag)
    helper = None
    if during is not None:
        helper = threading.Thread(target=during, args=(server, tap), daemon=True)
        helper.start()
    summary, result = _against(server, config, key_file)
    if helper is not None:
        helper.join(WAIT_S)  # bounds the wait; not a verdict
        assert not helper.is_alive()
    consumer.drain()
    tap.finish(summary)
    consumer.drain()
    return summary, result, consumer, tap, buffer, read_log(log_path)


def _nrmse_pct(fast, column):
    """The log's NRMSE of the table's measured against its target motion over every sample [%]."""
    r, y = fast[f"target_{column}"].to_numpy(), fast[f"table_{column}"].to_numpy()
    return 100.0 * math.sqrt(np.sum((y - r) ** 2) / np.sum(r**2))


def _check_frames_cover_the_log(consumer, log):
    fast = log.groups["fast"]
    rows = len(fast)
    starts = [f.start for f in consumer.frames]
    stops = [f.start + f.target.shape[0] for f in consumer.frames]
    assert starts[0] == 0 and starts[1:] == stops[:-1], "a frame skipped or repeated samples"
    assert stops[-1] == rows == consumer.state.samples
    target = np.concatenate([f.target for f in consumer.frames])
    measured = np.concatenate([f.measured for f in consumer.frames])
    for k, c in enumerate("dva"):  # every sample, in order, as logged
        assert np.array_equal(target[:, k], fast[f"target_{c}"].to_numpy()), c
        assert np.array_equal(measured[:, k], fast[f"table_{c}"].to_numpy()), c
    force = np.concatenate([f.force for f in consumer.frames])
    assert np.array_equal(force, fast["specimen_force"].to_numpy())
    numbers = consumer.state.numbers()
    assert numbers["nrmse_d_pct"] == pytest.approx(_nrmse_pct(fast, "d"), rel=1e-9)
    assert numbers["nrmse_a_pct"] == pytest.approx(_nrmse_pct(fast, "a"), rel=1e-9)


@pytest.mark.parametrize(
    ("maxsize", "lag"), [(64, 0), (1, 3)], ids=["room-for-every-frame", "buffer-1-page-behind"]
)
def test_the_frames_carry_every_sample_the_server_commanded(tmp_path, key_file, maxsize, lag):
    summary, result, consumer, tap, buffer, log = _session(tmp_path, key_file, 1.5, maxsize, lag)
    assert summary["status"] == "ok" and result.summary["status"] == "ok"
    # the log holds one row per call plus the servo table's last row (the offline loop's n·steps + 1)
    rows = len(log.groups["fast"])
    assert summary["samples"] == 384 * 8 and rows == summary["samples"] + 1
    _check_frames_cover_the_log(consumer, log)
    state = consumer.state
    assert state.status == "ok" and state.trip is None
    assert (state.done, state.total) == (384, 384)
    # a frame offered every fs/20 = 102 rows (a counter): 3073 // 102 = 30, then the last one
    assert tap.every == 102 and buffer.offered == rows // 102 == 30
    assert len(consumer.frames) == buffer.offered - buffer.dropped + 1  # every frame taken, and the last
    if lag:  # a page behind: between two frames it took, the tap offered 3, of which 2 were dropped
        assert buffer.dropped >= 2
    else:  # room for every frame: none dropped
        assert buffer.dropped == 0 and len(consumer.frames) == 31
    link, watchdog = state.extra["link"], state.extra["watchdog"]
    accepted = summary["counters"]["accepted"]
    assert f"accepted {accepted}, rejected none, lost 0" in link  # HELLO, 384 TARGETs, BYE
    assert "round trip: measured by the client (stst run --realtime)" in link
    assert f"deadline misses (samples > 1/fs late) {summary['late_samples']}" in link
    assert watchdog == "off (session ok)"
    running = [f.extra for f in consumer.frames if f.status == "running"]
    assert running and all("p50" in e["link"] for e in running)
    assert any(re.match(r"armed, 60\.000 s; last TARGET \d+\.\d ms ago", e["watchdog"]) for e in running)


class HeldAtRow(ServerTap):
    """A ServerTap that, once handed :attr:`ROW` rows, holds the server there until the abort is asked for.

    It gives the page's thread (``during``, below) its moment: the abort then comes between two
    known samples, whatever this machine's scheduler does.
    """

    ROW = 128 * 8  # the last sample of step 127

    def __init__(self, buffer, server):
        super().__init__(buffer, server)
        self.seen = 0
        self.reached = threading.Event()

    def __call__(self, rows):
        super().__call__(rows)
        self.seen += len(rows)
        if self.seen >= self.ROW and not self.reached.is_set():
            self.reached.set()
            _wait(lambda: self.abort_text is not None)  # the page's thread asks now


def _abort_at_the_held_row(how):
    def during(server, tap):
        assert tap.reached.wait(WAIT_S)  # bounds the wait; not a verdict
        how(tap)

    return during


def _through_the_page_control(tap):
    """What the page's abort button does: a request signed with the control's key, then the tap's abort."""
    control = AbortControl.derived(bytes(range(32)), tap.request_abort)
    session = control.session()
    assert not control.submit(session, 1, "0" * 64)  # a forged request changes nothing
    assert tap.abort_text is None
    assert control.submit(session, 1, control.tag(session.nonce, 1))


def test_an_abort_from_the_page_trips_the_server_and_ramps_the_table_to_rest(tmp_path, key_file):
    summary, result, consumer, tap, _, log = _session(
        tmp_path, key_file, 3.0, tap_class=HeldAtRow, during=_abort_at_the_held_row(_through_the_page_control)
    )
    trip = summary["trip"]
    assert summary["status"] == "aborted" and trip["reason"] == "OPERATOR"
    assert trip["description"] == ABORT_TEXT and tap.abort_text == ABORT_TEXT
    # asked for after row 1024 (step 127's last sample): the trip before sample 1024, at 1024/fs
    assert summary["steps_done"] == 128 and trip["time_s"] == 1024 / FS == 0.5
    client = result.summary
    assert client["status"] == "aborted" and client["trip"]["by"] == "server"
    assert client["trip"]["reason"] == "OPERATOR"
    fast = log.groups["fast"]  # the interlock's ramp: no command step beyond v_max/fs, ends at rest
    command_d, state = fast["command_d"].to_numpy(), fast["state"].to_numpy()
    assert np.max(np.abs(np.diff(command_d))) <= STEP_BOUND and summary["max_command_step_m"] <= STEP_BOUND
    ramping = state == 3  # ServerState.RAMPING
    assert ramping.sum() > 100 and fast["command_v"].to_numpy()[-1] == 0.0
    _check_frames_cover_the_log(consumer, log)
    assert consumer.state.status == "aborted" and consumer.state.trip == trip
    # the page hears of the trip at once: a frame with it left before the ramp was run
    first = next(f for f in consumer.frames if f.trip is not None)
    assert first.status == "aborted" and first.start + first.target.shape[0] <= np.argmax(ramping) + 1
    assert first.extra["watchdog"] == "off (the session tripped: OPERATOR)"


class AbortAtRow:
    """A monitor that asks for the abort once it has been handed ``rows`` rows (mid-step)."""

    def __init__(self, rows):
        self.rows, self.seen, self.abort_text, self.published = rows, 0, None, []

    def __call__(self, rows):
        self.seen += len(rows)
        if self.seen >= self.rows and self.abort_text is None:
            self.abort_text = "stop"

    def publish(self):
        self.published.append(self.seen)


def test_the_server_looks_at_the_abort_before_every_sample(tmp_path, key_file):
    config = _config(tmp_path, 2.0)
    monitor = AbortAtRow(1003)  # in the middle of step 125 (8 samples a step)
    test = build(load_config(config))
    server = TableServer(
        test,
        config.read_bytes(),
        load_key(key_file),
        bind="127.0.0.1:0",
        watchdog_s=WATCHDOG_S,
        monitor=monitor,
    )
    summary, result = _against(server, config, key_file)
    assert summary["trip"]["reason"] == "OPERATOR" and summary["trip"]["description"] == "stop"
    assert summary["trip"]["time_s"] * FS == 1003  # tripped before the next sample, not the next step
    assert summary["steps_done"] == 125 and monitor.published == [1003]  # the monitor heard at once
    assert result.summary["trip"]["reason"] == "OPERATOR"


def test_an_abort_before_any_client_ends_the_session_at_once(tmp_path, key_file):
    config = _config(tmp_path, 0.5)
    test = build(load_config(config))
    server = TableServer(test, config.read_bytes(), load_key(key_file), bind="127.0.0.1:0")
    buffer = FrameBuffer()
    tap = ServerTap(buffer, server)
    done = {}
    thread = threading.Thread(target=lambda: done.setdefault("summary", server.serve()), daemon=True)
    thread.start()
    time.sleep(0.2)  # lets the server reach its wait for a HELLO (which, without a client, has no end)
    assert thread.is_alive()  # waiting for a HELLO
    tap.request_abort("stop")
    tap.request_abort("later")  # the first request wins
    thread.join(WAIT_S)  # bounds the wait; not a verdict
    assert not thread.is_alive(), "the abort did not end the wait for a client"
    summary = done["summary"]
    assert summary["status"] == "aborted" and summary["samples"] == 0
    assert summary["trip"]["reason"] == "OPERATOR"
    assert summary["trip"]["description"] == "stop (before any client)"
    tap.finish(summary)
    frames = []
    while (frame := buffer.take(timeout=0)) is not None:
        frames.append(frame)
    assert frames[-1].status == "aborted" and frames[-1].trip == summary["trip"]


def test_a_server_without_monitor_is_unchanged_by_the_hooks(tmp_path, key_file):
    config = _config(tmp_path, 0.5)
    test = build(load_config(config))
    server = TableServer(
        test, config.read_bytes(), load_key(key_file), bind="127.0.0.1:0", watchdog_s=WATCHDOG_S
    )
    assert server.monitor is None
    summary, result = _against(server, config, key_file)
    assert result.summary["status"] == "ok" and summary["status"] == "ok"
    assert summary["samples"] == 128 * 8


def test_cli_monitor_options_need_monitor(tmp_path, key_file, monkeypatch):
    config = _config(tmp_path, 0.5)
    runner = CliRunner()
    base = ["serve", str(config), "--key-file", str(key_file), "--bind", "127.0.0.1:0"]
    cases = [
        (["--allow-abort"], "--allow-abort: expected --monitor with it"),
        (["--monitor-port", "0"], "--monitor-port: expected --monitor with it, got 0"),
        (["--monitor-hold-s", "1"], "--monitor-hold-s: expected --monitor with it, got 1.0"),
        (["--monitor", "--monitor-hold-s", "-1"], "--monitor-hold-s: expected"),
        (["--monitor", "--monitor-port", "70000"], "port: expected an integer in 0"),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for options, message in cases:
            out = runner.invoke(app, [*base, *options])
            assert out.exit_code == 2, (options, out.output)
            assert out.output.startswith("error: ") and message in out.output, out.output
        if importlib.util.find_spec("bokeh") is not None:
            with socket.socket() as busy:  # a port another program serves on
                busy.bind(("127.0.0.1", 0))
                busy.listen()
                port = str(busy.getsockname()[1])
                out = runner.invoke(app, [*base, "--monitor", "--monitor-port", port])
            assert out.exit_code == 2 and "--monitor-port: expected a free loopback TCP port" in out.output
        # without Bokeh: an error naming the extra, before a socket or a log exists
        monkeypatch.setitem(sys.modules, "bokeh", None)
        log = tmp_path / "server.h5"
        out = runner.invoke(app, [*base, "--monitor", "--log", str(log)])
        assert out.exit_code == 2 and "--monitor: expected the monitor extra" in out.output, out.output
        assert "stst[monitor]" in out.output and not log.exists()


def test_the_page_process_serves_the_frames_it_is_given(tmp_path):
    pytest.importorskip("bokeh", reason="the monitor extra (Bokeh) is not installed")
    asked = []
    page = PageProcess(fs=100.0, title="t", abort_key=bytes(range(32)), on_abort=asked.append)
    url = page.start(timeout_s=WAIT_S)  # bounds the wait; not a verdict
    try:
        assert page.operator_url == f"{url}#abort={bytes(range(32)).hex()}"
        with urllib.request.urlopen(url, timeout=WAIT_S) as response:  # bounds the wait; not a verdict
            assert response.status == 200
        x = np.zeros((10, 3))
        for k in range(5):  # (the puts' and the wait's timeouts: bounds on the waits; not verdicts)
            assert page.put(Frame(10 * k, 100.0, x, x, np.zeros(10), np.zeros(10), k, 5), timeout=WAIT_S)
        assert page.put(Frame(50, 100.0, x, x, np.zeros(10), np.zeros(10), 5, 5, "ok"), timeout=WAIT_S)
        assert page.wait_shown(60, "ok", timeout_s=WAIT_S)
    finally:
        page.stop(timeout_s=WAIT_S)  # bounds the wait for the child's end; not a verdict
    assert page._process.returncode == 0 and asked == [] and (page.offered, page.dropped) == (6, 0)


def _stopped(pid: int) -> bool:
    """Whether process ``pid`` is stopped (state ``T`` in /proc; True where there is no /proc to ask)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return True
    return stat.rpartition(")")[2].split()[0] == "T"


def test_the_page_process_drops_frames_and_never_waits_while_its_child_stalls():
    """A stopped child reads nothing: offers drop frames at once; the samples go with the next one taken.

    By structure, not by time: the child is stopped, so an offer that waited for room would never
    return, and each frame is larger than the socket's send buffer, so the first offer leaves
    the rest of its frame pending and every later one must be dropped: exactly 1 of 40 taken.
    """
    pytest.importorskip("bokeh", reason="the monitor extra (Bokeh) is not installed")
    page = PageProcess(fs=100.0)
    page.start(timeout_s=WAIT_S)  # bounds the wait; not a verdict
    room = page._socket.getsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF)
    rows = 2 * room // 64 + 1  # a frame's arrays alone (8 floats a row) twice the send buffer
    x, v = np.ones((rows, 3)), np.zeros(rows)
    taken = []
    try:
        os.kill(page.pid, signal.SIGSTOP)
        _wait(lambda: _stopped(page.pid))

        def offers():
            cursor = 0
            for k in range(40):  # a tap's offers: a dropped frame's rows go with the next one
                if page.offer(Frame(cursor, 100.0, x, x, v, v, k, 100)):
                    cursor += rows
                    taken.append(k)

        thread = threading.Thread(target=offers, daemon=True)
        thread.start()
        thread.join(WAIT_S)  # bounds the wait; not a verdict (a waiting offer would never return)
        assert not thread.is_alive(), "an offer waited for the stopped child"
        assert taken == [0] and (page.offered, page.dropped) == (40, 39)
        os.kill(page.pid, signal.SIGCONT)
        last = Frame(rows, 100.0, x, x, v, v, 100, 100, "ok")
        assert page.put(last, timeout=WAIT_S)  # sends the pending rest first, then waits for room
        assert page.wait_shown(2 * rows, "ok", timeout_s=WAIT_S)  # both frames' rows, none lost
    finally:
        os.kill(page.pid, signal.SIGCONT)
        page.stop(timeout_s=WAIT_S)  # bounds the wait for the child's end; not a verdict
    assert page._process.returncode == 0 and (page.offered, page.dropped) == (41, 39)


def test_cli_serve_monitor_serves_the_page_for_the_session(tmp_path, key_file):
    pytest.importorskip("bokeh", reason="the monitor extra (Bokeh) is not installed")
    config = _config(tmp_path, 1.0)
    argv = [*CLI, "serve", str(config), "--key-file", str(key_file), "--bind", "127.0.0.1:0", "--json"]
    argv += ["--watchdog-s", f"{WATCHDOG_S:g}"]
    argv += ["--monitor", "--monitor-port", "0", "--allow-abort", "--monitor-hold-s", "0.5"]
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines, url, page = [], None, None
        while url is None:
            line = process.stderr.readline()
            assert line, "".join(lines)
            lines.append(line)
            if match := PAGE_LINE.search(line):
                page = match[1]
            if match := re.search(r"listening on (udp://\S+)", line):
                url = match[1]
        assert page is not None, "".join(lines)
        with urllib.request.urlopen(page, timeout=WAIT_S) as response:  # served while the server waits
            assert response.status == 200 and "bokeh" in response.read().decode().lower()
        result = RealtimeClient(
            build(load_config(config)),
            config.read_bytes(),
            load_key(key_file),
            url,
            grace_s=0.05,
            abort_after=10**6,
        ).run()
        out, err = process.communicate(timeout=WAIT_S)  # bounds the wait; not a verdict
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, err
    assert result.summary["status"] == "ok" and json.loads(out)["status"] == "ok"


READOUT = """
const r = Bokeh.documents.length && Bokeh.documents[0].get_model_by_name('readout');
return r ? r.data.text.join(' | ') : '';
"""

PAGE_DT = 1 / 64
"""The page-button session's Δt: 64 TARGETs a second, so that after a stall of this machine the
client's catching up cannot overflow the server's socket (a lost TARGET trips STEP_ORDER)."""

PAGE_SESSION_S = 120.0
"""The page-button session's length: the abort ends it, however long this machine takes to click."""


def test_the_page_abort_button_trips_stst_serve_in_headless_chromium(
    tmp_path, key_file, chromium, abort_button
):
    """The operator's address opens the page; a click on its button trips the server, which ramps to rest.

    Only the click can end the session: a watchdog of a minute, a client that never gives up
    on late replies, a session far longer than the click can take, and a step rate whose TARGETs
    the server's socket holds through a stall.
    """
    pytest.importorskip("bokeh", reason="the monitor extra (Bokeh) is not installed")
    config = tmp_path / "paper.toml"
    config.write_text(paper_config(PAGE_DT, PAGE_SESSION_S))
    argv = [*CLI, "serve", str(config), "--key-file", str(key_file), "--bind", "127.0.0.1:0", "--json"]
    argv += ["--watchdog-s", f"{WATCHDOG_S:g}", "--monitor", "--monitor-port", "0", "--allow-abort"]
    argv += ["--monitor-hold-s", "3"]
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    driver = chromium
    try:
        lines, url, operator = [], None, None
        while url is None:
            line = process.stderr.readline()
            assert line, "".join(lines)
            lines.append(line)
            if match := re.search(r"stst serve --monitor: (\S+) \(abort enabled", line):
                operator = match[1]
            if match := re.search(r"listening on (udp://\S+)", line):
                url = match[1]
        driver.get(operator)
        button = _wait(lambda: abort_button(driver))
        test = build(load_config(config))
        client = RealtimeClient(
            test, config.read_bytes(), load_key(key_file), url, grace_s=0.05, abort_after=10**6
        )
        done = {}
        thread = threading.Thread(target=lambda: done.setdefault("result", client.run()), daemon=True)
        thread.start()
        _wait(lambda: "progress: 0.0 %" not in driver.execute_script(READOUT))  # the session runs
        button.click()
        thread.join(PAGE_SESSION_S + WAIT_S)  # bounds the wait; not a verdict
        assert not thread.is_alive(), "the client did not end"
        shown = _wait(lambda: "TRIPPED" in (text := driver.execute_script(READOUT)) and text)
        out, err = process.communicate(timeout=WAIT_S)  # bounds the wait; not a verdict
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 1, err
    summary = json.loads(out)
    trip = summary["trip"]
    assert summary["status"] == "aborted" and trip["reason"] == "OPERATOR", trip
    steps = round(PAGE_SESSION_S / PAGE_DT)
    assert trip["description"] == ABORT_TEXT and 0 < summary["steps_done"] < steps
    assert summary["max_command_step_m"] <= STEP_BOUND
    client_summary = done["result"].summary
    assert client_summary["trip"]["by"] == "server" and client_summary["trip"]["reason"] == "OPERATOR"
    assert f"INTERLOCK TRIPPED: {ABORT_TEXT}" in shown
