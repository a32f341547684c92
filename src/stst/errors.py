"""Errors raised by :mod:`stst` and the checks that raise them.

Every check names the parameter, what was expected and what was given, so that
bad input is refused before a run starts instead of surfacing as a NaN or a
traceback from inside numpy.

Examples
--------
>>> from stst.errors import check_positive
>>> check_positive("dt", 0.01)
0.01
>>> check_positive("dt", -1.0)
Traceback (most recent call last):
...
stst.errors.ParameterError: dt: expected a finite number > 0, got -1.0
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = [
    "ParameterError",
    "StabilityError",
    "Described",
    "check_positive",
    "check_nonnegative",
    "check_finite_array",
    "check_choice",
    "check_range",
    "check_integer",
]


class ParameterError(ValueError):
    """A parameter has the wrong value, shape or type.

    The message reads ``"<name>: expected <what>, got <given>"``.

    Parameters
    ----------
    name : str
        Name of the parameter as the user wrote it.
    expected : str
        What a valid value looks like.
    given : object
        What was given (its ``repr`` is shown, shortened if long).

    Examples
    --------
    >>> err = ParameterError("units", "'g' or 'm/s2'", "ft")
    >>> str(err)
    "units: expected 'g' or 'm/s2', got 'ft'"
    """

    def __init__(self, name: str, expected: str, given: Any):
        self.name = name
        self.expected = expected
        self.given = given
        super().__init__(f"{name}: expected {expected}, got {_short(given)}")


class StabilityError(ParameterError):
    """A physically impossible or unstable setting (time step beyond the limit, unstable gains).

    Examples
    --------
    >>> issubclass(StabilityError, ValueError)
    True
    """


class Described(str):
    """A description of a given value, shown in messages without quotes.

    Examples
    --------
    >>> str(ParameterError("M", "a square matrix", Described("shape (2, 3)")))
    'M: expected a square matrix, got shape (2, 3)'
    """


def _short(value: Any, limit: int = 80) -> str:
    if value is None:  # nothing was given (a missing key or option), not Python's None
        return "nothing"
    if isinstance(value, Described):
        text = str(value)
    elif isinstance(value, np.ndarray):
        text = f"array of shape {value.shape}"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _as_float(name: str, value: Any, expected: str) -> float:
    if isinstance(value, bool):
        raise ParameterError(name, expected, value)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, expected, value) from None
    if not np.isfinite(number):
        raise ParameterError(name, expected, value)
    return number


def check_positive(name: str, value: Any) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : float
        Value to check.

    Returns
    -------
    float

    Examples
    --------
    >>> check_positive("mass", 2)
    2.0
    """
    expected = "a finite number > 0"
    number = _as_float(name, value, expected)
    if number <= 0:
        raise ParameterError(name, expected, value)
    return number


def check_nonnegative(name: str, value: Any) -> float:
    """Return ``value`` as a float if it is finite and >= 0, else raise.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : float
        Value to check.

    Returns
    -------
    float

    Examples
    --------
    >>> check_nonnegative("damping", 0)
    0.0
    """
    expected = "a finite number >= 0"
    number = _as_float(name, value, expected)
    if number < 0:
        raise ParameterError(name, expected, value)
    return number


def check_integer(name: str, value: Any, low: int) -> int:
    """Return ``value`` as an int if it is an integer (not a bool) >= ``low``, else raise.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : int
        Value to check.
    low : int
        Smallest value accepted.

    Returns
    -------
    int

    Examples
    --------
    >>> check_integer("substeps", 4, 1)
    4
    >>> check_integer("substeps", 1.5, 1)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: substeps: expected an integer >= 1, got 1.5
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ParameterError(name, f"an integer >= {low}", value)
    return int(value)


def check_range(
    name: str,
    value: Any,
    low: float,
    high: float,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` as a float if it lies in the given interval, else raise.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : float
        Value to check.
    low, high : float
        Interval bounds.
    low_open, high_open : bool
        Whether each bound is excluded.

    Returns
    -------
    float

    Examples
    --------
    >>> check_range("xi0", 0.1, 0.0, 1.0, low_open=True)
    0.1
    """
    left = "(" if low_open else "["
    right = ")" if high_open else "]"
    expected = f"a finite number in {left}{low:g}, {high:g}{right}"
    number = _as_float(name, value, expected)
    below = number <= low if low_open else number < low
    above = number >= high if high_open else number > high
    if below or above:
        raise ParameterError(name, expected, value)
    return number


def check_finite_array(
    name: str,
    value: Any,
    *,
    ndim: int | None = None,
    shape: tuple[int | None, ...] | None = None,
    min_size: int = 1,
) -> np.ndarray:
    """Return ``value`` as a float array if it is finite and has the expected shape.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : array_like
        Array to check.
    ndim : int, optional
        Required number of dimensions.
    shape : tuple of int or None, optional
        Required shape; ``None`` entries match any length.
    min_size : int, optional
        Minimum number of elements (default 1).

    Returns
    -------
    numpy.ndarray
        A float64 copy of ``value``.

    Examples
    --------
    >>> check_finite_array("masses", [1.0, 2.0], ndim=1)
    array([1., 2.])
    >>> check_finite_array("masses", [1.0, float("nan")], ndim=1)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: masses: expected finite values (no NaN or Inf), got NaN at index (1,)
    """
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, "an array of real numbers", value) from None
    if ndim is not None and array.ndim != ndim:
        given = Described(f"a {array.ndim}-D array of shape {array.shape}")
        raise ParameterError(name, f"a {ndim}-D array", given)
    if shape is not None:
        ok = len(shape) == array.ndim and all(
            s is None or s == a for s, a in zip(shape, array.shape, strict=True)
        )
        if not ok:
            wanted = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise ParameterError(name, f"an array of shape {wanted}", Described(f"shape {array.shape}"))
    if array.size < min_size:
        given = Described(f"{array.size} element(s)")
        raise ParameterError(name, f"at least {min_size} element(s)", given)
    bad = ~np.isfinite(array)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        kind = "NaN" if np.isnan(array[index]) else "Inf"
        given = Described(f"{kind} at index {index}")
        raise ParameterError(name, "finite values (no NaN or Inf)", given)
    return array


def check_choice(name: str, value: Any, choices: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : str
        Value to check.
    choices : iterable of str
        Allowed values.

    Returns
    -------
    str

    Examples
    --------
    >>> check_choice("units", "g", ("g", "m/s2"))
    'g'
    """
    options = tuple(choices)
    if value not in options:
        raise ParameterError(name, "one of " + ", ".join(repr(c) for c in options), value)
    return value
