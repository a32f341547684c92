"""The UDP link and the clock of a real-time test: addresses, the loopback rule, sockets, deadlines.

Both processes of a real-time test talk over one UDP socket each and keep time
with :func:`time.perf_counter_ns` (a monotonic clock in integer nanoseconds).

* :func:`parse_address` — ``HOST:PORT``, ``[IPv6]:PORT`` or ``udp://HOST:PORT``
  as (host, port);
* :func:`bind_socket` — the server's socket, on a loopback address unless
  ``allow_remote`` (a table controller listening on every interface can be
  driven by anyone on the network who holds the key);
* :func:`connect_socket` — the client's socket, connected to the server, so
  that it receives only the server's datagrams;
* :func:`receive` — one datagram, waiting at most a given time;
* :func:`read_waiting` — a datagram already waiting, without waiting;
* :func:`wait_until` — sleep, then spin, to a deadline: :func:`time.sleep` wakes
  late by some 0.1 ms on a stock kernel (more under load), so it sleeps only
  until ``spin_s`` before the deadline and spins the rest;
* :func:`timing_summary` — median, 99th percentile and maximum of a timing
  signal, as both sides report them;
* :func:`finite_or` — a value for a message field that must be finite.

Examples
--------
>>> parse_address("address", "udp://127.0.0.1:47100")
('127.0.0.1', 47100)
>>> is_loopback("127.0.0.1"), is_loopback("192.0.2.1")
(True, False)
>>> timing_summary("rtt", [1e-4, 2e-4, 3e-4])["rtt_max_s"]
0.0003
"""

from __future__ import annotations

import ipaddress
import math
import re
import select
import socket
import time
from collections.abc import Sequence

import numpy as np

from stst.errors import Described, ParameterError

__all__ = [
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "SPIN_S",
    "FLUSH_S",
    "parse_address",
    "format_address",
    "is_loopback",
    "bind_socket",
    "connect_socket",
    "receive",
    "read_waiting",
    "wait_until",
    "timing_summary",
    "finite_or",
]

DEFAULT_HOST = "127.0.0.1"
"""Where ``stst serve`` listens by default: loopback only."""

DEFAULT_PORT = 47100
"""The UDP port ``stst serve`` listens on by default."""

FLUSH_S = 0.5
"""How often both sides write their logs out [s], between steps rather than inside one."""

SPIN_S = 100e-6
"""How long before a deadline :func:`wait_until` stops sleeping and starts spinning [s]."""

_ADDRESS = re.compile(r"(?:udp://)?(?:\[(?P<v6>[^\]]+)\]|(?P<host>[^:\[\]/]+)):(?P<port>\d{1,5})")


def parse_address(name: str, text: str) -> tuple[str, int]:
    """(host, port) of ``HOST:PORT``, ``[IPv6]:PORT`` or ``udp://HOST:PORT``.

    Parameters
    ----------
    name : str
        The option or parameter named in an error (``'--bind'``).
    text : str

    Returns
    -------
    tuple of (str, int)
        Port 0 lets the system choose one (a server then reports it).

    Examples
    --------
    >>> parse_address("--bind", "[::1]:0")
    ('::1', 0)
    >>> parse_address("--controller", "udp://localhost")
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: --controller: expected HOST:PORT or udp://HOST:PORT (e.g. udp://127.0.0.1:47100), got 'udp://localhost'
    """
    match = _ADDRESS.fullmatch(text.strip()) if isinstance(text, str) else None
    if match is None or int(match["port"]) > 65535:
        expected = f"HOST:PORT or udp://HOST:PORT (e.g. udp://{DEFAULT_HOST}:{DEFAULT_PORT})"
        raise ParameterError(name, expected, text)
    return match["v6"] or match["host"], int(match["port"])


def format_address(address: Sequence) -> str:
    """``udp://HOST:PORT`` of a socket address (IPv6 hosts in brackets).

    Examples
    --------
    >>> format_address(("127.0.0.1", 47100)), format_address(("::1", 5, 0, 0))
    ('udp://127.0.0.1:47100', 'udp://[::1]:5')
    """
    host, port = address[0], address[1]
    return f"udp://[{host}]:{port}" if ":" in host else f"udp://{host}:{port}"


def _resolve(name: str, host: str, port: int) -> list[tuple]:
    try:
        return socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
    except socket.gaierror as err:
        raise ParameterError(
            name, "a host name or address that resolves", Described(f"{host!r} ({err})")
        ) from None


def is_loopback(host: str) -> bool:
    """Whether every address ``host`` resolves to is a loopback address (127.0.0.0/8, ::1).

    Examples
    --------
    >>> is_loopback("::1"), is_loopback("0.0.0.0")
    (True, False)
    """
    addresses = {info[4][0] for info in _resolve("host", host, 0)}
    return all(ipaddress.ip_address(a.split("%")[0]).is_loopback for a in addresses)


def bind_socket(name: str, text: str, allow_remote: bool = False) -> socket.socket:
    """A UDP socket bound to ``text`` (``HOST:PORT``): loopback only unless ``allow_remote``.

    Parameters
    ----------
    name : str
        The option named in an error (``'--bind'``).
    text : str
        Where to listen; port 0 lets the system choose.
    allow_remote : bool
        Allow an address other than loopback (every interface, ``0.0.0.0``, included).

    Returns
    -------
    socket.socket

    Examples
    --------
    >>> bind_socket("--bind", "0.0.0.0:47100")
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: --bind: expected a loopback address (127.0.0.1, ::1; --allow-remote to listen on another), got '0.0.0.0:47100'
    >>> sock = bind_socket("--bind", "127.0.0.1:0")
    >>> sock.getsockname()[0]
    '127.0.0.1'
    >>> sock.close()
    """
    host, port = parse_address(name, text)
    if not allow_remote and not is_loopback(host):
        expected = "a loopback address (127.0.0.1, ::1; --allow-remote to listen on another)"
        raise ParameterError(name, expected, text)
    family, kind, proto, _, address = _resolve(name, host, port)[0]
    sock = socket.socket(family, kind, proto)
    sock.setblocking(False)
    try:
        sock.bind(address)
    except OSError as err:
        sock.close()
        raise ParameterError(
            name, "an address this machine can listen on", Described(f"{text!r} ({err.strerror})")
        ) from None
    return sock


def connect_socket(name: str, text: str) -> socket.socket:
    """A UDP socket connected to ``text`` (``udp://HOST:PORT``): it receives that peer's datagrams only.

    Examples
    --------
    >>> sock = connect_socket("--controller", "udp://127.0.0.1:47100")
    >>> sock.getpeername()
    ('127.0.0.1', 47100)
    >>> sock.close()
    """
    host, port = parse_address(name, text)
    if port == 0:
        raise ParameterError(name, "a server's port (1 to 65535)", text)
    family, kind, proto, _, address = _resolve(name, host, port)[0]
    sock = socket.socket(family, kind, proto)
    sock.setblocking(False)
    sock.connect(address)
    return sock


def receive(sock: socket.socket, timeout_s: float | None) -> tuple[bytes, tuple, int] | None:
    """One datagram, its sender and when it was read (``perf_counter_ns``), or None after ``timeout_s``.

    Parameters
    ----------
    sock : socket.socket
        A non-blocking socket (as :func:`bind_socket` and :func:`connect_socket` make them).
    timeout_s : float or None
        At most this long [s]; 0 only takes a datagram already waiting; None waits for one.

    Returns
    -------
    tuple of (bytes, tuple, int) or None
        None also when a connected socket reports its peer unreachable (the
        ICMP error of a datagram sent before).

    Examples
    --------
    >>> sock = bind_socket("--bind", "127.0.0.1:0")
    >>> receive(sock, 0.001) is None
    True
    >>> sock.close()
    """
    if timeout_s is None:
        select.select([sock], [], [])
    elif not select.select([sock], [], [], max(0.0, timeout_s))[0]:
        return None
    return _read(sock) or None


def read_waiting(sock: socket.socket) -> tuple[bytes, tuple, int] | None:
    """A datagram already waiting on ``sock`` as (data, sender, read time), or None (none, or an ICMP error).

    Examples
    --------
    >>> sock = bind_socket("--bind", "127.0.0.1:0")
    >>> read_waiting(sock) is None
    True
    >>> sock.close()
    """
    return _read(sock) or None


def _read(sock: socket.socket):
    """A waiting datagram as (data, sender, read time); None for an ICMP error; False when there is none."""
    try:
        data, sender = sock.recvfrom(2048)
    except BlockingIOError:
        return False
    except ConnectionRefusedError:
        return None
    return data, sender, time.perf_counter_ns()


def wait_until(deadline_ns: int, spin_s: float = SPIN_S) -> int:
    """Sleep, then spin, until ``deadline_ns`` (``perf_counter_ns``); return the time it woke [ns].

    Examples
    --------
    >>> start = time.perf_counter_ns()
    >>> wait_until(start + 1_000_000) - start >= 1_000_000
    True
    """
    now = time.perf_counter_ns()
    sleep_ns = deadline_ns - now - int(spin_s * 1e9)
    if sleep_ns > 0:
        time.sleep(sleep_ns * 1e-9)
    while (now := time.perf_counter_ns()) < deadline_ns:
        pass
    return now


def timing_summary(name: str, values_s) -> dict[str, float | None]:
    """``{name}_p50_s``, ``{name}_p99_s`` and ``{name}_max_s`` of the finite values (None if none).

    Examples
    --------
    >>> timing_summary("lateness", [0.0, float("nan")])
    {'lateness_p50_s': 0.0, 'lateness_p99_s': 0.0, 'lateness_max_s': 0.0}
    """
    values = np.asarray(values_s, dtype=float)
    values = values[np.isfinite(values)]
    if not values.size:
        return {f"{name}_p50_s": None, f"{name}_p99_s": None, f"{name}_max_s": None}
    p50, p99 = np.percentile(values, [50, 99])
    return {f"{name}_p50_s": float(p50), f"{name}_p99_s": float(p99), f"{name}_max_s": float(values.max())}


def finite_or(value: float, default: float = 0.0) -> float:
    """``value`` if finite, else ``default`` (a message field that must be finite).

    Examples
    --------
    >>> finite_or(float("nan")), finite_or(2.5)
    (0.0, 2.5)
    """
    return float(value) if math.isfinite(value) else default
