"""Calibration from a recorded command/response time history under known controller gains.

The record's sample times must be uniform: their rate is the controller rate.

Examples
--------
>>> from stst.control import PAPER_PID_GAINS
>>> from stst.table import PAPER_PLANT
>>> calibrate_history([0.0, 1.0, 3.0], [0, 0, 0], [0, 0, 0], PAPER_PID_GAINS, PAPER_PLANT)
Traceback (most recent call last):
    ...
stst.errors.ParameterError: time_s: expected uniformly increasing sample times, got non-uniform
"""

from __future__ import annotations

import math

import control
import numpy as np
import scipy.optimize

from stst.control import PIDGains, TVCGains
from stst.errors import Described, ParameterError, check_finite_array, check_positive
from stst.identify.fitting import (
    PLANT_PARAMETERS,
    FitModel,
    calibration_from_fit,
    check_fit_names,
    check_residuals,
)
from stst.identify.result import Calibration, Residual
from stst.table import PlantParameters, ShakingTable
from stst.units import m_to_mm

__all__ = ["calibrate_history"]


def calibrate_history(
    time_s,
    command_m,
    response_m,
    gains,
    initial_plant: PlantParameters,
    *,
    command_velocity=None,
    command_acceleration=None,
    fit=PLANT_PARAMETERS,
    response_sigma_m: float = 1e-5,
) -> Calibration:
    """Fit the plant to a recorded command/response history under known controller gains.

    Parameters
    ----------
    time_s : array_like
        Uniform sample times [s]; the rate is the controller rate.
    command_m, response_m : array_like
        Reference (command) and measured table displacement [m].
    gains : PIDGains or TVCGains
        Controller the record was made with.
    initial_plant : PlantParameters
        Start of the fit.
    command_velocity, command_acceleration : array_like, optional
        The reference's velocity [m/s] and acceleration [m/s²]; default
        :func:`numpy.gradient` of the command.
    fit : sequence of {'kv', 'omega0', 'xi0'}, optional
        Parameters to fit.
    response_sigma_m : float, optional
        Standard deviation of the response measurement [m] (default 10 µm).

    Returns
    -------
    Calibration
        ``residuals`` holds two summary rows: RMS and peak response error [mm].

    Examples
    --------
    >>> from stst.control import PAPER_PID_GAINS, make_controller
    >>> from stst.table import ShakingTable
    >>> from stst.tracking import track
    >>> truth = PlantParameters(34.0, 2 * np.pi * 20, 0.1)
    >>> t = np.arange(1024) / 2048.0
    >>> cmd = 0.002 * np.sin(2 * np.pi * 4 * t)
    >>> res = track(ShakingTable(truth, 2048.0), make_controller(PAPER_PID_GAINS, 2048.0),
    ...             cmd, np.gradient(cmd, t), np.gradient(np.gradient(cmd, t), t))
    >>> fit = calibrate_history(t, cmd, res.d, PAPER_PID_GAINS, PlantParameters(30, 100, 0.2))
    >>> round(fit.plant.kv, 2), round(fit.plant.omega0, 1)
    (34.0, 125.7)
    """
    t = check_finite_array("time_s", time_s, ndim=1, min_size=3)
    steps = np.diff(t)
    dt = float(np.mean(steps))
    if dt <= 0 or np.max(np.abs(steps - dt)) > 1e-6 * dt:
        raise ParameterError("time_s", "uniformly increasing sample times", Described("non-uniform"))
    n = t.size
    r = check_finite_array("command", command_m, shape=(n,))
    y = check_finite_array("response", response_m, shape=(n,))
    v = (
        np.gradient(r, t)
        if command_velocity is None
        else check_finite_array("command_velocity", command_velocity, shape=(n,))
    )
    a = (
        np.gradient(v, t)
        if command_acceleration is None
        else check_finite_array("command_acceleration", command_acceleration, shape=(n,))
    )
    sigma = check_positive("response_sigma_m", response_sigma_m)
    if not isinstance(gains, PIDGains | TVCGains):
        raise ParameterError("gains", "a PIDGains or TVCGains", gains)
    fs = 1.0 / dt
    ShakingTable(initial_plant, fs)
    names = check_fit_names(fit, False, [])
    model = FitModel(names, initial_plant, fs, None)
    inputs = m_to_mm(np.vstack([r, v, a]))
    y_mm = m_to_mm(y)
    steps_t = np.arange(n) * dt

    def simulate(x):
        loop = model.loop(x, gains)
        loop = control.ss(loop.A, loop.B, loop.C, loop.D, dt)
        return control.forced_response(loop, steps_t, inputs).outputs.reshape(-1)

    def residuals(x):
        return (simulate(x) - y_mm) / m_to_mm(sigma)

    labels = [f"response at t = {k * dt:.4g} s" for k in range(n)]
    check_residuals(residuals(model.x0), labels, "at the start of the fit")
    sol = scipy.optimize.least_squares(residuals, model.x0, bounds=model.bounds)
    check_residuals(sol.fun, labels, "at the solution")
    err = simulate(sol.x) - y_mm
    rows = [
        Residual(
            "pid" if isinstance(gains, PIDGains) else "tvc",
            math.nan,
            "rms_error_mm",
            0.0,
            float(np.sqrt(np.mean(err**2))),
            float(np.sqrt(np.mean(err**2)) / m_to_mm(sigma)),
        ),
        Residual(
            "pid" if isinstance(gains, PIDGains) else "tvc",
            math.nan,
            "peak_error_mm",
            0.0,
            float(np.max(np.abs(err))),
            float(np.max(np.abs(err)) / m_to_mm(sigma)),
        ),
    ]
    values = model.values(sol.x)
    return calibration_from_fit(model, sol, values, rows, labels, [])
