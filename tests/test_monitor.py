"""The live monitor (stst.monitor): the bounded buffer, replay, read-only page, and the page in headless Chromium.

No verdict here rests on how fast anything went: the tap's frame rate and pacing are counted
against a fake clock (:class:`FakeClock`, exact instants), "never blocks" is checked by structure
(a queue that fails if asked to wait), and the page in Chromium is judged by what it shows
(the run's own metrics to the digits shown, every batch sent drawn, in order, the trip's text).
The real clock appears only to bound a wait for the page (a failure to get there at all), never
to judge how long it took; the rates and latencies measured are in docs/monitor.md.
"""

from __future__ import annotations

import importlib.util
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from stst.cli import app
from stst.config import build, load_config
from stst.errors import ParameterError
from stst.metrics import delay
from stst.monitor import Frame, FrameBuffer, LoopTap, MonitorState, frames_from_result, replay
from stst.monitor.feed import DELAY_MAX_S, DELAY_WINDOW_S, PLOT_RATE_HZ

pytestmark = pytest.mark.usefixtures("page_at_normal_priority")  # the page gets CPU time on a loaded machine

SHORT = """
[test]
dt_s = 0.00390625
duration_s = {duration}
seed = 2
[structure]
preset = "paper-frame"
[specimen]
model = "rigid-mass"
mass_kg = 20.0
[table]
kind = "paper"
[controller]
kind = "tvc"
[motion]
synthetic = true
"""


def configured(tmp_path: Path, duration: float = 10.0, extra: str = "", name: str = "short.toml"):
    path = tmp_path / name
    path.write_text(SHORT.format(duration=duration) + extra)
    return path


def _frame(start: int, k: int = 4) -> Frame:
    x = np.zeros((k, 3))
    return Frame(start, 100.0, x, x, np.zeros(k), np.zeros(k), 1, 10)


class FakeClock:
    """A wall clock for a :class:`LoopTap` that moves only when the test moves it (exact instants).

    ``clock()`` reads it; ``clock.t = ...`` sets it; ``clock.sleep(s)`` (the tap's pacing) records
    ``s`` in :attr:`slept` and moves it on by ``s``.

    Examples
    --------
    >>> clock = FakeClock()
    >>> clock.sleep(0.25); clock(), clock.slept
    (0.25, [0.25])
    """

    def __init__(self, t: float = 0.0):
        self.t, self.slept = t, []

    def __call__(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.slept.append(seconds)
        self.t += seconds


class _NoWaitQueue(queue.Queue):
    """A :class:`queue.Queue` that fails the test when a producer asks to wait for room (``block=True``)."""

    def put(self, item, block=True, timeout=None):
        assert not block, "the buffer's offer asked to wait for room"
        super().put(item, block=False)


def test_buffer_drops_frames_and_never_blocks():
    # by structure, not by time: the buffer's queue fails if an offer ever asks to wait, and no
    # consumer runs, so a waiting offer could never return; 2 frames fit, 998 are dropped
    buffer = FrameBuffer(maxsize=2)
    buffer._queue = _NoWaitQueue(maxsize=2)
    taken = [buffer.offer(_frame(4 * i)) for i in range(1000)]
    assert taken[:2] == [True, True] and not any(taken[2:])
    assert buffer.dropped == 998 and buffer.offered == 1000
    assert [buffer.take(timeout=0).start for _ in range(2)] == [0, 4]  # the first two, in order
    assert buffer.take(timeout=0) is None
    with pytest.raises(ParameterError):
        FrameBuffer(maxsize=0)


def test_tap_drops_frames_never_samples(tmp_path):
    """A page that never takes a frame loses no sample: the next delivered frame carries them all."""
    test = build(load_config(configured(tmp_path, duration=2.0)))
    test.hybrid.engine = "python"
    buffer = FrameBuffer(maxsize=1)
    clock = FakeClock()  # the tap's wall clock, set to each step's simulated time: a run at real time
    tap = LoopTap(buffer, test.hybrid, clock=clock, sleep=clock.sleep)

    def observer(done, total, signals):
        clock.t = done * test.hybrid.dt
        tap(done, total, signals)

    result = test.run(observer=observer)
    # a frame every 13 steps (1/20 s of simulated time, here also of the clock): 512 // 13 offered,
    # the first taken, every later one dropped (the buffer held one frame all run long)
    assert tap.every == 13 and tap.total == 512
    assert buffer.offered == 512 // 13 == 39 and buffer.dropped == 38 and clock.slept == []
    first = buffer.take(timeout=0)
    assert (first.start, first.target.shape[0]) == (0, 13 * 8)
    state = MonitorState(fs=test.hybrid.fs)
    state.consume(first)  # the first frame ...
    tap.finish(result)  # ... and the rest of the run in the last
    last = buffer.take(timeout=0)
    assert last.start == 13 * 8 and last.start + last.target.shape[0] == result["fast"].n_samples
    state.consume(last)
    assert state.samples == result["fast"].n_samples and state.status == "ok"
    assert f"{state.numbers()['nrmse_d_pct']:.6f}" == f"{result.summary['tracking_d_nrmse_pct']:.6f}"


def _tap_run(clock, wall_per_step: float, steps: int = 64, speed=None):
    """Drive a LoopTap (16 steps a second, 4 frames a second) through ``steps`` steps on ``clock``.

    Before each call the clock reads ``done · wall_per_step`` plus what the tap has slept so far.
    Returns (the tap, the frames it offered, in order).
    """
    test = SimpleNamespace(fs=16.0, n=1, dt=1 / 16)
    buffer = FrameBuffer(maxsize=1000)
    tap = LoopTap(buffer, test, rate_hz=4.0, speed=speed, clock=clock, sleep=clock.sleep)
    x, v = np.zeros((steps + 1, 3)), np.zeros(steps + 1)
    for done in range(1, steps + 1):
        clock.t = done * wall_per_step + sum(clock.slept)
        tap(done, steps, (x, x, v, v))
    frames = []
    while (frame := buffer.take(timeout=0)) is not None:
        frames.append(frame)
    return tap, frames


def test_tap_sends_at_most_rate_hz_frames_per_second_of_its_clock():
    """The counter decides on simulated time; a run faster than real time is held to rate_hz on the clock."""
    # slower than real time (2 clock seconds a simulated one): a frame every 4 steps, as counted
    tap, frames = _tap_run(FakeClock(), wall_per_step=1 / 8)
    assert tap.every == 4 and [f.done for f in frames] == list(range(4, 65, 4))
    # 4 times faster than real time (the 64 steps take 1 s of the clock): the first frame at the
    # counter's step 4 (clock 1/16 s), the next at once (the slot it may go in is already due), then
    # one per 1/4 s of the clock: steps 20, 36, 52 (clock 5/16, 9/16, 13/16 s); 5 frames in 1 s
    tap, frames = _tap_run(FakeClock(), wall_per_step=1 / 64)
    assert [f.done for f in frames] == [4, 8, 20, 36, 52]
    assert [f.start for f in frames] == [0, 4, 8, 20, 36]  # each frame takes the samples since the last
    assert all(f.start + f.target.shape[0] == f.done for f in frames)
    # 40 clock seconds at that speed: one frame per 1/4 s, and the one ahead: 4 · 40 + 1
    tap, frames = _tap_run(FakeClock(), wall_per_step=1 / 64, steps=64 * 40)
    assert len(frames) == 4 * 40 + 1


@pytest.mark.parametrize("speed", [1.0, 0.5, 0.25])
def test_tap_paces_the_run_at_speed_times_its_clock(speed):
    # a loop that takes no time at all: the clock moves only while the tap sleeps; at each frame
    # (every 4 steps = 1/4 s simulated; at most real time, so the rate limit never holds one back)
    # it sleeps until the clock reads the step's simulated time over speed
    clock = FakeClock()
    tap, frames = _tap_run(clock, wall_per_step=0.0, speed=speed)
    assert [f.done for f in frames] == list(range(4, 65, 4))
    assert clock.slept == [0.25 / speed] * 16
    assert clock() == 64 * (1 / 16) / speed  # the run took its simulated 4 s over speed


def test_replay_of_a_saved_run_matches_its_metrics(tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(
        app, ["run", str(configured(tmp_path, 2.0)), "--out", str(out), "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    from stst.cli.monitor import load_run

    saved = load_run(out / "short.h5")
    frames = list(frames_from_result(saved))
    assert len(frames) == 41 and frames[-1].status == "ok"  # 4097 samples, 1/20 s each
    buffer, state = (
        FrameBuffer(maxsize=len(frames)),
        MonitorState(fs=2048.0, limits=saved.config["run"]["limits"]),
    )
    replay(frames, buffer, speed=100.0)
    while (frame := buffer.take(timeout=0)) is not None:
        state.consume(frame)
    n = state.numbers()
    assert n["samples"] == saved["fast"].n_samples
    assert f"{n['nrmse_d_pct']:.2f}" == f"{saved.summary['tracking_d_nrmse_pct']:.2f}"
    assert f"{n['nrmse_a_pct']:.2f}" == f"{saved.summary['tracking_a_nrmse_pct']:.2f}"
    assert set(n["envelope"]) == {"stroke", "velocity", "acceleration", "valve"}
    with pytest.raises(ParameterError, match="RUN_OR_LOG"):
        load_run(tmp_path / "absent.h5")


def test_cli_run_monitor_serves_the_page_while_the_run_goes(tmp_path):
    """``stst run --monitor``: the page (its own process) is served while the paced run goes; the run saves.

    The run's process is stopped (SIGSTOP) as soon as it names its page, before its paced 3 s can
    end, and let go once the page has answered: the page is served mid-run, by its own process,
    however slowly this machine answers.
    """
    pytest.importorskip("bokeh")
    out = tmp_path / "out"
    argv = [sys.executable, "-c", "from stst.cli import main; main()", "run", str(configured(tmp_path, 3.0))]
    argv += ["--out", str(out), "--no-progress", "--monitor", "--monitor-port", "0"]
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stderr.readline()
        match = re.search(
            r"stst run --monitor: (http://127\.0\.0\.1:\d+/) \(read-only; page process (\d+)\)", line
        )
        assert match, line + process.stderr.read()
        os.kill(process.pid, signal.SIGSTOP)  # the run holds still (its page process runs on)
        try:
            assert process.poll() is None, "the run ended before it could be held"
            assert int(match[2]) != process.pid
            with urllib.request.urlopen(match[1], timeout=120) as response:  # bounds the wait; not a verdict
                assert response.status == 200 and "bokeh" in response.read().decode().lower()
            assert process.poll() is None  # the run, held mid-way, has not ended
        finally:
            os.kill(process.pid, signal.SIGCONT)
        stdout, stderr = process.communicate(timeout=300)  # bounds the wait; not a verdict
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, stderr
    assert (out / "short.h5").exists()


def test_page_is_read_only_and_loopback_only():
    pytest.importorskip("bokeh")
    from bokeh.document import Document
    from bokeh.models import AbstractButton, InputWidget

    from stst.monitor.page import MonitorServer

    server = MonitorServer(FrameBuffer(), fs=2048.0, limits={"stroke_m": 0.1})
    doc = Document()
    server._document(doc)
    assert not list(doc.select({"type": AbstractButton})) and not list(doc.select({"type": InputWidget}))
    with pytest.raises(ParameterError, match="loopback"):
        MonitorServer(FrameBuffer(), fs=2048.0, address="192.168.1.10")


def test_abort_button_only_with_a_control_and_authenticated():
    """The button's requests are HMAC-SHA256 tagged with the abort key: forged, replayed, malformed ones are refused."""
    pytest.importorskip("bokeh")
    from bokeh.document import Document
    from bokeh.models import Button

    from stst.monitor.abort import ABORT_TEXT, AbortControl
    from stst.monitor.page import MonitorServer

    asked: list[str] = []
    control = AbortControl(asked.append)
    server = MonitorServer(FrameBuffer(), fs=2048.0, abort=control)
    assert server.operator_url.endswith(f"#abort={control.key.hex()}")
    doc = Document()
    server._document(doc)
    assert len(list(doc.select({"type": Button}))) == 1
    gate = doc.select_one({"name": "abort_gate"})
    nonce = gate.tags[0]
    other = AbortControl(asked.append)  # another run's key
    gate.tags = [nonce, 1, other.tag(nonce, 1)]
    gate.tags = [nonce, 0, "no key"]
    assert asked == [] and control.rejected == {"malformed": 1, "unauthenticated": 1, "replayed": 0}
    gate.tags = [nonce, 1, control.tag(nonce, 1)]
    assert asked == [ABORT_TEXT] and control.requested == ABORT_TEXT
    gate.tags = [nonce, 3, control.tag(nonce, 3)]  # a newer one: valid, but the action runs once
    gate.tags = [nonce, 2, control.tag(nonce, 2)]  # an older one: a replay
    assert asked == [ABORT_TEXT] and control.rejected["replayed"] == 1
    second = Document()  # a tag made for one page session is refused in another
    server._document(second)
    gate2 = second.select_one({"name": "abort_gate"})
    gate2.tags = [gate2.tags[0], 4, control.tag(nonce, 4)]
    assert control.rejected["unauthenticated"] == 2
    with pytest.raises(ParameterError, match="abort"):
        MonitorServer(FrameBuffer(), fs=2048.0, abort=asked.append)


def test_derived_abort_keys_differ_per_run():
    from stst.monitor.abort import AbortControl

    keys = {AbortControl.derived(bytes(range(32)), print).key for _ in range(3)}
    assert len(keys) == 3 and bytes(range(32)) not in keys
    with pytest.raises(ParameterError, match="protocol_key"):
        AbortControl.derived(b"short", print)


RECORDER = """
const s = Bokeh.documents[0].get_model_by_name('signals');
window.__updates = [];
s.streaming.connect(() => window.__updates.push(s.data.t[s.data.t.length - 1]));
return true;
"""
"""Record, in the browser, the time of the last plotted point after each batch of points the page draws."""

WAIT_S = 120.0
"""How long a wait for the page may last: it bounds the wait (a page that never gets there); not a verdict."""


def _wait(condition, timeout_s: float = WAIT_S):
    """Poll ``condition()`` until it is truthy (its value); fail if it never is within ``timeout_s``.

    The clock (time.monotonic) only bounds the wait: nothing is judged by how long it took.
    """
    deadline = time.monotonic() + timeout_s
    while not (value := condition()):
        assert time.monotonic() < deadline, f"the page never got there (waited {timeout_s:g} s)"
        time.sleep(0.05)
    return value


def _readout(driver) -> dict[str, str]:
    """The page's numbers, as the browser holds them: readout key to its text."""
    data = driver.execute_script("return Bokeh.documents[0].get_model_by_name('readout').data")
    return dict(zip(data["key"], data["text"], strict=True))


def _watch(driver, test):
    """Serve a page for ``test``, open it, run the test paced at real time; return result, tap, server."""
    from stst.monitor.page import MonitorServer

    buffer = FrameBuffer()
    server = MonitorServer(buffer, fs=test.hybrid.fs, limits=test.hybrid.table.limits)
    driver.get(server.start())
    _wait(
        lambda: driver.execute_script(
            "return !!(window.Bokeh && Bokeh.documents.length"
            " && Bokeh.documents[0].get_model_by_name('signals'))"
        )
    )
    driver.execute_script(RECORDER)
    test.hybrid.engine = "python"
    tap = LoopTap(buffer, test.hybrid, speed=1.0)  # paced on the real clock, as stst run --monitor runs
    result = test.run(observer=tap)
    tap.finish(result)
    return result, tap, server


def _drawn_to_the_end(driver, result, status: str):
    """Wait until the page has drawn the run's last point and shows ``status`` (a prefix); its readout.

    The last point plotted is at the last sample whose index is a multiple of fs/PLOT_RATE_HZ
    (docs/monitor.md: 50 points per second of signal); the page has then also counted, in its
    ``page updates`` line, every batch the browser drew.
    """
    fast = result["fast"]
    fs = 1.0 / fast.dt
    every = round(fs / PLOT_RATE_HZ)
    last_t = (fast.n_samples - 1) // every * every / fs

    def settled():
        updates = driver.execute_script("return window.__updates")
        shown = _readout(driver)
        counted = shown["updates"].removeprefix("page updates: ")
        done = (
            shown["status"].startswith(status)
            and updates
            and abs(updates[-1] - last_t) < 1e-9
            and counted == str(len(updates))
        )
        return (shown, updates) if done else None

    return _wait(settled)


ARTEFACTS = Path(__file__).resolve().parents[1] / "build" / "test-artefacts"
"""Where the page test leaves its screenshot (build/ is ignored by git)."""


def _keep_screenshot(driver, tmp_path) -> None:
    """Save the page's screenshot under tmp_path, then put it in ARTEFACTS in one rename (runs in parallel)."""
    shot = tmp_path / "monitor.png"
    driver.save_screenshot(str(shot))
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    staged = ARTEFACTS / f".monitor-{os.getpid()}-{threading.get_ident()}.png"
    shutil.copyfile(shot, staged)
    os.replace(staged, ARTEFACTS / "monitor.png")


def test_page_in_headless_chromium(tmp_path, chromium):
    """What the page shows: the run's own metrics, every batch of points in order, the trip's text.

    References: the run's summary and its ``fast`` group (NRMSE, error RMS, the delay over the
    page's last window, computed here from the signals), the interlock's trip in the summary.
    How fast the page draws is measured, never asserted (docs/monitor.md).
    """
    pytest.importorskip("bokeh")
    from stst.envelope import Trip

    driver = chromium
    # a 10 s run paced at real time: the plots advance, the page's numbers are the run's own metrics
    test = build(load_config(configured(tmp_path)))
    result, tap, server = _watch(driver, test)
    shown, updates = _drawn_to_the_end(driver, result, "status: ok")
    server.stop()
    assert len(updates) >= 2 and updates == sorted(set(updates))  # batches drawn in order, each one new
    summary, fast = result.summary, result["fast"]
    assert shown["status"] == "status: ok"
    assert shown["progress"] == f"progress: 100.0 %, t = {fast.n_samples * fast.dt:.2f} s"
    assert shown["nrmse_d"] == f"NRMSE d [%]: {summary['tracking_d_nrmse_pct']:.2f}"
    assert shown["nrmse_a"] == f"NRMSE a [%]: {summary['tracking_a_nrmse_pct']:.2f}"
    error_mm = 1e3 * np.sqrt(np.mean((fast["table_d"] - fast["target_d"]) ** 2))
    assert shown["error_rms"] == f"error RMS [mm]: {error_mm:.4f}"
    window = round(DELAY_WINDOW_S * test.hybrid.fs)  # the page's delay: the last window of the run
    lag = delay(
        fast["target_d"][-window:], fast["table_d"][-window:], test.hybrid.fs, max_delay_s=DELAY_MAX_S
    )
    assert shown["delay_ms"] == f"delay [ms]: {1e3 * lag:.2f}"

    # an envelope violation: a 10 mm stroke limit (the ground's peak, 7.2 mm, is inside it; the
    # interface's, 12.7 mm, is not) trips the interlock; the page says so, with the trip
    config = configured(tmp_path, 10.0, "[table.limits]\nstroke_m = 0.01\n", "trip.toml")
    result, tap, server = _watch(driver, build(load_config(config)))
    try:
        trip = result.summary["abort"]  # the measured stroke, or a command beyond it, refused
        assert result.summary["status"] == "aborted"
        assert trip["limit"] == "stroke" or (trip["limit"], trip.get("quantity")) == (
            "target_out_of_range",
            "displacement",
        )
        shown, updates = _drawn_to_the_end(driver, result, "INTERLOCK TRIPPED")
        assert shown["status"] == f"INTERLOCK TRIPPED: {Trip(**trip).describe()} (aborted)"
        assert f"t = {trip['time_s']:.3f} s" in shown["status"]
        assert shown["safety"].startswith("interlock: TRIPPED")
        assert shown["nrmse_d"] == "NRMSE d [%]: — (run aborted)"  # as the summary: no tracking quoted
        assert len(updates) >= 2 and updates == sorted(set(updates))
        _keep_screenshot(driver, tmp_path)
    finally:
        server.stop()


def test_abort_button_in_headless_chromium(chromium, abort_button):
    """The page signs a click with the key in its address (Web Crypto); Python checks the tag: one abort."""
    pytest.importorskip("bokeh")
    from stst.monitor.abort import ABORT_TEXT, AbortControl
    from stst.monitor.page import MonitorServer

    driver = chromium
    asked: list[str] = []
    control = AbortControl(asked.append)
    server = MonitorServer(FrameBuffer(), fs=2048.0, abort=control)
    try:
        server.start()
        # without the key (refused as malformed: the page has none to sign with), then with it
        clicks = ((server.url, lambda: sum(control.rejected.values())), (server.operator_url, lambda: asked))
        for url, heard in clicks:
            driver.get(url)
            driver.refresh()  # a new fragment alone does not reload the page
            _wait(lambda: abort_button(driver)).click()
            _wait(heard)  # the click's request has reached Python
        assert asked == [ABORT_TEXT]
        assert control.rejected == {"malformed": 1, "unauthenticated": 0, "replayed": 0}
        assert "REQUESTED" in _wait(
            lambda: "REQUESTED" in _readout(driver)["abort"] and _readout(driver)["abort"]
        )
    finally:
        server.stop()


def test_cli_monitor_replays_and_stops(tmp_path):
    pytest.importorskip("bokeh")
    out = tmp_path / "out"
    assert (
        CliRunner()
        .invoke(app, ["run", str(configured(tmp_path, 1.0)), "--out", str(out), "--no-progress"])
        .exit_code
        == 0
    )
    done = {}
    thread = threading.Thread(
        target=lambda: done.update(
            r=CliRunner().invoke(
                app, ["monitor", str(out / "short.h5"), "--port", "0", "--speed", "10", "--hold-s", "0.2"]
            )
        ),
        daemon=True,
    )
    thread.start()
    thread.join(WAIT_S)  # bounds the wait; not a verdict
    assert not thread.is_alive(), "stst monitor did not stop after its replay"
    assert done["r"].exit_code == 0, done["r"].output
    assert "http://127.0.0.1:" in done["r"].output


class BenchClock:
    """A fake of :data:`stst.bench.clock` that moves only as the fake runs below say (exact instants).

    The durations are binary fractions, so that every instant, difference and quotient below is
    exact in floating point and ``==`` is the right comparison.
    """

    def __init__(self):
        self.t = 1.0

    def __call__(self) -> float:
        return self.t


class ScriptedSink:
    """The page a monitored run feeds (the fake of ``_monitor_attached``'s): each offer takes ``tap_s`` of the clock."""

    def __init__(self, clock: BenchClock, tap_s: float, dropped: int):
        self.clock, self.tap_s, self.dropped, self.offered = clock, tap_s, dropped, 0

    def offer(self, frame) -> bool:
        self.offered += 1
        self.clock.t += self.tap_s
        return True


class ScriptedTest:
    """A test whose runs take scripted durations of a :class:`BenchClock` (for ``monitor_benchmark``).

    A run without an observer takes the next of ``plain``; one with an observer takes the next
    of ``tapped``, of which the tap's one call (one frame offered to the sink) takes that run's
    sink's ``tap_s``. The 1 s run that compiles the kernels takes 100 s: were it timed, every
    figure would show it. :attr:`runs` records ``'compile'``, ``'plain'``, ``'monitored'`` in order.
    """

    fs, n, dt, table = 2048.0, 8, 1 / 256, None

    def __init__(self, clock: BenchClock, plain, tapped):
        self.clock, self.plain, self.tapped = clock, list(plain), list(tapped)
        self.runs: list[str] = []
        self.sinks: list[ScriptedSink] = []

    def run(self, ground, duration, observer=None):
        from stst.bench import MONITOR_SECONDS

        if duration == 1.0:
            self.runs.append("compile")
            self.clock.t += 100.0
            return
        assert duration == MONITOR_SECONDS
        if observer is None:
            self.runs.append("plain")
            self.clock.t += self.plain.pop(0)
            return
        self.runs.append("monitored")
        tap_s = self.sinks[-1].tap_s
        self.clock.t += self.tapped.pop(0) - tap_s
        x, v = np.zeros((1000, 3)), np.zeros(1000)
        observer(20, 1280, (x, x, v, v))  # the tap's first frame is due (its counter: 13 steps)


def test_monitor_benchmark_reports_the_loops_factor_with_and_without_the_monitor(monkeypatch):
    """``stst bench``'s monitor keys from scripted durations: the fastest of each kind, in alternating pairs.

    Reference: the script, worked out by hand. Three pairs of 10 s runs, in the documented order
    (plain, monitored), (monitored, plain), (plain, monitored). Plain runs take 2.25, 2.0, 2.125 s:
    the fastest is 2.0 s, the second pair's; monitored runs take 2.5, 2.375, 2.125 s: the fastest
    is 2.125 s, the third pair's. So ``realtime_factor_unmonitored`` = 10/2.0 = 5.0,
    ``realtime_factor_monitored`` = 10/2.125 = 80/17, ``monitor_overhead_pct`` = 100·(2.125/2.0 − 1)
    = 6.25. The tap's calls take 0.125, 0.0625, 0.25 s: the least, 0.0625 s (of the second
    monitored run, not the fastest one), over the fastest plain run: ``monitor_tap_pct`` = 3.125.
    ``monitor_frames_dropped`` is the last monitored run's page's count (9, where the others have
    4 and 1).
    """
    import stst.bench as bench
    import stst.experiments.earthquake

    with pytest.raises(ParameterError, match="repeat"):
        bench.monitor_benchmark(repeat=0)
    clock = BenchClock()
    test = ScriptedTest(clock, plain=[2.25, 2.0, 2.125], tapped=[2.5, 2.375, 2.125])
    script = iter([(0.125, 4), (0.0625, 1), (0.25, 9)])  # each monitored run's tap seconds and drops
    attached = []

    @contextmanager
    def monitor_attached(_test, page_server):
        assert _test is test
        attached.append(page_server)
        test.sinks.append(ScriptedSink(clock, *next(script)))
        yield test.sinks[-1]

    monkeypatch.setattr(bench, "clock", clock)
    monkeypatch.setattr(bench, "_ground", lambda seconds: "ground")
    monkeypatch.setattr(stst.experiments.earthquake, "paper_specimen", lambda **_: "specimen")
    monkeypatch.setattr(bench, "_paper_stst", lambda specimen, engine: test)
    monkeypatch.setattr(bench, "_monitor_attached", monitor_attached)
    r = bench.monitor_benchmark(repeat=3)
    assert test.runs == ["compile", "plain", "monitored", "monitored", "plain", "plain", "monitored"]
    assert [sink.offered for sink in test.sinks] == [1, 1, 1]  # the tap timed is the one feeding the page
    page_server = importlib.util.find_spec("bokeh") is not None
    assert sorted(r) == sorted(bench.MONITOR_KEYS) and attached == [page_server] * 3
    assert r == {
        "monitor_overhead_pct": 6.25,
        "monitor_tap_pct": 3.125,
        "realtime_factor_monitored": 80 / 17,
        "realtime_factor_unmonitored": 5.0,
        "monitor_frames_dropped": 9,
        "monitor_page_server": page_server,
    }
