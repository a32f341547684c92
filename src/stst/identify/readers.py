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

__all__ = ["TABLE_COLUMNS", "HISTORY_COLUMNS", "read_history_csv"]

TABLE_COLUMNS = ("frequency_hz", "amplitude_ratio", "delay_ms")
_SINE_CSV_COLUMNS = (*TABLE_COLUMNS, "amplitude_sigma", "delay_sigma_ms")
HISTORY_COLUMNS = ("time_s", "command", "response")


def _read_csv(path: str | Path, required: tuple[str, ...]) -> pd.DataFrame:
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


def _csv_column(frame: pd.DataFrame, name: str, path: Path) -> np.ndarray:
    """A CSV column as floats (empty cells NaN); text that is not a number is refused."""
    values = pd.to_numeric(frame[name], errors="coerce").to_numpy(float)
    bad = np.flatnonzero(np.isnan(values) & frame[name].notna().to_numpy())
    if bad.size:
        k = int(bad[0])
        raise ParameterError(
            name, "numbers", Described(f"{frame[name].iloc[k]!r} in data row {k + 1} of {path.name}")
        )
    return values


def _refuse_nan_rows(name: str, values: np.ndarray, path: Path) -> np.ndarray:
    """Refuse a column that must be complete, naming every row (from 1, below the header) with NaN."""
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
    frame = _read_csv(path, HISTORY_COLUMNS)
    path = Path(path)
    columns = {}
    for name in ("time_s", "command", "response", "command_velocity", "command_acceleration"):
        if name in frame:
            columns[name] = _refuse_nan_rows(name, _csv_column(frame, name, path), path)
    out = {"time_s": check_finite_array("time_s", columns.pop("time_s"), min_size=2)}
    for name, values in columns.items():
        out[name] = length_to_si(check_finite_array(name, values), units)
    return out
