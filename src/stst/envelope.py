"""The table's operating envelope and the interlock that enforces it.

A servo-hydraulic table has a stroke, a velocity (oil flow), an acceleration
(force) and a valve-drive range it may not leave, and a payload it may carry.
A controller watches the measured feedback and the valve drive every sample;
when one leaves the envelope it *trips*: the test's command stream is cut and
the table is brought to rest along a ramp, never by a jump in the command.

This module is the envelope alone, free of any table or loop, so that the
offline loops (:class:`~stst.hybrid.HybridTest`,
:func:`~stst.reference.shaking_table_test`, :func:`~stst.tracking.track`) and a
real-time controller use the very same check and ramp:

* :class:`TableLimits` — the envelope (each limit optional) and the ramp;
* :meth:`TableLimits.check` — the first limit a sample violates, as a :class:`Trip`;
* :meth:`TableLimits.check_commands` — an integration step's commands, refused
  before any of them is given when one leaves the envelope or jumps from the
  last command given (:data:`COMMAND_CHECKS`);
* :func:`ramp_to_rest` — the command (d, v, a) from the last command to rest;
* :func:`run_status` — how a run ended, as every loop records it.

The ramp, from the last command (d_c, v_c) at the trip:

1. *stop*: the velocity, first clipped to the velocity limit, falls to zero at
   the constant ramp deceleration a_r (displacement and velocity continuous);
2. *return*: if the stopping point lies beyond the stroke, a rest-to-rest
   minimum-jerk move (10s³ − 15s⁴ + 6s⁵) back to the stroke limit, no faster than
   the velocity limit and no harder than a_r;
3. *settle*: the command holds still for ``settle_s`` while the table comes to rest.

So between two samples the commanded displacement never moves by more than
one sample's travel at the velocity limit.

The command path, before any sample of an integration step is given
(:meth:`TableLimits.check_commands`): the step's n commands (d_k, v_k, a_k),
what the controller would be given, and its n targets, the path it asks for,
from the last target of the step before (the table's state at the start):

* *out of range* (``'target_out_of_range'``): a command's |d_k|, |v_k| or |a_k|
  beyond the stroke, velocity or acceleration limit;
* *discontinuous* (``'target_discontinuous'``): the target displacement moves
  faster than the velocity limit between two samples, |d_k − d_(k−1)|·fs > v_max,
  or the target velocity changes faster than the acceleration limit allows
  within one integration step, |v_k − v_(k−1)| > a_max·Δt (a step's explicit
  acceleration is its average over Δt: the displacement-only ``'linear'``
  profile changes its velocity at the knots by a·Δt, which is legitimate; an
  instantaneous change of more than a_max·Δt is not).

Such a step is never commanded: the interlock trips and the ramp to rest starts
from the last command given, which passed the same check. A TARGET that puts
the table 0.2 m away at once is refused on its first sample (0.2 m·fs ≫ v_max).

Examples
--------
>>> limits = TableLimits(stroke_m=0.25, velocity_m_s=0.6)
>>> limits.check(0.10, 0.2, 1.0, 2.0) is None
True
>>> trip = limits.check(0.26, 0.2, 1.0, 2.0)
>>> trip.limit, trip.value, trip.limit_value
('stroke', 0.26, 0.25)
>>> d, v, a = ramp_to_rest(0.20, 0.5, limits, fs=1000.0)
>>> float(d.max()), float(d[-1]), float(v[-1])   # stops 0.5²/(2·2) m on, then back inside
(0.2625, 0.25, 0.0)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from stst.errors import ParameterError, check_nonnegative, check_positive

__all__ = [
    "TableLimits",
    "Trip",
    "ramp_to_rest",
    "run_status",
    "padded_rows",
    "LIMIT_NAMES",
    "LIMIT_UNITS",
    "COMMAND_CHECKS",
    "PAPER_TABLE_LIMITS",
]

LIMIT_NAMES = ("stroke", "velocity", "acceleration", "valve")
"""The quantities the interlock watches, in the order it checks them."""

LIMIT_UNITS = {"stroke": "m", "velocity": "m/s", "acceleration": "m/s^2", "valve": "V"}
"""The unit of each watched quantity (and of its limit)."""

COMMAND_CHECKS = ("target_out_of_range", "target_discontinuous")
"""The trips of a step's commands refused before any is given (:meth:`TableLimits.check_commands`)."""

_COMMANDED = ("displacement", "velocity", "acceleration")


def _distinct(value: float, limit: float) -> tuple[str, str]:
    """``value`` and ``limit`` to 4 significant digits, or more until |value| and limit read apart (10.0004 V > 10 V)."""
    for digits in range(4, 17):
        if f"{abs(value):.{digits}g}" != f"{limit:.{digits}g}" or abs(value) == limit:
            break
    return f"{value:.{digits}g}", f"{limit:.{digits}g}"


@dataclass(frozen=True)
class Trip:
    """The interlock's record of the first sample that left the envelope.

    Attributes
    ----------
    limit : str
        Which limit: one of :data:`LIMIT_NAMES` (a measured sample), or of
        :data:`COMMAND_CHECKS` (a step's commands, refused before they were given).
    value : float
        The offending value (measured displacement [m], velocity [m/s],
        acceleration [m/s²] or valve drive [V]; for a command check, the
        command's value, or for a discontinuity the rate at which it jumped:
        m/s for the displacement, m/s² for the velocity).
    limit_value : float
        The limit it exceeded, same unit.
    unit : str
        The unit of both.
    time_s : float or None
        When it happened [s] (set by the loop that watched it).
    quantity : str or None
        For a command check, the command that failed it: ``'displacement'``,
        ``'velocity'`` or ``'acceleration'``.

    Examples
    --------
    >>> Trip("valve", -12.5, 10.0, "V", 3.5).describe()
    'aborted at t = 3.500 s: valve limit (|-12.5| V > 10 V)'
    >>> Trip("target_discontinuous", 409.6, 0.6, "m/s", 0.0, "displacement").describe()
    'aborted at t = 0.000 s: target discontinuous: the command displacement moves at |409.6| m/s > 0.6 m/s between two samples, never commanded'
    """

    limit: str
    value: float
    limit_value: float
    unit: str
    time_s: float | None = None
    quantity: str | None = None

    def at(self, time_s: float) -> Trip:
        """The same trip, stamped with its time [s].

        Examples
        --------
        >>> Trip("stroke", 0.3, 0.25, "m").at(1.25).time_s
        1.25
        """
        return Trip(self.limit, self.value, self.limit_value, self.unit, float(time_s), self.quantity)

    def describe(self, values: bool = True) -> str:
        """One line for consoles, reports and figure titles.

        Parameters
        ----------
        values : bool
            Add the value and the limit it exceeded.

        Examples
        --------
        >>> Trip("stroke", 0.3, 0.25, "m", 12.0).describe()
        'aborted at t = 12.000 s: stroke limit (|0.3| m > 0.25 m)'
        >>> Trip("stroke", 0.3, 0.25, "m", 12.0).describe(values=False)
        'aborted at t = 12.000 s: stroke limit'
        """
        when = "" if self.time_s is None else f" at t = {self.time_s:.3f} s"
        value, limit = _distinct(self.value, self.limit_value)
        bound = f"|{value}| {self.unit} > {limit} {self.unit}"
        if self.limit == "target_out_of_range":
            text = f"aborted{when}: target out of range"
            if values:
                text += f": command {self.quantity} {bound}, never commanded"
            return text
        if self.limit == "target_discontinuous":
            text = f"aborted{when}: target discontinuous"
            if values:
                how = (
                    "between two samples"
                    if self.quantity == "displacement"
                    else "within one integration step"
                )
                text += f": the command {self.quantity} moves at {bound} {how}, never commanded"
            return text
        text = f"aborted{when}: {self.limit} limit"
        if values:
            text += f" ({bound})"
        return text

    def to_dict(self) -> dict:
        """As a JSON-ready dict (keys ``limit``, ``value``, ``limit_value``, ``unit``, ``time_s``).

        Examples
        --------
        >>> Trip("stroke", 0.3, 0.25, "m", 1.0).to_dict()["limit"]
        'stroke'
        """
        return asdict(self)


def _optional(name: str, value: float | None) -> float | None:
    return None if value is None else check_positive(name, value)


@dataclass(frozen=True)
class TableLimits:
    """The operating envelope of a table and how its interlock brings it to rest.

    Every limit is optional (None: not watched). Displacement, velocity and
    acceleration are the table's measured absolute motion; the valve limit is
    on the controller's drive to the servo-valve.

    Parameters
    ----------
    stroke_m : float or None
        Displacement limit ±x_max [m].
    velocity_m_s : float or None
        Velocity limit ±v_max [m/s]; also the ramp's speed limit.
    acceleration_m_s2 : float or None
        Acceleration limit ±a_max [m/s²].
    valve_v : float or None
        Valve-drive limit ±u_max [V].
    payload_kg : float or None
        The heaviest specimen the table may carry [kg] (checked before a run).
    ramp_deceleration_m_s2 : float
        Deceleration a_r of the ramp to rest [m/s²], > 0; at most the
        acceleration limit.
    settle_s : float
        How long the command holds still at the end of the ramp [s], ≥ 0.

    Examples
    --------
    >>> TableLimits(stroke_m=0.25).to_dict()["stroke_m"]
    0.25
    >>> TableLimits(acceleration_m_s2=1.0, ramp_deceleration_m_s2=2.0)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: ramp_deceleration_m_s2: expected at most the acceleration limit 1 m/s^2, got 2.0
    """

    stroke_m: float | None = None
    velocity_m_s: float | None = None
    acceleration_m_s2: float | None = None
    valve_v: float | None = None
    payload_kg: float | None = None
    ramp_deceleration_m_s2: float = 2.0
    settle_s: float = 0.25

    def __post_init__(self) -> None:
        for name in ("stroke_m", "velocity_m_s", "acceleration_m_s2", "valve_v", "payload_kg"):
            object.__setattr__(self, name, _optional(name, getattr(self, name)))
        ramp = check_positive("ramp_deceleration_m_s2", self.ramp_deceleration_m_s2)
        if self.acceleration_m_s2 is not None and ramp > self.acceleration_m_s2:
            raise ParameterError(
                "ramp_deceleration_m_s2",
                f"at most the acceleration limit {self.acceleration_m_s2:g} m/s^2",
                self.ramp_deceleration_m_s2,
            )
        object.__setattr__(self, "ramp_deceleration_m_s2", ramp)
        object.__setattr__(self, "settle_s", check_nonnegative("settle_s", self.settle_s))
        bounds = tuple(
            (index, name, bound, LIMIT_UNITS[name])
            for index, (name, bound) in enumerate(
                zip(
                    LIMIT_NAMES,
                    (self.stroke_m, self.velocity_m_s, self.acceleration_m_s2, self.valve_v),
                    strict=True,
                )
            )
            if bound is not None
        )
        object.__setattr__(self, "_bounds", bounds)

    @property
    def watched(self) -> bool:
        """True when at least one of stroke, velocity, acceleration or valve is limited.

        Examples
        --------
        >>> TableLimits(payload_kg=100.0).watched
        False
        """
        return bool(self._bounds)

    def check(self, d: float, v: float, a: float, u: float) -> Trip | None:
        """The first limit that (d, v, a, u) exceeds, or None inside the envelope.

        Parameters
        ----------
        d, v, a : float
            Measured table displacement [m], velocity [m/s], acceleration [m/s²].
        u : float
            Valve drive [V].

        Returns
        -------
        Trip or None
            Without its time (the caller stamps it with :meth:`Trip.at`). A NaN
            value trips the first watched limit.

        Examples
        --------
        >>> TableLimits(valve_v=10.0).check(0.0, 0.0, 0.0, -10.5).limit
        'valve'
        """
        values = (d, v, a, u)
        for index, name, bound, unit in self._bounds:
            if not abs(values[index]) <= bound:  # NaN trips too
                return Trip(name, float(values[index]), bound, unit)
        return None

    def check_commands(self, previous, targets, commands, fs: float, dt: float) -> Trip | None:
        """The first of an integration step's samples the table must not be given, or None.

        See the module docstring. Each command (d, v, a), what the controller
        would be given, is checked against the stroke, velocity and
        acceleration limits; each target, the path the step asks the table to
        follow, against the target before it (``previous`` for the first) for
        a jump in displacement faster than the velocity limit, or in velocity
        faster than the acceleration limit over one integration step. (The
        commands differ from the targets by a lead, whose extrapolation turns
        the explicit acceleration's steps at the knots into velocity steps of
        Δa·lead: a property of the compensation, not of the TARGET.) A NaN
        fails every check, against an unwatched limit too.

        Parameters
        ----------
        previous : sequence of 3 floats
            The step's first target's predecessor: the last target of the
            step before (d, v, a) [m, m/s, m/s²], or the table's state at the start.
        targets, commands : sequences of sequences of 3 floats
            The step's targets and commands, in the order of their samples.
        fs : float
            Controller rate [Hz].
        dt : float
            Integration step Δt [s].

        Returns
        -------
        Trip or None
            ``'target_out_of_range'`` or ``'target_discontinuous'``
            (:data:`COMMAND_CHECKS`), without its time.

        Examples
        --------
        >>> limits = TableLimits(stroke_m=0.25, velocity_m_s=0.6, acceleration_m_s2=15.0)
        >>> jump = [(0.2, 0.0, 0.0)]
        >>> limits.check_commands((0.0, 0.0, 0.0), jump, jump, 2048.0, 1 / 256).describe()
        'aborted: target discontinuous: the command displacement moves at |409.6| m/s > 0.6 m/s between two samples, never commanded'
        >>> smooth = [(1e-5, 0.02, 0.1), (2e-5, 0.02, 0.1)]
        >>> limits.check_commands((0.0, 0.0, 0.0), smooth, smooth, 2048.0, 1 / 256) is None
        True
        >>> limits.check_commands((0.0, 0.0, 0.0), smooth, [(0.3, 0.0, 0.0)] * 2, 2048.0, 1 / 256).limit
        'target_out_of_range'
        """
        bounds = tuple(
            math.inf if b is None else b for b in (self.stroke_m, self.velocity_m_s, self.acceleration_m_s2)
        )
        vmax, amax = bounds[1], bounds[2]
        d_prev, v_prev = float(previous[0]), float(previous[1])
        for target, command in zip(targets, commands, strict=True):
            for q, bound in enumerate(bounds):
                value = float(command[q])
                if not abs(value) <= bound:  # NaN too, against an unwatched (infinite) bound as well
                    unit = LIMIT_UNITS[LIMIT_NAMES[q]]
                    return Trip("target_out_of_range", value, bound, unit, None, _COMMANDED[q])
            d, v = float(target[0]), float(target[1])
            if not abs(d - d_prev) * fs <= vmax:
                return Trip("target_discontinuous", (d - d_prev) * fs, vmax, "m/s", None, "displacement")
            if not abs(v - v_prev) <= amax * dt:
                return Trip("target_discontinuous", (v - v_prev) / dt, amax, "m/s^2", None, "velocity")
            d_prev, v_prev = d, v
        return None

    def to_dict(self) -> dict:
        """As a JSON-ready dict (None for a limit that is not watched).

        Examples
        --------
        >>> sorted(TableLimits().to_dict())[:3]
        ['acceleration_m_s2', 'payload_kg', 'ramp_deceleration_m_s2']
        """
        return {
            "stroke_m": self.stroke_m,
            "velocity_m_s": self.velocity_m_s,
            "acceleration_m_s2": self.acceleration_m_s2,
            "valve_v": self.valve_v,
            "payload_kg": self.payload_kg,
            "ramp_deceleration_m_s2": self.ramp_deceleration_m_s2,
            "settle_s": self.settle_s,
        }


def ramp_to_rest(
    d0: float, v0: float, limits: TableLimits, fs: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The interlock's command from the last command (``d0``, ``v0``) to rest, sampled at ``fs``.

    Samples at t = 1/fs, 2/fs, … after the last command (see the module
    docstring for the three phases).

    Parameters
    ----------
    d0 : float
        Last commanded displacement [m].
    v0 : float
        Last commanded velocity [m/s] (clipped to the velocity limit).
    limits : TableLimits
        The envelope: velocity limit, stroke, ramp deceleration, settling time.
    fs : float
        Controller rate [Hz].

    Returns
    -------
    d, v, a : numpy.ndarray
        Commanded displacement [m], velocity [m/s], acceleration [m/s²]; the
        last sample is at rest inside the stroke.

    Examples
    --------
    >>> limits = TableLimits(stroke_m=0.25, velocity_m_s=0.6, settle_s=0.0)
    >>> d, v, a = ramp_to_rest(0.24, 0.6, limits, fs=2048.0)   # would stop at 0.33 m
    >>> float(d[-1]), float(v[-1]), bool(np.max(np.abs(np.diff(d))) <= 0.6 / 2048)
    (0.25, 0.0, True)
    """
    if not isinstance(limits, TableLimits):
        raise ParameterError("limits", "a TableLimits", limits)
    fs = check_positive("fs", fs)
    for name, value in (("d0", d0), ("v0", v0)):
        if not math.isfinite(value):
            raise ParameterError(name, "a finite number", value)
    ar = limits.ramp_deceleration_m_s2
    vmax = limits.velocity_m_s
    v0 = float(np.clip(v0, -vmax, vmax)) if vmax is not None else float(v0)
    sign = math.copysign(1.0, v0)
    t_stop = abs(v0) / ar
    d_stop = d0 + sign * v0 * v0 / (2.0 * ar)
    goal = d_stop if limits.stroke_m is None else float(np.clip(d_stop, -limits.stroke_m, limits.stroke_m))
    move = goal - d_stop
    t_move = 0.0
    if move != 0.0:
        # minimum-jerk peaks: velocity 15/8·Δ/T, acceleration 10/√3·Δ/T²
        t_move = math.sqrt(10.0 / math.sqrt(3.0) * abs(move) / ar)
        if vmax is not None:
            t_move = max(t_move, 15.0 / 8.0 * abs(move) / vmax)
    total = t_stop + t_move + limits.settle_s
    t = np.arange(1, max(1, math.ceil(total * fs - 1e-9)) + 1) / fs
    d = np.full(t.size, goal)
    v = np.zeros(t.size)
    a = np.zeros(t.size)
    stop = t <= t_stop
    ts = t[stop]
    d[stop] = d0 + v0 * ts - 0.5 * sign * ar * ts**2
    v[stop] = v0 - sign * ar * ts
    a[stop] = -sign * ar
    moving = (t > t_stop) & (t < t_stop + t_move)
    if moving.any():
        s = (t[moving] - t_stop) / t_move
        d[moving] = d_stop + move * (10 * s**3 - 15 * s**4 + 6 * s**5)
        v[moving] = move / t_move * (30 * s**2 - 60 * s**3 + 30 * s**4)
        a[moving] = move / t_move**2 * (60 * s - 180 * s**2 + 120 * s**3)
    return d, v, a


def run_status(status: str, trip: Trip | None, table_displacement: np.ndarray) -> dict:
    """The physical outcome of a run, as every loop records it in ``Result.summary``.

    Parameters
    ----------
    status : {'ok', 'aborted', 'diverged'}
        How the run ended.
    trip : Trip or None
        The interlock's trip of an aborted run.
    table_displacement : numpy.ndarray
        The table's true displacement over the whole run, ramp included [m].

    Returns
    -------
    dict
        ``status``, ``abort`` (the trip as a dict, or None) and
        ``peak_table_displacement_m`` (the finite peak; None if there is none).

    Examples
    --------
    >>> run_status("ok", None, np.array([0.0, -0.02, 0.01]))
    {'status': 'ok', 'abort': None, 'peak_table_displacement_m': 0.02}
    """
    finite = np.abs(table_displacement[np.isfinite(table_displacement)])
    return {
        "status": status,
        "abort": None if trip is None else trip.to_dict(),
        "peak_table_displacement_m": float(finite.max()) if finite.size else None,
    }


def padded_rows(x: np.ndarray, size: int) -> np.ndarray:
    """``x`` cut or padded with zero rows to ``size`` rows (the loops' records, extended for a ramp).

    Examples
    --------
    >>> padded_rows(np.ones((2, 3)), 3).tolist()
    [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]
    """
    return np.pad(x[:size], [(0, max(0, size - x.shape[0]))] + [(0, 0)] * (x.ndim - 1))


PAPER_TABLE_LIMITS = TableLimits(
    stroke_m=0.25,
    velocity_m_s=0.6,
    acceleration_m_s2=15.0,
    valve_v=10.0,
    payload_kg=10000.0,
    ramp_deceleration_m_s2=2.0,
    settle_s=0.25,
)
"""The envelope assumed for the paper's 3×4 m table (Harbin); the paper gives none.

Values typical of mid-size servo-hydraulic tables, stated as assumptions: stroke
±250 mm, velocity ±0.6 m/s, acceleration ±15 m/s² (about 1.5 g), valve drive
±10 V (the usual full-scale servo-valve command), payload 10 t. The interlock
ramps to rest at 2 m/s² and holds 0.25 s. The paper's tests stay far inside:
the STT of Table 4 needs about ±3 cm, ±0.1 m/s and ±1 m/s²."""
