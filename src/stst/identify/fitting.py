"""The least-squares machinery shared by the sine-table and the time-history calibrations.

The fit is in log-parameters (Kv, ω0, ξ0 and optionally the PID gain Kp stay
positive) within fixed bounds; :class:`FitModel` maps them to the plant, the PID
gains and the sampled closed loop as simulated
(:func:`stst.control.analysis.discrete_closed_loop`).

Examples
--------
>>> PLANT_PARAMETERS
('kv', 'omega0', 'xi0')
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from stst.control import PIDGains, discrete_closed_loop, make_controller
from stst.errors import Described, ParameterError, check_choice
from stst.identify.identifiability import assess_identifiability
from stst.identify.result import Calibration
from stst.table import MIN_SAMPLES_PER_RESONANCE, PlantParameters, ShakingTable

__all__ = [
    "PLANT_PARAMETERS",
    "check_fit_names",
    "FitModel",
    "check_residuals",
    "calibration_from_fit",
]

PLANT_PARAMETERS = ("kv", "omega0", "xi0")
"""Plant parameters that can be fitted."""


def check_fit_names(fit, fit_pid_kp: bool, experiments) -> tuple[str, ...]:
    """The names of the fitted parameters: those of ``fit``, then ``"kp"`` when the PID gain is fitted.

    Parameters
    ----------
    fit : iterable of str
        Plant parameters to fit, each one of :data:`PLANT_PARAMETERS`.
    fit_pid_kp : bool
        Fit the PID gain Kp too (needs a PID experiment).
    experiments : iterable
        The experiments of the fit (each with ``gains``); only looked at when
        ``fit_pid_kp`` is true.

    Returns
    -------
    tuple of str

    Raises
    ------
    ParameterError
        For an unknown name, Kp to fit without a PID experiment, or nothing to fit.

    Examples
    --------
    >>> check_fit_names(["kv", "omega0"], False, [])
    ('kv', 'omega0')
    >>> check_fit_names([], True, [])
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: fit_pid_kp: expected a PID experiment to fit Kp on, got none
    """
    names = tuple(fit)
    for name in names:
        check_choice("fit", name, PLANT_PARAMETERS)
    if fit_pid_kp:
        if not any(isinstance(e.gains, PIDGains) for e in experiments):
            raise ParameterError("fit_pid_kp", "a PID experiment to fit Kp on", Described("none"))
        names += ("kp",)
    if not names:
        raise ParameterError("fit", "at least one parameter", Described("nothing to fit"))
    return names


class FitModel:
    """Maps log-parameters to the plant, the PID gains and the sampled loop.

    Parameters
    ----------
    names : tuple of str
        The fitted parameters (:func:`check_fit_names`), in the order of the
        parameter vector.
    initial_plant : PlantParameters
        The start of the fit; the parameters not fitted keep its values.
    fs : float
        Controller rate [Hz]; ω0 is bounded below the resonance limit of
        :data:`stst.table.MIN_SAMPLES_PER_RESONANCE` samples per period.
    pid_kp : float or None
        The start of the PID gain Kp (None when no PID experiment).

    Attributes
    ----------
    x0 : numpy.ndarray
        The start, in log-parameters (clipped into the bounds).
    limits : dict
        Each fitted parameter's (lower, upper) bound.
    bounds : tuple of numpy.ndarray
        The same in log-parameters, for :func:`scipy.optimize.least_squares`.

    Examples
    --------
    >>> model = FitModel(("kv", "xi0"), PlantParameters(30.0, 125.0, 0.1), 2048.0, None)
    >>> {k: round(v, 6) for k, v in model.values(model.x0).items()}
    {'kv': 30.0, 'xi0': 0.1}
    >>> model.limits["xi0"]
    (0.0001, 1.0)
    >>> round(model.plant(model.x0 + np.log([2.0, 1.0])).kv, 6)
    60.0
    """

    def __init__(self, names, initial_plant: PlantParameters, fs: float, pid_kp: float | None):
        self.names = names
        self.fs = fs
        self.base = initial_plant
        self.kp = pid_kp
        omega_max = 2 * math.pi * fs / MIN_SAMPLES_PER_RESONANCE
        start = {**initial_plant.to_dict(), "kp": pid_kp}
        bounds = {
            "kv": (1e-6, 1e6),
            "omega0": (1e-3, omega_max),
            "xi0": (1e-4, 1.0),
            "kp": (1e-6, 1e6),
        }
        self.x0 = np.log([np.clip(start[n], *bounds[n]) for n in names])
        self.limits = {n: bounds[n] for n in names}
        self.bounds = (np.log([bounds[n][0] for n in names]), np.log([bounds[n][1] for n in names]))

    def values(self, x) -> dict[str, float]:
        """The fitted parameters at the log-parameters ``x``, by name."""
        return dict(zip(self.names, np.exp(x).tolist(), strict=True))

    def plant(self, x) -> PlantParameters:
        """The plant at ``x`` (ξ0 capped at 1)."""
        v = {**self.base.to_dict(), **{k: val for k, val in self.values(x).items() if k != "kp"}}
        return PlantParameters(v["kv"], v["omega0"], min(v["xi0"], 1.0))

    def gains(self, x, gains):
        """``gains`` with the fitted Kp at ``x`` for a PID, else ``gains`` unchanged."""
        if isinstance(gains, PIDGains) and "kp" in self.names:
            return replace(gains, kp=self.values(x)["kp"])
        return gains

    def loop(self, x, gains):
        """The sampled closed loop at ``x`` under ``gains`` (:func:`stst.control.discrete_closed_loop`)."""
        table = ShakingTable(self.plant(x), self.fs)
        return discrete_closed_loop(table, make_controller(self.gains(x, gains), self.fs))


def _information_labels(jac: np.ndarray, labels: list[str], names) -> dict[str, str]:
    share = jac**2 / np.maximum(np.sum(jac**2, axis=0), 1e-300)
    return {name: labels[int(np.argmax(share[:, j]))] for j, name in enumerate(names)}


def check_residuals(r: np.ndarray, labels: list[str], where: str) -> None:
    """Refuse NaN/Inf residuals (a model the data cannot be compared with), naming the data.

    Parameters
    ----------
    r : numpy.ndarray
        The residual vector.
    labels : list of str
        The datum of each residual, in the same order.
    where : str
        Where in the fit (``"at the start of the fit"``), for the message.

    Raises
    ------
    ParameterError
        Naming the first five data with NaN or Inf residuals (then how many more).

    Examples
    --------
    >>> check_residuals(np.array([0.1, -0.2]), ["a at 1 Hz", "a at 2 Hz"], "at the start of the fit")
    >>> check_residuals(np.array([0.1, np.nan]), ["a at 1 Hz", "a at 2 Hz"], "at the start of the fit")
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: data: expected finite model residuals at the start of the fit, got NaN or Inf for a at 2 Hz
    """
    bad = np.flatnonzero(~np.isfinite(r))
    if bad.size:
        shown = ", ".join(labels[k] for k in bad[:5]) + (f" and {bad.size - 5} more" if bad.size > 5 else "")
        raise ParameterError("data", f"finite model residuals {where}", Described(f"NaN or Inf for {shown}"))


def calibration_from_fit(
    model, sol, values, rows, labels, experiments, nan_rows=(), nan_warnings=()
) -> Calibration:
    """The :class:`~stst.identify.Calibration` of a finished least-squares fit.

    Parameters
    ----------
    model : FitModel
    sol : scipy.optimize.OptimizeResult
        Of :func:`scipy.optimize.least_squares` on the normalised residuals
        (``x``, ``fun``, ``jac``, ``success``, ``message``).
    values : dict
        The fitted parameters at the solution (``model.values(sol.x)``).
    rows : list of Residual
        The residual table at the solution.
    labels : list of str
        The datum of each residual of ``sol.fun``.
    experiments : list
        The experiments of the fit; the first PID one gives the PID gains
        when Kp was fitted.
    nan_rows : sequence of dict, optional
        Rows of the data left out for NaN values.
    nan_warnings : sequence of str, optional
        Warnings about them, listed first.

    Returns
    -------
    Calibration
        With the identifiability check (:func:`~stst.identify.assess_identifiability`)
        and, for each parameter, the datum that pins it most.

    Examples
    --------
    >>> import scipy.optimize
    >>> model = FitModel(("kv",), PlantParameters(30.0, 125.0, 0.1), 2048.0, None)
    >>> sol = scipy.optimize.least_squares(
    ...     lambda x: (model.values(x)["kv"] - np.array([33.9, 34.1])) / 0.1, model.x0, bounds=model.bounds)
    >>> cal = calibration_from_fit(model, sol, model.values(sol.x), [], ["datum 1", "datum 2"], [])
    >>> round(cal.plant.kv, 3), cal.success, cal.pinned_by
    (34.0, True, {'kv': 'datum 1'})
    """
    pid = None
    if "kp" in model.names:
        base = next(e.gains for e in experiments if isinstance(e.gains, PIDGains))
        pid = replace(base, kp=values["kp"])
    normalised = np.asarray(sol.fun)
    check = assess_identifiability(sol.jac, normalised, values, model.limits)
    warnings = [*nan_warnings, *check.reasons.values(), *check.notes]
    if not sol.success:
        warnings.append(f"the optimiser did not converge: {sol.message}")
    return Calibration(
        plant=model.plant(sol.x),
        pid_gains=pid,
        parameters=values,
        std_errors=check.std_errors,
        pinned_by=_information_labels(sol.jac, labels, model.names),
        residuals=rows,
        rms_normalised=float(np.sqrt(np.mean(normalised**2))),
        success=bool(sol.success),
        identifiable=check.identifiable,
        reasons=check.reasons,
        causes=check.causes,
        warnings=list(dict.fromkeys(warnings)),
        relative_std_errors=check.relative_std_errors,
        at_bound=check.at_bound,
        condition_number=check.condition_number,
        jacobian_rank=check.jacobian_rank,
        residual_variance=check.residual_variance,
        nan_rows=list(nan_rows),
    )
