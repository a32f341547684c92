"""The table half of the offline STST loop, one integration step at a time: what the real-time server runs.

:meth:`HybridTest._run_python <stst.hybrid.HybridTest>` runs both halves of
paper §3.3 in one loop: steps 2–4 (the numerical substructure) and 5–8 (the
command profile, the table, the specimen, the interlock). :class:`TableSide`
is its table half, with the same arithmetic in the same order, so that a
server fed the targets the client's integrator computes produces the very
signals of the offline run:

* the ground motion at every controller sample, and at the samples plus the
  lead, from the whole test's time grid at once (as the offline loop does);
* per step i, :meth:`TableSide.commands`: the step's target and command of
  each sample (:class:`~stst.loop.CommandStream`, which the offline loop uses too);
* per sample, :meth:`TableSide.call`: the latency pipeline (the command stream
  late by ``latency_samples``, zeros first, :meth:`CommandStream.delay
  <stst.loop.CommandStream.delay>`), the test's delay compensation block, if
  any, against the latest measured displacement (:meth:`CommandStream.compensate
  <stst.loop.CommandStream.compensate>`), then
  :meth:`TableLoop.step <stst.loop.TableLoop.step>` with the last sample's load;
* on a trip, :meth:`TableSide.start_ramp` and :meth:`TableSide.ramp_call`: the
  interlock's ramp to rest from the last command given, one sample per call
  (:meth:`TableLoop.follow <stst.loop.TableLoop.follow>`).

Each call yields one *row* of the offline ``fast`` group, with the offline
loop's indexing: an immediate (ideal) table is commanded for the sample it
reaches, so call s fills row s + 1; a servo table holds command s over sample
s, so call s fills row s with the measurement of the sample before, and the
last row repeats the last command (the offline loop's convention).

Before any of a step's samples is commanded, :meth:`TableSide.check_commands`
refuses a step whose commands leave the envelope or whose targets jump from the
step before (:meth:`TableLoop.check_commands <stst.loop.TableLoop.check_commands>`,
the offline loop's own check, so that a rehearsal shows what the server does).

Examples
--------
>>> from stst.config import build, config_from_dict
>>> test = build(config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}}))
>>> side = TableSide(test.hybrid, test.ground, steps=128)
>>> first = side.start()
>>> len(first), len(SAMPLE_COLUMNS)
(1, 20)
>>> from stst.integrators import StepTargets
>>> targets, commands = side.commands(0, StepTargets(t=0.0, d=0.0, v=0.0, a=0.0, d_next=0.0))
>>> rows = [side.call(targets[k], commands[k], lateness_s=0.0, state=2, step=0)[1] for k in range(8)]
>>> [len(r) for r in rows], side.calls
([1, 1, 1, 1, 1, 1, 1, 1], 8)
"""

from __future__ import annotations

import time

import numpy as np

from stst.loop import CommandStream, Sample, TableLoop
from stst.motions import GroundKinematics

__all__ = ["SAMPLE_COLUMNS", "TableSide"]

SAMPLE_COLUMNS = {
    "target_d": "m",
    "target_v": "m/s",
    "target_a": "m/s^2",
    "command_d": "m",
    "command_v": "m/s",
    "command_a": "m/s^2",
    "table_d": "m",
    "table_v": "m/s",
    "table_a": "m/s^2",
    "table_true_d": "m",
    "table_true_v": "m/s",
    "table_true_a": "m/s^2",
    "valve_command": "V",
    "specimen_force": "N",
    "specimen_true_force": "N",
    "table_load": "N",
    "lateness_s": "s",
    "state": "",
    "step": "",
    "call_s": "s",
}
"""The server's per-sample log: the offline ``fast`` group's signals (same names, units, rows), then
``lateness_s`` (how late the call was made after its deadline; NaN for a row without a call),
``state`` (the :class:`~stst.realtime.ServerState` code at the call), ``step`` (the integration
step; −1 in the ramp and the last row) and ``call_s`` (the wall time the call of the table took)."""


class TableSide:
    """The table half of :class:`~stst.hybrid.HybridTest`'s reference loop, stepped from outside.

    Parameters
    ----------
    hybrid : HybridTest
        The configured test: its transfer system, specimen, Δt, fs, profile,
        lead and latency (its integrator is not used).
    ground : GroundKinematics
        The ground motion.
    steps : int
        Integration steps of the test (the time grid of the ground motion).

    Attributes
    ----------
    loop : TableLoop
    last_command : tuple
        The last command given (d, v, a): the start of a ramp to rest.
    sample : Sample
        The newest sample.
    calls : int
        Calls of the table so far (steps' samples and ramp alike).

    Examples
    --------
    >>> from stst.config import build, config_from_dict
    >>> test = build(config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    ...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}}))
    >>> side = TableSide(test.hybrid, test.ground, steps=128)
    >>> side.n, side.immediate
    (8, True)
    """

    def __init__(self, hybrid, ground: GroundKinematics, steps: int):
        self.loop = TableLoop(hybrid.transfer, hybrid.specimen)
        self.n, self.dt, self.fs = hybrid.n, hybrid.dt, hybrid.fs
        self.profile, self.lead = hybrid.profile, hybrid.lead_s
        self.latency = hybrid.latency_samples
        self.immediate = self.loop.immediate
        t_fast = np.arange(steps * self.n + 1) / self.fs
        self.g_a, self.g_v, self.g_d = GroundKinematics.at(ground, t_fast)
        if self.lead:
            self.c_a, self.c_v, self.c_d = GroundKinematics.at(ground, t_fast + self.lead)
        else:
            self.c_a, self.c_v, self.c_d = self.g_a, self.g_v, self.g_d
        self.shift = 1 if self.immediate else 0
        ground, led = (self.g_a, self.g_v, self.g_d), (self.c_a, self.c_v, self.c_d)
        self._stream_args = (
            self.profile,
            self.dt,
            self.fs,
            self.immediate,
            ground,
            led,
            self.lead,
            self.latency,
            hybrid.compensation,  # the test's delay compensation on the late command, reset by each stream
        )
        self.stream = CommandStream(*self._stream_args)
        self.last_command: tuple = (0.0, 0.0, 0.0)
        self._last_target: tuple = (0.0, 0.0, 0.0)
        self._accepted: tuple = (0.0, 0.0, 0.0)  # the last target of the last step accepted
        self.sample: Sample | None = None
        self.calls = 0
        self._follower = None

    def start(self) -> list[list[float]]:
        """Reset the table and the specimen (at the ground's state for an ideal table); the rows it completes.

        Returns
        -------
        list of list of float
            Row 0 for an ideal table; none for a servo table (its row 0 waits for command 0).
        """
        first = None
        if self.immediate:
            first = (self.g_d[0], self.g_v[0], self.g_a[0])
            self.last_command = self._last_target = self._accepted = first
        if not self.immediate:
            self._accepted = (0.0, 0.0, 0.0)  # a servo table starts at rest
        self.sample = self.loop.start(first)
        self.stream = CommandStream(*self._stream_args)
        self.calls = 0
        if not self.immediate:
            return []
        return [self._row(first, first, 0.0, self.sample, np.nan, 1, 0, np.nan)]

    def commands(self, i: int, targets) -> tuple[list[tuple], list[tuple]]:
        """The absolute target and command (d, v, a) of each of step ``i``'s n samples.

        Parameters
        ----------
        i : int
            The step, 0 to ``steps`` − 1.
        targets : StepTargets
            The step's targets from the client's integrator.

        Returns
        -------
        targets, commands : list of tuple
            n each; the commands include the lead, not yet the latency.
        """
        return self.stream.step(i, targets)

    def check_commands(self, targets: list[tuple], commands: list[tuple]):
        """The step's refusal before any of its samples is commanded, as a :class:`~stst.envelope.Trip`, or None.

        A command beyond the envelope's stroke, velocity or acceleration, or a
        target path that jumps from the last target accepted (the table's state
        at the start): :meth:`TableLoop.check_commands <stst.loop.TableLoop.check_commands>`.
        A step that passes becomes the last target accepted. Without an
        envelope nothing is checked.

        Parameters
        ----------
        targets, commands : list of tuple
            From :meth:`commands`.

        Examples
        --------
        >>> from stst.config import build, config_from_dict
        >>> test = build(config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
        ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
        ...     "table": {"kind": "paper"}, "controller": {"kind": "tvc"}, "motion": {"synthetic": True}}))
        >>> side = TableSide(test.hybrid, test.ground, steps=128)
        >>> side.check_commands([(0.3, 0.0, 0.0)], [(0.3, 0.0, 0.0)]).describe()
        'aborted: target out of range: command displacement |0.3| m > 0.25 m, never commanded'
        >>> side.check_commands([(0.2, 0.0, 0.0)], [(0.2, 0.0, 0.0)]).limit
        'target_discontinuous'
        """
        refused = self.loop.check_commands(self._accepted, targets, commands, self.dt)
        if refused is None and targets:
            self._accepted = tuple(targets[-1])
        return refused

    def call(
        self, target: tuple, command: tuple, lateness_s: float, state: int, step: int
    ) -> tuple[Sample, list]:
        """Command one sample (through the latency pipeline); the new sample and the row(s) it completes.

        Parameters
        ----------
        target, command : tuple
            From :meth:`commands`.
        lateness_s : float
            How late the call is made after its deadline [s] (logged).
        state : int
            The server's state code (logged).
        step : int
            The integration step (logged).

        Returns
        -------
        Sample
            With ``trip`` or ``diverged`` set when the test must stop.
        list of list of float
            The rows of :data:`SAMPLE_COLUMNS` completed (one).
        """
        # as the offline loop: the late command, compensated against the latest measured displacement
        command = self.stream.compensate(self.stream.delay(command), self.sample.measurement[0])
        start = time.perf_counter()
        sample = self.loop.step(command, self.sample.load)
        return sample, self._advance(
            target, command, sample, time.perf_counter() - start, lateness_s, state, step
        )

    def start_ramp(self) -> int:
        """Begin the interlock's ramp to rest from the last command given; return its number of samples."""
        ramp = self.loop.ramp(self.last_command)
        self._follower = self.loop.follow(ramp, self.sample.load)
        return int(ramp[0].size)

    def ramp_call(self, lateness_s: float, state: int) -> tuple[Sample, list]:
        """Command the ramp's next sample (see :meth:`start_ramp`); like :meth:`call`."""
        start = time.perf_counter()
        command, sample = next(self._follower)
        return sample, self._advance(
            command, command, sample, time.perf_counter() - start, lateness_s, state, -1
        )

    def finish(self, state: int) -> list[list[float]]:
        """The rows the end of the run completes: a servo table's last row (the last command repeated)."""
        if self.immediate:
            return []
        return [self._row(self._last_target, self.last_command, 0.0, self.sample, np.nan, state, -1, np.nan)]

    def _advance(self, target, command, sample, spent, lateness_s, state, step) -> list[list[float]]:
        measured = (
            sample if self.immediate else self.sample
        )  # servo: row s holds the measurement before call s
        row = self._row(target, command, sample.valve, measured, lateness_s, state, step, spent)
        self.sample, self.calls = sample, self.calls + 1
        self.last_command, self._last_target = command, target
        return [row]

    @staticmethod
    def _row(target, command, valve, sample, lateness_s, state, step, spent) -> list[float]:
        m = sample.measurement
        return [
            *target,
            *command,
            *m[:6],
            valve,
            sample.force,
            sample.true_force,
            sample.load,
            lateness_s,
            state,
            step,
            spent,
        ]
