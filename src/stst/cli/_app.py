"""The typer application that every ``stst`` sub-command registers on, and what they share.

Help is plain text (``rich_markup_mode=None``): Rich markup would swallow the
units in brackets (``[s]``, ``[mm]``, ``[m/s²]``) of the option help.

Examples
--------
>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> check_output_folder("out", folder / "new") == folder / "new"
True
>>> (folder / "f.txt").write_text("x")
1
>>> try:
...     check_output_folder("out", folder / "f.txt")
... except ParameterError as err:
...     print(err)  # doctest: +ELLIPSIS
out: expected a writable folder, got '...f.txt' (is a file)
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator
from functools import wraps
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console

from stst.errors import Described, ParameterError

AllowBuilderPath = Annotated[
    bool,
    typer.Option(
        "--allow-builder-path",
        help="Run a [structure] builder (Python that runs when the config loads) from outside the "
        "config's folder; without it only a builder beside the config, or below it, runs.",
    ),
]
"""The ``--allow-builder-path`` option of every command that loads a test configuration."""

AllowReadableKey = Annotated[
    bool,
    typer.Option(
        "--allow-readable-key",
        help="Use a --key-file that group or others may read (with a warning); without it such a key is refused.",
    ),
]
"""The ``--allow-readable-key`` option of the commands that load the shared key."""

PLAIN_WIDTH = 160
"""Width of console output that does not go to a terminal (so tables do not wrap mid-word)."""

app = typer.Typer(
    name="stst",
    help="Shaking table substructure testing: explicit CDM, TVCM-VPF control, TLD specimens.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"max_content_width": 120},
)


def stdout_console() -> Console:
    """A console on stdout; :data:`PLAIN_WIDTH` wide when stdout is not a terminal."""
    console = Console()
    return console if console.is_terminal else Console(width=PLAIN_WIDTH)


def stderr_console() -> Console:
    """A console on stderr; :data:`PLAIN_WIDTH` wide when stderr is not a terminal."""
    console = Console(stderr=True)
    return console if console.is_terminal else Console(stderr=True, width=PLAIN_WIDTH)


def stderr_is_terminal() -> bool:
    """Whether stderr is a terminal (progress bars are drawn only then)."""
    return Console(stderr=True).is_terminal


@contextlib.contextmanager
def collect_warnings() -> Iterator[list[warnings.WarningMessage]]:
    """Record every Python warning raised in the block instead of printing it.

    Print them afterwards with :func:`print_warnings`, so that none cuts through a
    progress bar.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield caught


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def warning_messages(caught: list[warnings.WarningMessage]) -> list[str]:
    """The distinct warnings of ``caught``, in the order first raised.

    Messages that differ only in their numbers (the same model warning from
    several runs) count as one: the first is kept and the others counted.

    Examples
    --------
    >>> with collect_warnings() as caught:
    ...     for height in (0.0121, 0.012, 0.0121):
    ...         warnings.warn(f"wave {height} m exceeds 0.3 x depth")
    ...     warnings.warn("shallow tank")
    >>> warning_messages(caught)
    ['wave 0.0121 m exceeds 0.3 x depth (and 1 more like it)', 'shallow tank']
    """
    groups: dict[str, list[str]] = {}
    for w in caught:
        message = str(w.message)
        similar = groups.setdefault(_NUMBER.sub("#", message), [])
        if message not in similar:
            similar.append(message)
    return [
        first if not others else f"{first} (and {len(others)} more like it)"
        for first, *others in groups.values()
    ]


def print_warnings(caught: list[warnings.WarningMessage]) -> None:
    """Print each distinct warning of ``caught`` once on stderr as ``warning: <message>``."""
    for message in warning_messages(caught):
        typer.secho(f"warning: {message}", err=True, fg=typer.colors.YELLOW)


class OutputPathError(ParameterError):
    """An output path that cannot be written; the path is shown in full, however long.

    Examples
    --------
    >>> str(OutputPathError("out", "a writable folder", "/x" * 60, "is a file")).endswith("(is a file)")
    True
    """

    def __init__(self, name: str, expected: str, path: Path | str, why: str):
        given = f"'{path}' ({why})"
        super().__init__(name, expected, Described(given))
        self.args = (f"{name}: expected {expected}, got {given}",)


def _probe(folder: Path) -> None:
    """Create and remove a file in ``folder``; raises :class:`OSError` if it cannot be written."""
    handle, name = tempfile.mkstemp(prefix=".stst-probe-", dir=folder)
    os.close(handle)
    os.unlink(name)


def _why(err: OSError) -> str:
    if err.errno == errno.EROFS:
        return "read-only file system"
    if err.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    return err.strerror or type(err).__name__


def _nearest_existing(name: str, shown: Path, start: Path, expected: str) -> Path:
    """``start`` or its nearest existing parent, which must be a folder."""
    for parent in (start, *start.parents):
        if parent.exists():
            if not parent.is_dir():
                raise OutputPathError(name, expected, shown, f"parent '{parent}' is a file")
            return parent
    return Path.cwd()  # pragma: no cover (a relative path below a missing cwd)


def _check_writable(name: str, path: Path, folder: Path, expected: str) -> None:
    try:
        _probe(folder)
    except OSError as err:
        where = "" if folder == path else f" in '{folder}'"
        raise OutputPathError(name, expected, path, f"{_why(err)}{where}") from None


def check_output_folder(name: str, path: str | Path) -> Path:
    """Refuse an output folder that could not be written, before any run starts.

    The folder may not exist yet (it will be created): then its nearest existing
    parent must be a folder that a file can be created in. Writability is tested
    by creating and removing a probe file, which catches read-only mounts and
    missing permissions alike.

    Parameters
    ----------
    name : str
        Option name used in the message (``"out"``).
    path : str or pathlib.Path
        The folder the command will write to.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    stst.errors.ParameterError
        ``"<name>: expected a writable folder, got '<path>' (is a file)"`` and the like.
    """
    path = Path(path)
    expected = "a writable folder"
    if path.exists() and not path.is_dir():
        raise OutputPathError(name, expected, path, "is a file")
    _check_writable(name, path, _nearest_existing(name, path, path, expected), expected)
    return path


def check_output_file(name: str, path: str | Path) -> Path:
    """Refuse an output file that could not be written, before any run starts.

    The file is written atomically (a temporary file beside it, then renamed),
    so its folder, or the nearest existing parent of a folder still to be
    created, must be writable; a probe file is created and removed there.

    Parameters
    ----------
    name : str
        Option name used in the message (``"png"``).
    path : str or pathlib.Path
        The file the command will write.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    stst.errors.ParameterError
        ``"<name>: expected a writable file path, got '<path>' (is a folder)"`` and the like.
    """
    path = Path(path)
    expected = "a writable file path"
    if path.is_dir():
        raise OutputPathError(name, expected, path, "is a folder")
    if path.exists() and not path.is_file():
        raise OutputPathError(name, expected, path, "not a regular file")
    _check_writable(name, path, _nearest_existing(name, path, path.parent, expected), expected)
    return path


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def print_json(data: Any) -> None:
    """Print ``data`` as one JSON object on stdout (numpy values converted)."""
    sys.stdout.write(json.dumps(_jsonable(data), indent=2) + "\n")


def user_errors(func: Callable[..., Any]) -> Callable[..., Any]:
    """Turn a :class:`~stst.errors.ParameterError` or a missing file into a one-line error, exit 2."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except (ParameterError, FileNotFoundError) as err:
            typer.secho(f"error: {err}", err=True, fg=typer.colors.RED)
            raise typer.Exit(code=2) from None

    return wrapper


def _show_version(value: bool) -> None:
    if value:
        from stst import __version__

        typer.echo(f"stst {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_show_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Shaking table substructure testing: explicit CDM, TVCM-VPF control, TLD specimens."""


def save_result(result, folder: Path, stem: str, formats: tuple[str, ...]) -> list[Path]:
    """Write ``result`` to ``folder`` as ``<stem>.h5`` / ``<stem>_<group>.csv`` / ``<stem>.mat`` (atomically).

    Parameters
    ----------
    result : stst.results.Result
    folder : pathlib.Path
    stem : str
    formats : tuple of str
        Some of ``'h5'``, ``'csv'``, ``'mat'`` (:data:`stst.cli.run.FORMATS`).

    Returns
    -------
    list of pathlib.Path
        The files written.

    Examples
    --------
    >>> import numpy as np, tempfile
    >>> from stst.results import Result, SignalGroup
    >>> r = Result({"fast": SignalGroup("fast", 0.1, {"x": (np.zeros(3), "m")})})
    >>> [p.name for p in save_result(r, Path(tempfile.mkdtemp()), "demo", ("h5", "csv"))]
    ['demo.h5', 'demo_fast.csv']
    """
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for fmt in formats:
        if fmt == "h5":
            result.save_hdf5(folder / f"{stem}.h5")
            written.append(folder / f"{stem}.h5")
        elif fmt == "csv":
            written.extend(result.save_csv(folder, stem))
        else:
            result.save_mat(folder / f"{stem}.mat")
            written.append(folder / f"{stem}.mat")
    return written
