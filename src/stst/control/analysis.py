"""Closed-loop analysis: transfer functions, Eqs. 11–18, Routh, poles, frequency responses.

Continuous analysis (paper §3.1–3.2). With the TVC law of :mod:`stst.control.tvc`
and the plant of Eq. 10, the closed loop from r to y is

    y/r = Kv (Kar s² + Kvr s + Kdr) / [ s³/ω0² + (2ξ0/ω0 + Kv Kaf) s² + (1 + Kv Kvf) s + Kv Kdf ]

and its equivalent characteristics (Eqs. 13–15; Eqs. 16–18 are the same with Kvf < 0)

    k0 = Kv Kdf/(1 + Kv Kvf),  ω = ω0 √(1 + Kv Kvf),  ξ ω = ½ Kv Kaf ω0² + ξ0 ω0.

Routh: the cubic a3 s³ + a2 s² + a1 s + a0 is stable iff all aᵢ > 0 and
a2 a1 > a3 a0. (The paper's short form k0 < 2ξ0ω0 is the case Kvf = Kaf = 0.)

Discrete analysis: the loop *as simulated* — the table discretised with a
zero-order hold (:meth:`stst.table.ShakingTable.linear_model`) and the controller
as implemented (:meth:`linear_matrices`), closed at the samples — from the
reference channels [r, ṙ, r̈] to the measured displacement. For a sine
r = A sin ωt with analytic targets, ṙ = jω r and r̈ = −ω² r, so the response to
the sine is H(e^{jωΔt}) · [1, jω, −ω²].

Sampling bound. The continuous loop has no sample-and-hold. To first order the
hold delays the plant input by Δt/2, and a small plant delay δ changes the
closed loop by δ log H ≈ −jωδ · S(jω), S = 1/(1 + loop gain) the sensitivity. So
the continuous and discrete delays differ by at most ≈ (Δt/2)·|S(jω)| and the
amplitude ratios by a relative ≈ (ωΔt/2)·|S(jω)| (0.24 ms · |S| and
< 0.08 % · |S| at 2048 Hz up to 4 Hz), plus O((ωΔt)²).

Examples
--------
>>> from stst.table import PlantParameters
>>> from stst.control.tvc import TABLE1_GAINS
>>> eq = equivalent_characteristics(PlantParameters(34.0, 125.66, 0.095), TABLE1_GAINS)
>>> round(eq.k0, 2), round(eq.omega, 1)
(21.25, 71.1)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.optimize

from stst.control import check_same_rate
from stst.control.pid import PIDController, PIDGains
from stst.control.tvc import TVCController, TVCGains
from stst.errors import Described, ParameterError, StabilityError
from stst.table import PlantParameters, plant_polynomials

__all__ = [
    "plant_tf",
    "tvc_polynomials",
    "closed_loop_tf",
    "EquivalentCharacteristics",
    "equivalent_characteristics",
    "RouthReport",
    "routh",
    "routh_first_column",
    "discrete_closed_loop",
    "sine_response",
    "continuous_sine_response",
    "spectral_radius",
    "check_closed_loop_stability",
    "open_loop",
    "gain_margin",
]


def plant_tf(plant: PlantParameters) -> control.TransferFunction:
    """W0(s) of Eq. 10, command [V] → displacement [mm] (:func:`stst.table.plant_polynomials`).

    Parameters
    ----------
    plant : PlantParameters

    Returns
    -------
    control.TransferFunction

    Examples
    --------
    >>> w0 = plant_tf(PlantParameters(34.0, 125.0, 0.1))
    >>> [round(float(p.real), 3) for p in sorted(w0.poles(), key=abs)][:1]
    [0.0]
    """
    return control.tf(*plant_polynomials(plant))


def tvc_polynomials(plant: PlantParameters, g: TVCGains) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of the continuous TVC closed loop r → y (Eq. 11), highest power first.

    With the plant W0 = N/D of Eq. 10 (:func:`stst.table.plant_polynomials`)
    and u = F_r(s) r − F_y(s) y, y/r = N F_r / (D + N F_y), where
    F_r = Kar s² + Kvr s + Kdr and F_y = Kaf s² + Kvf s + Kdf.

    Parameters
    ----------
    plant : PlantParameters
    g : TVCGains

    Returns
    -------
    num : numpy.ndarray, shape (3,)
        ``N F_r`` (leading zeros kept).
    den : numpy.ndarray, shape (4,)
        ``D + N F_y``, the closed loop's characteristic cubic.

    Examples
    --------
    >>> from stst.control.tvc import TVCGains
    >>> g = TVCGains(kdf=0.5, kvf=0.0, kaf=0.0, kdr=0.5, kvr=0.0, kar=0.0)
    >>> num, den = tvc_polynomials(PlantParameters(kv=34.0, omega0=10.0, xi0=0.1), g)
    >>> num.tolist(), den.tolist()
    ([0.0, 0.0, 17.0], [0.01, 0.02, 1.0, 17.0])
    """
    # Eq. 11 from Eq. 10: u = F_r(s) r − F_y(s) y around W0 = N/D gives
    # y/r = N F_r / (D + N F_y), F_r = Kar s² + Kvr s + Kdr, F_y = Kaf s² + Kvf s + Kdf.
    num_p, den_p = plant_polynomials(plant)
    num = np.convolve(num_p, [g.kar, g.kvr, g.kdr])
    den = np.polyadd(den_p, np.convolve(num_p, [g.kaf, g.kvf, g.kdf]))
    return num, den


def closed_loop_tf(plant: PlantParameters, gains: TVCGains | PIDGains) -> control.TransferFunction:
    """Continuous closed loop r → y (Eq. 11 with feedforward for TVC; unity feedback for PID).

    The PID's velocity feedforward acts on ṙ = s r: y/r = (C + Kvff s) W0 / (1 + C W0).

    Parameters
    ----------
    plant : PlantParameters
    gains : TVCGains or PIDGains

    Returns
    -------
    control.TransferFunction

    Examples
    --------
    >>> from stst.control.tvc import TABLE1_GAINS
    >>> h = closed_loop_tf(PlantParameters(34.0, 125.66, 0.095), TABLE1_GAINS)
    >>> round(float(h.dcgain()), 9)
    1.0
    >>> from stst.control.pid import PIDGains
    >>> p = PlantParameters(34.0, 125.66, 0.095)
    >>> h = closed_loop_tf(p, PIDGains(kp=0.5, kvff=1 / 34.0))
    >>> round(abs(complex(h(2j * np.pi * 0.1))), 4)   # ideal feedforward: y/r → 1
    1.0
    """
    if isinstance(gains, TVCGains):
        num, den = tvc_polynomials(plant, gains)
        return control.tf(np.trim_zeros(num, "f") if np.any(num) else [0.0], den)
    if isinstance(gains, PIDGains):
        c = control.tf([gains.kp], [1.0])
        if gains.kd > 0.0:
            c = c + control.tf([gains.kd, 0.0], [gains.derivative_filter_s, 1.0])
        if gains.ki > 0.0:
            c = c + control.tf([gains.ki], [1.0, 0.0])
        if gains.kvff > 0.0:  # y/r = (C + Kvff s) W0 / (1 + C W0)
            return control.feedback(plant_tf(plant), c) * (c + control.tf([gains.kvff, 0.0], [1.0]))
        return control.feedback(c * plant_tf(plant), 1)
    raise ParameterError("gains", "a TVCGains or PIDGains", gains)


@dataclass(frozen=True)
class EquivalentCharacteristics:
    """k0 [1/s], ω [rad/s] and ξ of Eqs. 13–15 (NaN where 1 + Kv Kvf ≤ 0).

    Examples
    --------
    >>> EquivalentCharacteristics(10.0, 50.0, 0.3).omega
    50.0
    """

    k0: float
    omega: float
    xi: float


def equivalent_characteristics(plant: PlantParameters, gains: TVCGains) -> EquivalentCharacteristics:
    """Equivalent open-loop gain, frequency and damping under TVC (Eqs. 13–15 / 16–18).

    Parameters
    ----------
    plant : PlantParameters
    gains : TVCGains

    Returns
    -------
    EquivalentCharacteristics
        NaN entries when 1 + Kv·Kvf ≤ 0 (the loop is then unstable, Eq. 17 undefined).

    Examples
    --------
    >>> from stst.control.tvc import TABLE1_GAINS
    >>> eq = equivalent_characteristics(PlantParameters(34.0, 125.66, 0.095), TABLE1_GAINS)
    >>> round(eq.xi, 3)
    0.395
    """
    # The TVC cubic a3 s³ + a2 s² + a1 s + a0, divided by a1 = 1 + Kv Kvf, is the
    # unity-feedback characteristic polynomial s (s²/ω² + 2ξ s/ω + 1) + k0 of Eq. 10
    # with (k0, ω, ξ): Eqs. 13–15.
    _, den = tvc_polynomials(plant, gains)
    a3, a2, a1, a0 = (float(c) for c in den)
    if a1 <= 0.0:
        return EquivalentCharacteristics(math.nan, math.nan, math.nan)
    omega = math.sqrt(a1 / a3)
    return EquivalentCharacteristics(a0 / a1, omega, a2 * omega / (2.0 * a1))


@dataclass(frozen=True)
class RouthReport:
    """Routh–Hurwitz check of the continuous TVC closed loop.

    Attributes
    ----------
    coefficients : tuple of float
        (a3, a2, a1, a0) of the characteristic cubic.
    conditions : dict
        Each condition's name → its margin (stable when > 0).
    stable : bool
        All margins > 0.

    Examples
    --------
    >>> RouthReport((1.0, 1.0, 1.0, 0.5), {"a2*a1 - a3*a0": 0.5}, True).stable
    True
    """

    coefficients: tuple[float, float, float, float]
    conditions: dict[str, float]
    stable: bool


def routh(plant: PlantParameters, gains: TVCGains) -> RouthReport:
    """Full Routh condition of the TVC cubic: all aᵢ > 0 and a2·a1 > a3·a0.

    Parameters
    ----------
    plant : PlantParameters
    gains : TVCGains

    Returns
    -------
    RouthReport

    Examples
    --------
    >>> from stst.control.tvc import TABLE1_GAINS
    >>> routh(PlantParameters(34.0, 125.66, 0.095), TABLE1_GAINS).stable
    True
    """
    _, den = tvc_polynomials(plant, gains)
    a3, a2, a1, a0 = (float(c) for c in den)
    conditions = {
        "a3 = 1/omega0^2": a3,
        "a2 = 2 xi0/omega0 + Kv Kaf": a2,
        "a1 = 1 + Kv Kvf": a1,
        "a0 = Kv Kdf": a0,
        "a2 a1 - a3 a0": a2 * a1 - a3 * a0,
    }
    return RouthReport((a3, a2, a1, a0), conditions, all(v > 0.0 for v in conditions.values()))


def routh_first_column(coefficients) -> np.ndarray:
    """First column of the Routh array of a polynomial (highest power first).

    The polynomial is Hurwitz (all roots in the open left half-plane) iff every
    entry is > 0 for a positive leading coefficient. A zero entry (a
    singular case) is returned as 0 and means "not asymptotically stable".

    Parameters
    ----------
    coefficients : array_like
        Polynomial coefficients, highest power first.

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> routh_first_column([1.0, 2.0, 3.0, 4.0]).tolist()   # s³+2s²+3s+4
    [1.0, 2.0, 1.0, 4.0]
    """
    c = np.asarray(coefficients, dtype=float)
    n = c.size
    width = (n + 1) // 2
    rows = [np.zeros(width), np.zeros(width)]
    rows[0][: len(c[0::2])] = c[0::2]
    rows[1][: len(c[1::2])] = c[1::2]
    for _ in range(n - 2):
        upper, lower = rows[-2], rows[-1]
        if lower[0] == 0.0:
            rows.append(np.zeros(width))
            break
        new = np.zeros(width)
        new[:-1] = (lower[0] * upper[1:] - upper[0] * lower[1:]) / lower[0]
        rows.append(new)
    return np.array([r[0] for r in rows[:n]])


def discrete_closed_loop(table, controller: PIDController | TVCController) -> control.StateSpace:
    """The sampled loop as simulated: ZOH table + controller as implemented.

    Parameters
    ----------
    table : stst.table.ShakingTable
        Its linear part is used (limits, quantisation and noise left out).
    controller : PIDController or TVCController

    Returns
    -------
    control.StateSpace
        Inputs ``[r (mm), ṙ (mm/s), r̈ (mm/s²)]``, output measured y [mm], dt = 1/fs.

    Examples
    --------
    >>> from stst.table import paper_table
    >>> from stst.control.tvc import TABLE1_GAINS, TVCController
    >>> loop = discrete_closed_loop(paper_table(), TVCController(TABLE1_GAINS, fs=2048.0))
    >>> loop.ninputs, loop.noutputs
    (3, 1)
    """
    if not isinstance(controller, PIDController | TVCController):
        raise ParameterError("controller", "a PIDController or TVCController", controller)
    check_same_rate(table, controller)
    plant = table.linear_model()
    ap, bp, cp = plant.A, plant.B[:, :1], plant.C
    ac, bc, cc, dc = controller.linear_matrices()
    bc_r, bc_y = bc[:, :3], bc[:, 3:]
    dc_r, dc_y = dc[:, :3], dc[:, 3:]
    n_p, n_c = ap.shape[0], ac.shape[0]
    a = np.zeros((n_p + n_c, n_p + n_c))
    a[:n_p, :n_p] = ap + bp @ dc_y @ cp
    a[:n_p, n_p:] = bp @ cc
    a[n_p:, :n_p] = bc_y @ cp
    a[n_p:, n_p:] = ac
    b = np.vstack([bp @ dc_r, bc_r])
    c = np.hstack([cp[:1], np.zeros((1, n_c))])
    return control.ss(a, b, c, np.zeros((1, 3)), table.dt)


def _reference_weights(omega: np.ndarray) -> np.ndarray:
    return np.stack([np.ones_like(omega), 1j * omega, -(omega**2)]).astype(complex)


def _ratio_and_delay(h: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.abs(h), -np.angle(h) / omega


def sine_response(closed_loop: control.StateSpace, frequency_hz) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state amplitude ratio and phase delay [s] of a discrete loop to sines.

    The targets are analytic: [r, ṙ, r̈] = [1, jω, −ω²]·r.

    Parameters
    ----------
    closed_loop : control.StateSpace
        From :func:`discrete_closed_loop` (3 inputs) or any SISO discrete system.
    frequency_hz : array_like
        Frequencies [Hz].

    Returns
    -------
    amplitude_ratio, delay_s : numpy.ndarray
        The delay is −phase/ω, in (−T/2, T/2] for period T.

    Examples
    --------
    >>> from stst.table import paper_table
    >>> from stst.control.tvc import TABLE1_GAINS, TVCController
    >>> loop = discrete_closed_loop(paper_table(), TVCController(TABLE1_GAINS, fs=2048.0))
    >>> ratio, delay = sine_response(loop, [0.01])
    >>> round(float(ratio[0]), 4)
    1.0
    """
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    omega = 2.0 * np.pi * f
    fr = control.frequency_response(closed_loop, omega)
    h_ij = np.asarray(fr.complex).reshape(closed_loop.noutputs, closed_loop.ninputs, f.size)[0]
    weights = _reference_weights(omega)[: closed_loop.ninputs]
    h = np.sum(h_ij * weights, axis=0)
    return _ratio_and_delay(h, omega)


def continuous_sine_response(
    plant: PlantParameters, gains: TVCGains | PIDGains, frequency_hz
) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude ratio and phase delay [s] of the continuous closed loop (Eqs. 11–12).

    Parameters
    ----------
    plant : PlantParameters
    gains : TVCGains or PIDGains
    frequency_hz : array_like

    Returns
    -------
    amplitude_ratio, delay_s : numpy.ndarray

    Examples
    --------
    >>> from stst.control.tvc import TABLE1_GAINS
    >>> r, d = continuous_sine_response(PlantParameters(34.0, 125.66, 0.095), TABLE1_GAINS, [2.0])
    >>> round(float(d[0]) * 1e3, 1)
    7.8
    """
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    omega = 2.0 * np.pi * f
    h = np.asarray(closed_loop_tf(plant, gains)(1j * omega)).reshape(-1)
    return _ratio_and_delay(h, omega)


def spectral_radius(closed_loop: control.StateSpace | np.ndarray) -> float:
    """Largest pole modulus of a discrete system, or eigenvalue modulus of a one-step map (stable iff < 1).

    Parameters
    ----------
    closed_loop : control.StateSpace or numpy.ndarray
        A discrete system, or the square matrix Φ of z_{k+1} = Φ z_k
        (e.g. :func:`stst.stability.loop_matrix`).

    Returns
    -------
    float

    Examples
    --------
    >>> from stst.table import paper_table
    >>> from stst.control.tvc import TABLE1_GAINS, TVCController
    >>> spectral_radius(discrete_closed_loop(paper_table(), TVCController(TABLE1_GAINS, 2048.0))) < 1
    True
    >>> spectral_radius(np.diag([0.5, -0.9]))
    0.9
    """
    if isinstance(closed_loop, np.ndarray):
        poles = np.linalg.eigvals(closed_loop)
        return float(np.max(np.abs(poles))) if poles.size else 0.0
    poles = control.poles(closed_loop)
    return float(np.max(np.abs(poles))) if poles.size else 0.0


_STABILITY_TOLERANCE = 1e-9
"""A closed loop with a pole within this distance of the unit circle is refused as not stable.

Two scales bound it. Below: the eigenvalues of the loop's transition matrix (order n ≲ 20,
entries O(1)) are accurate to about n·eps·‖A‖ ≈ 1e-14, so the verdict of a loop 1e-9 inside the
circle does not change between processors or BLAS builds. Above: a pole at 1 − 1e-9 decays with
the time constant 1/(1e-9·fs) ≈ 5e5 s at 2048 Hz, so refusing it loses no loop that settles
within any test's duration.
"""


def check_closed_loop_stability(table, controller) -> float:
    """Raise :class:`~stst.errors.StabilityError` unless the sampled loop is asymptotically stable.

    Parameters
    ----------
    table : stst.table.ShakingTable
    controller : PIDController or TVCController

    Returns
    -------
    float
        The spectral radius of the closed loop (< 1).

    Examples
    --------
    >>> from stst.table import paper_table
    >>> from stst.control.tvc import TVCController, TVCGains
    >>> bad = TVCController(TVCGains(5.0, 0.0, 0.0, 5.0, 0.0, 0.0), fs=2048.0)
    >>> check_closed_loop_stability(paper_table(), bad)
    Traceback (most recent call last):
    ...
    stst.errors.StabilityError: gains: expected a stable closed loop (all discrete poles inside the unit circle; pass allow_unstable=True to run anyway), got largest |pole| = 1.03033
    """
    radius = spectral_radius(discrete_closed_loop(table, controller))
    if radius >= 1.0 - _STABILITY_TOLERANCE:
        raise StabilityError(
            "gains",
            "a stable closed loop (all discrete poles inside the unit circle; "
            "pass allow_unstable=True to run anyway)",
            Described(f"largest |pole| = {radius:.6g}"),
        )
    return radius


def open_loop(table, controller: PIDController | TVCController) -> control.StateSpace:
    """The sampled loop broken at the valve command: L = −K_y · P, u → u.

    P is the ZOH table from u [V] to the measured (y, ẏ, ÿ) in mm units and
    K_y the controller's response to them (as implemented), so that the closed
    loop of :func:`discrete_closed_loop` has the return difference 1 + L.

    Parameters
    ----------
    table : stst.table.ShakingTable
    controller : PIDController or TVCController

    Returns
    -------
    control.StateSpace
        SISO, dt = 1/fs.

    Examples
    --------
    >>> from stst.table import paper_table
    >>> from stst.control.pid import PIDController, PIDGains
    >>> open_loop(paper_table(), PIDController(PIDGains(kp=0.5), 2048.0)).ninputs
    1
    """
    if not isinstance(controller, PIDController | TVCController):
        raise ParameterError("controller", "a PIDController or TVCController", controller)
    plant = table.linear_model()
    ap, bp, cp = plant.A, plant.B[:, :1], plant.C
    ac, bc, cc, dc = controller.linear_matrices()
    n_p, n_c = ap.shape[0], ac.shape[0]
    a = np.zeros((n_p + n_c, n_p + n_c))
    a[:n_p, :n_p] = ap
    a[n_p:, :n_p] = bc[:, 3:] @ cp
    a[n_p:, n_p:] = ac
    b = np.vstack([bp, np.zeros((n_c, 1))])
    c = -np.hstack([dc[:, 3:] @ cp, cc])
    return control.ss(a, b, c, np.zeros((1, 1)), table.dt)


def _loop_value(a, b, c, dt, omega):
    z = np.exp(1j * omega * dt)
    return complex((c @ np.linalg.solve(z * np.eye(a.shape[0]) - a, b))[0, 0])


def gain_margin(table, controller: PIDController | TVCController) -> float:
    """Gain margin of the sampled loop broken at the valve command.

    The factor by which the loop gain can grow before the closed loop becomes
    unstable, read at the phase crossovers (L real and negative) of the
    open loop :func:`open_loop` up to the Nyquist frequency. Meaningful for
    loops whose open loop is stable apart from the plant's integrator (the
    PID); a VPF loop's open loop is unstable.

    Parameters
    ----------
    table : stst.table.ShakingTable
    controller : PIDController or TVCController

    Returns
    -------
    float
        min 1/|L| over the phase crossovers (``inf`` if none).

    Examples
    --------
    >>> from stst.table import PlantParameters, ShakingTable
    >>> from stst.control.pid import PIDController, PIDGains
    >>> p = PlantParameters(34.0, 500.0, 0.05)   # continuous: 2 ξ0 ω0/(Kv Kp) = 2.94
    >>> round(gain_margin(ShakingTable(p, 2048.0), PIDController(PIDGains(kp=0.5), 2048.0)), 2)
    2.93
    """
    loop = open_loop(table, controller)
    a, b, c, dt = loop.A, loop.B, loop.C, loop.dt
    omega = np.geomspace(1e-2, math.pi / dt * (1 - 1e-6), 4000)
    lam, vec = np.linalg.eig(a)
    left, right = (c @ vec)[0], np.linalg.solve(vec, b)[:, 0]
    lv = (left * right) @ (1.0 / (np.exp(1j * omega * dt)[None, :] - lam[:, None]))
    margin = math.inf
    for k in np.nonzero(np.sign(lv.imag[:-1]) * np.sign(lv.imag[1:]) < 0)[0]:
        w = scipy.optimize.brentq(lambda x: _loop_value(a, b, c, dt, x).imag, omega[k], omega[k + 1])
        value = _loop_value(a, b, c, dt, w)
        if value.real < 0.0:
            margin = min(margin, 1.0 / abs(value))
    return margin
