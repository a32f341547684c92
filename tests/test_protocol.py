"""The real-time wire protocol (stst.realtime.protocol) and its shared key (stst.realtime.keys).

References: the byte layout of docs/protocol.md, rebuilt here independently with ``struct`` and
``hmac`` from the documented offsets (so a mistake in the packer is not mirrored by the test);
HMAC-SHA256 as RFC 2104 / FIPS 198-1 define it (the worked example's tag also checks out with
``openssl dgst -sha256 -mac HMAC``); the receiver's invariant that it never hands on a datagram
that is malformed, unauthentic, of another version, of the wrong direction, or not newer than
every one accepted before.
"""

from __future__ import annotations

import hashlib
import hmac
import math
import os
import re
import struct
import warnings
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stst.envelope import LIMIT_NAMES
from stst.errors import ParameterError
from stst.integrators import StepTargets
from stst.profiles import PROFILES
from stst.realtime import keys
from stst.realtime.codes import (
    COUNTERS,
    MAGIC,
    REJECTIONS,
    REPLAY_WINDOW,
    TAG_SIZE,
    AbortReason,
    Kind,
    Profile,
    ServerState,
    TargetFlags,
    TripReason,
    WelcomeStatus,
)
from stst.realtime.layout import (
    FROM_CLIENT,
    FROM_SERVER,
    HEADER_FIELDS,
    HEADER_SIZE,
    PAYLOADS,
)
from stst.realtime.layout_doc import (
    annotate,
    layout_markdown,
)
from stst.realtime.protocol import (
    ProtocolError,
    Receiver,
    Sender,
    Session,
    decode,
    encode,
    profile_code,
    step_targets,
    target_fields,
    trip_reason,
)

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
SESSION = Session(bytes(range(100, 116)), bytes(range(200, 216)))  # the nonces of HELLO and WELCOME
OPENING_KINDS = (Kind.HELLO, Kind.WELCOME)  # tagged over their own bytes; the others over the nonces too
DOC = Path(__file__).resolve().parents[1] / "docs" / "protocol.md"
DIGEST = hashlib.sha256(b"[test]\nkind = 'stst'\n").digest()

SAMPLES = {
    Kind.HELLO: {
        "steps": 2560,
        "dt_s": 1 / 256,
        "fs_hz": 2048.0,
        "profile": Profile.CUBIC,
        "config_digest": DIGEST,
        "client_nonce": SESSION.client_nonce,
    },
    Kind.WELCOME: {
        "status": WelcomeStatus.ACCEPTED,
        "fs_hz": 2048.0,
        "dt_s": 1 / 256,
        "config_digest": DIGEST,
        "client_nonce": SESSION.client_nonce,
        "server_nonce": SESSION.server_nonce,
        "force_n": -0.0625,
    },
    Kind.TARGET: {
        "step": 7,
        "d_m": 0.012,
        "v_m_s": -0.05,
        "a_m_s2": 1.25,
        "d_next_m": 0.0118,
        "a_prev_m_s2": 1.2,
        "flags": TargetFlags.A_PREV_VALID,
    },
    Kind.REPLY: {
        "step": 7,
        "force_n": -1523.5,
        "table_d_m": 0.0119,
        "table_v_m_s": -0.049,
        "table_a_m_s2": 3.1,
        "valve_v": 1.75,
        "state": ServerState.RUNNING,
        "trip_reason": TripReason.NONE,
        "trip_value": 0.0,
        "compute_s": 1.2e-4,
    },
    Kind.ABORT: {"reason": AbortReason.DIVERGED},
    Kind.TRIP: {"reason": TripReason.STROKE, "value": 0.26, "time_s": 3.5},
    Kind.BYE: {"steps": 2560},
}

SIZES = {  # datagram sizes [bytes], as docs/protocol.md states them
    Kind.HELLO: 132,
    Kind.WELCOME: 152,
    Kind.TARGET: 108,
    Kind.REPLY: 128,
    Kind.ABORT: 64,
    Kind.TRIP: 80,
    Kind.BYE: 64,
}

# the worked example of docs/protocol.md
EXAMPLE = {
    "step": 1,
    "d_m": 0.001,
    "v_m_s": 0.25,
    "a_m_s2": -1.5,
    "d_next_m": 0.00198,
    "a_prev_m_s2": -1.25,
    "flags": 1,
}
EXAMPLE_SEQ, EXAMPLE_TIMESTAMP = 3, 1234.5
EXAMPLE_SESSION = Session(
    bytes.fromhex("00112233445566778899aabbccddeeff"), bytes.fromhex("f0e1d2c3b4a5968778695a4b3c2d1e0f")
)

# independent packing of the documented layout: header <4sHHQdI, payloads field by field
PAYLOAD_FORMATS = {
    Kind.HELLO: "<Idd I32s16s",
    Kind.WELCOME: "<Idd32s16s16sd",
    Kind.TARGET: "<IdddddI",
    Kind.REPLY: "<IdddddIIdd",
    Kind.ABORT: "<I",
    Kind.TRIP: "<Idd",
    Kind.BYE: "<I",
}


def forge(
    kind, values, seq, key=KEY, version=2, timestamp=0.0, magic=MAGIC, length=None, fmt=None, binding=None
):
    """A datagram built from the documented layout with struct and hmac alone (no encode).

    The tag covers ``binding`` and then the bytes before it: by default nothing for HELLO and
    WELCOME and the session's client nonce and server nonce for the other kinds, as documented.
    """
    payload = struct.pack(fmt or PAYLOAD_FORMATS[Kind(kind)].replace(" ", ""), *values)
    size = len(payload) if length is None else length
    body = struct.pack("<4sHHQdI", magic, version, kind, seq, timestamp, size) + payload
    if binding is None:
        binding = b"" if kind in OPENING_KINDS else SESSION.client_nonce + SESSION.server_nonce
    return body + hmac.new(key, binding + body, hashlib.sha256).digest()


def sample_values(kind, **changes):
    values = dict(SAMPLES[kind], **changes)
    return [values[name] for name in PAYLOADS[kind].names]


def rejected(receiver, datagram):
    """The reason ``receiver`` rejected ``datagram`` (failing if it accepted it)."""
    before = receiver.counts
    assert receiver.accept(datagram) is None
    after = receiver.counts
    changed = [name for name in REJECTIONS if after[name] != before[name]]
    assert len(changed) == 1 and after[changed[0]] == before[changed[0]] + 1
    assert receiver.last_rejection.reason == changed[0]
    assert after["accepted"] == before["accepted"] and after["lost"] == before["lost"]
    return changed[0]


# ---------------------------------------------------------------- layout and round trips


def test_sizes_of_every_kind():
    assert HEADER_SIZE == 28 and TAG_SIZE == 32
    assert {k: HEADER_SIZE + p.size + TAG_SIZE for k, p in PAYLOADS.items()} == SIZES
    assert set(PAYLOADS) == set(Kind) == set(SAMPLES)


def test_every_f64_is_aligned_to_8_bytes_from_the_datagram_start():
    offsets = [(sum(f.size for f in HEADER_FIELDS[:i]), f) for i, f in enumerate(HEADER_FIELDS)]
    for payload in PAYLOADS.values():
        offsets += [(HEADER_SIZE + o, f) for o, f in zip(payload.offsets(), payload.fields, strict=True)]
    assert all(offset % 8 == 0 for offset, f in offsets if f.code == "d")


@pytest.mark.parametrize("kind", list(Kind), ids=[k.name for k in Kind])
def test_round_trip_of_every_kind(kind):
    datagram = encode(kind, SAMPLES[kind], seq=5, key=KEY, timestamp=12.25, session=SESSION)
    assert len(datagram) == SIZES[kind]
    message = decode(datagram, KEY, SESSION)
    assert (message.kind, message.seq, message.timestamp) == (kind, 5, 12.25)
    assert message.fields._asdict() == SAMPLES[kind]
    assert type(message.fields) is PAYLOADS[kind].record
    # a named tuple goes in as well as a dict
    assert encode(kind, message.fields, seq=5, key=KEY, timestamp=12.25, session=SESSION) == datagram


@pytest.mark.parametrize("kind", list(Kind), ids=[k.name for k in Kind])
def test_encode_matches_the_documented_layout_built_independently(kind):
    datagram = encode(kind, SAMPLES[kind], seq=9, key=KEY, timestamp=-1.5, session=SESSION)
    assert datagram == forge(kind, sample_values(kind), seq=9, timestamp=-1.5)


def test_code_fields_come_back_as_their_enum():
    fields = decode(encode(Kind.REPLY, SAMPLES[Kind.REPLY], 1, KEY, 0.0, SESSION), KEY, SESSION).fields
    assert isinstance(fields.state, ServerState) and isinstance(fields.trip_reason, TripReason)
    hello = decode(encode(Kind.HELLO, SAMPLES[Kind.HELLO], 1, KEY, 0.0, SESSION), KEY, SESSION).fields
    assert hello.profile is Profile.CUBIC and hello.config_digest == DIGEST


def test_trip_values_may_be_nan():
    message = decode(
        encode(Kind.TRIP, dict(SAMPLES[Kind.TRIP], value=math.nan), 1, KEY, 0.0, SESSION), KEY, SESSION
    )
    assert math.isnan(message.fields.value)


@settings(max_examples=200, deadline=None)
@given(
    step=st.integers(0, 2**32 - 1),
    values=st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=4, max_size=4),
    a_prev=st.none() | st.floats(allow_nan=False, allow_infinity=False),
    seq=st.integers(1, 2**64 - 1),
)
def test_targets_round_trip_through_the_wire(step, values, a_prev, seq):
    targets = StepTargets(0.0, *values, a_prev=a_prev)
    message = decode(encode(Kind.TARGET, target_fields(step, targets), seq, KEY, 0.0, SESSION), KEY, SESSION)
    assert message.seq == seq and message.fields.step == step
    back = step_targets(message.fields, dt=0.0)
    assert (back.d, back.v, back.a, back.d_next, back.a_prev) == (*values, a_prev)


# ---------------------------------------------------------------- encode refuses what decode would


@pytest.mark.parametrize(
    ("kind", "fields", "seq", "key", "name"),
    [
        (99, {}, 1, KEY, "kind"),
        (Kind.BYE, {}, 1, KEY, "fields"),
        (Kind.BYE, {"steps": 1, "extra": 2}, 1, KEY, "fields"),
        (Kind.BYE, {"steps": -1}, 1, KEY, "BYE.steps"),
        (Kind.BYE, {"steps": True}, 1, KEY, "BYE.steps"),
        (Kind.ABORT, {"reason": 0}, 1, KEY, "ABORT.reason"),
        (Kind.TARGET, dict(SAMPLES[Kind.TARGET], v_m_s=math.inf), 1, KEY, "TARGET.v_m_s"),
        (Kind.TARGET, dict(SAMPLES[Kind.TARGET], flags=0), 1, KEY, "TARGET.a_prev_m_s2"),
        (Kind.TARGET, dict(SAMPLES[Kind.TARGET], flags=2), 1, KEY, "TARGET.flags"),
        (Kind.HELLO, dict(SAMPLES[Kind.HELLO], config_digest=b"short"), 1, KEY, "HELLO.config_digest"),
        (Kind.BYE, {"steps": 1}, 0, KEY, "seq"),
        (Kind.BYE, {"steps": 1}, 2**64, KEY, "seq"),
        (Kind.BYE, {"steps": 1}, 1, b"short key", "key"),
    ],
)
def test_encode_refuses_invalid_input_naming_it(kind, fields, seq, key, name):
    with pytest.raises(ParameterError) as error:
        encode(kind, fields, seq, key, timestamp=0.0, session=SESSION)
    assert error.value.name == name


def test_encode_refuses_a_non_finite_timestamp():
    with pytest.raises(ParameterError, match="timestamp"):
        encode(Kind.BYE, {"steps": 1}, 1, KEY, timestamp=math.nan, session=SESSION)


def test_sender_numbers_from_1_and_skips_nothing_on_a_refusal():
    sender = Sender(KEY, SESSION)
    assert [decode(sender.encode(Kind.BYE, {"steps": 0}), KEY, SESSION).seq for _ in range(3)] == [1, 2, 3]
    with pytest.raises(ParameterError):
        sender.encode(Kind.BYE, {"steps": -1})
    assert decode(sender.encode(Kind.BYE, {"steps": 0}), KEY, SESSION).seq == 4


# ---------------------------------------------------------------- the receiver's rejections


def test_counters_have_fixed_keys():
    assert tuple(Receiver(KEY, session=SESSION).counts) == COUNTERS
    assert set(COUNTERS) == {"accepted", "lost", *REJECTIONS}


def test_a_flipped_payload_bit_is_unauthenticated():
    datagram = bytearray(encode(Kind.TARGET, SAMPLES[Kind.TARGET], 1, KEY, 0.0, SESSION))
    datagram[HEADER_SIZE + 5] ^= 0x10
    assert rejected(Receiver(KEY, session=SESSION), bytes(datagram)) == "unauthenticated"


def test_no_single_flipped_bit_anywhere_is_accepted():
    datagram = encode(Kind.TARGET, SAMPLES[Kind.TARGET], 1, KEY, 0.0, SESSION)
    framing = set(range(0, 4)) | set(range(24, 28))  # magic and payload length: read before the tag
    for index in range(len(datagram)):
        for bit in range(8):
            corrupt = bytearray(datagram)
            corrupt[index] ^= 1 << bit
            reason = rejected(Receiver(KEY, session=SESSION), bytes(corrupt))
            assert reason == ("malformed" if index in framing else "unauthenticated")


def test_a_wrong_key_is_unauthenticated():
    datagram = Sender(OTHER_KEY, SESSION).encode(Kind.TARGET, SAMPLES[Kind.TARGET])
    assert rejected(Receiver(KEY, session=SESSION), datagram) == "unauthenticated"


def test_every_truncation_is_malformed():
    datagram = encode(Kind.REPLY, SAMPLES[Kind.REPLY], 1, KEY, 0.0, SESSION)
    receiver = Receiver(KEY, session=SESSION)
    for size in range(len(datagram)):
        assert rejected(receiver, datagram[:size]) == "malformed"
    assert rejected(receiver, datagram + b"\x00") == "malformed"


def test_a_correctly_tagged_version_3_is_wrong_version():
    assert rejected(Receiver(KEY, session=SESSION), forge(Kind.BYE, [1], seq=1, version=3)) == "wrong_version"


def test_a_version_1_hello_is_wrong_version_and_says_so():
    # version 1's HELLO (no nonce, its tag over its own bytes, as every version's HELLO): authentic
    # without a session, so that a server can tell its peer the version it speaks
    v1 = forge(Kind.HELLO, [2560, 1 / 256, 2048.0, 2, DIGEST], seq=1, version=1, fmt="<IddI32s")
    receiver = Receiver(KEY, kinds=FROM_CLIENT)
    assert rejected(receiver, v1) == "wrong_version"
    error = receiver.last_rejection
    assert (error.kind, error.version) == (Kind.HELLO, 1) and "version 1, this side speaks 2" in str(error)


def test_the_tag_is_checked_before_the_version():
    forged = forge(Kind.BYE, [1], seq=1, version=3, key=OTHER_KEY)
    assert rejected(Receiver(KEY, session=SESSION), forged) == "unauthenticated"


# ---------------------------------------------------------------- the nonces


@pytest.mark.parametrize("kind", [k for k in Kind if k not in OPENING_KINDS], ids=lambda k: k.name)
def test_nonce_a_datagram_of_another_session_is_unauthenticated(kind):
    # the same key, the same sequence number: only the nonces differ, the client's or the server's
    datagram = encode(kind, SAMPLES[kind], 1, KEY, 0.0, SESSION)
    assert Receiver(KEY, session=SESSION).accept(datagram) is not None
    for other in (
        Session(bytes(16), SESSION.server_nonce),
        Session(SESSION.client_nonce, bytes(16)),
        Session(SESSION.server_nonce, SESSION.client_nonce),
    ):
        assert rejected(Receiver(KEY, session=other), datagram) == "unauthenticated"
    assert rejected(Receiver(KEY), datagram) == "unauthenticated"  # no session yet
    assert datagram == forge(kind, sample_values(kind), seq=1)  # the tag as documented


@pytest.mark.parametrize("kind", OPENING_KINDS, ids=lambda k: k.name)
def test_nonce_hello_and_welcome_are_tagged_over_their_own_bytes(kind):
    datagram = encode(kind, SAMPLES[kind], 1, KEY, 0.0)
    assert datagram == forge(kind, sample_values(kind), seq=1, binding=b"")
    assert encode(kind, SAMPLES[kind], 1, KEY, 0.0, SESSION) == datagram  # a session changes nothing
    assert Receiver(KEY).accept(datagram) is not None
    assert Receiver(KEY, session=Session(bytes(16), bytes(16))).accept(datagram) is not None


def test_nonce_every_other_kind_needs_the_session_to_be_encoded():
    with pytest.raises(ParameterError) as error:
        encode(Kind.TARGET, SAMPLES[Kind.TARGET], 1, KEY, 0.0)
    assert error.value.name == "session"
    with pytest.raises(ParameterError, match="session"):
        Sender(KEY).encode(Kind.BYE, {"steps": 1})
    with pytest.raises(ParameterError, match="session: expected a Session"):
        Receiver(KEY, session=bytes(32))


@pytest.mark.parametrize(
    ("client", "server", "name"),
    [
        (b"short", bytes(16), "client_nonce"),
        (bytes(16), bytes(17), "server_nonce"),
        ("x" * 16, bytes(16), "client_nonce"),
    ],
)
def test_nonce_of_another_size_is_refused_naming_it(client, server, name):
    with pytest.raises(ParameterError) as error:
        Session(client, server)
    assert error.value.name == name


def test_nonce_a_welcome_must_echo_this_clients_nonce():
    receiver = Receiver(KEY, kinds=FROM_SERVER, nonce=bytes(16))
    welcome = encode(Kind.WELCOME, SAMPLES[Kind.WELCOME], 1, KEY, 0.0)  # echoes SESSION's client nonce
    assert rejected(receiver, welcome) == "replayed"
    assert Receiver(KEY, kinds=FROM_SERVER, nonce=SESSION.client_nonce).accept(welcome) is not None


def test_the_same_datagram_twice_is_replayed():
    receiver, datagram = Receiver(KEY, session=SESSION), Sender(KEY, SESSION).encode(Kind.BYE, {"steps": 1})
    assert receiver.accept(datagram) is not None
    assert rejected(receiver, datagram) == "replayed"


def test_an_older_unseen_datagram_is_out_of_order_and_stays_lost():
    sender, receiver = Sender(KEY, SESSION), Receiver(KEY, session=SESSION)
    first, second, third = (sender.encode(Kind.BYE, {"steps": n}) for n in range(3))
    assert receiver.accept(first).seq == 1
    assert receiver.accept(third).seq == 3
    assert rejected(receiver, second) == "out_of_order"
    assert rejected(receiver, second) == "out_of_order"  # still never accepted
    assert rejected(receiver, third) == "replayed"
    assert receiver.counts["lost"] == 1 and receiver.newest_seq == 3


def test_a_gap_is_counted_lost_and_the_message_accepted():
    receiver = Receiver(KEY, session=SESSION)
    assert receiver.accept(forge(Kind.BYE, [0], seq=1)).seq == 1
    assert receiver.accept(forge(Kind.BYE, [0], seq=5)).seq == 5
    counts = receiver.counts
    assert (counts["accepted"], counts["lost"]) == (2, 3)
    assert sum(counts[r] for r in REJECTIONS) == 0


def test_a_sequence_number_older_than_the_window_is_replayed():
    receiver = Receiver(KEY, session=SESSION)
    receiver.accept(forge(Kind.BYE, [0], seq=REPLAY_WINDOW + 10))
    assert rejected(receiver, forge(Kind.BYE, [0], seq=5)) == "replayed"
    assert rejected(receiver, forge(Kind.BYE, [0], seq=15)) == "out_of_order"


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", ["d_m", "v_m_s", "a_m_s2", "d_next_m", "a_prev_m_s2"])
def test_a_non_finite_target_is_malformed(name, bad):
    datagram = forge(Kind.TARGET, sample_values(Kind.TARGET, **{name: bad}), seq=1)
    assert rejected(Receiver(KEY, session=SESSION), datagram) == "malformed"


@pytest.mark.parametrize("name", ["force_n", "table_d_m", "compute_s"])
def test_a_non_finite_measurement_is_malformed(name):
    assert (
        rejected(
            Receiver(KEY, session=SESSION),
            forge(Kind.REPLY, sample_values(Kind.REPLY, **{name: math.nan}), seq=1),
        )
        == "malformed"
    )


@pytest.mark.parametrize(
    "datagram",
    [
        forge(Kind.BYE, [0], seq=1, magic=b"TSTS"),
        forge(Kind.BYE, [0], seq=1, length=3),
        forge(Kind.BYE, [0], seq=0),
        forge(Kind.BYE, [0], seq=1, timestamp=math.nan),
        forge(42, [0], seq=1, fmt="<I"),
        forge(Kind.TARGET, [0], seq=1, fmt="<I"),  # a kind with another kind's payload size
        forge(Kind.REPLY, sample_values(Kind.REPLY, state=99), seq=1),
        forge(Kind.REPLY, sample_values(Kind.REPLY, trip_reason=len(TripReason)), seq=1),
        forge(Kind.HELLO, sample_values(Kind.HELLO, profile=0), seq=1),
        forge(Kind.TARGET, sample_values(Kind.TARGET, flags=3), seq=1),
        forge(Kind.TARGET, sample_values(Kind.TARGET, flags=0), seq=1),  # a_prev given but not valid
        forge(Kind.BYE, [0], seq=1) + bytes(2000),
    ],
    ids=[
        "magic",
        "payload-length",
        "seq-0",
        "nan-timestamp",
        "unknown-kind",
        "payload-size-of-kind",
        "unknown-state",
        "unknown-trip-reason",
        "profile-0",
        "reserved-flag",
        "a-prev-without-flag",
        "oversized",
    ],
)
def test_malformed_datagrams(datagram):
    assert rejected(Receiver(KEY, session=SESSION), datagram) == "malformed"


def test_a_kind_of_the_wrong_direction_is_unexpected_and_changes_nothing():
    server, client = (
        Receiver(KEY, session=SESSION, kinds=FROM_CLIENT),
        Receiver(KEY, session=SESSION, kinds=FROM_SERVER),
    )
    reply = forge(Kind.REPLY, sample_values(Kind.REPLY), seq=7)
    assert rejected(server, reply) == "unexpected"
    assert server.newest_seq == 0
    assert client.accept(reply).kind is Kind.REPLY
    assert FROM_CLIENT == {Kind.HELLO, Kind.TARGET, Kind.ABORT, Kind.BYE}
    assert FROM_SERVER == {Kind.WELCOME, Kind.REPLY, Kind.TRIP, Kind.BYE}


def test_rejected_datagrams_never_move_the_sequence_window():
    receiver = Receiver(KEY, session=SESSION)
    assert receiver.accept(forge(Kind.BYE, [0], seq=1)) is not None
    forged_future = forge(Kind.BYE, [0], seq=10**6, key=OTHER_KEY)
    assert rejected(receiver, forged_future) == "unauthenticated"
    assert rejected(receiver, forge(Kind.BYE, [0], seq=10**6, version=3)) == "wrong_version"
    assert receiver.accept(forge(Kind.BYE, [0], seq=2)).seq == 2
    assert receiver.counts["lost"] == 0


def test_decode_raises_the_reason():
    with pytest.raises(ProtocolError) as error:
        decode(b"STST", KEY, SESSION)
    assert error.value.reason == "malformed"


@settings(max_examples=500, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_are_never_accepted(data):
    receiver = Receiver(KEY, session=SESSION)
    assert receiver.accept(data) is None
    assert receiver.counts["accepted"] == 0


@settings(max_examples=500, deadline=None)
@given(kind=st.sampled_from(list(Kind)), seq=st.integers(1, 2**64 - 1), data=st.data())
def test_random_well_framed_datagrams_are_never_accepted(kind, seq, data):
    size = PAYLOADS[kind].size
    payload = data.draw(st.binary(min_size=size, max_size=size))
    tag = data.draw(st.binary(min_size=TAG_SIZE, max_size=TAG_SIZE))
    datagram = struct.pack("<4sHHQdI", MAGIC, 2, kind, seq, 0.0, size) + payload + tag
    assert rejected(Receiver(KEY, session=SESSION), datagram) == "unauthenticated"


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(1, 3000), max_size=40))
def test_lost_is_the_newest_minus_the_accepted(order):
    receiver = Receiver(KEY, session=SESSION)
    accepted = []
    for seq in order:
        message = receiver.accept(forge(Kind.BYE, [0], seq=seq))
        assert (message is not None) == (seq > max(accepted, default=0))
        if message is not None:
            accepted.append(seq)
    counts = receiver.counts
    assert counts["accepted"] == len(accepted)
    assert counts["lost"] == receiver.newest_seq - counts["accepted"]
    assert counts["accepted"] + sum(counts[r] for r in REJECTIONS) == len(order)


# ---------------------------------------------------------------- codes shared with the rest of stst


def test_profile_codes_name_the_profiles():
    assert [p.name.lower() for p in Profile] == list(PROFILES)
    assert [profile_code(name) for name in PROFILES] == list(Profile)
    with pytest.raises(ParameterError, match="profile"):
        profile_code("spline")


def test_trip_reasons_cover_the_envelope_limits_in_order():
    assert [trip_reason(name) for name in LIMIT_NAMES] == [
        TripReason(i) for i in range(1, len(LIMIT_NAMES) + 1)
    ]
    with pytest.raises(ParameterError, match="limit"):
        trip_reason("payload")


# ---------------------------------------------------------------- the document


def doc_block(begin: str) -> str:
    text = DOC.read_text(encoding="utf-8")
    match = re.search(re.escape(begin) + r"\n(.*?)<!-- END", text, flags=re.S)
    assert match, f"{DOC.name}: no block after {begin!r}"
    return match.group(1)


def example_datagram() -> bytes:
    return encode(Kind.TARGET, EXAMPLE, EXAMPLE_SEQ, KEY, EXAMPLE_TIMESTAMP, EXAMPLE_SESSION)


def test_doc_tables_are_generated_from_the_code():
    regenerate = "python -c 'from stst.realtime.layout_doc import layout_markdown; print(layout_markdown())'"
    assert (
        doc_block("<!-- BEGIN generated: stst.realtime.layout_doc.layout_markdown() -->") == layout_markdown()
    ), f"docs/protocol.md is out of date: paste the output of {regenerate}"


def test_doc_worked_example_is_what_encode_produces():
    text = DOC.read_text(encoding="utf-8")
    assert bytes.fromhex(re.search(r"Key \(32 bytes, hex\): `([0-9a-f]+)`", text).group(1)) == KEY
    nonces = [
        bytes.fromhex(re.search(rf"{who} nonce \(16 bytes, hex\): `([0-9a-f]+)`", text).group(1))
        for who in ("Client", "Server")
    ]
    assert Session(*nonces) == EXAMPLE_SESSION
    hex_block = doc_block("<!-- BEGIN example: hex -->").replace("```text", "").replace("```", "")
    datagram = bytes.fromhex("".join(hex_block.split()))
    assert datagram == example_datagram()
    message = decode(datagram, KEY, EXAMPLE_SESSION)
    assert (message.seq, message.timestamp, message.fields._asdict()) == (
        EXAMPLE_SEQ,
        EXAMPLE_TIMESTAMP,
        EXAMPLE,
    )
    annotated = doc_block("<!-- BEGIN example: annotated -->").replace("```text\n", "").replace("\n```\n", "")
    assert annotated == annotate(datagram)
    body, tag = re.search(r"echo -n ([0-9a-f]+) .*?SHA2-256\(stdin\)= ([0-9a-f]+)", text, flags=re.S).groups()
    covered = EXAMPLE_SESSION.client_nonce + EXAMPLE_SESSION.server_nonce + datagram[:-TAG_SIZE]
    assert (bytes.fromhex(body), bytes.fromhex(tag)) == (covered, datagram[-TAG_SIZE:])
    assert hmac.new(KEY, covered, hashlib.sha256).digest() == datagram[-TAG_SIZE:]


def test_doc_states_the_sizes():
    text = DOC.read_text(encoding="utf-8")
    for kind, size in SIZES.items():
        assert f"### {kind.name} (kind {int(kind)}," in text and f"{size}-byte datagram" in text


# ---------------------------------------------------------------- the key


def key_file(tmp_path, text, mode=0o600):
    path = tmp_path / "stst.key"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    path.chmod(mode)
    return path


def test_key_from_the_environment():
    assert keys.load_key(env={"STST_KEY": KEY.hex().upper()}) == KEY


def test_key_from_a_file_with_whitespace(tmp_path):
    path = key_file(tmp_path, "  " + KEY.hex()[:30] + "\n" + KEY.hex()[30:] + "\n\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert keys.load_key(path, env={"STST_KEY": OTHER_KEY.hex()}) == KEY  # the file wins


def test_a_key_file_open_to_others_is_refused_unless_allowed_then_warns(tmp_path):
    path = key_file(tmp_path, KEY.hex(), mode=0o644)
    with pytest.raises(
        ParameterError, match=r"^key_file: expected a key file only its owner may access \(chmod 600"
    ):
        keys.load_key(str(path))
    with pytest.warns(UserWarning, match="chmod 600"):
        assert keys.load_key(str(path), allow_readable=True) == KEY


def test_a_key_file_that_is_no_regular_file_or_too_long_is_refused_before_it_is_read(tmp_path):
    # a FIFO would block the read, a link to /dev/zero never end it: both refused from their stat
    fifo = tmp_path / "fifo.key"
    os.mkfifo(fifo)
    with pytest.raises(ParameterError, match=r"^key_file: expected a regular file, got "):
        keys.load_key(fifo)
    zero = tmp_path / "zero.key"
    zero.symlink_to("/dev/zero")
    with pytest.raises(ParameterError, match="expected a regular file"):
        keys.load_key(zero)
    long = key_file(tmp_path, "0" * 5000)
    with pytest.raises(
        ParameterError, match=r"^key_file: expected a key file of at most 4096 bytes \(64 hex digits\)"
    ):
        keys.load_key(long)


SECRET = "a1b2c3d4e5f60718293a4b5c6d7e8f90a1b2c3d4e5f60718293a4b5c6d7e8f9"  # 63 digits: odd


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("", "a hex key"),
        (" \n\t", "a hex key"),
        ("00112233", "at least 32 hex digits"),
        (SECRET, "hex text"),
        (SECRET[:40] + "zz", "hex text"),
        ("0x" + SECRET[:40], "hex text"),
    ],
)
def test_bad_keys_are_refused_without_showing_them(tmp_path, text, expected):
    with pytest.raises(ParameterError) as from_env:
        keys.load_key(env={"STST_KEY": text})
    with pytest.raises(ParameterError) as from_file:
        keys.load_key(key_file(tmp_path, text))
    for error, name in ((from_env.value, "STST_KEY"), (from_file.value, "key_file")):
        message = str(error)
        assert error.name == name and message.startswith(f"{name}: expected {expected}")
        digits = "".join(text.split())
        assert not any(
            digits[i : i + 8] in message for i in range(max(1, len(digits) - 7)) if digits[i : i + 8]
        )


def test_a_binary_key_file_is_refused_without_showing_it(tmp_path):
    raw = os.urandom(32) + b"\xff"
    with pytest.raises(ParameterError, match="key_file: expected hex text, got binary data") as error:
        keys.load_key(key_file(tmp_path, raw))
    assert raw.hex() not in str(error.value) and repr(raw) not in str(error.value)


def test_no_key_anywhere_or_a_missing_file(tmp_path):
    with pytest.raises(ParameterError, match="key_file: expected a key file, or the key as hex text"):
        keys.load_key(env={})
    with pytest.raises(ParameterError, match="key_file: expected a readable key file"):
        keys.load_key(tmp_path / "missing.key", env={"STST_KEY": KEY.hex()})


def test_keys_given_as_values_are_checked():
    with pytest.raises(ParameterError, match="key: expected at least 16 bytes, got 15 bytes"):
        Receiver(bytes(15))
    with pytest.raises(ParameterError, match="key: expected bytes, got str") as error:
        Sender(KEY.hex())
    assert KEY.hex() not in str(error.value)


def test_generate_key_writes_a_private_hex_key_and_never_overwrites(tmp_path):
    path = keys.generate_key(tmp_path / "new.key")
    text = path.read_text(encoding="ascii")
    assert re.fullmatch(r"[0-9a-f]{64}\n", text)
    assert path.stat().st_mode & 0o777 == 0o600
    assert len(keys.load_key(path)) == 32
    with pytest.raises(ParameterError, match="path: expected a path where no file exists"):
        keys.generate_key(path)
    assert path.read_text(encoding="ascii") == text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.key"]  # no temporary file left
    assert keys.generate_key(tmp_path / "other.key").read_text() != text
