"""Calibration of the table plant (Kv, ω0, ξ0) from sine tests or time histories.

Two kinds of data, each recorded under a known controller:

* a sine-test table: per frequency the amplitude ratio |y|/|r| and the delay of
  y behind r (either may be missing, NaN), with optional standard deviations;
  CSV columns ``frequency_hz, amplitude_ratio, delay_ms`` (+ optional
  ``amplitude_sigma, delay_sigma_ms``; defaults 0.01 and 1 ms);
* command/response time histories: CSV columns ``time_s, command, response``
  (+ optional ``command_velocity, command_acceleration``; otherwise the
  reference derivatives are taken with :func:`numpy.gradient`), in mm or m.

The model is the sampled closed loop as simulated
(:func:`stst.control.analysis.discrete_closed_loop`), so the calibrated plant is
the one the simulator needs. The fit is :func:`scipy.optimize.least_squares` on
residuals divided by their standard deviations, in log-parameters (Kv, ω0, ξ0
and optionally the PID gain Kp stay positive). The result reports every
residual, the parameters' standard errors (from the Jacobian) and, for each
parameter, the datum that carries most of the information on it.

The result also says what the data could *not* identify
(:func:`assess_identifiability`): a parameter that ended at a bound of the fit,
parameters that a singular or ill-conditioned Jacobian cannot separate, and
parameters whose relative standard error exceeds 100 %. Sine-table rows with
NaN (missing) values are listed in :attr:`Calibration.nan_rows` and in a warning.

Modules, one concern each (everything is imported from here):

* :mod:`.readers` — the CSV readers (:func:`read_history_csv`);
* :mod:`.data` — the data (:class:`SineTestData`, :class:`SineExperiment`,
  :class:`SlowPoleDatum`);
* :mod:`.identifiability` — :func:`assess_identifiability` and its thresholds;
* :mod:`.result` — :class:`Calibration` and :class:`Residual`;
* :mod:`.fitting` — the log-parameter model and the fit shared by both kinds of data;
* :mod:`.sine` — :func:`calibrate_sine`, :func:`sine_residuals`, :func:`synthetic_sine_data`;
* :mod:`.history` — :func:`calibrate_history`.

Examples
--------
>>> import numpy as np
>>> from stst.table import PlantParameters
>>> from stst.control import TABLE1_GAINS
>>> truth = PlantParameters(34.0, 2 * np.pi * 20, 0.1)
>>> data = synthetic_sine_data(truth, TABLE1_GAINS, 2048.0, [1.0, 2.0, 4.0])
>>> fit = calibrate_sine([SineExperiment(TABLE1_GAINS, data)], PlantParameters(30.0, 100.0, 0.2),
...                      2048.0)
>>> round(fit.plant.kv, 3), round(fit.plant.omega0 / (2 * np.pi), 2), round(fit.plant.xi0, 3)
(34.0, 20.0, 0.1)
"""

from __future__ import annotations

from stst.identify.data import SineExperiment, SineTestData, SlowPoleDatum
from stst.identify.fitting import PLANT_PARAMETERS
from stst.identify.history import calibrate_history
from stst.identify.identifiability import (
    BOUND_RTOL,
    CONDITION_LIMIT,
    MAX_RELATIVE_STD_ERROR,
    RANK_RTOL,
    Identifiability,
    assess_identifiability,
)
from stst.identify.readers import HISTORY_COLUMNS as HISTORY_COLUMNS
from stst.identify.readers import TABLE_COLUMNS as TABLE_COLUMNS
from stst.identify.readers import read_history_csv
from stst.identify.result import Calibration, Residual
from stst.identify.sine import calibrate_sine, sine_residuals, synthetic_sine_data

__all__ = [
    "SineTestData",
    "SineExperiment",
    "SlowPoleDatum",
    "Residual",
    "Calibration",
    "Identifiability",
    "PLANT_PARAMETERS",
    "BOUND_RTOL",
    "RANK_RTOL",
    "CONDITION_LIMIT",
    "MAX_RELATIVE_STD_ERROR",
    "assess_identifiability",
    "calibrate_sine",
    "sine_residuals",
    "calibrate_history",
    "read_history_csv",
    "synthetic_sine_data",
]
