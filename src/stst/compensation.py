"""Delay compensation on the command stream: blocks that turn a target into the command given the controller.

Each block runs at the controller rate ``1/dt`` on displacements [m]: ``reset()``
returns it to rest and ``step(...)`` returns this sample's compensated command.
What ``step`` is given is the block's :attr:`needs`:

``"target"``
    ``step(target)``: the target alone (:class:`PolynomialExtrapolation`,
    :class:`InverseCompensation`).
``"measured"``
    ``step(target, measured)``: adaptive blocks also take the measured
    displacement of the same sample (:class:`AdaptiveTimeSeries`).
``"next"``
    ``step(target, next_target)``: the explicit target of the next sample too,
    which an explicit integrator knows a step ahead (:class:`ExplicitLead`).

Blocks are made by name from :data:`COMPENSATIONS` with
:func:`make_compensation`. Every block takes the delay ``delay`` [s] it is to
make up (for :class:`AdaptiveTimeSeries`, its initial estimate).

On a command that is a displacement, velocity and acceleration (a
:class:`~stst.hybrid.HybridTest`'s, absolute), :class:`CommandCompensation`
puts the displacement through the block and the velocity and acceleration
through the same linear operator (each block's :meth:`channel`), so that the
three stay one motion.

References
----------
Horiuchi, T., Inoue, M., Konno, T., Namita, Y. (1999). Real-time hybrid
experimental system with actuator delay compensation and its application to a
piping system with energy absorber. *Earthquake Engng Struct. Dyn.* 28, 1121–1141.

Chen, C., Ricles, J. M. (2009). Analysis of actuator delay compensation methods
for real-time testing. *Engineering Structures* 31, 2643–2655; Chen, C., Ricles,
J. M., Marullo, T. M., Mercan, O. (2009). Real-time hybrid testing using the
unconditionally stable explicit CR integration algorithm. *Earthquake Engng
Struct. Dyn.* 38, 23–44.

Chae, Y., Kazemibidokhti, K., Ricles, J. M. (2013). Adaptive time series
compensator for delay compensation of servo-hydraulic actuator systems for
real-time hybrid simulation. *Earthquake Engng Struct. Dyn.* 42, 1697–1715.

Examples
--------
>>> comp = make_compensation("polynomial", 0.01, delay=0.02, order=1)
>>> [round(comp.step(x), 12) for x in (0.0, 1.0, 2.0)]   # a ramp, 2 samples ahead
[0.0, 3.0, 4.0]
>>> sorted(COMPENSATIONS)
['ats', 'inverse', 'lead', 'polynomial']
"""

from __future__ import annotations

import inspect
import math
from collections import deque

import numpy as np
import scipy.signal

from stst.errors import (
    Described,
    ParameterError,
    check_integer,
    check_nonnegative,
    check_positive,
    check_range,
)
from stst.forms import CompensationForm

__all__ = [
    "PolynomialExtrapolation",
    "InverseCompensation",
    "AdaptiveTimeSeries",
    "ExplicitLead",
    "CommandCompensation",
    "COMPENSATIONS",
    "block_options",
    "extrapolation_weights",
    "make_compensation",
]


def extrapolation_weights(steps: float, order: int) -> np.ndarray:
    """Weights ``c_j`` of the polynomial through ``x[k], x[k−1], … x[k−order]`` at ``k + steps``.

    ``x̂[k + s] = Σ_j c_j x[k − j]`` with the Lagrange weights
    ``c_j = Π_{m ≠ j} (s + m)/(m − j)``, ``j, m = 0 … order``.

    Parameters
    ----------
    steps : float
        How far ahead ``s``, in samples (≥ 0, not necessarily whole).
    order : int
        Polynomial order ``n`` ≥ 0.

    Returns
    -------
    numpy.ndarray, shape (order + 1,)

    Examples
    --------
    >>> extrapolation_weights(1.0, 2).tolist()    # 3 x[k] - 3 x[k-1] + x[k-2]
    [3.0, -3.0, 1.0]
    """
    s = check_nonnegative("steps", steps)
    n = check_integer("order", order, 0)
    return np.array([math.prod((s + m) / (m - j) for m in range(n + 1) if m != j) for j in range(n + 1)])


class _FIR:
    """An FIR block on the target: ``x_c[k] = Σ_j w_j x_t[k − j]``, at rest before the start."""

    needs = "target"

    def __init__(self, weights: np.ndarray, dt: float):
        self.weights = weights
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        """Return to rest: every past target 0."""
        self._past = deque([0.0] * self.weights.size, maxlen=self.weights.size)

    def step(self, target: float) -> float:
        """The compensated command [m] for this sample's ``target`` [m]."""
        self._past.appendleft(float(target))
        return float(sum(w * x for w, x in zip(self.weights.tolist(), self._past, strict=True)))

    def channel(self) -> _FIR:
        """The same filter, at rest, for another signal (a command's velocity or acceleration)."""
        return _FIR(self.weights, self.dt)

    def compensation_form(self) -> CompensationForm:
        """Its weights, as the compiled loop filters the command (:class:`~stst.forms.CompensationForm`)."""
        return CompensationForm(np.array(self.weights, dtype=float))

    def frequency_response(self, frequency) -> np.ndarray:
        """``H(e^{iωΔt}) = Σ_j w_j e^{−iωjΔt}`` at ``frequency`` [Hz]: gain ``abs``, phase lead ``angle``."""
        w = 2.0 * np.pi * np.asarray(frequency, dtype=float)[..., None] * self.dt
        return np.exp(-1j * w * np.arange(self.weights.size)) @ self.weights


class PolynomialExtrapolation(_FIR):
    """Horiuchi et al. (1999): the target ``delay`` ahead, from the polynomial through the last ``order + 1``.

    ``x_c[k] = Σ_j c_j x_t[k − j]`` (:func:`extrapolation_weights`, ``s = delay/dt``):
    exact for a target that is a polynomial of degree ≤ ``order``. Its frequency
    response is ``H(ω) = Σ_j c_j e^{−iωjΔt}`` (:meth:`frequency_response`); for
    ``order = 1``, ``|H|² = 1 + 2s(1 + s)(1 − cos ωΔt)`` and
    ``∠H = atan2(s sin ωΔt, 1 + s − s cos ωΔt)``, against the ideal ``e^{iωδ}``.

    Parameters
    ----------
    dt : float
        Sample period [s].
    delay : float
        Prediction time δ [s], ≥ 0.
    order : int, optional
        Polynomial order n ≥ 0 (3 in Horiuchi et al.; 2 by default).

    Examples
    --------
    >>> p = PolynomialExtrapolation(0.1, 0.1, order=2)
    >>> [round(p.step(x * x), 12) for x in range(4)][-1]   # 16 = 4², from 1, 4, 9
    16.0
    >>> round(float(abs(p.frequency_response(0.0))), 12)   # unit gain at rest
    1.0
    """

    def __init__(self, dt: float, delay: float, order: int = 2):
        dt = check_positive("dt", dt)
        self.delay = check_nonnegative("delay", delay)
        self.order = check_integer("order", order, 0)
        super().__init__(extrapolation_weights(self.delay / dt, self.order), dt)


class InverseCompensation(_FIR):
    """Chen & Ricles (2009): the inverse of the first-order discrete model of the actuator.

    The actuator is modelled as reaching the command in α = δ/Δt samples,
    ``x_m[k+1] = x_m[k] + (x_c[k] − x_m[k])/α``, i.e. ``G_a(z) = 1/(αz − (α − 1))``;
    the compensator is its inverse with the one-sample transport left in place,

        ``x_c[k] = α x_t[k] − (α − 1) x_t[k − 1]``,  ``G_c(z) = α − (α − 1) z⁻¹``,

    so that ``G_c G_a = z⁻¹``: such an actuator gives ``x_m[k] = x_t[k − 1]``
    exactly. It is the order-1 :class:`PolynomialExtrapolation` ``δ − Δt`` ahead.

    Parameters
    ----------
    dt : float
        Sample period [s].
    delay : float
        The actuator's delay δ [s], ≥ ``dt`` (α ≥ 1; α = 1 is no compensation).

    Examples
    --------
    >>> inv = InverseCompensation(0.01, 0.03)
    >>> inv.alpha, [round(inv.step(x), 12) for x in (1.0, 1.0)]   # a step: 3, then 1
    (3.0, [3.0, 1.0])
    """

    def __init__(self, dt: float, delay: float):
        dt = check_positive("dt", dt)
        self.delay = check_positive("delay", delay)
        self.alpha = self.delay / dt
        if self.alpha < 1.0 - 1e-12:
            raise ParameterError("delay", f"a delay >= dt = {dt:g} s (alpha >= 1)", delay)
        super().__init__(np.array([self.alpha, 1.0 - self.alpha]), dt)


class ExplicitLead:
    """``HybridTest``'s ``lead_s`` at Δt = 1/fs: the explicit target's parabola ``delay`` ahead.

    For explicit targets a :class:`~stst.hybrid.HybridTest` gives the controller
    the step's profile ``lead_s`` ahead, ``d_k + v_k δ + a_k δ²/2``
    (:func:`stst.profiles.profile_at`, ``'quadratic'``), with the central
    difference's ``v_k = (d_{k+1} − d_{k−1})/(2Δt)`` and
    ``a_k = (d_{k+1} − 2d_k + d_{k−1})/Δt²``. With one sample per step that is
    the parabola through ``d_{k−1}, d_k`` and the explicit next target
    ``d_{k+1}``, evaluated at ``t_k + δ``: it needs the next target, which
    the central difference method knows a step ahead.

    Parameters
    ----------
    dt : float
        Sample period = integration step [s].
    delay : float
        Lead δ [s], ≥ 0.

    Examples
    --------
    >>> lead = ExplicitLead(1.0, 0.5)
    >>> lead.step(0.0, 1.0), lead.step(1.0, 4.0)   # d = t², from d_0 = 0 (rest before)
    (0.375, 2.25)
    """

    needs = "next"

    def __init__(self, dt: float, delay: float):
        self.dt = check_positive("dt", dt)
        self.delay = check_nonnegative("delay", delay)
        self.reset()

    def reset(self) -> None:
        """Return to rest: the previous target 0."""
        self._previous = 0.0

    def step(self, target: float, next_target: float) -> float:
        """The command [m] for ``target`` = d_k, given the explicit ``next_target`` = d_{k+1} [m]."""
        dt, lead = self.dt, self.delay
        v = (next_target - self._previous) / (2.0 * dt)
        a = (next_target - 2.0 * target + self._previous) / (dt * dt)
        self._previous = float(target)
        return float(target + v * lead + 0.5 * a * lead * lead)


class AdaptiveTimeSeries:
    """Chae, Kazemibidokhti & Ricles (2013): ``x_c = a0 x_t + a1 ẋ_t + a2 ẍ_t``, coefficients adapted.

    ``ẋ_t, ẍ_t`` are backward differences of the target. Every ``update_every``
    samples the coefficients are refitted by least squares over the last
    ``window`` seconds of ``x_c[j] ≈ a0 x_m[j] + a1 ẋ_m[j] + a2 ẍ_m[j]``, with
    the same differences of the measured displacement; command and measurement
    pass the same low-pass Butterworth filter first (it drops out of a linear
    relation between them and keeps sensor noise out of the differences). The
    fit is skipped until the window is full and while the measured peak in it is
    below ``threshold``; each coefficient's change is limited to
    ``max_rate`` × the time between updates and it is kept within ``bounds``.

    For an actuator that is a gain A and a delay τ, ``x_m(t) = A x_c(t − τ)``,
    the fit gives ``a0 = 1/A``, ``a1 = τ/A`` and, with backward differences,
    ``a2 = (τ² + τΔt)/(2A)`` (≈ τ²/(2A)).

    Parameters
    ----------
    dt : float
        Sample period [s].
    delay : float
        Initial delay estimate [s]: ``a = (1, delay, delay²/2)``.
    window : float, optional
        Moving window [s] (1 s, as Chae et al.).
    update_every : int, optional
        Samples between fits (16, Chae et al.'s skipping number).
    cutoff : float or None, optional
        Butterworth cut-off [Hz] (20 Hz, Chae et al.); None for no filter.
    filter_order : int, optional
        Butterworth order (6).
    threshold : float, optional
        Measured peak [m] below which the coefficients are not adapted (2.54e-4 m = 0.01 in).
    bounds : tuple of 3 (low, high), optional
        Allowed ranges of a0 [-], a1 [s], a2 [s²] (Chae et al.'s ``P_range``).
    max_rate : tuple of 3 floats, optional
        Largest rate of change of a0 [1/s], a1 [-], a2 [s] (Chae et al.'s ``MRC``);
        None for none.

    Attributes
    ----------
    coefficients : numpy.ndarray, shape (3,)
        The current a0, a1, a2.

    Examples
    --------
    >>> ats = AdaptiveTimeSeries(0.01, 0.02, window=0.5, cutoff=None)
    >>> ats.coefficients.tolist()
    [1.0, 0.02, 0.0002]
    >>> round(ats.step(0.0, 0.0) + ats.step(0.01, 0.0), 12)   # 0.01 + 0.02 * 1 + 0.0002 * 100
    0.05
    """

    needs = "measured"
    not_compiled_because = (
        "refitted by LAPACK's least squares every update_every samples, which the compiled loop "
        "does not reproduce to the bit"
    )

    def __init__(
        self,
        dt: float,
        delay: float,
        *,
        window: float = 1.0,
        update_every: int = 16,
        cutoff: float | None = 20.0,
        filter_order: int = 6,
        threshold: float = 2.54e-4,
        bounds=((0.7, 1.3), (0.0, 0.08), (0.0, 0.0032)),
        max_rate=(2.0, 0.05, 0.001),
    ):
        self.dt = check_positive("dt", dt)
        self.delay = check_nonnegative("delay", delay)
        self.window = check_positive("window", window)
        self.size = int(round(self.window / self.dt))
        self.update_every = check_integer("update_every", update_every, 1)
        self.threshold = check_nonnegative("threshold", threshold)
        self.bounds = np.array(bounds, dtype=float)
        if self.bounds.shape != (3, 2) or not np.all(self.bounds[:, 0] <= self.bounds[:, 1]):
            raise ParameterError("bounds", "three (low, high) pairs with low <= high", bounds)
        self.max_rate = None if max_rate is None else np.array(max_rate, dtype=float)
        if self.max_rate is not None and (self.max_rate.shape != (3,) or np.any(self.max_rate < 0)):
            raise ParameterError("max_rate", "three rates >= 0, or None", max_rate)
        self.filter_order = check_integer("filter_order", filter_order, 1)
        if cutoff is None:
            self.cutoff, self._sos = None, None
        else:
            nyquist = 0.5 / self.dt
            self.cutoff = check_range("cutoff", cutoff, 0.0, nyquist, low_open=True, high_open=True)
            self._sos = scipy.signal.butter(self.filter_order, self.cutoff, fs=1.0 / self.dt, output="sos")
        self.initial = np.array([1.0, self.delay, 0.5 * self.delay**2])
        self.reset()

    def reset(self) -> None:
        """Return to rest with the initial coefficients and an empty window."""
        self.coefficients = self.initial.copy()
        self._a = self.coefficients.tolist()
        self._targets = [0.0, 0.0]  # x_t[k−1], x_t[k−2]
        self._chunk_c: list[float] = []
        self._chunk_m: list[float] = []
        self._zi = None if self._sos is None else np.zeros((2, self._sos.shape[0], 2))
        self._last_m = np.zeros(2)  # filtered x_m[k−1], x_m[k−2]
        self._rows = np.zeros((self.size, 3))
        self._rhs = np.zeros(self.size)
        self._filled = 0

    def step(self, target: float, measured: float) -> float:
        """The command [m] for this sample's ``target``, given the ``measured`` displacement [m]."""
        t1, t2 = self._targets
        command = _combination(self._a, target, t1, t2, self.dt)
        self._targets = [float(target), t1]
        self._chunk_c.append(command)
        self._chunk_m.append(float(measured))
        if len(self._chunk_c) == self.update_every:
            self._update()
        return float(command)

    def _update(self) -> None:
        c, m = np.array(self._chunk_c), np.array(self._chunk_m)
        self._chunk_c, self._chunk_m = [], []
        if self._sos is not None:
            c, self._zi[0] = scipy.signal.sosfilt(self._sos, c, zi=self._zi[0])
            m, self._zi[1] = scipy.signal.sosfilt(self._sos, m, zi=self._zi[1])
        history = np.concatenate([self._last_m[::-1], m])  # x_m[k−2], x_m[k−1], chunk
        self._last_m = history[[-1, -2]]
        velocity = (history[2:] - history[1:-1]) / self.dt
        acceleration = (history[2:] - 2.0 * history[1:-1] + history[:-2]) / self.dt**2
        n = c.size
        self._rows[:-n] = self._rows[n:]
        self._rhs[:-n] = self._rhs[n:]
        self._rows[-n:] = np.column_stack([m, velocity, acceleration])
        self._rhs[-n:] = c
        self._filled = min(self._filled + n, self.size)
        if self._filled < self.size or np.max(np.abs(self._rows[:, 0])) < self.threshold:
            return
        scale = np.linalg.norm(self._rows, axis=0)
        scale[scale == 0.0] = 1.0
        fit = np.linalg.lstsq(self._rows / scale, self._rhs, rcond=None)[0] / scale
        if self.max_rate is not None:
            step = self.max_rate * n * self.dt
            fit = np.clip(fit, self.coefficients - step, self.coefficients + step)
        self.coefficients = np.clip(fit, self.bounds[:, 0], self.bounds[:, 1])
        self._a = self.coefficients.tolist()

    @property
    def coefficient_list(self) -> list[float]:
        """The current a0, a1, a2 (:attr:`coefficients`) as a list of Python floats, the one :meth:`step` uses.

        The block's own list, not a copy (a follower reads it per sample): do not modify it.
        """
        return self._a

    def channel(self) -> _Follower:
        """``a0 x + a1 ẋ + a2 ẍ`` with this block's current coefficients, for another signal ``x``.

        The follower is not fitted: stepped before this block in a sample, it
        uses the coefficients this block's own command of that sample uses.
        """
        return _Follower(self)


def _combination(a: list, x: float, x1: float, x2: float, dt: float) -> float:
    """``a0 x + a1 ẋ + a2 ẍ`` with the backward differences of ``x``, ``x1`` = x[k−1], ``x2`` = x[k−2]."""
    return a[0] * x + a[1] * (x - x1) / dt + a[2] * (x - 2.0 * x1 + x2) / (dt * dt)


class _Follower:
    """:class:`AdaptiveTimeSeries`'s current operator on another signal (see :meth:`AdaptiveTimeSeries.channel`)."""

    needs = "target"

    def __init__(self, block: AdaptiveTimeSeries):
        self.block = block
        self.reset()

    def reset(self) -> None:
        """Return to rest: the two previous values 0."""
        self._past = [0.0, 0.0]

    def step(self, x: float) -> float:
        """The operator's output for this sample's ``x``."""
        x1, x2 = self._past
        self._past = [float(x), x1]
        return _combination(self.block.coefficient_list, x, x1, x2, self.block.dt)


class CommandCompensation:
    """A block on a command (d, v, a): the displacement through the block, velocity and acceleration through its operator.

    A :class:`~stst.hybrid.HybridTest` gives the controller an absolute
    displacement, velocity and acceleration. The displacement goes through
    ``block``; the velocity and the acceleration each through a
    :meth:`~PolynomialExtrapolation.channel` of it, the same linear operator:
    the weights of :class:`PolynomialExtrapolation` and
    :class:`InverseCompensation`, ``Σ c_j x(t − jΔt)``, whose derivatives are
    the same sum of the derivatives, so the three remain one motion; the
    current coefficients of :class:`AdaptiveTimeSeries` (fitted on the
    displacement alone). :class:`ExplicitLead` needs the next target, which a
    HybridTest has only as its ``lead_s``.

    Parameters
    ----------
    block : PolynomialExtrapolation or InverseCompensation or AdaptiveTimeSeries

    Attributes
    ----------
    needs : {'target', 'measured'}
        The block's: whether :meth:`step` uses ``measured``.

    Examples
    --------
    >>> comp = CommandCompensation(PolynomialExtrapolation(0.01, 0.01, order=1))
    >>> comp.step((0.0, 1.0, 0.0), 0.0), comp.step((0.01, 1.0, 0.0), 0.0)   # from rest at 1 m/s, led 0.01 s
    ((0.0, 2.0, 0.0), (0.02, 1.0, 0.0))
    >>> CommandCompensation(ExplicitLead(0.01, 0.01))
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: compensation: expected a block that needs no next target (the explicit-target lead is HybridTest's lead_s), got ExplicitLead
    """

    def __init__(self, block):
        needs = getattr(block, "needs", None)
        if needs == "next":
            raise ParameterError(
                "compensation",
                "a block that needs no next target (the explicit-target lead is HybridTest's lead_s)",
                Described(type(block).__name__),
            )
        if needs not in ("target", "measured") or not hasattr(block, "channel"):
            raise ParameterError(
                "compensation",
                "a PolynomialExtrapolation, InverseCompensation or AdaptiveTimeSeries",
                Described(type(block).__name__),
            )
        self.block = block
        self.needs = needs
        self._velocity, self._acceleration = block.channel(), block.channel()
        self.reset()

    def reset(self) -> None:
        """Return the block and its channels to rest."""
        for part in (self.block, self._velocity, self._acceleration):
            part.reset()

    def step(self, command, measured: float) -> tuple[float, float, float]:
        """The compensated (d, v, a) for this sample's ``command`` (d, v, a), given the ``measured`` displacement [m].

        ``measured`` is used by a block that adapts (``needs == "measured"``) only.
        """
        d, v, a = command
        v, a = self._velocity.step(v), self._acceleration.step(a)  # before an adaptive block updates
        d = self.block.step(d, measured) if self.needs == "measured" else self.block.step(d)
        return d, v, a


COMPENSATIONS = {
    "polynomial": PolynomialExtrapolation,
    "inverse": InverseCompensation,
    "ats": AdaptiveTimeSeries,
    "lead": ExplicitLead,
}
"""Delay compensation blocks by name."""


def make_compensation(name: str, dt: float, **options):
    """The block ``COMPENSATIONS[name]`` at sample period ``dt`` [s] with keyword ``options``.

    Parameters
    ----------
    name : str
        A key of :data:`COMPENSATIONS`.
    dt : float
        Sample period [s].
    **options
        The block's parameters (``delay`` [s] always; see each class).

    Returns
    -------
    PolynomialExtrapolation or InverseCompensation or AdaptiveTimeSeries or ExplicitLead

    Raises
    ------
    stst.errors.ParameterError
        For an unknown name, an option the block does not take, a missing
        ``delay`` or a bad value.

    Examples
    --------
    >>> make_compensation("inverse", 1 / 4096, delay=0.005).alpha > 1
    True
    >>> make_compensation("smith", 0.01, delay=0.01)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: compensation: expected one of 'polynomial', 'inverse', 'ats', 'lead', got 'smith'
    >>> make_compensation("lead", 0.01, delay=0.01, order=2)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: compensation options: expected options of 'lead' (delay), got 'order'
    """
    if name not in COMPENSATIONS:
        raise ParameterError("compensation", "one of " + ", ".join(repr(c) for c in COMPENSATIONS), name)
    cls = COMPENSATIONS[name]
    accepted = [p for p in inspect.signature(cls).parameters if p != "dt"]
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise ParameterError(
            "compensation options", f"options of {name!r} ({', '.join(accepted)})", ", ".join(unknown)
        )
    if "delay" not in options:
        raise ParameterError("delay", f"the delay [s] that {name!r} compensates", None)
    return cls(dt, **options)


def block_options(block) -> dict:
    """The options of ``block`` (its parameters but ``dt``), JSON-ready: what :func:`make_compensation` takes.

    Parameters
    ----------
    block : PolynomialExtrapolation or InverseCompensation or AdaptiveTimeSeries or ExplicitLead

    Returns
    -------
    dict

    Examples
    --------
    >>> block_options(PolynomialExtrapolation(0.01, 0.02, order=3))
    {'delay': 0.02, 'order': 3}
    >>> block_options(AdaptiveTimeSeries(0.01, 0.02, cutoff=None))["bounds"]
    [[0.7, 1.3], [0.0, 0.08], [0.0, 0.0032]]
    """
    out = {}
    for name in inspect.signature(type(block)).parameters:
        if name != "dt":
            value = getattr(block, name)
            out[name] = value.tolist() if isinstance(value, np.ndarray) else value
    return out
