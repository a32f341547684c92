"""Linear multimodal potential-flow TLD: the default model of the paper's tank.

Equations (see :mod:`stst.specimens.tank`): ``N`` sloshing modes, each an
oscillator driven by the table acceleration ``a``,

    q̈_n + 2 ζ_n ω_n q̇_n + ω_n² q_n = −a,            n = 1 … N

with ``q_n`` the modal mass's displacement relative to the tank, and the base shear

    F = m_0 a − Σ m_n (ω_n² q_n + 2 ζ_n ω_n q̇_n),     m_0 = m_w − Σ m_n

(``m_0``: the rigidly moving remainder), i.e. ``F = m_w a + Σ m_n q̈_n``. The
state is advanced exactly for a table acceleration that is linear between
samples (first-order hold, :func:`~stst.specimens.base.foh_matrices`).

Validity: potential flow, linear free-surface conditions, no breaking: any depth
ratio, but only small waves. The wall elevation ``η(0) = −Σ c_n q_n`` is checked
at every step and a :class:`~stst.specimens.base.ModelValidityWarning` is issued
once (per ``reset``) when ``|η| > max_wave_ratio · h`` (default 0.3).

Optional amplitude-dependent damping of mode 1 (off by default):
``ζ_1(t) = ζ_1 + amplitude_damping · Â_1/h`` with ``Â_1 = c_1 √(q_1² + (q̇_1/ω_1)²)``
the instantaneous first-mode wall amplitude; the extra part is applied after the
exact linear step by scaling ``q̇_1`` by ``exp(−2 ζ_extra ω_1 dt)`` (first-order
operator splitting) and its force ``−2 m_1 ζ_extra ω_1 q̇_1`` is added. This is an
empirical law of our own (amplitude-proportional damping), not a published one.

Examples
--------
>>> from stst.specimens import LinearTLD, paper_tank
>>> tld = LinearTLD(paper_tank())
>>> round(float(tld.omegas[0]), 2), round(float(tld.mass_fractions[0]), 3)
(17.4, 0.514)
>>> tld.reset(1 / 2048)
>>> round(tld.step(0.0, 0.0, 1.0), 3)  # at rest: only the rigid remainder reacts
0.987
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from stst.arith import dot, foh_update
from stst.errors import ParameterError, check_finite_array, check_nonnegative, check_positive
from stst.forms import UnitForm
from stst.specimens.base import ModelValidityWarning, Specimen, foh_matrices
from stst.specimens.tank import Tank, force_ratio, wall_elevation_factors

__all__ = ["LinearTLD"]


class LinearTLD(Specimen):
    """Linear multimodal sloshing model of one rectangular tank (water only, no shell).

    Parameters
    ----------
    tank : Tank
        Geometry and liquid.
    n_modes : int, optional
        Number of sloshing modes ``N`` (default 10).
    damping_ratios : float or array_like of shape (n_modes,), optional
        Modal damping ratios; default: laminar boundary-layer damping
        (:func:`~stst.specimens.tank.boundary_layer_damping`) with ``surface_factor``.
    surface_factor : float, optional
        Surface-contamination weight ``S`` of the default damping (default 1).
    amplitude_damping : float, optional
        Coefficient of the amplitude-dependent extra damping of mode 1 (default 0: off).
    max_wave_ratio : float, optional
        Wall elevation over depth above which the model warns (default 0.3).

    Examples
    --------
    >>> tld = LinearTLD(Tank(0.09, 0.6, 0.04), n_modes=3, damping_ratios=0.01)
    >>> abs(complex(tld.frequency_response(0.0)))
    1.0
    """

    def __init__(
        self,
        tank: Tank,
        *,
        n_modes: int = 10,
        damping_ratios: float | np.ndarray | None = None,
        surface_factor: float = 1.0,
        amplitude_damping: float = 0.0,
        max_wave_ratio: float = 0.3,
    ):
        if not isinstance(tank, Tank):
            raise ParameterError("tank", "a Tank", tank)
        self.tank = tank
        self.omegas = tank.frequencies(n_modes)
        self.mass_fractions = tank.mass_fractions(n_modes)
        if damping_ratios is None:
            zeta = tank.damping_ratios(n_modes, surface_factor)
        else:
            zeta = check_finite_array("damping_ratios", np.broadcast_to(damping_ratios, (n_modes,)))
            if np.any(zeta < 0):
                raise ParameterError("damping_ratios", "values >= 0", damping_ratios)
        self.damping_ratios = zeta
        self.amplitude_damping = check_nonnegative("amplitude_damping", amplitude_damping)
        self.max_wave_ratio = check_positive("max_wave_ratio", max_wave_ratio)
        self._modal_masses = tank.water_mass * self.mass_fractions
        self._rigid_mass = tank.water_mass - float(self._modal_masses.sum())
        self._wall = wall_elevation_factors(tank.length, tank.depth, n_modes)
        n = self.omegas.size
        self._A = np.block(
            [
                [np.zeros((n, n)), np.eye(n)],
                [-np.diag(self.omegas**2), -np.diag(2 * self.damping_ratios * self.omegas)],
            ]
        )
        self._B = np.concatenate([np.zeros(n), -np.ones(n)])[:, None]
        # F = m_0 a - force_row @ x
        self._force_row = np.concatenate(
            [self._modal_masses * self.omegas**2, self._modal_masses * 2 * self.damping_ratios * self.omegas]
        )

    @property
    def mass(self) -> float:
        """Water mass [kg]."""
        return self.tank.water_mass

    @property
    def wall_elevation(self) -> float:
        """Free-surface elevation at the wall ``x = 0`` at the last sample [m]."""
        return -dot(self._wall, self._x[: self.omegas.size])

    def frequency_response(self, frequency: float | np.ndarray) -> np.ndarray:
        """Analytic small-amplitude ``F/(m_w a)`` at ``frequency`` [Hz] (complex).

        Uses the same ``N`` modes and damping ratios as the time stepping.

        Parameters
        ----------
        frequency : float or array_like
            Excitation frequency [Hz].

        Returns
        -------
        numpy.ndarray of complex
        """
        return force_ratio(frequency, self.mass_fractions, self.omegas, self.damping_ratios)

    def specimen_form(self, dt: float) -> UnitForm:
        """The modes' exact FOH step at ``dt`` and the force and wall rows (:class:`~stst.forms.UnitForm`).

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> form = LinearTLD(paper_tank(), n_modes=3).specimen_form(1 / 2048)
        >>> form.phi.shape, form.wall.size
        ((6, 6), 3)
        """
        phi, g0, g1 = foh_matrices(self._A, self._B, dt)
        amplitude = (0.0, 0.0, 0.0, 0.0, 0.0)
        if self.amplitude_damping != 0.0:
            coefficient = self.amplitude_damping * self._wall[0]
            amplitude = (
                coefficient,
                float(self.omegas[0]),
                dt,
                float(self._modal_masses[0]),
                self.tank.depth,
            )
        return UnitForm(
            direct=(0.0, 0.0, self._rigid_mass),
            phi=phi,
            g0=g0[:, 0],
            g1=g1[:, 0],
            row=-self._force_row,
            wall=self._wall,
            wave_limit=self.max_wave_ratio * self.tank.depth,
            warns=self,
            amplitude_damping=amplitude,
        )

    def reset(self, dt: float) -> None:
        """Precompute the exact FOH step for ``dt`` and put the water at rest."""
        super().reset(dt)
        phi, g0, g1 = foh_matrices(self._A, self._B, self.dt)
        self._phi, self._g0, self._g1 = phi, g0[:, 0], g1[:, 0]
        self._x = np.zeros(2 * self.omegas.size)
        self._a_prev: float | None = None
        self._warned = False

    def step(self, d: float, v: float, a: float) -> float:
        """Advance the modes (exact FOH) and return the base shear [N]."""
        if self._a_prev is not None:
            self._x = foh_update(self._phi, self._g0, self._g1, self._x, self._a_prev, a)
        self._a_prev = a
        extra = 0.0
        if self.amplitude_damping > 0.0:
            n, w1 = self.omegas.size, self.omegas[0]
            q1, v1 = self._x[0], self._x[n]
            r = v1 / w1  # √(q² + r²) as a sum of products, as the compiled loop forms it
            zeta_extra = self.amplitude_damping * self._wall[0] * math.sqrt(q1 * q1 + r * r) / self.tank.depth
            self._x[n] = v1 * math.exp(-2.0 * zeta_extra * w1 * self.dt)
            extra = 2.0 * self._modal_masses[0] * zeta_extra * w1 * self._x[n]
        force = self._rigid_mass * a - dot(self._force_row, self._x) - extra
        if not self._warned and abs(self.wall_elevation) > self.max_wave_ratio * self.tank.depth:
            self._warned = True
            self.warn_validity(abs(self.wall_elevation), stacklevel=3)
        return force

    def warn_validity(self, elevation: float, stacklevel: int = 2) -> None:
        """Warn that the wall wave ``elevation`` [m] is beyond the model's small-amplitude range.

        Issued once per :meth:`reset` by :meth:`step` (and by the compiled loop,
        which watches the same elevation).

        Parameters
        ----------
        elevation : float
            The first wall elevation beyond ``max_wave_ratio`` × depth [m].
        stacklevel : int
            As for :func:`warnings.warn`.

        Examples
        --------
        >>> import warnings
        >>> from stst.specimens import paper_tank
        >>> with warnings.catch_warnings(record=True) as caught:
        ...     warnings.simplefilter("always")
        ...     LinearTLD(paper_tank()).warn_validity(0.02)
        >>> str(caught[0].message)[:45]
        'LinearTLD: wall wave elevation 0.02 m exceeds'
        """
        warnings.warn(
            f"LinearTLD: wall wave elevation {elevation:.3g} m exceeds "
            f"{self.max_wave_ratio:g} x depth ({self.tank.depth:g} m); linear sloshing theory "
            "is outside its small-amplitude range",
            ModelValidityWarning,
            stacklevel=stacklevel,
        )
