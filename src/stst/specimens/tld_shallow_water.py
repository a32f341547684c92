"""Nonlinear shallow-water TLD in the manner of Sun et al. (1992).

Equations, in the tank's frame, for the free-surface elevation ``η(x, t)`` and
the depth-averaged velocity ``u(x, t)`` relative to the tank, ``0 ≤ x ≤ L``:

    ∂η/∂t + σ ∂((h + η) u)/∂x = 0
    ∂u/∂t + u ∂u/∂x + g_b ∂η/∂x = −λ u − a(t)

with the dispersion factor ``σ = tanh(k_1 h)/(k_1 h)``, ``k_1 = π/L``, which
makes the linear first-mode frequency exactly ``√(g k_1 tanh(k_1 h))``; walls
``u(0) = u(L) = 0``. Boundary-layer damping (Sun et al. 1992)
``λ = (1/(h + η)) √(ν ω_1/2) (1 + 2h/b + S)``, i.e. damping ratio
``ζ = λ/(2ω_1)`` at small amplitude (:attr:`ShallowWaterTLD.damping_ratio`).
We simplify Sun et al.'s φ and T_H depth functions to ``σ (h + η)`` and a plain
advection term.

Breaking (empirical, in the spirit of Sun et al. 1995; coefficient values are
from memory, **unverified**, so they are parameters): where the local
elevation exceeds ``breaking_threshold · h``, gravity is multiplied by
``breaking_frequency_factor²`` (``C_fr``, raising the wave celerity by
``C_fr``) and an extra damping ``breaking_damping · ω_1`` is added to ``λ``.

Scheme: staggered grid, ``N`` cells with ``η`` at the centres and ``u`` at the
faces (``u = 0`` on the two wall faces); continuity in flux form with the
upwind face depth ``h + η_upwind`` (the linear part ``h u`` is centred, so only
the nonlinear flux is upwinded), so the water volume ``Σ η Δx`` is conserved to round-off;
forward–backward time stepping (``η`` first, then ``u`` with the new ``η``),
Lax–Wendroff advection (centred, plus the ``u² Δt/2`` diffusion that makes the
explicit step stable; its numerical damping grows with the square of the wave
amplitude and is negligible at small amplitude), damping implicit. Stable for
``(c + |u|) Δt/Δx ≤ 1`` with ``c = C_fr √(σ g h)``; :meth:`reset` refuses a
sub-step above ``0.9 Δx/c`` with a :class:`~stst.errors.StabilityError`, and a
step whose velocities break the full condition is refused too. ``substeps``
splits each sample period. The table acceleration is taken linear between
samples (first-order hold) and evaluated at each sub-step's midpoint.

Base shear: the discrete momentum balance of the water,
``F = ρ b [Δx a (h + ½(η_0 + η_{N−1})) − Σ_faces (h + η̄)(g_b Δη + λ u Δx)]``
(the two half cells at the walls move with the tank; the sum telescopes to the
hydrostatic wall-pressure difference when ``g_b`` is uniform), which gives
``F = m_w a`` for a quasi-static tilt. In the linear limit the first mode holds
``8/π² ≈ 81 %`` of the water (potential flow: 51 % for the paper's tank).

Validity: shallow water, ``h/L ≲ 0.15``; a
:class:`~stst.specimens.base.ModelValidityWarning` is issued above it (the
paper's tank, h/L = 0.44, gets it) and ``h/L > 1`` is refused.

Examples
--------
>>> from stst.specimens import ShallowWaterTLD, Tank
>>> sw = ShallowWaterTLD(Tank(0.4, 0.6, 0.03), n_cells=20)
>>> sw.reset(1 / 512)
>>> round(sw.step(0.0, 0.0, 1.0), 3)  # at rest: only the two wall half-cells react
0.36
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from stst.arith import total
from stst.errors import (
    Described,
    ParameterError,
    StabilityError,
    check_integer,
    check_nonnegative,
    check_positive,
)
from stst.forms import TankForm
from stst.specimens.base import ModelValidityWarning, Specimen
from stst.specimens.tank import Tank, force_ratio, shallow_water_damping

__all__ = ["ShallowWaterTLD"]

VALID_DEPTH_RATIO = 0.15
MAX_DEPTH_RATIO = 1.0
COURANT_LIMIT = 0.9


class ShallowWaterTLD(Specimen):
    """Nonlinear shallow-water model of one rectangular tank (water only, no shell).

    Parameters
    ----------
    tank : Tank
        Geometry and liquid.
    n_cells : int, optional
        Number of cells ``N`` along the tank (default 40, >= 4).
    surface_factor : float, optional
        Surface-contamination term ``S`` of the damping (default 1).
    breaking_threshold : float, optional
        ``|η|/h`` above which a face is breaking (default 1.0, unverified).
    breaking_frequency_factor : float, optional
        ``C_fr`` >= 1 (default 1.05, unverified).
    breaking_damping : float, optional
        Extra damping where breaking, in units of ``ω_1`` (default 0.57, unverified).
    substeps : int, optional
        Sub-steps per sample period (default 1).

    Examples
    --------
    >>> sw = ShallowWaterTLD(Tank(0.4, 0.6, 0.03))
    >>> round(sw.omega_1, 4) == round(float(sw.tank.frequencies(1)[0]), 4)
    True
    """

    def __init__(
        self,
        tank: Tank,
        *,
        n_cells: int = 40,
        surface_factor: float = 1.0,
        breaking_threshold: float = 1.0,
        breaking_frequency_factor: float = 1.05,
        breaking_damping: float = 0.57,
        substeps: int = 1,
    ):
        if not isinstance(tank, Tank):
            raise ParameterError("tank", "a Tank", tank)
        ratio = tank.depth_ratio
        if ratio > MAX_DEPTH_RATIO:
            raise ParameterError(
                "tank", f"a depth ratio h/L <= {MAX_DEPTH_RATIO:g}", Described(f"h/L = {ratio:.3g}")
            )
        if ratio > VALID_DEPTH_RATIO:
            warnings.warn(
                f"ShallowWaterTLD: h/L = {ratio:.3g} is above the shallow-water range "
                f"(h/L <= {VALID_DEPTH_RATIO:g}); the first mode's mass and the wave shape are wrong "
                "(use LinearTLD for intermediate depth)",
                ModelValidityWarning,
                stacklevel=2,
            )
        self.tank = tank
        self.n_cells = check_integer("n_cells", n_cells, 4)
        self.substeps = check_integer("substeps", substeps, 1)
        self.breaking_threshold = check_positive("breaking_threshold", breaking_threshold)
        self.breaking_frequency_factor = check_positive(
            "breaking_frequency_factor", breaking_frequency_factor
        )
        if self.breaking_frequency_factor < 1.0:
            raise ParameterError("breaking_frequency_factor", "a number >= 1", breaking_frequency_factor)
        self.breaking_damping = check_nonnegative("breaking_damping", breaking_damping)
        k1 = math.pi / tank.length
        kh = k1 * tank.depth
        self.sigma = math.tanh(kh) / kh
        self.celerity = math.sqrt(self.sigma * tank.gravity * tank.depth)
        self.omega_1 = k1 * self.celerity
        self.damping_ratio = shallow_water_damping(
            tank.width, tank.depth, self.omega_1, viscosity=tank.viscosity, surface_factor=surface_factor
        )
        self._lambda_0 = 2.0 * self.damping_ratio * self.omega_1
        self.dx = tank.length / self.n_cells

    @property
    def mass(self) -> float:
        """Water mass [kg]."""
        return self.tank.water_mass

    @property
    def surface_elevation(self) -> np.ndarray:
        """``η`` at the cell centres at the last sample [m] (a copy)."""
        return self._eta.copy()

    @property
    def velocity(self) -> np.ndarray:
        """``u`` at the ``N + 1`` faces, walls included, at the last sample [m/s] (a copy)."""
        return self._u.copy()

    def max_dt(self) -> float:
        """Largest sample period :meth:`reset` accepts [s]: ``substeps · 0.9 Δx / (C_fr c)``."""
        return self.substeps * COURANT_LIMIT * self.dx / (self.breaking_frequency_factor * self.celerity)

    def specimen_form(self, dt: float) -> TankForm:
        """The shallow-water kernel's constants at ``dt`` and its state (η, u, g, λ) at rest (:class:`~stst.forms.TankForm`).

        Raises the refusal of :meth:`reset` when ``dt`` exceeds :meth:`max_dt`.

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> form = ShallowWaterTLD(paper_tank(), n_cells=20).specimen_form(1 / 2048)
        >>> form.kernel, len(form.constants), form.state0.size
        (1, 13, 79)
        """
        if dt > self.max_dt():  # the same refusal as reset
            self.reset(dt)
        tank, cells = self.tank, self.n_cells
        h = tank.depth
        constants = (
            h,
            tank.gravity,
            self.dx,
            self.sigma,
            self.breaking_threshold * h,
            tank.gravity * self.breaking_frequency_factor**2,
            self._lambda_0 * h,
            self.breaking_damping * self.omega_1,
            self.breaking_frequency_factor * self.celerity,
            float(self.substeps),
            dt,
            tank.density * tank.width,
            float(cells),
        )
        state0 = np.zeros(4 * cells - 1)
        state0[2 * cells + 1 : 3 * cells] = tank.gravity
        state0[3 * cells :] = self._lambda_0
        return TankForm(1, constants, state0)

    def _linear_modes(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_cells
        D = (np.eye(n, n - 1) - np.eye(n, n - 1, -1)) / self.dx  # (D u)_i = (u_{i+1} - u_i)/dx
        K = self.celerity**2 * D.T @ D
        w2, phi = np.linalg.eigh(K)
        fractions = phi.sum(axis=0) ** 2 / n
        keep = fractions > 1e-12
        return np.sqrt(w2[keep]), fractions[keep]

    def natural_frequencies(self) -> np.ndarray:
        """Linear frequencies of the discrete model's modes that the table excites [rad/s]."""
        return self._linear_modes()[0]

    def modal_mass_fractions(self) -> np.ndarray:
        """Their modal mass fractions ``m_n/m_w`` (sum ``(N−1)/N``)."""
        return self._linear_modes()[1]

    def frequency_response(self, frequency: float | np.ndarray) -> np.ndarray:
        """Small-amplitude ``F/(m_w a)`` of the discrete model at ``frequency`` [Hz] (complex).

        From the linearised semi-discrete equations (no time-step error).

        Parameters
        ----------
        frequency : float or array_like
            Excitation frequency [Hz].

        Returns
        -------
        numpy.ndarray of complex
        """
        omegas, fractions = self._linear_modes()
        return force_ratio(frequency, fractions, omegas, self._lambda_0 / (2.0 * omegas))

    def reset(self, dt: float) -> None:
        """Check the CFL condition for ``dt`` and put the water at rest.

        Raises
        ------
        StabilityError
            When ``dt`` exceeds :meth:`max_dt`.
        """
        super().reset(dt)
        limit = self.max_dt()
        if self.dt > limit:
            raise StabilityError(
                "dt",
                f"a sample period <= {limit:.4g} s (CFL: {self.substeps} x {COURANT_LIMIT} dx/c, "
                f"dx = {self.dx:.4g} m, c = {self.breaking_frequency_factor * self.celerity:.4g} m/s; "
                "raise substeps or lower n_cells)",
                self.dt,
            )
        self._eta = np.zeros(self.n_cells)
        self._u = np.zeros(self.n_cells + 1)
        self._g_face = np.full(self.n_cells - 1, self.tank.gravity)
        self._lam_face = np.full(self.n_cells - 1, self._lambda_0)
        self._a_prev: float | None = None

    def _advance(self, dts: float, a_mid: float) -> None:
        h, g, dx = self.tank.depth, self.tank.gravity, self.dx
        eta, u = self._eta, self._u
        q = np.zeros_like(u)
        q[1:-1] = (h + np.where(u[1:-1] > 0.0, eta[:-1], eta[1:])) * u[1:-1]
        eta -= (dts * self.sigma / dx) * np.diff(q)
        depth = h + 0.5 * (eta[:-1] + eta[1:])
        if np.any(depth <= 0.0):
            raise StabilityError(
                "table motion", "a free surface above the tank bottom", Described("a dry cell")
            )
        breaking = np.maximum(np.abs(eta[:-1]), np.abs(eta[1:])) > self.breaking_threshold * h
        g_face = np.where(breaking, g * self.breaking_frequency_factor**2, g)
        lam = self._lambda_0 * h / depth + np.where(breaking, self.breaking_damping * self.omega_1, 0.0)
        ui = u[1:-1]
        advection = ui * (u[2:] - u[:-2]) / (2.0 * dx) - 0.5 * dts * ui**2 * np.diff(u, 2) / dx**2
        rhs = -advection - g_face * np.diff(eta) / dx - a_mid
        u[1:-1] = (ui + dts * rhs) / (1.0 + dts * lam)
        courant = (self.breaking_frequency_factor * self.celerity + float(np.max(np.abs(u)))) * dts / dx
        if courant > 1.0:
            raise StabilityError(
                "dt", f"(c + |u|) dt/dx <= 1 during the run (Courant number {courant:.3g})", self.dt
            )
        self._g_face, self._lam_face = g_face, lam

    def step(self, d: float, v: float, a: float) -> float:
        """Advance the water and return the base shear [N] (see module notes)."""
        if self._a_prev is not None:
            n = self.substeps
            dts = self.dt / n
            for i in range(n):
                self._advance(dts, self._a_prev + (a - self._a_prev) * (i + 0.5) / n)
        self._a_prev = a
        h, eta, u = self.tank.depth, self._eta, self._u
        depth = h + 0.5 * (eta[:-1] + eta[1:])
        interior = total(depth * (self._g_face * np.diff(eta) + self._lam_face * u[1:-1] * self.dx))
        walls = self.dx * a * (h + 0.5 * (eta[0] + eta[-1]))
        return float(self.tank.density * self.tank.width * (walls - interior))
