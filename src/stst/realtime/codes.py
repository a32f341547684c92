"""The protocol's constants and codes: magic, version, sizes, message kinds, states and reasons.

Every number here is part of the wire format (``docs/protocol.md``): none may change
within a protocol version.

Examples
--------
>>> Kind.TARGET.value, TripReason.WATCHDOG.name
(3, 'WATCHDOG')
"""

from __future__ import annotations

from enum import IntEnum, IntFlag

__all__ = [
    "MAGIC",
    "PROTOCOL_VERSION",
    "TAG_SIZE",
    "NONCE_SIZE",
    "MAX_DATAGRAM_BYTES",
    "REPLAY_WINDOW",
    "REJECTIONS",
    "COUNTERS",
    "Kind",
    "Profile",
    "WelcomeStatus",
    "ServerState",
    "TripReason",
    "AbortReason",
    "TargetFlags",
    "FLAG_MEANINGS",
    "CodeEnum",
]


MAGIC = b"STST"
"""The first four bytes of every datagram."""

PROTOCOL_VERSION = 2
"""The version this module speaks; a datagram of another version is refused (``wrong_version``).

Version 2 binds a fresh nonce of each side, sent in HELLO and WELCOME, into the tag of every
later datagram, and carries the force at t_0 in WELCOME. Version 1 had neither."""

TAG_SIZE = 32
"""Length of the HMAC-SHA256 tag at the end of every datagram [bytes]."""

NONCE_SIZE = 16
"""Length of HELLO's client nonce and WELCOME's server nonce [bytes]: 128 random bits each."""

MAX_DATAGRAM_BYTES = 1024
"""A longer datagram is ``malformed`` before its tag is computed (bounds the work per datagram)."""

REPLAY_WINDOW = 1024
"""How many sequence numbers below the newest the receiver remembers; an older one counts as ``replayed``."""

REJECTIONS = ("malformed", "wrong_version", "unauthenticated", "unexpected", "replayed", "out_of_order")
"""The reasons a :class:`Receiver` drops a datagram, in the order it checks them."""

COUNTERS = ("accepted", *REJECTIONS, "lost")
"""The keys of :attr:`Receiver.counts`."""


class Kind(IntEnum):
    """The message kinds (the header's ``kind`` field).

    Examples
    --------
    >>> from stst.realtime.layout import PAYLOADS
    >>> Kind(3).name, PAYLOADS[Kind.TARGET].sender
    ('TARGET', 'client')
    """

    HELLO = 1
    WELCOME = 2
    TARGET = 3
    REPLY = 4
    ABORT = 5
    TRIP = 6
    BYE = 7


class CodeEnum(IntEnum):
    """An IntEnum whose members carry a one-line ``meaning`` (shown in the protocol document).

    The base of the code enums (:class:`Profile`, :class:`WelcomeStatus`,
    :class:`ServerState`, :class:`TripReason`, :class:`AbortReason`): each
    member is written ``NAME = value, "meaning"``.

    Examples
    --------
    >>> issubclass(TripReason, CodeEnum), Profile.HOLD.meaning
    (True, 'd_next at once, held for the step; uses d_next')
    >>> class Light(CodeEnum):
    ...     RED = 1, "stop"
    >>> Light(1), Light.RED.meaning
    (<Light.RED: 1>, 'stop')
    """

    meaning: str

    def __new__(cls, value: int, meaning: str) -> CodeEnum:
        member = int.__new__(cls, value)
        member._value_ = value
        member.meaning = meaning
        return member


class Profile(CodeEnum):
    """The intra-step command profile of HELLO's ``profile`` (the names of :data:`stst.profiles.PROFILES`).

    Examples
    --------
    >>> Profile(2).name, Profile.CUBIC.meaning
    ('CUBIC', 'quadratic plus the jerk (a - a_prev)/dt; uses d, v, a, d_next, a_prev')
    """

    QUADRATIC = 1, "the paper's explicit targets d + v t + a t^2/2; uses d, v, a"
    CUBIC = 2, "quadratic plus the jerk (a - a_prev)/dt; uses d, v, a, d_next, a_prev"
    LINEAR = 3, "linear interpolation from d to d_next; uses d, d_next"
    HOLD = 4, "d_next at once, held for the step; uses d_next"


class WelcomeStatus(CodeEnum):
    """WELCOME's ``status``: whether the server accepts the client's HELLO, and if not, why.

    Examples
    --------
    >>> WelcomeStatus(0).name
    'ACCEPTED'
    """

    ACCEPTED = 0, "the server runs this test; TARGETs may follow"
    CONFIG_MISMATCH = 1, "the client's config digest is not the server's"
    RATE_MISMATCH = 2, "dt_s or fs_hz is not the server's, or dt_s * fs_hz is not a whole number"
    PROFILE_UNSUPPORTED = 3, "the server does not run this profile"
    BUSY = 4, "another client's session is open"
    NOT_READY = 5, "the table is not ready (hydraulics off, interlock not reset)"
    VERSION_MISMATCH = (
        6,
        "the HELLO is of another protocol version; this WELCOME's header version is the server's",
    )


class ServerState(CodeEnum):
    """REPLY's ``state``: what the server is doing.

    Examples
    --------
    >>> ServerState.RAMPING.meaning
    'tripped: bringing the table to rest along the ramp; targets are ignored'
    """

    IDLE = 0, "no session open"
    READY = 1, "session accepted (WELCOME sent), waiting for the first TARGET"
    RUNNING = 2, "following the targets"
    RAMPING = 3, "tripped: bringing the table to rest along the ramp; targets are ignored"
    AT_REST = 4, "at rest after a ramp or at the end of the test; targets are ignored"


class TripReason(CodeEnum):
    """Why the server's interlock tripped (REPLY's ``trip_reason``, TRIP's ``reason``).

    The first four are the limits of :data:`stst.envelope.LIMIT_NAMES`, in
    that order (:func:`trip_reason` maps a limit's name to its code).

    Examples
    --------
    >>> TripReason.STROKE.meaning
    'measured table displacement beyond the stroke (value: the displacement, m)'
    """

    NONE = 0, "no trip"
    STROKE = 1, "measured table displacement beyond the stroke (value: the displacement, m)"
    VELOCITY = 2, "measured table velocity beyond its limit (value: the velocity, m/s)"
    ACCELERATION = 3, "measured table acceleration beyond its limit (value: the acceleration, m/s^2)"
    VALVE = 4, "valve drive beyond its limit (value: the drive, V)"
    FORCE = 5, "measured interface force beyond its limit (value: the force, N)"
    WATCHDOG = 6, "no valid TARGET in time (value: seconds since the last valid one, s)"
    ABORT = 7, "the client sent ABORT (value: its AbortReason code)"
    TARGET_OUT_OF_RANGE = (
        8,
        "a TARGET whose command leaves the envelope, never commanded (value: the command)",
    )
    STEP_ORDER = 9, "a TARGET's step index was not the one after the last (value: the index received)"
    OPERATOR = 10, "stopped at the controller: operator or emergency stop (value: 0)"
    TARGET_DISCONTINUOUS = (
        11,
        (
            "a TARGET whose path jumps from the last one faster than the velocity or acceleration limit, "
            "never commanded (value: the rate, m/s or m/s^2)"
        ),
    )


class AbortReason(CodeEnum):
    """ABORT's ``reason``: why the client stops the test.

    Examples
    --------
    >>> AbortReason(2).name
    'DIVERGED'
    """

    OPERATOR = 1, "the operator stopped the test at the client"
    DIVERGED = 2, "the numerical substructure diverged (non-finite or implausible state)"
    REPLY_TIMEOUT = 3, "no valid REPLY within the client's timeout"
    PROTOCOL = 4, "too many datagrams rejected by the client's receiver"
    ERROR = 5, "an internal error in the client"


class TargetFlags(IntFlag):
    """TARGET's ``flags`` bits; the other bits must be 0.

    Examples
    --------
    >>> int(TargetFlags.A_PREV_VALID)
    1
    """

    A_PREV_VALID = 1


FLAG_MEANINGS = {TargetFlags.A_PREV_VALID: "a_prev_m_s2 holds a_i-1 (clear at the first step)"}
"""The meaning of each :class:`TargetFlags` bit (shown in the protocol document)."""
