"""The specimen interface, its composition and the simplest specimens.

A specimen is the experimental substructure carried by the shaking table. At
each controller sample the loop hands it the table's **absolute** displacement
``d`` [m], velocity ``v`` [m/s] and acceleration ``a`` [m/s²] and receives the
base shear [N]: the horizontal force the table exerts *on* the specimen,
positive along +x. A rigid mass ``m`` therefore returns ``m·a``; the same number
is the force the specimen exerts back on the numerical substructure.

Stepping contract
-----------------
``reset(dt)`` validates the sample period, precomputes whatever the model needs
(for linear models the exact first-order-hold transition matrices) and puts the
specimen at rest relative to the table. The first ``step`` after ``reset`` is at
``t_0`` and only evaluates the force; every later call advances the state from
``t_{k-1}`` to ``t_k`` assuming the table acceleration varies linearly between
the two samples (first-order hold) and returns the force at ``t_k``.

Composition
-----------
:class:`Replicated` stands for ``n`` *physical* identical units on the table
(force and mass times ``n``); :class:`Scaled` multiplies the force only, as the
paper multiplies the measured shear of 4 tanks by 6 to stand for 24 (the table
still carries 4). :class:`Assembly` sums different specimens on one table.

Examples
--------
>>> from stst.specimens import RigidMass, Replicated, Scaled
>>> s = Scaled(Replicated(RigidMass(2.0), 4), 6)
>>> s.reset(1 / 2048)
>>> s.step(0.0, 0.0, 1.5)
72.0
>>> s.mass
8.0
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable, Sequence

import numpy as np

from stst.discretise import foh_matrices  # re-exported: the FOH lives in stst.discretise
from stst.errors import Described, ParameterError, check_finite_array, check_positive
from stst.forms import UnitForm

__all__ = [
    "ModelValidityWarning",
    "Specimen",
    "RigidMass",
    "CallableSpecimen",
    "Replicated",
    "Scaled",
    "Assembly",
    "foh_matrices",
    "run_specimen",
    "check_specimen",
]


class ModelValidityWarning(UserWarning):
    """A specimen model is used outside the range its equations are valid for.

    Examples
    --------
    >>> issubclass(ModelValidityWarning, UserWarning)
    True
    """


class Specimen(abc.ABC):
    """Base class of every specimen: explicit state, ``reset(dt)`` and ``step(d, v, a)``.

    Subclasses implement :meth:`step` and the :attr:`mass` property and extend
    :meth:`reset` (calling ``super().reset(dt)`` first).

    Examples
    --------
    >>> from stst.specimens import RigidMass
    >>> m = RigidMass(3.0)
    >>> m.reset(0.01)
    >>> m.dt
    0.01
    """

    _dt: float | None = None

    @property
    @abc.abstractmethod
    def mass(self) -> float:
        """Total mass carried by the table [kg]."""

    @property
    def dt(self) -> float:
        """Sample period set by the last :meth:`reset` [s]."""
        if self._dt is None:
            raise RuntimeError(f"{type(self).__name__}: call reset(dt) before stepping")
        return self._dt

    def reset(self, dt: float) -> None:
        """Set the sample period ``dt`` [s], validate it and put the specimen at rest.

        Parameters
        ----------
        dt : float
            Controller sample period [s], > 0.
        """
        self._dt = check_positive("dt", dt)

    @abc.abstractmethod
    def step(self, d: float, v: float, a: float) -> float:
        """Advance to the next sample and return the base shear there [N].

        Parameters
        ----------
        d, v, a : float
            Absolute table displacement [m], velocity [m/s] and acceleration [m/s²].

        Returns
        -------
        float
            Force of the table on the specimen, positive along +x [N].
        """


class RigidMass(Specimen):
    """A rigid mass fixed to the table: ``F = m·a``.

    Parameters
    ----------
    mass : float
        Mass [kg], > 0.

    Examples
    --------
    >>> m = RigidMass(2.0)
    >>> m.reset(0.001)
    >>> m.step(0.0, 0.0, 3.0)
    6.0
    """

    def __init__(self, mass: float):
        self._mass = check_positive("mass", mass)

    @property
    def mass(self) -> float:
        """Mass [kg]."""
        return self._mass

    def step(self, d: float, v: float, a: float) -> float:
        """Return ``m·a`` [N] (see :meth:`Specimen.step`)."""
        return self._mass * a

    def specimen_form(self, dt: float) -> UnitForm:
        """No state, F = m a (:class:`~stst.forms.UnitForm`).

        Examples
        --------
        >>> RigidMass(2.0).specimen_form(0.01).direct
        (0.0, 0.0, 2.0)
        """
        return UnitForm(direct=(0.0, 0.0, self._mass))


class CallableSpecimen(Specimen):
    """A user-defined specimen from a Python callable ``force(t, d, v, a) -> float``.

    The callable must be stateless or keep its own state; ``t = k·dt`` is the time
    of the sample since the last :meth:`reset`.

    Parameters
    ----------
    force : callable
        ``force(t, d, v, a)`` returning the base shear [N].
    mass : float
        Mass carried by the table [kg], > 0.

    Examples
    --------
    >>> s = CallableSpecimen(lambda t, d, v, a: 2.0 * a + 100.0 * d, mass=2.0)
    >>> s.reset(0.5)
    >>> s.step(0.01, 0.0, 1.0), s.step(0.0, 0.0, 0.0)
    (3.0, 0.0)
    """

    not_compiled_because = "a Python callable"

    def __init__(self, force: Callable[[float, float, float, float], float], *, mass: float):
        if not callable(force):
            raise ParameterError("force", "a callable force(t, d, v, a)", force)
        self._force = force
        self._mass = check_positive("mass", mass)
        self._k = 0

    @property
    def mass(self) -> float:
        """Mass carried by the table [kg]."""
        return self._mass

    def reset(self, dt: float) -> None:
        """Set ``dt`` and restart the sample counter (see :meth:`Specimen.reset`)."""
        super().reset(dt)
        self._k = 0

    def step(self, d: float, v: float, a: float) -> float:
        """Call the user's function at ``t = k·dt`` (see :meth:`Specimen.step`)."""
        t = self._k * self.dt
        self._k += 1
        force = float(self._force(t, d, v, a))
        if not math.isfinite(force):
            raise ParameterError("force", "a callable returning a finite number", force)
        return force


def check_specimen(name: str, specimen: object) -> Specimen:
    """Refuse anything but a :class:`Specimen`.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    specimen : object

    Returns
    -------
    Specimen
        ``specimen`` itself.

    Raises
    ------
    ParameterError
        Naming ``name`` and the type given.

    Examples
    --------
    >>> m = RigidMass(3.0)
    >>> check_specimen("unit", m) is m
    True
    >>> check_specimen("unit", 3.0)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: unit: expected a Specimen, got float
    """
    if not isinstance(specimen, Specimen):
        raise ParameterError(name, "a Specimen", Described(type(specimen).__name__))
    return specimen


class Replicated(Specimen):
    """``n`` identical physical units on the table, all under the same motion.

    One instance is stepped; force and mass are multiplied by ``n``.

    Parameters
    ----------
    specimen : Specimen
        One unit.
    n : int
        Number of units, >= 1.

    Examples
    --------
    >>> r = Replicated(RigidMass(2.16), 4)
    >>> round(r.mass, 2)
    8.64
    """

    def __init__(self, specimen: Specimen, n: int):
        self.specimen = check_specimen("specimen", specimen)
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ParameterError("n", "an integer >= 1", n)
        self.n = int(n)

    @property
    def mass(self) -> float:
        """``n`` times the unit's mass [kg]."""
        return self.n * self.specimen.mass

    def reset(self, dt: float) -> None:
        """Reset the unit (see :meth:`Specimen.reset`)."""
        super().reset(dt)
        self.specimen.reset(dt)

    def step(self, d: float, v: float, a: float) -> float:
        """``n`` times the unit's force (see :meth:`Specimen.step`)."""
        return self.n * self.specimen.step(d, v, a)


class Scaled(Specimen):
    """Multiply a specimen's force by a numerical factor; the carried mass is unchanged.

    This is the paper's ``× 6``: the shear of the 4 tanks on the table stands for
    the prototype's 24 tanks.

    Parameters
    ----------
    specimen : Specimen
        The specimen on the table.
    factor : float
        Force factor, > 0.

    Examples
    --------
    >>> s = Scaled(RigidMass(1.0), 6)
    >>> s.reset(0.01)
    >>> s.step(0.0, 0.0, 2.0), s.mass
    (12.0, 1.0)
    """

    def __init__(self, specimen: Specimen, factor: float):
        self.specimen = check_specimen("specimen", specimen)
        self.factor = check_positive("factor", factor)

    @property
    def mass(self) -> float:
        """Mass physically carried by the table [kg] (not scaled)."""
        return self.specimen.mass

    def reset(self, dt: float) -> None:
        """Reset the inner specimen (see :meth:`Specimen.reset`)."""
        super().reset(dt)
        self.specimen.reset(dt)

    def step(self, d: float, v: float, a: float) -> float:
        """``factor`` times the inner force (see :meth:`Specimen.step`)."""
        return self.factor * self.specimen.step(d, v, a)


class Assembly(Specimen):
    """Several different specimens on the same table; forces and masses add.

    Parameters
    ----------
    specimens : sequence of Specimen
        At least one.

    Examples
    --------
    >>> s = Assembly([RigidMass(1.0), RigidMass(2.0)])
    >>> s.reset(0.01)
    >>> s.step(0.0, 0.0, 1.0), s.mass
    (3.0, 3.0)
    """

    def __init__(self, specimens: Sequence[Specimen]):
        parts = list(specimens)
        if not parts:
            raise ParameterError("specimens", "at least one Specimen", Described("an empty sequence"))
        self.specimens = [check_specimen(f"specimens[{i}]", s) for i, s in enumerate(parts)]

    @property
    def mass(self) -> float:
        """Sum of the parts' masses [kg]."""
        return sum(s.mass for s in self.specimens)

    def reset(self, dt: float) -> None:
        """Reset every part (see :meth:`Specimen.reset`)."""
        super().reset(dt)
        for s in self.specimens:
            s.reset(dt)

    def step(self, d: float, v: float, a: float) -> float:
        """Sum of the parts' forces (see :meth:`Specimen.step`)."""
        return sum(s.step(d, v, a) for s in self.specimens)


def run_specimen(
    specimen: Specimen,
    dt: float,
    displacement: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
) -> np.ndarray:
    """Reset ``specimen`` and step it through whole table histories.

    Parameters
    ----------
    specimen : Specimen
        The specimen.
    dt : float
        Sample period [s].
    displacement, velocity, acceleration : array_like, shape (n,)
        Absolute table motion at ``t_k = k·dt`` [m, m/s, m/s²].

    Returns
    -------
    numpy.ndarray, shape (n,)
        Base shear at each sample [N].

    Examples
    --------
    >>> run_specimen(RigidMass(2.0), 0.1, [0, 0], [0, 0], [1.0, -1.0])
    array([ 2., -2.])
    """
    check_specimen("specimen", specimen)
    d = check_finite_array("displacement", displacement, ndim=1)
    v = check_finite_array("velocity", velocity, shape=d.shape)
    a = check_finite_array("acceleration", acceleration, shape=d.shape)
    specimen.reset(dt)
    return np.array(
        [specimen.step(dk, vk, ak) for dk, vk, ak in zip(d.tolist(), v.tolist(), a.tolist(), strict=True)]
    )
