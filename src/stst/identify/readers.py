"""CSV readers of calibration data: the sine-test table and command/response histories.

The helpers here (used by :meth:`stst.identify.SineTestData.from_csv` and
:func:`read_history_csv`) refuse a missing file, a file without a header row or
without the required columns, and cells that are not numbers, naming the file,
the column and the data row (from 1, below the header).

Examples
--------
>>> import tempfile, os
>>> p = os.path.join(tempfile.mkdtemp(), "h.csv")
>>> _ = open(p, "w").write("time_s,command,response\\n0,1,0\\n0.5,2,1\\n")
>>> read_history_csv(p, units="m")["response"].tolist()
[0.0, 1.0]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from stst.errors import Described, ParameterError, check_choice, check_finite_array
from stst.units import LENGTH_UNITS, length_to_si

__all__ = [
    "TABLE_COLUMNS",
    "SINE_CSV_COLUMNS",
    "HISTORY_COLUMNS",
    "read_checked_csv",
    "csv_column",
    "refuse_nan_rows",
    "read_history_csv",
]

TABLE_COLUMNS = ("frequency_hz", "amplitude_ratio", "delay_ms")
SINE_CSV_COLUMNS = (*TABLE_COLUMNS, "amplitude_sigma", "delay_sigma_ms")
"""The columns a sine-test CSV may have: :data:`TABLE_COLUMNS` (required) and the optional sigmas."""
HISTORY_COLUMNS = ("time_s", "command", "response")


def read_checked_csv(path: str | Path, required: tuple[str, ...]) -> pd.DataFrame:
    """Read a CSV file with a header row, refusing a missing file, missing columns or no data rows.

    Parameters
    ----------
    path : str or Path
    required : tuple of str
        The columns the file must have (others are kept).

    Returns
    -------
    pandas.DataFrame
        The file's rows, column names stripped of surrounding spaces; the
        cells are not yet checked (see :func:`csv_column`).

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    ParameterError
        For a file that is not CSV, lacks a required column or has no rows.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "h.csv")
    >>> _ = open(p, "w").write("time_s, command\\n0, 1\\n")
    >>> read_checked_csv(p, ("time_s", "command")).columns.tolist()
    ['time_s', 'command']
    >>> read_checked_csv(p, HISTORY_COLUMNS)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: file: expected columns time_s, command, response, got h.csv without column(s) response (has time_s, command)
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        frame = pd.read_csv(path, skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise ParameterError("file", "a CSV file with a header row", Described(f"{path}: {err}")) from None
    frame.columns = [str(c).strip() for c in frame.columns]
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise ParameterError(
            "file",
            "columns " + ", ".join(required),
            Described(f"{path.name} without column(s) {', '.join(missing)} (has {', '.join(frame.columns)})"),
        )
    if len(frame) == 0:
        raise ParameterError("file", "at least one data row", Described(f"{path.name}: no rows"))
    return frame


def csv_column(frame: pd.DataFrame, name: str, path: Path) -> np.ndarray:
    """A CSV column as floats (empty cells NaN); text that is not a number is refused.

    Parameters
    ----------
    frame : pandas.DataFrame
        As read by :func:`read_checked_csv`.
    name : str
        The column.
    path : Path
        The file it was read from (named in the message).

    Returns
    -------
    numpy.ndarray
        The column's values, NaN where a cell is empty.

    Raises
    ------
    ParameterError
        Naming the first cell that is not a number and its data row (from 1,
        below the header).

    Examples
    --------
    >>> import pandas as pd
    >>> from pathlib import Path
    >>> frame = pd.DataFrame({"delay_ms": ["48", None, "x"]})
    >>> csv_column(frame.iloc[:2], "delay_ms", Path("sine.csv")).tolist()
    [48.0, nan]
    >>> csv_column(frame, "delay_ms", Path("sine.csv"))
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: delay_ms: expected numbers, got 'x' in data row 3 of sine.csv
    """
    values = pd.to_numeric(frame[name], errors="coerce").to_numpy(float)
    bad = np.flatnonzero(np.isnan(values) & frame[name].notna().to_numpy())
    if bad.size:
        k = int(bad[0])
        raise ParameterError(
            name, "numbers", Described(f"{frame[name].iloc[k]!r} in data row {k + 1} of {path.name}")
        )
    return values


def refuse_nan_rows(name: str, values: np.ndarray, path: Path) -> np.ndarray:
    """Refuse a column that must be complete, naming every row (from 1, below the header) with NaN.

    Parameters
    ----------
    name : str
        The column (named in the message).
    values : numpy.ndarray
        Its values (:func:`csv_column`).
    path : Path
        The file it was read from (named in the message).

    Returns
    -------
    numpy.ndarray
        ``values`` itself, when every value is finite.

    Raises
    ------
    ParameterError
        Naming the rows with NaN or Inf (the first ten, then how many more).

    Examples
    --------
    >>> import numpy as np
    >>> from pathlib import Path
    >>> refuse_nan_rows("time_s", np.array([0.0, 0.5]), Path("h.csv")).tolist()
    [0.0, 0.5]
    >>> refuse_nan_rows("time_s", np.array([0.0, np.nan, np.inf]), Path("h.csv"))
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: time_s: expected a finite value in every row, got NaN or Inf in data rows 2, 3 of h.csv
    """
    bad = np.flatnonzero(~np.isfinite(values)) + 1
    if bad.size:
        shown = ", ".join(str(k) for k in bad[:10]) + (f" and {bad.size - 10} more" if bad.size > 10 else "")
        rows = "row" if bad.size == 1 else "rows"
        raise ParameterError(
            name,
            "a finite value in every row",
            Described(f"NaN or Inf in data {rows} {shown} of {path.name}"),
        )
    return values


def read_history_csv(path: str | Path, units: str = "mm") -> dict[str, np.ndarray]:
    """Read ``time_s, command, response`` (+ optional target derivatives) and convert to SI.

    Parameters
    ----------
    path : str or Path
    units : {'mm', 'm'}
        Length unit of the command/response columns (per second and per
        second² for the derivative columns).

    Returns
    -------
    dict
        ``time_s``, ``command``, ``response`` and, when present,
        ``command_velocity``, ``command_acceleration`` (SI).

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "h.csv")
    >>> _ = open(p, "w").write("time_s,command,response\\n0,1,0\\n0.5,2,1\\n")
    >>> read_history_csv(p)["command"].tolist()
    [0.001, 0.002]
    """
    check_choice("units", units, LENGTH_UNITS)
    frame = read_checked_csv(path, HISTORY_COLUMNS)
    path = Path(path)
    columns = {}
    for name in ("time_s", "command", "response", "command_velocity", "command_acceleration"):
        if name in frame:
            columns[name] = refuse_nan_rows(name, csv_column(frame, name, path), path)
    out = {"time_s": check_finite_array("time_s", columns.pop("time_s"), min_size=2)}
    for name, values in columns.items():
        out[name] = length_to_si(check_finite_array(name, values), units)
    return out
