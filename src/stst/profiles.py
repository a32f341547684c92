"""Intra-step command profiles: targets at the controller's samples inside one integration step.

The integrator delivers one set of targets per step Δt (:class:`~stst.integrators.StepTargets`);
the controller runs at fs, n = Δt·fs times per step. A profile gives the
displacement, velocity and acceleration commands at τ_k = k/fs, k = 0 … n−1,
measured from t_i:

``'quadratic'`` (the paper's explicit targets, Eqs. 5 and 9)
    d(τ) = d_i + v_i τ + ½ a_EC,i+1 τ², v(τ) = v_i + a_EC,i+1 τ, a(τ) = a_EC,i+1.
    The parabola passes through d_{i−1}, d_i and d_{i+1}, so it ends exactly at
    d^I_{i+1}.
``'cubic'`` (explicit targets with a linearly varying acceleration; ours)
    the cubic through d_{i−2}, d_{i−1}, d_i, d_{i+1}: the parabola plus the jerk
    j = (a_EC,i+1 − a_EC,i)/Δt, d(τ) = d_i + (v_i − jΔt²/6) τ + ½ a τ² + j τ³/6,
    v = dd/dτ, a(τ) = a_EC,i+1 + j τ. It also ends exactly at d^I_{i+1}, and its
    acceleration at the end, 2a^I_i − a^I_{i−1}, is a second-order estimate of
    a^I_{i+1}, where the paper's constant a_EC,i+1 = a^I_i lags by one step. At
    the first step (no a^I_{i−1}) it is the quadratic.
``'linear'`` (displacement-only target, linear interpolation)
    d(τ) = d_i + (d_{i+1} − d_i) τ/Δt, v(τ) = (d_{i+1} − d_i)/Δt, a(τ) = 0:
    the velocity and acceleration *of that trajectory* (its acceleration is a
    train of impulses at the knots, which no sample sees).
``'hold'`` (displacement-only target, zero-order hold)
    d(τ) = d_{i+1}, v = a = 0: the newest target is sent at once and held.

Examples
--------
>>> from stst.integrators import StepTargets
>>> tg = StepTargets(t=0.0, d=0.0, v=1.0, a=2.0, d_next=0.75)
>>> d, v, a = profile_samples("quadratic", tg, dt=0.5, n=2)
>>> d.tolist(), v.tolist(), a.tolist()
([0.0, 0.3125], [1.0, 1.5], [2.0, 2.0])
"""

from __future__ import annotations

import numpy as np

from stst.errors import Described, ParameterError, check_choice, check_positive
from stst.integrators import StepTargets

__all__ = ["PROFILES", "profile_at", "profile_samples", "samples_per_step"]

PROFILES = ("quadratic", "cubic", "linear", "hold")
"""Names of the intra-step command profiles."""


def samples_per_step(dt: float, fs: float) -> int:
    """Number of controller samples n = Δt·fs in one integration step; refuse a non-integer ratio.

    Parameters
    ----------
    dt : float
        Integration step [s].
    fs : float
        Controller sampling rate [Hz].

    Returns
    -------
    int

    Examples
    --------
    >>> samples_per_step(1 / 256, 2048)
    8
    >>> samples_per_step(0.003, 2048)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: dt: expected a whole multiple of 1/fs = 1/2048 s (e.g. 0.00292969 or 0.00341797 s), got 0.003
    """
    dt = check_positive("dt", dt)
    fs = check_positive("fs", fs)
    ratio = dt * fs
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        lo, hi = max(1, int(np.floor(ratio))), max(1, int(np.floor(ratio))) + 1
        raise ParameterError(
            "dt",
            f"a whole multiple of 1/fs = 1/{fs:g} s (e.g. {lo / fs:g} or {hi / fs:g} s)",
            Described(f"{dt:g}"),
        )
    return n


def profile_at(kind: str, targets: StepTargets, dt: float, tau: object) -> tuple[np.ndarray, ...]:
    """Commands (d, v, a) of one step at offsets ``tau`` ∈ [0, Δt] from t_i.

    Parameters
    ----------
    kind : {'quadratic', 'cubic', 'linear', 'hold'}
        The profile (see the module docstring).
    targets : StepTargets
        The interval's targets from the integrator.
    dt : float
        Integration step Δt [s].
    tau : array_like
        Offsets from t_i [s].

    Returns
    -------
    tuple of numpy.ndarray
        (d, v, a), each of the shape of ``tau``.

    Examples
    --------
    >>> from stst.integrators import StepTargets
    >>> tg = StepTargets(t=0.0, d=0.0, v=1.0, a=2.0, d_next=2.0)
    >>> [float(x[0]) for x in profile_at("quadratic", tg, 1.0, [1.0])]   # ends at d_next
    [2.0, 3.0, 2.0]
    """
    check_choice("kind", kind, PROFILES)
    tau = np.asarray(tau, dtype=float)
    if kind == "quadratic":
        return (
            targets.d + targets.v * tau + 0.5 * targets.a * tau**2,
            targets.v + targets.a * tau,
            np.full(tau.shape, targets.a),
        )
    if kind == "cubic":
        jerk = 0.0 if targets.a_prev is None else (targets.a - targets.a_prev) / dt
        v0 = targets.v - jerk * dt**2 / 6
        return (
            targets.d + v0 * tau + 0.5 * targets.a * tau**2 + jerk * (tau * tau * tau) / 6,
            v0 + targets.a * tau + 0.5 * jerk * tau**2,
            targets.a + jerk * tau,
        )
    if kind == "linear":
        slope = (targets.d_next - targets.d) / dt
        return targets.d + slope * tau, np.full(tau.shape, slope), np.zeros(tau.shape)
    return np.full(tau.shape, targets.d_next), np.zeros(tau.shape), np.zeros(tau.shape)


def profile_samples(kind: str, targets: StepTargets, dt: float, n: int) -> tuple[np.ndarray, ...]:
    """Commands (d, v, a) at the n controller samples τ_k = k·Δt/n, k = 0 … n−1, of one step.

    Parameters
    ----------
    kind : {'quadratic', 'cubic', 'linear', 'hold'}
        The profile (see the module docstring).
    targets : StepTargets
        The interval's targets from the integrator.
    dt : float
        Integration step Δt [s].
    n : int
        Controller samples per step (see :func:`samples_per_step`).

    Returns
    -------
    tuple of numpy.ndarray
        (d, v, a), each of shape (n,).

    Examples
    --------
    >>> from stst.integrators import StepTargets
    >>> tg = StepTargets(t=0.0, d=1.0, v=0.0, a=0.0, d_next=3.0)
    >>> profile_samples("linear", tg, dt=1.0, n=4)[0].tolist()
    [1.0, 1.5, 2.0, 2.5]
    >>> profile_samples("hold", tg, dt=1.0, n=2)[0].tolist()
    [3.0, 3.0]
    """
    check_choice("kind", kind, PROFILES)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ParameterError("n", "an integer >= 1", n)
    return profile_at(kind, targets, dt, np.arange(n) * (dt / n))
