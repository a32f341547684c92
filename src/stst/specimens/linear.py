"""Linear mass–spring–damper specimens, including the vRTHS benchmark's.

Two ways a single mass ``m`` with spring ``k`` and dashpot ``c`` can sit on the
table (``attachment``):

``"table"``
    The spring and dashpot join the mass to the table (a tuned mass damper).
    With ``z`` the mass's displacement relative to the table,
    ``m z̈ + c ż + k z = −m a`` and ``F = −(k z + c ż) = m (a + z̈)``; integrated
    exactly for a first-order-hold table acceleration. ``F → m a`` at low frequency.
``"ground"``
    The mass moves with the table and the spring and dashpot join it to the
    fixed reaction (the laboratory), as in an actuator-driven specimen:
    ``F = m a + c v + k d`` with ``d`` measured from the spring's unstretched
    position. Stateless. This is the experimental substructure of the vRTHS
    benchmark (Silva, Dyke et al. 2020), :func:`vrths_specimen`.

Examples
--------
>>> from stst.specimens import LinearOscillator
>>> s = LinearOscillator(2.0, 800.0, 4.0, attachment="ground")
>>> s.reset(0.01)
>>> s.step(0.001, 0.1, 1.0)
3.2
"""

from __future__ import annotations

import math

import numpy as np

from stst.arith import foh_update
from stst.errors import check_choice, check_nonnegative, check_positive
from stst.forms import UnitForm
from stst.specimens.base import Specimen, foh_matrices

__all__ = ["LinearOscillator", "vrths_specimen"]

ATTACHMENTS = ("table", "ground")


class LinearOscillator(Specimen):
    """A linear single-mass specimen: a TMD on the table or a grounded oscillator.

    Parameters
    ----------
    mass : float
        Mass [kg], > 0.
    stiffness : float
        Spring stiffness [N/m], > 0.
    damping : float
        Dashpot coefficient [N·s/m], >= 0.
    attachment : {"table", "ground"}, optional
        What the spring and dashpot join the mass to (module notes); default "table".

    Examples
    --------
    >>> tmd = LinearOscillator(1.0, 100.0, 0.0)
    >>> tmd.omega
    10.0
    >>> tmd.reset(0.001)
    >>> tmd.step(0.0, 0.0, 5.0) == 0.0  # at rest relative to the table: spring unstretched
    True
    """

    def __init__(self, mass: float, stiffness: float, damping: float, *, attachment: str = "table"):
        self._mass = check_positive("mass", mass)
        self.stiffness = check_positive("stiffness", stiffness)
        self.damping = check_nonnegative("damping", damping)
        self.attachment = check_choice("attachment", attachment, ATTACHMENTS)

    @property
    def mass(self) -> float:
        """Mass [kg]."""
        return self._mass

    @property
    def omega(self) -> float:
        """Natural frequency ``√(k/m)`` [rad/s]."""
        return math.sqrt(self.stiffness / self._mass)

    @property
    def damping_ratio(self) -> float:
        """``c / (2 √(k m))``."""
        return self.damping / (2.0 * math.sqrt(self.stiffness * self._mass))

    def specimen_form(self, dt: float) -> UnitForm:
        """Stateless on the ground (F = k d + c v + m a), else its exact FOH step (:class:`~stst.forms.UnitForm`).

        Examples
        --------
        >>> LinearOscillator(2.0, 800.0, 4.0).specimen_form(0.001).phi.shape
        (2, 2)
        """
        if self.attachment == "ground":
            return UnitForm(direct=(self.stiffness, self.damping, self.mass))
        A = np.array([[0.0, 1.0], [-self.stiffness / self.mass, -self.damping / self.mass]])
        phi, g0, g1 = foh_matrices(A, [[0.0], [-1.0]], dt)
        row = np.array([-self.stiffness, -self.damping])
        return UnitForm(direct=(0.0, 0.0, 0.0), phi=phi, g0=g0[:, 0], g1=g1[:, 0], row=row)

    def reset(self, dt: float) -> None:
        """Precompute the exact FOH step (``"table"``) and put the mass at rest."""
        super().reset(dt)
        if self.attachment == "table":
            A = np.array([[0.0, 1.0], [-self.stiffness / self._mass, -self.damping / self._mass]])
            phi, g0, g1 = foh_matrices(A, [[0.0], [-1.0]], self.dt)
            self._phi, self._g0, self._g1 = phi, g0[:, 0], g1[:, 0]
        self._x = np.zeros(2)
        self._a_prev: float | None = None

    def step(self, d: float, v: float, a: float) -> float:
        """Return the base shear [N] (see :class:`~stst.specimens.base.Specimen`)."""
        if self.attachment == "ground":
            return self._mass * a + self.damping * v + self.stiffness * d
        if self._a_prev is not None:
            self._x = foh_update(self._phi, self._g0, self._g1, self._x, self._a_prev, a)
        self._a_prev = a
        return -(self.stiffness * float(self._x[0]) + self.damping * float(self._x[1]))


def vrths_specimen() -> LinearOscillator:
    """The vRTHS benchmark's experimental substructure (Silva, Dyke et al. 2020).

    ``m_e = 29.13 kg``, ``k_e = 1.19e6 N/m``, ``ζ_e = 0.0097``,
    ``c_e = 2 ζ_e √(k_e m_e)``, driven by the actuator (``attachment="ground"``).

    Returns
    -------
    LinearOscillator

    Examples
    --------
    >>> s = vrths_specimen()
    >>> round(s.damping, 2), round(s.damping_ratio, 4)
    (114.22, 0.0097)
    """
    m, k, zeta = 29.13, 1.19e6, 0.0097
    return LinearOscillator(m, k, 2.0 * zeta * math.sqrt(k * m), attachment="ground")
