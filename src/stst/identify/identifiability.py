"""What the data could *not* identify: bounds, rank and standard errors from the Jacobian.

:func:`assess_identifiability` judges each fitted parameter from the Jacobian of
the σ-normalised residuals with respect to the log-parameters at the solution:
a parameter that ended at a bound of the fit, parameters that a singular or
ill-conditioned Jacobian cannot separate, and parameters whose relative standard
error exceeds :data:`MAX_RELATIVE_STD_ERROR`.

Examples
--------
>>> assess_identifiability([[1.0, 1.0], [1.0, 1.0]], [0.0, 0.0], {"a": 1.0, "b": 2.0}).reasons["a"]
'Jacobian rank 1 of 2: a and b cannot be separated'
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stst.errors import Described, ParameterError, check_finite_array

__all__ = [
    "Identifiability",
    "BOUND_RTOL",
    "RANK_RTOL",
    "CONDITION_LIMIT",
    "MAX_RELATIVE_STD_ERROR",
    "assess_identifiability",
]

BOUND_RTOL = 1e-3
"""A parameter within this relative distance of a bound of the fit ended at the bound.

scipy's trust-region-reflective fit keeps its iterates strictly inside the bounds and stops
within about its ``xtol`` (1e-8) of an active bound in the log-parameters; 1e-3 also catches a
fit that stopped while still creeping toward the bound, and is far below any distance at which
a parameter that the data pin would be mistaken for one held by its bound."""

RANK_RTOL = 1e-8
"""Singular values of the Jacobian below this fraction of the largest count as zero.

The Jacobian is a forward-difference one, accurate to about √eps ≈ 1.5e-8 relative.
"""

CONDITION_LIMIT = 1e6
"""A Jacobian direction weaker than 1/CONDITION_LIMIT of the strongest is ill-conditioned."""

MAX_RELATIVE_STD_ERROR = 1.0
"""A parameter with a larger relative standard error (100 %) is not identifiable."""

_WEAK_SHARE = 0.1
"""A parameter takes part in a null or weak Jacobian direction when its share exceeds this.

The share of parameter j is the norm of row j of the null (or weak) singular vectors, so
1 − share² is the diagonal entry R_jj of the model resolution matrix V_r V_rᵀ (Menke,
*Geophysical Data Analysis: Discrete Inverse Theory*, 2012, §4.2): a share above 0.1 means
that more than 1 % of the parameter's direction is not resolved by the data.

The share of a parameter that is only partly in the null space depends on where the fit
stopped along that null space, which is arbitrary (the data do not fix it) and so differs
between processors and BLAS builds. The verdict for such a parameter is therefore reliable
only as a whole: it is not identifiable either way, for a rank reason or for its standard
error (which is infinite, or large, along the unresolved direction).
"""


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
