"""The monitor's data path: frames, the bounded buffer, the loop's tap and the page's state.

The test loop never waits for the monitor. At each progress call (after every
integration step of the Python loop) a :class:`LoopTap` decides, from a
counter, whether 1/``rate_hz`` of simulated time (and of wall-clock time) has
passed since its last frame; only then it copies the samples recorded since
the last frame it *delivered* into a :class:`Frame` and offers it, without
blocking, to a :class:`FrameBuffer` or to the page's process
(:class:`~stst.monitor.process.PageProcess`). A full buffer drops the frame
and the tap keeps its cursor, so the next frame carries those samples too:
frames are dropped, samples never.
A :class:`MonitorState` on the server's side takes the frames and keeps what
the page shows (the last seconds of each signal, running tracking error and
normalised RMS error over *every* sample, the cross-correlation delay over a
sliding window, how close each envelope quantity came to its limit).

Examples
--------
>>> import numpy as np
>>> buffer = FrameBuffer(maxsize=1)
>>> frame = Frame(start=0, fs=100.0, target=np.zeros((2, 3)), measured=np.ones((2, 3)),
...               valve=np.zeros(2), force=np.zeros(2), done=1, total=10)
>>> buffer.offer(frame), buffer.offer(frame), buffer.dropped
(True, False, 1)
>>> state = MonitorState(fs=100.0)
>>> state.consume(buffer.take(timeout=0.1))
>>> round(state.numbers()["error_rms_mm"], 3)
1000.0
"""

from __future__ import annotations

import collections
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from stst.envelope import LIMIT_NAMES, LIMIT_UNITS
from stst.errors import ParameterError, check_positive

if TYPE_CHECKING:
    from stst.monitor.process import PageProcess

__all__ = ["Frame", "FrameBuffer", "LoopTap", "MonitorState", "frames_from_result", "percentiles", "replay"]

PLOT_RATE_HZ = 50.0
"""Rate of the points drawn on the time plots (the numbers use every sample)."""

WINDOW_S = 5.0
"""Seconds of signal the time plots show."""

DELAY_WINDOW_S = 2.0
"""Length of the sliding window of the delay estimate [s]."""

DELAY_MAX_S = 0.05
"""Largest delay the cross-correlation searches [s]."""

DELAY_EVERY_S = 0.25
"""How much new signal the delay estimate waits for before it is computed again [s] (and at the run's end)."""


@dataclass
class Frame:
    """The samples recorded since the previous delivered frame, and the run's state.

    Parameters
    ----------
    start : int
        Index of the first sample (fast group, at ``fs``).
    fs : float
        Sample rate [Hz].
    target, measured : numpy.ndarray
        (k, 3) absolute displacement, velocity, acceleration: the table's target and measured motion.
    valve : numpy.ndarray
        (k,) valve drive [V].
    force : numpy.ndarray
        (k,) the STST's interface force, as fed back [N].
    done, total : int
        Integration steps done and planned.
    status : str
        ``'running'``, or the run's final ``'ok'``, ``'aborted'``, ``'diverged'``.
    trip : dict or None
        :meth:`Trip.to_dict <stst.envelope.Trip.to_dict>` once the interlock tripped.
    extra : dict
        Further state shown as text: ``'watchdog'``, ``'link'`` (a real-time run's statistics).

    Examples
    --------
    >>> import numpy as np
    >>> zeros = np.zeros((2, 3))
    >>> frame = Frame(0, 2048.0, zeros, zeros, np.zeros(2), np.zeros(2), 1, 10, "running", None)
    >>> frame.status, frame.target.shape
    ('running', (2, 3))
    """

    start: int
    fs: float
    target: np.ndarray
    measured: np.ndarray
    valve: np.ndarray
    force: np.ndarray
    done: int
    total: int
    status: str = "running"
    trip: dict | None = None
    extra: dict = field(default_factory=dict)


class FrameBuffer:
    """A bounded, thread-safe queue of frames: :meth:`offer` never blocks and drops when full.

    Parameters
    ----------
    maxsize : int
        Frames held at most (> 0).

    Examples
    --------
    >>> FrameBuffer(0)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: maxsize: expected an integer > 0, got 0
    """

    def __init__(self, maxsize: int = 8):
        if isinstance(maxsize, bool) or int(maxsize) != maxsize or maxsize < 1:
            raise ParameterError("maxsize", "an integer > 0", maxsize)
        self._queue: queue.Queue[Frame] = queue.Queue(maxsize=int(maxsize))
        self.offered = 0
        self.dropped = 0

    def offer(self, frame: Frame) -> bool:
        """Put ``frame`` if there is room; return whether it was taken (never waits)."""
        self.offered += 1
        try:
            self._queue.put_nowait(frame)
        except queue.Full:
            self.dropped += 1
            return False
        return True

    def put(self, frame: Frame, timeout: float) -> bool:
        """Put ``frame``, waiting up to ``timeout`` seconds for room (for producers that may wait)."""
        try:
            self._queue.put(frame, timeout=timeout)
        except queue.Full:
            return False
        return True

    def take(self, timeout: float | None = None) -> Frame | None:
        """The oldest frame, waiting up to ``timeout`` seconds; None if none came."""
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            return None


class LoopTap:
    """An ``observer`` that feeds a :class:`FrameBuffer` from a running :class:`~stst.hybrid.HybridTest`.

    Pass it as ``observer`` to :meth:`HybridTest.run <stst.hybrid.HybridTest.run>`
    (either engine: the Python loop calls it after every integration step, the
    compiled one every :data:`~stst.kernels.runner.OBSERVED_CHUNK_S` of simulated
    time), and :meth:`finish` with the result.

    Parameters
    ----------
    buffer : FrameBuffer or PageProcess
        Where the frames go.
    test : HybridTest
    rate_hz : float
        Frames per simulated second, and per wall-clock second at most (on
        average): the page draws some 20 a second, so a run faster than real
        time sends fewer frames, each with more samples.
    speed : float or None
        Pace the run at ``speed`` × real time (1: real time); None runs it as fast as it goes.
    clock : callable, optional
        The wall clock [s] that paces the run and limits the frames to ``rate_hz`` per second:
        :func:`time.monotonic` (a test passes a fake to count frames against scripted instants).
    sleep : callable, optional
        How the tap waits for a paced run's wall-clock time: :func:`time.sleep` (with a fake
        ``clock``, one that moves it on).

    Notes
    -----
    ``HybridTest.run`` hands the observer the run's record arrays (``target``,
    ``measured``, ``valve``, ``force``); the tap reads them, never writes.
    Samples below ``done · n`` are final.

    Examples
    --------
    >>> from stst.hybrid import HybridTest
    >>> from stst.ideal_table import IdealTable
    >>> from stst.motions import integrate, synthetic_motion
    >>> from stst.specimens import RigidMass
    >>> from stst.structure import paper_frame
    >>> test = HybridTest(paper_frame(), RigidMass(10.0), IdealTable(2048.0), dt=1 / 256, engine="python")
    >>> buffer = FrameBuffer(maxsize=100)
    >>> tap = LoopTap(buffer, test, rate_hz=20.0)
    >>> tap.finish(test.run(integrate(synthetic_motion(seed=0, duration=1.0)), observer=tap))
    >>> state = MonitorState(fs=2048.0)
    >>> while (frame := buffer.take(timeout=0)) is not None:
    ...     state.consume(frame)
    >>> state.samples, state.status, buffer.dropped
    (2049, 'ok', 0)
    """

    def __init__(
        self,
        buffer: FrameBuffer | PageProcess,
        test,
        rate_hz: float = 20.0,
        speed: float | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ):
        self.buffer = buffer
        self.clock, self.sleep = clock, sleep
        self.fs = float(test.fs)
        self.n = int(test.n)
        self.dt = float(test.dt)
        self.every = max(1, round(1.0 / (check_positive("rate_hz", rate_hz) * self.dt)))
        self.speed = None if speed is None else check_positive("speed", speed)
        self.cursor = 0
        self.total = 0
        self.started: float | None = None
        self.last_call: float | None = None
        self._next = self.every
        self._period = 1.0 / rate_hz
        self._due = -math.inf  # wall-clock time [s] from which the next frame may go

    def __call__(self, done: int, total: int, signals: tuple) -> None:
        self.last_call = self.clock()  # after a trip: when the loop stopped
        if self.started is None:
            self.started = self.last_call
        self.total = total
        if done < self._next:
            return
        if self.speed is not None:
            ahead = done * self.dt / self.speed - (self.last_call - self.started)
            if ahead > 0.0:
                self.sleep(ahead)
        now = self.clock()
        if now < self._due:
            return  # the page has had its frames for this second: the next one carries these samples
        self._next = done + self.every
        self._due = max(self._due, now - self._period) + self._period  # a late frame does not delay the next
        target, measured, valve, force = signals
        self._publish(target, measured, valve, force, done * self.n, done, total)

    def _frame(self, target, measured, valve, force, stop, done, total, status="running", trip=None):
        start = self.cursor
        return Frame(
            start,
            self.fs,
            np.array(target[start:stop, :3]),
            np.array(measured[start:stop, :3]),
            np.array(valve[start:stop]),
            np.array(force[start:stop] if force.ndim == 1 else force[start:stop, 0]),
            done,
            total,
            status,
            trip,
        )

    def _publish(self, target, measured, valve, force, stop, done, total) -> None:
        if stop > self.cursor and self.buffer.offer(
            self._frame(target, measured, valve, force, stop, done, total)
        ):
            self.cursor = stop

    def finish(self, result) -> None:
        """Send the samples left (through a ramp to rest) with the run's status and trip.

        The last frame waits for room (up to 1 s): the run is over, nothing is held up.
        """
        fast = result["fast"]
        target = np.column_stack([fast[f"target_{c}"] for c in "dva"])
        measured = np.column_stack([fast[f"table_{c}"] for c in "dva"])
        summary = result.summary
        frame = self._frame(
            target,
            measured,
            fast["valve_command"],
            fast["specimen_force"],
            fast.n_samples,
            self.total,
            self.total,
            summary["status"],
            summary.get("abort"),
        )
        if self.buffer.put(frame, timeout=1.0):
            self.cursor = fast.n_samples


class MonitorState:
    """What the page shows, built from frames (thread-safe).

    Parameters
    ----------
    fs : float
        Sample rate of the frames [Hz].
    limits : TableLimits or dict or None
        The table's envelope (a :class:`~stst.envelope.TableLimits` or its ``to_dict()``).
    window_s : float
        Seconds of signal kept for the time plots.

    Examples
    --------
    >>> from stst.envelope import TableLimits
    >>> state = MonitorState(fs=10.0, limits=TableLimits(stroke_m=0.1))
    >>> x = np.full((4, 3), 0.05)
    >>> state.consume(Frame(0, 10.0, x, x, np.zeros(4), np.zeros(4), 1, 2))
    >>> state.numbers()["envelope"]["stroke"]
    {'now': 0.5, 'peak': 0.5}
    """

    def __init__(self, fs: float, limits=None, window_s: float = WINDOW_S):
        self.fs = check_positive("fs", fs)
        if limits is not None and not isinstance(limits, dict):
            limits = limits.to_dict()
        bounds = {
            "stroke": (limits or {}).get("stroke_m"),
            "velocity": (limits or {}).get("velocity_m_s"),
            "acceleration": (limits or {}).get("acceleration_m_s2"),
            "valve": (limits or {}).get("valve_v"),
        }
        self.bounds = {name: bounds[name] for name in LIMIT_NAMES if bounds[name] is not None}
        self.decimate = max(1, round(self.fs / PLOT_RATE_HZ))
        keep = int(window_s * PLOT_RATE_HZ) + 1
        self.points: collections.deque[tuple] = collections.deque(maxlen=keep)
        self.point_index = 0  # index of the next point appended (points are never renumbered)
        # the delay estimate's own points, one per estimate (every DELAY_EVERY_S): (t, delay [ms])
        self.delay_points: collections.deque[tuple] = collections.deque(
            maxlen=int(window_s / DELAY_EVERY_S) + 2
        )
        self.delay_index = 0
        self._delay_keep = int(round(DELAY_WINDOW_S * self.fs))
        self._delay_every = max(1, int(round(DELAY_EVERY_S * self.fs)))
        self._delay_at = 0  # sample count at the last estimate
        self._delay_r = np.zeros(0)
        self._delay_y = np.zeros(0)
        self._sums = np.zeros(4)  # Σe_d², Σr_d², Σe_a², Σr_a²
        self._peak = dict.fromkeys(self.bounds, 0.0)
        self._now = dict.fromkeys(self.bounds, 0.0)
        self.samples = 0
        self.frames = 0
        self.done = 0
        self.total = 0
        self.status = "waiting"
        self.trip: dict | None = None
        self.extra: dict = {}
        self.delay_s: float | None = None
        self._lock = threading.Lock()

    def consume(self, frame: Frame) -> None:
        """Take one frame's samples and state."""
        k = frame.target.shape[0]
        r, y = frame.target, frame.measured
        e = y - r
        with self._lock:
            self._sums += (
                float(e[:, 0] @ e[:, 0]),
                float(r[:, 0] @ r[:, 0]),
                float(e[:, 2] @ e[:, 2]),
                float(r[:, 2] @ r[:, 2]),
            )
            self.samples = frame.start + k
            values = {"stroke": y[:, 0], "velocity": y[:, 1], "acceleration": y[:, 2], "valve": frame.valve}
            for name, bound in self.bounds.items():
                if k:
                    self._now[name] = float(abs(values[name][-1]) / bound)
                    self._peak[name] = max(self._peak[name], float(np.max(np.abs(values[name])) / bound))
            self._delay_r = np.concatenate([self._delay_r, r[:, 0]])[-self._delay_keep :]
            self._delay_y = np.concatenate([self._delay_y, y[:, 0]])[-self._delay_keep :]
            if self.samples - self._delay_at >= self._delay_every or frame.status != "running":
                self.delay_s, self._delay_at = self._delay(), self.samples
                if self.delay_s is not None:
                    self.delay_points.append(((self.samples - 1) / self.fs, 1e3 * self.delay_s))
                    self.delay_index += 1
            rms_mm = self._error_rms_mm()
            first = (-frame.start) % self.decimate
            for j in range(first, k, self.decimate):
                self.points.append(
                    (
                        (frame.start + j) / self.fs,
                        1e3 * r[j, 0],
                        1e3 * y[j, 0],
                        r[j, 2],
                        y[j, 2],
                        1e3 * e[j, 0],
                        rms_mm,
                        frame.force[j],
                    )
                )
                self.point_index += 1
            self.frames += 1
            self.done, self.total, self.status = frame.done, frame.total, frame.status
            if frame.trip is not None:
                self.trip = frame.trip
            self.extra.update(frame.extra)

    def _delay(self) -> float | None:
        from stst.metrics import delay

        lmax = int(round(DELAY_MAX_S * self.fs))
        if self._delay_r.size < 4 * lmax:
            return None
        try:
            return delay(self._delay_r, self._delay_y, self.fs, max_delay_s=DELAY_MAX_S)
        except ParameterError:  # a window without motion
            return None

    def _error_rms_mm(self) -> float:
        return 1e3 * math.sqrt(self._sums[0] / self.samples) if self.samples else 0.0

    def points_since(self, index: int) -> tuple[int, list[tuple]]:
        """The plot points from number ``index`` on (those still kept) and the next index.

        A point is (t [s], target d [mm], measured d [mm], target a [m/s²],
        measured a [m/s²], error [mm], running error RMS [mm], force [N]).
        """
        with self._lock:
            return _since(self.points, self.point_index, index)

    def delay_points_since(self, index: int) -> tuple[int, list[tuple]]:
        """The delay estimates (t [s], delay [ms]) from number ``index`` on and the next index."""
        with self._lock:
            return _since(self.delay_points, self.delay_index, index)

    def numbers(self) -> dict[str, Any]:
        """The page's figures: progress, status, trip, tracking error, delay, envelope usage, extra."""
        with self._lock:
            s = self._sums
            nrmse = [100.0 * math.sqrt(s[i] / s[i + 1]) if s[i + 1] > 0 else None for i in (0, 2)]
            return {
                "samples": self.samples,
                "frames": self.frames,
                "done": self.done,
                "total": self.total,
                "status": self.status,
                "trip": self.trip,
                "error_rms_mm": self._error_rms_mm(),
                "nrmse_d_pct": nrmse[0],
                "nrmse_a_pct": nrmse[1],
                "delay_ms": None if self.delay_s is None else 1e3 * self.delay_s,
                "envelope": {
                    name: {"now": self._now[name], "peak": self._peak[name]} for name in self.bounds
                },
                "units": {name: LIMIT_UNITS[name] for name in self.bounds},
                **self.extra,
            }


def percentiles(values: np.ndarray) -> tuple[float, float] | None:
    """(p50, p99) of the finite ``values``, as :func:`numpy.percentile` gives them; None if none.

    A partial sort (:func:`numpy.partition`) of the four order statistics
    needed, interpolated as numpy's ``'linear'`` method does (its ``_lerp``):
    10–30 µs for 512 values on this machine, where ``numpy.percentile`` takes
    140–200 µs.

    Examples
    --------
    >>> x = np.random.default_rng(0).random(1001)
    >>> percentiles(x) == tuple(np.percentile(x, [50, 99]))
    True
    >>> percentiles(np.array([np.nan])) is None
    True
    """
    values = values[np.isfinite(values)]
    n = values.size
    if not n:
        return None
    where = [(n - 1) * 0.5, (n - 1) * 0.99]
    kth = sorted({min(n - 1, k) for h in where for k in (math.floor(h), math.floor(h) + 1)})
    part = np.partition(values, kth)
    out = []
    for h in where:
        lo = math.floor(h)
        below, above, t = part[lo], part[min(n - 1, lo + 1)], h - lo
        step = above - below
        out.append(float(above - step * (1 - t) if t >= 0.5 else below + step * t))
    return out[0], out[1]


def _since(points: collections.deque, after: int, index: int) -> tuple[int, list[tuple]]:
    """The points numbered ``index`` on of a rolling deque whose next number is ``after``."""
    first = after - len(points)
    return after, list(points)[max(0, index - first) :]


def frames_from_result(result, rate_hz: float = 20.0, extra: dict | None = None):
    """The frames of a finished run, 1/``rate_hz`` s of samples each (for a replay).

    Parameters
    ----------
    result : Result
        A run (``Result.load_hdf5``, or a run log's ``to_result()``) with a ``'fast'`` group
        holding ``target_*``, ``table_*``, ``valve_command`` and ``specimen_force``.
    rate_hz : float
    extra : dict, optional
        Text state for every frame (e.g. a run log's link statistics).

    Yields
    ------
    Frame

    Examples
    --------
    >>> from stst.results import Result, SignalGroup
    >>> z = np.zeros(5)
    >>> fast = {f"{p}_{c}": (z, "") for p in ("target", "table") for c in "dva"}
    >>> fast |= {"valve_command": (z, "V"), "specimen_force": (z, "N")}
    >>> r = Result({"fast": SignalGroup("fast", 0.5, fast)}, summary={"status": "ok"})
    >>> [(f.start, f.target.shape[0], f.status) for f in frames_from_result(r, rate_hz=1.0)]
    [(0, 2, 'running'), (2, 2, 'running'), (4, 1, 'ok')]
    """
    fast = result["fast"]
    missing = [
        name
        for name in (
            *(f"{p}_{c}" for p in ("target", "table") for c in "dva"),
            "valve_command",
            "specimen_force",
        )
        if name not in fast.signals
    ]
    if missing:
        raise ParameterError(
            "result",
            "a run with the fast group's target, table, valve and force signals",
            f"no {', '.join(missing)}",
        )
    fs = 1.0 / fast.dt
    target = np.column_stack([fast[f"target_{c}"] for c in "dva"])
    measured = np.column_stack([fast[f"table_{c}"] for c in "dva"])
    valve, force = np.asarray(fast["valve_command"]), np.asarray(fast["specimen_force"])
    size = fast.n_samples
    step = max(1, round(fs / check_positive("rate_hz", rate_hz)))
    summary = result.summary or {}
    for start in range(0, size, step):
        stop = min(size, start + step)
        last = stop == size
        yield Frame(
            start,
            fs,
            target[start:stop],
            measured[start:stop],
            valve[start:stop],
            force[start:stop],
            stop,
            size,
            summary.get("status", "ok") if last else "running",
            summary.get("abort") if last else None,
            dict(extra or {}),
        )


def replay(frames, buffer: FrameBuffer, speed: float = 1.0, stop: threading.Event | None = None) -> None:
    """Offer ``frames`` to ``buffer`` at ``speed`` × real time (waiting for room: a replay drops nothing).

    Examples
    --------
    >>> from stst.results import Result, SignalGroup
    >>> z = np.zeros(4)
    >>> fast = {f"{p}_{c}": (z, "") for p in ("target", "table") for c in "dva"}
    >>> fast |= {"valve_command": (z, "V"), "specimen_force": (z, "N")}
    >>> r = Result({"fast": SignalGroup("fast", 0.01, fast)}, summary={"status": "ok"})
    >>> buffer = FrameBuffer(10)
    >>> replay(frames_from_result(r), buffer, speed=10.0)
    >>> buffer.take(timeout=0).status
    'ok'
    """
    speed = check_positive("speed", speed)
    started = time.monotonic()
    for frame in frames:
        ahead = frame.start / frame.fs / speed - (time.monotonic() - started)
        if ahead > 0.0:
            time.sleep(ahead)
        while not buffer.put(frame, timeout=0.1):
            if stop is not None and stop.is_set():
                return
        if stop is not None and stop.is_set():
            return
