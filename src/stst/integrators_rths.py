"""Integrators of the numerical substructure beside the paper's explicit CDM.

Each class has the interface of :class:`~stst.integrators.CentralDifference`
(:meth:`reset`, ``step(ag, fe) -> StepTargets``, ``d``, ``v``, ``a``,
``step_index``), so that :class:`~stst.hybrid.HybridTest` can run with any of
them (``integrator='cr'`` …; only the CDM has a compiled loop, the others run
on the Python loop). All are single-step methods on the state Z_i = (d_i, v_i, a_i)
with F_i = −M ι a_{g,i} − e_I f_{E,i}:

``'newmark-average'`` — :class:`NewmarkAverage` (Newmark 1959, γ = ½, β = ¼)
    implicit, unconditionally stable, second order, no numerical damping; period
    elongation T̄/T = (ΩΔt/2)/arctan(ΩΔt/2) ≈ 1 + (ΩΔt)²/12.
``'newmark-explicit'`` — :class:`ExplicitNewmark` (γ = ½, β = 0)
    stable for ωΔt ≤ 2; its displacements are those of the CDM.
``'chang'`` — :class:`Chang` (Chang 2002, J. Eng. Mech. 128(9))
    d_{i+1} = d_i + Δt β₁ v_i + Δt² β₂ a_i with β₁ = D⁻¹(M + ½ΔtC),
    β₂ = ½ D⁻¹M, D = M + ½ΔtC + ¼Δt²K; trapezoidal velocity. Explicit in
    displacement, unconditionally stable, the characteristic equation of the
    average acceleration method.
``'cr'`` — :class:`ChenRicles` (Chen & Ricles 2008, J. Eng. Mech. 134(8))
    d_{i+1} = d_i + Δt v_i + Δt² α a_i, v_{i+1} = v_i + Δt α a_i with
    α = 4(4M + 2ΔtC + Δt²K)⁻¹M; explicit in displacement and velocity,
    unconditionally stable, the eigenvalues of the average acceleration method
    (spectral radius 1 at every ΩΔt).
``'kr-alpha'`` — :class:`KRAlpha` (Kolay & Ricles 2014, EESD 43(9))
    d_{i+1} = d_i + Δt v_i + (½ + γ)Δt² α₁ a_i, v_{i+1} = v_i + Δt α₁ a_i,
    M[(I − α₃) a_{i+1} + α₃ a_i] + C v_{i+1−α_f} + K d_{i+1−α_f} = F_{i+1−α_f},
    α₁ = D⁻¹M, α₃ = D⁻¹(α_m M + α_f γΔtC + α_f βΔt²K), D = M + γΔtC + βΔt²K,
    α_m = (2ρ∞ − 1)/(ρ∞ + 1), α_f = ρ∞/(ρ∞ + 1), γ = ½ − α_m + α_f,
    β = ¼(1 − α_m + α_f)²: explicit in displacement and velocity,
    unconditionally stable, second order, the eigenvalues of the generalized-α
    method, spectral radius ρ∞ ∈ [0, 1] as ΩΔt → ∞.

The unconditional stability of Chang, CR and KR-α holds for a linear (or
softening) substructure: their coefficients are built from the initial K.
Released from a nonzero initial displacement, CR and KR-α start with
d_1 = d_0 + Δt² α₁ a_0 (α₁ → I where the Taylor series has ½I): that start-up
error acts as an O(Δt) error of the initial velocity, so such a free vibration
converges at first order only; from rest (a ground motion) they converge at
second order.

Explicit targets. A method explicit in displacement knows d_{i+1} at t_i: the
step at t_i takes f_{E,i}, completes the state Z_i (a_i from the equation of
motion at t_i), computes d_{i+1} and returns d = d^I_i, v = v^I_i,
d_next = d^I_{i+1} and a = 2(d^I_{i+1} − d^I_i − Δt v^I_i)/Δt², the acceleration
of the parabola of :mod:`stst.profiles` that leaves d^I_i with the velocity
v^I_i and ends at d^I_{i+1} (for the CDM and the explicit Newmark method it is
a^I_i, the paper's Eq. 6).

The implicit average acceleration method needs F_{i+1}, i.e. f_{E,i+1}, before
d_{i+1} can be commanded. In a hybrid test the step at t_i therefore uses the
*predicted* load F^p_{i+1} = 2F_i − F_{i−1} (linear extrapolation of the
measured force and of the ground acceleration; F^p_1 = F_0): the scheme stays
second order, but the specimen's force is then treated explicitly, so the
stability of the coupled test is no longer unconditional (it depends on the
specimen's stiffness). Given the true next load (``step(ag, fe, ag_next=…,
fe_next=…)``, as :func:`integrator_response` does) it is the exact implicit
method, a purely numerical integrator.

Examples
--------
>>> from stst.structure import paper_frame
>>> cr = make_integrator("cr", paper_frame(), 1 / 256)
>>> cr.reset()
>>> tg = cr.step(ag=0.1, fe=0.0)
>>> tg.d, round(tg.v, 6), round(tg.a, 4)   # from rest: the parabola takes a_0 and ends at d_1
(0.0, -0.000195, -0.1)
>>> round(spectral_radius("cr", 1e6), 6), round(spectral_radius("kr-alpha", 1e9, rho_inf=0.5), 3)
(1.0, 0.5)
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import scipy.sparse

from stst.errors import Described, ParameterError, StabilityError, check_finite_array, check_positive
from stst.integrators import CentralDifference, Response, SparseInverse, StepTargets, stability_limit
from stst.opensees_ns import OpenSeesSubstructure
from stst.structure import Structure

__all__ = [
    "NewmarkAverage",
    "ExplicitNewmark",
    "Chang",
    "ChenRicles",
    "KRAlpha",
    "INTEGRATORS",
    "INTEGRATOR_OPTIONS",
    "check_integrator_options",
    "make_integrator",
    "amplification_matrix",
    "spectral_radius",
    "apparent_frequency",
    "integrator_response",
]


def _inverse(matrix: object) -> object:
    """A⁻¹ of a symmetric positive definite matrix, applied as ``inv @ r`` (a SparseInverse when sparse)."""
    if scipy.sparse.issparse(matrix):
        return SparseInverse(matrix)
    return np.linalg.inv(np.asarray(matrix, dtype=float))


def _combine(*terms: tuple[float, object]) -> object:
    """Σ cₖ Xₖ, sparse (CSR) when any Xₖ is."""
    out = sum(c * x for c, x in terms)
    return scipy.sparse.csr_array(out) if scipy.sparse.issparse(out) else out


class _SingleStep:
    """The stepping of a single-step method on Z_i = (d_i, v_i, a_i); subclasses give ``_predict``/``_correct``.

    ``_predict()`` computes the next state's explicit part (at least d_{i+1})
    from Z_i; ``_correct(F)`` completes Z_{i+1} from the load F_{i+1}.
    """

    def __init__(self, structure: Structure, dt: float):
        if not isinstance(structure, Structure):
            raise ParameterError(
                "structure", "a stst.structure.Structure", Described(type(structure).__name__)
            )
        self.structure = structure
        self.dt = check_positive("dt", dt)
        s = structure
        self._M, self._C, self._K = s.M, s.C, s.K
        self._M_inv = _inverse(s.M)
        self._Mi = s.M @ s.influence
        self._e = s.interface_vector
        self.reset()

    def _force(self, ag: float, fe: float) -> np.ndarray:
        return -self._Mi * ag - self._e * fe

    def reset(self, d0: object = None, v0: object = None) -> None:
        """Restart at t_0 from ``d0``, ``v0`` (relative, zero by default).

        a_0 comes from the equation of motion at the first :meth:`step`.

        Parameters
        ----------
        d0, v0 : array_like, shape (n,), optional
            Initial displacement [m] and velocity [m/s].
        """
        n = self.structure.n_dof
        self.d = np.zeros(n) if d0 is None else check_finite_array("d0", d0, shape=(n,))
        self.v = np.zeros(n) if v0 is None else check_finite_array("v0", v0, shape=(n,))
        self.a = np.zeros(n)
        self._F = np.zeros(n)
        self._i = 0
        self._a_prev: float | None = None

    @property
    def step_index(self) -> int:
        """Index i of the next step (the number of steps taken)."""
        return self._i

    def step(self, ag: float, fe: float = 0.0) -> StepTargets:
        """Advance one step from t_i with a_{g,i} and the measured interface force f_{E,i}.

        Parameters
        ----------
        ag : float
            Ground acceleration at t_i [m/s²].
        fe : float
            Measured interface force f_{E,i} [N].

        Returns
        -------
        StepTargets
            Targets of [t_i, t_{i+1}]; afterwards ``d``, ``v``, ``a`` hold Z_i.
        """
        force = self._force(ag, fe)
        if self._i == 0:
            self.a = self._M_inv @ (force - self._C @ self.v - self._K @ self.d)
        else:
            self._correct(force)
        self._F = force
        return self._targets(self._predict())

    _ACCELERATION_TARGETS = False
    """Whether the step's target parabola takes the interface's acceleration a_i (see :meth:`_targets`)."""

    def _targets(self, d_next: np.ndarray) -> StepTargets:
        """The explicit targets of [t_i, t_{i+1}]: a parabola from d_i that ends at d_{i+1}.

        By default it starts with the velocity v_i and its acceleration follows,
        2(d_{i+1} − d_i − Δt v_i)/Δt². For the methods whose displacement update
        is d_{i+1} = d_i + Δt v_{i+1} (CR, KR-α) that acceleration is about 2α a_i,
        twice the interface's: their parabola takes a_i instead and starts with
        the velocity that ends it at d_{i+1}, (d_{i+1} − d_i)/Δt − Δt a_i/2.
        """
        k, dt = self.structure.interface_dof, self.dt
        d, v, end = float(self.d[k]), float(self.v[k]), float(d_next[k])
        if self._ACCELERATION_TARGETS:
            a = float(self.a[k])
            v = (end - d) / dt - 0.5 * dt * a
        else:
            a = 2.0 * (end - d - dt * v) / dt**2
        targets = StepTargets(t=self._i * dt, d=d, v=v, a=a, d_next=end, a_prev=self._a_prev)
        self._a_prev = targets.a
        self._i += 1
        return targets

    def free_step(
        self, d: np.ndarray, v: np.ndarray, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Z_{i+1} of one step without load from Z_i = (``d``, ``v``, ``a``), for :func:`amplification_matrix`.

        The loads F_i and F_{i+1} are zero; the step index does not move. The
        integrator is left in the state Z_{i+1}: :meth:`reset` it before
        :meth:`step`.

        Parameters
        ----------
        d, v, a : numpy.ndarray, shape (n,)
            Z_i: displacement [m], velocity [m/s], acceleration [m/s²].

        Returns
        -------
        tuple of numpy.ndarray
            (d_{i+1}, v_{i+1}, a_{i+1}).
        """
        n = self.structure.n_dof
        self.d, self.v, self.a = d, v, a
        self._F = np.zeros(n)
        self._predict()
        self._correct(np.zeros(n))
        return self.d, self.v, self.a


class _TrapezoidalStep(_SingleStep):
    """A single-step method whose correction is the trapezoidal rule's; subclasses give ``_predict`` and ``_Mc_inv``."""

    def _correct(self, force: np.ndarray) -> None:
        """(M + ½ΔtC) a_{i+1} = F_{i+1} − K d_{i+1} − C(v_i + ½Δt a_i), v_{i+1} = v_i + ½Δt(a_i + a_{i+1})."""
        dt = self.dt
        a = self._Mc_inv @ (force - self._K @ self._d_next - self._C @ (self.v + 0.5 * dt * self.a))
        self.v = self.v + 0.5 * dt * (self.a + a)
        self.d, self.a = self._d_next, a


class ExplicitNewmark(_TrapezoidalStep):
    """Explicit Newmark method (γ = ½, β = 0): d_{i+1} = d_i + Δt v_i + ½Δt² a_i.

    Conditionally stable, ωΔt ≤ 2 (undamped); its displacements are those of
    the CDM (:class:`~stst.integrators.CentralDifference`) to round-off.

    Parameters
    ----------
    structure : Structure
    dt : float
        Δt [s], below 2/ω_max.
    allow_unstable : bool
        Accept Δt ≥ 2/ω_max (for the stability analysis of
        :func:`amplification_matrix`); refused with a
        :class:`~stst.errors.StabilityError` by default.

    Examples
    --------
    >>> from stst.structure import paper_frame
    >>> ExplicitNewmark(paper_frame(), dt=0.03)
    Traceback (most recent call last):
    ...
    stst.errors.StabilityError: dt: expected dt < 2/omega_max = 0.027851 s (the explicit Newmark method), got 0.03
    """

    def __init__(self, structure: Structure, dt: float, *, allow_unstable: bool = False):
        super().__init__(structure, dt)
        limit = stability_limit(structure)
        if not allow_unstable and self.dt >= limit:
            raise StabilityError("dt", f"dt < 2/omega_max = {limit:.6f} s (the explicit Newmark method)", dt)
        self._Mc_inv = _inverse(_combine((1.0, self._M), (0.5 * self.dt, self._C)))

    def _predict(self) -> np.ndarray:
        self._d_next = self.d + self.dt * self.v + 0.5 * self.dt**2 * self.a
        return self._d_next


class Chang(_TrapezoidalStep):
    """Chang's explicit method (Chang 2002, J. Eng. Mech. 128(9), 935–947).

    d_{i+1} = d_i + Δt β₁ v_i + Δt² β₂ a_i with β₁ = D⁻¹(M + ½ΔtC),
    β₂ = ½D⁻¹M, D = M + ½ΔtC + ¼Δt²K; v_{i+1} = v_i + ½Δt(a_i + a_{i+1}).
    Unconditionally stable and second order for a linear substructure.

    Parameters
    ----------
    structure : Structure
    dt : float
        Δt [s], any.

    Examples
    --------
    >>> round(spectral_radius("chang", 100.0), 12)
    1.0
    """

    def __init__(self, structure: Structure, dt: float):
        super().__init__(structure, dt)
        dt = self.dt
        self._Mc = _combine((1.0, self._M), (0.5 * dt, self._C))
        self._Mc_inv = _inverse(self._Mc)
        self._D_inv = _inverse(_combine((1.0, self._M), (0.5 * dt, self._C), (0.25 * dt**2, self._K)))

    def _predict(self) -> np.ndarray:
        dt = self.dt
        self._d_next = self.d + self._D_inv @ (dt * (self._Mc @ self.v) + 0.5 * dt**2 * (self._M @ self.a))
        return self._d_next


class ChenRicles(_SingleStep):
    """The CR method (Chen & Ricles 2008, J. Eng. Mech. 134(8), 676–683).

    d_{i+1} = d_i + Δt v_i + Δt² α a_i, v_{i+1} = v_i + Δt α a_i,
    α = 4(4M + 2ΔtC + Δt²K)⁻¹M, then M a_{i+1} = F_{i+1} − C v_{i+1} − K d_{i+1}.
    Unconditionally stable, second order, no numerical damping.

    Parameters
    ----------
    structure : Structure
    dt : float
        Δt [s], any.

    Examples
    --------
    >>> from stst.structure import paper_frame
    >>> round(ChenRicles(paper_frame(), 0.05).step(1.0).d_next, 6)     # d_1 = Δt² α a_0, α < 1
    -0.002303
    """

    _ACCELERATION_TARGETS = True

    def __init__(self, structure: Structure, dt: float):
        super().__init__(structure, dt)
        dt = self.dt
        self._D_inv = _inverse(_combine((4.0, self._M), (2.0 * dt, self._C), (dt**2, self._K)))

    def _predict(self) -> np.ndarray:
        alpha_a = self._D_inv @ (4.0 * (self._M @ self.a))
        self._v_next = self.v + self.dt * alpha_a
        self._d_next = self.d + self.dt * self.v + self.dt**2 * alpha_a
        return self._d_next

    def _correct(self, force: np.ndarray) -> None:
        self.d, self.v = self._d_next, self._v_next
        self.a = self._M_inv @ (force - self._C @ self.v - self._K @ self.d)


class KRAlpha(_SingleStep):
    """The KR-α method (Kolay & Ricles 2014, Earthquake Eng. Struct. Dyn. 43(9), 1361–1380).

    See the module's docstring for the equations. The acceleration solve
    M(I − α₃) a_{i+1} = r is done as a_{i+1} = (D − B)⁻¹ D M⁻¹ r with
    B = α_m M + α_f γΔtC + α_f βΔt²K (since M(I − α₃) = M D⁻¹(D − B)), so
    that a sparse substructure stays sparse.

    Parameters
    ----------
    structure : Structure
    dt : float
        Δt [s], any.
    rho_inf : float
        Spectral radius ρ∞ ∈ [0, 1] at ΩΔt → ∞ (1: no numerical dissipation).

    Examples
    --------
    >>> round(spectral_radius("kr-alpha", 1e8, rho_inf=0.0), 4)   # an annihilating method
    0.0
    >>> from stst.structure import paper_frame
    >>> KRAlpha(paper_frame(), 0.01, rho_inf=1.5)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: rho_inf: expected a number in [0, 1], got 1.5
    """

    _ACCELERATION_TARGETS = True

    def __init__(self, structure: Structure, dt: float, *, rho_inf: float = 0.5):
        self.rho_inf = _check_rho_inf(rho_inf)
        r = self.rho_inf
        self.alpha_m = (2 * r - 1) / (r + 1)
        self.alpha_f = r / (r + 1)
        self.gamma = 0.5 - self.alpha_m + self.alpha_f
        self.beta = 0.25 * (1 - self.alpha_m + self.alpha_f) ** 2
        super().__init__(structure, dt)
        dt, g, b, af = self.dt, self.gamma, self.beta, self.alpha_f
        M, C, K = self._M, self._C, self._K
        self._D = _combine((1.0, M), (g * dt, C), (b * dt**2, K))
        self._D_inv = _inverse(self._D)
        self._B = _combine((self.alpha_m, M), (af * g * dt, C), (af * b * dt**2, K))
        self._DB_inv = _inverse(
            _combine((1 - self.alpha_m, M), ((1 - af) * g * dt, C), ((1 - af) * b * dt**2, K))
        )

    def _predict(self) -> np.ndarray:
        dt = self.dt
        alpha1_a = self._D_inv @ (self._M @ self.a)
        self._v_next = self.v + dt * alpha1_a
        self._d_next = self.d + dt * self.v + (0.5 + self.gamma) * dt**2 * alpha1_a
        return self._d_next

    def _correct(self, force: np.ndarray) -> None:
        af = self.alpha_f
        d = (1 - af) * self._d_next + af * self.d
        v = (1 - af) * self._v_next + af * self.v
        m_alpha3_a = self._M @ (self._D_inv @ (self._B @ self.a))
        rhs = (1 - af) * force + af * self._F - m_alpha3_a - self._C @ v - self._K @ d
        self.a = self._DB_inv @ (self._D @ (self._M_inv @ rhs))
        self.d, self.v = self._d_next, self._v_next


class NewmarkAverage(_SingleStep):
    """Newmark's average acceleration method (γ = ½, β = ¼), implicit.

    (M + ½ΔtC + ¼Δt²K) a_{i+1} = F_{i+1} − C(v_i + ½Δt a_i) − K(d_i + Δt v_i + ¼Δt² a_i),
    d_{i+1} = d_i + Δt v_i + ¼Δt²(a_i + a_{i+1}), v_{i+1} = v_i + ½Δt(a_i + a_{i+1}).
    Unconditionally stable, second order, no numerical damping.

    In a hybrid test (:meth:`step` with ``ag``, ``fe`` only) F_{i+1} is the
    prediction 2F_i − F_{i−1} (see the module's docstring); with ``ag_next``
    and ``fe_next`` it is the exact implicit method.

    Parameters
    ----------
    structure : Structure
    dt : float
        Δt [s], any.

    Examples
    --------
    >>> round(apparent_frequency("newmark-average", 1.0)[0], 6), round(2 * math.atan(0.5), 6)
    (0.927295, 0.927295)
    """

    def __init__(self, structure: Structure, dt: float):
        super().__init__(structure, dt)
        dt = self.dt
        self._D_inv = _inverse(_combine((1.0, self._M), (0.5 * dt, self._C), (0.25 * dt**2, self._K)))
        self._F_next: np.ndarray | None = None
        self._F_prev: np.ndarray | None = None

    def step(
        self, ag: float, fe: float = 0.0, ag_next: float | None = None, fe_next: float | None = None
    ) -> StepTargets:
        """Advance one step from t_i; the load at t_{i+1} is predicted unless ``ag_next`` and ``fe_next`` are given.

        Parameters
        ----------
        ag, fe : float
            a_{g,i} [m/s²] and f_{E,i} [N].
        ag_next, fe_next : float, optional
            a_{g,i+1} [m/s²] and f_{E,i+1} [N], when known (a numerical analysis).

        Returns
        -------
        StepTargets
        """
        force = self._force(ag, fe)
        if ag_next is not None and fe_next is not None:
            self._F_next = self._force(ag_next, fe_next)
        else:
            self._F_next = force if self._i == 0 else 2 * force - self._F_prev
        self._F_prev = force
        return super().step(ag, fe)

    def _predict(self) -> np.ndarray:
        dt, d, v, a = self.dt, self.d, self.v, self.a
        rhs = self._F_next - self._C @ (v + 0.5 * dt * a) - self._K @ (d + dt * v + 0.25 * dt**2 * a)
        self._a_next = self._D_inv @ rhs
        self._v_next = v + 0.5 * dt * (a + self._a_next)
        self._d_next = d + dt * v + 0.25 * dt**2 * (a + self._a_next)
        return self._d_next

    def _correct(self, force: np.ndarray) -> None:
        self.d, self.v, self.a = self._d_next, self._v_next, self._a_next

    def free_step(
        self, d: np.ndarray, v: np.ndarray, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Z_{i+1} of one step without load from Z_i = (``d``, ``v``, ``a``), for :func:`amplification_matrix`.

        The loads F_i and F_{i+1} (the one the step would predict too) are zero;
        the step index does not move. The integrator is left in the state
        Z_{i+1}: :meth:`reset` it before :meth:`step`.

        Parameters
        ----------
        d, v, a : numpy.ndarray, shape (n,)
            Z_i: displacement [m], velocity [m/s], acceleration [m/s²].

        Returns
        -------
        tuple of numpy.ndarray
            (d_{i+1}, v_{i+1}, a_{i+1}).
        """
        self._F_next = np.zeros(self.structure.n_dof)
        return super().free_step(d, v, a)


INTEGRATORS = {
    "cdm": CentralDifference,
    "newmark-average": NewmarkAverage,
    "newmark-explicit": ExplicitNewmark,
    "chang": Chang,
    "cr": ChenRicles,
    "kr-alpha": KRAlpha,
}
"""The integrators by name: the paper's CDM and the methods of this module."""

INTEGRATOR_OPTIONS = {name: () for name in INTEGRATORS} | {"kr-alpha": ("rho_inf",)}
"""The options each integrator takes (``integrator_options`` of :class:`~stst.hybrid.HybridTest`)."""


def _check_rho_inf(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0.0 <= value <= 1.0:
        raise ParameterError("rho_inf", "a number in [0, 1]", value)
    return float(value)


def check_integrator_options(name: str, options: Mapping | None = None) -> dict:
    """Check an integrator's name and options without a structure; return the options as a dict.

    Parameters
    ----------
    name : str
        A key of :data:`INTEGRATORS`.
    options : mapping, optional
        Keyword options (:data:`INTEGRATOR_OPTIONS`).

    Returns
    -------
    dict

    Raises
    ------
    ParameterError
        An unknown name, an option the integrator does not take, or a bad value.

    Examples
    --------
    >>> check_integrator_options("kr-alpha", {"rho_inf": 0.8})
    {'rho_inf': 0.8}
    >>> check_integrator_options("cr", {"rho_inf": 0.8})
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: integrator_options: expected no option for integrator 'cr', got {'rho_inf': 0.8}
    >>> check_integrator_options("hht")
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: integrator: expected one of 'cdm', 'newmark-average', 'newmark-explicit', 'chang', 'cr', 'kr-alpha', got 'hht'
    """
    if name not in INTEGRATORS:
        raise ParameterError("integrator", f"one of {', '.join(repr(k) for k in INTEGRATORS)}", name)
    if options is None:
        options = {}
    if not isinstance(options, Mapping):
        raise ParameterError("integrator_options", "a mapping of option names to values", options)
    allowed = INTEGRATOR_OPTIONS[name]
    unknown = [k for k in options if k not in allowed]
    if unknown:
        expected = (
            f"no option for integrator {name!r}"
            if not allowed
            else f"options of integrator {name!r} among {', '.join(repr(k) for k in allowed)}"
        )
        raise ParameterError("integrator_options", expected, dict(options))
    out = dict(options)
    if "rho_inf" in out:
        out["rho_inf"] = _check_rho_inf(out["rho_inf"])
    return out


def make_integrator(name: str, structure: Structure | OpenSeesSubstructure, dt: float, **options: object):
    """Build the integrator ``name`` of :data:`INTEGRATORS` for ``structure`` at step ``dt`` [s].

    Parameters
    ----------
    name : str
    structure : Structure or OpenSeesSubstructure
        An OpenSees model (:mod:`stst.opensees_ns`) takes ``'cdm'`` only: its
        :class:`~stst.opensees_ns.OpenSeesCentralDifference`.
    dt : float
        Integration step [s].
    **options
        The integrator's options (``rho_inf`` for ``'kr-alpha'``).

    Returns
    -------
    CentralDifference, NewmarkAverage, ExplicitNewmark, Chang, ChenRicles, KRAlpha or OpenSeesCentralDifference

    Examples
    --------
    >>> from stst.structure import paper_frame
    >>> type(make_integrator("kr-alpha", paper_frame(), 0.01, rho_inf=0.9)).__name__
    'KRAlpha'
    """
    options = check_integrator_options(name, options)
    if isinstance(structure, OpenSeesSubstructure):  # OpenSees's CentralDifference steps it ('cdm' only)
        return structure.integrator(dt, name)
    return INTEGRATORS[name](structure, dt, **options)


def amplification_matrix(name: str, omega_dt: float, xi: float = 0.0, **options: object) -> np.ndarray:
    """Amplification matrix A of Z_{i+1} = A Z_i, Z = (d, v, a), of a free SDOF oscillator.

    Built by stepping the integrator itself (m = 1 kg, Δt = 1 s, k = (ΩΔt)²,
    c = 2ξΩΔt) from each unit state with no load.

    Parameters
    ----------
    name : str
        An integrator of this module (``'newmark-explicit'`` stands for the CDM).
    omega_dt : float
        ΩΔt [rad].
    xi : float
        Damping ratio.
    **options
        The integrator's options.

    Returns
    -------
    numpy.ndarray, shape (3, 3)

    Examples
    --------
    >>> A = amplification_matrix("newmark-explicit", 1.0)
    >>> round(float(np.trace(A)), 12)      # the CDM's 2 − Ω²Δt² plus a zero root
    1.0
    """
    if name == "cdm":
        raise ParameterError(
            "integrator", "an integrator of stst.integrators_rths ('newmark-explicit' for the CDM)", name
        )
    options = check_integrator_options(name, options)
    if name == "newmark-explicit":
        options["allow_unstable"] = True
    w = check_positive("omega_dt", omega_dt)
    sdof = Structure(M=[[1.0]], C=[[2.0 * xi * w]], K=[[w * w]])
    integ = INTEGRATORS[name](sdof, 1.0, **options)
    A = np.zeros((3, 3))
    for j in range(3):
        d, v, a = integ.free_step(*(np.array([float(j == k)]) for k in range(3)))
        A[:, j] = d[0], v[0], a[0]
    return A


def spectral_radius(name: str, omega_dt: float, xi: float = 0.0, **options: object) -> float:
    """Spectral radius max |λ(A)| of :func:`amplification_matrix`.

    Parameters
    ----------
    name : str
    omega_dt : float
        ΩΔt [rad].
    xi : float
        Damping ratio.
    **options
        The integrator's options.

    Returns
    -------
    float

    Examples
    --------
    >>> spectral_radius("newmark-explicit", 2.5) > 1     # beyond ωΔt = 2
    True
    """
    return float(np.max(np.abs(np.linalg.eigvals(amplification_matrix(name, omega_dt, xi, **options)))))


def apparent_frequency(name: str, omega_dt: float, **options: object) -> tuple[float, float]:
    """Numerical Ω̄Δt and damping ratio ξ̄ of the undamped SDOF, from A's principal eigenvalues.

    λ = exp(Ω̄Δt(−ξ̄ ± i)) for the complex pair; the period elongation is
    T̄/T − 1 = ΩΔt/(Ω̄Δt) − 1.

    Parameters
    ----------
    name : str
    omega_dt : float
        ΩΔt [rad], small enough for a complex pair.

    Returns
    -------
    tuple of float
        (Ω̄Δt [rad], ξ̄).

    Examples
    --------
    >>> w, xi = apparent_frequency("cr", 0.1)
    >>> round(0.1 / w - 1, 8), round(xi, 12)           # ≈ (ΩΔt)²/12
    (0.00083278, 0.0)
    """
    lam = np.linalg.eigvals(amplification_matrix(name, omega_dt, **options))
    lam = lam[np.argmax(np.abs(lam.imag))]
    if lam.imag == 0:
        raise ParameterError("omega_dt", "a step with oscillating (complex) eigenvalues", omega_dt)
    w = abs(float(np.angle(lam)))
    return w, -math.log(abs(lam)) / w


def integrator_response(
    name: str, structure: Structure, ag: object, dt: float, *, fe: object = None, **options: object
) -> Response:
    """Response of ``structure`` at rest to a ground acceleration record with integrator ``name``.

    The implicit ``'newmark-average'`` is given the true next load at each
    step (no prediction), as a numerical integrator.

    Parameters
    ----------
    name : str
        A key of :data:`INTEGRATORS`.
    structure : Structure
    ag : array_like, shape (N,)
        Ground acceleration [m/s²] at t_k = k·dt.
    dt : float
        Sample interval and integration step [s].
    fe : array_like, shape (N,), optional
        Prescribed interface force [N]; zero by default.
    **options
        The integrator's options.

    Returns
    -------
    Response

    Examples
    --------
    >>> from stst.structure import Structure
    >>> sdof = Structure(M=[[1.0]], C=[[0.0]], K=[[(2 * np.pi) ** 2]])
    >>> r = integrator_response("newmark-average", sdof, np.full(501, -1.0), 0.001)
    >>> round(float(r.d[500, 0] * (2 * np.pi) ** 2), 4)   # 1 − cos(ω t) at t = 0.5 s
    2.0
    """
    integ = make_integrator(name, structure, dt, **options)
    ag = check_finite_array("ag", ag, ndim=1)
    fe = np.zeros_like(ag) if fe is None else check_finite_array("fe", fe, shape=(ag.size,))
    n = structure.n_dof
    d, v, a = (np.zeros((ag.size, n)) for _ in range(3))
    implicit = isinstance(integ, NewmarkAverage)
    for i in range(ag.size):
        if implicit and i + 1 < ag.size:
            integ.step(ag[i], fe[i], ag_next=ag[i + 1], fe_next=fe[i + 1])
        else:
            integ.step(ag[i], fe[i])
        d[i], v[i], a[i] = integ.d, integ.v, integ.a
    return Response(np.arange(ag.size) * integ.dt, d, v, a, ag)
