"""The calibration data: sine-test tables, the controller they were recorded under, design data.

Examples
--------
>>> from stst.control import TABLE1_GAINS
>>> SineExperiment(TABLE1_GAINS, SineTestData([2.0, 4.0], [0.99, np.nan], [0.0075, 0.005])).controller
'tvc'
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stst.control import PIDGains, TVCGains
from stst.errors import Described, ParameterError, check_finite_array, check_positive
from stst.identify.readers import (
    SINE_CSV_COLUMNS,
    TABLE_COLUMNS,
    csv_column,
    read_checked_csv,
    refuse_nan_rows,
)

__all__ = ["SineTestData", "SineExperiment", "SlowPoleDatum"]


@dataclass(frozen=True)
class SineTestData:
    """Steady-state sine-test results under one controller.

    Parameters
    ----------
    frequency_hz : array_like
        Test frequencies [Hz], > 0.
    amplitude_ratio : array_like
        max|y|/max|r| (NaN where not measured).
    delay_s : array_like
        Delay of y behind r [s] (NaN where not measured).
    amplitude_sigma : array_like or float, optional
        Standard deviation of the amplitude ratio (default 0.01).
    delay_sigma_s : array_like or float, optional
        Standard deviation of the delay [s] (default 1 ms).

    Examples
    --------
    >>> d = SineTestData([2.0], [0.9], [np.nan])
    >>> d.amplitude_sigma.tolist(), d.delay_sigma_s.tolist()
    ([0.01], [0.001])
    """

    frequency_hz: np.ndarray
    amplitude_ratio: np.ndarray
    delay_s: np.ndarray
    amplitude_sigma: np.ndarray = field(default=0.01)
    delay_sigma_s: np.ndarray = field(default=0.001)

    def __post_init__(self) -> None:
        f = check_finite_array("frequency_hz", self.frequency_hz, ndim=1)
        if np.any(f <= 0):
            raise ParameterError("frequency_hz", "frequencies > 0", Described(f"min {f.min():g}"))
        n = f.size
        arrays = {"frequency_hz": f}
        for name in ("amplitude_ratio", "delay_s"):
            a = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if a.size != n:
                raise ParameterError(name, f"{n} values like frequency_hz", Described(f"{a.size}"))
            if np.any(np.isinf(a)):
                raise ParameterError(name, "finite values or NaN (missing)", Described("Inf"))
            arrays[name] = a
        for name in ("amplitude_sigma", "delay_sigma_s"):
            s = np.broadcast_to(np.asarray(getattr(self, name), dtype=float), (n,)).copy()
            if not np.all(np.isfinite(s)) or np.any(s <= 0):
                raise ParameterError(name, "finite standard deviations > 0", Described(f"{s}"))
            arrays[name] = s
        if np.all(np.isnan(arrays["amplitude_ratio"])) and np.all(np.isnan(arrays["delay_s"])):
            raise ParameterError("data", "at least one amplitude ratio or delay", Described("all NaN"))
        for name, value in arrays.items():
            object.__setattr__(self, name, value)

    @classmethod
    def from_csv(cls, path: str | Path) -> SineTestData:
        """Read columns ``frequency_hz, amplitude_ratio, delay_ms`` (+ optional sigmas).

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        SineTestData

        Examples
        --------
        >>> import tempfile, os
        >>> p = os.path.join(tempfile.mkdtemp(), "sine.csv")
        >>> _ = open(p, "w").write("frequency_hz,amplitude_ratio,delay_ms\\n2,0.9,48\\n")
        >>> SineTestData.from_csv(p).delay_s.tolist()
        [0.048]
        """
        path = Path(path)
        frame = read_checked_csv(path, TABLE_COLUMNS)
        column = {name: csv_column(frame, name, path) for name in frame.columns if name in SINE_CSV_COLUMNS}
        for name in ("frequency_hz", "amplitude_sigma", "delay_sigma_ms"):
            if name in column:
                refuse_nan_rows(name, column[name], path)
        return cls(
            column["frequency_hz"],
            column["amplitude_ratio"],
            column["delay_ms"] / 1e3,
            column["amplitude_sigma"] if "amplitude_sigma" in column else 0.01,
            column["delay_sigma_ms"] / 1e3 if "delay_sigma_ms" in column else 1e-3,
        )


@dataclass(frozen=True)
class SineExperiment:
    """Sine-test data and the controller gains they were recorded with.

    Parameters
    ----------
    gains : PIDGains or TVCGains
    data : SineTestData

    Examples
    --------
    >>> from stst.control import TABLE1_GAINS
    >>> SineExperiment(TABLE1_GAINS, SineTestData([2.0], [np.nan], [0.0075])).controller
    'tvc'
    """

    gains: PIDGains | TVCGains
    data: SineTestData

    def __post_init__(self) -> None:
        if not isinstance(self.gains, PIDGains | TVCGains):
            raise ParameterError("gains", "a PIDGains or TVCGains", self.gains)

    @property
    def controller(self) -> str:
        """``'pid'`` or ``'tvc'``.

        Examples
        --------
        >>> from stst.control import PAPER_PID_GAINS
        >>> SineExperiment(PAPER_PID_GAINS, SineTestData([1.0], [1.0], [0.0])).controller
        'pid'
        """
        return "pid" if isinstance(self.gains, PIDGains) else "tvc"


@dataclass(frozen=True)
class SlowPoleDatum:
    """A design datum: the feedforward zero −Kdr/Kvr of ``gains`` sits on the slow real pole.

    The paper designs the TVC feedforward so (§3.2); with Kar = 0 the zero is at
    −Kdr/Kvr, so the plant must put the slow real root of the TVC cubic there.

    Parameters
    ----------
    gains : TVCGains
        Gains whose feedforward was designed by pole cancellation (Kvr > 0, Kar = 0).
    sigma_rad_s : float, optional
        Standard deviation of the pole location [rad/s] (default 0.5).

    Examples
    --------
    >>> from stst.control import TABLE1_GAINS
    >>> round(SlowPoleDatum(TABLE1_GAINS).pole_rad_s, 2)
    -25.32
    """

    gains: TVCGains
    sigma_rad_s: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.gains, TVCGains) or self.gains.kvr <= 0 or self.gains.kar != 0:
            raise ParameterError("gains", "TVCGains with Kvr > 0 and Kar = 0", self.gains)
        object.__setattr__(self, "sigma_rad_s", check_positive("sigma_rad_s", self.sigma_rad_s))

    @property
    def pole_rad_s(self) -> float:
        """The pole −Kdr/Kvr [rad/s].

        Examples
        --------
        >>> from stst.control import TVCGains
        >>> SlowPoleDatum(TVCGains(1, 0, 0, 1, 0.5, 0)).pole_rad_s
        -2.0
        """
        return -self.gains.kdr / self.gains.kvr
