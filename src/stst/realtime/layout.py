"""The byte layout of every message: the header, and each kind's payload as a table of fields.

One description (:class:`Field`, :class:`Payload`, :data:`PAYLOADS`) drives the
packing and unpacking of :mod:`stst.realtime.protocol` and the tables of
``docs/protocol.md`` (:mod:`stst.realtime.layout_doc`), so they cannot disagree.

Examples
--------
>>> PAYLOADS[Kind.TARGET].size, HEADER_SIZE
(48, 28)
"""

from __future__ import annotations

import math
import struct
from collections import namedtuple
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from enum import IntEnum, IntFlag
from numbers import Integral, Real
from typing import Any

from stst.realtime.codes import (
    NONCE_SIZE,
    PROTOCOL_VERSION,
    AbortReason,
    Kind,
    Profile,
    ServerState,
    TargetFlags,
    TripReason,
    WelcomeStatus,
)

_TYPES = {
    "4s": "bytes[4]",
    "16s": "bytes[16]",
    "32s": "bytes[32]",
    "H": "u16",
    "I": "u32",
    "Q": "u64",
    "d": "f64",
}


@dataclass(frozen=True)
class Field:
    """One field of the header or of a payload: its name, its ``struct`` code, unit and meaning.

    Attributes
    ----------
    name : str
        The field's name (the key in ``encode``'s ``fields``).
    code : str
        Its :mod:`struct` code, little-endian: ``'d'`` f64, ``'I'`` u32,
        ``'H'`` u16, ``'Q'`` u64, ``'4s'``/``'32s'`` bytes.
    unit : str
        SI unit ('' for codes, counts and bytes).
    doc : str
        Meaning, one line.
    codes : type or None
        The :class:`~enum.IntEnum` of a code field, or the
        :class:`~enum.IntFlag` of a bit field; a value outside it is invalid.
    finite : bool
        Whether an f64 must be finite (False: NaN and Inf allowed).

    Examples
    --------
    >>> f = Field("d_m", "d", "m", "displacement")
    >>> f.size, f.type_name, f.problem(float("nan"))
    (8, 'f64', 'a finite number')
    """

    name: str
    code: str
    unit: str
    doc: str
    codes: type[IntEnum] | type[IntFlag] | None = None
    finite: bool = True

    @property
    def size(self) -> int:
        """Size on the wire [bytes].

        Examples
        --------
        >>> Field("digest", "32s", "", "").size
        32
        """
        return struct.calcsize("<" + self.code)

    @property
    def type_name(self) -> str:
        """The C-like type: f64, u16, u32, u64 or bytes[n].

        Examples
        --------
        >>> Field("step", "I", "", "").type_name
        'u32'
        """
        return _TYPES[self.code]

    def problem(self, value: Any) -> str | None:
        """What a valid value looks like, or None when ``value`` is one.

        Examples
        --------
        >>> Field("state", "I", "", "", codes=ServerState).problem(7)
        'one of the ServerState codes 0-4'
        >>> Field("steps", "I", "", "").problem(-1)
        'an integer in [0, 2**32)'
        """
        if self.code.endswith("s"):
            ok = isinstance(value, bytes | bytearray) and len(value) == self.size
            return None if ok else f"{self.size} bytes"
        if self.code == "d":
            if not isinstance(value, Real) or isinstance(value, bool):
                return "a number"
            return "a finite number" if self.finite and not math.isfinite(value) else None
        bits = 8 * self.size
        if not isinstance(value, Integral) or isinstance(value, bool) or not 0 <= value < 2**bits:
            return f"an integer in [0, 2**{bits})"
        return None if self.codes is None else _code_problem(self.codes, int(value))

    def convert(self, value: Any) -> Any:
        """``value`` as :mod:`struct` packs it (float, int or bytes); call :meth:`problem` first.

        Examples
        --------
        >>> Field("d_m", "d", "m", "").convert(1)
        1.0
        """
        if self.code.endswith("s"):
            return bytes(value)
        return float(value) if self.code == "d" else int(value)

    def decoded(self, value: Any) -> Any:
        """A valid unpacked ``value`` as the receiver hands it on (codes as their enum).

        Examples
        --------
        >>> Field("reason", "I", "", "", codes=TripReason).decoded(1)
        <TripReason.STROKE: 1>
        """
        return value if self.codes is None else self.codes(value)


def _code_problem(codes: type[IntEnum] | type[IntFlag], value: int) -> str | None:
    if issubclass(codes, IntFlag):
        mask = sum(int(bit) for bit in codes)
        return None if value & ~mask == 0 else f"only the {codes.__name__} bits (mask {mask:#x})"
    known = [int(member) for member in codes]
    if value in known:
        return None
    return f"one of the {codes.__name__} codes {min(known)}-{max(known)}"


def _record(kind: Kind, fields: tuple[Field, ...]) -> type:
    name = kind.name.title() + "Fields"
    record = namedtuple(name, [f.name for f in fields], module=__name__)
    record.__doc__ = f"The fields of a {kind.name} message, in wire order."
    return record


@dataclass(frozen=True)
class Payload:
    """The payload of one message kind: who sends it, its meaning and its fields in wire order.

    Attributes
    ----------
    kind : Kind
    sender : {'client', 'server', 'either'}
    doc : str
        Meaning, one or two sentences.
    fields : tuple of Field
    rule : callable or None
        ``rule(values) -> (field name, expected) | None``: a check across
        fields, after each field's own.
    layout : struct.Struct
        The packer ('<' and the field codes).
    record : type
        The :func:`~collections.namedtuple` of the fields, as :func:`decode` returns them.

    Examples
    --------
    >>> target = PAYLOADS[Kind.TARGET]
    >>> target.size, target.names[:2], target.offsets()[1]
    (48, ('step', 'd_m'), 4)
    """

    kind: Kind
    sender: str
    doc: str
    fields: tuple[Field, ...]
    rule: Callable[[Mapping[str, Any]], tuple[str, str] | None] | None = None
    layout: struct.Struct = dataclass_field(init=False, repr=False, compare=False)
    record: type = dataclass_field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "layout", struct.Struct("<" + "".join(f.code for f in self.fields)))
        object.__setattr__(self, "record", _record(self.kind, self.fields))

    @property
    def size(self) -> int:
        """Payload size [bytes].

        Examples
        --------
        >>> PAYLOADS[Kind.BYE].size
        4
        """
        return self.layout.size

    @property
    def names(self) -> tuple[str, ...]:
        """The field names in wire order.

        Examples
        --------
        >>> PAYLOADS[Kind.ABORT].names
        ('reason',)
        """
        return tuple(f.name for f in self.fields)

    def offsets(self) -> tuple[int, ...]:
        """Each field's offset from the start of the payload [bytes] (no padding).

        Examples
        --------
        >>> PAYLOADS[Kind.TRIP].offsets()
        (0, 4, 12)
        """
        ends = [0]
        for f in self.fields:
            ends.append(ends[-1] + f.size)
        return tuple(ends[:-1])

    def invalid(self, values: Mapping[str, Any]) -> tuple[str, str] | None:
        """The first invalid field of ``values`` and what it should be, or None when all are valid.

        Examples
        --------
        >>> PAYLOADS[Kind.BYE].invalid({"steps": 1.5})
        ('steps', 'an integer in [0, 2**32)')
        """
        for f in self.fields:
            expected = f.problem(values[f.name])
            if expected is not None:
                return f.name, expected
        return None if self.rule is None else self.rule(values)


HEADER_FIELDS = (
    Field("magic", "4s", "", 'ASCII "STST" (53 54 53 54)'),
    Field("version", "H", "", f"protocol version, {PROTOCOL_VERSION}"),
    Field("kind", "H", "", "message kind", codes=Kind),
    Field("seq", "Q", "", "sequence number: the sender's first datagram is 1, each next one +1"),
    Field("timestamp", "d", "s", "sender's monotonic clock when sent (informational, never acted on)"),
    Field("payload_length", "I", "", "payload size in bytes, fixed per kind"),
)

__all__ = [
    "HEADER",
    "HEADER_SIZE",
    "HEADER_FIELDS",
    "Field",
    "Payload",
    "PAYLOADS",
    "FROM_CLIENT",
    "FROM_SERVER",
    "OPENING",
]

"""The header's fields, in wire order."""

HEADER = struct.Struct("<" + "".join(f.code for f in HEADER_FIELDS))
"""The header's packer."""

HEADER_SIZE = HEADER.size
"""Header size [bytes]: 28."""


def _a_prev_zero_unless_valid(values: Mapping[str, Any]) -> tuple[str, str] | None:
    if values["flags"] & TargetFlags.A_PREV_VALID or values["a_prev_m_s2"] == 0.0:
        return None
    return "a_prev_m_s2", "0 unless flags has A_PREV_VALID"


def _u32(name: str, doc: str, codes: type[IntEnum] | type[IntFlag] | None = None) -> Field:
    return Field(name, "I", "", doc, codes=codes)


def _f64(name: str, unit: str, doc: str, finite: bool = True) -> Field:
    return Field(name, "d", unit, doc, finite=finite)


_DIGEST = Field("config_digest", "32s", "", "SHA-256 of the test's configuration file (its exact bytes)")
_NONCE = f"{NONCE_SIZE}s"
_CLIENT_NONCE = "the client's fresh random nonce for this session (new for every session)"

PAYLOADS: dict[Kind, Payload] = {
    p.kind: p
    for p in (
        Payload(
            Kind.HELLO,
            "client",
            "Opens a session: the test the client runs. The server answers with one WELCOME.",
            (
                _u32("steps", "number of integration steps the client will run"),
                _f64("dt_s", "s", "integration step"),
                _f64("fs_hz", "Hz", "controller sampling rate the client assumes"),
                _u32("profile", "intra-step command profile", Profile),
                _DIGEST,
                Field("client_nonce", _NONCE, "", _CLIENT_NONCE),
            ),
        ),
        Payload(
            Kind.WELCOME,
            "server",
            "The answer to HELLO: accepted, or why not, with the server's own settings, "
            "the session's nonces and the force at t_0.",
            (
                _u32("status", "0: accepted; otherwise why the HELLO is refused", WelcomeStatus),
                _f64("fs_hz", "Hz", "the server's controller sampling rate"),
                _f64("dt_s", "s", "the integration step the server expects"),
                _DIGEST,
                Field(
                    "client_nonce",
                    _NONCE,
                    "",
                    "the HELLO's client_nonce, echoed (zeros: a HELLO of another version)",
                ),
                Field(
                    "server_nonce",
                    _NONCE,
                    "",
                    "the server's fresh random nonce for this session; zeros when refused",
                ),
                _f64(
                    "force_n",
                    "N",
                    "interface force measured at t_0, the table at rest (f_E,0); 0 when refused",
                ),
            ),
        ),
        Payload(
            Kind.TARGET,
            "client",
            "The explicit targets of integration step i, at t_i = i dt, relative to the ground; "
            "one per step. The server answers each with one REPLY.",
            (
                _u32("step", "step index i (0 for the first step)"),
                _f64("d_m", "m", "interface displacement d_i"),
                _f64("v_m_s", "m/s", "interface velocity v_i (central difference)"),
                _f64("a_m_s2", "m/s^2", "explicit acceleration target a_EC,i+1 = a_i over [t_i, t_i+1]"),
                _f64("d_next_m", "m", "d_i+1, the target of the displacement-only profiles"),
                _f64("a_prev_m_s2", "m/s^2", "a_i-1 for the cubic profile; 0 when there is none"),
                _u32("flags", "bit 0 (A_PREV_VALID): a_prev_m_s2 holds a_i-1; other bits 0", TargetFlags),
            ),
            rule=_a_prev_zero_unless_valid,
        ),
        Payload(
            Kind.REPLY,
            "server",
            "The measurement that answers the TARGET of step i, at t_i+1; the client feeds force_n back.",
            (
                _u32("step", "step index i of the TARGET answered"),
                _f64("force_n", "N", "measured interface force at t_i+1 (fed back to the integrator)"),
                _f64("table_d_m", "m", "measured table displacement at t_i+1"),
                _f64("table_v_m_s", "m/s", "measured table velocity at t_i+1"),
                _f64("table_a_m_s2", "m/s^2", "measured table acceleration at t_i+1"),
                _f64("valve_v", "V", "valve drive at t_i+1"),
                _u32("state", "what the server is doing", ServerState),
                _u32("trip_reason", "why the interlock tripped; 0 (NONE) when it has not", TripReason),
                _f64(
                    "trip_value",
                    "",
                    "the offending value, unit of the reason (NaN allowed); 0 when none",
                    finite=False,
                ),
                _f64("compute_s", "s", "server time from receiving the TARGET to sending this REPLY"),
            ),
        ),
        Payload(
            Kind.ABORT,
            "client",
            "The client stops the test; the server trips (reason ABORT) and ramps to rest.",
            (_u32("reason", "why", AbortReason),),
        ),
        Payload(
            Kind.TRIP,
            "server",
            "Sent once, unsolicited, when the interlock trips; the REPLYs that follow carry it too.",
            (
                _u32("reason", "why", TripReason),
                _f64("value", "", "the offending value, unit of the reason (NaN allowed)", finite=False),
                _f64("time_s", "s", "test time of the trip (t_i of the step, from t_0 = 0)"),
            ),
        ),
        Payload(
            Kind.BYE,
            "either",
            "Closes the session; no TARGET or REPLY follows.",
            (_u32("steps", "number of steps completed"),),
        ),
    )
}
"""Every kind's payload, the one description from which the packer and the document are made."""

FROM_CLIENT = frozenset(k for k, p in PAYLOADS.items() if p.sender in ("client", "either"))
"""The kinds a client sends (a server's :class:`Receiver` accepts these)."""

FROM_SERVER = frozenset(k for k, p in PAYLOADS.items() if p.sender in ("server", "either"))
"""The kinds a server sends (a client's :class:`Receiver` accepts these)."""

OPENING = frozenset({Kind.HELLO, Kind.WELCOME})
"""The kinds whose tag covers their own bytes alone, in every protocol version (the others' tags
also cover the session's nonces): a peer of another version can authenticate them and read the
version in the header, which is how versions are told apart."""
