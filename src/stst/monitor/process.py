"""The monitor page in a process of its own, fed by the loop's tap without a thread in between.

A Bokeh server in a real-time process shares its interpreter lock: with a
browser attached it takes some 0.35-0.45 s of Python time per second, held
in millisecond pieces at each page update, which made 827 and 913 of 1280
deadlines of a real-time client miss (docs/realtime.md). :class:`PageProcess`
serves the page (:class:`~stst.monitor.page.MonitorServer`) from a child
Python process instead. The tap offers its frames to the :class:`PageProcess`
itself, which writes them into a socket pair without waiting (the socket's
buffer is the bounded buffer); no thread of the loop's process wakes for
them, so the loop never hands its interpreter lock to the monitor (a thread
that forwarded frames cost the loop some 7 thread switches a frame).
"""

from __future__ import annotations

import math
import os
import pickle
import select
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import numpy as np

from stst.errors import Described, ParameterError, check_positive
from stst.monitor.feed import Frame, FrameBuffer

__all__ = ["PageProcess", "check_free_port", "monitor_page"]


def monitor_page(
    fs: float, limits, port: int, title: str, protocol_key: bytes | None = None, allow_abort: bool = False
) -> PageProcess:
    """The page of a run's ``--monitor``, not started: Bokeh checked, the port free, an abort key if allowed.

    With ``allow_abort`` (a real-time run's, whose ``protocol_key`` it derives
    the page's key from) set its ``on_abort`` to the tap's ``request_abort``
    before the run starts.

    Examples
    --------
    >>> page = monitor_page(256.0, None, 0, "a test", bytes(32), allow_abort=True)
    >>> page.abort, page.dropped
    (True, 0)
    """
    from stst.monitor.abort import derive_key
    from stst.monitor.page import require_bokeh

    try:
        require_bokeh()
    except ImportError as err:
        expected = "the monitor extra: pip install 'stst[monitor]'"
        raise ParameterError("--monitor", expected, Described(str(err))) from err
    check_free_port(port)
    return PageProcess(
        fs=fs,
        limits=limits,
        port=port,
        title=title,
        abort_key=derive_key(protocol_key) if allow_abort else None,
    )


def check_free_port(port: int) -> None:
    """Raise ParameterError naming ``--monitor-port`` unless ``port`` (> 0) is free on loopback (0: any).

    Examples
    --------
    >>> check_free_port(0)
    """
    if isinstance(port, bool) or not isinstance(port, int) or not 0 < port <= 65535:
        return  # PageProcess says why
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the page's server binds
        try:
            probe.bind(("127.0.0.1", port))
        except OSError as err:
            raise ParameterError("--monitor-port", "a free loopback TCP port (0: any)", port) from err


class PageProcess:
    """The monitor page served by a process of its own; it takes the frames of a tap like a :class:`FrameBuffer`.

    A tap (:class:`~stst.monitor.feed.LoopTap`, :class:`ServerTap`,
    :class:`ClientTap`) offers its frames here: :meth:`offer` pickles one and
    writes it into a socket pair without waiting, in the tap's own thread. A
    frame the socket has no room for stays pending, finished at the next
    offer; while one is pending, frames are dropped (the tap keeps their
    samples for the next one). The child, a new Python interpreter, serves a
    :class:`~stst.monitor.page.MonitorServer` with the frames, reports when
    its state's status changes (and its sample count at most twice a second),
    and passes on its abort requests. The abort key goes down the socket, never
    on a command line.

    Parameters
    ----------
    fs : float
        The frames' sample rate [Hz].
    limits : TableLimits or dict or None
        The table's envelope.
    port : int
        The page's loopback TCP port; 0 picks a free one.
    title : str
    abort_key : bytes, optional
        Give the page an abort button with this key (an :class:`~stst.monitor.abort.AbortControl`'s).
    on_abort : callable, optional
        Called here, with the text, for the page's (first valid) abort request.

    Attributes
    ----------
    url, operator_url : str or None
        The page's address, and the one to give the operator (with the abort key, if any), once started.
    shown : tuple
        (samples, status) of the page's state as the child last reported it.
    offered, dropped : int
        Frames offered, and those dropped (as :class:`FrameBuffer`'s).

    Examples
    --------
    >>> PageProcess(fs=2048.0, port=70000)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: --monitor-port: expected an integer in 0 … 65535, got 70000
    """

    def __init__(
        self,
        fs: float,
        limits=None,
        port: int = 0,
        title: str = "stst monitor",
        abort_key: bytes | None = None,
        on_abort: Callable[[str], None] | None = None,
    ):
        if isinstance(port, bool) or int(port) != port or not 0 <= port <= 65535:
            raise ParameterError("--monitor-port", "an integer in 0 … 65535", port)
        self.fs = check_positive("fs", fs)
        limits = limits if limits is None or isinstance(limits, dict) else limits.to_dict()
        self._args = (self.fs, limits, int(port), str(title), abort_key)
        self.abort = abort_key is not None
        self.on_abort = on_abort
        self.url: str | None = None
        self.operator_url: str | None = None
        self.shown: tuple = (0, "waiting")
        self.offered = 0
        self.dropped = 0
        self._socket: socket.socket | None = None
        self._gone = True  # no child to write to (not started, or gone)
        self._pending = memoryview(b"")  # the rest of a frame the socket had no room for
        self._write_lock = threading.Lock()
        self._process = None
        self._ready = threading.Event()
        self._error: str | None = None
        self._listener: threading.Thread | None = None

    def start(self, timeout_s: float = 60.0) -> str:
        """Start the child and wait until it serves the page; return :attr:`url`."""
        self._socket, theirs = socket.socketpair()
        code = "import sys; from stst.monitor.process import _serve_page; _serve_page(int(sys.argv[1]))"
        self._process = subprocess.Popen(  # stdout is this process's (stst serve --json's)
            [sys.executable, "-c", code, str(theirs.fileno())],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
        )
        theirs.close()
        _write(self._socket, self._args)
        self._gone = False
        self._listener = threading.Thread(target=self._listen, name="stst-monitor-listen", daemon=True)
        self._listener.start()
        if not self._ready.wait(timeout_s) or self.url is None:
            why = self._error or (
                "its process ended" if self._ready.is_set() else f"not ready after {timeout_s:g} s"
            )
            self.stop()
            raise RuntimeError(f"the monitor page did not start: {why}")
        return self.url

    @property
    def pid(self) -> int | None:
        """The child's process id, once started."""
        return None if self._process is None else self._process.pid

    def offer(self, frame: Frame) -> bool:
        """Send ``frame`` if the socket has room, else drop it; return whether it was taken (never waits)."""
        self.offered += 1
        if not self._write_lock.acquire(blocking=False):
            self.dropped += 1
            return False
        try:
            if self._gone or not self._flush():
                self.dropped += 1
                return False
            self._pending = _message(_flat(frame))
            self._flush()
            return True
        finally:
            self._write_lock.release()

    def put(self, frame: Frame, timeout: float) -> bool:
        """Send ``frame``, waiting up to ``timeout`` seconds for room (for a producer that may wait)."""
        deadline = time.monotonic() + timeout
        self.offered += 1
        with self._write_lock:
            if not self._gone and self._drain(deadline):
                self._pending = _message(_flat(frame))
                if self._drain(deadline):
                    return True
        self.dropped += 1
        return False

    def wait_shown(self, samples: int, status: str, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` until the page's state shows ``samples`` samples and ``status``."""
        deadline = time.monotonic() + timeout_s
        while self.shown != (samples, status):
            if time.monotonic() > deadline or self._process.poll() is not None:
                return False
            time.sleep(0.02)
        return True

    def stop(self, timeout_s: float = 10.0) -> None:
        """Send what is pending and the end, stop the child and the listener.

        A child that has not ended ``timeout_s`` seconds after the end was sent (half of it for
        the sending) is killed: a bound on the wait for one a loaded machine starves.
        """
        if self._process is not None:
            with self._write_lock:
                deadline = time.monotonic() + timeout_s / 2
                if self._drain(deadline):
                    self._pending = _message(None)
                    self._drain(deadline)
            try:
                self._process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait(5.0)
            self._gone = True
            self._socket.close()
        if self._listener is not None:
            self._listener.join(5.0)

    def _flush(self) -> bool:
        """Write what the socket takes of the pending message now; return whether none is left."""
        if self._pending:
            try:
                sent = self._socket.send(self._pending, socket.MSG_DONTWAIT)
            except (BlockingIOError, InterruptedError):
                return False
            except OSError:  # the child is gone: nothing is sent again
                self._pending, self._gone = memoryview(b""), True
                return False
            self._pending = self._pending[sent:]
        return not self._pending

    def _drain(self, deadline: float) -> bool:
        """Write the pending message, waiting for room until ``deadline``; return whether it all went."""
        while not self._flush():
            if self._gone or time.monotonic() > deadline:
                return False
            select.select([], [self._socket], [], 0.05)
        return True

    def _listen(self) -> None:
        while True:
            try:
                message = _read(self._socket)
            except (EOFError, OSError):
                break
            kind = message[0]
            if kind == "ready":
                self.url, self.operator_url = message[1], message[2]
                self._ready.set()
            elif kind == "error":
                self._error = message[1]
                self._ready.set()
            elif kind == "shown":
                self.shown = (message[1], message[2])
            elif kind == "abort" and self.on_abort is not None:
                self.on_abort(message[1])
        self._ready.set()


SHOWN_EVERY_S = 0.5
"""How often at most the child reports its state's sample count while the status stays the same [s]."""


def _flat(frame: Frame) -> tuple:
    """``frame`` as builtins and the bytes of its arrays (pickled 2-5 times faster than the dataclass)."""
    arrays = (frame.target, frame.measured, frame.valve, frame.force)
    flat = (np.asarray(a, dtype=np.float64).tobytes() for a in arrays)
    return (frame.start, frame.fs, frame.done, frame.total, frame.status, frame.trip, frame.extra, *flat)


def _unflat(flat: tuple) -> Frame:
    """The :class:`Frame` of :func:`_flat`'s tuple (its arrays read-only views of the bytes)."""
    start, fs, done, total, status, trip, extra, target, measured, valve, force = flat
    rows = [np.frombuffer(b, dtype=np.float64) for b in (target, measured, valve, force)]
    k = rows[2].size
    return Frame(
        start,
        fs,
        rows[0].reshape(k, 3),
        rows[1].reshape(k, 3),
        rows[2],
        rows[3],
        done,
        total,
        status,
        trip,
        extra,
    )


def _message(obj) -> memoryview:
    """``obj`` pickled behind its length (8 bytes, big-endian): one message of the socket pair."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    return memoryview(struct.pack("!Q", len(data)) + data)


def _write(sock: socket.socket, obj) -> None:
    """Send one message, waiting as long as it takes."""
    sock.sendall(_message(obj))


def _read(sock: socket.socket):
    """Receive one message (waits); EOFError once the other end has closed."""
    (size,) = struct.unpack("!Q", _exactly(sock, 8))
    return pickle.loads(_exactly(sock, size))


def _exactly(sock: socket.socket, size: int) -> bytearray:
    data = bytearray(size)
    view, got = memoryview(data), 0
    while got < size:
        n = sock.recv_into(view[got:])
        if n == 0:
            raise EOFError("the other end closed the socket")
        got += n
    return data


def _serve_page(fd: int) -> None:
    """The child of :class:`PageProcess`: serve the page, take frames from the socket ``fd``, report."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the server's (a trip); the parent stops us
    _yield_the_cpus()
    sock = socket.socket(fileno=fd)
    fs, limits, port, title, abort_key = _read(sock)
    lock = threading.Lock()

    def send(*message) -> None:
        with lock:
            try:
                _write(sock, message)
            except OSError:
                pass

    try:
        from stst.monitor.abort import AbortControl
        from stst.monitor.page import MonitorServer

        buffer = FrameBuffer()
        control = None if abort_key is None else AbortControl(lambda text: send("abort", text), key=abort_key)
        page = MonitorServer(buffer, fs=fs, limits=limits, port=port, title=title, abort=control)
        page.start()
    except Exception as err:  # told to the parent, which raises
        send("error", f"{type(err).__name__}: {err}")
        return
    send("ready", page.url, page.operator_url)
    shown, told = (None, None), -math.inf
    try:
        while True:
            if select.select([sock], [], [], 0.05)[0]:
                flat = _read(sock)
                if flat is None:
                    break
                buffer.put(_unflat(flat), timeout=5.0)
            now = (page.state.samples, page.state.status)
            if now[1] != shown[1] or (now != shown and time.monotonic() - told >= SHOWN_EVERY_S):
                shown, told = now, time.monotonic()
                send("shown", *now)
    except (EOFError, OSError):
        pass
    finally:
        page.stop()


PRIORITY_ENV = "STST_MONITOR_PAGE_PRIORITY"
"""The environment variable that sets the page process's priority: ``idle`` (unset: the default) or
``normal`` (for test suites on a loaded machine, where an idle-class page gets no CPU time)."""


def _yield_the_cpus() -> None:
    """Run this process only on CPU time the test leaves: SCHED_IDLE where there is one, else nice 19.

    On two vCPUs a real-time server and client leave little; a page process of
    normal priority took 3 ms time slices from them (the scheduler's), and
    sessions with it had samples 3-28 ms late that sessions without it did not.
    With :data:`PRIORITY_ENV` set to ``normal`` it keeps its priority: on a
    machine busy with other work an idle-class process gets no CPU time at all.
    """
    if os.environ.get(PRIORITY_ENV, "idle") == "normal":
        return
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        try:
            os.nice(19)
        except OSError:
            pass
