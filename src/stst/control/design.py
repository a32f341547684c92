"""TVC gain design: feedback from desired (k0, ω, ξ), feedforward that cancels the slow pole.

Inverting Eqs. 13–15 for a plant (Kv, ω0, ξ0) and desired equivalent
characteristics (k0, ω, ξ):

    1 + Kv Kvf = (ω/ω0)²,   Kdf = k0 (1 + Kv Kvf)/Kv,   Kaf = 2 (ξω − ξ0ω0)/(Kv ω0²).

That is the desired cubic s (s²/ω² + 2ξ s/ω + 1) + k0 (Eq. 10 with (k0, ω, ξ)
closed by unity feedback), scaled by (ω/ω0)², minus the plant's denominator
(:func:`stst.table.plant_polynomials`), over Kv, which is how it is computed.
ω < ω0 gives Kvf < 0, velocity positive feedback (Eqs. 16–18). The feedforward
keeps unit static gain (Kdr = Kdf) and, with Kar = 0, places the zero −Kdr/Kvr
on the slow real closed-loop pole p: Kvr = Kdr/|p| (paper §3.2).

Examples
--------
>>> from stst.table import PlantParameters
>>> from stst.control.tvc import TABLE1_GAINS
>>> plant = PlantParameters(34.0, 125.66, 0.095)
>>> g = feedforward_cancelling_slow_pole(plant, TABLE1_GAINS)
>>> round(g.kdr / g.kvr, 1)     # the slow pole [rad/s]; Table 1 has 0.2/0.0079 = 25.3
25.1
"""

from __future__ import annotations

import numpy as np

from stst.control.analysis import routh, tvc_polynomials
from stst.control.tvc import TVCGains
from stst.errors import Described, StabilityError, check_positive
from stst.table import PlantParameters, plant_polynomials

__all__ = ["slow_pole", "feedforward_cancelling_slow_pole", "gains_for_characteristics"]


def slow_pole(plant: PlantParameters, gains: TVCGains) -> float:
    """The real closed-loop pole of the TVC cubic nearest the origin [rad/s, negative if stable].

    Parameters
    ----------
    plant : PlantParameters
    gains : TVCGains
        Only the feedback gains are used.

    Returns
    -------
    float

    Examples
    --------
    >>> from stst.control.tvc import TABLE1_GAINS
    >>> round(slow_pole(PlantParameters(34.0, 125.66, 0.095), TABLE1_GAINS), 2)
    -25.12
    """
    _, den = tvc_polynomials(plant, gains)
    roots = np.roots(den)
    real = roots[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots))].real
    return float(real[np.argmin(np.abs(real))])


def feedforward_cancelling_slow_pole(plant: PlantParameters, feedback: TVCGains) -> TVCGains:
    """Feedforward gains for the feedback of ``feedback``: Kdr = Kdf, Kvr = Kdr/|p|, Kar = 0.

    Parameters
    ----------
    plant : PlantParameters
    feedback : TVCGains
        Its Kdf, Kvf, Kaf are kept; its feedforward gains are ignored.

    Returns
    -------
    TVCGains

    Raises
    ------
    StabilityError
        When the slow real pole is not in the left half-plane.

    Examples
    --------
    >>> from stst.control.tvc import TABLE1_GAINS
    >>> g = feedforward_cancelling_slow_pole(PlantParameters(34.0, 125.66, 0.095), TABLE1_GAINS)
    >>> round(g.kvr, 5)
    0.00796
    """
    p = slow_pole(plant, feedback)
    if p >= 0.0:
        raise StabilityError(
            "feedback", "gains with a stable slow real pole", Described(f"pole at {p:.4g} rad/s")
        )
    kdr = feedback.kdf
    return TVCGains(feedback.kdf, feedback.kvf, feedback.kaf, kdr, kdr / -p, 0.0)


def gains_for_characteristics(
    plant: PlantParameters, k0: float, omega: float, xi: float, *, allow_unstable: bool = False
) -> TVCGains:
    """TVC gains that give the equivalent (k0, ω, ξ) of Eqs. 13–15, with slow-pole feedforward.

    Parameters
    ----------
    plant : PlantParameters
    k0 : float
        Equivalent open-loop gain [1/s], > 0.
    omega : float
        Equivalent frequency [rad/s], > 0.
    xi : float
        Equivalent damping ratio, > 0.
    allow_unstable : bool, optional
        Return gains that fail the Routh condition instead of raising.

    Returns
    -------
    TVCGains

    Raises
    ------
    StabilityError
        If the design fails the Routh condition and ``allow_unstable`` is False.

    Examples
    --------
    >>> from stst.control.tvc import TABLE1_GAINS
    >>> plant = PlantParameters(34.0, 125.66, 0.095)
    >>> from stst.control.analysis import equivalent_characteristics
    >>> eq = equivalent_characteristics(plant, TABLE1_GAINS)
    >>> g = gains_for_characteristics(plant, eq.k0, eq.omega, eq.xi)
    >>> round(g.kdf, 6), round(g.kvf, 6), round(g.kaf, 8)
    (0.2, -0.02, 6e-05)
    """
    k0 = check_positive("k0", k0)
    omega = check_positive("omega", omega)
    xi = check_positive("xi", xi)
    # The desired cubic is that of Eq. 10 with (k0, ω, ξ) in unity feedback, scaled to
    # the TVC cubic's leading 1/ω0²; the feedback adds Kv (Kaf s² + Kvf s + Kdf) to the
    # plant's denominator (Eq. 11), so it is the difference over Kv.
    eq_num, eq_den = plant_polynomials(PlantParameters(k0, omega, xi, allow_unusual_damping=True))
    num_p, den_p = plant_polynomials(plant)
    target = np.polyadd(eq_den, eq_num)
    target = target * (den_p[0] / target[0])
    kaf, kvf, kdf = (float(c) for c in (target - den_p)[1:] / num_p[0])
    feedback = TVCGains(kdf, kvf, kaf, kdf, 0.0, 0.0)
    report = routh(plant, feedback)
    if not report.stable and not allow_unstable:
        worst = min(report.conditions, key=report.conditions.get)
        raise StabilityError(
            "k0, omega, xi",
            "characteristics that satisfy the Routh condition (pass allow_unstable=True to keep them)",
            Described(f"{worst} = {report.conditions[worst]:.4g}"),
        )
    if not report.stable:
        return feedback
    return feedforward_cancelling_slow_pole(plant, feedback)
