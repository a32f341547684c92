"""The live monitor's feed from the real-time table server (``stst serve --monitor``).

:class:`ServerTap` is to :class:`~stst.realtime.server.TableServer` what
:class:`~stst.monitor.feed.LoopTap` is to the offline loop: the server hands
it every row of its sample log (:data:`~stst.realtime.tableside.SAMPLE_COLUMNS`)
as it logs it, on its own thread, and the tap keeps a reference to the row
(it turns them into arrays :data:`CHUNK` rows at a time, so that no sample
waits long for it). Every fs/``rate_hz`` rows (a counter), and at once after
a trip, it makes the rows since its last *delivered* frame a
:class:`~stst.monitor.feed.Frame` and offers it, without waiting, to the
page's :class:`~stst.monitor.process.PageProcess` (or a bounded
:class:`~stst.monitor.feed.FrameBuffer`): one without room drops the frame,
the rows stay and go with the next one. Frames are dropped,
samples never, and the server never waits for the page.

Each frame's ``extra`` holds two lines of text for the page: ``'link'``, the
datagrams as the server counted them, its late arrivals and deadline misses
and the lateness of its samples and time per step (percentiles over the last
:data:`WINDOW_S`, refreshed every :data:`LINK_EVERY_S`); ``'watchdog'``, the
watchdog's state.

The page's abort (``stst serve --monitor --allow-abort``) calls
:meth:`ServerTap.request_abort` from another thread; the server sees
:attr:`ServerTap.abort_text` before its next sample (or within 50 ms while it
waits for a datagram) and trips with reason ``OPERATOR``.

``stst serve --monitor`` serves the page from that process of its own.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING

import numpy as np

from stst.errors import check_positive
from stst.monitor.abort import ABORT_TEXT
from stst.monitor.feed import Frame, FrameBuffer, percentiles

if TYPE_CHECKING:
    from stst.monitor.process import PageProcess

__all__ = ["ServerTap"]

WINDOW_S = 1.0
"""Seconds of the most recent samples and steps the link's timing percentiles cover."""

LINK_EVERY_S = 0.5
"""How often the link's line is made anew while the session runs [s of samples] (and after a trip)."""

CHUNK = 16
"""Rows the tap turns into an array at a time (on the server's thread, between two samples)."""

# the columns of SAMPLE_COLUMNS the tap takes: target_d/v/a, table_d/v/a, valve_command,
# specimen_force (the frame's), then lateness_s (the link's figures)
_COLUMNS = [0, 1, 2, 6, 7, 8, 12, 13, 16]
_LATENESS = 8


def _us(value: float | None) -> str:
    if value is None:
        return "—"
    return f"{1e6 * value:.0f} µs" if value < 1e-3 else f"{1e3 * value:.2f} ms"


def _percentiles(values) -> tuple[float | None, float | None]:
    """p50 and p99 of the finite values (as numpy.percentile has them), or (None, None)."""
    return percentiles(np.asarray(values, dtype=float)) or (None, None)


def _counts(counts: dict | None) -> str:
    counts = counts or {}
    rejected = ", ".join(f"{k} {v}" for k, v in counts.items() if k not in ("accepted", "lost") and v)
    accepted, lost = counts.get("accepted", 0), counts.get("lost", 0)
    return f"accepted {accepted}, rejected {rejected or 'none'}, lost {lost}"


class ServerTap:
    """Feed a :class:`~stst.monitor.feed.FrameBuffer` or a :class:`~stst.monitor.process.PageProcess` from a running :class:`~stst.realtime.server.TableServer`.

    The tap attaches itself to the server (``server.monitor = tap``: the
    server calls it from then on); once :meth:`TableServer.serve
    <stst.realtime.server.TableServer.serve>` has returned, call :meth:`finish`
    with its summary.

    Parameters
    ----------
    buffer : FrameBuffer or PageProcess
        Where the frames go.
    server : TableServer
        The server it feeds from (its rate, steps, watchdog, receivers; read on the server's thread),
        not yet serving.
    rate_hz : float
        Frames per second of samples.

    Attributes
    ----------
    abort_text : str or None
        The trip's description once :meth:`request_abort` was called; None until then.
    cursor : int
        Index of the first sample not yet delivered in a frame.
    error : str or None
        Why the tap stopped feeding the page, if it failed (the server runs on: the monitor never
        stops the table; its abort still works).

    Notes
    -----
    The server calls the tap (and :meth:`publish`, after a trip) on its own
    thread, so the tap reads the server's counters without locks; only
    :meth:`request_abort` comes from another thread. The rows are never
    written after the server hands them on.

    Examples
    --------
    >>> from stst.config import build, config_from_dict
    >>> from stst.realtime.server import TableServer
    >>> test = build(config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    ...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}}))
    >>> buffer = FrameBuffer(maxsize=1)
    >>> server = TableServer(test, b"config", bytes(32), bind="127.0.0.1:0")
    >>> tap = ServerTap(buffer, server, rate_hz=20.0)
    >>> server.monitor is tap
    True
    >>> row = [0.0] * 20
    >>> for _ in range(2 * tap.every):  # two frames' rows: the second frame finds the buffer full
    ...     tap([row])
    >>> buffer.offered, buffer.dropped, tap.cursor
    (2, 1, 102)
    >>> tap.request_abort("stop"); tap.abort_text
    'stop'
    >>> server.close()
    """

    def __init__(self, buffer: FrameBuffer | PageProcess, server, rate_hz: float = 20.0):
        self.buffer = buffer
        self.server = server
        self.fs = float(server.hybrid.fs)
        self.every = max(1, round(self.fs / check_positive("rate_hz", rate_hz)))
        self.abort_text: str | None = None
        self.error: str | None = None
        self.cursor = 0
        self._rows: list = []  # rows not yet converted (references to the server's rows)
        self._held: list[np.ndarray] = []  # converted, not yet delivered (a dropped frame's)
        self._since = 0  # rows converted since the last frame offered
        self._next = min(CHUNK, self.every)  # convert when this many rows wait
        self._keep = max(1, int(round(WINDOW_S * self.fs)))
        self._steps_keep = max(1, int(round(WINDOW_S / server.hybrid.dt)))
        self._lateness = np.full(self._keep, np.nan)  # a ring of the last WINDOW_S of lateness
        self._ring = 0  # where the next value goes
        self._late = 0  # samples more than 1/fs after their deadline
        self._link_every = max(1, round(LINK_EVERY_S * self.fs / self.every))
        self._frames = 0
        self._link_text: str | None = None
        self._link_due = False
        self._lock = threading.Lock()
        server.monitor = self

    def __call__(self, rows: list) -> None:
        """Take the rows the server logs (the per-sample hot path: a list extension and a length test)."""
        pending = self._rows
        pending += rows
        if len(pending) >= self._next:
            self._due()

    def _due(self) -> None:
        if self.error is not None:  # failed: keep nothing, never fail the server
            self._rows = []
            return
        try:
            self._convert()
            if self._since >= self.every:
                self.publish()
            elif self._link_due:  # between two frames, so that no one sample waits for both
                self._link_text, self._link_due = self._link(), False
            self._next = min(CHUNK, max(1, self.every - self._since))
        except Exception as err:  # the monitor must never stop the table
            self._failed(err)

    def _failed(self, err: Exception) -> None:
        self.error = f"{type(err).__name__}: {err}"
        self._rows, self._held, self._next = [], [], 4096

    def request_abort(self, text: str = ABORT_TEXT) -> None:
        """Ask the server to trip (``OPERATOR``) with ``text`` as its description; thread-safe, the first wins."""
        with self._lock:
            if self.abort_text is None:
                self.abort_text = str(text) or ABORT_TEXT

    def publish(self) -> bool:
        """Offer a frame of the samples not yet delivered now (never waits); return whether it was taken."""
        if self.error is not None:
            return False
        try:
            return self._publish()
        except Exception as err:  # the monitor must never stop the table
            self._failed(err)
            return False

    def _publish(self) -> bool:
        server = self.server
        if server.trip is not None:
            status, trip = server.status, server.trip
        else:
            status, trip = ("diverged" if server.status == "diverged" else "running"), None
        if self._link_text is None or status != "running":
            self._link_text = self._link()
        self._frames += 1
        self._link_due = self._link_due or self._frames % self._link_every == 0
        return self._offer(status, trip, {"link": self._link_text, "watchdog": self._watchdog()})

    def finish(self, summary: dict) -> None:
        """Send the samples left with the session's status and trip (the summary of :meth:`TableServer.serve`).

        The last frame waits for room (up to 1 s): the session is over, nothing is held up.
        Nothing is sent after a failure of the tap (:attr:`error`).
        """
        if self.error is not None:
            return
        frame = self._frame(
            summary.get("status", "ok"),
            summary.get("trip"),
            {"link": self._link(summary), "watchdog": self._watchdog(summary)},
        )
        if self.buffer.put(frame, timeout=1.0):
            self._delivered(frame)

    # -- frames --------------------------------------------------------------------------------

    def _convert(self) -> None:
        """Turn the rows waiting into a (k, 9) array of the columns the tap takes."""
        if not self._rows:
            return
        block = np.array(self._rows, dtype=float)[:, _COLUMNS]
        self._rows = []
        self._held.append(block)
        self._since += block.shape[0]
        lateness = block[:, _LATENESS]
        self._late += int(np.count_nonzero(lateness > 1.0 / self.fs))
        lateness = lateness[-self._keep :]
        at, size = self._ring, lateness.size
        first = min(size, self._keep - at)
        self._lateness[at : at + first] = lateness[:first]
        self._lateness[: size - first] = lateness[first:]
        self._ring = (at + size) % self._keep

    def _pending(self) -> np.ndarray:
        """The rows not yet delivered, as one array."""
        self._convert()
        if not self._held:
            return np.zeros((0, len(_COLUMNS)))
        if len(self._held) > 1:
            self._held = [np.concatenate(self._held)]
        return self._held[0]

    def _frame(self, status: str, trip: dict | None, extra: dict) -> Frame:
        block = self._pending()
        return Frame(
            self.cursor,
            self.fs,
            block[:, 0:3],
            block[:, 3:6],
            block[:, 6],
            block[:, 7],
            self.server.steps_done,
            self.server.steps,
            status,
            trip,
            extra,
        )

    def _offer(self, status: str, trip: dict | None, extra: dict) -> bool:
        frame = self._frame(status, trip, extra)
        self._since = 0
        if frame.target.shape[0] == 0 and status == "running":
            return False
        taken = self.buffer.offer(frame)
        if taken:
            self._delivered(frame)
        return taken

    def _delivered(self, frame: Frame) -> None:
        self.cursor = frame.start + frame.target.shape[0]
        self._held = []

    # -- the text lines ------------------------------------------------------------------------

    def _link(self, summary: dict | None = None) -> str:
        server = self.server
        if summary is None:
            counts, other = server.counters()
            late_arrivals, late = server.late_arrivals, self._late
            lateness = _percentiles(self._lateness)
            served = _percentiles(server.served_s[-self._steps_keep :])
            span = f"last {WINDOW_S:g} s"
        else:
            counts, other = summary.get("counters"), summary.get("counters_other") or {}
            late_arrivals, late = summary.get("late_arrivals", 0), summary.get("late_samples", 0)
            lateness = summary.get("lateness_p50_s"), summary.get("lateness_p99_s")
            served = _percentiles(server.served_s)
            span = "session"
        others = _counts(other) if any(other.values()) else "none"
        return (
            f"datagrams from the client: {_counts(counts) if counts is not None else 'none yet'}; "
            f"other senders: {others}; late TARGETs {late_arrivals}; "
            f"deadline misses (samples > 1/fs late) {late}; "
            f"sample lateness p50 {_us(lateness[0])}, p99 {_us(lateness[1])}; "
            f"server time per step p50 {_us(served[0])}, p99 {_us(served[1])} ({span}); "
            "round trip: measured by the client (stst run --realtime)"
        )

    def _watchdog(self, summary: dict | None = None) -> str:
        server = self.server
        trip = server.trip if summary is None else summary.get("trip")
        if trip is not None:
            if trip["reason"] == "WATCHDOG":
                return f"TRIPPED: {trip['description']}"
            return f"off (the session tripped: {trip['reason']})"
        status = server.status if summary is None else summary.get("status")
        if summary is not None or status in ("ok", "diverged"):
            return "off (no session)" if status == "no session" else f"off (session {status})"
        if server.last_target_ns is None:
            return f"armed, {server.watchdog_s:.3f} s; waiting for the first TARGET"
        ago = (time.perf_counter_ns() - server.last_target_ns) / 1e6
        return f"armed, {server.watchdog_s:.3f} s; last TARGET {ago:.1f} ms ago"
