"""Crash-safe logs of a real-time run: every signal streamed to an HDF5 file in SWMR mode.

Both processes of a real-time test (the client integrating the numerical
substructure, the server running the virtual shaking table) log every signal
with a :class:`RunLog`. Rows are buffered in memory and written in chunks at
least every ``flush_s`` seconds (0.5 s by default), so that after either
process is killed, even by SIGKILL, the log up to its last flush can be read
with :func:`read_log`, with h5py and with pandas, and says that the run did not
finish. :meth:`LoggedRun.to_result` turns a log into a :class:`stst.results.Result`
that is saved and plotted like any other run.

Why HDF5 with SWMR is crash-safe
--------------------------------
In single-writer/multiple-reader (SWMR) mode the writer orders its metadata
writes so that a reader opening the file *at any instant* sees a consistent
file: every dataset extent it reads covers data already written. A writer
killed by SIGKILL is, for a reader, a writer that stopped at such an instant,
and the operating system still writes out what the process had handed to it,
so the log reads as it stood at its last flush (tested by killing writers
during their flushes). Between flushes the writer does not touch the file at
all: the rows wait in a numpy buffer. Power loss is not covered (the writer
does not ``fsync``).

What SWMR refuses: no attribute, group or dataset can be created once SWMR
writing has started. Everything the end of the run writes is therefore created
with the file: a ``finished`` flag, a fixed-length ``status`` and a resizable
byte dataset for the summary's JSON. A killed writer also leaves the file's
"open for writing" flag set: HDF5 then refuses a plain ``h5py.File(path)``
(with a hint about ``h5clear``), but opens it for SWMR reading,
``h5py.File(path, "r", swmr=True)``, which is how :func:`read_log` reads every
log, finished, killed or still being written. A log that its writer closed
opens both ways. For tools without SWMR reading (MATLAB, HDFView), save the
converted run, ``read_log(path).to_result().save_hdf5(copy)``; the log itself is
never modified after its writer is gone.

File layout (:data:`FORMAT`, version :data:`FORMAT_VERSION`)
--------------------------------------------------------------
``/`` attributes
    ``format`` (``'stst.runlog'``), ``format_version``, ``stst_version``,
    ``role`` (``'client'`` or ``'server'``), ``late_reply_policy`` (if given),
    ``config_json`` (a configuration mapping) or ``config_text`` (the text of
    a configuration file), ``flush_s`` [s] and ``created_utc`` (ISO 8601).
``/signals/<group>``
    One compound dataset per signal group, a float64 field per column in row
    order, one element per row: ``pandas.DataFrame(f["signals/step"][()])``
    has the named columns. Chunked and resizable along the rows; attributes
    ``dt`` [s], ``t0`` [s] (row k is at t0 + k·dt) and ``units`` (one string
    per column). Its length is the number of valid rows: the writer resizes it
    to exactly the rows written, nothing is over-allocated.
``/run/status``
    Fixed-length bytes (:data:`STATUS_BYTES`): ``b'running'`` until
    :meth:`RunLog.close` writes the final status.
``/run/summary_json``
    uint8, resizable: the UTF-8 JSON of the summary given to
    :meth:`RunLog.close`, empty until then
    (``json.loads(f["run/summary_json"][()].tobytes())``).
``/run/finished``
    uint8 scalar, 0 until :meth:`RunLog.close` sets it to 1, after the status
    and summary have been flushed: 1 means the status and summary are complete.

:func:`read_log` reports a log without ``finished`` (killed, or still being
written) with the status ``'incomplete'``, a status of this module only: the
loops of :mod:`stst` end with ``'ok'``, ``'aborted'`` or ``'diverged'``
(:func:`stst.envelope.run_status`), and a log closed with any status keeps it
(``'error'`` when an exception ended the ``with`` block, ``'client lost'`` and
the like where the real-time protocol gives up).

The file format is HDF5 1.10 (:data:`LIBVER`), the oldest that supports SWMR,
rather than ``libver='latest'``: the newest object versions of the installed
HDF5 (2.0) need not be readable by the HDF5 1.10–1.14 libraries that other
tools bundle.

Protocol counters and anything else known only at the end of the run go into
the summary given to :meth:`RunLog.close` (``{"counters": receiver.counts}``).

Cost, measured on a 2-core Xeon virtual machine with HDF5 2.0: an append of one
row takes 1.4–2 µs in a tight loop (2–3.5 µs for a row given as a list); a
flush of 500 rows of 10 columns plus 1024 rows of 2 (a resize and one write of
each group's compound dataset, then one file flush) takes 0.3–0.4 ms (median).
One dataset per column made the flush 3–5 times slower; a 2-D float dataset
per group was about 1.5 times faster than the compound one, but leaves the
column names to an attribute.

Examples
--------
>>> import tempfile, pathlib
>>> folder = tempfile.TemporaryDirectory()
>>> path = pathlib.Path(folder.name) / "client.h5"
>>> groups = {"step": LogGroup(dt=0.001, columns={"d": "m", "f": "N"})}
>>> with RunLog(path, groups, role="client") as log:
...     log.append("step", [[0.0, 1.0], [0.001, 2.0]])
>>> run = read_log(path)
>>> run.finished, run.status, run.groups["step"]["f"].tolist()
(True, 'ok', [1.0, 2.0])
>>> folder.cleanup()
"""

from __future__ import annotations

import datetime
import json
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stst.errors import Described, ParameterError, check_choice, check_positive
from stst.results import Result, SignalGroup, json_default

__all__ = [
    "LogGroup",
    "RunLog",
    "LoggedRun",
    "read_log",
    "FORMAT",
    "FORMAT_VERSION",
    "LIBVER",
    "ROLES",
    "STATUS_BYTES",
    "INCOMPLETE",
]

#: The ``format`` attribute of every run log.
FORMAT = "stst.runlog"
#: The layout version, the ``format_version`` attribute.
FORMAT_VERSION = 1
#: HDF5 format bounds: 1.10, the first with SWMR, so that HDF5 1.10 and later read the log.
LIBVER = ("v110", "v110")
#: The two sides of a real-time test.
ROLES = ("client", "server")
#: Length of the fixed-length ``/run/status`` dataset [bytes of UTF-8].
STATUS_BYTES = 64
#: Status of a log whose writer did not close it (killed, or still writing).
INCOMPLETE = "incomplete"
#: Status of a log being written, until :meth:`RunLog.close`.
_RUNNING = "running"
#: Summary keys that :meth:`LoggedRun.to_result` fills in itself.
_RESERVED = ("finished", "role", "late_reply_policy")
#: Target size of one chunk of a signal dataset [bytes].
_CHUNK_BYTES = 131072


@dataclass(frozen=True)
class LogGroup:
    """One group of logged signals: a row every ``dt`` seconds, one column per signal.

    Parameters
    ----------
    dt : float
        Time between rows [s] (the integration step Δt, or 1/fs of a sampled group).
    columns : mapping of str to str
        Column name → unit, in the order of a row's values. Names are valid
        identifiers (they become MATLAB struct fields); ``'time'`` is taken by
        the time t0 + k·dt, which is not logged.
    t0 : float
        Time of the first row [s].

    Examples
    --------
    >>> LogGroup(dt=0.01, columns={"d": "m", "v": "m/s"}).columns
    {'d': 'm', 'v': 'm/s'}
    >>> LogGroup(dt=0.01, columns={"time": "s"})
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: columns: expected identifiers other than 'time' (the time t0 + k·dt is implicit), got 'time'
    """

    dt: float
    columns: Mapping[str, str]
    t0: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", check_positive("dt", self.dt))
        try:
            t0 = float(self.t0)
        except (TypeError, ValueError):
            t0 = np.nan
        if not np.isfinite(t0) or isinstance(self.t0, bool):
            raise ParameterError("t0", "a finite time [s]", self.t0)
        object.__setattr__(self, "t0", t0)
        if not isinstance(self.columns, Mapping) or not self.columns:
            raise ParameterError("columns", "a non-empty mapping of column name to unit", self.columns)
        for name, unit in self.columns.items():
            if not isinstance(name, str) or not name.isidentifier() or name == "time":
                expected = "identifiers other than 'time' (the time t0 + k·dt is implicit)"
                raise ParameterError("columns", expected, name)
            if not isinstance(unit, str):
                raise ParameterError(f"columns[{name!r}]", "a unit (str)", unit)
        object.__setattr__(self, "columns", dict(self.columns))


class _Buffer:
    """The rows of one group waiting for the next flush, and its dataset."""

    def __init__(self, name: str, spec: LogGroup, capacity: int, dataset: Any):
        self.name = name
        self.columns = tuple(spec.columns)
        self.data = np.empty((capacity, len(self.columns)))
        self.records = self.data.view(dataset.dtype).reshape(capacity)
        self.filled = 0
        self.written = 0
        self.dataset = dataset

    def rows(self, rows: Any) -> np.ndarray:
        """``rows`` as a (n, columns) array of real numbers, NaN and Inf included."""
        try:
            block = np.asarray(rows)
        except ValueError:  # ragged nested sequences
            raise ParameterError(f"rows of {self.name!r}", "rows of equal length", rows) from None
        if block.dtype.kind not in "biuf":
            raise ParameterError(f"rows of {self.name!r}", "real numbers", Described(f"dtype {block.dtype}"))
        if block.ndim == 1:
            block = block[np.newaxis]
        if block.ndim != 2 or block.shape[1] != len(self.columns):
            values = f"{len(self.columns)} value{'s' * (len(self.columns) != 1)}"
            expected = f"one row or rows of {values} ({', '.join(self.columns)})"
            raise ParameterError(f"rows of {self.name!r}", expected, Described(f"shape {np.shape(rows)}"))
        return block

    def take(self, block: np.ndarray, start: int) -> int:
        """Copy rows of ``block`` from ``start`` on into the buffer, as many as fit; return how many."""
        count = min(self.data.shape[0] - self.filled, block.shape[0] - start)
        self.data[self.filled : self.filled + count] = block[start : start + count]
        self.filled += count
        return count

    @property
    def full(self) -> bool:
        return self.filled == self.data.shape[0]

    def write(self) -> bool:
        """Extend the dataset by the buffered rows and write them in one call; False if none."""
        import h5py

        count = self.filled
        if count == 0:
            return False
        dataset = self.dataset.id
        dataset.set_extent((self.written + count,))
        space = dataset.get_space()
        space.select_hyperslab((self.written,), (count,))
        dataset.write(h5py.h5s.create_simple((count,)), space, self.records[:count])
        self.written += count
        self.filled = 0
        return True


def _path_error(expected: str, path: Path, why: str) -> ParameterError:
    """A :class:`ParameterError` about ``path`` that shows the path in full, however long."""
    given = f"'{path}' ({why})"
    err = ParameterError("path", expected, Described(given))
    err.args = (f"path: expected {expected}, got {given}",)
    return err


def _create_file(path: Path, overwrite: bool):
    """Create ``path`` (and its folder) for writing; a clear :class:`ParameterError` if impossible."""
    import h5py

    expected = "a writable path of a new file (or overwrite=True)"
    folder = next(parent for parent in path.parents if parent.exists())
    if not folder.is_dir():
        raise _path_error(expected, path, f"'{folder}' is not a folder")
    flags = os.O_WRONLY | os.O_CREAT | (0 if overwrite else os.O_EXCL)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        os.close(os.open(path, flags, 0o666))
    except OSError as err:
        why = "exists" if isinstance(err, FileExistsError) and path.exists() else err.strerror
        raise _path_error(expected, path, why or type(err).__name__) from None
    try:
        return h5py.File(path, "w", libver=LIBVER)
    except OSError as err:
        path.unlink(missing_ok=True)  # no empty file left that looks like a log
        raise _path_error(expected, path, str(err)) from None


def _text(name: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ParameterError(name, "a non-empty string", value)
    return value


def _json(name: str, value: Any) -> str:
    try:
        return json.dumps(value, default=json_default)
    except (TypeError, ValueError) as err:
        raise ParameterError(name, "JSON-serialisable values", Described(str(err))) from None


class RunLog:
    """Stream the signals of one side of a real-time run to a crash-safe HDF5 log.

    The file is created at once with everything the run will write (the layout
    is in the module's description) and then switched to SWMR mode: from then
    on it can be read while it grows, and read after the writer is killed.
    :meth:`append` buffers rows; the buffers are written and the file flushed
    when one of them is full or when ``flush_s`` has passed since the last
    flush, checked at every append, so a stalled writer flushes at its next
    append (or call :meth:`flush`). Rows still buffered when the process dies
    are lost; values are logged as given, NaN and Inf included, so that a
    diverging run shows in its log.

    Used as a context manager, the log is closed when the block ends: with
    status ``'ok'`` if the block completed (unless :meth:`close` was called in
    it), with status ``'error'`` and the exception's message in the summary
    (``summary['error']``) if an exception escaped it; the exception propagates.

    Parameters
    ----------
    path : str or pathlib.Path
        The log file; its folder is created if missing.
    groups : mapping of str to LogGroup
        Group name (a valid identifier: ``'step'``, ``'sample'``) → its rate and columns.
    role : {'client', 'server'}
        Which side of the real-time test writes the log.
    config : str or mapping, optional
        The run's configuration: the text of its configuration file, or a
        JSON-serialisable mapping.
    late_reply_policy : str, optional
        What the side does when a reply comes late (as the protocol names it).
    flush_s : float
        Longest time between flushes while rows are appended [s] (default 0.5).
    buffer_rows : int
        Rows buffered per group before a flush is forced (default 4096).
    overwrite : bool
        Replace an existing file; by default an existing file is refused, so
        that no earlier run's log is lost.

    Raises
    ------
    stst.errors.ParameterError
        For a bad group, role, configuration or setting, or a path that cannot
        be created (the reason shown).

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> folder = tempfile.TemporaryDirectory()
    >>> path = pathlib.Path(folder.name) / "server.h5"
    >>> groups = {"step": LogGroup(0.002, {"d": "m"}), "sample": LogGroup(0.0005, {"a": "m/s^2", "u": "V"})}
    >>> log = RunLog(path, groups, role="server", config={"dt": 0.002}, late_reply_policy="hold")
    >>> log.append("step", [0.1])
    >>> log.append("sample", np.zeros((4, 2)))
    >>> log.rows
    {'step': 1, 'sample': 4}
    >>> log.append("step", [0.1, 0.2])
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: rows of 'step': expected one row or rows of 1 value (d), got shape (2,)
    >>> log.close("aborted", {"abort": {"limit": "stroke"}})
    >>> read_log(path).summary
    {'abort': {'limit': 'stroke'}}
    >>> folder.cleanup()
    """

    def __init__(
        self,
        path: str | Path,
        groups: Mapping[str, LogGroup],
        *,
        role: str,
        config: str | Mapping[str, Any] | None = None,
        late_reply_policy: str | None = None,
        flush_s: float = 0.5,
        buffer_rows: int = 4096,
        overwrite: bool = False,
    ):
        from stst import __version__

        if not isinstance(groups, Mapping) or not groups:
            raise ParameterError("groups", "a non-empty mapping of group name to LogGroup", groups)
        for name, spec in groups.items():
            if not isinstance(name, str) or not name.isidentifier():
                raise ParameterError("groups", "group names that are valid identifiers", name)
            if not isinstance(spec, LogGroup):
                raise ParameterError(f"groups[{name!r}]", "a LogGroup", spec)
        check_choice("role", role, ROLES)
        attrs: dict[str, Any] = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "stst_version": __version__,
            "role": role,
        }
        if late_reply_policy is not None:
            attrs["late_reply_policy"] = _text("late_reply_policy", late_reply_policy)
        if isinstance(config, str):
            attrs["config_text"] = config
        elif isinstance(config, Mapping):
            attrs["config_json"] = _json("config", dict(config))
        elif config is not None:
            raise ParameterError("config", "the configuration's text or a mapping", config)
        self.flush_s = check_positive("flush_s", flush_s)
        attrs["flush_s"] = self.flush_s
        if isinstance(buffer_rows, bool) or not isinstance(buffer_rows, int | np.integer) or buffer_rows < 1:
            raise ParameterError("buffer_rows", "an integer >= 1", buffer_rows)
        attrs["created_utc"] = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")

        self.path = Path(path)
        self._file = _create_file(self.path, overwrite)
        try:
            self._file.attrs.update(attrs)
            signals = self._file.create_group("signals", track_order=True)
            self._buffers = {}
            for name, spec in groups.items():
                dtype = np.dtype([(column, "<f8") for column in spec.columns])
                chunk = max(16, _CHUNK_BYTES // dtype.itemsize)
                dataset = signals.create_dataset(name, (0,), dtype, maxshape=(None,), chunks=(chunk,))
                dataset.attrs.update({"dt": spec.dt, "t0": spec.t0, "units": list(spec.columns.values())})
                self._buffers[name] = _Buffer(name, spec, int(buffer_rows), dataset)
            run = self._file.create_group("run")
            self._status = run.create_dataset("status", data=np.bytes_(_RUNNING), dtype=f"S{STATUS_BYTES}")
            self._summary = run.create_dataset(
                "summary_json", (0,), np.uint8, maxshape=(None,), chunks=(4096,)
            )
            self._finished = run.create_dataset("finished", data=np.uint8(0))
            self._file.swmr_mode = True
        except BaseException:
            self._file.close()
            raise
        self._closed_with: str | None = None
        self._flushed_at = time.monotonic()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has been called."""
        return self._closed_with is not None

    @property
    def rows(self) -> dict[str, int]:
        """Rows appended per group so far, those still buffered included."""
        return {name: b.written + b.filled for name, b in self._buffers.items()}

    def _check_open(self) -> None:
        if self._closed_with is not None:
            raise ParameterError(
                "log", "an open run log", Described(f"closed with status {self._closed_with!r}")
            )

    def append(self, group: str, rows: Any) -> None:
        """Buffer one row (1-D) or several rows (2-D, one per line) of ``group``; flush when due.

        Parameters
        ----------
        group : str
            One of the log's groups.
        rows : array_like
            A row of the group's columns, in order, or an (n, columns) array.
            Non-finite values are logged as they are.

        Examples
        --------
        >>> import tempfile, pathlib, numpy as np
        >>> folder = tempfile.TemporaryDirectory()
        >>> log = RunLog(pathlib.Path(folder.name) / "a.h5", {"step": LogGroup(0.01, {"x": "m"})}, role="client")
        >>> log.append("step", [np.nan])
        >>> log.append("steps", [1.0])
        Traceback (most recent call last):
        ...
        stst.errors.ParameterError: group: expected one of 'step', got 'steps'
        >>> log.close()
        >>> folder.cleanup()
        """
        self._check_open()
        try:
            buffer = self._buffers[group]
        except KeyError:
            raise ParameterError("group", "one of " + ", ".join(map(repr, self._buffers)), group) from None
        block = buffer.rows(rows)
        done = buffer.take(block, 0)
        while buffer.full:
            self.flush()
            done += buffer.take(block, done)
        if time.monotonic() - self._flushed_at >= self.flush_s:
            self.flush()

    def flush(self) -> None:
        """Write every buffered row and flush the file, so that readers and a crash see them.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> folder = tempfile.TemporaryDirectory()
        >>> path = pathlib.Path(folder.name) / "a.h5"
        >>> log = RunLog(path, {"step": LogGroup(0.01, {"x": "m"})}, role="client")
        >>> log.append("step", [1.0])
        >>> log.flush()
        >>> len(read_log(path).groups["step"])
        1
        >>> log.close()
        >>> folder.cleanup()
        """
        self._check_open()
        written = [buffer.write() for buffer in self._buffers.values()]
        if any(written):
            self._file.flush()
        self._flushed_at = time.monotonic()

    def close(self, status: str = "ok", summary: Mapping[str, Any] | None = None) -> None:
        """Write the remaining rows, the final status and summary, mark the run finished, close.

        Parameters
        ----------
        status : str
            How the run ended: ``'ok'``, ``'aborted'``, ``'diverged'``,
            ``'error'``, ``'client lost'``, …; at most :data:`STATUS_BYTES`
            bytes, neither ``'running'`` nor ``'incomplete'``.
        summary : mapping, optional
            JSON-serialisable scalars of the run: the trip of an aborted run,
            the protocol's counters, … A ``'status'`` key, as in
            :func:`stst.envelope.run_status`, must equal ``status``.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> folder = tempfile.TemporaryDirectory()
        >>> path = pathlib.Path(folder.name) / "a.h5"
        >>> log = RunLog(path, {"step": LogGroup(0.01, {"x": "m"})}, role="server")
        >>> log.close("client lost", {"frames": 120, "late_replies": 3})
        >>> run = read_log(path)
        >>> run.status, run.summary["late_replies"]
        ('client lost', 3)
        >>> folder.cleanup()
        """
        self._check_open()
        _text("status", status)
        if status in (_RUNNING, INCOMPLETE) or len(status.encode()) > STATUS_BYTES:
            expected = (
                f"a final status of at most {STATUS_BYTES} bytes other than {_RUNNING!r} and {INCOMPLETE!r}"
            )
            raise ParameterError("status", expected, status)
        summary = dict(summary or {})
        if summary.get("status", status) != status:
            raise ParameterError("summary['status']", f"{status!r} like status", summary["status"])
        summary.pop("status", None)
        for key in _RESERVED:
            if key in summary:
                raise ParameterError("summary", f"keys other than {', '.join(map(repr, _RESERVED))}", key)
        text = np.frombuffer(_json("summary", summary).encode(), np.uint8)
        try:
            self.flush()
            self._summary.resize((text.size,))
            self._summary[:] = text
            self._status[()] = np.bytes_(status.encode())
            self._file.flush()
            self._finished[()] = 1
        finally:
            self._closed_with = status
            self._file.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if not self.closed:
            if exc is None:
                self.close("ok")
            else:
                self.close("error", {"error": f"{exc_type.__name__}: {exc}"})
        return False


@dataclass(frozen=True)
class LoggedRun:
    """A run log as read back: the signals as DataFrames, their units and rates, how the run ended.

    Parameters
    ----------
    groups : dict of str to pandas.DataFrame
        Group → its rows, a column per signal, indexed by time ``'time [s]'``
        (t0 + k·dt); the rows up to the last flush of a log still being
        written or killed.
    units : dict of str to dict of str to str
        Group → column → unit.
    dt : dict of str to float
        Group → time between rows [s].
    t0 : dict of str to float
        Group → time of the first row [s].
    role : {'client', 'server'}
    config : dict or str or None
        The configuration as logged: a mapping, the text of a file, or None.
    late_reply_policy : str or None
    finished : bool
        Whether the writer closed the log.
    status : str
        The status given to :meth:`RunLog.close`, or :data:`INCOMPLETE`.
    summary : dict
        The summary given to :meth:`RunLog.close` (empty if not finished).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = tempfile.TemporaryDirectory()
    >>> path = pathlib.Path(folder.name) / "a.h5"
    >>> with RunLog(path, {"step": LogGroup(0.5, {"x": "m"})}, role="client", config="dt = 0.5") as log:
    ...     log.append("step", [[1.0], [2.0]])
    >>> run = read_log(path)
    >>> run.groups["step"].index.tolist(), run.config
    ([0.0, 0.5], 'dt = 0.5')
    >>> result = run.to_result()
    >>> result["step"].dt, result["step"].units, result.summary["status"]
    (0.5, {'x': 'm'}, 'ok')
    >>> folder.cleanup()
    """

    groups: dict[str, Any]
    units: dict[str, dict[str, str]]
    dt: dict[str, float]
    t0: dict[str, float]
    role: str
    config: dict[str, Any] | str | None
    late_reply_policy: str | None
    finished: bool
    status: str
    summary: dict[str, Any]

    def to_result(self) -> Result:
        """The run as a :class:`stst.results.Result`, to save and plot like any run.

        Each group becomes a :class:`~stst.results.SignalGroup` with its dt, t0
        and units. The configuration is the logged mapping, or ``{'text': …}``
        for a file's text; the summary is the logged one with ``status``
        (:data:`INCOMPLETE` for a killed log), ``finished``, ``role`` and
        ``late_reply_policy`` added.

        Returns
        -------
        stst.results.Result

        Examples
        --------
        >>> import tempfile, pathlib
        >>> folder = tempfile.TemporaryDirectory()
        >>> path = pathlib.Path(folder.name) / "a.h5"
        >>> log = RunLog(path, {"step": LogGroup(0.01, {"f": "N"})}, role="server")
        >>> log.append("step", [3.0])
        >>> log.flush()
        >>> summary = read_log(path).to_result().summary
        >>> summary["status"], summary["finished"], summary["role"]
        ('incomplete', False, 'server')
        >>> log.close()
        >>> folder.cleanup()
        """
        groups = {
            name: SignalGroup(
                name,
                self.dt[name],
                {column: (frame[column].to_numpy(), self.units[name][column]) for column in frame.columns},
                self.t0[name],
            )
            for name, frame in self.groups.items()
        }
        if isinstance(self.config, str):
            config = {"text": self.config}
        else:
            config = dict(self.config or {})
        summary = {
            **self.summary,
            "status": self.status,
            "finished": self.finished,
            "role": self.role,
            "late_reply_policy": self.late_reply_policy,
        }
        return Result(groups, config=config, summary=summary)


def read_log(path: str | Path) -> LoggedRun:
    """Read a run log written by :class:`RunLog`: finished, killed, or still being written.

    The file is opened for SWMR reading, which HDF5 allows on a log whose
    writer is still running or was killed; the file is not modified.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    LoggedRun

    Raises
    ------
    stst.errors.ParameterError
        If the file is missing or is not a run log.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = tempfile.TemporaryDirectory()
    >>> path = pathlib.Path(folder.name) / "a.h5"
    >>> log = RunLog(path, {"step": LogGroup(0.01, {"x": "m"})}, role="client")
    >>> log.append("step", [[1.0], [2.0]])
    >>> log.flush()
    >>> run = read_log(path)  # while the log is still open
    >>> run.finished, run.status, len(run.groups["step"])
    (False, 'incomplete', 2)
    >>> log.close()
    >>> read_log(pathlib.Path(folder.name) / "missing.h5")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: path: expected a run log (stst.runlog), got '...missing.h5' (no such file)
    >>> folder.cleanup()
    """
    import h5py
    import pandas as pd

    path = Path(path)
    expected = f"a run log ({FORMAT})"
    if not path.is_file():
        raise _path_error(expected, path, "no such file")
    try:
        handle = h5py.File(path, "r", swmr=True)
    except OSError as err:
        raise _path_error(expected, path, str(err)) from None
    with handle as f:
        if f.attrs.get("format") != FORMAT:
            raise _path_error(expected, path, "not a run log")
        groups, units, dt, t0 = {}, {}, {}, {}
        for name, dataset in f["signals"].items():
            records = dataset[()]
            dt[name], t0[name] = float(dataset.attrs["dt"]), float(dataset.attrs["t0"])
            units[name] = dict(zip(records.dtype.names, dataset.attrs["units"].tolist(), strict=True))
            time_s = pd.Index(t0[name] + np.arange(records.size) * dt[name], name="time [s]")
            groups[name] = pd.DataFrame(records, index=time_s)
        if "config_json" in f.attrs:
            config = json.loads(f.attrs["config_json"])
        else:
            config = f.attrs.get("config_text")
        finished = bool(f["run/finished"][()])
        summary = json.loads(f["run/summary_json"][()].tobytes()) if finished else {}
        return LoggedRun(
            groups=groups,
            units=units,
            dt=dt,
            t0=t0,
            role=str(f.attrs["role"]),
            config=config,
            late_reply_policy=f.attrs.get("late_reply_policy"),
            finished=finished,
            status=f["run/status"][()].decode() if finished else INCOMPLETE,
            summary=summary,
        )
