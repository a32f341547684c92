"""The monitor page in a process of its own, fed from a real-time run's tap (``--realtime --monitor``, ``stst serve --monitor``).

A Bokeh server in a real-time process shares its interpreter lock: with a
browser attached it takes some 0.35-0.45 s of Python time per second, held
in millisecond pieces at each page update, which made 827 and 913 of 1280
deadlines of a real-time client miss (docs/realtime.md). :class:`PageProcess`
serves the page (:class:`~stst.monitor.page.MonitorServer`) from a child
Python process instead, fed the frames of a :class:`~stst.monitor.feed.FrameBuffer`
over a socket pair by a thread of the parent (the tap only ever offers to
the buffer, without waiting).
"""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from multiprocessing.connection import Connection

from stst.errors import Described, ParameterError, check_positive
from stst.monitor.feed import FrameBuffer

__all__ = ["PageProcess", "check_free_port", "monitor_page"]


def monitor_page(
    fs: float, limits, port: int, title: str, protocol_key: bytes, allow_abort: bool
) -> PageProcess:
    """The page of a real-time run's ``--monitor``, not started: Bokeh checked, the port free, an abort key if allowed.

    Set its ``on_abort`` to the tap's ``request_abort`` before the run starts.

    Examples
    --------
    >>> page = monitor_page(256.0, None, 0, "a test", bytes(32), allow_abort=True)
    >>> page.abort, page.buffer.dropped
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
        FrameBuffer(),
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
    """The monitor page served by a process of its own, fed the frames of a :class:`FrameBuffer` here.

    A thread of this process takes the frames from ``buffer`` and sends them
    down a socket pair (it alone may wait; the producer only ever offers to
    the buffer); the child, a new Python interpreter, serves a
    :class:`~stst.monitor.page.MonitorServer` with them and reports what its
    state shows, and its abort requests. The abort key goes down the socket,
    never on a command line.

    Parameters
    ----------
    buffer : FrameBuffer
        Where the frames come from (a :class:`ServerTap` offers to it).
    fs : float
        Their sample rate [Hz].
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

    Examples
    --------
    >>> PageProcess(FrameBuffer(), fs=2048.0, port=70000)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: --monitor-port: expected an integer in 0 … 65535, got 70000
    """

    def __init__(
        self,
        buffer: FrameBuffer,
        fs: float,
        limits=None,
        port: int = 0,
        title: str = "stst monitor",
        abort_key: bytes | None = None,
        on_abort: Callable[[str], None] | None = None,
    ):
        if isinstance(port, bool) or int(port) != port or not 0 <= port <= 65535:
            raise ParameterError("--monitor-port", "an integer in 0 … 65535", port)
        self.buffer = buffer
        self.fs = check_positive("fs", fs)
        limits = limits if limits is None or isinstance(limits, dict) else limits.to_dict()
        self._args = (self.fs, limits, int(port), str(title), abort_key)
        self.abort = abort_key is not None
        self.on_abort = on_abort
        self.url: str | None = None
        self.operator_url: str | None = None
        self.shown: tuple = (0, "waiting")
        self._conn = None
        self._process = None
        self._ready = threading.Event()
        self._stop = threading.Event()
        self._error: str | None = None
        self._threads: list[threading.Thread] = []

    def start(self, timeout_s: float = 60.0) -> str:
        """Start the child and wait until it serves the page; return :attr:`url`."""
        ours, theirs = socket.socketpair()
        code = "import sys; from stst.monitor.process import _serve_page; _serve_page(int(sys.argv[1]))"
        self._process = subprocess.Popen(  # stdout is this process's (stst serve --json's)
            [sys.executable, "-c", code, str(theirs.fileno())],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
        )
        theirs.close()
        self._conn = Connection(ours.detach())
        self._conn.send(self._args)
        self._threads = [
            threading.Thread(target=self._listen, name="stst-monitor-listen", daemon=True),
            threading.Thread(target=self._forward, name="stst-monitor-forward", daemon=True),
        ]
        self._threads[0].start()
        if not self._ready.wait(timeout_s) or self.url is None:
            self.stop()
            raise RuntimeError(f"the monitor page did not start: {self._error or 'its process ended'}")
        self._threads[1].start()
        return self.url

    @property
    def pid(self) -> int | None:
        """The child's process id, once started."""
        return None if self._process is None else self._process.pid

    def wait_shown(self, samples: int, status: str, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` until the page's state shows ``samples`` samples and ``status``."""
        deadline = time.monotonic() + timeout_s
        while self.shown != (samples, status):
            if time.monotonic() > deadline or self._process.poll() is not None:
                return False
            time.sleep(0.02)
        return True

    def stop(self) -> None:
        """Forward the frames left, stop the child (within some seconds) and the threads."""
        self._stop.set()
        for thread in self._threads[1:]:
            thread.join(5.0)
        if self._process is not None:
            try:
                self._conn.send(None)
            except (OSError, ValueError):
                pass
            try:
                self._process.wait(10.0)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait(5.0)
            self._conn.close()
        if self._threads:
            self._threads[0].join(5.0)

    def _forward(self) -> None:
        while True:
            frame = self.buffer.take(timeout=0.05)
            if frame is None:
                if self._stop.is_set():
                    return
                continue
            try:
                self._conn.send(frame)
            except (OSError, ValueError):
                return

    def _listen(self) -> None:
        while True:
            try:
                message = self._conn.recv()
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


def _serve_page(fd: int) -> None:
    """The child of :class:`PageProcess`: serve the page, take frames from the socket ``fd``, report."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the server's (a trip); the parent stops us
    conn = Connection(fd)
    fs, limits, port, title, abort_key = conn.recv()
    lock = threading.Lock()

    def send(*message) -> None:
        with lock:
            try:
                conn.send(message)
            except (OSError, ValueError):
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
    shown = None
    try:
        while True:
            if conn.poll(0.05):
                frame = conn.recv()
                if frame is None:
                    break
                buffer.put(frame, timeout=5.0)
            now = (page.state.samples, page.state.status)
            if now != shown:
                shown = now
                send("shown", *now)
    except (EOFError, OSError):
        pass
    finally:
        page.stop()
