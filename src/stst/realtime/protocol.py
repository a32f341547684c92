"""The wire protocol of the real-time split: fixed little-endian binary messages over UDP, HMAC-SHA256 tagged.

The client integrates the numerical substructure and sends one TARGET per
integration step; the server (the shaking table controller) answers each with
one REPLY carrying the measured force. ``docs/protocol.md`` describes the bytes
for an implementer of the other side; its tables come from :func:`stst.realtime.layout_doc.layout_markdown`.

A datagram is a 28-byte header, the payload of its kind (fixed size, see
:data:`stst.realtime.layout.PAYLOADS`) and a 32-byte HMAC-SHA256 tag::

    magic b"STST" | version u16 | kind u16 | seq u64 | timestamp f64 | payload length u32
    | payload | tag (32 bytes)

Every f64 lies at an offset that is a multiple of 8 from the start of the datagram.

The tag binds a datagram to its session. HELLO carries a fresh random nonce of
the client, WELCOME echoes it and adds a fresh one of the server
(:class:`Session`); the tags of HELLO and WELCOME (:data:`~stst.realtime.layout.OPENING`)
cover the bytes before the tag, those of every other kind the two nonces followed
by those bytes. A datagram recorded in one session is therefore unauthentic in
any other, even under the same key, and a WELCOME that does not echo this
client's nonce is stale.

:class:`Receiver` is the guard in front of the test loop: it hands on a
message only when it is well framed, authentic, of this version, of a kind
this side expects, newer than every message accepted before, and its fields
are valid (finite floats, known codes). Anything else is dropped and counted
by reason. The order of the checks:

1. *framing* (``malformed``): length in range, magic, and the header's payload
   length equal to what the datagram holds; only these and the kind (which
   says whether the nonces are in the tag) are read before the tag, since the
   tag's position depends on the length;
2. *tag* (``unauthenticated``): HMAC-SHA256 with the shared key (and the
   session's nonces), compared in constant time; a kind other than HELLO or
   WELCOME before the session's nonces are known is unauthenticated too;
3. *version* (``wrong_version``): checked **after** the tag, so that every
   count but ``malformed`` and ``unauthenticated`` describes a sender holding
   the key: ``wrong_version`` then means "our peer runs another version", never
   "someone sent us noise"; the header, the trailing tag and the tag of HELLO
   and WELCOME over their own bytes keep this form in every version so that a
   HELLO or WELCOME of any version can be authenticated and its version read;
4. *content* (``malformed``): known kind, the kind's payload size, sequence
   number ≥ 1, finite timestamp, valid fields;
5. *direction* (``unexpected``): a kind this side does not receive (say a
   server's own REPLY reflected back to it);
6. *freshness* (``replayed``, ``out_of_order``): a WELCOME must echo this
   side's HELLO nonce (else ``replayed``); only a sequence number greater than
   the newest accepted passes; skipped numbers are counted as ``lost``.

Examples
--------
>>> from stst.realtime import FROM_CLIENT, Kind
>>> key, session = bytes(range(32)), Session(bytes(16), bytes(range(16)))
>>> client, server = Sender(key, session), Receiver(key, kinds=FROM_CLIENT, session=session)
>>> datagram = client.encode(Kind.BYE, {"steps": 3}, timestamp=1.5)
>>> len(datagram)
64
>>> server.accept(datagram)
Message(kind=<Kind.BYE: 7>, seq=1, timestamp=1.5, fields=ByeFields(steps=3))
>>> server.accept(datagram) is None, server.last_rejection.reason
(True, 'replayed')
>>> Receiver(key, session=Session(bytes(16), bytes(16))).accept(datagram) is None  # another session
True
"""

from __future__ import annotations

import hashlib
import hmac
import math
import secrets
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

from stst.envelope import COMMAND_CHECKS, LIMIT_NAMES
from stst.errors import Described, ParameterError
from stst.integrators import StepTargets
from stst.profiles import PROFILES
from stst.realtime.codes import (
    COUNTERS,
    MAGIC,
    MAX_DATAGRAM_BYTES,
    NONCE_SIZE,
    PROTOCOL_VERSION,
    REPLAY_WINDOW,
    TAG_SIZE,
    Kind,
    Profile,
    TargetFlags,
    TripReason,
)
from stst.realtime.keys import check_key
from stst.realtime.layout import HEADER, HEADER_SIZE, OPENING, PAYLOADS, Payload

__all__ = [
    "Message",
    "ProtocolError",
    "Session",
    "new_nonce",
    "encode",
    "decode",
    "framed_header",
    "Sender",
    "Receiver",
    "config_digest",
    "profile_code",
    "trip_reason",
    "target_fields",
    "step_targets",
]


@dataclass(frozen=True)
class Message:
    """A decoded, validated message.

    Attributes
    ----------
    kind : Kind
    seq : int
        The sender's sequence number (≥ 1).
    timestamp : float
        The sender's clock when sent [s] (informational).
    fields : tuple
        The payload as the kind's named tuple (``PAYLOADS[kind].record``);
        code fields as their enum.

    Examples
    --------
    >>> session = Session(bytes(16), bytes(16))
    >>> datagram = encode(Kind.ABORT, {"reason": 1}, seq=4, key=bytes(16), timestamp=0.0, session=session)
    >>> m = decode(datagram, bytes(16), session)
    >>> m.seq, m.fields.reason
    (4, <AbortReason.OPERATOR: 1>)
    """

    kind: Kind
    seq: int
    timestamp: float
    fields: tuple


class ProtocolError(ValueError):
    """A datagram that is not a valid message; ``reason`` is one of :data:`REJECTIONS`.

    Attributes
    ----------
    reason : str
    detail : str
    kind : int or None
        The header's kind code of an authentic datagram of another version (``wrong_version``).
    version : int or None
        Its header's version (``wrong_version``): what the peer speaks.

    Examples
    --------
    >>> str(ProtocolError("malformed", "bad magic"))
    'malformed: bad magic'
    """

    def __init__(self, reason: str, detail: str, kind: int | None = None, version: int | None = None):
        self.reason = reason
        self.detail = detail
        self.kind = kind
        self.version = version
        super().__init__(f"{reason}: {detail}")


def new_nonce() -> bytes:
    """A fresh random nonce of :data:`~stst.realtime.codes.NONCE_SIZE` bytes (:func:`secrets.token_bytes`).

    Examples
    --------
    >>> len(new_nonce()), new_nonce() != new_nonce()
    (16, True)
    """
    return secrets.token_bytes(NONCE_SIZE)


def _nonce(name: str, value: Any) -> bytes:
    if not isinstance(value, bytes | bytearray) or len(value) != NONCE_SIZE:
        given = Described(f"{len(value)} bytes") if isinstance(value, bytes | bytearray) else value
        raise ParameterError(name, f"{NONCE_SIZE} bytes", given)
    return bytes(value)


@dataclass(frozen=True)
class Session:
    """The two nonces of a session, HELLO's and WELCOME's: every later datagram's tag covers them.

    Parameters
    ----------
    client_nonce : bytes
        HELLO's ``client_nonce`` (:data:`~stst.realtime.codes.NONCE_SIZE` bytes).
    server_nonce : bytes
        WELCOME's ``server_nonce``.

    Examples
    --------
    >>> session = Session(bytes(16), bytes(range(16)))
    >>> session.binding.hex()[28:40]
    '000000010203'
    >>> Session(b"short", bytes(16))
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: client_nonce: expected 16 bytes, got 5 bytes
    """

    client_nonce: bytes
    server_nonce: bytes

    def __post_init__(self) -> None:
        object.__setattr__(self, "client_nonce", _nonce("client_nonce", self.client_nonce))
        object.__setattr__(self, "server_nonce", _nonce("server_nonce", self.server_nonce))

    @property
    def binding(self) -> bytes:
        """What the tag of a datagram of this session covers before the datagram: client nonce ‖ server nonce.

        Examples
        --------
        >>> len(Session(bytes(16), bytes(16)).binding)
        32
        """
        return self.client_nonce + self.server_nonce


def _session(session: Any) -> Session | None:
    if session is not None and not isinstance(session, Session):
        raise ParameterError("session", "a Session (the nonces of HELLO and WELCOME) or None", session)
    return session


def _payload(kind: Any) -> Payload:
    if isinstance(kind, bool) or kind not in PAYLOADS:
        raise ParameterError("kind", "one of " + ", ".join(k.name for k in Kind), kind)
    return PAYLOADS[kind]


def _values(payload: Payload, fields: Any) -> dict[str, Any]:
    values = fields._asdict() if hasattr(fields, "_asdict") else fields
    if not isinstance(values, Mapping):
        raise ParameterError("fields", "a dict or a named tuple", Described(type(fields).__name__))
    if set(values) != set(payload.names):
        expected = f"the {payload.kind.name} fields {', '.join(payload.names)}"
        raise ParameterError("fields", expected, Described(", ".join(values)))
    return dict(values)


def _tag(key: bytes, binding: bytes, body: bytes) -> bytes:
    return hmac.digest(key, binding + body, hashlib.sha256)


def encode(
    kind: Kind | int,
    fields: Mapping[str, Any] | tuple,
    seq: int,
    key: bytes,
    timestamp: float | None = None,
    session: Session | None = None,
) -> bytes:
    """One datagram: header, payload and tag.

    Parameters
    ----------
    kind : Kind
        The message kind.
    fields : dict or named tuple
        Every field of the kind's payload (:data:`PAYLOADS`), no other.
    seq : int
        Sequence number, 1 to 2**64 − 1 (:class:`Sender` keeps it).
    key : bytes
        The shared key, at least 16 bytes.
    timestamp : float, optional
        The sender's clock [s]; default :func:`time.monotonic`.
    session : Session, optional
        The session's nonces, which the tag covers; required for every kind
        but HELLO and WELCOME (:data:`~stst.realtime.layout.OPENING`), whose
        tags cover their own bytes alone (and which ignore it).

    Returns
    -------
    bytes

    Raises
    ------
    ParameterError
        An unknown kind, missing or extra fields, or a value :func:`decode`
        would refuse (named ``KIND.field``); a kind other than HELLO or
        WELCOME without a session.

    Examples
    --------
    >>> session = Session(bytes(16), bytes(16))
    >>> datagram = encode(Kind.BYE, {"steps": 10}, seq=1, key=bytes(16), timestamp=0.0, session=session)
    >>> datagram[:4], len(datagram)
    (b'STST', 64)
    >>> encode(Kind.BYE, {"steps": 10}, seq=1, key=bytes(16))
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: session: expected the session's nonces (a Session) to tag BYE with: only HELLO and WELCOME are tagged without them, got nothing
    >>> encode(Kind.TARGET, {"step": 0, "d_m": float("nan"), "v_m_s": 0.0, "a_m_s2": 0.0,
    ...     "d_next_m": 0.0, "a_prev_m_s2": 0.0, "flags": 0}, seq=1, key=bytes(16))
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: TARGET.d_m: expected a finite number, got nan
    """
    payload = _payload(kind)
    values = _values(payload, fields)
    invalid = payload.invalid(values)
    if invalid is not None:
        name, expected = invalid
        raise ParameterError(f"{payload.kind.name}.{name}", expected, values[name])
    if not isinstance(seq, Integral) or isinstance(seq, bool) or not 1 <= seq < 2**64:
        raise ParameterError("seq", "an integer in [1, 2**64)", seq)
    stamp = time.monotonic() if timestamp is None else timestamp
    if not isinstance(stamp, Real) or isinstance(stamp, bool) or not math.isfinite(stamp):
        raise ParameterError("timestamp", "a finite number [s]", stamp)
    key = check_key("key", key)
    session = _session(session)
    if payload.kind in OPENING:
        binding = b""
    elif session is None:
        expected = f"the session's nonces (a Session) to tag {payload.kind.name} with: only HELLO and WELCOME are tagged without them"
        raise ParameterError("session", expected, None)
    else:
        binding = session.binding
    header = HEADER.pack(MAGIC, PROTOCOL_VERSION, payload.kind, int(seq), float(stamp), payload.size)
    body = header + payload.layout.pack(*(f.convert(values[f.name]) for f in payload.fields))
    return body + _tag(key, binding, body)


def framed_header(data: bytes) -> tuple:
    """The header of a datagram whose framing is sound: its length, magic and payload length.

    Only the framing that locates the tag is checked; nothing in the header
    is trusted yet (the tag, the version and the payload are checked by
    :func:`decode`).

    Parameters
    ----------
    data : bytes
        The whole datagram.

    Returns
    -------
    tuple
        The header's fields (:data:`stst.realtime.layout.HEADER_FIELDS`):
        magic, version, kind, seq, timestamp, payload length.

    Raises
    ------
    ProtocolError
        ``malformed``: a datagram too short or too long, a bad magic, or a
        payload length other than the datagram's.

    Examples
    --------
    >>> session = Session(bytes(16), bytes(16))
    >>> datagram = encode(Kind.BYE, {"steps": 7}, seq=1, key=bytes(16), timestamp=0.0, session=session)
    >>> framed_header(datagram)
    (b'STST', 2, 7, 1, 0.0, 4)
    >>> framed_header(datagram + b"x")
    Traceback (most recent call last):
    ...
    stst.realtime.protocol.ProtocolError: malformed: payload length 4 in a 65-byte datagram
    """
    if not HEADER_SIZE + TAG_SIZE <= len(data) <= MAX_DATAGRAM_BYTES:
        detail = f"{len(data)} bytes, not {HEADER_SIZE + TAG_SIZE} to {MAX_DATAGRAM_BYTES}"
        raise ProtocolError("malformed", detail)
    header = HEADER.unpack_from(data)
    if header[0] != MAGIC:
        raise ProtocolError("malformed", "bad magic")
    if header[5] != len(data) - HEADER_SIZE - TAG_SIZE:
        raise ProtocolError("malformed", f"payload length {header[5]} in a {len(data)}-byte datagram")
    return header


def decode(datagram: bytes | bytearray | memoryview, key: bytes, session: Session | None = None) -> Message:
    """The message in ``datagram``, checked in the order of the module docstring (no freshness check).

    Parameters
    ----------
    datagram : bytes-like
    key : bytes
        The shared key.
    session : Session, optional
        The session's nonces; without them only HELLO and WELCOME can be authenticated.

    Returns
    -------
    Message

    Raises
    ------
    ProtocolError
        ``malformed``, ``unauthenticated`` or ``wrong_version``.

    Examples
    --------
    >>> key, session = bytes(16), Session(bytes(16), bytes(16))
    >>> datagram = encode(Kind.ABORT, {"reason": 2}, seq=9, key=key, timestamp=3.0, session=session)
    >>> decode(datagram, key, session).fields
    AbortFields(reason=<AbortReason.DIVERGED: 2>)
    >>> decode(datagram, bytes(range(16)), session)
    Traceback (most recent call last):
    ...
    stst.realtime.protocol.ProtocolError: unauthenticated: tag mismatch
    >>> decode(datagram, key)
    Traceback (most recent call last):
    ...
    stst.realtime.protocol.ProtocolError: unauthenticated: kind 5 outside a session (no nonces to check its tag with)
    """
    key = check_key("key", key)
    session = _session(session)
    data = bytes(memoryview(datagram))
    # Before the tag is checked nothing is trusted: only the framing that locates the tag is read,
    # and the kind, which says whether the session's nonces are under the tag.
    _, version, code, seq, timestamp, length = framed_header(data)
    if code in OPENING:
        binding = b""
    elif session is None:
        raise ProtocolError(
            "unauthenticated", f"kind {code} outside a session (no nonces to check its tag with)"
        )
    else:
        binding = session.binding
    if not hmac.compare_digest(_tag(key, binding, data[:-TAG_SIZE]), data[-TAG_SIZE:]):
        raise ProtocolError("unauthenticated", "tag mismatch")
    if version != PROTOCOL_VERSION:
        detail = f"version {version}, this side speaks {PROTOCOL_VERSION}"
        raise ProtocolError("wrong_version", detail, kind=code, version=version)
    if code not in PAYLOADS:
        raise ProtocolError("malformed", f"unknown kind {code}")
    payload = PAYLOADS[code]
    if length != payload.size:
        raise ProtocolError("malformed", f"{payload.kind.name} payload of {length} bytes, not {payload.size}")
    if seq == 0:
        raise ProtocolError("malformed", "sequence number 0")
    if not math.isfinite(timestamp):
        raise ProtocolError("malformed", f"timestamp {timestamp}")
    values = dict(zip(payload.names, payload.layout.unpack_from(data, HEADER_SIZE), strict=True))
    invalid = payload.invalid(values)
    if invalid is not None:
        name, expected = invalid
        raise ProtocolError(
            "malformed", f"{payload.kind.name}.{name}: expected {expected}, got {values[name]!r}"
        )
    record = payload.record(*(f.decoded(values[f.name]) for f in payload.fields))
    return Message(payload.kind, seq, timestamp, record)


class Sender:
    """Encodes one side's datagrams with its key and its own sequence numbers, 1, 2, 3, …

    Parameters
    ----------
    key : bytes
        The shared key, at least 16 bytes.
    session : Session, optional
        The session's nonces, for every kind but HELLO and WELCOME; set
        :attr:`session` once WELCOME has told them.

    Examples
    --------
    >>> sender = Sender(bytes(16), Session(bytes(16), bytes(16)))
    >>> first = sender.encode(Kind.BYE, {"steps": 0})
    >>> sender.next_seq
    2
    """

    def __init__(self, key: bytes, session: Session | None = None):
        self._key = check_key("key", key)
        self._seq = 1
        self.session = session

    @property
    def session(self) -> Session | None:
        """The session's nonces the tags cover (None before WELCOME).

        Examples
        --------
        >>> Sender(bytes(16)).session is None
        True
        """
        return self._session

    @session.setter
    def session(self, session: Session | None) -> None:
        self._session = _session(session)

    @property
    def next_seq(self) -> int:
        """The sequence number of the next datagram.

        Examples
        --------
        >>> Sender(bytes(16)).next_seq
        1
        """
        return self._seq

    def encode(
        self, kind: Kind | int, fields: Mapping[str, Any] | tuple, timestamp: float | None = None
    ) -> bytes:
        """The next datagram (see :func:`encode`); the sequence number advances only on success.

        Examples
        --------
        >>> session = Session(bytes(16), bytes(16))
        >>> decode(Sender(bytes(16), session).encode(Kind.BYE, {"steps": 5}), bytes(16), session).seq
        1
        """
        datagram = encode(kind, fields, self._seq, self._key, timestamp, self._session)
        self._seq += 1
        return datagram


class Receiver:
    """The guard in front of the test loop: hands on only valid, authentic, new messages; counts the rest.

    Parameters
    ----------
    key : bytes
        The shared key, at least 16 bytes.
    kinds : iterable of Kind
        The kinds this side receives (:data:`FROM_CLIENT` on the server,
        :data:`FROM_SERVER` on the client); others are ``unexpected``.
        Default: all.
    session : Session, optional
        The session's nonces (:attr:`session`); until they are known only HELLO
        and WELCOME can be authenticated, every other kind is ``unauthenticated``.
    nonce : bytes, optional
        A client's own HELLO nonce: a WELCOME that does not echo it answers
        another HELLO and is ``replayed``. None (a server's receiver) checks no echo.

    Attributes
    ----------
    last_rejection : ProtocolError or None
        Why the most recent rejected datagram was rejected (kept after later accepts).

    Examples
    --------
    >>> from stst.realtime import FROM_CLIENT, Kind
    >>> key, session = bytes(16), Session(bytes(16), bytes(16))
    >>> client, server = Sender(key, session), Receiver(key, kinds=FROM_CLIENT, session=session)
    >>> first, second = (client.encode(Kind.BYE, {"steps": 0}) for _ in range(2))
    >>> server.accept(second).seq, server.accept(first), server.last_rejection.reason
    (2, None, 'out_of_order')
    >>> server.counts["lost"], server.counts["accepted"]
    (1, 1)
    """

    def __init__(
        self,
        key: bytes,
        kinds: Iterable[Kind] = tuple(Kind),
        session: Session | None = None,
        nonce: bytes | None = None,
    ):
        self._key = check_key("key", key)
        self._kinds = frozenset(_payload(k).kind for k in kinds)
        self.session = session
        self._nonce = None if nonce is None else _nonce("nonce", nonce)
        self._counts = dict.fromkeys(COUNTERS, 0)
        self._newest = 0
        self._seen = 0  # bit k set: sequence number newest - k was accepted
        self.last_rejection: ProtocolError | None = None

    @property
    def session(self) -> Session | None:
        """The session's nonces the tags are checked with (None before WELCOME).

        Examples
        --------
        >>> Receiver(bytes(16)).session is None
        True
        """
        return self._session

    @session.setter
    def session(self, session: Session | None) -> None:
        self._session = _session(session)

    @property
    def counts(self) -> dict[str, int]:
        """A copy of the counters, keys :data:`COUNTERS`: accepted, each rejection, and lost.

        ``lost`` counts the sequence numbers skipped by the accepted ones (so
        it equals the newest accepted number minus ``accepted``).

        Examples
        --------
        >>> Receiver(bytes(16)).counts["unauthenticated"]
        0
        """
        return dict(self._counts)

    @property
    def newest_seq(self) -> int:
        """The newest accepted sequence number (0 before the first).

        Examples
        --------
        >>> Receiver(bytes(16)).newest_seq
        0
        """
        return self._newest

    def accept(self, datagram: bytes | bytearray | memoryview) -> Message | None:
        """The message in ``datagram`` if it passes every check, else None (counted by reason).

        Examples
        --------
        >>> receiver = Receiver(bytes(16))
        >>> receiver.accept(b"hello") is None, receiver.last_rejection.reason
        (True, 'malformed')
        """
        try:
            message = decode(datagram, self._key, self._session)
            self._check_fresh(message)
        except ProtocolError as error:
            self._counts[error.reason] += 1
            self.last_rejection = error
            return None
        self._counts["lost"] += message.seq - self._newest - 1
        self._seen = ((self._seen << (message.seq - self._newest)) | 1) & ((1 << REPLAY_WINDOW) - 1)
        self._newest = message.seq
        self._counts["accepted"] += 1
        return message

    def _check_fresh(self, message: Message) -> None:
        if message.kind not in self._kinds:
            raise ProtocolError("unexpected", f"{message.kind.name}, which this side does not receive")
        if message.kind is Kind.WELCOME and self._nonce is not None:
            if not hmac.compare_digest(message.fields.client_nonce, self._nonce):
                raise ProtocolError(
                    "replayed", "a WELCOME that answers another HELLO (not this client's nonce)"
                )
        if message.seq > self._newest:
            return
        back = self._newest - message.seq
        if back < REPLAY_WINDOW and not self._seen >> back & 1:
            raise ProtocolError("out_of_order", f"sequence number {message.seq} after {self._newest}")
        raise ProtocolError("replayed", f"sequence number {message.seq} already accepted or too old")


def config_digest(config: bytes) -> bytes:
    """HELLO's and WELCOME's ``config_digest``: SHA-256 of the exact bytes of the test's configuration file.

    Examples
    --------
    >>> config_digest(b"").hex()[:16]
    'e3b0c44298fc1c14'
    """
    return hashlib.sha256(config).digest()


def profile_code(name: str) -> Profile:
    """The :class:`Profile` code of a profile name of :data:`stst.profiles.PROFILES`.

    Examples
    --------
    >>> profile_code("cubic")
    <Profile.CUBIC: 2>
    """
    if name not in PROFILES:
        raise ParameterError("profile", "one of " + ", ".join(repr(p) for p in PROFILES), name)
    return Profile[name.upper()]


def trip_reason(limit: str) -> TripReason:
    """The :class:`TripReason` of an envelope limit or command check (:attr:`stst.envelope.Trip.limit`).

    Examples
    --------
    >>> trip_reason("valve"), trip_reason("target_discontinuous")
    (<TripReason.VALVE: 4>, <TripReason.TARGET_DISCONTINUOUS: 11>)
    """
    if limit not in (*LIMIT_NAMES, *COMMAND_CHECKS):
        names = (*LIMIT_NAMES, *COMMAND_CHECKS)
        raise ParameterError("limit", "one of " + ", ".join(repr(n) for n in names), limit)
    return TripReason[limit.upper()]


def target_fields(step: int, targets: StepTargets) -> dict[str, Any]:
    """TARGET's fields for step ``step`` from the integrator's :class:`~stst.integrators.StepTargets`.

    Examples
    --------
    >>> fields = target_fields(0, StepTargets(t=0.0, d=0.0, v=0.1, a=0.5, d_next=0.001))
    >>> fields["a_prev_m_s2"], fields["flags"]
    (0.0, <TargetFlags: 0>)
    """
    valid = targets.a_prev is not None
    return {
        "step": step,
        "d_m": targets.d,
        "v_m_s": targets.v,
        "a_m_s2": targets.a,
        "d_next_m": targets.d_next,
        "a_prev_m_s2": targets.a_prev if valid else 0.0,
        "flags": TargetFlags.A_PREV_VALID if valid else TargetFlags(0),
    }


def step_targets(fields: tuple, dt: float) -> StepTargets:
    """The :class:`~stst.integrators.StepTargets` a decoded TARGET's ``fields`` carry (t_i = i·dt).

    Examples
    --------
    >>> tg = StepTargets(t=0.5, d=0.01, v=0.1, a=0.5, d_next=0.011, a_prev=0.4)
    >>> fields = PAYLOADS[Kind.TARGET].record(**target_fields(2, tg))
    >>> step_targets(fields, dt=0.25) == tg
    True
    """
    valid = bool(fields.flags & TargetFlags.A_PREV_VALID)
    return StepTargets(
        t=fields.step * dt,
        d=fields.d_m,
        v=fields.v_m_s,
        a=fields.a_m_s2,
        d_next=fields.d_next_m,
        a_prev=fields.a_prev_m_s2 if valid else None,
    )
