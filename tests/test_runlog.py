"""Crash-safe run logs: round trip, live SWMR reading, SIGKILL, the context manager, Result conversion."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pandas as pd
import pytest

from stst.errors import ParameterError
from stst.realtime.runlog import INCOMPLETE, LogGroup, RunLog, read_log
from stst.results import load_hdf5

GROUPS = {
    "step": LogGroup(dt=1e-3, columns={"d": "m", "v": "m/s", "f": "N"}),
    "sample": LogGroup(dt=1 / 2048, columns={"a": "m/s^2"}, t0=0.25),
}

needs_sigkill = pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="no SIGKILL on this platform")

# The child's writer: a 'step' row every 1 ms (k, its wall time, sin k) until it is killed.
WRITER = r"""
import sys, time
import numpy as np
from stst.realtime.runlog import RunLog, LogGroup
groups = {"step": LogGroup(1e-3, {"k": "1", "wall": "s", "x": "m"}), "sample": LogGroup(5e-4, {"k": "1"})}
log = RunLog(sys.argv[1], groups, role="server", config={"dt": 1e-3}, flush_s=float(sys.argv[2]))
print("ready", flush=True)
start, k = time.monotonic(), 0
while True:
    log.append("step", [k, time.time(), np.sin(k)])
    log.append("sample", [[2 * k], [2 * k + 1]])
    k += 1
    if sys.argv[3] == "paced":
        time.sleep(max(0.0, start + k * 1e-3 - time.monotonic()))
"""


def _start_writer(path, flush_s=0.5, paced=True) -> subprocess.Popen:
    child = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(path), str(flush_s), "paced" if paced else "flat-out"],
        stdout=subprocess.PIPE,
    )
    assert child.stdout.readline() == b"ready\n"
    return child


def _kill(child: subprocess.Popen) -> float:
    killed_at = time.time()
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=10)
    child.stdout.close()
    assert child.returncode == -signal.SIGKILL
    return killed_at


@pytest.fixture(scope="module")
def killed_log(tmp_path_factory):
    """A writer watched live until the reader has seen its rows grow 3 times, then SIGKILLed.

    Returns (path, row counts seen live, kill time). The clock only bounds the watch (60 s, a
    starved writer); what is checked is what the reader saw, never how fast it came.
    """
    if not hasattr(signal, "SIGKILL"):
        pytest.skip("no SIGKILL on this platform")
    path = tmp_path_factory.mktemp("killed") / "server.h5"
    child = _start_writer(path)
    seen = []
    try:
        deadline = time.monotonic() + 60.0  # bounds the watch; not a verdict
        while len(set(seen)) < 4 and time.monotonic() < deadline:
            seen.append(len(read_log(path).groups["step"]))
            time.sleep(0.25)
    finally:
        killed_at = _kill(child)
    return path, seen, killed_at


def test_round_trip_keeps_values_units_rates_and_metadata(tmp_path):
    path = tmp_path / "client.h5"
    rng = np.random.default_rng(0)
    step = rng.standard_normal((1500, 3))
    step[3] = [np.nan, np.inf, -np.inf]  # a diverging run is logged as it is
    sample = rng.standard_normal((700, 1))
    with RunLog(
        path, GROUPS, role="client", config={"dt": 1e-3, "motion": "El Centro"}, late_reply_policy="hold"
    ) as log:
        log.append("step", step[:1000])
        for row in step[1000:]:
            log.append("step", row)
        log.append("sample", sample)
        log.close("aborted", {"status": "aborted", "abort": {"limit": "stroke"}, "counters": {"lost": 2}})
    run = read_log(path)
    assert run.finished and run.status == "aborted"
    assert run.summary == {"abort": {"limit": "stroke"}, "counters": {"lost": 2}}
    assert run.role == "client" and run.late_reply_policy == "hold"
    assert run.config == {"dt": 1e-3, "motion": "El Centro"}
    assert list(run.groups["step"].columns) == ["d", "v", "f"]
    stored = run.groups["step"].to_numpy()
    assert np.array_equal(stored.view(np.uint64), step.view(np.uint64))  # bit for bit, NaN and Inf too
    assert np.array_equal(run.groups["sample"]["a"].to_numpy(), sample[:, 0])
    assert run.units == {"step": {"d": "m", "v": "m/s", "f": "N"}, "sample": {"a": "m/s^2"}}
    assert run.dt == {"step": 1e-3, "sample": 1 / 2048} and run.t0 == {"step": 0.0, "sample": 0.25}
    assert run.groups["sample"].index[1] == pytest.approx(0.25 + 1 / 2048)
    # a closed log opens without SWMR too, and its compound datasets load straight into pandas
    with h5py.File(path, "r") as f:
        frame = pd.DataFrame(f["signals/step"][()])
        assert f["signals/step"].attrs["units"].tolist() == ["m", "m/s", "N"]
        assert f["run/finished"][()] == 1 and f["run/status"][()] == b"aborted"
        assert json.loads(f["run/summary_json"][()].tobytes())["counters"] == {"lost": 2}
    assert np.array_equal(frame.to_numpy(), step, equal_nan=True)


def test_configuration_text_is_kept_verbatim(tmp_path):
    text = '[run]\ndt = 0.001  # s\nname = "frame"\n' + "# padding\n" * 10_000  # beyond 64 KiB
    with RunLog(tmp_path / "a.h5", GROUPS, role="server", config=text):
        pass
    run = read_log(tmp_path / "a.h5")
    assert run.config == text and run.late_reply_policy is None and run.status == "ok"
    assert run.to_result().config == {"text": text}


def test_reader_sees_rows_grow_while_writer_is_live(killed_log):
    _, seen, _ = killed_log
    assert all(b >= a for a, b in zip(seen, seen[1:], strict=False))  # a live reader never sees rows vanish
    assert len(set(seen)) >= 4  # it saw them grow, flush by flush (3 growths), while the writer ran


@needs_sigkill
def test_sigkilled_log_reads_up_to_its_last_flush(killed_log):
    path, seen, killed_at = killed_log
    with h5py.File(path, "r", swmr=True) as f:  # h5py itself, without stst
        rows = f["signals/step"].shape[0]
        frame = pd.DataFrame(f["signals/step"][()])
        assert f["run/finished"][()] == 0 and f["run/status"][()] == b"running"
    assert rows >= seen[-1]
    assert np.array_equal(frame["k"], np.arange(rows))  # no hole, no torn row
    assert np.array_equal(frame["x"], np.sin(np.arange(rows)))
    assert frame["wall"].iloc[-1] <= killed_at  # every row read back was written before the kill
    run = read_log(path)
    assert not run.finished and run.status == INCOMPLETE and run.summary == {}
    step = pd.DataFrame(run.groups["step"])
    assert len(step) == rows and step["wall"].is_monotonic_increasing
    assert np.array_equal(run.groups["sample"]["k"], np.arange(len(run.groups["sample"])))
    assert run.config == {"dt": 1e-3} and run.role == "server"


@needs_sigkill
def test_sigkilled_log_converts_to_an_incomplete_result_any_tool_opens(killed_log, tmp_path):
    path, _, _ = killed_log
    result = read_log(path).to_result()
    assert result.summary["status"] == "incomplete" and result.summary["finished"] is False
    copy = tmp_path / "recovered.h5"
    result.save_hdf5(copy)
    with h5py.File(copy, "r") as f:  # a plain, non-SWMR open
        assert f["step/k"].shape == (result["step"].n_samples,)
    assert load_hdf5(copy).summary["status"] == "incomplete"


@needs_sigkill
def test_logs_killed_during_their_flushes_stay_readable(tmp_path):
    # flushing after every append, the writer spends its time in HDF5: kills land inside flushes
    for i, delay in enumerate((0.03, 0.17)):
        path = tmp_path / f"k{i}.h5"
        child = _start_writer(path, flush_s=1e-9, paced=False)
        time.sleep(delay)
        _kill(child)
        run = read_log(path)
        assert not run.finished
        k = run.groups["step"]["k"].to_numpy()
        assert np.array_equal(k, np.arange(k.size))
        assert np.array_equal(run.groups["step"]["x"].to_numpy(), np.sin(k))


def test_append_flushes_after_flush_s_and_when_a_buffer_is_full(tmp_path):
    path = tmp_path / "a.h5"
    log = RunLog(path, GROUPS, role="client", flush_s=0.05, buffer_rows=4)
    log.append("step", np.zeros((10, 3)))  # two full buffers written, two rows wait
    assert len(read_log(path).groups["step"]) == 8
    assert log.rows == {"step": 10, "sample": 0}
    time.sleep(0.06)
    log.append("sample", [1.0])  # flush_s has passed: every group is written
    run = read_log(path)
    assert len(run.groups["step"]) == 10 and len(run.groups["sample"]) == 1
    log.close()


def test_an_exception_in_the_with_block_closes_the_log_with_status_error(tmp_path):
    path = tmp_path / "a.h5"
    with pytest.raises(ZeroDivisionError), RunLog(path, GROUPS, role="client") as log:
        log.append("step", [1.0, 2.0, 3.0])
        1 / 0  # noqa: B018
    assert log.closed
    run = read_log(path)
    assert run.finished and run.status == "error"
    assert run.summary == {"error": "ZeroDivisionError: division by zero"}
    assert run.groups["step"].to_numpy().tolist() == [[1.0, 2.0, 3.0]]  # the rows before it are kept
    assert run.to_result().summary["status"] == "error"


def test_a_close_in_the_with_block_is_kept(tmp_path):
    with RunLog(tmp_path / "a.h5", GROUPS, role="server") as log:
        log.close("client lost", {"counters": {"accepted": 10, "lost": 0}})
    assert read_log(tmp_path / "a.h5").status == "client lost"


def test_result_conversion_has_units_rates_and_saves_like_any_run(tmp_path):
    path = tmp_path / "a.h5"
    with RunLog(path, GROUPS, role="client", late_reply_policy="hold") as log:
        log.append("step", [[0.0, 1.0, 2.0], [0.1, np.nan, 3.0]])
        log.append("sample", np.arange(5.0)[:, None])
    result = read_log(path).to_result()
    assert result["step"].dt == 1e-3 and result["step"].t0 == 0.0
    assert result["sample"].dt == 1 / 2048 and result["sample"].t0 == 0.25
    assert result["step"].units == {"d": "m", "v": "m/s", "f": "N"}
    assert result["sample"].units == {"a": "m/s^2"}
    assert np.array_equal(result["step"]["v"], [1.0, np.nan], equal_nan=True)
    assert result.summary == {"status": "ok", "finished": True, "role": "client", "late_reply_policy": "hold"}
    result.save_hdf5(tmp_path / "r.h5")
    result.save_mat(tmp_path / "r.mat")
    csv = result.save_csv(tmp_path, stem="r")
    assert load_hdf5(tmp_path / "r.h5")["sample"].units == {"a": "m/s^2"}
    assert pd.read_csv(csv[0]).columns.tolist() == ["time [s]", "d [m]", "v [m/s]", "f [N]"]


def test_bad_rows_and_groups_are_refused_with_clear_errors(tmp_path):
    log = RunLog(tmp_path / "a.h5", GROUPS, role="client")
    with pytest.raises(ParameterError, match="group: expected one of 'step', 'sample', got 'steps'"):
        log.append("steps", [1.0, 2.0, 3.0])
    with pytest.raises(
        ParameterError, match=r"rows of 'step': expected .*3 values \(d, v, f\), got shape \(2,\)"
    ):
        log.append("step", [1.0, 2.0])
    with pytest.raises(ParameterError, match=r"shape \(4, 2\)"):
        log.append("step", np.zeros((4, 2)))
    with pytest.raises(ParameterError, match="real numbers"):
        log.append("step", ["a", "b", "c"])
    with pytest.raises(ParameterError, match="rows of equal length"):
        log.append("step", [[1.0, 2.0, 3.0], [1.0]])
    with pytest.raises(ParameterError, match="status"):
        log.close("running")
    with pytest.raises(ParameterError, match=r"summary\['status'\]: expected 'ok'"):
        log.close("ok", {"status": "aborted"})
    with pytest.raises(ParameterError, match="summary: expected JSON-serialisable"):
        log.close("ok", {"trip": object()})
    with pytest.raises(ParameterError, match="summary: expected keys other than"):
        log.close("ok", {"role": "server"})
    log.close("ok")  # the refused closes left the log open
    with pytest.raises(ParameterError, match="log: expected an open run log, got closed with status 'ok'"):
        log.append("step", [1.0, 2.0, 3.0])


def test_bad_settings_and_paths_are_refused_before_any_file_is_written(tmp_path):
    path = tmp_path / "a.h5"
    with pytest.raises(ParameterError, match="role: expected one of 'client', 'server'"):
        RunLog(path, GROUPS, role="table")
    with pytest.raises(ParameterError, match="groups"):
        RunLog(path, {}, role="client")
    with pytest.raises(ParameterError, match="flush_s"):
        RunLog(path, GROUPS, role="client", flush_s=0.0)
    with pytest.raises(ParameterError, match="config"):
        RunLog(path, GROUPS, role="client", config=3)
    with pytest.raises(ParameterError, match="dt"):
        LogGroup(dt=-1e-3, columns={"d": "m"})
    with pytest.raises(ParameterError, match="columns"):
        LogGroup(dt=1e-3, columns={"not a name": "m"})
    assert not path.exists()
    RunLog(path, GROUPS, role="client").close()
    with pytest.raises(ParameterError, match=r"path: expected a writable path .*a\.h5' \(exists\)"):
        RunLog(path, GROUPS, role="client")
    RunLog(path, GROUPS, role="client", overwrite=True).close()
    with pytest.raises(ParameterError, match=r"path: expected a writable path .*a\.h5' is not a folder\)"):
        RunLog(path / "below" / "a_file.h5", GROUPS, role="client")
    with pytest.raises(ParameterError, match="Is a directory"):
        RunLog(tmp_path, GROUPS, role="client", overwrite=True)


def test_read_log_refuses_files_that_are_not_run_logs(tmp_path):
    (tmp_path / "junk.h5").write_text("not HDF5")
    with pytest.raises(ParameterError, match="path: expected a run log"):
        read_log(tmp_path / "junk.h5")
    with h5py.File(tmp_path / "other.h5", "w"):
        pass
    with pytest.raises(ParameterError, match="not a run log"):
        read_log(tmp_path / "other.h5")
    with pytest.raises(ParameterError, match="no such file"):
        read_log(tmp_path / "missing.h5")
