"""The virtual shaking table controller of a real-time test: the server side of the UDP split (``stst serve``).

The server owns the table, its controller and the specimen of a test
configuration (the objects :class:`~stst.hybrid.HybridTest` gets) and runs one
session of the protocol of ``docs/protocol.md`` with one client:

1. it waits for a HELLO and answers WELCOME: accepted, with a fresh nonce of
   its own and the force measured at t_0 (the table at rest), or refused with
   the reason when the client runs another test (Δt or fs not the server's:
   ``RATE_MISMATCH``; another profile: ``PROFILE_UNSUPPORTED``; another
   configuration file or number of steps: ``CONFIG_MISMATCH``; another
   protocol version: ``VERSION_MISMATCH``; a second client: ``BUSY``). An
   accepted HELLO is an *offer*: the session is the first whose datagram comes
   tagged with both nonces (:class:`~stst.realtime.protocol.Session`), and only
   then does the server connect its socket to that client. A HELLO replayed
   from a recording gets an offer its sender cannot use (it does not hold the
   key to tag under the new nonce), so it can neither run the table nor keep
   the real client out;
2. for the TARGET of step i it computes the step's commands itself (profile,
   ground motion, lead, latency: :class:`~stst.realtime.tableside.TableSide`,
   the table half of the offline loop), commands the table sample by sample
   at fs in wall-clock time, and answers one REPLY with the force measured
   at t_{i+1}, the table's measurement, the valve drive and its state;
3. on a trip it sends one TRIP, brings the table to rest along the interlock's
   ramp, one sample per 1/fs (answering TARGETs with REPLYs in state RAMPING,
   then AT_REST), and closes the session with BYE.

The sample clock. Sample s of the test is due at e + s/fs, where the epoch e
is the earliest arrival seen so far of a step's TARGET less its step's time,
min_i(arrival_i − i·Δt): the client's clock sets the pace, and a TARGET that
arrives late (a delayed datagram, a busy client) has its first samples
commanded at once until the server is back on its clock, so that the REPLY
leaves on time. How late each call of the table is after its deadline is
logged (``lateness_s``); a real table cannot catch up, so that lateness is
what a real controller would have suffered.

Interlocks, each a trip that ramps the table to rest (never a jump in the command):

* the table's envelope (:class:`~stst.envelope.TableLimits`: stroke, velocity,
  acceleration, valve), checked on every sample as the offline loop checks it;
* ``TARGET_OUT_OF_RANGE``: a step whose commands leave the stroke, velocity or
  acceleration limit is refused before any of its samples is commanded;
* ``TARGET_DISCONTINUOUS``: a step whose target path jumps from the last one
  accepted (the table at rest before the first) faster than the velocity limit
  between two samples, or its velocity faster than the acceleration limit over
  one integration step, is refused before any of its samples is commanded (the
  offline loop's own check, :meth:`stst.envelope.TableLimits.check_commands`);
* ``FORCE``: the measured (fed-back) force beyond ``force_limit_n``, when given
  (the envelope has no force limit);
* ``WATCHDOG``: no valid TARGET for ``watchdog_s`` (counted from the first TARGET);
* ``STEP_ORDER``: a TARGET of another step than the next (a lost TARGET);
* ``ABORT``: the client's ABORT (or its BYE before the last step);
* ``OPERATOR``: Ctrl-C at the server, or the abort of the monitor page (``stst serve --monitor
  --allow-abort``: :class:`~stst.monitor.server_tap.ServerTap`), checked before every sample and
  while waiting for a datagram.

A datagram the :class:`~stst.realtime.Receiver` rejects is never acted on
and never answered; it is only counted. Every sample (:data:`SAMPLE_COLUMNS`)
and every step (:data:`STEP_COLUMNS`) goes to a crash-safe
:class:`~stst.realtime.runlog.RunLog`, closed with the summary (the trip, the
protocol counters, the timing).

Examples
--------
>>> from stst.config import config_from_dict, build
>>> test = build(config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}}))
>>> server = TableServer(test, b"config", bytes(32), bind="127.0.0.1:0")
>>> server.url.startswith("udp://127.0.0.1:"), server.steps, server.watchdog_s
(True, 128, 0.1)
>>> server.close()
"""

from __future__ import annotations

import gc
import math
import select
import socket
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stst.errors import Described, ParameterError, check_nonnegative, check_positive
from stst.realtime import (
    COUNTERS,
    FROM_CLIENT,
    NONCE_SIZE,
    Kind,
    Receiver,
    Sender,
    ServerState,
    Session,
    TripReason,
    WelcomeStatus,
    check_key,
    config_digest,
    new_nonce,
    profile_code,
    step_targets,
    trip_reason,
)
from stst.realtime.link import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    FLUSH_S,
    SPIN_S,
    bind_socket,
    finite_or,
    format_address,
    read_waiting,
    receive,
    timing_summary,
    wait_until,
)
from stst.realtime.runlog import LogGroup, RunLog
from stst.realtime.tableside import SAMPLE_COLUMNS, TableSide

__all__ = ["TableServer", "STEP_COLUMNS", "MAX_PEERS", "default_watchdog_s"]

STEP_COLUMNS = {
    "d_m": "m",
    "v_m_s": "m/s",
    "a_m_s2": "m/s^2",
    "d_next_m": "m",
    "force_n": "N",
    "arrival_s": "s",
    "server_s": "s",
    "max_lateness_s": "s",
    "state": "",
}
"""The server's per-step log: the TARGET's d, v, a and d_next (relative to the ground), the force
replied, how late the TARGET arrived after its step's start on the server's clock (``arrival_s``),
the time from its arrival to the REPLY (``server_s``), the latest call of the step after its
deadline and the state after the step."""

MAX_PEERS = 16
"""Senders the server keeps a receiver (and an offer, after an accepted HELLO) for; a new sender
beyond these takes the place of the one heard from longest ago, whose counts go to the totals of
``counters_other`` (a flood from many ports cannot grow the server's memory)."""
_NO_NONCE = bytes(NONCE_SIZE)  # WELCOME's nonces when it refuses
_ABORT_POLL_S = 0.05  # with a monitor: how often the waits look at its abort [s]
RECEIVE_BUFFER_BYTES = 1 << 20
"""The session socket's receive buffer (SO_RCVBUF) [bytes]: some 1,000 datagrams of up to 1 KiB
(the kernel's accounting doubles the size asked for), while a session's client has at most a few
in flight: room for a burst that arrives before the session's socket is connected to its client."""
PENDING_MESSAGES = 64
"""Accepted messages of the client read while the server waits between samples, kept for the loop
(an honest client has one TARGET in flight; more than this many are dropped, and the lost TARGET
trips STEP_ORDER as any lost TARGET does)."""


@dataclass
class _Peer:
    """One sender's address, the guard of its datagrams and the numbering of the server's answers to it."""

    address: tuple
    receiver: Receiver
    sender: Sender


def default_watchdog_s(dt: float) -> float:
    """The default watchdog: 0.1 s or 10 integration steps, whichever is longer.

    Examples
    --------
    >>> default_watchdog_s(1 / 256), default_watchdog_s(0.02)
    (0.1, 0.2)
    """
    return max(0.1, 10.0 * dt)


class TableServer:
    """One session of the virtual table controller (see the module docstring).

    Parameters
    ----------
    test : ConfiguredTest
        The built configuration (:func:`stst.config.build`) of an STST.
    config_bytes : bytes
        The exact bytes of its configuration file (HELLO's digest is checked against them).
    key : bytes
        The shared key (:func:`stst.realtime.load_key`).
    bind : str
        ``HOST:PORT`` to listen on; port 0 lets the system choose (:attr:`url` tells).
    allow_remote : bool
        Allow a non-loopback ``bind``.
    watchdog_s : float, optional
        Trip when no valid TARGET arrives for this long [s] after the first;
        :func:`default_watchdog_s` by default.
    force_limit_n : float, optional
        Trip when the measured (fed-back) force exceeds this [N]; none by default.
    log : str or Path, optional
        A new file for the :class:`~stst.realtime.runlog.RunLog` of every sample and step.
    spin_s : float
        How long before a sample's deadline the server stops sleeping and spins [s].
    monitor : ServerTap, optional
        The live monitor's feed (:class:`~stst.monitor.server_tap.ServerTap`): called with the rows
        of :data:`SAMPLE_COLUMNS` as they are logged, told of a trip at once; when its
        ``abort_text`` is set, the server trips (``OPERATOR``) at its next sample or while waiting.

    Examples
    --------
    >>> from stst.config import config_from_dict, build
    >>> test = build(config_from_dict({"test": {"kind": "stt", "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "linear-tld", "units_on_table": 24},
    ...     "table": {"kind": "paper"}, "controller": {"kind": "tvc"}, "motion": {"synthetic": True}}))
    >>> TableServer(test, b"", bytes(32))
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: config: expected a shaking table substructure test (test.kind = "stst"), got stt
    """

    def __init__(
        self,
        test,
        config_bytes: bytes,
        key: bytes,
        *,
        bind: str = f"{DEFAULT_HOST}:{DEFAULT_PORT}",
        allow_remote: bool = False,
        watchdog_s: float | None = None,
        force_limit_n: float | None = None,
        log: str | Path | None = None,
        spin_s: float = SPIN_S,
        monitor=None,
    ):
        hybrid = getattr(test, "hybrid", None)
        if hybrid is None:
            kind = Described(test.config["test"]["kind"]) if hasattr(test, "config") else test
            raise ParameterError("config", 'a shaking table substructure test (test.kind = "stst")', kind)
        self.hybrid = hybrid
        self._key = check_key("key", key)
        self.digest = config_digest(bytes(config_bytes))
        self.steps = int(np.floor(test.ground.run_length(test.duration) / hybrid.dt + 1e-9))
        self.watchdog_s = (
            default_watchdog_s(hybrid.dt) if watchdog_s is None else check_positive("watchdog_s", watchdog_s)
        )
        self.force_limit_n = None if force_limit_n is None else check_positive("force_limit_n", force_limit_n)
        self.spin_s = check_nonnegative("spin_s", spin_s)
        self.side = TableSide(hybrid, test.ground, self.steps)
        self._period_ns = 1e9 / hybrid.fs
        self.sock = bind_socket("bind", bind, allow_remote)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        self._connected = False
        self._pending: deque = deque()
        self.dropped_pending = 0
        try:
            self._log = (
                None
                if log is None
                else RunLog(
                    log,
                    {
                        "fast": LogGroup(1.0 / hybrid.fs, SAMPLE_COLUMNS),
                        "steps": LogGroup(hybrid.dt, STEP_COLUMNS),
                    },
                    role="server",
                    config=bytes(config_bytes).decode("utf-8", errors="replace"),
                    flush_s=2 * FLUSH_S,
                    buffer_rows=1 << 16,
                )
            )
        except BaseException:
            self.sock.close()
            raise
        self._peers: dict = {}  # address -> _Peer, the one heard from longest ago first
        self._forgotten = dict.fromkeys(COUNTERS, 0)  # the counts of the peers that made room
        self._peer = None  # the session's client: its address, once its first session datagram came
        self._client: _Peer | None = None
        self._refused: list[dict] = []
        self._force0 = 0.0
        self._start_rows: list = []
        self.state = ServerState.IDLE
        self.status = "no session"
        self.trip: dict | None = None
        self.error: str | None = None
        self._trip_code = TripReason.NONE
        self._trip_value = 0.0
        self.steps_done = 0
        self._client_bye = False
        self._epoch: int | None = None
        self._last_deadline = 0
        self._flushed = time.monotonic()
        self._lateness: list[float] = []
        self._calls: list[float] = []
        self._late_arrivals = 0
        self._max_step = 0.0
        self._last_d: float | None = None
        self._peak_d = 0.0
        self.monitor = monitor
        self._last_target: int | None = None  # when the last valid TARGET came (perf_counter_ns)
        self._served: list[float] = []  # per step: TARGET's arrival to REPLY [s]

    @property
    def url(self) -> str:
        """Where the server listens, ``udp://HOST:PORT``."""
        return format_address(self.sock.getsockname())

    @property
    def tracked_senders(self) -> int:
        """How many senders the server keeps a receiver for now: at most :data:`MAX_PEERS`."""
        return len(self._peers)

    @property
    def last_target_ns(self) -> int | None:
        """When the last valid TARGET came (:func:`time.perf_counter_ns`), or ``None`` before the first."""
        return self._last_target

    @property
    def late_arrivals(self) -> int:
        """How many TARGETs so far came more than one period later than their schedule (the earliest one sets it)."""
        return self._late_arrivals

    @property
    def served_s(self) -> list[float]:
        """Per step so far: the server's time from a TARGET's arrival to its REPLY [s].

        The server's own list, not a copy, so that reading it (or its last values) per frame stays
        cheap: do not modify it.
        """
        return self._served

    def close(self) -> None:
        """Close the socket (and the log, if :meth:`serve` did not)."""
        if self._log is not None and not self._log.closed:
            self._log.close(self.status, self.summary())
        self.sock.close()

    def serve(self) -> dict:
        """Run one session: wait for a client, follow its targets, end at rest; return :meth:`summary`.

        Returns
        -------
        dict
            See :meth:`summary`.
        """
        collecting = gc.isenabled()
        try:
            self._start_rows = self.side.start()  # the table at rest: WELCOME tells its force at t_0
            self._force0 = float(self.side.sample.force)
            try:
                self._await_session()
            except KeyboardInterrupt:
                return self.summary()
            if self._peer is None:  # the monitor's abort before any client came
                self._trip(TripReason.OPERATOR, 0.0, f"{self.monitor.abort_text} (before any client)")
                self.state = ServerState.AT_REST
                return self.summary()
            gc.freeze()  # no pause to collect the objects of the imports during the run
            gc.disable()
            self._run()
        except Exception as err:
            self.status, self.error = "error", f"{type(err).__name__}: {err}"
            raise
        finally:
            if collecting:
                gc.enable()
                gc.unfreeze()
            self.close()
        return self.summary()

    def summary(self) -> dict:
        """How the session went: status, trip, steps, protocol counters, timing, command steps.

        ``status`` is ``'ok'`` (every step run, the client said BYE), ``'aborted'``
        (a trip: ``trip`` says which, when and why), ``'diverged'`` (a
        non-finite measurement or force, no envelope to trip) or ``'no session'``.
        ``counters`` are the session client's :class:`~stst.realtime.Receiver`
        counts, ``counters_other`` those of every other sender together.
        ``hellos_refused`` lists the first :data:`MAX_PEERS` HELLOs refused
        (``client``, ``status`` and, for ``VERSION_MISMATCH``, the client's ``version``).
        ``max_command_step_m`` is the largest change of the commanded
        displacement between two samples [m], from the table's start on (the
        first command's step included). ``pending_dropped`` counts the
        client's accepted messages read during a step beyond :data:`PENDING_MESSAGES`.
        """
        own, other = self.counters()
        lateness = np.asarray(self._lateness)
        late = int(np.sum(lateness > self._period_ns * 1e-9))
        return {
            "status": self.status,
            "trip": self.trip,
            "error": self.error,
            "steps": self.steps,
            "steps_done": self.steps_done,
            "samples": self.side.calls,
            "client": None if self._peer is None else format_address(self._peer),
            "counters": own,
            "counters_other": other,
            "hellos_refused": list(self._refused),
            "watchdog_s": self.watchdog_s,
            "force_limit_n": self.force_limit_n,
            "late_samples": late,
            "late_arrivals": self._late_arrivals,
            **timing_summary("lateness", lateness),
            **timing_summary("call", self._calls),
            "max_command_step_m": self._max_step,
            "pending_dropped": self.dropped_pending,
            "peak_table_displacement_m": self._peak_d,
        }

    def counters(self) -> tuple[dict | None, dict]:
        """The session client's receiver counts (None before the session) and every other sender's together.

        Keys :data:`~stst.realtime.codes.COUNTERS`; the others' include those of the senders whose
        receivers made room for newer ones (:data:`MAX_PEERS`).
        """
        other = dict(self._forgotten)
        for peer in list(self._peers.values()):
            if peer is not self._client:
                for name, count in peer.receiver.counts.items():
                    other[name] += count
        return (None if self._client is None else self._client.receiver.counts), other

    # -- the session ---------------------------------------------------------------------------

    def _await_session(self) -> None:
        """Answer HELLOs until a client's first datagram tagged with its session's nonces comes (or the monitor's abort)."""
        monitor = self.monitor
        while self._peer is None:
            if monitor is not None and monitor.abort_text is not None:
                return
            got = self._next(None if monitor is None else _ABORT_POLL_S)
            if got is not None:
                self._pending.appendleft(got)  # the session's first message, for the loop

    def _run(self) -> None:
        rows = self._start_rows
        self._last_d = self.side.last_command[0]  # the table's start: the first command step counts too
        self._emit(rows)
        last_target = None
        watchdog_ns = int(self.watchdog_s * 1e9)
        monitor = self.monitor
        try:
            while self.trip is None and self.status != "diverged":
                if monitor is not None and monitor.abort_text is not None:
                    self._trip(TripReason.OPERATOR, 0.0, monitor.abort_text)
                    break
                timeout = (
                    None
                    if last_target is None
                    else (last_target + watchdog_ns - time.perf_counter_ns()) / 1e9
                )
                if monitor is not None:  # wake up now and then to see the monitor's abort
                    timeout = _ABORT_POLL_S if timeout is None else min(timeout, _ABORT_POLL_S)
                got = self._next(timeout)
                if got is None:
                    if last_target is None:
                        continue  # (monitored) no TARGET yet: no watchdog
                    waited_ns = time.perf_counter_ns() - last_target
                    if waited_ns < watchdog_ns:
                        continue  # (monitored) woken up for the abort only
                    waited = waited_ns / 1e9
                    self._trip(TripReason.WATCHDOG, waited, f"no valid TARGET for {waited:.3f} s")
                    break
                message, received = got
                if message.kind is Kind.TARGET:
                    step = message.fields.step
                    if step != self.steps_done:
                        self._trip(
                            TripReason.STEP_ORDER,
                            step,
                            f"TARGET of step {step} when step {self.steps_done} was due",
                        )
                        self._reply(step, received)
                        break
                    last_target = self._last_target = received
                    self._step(step, message, received)
                elif message.kind is Kind.ABORT:
                    reason = message.fields.reason
                    self._trip(
                        TripReason.ABORT, int(reason), f"the client aborted: {reason.name} ({reason.meaning})"
                    )
                elif message.kind is Kind.BYE:
                    self._client_bye = True
                    if self.steps_done < self.steps:
                        self._trip(
                            TripReason.ABORT,
                            0.0,
                            f"the client closed the session after {self.steps_done} of {self.steps} steps",
                        )
                    else:
                        self.status = "ok"
                        break
        except KeyboardInterrupt:
            self._trip(TripReason.OPERATOR, 0.0, "stopped at the server (Ctrl-C)")
        if self.trip is not None:
            self._ramp()
        self.state = ServerState.AT_REST
        self._emit(self.side.finish(int(self.state)))
        if self.trip is not None:
            self._linger()
        self._send(Kind.BYE, {"steps": self.steps_done})

    def _hello(self, message, sender, peer: _Peer) -> None:
        """Answer a HELLO: an offer of a session (the same one again for a retried HELLO), or the refusal."""
        hello = message.fields
        status = self._welcome_status(hello)
        if self._peer is not None and sender != self._peer:
            status = WelcomeStatus.BUSY
        offer = peer.sender.session
        if status is WelcomeStatus.ACCEPTED and (offer is None or offer.client_nonce != hello.client_nonce):
            if sender == self._peer:  # the session's client, with another nonce: another client at its port
                status = WelcomeStatus.BUSY
            else:  # a new offer; a retried HELLO (its WELCOME lost) gets the same one again
                offer = Session(hello.client_nonce, new_nonce())
                peer.sender.session = peer.receiver.session = offer
                self.state = ServerState.READY
        if status is not WelcomeStatus.ACCEPTED:
            self._refuse(sender, peer, status, hello.client_nonce)
            return
        fields = self._welcome(status, hello.client_nonce) | {
            "server_nonce": offer.server_nonce,
            "force_n": self._force0,
        }
        self._send(Kind.WELCOME, fields, peer)

    def _welcome(self, status: WelcomeStatus, client_nonce: bytes) -> dict:
        return {
            "status": status,
            "fs_hz": self.hybrid.fs,
            "dt_s": self.hybrid.dt,
            "config_digest": self.digest,
            "client_nonce": client_nonce,
            "server_nonce": _NO_NONCE,
            "force_n": 0.0,
        }

    def _refuse(self, sender, peer: _Peer, status: WelcomeStatus, client_nonce: bytes, version=None) -> None:
        """Answer a HELLO with a refusal, noted in the summary (the first :data:`MAX_PEERS`)."""
        self._send(Kind.WELCOME, self._welcome(status, client_nonce), peer)
        if len(self._refused) < MAX_PEERS:
            refusal = {"client": format_address(sender), "status": status.name}
            self._refused.append(refusal if version is None else refusal | {"version": version})

    def _welcome_status(self, hello) -> WelcomeStatus:
        dt, fs = self.hybrid.dt, self.hybrid.fs
        ratio = hello.dt_s * hello.fs_hz
        if (
            not math.isclose(hello.dt_s, dt, rel_tol=1e-12)
            or not math.isclose(hello.fs_hz, fs, rel_tol=1e-12)
            or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio)
        ):
            return WelcomeStatus.RATE_MISMATCH
        if hello.profile != profile_code(self.hybrid.profile):
            return WelcomeStatus.PROFILE_UNSUPPORTED
        if hello.config_digest != self.digest or hello.steps != self.steps:
            return WelcomeStatus.CONFIG_MISMATCH
        if not math.isfinite(self._force0):  # the specimen's force at rest is no number
            return WelcomeStatus.NOT_READY
        return WelcomeStatus.ACCEPTED

    def _step(self, i: int, message, received: int) -> None:
        side, n = self.side, self.side.n
        self.state = ServerState.RUNNING
        start = received - int(i * self.hybrid.dt * 1e9)
        self._epoch = start if self._epoch is None else min(self._epoch, start)
        arrival = (received - self._epoch) / 1e9 - i * self.hybrid.dt
        self._late_arrivals += arrival > self._period_ns * 1e-9
        targets = step_targets(message.fields, self.hybrid.dt)
        wanted, given = side.commands(i, targets)
        refused = side.check_commands(wanted, given)
        worst = np.nan
        monitor = self.monitor
        if refused is not None:
            text = refused.describe().removeprefix("aborted: ")
            self._trip(trip_reason(refused.limit), refused.value, f"step {i}: {text}")
        else:
            worst = 0.0
            for k in range(n):
                if monitor is not None and monitor.abort_text is not None:
                    self._trip(TripReason.OPERATOR, 0.0, monitor.abort_text)
                    break
                deadline = self._epoch + round((i * n + k) * self._period_ns)
                late = (self._wait(deadline) - deadline) / 1e9
                self._last_deadline = deadline
                worst = max(worst, late)
                sample, rows = side.call(wanted[k], given[k], late, int(self.state), i)
                self._emit(rows)
                if sample.trip is not None:
                    trip = sample.trip.at(side.calls / self.hybrid.fs)
                    self._trip(trip_reason(trip.limit), trip.value, trip.describe(), trip.time_s)
                    break
                if sample.diverged:
                    self.status, self.state = "diverged", ServerState.AT_REST
                    break
                if self.force_limit_n is not None and not abs(sample.force) <= self.force_limit_n:
                    self._trip(
                        TripReason.FORCE,
                        sample.force,
                        f"measured force {sample.force:.4g} N beyond the limit {self.force_limit_n:.4g} N",
                    )
                    break
            if self.trip is None and self.status != "diverged":
                self.steps_done += 1
        fields = message.fields
        force = self._reply(i, received)
        served = (time.perf_counter_ns() - received) / 1e9
        self._served.append(served)
        if self._log is not None:
            row = [
                fields.d_m,
                fields.v_m_s,
                fields.a_m_s2,
                fields.d_next_m,
                force,
                arrival,
                served,
                worst,
                int(self.state),
            ]
            self._log.append("steps", row)
        self._flush_if_due()

    def _trip(self, reason: TripReason, value: float, text: str, time_s: float | None = None) -> None:
        if time_s is None:
            time_s = self.side.calls / self.hybrid.fs
        self.status, self.state = "aborted", ServerState.RAMPING
        self._trip_code, self._trip_value = reason, float(value)
        self.trip = {"reason": reason.name, "value": float(value), "time_s": time_s, "description": text}
        self._send(Kind.TRIP, {"reason": reason, "value": float(value), "time_s": time_s})
        if self.monitor is not None:
            self.monitor.publish()  # the page learns of the trip now, not at the next frame

    def _ramp(self) -> None:
        count = self.side.start_ramp()
        first = max(time.perf_counter_ns(), self._last_deadline + round(self._period_ns))
        for r in range(count):
            deadline = first + round(r * self._period_ns)
            late = (self._wait(deadline) - deadline) / 1e9
            _, rows = self.side.ramp_call(late, int(self.state))
            self._emit(rows)
            self._answer(0.0)
        self.state = ServerState.AT_REST

    def _linger(self) -> None:
        """At rest after a trip: answer TARGETs until the client's BYE or a watchdog's silence."""
        while not self._client_bye and self._answer(self.watchdog_s):
            pass

    def _answer(self, timeout_s: float) -> bool:
        """Answer the datagrams waiting (within ``timeout_s`` for the first) while tripped; False if none came."""
        came = False
        while (got := self._next(timeout_s)) is not None:
            came, timeout_s = True, 0.0
            message, received = got
            if message.kind is Kind.TARGET:
                self._reply(message.fields.step, received)
            elif message.kind is Kind.BYE:
                self._client_bye = True
        self._flush_if_due()
        return came

    # -- datagrams -----------------------------------------------------------------------------

    def _wait(self, deadline_ns: int) -> int:
        """Wait for a sample's deadline, reading the socket meanwhile; return the time it woke [ns].

        The datagrams that come while the table's samples are commanded are read as they come
        (:meth:`_drain`), so that the receive buffer never fills during a step; the last
        ``spin_s`` before the deadline are spun, as :func:`~stst.realtime.link.wait_until` does.
        """
        while (left_ns := deadline_ns - time.perf_counter_ns() - int(self.spin_s * 1e9)) > 0:
            if select.select([self.sock], [], [], left_ns * 1e-9)[0]:
                self._drain()
        return wait_until(deadline_ns, self.spin_s)

    def _drain(self) -> None:
        """Read every datagram waiting; keep the session client's accepted messages for :meth:`_next`."""
        while (got := read_waiting(self.sock)) is not None:
            message = self._accepted(*got)
            if message is None:
                continue
            if len(self._pending) < PENDING_MESSAGES:
                self._pending.append(message)
            else:
                self.dropped_pending += 1

    def _accepted(self, data: bytes, sender, received: int):
        """(message, received) of a datagram of the session, or None (counted; a HELLO is answered here).

        The first datagram that comes tagged with an offer's nonces opens the session: the server
        connects its socket to that client, and from then on the kernel queues no other sender's
        datagram for it.
        """
        peer = self._peer_of(sender)
        message = peer.receiver.accept(data)
        if message is None:
            rejection = peer.receiver.last_rejection
            if rejection.reason == "wrong_version" and rejection.kind == Kind.HELLO and self._open():
                self._refuse(sender, peer, WelcomeStatus.VERSION_MISMATCH, _NO_NONCE, rejection.version)
            return None
        if message.kind is Kind.HELLO:
            if self._open():
                self._hello(message, sender, peer)
            return None
        if self._peer is None:  # authentic under an offer's nonces: this client's session
            self._peer, self._client = sender, peer
            self.sock.connect(sender)
            self._connected = True
        return (message, received) if sender == self._peer else None

    def _open(self) -> bool:
        """Whether HELLOs are answered: until the session's first step runs."""
        return self.state in (ServerState.IDLE, ServerState.READY) and self.trip is None

    def _next(self, timeout_s: float | None):
        """The next accepted message of the session's client, as (message, received); None after ``timeout_s``."""
        if self._pending:
            return self._pending.popleft()
        deadline = None if timeout_s is None else time.perf_counter_ns() + int(max(0.0, timeout_s) * 1e9)
        while True:
            left = None if deadline is None else (deadline - time.perf_counter_ns()) / 1e9
            got = receive(self.sock, left if left is None else max(0.0, left))
            if got is None:
                if deadline is None or time.perf_counter_ns() >= deadline:
                    return None
                continue
            data, sender, received = got
            taken = self._accepted(data, sender, received)
            if taken is not None:
                return taken

    def _peer_of(self, sender) -> _Peer:
        """The sender's receiver and sender, made on its first datagram (the longest silent one makes room)."""
        peer = self._peers.pop(sender, None)
        if peer is None:
            if len(self._peers) >= MAX_PEERS:
                oldest = next(a for a, p in self._peers.items() if p is not self._client)
                for name, count in self._peers.pop(oldest).receiver.counts.items():
                    self._forgotten[name] += count
            peer = _Peer(sender, Receiver(self._key, kinds=FROM_CLIENT), Sender(self._key))
        self._peers[sender] = peer  # the newest heard from last
        return peer

    def _reply(self, step: int, received: int) -> float:
        sample = self.side.sample
        m = sample.measurement
        force = finite_or(sample.force)
        self._send(
            Kind.REPLY,
            {
                "step": step,
                "force_n": force,
                "table_d_m": finite_or(m[0]),
                "table_v_m_s": finite_or(m[1]),
                "table_a_m_s2": finite_or(m[2]),
                "valve_v": finite_or(sample.valve),
                "state": self.state,
                "trip_reason": self._trip_code,
                "trip_value": self._trip_value,
                "compute_s": (time.perf_counter_ns() - received) / 1e9,
            },
        )
        return force

    def _send(self, kind: Kind, fields: dict, peer: _Peer | None = None) -> None:
        """Send to ``peer`` (by default the session's client); once connected, to the client only."""
        peer = self._client if peer is None else peer
        if peer is None or (self._connected and peer is not self._client):
            return
        try:
            datagram = peer.sender.encode(kind, fields)
            if self._connected:
                self.sock.send(datagram)
            else:
                self.sock.sendto(datagram, peer.address)
        except OSError:  # the client's host unreachable: the watchdog decides, not the socket
            pass

    # -- the log -------------------------------------------------------------------------------

    def _emit(self, rows: list) -> None:
        if self.monitor is not None:
            self.monitor(rows)
        for row in rows:
            d = row[3]
            if self._last_d is not None:
                self._max_step = max(self._max_step, abs(d - self._last_d))
            self._last_d = d
            if math.isfinite(row[9]):
                self._peak_d = max(self._peak_d, abs(row[9]))
            if math.isfinite(row[16]):
                self._lateness.append(row[16])
                self._calls.append(row[19])
        if self._log is not None and rows:
            self._log.append("fast", rows)

    def _flush_if_due(self) -> None:
        if self._log is not None and time.monotonic() - self._flushed >= FLUSH_S:
            self._log.flush()
            self._flushed = time.monotonic()
