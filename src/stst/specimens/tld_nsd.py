"""Equivalent nonlinear-stiffness-damping (NSD) TMD of Yu, Wakahara & Reed (1999).

Yu et al. (1999, *Earthquake Engng Struct. Dyn.* 28:671–686) replace a shallow
rectangular TLD by a TMD whose stiffness and damping depend on the
non-dimensional excitation amplitude ``Λ = A/L`` (table displacement amplitude
over tank length), fitted to their experiments as power laws

    κ = ω_d / ω_1 = a_κ Λ^b_κ,      ζ_d = a_ζ Λ^b_ζ

with ``ω_1`` the linear sloshing frequency. Defaults (``a_κ, b_κ) = (1.075,
0.007)`` and ``(a_ζ, b_ζ) = (0.52, 0.35)`` are **from memory, unverified**:
treat them as parameters. The amplitude is fixed per model (an equivalent
linearisation for one excitation level), so the TMD is linear in time and is
integrated exactly (first-order hold). Effective mass (``mass_model``):
``"water"`` puts the whole water mass in the TMD (as we recall Yu et al. did);
``"first-mode"`` uses the first modal mass ``m_1`` and lets ``m_w − m_1`` move
rigidly. Either way ``F → m_w a`` at low frequency.

Validity: shallow tanks and the fitted amplitude range (taken as
0.003 ≤ Λ ≤ 0.1, unverified). The fits describe *hardening*; a tank deeper than
the critical ratio h/L ≈ 0.337 (k h = 1.058, Tadjbakhsh & Keller 1960) softens,
so a :class:`~stst.specimens.base.ModelValidityWarning` is issued there (the
paper's tank, h/L = 0.44, gets it). ``h/L > 1`` is refused.

Examples
--------
>>> import warnings
>>> from stst.specimens import NSDTLD, Tank
>>> nsd = NSDTLD(Tank(0.4, 0.6, 0.04), amplitude=0.004)
>>> round(nsd.frequency_ratio, 4), round(nsd.damping_ratio, 4)
(1.0409, 0.1038)
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np

from stst.errors import Described, ParameterError, check_choice, check_finite_array, check_positive
from stst.forms import UnitForm
from stst.specimens.base import ModelValidityWarning, Specimen
from stst.specimens.linear import LinearOscillator
from stst.specimens.tank import Tank, force_ratio

__all__ = ["NSDTLD"]

MASS_MODELS = ("water", "first-mode")
AMPLITUDE_RANGE = (0.003, 0.1)
SOFTENING_DEPTH_RATIO = 1.058 / math.pi
MAX_DEPTH_RATIO = 1.0


class NSDTLD(Specimen):
    """Yu et al. (1999) equivalent TMD of one tank at one excitation amplitude.

    Parameters
    ----------
    tank : Tank
        Geometry and liquid.
    amplitude : float
        Table displacement amplitude ``A`` the model is linearised for [m], > 0.
    mass_model : {"water", "first-mode"}, optional
        Mass of the equivalent TMD (module notes); default "water".
    frequency_law : (float, float), optional
        ``(a_κ, b_κ)`` of ``κ = a_κ Λ^b_κ``; default (1.075, 0.007), unverified.
    damping_law : (float, float), optional
        ``(a_ζ, b_ζ)`` of ``ζ = a_ζ Λ^b_ζ``; default (0.52, 0.35), unverified.

    Examples
    --------
    >>> import pytest
    >>> from stst.specimens import paper_tank
    >>> with pytest.warns(ModelValidityWarning):
    ...     nsd = NSDTLD(paper_tank(), amplitude=0.002)
    >>> round(nsd.omega, 2)
    18.21
    """

    def __init__(
        self,
        tank: Tank,
        *,
        amplitude: float,
        mass_model: str = "water",
        frequency_law: tuple[float, float] = (1.075, 0.007),
        damping_law: tuple[float, float] = (0.52, 0.35),
    ):
        if not isinstance(tank, Tank):
            raise ParameterError("tank", "a Tank", tank)
        ratio = tank.depth_ratio
        if ratio > MAX_DEPTH_RATIO:
            raise ParameterError(
                "tank", f"a depth ratio h/L <= {MAX_DEPTH_RATIO:g}", Described(f"h/L = {ratio:.3g}")
            )
        self.tank = tank
        self.amplitude = check_positive("amplitude", amplitude)
        self.mass_model = check_choice("mass_model", mass_model, MASS_MODELS)
        fk = check_finite_array("frequency_law", frequency_law, shape=(2,))
        fz = check_finite_array("damping_law", damping_law, shape=(2,))
        lam = self.amplitude / tank.length
        if ratio > SOFTENING_DEPTH_RATIO:
            warnings.warn(
                f"NSDTLD: h/L = {ratio:.3g} is above the critical depth ratio {SOFTENING_DEPTH_RATIO:.3f}; "
                "the tank softens with amplitude while the Yu et al. (1999) fits harden",
                ModelValidityWarning,
                stacklevel=2,
            )
        if not AMPLITUDE_RANGE[0] <= lam <= AMPLITUDE_RANGE[1]:
            warnings.warn(
                f"NSDTLD: amplitude ratio A/L = {lam:.3g} is outside the fitted range "
                f"[{AMPLITUDE_RANGE[0]:g}, {AMPLITUDE_RANGE[1]:g}]",
                ModelValidityWarning,
                stacklevel=2,
            )
        self.frequency_ratio = float(fk[0] * lam ** fk[1])
        self.damping_ratio = float(fz[0] * lam ** fz[1])
        omega_1 = float(tank.frequencies(1)[0])
        self.omega = self.frequency_ratio * omega_1
        fraction = 1.0 if self.mass_model == "water" else float(tank.mass_fractions(1)[0])
        self.effective_mass = fraction * tank.water_mass
        self._rigid_mass = tank.water_mass - self.effective_mass
        self._tmd = LinearOscillator(
            self.effective_mass,
            self.effective_mass * self.omega**2,
            2.0 * self.damping_ratio * self.omega * self.effective_mass,
            attachment="table",
        )

    @property
    def mass(self) -> float:
        """Water mass [kg]."""
        return self.tank.water_mass

    def frequency_response(self, frequency: float | np.ndarray) -> np.ndarray:
        """Analytic ``F/(m_w a)`` at ``frequency`` [Hz] (complex).

        Parameters
        ----------
        frequency : float or array_like
            Excitation frequency [Hz].

        Returns
        -------
        numpy.ndarray of complex
        """
        mu = self.effective_mass / self.tank.water_mass
        return force_ratio(frequency, [mu], [self.omega], [self.damping_ratio])

    def specimen_form(self, dt: float) -> UnitForm:
        """The equivalent TMD's form, with the rigid part of the water on the table (:class:`~stst.forms.UnitForm`).

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> NSDTLD(paper_tank(), amplitude=0.01).specimen_form(1 / 2048).phi.shape
        (2, 2)
        """
        return dataclasses.replace(self._tmd.specimen_form(dt), direct=(0.0, 0.0, self._rigid_mass))

    def reset(self, dt: float) -> None:
        """Precompute the exact FOH step and put the water at rest."""
        super().reset(dt)
        self._tmd.reset(dt)

    def step(self, d: float, v: float, a: float) -> float:
        """Return the base shear [N] (see :class:`~stst.specimens.base.Specimen`)."""
        return self._rigid_mass * a + self._tmd.step(d, v, a)
