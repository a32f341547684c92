"""The least-squares machinery shared by the sine-table and the time-history calibrations.

The fit is in log-parameters (Kv, ω0, ξ0 and optionally the PID gain Kp stay
positive) within fixed bounds; :class:`_Model` maps them to the plant, the PID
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

__all__ = ["PLANT_PARAMETERS"]

PLANT_PARAMETERS = ("kv", "omega0", "xi0")
"""Plant parameters that can be fitted."""


def _check_fit(fit, fit_pid_kp: bool, experiments) -> tuple[str, ...]:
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


class _Model:
    """Maps log-parameters to the plant, the PID gains and the sampled loop."""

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
        return dict(zip(self.names, np.exp(x).tolist(), strict=True))

    def plant(self, x) -> PlantParameters:
        v = {**self.base.to_dict(), **{k: val for k, val in self.values(x).items() if k != "kp"}}
        return PlantParameters(v["kv"], v["omega0"], min(v["xi0"], 1.0))

    def gains(self, x, gains):
        if isinstance(gains, PIDGains) and "kp" in self.names:
            return replace(gains, kp=self.values(x)["kp"])
        return gains

    def loop(self, x, gains):
        table = ShakingTable(self.plant(x), self.fs)
        return discrete_closed_loop(table, make_controller(self.gains(x, gains), self.fs))


def _information_labels(jac: np.ndarray, labels: list[str], names) -> dict[str, str]:
    share = jac**2 / np.maximum(np.sum(jac**2, axis=0), 1e-300)
    return {name: labels[int(np.argmax(share[:, j]))] for j, name in enumerate(names)}


def _check_residuals(r: np.ndarray, labels: list[str], where: str) -> None:
    """Refuse NaN/Inf residuals (a model the data cannot be compared with), naming the data."""
    bad = np.flatnonzero(~np.isfinite(r))
    if bad.size:
        shown = ", ".join(labels[k] for k in bad[:5]) + (f" and {bad.size - 5} more" if bad.size > 5 else "")
        raise ParameterError("data", f"finite model residuals {where}", Described(f"NaN or Inf for {shown}"))


def _result(model, sol, values, rows, labels, experiments, nan_rows=(), nan_warnings=()) -> Calibration:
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
