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

Examples
--------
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

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import control
import numpy as np
import pandas as pd
import scipy.optimize

from stst.control import (
    PIDGains,
    TVCGains,
    discrete_closed_loop,
    gain_margin,
    make_controller,
    sine_response,
)
from stst.control.design import slow_pole as design_slow_pole
from stst.errors import Described, ParameterError, check_choice, check_finite_array, check_positive
from stst.table import MIN_SAMPLES_PER_RESONANCE, PlantParameters, ShakingTable
from stst.units import LENGTH_UNITS, length_to_si, m_to_mm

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

PLANT_PARAMETERS = ("kv", "omega0", "xi0")
"""Plant parameters that can be fitted."""

_LOG_MARGIN_SIGMA = 0.01
"""σ of the one-sided gain-margin datum, in log (1 %)."""

BOUND_RTOL = 1e-3
"""A parameter within this relative distance of a bound of the fit ended at the bound."""

RANK_RTOL = 1e-8
"""Singular values of the Jacobian below this fraction of the largest count as zero.

The Jacobian is a forward-difference one, accurate to about √eps ≈ 1.5e-8 relative.
"""

CONDITION_LIMIT = 1e6
"""A Jacobian direction weaker than 1/CONDITION_LIMIT of the strongest is ill-conditioned."""

MAX_RELATIVE_STD_ERROR = 1.0
"""A parameter with a larger relative standard error (100 %) is not identifiable."""

_WEAK_SHARE = 0.1
"""A parameter takes part in a null or weak Jacobian direction when its share exceeds this."""

TABLE_COLUMNS = ("frequency_hz", "amplitude_ratio", "delay_ms")
_SINE_CSV_COLUMNS = (*TABLE_COLUMNS, "amplitude_sigma", "delay_sigma_ms")
HISTORY_COLUMNS = ("time_s", "command", "response")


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
        frame = _read_csv(path, TABLE_COLUMNS)
        column = {name: _csv_column(frame, name, path) for name in frame.columns if name in _SINE_CSV_COLUMNS}
        for name in ("frequency_hz", "amplitude_sigma", "delay_sigma_ms"):
            if name in column:
                _refuse_nan_rows(name, column[name], path)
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


@dataclass(frozen=True)
class Identifiability:
    """What the Jacobian at the solution says about each fitted parameter.

    Made by :func:`assess_identifiability`; every number refers to the
    σ-normalised residuals r and the log-parameters x = log p of the fit.

    Attributes
    ----------
    std_errors : dict
        Standard error of each parameter, in its own unit: p·σ(log p) from the
        covariance s²(JᵀJ)⁻¹ with s² = Σr²/(m − n); ``inf`` for a parameter in
        the null space of a rank-deficient J. With m ≤ n (no degrees of freedom)
        s² = 1, i.e. the data's stated σ.
    relative_std_errors : dict
        Standard error / value.
    identifiable : dict
        ``True`` or ``False`` per parameter.
    reasons : dict
        For each parameter that is not identifiable, why (the text names it).
    causes : dict
        For each parameter that is not identifiable, the rule that failed:
        ``'bound'``, ``'singular'``, ``'ill-conditioned'`` or ``'std_error'``.
    at_bound : dict
        ``'lower'`` or ``'upper'`` for each parameter that ended at a bound.
    condition_number : float
        Largest over smallest singular value of J (``inf`` when one is zero,
        e.g. fewer data than parameters).
    jacobian_rank : int
        Singular values above :data:`RANK_RTOL` times the largest.
    residual_variance : float
        s² = Σr²/(m − n), NaN when m ≤ n.
    notes : list of str
        Remarks on the whole fit (no degrees of freedom, ill-conditioning).

    Examples
    --------
    >>> check = assess_identifiability(np.eye(2), [0.1, -0.1], {"a": 1.0, "b": 2.0})
    >>> check.identifiable, check.jacobian_rank
    ({'a': True, 'b': True}, 2)
    """

    std_errors: dict[str, float]
    relative_std_errors: dict[str, float]
    identifiable: dict[str, bool]
    reasons: dict[str, str]
    causes: dict[str, str]
    at_bound: dict[str, str]
    condition_number: float
    jacobian_rank: int
    residual_variance: float
    notes: list[str] = field(default_factory=list)


def _num(value: float) -> str:
    text = f"{value:.6g}"
    return text if any(c in text for c in ".einf") else text + ".0"


def _and(names) -> str:
    names = list(names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def assess_identifiability(jac, residuals, values, bounds=None) -> Identifiability:
    """Judge which fitted parameters the data identify, from the Jacobian at the solution.

    A parameter is *not identifiable* when (first reason that applies):

    1. it ended at, or within :data:`BOUND_RTOL` (relative) of, a bound;
    2. J is rank-deficient (singular values ≤ :data:`RANK_RTOL` times the
       largest) and the parameter has a share > 0.1 in the null space: the data
       do not depend on it, or cannot separate it from other parameters;
    3. its relative standard error exceeds :data:`MAX_RELATIVE_STD_ERROR` (100 %),
       computed with s² = Σr²/(m − n) and also with the stated σ (s² = 1), so
       that exact (noise-free) data do not make a poorly informed parameter
       look identified. A condition number above :data:`CONDITION_LIMIT` is
       named in the reason (ill-conditioned fit).

    The covariance of the log-parameters is s²(JᵀJ)⁻¹, taken from the SVD
    J = U S Vᵀ as s² V S⁻² Vᵀ (Seber & Wild, *Nonlinear Regression*, 1989, §2.1;
    the rank from the SVD as in Golub & Van Loan, *Matrix Computations*, §5.5).

    Parameters
    ----------
    jac : array_like, shape (m, n)
        Jacobian of the σ-normalised residuals with respect to the
        log-parameters, one column per entry of ``values``.
    residuals : array_like, shape (m,)
        σ-normalised residuals at the solution.
    values : dict
        Fitted parameter values (> 0) by name, in the column order of ``jac``.
    bounds : dict, optional
        ``(low, high)`` of the fit for each name (parameter units).

    Returns
    -------
    Identifiability

    Examples
    --------
    The second parameter has no effect on the data:

    >>> check = assess_identifiability([[2.0, 0.0], [1.0, 0.0], [0.5, 0.0]], [0.1, -0.2, 0.1],
    ...                                {"kv": 34.0, "xi0": 0.1})
    >>> check.identifiable
    {'kv': True, 'xi0': False}
    >>> check.reasons["xi0"]
    'Jacobian rank 1 of 2: the data do not depend on xi0'
    >>> assess_identifiability([[1.0]], [0.0], {"xi0": 1.0}, {"xi0": (1e-4, 1.0)}).reasons
    {'xi0': 'xi0 ended at its upper bound 1.0'}
    """
    if not isinstance(values, dict) or not values:
        raise ParameterError("values", "a non-empty dict of fitted values by name", values)
    names = [str(k) for k in values]
    n = len(names)
    p = np.array([float(v) for v in values.values()])
    if not np.all(np.isfinite(p)) or np.any(p <= 0):
        raise ParameterError(
            "values", "finite values > 0 (the fit is in log-parameters)", Described(f"{values}")
        )
    J = check_finite_array("jac", jac, ndim=2)
    if J.shape[1] != n:
        raise ParameterError("jac", f"an (m, {n}) array, one column per value", Described(f"shape {J.shape}"))
    m = J.shape[0]
    r = check_finite_array("residuals", residuals, shape=(m,))
    bounds = {} if bounds is None else dict(bounds)

    at_bound: dict[str, str] = {}
    reasons: dict[str, str] = {}
    causes: dict[str, str] = {}
    for name, v in zip(names, p, strict=True):
        if name not in bounds:
            continue
        low, high = (float(b) for b in bounds[name])
        for side, b in (("lower", low), ("upper", high)):
            if abs(v - b) <= BOUND_RTOL * abs(b):
                at_bound[name] = side
                reasons[name] = f"{name} ended at its {side} bound {_num(b)}"
                causes[name] = "bound"
                break

    _, sv, vt = np.linalg.svd(J, full_matrices=True)
    s = np.zeros(n)
    s[: sv.size] = sv
    v_dirs = vt.T  # column k: direction of singular value s[k]
    null = s <= RANK_RTOL * s[0]
    rank = int(np.count_nonzero(~null))
    cond = math.inf if s[-1] == 0 else float(s[0] / s[-1])
    weak = ~null & (s < s[0] / CONDITION_LIMIT)
    in_null = np.linalg.norm(v_dirs[:, null], axis=1) > _WEAK_SHARE
    in_weak = np.linalg.norm(v_dirs[:, weak], axis=1) > _WEAK_SHARE
    var = np.sum(v_dirs[:, ~null] ** 2 / s[~null] ** 2, axis=1)  # of log p, stated σ
    var[in_null] = math.inf

    notes: list[str] = []
    dof = m - n
    if dof > 0:
        s2 = float(r @ r) / dof
        scale = s2
    else:
        s2, scale = math.nan, 1.0
        notes.append(
            f"{m} data for {n} parameters: no residual degrees of freedom, "
            "so the standard errors use the data's stated σ"
        )
    rel = np.where(np.isinf(var), math.inf, np.sqrt(scale * np.where(np.isinf(var), 0.0, var)))
    rel_check = np.sqrt(max(scale, 1.0) * var)

    null_names = [k for k, flag in zip(names, in_null, strict=True) if flag]
    weak_names = [k for k, flag in zip(names, in_weak, strict=True) if flag]
    for j, name in enumerate(names):
        if name in reasons:
            continue
        if in_null[j]:
            what = (
                f"the data do not depend on {name}"
                if len(null_names) == 1
                else f"{_and(null_names)} cannot be separated"
            )
            reasons[name] = f"Jacobian rank {rank} of {n}: {what}"
            causes[name] = "singular"
        elif rel_check[j] > MAX_RELATIVE_STD_ERROR:
            text = f"{name} has a relative standard error of {100 * rel_check[j]:.3g} %"
            if rel[j] <= MAX_RELATIVE_STD_ERROR:
                text += " with the data's stated σ"
            if in_weak[j]:
                others = [k for k in weak_names if k != name]
                text += f" (ill-conditioned fit, condition number {cond:.3g}"
                text += f": not separable from {_and(others)})" if others else ")"
            reasons[name] = text
            causes[name] = "ill-conditioned" if in_weak[j] else "std_error"
    free = [k for k in names if k not in reasons]
    if at_bound and free:
        notes.append(
            f"{_and(free)} {'was' if len(free) == 1 else 'were'} estimated with {_and(at_bound)} at the bound"
        )
    if any(k not in reasons for k in weak_names):
        notes.append(
            f"ill-conditioned fit (condition number {cond:.3g}): {_and(weak_names)} are nearly "
            "inseparable and their estimates are sensitive to the data"
        )
    return Identifiability(
        std_errors={k: float(p[j] * rel[j]) for j, k in enumerate(names)},
        relative_std_errors={k: float(rel[j]) for j, k in enumerate(names)},
        identifiable={k: k not in reasons for k in names},
        reasons={k: reasons[k] for k in names if k in reasons},
        causes={k: causes[k] for k in names if k in causes},
        at_bound=at_bound,
        condition_number=cond,
        jacobian_rank=rank,
        residual_variance=s2,
        notes=notes,
    )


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
    names = _check_fit(fit, fit_pid_kp, experiments)
    pid_kp = next((e.gains.kp for e in experiments if isinstance(e.gains, PIDGains)), None)
    model = _Model(names, initial_plant, fs, pid_kp)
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
    _check_residuals(residuals(model.x0), labels, "at the start of the fit")
    sol = scipy.optimize.least_squares(residuals, model.x0, bounds=model.bounds, x_scale=1.0)
    _check_residuals(sol.fun, labels, "at the solution")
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
    return _result(model, sol, values, rows, labels, experiments, nan_rows, nan_warnings)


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
    >>> from stst.control import PAPER_PID_GAINS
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
    names = _check_fit(fit, False, [])
    model = _Model(names, initial_plant, fs, None)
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
    _check_residuals(residuals(model.x0), labels, "at the start of the fit")
    sol = scipy.optimize.least_squares(residuals, model.x0, bounds=model.bounds)
    _check_residuals(sol.fun, labels, "at the solution")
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
    return _result(model, sol, values, rows, labels, [])
