"""The live monitor of the real-time table server: ``stst serve --monitor`` and its feed, ServerTap.

References: the server's own run log (every sample it commanded, docs/realtime.md), against which
the frames the page's state receives must miss no sample and give the same NRMSE (docs/monitor.md:
frames are dropped, samples never); the interlock's ramp to rest (tests/test_realtime.py's checks)
for an abort from the page.

Each session runs the server on a thread of this process (the tap lives in the server's process)
and the client (stst.realtime.client) on the main thread, on loopback, with a generous grace, a
policy that never gives up and a 2 s watchdog, so that this two-core machine's stalls only make
samples late: nothing here depends on timing but the order of events.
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

pytestmark = pytest.mark.filterwarnings("ignore::stst.specimens.ModelValidityWarning")

DT = 1 / 256
FS = 2048.0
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


class Consumer:
    """The page's side without the page: takes every frame into a MonitorState (slowly, if asked)."""

    def __init__(self, buffer, fs, limits, pause_s=0.0):
        self.buffer, self.pause_s = buffer, pause_s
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
                time.sleep(self.pause_s)

    def drain(self):
        """Stop the thread, then take the frames left here."""
        self.stop.set()
        self.thread.join(5.0)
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
    thread.join(30.0)
    assert not thread.is_alive(), "the server did not end its session"
    return done["summary"], result


def _session(tmp_path, key_file, duration_s, maxsize=8, pause_s=0.0, during=None):
    """One monitored session: the server (and its tap) on a thread, the client here.

    ``during(server, tap)``, if given, runs on a third thread once the session has begun.
    Returns (server summary, client result, consumer, tap, buffer, log).
    """
    config = _config(tmp_path, duration_s)
    test = build(load_config(config))
    key = load_key(key_file)
    log_path = tmp_path / "server.h5"
    server = TableServer(test, config.read_bytes(), key, bind="127.0.0.1:0", watchdog_s=2.0, log=log_path)
    buffer = FrameBuffer(maxsize)
    tap = ServerTap(buffer, server)
    consumer = Consumer(buffer, test.hybrid.fs, test.hybrid.table.limits, pause_s)

    def serve():
        summary = server.serve()
        tap.finish(summary)
        return summary

    helper = None
    if during is not None:
        helper = threading.Thread(target=during, args=(server, tap), daemon=True)
        helper.start()
    summary, result = _against(server, config, key_file, serve)
    if helper is not None:
        helper.join(10.0)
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
    ("maxsize", "pause_s"), [(8, 0.0), (1, 0.15)], ids=["buffer-8", "buffer-1-slow-page"]
)
def test_the_frames_carry_every_sample_the_server_commanded(tmp_path, key_file, maxsize, pause_s):
    summary, result, consumer, tap, buffer, log = _session(tmp_path, key_file, 1.5, maxsize, pause_s)
    assert summary["status"] == "ok" and result.summary["status"] == "ok"
    # the log holds one row per call plus the servo table's last row (the offline loop's n·steps + 1)
    assert summary["samples"] == 384 * 8 and len(log.groups["fast"]) == summary["samples"] + 1
    _check_frames_cover_the_log(consumer, log)
    state = consumer.state
    assert state.status == "ok" and state.trip is None
    assert (state.done, state.total) == (384, 384)
    if maxsize == 1:  # a slow page: frames were dropped, and their samples came with the next
        assert buffer.dropped > 0 and len(consumer.frames) < buffer.offered
    else:  # some 20 frames a second of samples
        assert buffer.dropped == 0 and 25 <= len(consumer.frames) <= 35
    link, watchdog = state.extra["link"], state.extra["watchdog"]
    accepted = summary["counters"]["accepted"]
    assert f"accepted {accepted}, rejected none, lost 0" in link  # HELLO, 384 TARGETs, BYE
    assert "round trip: measured by the client (stst run --realtime)" in link
    assert f"deadline misses (samples > 1/fs late) {summary['late_samples']}" in link
    assert watchdog == "off (session ok)"
    running = [f.extra for f in consumer.frames if f.status == "running"]
    assert running and all("p50" in e["link"] for e in running)
    assert any(re.match(r"armed, 2\.000 s; last TARGET \d+\.\d ms ago", e["watchdog"]) for e in running)


def _abort_when(steps, how):
    def during(server, tap):
        end = time.monotonic() + 30.0
        while server.steps_done < steps and time.monotonic() < end:
            time.sleep(0.01)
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
        tmp_path, key_file, 3.0, during=_abort_when(128, _through_the_page_control)
    )
    trip = summary["trip"]
    assert summary["status"] == "aborted" and trip["reason"] == "OPERATOR"
    assert trip["description"] == ABORT_TEXT and tap.abort_text == ABORT_TEXT
    assert 128 <= summary["steps_done"] < 768 and 0.5 <= trip["time_s"] < 3.0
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
        test, config.read_bytes(), load_key(key_file), bind="127.0.0.1:0", watchdog_s=2.0, monitor=monitor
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
    time.sleep(0.2)
    assert thread.is_alive()  # waiting for a HELLO
    started = time.monotonic()
    tap.request_abort("stop")
    tap.request_abort("later")  # the first request wins
    thread.join(5.0)
    assert not thread.is_alive() and time.monotonic() - started < 1.0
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
    server = TableServer(test, config.read_bytes(), load_key(key_file), bind="127.0.0.1:0", watchdog_s=2.0)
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
    url = page.start()
    try:
        assert page.operator_url == f"{url}#abort={bytes(range(32)).hex()}"
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        x = np.zeros((10, 3))
        for k in range(5):
            assert page.put(Frame(10 * k, 100.0, x, x, np.zeros(10), np.zeros(10), k, 5), timeout=5.0)
        assert page.put(Frame(50, 100.0, x, x, np.zeros(10), np.zeros(10), 5, 5, "ok"), timeout=5.0)
        assert page.wait_shown(60, "ok", timeout_s=10.0)
    finally:
        page.stop()
    assert page._process.returncode == 0 and asked == [] and (page.offered, page.dropped) == (6, 0)


def test_the_page_process_drops_frames_and_never_waits_while_its_child_stalls():
    """A stopped child reads nothing: offers drop frames at once; the samples go with the next one taken."""
    pytest.importorskip("bokeh", reason="the monitor extra (Bokeh) is not installed")
    page = PageProcess(fs=100.0)
    page.start()
    rows = 2000  # some 130 kB a frame: the socket pair holds a few
    x, v = np.ones((rows, 3)), np.zeros(rows)
    try:
        os.kill(page.pid, signal.SIGSTOP)
        cursor, slowest = 0, 0.0
        for k in range(40):  # a tap's offers: a dropped frame's rows go with the next one
            frame = Frame(cursor, 100.0, x, x, v, v, k, 100)
            start = time.perf_counter()
            if page.offer(frame):
                cursor += rows
            slowest = max(slowest, time.perf_counter() - start)
        assert page.dropped > 30 and page.offered == 40
        assert slowest < 0.1  # never waits (a pickle and a send of 130 kB: about 1 ms)
        os.kill(page.pid, signal.SIGCONT)
        last = Frame(cursor, 100.0, x, x, v, v, 100, 100, "ok")
        assert page.put(last, timeout=10.0)  # sends the pending rest first, then waits for room
        assert page.wait_shown(cursor + rows, "ok", timeout_s=10.0)
    finally:
        os.kill(page.pid, signal.SIGCONT)
        page.stop()
    assert page._process.returncode == 0


def test_cli_serve_monitor_serves_the_page_for_the_session(tmp_path, key_file):
    pytest.importorskip("bokeh", reason="the monitor extra (Bokeh) is not installed")
    config = _config(tmp_path, 1.0)
    argv = [*CLI, "serve", str(config), "--key-file", str(key_file), "--bind", "127.0.0.1:0", "--json"]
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
        with urllib.request.urlopen(page, timeout=10) as response:  # served while the server waits
            assert response.status == 200 and "bokeh" in response.read().decode().lower()
        result = RealtimeClient(
            build(load_config(config)),
            config.read_bytes(),
            load_key(key_file),
            url,
            grace_s=0.05,
            abort_after=10**6,
        ).run()
        out, err = process.communicate(timeout=60)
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


def _wait(condition, timeout_s=30.0):
    deadline = time.monotonic() + timeout_s
    while not (value := condition()):
        assert time.monotonic() < deadline, "not there in time"
        time.sleep(0.05)
    return value


def test_the_page_abort_button_trips_stst_serve_in_headless_chromium(
    tmp_path, key_file, chromium, abort_button
):
    """The operator's address opens the page; a click on its button trips the server, which ramps to rest."""
    pytest.importorskip("bokeh", reason="the monitor extra (Bokeh) is not installed")
    config = _config(tmp_path, 30.0)
    argv = [*CLI, "serve", str(config), "--key-file", str(key_file), "--bind", "127.0.0.1:0", "--json"]
    argv += ["--watchdog-s", "2", "--monitor", "--monitor-port", "0", "--allow-abort"]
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
        client = RealtimeClient(
            build(load_config(config)),
            config.read_bytes(),
            load_key(key_file),
            url,
            grace_s=0.05,
            abort_after=10**6,
        )
        done = {}
        thread = threading.Thread(target=lambda: done.setdefault("result", client.run()), daemon=True)
        thread.start()
        _wait(lambda: "progress: 0.0 %" not in driver.execute_script(READOUT))  # the session runs
        button.click()
        thread.join(60.0)
        shown = _wait(lambda: "TRIPPED" in (text := driver.execute_script(READOUT)) and text, timeout_s=10.0)
        out, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 1, err
    summary = json.loads(out)
    trip = summary["trip"]
    if trip["reason"] in ("STEP_ORDER", "WATCHDOG") and done["result"].summary["missed_deadlines"] > 100:
        # Chromium, the page, the server and the client on two vCPUs: a stall of the machine lost
        # TARGETs (or starved the client) and tripped the server before the click's request came
        pytest.xfail(f"the machine stalled: {trip['description']} before the abort")
    assert summary["status"] == "aborted" and trip["reason"] == "OPERATOR", trip
    assert trip["description"] == ABORT_TEXT and summary["steps_done"] < 7680
    assert summary["max_command_step_m"] <= STEP_BOUND
    client_summary = done["result"].summary
    assert client_summary["trip"]["by"] == "server" and client_summary["trip"]["reason"] == "OPERATOR"
    assert f"INTERLOCK TRIPPED: {ABORT_TEXT}" in shown
