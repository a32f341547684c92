"""The table side of every test, written once: paper §3.3 steps 6–8 at the controller rate, and the interlock.

Every test drives a table the same way, one controller sample at a time:

6. the transfer system (:mod:`stst.transfer`) is given the sample's command
   (absolute d, v, a) and the reaction of what it carries, and returns the
   next sample's measurement and the valve drive it took;
7. the specimen responds to the table's true motion, giving the measured
   (fed-back) force, the true force of the units on the table and the table's
   load — the reaction for the next sample;
8. the interlock checks the measured motion and the valve drive against the
   envelope (:class:`~stst.envelope.TableLimits`); a non-finite measurement or
   force is a divergence.

Before step 6 of an integration step, its commands are checked as a whole
(:meth:`TableLoop.check_commands`): a step whose commands leave the envelope
or whose targets jump from the step before is refused before any is given.

On a trip the command is ramped from its last value to rest
(:func:`~stst.envelope.ramp_to_rest`) while the specimen keeps responding.

:class:`TableLoop` is that loop. What differs between tests is only where the
commands come from (step 5): the STST of :class:`~stst.hybrid.HybridTest`
computes them from the numerical substructure (steps 2–5), the STT of
:func:`~stst.reference.shaking_table_test` from the ground motion, the tracking
tests of :func:`~stst.tracking.track` from a given reference. The compiled loops
of :mod:`stst.kernels.loop` follow the same order, and are tested against these.

Examples
--------
>>> from stst.control import TABLE1_GAINS, make_controller
>>> from stst.specimens import RigidMass
>>> from stst.table import paper_table
>>> from stst.transfer import ServoTransfer
>>> loop = TableLoop(ServoTransfer(paper_table(), make_controller(TABLE1_GAINS, 2048.0)), RigidMass(2.0))
>>> first = loop.start()
>>> sample = loop.step((0.001, 0.0, 0.0), first.load)
>>> round(sample.valve, 3), sample.stop
(0.2, False)
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from stst.envelope import TableLimits, Trip, ramp_to_rest
from stst.profiles import profile_at, samples_per_step

__all__ = ["CommandStream", "Sample", "TableLoop", "physical_forces"]


class Sample(NamedTuple):
    """One controller sample of the table side (see :class:`TableLoop`).

    Examples
    --------
    >>> Sample((0.0,) * 6, 0.0, 1.0, 1.0, 1.0).stop
    False
    """

    measurement: tuple
    """The table's :class:`~stst.table.TableMeasurement` at this sample."""
    valve: float
    """The valve drive of the command that led here [V] (0 at the first sample and for an ideal table)."""
    force: float
    """The specimen's output: the force fed back [N]."""
    true_force: float
    """The true F_E of the units physically on the table [N]."""
    load: float
    """The true force of the table on everything it carries [N]: the reaction for the next sample."""
    trip: Trip | None = None
    """The limit this sample exceeds (without its time), or None."""
    diverged: bool = False
    """Whether the measurement or the force is not finite."""

    @property
    def stop(self) -> bool:
        """Whether the test must stop here (a trip or a divergence)."""
        return self.trip is not None or self.diverged


class TableLoop:
    """Steps 6–8 of paper §3.3 and the interlock, for any transfer system and specimen.

    Parameters
    ----------
    transfer : ServoTransfer or IdealTable
        ``command(target, reaction) -> (measurement, valve)`` (:mod:`stst.transfer`).
    specimen : Specimen or None
        What the table carries; None for a bare table (the load is then the
        caller's, e.g. a prescribed reaction).
    limits : TableLimits, optional
        The envelope the interlock watches; the table's own ``limits`` by default.

    Attributes
    ----------
    fs : float
        The controller rate [Hz].
    immediate : bool
        Whether the table is at the commanded state at once (an ideal table)
        rather than at the next sample.

    Examples
    --------
    >>> from stst.ideal_table import IdealTable
    >>> loop = TableLoop(IdealTable(100.0), None)
    >>> loop.start((0.0, 0.0, 0.0)).measurement.displacement
    0.0
    >>> loop.step((0.002, 0.0, 0.0), 0.0).measurement.displacement
    0.002
    """

    def __init__(self, transfer, specimen=None, limits: TableLimits | None = None):
        self.transfer = transfer
        self.specimen = specimen
        table = getattr(transfer, "table", transfer)
        self.limits = getattr(table, "limits", None) if limits is None else limits
        self._watched = self.limits is not None and self.limits.watched
        self.fs = transfer.fs
        self.immediate = transfer.immediate

    def start(self, command=None) -> Sample:
        """Reset the table and the specimen and return the first sample (not checked).

        Parameters
        ----------
        command : sequence of 3 floats, optional
            The first command, for a transfer system that is at the commanded
            state at once (required then); a servo table starts at rest.

        Returns
        -------
        Sample
        """
        self.transfer.reset()
        if self.specimen is not None:
            self.specimen.reset(1.0 / self.fs)
        if self.immediate:
            measurement, valve = self.transfer.command(command)
        else:
            measurement, valve = self.transfer.measurement, 0.0
        return self._respond(measurement, valve)

    def step(self, command, load: float) -> Sample:
        """Command one sample and return the next one, checked by the interlock.

        Parameters
        ----------
        command : sequence of 3 floats
            Absolute d [m], v [m/s], a [m/s²].
        load : float
            The reaction of what the table carries over the sample [N].

        Returns
        -------
        Sample
            With ``trip`` or ``diverged`` set when the test must stop.
        """
        measurement, valve = self.transfer.command(command, load)
        sample = self._respond(measurement, valve)
        trip = self.limits.check(*measurement[:3], valve) if self._watched else None
        if trip is not None:
            return sample._replace(trip=trip)
        if not math.isfinite(measurement.true_displacement + sample.force):
            return sample._replace(diverged=True)
        return sample

    def check_commands(self, previous, targets, commands, dt: float):
        """An integration step's commands refused before any is given: a :class:`~stst.envelope.Trip`, or None.

        :meth:`TableLimits.check_commands <stst.envelope.TableLimits.check_commands>` of the
        envelope (a command out of range, or a target that jumps from ``previous``, the last
        target of the step before); None without a watched envelope (as the interlock of :meth:`step`).

        Examples
        --------
        >>> from stst.ideal_table import IdealTable
        >>> loop = TableLoop(IdealTable(2048.0), None, TableLimits(velocity_m_s=0.6))
        >>> loop.check_commands((0.0, 0.0, 0.0), [(0.2, 0.0, 0.0)], [(0.2, 0.0, 0.0)], 1 / 256).limit
        'target_discontinuous'
        """
        if not self._watched:
            return None
        return self.limits.check_commands(previous, targets, commands, self.fs, dt)

    def ramp(self, command) -> tuple:
        """The interlock's ramp to rest from the last ``command`` (d, v, …): (d, v, a) arrays.

        Examples
        --------
        >>> from stst.ideal_table import IdealTable
        >>> loop = TableLoop(IdealTable(100.0), None, TableLimits(settle_s=0.0))
        >>> round(float(loop.ramp((0.0, 0.1, 0.0))[0][-1]), 4)
        0.0025
        """
        return ramp_to_rest(command[0], command[1], self.limits, self.fs)

    def follow(self, ramp, load: float) -> Iterator[tuple[tuple, Sample]]:
        """Drive the table along ``ramp`` (from :meth:`ramp`): yield each (command, Sample).

        Parameters
        ----------
        ramp : tuple of numpy.ndarray
        load : float
            The reaction on the table when the ramp starts [N].
        """
        for command in zip(*ramp, strict=True):
            measurement, valve = self.transfer.command(command, load)
            sample = self._respond(measurement, valve)
            load = sample.load
            yield command, sample

    def _respond(self, measurement, valve: float) -> Sample:
        if self.specimen is None:
            return Sample(measurement, valve, 0.0, 0.0, 0.0)
        m = measurement
        force = self.specimen.step(m.true_displacement, m.true_velocity, m.true_acceleration)
        return Sample(measurement, valve, force, *physical_forces(self.specimen, force))


class CommandStream:
    """Step 5 of paper §3.3: an integration step's targets as the absolute command of each of its samples.

    The command profile (:func:`~stst.profiles.profile_at`) of the step's
    targets at the step's sample offsets, plus the ground motion there, is what
    the table should do (the *target*); the controller is given the profile
    ``lead`` ahead plus the ground motion ``lead`` ahead (the *command*), late
    by ``latency`` samples (:meth:`delay`) and then, with a ``compensation``,
    compensated sample by sample (:meth:`compensate`). A transfer system that
    is at the commanded state at once is commanded for the samples τ = T … Δt
    of a step, one that holds each command over its sample for τ = 0 … Δt − T.

    Parameters
    ----------
    profile : str
        One of :data:`stst.profiles.PROFILES`.
    dt : float
        Integration step Δt [s].
    fs : float
        Controller rate [Hz]; Δt is a whole number n of its samples.
    immediate : bool
        Whether the transfer system is at the commanded state at once.
    ground : tuple of numpy.ndarray
        The ground's a, v, d at every controller sample k/fs of the test.
    led : tuple of numpy.ndarray
        The same at k/fs + ``lead`` (``ground`` itself without a lead).
    lead : float
        Delay compensation [s].
    latency : int
        Samples by which the command stream is late.
    compensation : CommandCompensation, optional
        A delay compensation block (:class:`~stst.compensation.CommandCompensation`)
        on the late command, at the controller rate; reset here, so each stream
        starts it at rest. None (default) for none.

    Examples
    --------
    >>> import numpy as np
    >>> from stst.integrators import StepTargets
    >>> still = (np.zeros(5),) * 3
    >>> stream = CommandStream("quadratic", 0.5, 4.0, True, still, still)
    >>> wanted, given = stream.step(0, StepTargets(t=0.0, d=0.0, v=1.0, a=0.0, d_next=0.5))
    >>> [float(w[0]) for w in wanted], stream.delay(given[0]) == given[0]
    ([0.25, 0.5], True)
    """

    def __init__(self, profile, dt, fs, immediate, ground, led, lead=0.0, latency=0, compensation=None):
        self.profile, self.dt, self.lead = profile, dt, lead
        self.n = samples_per_step(dt, fs)
        self.shift = 1 if immediate else 0
        self.offsets = np.arange(self.shift, self.n + self.shift) / fs
        self.ground, self.led = ground, led
        self._pending = deque([(0.0, 0.0, 0.0)] * latency)
        self._latency = latency
        self.compensation = compensation
        if compensation is not None:
            compensation.reset()

    def step(self, i: int, targets) -> tuple[list[tuple], list[tuple]]:
        """The target and the command (before the latency) of each of step ``i``'s samples.

        Parameters
        ----------
        i : int
            The integration step.
        targets : StepTargets
            Its explicit targets.

        Returns
        -------
        targets, commands : list of tuple
            n absolute (d, v, a) each, for the samples ``i·n + k + shift``.
        """
        rd, rv, ra = profile_at(self.profile, targets, self.dt, self.offsets)
        if self.lead:
            ld, lv, la = profile_at(self.profile, targets, self.dt, self.offsets + self.lead)
        else:
            ld, lv, la = rd, rv, ra
        (g_a, g_v, g_d), (c_a, c_v, c_d) = self.ground, self.led
        wanted, given = [], []
        for k in range(self.n):
            j = i * self.n + k + self.shift
            wanted.append((rd[k] + g_d[j], rv[k] + g_v[j], ra[k] + g_a[j]))
            given.append((ld[k] + c_d[j], lv[k] + c_v[j], la[k] + c_a[j]))
        return wanted, given

    def delay(self, command: tuple) -> tuple:
        """``command`` through the latency: the command of ``latency`` samples ago (zeros first)."""
        if not self._latency:
            return command
        self._pending.append(command)
        return self._pending.popleft()

    def compensate(self, command: tuple, measured: float) -> tuple:
        """The late ``command`` through the compensation (``command`` itself without one).

        Parameters
        ----------
        command : tuple
            This sample's absolute (d, v, a), from :meth:`delay`.
        measured : float
            The latest measured table displacement when the command is given [m]:
            the measurement of the sample before the one commanded (an adaptive
            block fits the command to it).

        Returns
        -------
        tuple
            The (d, v, a) the transfer system is given.

        Examples
        --------
        >>> import numpy as np
        >>> from stst.compensation import CommandCompensation, PolynomialExtrapolation
        >>> still = (np.zeros(3),) * 3
        >>> lead = CommandCompensation(PolynomialExtrapolation(0.5, 0.5, order=1))
        >>> stream = CommandStream("quadratic", 0.5, 2.0, True, still, still, compensation=lead)
        >>> [stream.compensate((x, 0.0, 0.0), 0.0)[0] for x in (0.0, 1.0, 2.0)]   # a ramp, one sample ahead
        [0.0, 2.0, 3.0]
        """
        if self.compensation is None:
            return command
        return self.compensation.step(command, measured)


def physical_forces(specimen, output: float) -> tuple[float, float]:
    """The true forces behind a specimen's output, undoing :class:`~stst.specimens.Scaled` factors.

    Parameters
    ----------
    specimen : Specimen
        The specimen just stepped.
    output : float
        What its ``step`` returned [N].

    Returns
    -------
    true_force : float
        The true F_E of the units physically on the table [N] (a measurement
        table's ``last_true_force``).
    table_load : float
        The true force of the table on everything it carries [N] (with a
        measurement table, its plate and shells too): the reaction on the table.

    Examples
    --------
    >>> from stst.specimens import ForceMeasurementTable, RigidMass, Scaled
    >>> s = Scaled(ForceMeasurementTable(RigidMass(2.0), m_top=40.0), 6)
    >>> s.reset(0.01)
    >>> physical_forces(s, s.step(0.0, 0.0, 1.0))
    (2.0, 42.0)
    """
    from stst.specimens import Scaled

    factor = 1.0
    while isinstance(specimen, Scaled):
        factor *= specimen.factor
        specimen = specimen.specimen
    true_force = float(getattr(specimen, "last_true_force", output / factor))
    return true_force, float(getattr(specimen, "last_total_force", true_force))
