"""The paper's sine tests (Table 2, Figure 7) and the calibration of its virtual table.

Test protocol (ours; the paper gives only the amplitude and frequencies): a
2 mm sine r = A sin(2πft) starting at t = 0 with analytic targets
ṙ = Aω cos ωt, r̈ = −Aω² sin ωt, run for :data:`SETTLE_S` + :data:`WINDOW_S` +
the delay margin. The metrics (:mod:`stst.metrics`) use the window
[SETTLE_S, SETTLE_S + WINDOW_S) = [2 s, 6 s), an integer number of periods at
every test frequency, after the start-up transient has decayed; the
cross-correlation delay searches ±min(0.25 s, 0.45/f) using the samples around
the window.

Calibration of the paper's table (:func:`calibrate_paper_table`), at
fs = 2048 Hz with the loop as simulated. Fitted jointly: Kv, ω0, ξ0 of the
plant and the PID gain Kp (Ki = Kd = 0: the data cannot separate them). Data:

* the TVCM-VPF column of Table 2 (Table 1 gains, unchanged): amplitude
  deviation dev → amplitude ratio 1 + dev/100 (|ratio − 1| = dev/100; the VPF
  loop amplifies slightly over 0.5–4 Hz), σ = 0.5 %; correlation c → phase
  delay arccos(c)/ω (for a steady sine Pearson(r, y) = cos φ), σ = 3 ms;
* the TVCM-VPF delay 7.53 ms at 2 Hz (Figure 7), σ = 0.5 ms;
* the feedforward design rule of §3.2: Table 1's zero −Kdr/Kvr = −25.3 rad/s
  sits on the slow real pole of the TVC loop, σ = 0.5 rad/s;
* the PID delay 48.41 ms at 2 Hz, σ = 1 ms — the only datum on Kp;
* a tuning assumption: the paper's PID loop has a gain margin of at least
  :data:`PID_MIN_GAIN_MARGIN` = 2 (6 dB, the textbook minimum), one-sided.
  Without it the TVC data leave ξ0 free enough (0.020 ± 0.032) that the best
  fit makes the P loop with the fitted Kp *unstable* (2ξ0ω0 < Kv Kp, gain
  margin 0.86), although the paper ran it. The datum is active: the fit sits
  at a gain margin of 2.0, which pins ξ0ω0 ≈ Kv Kp.

The plant is thus pinned by the TVC data (Kv by the low-frequency loop gain:
slow pole and delays; ω0, ξ0 by the 4 Hz amplitude and the margin), and Kp by
the PID 2 Hz delay on that plant.

The PID amplitude and correlation columns of Table 2 are *predictions*
(:attr:`stst.identify.Calibration.predictions`, converted like the TVC column:
ratio 1 − dev/100, delay arccos(c)/ω, σ = 0.5 % and 3 ms). Reason: Eq. 10 with
Table 1's gains cannot match the PID column and the TVC column together; a fit
to the PID column (the previous preset, Kv = 34.22 (mm/s)/V, ω0 = 102.2 rad/s,
ξ0 = 0.107, Kp = 0.592 V/mm) makes TVCM-VPF amplify 27 % at 4 Hz and 2.7× at
7.8 Hz, against the paper's ≤ 0.83 %. The TVC loop is what the substructure
tests run on, so its column wins.

Examples
--------
>>> rows = run_sine_tests(frequencies_hz=(2.0,), controllers=("tvcm-vpf",))
>>> rows[0].controller, rows[0].frequency_hz
('tvcm-vpf', 2.0)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from stst import metrics
from stst.control import (
    PAPER_PID_GAINS,
    TABLE1_GAINS,
    PIDController,
    TVCController,
    discrete_closed_loop,
    sine_response,
)
from stst.errors import check_choice, check_finite_array, check_positive
from stst.identify import (
    Calibration,
    SineExperiment,
    SineTestData,
    SlowPoleDatum,
    calibrate_sine,
    sine_residuals,
)
from stst.table import PAPER_FS_HZ, PAPER_PLANT, PlantParameters, ShakingTable, paper_table
from stst.tracking import track

__all__ = [
    "TABLE2_FREQUENCIES_HZ",
    "SINE_AMPLITUDE_M",
    "SETTLE_S",
    "WINDOW_S",
    "CONTROLLERS",
    "PAPER_TABLE2",
    "PAPER_DELAY_2HZ_MS",
    "PID_MIN_GAIN_MARGIN",
    "SineTestRow",
    "run_sine_tests",
    "paper_sine_experiments",
    "paper_tvc_column",
    "paper_pid_column",
    "calibrate_paper_table",
]

TABLE2_FREQUENCIES_HZ = (0.5, 1.0, 2.0, 4.0)
SINE_AMPLITUDE_M = 0.002
SETTLE_S = 2.0
WINDOW_S = 4.0
CONTROLLERS = ("pid", "tvcm-vpf")

PID_MIN_GAIN_MARGIN = 2.0
"""Gain margin the paper's (unpublished) PID tuning is assumed to have at least (6 dB)."""

PAPER_DELAY_2HZ_MS = {"pid": 48.41, "tvcm-vpf": 7.53}
"""Delays at 2 Hz read from Figure 7 (paper §4.3)."""

_PAPER_VALUES = {  # frequency: (dev PID, dev VPF, corr PID, corr VPF), Table 2
    0.5: (0.44, 0.37, 99.34, 99.98),
    1.0: (0.73, 0.55, 98.95, 99.84),
    2.0: (11.4, 0.53, 83.81, 99.36),
    4.0: (33.7, 0.83, 65.32, 99.21),
}

PAPER_TABLE2 = [
    {
        "frequency_hz": f,
        "controller": c,
        "amplitude_deviation_pct": vals[i],
        "correlation_pct": vals[i + 2],
        "delay_ms": PAPER_DELAY_2HZ_MS[c] if f == 2.0 else None,
    }
    for f, vals in _PAPER_VALUES.items()
    for i, c in enumerate(CONTROLLERS)
]
"""The paper's Table 2 (and the 2 Hz delays) in the keys of :class:`SineTestRow`."""


@dataclass(frozen=True)
class SineTestRow:
    """Metrics of one simulated sine test.

    Attributes
    ----------
    frequency_hz : float
    controller : {'pid', 'tvcm-vpf'}
    amplitude_deviation_pct, correlation_pct : float
        Over the metrics window.
    delay_ms : float
        Cross-correlation delay.
    phase_delay_ms : float
        Delay from the fitted phase at the known frequency.
    amplitude_ratio : float
        Fitted response amplitude / reference amplitude.
    model_amplitude_ratio, model_delay_ms : float
        The same from the frequency response of the sampled loop (python-control).
    status : {'ok', 'aborted', 'diverged'}
        How the run ended (the table's interlock); the simulated metrics are
        None unless ``'ok'``.

    Examples
    --------
    >>> SineTestRow(2.0, "pid", 1.0, 99.0, 5.0, 5.0, 0.99, 0.99, 5.0).table2_dict()["delay_ms"]
    5.0
    """

    frequency_hz: float
    controller: str
    amplitude_deviation_pct: float | None
    correlation_pct: float | None
    delay_ms: float | None
    phase_delay_ms: float | None
    amplitude_ratio: float | None
    model_amplitude_ratio: float
    model_delay_ms: float
    status: str = "ok"

    def table2_dict(self) -> dict:
        """The keys of Table 2: frequency, controller, deviation, correlation, delay.

        Returns
        -------
        dict

        Examples
        --------
        >>> list(SineTestRow(2.0, "pid", 1.0, 99.0, 5.0, 5.0, 0.99, 0.99, 5.0).table2_dict())
        ['frequency_hz', 'controller', 'amplitude_deviation_pct', 'correlation_pct', 'delay_ms', 'status']
        """
        d = asdict(self)
        keys = (
            "frequency_hz",
            "controller",
            "amplitude_deviation_pct",
            "correlation_pct",
            "delay_ms",
            "status",
        )
        return {k: d[k] for k in keys}


def _controller(name: str, fs: float, pid_gains, tvc_gains):
    if name == "pid":
        return PIDController(pid_gains, fs)
    return TVCController(tvc_gains, fs)


def run_sine_tests(
    *,
    table: ShakingTable | None = None,
    pid_gains=PAPER_PID_GAINS,
    tvc_gains=TABLE1_GAINS,
    frequencies_hz=TABLE2_FREQUENCIES_HZ,
    controllers=CONTROLLERS,
    amplitude_m: float = SINE_AMPLITUDE_M,
    allow_unstable: bool = False,
) -> list[SineTestRow]:
    """Run the sine tests and compute their metrics.

    Parameters
    ----------
    table : ShakingTable, optional
        Default :func:`stst.table.paper_table`.
    pid_gains : PIDGains, optional
        Default :data:`stst.control.PAPER_PID_GAINS`.
    tvc_gains : TVCGains, optional
        Default :data:`stst.control.TABLE1_GAINS`.
    frequencies_hz : sequence of float, optional
        Default (0.5, 1, 2, 4) Hz.
    controllers : sequence of {'pid', 'tvcm-vpf'}, optional
    amplitude_m : float, optional
        Sine amplitude [m] (default 2 mm).
    allow_unstable : bool, optional
        Run loops the analysis calls unstable.

    Returns
    -------
    list of SineTestRow
        Ordered by frequency, then controller.

    Examples
    --------
    >>> row = run_sine_tests(frequencies_hz=(4.0,), controllers=("pid",))[0]
    >>> row.amplitude_deviation_pct > 20
    True
    """
    table = paper_table() if table is None else table
    freqs = check_finite_array("frequencies_hz", frequencies_hz, ndim=1)
    amplitude = check_positive("amplitude_m", amplitude_m)
    for c in controllers:
        check_choice("controllers", c, CONTROLLERS)
    fs = table.fs
    rows = []
    for f in freqs.tolist():
        check_positive("frequencies_hz", f)
        margin_s = min(0.25, 0.45 / f)
        lmax = int(round(margin_s * fs))
        start, stop = int(round(SETTLE_S * fs)), int(round((SETTLE_S + WINDOW_S) * fs))
        n = stop + lmax
        omega = 2.0 * math.pi * f
        t = np.arange(n) / fs
        d = amplitude * np.sin(omega * t)
        v = amplitude * omega * np.cos(omega * t)
        a = -(omega**2) * d
        for name in controllers:
            ctrl = _controller(name, fs, pid_gains, tvc_gains)
            res = track(table, ctrl, d, v, a, allow_unstable=allow_unstable)
            ratio, model_delay = sine_response(discrete_closed_loop(table, ctrl), [f])
            status = res.summary["status"]
            if status != "ok":  # the interlock stopped it: no metrics to quote
                none = dict.fromkeys(
                    (
                        "amplitude_deviation_pct",
                        "correlation_pct",
                        "delay_ms",
                        "phase_delay_ms",
                        "amplitude_ratio",
                    )
                )
                rows.append(
                    SineTestRow(
                        f,
                        name,
                        **none,
                        model_amplitude_ratio=float(ratio[0]),
                        model_delay_ms=1e3 * float(model_delay[0]),
                        status=status,
                    )
                )
                continue
            r_win, y_win = d[start:stop], res.d[start:stop]
            amp_fit, _ = metrics.sine_fit(y_win, fs, f)
            rows.append(
                SineTestRow(
                    frequency_hz=f,
                    controller=name,
                    amplitude_deviation_pct=metrics.amplitude_deviation(r_win, y_win),
                    correlation_pct=metrics.correlation(r_win, y_win),
                    delay_ms=1e3
                    * metrics.delay(d[start - lmax : n], res.d[start - lmax : n], fs, max_delay_s=margin_s),
                    phase_delay_ms=1e3 * metrics.phase_delay(r_win, y_win, fs, f),
                    amplitude_ratio=amp_fit / amplitude,
                    model_amplitude_ratio=float(ratio[0]),
                    model_delay_ms=1e3 * float(model_delay[0]),
                )
            )
    return rows


def _column(controller: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = np.array(TABLE2_FREQUENCIES_HZ)
    i = CONTROLLERS.index(controller)
    dev = np.array([_PAPER_VALUES[k][i] for k in TABLE2_FREQUENCIES_HZ])
    corr = np.array([_PAPER_VALUES[k][i + 2] for k in TABLE2_FREQUENCIES_HZ]) / 100.0
    return f, dev, np.arccos(corr) / (2.0 * np.pi * f)


def paper_tvc_column() -> SineTestData:
    """The TVCM-VPF column of Table 2 as sine-test data (fitted; module docstring).

    Returns
    -------
    SineTestData
        Ratio 1 + dev/100 (σ 0.5 %), delay arccos(c)/ω (σ 3 ms).

    Examples
    --------
    >>> d = paper_tvc_column()
    >>> round(float(d.amplitude_ratio[3]), 4), round(float(d.delay_s[3]) * 1e3, 2)
    (1.0083, 5.0)
    """
    f, dev, delay = _column("tvcm-vpf")
    return SineTestData(f, 1.0 + dev / 100.0, delay, amplitude_sigma=0.005, delay_sigma_s=0.003)


def paper_pid_column() -> SineTestData:
    """The PID column of Table 2 as sine-test data (a *prediction*; module docstring).

    Returns
    -------
    SineTestData
        Ratio 1 − dev/100 (σ 0.5 %), delay arccos(c)/ω (σ 3 ms).

    Examples
    --------
    >>> round(float(paper_pid_column().amplitude_ratio[3]), 3)
    0.663
    """
    f, dev, delay = _column("pid")
    return SineTestData(f, 1.0 - dev / 100.0, delay, amplitude_sigma=0.005, delay_sigma_s=0.003)


def paper_sine_experiments(pid_gains=PAPER_PID_GAINS, tvc_gains=TABLE1_GAINS) -> list[SineExperiment]:
    """The paper's fitted sine-test data as calibration input (see the module docstring).

    Parameters
    ----------
    pid_gains : PIDGains, optional
        PID gains to start from (Kp is fitted).
    tvc_gains : TVCGains, optional
        Table 1 gains.

    Returns
    -------
    list of SineExperiment
        TVCM-VPF: Table 2 column, 2 Hz delay (they pin the plant); PID: the 2 Hz
        delay (it pins Kp).

    Examples
    --------
    >>> [e.controller for e in paper_sine_experiments()]
    ['tvc', 'tvc', 'pid']
    """
    tvc_delay = SineTestData([2.0], [np.nan], [PAPER_DELAY_2HZ_MS["tvcm-vpf"] / 1e3], delay_sigma_s=5e-4)
    pid_delay = SineTestData([2.0], [np.nan], [PAPER_DELAY_2HZ_MS["pid"] / 1e3], delay_sigma_s=1e-3)
    return [
        SineExperiment(tvc_gains, paper_tvc_column()),
        SineExperiment(tvc_gains, tvc_delay),
        SineExperiment(pid_gains, pid_delay),
    ]


def calibrate_paper_table(
    initial_plant: PlantParameters = PAPER_PLANT, initial_pid_gains=PAPER_PID_GAINS
) -> Calibration:
    """Fit Kv, ω0, ξ0 to the TVCM-VPF data and Kp to the PID 2 Hz delay (module docstring).

    The stored preset (:data:`stst.table.PAPER_PLANT`,
    :data:`stst.control.PAPER_PID_GAINS`) is the result of this function.

    Parameters
    ----------
    initial_plant : PlantParameters, optional
        Start of the plant fit.
    initial_pid_gains : PIDGains, optional
        Start of the Kp fit (Ki, Kd, Tf are kept).

    Returns
    -------
    Calibration
        ``residuals``: the fitted data (TVC column, the two 2 Hz delays, slow
        pole, gain margin); ``predictions``: the PID column of Table 2.

    Examples
    --------
    >>> cal = calibrate_paper_table()
    >>> abs(cal.plant.kv - PAPER_PLANT.kv) / PAPER_PLANT.kv < 1e-3
    True
    >>> [r.quantity for r in cal.predictions][:2]
    ['amplitude_ratio', 'amplitude_ratio']
    """
    cal = calibrate_sine(
        paper_sine_experiments(initial_pid_gains),
        initial_plant,
        PAPER_FS_HZ,
        fit_pid_kp=True,
        slow_pole=SlowPoleDatum(TABLE1_GAINS),
        min_gain_margin=PID_MIN_GAIN_MARGIN,
    )
    predictions = sine_residuals(SineExperiment(cal.pid_gains, paper_pid_column()), cal.plant, PAPER_FS_HZ)
    return replace(cal, predictions=predictions)
