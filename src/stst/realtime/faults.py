"""A fault-injecting UDP proxy between a real-time client and its server (for the tests and ``stst bench realtime``).

The client talks to the proxy as it would to the server; the proxy forwards
every datagram both ways and spoils the few a plan names (:class:`Fault`):
the TARGET or the REPLY of a given step, once each. The faults
(:data:`FAULTS`) and what they stand for:

``dropped``
    the datagram is not forwarded (a lost datagram);
``delayed``
    forwarded ``delay_s`` late (a congested network);
``corrupted``
    one bit of its payload flipped (the tag no longer matches);
``replayed``
    forwarded twice (a duplicate, or a recorded datagram played back);
``out_of_range``
    a TARGET whose displacement is replaced by ``value`` and re-signed with
    the real key and the session's nonces, so that it is authentic (a client
    gone wrong);
``wrong_key``
    forwarded, and followed by a forged copy signed with another key over
    the session's nonces (an attacker without the key).

The proxy reads only the framing of the datagrams (``docs/protocol.md``:
the kind at byte 6, the step of a TARGET or REPLY in the first 4 bytes of
the payload) and the nonces of HELLO and WELCOME as they pass; it needs the
key for ``out_of_range`` only. It runs in a
process of its own (:class:`ProxyProcess`), so that it takes no time from
the client or the server.

Examples
--------
>>> [f.kind for f in scenario("dropped", step=100, dt=1 / 256)]
['dropped', 'dropped']
>>> scenario("delayed", step=100, dt=1 / 256)[0]
Fault(kind='delayed', message='REPLY', step=100, delay_s=0.005859375, value=0.0)
"""

from __future__ import annotations

import functools
import hashlib
import heapq
import hmac
import multiprocessing
import secrets
import select
import struct
import time
from dataclasses import dataclass

from stst.errors import ParameterError, check_choice, check_nonnegative
from stst.realtime import HEADER_SIZE, PAYLOADS, TAG_SIZE, Kind, Session, decode, encode
from stst.realtime.link import bind_socket, connect_socket, format_address

__all__ = ["FAULTS", "Fault", "scenario", "FaultProxy", "ProxyProcess"]

FAULTS = ("dropped", "delayed", "corrupted", "replayed", "out_of_range", "wrong_key")
"""The faults a :class:`FaultProxy` injects."""

_MESSAGES = ("TARGET", "REPLY")
_KIND_AT = 6  # the header's kind field (u16) in every datagram


@dataclass(frozen=True)
class Fault:
    """One datagram to spoil: the ``message`` (TARGET or REPLY) of ``step``, by ``kind``.

    Parameters
    ----------
    kind : str
        One of :data:`FAULTS`.
    message : {'TARGET', 'REPLY'}
        A TARGET goes to the server, a REPLY to the client.
    step : int
        The integration step of the message.
    delay_s : float
        How late a ``delayed`` datagram is forwarded [s].
    value : float
        The displacement an ``out_of_range`` TARGET is given [m].

    Examples
    --------
    >>> Fault("lost", "TARGET", 3)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: kind: expected one of 'dropped', 'delayed', 'corrupted', 'replayed', 'out_of_range', 'wrong_key', got 'lost'
    """

    kind: str
    message: str
    step: int
    delay_s: float = 0.0
    value: float = 0.0

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, FAULTS)
        check_choice("message", self.message, _MESSAGES)
        if isinstance(self.step, bool) or not isinstance(self.step, int) or self.step < 0:
            raise ParameterError("step", "an integer >= 0", self.step)
        check_nonnegative("delay_s", self.delay_s)
        if self.kind == "out_of_range" and self.message != "TARGET":
            raise ParameterError("message", "'TARGET' for an out_of_range fault", self.message)


def scenario(kind: str, step: int, dt: float, later: int = 20, value: float = 1.0) -> tuple[Fault, ...]:
    """The faults of one test of ``kind``: a REPLY at ``step``, then a TARGET ``later`` steps on.

    The REPLY comes first because a lost or spoilt TARGET ends the test (the
    server trips on the next one, STEP_ORDER). A delayed REPLY is 1.5 Δt late
    (it comes after the next one), a delayed TARGET Δt/2 (the server catches
    up). ``out_of_range`` is a TARGET only (at ``step``, displacement ``value``).

    Examples
    --------
    >>> [(f.message, f.step) for f in scenario("wrong_key", step=10, dt=0.01)]
    [('REPLY', 10), ('TARGET', 30)]
    """
    check_choice("kind", kind, FAULTS)
    if kind == "out_of_range":
        return (Fault(kind, "TARGET", step, value=value),)
    reply_delay, target_delay = (1.5 * dt, 0.5 * dt) if kind == "delayed" else (0.0, 0.0)
    return (
        Fault(kind, "REPLY", step, delay_s=reply_delay),
        Fault(kind, "TARGET", step + later, delay_s=target_delay),
    )


class FaultProxy:
    """Forward datagrams between a client and ``server``, spoiling those ``faults`` name.

    Parameters
    ----------
    server : str
        The server, ``udp://HOST:PORT``.
    faults : sequence of Fault
    key : bytes, optional
        The shared key: needed for ``out_of_range`` only.
    bind : str
        Where the client finds the proxy (:attr:`url`).

    Attributes
    ----------
    injected : dict of str to int
        How many datagrams each fault kind spoilt so far.
    overtaken : dict of str to int
        By direction (``'TARGET'``: to the server, ``'REPLY'``: to the client),
        how many datagrams were forwarded while a delayed one of that direction
        was still held: each went ahead of it, so that it reaches its receiver
        out of order. A delayed datagram goes out once its time has come,
        before any datagram read after that.

    Examples
    --------
    >>> proxy = FaultProxy("udp://127.0.0.1:47100", scenario("replayed", 5, 0.01))
    >>> proxy.url.startswith("udp://127.0.0.1:"), proxy.injected["replayed"], proxy.overtaken
    (True, 0, {'TARGET': 0, 'REPLY': 0})
    >>> proxy.close()
    """

    def __init__(self, server: str, faults, key: bytes | None = None, bind: str = "127.0.0.1:0"):
        self.faults = list(faults)
        if key is None and any(f.kind == "out_of_range" for f in self.faults):
            raise ParameterError("key", "the shared key for an out_of_range fault", None)
        self._key = key
        self._wrong = secrets.token_bytes(32)
        self.front = bind_socket("bind", bind)
        self.back = connect_socket("server", server)
        self._client = None
        self._client_nonce: bytes | None = None
        self._session: Session | None = None  # learnt from the HELLO and WELCOME that pass
        self._later: list = []
        self.injected = dict.fromkeys(FAULTS, 0)
        self.overtaken = dict.fromkeys(_MESSAGES, 0)

    @property
    def url(self) -> str:
        """Where the client sends its datagrams."""
        return format_address(self.front.getsockname())

    def close(self) -> None:
        """Close both sockets."""
        self.front.close()
        self.back.close()

    def serve(self, stop) -> None:
        """Forward until ``stop`` (a :class:`multiprocessing.connection.Connection`) is readable."""
        while True:
            timeout = (
                None if not self._later else max(0.0, (self._later[0][0] - time.perf_counter_ns()) / 1e9)
            )
            ready, _, _ = select.select([self.front, self.back, stop], [], [], timeout)
            if stop in ready:
                return
            now = time.perf_counter_ns()  # a delayed datagram that is due goes before those read now
            while self._later and self._later[0][0] <= now:
                _, _, data, send, _ = heapq.heappop(self._later)
                _send(send, data)
            if self.front in ready:
                data, self._client = self.front.recvfrom(2048)
                self._pass(data, "TARGET", self.back.send)
            if self.back in ready:
                try:
                    data = self.back.recv(2048)
                except ConnectionRefusedError:  # the server is gone
                    continue
                if self._client is not None:
                    self._pass(data, "REPLY", functools.partial(self._to_client, self._client))

    def _to_client(self, client, data: bytes) -> None:
        self.front.sendto(data, client)

    def _pass(self, data: bytes, direction: str, send) -> None:
        self._learn(data)
        fault = self._fault(data, direction)
        forward = functools.partial(self._forward, direction, send)
        if fault is None:
            forward(data)
            return
        self.injected[fault.kind] += 1
        if fault.kind == "delayed":
            due = time.perf_counter_ns() + round(fault.delay_s * 1e9)
            heapq.heappush(self._later, (due, id(data), data, send, direction))
        elif fault.kind == "corrupted":
            spoilt = bytearray(data)
            spoilt[HEADER_SIZE + 5] ^= 0x01
            forward(bytes(spoilt))
        elif fault.kind == "replayed":
            forward(data)
            forward(data)
        elif fault.kind == "out_of_range":
            forward(self._out_of_range(data, fault.value))
        elif fault.kind == "wrong_key":
            forward(data)
            body = data[:-TAG_SIZE]
            binding = b"" if self._session is None else self._session.binding
            forward(body + hmac.digest(self._wrong, binding + body, hashlib.sha256))

    def _forward(self, direction: str, send, data: bytes) -> None:
        """Send ``data`` on now, noting when it goes ahead of a delayed datagram of its ``direction``."""
        if any(held[4] == direction for held in self._later):
            self.overtaken[direction] += 1
        _send(send, data)

    def _learn(self, data: bytes) -> None:
        """Note the client's nonce of a HELLO, the session's nonces of the WELCOME that echoes it."""
        if len(data) < HEADER_SIZE:
            return
        kind = struct.unpack_from("<H", data, _KIND_AT)[0]
        if (
            kind not in (Kind.HELLO, Kind.WELCOME)
            or len(data) != HEADER_SIZE + PAYLOADS[kind].size + TAG_SIZE
        ):
            return
        payload = PAYLOADS[kind]
        fields = dict(zip(payload.names, payload.layout.unpack_from(data, HEADER_SIZE), strict=True))
        if kind == Kind.HELLO:
            self._client_nonce = fields["client_nonce"]
        elif fields["client_nonce"] == self._client_nonce and fields["status"] == 0:
            self._session = Session(fields["client_nonce"], fields["server_nonce"])

    def _fault(self, data: bytes, message: str) -> Fault | None:
        if len(data) < HEADER_SIZE + 4:
            return None
        kind = struct.unpack_from("<H", data, _KIND_AT)[0]
        if kind != Kind[message]:
            return None
        step = struct.unpack_from("<I", data, HEADER_SIZE)[0]
        for fault in self.faults:
            if fault.message == message and fault.step == step:
                self.faults.remove(fault)
                return fault
        return None

    def _out_of_range(self, data: bytes, value: float) -> bytes:
        message = decode(data, self._key, self._session)
        fields = message.fields._asdict() | {"d_m": value, "d_next_m": value}
        return encode(Kind.TARGET, fields, message.seq, self._key, message.timestamp, self._session)


def _send(send, data: bytes) -> None:
    try:
        send(data)
    except OSError:  # a peer gone: the test decides what that means
        pass


def _run(connection, server: str, faults, key) -> None:
    proxy = FaultProxy(server, faults, key)
    try:
        connection.send(proxy.url)
        proxy.serve(connection)
        connection.recv()
        connection.send((dict(proxy.injected), dict(proxy.overtaken)))
    finally:
        proxy.close()


class ProxyProcess:
    """A :class:`FaultProxy` in a process of its own; a context manager.

    Parameters
    ----------
    server, faults, key
        As for :class:`FaultProxy` (the key reaches the process through a pipe).

    Attributes
    ----------
    url : str
        Where the client sends its datagrams (set on entering the context).
    injected : dict of str to int
        What the proxy spoilt, by fault kind (set on leaving the context).
    overtaken : dict of str to int
        The datagrams that went ahead of a delayed one, by direction
        (:attr:`FaultProxy.overtaken`; set on leaving the context).

    Examples
    --------
    >>> with ProxyProcess("udp://127.0.0.1:47100", scenario("dropped", 5, 0.01)) as proxy:
    ...     proxy.url.startswith("udp://127.0.0.1:")
    True
    >>> proxy.injected["dropped"], proxy.overtaken["TARGET"]   # no client came
    (0, 0)
    """

    def __init__(self, server: str, faults, key: bytes | None = None):
        self._args = (server, tuple(faults), key)
        self.url: str | None = None
        self.injected: dict[str, int] = {}
        self.overtaken: dict[str, int] = {}
        self._process = None

    def __enter__(self) -> ProxyProcess:
        context = multiprocessing.get_context("spawn")
        ours, theirs = context.Pipe()
        self._connection = ours
        self._process = context.Process(target=_run, args=(theirs, *self._args), daemon=True)
        self._process.start()
        if not ours.poll(30.0):
            self._process.kill()
            raise ParameterError("proxy", "a fault proxy that starts within 30 s", None)
        self.url = ours.recv()
        return self

    def __exit__(self, *exc) -> None:
        try:
            self._connection.send("stop")
            if self._connection.poll(30.0):  # bounds the wait for a loaded machine's proxy; not a verdict
                self.injected, self.overtaken = self._connection.recv()
        except (OSError, EOFError):
            pass
        self._process.join(5.0)
        if self._process.is_alive():
            self._process.kill()
