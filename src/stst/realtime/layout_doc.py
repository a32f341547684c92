"""The protocol described for people: ``docs/protocol.md``'s tables and an annotated hex dump.

Examples
--------
>>> from stst.realtime import Kind, Sender, Session
>>> session = Session(bytes(16), bytes(16))
>>> datagram = Sender(bytes(range(32)), session).encode(Kind.BYE, {"steps": 2}, timestamp=0.0)
>>> print(annotate(datagram).splitlines()[0].split())
['0', '53', '54', '53', '54', 'magic', '=', "b'STST'"]
"""

from __future__ import annotations

from typing import Any

from stst.realtime.codes import (
    FLAG_MEANINGS,
    TAG_SIZE,
    AbortReason,
    CodeEnum,
    Profile,
    ServerState,
    TargetFlags,
    TripReason,
    WelcomeStatus,
)
from stst.realtime.layout import HEADER_FIELDS, HEADER_SIZE, OPENING, PAYLOADS, Field
from stst.realtime.protocol import ProtocolError, framed_header

__all__ = [
    "annotate",
    "layout_markdown",
]


def _value_text(f: Field, value: Any) -> str:
    if f.codes is None or isinstance(value, bytes):
        return repr(value)
    try:
        return f"{value} ({f.codes(value).name})"
    except ValueError:
        return f"{value} (unknown)"


def _covered(kind: int, last: int) -> str:
    """What the tag of a datagram of ``kind`` covers, its bytes ending at offset ``last``."""
    nonces = "" if kind in OPENING else "client_nonce ‖ server_nonce ‖ "
    return f"{nonces}bytes 0-{last}"


def _hex_rows(offset: int, chunk: bytes, label: str) -> list[str]:
    rows = []
    for start in range(0, len(chunk), 16):
        text = chunk[start : start + 16].hex(" ")
        rows.append(f"{offset + start:4d}  {text:<47}  {label if start == 0 else ''}".rstrip())
    return rows


def annotate(datagram: bytes | bytearray | memoryview) -> str:
    """A field-by-field dump of a datagram (offset, bytes, field = value), for comparing implementations.

    Reads the header's kind and that kind's layout; does not check the tag (whose
    input is said: the session's nonces, then the bytes before it, for every kind
    but HELLO and WELCOME).

    Examples
    --------
    >>> from stst.realtime import Kind, Session, encode
    >>> session = Session(bytes(16), bytes(16))
    >>> datagram = encode(Kind.BYE, {"steps": 7}, seq=1, key=bytes(16), timestamp=0.0, session=session)
    >>> print(annotate(datagram).splitlines()[2])
       6  07 00                                            kind = 7 (BYE)
    >>> print(annotate(datagram).splitlines()[-2])
      32  4d 79 fe 23 1f 52 df 2c 06 ee 27 74 6a 4b ec ec  tag = HMAC-SHA256(key, client_nonce ‖ server_nonce ‖ bytes 0-31)
    """
    data = bytes(memoryview(datagram))
    header = framed_header(data)
    if header[2] not in PAYLOADS or header[5] != PAYLOADS[header[2]].size:
        raise ProtocolError("malformed", f"kind {header[2]} with a {header[5]}-byte payload")
    payload = PAYLOADS[header[2]]
    values = (*header, *payload.layout.unpack_from(data, HEADER_SIZE))
    rows = []
    offset = 0
    for f, value in zip(HEADER_FIELDS + payload.fields, values, strict=True):
        rows += _hex_rows(offset, data[offset : offset + f.size], f"{f.name} = {_value_text(f, value)}")
        offset += f.size
    tag = f"tag = HMAC-SHA256(key, {_covered(header[2], offset - 1)})"
    return "\n".join(rows + _hex_rows(offset, data[offset:], tag))


def _cell(text: str) -> str:
    return text.replace("|", "\\|") or "–"


def _field_table(
    fields: tuple[Field, ...], start: int, with_payload_offset: bool, kind: int = 0
) -> list[str]:
    head = (
        "| offset | "
        + ("payload offset | " if with_payload_offset else "")
        + "size | type | field | unit | meaning |"
    )
    rows = [head, "|" + "---:|" * (2 + with_payload_offset) + "---|---|---|---|"]
    offset = start
    for f in fields:
        extra = f"{offset - start} | " if with_payload_offset else ""
        meaning = f.doc if f.codes is None else f"{f.doc} ({f.codes.__name__})"
        rows.append(
            f"| {offset} | {extra}{f.size} | {f.type_name} | `{f.name}` | {_cell(f.unit)} | {_cell(meaning)} |"
        )
        offset += f.size
    tag = f"| {offset} | " + ("– | " if with_payload_offset else "")
    covered = _covered(kind, offset - 1).replace("-", " to ")
    rows.append(tag + f"{TAG_SIZE} | bytes[32] | `tag` | – | HMAC-SHA256(key, {covered}) |")
    return rows


def _code_table(codes: type[CodeEnum]) -> list[str]:
    rows = [f"#### {codes.__name__}", "", "| code | name | meaning |", "|---:|---|---|"]
    return rows + [f"| {int(c)} | `{c.name}` | {_cell(c.meaning)} |" for c in codes] + [""]


def layout_markdown() -> str:
    """The byte layout of every message and every code, as the Markdown tables of ``docs/protocol.md``.

    Examples
    --------
    >>> text = layout_markdown()
    >>> "| 28 | 0 | 4 | u32 | `step` |" in text
    True
    """
    rows = [f"### Header ({HEADER_SIZE} bytes)", ""]
    rows += _field_table(HEADER_FIELDS, 0, False)[:-1] + [""]
    for p in PAYLOADS.values():
        sender = {"client": "client → server", "server": "server → client", "either": "either way"}[p.sender]
        total = HEADER_SIZE + p.size + TAG_SIZE
        rows += [
            f"### {p.kind.name} (kind {int(p.kind)}, {sender}): {p.size}-byte payload, {total}-byte datagram",
            "",
        ]
        rows += [p.doc, ""] + _field_table(p.fields, HEADER_SIZE, True, p.kind) + [""]
    rows += ["### Codes", "", "#### Kind", "", "| code | name | meaning |", "|---:|---|---|"]
    rows += [f"| {int(p.kind)} | `{p.kind.name}` | {_cell(p.doc)} |" for p in PAYLOADS.values()] + [""]
    for codes in (Profile, WelcomeStatus, ServerState, TripReason, AbortReason):
        rows += _code_table(codes)
    rows += ["#### TargetFlags", "", "| bit | mask | name | meaning |", "|---:|---:|---|---|"]
    rows += [
        f"| {int(b).bit_length() - 1} | {int(b):#x} | `{b.name}` | {FLAG_MEANINGS[b]} |" for b in TargetFlags
    ]
    return "\n".join(rows) + "\n"
