"""Time integration of the numerical substructure: the paper's explicit central difference method.

The central difference method (CDM, paper Eqs. 2–4) advances

    d_{i+1} = (M/Δt² + C/(2Δt))⁻¹ [F_i − (K − 2M/Δt²) d_i − (M/Δt² − C/(2Δt)) d_{i−1} − F_{E,i}]

with F_i = −M ι a_{g,i} and F_{E,i} = e_I f_{E,i} the measured interface force.
Once d_{i+1} is known, at t_i, the explicit targets of the interval [t_i, t_{i+1}]
follow (Eqs. 6–8):

    d_EC,i = d^I_i,   v_EC,i = (d^I_{i+1} − d^I_{i−1}) / (2Δt),
    a_EC,i+1 = (d^I_{i+1} − 2 d^I_i + d^I_{i−1}) / Δt²,

which :mod:`stst.profiles` turns into commands at the controller's samples.
Start-up (i = 0): d_{−1} = d_0 − Δt v_0 + ½Δt² a_0 with a_0 from the equation of
motion, so that Eq. 2 and Eq. 3 reproduce v_0 and a_0 exactly.

The CDM is stable for Δt < 2/ω_max (for any classical damping); a larger step is
refused with :class:`~stst.errors.StabilityError`.

The numbers are plain functions (:func:`cdm_coefficients`, :func:`cdm_step`)
over arrays so that a compiled loop can call them; :class:`CentralDifference`
only holds the parameters and the two displacement vectors of state.

Examples
--------
>>> import numpy as np
>>> from stst.structure import paper_frame
>>> cdm = CentralDifference(paper_frame(), dt=1 / 256)
>>> cdm.reset()
>>> targets = cdm.step(ag=0.1, fe=0.0)
>>> targets.d, targets.v            # at rest at t_0
(0.0, 0.0)
>>> round(targets.a, 6)             # a_EC,1 = a^I_0 = -a_g (relative coordinates)
-0.1
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from stst.arith import matvec
from stst.errors import (
    Described,
    ParameterError,
    StabilityError,
    check_choice,
    check_finite_array,
    check_positive,
)
from stst.structure import Structure, modes

__all__ = [
    "StepTargets",
    "CentralDifference",
    "Response",
    "cdm_coefficients",
    "cdm_step",
    "cdm_start",
    "stability_limit",
    "period_error",
    "response",
    "INTEGRATION_METHODS",
]

INTEGRATION_METHODS = ("cdm", "exact")
"""Methods of :func:`response`: the paper's CDM, or the exact solution for piecewise-linear loads."""


def stability_limit(structure: Structure) -> float:
    """Largest stable CDM step 2/ω_max [s] of ``structure``.

    Parameters
    ----------
    structure : Structure

    Returns
    -------
    float
        ``inf`` when the structure has no elastic mode.

    Examples
    --------
    >>> from stst.structure import paper_frame
    >>> round(stability_limit(paper_frame()), 5)
    0.02785
    """
    omega_max = float(modes(structure).omega.max())
    return np.inf if omega_max == 0 else 2.0 / omega_max


def period_error(omega: float, dt: float) -> float:
    """Relative period elongation T̄/T − 1 of the undamped CDM.

    The CDM recurrence d_{n+1} = (2 − ω²Δt²) d_n − d_{n−1} has the discrete
    frequency Ω̄ with sin(Ω̄Δt/2) = ωΔt/2, hence
    T̄/T = (ωΔt/2) / arcsin(ωΔt/2) ≈ 1 − (ωΔt)²/24 (the CDM *shortens* the period).

    Parameters
    ----------
    omega : float
        Natural circular frequency [rad/s].
    dt : float
        Time step [s], with ωΔt < 2.

    Returns
    -------
    float

    Examples
    --------
    >>> e = period_error(2 * 3.141592653589793, 0.01)
    >>> round(e, 6), round(-(2 * 3.141592653589793 * 0.01) ** 2 / 24, 6)
    (-0.000165, -0.000164)
    """
    omega = check_positive("omega", omega)
    dt = check_positive("dt", dt)
    x = omega * dt / 2
    if x >= 1:
        raise StabilityError("dt", f"dt < 2/omega = {2 / omega:.6g} s", dt)
    return float(x / np.arcsin(x) - 1.0)


def cdm_coefficients(M: np.ndarray, C: np.ndarray, K: np.ndarray, dt: float) -> tuple[np.ndarray, ...]:
    """Precompute the CDM update matrices for step ``dt``.

    Returns ``(A_inv, B, D)`` with A = M/Δt² + C/(2Δt), B = K − 2M/Δt² and
    D = M/Δt² − C/(2Δt), so that d_{i+1} = A⁻¹ (F_i − B d_i − D d_{i−1}).

    Parameters
    ----------
    M, C, K : numpy.ndarray, shape (n, n)
    dt : float

    Returns
    -------
    tuple of numpy.ndarray

    Examples
    --------
    >>> import numpy as np
    >>> A_inv, B, D = cdm_coefficients(np.eye(1), np.zeros((1, 1)), 4 * np.eye(1), 0.5)
    >>> float(A_inv[0, 0]), float(B[0, 0]), float(D[0, 0])
    (0.25, -4.0, 4.0)
    """
    A = M / dt**2 + C / (2 * dt)
    return np.linalg.inv(A), K - 2 * M / dt**2, M / dt**2 - C / (2 * dt)


def cdm_step(
    A_inv: np.ndarray, B: np.ndarray, D: np.ndarray, d: np.ndarray, d_prev: np.ndarray, force: np.ndarray
) -> np.ndarray:
    """One CDM step, Eq. 4: return d_{i+1} from d_i, d_{i−1} and the net force F_i − F_{E,i}.

    Parameters
    ----------
    A_inv, B, D : numpy.ndarray, shape (n, n)
        From :func:`cdm_coefficients`.
    d, d_prev : numpy.ndarray, shape (n,)
        d_i and d_{i−1}.
    force : numpy.ndarray, shape (n,)
        F_i − F_{E,i} [N].

    Returns
    -------
    numpy.ndarray, shape (n,)

    Examples
    --------
    >>> import numpy as np
    >>> co = cdm_coefficients(np.eye(1), np.zeros((1, 1)), np.eye(1), 0.1)
    >>> cdm_step(*co, np.array([1.0]), np.array([1.0]), np.zeros(1))   # (2 - ω²Δt²) d - d
    array([0.99])
    """
    return matvec(A_inv, force - matvec(B, d) - matvec(D, d_prev))


def cdm_start(
    M: np.ndarray, C: np.ndarray, K: np.ndarray, dt: float, d0: np.ndarray, v0: np.ndarray, force0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Start-up of the CDM: return (d_{−1}, a_0).

    a_0 = M⁻¹ (F_0 − F_{E,0} − C v_0 − K d_0) and d_{−1} = d_0 − Δt v_0 + ½Δt² a_0.

    Parameters
    ----------
    M, C, K : numpy.ndarray, shape (n, n)
    dt : float
    d0, v0 : numpy.ndarray, shape (n,)
        Initial displacement [m] and velocity [m/s].
    force0 : numpy.ndarray, shape (n,)
        F_0 − F_{E,0} [N].

    Returns
    -------
    tuple of numpy.ndarray

    Examples
    --------
    >>> import numpy as np
    >>> d_m1, a0 = cdm_start(np.eye(1), np.zeros((1, 1)), np.eye(1), 0.1,
    ...                      np.array([1.0]), np.zeros(1), np.zeros(1))
    >>> float(a0[0]), round(float(d_m1[0]), 6)
    (-1.0, 0.995)
    """
    a0 = np.linalg.solve(M, force0 - C @ v0 - K @ d0)
    return d0 - dt * v0 + 0.5 * dt**2 * a0, a0


@dataclass(frozen=True)
class StepTargets:
    """Explicit interface targets of one integration interval [t_i, t_{i+1}] (paper Eqs. 6–8).

    Attributes
    ----------
    t : float
        t_i [s].
    d : float
        d_EC,i = d^I_i [m] (relative to the ground).
    v : float
        v_EC,i = v^I_i [m/s], central difference (Eq. 2).
    a : float
        a_EC,i+1 = a^I_i [m/s²], Eq. 6.
    d_next : float
        d^I_{i+1} [m], the displacement-only target of traditional STST.
    a_prev : float or None
        a^I_{i−1} [m/s²], the previous step's acceleration target (None at the
        first step); the cubic profile of :mod:`stst.profiles` uses it.

    Examples
    --------
    >>> StepTargets(t=0.0, d=0.0, v=0.1, a=0.0, d_next=0.001).d_next
    0.001
    """

    t: float
    d: float
    v: float
    a: float
    d_next: float
    a_prev: float | None = None


class CentralDifference:
    """The paper's explicit CDM as a stepping block for a hybrid test.

    Each :meth:`step` takes the ground acceleration a_{g,i} and the measured
    interface force f_{E,i} at t_i, computes d_{i+1} (Eq. 4), updates v_i, a_i
    (Eqs. 2, 3) and returns the interval's :class:`StepTargets`.

    Parameters
    ----------
    structure : Structure
        The numerical substructure.
    dt : float
        Integration step Δt [s], below the stability limit 2/ω_max.

    Raises
    ------
    StabilityError
        If ``dt`` ≥ 2/ω_max; the message gives both numbers.

    Attributes
    ----------
    d, v, a : numpy.ndarray
        Full response vectors d_i, v_i, a_i of the last completed step.

    Examples
    --------
    >>> from stst.structure import paper_frame
    >>> CentralDifference(paper_frame(), dt=0.03)
    Traceback (most recent call last):
    ...
    stst.errors.StabilityError: dt: expected dt < 2/omega_max = 0.027851 s (omega_max = 71.81 rad/s), got 0.03
    """

    def __init__(self, structure: Structure, dt: float):
        if not isinstance(structure, Structure):
            raise ParameterError(
                "structure", "a stst.structure.Structure", Described(type(structure).__name__)
            )
        self.structure = structure
        self.dt = check_positive("dt", dt)
        limit = stability_limit(structure)
        if self.dt >= limit:
            omega_max = 2.0 / limit
            raise StabilityError(
                "dt", f"dt < 2/omega_max = {limit:.6f} s (omega_max = {omega_max:.2f} rad/s)", dt
            )
        self._A_inv, self._B, self._D = cdm_coefficients(structure.M, structure.C, structure.K, self.dt)
        self._Mi = structure.M @ structure.influence
        self._e = structure.interface_vector
        self.reset()

    def _force(self, ag: float, fe: float) -> np.ndarray:
        return -self._Mi * ag - self._e * fe

    def reset(self, d0: object = None, v0: object = None) -> None:
        """Restart at t_0 from ``d0``, ``v0`` (relative, zero by default).

        The start-up value d_{−1} is computed by the first :meth:`step`, from the
        ground acceleration and interface force it receives at t_0.

        Parameters
        ----------
        d0, v0 : array_like, shape (n,), optional
            Initial displacement [m] and velocity [m/s].
        """
        n = self.structure.n_dof
        self._d = np.zeros(n) if d0 is None else check_finite_array("d0", d0, shape=(n,))
        self._v0 = np.zeros(n) if v0 is None else check_finite_array("v0", v0, shape=(n,))
        self._d_prev = self._d
        self._i = 0
        self.d, self.v = self._d.copy(), self._v0.copy()
        self.a = np.zeros(n)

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
            Measured interface force f_{E,i} [N] (the specimen's base shear).

        Returns
        -------
        StepTargets
        """
        force = self._force(ag, fe)
        if self._i == 0:
            s = self.structure
            self._d_prev, _ = cdm_start(s.M, s.C, s.K, self.dt, self._d, self._v0, force)
        d_next = cdm_step(self._A_inv, self._B, self._D, self._d, self._d_prev, force)
        dt = self.dt
        self.d = self._d
        self.v = (d_next - self._d_prev) / (2 * dt)
        self.a = (d_next - 2 * self._d + self._d_prev) / dt**2
        k = self.structure.interface_dof
        targets = StepTargets(
            t=self._i * dt,
            d=float(self._d[k]),
            v=float(self.v[k]),
            a=float(self.a[k]),
            d_next=float(d_next[k]),
            a_prev=None if self._i == 0 else self._a_prev,
        )
        self._a_prev = targets.a
        self._d_prev, self._d = self._d, d_next
        self._i += 1
        return targets


@dataclass(frozen=True)
class Response:
    """Relative response of a structure on a uniform time grid.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Time [s].
    d, v, a : numpy.ndarray, shape (N, n)
        Relative displacement [m], velocity [m/s] and acceleration [m/s²].
    ag : numpy.ndarray, shape (N,)
        Ground acceleration used [m/s²]; absolute acceleration is ``a + ag[:, None]``.

    Examples
    --------
    >>> import numpy as np
    >>> from stst.structure import Structure
    >>> r = response(Structure([[1.0]], [[0.0]], [[1.0]]), np.ones(3), 0.1)
    >>> r.absolute_acceleration.shape
    (3, 1)
    """

    t: np.ndarray
    d: np.ndarray
    v: np.ndarray
    a: np.ndarray
    ag: np.ndarray

    @property
    def absolute_acceleration(self) -> np.ndarray:
        """Absolute acceleration a + ι a_g [m/s²] (unit influence assumed), shape (N, n)."""
        return self.a + self.ag[:, None]


def _exact_response(structure: Structure, ag: np.ndarray, fe: np.ndarray, dt: float) -> Response:
    # State x = [d, v]; ẋ = A x + Bu u with u = [a_g, f_E] varying linearly over each step
    # (first-order hold). The augmented exponential gives the exact discrete map.
    n = structure.n_dof
    Minv = np.linalg.inv(structure.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ structure.K, -Minv @ structure.C]])
    Bu = np.zeros((2 * n, 2))
    Bu[n:, 0] = -structure.influence
    Bu[n:, 1] = -Minv @ structure.interface_vector
    size = 2 * n + 4
    aug = np.zeros((size, size))
    aug[: 2 * n, : 2 * n] = A * dt
    aug[: 2 * n, 2 * n : 2 * n + 2] = Bu * dt
    aug[2 * n : 2 * n + 2, 2 * n + 2 :] = np.eye(2)
    E = scipy.linalg.expm(aug)
    Phi = E[: 2 * n, : 2 * n]
    G1 = E[: 2 * n, 2 * n : 2 * n + 2]  # response to u held at its start value ...
    G2 = E[: 2 * n, 2 * n + 2 :]  # ... plus the ramp (u_{k+1} - u_k) / dt · τ
    u = np.column_stack([ag, fe])
    x = np.zeros((ag.size, 2 * n))
    for k in range(ag.size - 1):
        x[k + 1] = Phi @ x[k] + G1 @ u[k] + G2 @ (u[k + 1] - u[k])
    d, v = x[:, :n], x[:, n:]
    a = -(d @ (Minv @ structure.K).T + v @ (Minv @ structure.C).T) + u @ Bu[n:].T
    return Response(np.arange(ag.size) * dt, d, v, a, ag)


def _cdm_response(structure: Structure, ag: np.ndarray, fe: np.ndarray, dt: float) -> Response:
    cdm = CentralDifference(structure, dt)
    n = structure.n_dof
    d = np.zeros((ag.size, n))
    v = np.zeros((ag.size, n))
    a = np.zeros((ag.size, n))
    for i in range(ag.size):
        cdm.step(ag[i], fe[i])
        d[i], v[i], a[i] = cdm.d, cdm.v, cdm.a
    return Response(np.arange(ag.size) * dt, d, v, a, ag)


def response(
    structure: Structure,
    ag: object,
    dt: float,
    *,
    fe: object = None,
    method: str = "cdm",
) -> Response:
    """Response of ``structure`` at rest to a ground acceleration record, in one shot.

    Parameters
    ----------
    structure : Structure
    ag : array_like, shape (N,)
        Ground acceleration [m/s²] at t_k = k·dt.
    dt : float
        Sample interval of ``ag`` and integration step [s].
    fe : array_like, shape (N,), optional
        Prescribed interface force [N]; zero by default.
    method : {'cdm', 'exact'}
        ``'cdm'``: the paper's explicit CDM (Eqs. 2–4) with its start-up;
        ``'exact'``: the exact solution for loads varying linearly between samples
        (state-space matrix exponential), an independent reference.

    Returns
    -------
    Response

    Examples
    --------
    >>> import numpy as np
    >>> from stst.structure import Structure
    >>> sdof = Structure(M=[[1.0]], C=[[0.0]], K=[[(2 * np.pi) ** 2]])
    >>> ag = np.full(2001, -1.0)                     # a unit step of force per unit mass
    >>> r = response(sdof, ag, 0.001, method="exact")
    >>> round(float(r.d[500, 0] * (2 * np.pi) ** 2), 6)   # 1 - cos(ω t) at t = 0.5 s
    2.0
    """
    check_choice("method", method, INTEGRATION_METHODS)
    dt = check_positive("dt", dt)
    ag = check_finite_array("ag", ag, ndim=1)
    fe = np.zeros_like(ag) if fe is None else check_finite_array("fe", fe, shape=(ag.size,))
    if method == "cdm":
        return _cdm_response(structure, ag, fe, dt)
    return _exact_response(structure, ag, fe, dt)
