"""Nonlinear multimodal TLD at finite depth: the Moiseev-type modal system of Faltinsen et al. (2000).

Model
-----
Potential flow in a 2-D rectangular tank of length ``L`` (along the motion),
width ``b`` and depth ``h``; free surface ``η(x, t) = Σ_i β_i(t) cos(κ_i x)``,
``κ_i = iπ/L``, ``x = 0`` at the wall where the water rises when the table
accelerates along +x (the wall of :attr:`LinearTLD.wall_elevation
<stst.specimens.LinearTLD.wall_elevation>`). Following Faltinsen, Rognebakke,
Lukovsky & Timokha (2000, *J. Fluid Mech.* 407:201–234) and Faltinsen & Timokha
(*Sloshing*, CUP 2009, ch. 8), the first mode dominates, ``β_1 = O(ε^{1/3})``,
``β_2 = O(ε^{2/3})``, ``β_3 = O(ε)``, and the odd modes ``i = 5, 7, … 2N−1``
are linear (even modes above 2 are not excited to this order). The modes obey
the Euler–Lagrange equations of

    ℒ = ρb T(β, β̇) − (ρ b g L/4) Σ β_i² + a Σ_i p_i β_i

(``T``: the kinetic energy of :mod:`~stst.specimens.tld_multimodal_coefficients`,
scaled to ``κ_1``; ``a``: the table's absolute acceleration) with linear modal
damping added,

    Σ_j M_ij(β) β̈_j + Σ_jk Γ_ijk(β) β̇_j β̇_k + μ_i σ_i² β_i + 2 μ_i σ_i ζ_i β̇_i = p_i a,

``T = ½ β̇ᵀ M(β) β̇``, ``Γ_ijk = ∂_k M_ij − ½ ∂_i M_jk``,
``μ_i = ρ b L/(2 κ_i T_i)``, ``σ_i² = g κ_i tanh(κ_i h)``,
``p_i = 2ρ b L²/(iπ)²`` for odd ``i`` (0 for even). To the asymptotic order the
equations are FRLT 2000's; as the Euler–Lagrange equations of one truncated
Lagrangian they also conserve the energy ``E = T + V`` exactly without damping
and forcing (:meth:`MultimodalTLD.energy`). The base shear is the rate of change
of the water's momentum, exact for the represented surface: with
``ρ b ∫ (x − L/2) η dx = −Σ p_i β_i`` (the shift of the mass centre),

    F = m_w a − Σ_odd p_i β̈_i,

affine in ``a`` because ``β̈`` is: ``M(β) β̈ = p a + f(β, β̇)``.

Small amplitude: ``β_i = −(4 T_i/(iπ)) q_n`` turns the odd modes into
:class:`~stst.specimens.LinearTLD`'s oscillators ``q̈ + 2ζωq̇ + ω²q = −a`` with
the same frequencies and modal masses ``m_i = p_i²/μ_i`` (tested), and the
wall elevation ``η(0) = Σ β_i`` into its ``−Σ c_n q_n``.

Damping
-------
Laminar boundary layers on every mode (:func:`~stst.specimens.tank.standing_wave_damping`,
equal to LinearTLD's for the odd modes, about 0.56 % on mode 1 of the paper's
tank), plus on mode 1 an amplitude-dependent part for breaking,

    ζ_b = c_b (Â/h − r_b)²  for  Â/h > r_b  (0 below),   Â = √(β_1² + (β̇_1/σ_1)²),

which sets in at the limiting steepness of a standing wave, ``H/λ = 0.218``
(Penney & Price 1952, *Phil. Trans. R. Soc. A* 244:254; Taylor 1953,
*Proc. R. Soc. A* 218:44, observed breaking there), taken to scale with
``tanh(κ_1 h)`` at finite depth (an assumption, by analogy with Miche's limit for
progressive waves): ``r_b = 0.218 L tanh(κ_1 h)/h`` (0.434 for the paper's tank).
The growth ``c_b`` (default 4) is **not calibrated**: no published measurement
of breaking dissipation at intermediate depth could be retrieved to fit it.
It stands for the assumption that breaking holds the wave near the limiting
steepness (at ``Â = (r_b + 0.2) h`` it adds 16 %). Treat both as parameters; a
:class:`~stst.specimens.base.ModelValidityWarning` says when a run's response starts to
depend on them: when ``ζ_b`` reaches 10 % of mode 1's laminar damping (at
``Â/h ≈ r_b + 0.012`` in the paper's tank; just above the onset ``ζ_b`` is
negligible, as it grows from 0 with the square of the excess).

Validity
--------
Finite depth, ``h/L ≳ 0.24`` (FRLT 2000; Faltinsen & Timokha 2009): in
shallower water the higher natural frequencies approach multiples of ``σ_1``,
the secondary resonances make ``β_2, β_3`` as large as ``β_1`` and the ordering
fails; a warning is issued below. Waves up to the onset of breaking (near it,
``β_3`` reaches about half of ``β_1`` in the paper's tank: the ordering is at its
limit there too); the lid (``lid_clearance`` above the still water) must not be reached
and the bottom must stay wet: :meth:`MultimodalTLD.step` warns once per
:meth:`~MultimodalTLD.reset` for each of the three (breaking, lid, bottom) and
records the largest wall elevation and the lid contacts. Near the critical depth
``h/L = 0.3368`` the cubic frequency correction vanishes and the fifth-order
terms, absent here, govern the response.

Time stepping
-------------
Classical RK4 on :meth:`~MultimodalTLD.ode_rates` with ``substeps`` steps per
sample (default 2), the table acceleration linear between samples. Accuracy at
dt = 1/2048 s, paper tank forced at σ_1 with X = 2–10 mm (breaking): halving the
sub-step changes the force by < 4e-8 of its peak over 40 s with 2 sub-steps
(< 7e-7 with 1; the error falls as the 4th power of the sub-step, and the
response near the breaking onset is sensitive, so differences grow slowly over
long runs); tested < 1e-6. At small amplitude the default is within 4e-11 of
LinearTLD's exact step (7e-10 with 1 sub-step). :meth:`reset` refuses a sub-step longer than
``2/σ_max`` (RK4 is stable to 2.8).

The per-sample arithmetic (the rates, the 3 × 3 solve, the RK4 sub-steps, the
record of the wall wave, the base shear) is written once, as pure functions in
:mod:`~stst.specimens.tld_multimodal_kernel`: :meth:`~MultimodalTLD.step` runs
them in Python and the compiled loop of :class:`~stst.hybrid.HybridTest`
(:mod:`stst.kernels`) runs the same functions compiled, with the same result to
the bit. After a compiled run the tank holds the run's state and record and has
issued the same warnings as after a Python one.

Examples
--------
>>> from stst.specimens import MultimodalTLD, paper_tank
>>> tld = MultimodalTLD(paper_tank(), lid_clearance=0.16)
>>> tld.modes.tolist()
[1, 2, 3, 5, 7, 9, 11, 13, 15, 17, 19]
>>> tld.reset(1 / 2048)
>>> round(tld.step(0.0, 0.0, 1.0), 3)  # at rest only the rigid remainder reacts, as in LinearTLD
0.987
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from stst.errors import (
    Described,
    ParameterError,
    StabilityError,
    check_finite_array,
    check_integer,
    check_nonnegative,
    check_positive,
)
from stst.forms import TankForm
from stst.specimens import tld_multimodal_kernel as kernel
from stst.specimens.base import ModelValidityWarning, Specimen
from stst.specimens.tank import Tank, force_ratio, standing_wave_damping
from stst.specimens.tld_multimodal_coefficients import MoiseevCoefficients, moiseev_coefficients

__all__ = ["MultimodalTLD"]

VALID_DEPTH_RATIO = 0.24
"""``h/L`` below which the Moiseev-type system is not valid (FRLT 2000)."""
LIMITING_STEEPNESS = 0.218
"""Height over wavelength of the highest deep-water standing wave (Penney & Price 1952)."""
MAX_STEP_FREQUENCY = 2.0
"""Largest ``σ_max · dt/substeps`` :meth:`MultimodalTLD.reset` accepts (RK4 is stable to 2.83)."""


class MultimodalTLD(Specimen):
    """Nonlinear multimodal sloshing model of one rectangular tank of finite depth (water only).

    Parameters
    ----------
    tank : Tank
        Geometry and liquid.
    n_modes : int, optional
        Number of antisymmetric modes ``N`` >= 2, as in :class:`~stst.specimens.LinearTLD`
        (default 10): the modes are 1, 2, 3 (nonlinear) and 5, 7, … 2N−1 (linear).
    damping_ratios : float or array_like of shape (N + 1,), optional
        Damping ratios of :attr:`modes`; default: laminar boundary layers with
        ``surface_factor`` (:func:`~stst.specimens.tank.standing_wave_damping`).
    surface_factor : float, optional
        Surface-contamination weight ``S`` of the default damping (default 1).
    breaking_onset : float, optional
        ``r_b``: first-mode amplitude over depth where breaking damping starts;
        default ``0.218 L tanh(κ_1 h)/h`` (module notes).
    breaking_damping : float, optional
        ``c_b`` >= 0 (default 4, an uncalibrated assumption; 0 switches breaking off).
    lid_clearance : float, optional
        Height of the lid above the still water [m]; ``None`` (default) for an open tank.
    substeps : int, optional
        RK4 steps per sample period (default 2).

    Attributes
    ----------
    modes : numpy.ndarray of int
        Mode numbers ``i`` of the state (1, 2, 3, 5, … 2N−1), ``κ_i = iπ/L``.
    wavenumbers, omegas, damping_ratios : numpy.ndarray
        ``κ_i`` [1/m], ``σ_i`` [rad/s] and ``ζ_i`` of :attr:`modes`.
    mass_fractions : numpy.ndarray
        ``m_i/m_w = p_i²/(μ_i m_w)`` of :attr:`modes` (0 for mode 2): LinearTLD's modal masses.
    coefficients : MoiseevCoefficients
        The modal system's dimensionless coefficients at ``h/L``.

    Examples
    --------
    >>> from stst.specimens import paper_tank
    >>> tld = MultimodalTLD(paper_tank())
    >>> round(float(tld.omegas[0]), 2), round(float(tld.mass_fractions[0]), 3), round(tld.breaking_onset, 3)
    (17.4, 0.514, 0.434)
    """

    def __init__(
        self,
        tank: Tank,
        *,
        n_modes: int = 10,
        damping_ratios: float | np.ndarray | None = None,
        surface_factor: float = 1.0,
        breaking_onset: float | None = None,
        breaking_damping: float = 4.0,
        lid_clearance: float | None = None,
        substeps: int = 2,
    ):
        if not isinstance(tank, Tank):
            raise ParameterError("tank", "a Tank", Described(type(tank).__name__))
        n = check_integer("n_modes", n_modes, 2)
        ratio = tank.depth_ratio
        if ratio < VALID_DEPTH_RATIO:
            warnings.warn(
                f"MultimodalTLD: h/L = {ratio:.3g} is below the finite-depth range of the Moiseev-type "
                f"system (h/L >= {VALID_DEPTH_RATIO:g}, Faltinsen et al. 2000)",
                ModelValidityWarning,
                stacklevel=2,
            )
        self.tank = tank
        self.modes = np.concatenate([[1, 2], np.arange(3, 2 * n, 2)])
        self.wavenumbers = self.modes * np.pi / tank.length
        self.omegas = np.sqrt(tank.gravity * self.wavenumbers * np.tanh(self.wavenumbers * tank.depth))
        if damping_ratios is None:
            zeta = standing_wave_damping(
                tank.length,
                tank.width,
                tank.depth,
                self.wavenumbers,
                viscosity=tank.viscosity,
                surface_factor=surface_factor,
                gravity=tank.gravity,
            )
        else:
            zeta = check_finite_array("damping_ratios", damping_ratios)
            if zeta.ndim == 0:
                zeta = np.full(self.modes.shape, float(zeta))
            zeta = check_finite_array("damping_ratios", zeta, shape=self.modes.shape)
            if np.any(zeta < 0):
                raise ParameterError("damping_ratios", "values >= 0", damping_ratios)
        self.damping_ratios = zeta
        self.coefficients: MoiseevCoefficients = moiseev_coefficients(ratio)
        if breaking_onset is None:
            k1h = math.pi * ratio
            breaking_onset = LIMITING_STEEPNESS * math.tanh(k1h) / ratio
        self.breaking_onset = check_positive("breaking_onset", breaking_onset)
        self.breaking_damping = check_nonnegative("breaking_damping", breaking_damping)
        self.lid_clearance = None if lid_clearance is None else check_positive("lid_clearance", lid_clearance)
        self.substeps = check_integer("substeps", substeps, 1)
        self._setup()

    def _setup(self) -> None:
        tank, c = self.tank, self.coefficients
        rb, k1 = tank.density * tank.width, float(self.wavenumbers[0])
        odd = self.modes % 2 == 1
        self._mu = rb * tank.length / (2.0 * self.wavenumbers * np.tanh(self.wavenumbers * tank.depth))
        p = np.where(odd, 2.0 * rb * tank.length**2 / (self.modes * np.pi) ** 2, 0.0)
        self.mass_fractions = p**2 / self._mu / tank.water_mass
        a1, a2, a3 = c.a
        g1, g2, g3, g4, g5 = c.g
        # the Lagrangian's cubic terms scale with 1/κ_1, its quartic ones with 1 (coefficient module)
        lagrangian = (
            rb * a1 / k1,
            rb * a2 / k1,
            rb * a3,
            rb * g1 / k1,
            rb * g2 / k1,
            rb * g3,
            rb * g4,
            rb * g5 / k1,
        )
        mu, w1 = self._mu[:3].tolist(), float(self.omegas[0])
        damping = (2.0 * self._mu * self.omegas * self.damping_ratios)[:3].tolist()  # 2 μ_i σ_i ζ_i
        lin = slice(3, None)
        self._c = [  # the kernel's constants (stst.specimens.tld_multimodal_kernel), dt set by reset
            float(self.modes.size),
            float(self.substeps),
            0.0,
            tank.depth,
            self.breaking_onset,
            self.breaking_damping,
            0.0 if self.lid_clearance is None else self.lid_clearance,
            w1,
            *mu,
            *damping,
            2.0 * mu[0] * w1,
            rb * tank.gravity * tank.length / 2.0,  # μ_i σ_i², the same for every mode
            float(p[0]),
            float(p[2]),
            tank.water_mass,
            *lagrangian,
            *(p[lin] / self._mu[lin]).tolist(),
            *(self.omegas[lin] ** 2).tolist(),
            *(2.0 * self.omegas[lin] * self.damping_ratios[lin]).tolist(),
            *p[lin].tolist(),
        ]

    def kernel_constants(self, dt: float) -> list[float]:
        """The constants of :mod:`~stst.specimens.tld_multimodal_kernel` at the sample period ``dt``.

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> constants = MultimodalTLD(paper_tank()).kernel_constants(1 / 2048)
        >>> constants[kernel.C_DT] == 1 / 2048
        True
        """
        constants = list(self._c)
        constants[kernel.C_DT] = dt
        return constants

    @property
    def mass(self) -> float:
        """Water mass [kg]."""
        return self.tank.water_mass

    # ------------------------------------------------------------------ ODE
    def ode_state0(self) -> np.ndarray:
        """The water at rest: ``x = [β_i …, β̇_i …]`` over :attr:`modes` [m, m/s], zeros.

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> MultimodalTLD(paper_tank(), n_modes=2).ode_state0().tolist()
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        """
        return np.zeros(2 * self.modes.size)

    def _check_state(self, x: np.ndarray) -> np.ndarray:
        return check_finite_array("x", x, shape=(2 * self.modes.size,))

    def breaking_ratio(self, x: np.ndarray) -> float:
        """``ζ_b``: the breaking damping ratio of mode 1 at state ``x`` (module notes).

        Parameters
        ----------
        x : array_like, shape (2 (N + 1),)
            State.

        Returns
        -------
        float

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> tld = MultimodalTLD(paper_tank(), n_modes=2, breaking_onset=0.25)
        >>> round(tld.breaking_ratio([0.02, 0, 0, 0, 0, 0]), 4)  # Â/h = 0.5: 4 × 0.25²
        0.25
        """
        x = self._check_state(x)
        return kernel.breaking_ratio(self._c, float(x[0]), float(x[self.modes.size]))

    def ode_rates(self, x: np.ndarray, a_table: float) -> np.ndarray:
        """``dx/dt`` at state ``x`` under table acceleration ``a_table`` [m/s²]; affine in ``a_table``.

        ``x = [β, β̇]`` over :attr:`modes`; ``β̈ = M(β)⁻¹ (p a + f(β, β̇))``. A pure
        function of its arguments: :meth:`step` integrates the same rates.

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> tld = MultimodalTLD(paper_tank(), n_modes=2)
        >>> tld.ode_rates(tld.ode_state0(), 1.0).round(4).tolist()  # β̈_i = (4 T_i/(iπ)) a at rest
        [0.0, 0.0, 0.0, 1.1262, 0.0, 0.4242]
        """
        out = [0.0] * (2 * self.modes.size)
        kernel.rates(self._c, self._check_state(x).tolist(), 0, float(a_table), out, 0)
        return np.array(out)

    def ode_force(self, x: np.ndarray, a_table: float) -> float:
        """Base shear ``F = m_w a − Σ p_i β̈_i`` [N] at state ``x``; affine in ``a_table``.

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> tld = MultimodalTLD(paper_tank())
        >>> round(tld.ode_force(tld.ode_state0(), 1.0), 3)
        0.987
        """
        x = self._check_state(x).tolist()
        return kernel.base_shear(self._c, x, float(a_table), [0.0] * len(x))

    def energy(self, x: np.ndarray) -> float:
        """``E = ½ β̇ᵀ M(β) β̇ + ½ Σ μ_i σ_i² β_i²`` [J] relative to the tank; conserved without damping and forcing.

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> tld = MultimodalTLD(paper_tank(), n_modes=2)
        >>> round(tld.energy([0.01, 0, 0, 0, 0, 0]) * 1e3, 3)  # ρ g b L β²/4 [mJ]
        13.239
        """
        x = self._check_state(x)
        n, c = self.modes.size, self._c
        b1, b2, b3 = x[:3].tolist()
        v1, v2, v3 = x[n : n + 3].tolist()
        A1, A2, A3, G1, G2, G3, G4, G5 = c[kernel.C_A1 : kernel.C_G5 + 1]
        kinetic = (
            0.5 * (c[kernel.C_MU1] * v1 * v1 + c[kernel.C_MU2] * v2 * v2 + c[kernel.C_MU3] * v3 * v3)
            + (A1 * b2 + A3 * b1 * b1 + G4 * b1 * b3) * v1 * v1
            + (A2 * b1 + G2 * b3) * v1 * v2
            + (G1 * b2 + G3 * b1 * b1) * v1 * v3
            + G5 * b1 * v2 * v3
            + 0.5 * float(self._mu[3:] @ x[n + 3 :] ** 2)
        )
        return kinetic + 0.5 * c[kernel.C_K] * float(x[:n] @ x[:n])

    def wall_elevations(self, x: np.ndarray) -> tuple[float, float]:
        """Free-surface elevations ``(η(0), η(L))`` at the two walls [m] at state ``x``.

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> MultimodalTLD(paper_tank(), n_modes=2).wall_elevations([0.01, 0.002, 0, 0, 0, 0])
        (0.012, -0.008)
        """
        return kernel.walls(self._c, self._check_state(x).tolist())

    def frequency_response(self, frequency: float | np.ndarray) -> np.ndarray:
        """Small-amplitude ``F/(m_w a)`` at ``frequency`` [Hz] (complex): LinearTLD's modal series.

        Parameters
        ----------
        frequency : float or array_like
            Excitation frequency [Hz].

        Returns
        -------
        numpy.ndarray of complex

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> abs(complex(MultimodalTLD(paper_tank()).frequency_response(0.0)))
        1.0
        """
        odd = self.modes % 2 == 1
        return force_ratio(frequency, self.mass_fractions[odd], self.omegas[odd], self.damping_ratios[odd])

    # ------------------------------------------------------------ stepping
    def max_dt(self) -> float:
        """Largest sample period :meth:`reset` accepts [s]: ``substeps · 2/σ_max``."""
        return self.substeps * MAX_STEP_FREQUENCY / float(self.omegas.max())

    @property
    def state(self) -> np.ndarray:
        """State ``[β, β̇]`` at the last sample (a copy)."""
        return np.array(self._s[: 2 * self.modes.size])

    @property
    def wall_elevation(self) -> float:
        """Free-surface elevation at the wall ``x = 0`` at the last sample [m]."""
        return kernel.walls(self._c, self._s)[0]

    @property
    def max_wall_elevation(self) -> float:
        """Highest elevation reached at either wall since :meth:`reset` [m]."""
        return self._record(kernel.R_CREST)

    @property
    def lid_contacts(self) -> int:
        """Number of samples since :meth:`reset` at which the surface reached the lid at a wall."""
        return int(self._record(kernel.R_CONTACTS))

    @property
    def lid_contact_time(self) -> float | None:
        """Time of the first lid contact since :meth:`reset` [s], ``None`` if none."""
        time = self._record(kernel.R_LID_T)
        return None if math.isnan(time) else time

    def _record(self, item: int) -> float:
        return self._s[2 * self.modes.size + item]

    def specimen_form(self, dt: float) -> TankForm:
        """The multimodal kernel's constants at ``dt``, its state at rest; the tank adopts the run (:class:`~stst.forms.TankForm`).

        Raises the refusal of :meth:`reset` when ``dt`` exceeds :meth:`max_dt`.

        Examples
        --------
        >>> from stst.specimens import paper_tank
        >>> form = MultimodalTLD(paper_tank()).specimen_form(1 / 2048)
        >>> form.kernel, form.adopter is not None
        (2, True)
        """
        if dt > self.max_dt():  # the same refusal as reset
            self.reset(dt)
        modes = self.modes.size
        state0 = np.array(kernel.initial_state(modes))
        return TankForm(2, tuple(self.kernel_constants(dt)), state0, kernel.work_size(modes), self)

    def reset(self, dt: float) -> None:
        """Set ``dt``, check the RK4 step and put the water at rest.

        Raises
        ------
        StabilityError
            If ``σ_max dt/substeps`` > 2 (see :meth:`max_dt`).
        """
        super().reset(dt)
        if self.dt > self.max_dt():
            raise StabilityError(
                "dt", f"a sample period <= {self.max_dt():.4g} s (σ_max dt/substeps <= 2; raise substeps)", dt
            )
        n = self.modes.size
        self._c = self.kernel_constants(self.dt)
        self._s = kernel.initial_state(n)  # [β, β̇] and the run's record
        self._w = [0.0] * kernel.work_size(n)
        self._a_prev: float | None = None

    def step(self, d: float, v: float, a: float) -> float:
        """Advance the modes (RK4, acceleration linear between samples) and return the base shear [N].

        Raises
        ------
        StabilityError
            If the modal system diverged or its mass matrix became singular (far beyond its
            range: the warnings come first).
        """
        a = float(a)
        first = self._a_prev is None
        force, seen = kernel.sample(self._c, self._s, self._w, 0.0 if first else self._a_prev, a, first)
        self._a_prev = a
        if seen:
            self._warn(seen, stacklevel=3)
        if not math.isfinite(force):
            raise self.divergence(a)
        return force

    def divergence(self, a: float) -> StabilityError:
        """The refusal of :meth:`step` at the table acceleration ``a`` (raised by the compiled loop too)."""
        return StabilityError(
            "a",
            "a table motion within the model's range (the modal system diverged; see the warnings)",
            Described(f"{a:g} m/s² at t = {self._record(kernel.R_T):.4g} s"),
        )

    def _warn(self, seen: int, stacklevel: int) -> None:
        """Warn of what the record saw first (breaking, bottom, lid; ``seen``: kernel.W_* bits)."""
        r = 2 * self.modes.size
        s = self._s
        messages = []
        if seen & kernel.W_BREAKING:
            messages.append(
                f"first-mode amplitude {s[r + kernel.R_BREAK_AMPLITUDE]:.3g} m exceeds the breaking onset "
                f"{self.breaking_onset:.3g} x depth at t = {s[r + kernel.R_BREAK_T]:.4g} s, where the breaking "
                f"damping (c_b = {self.breaking_damping:g}, an uncalibrated assumption) reaches "
                f"{100 * kernel.BREAKING_WARNING_FRACTION:g} % of the laminar one"
            )
        if seen & kernel.W_BOTTOM:
            messages.append(
                f"the free surface reaches the bottom at a wall at t = {s[r + kernel.R_BOTTOM_T]:.4g} s"
            )
        if seen & kernel.W_LID:
            messages.append(
                f"the wall wave ({s[r + kernel.R_LID_CREST]:.3g} m) reaches the lid ({self.lid_clearance:g} m) "
                f"at t = {s[r + kernel.R_LID_T]:.4g} s; the impact is not modelled"
            )
        for message in messages:
            warnings.warn(f"MultimodalTLD: {message}", ModelValidityWarning, stacklevel=stacklevel)

    def adopt(self, dt: float, state: np.ndarray, a_prev: float, stacklevel: int) -> None:
        """Take the state and record of a run of the compiled loop, and warn as :meth:`step` would have.

        After it the tank is as :meth:`step` would have left it (:attr:`state`, the
        record, the next sample); its warnings come in the order in which they arose.
        ``stacklevel`` as for :func:`warnings.warn`, counted from here.
        """
        self.reset(dt)
        self._s = np.asarray(state, dtype=float).tolist()
        self._a_prev = a_prev
        r = 2 * self.modes.size
        kinds = (
            (kernel.R_BREAK_T, kernel.W_BREAKING),
            (kernel.R_BOTTOM_T, kernel.W_BOTTOM),
            (kernel.R_LID_T, kernel.W_LID),
        )
        firsts = sorted(  # by time, then in step's order within one sample
            (self._s[r + item], order, bit)
            for order, (item, bit) in enumerate(kinds)
            if not math.isnan(self._s[r + item])
        )
        for *_, bit in firsts:
            self._warn(bit, stacklevel + 1)
