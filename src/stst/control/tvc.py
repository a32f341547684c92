"""Three-variable control (TVC) with velocity positive feedback (paper §3, Table 1).

Control law, all quantities in laboratory units (mm, mm/s, mm/s², V):

    u = Kdr r + Kvr ṙ + Kar r̈ − (Kdf y + Kvf ẏ + Kaf ÿ)

r, ṙ, r̈ are the explicit targets from the command profile (not derivatives of a
displacement), y, ẏ, ÿ the measured table motion. With this sign convention a
*negative* Kvf is velocity positive feedback (VPF), written as in Table 1:
Kvf = −0.02 V/(mm/s) (the paper's Eqs. 16–18 write the same loop with −Kvf).

Examples
--------
>>> tvc = TVCController(TABLE1_GAINS, fs=2048.0)
>>> round(tvc.step((0.002, 0.0, 0.0), (0.0, 0.0, 0.0)), 6)   # Kdr · 2 mm
0.4
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stst.errors import ParameterError, check_finite_array, check_positive
from stst.forms import ControllerForm
from stst.units import m_to_mm

__all__ = ["TVCGains", "TVCController", "TABLE1_GAINS", "tvc_command"]

_GAIN_NAMES = ("kdf", "kvf", "kaf", "kdr", "kvr", "kar")


@dataclass(frozen=True)
class TVCGains:
    """Feedback and feedforward gains of the three-variable controller.

    Parameters
    ----------
    kdf : float
        Displacement feedback [V/mm].
    kvf : float
        Velocity feedback [V/(mm/s)]; negative for velocity positive feedback.
    kaf : float
        Acceleration feedback [V/(mm/s²)].
    kdr : float
        Displacement feedforward [V/mm].
    kvr : float
        Velocity feedforward [V/(mm/s)].
    kar : float
        Acceleration feedforward [V/(mm/s²)].

    Examples
    --------
    >>> TVCGains.from_sequence([0.2, -0.02, 6e-5, 0.2, 0.0079, 0.0]) == TABLE1_GAINS
    True
    """

    kdf: float
    kvf: float
    kaf: float
    kdr: float
    kvr: float
    kar: float

    def __post_init__(self) -> None:
        for name in _GAIN_NAMES:
            value = getattr(self, name)
            if isinstance(value, bool) or not np.isfinite(float(value)):
                raise ParameterError(name, "a finite number", value)
            object.__setattr__(self, name, float(value))

    @classmethod
    def from_sequence(cls, values) -> TVCGains:
        """Build from ``[Kdf, Kvf, Kaf, Kdr, Kvr, Kar]`` (the order of Table 1).

        Parameters
        ----------
        values : sequence of 6 floats

        Returns
        -------
        TVCGains

        Examples
        --------
        >>> TVCGains.from_sequence([1, 0, 0, 1, 0, 0]).kdf
        1.0
        """
        array = check_finite_array("gains", values, shape=(6,))
        return cls(*array.tolist())

    @property
    def is_vpf(self) -> bool:
        """True for velocity positive feedback (Kvf < 0).

        Examples
        --------
        >>> TABLE1_GAINS.is_vpf
        True
        """
        return self.kvf < 0.0

    def to_dict(self) -> dict[str, float]:
        """Return the six gains as a dict in Table 1 order.

        Returns
        -------
        dict

        Examples
        --------
        >>> list(TABLE1_GAINS.to_dict())
        ['kdf', 'kvf', 'kaf', 'kdr', 'kvr', 'kar']
        """
        return {name: getattr(self, name) for name in _GAIN_NAMES}

    def as_row(self) -> np.ndarray:
        """Static gain row on ``[r, ṙ, r̈, y, ẏ, ÿ]``: ``[Kdr, Kvr, Kar, −Kdf, −Kvf, −Kaf]``.

        Returns
        -------
        numpy.ndarray

        Examples
        --------
        >>> TVCGains(1, 2, 3, 4, 5, 6).as_row().tolist()
        [4.0, 5.0, 6.0, -1.0, -2.0, -3.0]
        """
        g = self
        return np.array([g.kdr, g.kvr, g.kar, -g.kdf, -g.kvf, -g.kaf])


TABLE1_GAINS = TVCGains(kdf=0.2, kvf=-0.02, kaf=0.00006, kdr=0.2, kvr=0.0079, kar=0.0)
"""The paper's Table 1 (TVCM-VPF), laboratory units V/mm, V/(mm/s), V/(mm/s²)."""


def tvc_command(reference_mm, measured_mm, row: np.ndarray, limit: float) -> float:
    """The TVC law on lab-unit floats, clipped to ±``limit``.

    Parameters
    ----------
    reference_mm, measured_mm : sequence of 3 floats
        ``(d, v, a)`` in mm, mm/s, mm/s².
    row : numpy.ndarray
        :meth:`TVCGains.as_row`.
    limit : float
        Command limit [V] (``math.inf`` for none).

    Returns
    -------
    float

    Examples
    --------
    >>> tvc_command((1.0, 0, 0), (0.5, 0, 0), TVCGains(1, 0, 0, 1, 0, 0).as_row(), math.inf)
    0.5
    """
    u = (
        row[0] * reference_mm[0]
        + row[1] * reference_mm[1]
        + row[2] * reference_mm[2]
        + row[3] * measured_mm[0]
        + row[4] * measured_mm[1]
        + row[5] * measured_mm[2]
    )
    return max(-limit, min(limit, float(u)))


class TVCController:
    """Three-variable controller: feedforward on the targets, feedback on y, ẏ, ÿ.

    Parameters
    ----------
    gains : TVCGains
        Kdf, Kvf, Kaf, Kdr, Kvr, Kar in V/mm, V/(mm/s), V/(mm/s²).
    fs : float
        Sampling rate [Hz] (the law is static; fs documents the rate it runs at).
    command_limit_v : float or None, optional
        Output saturation ±u_max [V].

    Examples
    --------
    >>> tvc = TVCController(TVCGains(1, 0.1, 0, 1, 0, 0), fs=100.0)
    >>> round(tvc.step((0.0, 0.0, 0.0), (0.0, 0.01, 0.0)), 9)   # −Kvf · 10 mm/s
    -1.0
    """

    def __init__(self, gains: TVCGains, fs: float, *, command_limit_v: float | None = None):
        if not isinstance(gains, TVCGains):
            raise ParameterError("gains", "a TVCGains", gains)
        self.gains = gains
        self.fs = check_positive("fs", fs)
        self.dt = 1.0 / self.fs
        self.command_limit_v = (
            None if command_limit_v is None else check_positive("command_limit_v", command_limit_v)
        )
        self._row = gains.as_row()
        self._limit = math.inf if self.command_limit_v is None else self.command_limit_v

    def controller_form(self) -> ControllerForm:
        """Kind 1: the six gains of its row and the valve limit (:class:`~stst.forms.ControllerForm`).

        Examples
        --------
        >>> TVCController(TABLE1_GAINS, fs=2048.0).controller_form().kind
        1
        """
        return ControllerForm(1, np.array([*self._row, self._limit]))

    def reset(self) -> None:
        """Nothing to clear: the law is static (kept for the block interface).

        Examples
        --------
        >>> TVCController(TABLE1_GAINS, fs=2048.0).reset()
        """

    def step(self, reference, measurement) -> float:
        """Command for this sample.

        Parameters
        ----------
        reference : sequence of float
            Target ``(d, v, a)`` in SI from the command profile.
        measurement : sequence of float
            Measured ``(d, v, a, ...)`` in SI (a TableMeasurement qualifies).

        Returns
        -------
        float
            Command u [V].

        Examples
        --------
        >>> TVCController(TABLE1_GAINS, fs=2048.0).step((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        0.0
        """
        r = (m_to_mm(reference[0]), m_to_mm(reference[1]), m_to_mm(reference[2]))
        y = (m_to_mm(measurement[0]), m_to_mm(measurement[1]), m_to_mm(measurement[2]))
        return tvc_command(r, y, self._row, self._limit)

    def linear_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The law as a stateless discrete ``(A, B, C, D)`` on ``[r, ṙ, r̈, y, ẏ, ÿ]``.

        Returns
        -------
        A, B, C, D : numpy.ndarray

        Examples
        --------
        >>> A, B, C, D = TVCController(TABLE1_GAINS, fs=2048.0).linear_matrices()
        >>> A.shape, D.shape
        ((0, 0), (1, 6))
        """
        return np.zeros((0, 0)), np.zeros((0, 6)), np.zeros((1, 0)), self._row[None, :].copy()
