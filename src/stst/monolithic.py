"""Monolithic reference with a nonlinear specimen: the frame and its tanks integrated as one ODE.

:func:`~stst.reference.structure_with_tld` can join the frame and a *linear* tank
into one linear Structure that is integrated exactly. A nonlinear tank cannot be
joined that way. :func:`monolithic_response` integrates the frame and ``count``
identical tanks on its interface DOF (the roof) as one system of ordinary
differential equations, either with :mod:`scipy.integrate`'s error-controlled
solvers (DOP853 by default, Radau as an option) at a tight tolerance, or with
classical fixed-step RK4 on the ground's own sample grid (``method='RK4'``, the
fast path for records sampled at the controller's rate). It then checks
convergence by integrating again with tolerances 100 times tighter, or with
twice the RK4 sub-steps.

The specimen is any model written as an ODE in the absolute acceleration a of its
support (:class:`ODESpecimen`): its state x obeys ẋ = R(x, a), and F(x, a) is the
force the support applies to the tank and its contents. F is positive along a and
tends to m_w a under a steady a, as in the output of :meth:`Specimen.step
<stst.specimens.Specimen.step>`. The tank loads the roof with −F. Both R and F
must be *affine* in a:

    R(x, a) = R0(x) + Ra(x) a,        F(x, a) = F0(x) + Fa(x) a.

The monolithic state is y = [d, ḋ, x], with d the frame's displacements relative
to the ground and x the state of one tank. All tanks are identical and move
together, so one tank's state is integrated and its force is multiplied by
``count`` (n_t):

    M d̈ + C ḋ + K d = −M ι a_g − e_r n_t F(x, a_r),     a_r = d̈_r + ι_r a_g,
    ẋ = R(x, a_r).

Algebraic loop: F depends on the roof's acceleration a_r, and a_r depends on F
through the added mass Fa. On each right-hand-side call the coefficients are
evaluated at a = 0 and a = 1 (F0 = F(x, 0), Fa = F(x, 1) − F0, and the same for
R). The roof equation is then solved exactly with this added mass. Write
u = M⁻¹ e_r and z = M⁻¹ (−M ι a_g − C ḋ − K d − e_r n_t (F0 + Fa ι_r a_g)), the
acceleration with the added mass left out. The mass matrix M + n_t Fa e_r e_rᵀ
is a rank-one update of M, and the Sherman–Morrison formula gives

    d̈ = z − u · n_t Fa z_r / (1 + n_t Fa u_r),

with no iteration. The affinity check, made at rest, at the peak roof
displacement and at the end of a run, also requires 1 + n_t Fa u_r > 0, i.e. a
positive effective mass.

Ground motion: the acceleration is linear between its samples (the
:class:`~stst.motions.GroundKinematics` convention), so the right-hand side has a
kink at every sample. The run is integrated piecewise, one sample interval at a
time. Inside an interval a_g(t) is a straight line, evaluated exactly, and the
error control sees a smooth problem. The solver classes that
:func:`scipy.integrate.solve_ivp` dispatches to (``scipy.integrate.DOP853``,
``scipy.integrate.Radau``) are stepped directly. Each interval then starts with
the step size that the previous one reached, so a restart costs no step-size
search. Every step that holds output times builds its dense output once;
DOP853's costs three more evaluations. Outputs therefore come at any grid
``dt_out``, which need not be aligned with the samples.

Measured costs (paper frame with 24 ten-mode linear tanks, 30 s synthetic record
at dt = 0.01 s, rtol = 1e-10, atol = 1e-12; errors are relative to the peak roof
displacement, against the exact reference):

- one ``solve_ivp`` over the whole record, with a_g interpolated inside the
  right-hand side: 5.1·10⁵ evaluations and an error of 5.5e-7
  (``max_step = dt`` gives 8.4e-7);
- piecewise: 8.4·10⁴ evaluations and an error of 2.7e-11, about 3 s on one core
  of the development machine. The check run at rtol = 1e-12 costs 1.5 times
  that. A 54 s record with outputs at 1/2048 s takes about 12 s in all;
- Radau (order 5) at rtol = 1e-10 needs steps of about 2e-4 s, roughly 15
  times DOP853's cost.

RK4 (``method='RK4'``): ``substeps`` classical Runge–Kutta steps per sample
interval, a_g linear across the interval (evaluated at each stage's time), on
the same right-hand side, Sherman–Morrison solve included. The outputs are the
samples themselves (``dt_out`` must be the ground's dt), so no step straddles a
kink. Its error is fourth order in h = dt/substeps: doubling ``substeps``
divides it by 16, and the convergence check (twice the sub-steps) measures
15/16 of the coarse run's error. A record taken at the controller's rate
(the table's measured acceleration at 2048 Hz, as in an STT) has intervals
shorter than DOP853's own step at rtol = 1e-10: DOP853 then takes one step per
interval, pays the restart and its dense output 20 000 times per 10 s, and its
check at 100 times tighter tolerances takes the very same steps, so it reports
a change of 0. For the :class:`~stst.specimens.MultimodalTLD` and the linear
tank of :func:`linear_tld_ode`, RK4 runs the pure functions of
:mod:`stst.kernels.whole`, compiled with numba when it is installed (the same
functions interpreted otherwise, with the same bits); any other ODE specimen
runs through its Python methods.

Measured costs at 2048 Hz (paper frame, 24 eleven-mode MultimodalTLD tanks, El
Centro 1940 NS (RSN6) scaled to 0.7 m/s², one core of the development machine,
each with its convergence check):

- RK4, 4 sub-steps, compiled: 1.3 s for the whole 53.7 s record (1.1·10⁵
  intervals, 5.3·10⁶ evaluations; 5 to 8 s to compile once, then cached on disk);
  the check reports a change of 6e-10;
- RK4 interpreted: 3.0 s for 2 s of it (about 80 s for the whole record);
- DOP853 at rtol = 1e-10: 11 s for 2 s of it (about 300 s for the whole
  record); RK4 agrees with it to 1.2e-12 of the peak roof displacement.

Examples
--------
>>> from stst.motions import integrate, synthetic_motion
>>> from stst.specimens import LinearTLD, paper_tank
>>> from stst.structure import paper_frame
>>> ground = integrate(synthetic_motion(seed=0, duration=2.0))
>>> tank = linear_tld_ode(LinearTLD(paper_tank(), n_modes=2))
>>> r, info = monolithic_response(paper_frame(), tank, 24, ground, dt_out=0.01)
>>> r.d.shape, info["method"], info["rel_change_on_refinement"] < 1e-8
((201, 3), 'DOP853', True)

RK4 with 4 sub-steps of 2.5 ms (on a 100 Hz record its error is about 1e-6 of the peak):

>>> r4, info = monolithic_response(paper_frame(), tank, 24, ground, dt_out=0.01, method="RK4")
>>> info["substeps"], info["rel_change_on_refinement"] < 1e-6
(4, True)
>>> bool(np.max(np.abs(r4.d - r.d)) < 2e-6 * np.max(np.abs(r.d)))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import scipy.integrate

from stst.errors import (
    Described,
    ParameterError,
    check_choice,
    check_finite_array,
    check_integer,
    check_positive,
)
from stst.integrators import Response
from stst.kernels import ENGINES, NoKernel, require_numba, use_compiled
from stst.kernels import whole as kernel
from stst.motions import GroundKinematics
from stst.specimens import LinearTLD, MultimodalTLD
from stst.specimens.tank import wall_elevation_factors
from stst.structure import Structure

__all__ = ["ODESpecimen", "MonolithicResponse", "linear_tld_ode", "monolithic_response"]

METHODS = ("DOP853", "Radau", "RK4")
"""The integrators of :func:`monolithic_response`: two :mod:`scipy.integrate` solvers and fixed-step RK4."""

_SOLVERS = {"DOP853": scipy.integrate.DOP853, "Radau": scipy.integrate.Radau}
_REFINEMENT = 100.0
"""Factor by which the convergence check tightens rtol and atol."""
_SMALLEST_RTOL = 100 * np.finfo(float).eps
"""scipy's floor on rtol (it warns and raises a smaller one to this)."""
_AFFINE_PROBE = 3.0
"""Support acceleration [m/s²] at which the affinity check compares with the line through 0 and 1."""
_AFFINE_TOLERANCE = 1e-9
"""Allowed departure from that line, relative to the values' size."""


@runtime_checkable
class ODESpecimen(Protocol):
    """A specimen model written as an ODE in its support's absolute acceleration.

    Both methods must be affine in ``a_table`` [m/s²] and must leave the object
    unchanged: they are pure functions of their arguments.
    :func:`monolithic_response` checks the affinity at rest, at the peak roof
    displacement and at the end of a run.

    Examples
    --------
    >>> from stst.specimens import LinearTLD, paper_tank
    >>> isinstance(linear_tld_ode(LinearTLD(paper_tank(), n_modes=2)), ODESpecimen)
    True
    >>> isinstance(LinearTLD(paper_tank()), ODESpecimen)   # it steps, and has no ODE methods
    False
    """

    def ode_state0(self) -> np.ndarray:
        """The state at rest at t = 0, shape (n_x,)."""

    def ode_rates(self, x: np.ndarray, a_table: float) -> np.ndarray:
        """dx/dt at state ``x`` under support acceleration ``a_table``, shape (n_x,)."""

    def ode_force(self, x: np.ndarray, a_table: float) -> float:
        """Force the support applies to the specimen [N] (≈ m a at low frequency)."""


@dataclass(frozen=True)
class MonolithicResponse(Response):
    """Response of the frame with its specimens, from :func:`monolithic_response`.

    ``t``, ``d``, ``v``, ``a`` and ``ag`` are as in
    :class:`~stst.integrators.Response`, for the frame's DOFs.

    Attributes
    ----------
    specimen_state : numpy.ndarray, shape (N, n_x)
        State of one specimen (all ``count`` move together).
    interface_force : numpy.ndarray, shape (N,)
        ``count`` × the force the roof applies to one specimen [N]. The frame
        feels −``interface_force`` at its interface DOF.

    Examples
    --------
    >>> from stst.motions import integrate, synthetic_motion
    >>> from stst.specimens import LinearTLD, paper_tank
    >>> from stst.structure import paper_frame
    >>> tank = linear_tld_ode(LinearTLD(paper_tank(), n_modes=2))
    >>> ground = integrate(synthetic_motion(seed=0, duration=0.5))
    >>> r, _ = monolithic_response(paper_frame(), tank, 24, ground, dt_out=0.01, refine=False)
    >>> r.d.shape, r.specimen_state.shape, r.interface_force.shape
    ((51, 3), (51, 4), (51,))
    """

    specimen_state: np.ndarray
    interface_force: np.ndarray


class _LinearTLDODE:
    """:class:`~stst.specimens.LinearTLD` as an :class:`ODESpecimen`, x = [q_1 … q_N, q̇_1 … q̇_N].

    The modes obey q̈_j + 2ζ_jω_j q̇_j + ω_j² q_j = −a and F = m_w a + Σ m_j q̈_j
    (:func:`~stst.reference.structure_with_tld`'s equations). With
    ``amplitude_damping`` > 0, mode 1 has the extra damping ratio
    ζ_extra = amplitude_damping · Â_1/h as a continuous term: q̈_1 gains
    −2ζ_extra ω_1 q̇_1 and F gains −2 m_1 ζ_extra ω_1 q̇_1. ``LinearTLD.step``
    applies the same term by first-order operator splitting, so it converges to
    this ODE as dt → 0. ``tld`` is the model adapted.
    """

    def __init__(self, tld: LinearTLD):
        n = tld.omegas.size
        w, zeta = tld.omegas, tld.damping_ratios
        masses = tld.tank.water_mass * tld.mass_fractions
        self.tld = tld
        self._n = n
        self._A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(w**2), -np.diag(2 * zeta * w)]])
        self._b = np.concatenate([np.zeros(n), -np.ones(n)])
        self._row = np.concatenate([masses * w**2, masses * 2 * zeta * w])
        self._rigid_mass = tld.tank.water_mass - float(masses.sum())
        wall = wall_elevation_factors(tld.tank.length, tld.tank.depth, n)[0]
        # ζ_extra = _amplitude · √(q₁² + (q̇₁/ω₁)²)
        self._amplitude = tld.amplitude_damping * wall / tld.tank.depth
        self._w1, self._m1 = float(w[0]), float(masses[0])
        self.kernel_constants = np.concatenate(  # stst.kernels.whole's layout (L_*)
            [[n, self._rigid_mass, self._amplitude, self._w1, self._m1], w**2, 2 * zeta * w, masses]
        ).astype(float)

    @property
    def mass(self) -> float:
        """Water mass [kg]."""
        return self.tld.tank.water_mass

    def _extra(self, x: np.ndarray) -> float:
        """2 ζ_extra ω_1 q̇_1: the amplitude-dependent damping's deceleration of mode 1 [m/s²]."""
        q1, v1 = x[0], x[self._n]
        r = v1 / self._w1
        return 2.0 * self._amplitude * math.sqrt(q1 * q1 + r * r) * self._w1 * v1

    def ode_state0(self) -> np.ndarray:
        """Water at rest."""
        return np.zeros(2 * self._n)

    def ode_rates(self, x: np.ndarray, a_table: float) -> np.ndarray:
        """[q̇, q̈] under support acceleration ``a_table``."""
        rates = self._A @ x + self._b * a_table
        if self._amplitude > 0.0:
            rates[self._n] -= self._extra(x)
        return rates

    def ode_force(self, x: np.ndarray, a_table: float) -> float:
        """F = m_0 a − Σ m_j (ω_j² q_j + 2ζ_jω_j q̇_j) (− the amplitude term) [N]."""
        force = self._rigid_mass * a_table - float(self._row @ x)
        if self._amplitude > 0.0:
            force -= self._m1 * self._extra(x)
        return force


def linear_tld_ode(tld: LinearTLD) -> ODESpecimen:
    """One :class:`~stst.specimens.LinearTLD` tank as an :class:`ODESpecimen`.

    State x = [q_1 … q_N, q̇_1 … q̇_N]: each sloshing mode's displacement relative
    to the tank [m] and its rate [m/s]. The rates are q̈_j = −ω_j² q_j −
    2ζ_jω_j q̇_j − a and the force is F = m_w a + Σ m_j q̈_j, the equations that
    :func:`~stst.reference.structure_with_tld` assembles. A tank with
    ``amplitude_damping`` > 0 gets its extra damping of mode 1 as a continuous
    (nonlinear) term. ``LinearTLD.step`` applies that term by operator
    splitting, which is first order in dt.

    Parameters
    ----------
    tld : LinearTLD
        The tank model (it is not modified; its ``step`` state is not used).

    Returns
    -------
    ODESpecimen

    Raises
    ------
    ParameterError
        If ``tld`` is not a LinearTLD.

    Examples
    --------
    >>> import numpy as np
    >>> from stst.specimens import LinearTLD, paper_tank
    >>> tank = linear_tld_ode(LinearTLD(paper_tank(), n_modes=3))
    >>> x = tank.ode_state0()
    >>> round(tank.ode_force(x, 1.0), 3)     # at rest only the rigid remainder (3 modes) reacts
    0.994
    >>> tank.ode_rates(x, 1.0)[3:].tolist()   # every mode is pushed back by the acceleration
    [-1.0, -1.0, -1.0]
    """
    if not isinstance(tld, LinearTLD):
        raise ParameterError("tld", "a stst.specimens.LinearTLD", Described(type(tld).__name__))
    return _LinearTLDODE(tld)


class _Whole:
    """The frame with ``count`` specimens at its interface DOF: right-hand side and the added-mass algebra."""

    def __init__(self, structure: Structure, specimen: ODESpecimen, count: int):
        n, r = structure.n_dof, structure.interface_dof
        Minv = np.linalg.inv(structure.M)
        self.n, self.r, self.count = n, r, float(count)
        self.frame = -np.hstack([Minv @ structure.K, Minv @ structure.C])  # z = frame @ [d, ḋ] + …
        self.iota = structure.influence
        self.iota_r = float(structure.influence[r])
        self.u = Minv[:, r].copy()  # M⁻¹ e_r (M is symmetric)
        self.u_r = float(self.u[r])
        self.rates = specimen.ode_rates
        self.force = specimen.ode_force
        self.segment = (0.0, 0.0, 0.0)  # (t_k, a_g(t_k), slope) of the current sample interval

    def ground(self, t: float) -> float:
        """a_g(t) on the current sample interval [m/s²]."""
        t0, a0, slope = self.segment
        return a0 + slope * (t - t0)

    def solve(self, y: np.ndarray, ag: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Frame acceleration d̈, specimen rates and force at state ``y`` under ground acceleration ``ag``."""
        n, r = self.n, self.r
        x = y[2 * n :]
        f0 = float(self.force(x, 0.0))
        fa = float(self.force(x, 1.0)) - f0
        r0 = self.rates(x, 0.0)
        ra = self.rates(x, 1.0) - r0
        added = self.count * fa  # the specimens' added mass at the roof [kg]
        acc = self.frame @ y[: 2 * n]  # z: the acceleration without the added mass
        acc -= self.iota * ag
        acc -= self.u * (self.count * f0 + added * self.iota_r * ag)
        acc -= self.u * (added * acc[r] / (1.0 + added * self.u_r))  # Sherman–Morrison
        a_r = acc[r] + self.iota_r * ag
        return acc, r0 + ra * a_r, f0 + fa * a_r

    def derivative(self, y: np.ndarray, ag: float) -> np.ndarray:
        """dy/dt at state ``y`` under ground acceleration ``ag``, a new array."""
        acc, rates, _ = self.solve(y, ag)
        return np.concatenate([y[self.n : 2 * self.n], acc, rates])

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """dy/dt at time ``t`` of the current sample interval, a new array (the solvers keep the one returned)."""
        return self.derivative(y, self.ground(t))


def _check_specimen(specimen: object) -> np.ndarray:
    """Check the ODE interface of ``specimen`` and return its initial state."""
    missing = [
        m for m in ("ode_state0", "ode_rates", "ode_force") if not callable(getattr(specimen, m, None))
    ]
    if missing:
        raise ParameterError(
            "specimen",
            "an ODE specimen with ode_state0(), ode_rates(x, a_table) and ode_force(x, a_table)",
            Described(f"a {type(specimen).__name__} without {', '.join(missing)}"),
        )
    x0 = check_finite_array("specimen.ode_state0()", specimen.ode_state0(), ndim=1, min_size=0)
    rates = np.asarray(specimen.ode_rates(x0, 0.0))
    if rates.shape != x0.shape or not np.all(np.isfinite(rates)):
        raise ParameterError(
            "specimen.ode_rates(x, a_table)",
            f"finite rates of the state's shape {x0.shape}",
            Described(f"shape {rates.shape}" if rates.shape != x0.shape else "non-finite rates"),
        )
    force = specimen.ode_force(x0, 0.0)
    if np.ndim(force) != 0 or not np.isfinite(force):
        raise ParameterError("specimen.ode_force(x, a_table)", "a finite scalar force [N]", force)
    return x0


def _check_affine(whole: _Whole, x: np.ndarray, t: float) -> None:
    """Check that the specimen is affine in a_table at state ``x`` (time ``t``) with a positive effective mass."""
    p = _AFFINE_PROBE
    for name, f in (("ode_force", whole.force), ("ode_rates", whole.rates)):
        v0, v1, vp = (np.asarray(f(x, a), dtype=float) for a in (0.0, 1.0, p))
        scale = max(float(np.max(np.abs(np.stack([v0, v1, vp])), initial=0.0)), np.finfo(float).tiny)
        gap = float(np.max(np.abs(vp - (v0 + p * (v1 - v0))), initial=0.0))
        if not gap <= _AFFINE_TOLERANCE * scale:
            raise ParameterError(
                f"specimen.{name}(x, a_table)",
                "a function affine in a_table (the value at a = 3 m/s2 on the line through a = 0 and 1)",
                Described(f"a departure of {gap / scale:.3g} relative at t = {t:g} s"),
            )
    fa = float(whole.force(x, 1.0)) - float(whole.force(x, 0.0))
    if not 1.0 + whole.count * fa * whole.u_r > 0.0:
        raise ParameterError(
            "specimen.ode_force(x, a_table)",
            "an acceleration coefficient dF/da that keeps the roof's effective mass positive",
            Described(f"dF/da = {fa:g} kg at t = {t:g} s with count = {whole.count:g}"),
        )


def _edges(ground: GroundKinematics, t_end: float) -> np.ndarray:
    """Starts of the sample intervals inside [0, t_end), then t_end."""
    tg = ground.time
    inner = tg[(tg > 0.0) & (tg < t_end - 1e-9 * ground.dt)]
    return np.concatenate([[0.0], inner, [t_end]])


def _integrate(
    whole: _Whole,
    ground: GroundKinematics,
    y0: np.ndarray,
    t_out: np.ndarray,
    method: str,
    rtol: float,
    atol: float,
) -> tuple[np.ndarray, int]:
    """States at ``t_out`` (shape (N, n_y)) and the number of right-hand-side calls, piecewise per sample."""
    solver_class = _SOLVERS[method]
    acc, dt = ground.acceleration, ground.dt
    edges = _edges(ground, float(t_out[-1]))
    out = np.empty((t_out.size, y0.size))
    out[0] = y0
    y, h, j, nfev = y0, None, 1, 0
    for k in range(edges.size - 1):
        i = min(k, acc.size - 2)
        whole.segment = (i * dt, float(acc[i]), float(acc[i + 1] - acc[i]) / dt)
        span = edges[k + 1] - edges[k]
        solver = solver_class(
            whole.rhs,
            edges[k],
            y,
            edges[k + 1],
            rtol=rtol,
            atol=atol,
            first_step=None if h is None else min(h, span),
        )
        while solver.status == "running":
            message = solver.step()
            if solver.status == "failed":
                raise RuntimeError(f"{method} failed at t = {solver.t:g} s: {message}")
            stop = int(np.searchsorted(t_out, solver.t, side="right"))
            inside = stop - 1 if stop > j and t_out[stop - 1] == solver.t else stop
            if inside > j:  # one dense output per step (DOP853's costs three more calls)
                out[j:inside] = solver.dense_output()(t_out[j:inside]).T
            out[inside:stop] = solver.y
            j = stop
            if solver.status == "running" or h is None:
                h = solver.step_size  # carried to the next interval (not the last, truncated, step)
        nfev += solver.nfev
        y = solver.y
    return out, nfev


def _tank_kernel(specimen: ODESpecimen) -> tuple[int, np.ndarray] | None:
    """The kind and constants of the specimen's tank in :mod:`stst.kernels.whole`, or None if it has none."""
    if isinstance(specimen, MultimodalTLD):  # the sample period in its constants is its step's, not used here
        return kernel.MULTIMODAL, np.array(specimen.kernel_constants(0.0))
    if isinstance(specimen, _LinearTLDODE):
        return kernel.LINEAR, specimen.kernel_constants
    return None


def _rk4_compiled(engine: str, specimen: ODESpecimen, tank: tuple | None) -> bool:
    """Whether the compiled RK4 runs, for ``engine`` (a notice or a refusal as :func:`use_compiled`)."""

    def check() -> None:
        if tank is None:
            raise NoKernel(
                f"the specimen {type(specimen).__name__} has no compiled kernel "
                "(MultimodalTLD and linear_tld_ode have one)"
            )
        require_numba()

    return use_compiled(engine, check)


def _rk4(
    whole: _Whole,
    tank: tuple | None,
    compiled: bool,
    acc: np.ndarray,
    dt: float,
    y0: np.ndarray,
    substeps: int,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Classical RK4 over the sample intervals of ``acc``: the states at every sample (N, n_y).

    With a tank kernel (:mod:`stst.kernels.whole`, compiled or interpreted) also
    the frame's accelerations (N, n) and one specimen's forces (N,); else those are None.
    """
    if tank is None:
        return _rk4_numpy(whole, acc, dt, y0, substeps), None, None
    kind, c = tank
    n, size = whole.n, y0.size
    x0 = y0[2 * n :]
    f = kernel.frame_constants(whole.frame, whole.iota, whole.u, whole.r, int(whole.count))
    states, accel, force = np.zeros(acc.size * size), np.zeros(acc.size * n), np.zeros(acc.size)
    states[: x0.size] = x0  # the kernel's state is [x, d, ḋ]
    work = kernel.work(size, x0.size)
    if compiled:
        arrays = [np.array(w) for w in work]
        run = kernel.compiled_run()
        run(kind, c, f, np.array(acc, dtype=float), dt, substeps, states, accel, force, *arrays)
    else:  # the same functions in CPython, on lists (the quickest to index one item at a time)
        lists = [states.tolist(), accel.tolist(), force.tolist()]
        kernel.run(kind, c.tolist(), f.tolist(), acc.tolist(), dt, substeps, *lists, *work)
        states, accel, force = (np.array(x) for x in lists)
    states = states.reshape(acc.size, size)
    states = np.hstack([states[:, x0.size :], states[:, : x0.size]])
    return states, accel.reshape(acc.size, n), force


def _rk4_numpy(whole: _Whole, acc: np.ndarray, dt: float, y0: np.ndarray, substeps: int) -> np.ndarray:
    """Classical RK4 on :meth:`_Whole.derivative` (any ODE specimen): the states at every sample."""
    h = dt / substeps
    out = np.empty((acc.size, y0.size))
    out[0] = y = y0
    for s in range(acc.size - 1):
        a0 = float(acc[s])
        slope = (float(acc[s + 1]) - a0) / substeps
        for j in range(substeps):
            a_start = a0 + slope * j
            a_mid = a_start + 0.5 * slope
            k1 = whole.derivative(y, a_start)
            k2 = whole.derivative(y + 0.5 * h * k1, a_mid)
            k3 = whole.derivative(y + 0.5 * h * k2, a_mid)
            k4 = whole.derivative(y + h * k3, a_start + slope)
            y = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        out[s + 1] = y
    return out


def _check_finite(states: np.ndarray, t_out: np.ndarray, substeps: int) -> None:
    """Refuse a run whose state stopped being finite (RuntimeError naming the time)."""
    bad = ~np.all(np.isfinite(states), axis=1)
    if bad.any():
        t = float(t_out[int(np.argmax(bad))])
        raise RuntimeError(
            f"RK4 with {substeps} sub-steps diverged: the state is not finite at t = {t:g} s "
            "(an unstable specimen, or a motion beyond its range)"
        )


def monolithic_response(
    structure: Structure,
    specimen: ODESpecimen,
    count: int,
    ground: GroundKinematics,
    *,
    dt_out: float,
    duration: float | None = None,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    substeps: int = 4,
    refine: bool = True,
    engine: str = "auto",
) -> tuple[MonolithicResponse, dict]:
    """The frame with ``count`` specimens on its interface DOF, integrated as one ODE from rest.

    See the module notes for the equations, how the added-mass loop is solved,
    how the ground's sample intervals are integrated and what each method costs.

    Parameters
    ----------
    structure : Structure
        The frame (relative coordinates); the specimens sit on its interface DOF.
        A sparse structure is densified.
    specimen : ODESpecimen
        One specimen's model (e.g. :func:`linear_tld_ode`).
    count : int
        Number of identical specimens, all moving together (24 in the paper).
    ground : GroundKinematics
        Ground motion (acceleration linear between samples).
    dt_out : float
        Output interval [s] (e.g. the controller's 1/2048 s or the NS step). It
        need not divide the ground's for the scipy methods; RK4 requires the
        ground's dt.
    duration : float, optional
        Run length [s]; the record's by default. The last output is at
        ⌊duration/dt_out⌋·dt_out.
    method : {'DOP853', 'Radau', 'RK4'}
        The integrator. DOP853 (explicit, order 8, error-controlled) suits the
        non-stiff frame with its tanks. Radau (implicit, order 5) is for a stiff
        specimen; it costs about 15 times as much at rtol = 1e-10. RK4
        (classical, fixed step, order 4) takes ``substeps`` steps per sample
        interval: the fast path for a record sampled at the controller's rate.
    rtol, atol : float
        Relative and absolute tolerances of the scipy methods' error control, on
        every state (SI units: m, m/s and the specimen's). The default atol
        suits responses of a millimetre or more; scale it down for smaller ones
        (the convergence check shows when it matters). Not used by RK4.
    substeps : int
        RK4 steps per sample interval (>= 1); not used by the scipy methods.
        At 2048 Hz the default 4 leaves an error of about 1e-10 of the peak roof
        displacement under the paper's records.
    refine : bool
        Integrate again with ``rtol`` and ``atol`` divided by 100, or with twice
        the sub-steps, and report the change (the convergence check).
    engine : {'auto', 'python', 'compiled'}
        RK4's arithmetic: compiled with numba for a tank with a kernel in
        :mod:`stst.kernels.whole` (``'auto'``: when it can, else with a
        :class:`~stst.kernels.FastPathNotice`), or in Python. The scipy methods
        run in Python.

    Returns
    -------
    response : MonolithicResponse
        At t_i = i·dt_out: the frame's relative response, the specimen's state and
        the interface force.
    info : dict
        ``method``; ``rtol``, ``atol`` (None for RK4); ``substeps`` (None for
        the scipy methods); ``engine`` (``'compiled'`` or ``'python'``); ``nfev``
        (right-hand-side calls; each calls ``ode_rates`` and ``ode_force``, or
        the kernel's tank, twice); ``intervals`` (sample intervals integrated);
        ``rel_change_on_refinement``: max |d_r − d_r'| / max |d_r'| over the
        output grid, with d_r' the roof displacement of the tighter run (None
        without ``refine``); ``nfev_refinement``.

    Raises
    ------
    ParameterError
        For bad input: a structure that is not a Structure; a specimen without
        the ODE methods, or one that returns bad values or is not affine in
        a_table (checked at rest, at the peak roof displacement and at the
        end); a bad count, dt_out longer than the run (or not the ground's dt
        with RK4), an unknown method, a tolerance out of range, substeps not an
        integer >= 1, an unknown engine, or ``engine='compiled'`` where there
        is no compiled path (a scipy method, a specimen without a kernel, no
        numba).
    RuntimeError
        If the solver fails (the step size underflows, e.g. on an unstable
        specimen) or the RK4 state stops being finite.

    Examples
    --------
    A rigid mass m on the roof (no state, F = m a) is the frame with m added there:

    >>> import numpy as np
    >>> from stst.integrators import response
    >>> from stst.motions import integrate, sine_motion
    >>> from stst.structure import paper_frame
    >>> class Mass:
    ...     def ode_state0(self): return np.zeros(0)
    ...     def ode_rates(self, x, a_table): return np.zeros(0)
    ...     def ode_force(self, x, a_table): return 2.0 * a_table
    >>> ground = integrate(sine_motion(0.3, 2.0, 1.0, 0.01))
    >>> r, _ = monolithic_response(paper_frame(), Mass(), 24, ground, dt_out=0.01, refine=False)
    >>> exact = response(paper_frame().with_added_mass(48.0), ground.acceleration, 0.01, method="exact")
    >>> bool(np.max(np.abs(r.d - exact.d)) < 1e-9 * np.max(np.abs(exact.d)))
    True
    """
    if not isinstance(structure, Structure):
        raise ParameterError("structure", "a stst.structure.Structure", Described(type(structure).__name__))
    x0 = _check_specimen(specimen)
    count = check_integer("count", count, 1)
    if not isinstance(ground, GroundKinematics):
        raise ParameterError("ground", "a stst.motions.GroundKinematics", Described(type(ground).__name__))
    length = ground.run_length(duration)
    dt_out = check_positive("dt_out", dt_out)
    if dt_out > length + 1e-12:
        raise ParameterError("dt_out", f"at most the run's {length:g} s", dt_out)
    method = check_choice("method", method, METHODS)
    substeps = check_integer("substeps", substeps, 1)
    if not isinstance(refine, bool):
        raise ParameterError("refine", "True or False", refine)
    check_choice("engine", engine, ENGINES)
    rk4 = method == "RK4"
    if rk4:
        if abs(dt_out - ground.dt) > 1e-9 * ground.dt:
            raise ParameterError(
                "dt_out",
                f"the ground's sample interval {ground.dt:g} s with method='RK4' (its steps must not "
                "straddle the kinks of the ground acceleration between samples)",
                dt_out,
            )
        dt_out = ground.dt
    else:
        if engine == "compiled":
            raise ParameterError(
                "engine",
                f"'auto' or 'python' with method={method!r} (scipy calls the right-hand side in Python)",
                engine,
            )
        lowest = _SMALLEST_RTOL * (_REFINEMENT if refine else 1.0)
        rtol = check_positive("rtol", rtol)
        if not lowest <= rtol <= 1e-3:
            raise ParameterError("rtol", f"a value in [{lowest:.3g}, 1e-3] (with refine={refine})", rtol)
        atol = check_positive("atol", atol)
    whole = _Whole(structure.dense(), specimen, count)
    _check_affine(whole, x0, 0.0)
    n = whole.n
    t_out = np.arange(int(np.floor(length / dt_out + 1e-9)) + 1) * dt_out
    y0 = np.concatenate([np.zeros(2 * n), x0])
    acc = force = None
    compiled = False
    if rk4:
        tank = _tank_kernel(specimen)
        compiled = _rk4_compiled(engine, specimen, tank)
        ag = ground.acceleration[: t_out.size].copy()
        states, acc, force = _rk4(whole, tank, compiled, ag, dt_out, y0, substeps)
        _check_finite(states, t_out, substeps)
        nfev = 4 * substeps * (t_out.size - 1)
    else:
        states, nfev = _integrate(whole, ground, y0, t_out, method, rtol, atol)
        ag = ground.at(np.minimum(t_out, ground.duration))[0]  # the last output may be past it by round-off
    for i in (int(np.argmax(np.abs(states[:, whole.r]))), t_out.size - 1):  # at the peak and at the end
        _check_affine(whole, states[i, 2 * n :], float(t_out[i]))
    if acc is None:
        acc = np.empty((t_out.size, n))
        force = np.empty(t_out.size)
        for i in range(t_out.size):
            acc[i], _, force[i] = whole.solve(states[i], float(ag[i]))
    info = {
        "method": method,
        "rtol": None if rk4 else rtol,
        "atol": None if rk4 else atol,
        "substeps": substeps if rk4 else None,
        "engine": "compiled" if compiled else "python",
        "nfev": nfev,
        "intervals": t_out.size - 1 if rk4 else _edges(ground, float(t_out[-1])).size - 1,
        "rel_change_on_refinement": None,
        "nfev_refinement": None,
    }
    if refine:
        if rk4:
            tight = _rk4(whole, tank, compiled, ag, dt_out, y0, 2 * substeps)[0]
            _check_finite(tight, t_out, 2 * substeps)
            tight_nfev = 2 * nfev
        else:
            tight, tight_nfev = _integrate(
                whole, ground, y0, t_out, method, rtol / _REFINEMENT, atol / _REFINEMENT
            )
        roof, tight_roof = states[:, whole.r], tight[:, whole.r]
        peak = float(np.max(np.abs(tight_roof)))
        change = float(np.max(np.abs(roof - tight_roof)))
        info["rel_change_on_refinement"] = change / peak if peak > 0 else (0.0 if change == 0 else math.inf)
        info["nfev_refinement"] = tight_nfev
    result = MonolithicResponse(
        t_out,
        states[:, :n],
        states[:, n : 2 * n],
        acc,
        ag,
        states[:, 2 * n :],
        count * force,
    )
    return result, info
