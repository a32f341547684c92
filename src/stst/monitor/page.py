"""The monitor's page: a Bokeh server on loopback, updated 20 times a second from a :class:`MonitorState`.

Needs the ``monitor`` extra (``pip install 'stst[monitor]'``, Bokeh). The page
is read-only by default: plots and text only, no button or input, so nothing
on it can send a command. Given an :class:`~stst.monitor.abort.AbortControl`
(``--allow-abort``) it has one button, the abort, whose requests are
authenticated (see :mod:`stst.monitor.abort`). The server binds loopback only.
The numbers are drawn as text on a canvas (a changed Div would make the
browser lay the whole page out again at every update).

Examples
--------
>>> from stst.monitor.feed import FrameBuffer
>>> MonitorServer(FrameBuffer(), fs=2048.0, address="0.0.0.0")
Traceback (most recent call last):
...
stst.errors.ParameterError: address: expected a loopback address (the monitor is never served remotely), got '0.0.0.0'
"""

from __future__ import annotations

import asyncio
import html
import ipaddress
import math
import socket
import threading
import time

from stst.errors import ParameterError
from stst.monitor.abort import AbortControl
from stst.monitor.feed import DELAY_EVERY_S, DELAY_WINDOW_S, PLOT_RATE_HZ, WINDOW_S, FrameBuffer, MonitorState

__all__ = ["IN_FLIGHT", "MonitorServer", "UPDATE_MS", "require_bokeh"]

UPDATE_MS = 50
"""Period of the page's updates [ms] (20 per second)."""
ACK_TIMEOUT_S = 2.0
"""How long the server waits for the page to acknowledge a batch of points before sending the next anyway [s]."""
IN_FLIGHT = 2
"""Batches of points the server sends ahead of the page's acknowledgements."""

_COLUMNS = ("t", "r_d", "y_d", "r_a", "y_a", "e_d", "rms", "force")


def require_bokeh():
    """Import Bokeh, or raise ImportError naming the ``monitor`` extra.

    Examples
    --------
    >>> require_bokeh().__name__
    'bokeh'
    """
    try:
        import bokeh
    except ImportError as err:
        raise ImportError("the monitor needs Bokeh: pip install 'stst[monitor]'") from err
    return bokeh


def _loopback(address: str) -> str:
    try:
        loop = address == "localhost" or ipaddress.ip_address(address).is_loopback
    except ValueError:
        loop = False
    if not loop:
        raise ParameterError("address", "a loopback address (the monitor is never served remotely)", address)
    return address


def _free_port(address: str) -> int:
    with socket.socket(socket.AF_INET6 if ":" in address else socket.AF_INET) as s:
        s.bind((address, 0))
        return s.getsockname()[1]


def _fmt(value, spec: str) -> str:
    """``value`` formatted, or a dash for None and for a non-finite number (never shown as a result)."""
    return "—" if value is None or not math.isfinite(value) else format(value, spec)


class MonitorServer:
    """Serve the monitor page and feed its state from a :class:`FrameBuffer` (both on threads of their own).

    Parameters
    ----------
    buffer : FrameBuffer
        Where the run's frames come from.
    fs : float
        Their sample rate [Hz].
    limits : TableLimits or dict or None
        The table's envelope.
    port : int
        TCP port; 0 picks a free one (see :attr:`url`).
    address : str
        A loopback address.
    title : str
        Shown on the page.
    abort : AbortControl, optional
        Give the page an abort button (authenticated; see :mod:`stst.monitor.abort`).
        None (the default): the page is read-only.

    Examples
    --------
    >>> MonitorServer(FrameBuffer(), fs=2048.0).state.status
    'waiting'
    """

    def __init__(
        self,
        buffer: FrameBuffer,
        fs: float,
        limits=None,
        port: int = 0,
        address: str = "127.0.0.1",
        title: str = "stst monitor",
        abort: AbortControl | None = None,
    ):
        self.buffer = buffer
        self.state = MonitorState(fs, limits)
        self.address = _loopback(address)
        if isinstance(port, bool) or int(port) != port or not 0 <= port <= 65535:
            raise ParameterError("port", "an integer in 0 … 65535", port)
        self.port = int(port)
        self.title = title
        if abort is not None and not isinstance(abort, AbortControl):
            raise ParameterError("abort", "an AbortControl or None", type(abort).__name__)
        self.abort = abort
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._error: str | None = None
        self._threads: list[threading.Thread] = []
        self._loop = None
        self._server = None

    @property
    def url(self) -> str:
        """The page's address (once started)."""
        host = f"[{self.address}]" if ":" in self.address else self.address
        return f"http://{host}:{self.port}/"

    @property
    def operator_url(self) -> str:
        """The address to give the operator: :attr:`url`, with the abort key in its fragment when abort is on."""
        return self.url if self.abort is None else f"{self.url}#{self.abort.fragment}"

    def start(self) -> str:
        """Start serving; return :attr:`url` once the server listens there.

        It waits for that (Bokeh's imports and server take some 1-2 s of CPU time, much longer
        on a loaded machine), not for a time: RuntimeError if the server fails to start.
        """
        require_bokeh()
        if self.port == 0:
            self.port = _free_port(self.address)
        self._threads = [
            threading.Thread(target=self._consume, name="stst-monitor-feed", daemon=True),
            threading.Thread(target=self._serve, name="stst-monitor-page", daemon=True),
        ]
        for thread in self._threads:
            thread.start()
        self._ready.wait()
        if self._error is not None:
            self.stop()
            raise RuntimeError(f"the monitor page did not start: {self._error}")
        return self.url

    def stop(self) -> None:
        """Stop serving."""
        self._stop.set()
        if self._loop is not None:
            self._loop.add_callback(self._shutdown)
        for thread in self._threads:
            thread.join(5.0)

    def _shutdown(self) -> None:
        self._server.stop()
        self._loop.stop()

    def __enter__(self) -> MonitorServer:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _consume(self) -> None:
        while not self._stop.is_set():
            frame = self.buffer.take(timeout=0.05)
            if frame is not None:
                self.state.consume(frame)

    def _serve(self) -> None:
        from bokeh.application import Application
        from bokeh.application.handlers.function import FunctionHandler
        from bokeh.server.server import Server
        from tornado.ioloop import IOLoop

        try:
            asyncio.set_event_loop(asyncio.new_event_loop())
            loop = IOLoop.current()
            origins = [f"{self.address}:{self.port}", f"localhost:{self.port}"]
            self._server = Server(
                {"/": Application(FunctionHandler(self._document))},
                io_loop=loop,
                address=self.address,
                port=self.port,
                allow_websocket_origin=origins,
            )
            self._server.start()
        except Exception as err:  # start() raises it
            self._error = f"{type(err).__name__}: {err}"
            self._ready.set()
            return
        self._loop = loop
        self._ready.set()
        loop.start()
        loop.close()

    def _document(self, doc) -> None:
        """Build one browser session's page (called by Bokeh for each)."""
        from bokeh.layouts import column, gridplot
        from bokeh.models import ColumnDataSource, CustomJS, Div

        signals = ColumnDataSource({name: [] for name in _COLUMNS}, name="signals")
        delays = ColumnDataSource({"t": [], "delay": []}, name="delays")  # new every DELAY_EVERY_S only
        names = list(self.state.bounds)
        envelope = ColumnDataSource(
            {"name": names, "peak": [0.0] * len(names), "now": [0.0] * len(names)}, name="envelope"
        )
        readout = ColumnDataSource(_readout_data(dict.fromkeys(_READOUT, "—")), name="readout")
        header = Div(
            text=f"<h2 style='margin:0'>{html.escape(self.title)}</h2>"
            + ("<i>abort enabled</i>" if self.abort else "<i>read-only</i>"),
            width=600,
        )
        top = [header, _readout_figure(readout)]
        if self.abort is not None:
            top.append(self._abort_button(doc))
        grid = gridplot(_plots(signals, delays, envelope, names), toolbar_location=None)
        doc.add_root(column(*top, grid))
        doc.title = self.title
        keep = int(WINDOW_S * PLOT_RATE_HZ) + 1
        delays_kept = int(WINDOW_S / DELAY_EVERY_S) + 1
        cursor = {"index": 0, "delay": 0, "updates": 0, "sent": 0, "acked": 0, "at": 0.0}
        # back-pressure: the page acknowledges each batch of points once it has taken it in (the
        # 'streaming' event of its data source); the server keeps at most IN_FLIGHT batches
        # unacknowledged, so a slow browser gets fewer, fuller updates instead of a growing queue
        ack = Div(text="", visible=False, name="ack")
        signals.js_on_change(
            "streaming",
            CustomJS(args={"ack": ack}, code="ack.tags = [ack.tags.length ? ack.tags[0] + 1 : 1]"),
        )

        def acknowledged(attr, old, new) -> None:
            cursor["acked"] = int(new[0]) if new else 0

        ack.on_change("tags", acknowledged)

        def update() -> None:
            n = self.state.numbers()
            busy = cursor["sent"] - cursor["acked"] >= IN_FLIGHT
            if busy and time.monotonic() - cursor["at"] < ACK_TIMEOUT_S:
                # the page has not taken in the batches sent: nothing more yet, but for a change of
                # the run's state (a trip, the end), which goes out at once
                if readout.data["text"][0] != _readout_texts(n, self.state.fs, 0, None)["status"]:
                    readout.data = _readout_data(
                        _readout_texts(n, self.state.fs, cursor["updates"], self.abort)
                    )
                return
            index, points = self.state.points_since(cursor["index"])
            cursor["index"] = index
            if points:
                signals.stream(
                    dict(zip(_COLUMNS, map(list, zip(*points, strict=True)), strict=True)), rollover=keep
                )
                cursor["updates"] += 1
                cursor["sent"], cursor["at"] = cursor["sent"] + 1, time.monotonic()
            cursor["delay"], estimates = self.state.delay_points_since(cursor["delay"])
            if estimates:
                t, lag = zip(*estimates, strict=True)
                delays.stream({"t": list(t), "delay": list(lag)}, rollover=delays_kept)
            data = _readout_data(_readout_texts(n, self.state.fs, cursor["updates"], self.abort))
            if data["text"] != readout.data["text"]:
                readout.data = data
            env = n["envelope"]
            if env:
                peaks, nows = [env[k]["peak"] for k in names], [env[k]["now"] for k in names]
                if peaks != envelope.data["peak"] or nows != envelope.data["now"]:
                    envelope.data = {"name": names, "peak": peaks, "now": nows}

        doc.add_periodic_callback(update, UPDATE_MS)

    def _abort_button(self, doc):
        """The abort button: the page signs each click with the key in its address (Web Crypto)."""
        from bokeh.models import Button, CustomJS, Div

        session = self.abort.session()
        gate = Div(text="", visible=False, name="abort_gate", tags=[session.nonce])
        button = Button(
            label="ABORT: trip the interlock and ramp the table to rest", button_type="danger", width=440
        )
        button.js_on_event("button_click", CustomJS(args={"gate": gate}, code=_SIGN_ABORT))

        def requested(attr, old, new) -> None:
            if len(new) == 3:
                self.abort.submit(session, new[1], new[2])

        gate.on_change("tags", requested)
        return button


_READOUT = (
    "status",
    "progress",
    "updates",
    "error_rms",
    "nrmse_d",
    "nrmse_a",
    "delay_ms",
    "envelope",
    "safety",
    "link",
    "abort",
)
# where each readout stands (column x in [0, 1], row y from the top) on the readout's canvas: text on
# a canvas is redrawn without a re-layout of the page, which a changed Div costs at every update
_PLACES = {
    "status": (0.0, 0),
    "progress": (0.0, 1),
    "updates": (0.5, 1),
    "error_rms": (0.0, 2),
    "nrmse_d": (0.25, 2),
    "nrmse_a": (0.5, 2),
    "delay_ms": (0.75, 2),
    "envelope": (0.0, 3),
    "safety": (0.0, 4),
    "link": (0.0, 5),
    "abort": (0.0, 6),
}

_SIGN_ABORT = """
const m = /[#&]abort=([0-9a-f]{64})/.exec(window.location.hash);
if (!m) { gate.tags = [gate.tags[0], 0, 'no key']; return; }
const seq = (window.__stst_abort_seq = (window.__stst_abort_seq || 0) + 1);
const key = new Uint8Array(m[1].match(/../g).map(h => parseInt(h, 16)));
const text = new TextEncoder().encode('ABORT|' + gate.tags[0] + '|' + seq);
crypto.subtle.importKey('raw', key, {name: 'HMAC', hash: 'SHA-256'}, false, ['sign'])
  .then(k => crypto.subtle.sign('HMAC', k, text))
  .then(sig => {
    const hex = Array.from(new Uint8Array(sig), b => b.toString(16).padStart(2, '0')).join('');
    gate.tags = [gate.tags[0], seq, hex];
  });
"""


def _readout_data(texts: dict[str, str]) -> dict[str, list]:
    keys = [k for k in _READOUT if k in texts]
    tripped = texts.get("status", "").startswith("INTERLOCK TRIPPED")
    return {
        "key": keys,
        "x": [_PLACES[k][0] for k in keys],
        "y": [-_PLACES[k][1] for k in keys],
        "text": [texts[k] for k in keys],
        "color": ["#cc0000" if k == "status" and tripped else "#000000" for k in keys],
        "style": ["bold" if k == "status" else "normal" for k in keys],
    }


def _readout_texts(n: dict, fs: float, updates: int, abort) -> dict[str, str]:
    """The page's numbers as text: each key of :data:`_READOUT` to its line."""
    trip = n["trip"]
    if trip is not None:
        status = f"INTERLOCK TRIPPED: {_describe_trip(trip)} ({n['status']})"
    else:
        status = f"status: {n['status']}"
    env = n["envelope"]
    pct = 100.0 * n["done"] / n["total"] if n["total"] else 0.0
    if n["status"] in ("aborted", "diverged"):  # as the run's summary: no tracking to quote
        nrmse = {k: f"— (run {n['status']})" for k in ("d", "a")}
    else:
        nrmse = {k: _fmt(n[f"nrmse_{k}_pct"], ".2f") for k in ("d", "a")}
    texts = {
        "status": status,
        "progress": f"progress: {pct:.1f} %, t = {n['samples'] / fs:.2f} s",
        "updates": f"page updates: {updates}",
        "error_rms": f"error RMS [mm]: {_fmt(n['error_rms_mm'], '.4f')}",
        "nrmse_d": f"NRMSE d [%]: {nrmse['d']}",
        "nrmse_a": f"NRMSE a [%]: {nrmse['a']}",
        "delay_ms": f"delay [ms]: {_fmt(n['delay_ms'], '.2f')}",
        "envelope": "envelope (peak / now of limit): "
        + (
            ", ".join(f"{k} {100 * v['peak']:.0f} % / {100 * v['now']:.0f} %" for k, v in env.items())
            or "no limits watched"
        ),
        "safety": f"interlock: {'TRIPPED' if trip else 'armed' if env else 'no envelope'}; "
        f"watchdog: {n.get('watchdog', 'n/a (offline run)')}",
        "link": f"link: {n.get('link', 'n/a (offline run)')}",
    }
    if abort is not None:
        texts["abort"] = abort.describe()
    return texts


def _describe_trip(trip: dict) -> str:
    """An interlock trip's line: a real-time run's ``description``, or an offline :class:`~stst.envelope.Trip`'s."""
    if "description" in trip:
        return str(trip["description"])
    from stst.envelope import Trip

    return Trip(**trip).describe()


def _readout_figure(readout):
    from bokeh.models import Range1d
    from bokeh.plotting import figure

    rows = max(p[1] for p in _PLACES.values()) + 1
    fig = figure(
        width=900,
        height=18 * rows + 10,
        x_range=Range1d(0.0, 1.0),
        y_range=Range1d(-rows + 0.5, 0.6),
        tools="",
        toolbar_location=None,
        min_border=2,
        name="readout_figure",
    )
    fig.axis.visible = False
    fig.grid.visible = False
    fig.outline_line_color = None
    fig.text(
        "x",
        "y",
        text="text",
        source=readout,
        text_color="color",
        text_font_style="style",
        text_font_size="10pt",
        text_baseline="middle",
    )
    return fig


def _plots(signals, delays, envelope, names: list[str]):
    """The grid of time plots, the tracking phase plot and the envelope bars."""
    from bokeh.models import Range1d, Span
    from bokeh.plotting import figure

    def plot(title: str, y: str, x: str = "t [s]", **kw):
        return figure(
            title=title,
            height=210,
            width=440,
            x_axis_label=x,
            y_axis_label=y,
            tools="",
            toolbar_location=None,
            **kw,
        )

    disp = plot("Table displacement", "mm")
    disp.line("t", "r_d", source=signals, legend_label="target", color="#777777")
    disp.line("t", "y_d", source=signals, legend_label="measured", color="#1f77b4")
    acc = plot("Table acceleration", "m/s²")
    acc.line("t", "r_a", source=signals, legend_label="target", color="#777777")
    acc.line("t", "y_a", source=signals, legend_label="measured", color="#d62728")
    err = plot("Tracking error (measured − target) and its running RMS", "mm")
    err.line("t", "e_d", source=signals, legend_label="error", color="#9467bd")
    err.line("t", "rms", source=signals, legend_label="running RMS", color="#000000", line_width=2)
    force = plot("Interface force (fed back)", "N")
    force.line("t", "force", source=signals, color="#2ca02c")
    delay = plot(
        f"Delay estimate (cross-correlation, {DELAY_WINDOW_S:g} s window, every {DELAY_EVERY_S:g} s)", "ms"
    )
    delay.line("t", "delay", source=delays, color="#ff7f0e")
    delay.scatter("t", "delay", source=delays, color="#ff7f0e", size=3)
    phase = plot("Tracking: measured against target", "measured [mm]", x="target [mm]")
    phase.line("r_d", "y_d", source=signals, color="#1f77b4")
    bars = plot(
        "Envelope: fraction of each limit (peak, now)",
        "",
        x="",
        y_range=names or ["none"],
        x_range=Range1d(0.0, 1.2),
    )
    bars.hbar(y="name", right="peak", height=0.6, source=envelope, color="#ffbb78")
    bars.hbar(y="name", right="now", height=0.3, source=envelope, color="#d62728")
    bars.add_layout(Span(location=1.0, dimension="height", line_color="black", line_dash="dashed"))
    for fig in (disp, acc, err):
        fig.legend.location = "top_left"
        fig.legend.label_text_font_size = "8pt"
    return [[disp, acc], [err, phase], [force, delay], [bars, None]]
