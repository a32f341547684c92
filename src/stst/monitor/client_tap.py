"""The live monitor of a real-time run, fed from the client (``stst run --realtime --monitor``).

:class:`ClientTap` is to :class:`~stst.realtime.client.RealtimeClient` what
:class:`~stst.monitor.feed.LoopTap` is to the offline loop: it turns the run into
:class:`~stst.monitor.feed.Frame` objects offered to the page's
:class:`~stst.monitor.process.PageProcess` (or a bounded
:class:`~stst.monitor.feed.FrameBuffer`), which drops frames, never samples,
and never makes the run wait. The client knows one measurement per integration
step (the REPLY's), so the frames are at the step rate 1/Δt, one row per step.

What the frames hold
--------------------
Row i is step i: the table's measurement in the REPLY of step i, at t_{i+1}, and
the table's target at that same sample, both **absolute** (in the laboratory's
frame: ground plus table motion relative to it, like ``target_*`` and
``table_*`` of the offline ``fast`` group). A TARGET carries the interface's
motion *relative to the ground* (d_i, v_i, a_EC,i+1, d_{i+1}, a_{i−1}); the
REPLY's ``table_d_m`` / ``table_v_m_s`` / ``table_a_m_s2`` are the table's
measured absolute motion at t_{i+1}, sample (i+1)·n of the server's fast log.
The tap gives that sample's target as the server computes it (the command
profile of :class:`~stst.loop.CommandStream` plus the ground motion at that
sample): for a table at the commanded state at once, step i's profile at
τ = Δt; for a servo table, step i+1's profile at τ = 0 (its first sample), or
for the last step, whose sample repeats the last command, step i's profile at
τ = (n−1)/fs with the ground at that sample. So target and measured are the
server's ``target_*`` and ``table_*`` at sample (i+1)·n, to the last bit. The
page labels row i with t = i·Δt (one step early, for target and measured alike).

``force`` is the force fed back at step i+1 (the REPLY's, or the late-reply
policy's substitute), ``valve`` the REPLY's valve drive. A step whose REPLY
missed its deadline holds the previous row's measurement and valve (the
page's errors then count it as held; the link line counts the misses). A step
the server stopped in (a trip) has no row.

``Frame.extra`` carries two text lines: ``'link'`` (round trip p50 / p99 over
the last :data:`LINK_WINDOW_S` of steps, and over the whole run in the last
frame, the deadline misses, the stale replies, the datagrams the client's
receiver rejected by reason) and ``'watchdog'`` (the client's late-reply
policy and its consecutive misses).

Where it costs the real-time loop
---------------------------------
Once a TARGET is on its way (while the server runs the step's samples) the
client calls :meth:`ClientTap.replied` with the previous step's REPLY or miss
(five stores) and :meth:`ClientTap.sent` with the new targets (the row's
target: the profile at one τ, three stores); between a REPLY and the next
TARGET it only reads :attr:`~ClientTap.abort_text`. Every 1/``rate_hz`` of
simulated time :meth:`~ClientTap.sent` builds a frame of the rows since the
last *delivered* one and offers it without waiting: a frame never delays a
TARGET, only the reading of the step's REPLY, which the server sends (n−1)/fs
after the TARGET at the earliest. Measured in 10 s runs at Δt = 1/256 s on this
2-vCPU machine beside other jobs, the page in its own process: ``replied``
11–12 µs (p50; p99 39–46 µs), ``sent`` 13–14 µs (p99 47–54 µs), a frame
334–341 µs (p50, 150 µs of it the link line; p99 3–4 ms where the machine is
busy); the client's compute time (wake-up to TARGET sent) p99 493–584 µs
without the tap and 515–688 µs with it. :meth:`ClientTap.request_abort` (from
the page's thread) asks the client to stop at its next step with ABORT
``OPERATOR``.

Serve the page from its own process (:class:`~stst.monitor.process.PageProcess`,
as ``stst run --realtime --monitor`` does): a Bokeh server in the client's
process holds the interpreter lock for milliseconds at every update of a
browser's page.

Examples
--------
>>> from stst.config import build, config_from_dict
>>> test = build(config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}}))
>>> tap = ClientTap(FrameBuffer(), test)
>>> tap.fs, tap.every, tap.abort_text
(256.0, 13, None)
>>> tap.request_abort(); tap.request_abort("a second request"); tap.abort_text
'aborted from the monitor page'
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

import numpy as np

from stst.errors import ParameterError, check_positive
from stst.monitor.abort import ABORT_TEXT
from stst.monitor.feed import Frame, FrameBuffer, percentiles
from stst.motions import GroundKinematics

if TYPE_CHECKING:
    from stst.monitor.process import PageProcess

__all__ = ["ClientTap", "LINK_WINDOW_S", "link_line", "profile_point"]

LINK_WINDOW_S = 2.0
"""The round trip percentiles of a running real-time run are over its last this many seconds of steps."""


def link_line(
    p50: float | None,
    p99: float | None,
    over: str,
    misses: int,
    longest: int,
    stale: int,
    counters: dict,
) -> str:
    """The monitor's ``link`` text of a real-time run.

    Examples
    --------
    >>> link_line(2.1e-4, 4.8e-4, "last 2 s", 0, 0, 0, {"accepted": 9, "lost": 0, "replayed": 0})
    'round trip p50 210 µs, p99 480 µs (last 2 s); deadline misses 0; stale replies 0; rejected none'
    >>> link_line(None, None, "whole run", 3, 2, 1, {"accepted": 9, "lost": 1, "unauthenticated": 1})
    'round trip p50 —, p99 — (whole run); deadline misses 3 (at most 2 in a row); stale replies 1; rejected unauthenticated 1; lost 1'
    """
    us = ["—" if v is None else f"{1e6 * v:.0f} µs" for v in (p50, p99)]
    parts = [f"round trip p50 {us[0]}, p99 {us[1]} ({over})"]
    parts.append(f"deadline misses {misses}" + (f" (at most {longest} in a row)" if misses else ""))
    parts.append(f"stale replies {stale}")
    rejected = {k: v for k, v in counters.items() if k not in ("accepted", "lost") and v}
    parts.append("rejected " + (", ".join(f"{k} {v}" for k, v in rejected.items()) or "none"))
    if counters.get("lost"):
        parts.append(f"lost {counters['lost']}")
    return "; ".join(parts)


def profile_point(kind: str, targets, dt: float, tau: float) -> tuple[float, float, float]:
    """(d, v, a) of one step's command profile at one offset τ, as :func:`~stst.profiles.profile_at` has it.

    The same arithmetic in the same order on floats (no arrays: some 1 µs a call), so that the
    result equals ``profile_at``'s to the last bit; ``tests/test_monitor_client.py`` checks it for
    every profile.

    Examples
    --------
    >>> from stst.integrators import StepTargets
    >>> from stst.profiles import profile_at
    >>> tg = StepTargets(t=0.0, d=0.0, v=1.0, a=2.0, d_next=2.0)
    >>> profile_point("quadratic", tg, 1.0, 1.0)
    (2.0, 3.0, 2.0)
    >>> [float(x[0]) for x in profile_at("quadratic", tg, 1.0, [1.0])]
    [2.0, 3.0, 2.0]
    """
    if kind == "quadratic":
        d = targets.d + targets.v * tau + 0.5 * targets.a * (tau * tau)
        return d, targets.v + targets.a * tau, targets.a
    if kind == "cubic":
        jerk = 0.0 if targets.a_prev is None else (targets.a - targets.a_prev) / dt
        v0 = targets.v - jerk * dt**2 / 6
        return (
            targets.d + v0 * tau + 0.5 * targets.a * (tau * tau) + jerk * (tau * tau * tau) / 6,
            v0 + targets.a * tau + 0.5 * jerk * (tau * tau),
            targets.a + jerk * tau,
        )
    if kind == "linear":
        slope = (targets.d_next - targets.d) / dt
        return targets.d + slope * tau, slope, 0.0
    return targets.d_next, 0.0, 0.0


class ClientTap:
    """The monitor of a :class:`~stst.realtime.client.RealtimeClient` (its ``monitor``): frames of its steps.

    Give it to the client (``RealtimeClient(..., monitor=tap)``); the client
    calls :meth:`begin`, :meth:`sent` and :meth:`replied`, and stops at its
    next step once :attr:`abort_text` is set. Call :meth:`finish` with the
    client's result. The frames' rows and their frame of reference: see the
    module docstring.

    Parameters
    ----------
    buffer : FrameBuffer or PageProcess
        Where the frames go (a :class:`~stst.monitor.process.PageProcess` sends them to its page).
    test : ConfiguredTest
        The built STST the client runs (:func:`stst.config.build`).
    rate_hz : float
        Frames per second of simulated (here: wall-clock) time.

    Attributes
    ----------
    fs : float
        The frames' sample rate, 1/Δt [Hz].
    every : int
        Steps per frame.
    abort_text : str or None
        Set by :meth:`request_abort`: why the operator stopped the run.
    cursor : int
        The first row not yet delivered.

    Examples
    --------
    >>> from stst.config import build, config_from_dict
    >>> test = build(config_from_dict({"test": {"dt_s": 1 / 1024, "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    ...     "table": {"kind": "paper"}, "controller": {"kind": "tvc"}, "motion": {"synthetic": True}}))
    >>> tap = ClientTap(FrameBuffer(), test, rate_hz=10.0)
    >>> tap.fs, tap.every, tap.immediate
    (1024.0, 102, False)
    """

    def __init__(self, buffer: FrameBuffer | PageProcess, test, rate_hz: float = 20.0):
        hybrid = getattr(test, "hybrid", None)
        if hybrid is None:
            expected = "a configured shaking table substructure test (stst.config.build)"
            raise ParameterError("test", expected, test)
        if not all(callable(getattr(buffer, name, None)) for name in ("offer", "put")):
            raise ParameterError("buffer", "a FrameBuffer or a PageProcess", type(buffer).__name__)
        self.buffer = buffer
        self.test = test
        self.dt = float(hybrid.dt)
        self.fs = 1.0 / self.dt
        self.n = int(hybrid.n)
        self.profile = hybrid.profile
        self.immediate = bool(hybrid.transfer.immediate)
        # τ of a row's target in its step's profile: the step's end (immediate), the next step's start
        self._tau = self.n / float(hybrid.fs) if self.immediate else 0.0
        self.every = max(1, round(1.0 / (check_positive("rate_hz", rate_hz) * self.dt)))
        self.window = max(1, round(LINK_WINDOW_S / self.dt))
        self.abort_text: str | None = None
        self._abort_lock = threading.Lock()
        self.client = None
        self.steps = 0
        self.cursor = 0
        self._sent = self._replied = 0
        self._next = self.every
        self._last_targets = None

    @property
    def rows(self) -> int:
        """The steps over so far (their REPLY read or missed): the rows the page will get."""
        return self._replied

    # -- the client's hooks ------------------------------------------------------------------

    def begin(self, client, timing: np.ndarray) -> None:
        """Called by the client before its first step: its steps and timing rows (read at frame time).

        Allocates every per-step array of the run here, so that the steps allocate nothing.
        """
        steps = int(client.steps)
        self.client, self.steps, self._timing = client, steps, timing
        self.cursor = self._sent = self._replied = 0
        self._next = self.every
        self._misses = self._run = self._longest = 0
        self._last_targets = None
        # each row's absolute target and measurement (d, v, a), valve, and the force fed back next
        self._rd, self._rv, self._ra = (np.zeros(steps) for _ in range(3))
        self._md, self._mv, self._ma, self._valve, self._force = (np.zeros(steps) for _ in range(5))
        # the ground at each row's sample, (i + 1)·n, on the server's grid j/fs
        t = (np.arange(1, steps + 1) * self.n) / float(client.hybrid.fs)
        self._ga, self._gv, self._gd = GroundKinematics.at(client.test.ground, t)

    def sent(self, i: int, targets) -> None:
        """Called after the TARGET of step ``i`` is sent: a row's target; a frame when one is due."""
        row = i if self.immediate else i - 1  # servo: row i − 1's sample is step i's first
        if row >= 0:
            d, v, a = profile_point(self.profile, targets, self.dt, self._tau)
            self._rd[row] = d + self._gd[row]
            self._rv[row] = v + self._gv[row]
            self._ra[row] = a + self._ga[row]
        self._last_targets = targets
        self._sent = i + 1
        if i >= self._next:
            self._next = i + self.every
            self._publish(i, "running", None)

    def replied(self, i: int, fields, force: float) -> None:
        """Called once step ``i`` is over: its REPLY's ``fields`` (None: a miss), the force fed back next."""
        if fields is not None:
            self._md[i] = fields.table_d_m
            self._mv[i] = fields.table_v_m_s
            self._ma[i] = fields.table_a_m_s2
            self._valve[i] = fields.valve_v
            self._run = 0
        else:  # the last measurement, held
            if i:
                self._md[i], self._mv[i], self._ma[i] = self._md[i - 1], self._mv[i - 1], self._ma[i - 1]
                self._valve[i] = self._valve[i - 1]
            self._misses += 1
            self._run += 1
            if self._run > self._longest:
                self._longest = self._run
        self._force[i] = force
        self._replied = i + 1

    def request_abort(self, text: str = ABORT_TEXT) -> None:
        """Ask the client to stop at its next step (ABORT ``OPERATOR``); thread-safe, the first text stays."""
        with self._abort_lock:
            if self.abort_text is None:
                self.abort_text = str(text) or ABORT_TEXT

    def finish(self, result) -> None:
        """Send the rows left with the run's status and the client's trip (waiting up to 1 s for room).

        The trip is the client's ``summary['trip']`` as it is: ``{reason, value, time_s, by,
        description}``, or None. The link line is then the result's: round trip percentiles over
        the whole run (``round_trip_p50_s`` / ``round_trip_p99_s``), every missed deadline (the
        one a run stopped on too).
        """
        if self.client is None:  # the session never started (no WELCOME)
            return
        summary = result.summary
        if not self.immediate and self._replied and self._replied >= self._sent:
            # the last row's sample has no next step: the server repeats the last command there
            row = self._replied - 1
            t = ((row + 1) * self.n - 1) / float(self.client.hybrid.fs)
            ga, gv, gd = (float(x[0]) for x in GroundKinematics.at(self.client.test.ground, [t]))
            tau = (self.n - 1) / float(self.client.hybrid.fs)
            d, v, a = profile_point(self.profile, self._last_targets, self.dt, tau)
            self._rd[row], self._rv[row], self._ra[row] = d + gd, v + gv, a + ga
        missed = self._timing[: self._sent, 6] == 1.0
        answered = np.flatnonzero(~missed)
        self._misses = int(missed.sum())
        self._run = int(missed.size - (answered[-1] + 1 if answered.size else 0))  # at the end, in a row
        self._longest = max(self._longest, self._run)
        frame = self._frame(self._replied, summary["status"], summary.get("trip"), summary)
        if self.buffer.put(frame, timeout=1.0):
            self.cursor = self._replied

    # -- frames --------------------------------------------------------------------------------

    def _publish(self, stop: int, status: str, trip) -> None:
        stop = min(stop, self._replied)
        if stop > self.cursor and self.buffer.offer(self._frame(stop, status, trip)):
            self.cursor = stop

    def _frame(self, stop: int, status: str, trip, summary: dict | None = None) -> Frame:
        rows = slice(self.cursor, stop)
        return Frame(
            self.cursor,
            self.fs,
            np.column_stack((self._rd[rows], self._rv[rows], self._ra[rows])),
            np.column_stack((self._md[rows], self._mv[rows], self._ma[rows])),
            self._valve[rows].copy(),
            self._force[rows].copy(),
            stop,
            self.steps,
            status,
            trip,
            {"link": self._link(stop, summary), "watchdog": self._watchdog()},
        )

    def _link(self, stop: int, summary: dict | None) -> str:
        client = self.client
        if summary is None:
            q = percentiles(self._timing[max(0, stop - self.window) : stop, 1])
            p50, p99 = (None, None) if q is None else q
            over = f"last {LINK_WINDOW_S:g} s"
        else:
            p50, p99 = summary.get("round_trip_p50_s"), summary.get("round_trip_p99_s")
            over = "whole run"
        return link_line(p50, p99, over, self._misses, self._longest, client.stale_replies, client.counters)

    def _watchdog(self) -> str:
        client = self.client
        if client.policy == "abort":
            policy = "policy abort (stops at the first miss)"
        else:
            policy = f"policy {client.policy}, abort after {client.abort_after} consecutive misses"
        grace = f", grace {client.grace_s:g} s" if client.grace_s else ""
        return f"{policy}{grace}; consecutive misses now {self._run}"
