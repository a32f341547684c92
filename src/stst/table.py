"""Servo-hydraulic shaking table: the plant of Eq. 10 as a stepping block.

The plant from servo-valve command u [V] to table displacement y [mm] is

    W0(s) = Kv / ( s (s²/ω0² + 2 ξ0 s/ω0 + 1) )                      (Eq. 10)

with Kv the valve-flow gain in (mm/s)/V, ω0 the oil-column resonance [rad/s] and
ξ0 its damping ratio. It is realised with three states in laboratory units,

    ż = Kv u_v                   valve flow integrated into "oil displacement" z [mm]
    ẍ = ω0² (z − x) − 2 ξ0 ω0 ẋ − F_r / m_t     table of mass m_t on the oil spring

so that X(s) = W0(s) U(s) when F_r = 0. The oil column is a spring of stiffness
k_h = m_t ω0² between z and the table; the specimen's reaction F_r (its base
shear on the table) enters only when a table mass m_t is given
(control–structure interaction): X = W0 U − F_r / (k_h (s²/ω0² + 2ξ0 s/ω0 + 1)).

The continuous model is discretised exactly with a zero-order hold at the
controller rate fs. The inputs are held over [k, k+1); :meth:`ShakingTable.step`
returns the measurement at sample k+1. Optional, all off by default:

* servo-valve lag: u_v follows u through 1/(τ_v s + 1) (one more state);
* transport delay of the command by a whole number of samples;
* command saturation ±u_max [V] and digital-to-analogue quantisation [V];
* flow (velocity) limit: the valve opening is clipped so that |Kv u_v| ≤ v_max;
* stroke limit: a hard end stop at ±x_max (the table stops, the oil column unloads);
* an operating envelope (:class:`~stst.envelope.TableLimits`): stroke, velocity,
  acceleration, valve-drive and payload limits that the test loops' interlock
  watches (on by default for :func:`paper_table`); unlike the end stop and the
  flow limit above, which model what the hardware does, the envelope stops the test;
* sensors (:class:`Sensor`): seeded white noise and analogue-to-digital
  quantisation on each of displacement, velocity and acceleration, which the
  three-variable controller all feeds back. The default sensors are ideal: they
  read the true state at the sample instant; :mod:`stst.instrumentation` gives
  typical laboratory ones. The compiled test loops (:mod:`stst.kernels`) run
  noisy sensors too, with the same deviates (drawn ahead of the run).

The public interface is SI (m, m/s, m/s², N, V); the lab-unit conversion is done
once, through :mod:`stst.units`.

Examples
--------
>>> table = ShakingTable(PAPER_PLANT, fs=PAPER_FS_HZ)
>>> table.measurement.displacement
0.0
>>> m = table.step(1.0)           # 1 V for one sample
>>> m.displacement > 0.0
True
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from stst.arith import dot, matvec
from stst.discretise import discretise
from stst.envelope import PAPER_TABLE_LIMITS, TableLimits
from stst.errors import (
    Described,
    ParameterError,
    check_nonnegative,
    check_positive,
    check_range,
)
from stst.forms import TableForm
from stst.units import m_to_mm, mm_to_m

__all__ = [
    "PlantParameters",
    "Sensor",
    "TableSensors",
    "TableMeasurement",
    "ShakingTable",
    "MIN_SAMPLES_PER_RESONANCE",
    "PAPER_FS_HZ",
    "PAPER_PLANT",
    "paper_table",
    "plant_polynomials",
    "quantise",
    "continuous_matrices",
]

MIN_SAMPLES_PER_RESONANCE = 10.0
"""The controller must sample the oil-column resonance at least this often: fs ≥ 10·ω0/(2π)."""


@dataclass(frozen=True)
class PlantParameters:
    """Parameters of the plant of Eq. 10, in laboratory units.

    Parameters
    ----------
    kv : float
        Open-loop (valve-flow) gain Kv in (mm/s)/V, > 0.
    omega0 : float
        Oil-column resonance ω0 in rad/s, > 0.
    xi0 : float
        Damping ratio ξ0 of the resonance, in (0, 1].
    allow_unusual_damping : bool, optional
        Accept any finite ξ0 ≥ 0 (undamped or overdamped oil column). Default False.

    Examples
    --------
    >>> p = PlantParameters(kv=34.0, omega0=125.0, xi0=0.1)
    >>> p.kv
    34.0
    >>> PlantParameters(kv=34.0, omega0=125.0, xi0=1.5)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: xi0: expected a finite number in (0, 1] (pass allow_unusual_damping=True for other values >= 0), got 1.5
    """

    kv: float
    omega0: float
    xi0: float
    allow_unusual_damping: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "kv", check_positive("kv", self.kv))
        object.__setattr__(self, "omega0", check_positive("omega0", self.omega0))
        if self.allow_unusual_damping:
            xi0 = check_nonnegative("xi0", self.xi0)
        else:
            try:
                xi0 = check_range("xi0", self.xi0, 0.0, 1.0, low_open=True)
            except ParameterError as err:
                raise ParameterError(
                    "xi0",
                    err.expected + " (pass allow_unusual_damping=True for other values >= 0)",
                    self.xi0,
                ) from None
        object.__setattr__(self, "xi0", xi0)

    def to_dict(self) -> dict[str, float]:
        """Return ``{"kv", "omega0", "xi0"}`` (lab units, rad/s).

        Returns
        -------
        dict

        Examples
        --------
        >>> PlantParameters(34.0, 125.0, 0.1).to_dict()
        {'kv': 34.0, 'omega0': 125.0, 'xi0': 0.1}
        """
        return {"kv": self.kv, "omega0": self.omega0, "xi0": self.xi0}


def plant_polynomials(plant: PlantParameters) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of W0(s) (Eq. 10), highest power of s first.

    ``W0(s) = Kv / (s (s²/ω0² + 2 ξ0 s/ω0 + 1))``, command [V] → displacement [mm].
    The one place Eq. 10 is written: the transfer function, the closed loops and
    the gain design of :mod:`stst.control` are built on it, and the state space of
    :func:`continuous_matrices` realises it.

    Parameters
    ----------
    plant : PlantParameters
        Kv [(mm/s)/V], ω0 [rad/s], ξ0.

    Returns
    -------
    num : numpy.ndarray, shape (1,)
        ``[Kv]``.
    den : numpy.ndarray, shape (4,)
        ``[1/ω0², 2 ξ0/ω0, 1, 0]``.

    Examples
    --------
    >>> num, den = plant_polynomials(PlantParameters(kv=34.0, omega0=10.0, xi0=0.1))
    >>> num.tolist(), den.tolist()
    ([34.0], [0.01, 0.02, 1.0, 0.0])
    """
    if not isinstance(plant, PlantParameters):
        raise ParameterError("plant", "a PlantParameters", plant)
    w0 = plant.omega0
    return np.array([plant.kv]), np.array([1.0 / w0**2, 2.0 * plant.xi0 / w0, 1.0, 0.0])


@dataclass(frozen=True)
class Sensor:
    """A transducer: true value + seeded white noise, then quantisation.

    Parameters
    ----------
    noise_std : float, optional
        Standard deviation of additive white noise, in the channel's SI unit
        (m, m/s or m/s²), one ``rng.standard_normal()`` per reading. Default 0
        (no noise, and no draw).
    resolution : float, optional
        Quantisation step of the converter in the same unit, applied after the
        noise; 0 (default) for none.

    Examples
    --------
    >>> round(Sensor(resolution=1e-6).read(1.2346e-3, None), 9)
    0.001235
    """

    noise_std: float = 0.0
    resolution: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise_std", check_nonnegative("noise_std", self.noise_std))
        object.__setattr__(self, "resolution", check_nonnegative("resolution", self.resolution))

    @property
    def ideal(self) -> bool:
        """True when the sensor reads the true value exactly.

        Examples
        --------
        >>> Sensor().ideal
        True
        """
        return self.noise_std == 0.0 and self.resolution == 0.0

    def read(self, true_value: float, rng: np.random.Generator | None) -> float:
        """Return the reading of ``true_value`` (``rng`` is needed only with noise).

        Parameters
        ----------
        true_value : float
            True physical value (SI).
        rng : numpy.random.Generator or None
            Source of the noise.

        Returns
        -------
        float

        Examples
        --------
        >>> Sensor().read(0.5, None)
        0.5
        """
        value = true_value
        if self.noise_std > 0.0:
            value += self.noise_std * rng.standard_normal()
        return quantise(value, self.resolution)


def quantise(value: float, resolution: float) -> float:
    """Round ``value`` to the nearest multiple of ``resolution`` (no-op for 0).

    Parameters
    ----------
    value : float
        Value to round.
    resolution : float
        Step; 0 leaves the value unchanged.

    Returns
    -------
    float

    Examples
    --------
    >>> quantise(0.26, 0.1)
    0.30000000000000004
    >>> quantise(0.26, 0.0)
    0.26
    """
    if resolution == 0.0:
        return value
    return round(value / resolution) * resolution


@dataclass(frozen=True)
class TableSensors:
    """The three transducers the controller reads.

    Parameters
    ----------
    displacement, velocity, acceleration : Sensor, optional
        Sensor models (ideal by default).

    Examples
    --------
    >>> TableSensors().ideal
    True
    """

    displacement: Sensor = field(default_factory=Sensor)
    velocity: Sensor = field(default_factory=Sensor)
    acceleration: Sensor = field(default_factory=Sensor)

    @property
    def ideal(self) -> bool:
        """True when all three sensors are ideal.

        Examples
        --------
        >>> TableSensors(velocity=Sensor(noise_std=1e-4)).ideal
        False
        """
        return self.displacement.ideal and self.velocity.ideal and self.acceleration.ideal


class TableMeasurement(NamedTuple):
    """Measured and true table motion at one sample, SI units.

    The first three items are what a controller reads, so a plain ``(d, v, a)``
    tuple can stand in for a measurement.

    Examples
    --------
    >>> m = TableMeasurement(0.001, 0.0, 0.0, 0.001, 0.0, 0.0)
    >>> m[0], m.true_displacement
    (0.001, 0.001)
    """

    displacement: float
    """Measured displacement [m]."""
    velocity: float
    """Measured velocity [m/s]."""
    acceleration: float
    """Measured acceleration [m/s²]."""
    true_displacement: float
    """True displacement [m]."""
    true_velocity: float
    """True velocity [m/s]."""
    true_acceleration: float
    """True acceleration [m/s²]."""


def continuous_matrices(
    plant: PlantParameters, valve_time_constant_s: float = 0.0, table_mass_kg: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Continuous state-space matrices of the table in laboratory units.

    States ``[x (mm), ẋ (mm/s), z (mm)]`` plus ``u_v (V)`` with a valve lag;
    inputs ``[u (V), F_r (N)]``; outputs ``[x (mm), ẋ (mm/s), ẍ (mm/s²)]``.
    Without the valve lag, the transfer function from u to x is W0(s) of
    :func:`plant_polynomials` (Eq. 10). :class:`ShakingTable` discretises these
    matrices with :func:`stst.discretise.discretise` (zero-order hold).

    Parameters
    ----------
    plant : PlantParameters
        Kv, ω0, ξ0.
    valve_time_constant_s : float, optional
        Servo-valve lag τ_v [s]; 0 for none.
    table_mass_kg : float or None, optional
        Table mass for the specimen's reaction; None ignores the reaction.

    Returns
    -------
    A, B, C, D : numpy.ndarray

    Examples
    --------
    >>> A, B, C, D = continuous_matrices(PlantParameters(30.0, 100.0, 0.1))
    >>> A.shape, B.shape, C.shape, D.shape
    ((3, 3), (3, 2), (3, 3), (3, 2))
    """
    w0, xi0, kv = plant.omega0, plant.xi0, plant.kv
    n = 4 if valve_time_constant_s > 0.0 else 3
    a = np.zeros((n, n))
    b = np.zeros((n, 2))
    a[0, 1] = 1.0
    a[1, :3] = [-(w0**2), -2.0 * xi0 * w0, w0**2]
    force = -m_to_mm(1.0) / table_mass_kg if table_mass_kg is not None else 0.0
    b[1, 1] = force
    if n == 4:
        a[2, 3] = kv
        a[3, 3] = -1.0 / valve_time_constant_s
        b[3, 0] = 1.0 / valve_time_constant_s
    else:
        b[2, 0] = kv
    c = np.zeros((3, n))
    c[0, 0] = 1.0
    c[1, 1] = 1.0
    c[2, :] = a[1, :]
    d = np.zeros((3, 2))
    d[2, 1] = force
    return a, b, c, d


class ShakingTable:
    """The plant of Eq. 10 with optional non-idealities, stepped at the controller rate.

    Order per sample k: read :attr:`measurement` (y_k), compute u_k, call
    :meth:`step` (u_k is held over [k, k+1)), which returns y_{k+1}.

    Parameters
    ----------
    plant : PlantParameters
        Kv [(mm/s)/V], ω0 [rad/s], ξ0.
    fs : float
        Controller (sampling) rate [Hz]; must satisfy fs ≥ 10·ω0/(2π)
        (:data:`MIN_SAMPLES_PER_RESONANCE`).
    valve_time_constant_s : float, optional
        First-order servo-valve lag τ_v [s]; 0 (default) for none.
    delay_samples : int, optional
        Transport delay of the command in samples (default 0).
    command_limit_v : float or None, optional
        Command saturation ±u_max [V].
    command_resolution_v : float, optional
        Quantisation step of the digital-to-analogue converter [V]; 0 for none.
    velocity_limit_m_s : float or None, optional
        Flow limit: the valve opening is clipped so that the flow velocity
        Kv·u_v stays within ±v_max [m/s].
    stroke_limit_m : float or None, optional
        Hard end stop at ±x_max [m].
    table_mass_kg : float or None, optional
        Moving mass of the table [kg]. When given, the specimen's reaction force
        passed to :meth:`step` acts on it (control–structure interaction).
    sensors : TableSensors, optional
        Sensor models; ideal by default.
    rng : numpy.random.Generator, optional
        Noise source, required when a sensor has noise. Each measurement (at
        :meth:`reset`, so also at construction, and at every :meth:`step`)
        draws one standard normal deviate per noisy sensor: displacement,
        velocity, acceleration. A compiled test loop (:mod:`stst.kernels`)
        draws a run's deviates ahead, the same ones in the same order: the
        signals are the same, and a run to its end leaves the generator where
        the Python loop does; one that stops early (a trip, a divergence)
        leaves it after the planned samples, the Python loop after those it ran.
    limits : TableLimits or None, optional
        The operating envelope the test loops' interlock enforces; None
        (default) for none.

    Examples
    --------
    >>> table = ShakingTable(PlantParameters(34.0, 2 * np.pi * 20, 0.1), fs=2048.0)
    >>> table.dt
    0.00048828125
    >>> ShakingTable(PlantParameters(34.0, 2 * np.pi * 20, 0.1), fs=100.0)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: fs: expected a rate >= 10 samples per period of omega0 (>= 200 Hz for omega0 = 125.7 rad/s), got 100.0
    """

    def __init__(
        self,
        plant: PlantParameters,
        fs: float,
        *,
        valve_time_constant_s: float = 0.0,
        delay_samples: int = 0,
        command_limit_v: float | None = None,
        command_resolution_v: float = 0.0,
        velocity_limit_m_s: float | None = None,
        stroke_limit_m: float | None = None,
        table_mass_kg: float | None = None,
        sensors: TableSensors | None = None,
        rng: np.random.Generator | None = None,
        limits: TableLimits | None = None,
    ):
        if not isinstance(plant, PlantParameters):
            raise ParameterError("plant", "a PlantParameters", plant)
        self.plant = plant
        self.fs = check_positive("fs", fs)
        f_min = MIN_SAMPLES_PER_RESONANCE * plant.omega0 / (2.0 * math.pi)
        if self.fs < f_min:
            raise ParameterError(
                "fs",
                f"a rate >= {MIN_SAMPLES_PER_RESONANCE:g} samples per period of omega0 "
                f"(>= {f_min:.4g} Hz for omega0 = {plant.omega0:.4g} rad/s)",
                fs,
            )
        self.dt = 1.0 / self.fs
        self.valve_time_constant_s = check_nonnegative("valve_time_constant_s", valve_time_constant_s)
        if isinstance(delay_samples, bool) or int(delay_samples) != delay_samples or delay_samples < 0:
            raise ParameterError("delay_samples", "an integer >= 0", delay_samples)
        self.delay_samples = int(delay_samples)
        self.command_limit_v = _optional_positive("command_limit_v", command_limit_v)
        self.command_resolution_v = check_nonnegative("command_resolution_v", command_resolution_v)
        self.velocity_limit_m_s = _optional_positive("velocity_limit_m_s", velocity_limit_m_s)
        self.stroke_limit_m = _optional_positive("stroke_limit_m", stroke_limit_m)
        self.table_mass_kg = _optional_positive("table_mass_kg", table_mass_kg)
        self.sensors = TableSensors() if sensors is None else sensors
        if not isinstance(self.sensors, TableSensors):
            raise ParameterError("sensors", "a TableSensors", sensors)
        noisy = any(
            s.noise_std > 0
            for s in (self.sensors.displacement, self.sensors.velocity, self.sensors.acceleration)
        )
        if noisy and not isinstance(rng, np.random.Generator):
            raise ParameterError(
                "rng", "a numpy.random.Generator (default_rng(seed)) when a sensor has noise", rng
            )
        self.rng = rng
        if limits is not None and not isinstance(limits, TableLimits):
            raise ParameterError("limits", "a stst.envelope.TableLimits or None", limits)
        self.limits = limits
        a, b, c, d = continuous_matrices(plant, self.valve_time_constant_s, self.table_mass_kg)
        self._a_cont, self._b_cont, self._c, self._d = a, b, c, d
        self._ad, self._bd = discretise(a, b, self.dt, hold="zoh")
        self._flow_limit_v = (
            None if self.velocity_limit_m_s is None else m_to_mm(self.velocity_limit_m_s) / plant.kv
        )
        self.reset()

    def reset(self) -> None:
        """Return to rest at zero (all states, delay line and limit counters cleared).

        Examples
        --------
        >>> table = paper_table()
        >>> _ = table.step(1.0)
        >>> table.reset()
        >>> table.measurement.true_displacement
        0.0
        """
        self._x = np.zeros(self._ad.shape[0])
        self._force = 0.0
        self._line: deque[float] = deque([0.0] * self.delay_samples)
        self.limit_events = {"command": 0, "velocity": 0, "stroke": 0}
        self._measurement = self._measure()

    @property
    def measurement(self) -> TableMeasurement:
        """The measurement at the current sample (before the next :meth:`step`).

        Examples
        --------
        >>> paper_table().measurement.velocity
        0.0
        """
        return self._measurement

    @property
    def state(self) -> np.ndarray:
        """A copy of the plant state in laboratory units ``[x mm, ẋ mm/s, z mm(, u_v V)]``.

        Examples
        --------
        >>> paper_table().state.tolist()
        [0.0, 0.0, 0.0]
        """
        return self._x.copy()

    def step(self, u_volts: float, reaction_force_n: float = 0.0) -> TableMeasurement:
        """Hold ``u_volts`` over one sample and return the measurement at the next sample.

        Parameters
        ----------
        u_volts : float
            Servo-valve command [V].
        reaction_force_n : float, optional
            The specimen's base shear acting on the table [N], held over the
            sample; it has an effect only when ``table_mass_kg`` is set.

        Returns
        -------
        TableMeasurement
            Measured and true displacement [m], velocity [m/s], acceleration [m/s²].

        Examples
        --------
        >>> table = paper_table()
        >>> m = table.step(0.5)
        >>> m.true_velocity > 0
        True
        """
        u = float(u_volts)
        if self.command_limit_v is not None and abs(u) > self.command_limit_v:
            u = math.copysign(self.command_limit_v, u)
            self.limit_events["command"] += 1
        u = quantise(u, self.command_resolution_v)
        if self.delay_samples:
            self._line.append(u)
            u = self._line.popleft()
        if self._flow_limit_v is not None and abs(u) > self._flow_limit_v:
            u = math.copysign(self._flow_limit_v, u)
            self.limit_events["velocity"] += 1
        self._force = float(reaction_force_n)
        bd = self._bd
        self._x = matvec(self._ad, self._x) + (bd[:, 0] * u + bd[:, 1] * self._force)
        if self.stroke_limit_m is not None:
            self._end_stop()
        self._measurement = self._measure()
        return self._measurement

    def linear_model(self):
        """The linear part of the table as a discrete python-control state space.

        Limits, quantisation and noise are left out. Inputs ``[u (V), F_r (N)]``,
        outputs ``[x (mm), ẋ (mm/s), ẍ (mm/s²)]`` at the samples, as read by ideal
        sensors; the transport delay adds ``delay_samples`` states.

        Returns
        -------
        control.StateSpace

        Examples
        --------
        >>> sys = paper_table(delay_samples=2).linear_model()
        >>> sys.nstates, sys.ninputs, sys.noutputs
        (5, 2, 3)
        """
        import control

        ad, bd, c, d = self._ad, self._bd, self._c, self._d
        n_delay = self.delay_samples
        if n_delay:
            n = ad.shape[0]
            size = n + n_delay
            a_aug = np.zeros((size, size))
            a_aug[:n, :n] = ad
            a_aug[:n, n] = bd[:, 0]  # the oldest command in the line drives the plant
            for i in range(n_delay - 1):
                a_aug[n + i, n + i + 1] = 1.0
            b_aug = np.zeros((size, 2))
            b_aug[:n, 1] = bd[:, 1]
            b_aug[size - 1, 0] = 1.0
            c_aug = np.hstack([c, np.zeros((3, n_delay))])
            ad, bd, c = a_aug, b_aug, c_aug
        return control.ss(ad, bd, c, d, self.dt)

    def table_form(self) -> TableForm:
        """The exact ZOH step, the limits and the delay, as the compiled loop steps them (:class:`~stst.forms.TableForm`).

        Examples
        --------
        >>> paper_table(delay_samples=2).table_form().delay_samples
        2
        """

        def inf(value):
            return math.inf if value is None else float(value)

        stroke = math.inf if self.stroke_limit_m is None else m_to_mm(self.stroke_limit_m)
        return TableForm(
            self._ad,
            self._bd,
            self._c[2],
            float(self._d[2, 1]),
            inf(self.command_limit_v),
            self.command_resolution_v,
            int(self.delay_samples),
            inf(self._flow_limit_v),
            stroke,
        )

    def continuous_model(self):
        """The continuous linear table (no delay) as a python-control state space.

        Returns
        -------
        control.StateSpace
            Inputs ``[u (V), F_r (N)]``, outputs ``[x (mm), ẋ (mm/s), ẍ (mm/s²)]``.

        Examples
        --------
        >>> paper_table().continuous_model().nstates
        3
        """
        import control

        return control.ss(self._a_cont, self._b_cont, self._c, self._d)

    def _end_stop(self) -> None:
        limit = m_to_mm(self.stroke_limit_m)
        x = self._x[0]
        if abs(x) > limit:
            self._x[0] = math.copysign(limit, x)
            if self._x[1] * x > 0.0:
                self._x[1] = 0.0
            self._x[2] = self._x[0]  # the oil column unloads against the stop
            self.limit_events["stroke"] += 1

    def _measure(self) -> TableMeasurement:
        x = self._x
        c = self._c
        true_d = mm_to_m(float(x[0]))
        true_v = mm_to_m(float(x[1]))
        true_a = mm_to_m(dot(c[2], x) + self._d[2, 1] * self._force)
        s = self.sensors
        return TableMeasurement(
            s.displacement.read(true_d, self.rng),
            s.velocity.read(true_v, self.rng),
            s.acceleration.read(true_a, self.rng),
            true_d,
            true_v,
            true_a,
        )


def _optional_positive(name: str, value: float | None) -> float | None:
    return None if value is None else check_positive(name, value)


PAPER_FS_HZ = 2048.0
"""Controller rate of the paper's MTS FlexTest GT calculation editor [Hz] (paper §4.2.2)."""

PAPER_PLANT = PlantParameters(kv=34.0344, omega0=429.667, xi0=0.0421599)
"""The paper's table (Harbin 3×4 m), calibrated by :func:`stst.experiments.sine.calibrate_paper_table`.

Kv = 34.03 ± 0.07 (mm/s)/V, ω0 = 430 ± 77 rad/s (68.4 Hz), ξ0 = 0.042 ± 0.008
(standard errors of the fit), fitted under TVCM-VPF with Table 1's gains to
the TVCM-VPF column of Table 2 (amplitude ratio 1 + dev/100, σ 0.5 %; phase
delay arccos(c)/ω, σ 3 ms), the TVCM-VPF delay 7.53 ms at 2 Hz (σ 0.5 ms) and
the slow-pole rule (Table 1's feedforward zero −Kdr/Kvr = −25.3 rad/s on the
slow real pole, σ 0.5 rad/s), jointly with the PID Kp
(:data:`stst.control.PAPER_PID_GAINS`) and the assumption that the PID loop has
a gain margin ≥ 2. Kv is pinned by the low-frequency TVC loop gain (slow pole,
delays); ω0 and ξ0 by the 4 Hz TVC amplitude ratio, the only datum that sees the
resonance, and by the gain margin (active: it pins ξ0ω0 ≈ Kv Kp).

The PID amplitude and correlation columns of Table 2 are *predictions* on this
plant: Eq. 10 with Table 1's gains cannot match both columns. The rejected
alternative, the fit to the PID column (Kv = 34.22 (mm/s)/V, ω0 = 102.2 rad/s,
ξ0 = 0.107, Kp = 0.592 V/mm), made TVCM-VPF amplify 27 % at 4 Hz and 2.7× at
7.8 Hz against the paper's ≤ 0.83 %."""


def paper_table(**options) -> ShakingTable:
    """The calibrated virtual table of the paper at fs = 2048 Hz, with its envelope.

    Parameters
    ----------
    **options
        Keyword options of :class:`ShakingTable` (limits, sensors, delay, ...);
        ``limits`` defaults to :data:`~stst.envelope.PAPER_TABLE_LIMITS`
        (``limits=None`` switches the interlock off).

    Returns
    -------
    ShakingTable

    Examples
    --------
    >>> paper_table().fs, paper_table().limits.stroke_m, paper_table(limits=None).limits
    (2048.0, 0.25, None)
    """
    options.setdefault("limits", PAPER_TABLE_LIMITS)
    unknown = set(options) - _TABLE_OPTIONS
    if unknown:
        name = sorted(unknown)[0]
        raise ParameterError(name, "one of " + ", ".join(sorted(_TABLE_OPTIONS)), Described(name))
    return ShakingTable(PAPER_PLANT, PAPER_FS_HZ, **options)


_TABLE_OPTIONS = {
    "valve_time_constant_s",
    "delay_samples",
    "command_limit_v",
    "command_resolution_v",
    "velocity_limit_m_s",
    "stroke_limit_m",
    "table_mass_kg",
    "sensors",
    "rng",
    "limits",
}
