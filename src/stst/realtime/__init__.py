"""The real-time split of a test into two processes over UDP: the client integrates, the server drives the table.

This package holds the pieces both processes share: :mod:`stst.realtime.protocol`,
the binary messages and the guard that validates them (their codes in
:mod:`stst.realtime.codes`, their byte layout in :mod:`stst.realtime.layout`,
and its description for people in :mod:`stst.realtime.layout_doc`), and
:mod:`stst.realtime.keys`, the shared key that authenticates them.

Examples
--------
>>> from stst.realtime import Kind, Receiver, Sender, Session, new_nonce
>>> key, session = bytes(range(32)), Session(new_nonce(), new_nonce())
>>> Receiver(key, session=session).accept(Sender(key, session).encode(Kind.BYE, {"steps": 0})).kind
<Kind.BYE: 7>
"""

from __future__ import annotations

from stst.realtime.codes import (
    COUNTERS,
    MAX_DATAGRAM_BYTES,
    NONCE_SIZE,
    PROTOCOL_VERSION,
    REJECTIONS,
    TAG_SIZE,
    AbortReason,
    Kind,
    Profile,
    ServerState,
    TargetFlags,
    TripReason,
    WelcomeStatus,
)
from stst.realtime.keys import KEY_ENV, MIN_KEY_BYTES, check_key, generate_key, load_key
from stst.realtime.layout import (
    FROM_CLIENT,
    FROM_SERVER,
    HEADER_SIZE,
    OPENING,
    PAYLOADS,
)
from stst.realtime.protocol import (
    Message,
    ProtocolError,
    Receiver,
    Sender,
    Session,
    config_digest,
    decode,
    encode,
    new_nonce,
    profile_code,
    step_targets,
    target_fields,
    trip_reason,
)

__all__ = [
    "KEY_ENV",
    "MIN_KEY_BYTES",
    "check_key",
    "generate_key",
    "load_key",
    "COUNTERS",
    "FROM_CLIENT",
    "FROM_SERVER",
    "HEADER_SIZE",
    "MAX_DATAGRAM_BYTES",
    "NONCE_SIZE",
    "OPENING",
    "PAYLOADS",
    "PROTOCOL_VERSION",
    "REJECTIONS",
    "TAG_SIZE",
    "AbortReason",
    "Kind",
    "Message",
    "Profile",
    "ProtocolError",
    "Receiver",
    "Sender",
    "ServerState",
    "Session",
    "TargetFlags",
    "TripReason",
    "WelcomeStatus",
    "config_digest",
    "decode",
    "encode",
    "new_nonce",
    "profile_code",
    "step_targets",
    "target_fields",
    "trip_reason",
]
