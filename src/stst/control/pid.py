"""Discrete PID on the displacement error, with derivative filter and anti-windup.

Per sample k, with e_k = r_k − y_k in mm (reference and measured displacement):

    I_k = I_{k−1} + Ki Δt e_k                                   (backward Euler)
    D_k = Tf/(Tf+Δt) D_{k−1} + Kd/(Tf+Δt) (e_k − e_{k−1})       (filtered derivative)
    u_k = Kp e_k + I_k + D_k + Kvff ṙ_k                         [V]

so that C(z) = Kp + Ki Δt z/(z − 1) + Kd (z − 1)/((Tf + Δt) z − Tf) on the
error, plus the optional velocity feedforward Kvff on the reference velocity ṙ
[mm/s] from the command profile (as industrial servo controllers, e.g. MTS,
combine them). With a command limit the output is clipped to ±u_max and the
integrator is clamped (it keeps I_{k−1}) while the output is saturated in the
direction of the error.

Velocity feedforward on the integrating plant. At low frequency W0 ≈ Kv/s, so
the P loop with feedforward is

    y/r = (Kv Kvff s + Kv Kp)/(s + Kv Kp)

whose delay, 1/(Kv Kp) without feedforward, vanishes for Kvff = 1/Kv (y/r → 1):
the feedforward supplies the valve opening the reference velocity needs, and the
error no longer has to. :data:`PAPER_PID_VFF_GAINS` is that design.

Examples
--------
>>> pid = PIDController(PIDGains(kp=0.5), fs=2048.0)
>>> pid.step((0.001, 0.0, 0.0), (0.0, 0.0, 0.0))    # 1 mm error → 0.5 V
0.5
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from stst.errors import ParameterError, check_nonnegative, check_positive
from stst.forms import ControllerForm
from stst.table import PAPER_PLANT
from stst.units import m_to_mm

__all__ = ["PIDGains", "PIDController", "PAPER_PID_GAINS", "PAPER_PID_VFF_GAINS", "pid_update"]


@dataclass(frozen=True)
class PIDGains:
    """Gains of the displacement PID, in laboratory units.

    Parameters
    ----------
    kp : float
        Proportional gain [V/mm], > 0.
    ki : float, optional
        Integral gain [V/(mm·s)], ≥ 0 (default 0).
    kd : float, optional
        Derivative gain [V·s/mm], ≥ 0 (default 0).
    derivative_filter_s : float, optional
        Time constant Tf of the first-order derivative filter [s] (default 2 ms).
    kvff : float, optional
        Velocity feedforward on the reference velocity [V/(mm/s)], ≥ 0 (default 0: none).

    Examples
    --------
    >>> PIDGains(kp=0.5, ki=0.1).ki
    0.1
    >>> PIDGains(kp=0.5, kvff=0.03).kvff
    0.03
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    derivative_filter_s: float = 0.002
    kvff: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", check_positive("kp", self.kp))
        object.__setattr__(self, "ki", check_nonnegative("ki", self.ki))
        object.__setattr__(self, "kd", check_nonnegative("kd", self.kd))
        tf = check_nonnegative("derivative_filter_s", self.derivative_filter_s)
        object.__setattr__(self, "derivative_filter_s", tf)
        object.__setattr__(self, "kvff", check_nonnegative("kvff", self.kvff))

    def to_dict(self) -> dict[str, float]:
        """Return the gains as a dict.

        Returns
        -------
        dict

        Examples
        --------
        >>> sorted(PIDGains(kp=1.0).to_dict())
        ['derivative_filter_s', 'kd', 'ki', 'kp', 'kvff']
        """
        return {
            "kp": self.kp,
            "ki": self.ki,
            "kd": self.kd,
            "derivative_filter_s": self.derivative_filter_s,
            "kvff": self.kvff,
        }


PAPER_PID_GAINS = PIDGains(kp=0.531459)
"""PID gains of the paper's table (not published), fitted by
:func:`stst.experiments.sine.calibrate_paper_table` with the plant
:data:`stst.table.PAPER_PLANT`: Kp = 0.531 ± 0.014 V/mm is pinned by the PID
delay 48.41 ms at 2 Hz alone (the P loop's delay is ≈ 1/(Kv Kp) at low
frequency), with a gain margin of 2 on that plant. Ki = Kd = 0: the sine data
cannot separate them.

The PID amplitude and correlation columns of Table 2 are predictions, not fitted
(simulated 1.5/5.5/17.6/41.1 % and 98.5/94.5/82.1/58.0 % against the paper's
0.44/0.73/11.4/33.7 % and 99.34/98.95/83.81/65.32 % at 0.5/1/2/4 Hz): Eq. 10 with
Table 1's gains cannot match the PID and TVCM-VPF columns together, and the plant
is fitted to the TVCM-VPF column. The rejected alternative, a joint fit to the PID
column (Kp = 0.592 V/mm with Kv = 34.22 (mm/s)/V, ω0 = 102.2 rad/s, ξ0 = 0.107),
wrecks the TVCM-VPF column (27 % at 4 Hz, 2.7× at 7.8 Hz)."""

PAPER_PID_VFF_GAINS = PIDGains(kp=PAPER_PID_GAINS.kp, kvff=1.0 / PAPER_PLANT.kv)
"""The paper PID (:data:`PAPER_PID_GAINS`) with the ideal velocity feedforward of an
integrating plant, Kvff = 1/Kv = 0.0294 V/(mm/s) for :data:`stst.table.PAPER_PLANT`.

It cancels the integrator lag at low frequency (module docstring: y/r → 1 for
W0 ≈ Kv/s). A design rule, not a fit: the paper's PID STST mentions "the
displacement overshoot caused by velocity feedforward compensation" (§4.3) but
publishes no gains."""


def pid_update(
    e: float,
    e_prev: float,
    integral: float,
    derivative: float,
    kp: float,
    ki_dt: float,
    filt_a: float,
    filt_b: float,
    limit: float,
    feedforward: float = 0.0,
) -> tuple[float, float, float]:
    """One PID sample on plain floats; returns ``(u, integral, derivative)``.

    Parameters
    ----------
    e, e_prev : float
        Error now and one sample earlier [mm].
    integral, derivative : float
        Integrator and filtered-derivative states from the previous sample [V].
    kp : float
        Proportional gain [V/mm].
    ki_dt : float
        Ki·Δt [V/mm].
    filt_a, filt_b : float
        Tf/(Tf+Δt) and Kd/(Tf+Δt).
    limit : float
        Command limit [V] (``math.inf`` for none).
    feedforward : float, optional
        Feedforward command added before the limit [V] (default 0).

    Returns
    -------
    tuple of float

    Examples
    --------
    >>> pid_update(1.0, 0.0, 0.0, 0.0, 2.0, 0.1, 0.0, 0.0, math.inf)
    (2.1, 0.1, 0.0)
    """
    derivative = filt_a * derivative + filt_b * (e - e_prev)
    candidate = integral + ki_dt * e
    u = kp * e + candidate + derivative + feedforward
    if abs(u) > limit:
        if u * e > 0.0:  # integrating would push further into saturation: clamp
            candidate = integral
            u = kp * e + candidate + derivative + feedforward
        u = max(-limit, min(limit, u))
    return u, candidate, derivative


class PIDController:
    """Discrete PID acting on the displacement error only (paper §3.2).

    Parameters
    ----------
    gains : PIDGains
        Kp [V/mm], Ki [V/(mm·s)], Kd [V·s/mm], Tf [s], Kvff [V/(mm/s)].
    fs : float
        Sampling rate [Hz].
    command_limit_v : float or None, optional
        Output saturation ±u_max [V], with integrator clamping.

    Examples
    --------
    >>> pid = PIDController(PIDGains(kp=1.0, ki=2048.0), fs=2048.0)
    >>> pid.step((0.001, 0.0, 0.0), (0.0, 0.0, 0.0))   # 1 V (P) + 1 V (I)
    2.0
    """

    def __init__(self, gains: PIDGains, fs: float, *, command_limit_v: float | None = None):
        if not isinstance(gains, PIDGains):
            raise ParameterError("gains", "a PIDGains", gains)
        self.gains = gains
        self.fs = check_positive("fs", fs)
        self.dt = 1.0 / self.fs
        self.command_limit_v = (
            None if command_limit_v is None else check_positive("command_limit_v", command_limit_v)
        )
        tf = gains.derivative_filter_s
        self._filt_a = tf / (tf + self.dt)
        self._filt_b = gains.kd / (tf + self.dt)
        self._ki_dt = gains.ki * self.dt
        self._limit = math.inf if self.command_limit_v is None else self.command_limit_v
        self.reset()

    def controller_form(self) -> ControllerForm:
        """Kind 0: kp, ki·dt, the derivative filter's a and b, the valve limit, kvff (:class:`~stst.forms.ControllerForm`).

        Examples
        --------
        >>> PIDController(PIDGains(kp=1.0, ki=1.0), fs=100.0).controller_form().params[:2].tolist()
        [1.0, 0.01]
        """
        params = [self.gains.kp, self._ki_dt, self._filt_a, self._filt_b, self._limit, self.gains.kvff]
        return ControllerForm(0, np.array(params))

    def reset(self) -> None:
        """Clear the integrator, the derivative filter and the stored error.

        Examples
        --------
        >>> pid = PIDController(PIDGains(kp=1.0, ki=1.0), fs=100.0)
        >>> _ = pid.step((1.0, 0, 0), (0.0, 0, 0))
        >>> pid.reset()
        >>> pid.step((0.0, 0, 0), (0.0, 0, 0))
        0.0
        """
        self._integral = 0.0
        self._derivative = 0.0
        self._e_prev = 0.0

    def step(self, reference, measurement) -> float:
        """Command for this sample.

        Parameters
        ----------
        reference : sequence of float
            Target ``(d, v, a)`` in SI; d for the error, v for the velocity feedforward.
        measurement : sequence of float
            Measured ``(d, v, a, ...)`` in SI (a TableMeasurement qualifies).

        Returns
        -------
        float
            Command u [V].

        Examples
        --------
        >>> PIDController(PIDGains(kp=2.0), fs=100.0).step((0.0, 0, 0), (0.001, 0, 0))
        -2.0
        >>> PIDController(PIDGains(kp=2.0, kvff=0.5), fs=100.0).step((0.0, 0.004, 0), (0.0, 0, 0))
        2.0
        """
        e = m_to_mm(reference[0] - measurement[0])
        feedforward = self.gains.kvff * m_to_mm(reference[1]) if self.gains.kvff else 0.0
        u, self._integral, self._derivative = pid_update(
            e,
            self._e_prev,
            self._integral,
            self._derivative,
            self.gains.kp,
            self._ki_dt,
            self._filt_a,
            self._filt_b,
            self._limit,
            feedforward,
        )
        self._e_prev = e
        return u

    def linear_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The unsaturated controller as discrete ``(A, B, C, D)`` in laboratory units.

        States ``[I]`` (when Ki > 0) and ``[D, e_prev]`` (when Kd > 0); inputs ``[r, ṙ, r̈, y, ẏ, ÿ]`` (mm, mm/s, mm/s²);
        output u [V]. The velocity feedforward is the ṙ entry of D.

        Returns
        -------
        A, B, C, D : numpy.ndarray

        Examples
        --------
        >>> A, B, C, D = PIDController(PIDGains(kp=0.5), fs=100.0).linear_matrices()
        >>> D.tolist()
        [[0.5, 0.0, 0.0, -0.5, 0.0, 0.0]]
        >>> PIDController(PIDGains(kp=0.5, kvff=0.03), fs=100.0).linear_matrices()[3].tolist()
        [[0.5, 0.03, 0.0, -0.5, 0.0, 0.0]]
        """
        a, b, ki_dt = self._filt_a, self._filt_b, self._ki_dt
        selector = np.array([[1.0, 0.0, 0.0, -1.0, 0.0, 0.0]])
        blocks_a, blocks_b, blocks_c = [], [], []
        if ki_dt > 0.0:  # integrator state I
            blocks_a.append(np.array([[1.0]]))
            blocks_b.append(np.array([[ki_dt]]))
            blocks_c.append(np.array([[1.0]]))
        if b > 0.0:  # filtered derivative D and previous error
            blocks_a.append(np.array([[a, -b], [0.0, 0.0]]))
            blocks_b.append(np.array([[b], [1.0]]))
            blocks_c.append(np.array([[a, -b]]))
        amat = scipy.linalg.block_diag(*blocks_a) if blocks_a else np.zeros((0, 0))
        b_err = np.vstack(blocks_b) if blocks_b else np.zeros((0, 1))
        cmat = np.hstack(blocks_c) if blocks_c else np.zeros((1, 0))
        d_err = self.gains.kp + ki_dt + b
        dmat = d_err * selector
        dmat[0, 1] += self.gains.kvff
        return amat, b_err @ selector, cmat, dmat
