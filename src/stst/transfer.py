"""The transfer system: what turns a commanded motion into the table's measured motion.

Every loop (the STST, the STT, the tracking tests, the interlock's ramp) talks to
the table through one interface, ``command(target, reaction) -> (measurement,
valve)``: the target is the commanded absolute displacement, velocity and
acceleration (SI), the reaction the specimen's force on the table [N], the
measurement a :class:`~stst.table.TableMeasurement` and the valve the drive
[V] it took. Two transfer systems implement it:

* :class:`ServoTransfer` — a servo-hydraulic :class:`~stst.table.ShakingTable`
  with its controller: the controller reads the measurement of this sample,
  its command is held over the sample, and the measurement returned is that of
  the next sample (``immediate = False``);
* :class:`~stst.ideal_table.IdealTable` — a table that is at the commanded
  state at the sample it is commanded for (``immediate = True``).

A real-time link to a controller is a third, later.

Examples
--------
>>> from stst.control import TABLE1_GAINS, make_controller
>>> from stst.table import paper_table
>>> servo = ServoTransfer(paper_table(), make_controller(TABLE1_GAINS, 2048.0))
>>> measurement, valve = servo.command((0.001, 0.0, 0.0))
>>> round(valve, 3), servo.immediate
(0.2, False)
"""

from __future__ import annotations

from stst.errors import Described, ParameterError

__all__ = ["ServoTransfer", "transfer_system"]


class ServoTransfer:
    """A servo table and its controller as one transfer system (see the module docstring).

    Parameters
    ----------
    table : ShakingTable
        The plant.
    controller : PIDController or TVCController
        Its controller, at the table's rate (refused otherwise).

    Attributes
    ----------
    immediate : bool
        False: a command is held over its sample; the table reaches the next sample.

    Examples
    --------
    >>> from stst.control import TABLE1_GAINS, make_controller
    >>> from stst.table import paper_table
    >>> ServoTransfer(paper_table(), make_controller(TABLE1_GAINS, 1024.0))
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: controller.fs: expected the table's rate 2048 Hz, got 1024.0
    """

    immediate = False

    def __init__(self, table, controller):
        from stst.control import check_same_rate

        check_same_rate(table, controller)
        self.table = table
        self.controller = controller
        self.fs = table.fs

    @property
    def measurement(self):
        """The table's measurement at the current sample.

        Examples
        --------
        >>> from stst.control import TABLE1_GAINS, make_controller
        >>> from stst.table import paper_table
        >>> ServoTransfer(paper_table(), make_controller(TABLE1_GAINS, 2048.0)).measurement.displacement
        0.0
        """
        return self.table.measurement

    def reset(self) -> None:
        """Put the table at rest and clear the controller.

        Examples
        --------
        >>> from stst.control import TABLE1_GAINS, make_controller
        >>> from stst.table import paper_table
        >>> ServoTransfer(paper_table(), make_controller(TABLE1_GAINS, 2048.0)).reset()
        """
        self.table.reset()
        self.controller.reset()

    def command(self, target, reaction: float = 0.0):
        """Command ``target`` (d, v, a) over this sample; return the next sample's measurement and the valve drive.

        Parameters
        ----------
        target : sequence of 3 floats
            Commanded absolute displacement [m], velocity [m/s], acceleration [m/s²].
        reaction : float
            The specimen's force on the table over the sample [N].

        Returns
        -------
        measurement : TableMeasurement
        valve : float
            The controller's drive [V].

        Examples
        --------
        >>> from stst.control import TABLE1_GAINS, make_controller
        >>> from stst.table import paper_table
        >>> servo = ServoTransfer(paper_table(), make_controller(TABLE1_GAINS, 2048.0))
        >>> servo.command((0.001, 0.0, 0.0))[0].true_displacement > 0.0
        True
        """
        valve = self.controller.step(target, self.table.measurement)
        return self.table.step(valve, reaction), valve


def transfer_system(table, controller=None):
    """The transfer system of ``table``: the ideal table itself, or a :class:`ServoTransfer`.

    Parameters
    ----------
    table : IdealTable or ShakingTable
    controller : PIDController or TVCController, optional
        Required for a servo table.

    Returns
    -------
    IdealTable or ServoTransfer

    Examples
    --------
    >>> from stst.ideal_table import IdealTable
    >>> transfer_system(IdealTable(2048.0)).immediate
    True
    >>> from stst.table import paper_table
    >>> transfer_system(paper_table())
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: controller: expected a controller for a servo-hydraulic table, got nothing
    """
    from stst.ideal_table import IdealTable

    if isinstance(table, IdealTable):
        return table
    if controller is None:
        raise ParameterError("controller", "a controller for a servo-hydraulic table", None)
    if not hasattr(table, "step"):
        raise ParameterError("table", "an IdealTable or a ShakingTable", Described(type(table).__name__))
    return ServoTransfer(table, controller)
