"""Each block of a hybrid test as parameter and state arrays, for the compiled loop.

:func:`table_plan`, :func:`controller_plan`, :func:`specimen_plan` and
:func:`limits_plan` reduce a block object to the arrays that
:mod:`stst.kernels.loop` steps, or raise :class:`~stst.kernels.NoKernel` saying why the block
has none (a user's Python callable, an assembly); the loop then runs in
Python. :func:`sensor_plan` gathers the measured channels (the table's
sensors, the measurement table's accelerometer and shear sensors) and draws
their seeded noise ahead of the run, from the generators the Python loop would
draw it from and in its order. Reading the blocks needs nothing compiled, so
this module imports without numba.

Examples
--------
>>> from stst.specimens import RigidMass, Scaled
>>> plan = specimen_plan(Scaled(RigidMass(2.0), 6), dt=1 / 2048)
>>> plan.params[[2, 10]].tolist()          # F = m a, times 6
[2.0, 6.0]
>>> from stst.specimens import CallableSpecimen
>>> specimen_plan(CallableSpecimen(lambda t, d, v, a: a, mass=1.0), dt=0.01)
Traceback (most recent call last):
...
stst.kernels.NoKernel: the specimen CallableSpecimen has no compiled kernel (a Python callable)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stst.forms import TankForm, why_not_compiled
from stst.kernels import NoKernel

__all__ = [
    "SENSOR_CHANNELS",
    "SensorPlan",
    "SpecimenPlan",
    "TablePlan",
    "sensor_plan",
    "specimen_plan",
    "table_plan",
    "controller_plan",
    "compensation_plan",
    "limits_plan",
]


@dataclass(frozen=True)
class SpecimenPlan:
    """A specimen as the compiled loop steps it: one linear unit, × n, the measurement table, × factor.

    Attributes
    ----------
    phi, g0, g1 : numpy.ndarray
        The unit's exact first-order-hold step (empty for a stateless unit).
    row : numpy.ndarray
        Force of the state: F_unit = row·x + dd d + dv v + da a.
    wall : numpy.ndarray
        Wall-elevation row of a linear tank (η = −wall·x), empty otherwise.
    params : numpy.ndarray
        dd, dv, da, n, has_measurement_table, plate_and_shells, sensor_scale,
        subtracted, bias, shell_true, factor, wave_limit.
    warns : LinearTLD or None
        The linear tank whose validity warning the loop watches for.
    state0 : numpy.ndarray or None
        The unit's state at rest when it is not all zeros (the shallow-water
        tank's face gravity and damping, the multimodal tank's empty record).
    work_size : int or None
        Length of the unit's work array when it is not that of its state.
    adopter : MultimodalTLD or None
        The multimodal tank, which takes back the compiled run: its state, its
        record and its warnings, and raises its own refusal.

    Examples
    --------
    >>> from stst.specimens import LinearTLD, paper_tank
    >>> plan = specimen_plan(LinearTLD(paper_tank(), n_modes=3), dt=1 / 2048)
    >>> plan.phi.shape, plan.wall.size
    ((6, 6), 3)
    """

    phi: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    row: np.ndarray
    wall: np.ndarray
    params: np.ndarray
    warns: object = None
    state0: np.ndarray | None = None
    work_size: int | None = None
    adopter: object = None


def _form(block, method: str, what: str, *args):
    """The compiled form ``block`` declares with ``method`` (:mod:`stst.forms`), or :class:`NoKernel` saying why it has none."""
    declared = getattr(block, method, None)
    if declared is None:
        why = why_not_compiled(block)
        raise NoKernel(f"the {what} {type(block).__name__} has no compiled kernel ({why})")
    return declared(*args)


def specimen_plan(specimen, dt: float) -> SpecimenPlan:
    """The arrays of ``specimen`` for the compiled loop at sample period ``dt``.

    Parameters
    ----------
    specimen : Specimen
        ``Scaled``\\* → ``ForceMeasurementTable``? → ``Replicated``\\* → a linear unit
        (``RigidMass``, ``LinearTLD``, ``NSDTLD``, ``LinearOscillator``,
        the STT's ``StructureSpecimen``) or a nonlinear tank (``ShallowWaterTLD``,
        ``MultimodalTLD``).
    dt : float
        Controller sample period [s].

    Returns
    -------
    SpecimenPlan

    Raises
    ------
    NoKernel
        For any other specimen or composition.

    Examples
    --------
    >>> from stst.specimens import LinearTLD, paper_measurement_table, paper_tank
    >>> plan = specimen_plan(paper_measurement_table(LinearTLD(paper_tank(), n_modes=10)), dt=1 / 2048)
    >>> plan.phi.shape, plan.params[[3, 4, 10]].tolist()     # 4 tanks, measurement table, × 6
    ((20, 20), [4.0, 1.0, 6.0])
    """
    from stst.specimens import Replicated

    factor, fmt, s = _measurement_table(specimen)
    n = 1
    while isinstance(s, Replicated):
        n *= s.n
        s = s.specimen
    form = _form(s, "specimen_form", "specimen", dt)
    composition = [float(n), *_table_params(fmt), factor]
    empty = np.zeros(0)
    if isinstance(form, TankForm):  # a nonlinear tank with its own kernel: its code, then its constants
        params = np.array([0.0, 0.0, 0.0, *composition, math.inf, float(form.kernel), *form.constants])
        return SpecimenPlan(
            np.zeros((0, 0)),
            empty,
            empty,
            empty,
            empty,
            params,
            None,
            form.state0,
            form.work_size,
            form.adopter,
        )
    params = np.array([*form.direct, *composition, form.wave_limit, 0.0, *form.amplitude_damping])
    return SpecimenPlan(
        np.ascontiguousarray(form.phi, dtype=float),
        np.ascontiguousarray(form.g0, dtype=float),
        np.ascontiguousarray(form.g1, dtype=float),
        np.ascontiguousarray(form.row, dtype=float),
        np.ascontiguousarray(form.wall, dtype=float),
        params,
        form.warns,
    )


def _measurement_table(specimen):
    """``(factor, measurement table or None, what it carries)`` of a ``Scaled``\\* specimen."""
    from stst.specimens import ForceMeasurementTable, Scaled

    factor = 1.0
    s = specimen
    while isinstance(s, Scaled):
        factor *= s.factor
        s = s.specimen
    if isinstance(s, ForceMeasurementTable):
        return factor, s, s.specimen
    return factor, None, s


def _table_params(fmt) -> tuple[float, ...]:
    """has_fmt, plate_and_shells, sensor_scale, subtracted, bias, shell_true of a measurement table."""
    if fmt is None:
        return (0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    subtracted = fmt.m_top_estimate + (fmt.shell_mass if fmt.subtract_shells else 0.0)
    shell_true = 0.0 if fmt.subtract_shells else fmt.shell_mass
    return (1.0, fmt.m_top + fmt.shell_mass, fmt.sensor_scale, subtracted, fmt.accel_bias, shell_true)


@dataclass(frozen=True)
class TablePlan:
    """A servo table as the compiled loop steps it (see :class:`stst.table.ShakingTable`).

    Attributes
    ----------
    ad, bd : numpy.ndarray
        Its exact zero-order-hold step in laboratory units, inputs (u, F_r).
    acceleration_row : numpy.ndarray
        ẍ = row·x + load_gain·F_r [mm/s²].
    load_gain : float
    params : numpy.ndarray
        command limit [V], command resolution [V], delay [samples], flow limit
        [V], end stop [mm]; ``inf`` for a limit that is not there. The sensors
        are in the run's :class:`SensorPlan`.

    Examples
    --------
    >>> from stst.table import paper_table
    >>> int(table_plan(paper_table(delay_samples=2)).params[2])
    2
    """

    ad: np.ndarray
    bd: np.ndarray
    acceleration_row: np.ndarray
    load_gain: float
    params: np.ndarray


def _or_inf(value: float | None) -> float:
    return math.inf if value is None else float(value)


def table_plan(table) -> TablePlan:
    """The arrays of a :class:`~stst.table.ShakingTable` for the compiled loop.

    Its sensors, noise and quantisation, are in :func:`sensor_plan`.

    Examples
    --------
    >>> from stst.table import paper_table
    >>> plan = table_plan(paper_table())
    >>> plan.ad.shape, float(plan.params[0])
    ((3, 3), inf)
    """
    form = _form(table, "table_form", "table")
    params = np.array(
        [
            form.command_limit_v,
            form.command_resolution_v,
            float(form.delay_samples),
            form.flow_limit_v,
            form.stroke_mm,
        ]
    )
    return TablePlan(
        np.ascontiguousarray(form.ad),
        np.ascontiguousarray(form.bd),
        np.ascontiguousarray(form.acceleration_row),
        form.load_gain,
        params,
    )


SENSOR_CHANNELS = (
    "table displacement",
    "table velocity",
    "table acceleration",
    "plate acceleration",
    "shear force",
)
"""The measured channels of :class:`SensorPlan`, in the order the Python loop draws their noise at a sample.

The table's three sensors (:class:`~stst.table.ShakingTable`: displacement,
velocity, acceleration, each drawing only when its ``noise_std`` > 0), then the
measurement table's accelerometer and summed shear sensors
(:class:`~stst.specimens.ForceMeasurementTable`: both draw whenever it has a
generator): the table is stepped before the specimen responds."""


class SensorPlan:
    """The measured channels of a run and their seeded noise, drawn ahead for the compiled loop.

    Built by :func:`sensor_plan`, which says how the noise is drawn.

    Attributes
    ----------
    channels : numpy.ndarray, shape (3, 5)
        For each of :data:`SENSOR_CHANNELS`: 1.0 where the Python loop draws a
        standard normal deviate for it at every sample (else 0.0), the noise
        standard deviation the deviate is multiplied by, and the converter's
        resolution applied after the noise (0 for none); SI units.
    draws : numpy.ndarray, shape (samples, 5)
        Row m: the deviates of sample m, 0 in the columns of channels that
        draw none; ``(0, 5)`` when no channel draws.

    Examples
    --------
    >>> from stst.table import Sensor, TableSensors, paper_table
    >>> plan = sensor_plan(paper_table(sensors=TableSensors(Sensor(resolution=1e-6))), None, 4)
    >>> plan.channels[:, 0].tolist(), plan.draws.shape
    ([0.0, 0.0, 1e-06], (0, 5))
    """

    def __init__(self, channels: np.ndarray, sources: tuple):
        self.channels = channels
        self._sources = sources
        width = len(SENSOR_CHANNELS)
        self.draws = np.zeros((0, width))
        self._samples = 0

    def extend(self, samples: int) -> np.ndarray:
        """Draw the deviates of the samples before ``samples`` not drawn yet; return :attr:`draws`.

        The generators continue where the earlier draws left them, so drawing
        in pieces gives the deviates that drawing at once gives. Fewer samples
        than drawn already change nothing.

        Parameters
        ----------
        samples : int
            Samples the run needs (its planned length, or more for the
            interlock's ramp past the planned end).

        Returns
        -------
        numpy.ndarray
            :attr:`draws`, with at least ``samples`` rows when a channel draws.
        """
        more = samples - self._samples
        if more <= 0:
            return self.draws
        self._samples = samples
        if not self._sources:
            return self.draws
        block = np.zeros((more, len(SENSOR_CHANNELS)))
        for generator, columns in self._sources:
            # sample by sample, the generator's channels in order: what that many scalar draws give
            block[:, columns] = generator.standard_normal(size=(more, len(columns)))
        self.draws = np.ascontiguousarray(np.concatenate([self.draws, block]))
        return self.draws


def sensor_plan(table, specimen, samples: int) -> SensorPlan:
    """The measured channels of a run, with the noise of its first ``samples`` samples drawn.

    The Python loop draws live, at each sample m = 0, 1, …: first the table's
    sensors (its :meth:`~stst.table.ShakingTable.reset` for m = 0, its
    :meth:`~stst.table.ShakingTable.step` after), then the measurement table
    (its :meth:`~stst.specimens.ForceMeasurementTable.step`), each one
    ``standard_normal()`` per drawing channel (:data:`SENSOR_CHANNELS`). Here
    each generator draws ``standard_normal(size=(samples, k))`` for its ``k``
    channels, once: row by row, that is the same sequence of deviates as the
    scalar draws (numpy fills an array with the scalar algorithm, deviate after
    deviate, for every bit generator), and a generator the table and the
    measurement table share gives each sample's deviates to the table's
    channels first, as the loop does. The compiled loop adds ``noise_std ·
    deviate`` and quantises where the blocks' own methods do, so the signals
    are the same bits.

    The generators are left after the planned ``samples`` (and any
    :meth:`SensorPlan.extend`): after a run to its end that is where the Python
    loop leaves them; after a run that stops early (a trip, a divergence) the
    Python loop has drawn only the samples it ran, so the two leave the
    generators in different states, with the same signals.

    Parameters
    ----------
    table : ShakingTable or IdealTable
        The transfer system (an ideal table has no sensors).
    specimen : Specimen or None
        ``Scaled``\\* → ``ForceMeasurementTable``, or any specimen (none of whose
        channels is measured).
    samples : int
        The run's controller samples, the first (at rest) included.

    Returns
    -------
    SensorPlan

    Examples
    --------
    >>> import numpy as np
    >>> from stst.table import Sensor, TableSensors, paper_table
    >>> sensors = TableSensors(Sensor(noise_std=1e-5), acceleration=Sensor(noise_std=1e-3))
    >>> plan = sensor_plan(paper_table(sensors=sensors, rng=np.random.default_rng(1)), None, 3)
    >>> plan.channels[0].tolist()
    [1.0, 0.0, 1.0, 0.0, 0.0]
    >>> rng = np.random.default_rng(1)
    >>> _ = rng.standard_normal(2)    # what paper_table's reset drew at construction
    >>> bool(np.array_equal(plan.draws[:, [0, 2]].ravel(), [rng.standard_normal() for _ in range(6)]))
    True
    """
    width = len(SENSOR_CHANNELS)
    channels = np.zeros((3, width))
    generators: list = [None] * width
    sensors = getattr(table, "sensors", None)
    if sensors is not None:
        for q, sensor in enumerate((sensors.displacement, sensors.velocity, sensors.acceleration)):
            if sensor.noise_std > 0.0:
                channels[0, q], generators[q] = 1.0, table.rng
            channels[1, q], channels[2, q] = sensor.noise_std, sensor.resolution
    fmt = None if specimen is None else _measurement_table(specimen)[1]
    if fmt is not None:
        if fmt.rng is not None:
            channels[0, 3:] = 1.0
            generators[3] = generators[4] = fmt.rng
        channels[1, 3:] = fmt.accel_noise_std, fmt.force_noise_std
        channels[2, 3:] = fmt.accel_resolution, fmt.force_resolution
    sources: list[tuple] = []
    for q, generator in enumerate(generators):
        if generator is None:
            continue
        for shared, columns in sources:
            if shared is generator:
                columns.append(q)
                break
        else:
            sources.append((generator, [q]))
    plan = SensorPlan(channels, tuple(sources))
    plan.extend(samples)
    return plan


def controller_plan(controller) -> tuple[int, np.ndarray]:
    """``(kind, params)`` of a PID (kind 0) or TVC (kind 1) controller for the compiled loop.

    Examples
    --------
    >>> from stst.control import TABLE1_GAINS, TVCController
    >>> kind, params = controller_plan(TVCController(TABLE1_GAINS, 2048.0))
    >>> kind, params.size
    (1, 7)
    """
    declared = getattr(controller, "controller_form", None)
    if declared is None:
        raise NoKernel(f"the controller {type(controller).__name__} has no compiled kernel")
    form = declared()
    return form.kind, np.ascontiguousarray(form.params, dtype=float)


def compensation_plan(compensation) -> np.ndarray:
    """The FIR weights of a test's delay compensation (:class:`~stst.compensation.CommandCompensation`); empty for none.

    Examples
    --------
    >>> from stst.compensation import CommandCompensation, InverseCompensation
    >>> compensation_plan(CommandCompensation(InverseCompensation(1 / 2048, 3 / 2048))).tolist()
    [3.0, -2.0]
    >>> compensation_plan(None).size
    0
    """
    if compensation is None:
        return np.zeros(0)
    form = _form(compensation.block, "compensation_form", "compensation")
    return np.ascontiguousarray(form.weights, dtype=float)


def limits_plan(limits) -> tuple[bool, np.ndarray]:
    """``(watched, bounds)`` of an envelope: stroke, velocity, acceleration, valve (``inf`` if not watched).

    Examples
    --------
    >>> from stst.envelope import TableLimits
    >>> limits_plan(TableLimits(stroke_m=0.25))
    (True, array([0.25,  inf,  inf,  inf]))
    >>> limits_plan(None)[0]
    False
    """
    if limits is None:
        return False, np.full(4, math.inf)
    bounds = np.array(
        [_or_inf(v) for v in (limits.stroke_m, limits.velocity_m_s, limits.acceleration_m_s2, limits.valve_v)]
    )
    return bool(limits.watched), bounds
