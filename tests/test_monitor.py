"""The live monitor (stst.monitor): the bounded buffer, replay, read-only page, and the page in headless Chromium."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from stst.cli import app
from stst.config import build, load_config
from stst.errors import ParameterError
from stst.metrics import delay
from stst.monitor import Frame, FrameBuffer, LoopTap, MonitorState, frames_from_result, replay
from stst.monitor.feed import DELAY_MAX_S, DELAY_WINDOW_S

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


def test_buffer_drops_frames_and_never_blocks():
    buffer = FrameBuffer(maxsize=2)
    start = time.perf_counter()
    taken = [buffer.offer(_frame(4 * i)) for i in range(1000)]
    assert time.perf_counter() - start < 0.5
    assert taken[:2] == [True, True] and not any(taken[2:])
    assert buffer.dropped == 998 and buffer.offered == 1000
    with pytest.raises(ParameterError):
        FrameBuffer(maxsize=0)


def test_tap_drops_frames_never_samples(tmp_path):
    """A page that never takes a frame loses no sample: the next delivered frame carries them all."""
    test = build(load_config(configured(tmp_path, duration=2.0)))
    test.hybrid.engine = "python"
    buffer = FrameBuffer(maxsize=1)
    tap = LoopTap(buffer, test.hybrid, rate_hz=1000.0)  # a frame every step (as fast as the loop goes)
    result = test.run(observer=tap)
    assert buffer.dropped > 30  # the buffer held one frame all run long
    state = MonitorState(fs=test.hybrid.fs)
    state.consume(buffer.take(timeout=0))  # the first frame ...
    tap.finish(result)  # ... and the rest of the run in the last
    state.consume(buffer.take(timeout=1.0))
    assert state.samples == result["fast"].n_samples and state.status == "ok"
    assert f"{state.numbers()['nrmse_d_pct']:.6f}" == f"{result.summary['tracking_d_nrmse_pct']:.6f}"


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
    """``stst run --monitor``: the page (its own process) is served while the paced run goes; the run saves."""
    pytest.importorskip("bokeh")
    out = tmp_path / "out"
    argv = [sys.executable, "-c", "from stst.cli import main; main()", "run", str(configured(tmp_path, 3.0))]
    argv += ["--out", str(out), "--no-progress", "--monitor", "--monitor-port", "0"]
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stderr.readline()
        match = re.search(
            r"stst run --monitor: (http://127\.0\.0\.1:\d+/) \(read-only; page process \d+\)", line
        )
        assert match, line + process.stderr.read()
        with urllib.request.urlopen(match[1], timeout=10) as response:  # while the run goes (3 s, paced)
            assert response.status == 200 and "bokeh" in response.read().decode().lower()
        assert process.poll() is None
        stdout, stderr = process.communicate(timeout=60)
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
const D = Bokeh.documents[0], s = D.get_model_by_name('signals'), r = D.get_model_by_name('readout');
window.__updates = [];
s.streaming.connect(() => window.__updates.push([Date.now(), s.data.t[s.data.t.length - 1]]));
window.__trip = null;
r.change.connect(() => { if (window.__trip === null && r.data.text[0].includes('TRIPPED')) window.__trip = Date.now(); });
return true;
"""


def _wait(driver, condition, timeout: float = 10.0):
    """Poll ``condition()`` until it is truthy (its value) or fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while not (value := condition()):
        assert time.monotonic() < deadline, "the page did not get there in time"
        time.sleep(0.05)
    return value


def _readout(driver) -> dict[str, str]:
    """The page's numbers, as the browser holds them: readout key to its text."""
    data = driver.execute_script("return Bokeh.documents[0].get_model_by_name('readout').data")
    return dict(zip(data["key"], data["text"], strict=True))


def _watch(driver, test, speed: float = 1.0):
    """Serve a page for ``test``, open it, run the test paced; return result, tap, server, epoch offset."""
    from stst.monitor.page import MonitorServer

    buffer = FrameBuffer()
    server = MonitorServer(buffer, fs=test.hybrid.fs, limits=test.hybrid.table.limits)
    driver.get(server.start())
    deadline = time.monotonic() + 15.0
    while not driver.execute_script(
        "return !!(window.Bokeh && Bokeh.documents.length && Bokeh.documents[0].get_model_by_name('signals'))"
    ):
        assert time.monotonic() < deadline, "the page did not load"
        time.sleep(0.1)
    driver.execute_script(RECORDER)
    test.hybrid.engine = "python"
    tap = LoopTap(buffer, test.hybrid, speed=speed)
    offset = time.time() - time.monotonic()
    result = test.run(observer=tap)
    tap.finish(result)
    time.sleep(0.5)
    return result, tap, server, offset


ARTEFACTS = Path(__file__).resolve().parents[1] / "build" / "test-artefacts"
"""Where the page test leaves its screenshot (build/ is ignored by git)."""

TRIES = 3
"""Trips timed: the best counts (a latency through a shared scheduler; every one is printed)."""


def test_page_in_headless_chromium(tmp_path, chromium):
    pytest.importorskip("bokeh")
    driver = chromium
    # a 10 s run paced at real time: the plots update, the page's numbers are the run's own metrics
    test = build(load_config(configured(tmp_path)))
    result, tap, server, offset = _watch(driver, test)
    updates = driver.execute_script("return window.__updates")
    t0 = (tap.started + offset) * 1e3
    during = [(wall, t) for wall, t in updates if t0 + 1e3 <= wall <= t0 + 9e3]  # 8 s of the run
    rate = len(during) / 8.0  # drawn by the browser
    shown = _readout(driver)
    sent = int(shown["updates"].split()[-1])
    sent_rate = sent / (tap.last_call - tap.started + 0.5)  # sent by the server
    print(f"page updates while running: {sent_rate:.1f} per second sent, {rate:.1f} drawn by the browser")
    # 15.7-17.6 sent, 17.0-18.6 drawn per second on an idle 2-core machine, 8.6-13 beside other work
    # (docs/monitor.md); the bounds leave room for a loaded machine
    assert sent_rate >= 5.0
    assert rate >= 3.0
    assert during[-1][1] > during[0][1] + 2.0  # the plots advance with the run
    summary = result.summary
    assert shown["nrmse_d"] == f"NRMSE d [%]: {summary['tracking_d_nrmse_pct']:.2f}"
    assert shown["nrmse_a"] == f"NRMSE a [%]: {summary['tracking_a_nrmse_pct']:.2f}"
    assert shown["status"] == "status: ok"
    fast = result["fast"]
    error_mm = 1e3 * np.sqrt(np.mean((fast["table_d"] - fast["target_d"]) ** 2))
    assert shown["error_rms"] == f"error RMS [mm]: {error_mm:.4f}"
    window = round(DELAY_WINDOW_S * test.hybrid.fs)  # the page's delay: the last window of the run
    lag = delay(
        fast["target_d"][-window:], fast["table_d"][-window:], test.hybrid.fs, max_delay_s=DELAY_MAX_S
    )
    assert shown["delay_ms"] == f"delay [ms]: {1e3 * lag:.2f}"
    server.stop()

    # an envelope violation: a 5 mm stroke limit trips the interlock; the page says so within 0.5 s
    config = configured(tmp_path, 10.0, "[table.limits]\nstroke_m = 0.005\n", "trip.toml")
    latencies = []
    for _ in range(TRIES):
        result, tap, server, offset = _watch(driver, build(load_config(config)))
        trip = result.summary["abort"]
        assert trip is not None and trip["limit"] == "stroke"
        shown = driver.execute_script("return window.__trip")
        assert shown is not None, "the page never showed the trip"
        readout = _readout(driver)
        assert readout["status"].startswith("INTERLOCK TRIPPED: aborted at t = ")
        assert readout["nrmse_d"] == "NRMSE d [%]: — (run aborted)"  # as the summary: no tracking quoted
        tripped_at = (tap.last_call + offset) * 1e3  # the loop's last step: the one that tripped
        latencies.append(shown - tripped_at)
        print(f"trip at t = {trip['time_s']:.3f} s shown {latencies[-1]:.0f} ms after it")
        if latencies[-1] <= 500.0:
            break
        server.stop()
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    driver.save_screenshot(str(ARTEFACTS / "monitor.png"))
    print(f"screenshot: {ARTEFACTS / 'monitor.png'}")
    server.stop()
    assert min(latencies) <= 500.0, latencies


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
        for url in (server.url, server.operator_url):  # without the key, then with it
            driver.get(url)
            driver.refresh()  # a new fragment alone does not reload the page
            _wait(driver, lambda: abort_button(driver)).click()
            _wait(driver, lambda: asked or sum(control.rejected.values()) >= 1)
        assert asked == [ABORT_TEXT]
        assert control.rejected == {"malformed": 1, "unauthenticated": 0, "replayed": 0}
        assert "REQUESTED" in _wait(
            driver, lambda: "REQUESTED" in _readout(driver)["abort"] and _readout(driver)["abort"]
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
        )
    )
    thread.start()
    thread.join(20.0)
    assert done["r"].exit_code == 0, done["r"].output
    assert "http://127.0.0.1:" in done["r"].output


def test_monitor_benchmark_reports_the_loops_factor_with_and_without_the_monitor():
    """``stst bench``'s monitor keys: both factors, the overhead their ratio gives, the tap's share (no timing bound)."""
    from stst.bench import MONITOR_KEYS, monitor_benchmark

    with pytest.raises(ParameterError, match="repeat"):
        monitor_benchmark(repeat=0)
    r = monitor_benchmark(repeat=1)
    assert sorted(r) == sorted(MONITOR_KEYS)
    assert r["monitor_page_server"] is (importlib.util.find_spec("bokeh") is not None)
    ratio = r["realtime_factor_unmonitored"] / r["realtime_factor_monitored"]
    assert r["monitor_overhead_pct"] == pytest.approx(100.0 * (ratio - 1.0), rel=1e-9)
    assert 0.0 < r["monitor_tap_pct"] < 100.0 and r["monitor_frames_dropped"] >= 0  # a starved page drops
