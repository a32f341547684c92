"""An ideal transfer system: a table that follows the commanded trajectory exactly.

Used to verify a hybrid test (with it, the loop adds no error of its own) and to
separate the error of the targets from the error of the table. Its displacement
at every controller sample is the command. Its velocity and acceleration are
either the commanded ones (``derivatives='commanded'``, for explicit targets that
come with a consistent velocity and acceleration) or the backward differences of
its own displacement samples at the controller rate (``derivatives='differenced'``,
for displacement-only targets: the velocity and acceleration of that trajectory
as sampled, so a specimen integrating the acceleration sees the motion the
displacement describes).

Examples
--------
>>> table = IdealTable(fs=100.0, derivatives="differenced")
>>> m = table.follow(0.01, 0.0, 0.0)
>>> round(m.velocity, 12), round(m.acceleration, 12)
(1.0, 100.0)
"""

from __future__ import annotations

from stst.envelope import TableLimits
from stst.errors import ParameterError, check_choice, check_positive
from stst.table import TableMeasurement

__all__ = ["IdealTable", "DERIVATIVES"]

DERIVATIVES = ("commanded", "differenced")


class IdealTable:
    """A table whose motion is the command, sample by sample.

    Parameters
    ----------
    fs : float
        Controller rate [Hz].
    derivatives : {'commanded', 'differenced'}
        Where velocity and acceleration come from (see the module docstring).
    limits : TableLimits or None, optional
        An envelope for the test loops' interlock (a real table's, to see
        whether a test would stay inside it); None (default) for none.

    Examples
    --------
    >>> table = IdealTable(fs=2048.0)
    >>> table.follow(0.001, 0.02, 0.3).true_acceleration
    0.3
    """

    immediate = True
    """The table is at the commanded state at the sample it is commanded for (see :mod:`stst.transfer`)."""

    def __init__(self, fs: float, derivatives: str = "commanded", limits: TableLimits | None = None):
        self.fs = check_positive("fs", fs)
        self.dt = 1.0 / self.fs
        self.derivatives = check_choice("derivatives", derivatives, DERIVATIVES)
        if limits is not None and not isinstance(limits, TableLimits):
            raise ParameterError("limits", "a stst.envelope.TableLimits or None", limits)
        self.limits = limits
        self.reset()

    def reset(self) -> None:
        """Put the table at rest at zero."""
        self._measurement = TableMeasurement(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def measurement(self) -> TableMeasurement:
        """The motion at the current sample."""
        return self._measurement

    def command(self, target, reaction: float = 0.0) -> tuple[TableMeasurement, float]:
        """The transfer-system interface (:mod:`stst.transfer`): follow ``target``; no valve, no reaction.

        Parameters
        ----------
        target : sequence of 3 floats
            Commanded d [m], v [m/s], a [m/s²].
        reaction : float
            Ignored: nothing moves an ideal table off its command.

        Returns
        -------
        measurement : TableMeasurement
        valve : float
            0.0.

        Examples
        --------
        >>> IdealTable(fs=100.0).command((0.01, 0.2, 3.0))[0].true_velocity
        0.2
        """
        return self.follow(*target), 0.0

    def follow(self, d: float, v: float, a: float) -> TableMeasurement:
        """Move to the commanded state of the next sample and return it.

        Parameters
        ----------
        d, v, a : float
            Commanded displacement [m], velocity [m/s], acceleration [m/s²].

        Returns
        -------
        TableMeasurement
            Measured equals true.
        """
        if self.derivatives == "differenced":
            previous = self._measurement
            v = (d - previous.displacement) * self.fs
            a = (v - previous.velocity) * self.fs
        self._measurement = TableMeasurement(d, v, a, d, v, a)
        return self._measurement
