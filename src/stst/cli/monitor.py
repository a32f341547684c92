"""``stst monitor``: replay a saved run or a real-time run log on the monitor page (see docs/monitor.md).

Examples
--------
>>> from typer.testing import CliRunner
>>> from stst.cli._app import app
>>> CliRunner().invoke(app, ["monitor", "--help"]).exit_code
0
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Annotated

import typer

from stst.cli._app import app, user_errors
from stst.errors import Described, ParameterError

MONITOR_PORT = 47180
"""The monitor page's default port: ``stst monitor``, ``stst run --monitor``, ``stst serve --monitor``."""

REALTIME_MONITOR_PORT = 47181
"""The page's default port of ``stst run --realtime --monitor``: beside ``stst serve --monitor``'s."""

__all__ = ["load_run", "link_text", "monitored_run", "start_page"]


def link_text(summary: dict) -> str | None:
    """One line of a real-time run's link statistics from its summary, or None for an offline run.

    Examples
    --------
    >>> link_text({"round_trip_p50_s": 2e-4, "round_trip_p99_s": 5e-4, "missed_deadlines": 1})
    'round trip p50 200 µs, p99 500 µs; deadline misses 1'
    >>> link_text({"status": "ok"}) is None
    True
    """
    parts = []
    if "round_trip_p50_s" in summary:
        p50, p99 = summary.get("round_trip_p50_s"), summary.get("round_trip_p99_s")
        parts.append(
            " ".join(
                (
                    "round trip",
                    *(
                        f"{q} {'—' if v is None else f'{1e6 * v:.0f} µs'},"
                        for q, v in (("p50", p50), ("p99", p99))
                    ),
                )
            ).rstrip(",")
        )
    if "missed_deadlines" in summary:
        parts.append(f"deadline misses {summary['missed_deadlines']}")
    if "late_samples" in summary:
        parts.append(f"late samples {summary['late_samples']}")
    counters = summary.get("counters") or {}
    rejected = {k: v for k, v in counters.items() if k not in ("accepted", "lost") and v}
    if counters:
        parts.append("rejected " + (", ".join(f"{k} {v}" for k, v in rejected.items()) or "none"))
    return "; ".join(parts) or None


def load_run(path: Path):
    """A saved run (``Result.save_hdf5``) or a real-time run log (:mod:`stst.realtime.runlog`) as a Result."""
    import h5py

    from stst.realtime.runlog import FORMAT, read_log
    from stst.results import load_hdf5

    if not path.is_file():
        raise ParameterError("RUN_OR_LOG", "a saved run or a run log (.h5)", str(path))
    try:
        with h5py.File(path, "r", swmr=True) as f:
            is_log = f.attrs.get("format") == FORMAT
    except OSError as err:
        raise ParameterError("RUN_OR_LOG", "an HDF5 file", f"{path} ({err})") from err
    return read_log(path).to_result() if is_log else load_hdf5(path)


def _serve_until(server, done: threading.Event, hold_s: float | None) -> None:
    typer.echo(f"stst monitor: {server.url} (read-only; Ctrl-C stops)", err=True)
    try:
        done.wait()
        threading.Event().wait(hold_s)  # None: until Ctrl-C
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


@app.command("monitor")
@user_errors
def monitor_command(
    run_or_log: Annotated[
        Path, typer.Argument(help="A saved run (stst run's .h5) or a real-time run log (--log) to replay.")
    ],
    port: Annotated[
        int, typer.Option("--port", help="Loopback TCP port of the page (0: any free one).")
    ] = MONITOR_PORT,
    speed: Annotated[float, typer.Option("--speed", help="Replay at this many times real time.")] = 1.0,
    hold_s: Annotated[
        float | None,
        typer.Option(
            "--hold-s", help="Stop serving this long after the replay ends [s] (default: on Ctrl-C)."
        ),
    ] = None,
) -> None:
    """Serve the monitor page on loopback and replay RUN_OR_LOG on it at --speed × real time.

    The page shows the table's target against its measured displacement and
    acceleration, the tracking error and its running RMS, the delay estimate,
    the phase plot, the interface force, the envelope, the interlock state,
    a run log's link statistics and the progress. It is read-only.
    """
    from stst.monitor import FrameBuffer, frames_from_result, replay
    from stst.monitor.page import MonitorServer

    result = load_run(run_or_log)
    link = link_text(result.summary or {})
    frames = list(frames_from_result(result, extra={} if link is None else {"link": link}))
    fast = result["fast"]
    limits = (result.config or {}).get("run", result.config or {}).get("limits")
    buffer = FrameBuffer()
    server = MonitorServer(
        buffer, fs=1.0 / fast.dt, limits=limits, port=port, title=f"stst monitor: {run_or_log.name}"
    )
    server.start()
    done = threading.Event()
    stop = threading.Event()

    def feed() -> None:
        replay(frames, buffer, speed, stop)
        done.set()

    threading.Thread(target=feed, daemon=True).start()
    try:
        _serve_until(server, done, hold_s)
    finally:
        stop.set()


def start_page(
    fs: float, limits, port: int, title: str, protocol_key: bytes | None = None, allow_abort=False
):
    """Start a run's monitor page in its own process (``--monitor``); ParameterError naming --monitor if it cannot.

    Started before the run's sockets and log exist; the arguments are
    :func:`~stst.monitor.process.monitor_page`'s.
    """
    from stst.monitor.process import monitor_page

    page = monitor_page(fs, limits, port, title, protocol_key, allow_abort)
    try:
        page.start()
    except RuntimeError as err:
        raise ParameterError("--monitor", "a monitor page that starts", Described(str(err))) from err
    return page


def monitored_run(test, port: int, speed: float, label: str):
    """Run a configured test (``stst run --monitor``) paced at ``speed`` × real time with the page served.

    Either loop runs (the compiled one in calls of 1/20 s while observed). The
    page is served from a process of its own (:class:`~stst.monitor.process.PageProcess`),
    as a real-time run's. Returns the result once the page has its last frame.
    """
    from stst.monitor import LoopTap
    from stst.monitor.page import UPDATE_MS

    if test.hybrid is None:
        raise ParameterError(
            "--monitor", "an STST (test kind 'stst'; the STT has no monitor yet)", test.config["test"]["kind"]
        )
    hybrid = test.hybrid
    page = start_page(hybrid.fs, getattr(hybrid.table, "limits", None), port, f"stst monitor: {label}")
    typer.echo(f"stst run --monitor: {page.url} (read-only; page process {page.pid})", err=True)
    try:
        tap = LoopTap(page, hybrid, speed=speed)
        result = test.run(observer=tap)
        tap.finish(result)
        if page.wait_shown(tap.cursor, result.summary["status"], timeout_s=2.0):
            time.sleep(3 * UPDATE_MS / 1000)  # the page's next updates carry the last frame
    finally:
        page.stop()
    return result
