"""The result of a calibration: fitted values, residuals and the identifiability verdict.

Examples
--------
>>> r = Residual("tvc", 4.0, "amplitude_ratio", 0.99, 1.0, 1.0)
>>> c = Calibration(PlantParameters(34.0, 125.0, 0.1), None, {"kv": 34.0}, {"kv": 0.1},
...                 {"kv": "tvc amplitude_ratio at 4 Hz"}, [r], 1.0, True)
>>> c.to_dict()["residuals"][0]["model"]
1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from stst.control import PIDGains
from stst.table import PlantParameters

__all__ = ["Residual", "Calibration"]


@dataclass(frozen=True)
class Residual:
    """One fitted datum: measured, model and (model − measured)/σ.

    Examples
    --------
    >>> Residual("pid", 2.0, "delay_ms", 48.4, 47.4, -1.0).normalised
    -1.0
    """

    controller: str
    frequency_hz: float
    quantity: str
    measured: float
    model: float
    normalised: float

    def to_dict(self) -> dict:
        """Return the residual as a dict.

        Returns
        -------
        dict

        Examples
        --------
        >>> Residual("pid", 2.0, "delay_ms", 48.4, 47.4, -1.0).to_dict()["quantity"]
        'delay_ms'
        """
        return dict(self.__dict__)


def _finite_or_none(value):
    return value if isinstance(value, float) and math.isfinite(value) else None


@dataclass(frozen=True)
class Calibration:
    """Result of a calibration.

    Attributes
    ----------
    plant : PlantParameters
        Fitted plant.
    pid_gains : PIDGains or None
        Fitted PID gains (when Kp was fitted).
    parameters : dict
        Fitted values by name (kv [(mm/s)/V], omega0 [rad/s], xi0, kp [V/mm]).
        Check :attr:`identifiable` before using one.
    std_errors : dict
        Standard errors, s²(JᵀJ)⁻¹ with s² = Σr²/(m − n) of the σ-normalised
        residuals (see :class:`Identifiability`).
    pinned_by : dict
        For each parameter, the datum with the largest share of its information.
    residuals : list of Residual
        Per-point residuals (sine data) or a summary (time histories).
    rms_normalised : float
        RMS of the normalised residuals.
    success : bool
        The optimiser's convergence flag.
    predictions : list of Residual, optional
        Data *not* fitted, compared with the fitted model (default none);
        ``normalised`` uses the datum's σ as a residual would.
    identifiable : dict, optional
        ``True``/``False`` per fitted parameter (default empty: not assessed).
    reasons : dict, optional
        Why each unidentifiable parameter is so (names the parameter).
    causes : dict, optional
        The failed rule per unidentifiable parameter (see :class:`Identifiability`).
    warnings : list of str, optional
        Every warning on the fit, each once: NaN rows, the reasons, notes.
    relative_std_errors : dict, optional
    at_bound : dict, optional
        ``'lower'``/``'upper'`` per parameter that ended at a bound of the fit.
    condition_number : float, optional
        Of the Jacobian (σ-normalised residuals vs log-parameters).
    jacobian_rank : int or None, optional
    residual_variance : float, optional
        s² (NaN when there are no more data than parameters).
    nan_rows : list of dict, optional
        Sine-table rows with NaN values: ``experiment`` and ``row`` (from 1;
        row 1 is the first data row of a CSV), ``frequency_hz``, ``missing``
        (the NaN columns) and ``fitted`` (whether any value of the row was fitted).

    Examples
    --------
    >>> c = Calibration(PlantParameters(1.0, 1.0, 0.5), None, {}, {}, {}, [], 0.0, True)
    >>> c.to_dict()["plant"]
    {'kv': 1.0, 'omega0': 1.0, 'xi0': 0.5}
    >>> c.all_identifiable, c.none_identifiable
    (True, False)
    """

    plant: PlantParameters
    pid_gains: PIDGains | None
    parameters: dict[str, float]
    std_errors: dict[str, float]
    pinned_by: dict[str, str]
    residuals: list[Residual]
    rms_normalised: float
    success: bool
    predictions: list[Residual] = field(default_factory=list)
    identifiable: dict[str, bool] = field(default_factory=dict)
    reasons: dict[str, str] = field(default_factory=dict)
    causes: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    relative_std_errors: dict[str, float] = field(default_factory=dict)
    at_bound: dict[str, str] = field(default_factory=dict)
    condition_number: float = math.nan
    jacobian_rank: int | None = None
    residual_variance: float = math.nan
    nan_rows: list[dict] = field(default_factory=list)

    @property
    def all_identifiable(self) -> bool:
        """Whether every fitted parameter is identifiable (``True`` when not assessed).

        Examples
        --------
        >>> c = Calibration(PlantParameters(1.0, 1.0, 0.5), None, {}, {}, {}, [], 0.0, True,
        ...                 identifiable={"kv": True, "xi0": False})
        >>> c.all_identifiable
        False
        """
        return all(self.identifiable.values())

    @property
    def none_identifiable(self) -> bool:
        """Whether no fitted parameter at all is identifiable.

        Examples
        --------
        >>> c = Calibration(PlantParameters(1.0, 1.0, 0.5), None, {}, {}, {}, [], 0.0, True,
        ...                 identifiable={"kv": False, "xi0": False})
        >>> c.none_identifiable
        True
        """
        return bool(self.identifiable) and not any(self.identifiable.values())

    @property
    def reason(self) -> str | None:
        """The reasons of all unidentifiable parameters in one line, or ``None``.

        Examples
        --------
        >>> c = Calibration(PlantParameters(1.0, 1.0, 0.5), None, {}, {}, {}, [], 0.0, True,
        ...                 identifiable={"xi0": False}, reasons={"xi0": "xi0 ended at its upper bound 1.0"})
        >>> c.reason
        'xi0 ended at its upper bound 1.0'
        """
        texts = list(dict.fromkeys(self.reasons.values()))
        return "; ".join(texts) if texts else None

    def to_dict(self) -> dict:
        """A JSON-ready dict of the result.

        ``identifiable`` and ``reason`` are the overall verdict (every fitted
        parameter identifiable; why not); ``parameter_checks`` has them per
        parameter. Non-finite standard errors are written as ``None``.

        Returns
        -------
        dict

        Examples
        --------
        >>> c = Calibration(PlantParameters(1.0, 1.0, 0.5), None, {}, {}, {}, [], 0.0, True)
        >>> sorted(c.to_dict())[:4]
        ['at_bound', 'condition_number', 'identifiable', 'jacobian_rank']
        >>> c.to_dict()["identifiable"], c.to_dict()["reason"]
        (True, None)
        """
        checks = {
            name: {
                "identifiable": self.identifiable.get(name, True),
                "reason": self.reasons.get(name),
                "cause": self.causes.get(name),
                "at_bound": self.at_bound.get(name),
                "value": value,
                "std_error": _finite_or_none(self.std_errors.get(name)),
                "relative_std_error": _finite_or_none(self.relative_std_errors.get(name)),
            }
            for name, value in self.parameters.items()
        }
        return {
            "plant": self.plant.to_dict(),
            "pid_gains": None if self.pid_gains is None else self.pid_gains.to_dict(),
            "parameters": dict(self.parameters),
            "std_errors": {k: _finite_or_none(v) for k, v in self.std_errors.items()},
            "pinned_by": dict(self.pinned_by),
            "residuals": [r.to_dict() for r in self.residuals],
            "rms_normalised": self.rms_normalised,
            "success": self.success,
            "predictions": [r.to_dict() for r in self.predictions],
            "identifiable": self.all_identifiable,
            "reason": self.reason,
            "parameter_checks": checks,
            "warnings": list(self.warnings),
            "at_bound": dict(self.at_bound),
            "condition_number": _finite_or_none(self.condition_number),
            "jacobian_rank": self.jacobian_rank,
            "residual_variance": _finite_or_none(self.residual_variance),
            "nan_rows": [dict(r) for r in self.nan_rows],
        }
