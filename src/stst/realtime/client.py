"""The real-time client: the numerical substructure integrated at wall-clock Δt against a table server.

The client is the numerical half of :class:`~stst.hybrid.HybridTest`'s
reference loop (paper §3.3 steps 2–4, the explicit CDM of
:class:`~stst.integrators.CentralDifference`); the table half runs in the
server (:mod:`stst.realtime.server`). One session:

1. HELLO (Δt, fs, steps, profile, the configuration file's digest and a fresh
   nonce), answered by WELCOME (the server's nonce, the force at t_0): a
   refusal is an error naming the server's reason, a server of another
   protocol version an error naming its version; from then on every datagram's
   tag covers both nonces (:class:`~stst.realtime.protocol.Session`);
2. step i starts at T0 + i·Δt on the client's clock: with the force f_{E,i}
   (at i = 0 WELCOME's, measured by the server at t_0 with the table at rest) the integrator
   gives the step's targets, sent as TARGET; the client then waits for the
   REPLY of step i, which carries f_{E,i+1}, until the step's deadline
   T0 + (i+1)·Δt (plus ``grace_s``, 0 by default);
3. a REPLY not there by the deadline (late, lost, rejected) is a *miss*,
   handled by the late-reply policy (:data:`POLICIES`):

   * ``'hold'`` — feed back the last force again, f_{i+1} = f_i;
   * ``'extrapolate'`` — extrapolate the last two, f_{i+1} = 2 f_i − f_{i−1};
   * ``'abort'`` — stop at the first miss;

   with hold or extrapolate, ``abort_after`` consecutive misses stop the test
   too. A REPLY that comes after its deadline is not used: counted as stale,
   or refused as out of order when the next one came first. Stopping sends ABORT with its reason (``REPLY_TIMEOUT``,
   ``DIVERGED`` for a non-finite state, ``OPERATOR`` for Ctrl-C or the monitor page's abort), and the
   server ramps the table to rest;
4. a TRIP from the server (or a REPLY in state RAMPING / AT_REST) stops the
   integration, as an interlock trip stops the offline loop;
5. BYE, then the client waits for the server's BYE (the table at rest).

Per step the client records its compute time (wake-up to TARGET sent), the
round trip (TARGET sent to REPLY read), the server's own time (REPLY's
``compute_s``, its paced samples), the link's share (the round trip less the
server's time), how long before its step's end the REPLY was read
(``slack_s``), the miss and what force was fed back (:data:`TIMING_COLUMNS`).

With no miss and the same configuration the client's signals equal the
offline loop's to the last bit (the server mirrors its table half exactly).

Examples
--------
>>> POLICIES
('hold', 'extrapolate', 'abort')
>>> substitute("extrapolate", [1.0, 3.0], 1)
5.0
"""

from __future__ import annotations

import gc
import math
import time
from pathlib import Path

import numpy as np

from stst.errors import Described, ParameterError, check_choice, check_nonnegative
from stst.motions import GroundKinematics
from stst.realtime import (
    FROM_SERVER,
    PROTOCOL_VERSION,
    AbortReason,
    Kind,
    ProtocolError,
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
    target_fields,
)
from stst.realtime.link import FLUSH_S, SPIN_S, connect_socket, receive, timing_summary, wait_until
from stst.realtime.runlog import LogGroup, RunLog
from stst.results import Result, SignalGroup

__all__ = ["POLICIES", "SOURCES", "TIMING_COLUMNS", "RealtimeClient", "substitute", "slow_columns"]

POLICIES = ("hold", "extrapolate", "abort")
"""The late-reply policies (see the module docstring)."""

SOURCES = ("reply", "hold", "extrapolate")
"""Where a fed-back force came from: the ``force_source`` codes 0, 1, 2 of :data:`TIMING_COLUMNS`."""

TIMING_COLUMNS = {
    "compute_s": "s",
    "round_trip_s": "s",
    "server_s": "s",
    "link_s": "s",
    "slack_s": "s",
    "wake_lateness_s": "s",
    "missed": "",
    "force_source": "",
}
"""The client's per-step timing (one row per TARGET sent): compute time, round trip, the server's
``compute_s``, the link's share of the round trip, the time left before the step's end when the
REPLY was read (negative within the grace; NaN for a miss), how late the step started after
T0 + i·Δt, 1 for a missed deadline, and the :data:`SOURCES` code of the force fed back at the next
step."""

_WELCOME_RETRY_S = 0.25


def substitute(policy: str, forces, i: int) -> float:
    """The force fed back at step i + 1 when the REPLY of step i is missing, by ``policy``.

    Parameters
    ----------
    policy : {'hold', 'extrapolate'}
    forces : sequence of float
        The forces fed back so far, f_0 … f_i.
    i : int

    Examples
    --------
    >>> substitute("hold", [1.0, 3.0], 1), substitute("extrapolate", [2.0], 0)
    (3.0, 2.0)
    """
    if policy == "extrapolate" and i >= 1:
        return 2.0 * forces[i] - forces[i - 1]
    return float(forces[i])


def slow_columns(labels) -> dict[str, str]:
    """The names and units of the slow group, as :meth:`HybridTest.run <stst.hybrid.HybridTest.run>` names them.

    Examples
    --------
    >>> list(slow_columns(["roof"]))
    ['d_roof', 'v_roof', 'a_roof', 'abs_a_roof', 'ground_a', 'ground_v', 'ground_d', 'interface_force']
    """
    columns = {}
    for label in labels:
        name = label.replace(" ", "_")
        columns.update({f"d_{name}": "m", f"v_{name}": "m/s", f"a_{name}": "m/s^2", f"abs_a_{name}": "m/s^2"})
    return columns | {"ground_a": "m/s^2", "ground_v": "m/s", "ground_d": "m", "interface_force": "N"}


class RealtimeClient:
    """One real-time session against a table server (see the module docstring).

    Parameters
    ----------
    test : ConfiguredTest
        The built configuration of an STST (:func:`stst.config.build`), the server's too.
    config_bytes : bytes
        The exact bytes of its configuration file (their digest goes in HELLO).
    key : bytes
        The shared key.
    controller : str
        The server, ``udp://HOST:PORT``.
    late_policy : {'hold', 'extrapolate', 'abort'}
    abort_after : int
        Consecutive misses that stop a test under hold or extrapolate, ≥ 1.
    grace_s : float
        How long after the step's end a REPLY still counts [s] (0: the REPLY of
        step i is due at T0 + (i+1)·Δt). Step i + 1 then starts when the REPLY
        comes, and the server commands its first samples late (its log says by
        how much): for rehearsals on a machine that is not real-time.
    log : str or Path, optional
        A new file for the client's :class:`~stst.realtime.runlog.RunLog`.
    hello_timeout_s : float
        How long to wait for WELCOME [s] (HELLO is repeated every 0.25 s).
    bye_timeout_s : float
        How long to wait for the server's BYE at the end [s].
    spin_s : float
        How long before a step's start the client stops sleeping and spins [s].
    monitor : ClientTap, optional
        The live monitor's feed (:class:`stst.monitor.client_tap.ClientTap`, or
        any object with its hooks): the client calls ``monitor.begin(client,
        timing)`` before the first step; once TARGET i is on its way (while
        the server runs the step's samples), ``monitor.replied(i − 1, fields,
        force)`` (``fields`` the REPLY's of step i − 1, None for a miss;
        ``force`` what was fed back at step i) and ``monitor.sent(i,
        targets)``; ``replied`` of the last step once the loop ends. Between a
        REPLY and the next TARGET the client only reads ``monitor.abort_text``:
        once it is not None the client stops with ABORT ``OPERATOR`` (the
        trip's description is that text).

    Examples
    --------
    >>> from stst.config import config_from_dict, build
    >>> test = build(config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    ...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}}))
    >>> RealtimeClient(test, b"", bytes(32), "udp://127.0.0.1:47100", late_policy="wait")
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: late_policy: expected one of 'hold', 'extrapolate', 'abort', got 'wait'
    """

    def __init__(
        self,
        test,
        config_bytes: bytes,
        key: bytes,
        controller: str,
        *,
        late_policy: str = "hold",
        abort_after: int = 10,
        grace_s: float = 0.0,
        log: str | Path | None = None,
        hello_timeout_s: float = 5.0,
        bye_timeout_s: float = 5.0,
        spin_s: float = SPIN_S,
        monitor=None,
    ):
        hybrid = getattr(test, "hybrid", None)
        if hybrid is None:
            kind = Described(test.config["test"]["kind"]) if hasattr(test, "config") else test
            raise ParameterError("config", 'a shaking table substructure test (test.kind = "stst")', kind)
        self.policy = check_choice("late_policy", late_policy, POLICIES)
        if isinstance(abort_after, bool) or not isinstance(abort_after, int) or abort_after < 1:
            raise ParameterError("abort_after", "an integer >= 1", abort_after)
        self.abort_after = abort_after
        self.grace_s = check_nonnegative("grace_s", grace_s)
        self.test, self.hybrid = test, hybrid
        self.config_bytes = bytes(config_bytes)
        self._key = check_key("key", key)
        self.controller = controller
        self.hello_timeout_s, self.bye_timeout_s, self.spin_s = hello_timeout_s, bye_timeout_s, spin_s
        self.monitor = monitor
        self.steps = int(np.floor(test.ground.run_length(test.duration) / hybrid.dt + 1e-9))
        self.sock = connect_socket("controller", controller)
        self._nonce = new_nonce()  # this session's: a WELCOME must echo it, every later tag covers it
        self._sender = Sender(self._key)
        self._receiver = Receiver(self._key, kinds=FROM_SERVER, nonce=self._nonce)
        self._force0 = 0.0  # the force at t_0, from WELCOME
        self.status = "ok"
        self.trip: dict | None = None
        self.server_bye = False
        self._stale = self._send_errors = self._steps_done = 0
        self._held, self._held_reply, self._held_force = -1, None, 0.0
        self._flushed = time.monotonic()
        self._log = None
        if log is not None:
            try:
                self._log = RunLog(
                    log,
                    {
                        "slow": LogGroup(hybrid.dt, slow_columns(hybrid.structure.labels)),
                        "timing": LogGroup(hybrid.dt, TIMING_COLUMNS),
                    },
                    role="client",
                    late_reply_policy=self.policy,
                    config=self.config_bytes.decode("utf-8", errors="replace"),
                    flush_s=2 * FLUSH_S,
                    buffer_rows=1 << 16,
                )
            except BaseException:
                self.sock.close()
                raise

    def run(self) -> Result:
        """Run the session; the :class:`~stst.results.Result` of the client's side.

        Returns
        -------
        Result
            Groups ``'slow'`` (at Δt, the names and units of
            :meth:`HybridTest.run <stst.hybrid.HybridTest.run>`; it ends at the
            last step integrated) and ``'timing'`` (:data:`TIMING_COLUMNS`, one
            row per TARGET sent); ``summary`` says how it ended (``status``
            ``'ok'``, ``'aborted'`` or ``'diverged'``, ``trip``), the policy,
            the misses and the timing.

        Raises
        ------
        ParameterError
            The server does not answer HELLO, or refuses it (the reason is named).
        """
        try:
            self._hello()
        except BaseException as err:
            self.sock.close()
            if self._log is not None:
                self._log.close("no session", {"error": f"{type(err).__name__}: {err}"})
            raise
        dt, steps, nd = self.hybrid.dt, self.steps, self.hybrid.structure.n_dof
        ag, vg, dg = GroundKinematics.at(self.test.ground, np.arange(steps + 1) * dt)
        response = np.zeros((3, steps + 1, nd))
        fed_back = np.zeros(steps + 1)
        timing = np.full((steps, len(TIMING_COLUMNS)), np.nan)
        if self.monitor is not None:
            self.monitor.begin(self, timing)
        collecting = gc.isenabled()
        gc.freeze()  # no pause to collect the objects of the imports during the run
        gc.disable()
        try:
            done, sent = self._loop((ag, vg, dg), response, fed_back, timing, self._log)
        except Exception as err:  # the server ramps to rest on ABORT; the log says why
            self._send(Kind.ABORT, {"reason": AbortReason.ERROR})
            if self._log is not None:
                self._log.close("error", {"error": f"{type(err).__name__}: {err}"})
            raise
        finally:
            self._tell_monitor()
            if collecting:
                gc.enable()
                gc.unfreeze()
            self._bye(self._steps_done)
            self.sock.close()
        timing = timing[:sent]
        summary = self._summary(timing)
        if self._log is not None:
            self._log.close(summary["status"], {k: v for k, v in summary.items() if k != "late_reply_policy"})
        slow = {}
        for j, label in enumerate(self.hybrid.structure.labels):
            name = label.replace(" ", "_")
            slow[f"d_{name}"] = (response[0, :done, j], "m")
            slow[f"v_{name}"] = (response[1, :done, j], "m/s")
            slow[f"a_{name}"] = (response[2, :done, j], "m/s^2")
            slow[f"abs_a_{name}"] = (response[2, :done, j] + ag[:done], "m/s^2")
        slow |= {
            "ground_a": (ag[:done], "m/s^2"),
            "ground_v": (vg[:done], "m/s"),
            "ground_d": (dg[:done], "m"),
            "interface_force": (fed_back[:done], "N"),
        }
        signals = {name: (timing[:, k], unit) for k, (name, unit) in enumerate(TIMING_COLUMNS.items())}
        return Result(
            groups={"slow": SignalGroup("slow", dt, slow), "timing": SignalGroup("timing", dt, signals)},
            config=self._config(),
            summary=summary,
        )

    def _loop(self, ground, response, fed_back, timing, log) -> tuple[int, int]:
        """The steps; (slow rows, TARGETs sent)."""
        cdm, steps, monitor = self.hybrid.integrator, self.steps, self.monitor
        ag, vg, dg = ground
        dt_ns, grace_ns = self.hybrid.dt * 1e9, round(self.grace_s * 1e9)
        cdm.reset()
        force, consecutive, i, sent = self._force0, 0, 0, 0
        self._held = -1  # the step over whose REPLY the monitor is told after the next TARGET
        t0 = time.perf_counter_ns() + 1_000_000
        try:
            for i in range(steps + 1):
                planned = t0 + round(i * dt_ns)
                woke = wait_until(planned, self.spin_s)
                fed_back[i] = force
                targets = cdm.step(ag[i], force)
                if i == steps:
                    response[:, i] = cdm.d, cdm.v, cdm.a
                    self._log_slow(log, response, ground, fed_back, i)
                    self._steps_done = steps
                    return i + 1, sent
                if not all(map(math.isfinite, (targets.d, targets.v, targets.a, targets.d_next))):
                    response[:, i] = cdm.d, cdm.v, cdm.a
                    self._stop("diverged", AbortReason.DIVERGED, "the numerical substructure diverged", i)
                    return i + 1, sent
                sent_ns = self._send(Kind.TARGET, target_fields(i, targets))
                sent += 1
                response[:, i] = cdm.d, cdm.v, cdm.a  # the bookkeeping after the TARGET is on its way
                self._log_slow(log, response, ground, fed_back, i)
                row = timing[i]
                row[0], row[5] = (sent_ns - woke) / 1e9, (woke - planned) / 1e9
                if log is not None and time.monotonic() - self._flushed >= FLUSH_S:
                    log.flush()  # while the server runs the step's samples
                    self._flushed = time.monotonic()
                if monitor is not None:  # while the server runs the samples: the last REPLY, a frame
                    self._tell_monitor()
                    monitor.sent(i, targets)
                end = t0 + round((i + 1) * dt_ns)
                reply = self._await_reply(i, end + grace_ns)
                if reply is not None:
                    fields, read = reply
                    force = fields.force_n
                    row[1], row[2] = (read - sent_ns) / 1e9, fields.compute_s
                    row[3], row[4] = row[1] - row[2], (end - read) / 1e9
                    row[6] = row[7] = 0.0
                    consecutive = 0
                elif self.trip is None:
                    consecutive += 1
                    row[6] = 1.0
                    if self.policy == "abort" or consecutive >= self.abort_after:
                        text = f"{consecutive} consecutive late or missing replies (policy {self.policy})"
                        self._stop("aborted", AbortReason.REPLY_TIMEOUT, text, i)
                    else:
                        force = substitute(self.policy, fed_back, i)
                        row[7] = float(SOURCES.index(self.policy))
                if log is not None:
                    log.append("timing", row)
                if self.trip is not None:
                    return i + 1, sent
                self._steps_done = i + 1
                if monitor is not None:  # nothing more before the next TARGET than noting it
                    self._held, self._held_reply, self._held_force = i, reply, force
                    if monitor.abort_text is not None and i + 1 < steps:  # the operator, from the page
                        self._stop("aborted", AbortReason.OPERATOR, monitor.abort_text, i + 1)
                        return i + 1, sent
        except KeyboardInterrupt:
            self._stop("aborted", AbortReason.OPERATOR, "stopped at the client (Ctrl-C)", i)
        return i + 1, sent

    def _tell_monitor(self) -> None:
        """Hand the monitor the REPLY (or the miss) of the last step over, if not done yet."""
        if self.monitor is not None and self._held >= 0:
            reply = self._held_reply
            self.monitor.replied(self._held, None if reply is None else reply[0], self._held_force)
            self._held = -1

    @staticmethod
    def _log_slow(log, response, ground, fed_back, i: int) -> None:
        if log is None:
            return
        ag, vg, dg = ground
        a = response[2, i]
        per_dof = np.column_stack([response[0, i], response[1, i], a, a + ag[i]]).ravel()
        log.append("slow", np.concatenate([per_dof, [ag[i], vg[i], dg[i], fed_back[i]]]))

    # -- messages ------------------------------------------------------------------------------

    def _hello(self) -> None:
        hybrid = self.hybrid
        fields = {
            "steps": self.steps,
            "dt_s": hybrid.dt,
            "fs_hz": hybrid.fs,
            "profile": profile_code(hybrid.profile),
            "config_digest": config_digest(self.config_bytes),
            "client_nonce": self._nonce,
        }
        end = time.perf_counter_ns() + int(self.hello_timeout_s * 1e9)
        while (now := time.perf_counter_ns()) < end:
            self._send(Kind.HELLO, fields)
            retry = min(end, now + int(_WELCOME_RETRY_S * 1e9))
            while (got := self._next(retry)) is not None:
                welcome = got[0]
                if welcome.kind is not Kind.WELCOME:
                    continue
                status = welcome.fields.status
                if status is not WelcomeStatus.ACCEPTED:
                    expected = f"a server that runs this test at {self.controller}"
                    raise ParameterError(
                        "controller", expected, Described(f"{status.name} ({status.meaning})")
                    )
                session = Session(self._nonce, welcome.fields.server_nonce)
                self._sender.session = self._receiver.session = session
                self._force0 = welcome.fields.force_n
                return
        # a server of protocol version 1 counts a HELLO of another version as wrong_version, unanswered
        given = (
            f"no WELCOME within {self.hello_timeout_s:g} s (a server of protocol version 1 does not answer)"
        )
        raise ParameterError(
            "controller", f"a table server answering at {self.controller} (stst serve)", Described(given)
        )

    def _check_version(self, rejection: ProtocolError | None) -> None:
        """Before the session: an authentic WELCOME of another protocol version ends the HELLO with its version."""
        if rejection is not None and rejection.reason == "wrong_version" and rejection.kind == Kind.WELCOME:
            expected = f"a table server speaking protocol version {PROTOCOL_VERSION} at {self.controller}"
            given = Described(f"one speaking version {rejection.version} (update one side)")
            raise ParameterError("controller", expected, given)

    def _await_reply(self, i: int, deadline: int):
        """The REPLY of step ``i`` by ``deadline`` as (fields, read time), or None (a miss, or the server stopped)."""
        while (got := self._next(deadline)) is not None:
            message, read = got
            if message.kind is Kind.REPLY:
                fields = message.fields
                if fields.state in (ServerState.RAMPING, ServerState.AT_REST):
                    self._server_stopped(
                        fields.trip_reason, fields.trip_value, i * self.hybrid.dt, fields.state
                    )
                    return None
                if fields.step == i:
                    return fields, read
                self._stale += 1  # the REPLY of an earlier step, after its deadline
            elif message.kind is Kind.TRIP:
                fields = message.fields
                self._server_stopped(fields.reason, fields.value, fields.time_s, ServerState.RAMPING)
                return None
            elif message.kind is Kind.BYE:
                self.server_bye = True
                self._server_stopped(TripReason.NONE, 0.0, i * self.hybrid.dt, ServerState.AT_REST)
                return None
        return None

    def _server_stopped(self, reason, value: float, time_s: float, state) -> None:
        if reason is TripReason.NONE:
            text = f"the server stopped the test (state {state.name}) without a trip"
        else:
            text = f"the server tripped: {reason.name} ({reason.meaning})"
        self.status = "aborted"
        self.trip = {
            "reason": reason.name,
            "value": float(value),
            "time_s": float(time_s),
            "by": "server",
            "description": text,
        }

    def _stop(self, status: str, reason: AbortReason, text: str, i: int) -> None:
        self.status = status
        self.trip = {
            "reason": reason.name,
            "value": float(reason),
            "time_s": i * self.hybrid.dt,
            "by": "client",
            "description": text,
        }
        self._send(Kind.ABORT, {"reason": reason})

    @property
    def counters(self) -> dict[str, int]:
        """The receiver's counters so far (accepted, each kind of rejected datagram, lost)."""
        return self._receiver.counts

    @property
    def stale_replies(self) -> int:
        """REPLYs that came after their deadline, so far."""
        return self._stale

    def _bye(self, steps: int) -> None:
        """Say BYE, then wait for the server's (the table at rest), taking note of a late TRIP."""
        self._send(Kind.BYE, {"steps": steps})
        end = time.perf_counter_ns() + int(self.bye_timeout_s * 1e9)
        while not self.server_bye and (got := self._next(end)) is not None:
            message = got[0]
            if message.kind is Kind.BYE:
                self.server_bye = True
            elif message.kind is Kind.TRIP and self.trip is None:
                fields = message.fields
                self._server_stopped(fields.reason, fields.value, fields.time_s, ServerState.RAMPING)

    def _next(self, deadline: int):
        """The next accepted message by ``deadline`` (``perf_counter_ns``) as (message, read time), or None."""
        while True:
            got = receive(self.sock, max(0.0, (deadline - time.perf_counter_ns()) / 1e9))
            if got is None:
                if time.perf_counter_ns() >= deadline:
                    return None
                continue  # the ICMP error of a datagram to a server that is gone
            message = self._receiver.accept(got[0])
            if message is not None:
                return message, got[2]
            if self._receiver.session is None:
                self._check_version(self._receiver.last_rejection)

    def _send(self, kind: Kind, fields: dict) -> int:
        datagram = self._sender.encode(kind, fields)
        sent = time.perf_counter_ns()
        try:
            self.sock.send(datagram)
        except OSError:  # a server that is gone: the reply will be missing
            self._send_errors += 1
        return sent

    # -- the record ----------------------------------------------------------------------------

    def _summary(self, timing: np.ndarray) -> dict:
        slack = timing[:, 4]
        return {
            "status": self.status,
            "trip": self.trip,
            "steps": self.steps,
            "steps_done": self._steps_done,
            "controller": self.controller,
            "late_reply_policy": self.policy,
            "abort_after": self.abort_after,
            "grace_s": self.grace_s,
            "missed_deadlines": int(np.nansum(timing[:, 6])),
            "stale_replies": self._stale,
            "send_errors": self._send_errors,
            "server_bye": self.server_bye,
            "counters": self._receiver.counts,
            **timing_summary("compute", timing[:, 0]),
            **timing_summary("round_trip", timing[:, 1]),
            **timing_summary("link", timing[:, 3]),
            "slack_min_s": float(np.nanmin(slack)) if np.isfinite(slack).any() else None,
        }

    def _config(self) -> dict:
        from stst import __version__

        hybrid = self.hybrid
        limits = getattr(hybrid.table, "limits", None)
        config = self.test.config.to_dict()
        config["stst_version"] = __version__
        if self.test.config.source is not None:
            config["source"] = self.test.config.source
        config["run"] = {
            "dt_s": hybrid.dt,
            "fs_hz": hybrid.fs,
            "profile": hybrid.profile,
            "latency_samples": hybrid.latency_samples,
            "lead_s": hybrid.lead_s,
            "ideal_table": hybrid.ideal,
            "duration_s": self.steps * hybrid.dt,
            "limits": None if limits is None else limits.to_dict(),
            "realtime": {
                "controller": self.controller,
                "late_reply_policy": self.policy,
                "abort_after": self.abort_after,
                "grace_s": self.grace_s,
            },
        }
        return config
