"""Calibration from sine-test tables: the fit, residuals of a given plant, synthetic tables.

Examples
--------
>>> from stst.control import PAPER_PID_GAINS
>>> d = synthetic_sine_data(PlantParameters(34.0, 125.0, 0.1), PAPER_PID_GAINS, 2048.0, [1.0, 2.0])
>>> d.frequency_hz.tolist()
[1.0, 2.0]
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from stst.control import (
    PIDGains,
    discrete_closed_loop,
    gain_margin,
    make_controller,
    sine_response,
)
from stst.control.design import slow_pole as design_slow_pole
from stst.errors import ParameterError, check_positive
from stst.identify.data import SineExperiment, SineTestData, SlowPoleDatum
from stst.identify.fitting import (
    PLANT_PARAMETERS,
    FitModel,
    calibration_from_fit,
    check_fit_names,
    check_residuals,
)
from stst.identify.result import Calibration, Residual
from stst.table import PlantParameters, ShakingTable

__all__ = ["calibrate_sine", "sine_residuals", "synthetic_sine_data"]

_LOG_MARGIN_SIGMA = 0.01
"""σ of the one-sided gain-margin datum, in log (1 %)."""


def _nan_row_report(experiments) -> tuple[list[dict], list[str]]:
    """Rows of the sine tables with NaN values, and one warning per table that has some."""
    rows: list[dict] = []
    messages: list[str] = []
    for i, e in enumerate(experiments):
        d = e.data
        found = []
        for k in range(d.frequency_hz.size):
            missing = [
                q
                for q, a in (("amplitude_ratio", d.amplitude_ratio), ("delay_ms", d.delay_s))
                if np.isnan(a[k])
            ]
            if missing:
                found.append(
                    {
                        "experiment": i + 1,
                        "controller": e.controller,
                        "row": k + 1,
                        "frequency_hz": float(d.frequency_hz[k]),
                        "missing": missing,
                        "fitted": len(missing) < 2,
                    }
                )
        if found:
            table = "sine table" if len(experiments) == 1 else f"sine table {i + 1} ({e.controller})"
            listed = ", ".join(
                f"row {r['row']} ({r['frequency_hz']:g} Hz: {', '.join(r['missing'])})" for r in found
            )
            empty = [str(r["row"]) for r in found if not r["fitted"]]
            text = f"NaN in {table} {listed}: those values were left out of the fit"
            if empty:
                text += f" (row {', '.join(empty)} gave no data at all)"
            messages.append(text)
            rows.extend(found)
    return rows, messages


def calibrate_sine(
    experiments,
    initial_plant: PlantParameters,
    fs: float,
    *,
    fit=PLANT_PARAMETERS,
    fit_pid_kp: bool = False,
    slow_pole: SlowPoleDatum | None = None,
    min_gain_margin: float | None = None,
) -> Calibration:
    """Fit the plant (and optionally a shared PID Kp) to sine-test tables.

    Parameters
    ----------
    experiments : sequence of SineExperiment
        Data with the controller each was recorded under.
    initial_plant : PlantParameters
        Start of the fit; parameters not in ``fit`` keep its values.
    fs : float
        Controller rate of the tests [Hz].
    fit : sequence of {'kv', 'omega0', 'xi0'}, optional
        Plant parameters to fit (default all three).
    fit_pid_kp : bool, optional
        Also fit Kp of the PID experiments (one Kp shared by all of them).
    slow_pole : SlowPoleDatum, optional
        A feedforward design datum (the paper's pole-cancelling feedforward).
    min_gain_margin : float, optional
        A one-sided tuning datum: the sampled loop of every PID experiment has a
        gain margin (:func:`stst.control.gain_margin`) of at least this, > 1.
        Its residual is log(min/margin)/0.01 while the margin is short, else 0.

    Returns
    -------
    Calibration

    Examples
    --------
    >>> from stst.control import PIDGains
    >>> truth = PlantParameters(30.0, 2 * np.pi * 15, 0.2)
    >>> data = synthetic_sine_data(truth, PIDGains(kp=0.5), 2048.0, [1.0, 2.0, 4.0, 8.0])
    >>> fit = calibrate_sine([SineExperiment(PIDGains(kp=0.4), data)], truth, 2048.0,
    ...                      fit=("kv",), fit_pid_kp=False)
    >>> round(fit.plant.kv, 2)    # Kv absorbs the wrong Kp: Kv·Kp is what the data pin
    37.5
    """
    experiments = list(experiments)
    if not experiments or not all(isinstance(e, SineExperiment) for e in experiments):
        raise ParameterError("experiments", "a non-empty list of SineExperiment", experiments)
    if not isinstance(initial_plant, PlantParameters):
        raise ParameterError("initial_plant", "a PlantParameters", initial_plant)
    fs = check_positive("fs", fs)
    ShakingTable(initial_plant, fs)  # validates fs against ω0
    names = check_fit_names(fit, fit_pid_kp, experiments)
    pid_kp = next((e.gains.kp for e in experiments if isinstance(e.gains, PIDGains)), None)
    model = FitModel(names, initial_plant, fs, pid_kp)
    if min_gain_margin is not None:
        min_gain_margin = check_positive("min_gain_margin", min_gain_margin)
        if min_gain_margin <= 1.0:
            raise ParameterError("min_gain_margin", "a gain margin > 1", min_gain_margin)
    pid_experiments = [e for e in experiments if isinstance(e.gains, PIDGains)]

    def margins(x):
        table = ShakingTable(model.plant(x), fs)
        return [gain_margin(table, make_controller(model.gains(x, e.gains), fs)) for e in pid_experiments]

    def margin_residuals(x):
        gm = np.array(margins(x))
        return np.maximum(np.log(min_gain_margin / gm), 0.0) / _LOG_MARGIN_SIGMA

    def predict(x):
        out = []
        for e in experiments:
            ratio, delay = sine_response(model.loop(x, e.gains), e.data.frequency_hz)
            out.append((ratio, delay))
        return out

    def residuals(x):
        parts = []
        for e, (ratio, delay) in zip(experiments, predict(x), strict=True):
            d = e.data
            ra = (ratio - d.amplitude_ratio) / d.amplitude_sigma
            rd = (delay - d.delay_s) / d.delay_sigma_s
            parts.append(ra[~np.isnan(d.amplitude_ratio)])  # masks of the data: a NaN model stays NaN
            parts.append(rd[~np.isnan(d.delay_s)])
        if slow_pole is not None:
            p = design_slow_pole(model.plant(x), slow_pole.gains)
            parts.append(np.array([(p - slow_pole.pole_rad_s) / slow_pole.sigma_rad_s]))
        if min_gain_margin is not None and pid_experiments:
            parts.append(margin_residuals(x))
        return np.concatenate(parts)

    # labels in the order of the residual vector (amplitudes, then delays, per experiment)
    labels = []
    for e in experiments:
        d = e.data
        for quantity, measured in (("amplitude_ratio", d.amplitude_ratio), ("delay_ms", d.delay_s)):
            labels.extend(
                f"{e.controller} {quantity} at {d.frequency_hz[k]:g} Hz"
                for k in np.flatnonzero(~np.isnan(measured))
            )
    if slow_pole is not None:
        labels.append("tvc slow_pole_rad_s")
    if min_gain_margin is not None:
        labels.extend("pid min_gain_margin" for _ in pid_experiments)
    nan_rows, nan_warnings = _nan_row_report(experiments)
    check_residuals(residuals(model.x0), labels, "at the start of the fit")
    sol = scipy.optimize.least_squares(residuals, model.x0, bounds=model.bounds, x_scale=1.0)
    check_residuals(sol.fun, labels, "at the solution")
    rows = []
    for e, (ratio, delay) in zip(experiments, predict(sol.x), strict=True):
        rows.extend(_residual_rows(e, ratio, delay))
    if slow_pole is not None:
        p = design_slow_pole(model.plant(sol.x), slow_pole.gains)
        rows.append(
            Residual(
                "tvc",
                math.nan,
                "slow_pole_rad_s",
                slow_pole.pole_rad_s,
                p,
                (p - slow_pole.pole_rad_s) / slow_pole.sigma_rad_s,
            )
        )
    if min_gain_margin is not None and pid_experiments:
        for gm, r in zip(margins(sol.x), margin_residuals(sol.x), strict=True):
            rows.append(Residual("pid", math.nan, "min_gain_margin", min_gain_margin, gm, float(r)))
    values = model.values(sol.x)
    return calibration_from_fit(model, sol, values, rows, labels, experiments, nan_rows, nan_warnings)


def _residual_rows(e: SineExperiment, ratio: np.ndarray, delay: np.ndarray) -> list[Residual]:
    d = e.data
    rows = []
    for quantity, measured, modelled, sigma, scale in (
        ("amplitude_ratio", d.amplitude_ratio, ratio, d.amplitude_sigma, 1.0),
        ("delay_ms", d.delay_s, delay, d.delay_sigma_s, 1e3),
    ):
        for k in range(d.frequency_hz.size):
            if np.isnan(measured[k]):
                continue
            rows.append(
                Residual(
                    e.controller,
                    float(d.frequency_hz[k]),
                    quantity,
                    float(measured[k] * scale),
                    float(modelled[k] * scale),
                    float((modelled[k] - measured[k]) / sigma[k]),
                )
            )
    return rows


def sine_residuals(experiment: SineExperiment, plant: PlantParameters, fs: float) -> list[Residual]:
    """Compare sine-test data with the sampled loop of a given plant (no fitting).

    Parameters
    ----------
    experiment : SineExperiment
        Data and the gains they were recorded with.
    plant : PlantParameters
    fs : float
        Controller rate [Hz].

    Returns
    -------
    list of Residual
        Amplitude ratios first, then delays [ms], skipping missing data.

    Examples
    --------
    >>> from stst.control import TABLE1_GAINS
    >>> truth = PlantParameters(34.0, 2 * np.pi * 20, 0.1)
    >>> e = SineExperiment(TABLE1_GAINS, synthetic_sine_data(truth, TABLE1_GAINS, 2048.0, [2.0]))
    >>> [abs(r.normalised) < 1e-9 for r in sine_residuals(e, truth, 2048.0)]
    [True, True]
    """
    if not isinstance(experiment, SineExperiment):
        raise ParameterError("experiment", "a SineExperiment", experiment)
    if not isinstance(plant, PlantParameters):
        raise ParameterError("plant", "a PlantParameters", plant)
    fs = check_positive("fs", fs)
    loop = discrete_closed_loop(ShakingTable(plant, fs), make_controller(experiment.gains, fs))
    ratio, delay = sine_response(loop, experiment.data.frequency_hz)
    return _residual_rows(experiment, ratio, delay)


def synthetic_sine_data(plant: PlantParameters, gains, fs: float, frequency_hz) -> SineTestData:
    """Sine-test data computed from a known plant (for tests and examples).

    Parameters
    ----------
    plant : PlantParameters
    gains : PIDGains or TVCGains
    fs : float
    frequency_hz : array_like

    Returns
    -------
    SineTestData

    Examples
    --------
    >>> from stst.control import TABLE1_GAINS
    >>> d = synthetic_sine_data(PlantParameters(34.0, 125.0, 0.1), TABLE1_GAINS, 2048.0, [0.01])
    >>> round(float(d.amplitude_ratio[0]), 4)
    1.0
    """
    loop = discrete_closed_loop(ShakingTable(plant, fs), make_controller(gains, fs))
    ratio, delay = sine_response(loop, frequency_hz)
    return SineTestData(np.asarray(frequency_hz, dtype=float), ratio, delay)
