"""The monitor page's abort button, authenticated as the protocol's ABORT is: HMAC-SHA256 over a numbered message.

A page serves an abort button only when its :class:`~stst.monitor.page.MonitorServer`
is given an :class:`AbortControl` (``--allow-abort``). The control holds a
32-byte abort key, fresh for every server (:meth:`AbortControl.derived` makes
it from the protocol key and a random nonce, so it is never the protocol key
itself and never valid for another run). The key reaches the operator's
browser only in the fragment of the address printed on the console
(``#abort=<hex>``), which a browser never sends to a server. Each page
session gets a random nonce; a click makes the page compute, with the Web
Crypto API,

    tag = HMAC-SHA256(abort key, "ABORT|<nonce>|<seq>")

for the next sequence number ``seq`` and send ``(seq, tag)``; the key itself
never travels. :meth:`AbortControl.submit` acts only on a tag that matches
(compared in constant time) with a sequence number above every one accepted
from that session; anything else is refused and counted by reason
(``malformed``, ``unauthenticated``, ``replayed``), as
:class:`~stst.realtime.Receiver` counts datagrams. The first accepted request
calls the control's action once (a real-time run trips its interlock and ramps
the table to rest).

Examples
--------
>>> asked = []
>>> control = AbortControl(asked.append, key=bytes(range(32)))
>>> session = control.session()
>>> control.submit(session, 1, "00" * 32), control.rejected["unauthenticated"]
(False, 1)
>>> control.submit(session, 1, control.tag(session.nonce, 1)), asked
(True, ['aborted from the monitor page'])
>>> control.submit(session, 1, control.tag(session.nonce, 1)), control.rejected["replayed"]
(False, 1)
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import threading
from collections.abc import Callable
from dataclasses import dataclass

from stst.realtime.keys import check_key

__all__ = ["ABORT_TEXT", "AbortControl", "AbortSession", "derive_key"]

ABORT_TEXT = "aborted from the monitor page"
"""What the action is told (the trip's description)."""

_DERIVATION = b"stst monitor abort key\x00"
_REASONS = ("malformed", "unauthenticated", "replayed")


def derive_key(protocol_key: bytes) -> bytes:
    """A new abort key: HMAC-SHA256(protocol key, label ‖ 16 random bytes), different at every call.

    Examples
    --------
    >>> a, b = derive_key(bytes(32)), derive_key(bytes(32))
    >>> len(a), a != b
    (32, True)
    """
    nonce = secrets.token_bytes(16)
    return hmac.new(check_key("protocol_key", protocol_key), _DERIVATION + nonce, hashlib.sha256).digest()


@dataclass
class AbortSession:
    """One page session: its nonce and the newest sequence number accepted from it.

    Examples
    --------
    >>> AbortSession("ab12").last_seq
    0
    """

    nonce: str
    last_seq: int = 0


class AbortControl:
    """Authenticate a page's abort requests and act on the first valid one.

    Parameters
    ----------
    action : callable
        Called once, with :data:`ABORT_TEXT`, on the first valid request (from
        the page server's thread: it must be thread-safe, e.g. set a flag that
        the test loop reads).
    key : bytes, optional
        The abort key (at least 16 bytes); 32 random bytes by default.

    Examples
    --------
    >>> AbortControl(print, key=b"short")
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: key: expected at least 16 bytes, got 5 bytes
    >>> AbortControl(print).fragment.startswith("abort=")
    True
    """

    def __init__(self, action: Callable[[str], None], key: bytes | None = None):
        self.action = action
        self.key = secrets.token_bytes(32) if key is None else check_key("key", key)
        self.requested: str | None = None
        self.rejected = dict.fromkeys(_REASONS, 0)
        self._lock = threading.Lock()

    @classmethod
    def derived(cls, protocol_key: bytes, action: Callable[[str], None]) -> AbortControl:
        """A control with a key from :func:`derive_key`: new for every run.

        Examples
        --------
        >>> a, b = AbortControl.derived(bytes(32), print), AbortControl.derived(bytes(32), print)
        >>> len(a.key), a.key != b.key
        (32, True)
        """
        return cls(action, derive_key(protocol_key))

    @property
    def fragment(self) -> str:
        """The address fragment that gives a browser the key: ``abort=<64 hex digits>``."""
        return f"abort={self.key.hex()}"

    @staticmethod
    def message(nonce: str, seq: int) -> bytes:
        """The bytes a request's tag covers."""
        return f"ABORT|{nonce}|{seq}".encode()

    def tag(self, nonce: str, seq: int) -> str:
        """The tag of request ``seq`` from the session of ``nonce`` (hex), as the page computes it."""
        return hmac.new(self.key, self.message(nonce, seq), hashlib.sha256).hexdigest()

    def session(self) -> AbortSession:
        """A new page session with a random nonce."""
        return AbortSession(secrets.token_hex(16))

    def submit(self, session: AbortSession, seq, tag) -> bool:
        """Check request ``(seq, tag)`` of ``session``; on the first valid one call the action. Return validity."""
        with self._lock:
            if (
                isinstance(seq, bool)
                or not isinstance(seq, int)
                or seq < 1
                or not isinstance(tag, str)
                or len(tag) != 64
            ):
                self.rejected["malformed"] += 1
                return False
            if not hmac.compare_digest(tag.encode(), self.tag(session.nonce, seq).encode()):
                self.rejected["unauthenticated"] += 1
                return False
            if seq <= session.last_seq:
                self.rejected["replayed"] += 1
                return False
            session.last_seq = seq
            first = self.requested is None
            if first:
                self.requested = ABORT_TEXT
        if first:
            self.action(ABORT_TEXT)
        return True

    def describe(self) -> str:
        """One line for the page: armed, requested, and the requests refused."""
        state = "REQUESTED (the test is stopping)" if self.requested else "armed"
        refused = ", ".join(f"{n} {reason}" for reason, n in self.rejected.items() if n)
        return f"abort: {state}; refused requests: {refused or 'none'}"
