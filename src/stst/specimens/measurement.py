"""The shear-force measurement table between the shaking table and the specimen.

Paper §4.2.3, Eq. 19: four piezoelectric shear sensors between a lower and an
upper steel plate measure the total shear ``F_total`` carried by the upper plate;
an accelerometer on the upper plate gives ``a_up``; the specimen's force is

    F_E = F_total − m_top · a_up.                                  (Eq. 19)

Above the sensors sit the upper plate ``m_top``, the tank shells
``shell_mass`` and the specimen (the water), all moving with the table, so the
true total is ``F_total = F_specimen + (m_top + shell_mass) a``. Measurement
model used here:

    F_total,meas = Q_F(sensor_scale · F_total + n_F),      a_up = Q_a(a + accel_bias + n_a)
    F_E = F_total,meas − m_sub · a_up

with white Gaussian noises ``n_F``, ``n_a`` (standard deviations
``force_noise_std``, ``accel_noise_std``, from the ``rng`` passed in), the
converters' quantisation ``Q_F``, ``Q_a`` (steps ``force_resolution``,
``accel_resolution``; none by default) and ``m_sub = m_top_estimate`` (the mass
the test software *believes* the plate has; default ``m_top``), plus
``shell_mass`` when ``subtract_shells`` is true. The shells' inertia is
therefore part of ``F_E`` unless subtracted, as in the paper. An error
``δm = m_top − m_top_estimate`` biases ``F_E`` by ``δm · a``.
:mod:`stst.instrumentation` gives typical laboratory levels of noise and
resolution.

:attr:`ForceMeasurementTable.last_true_force` is the force ``F_E`` estimates:
``F_specimen + shell_mass · a`` (or ``F_specimen`` when the shells are subtracted).

Examples
--------
>>> from stst.specimens import ForceMeasurementTable, RigidMass
>>> t = ForceMeasurementTable(RigidMass(2.0), m_top=40.0, shell_mass=1.0)
>>> t.reset(0.001)
>>> t.step(0.0, 0.0, 1.0), t.last_true_force, t.mass
(3.0, 3.0, 43.0)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stst.errors import ParameterError, check_nonnegative, check_positive
from stst.specimens.base import Replicated, Scaled, Specimen, check_specimen
from stst.specimens.tank import paper_tank
from stst.specimens.tld_linear import LinearTLD
from stst.table import quantise

__all__ = ["ForceMeasurementTable", "paper_measurement_table", "PAPER_TOP_MASS", "PAPER_SHELL_MASS"]

PAPER_TOP_MASS = 45.0
"""Upper-plate mass of the paper's measurement table [kg]: not published, assumed."""
PAPER_SHELL_MASS = 4.0
"""Shell mass of one of the paper's tanks [kg]: not published, assumed."""


class ForceMeasurementTable(Specimen):
    """Measurement chain of Eq. 19 around a specimen; returns the *measured* ``F_E``.

    Parameters
    ----------
    specimen : Specimen
        What sits on the upper plate (for the paper: the water of 4 tanks).
    m_top : float
        True mass of the upper plate [kg], >= 0.
    shell_mass : float, optional
        Mass of the tank shells on the plate [kg] (default 0).
    accel_noise_std : float, optional
        Standard deviation of the accelerometer noise [m/s²] (default 0).
    accel_bias : float, optional
        Accelerometer bias [m/s²] (default 0).
    sensor_scale : float, optional
        Gain of the shear sensors, 1 for a perfect calibration (default 1).
    force_noise_std : float, optional
        Standard deviation of the shear-sensor noise [N] (default 0).
    m_top_estimate : float, optional
        Plate mass used in Eq. 19 [kg]; default ``m_top``.
    subtract_shells : bool, optional
        Also subtract ``shell_mass · a_up`` (default False, as in the paper).
    accel_resolution : float, optional
        Quantisation step of the accelerometer's converter [m/s²], applied
        after the noise; 0 (default) for none.
    force_resolution : float, optional
        Quantisation step of the shear sensors' converter [N] (on the summed,
        scaled shear), applied after the noise; 0 (default) for none.
    rng : numpy.random.Generator, optional
        Required when a noise standard deviation is > 0. With a generator,
        every :meth:`step` draws two standard normal deviates, the
        accelerometer's then the shear sensors' (even when one standard
        deviation is 0). The compiled loop (:mod:`stst.kernels`) draws a run's
        deviates from it ahead, the same ones: the signals are the same, but a
        compiled run that stops early (a trip, a divergence) leaves the
        generator after the planned samples, the Python loop after those it ran.

    Attributes
    ----------
    last_true_force : float
        The true F_E of the last step [N] (with the shells' inertia unless
        ``subtract_shells``).
    last_total_force : float
        The true force of the table on everything the measurement table carries
        (specimen, shells, upper plate) at the last step [N].
    last_measured_acceleration : float
        The accelerometer reading a_up of the last step [m/s²].

    Examples
    --------
    >>> from stst.specimens import RigidMass
    >>> t = ForceMeasurementTable(RigidMass(2.0), m_top=40.0, m_top_estimate=39.0)
    >>> t.reset(0.001)
    >>> t.step(0.0, 0.0, 2.0)  # 1 kg too little subtracted: +1 kg x 2 m/s2
    6.0
    >>> t = ForceMeasurementTable(RigidMass(2.0), m_top=40.0, force_resolution=0.5, accel_resolution=0.25)
    >>> t.reset(0.001)
    >>> t.step(0.0, 0.0, 0.3), t.last_measured_acceleration   # 12.6 N read as 12.5, 0.3 m/s2 as 0.25
    (2.5, 0.25)
    """

    def __init__(
        self,
        specimen: Specimen,
        *,
        m_top: float,
        shell_mass: float = 0.0,
        accel_noise_std: float = 0.0,
        accel_bias: float = 0.0,
        sensor_scale: float = 1.0,
        force_noise_std: float = 0.0,
        m_top_estimate: float | None = None,
        subtract_shells: bool = False,
        accel_resolution: float = 0.0,
        force_resolution: float = 0.0,
        rng: np.random.Generator | None = None,
    ):
        self.specimen = check_specimen("specimen", specimen)
        self.m_top = check_nonnegative("m_top", m_top)
        self.shell_mass = check_nonnegative("shell_mass", shell_mass)
        self.accel_noise_std = check_nonnegative("accel_noise_std", accel_noise_std)
        self.accel_bias = float(np.asarray(accel_bias, dtype=float))
        if not np.isfinite(self.accel_bias):
            raise ParameterError("accel_bias", "a finite number", accel_bias)
        self.sensor_scale = check_positive("sensor_scale", sensor_scale)
        self.force_noise_std = check_nonnegative("force_noise_std", force_noise_std)
        estimate = self.m_top if m_top_estimate is None else m_top_estimate
        self.m_top_estimate = check_nonnegative("m_top_estimate", estimate)
        if not isinstance(subtract_shells, bool):
            raise ParameterError("subtract_shells", "True or False", subtract_shells)
        self.subtract_shells = subtract_shells
        self.accel_resolution = check_nonnegative("accel_resolution", accel_resolution)
        self.force_resolution = check_nonnegative("force_resolution", force_resolution)
        noisy = self.accel_noise_std > 0 or self.force_noise_std > 0
        if noisy and not isinstance(rng, np.random.Generator):
            raise ParameterError(
                "rng", "a numpy.random.Generator (numpy.random.default_rng(seed)) when noise is on", rng
            )
        self.rng = rng
        self.last_true_force = 0.0
        self.last_total_force = 0.0
        self.last_measured_acceleration = 0.0

    @property
    def mass(self) -> float:
        """Specimen, shells and upper plate [kg]."""
        return self.specimen.mass + self.shell_mass + self.m_top

    def reset(self, dt: float) -> None:
        """Reset the specimen (the random generator is not re-seeded)."""
        super().reset(dt)
        self.specimen.reset(dt)
        self.last_true_force = 0.0
        self.last_total_force = 0.0
        self.last_measured_acceleration = 0.0

    def step(self, d: float, v: float, a: float) -> float:
        """Step the specimen and return the measured ``F_E`` of Eq. 19 [N]."""
        force = self.specimen.step(d, v, a)
        total = force + (self.m_top + self.shell_mass) * a
        a_up = a + self.accel_bias
        measured = self.sensor_scale * total
        if self.rng is not None:
            a_up += self.accel_noise_std * self.rng.standard_normal()
            measured += self.force_noise_std * self.rng.standard_normal()
        a_up = quantise(a_up, self.accel_resolution)
        measured = quantise(measured, self.force_resolution)
        subtracted = self.m_top_estimate + (self.shell_mass if self.subtract_shells else 0.0)
        self.last_true_force = force + (0.0 if self.subtract_shells else self.shell_mass * a)
        self.last_total_force = total
        self.last_measured_acceleration = a_up
        return measured - subtracted * a_up


def paper_measurement_table(unit: Specimen | None = None, **options: Any) -> Scaled:
    """The paper's configuration: 4 tanks on the measurement table, measured shear × 6.

    Returns ``Scaled(ForceMeasurementTable(Replicated(unit, 4), ...), 6)``; the
    measurement table is ``result.specimen`` (its ``last_true_force`` is for the
    4 tanks, unscaled).

    Parameters
    ----------
    unit : Specimen, optional
        One tank's water; default ``LinearTLD(paper_tank())``.
    **options
        Keywords of :class:`ForceMeasurementTable`; ``m_top`` defaults to
        :data:`PAPER_TOP_MASS` and ``shell_mass`` to 4 × :data:`PAPER_SHELL_MASS`
        (both assumed: the paper does not give them).

    Returns
    -------
    Scaled

    Examples
    --------
    >>> s = paper_measurement_table()
    >>> s.factor, s.specimen.specimen.n, round(s.mass, 2)
    (6.0, 4, 69.64)
    """
    if unit is None:
        unit = LinearTLD(paper_tank())
    check_specimen("unit", unit)
    options.setdefault("m_top", PAPER_TOP_MASS)
    options.setdefault("shell_mass", 4 * PAPER_SHELL_MASS)
    return Scaled(ForceMeasurementTable(Replicated(unit, 4), **options), 6)
