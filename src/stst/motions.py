"""Ground motions: record readers, scaling, resampling, integration to velocity and displacement.

A :class:`GroundMotion` is a uniformly sampled ground acceleration in m/s²
(sample k at t = k·dt, the first at t = 0). Readers take PEER NGA ``.AT2``
files (both header layouts: the PEER NGA one and the older four-line one with
``NPTS=..., DT=...`` on line 4) and one- or two-column text; units are always
explicit (``'g'`` = standard gravity 9.80665 m/s², or ``'m/s2'``).

Between samples the acceleration is taken as linear (first-order hold); velocity
and displacement are the exact integrals of that interpolant. The shaking table
must follow *absolute* motion, so the ground displacement matters: the
documented baseline correction (:func:`integrate`) subtracts a low-order
polynomial from the acceleration such that the ground starts at rest
(d = v = 0 at t = 0, automatically, since integration starts there), ends at
rest (d = v = 0 at the last sample, exactly) and its displacement drift is
removed in the least-squares sense.

Examples
--------
>>> m = sine_motion(amplitude=1.0, frequency=2.0, duration=2.0, dt=0.005)
>>> m.npts, round(m.pga, 3)
(401, 1.0)
>>> kin = integrate(m)
>>> float(kin.displacement[-1]), float(kin.velocity[-1])
(0.0, 0.0)
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import scipy.signal

from stst.errors import (
    Described,
    ParameterError,
    check_choice,
    check_finite_array,
    check_nonnegative,
    check_positive,
)

__all__ = [
    "G0",
    "UNITS",
    "GroundMotion",
    "GroundKinematics",
    "read_at2",
    "read_text",
    "load_motion",
    "integrate",
    "sine_motion",
    "sine_sweep_motion",
    "synthetic_motion",
    "motion_summary",
]

G0 = 9.80665
"""Standard gravity [m/s²] used for the unit ``'g'``."""

UNITS = {"g": G0, "m/s2": 1.0}
"""Acceleration units accepted by the readers and their factor to m/s²."""

BASELINES = ("polynomial", "none")
RESAMPLING = ("linear", "polyphase")


def _units_factor(units: str) -> float:
    check_choice("units", units, UNITS)
    return UNITS[units]


@dataclass(frozen=True)
class GroundMotion:
    """A ground acceleration record sampled at a uniform interval.

    Parameters
    ----------
    acceleration : array_like, shape (N,)
        Ground acceleration [m/s²], N ≥ 2, finite.
    dt : float
        Sample interval [s].
    name : str, optional
        Label used in tables and plots.
    source : str, optional
        File the record came from, or a description (``'synthetic, seed 1'``).

    Examples
    --------
    >>> m = GroundMotion([0.0, 1.0, -2.0, 0.0], dt=0.01, name="toy")
    >>> m.npts, m.duration, m.pga
    (4, 0.03, 2.0)
    >>> GroundMotion([0.0, float("inf")], dt=0.01)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: acceleration: expected finite values (no NaN or Inf), got Inf at index (1,)
    """

    acceleration: np.ndarray
    dt: float
    name: str = "motion"
    source: str = field(default="")

    def __post_init__(self) -> None:
        acc = check_finite_array("acceleration", self.acceleration, ndim=1, min_size=2)
        acc.setflags(write=False)
        object.__setattr__(self, "acceleration", acc)
        object.__setattr__(self, "dt", check_positive("dt", self.dt))

    @property
    def npts(self) -> int:
        """Number of samples."""
        return self.acceleration.size

    @property
    def duration(self) -> float:
        """(N − 1)·dt [s]."""
        return round((self.npts - 1) * self.dt, 12)

    @property
    def time(self) -> np.ndarray:
        """Sample times k·dt [s]."""
        return np.arange(self.npts) * self.dt

    @property
    def pga(self) -> float:
        """Peak ground acceleration max|a| [m/s²]."""
        return float(np.max(np.abs(self.acceleration)))

    def scaled_to_pga(self, pga: float) -> GroundMotion:
        """Return the record scaled so that its PGA is ``pga`` [m/s²].

        Examples
        --------
        >>> GroundMotion([0.0, 2.0, -4.0], dt=0.1).scaled_to_pga(1.0).acceleration.tolist()
        [0.0, 0.5, -1.0]
        """
        pga = check_positive("pga", pga)
        if self.pga == 0:
            raise ParameterError(
                "acceleration", "a record with a non-zero peak to scale", Described("all zeros")
            )
        return replace(self, acceleration=self.acceleration * (pga / self.pga))

    def resampled(self, dt: float, method: str = "linear") -> GroundMotion:
        """Return the record at a new sample interval ``dt`` [s] over the same duration.

        Parameters
        ----------
        dt : float
            New interval [s].
        method : {'linear', 'polyphase'}
            ``'linear'`` evaluates the piecewise-linear interpolant (consistent
            with :func:`integrate`); ``'polyphase'`` uses
            :func:`scipy.signal.resample_poly` with its anti-aliasing filter,
            for a ratio of intervals that is a ratio of small integers.

        Examples
        --------
        >>> GroundMotion([0.0, 1.0, 0.0], dt=0.1).resampled(0.05).acceleration.round(12).tolist()
        [0.0, 0.5, 1.0, 0.5, 0.0]
        """
        dt = check_positive("dt", dt)
        check_choice("method", method, RESAMPLING)
        n_new = int(np.floor(self.duration / dt + 1e-9)) + 1
        if n_new < 2:
            raise ParameterError("dt", f"an interval below the record's duration {self.duration:g} s", dt)
        if method == "linear":
            t = np.arange(n_new) * dt
            return replace(self, acceleration=np.interp(t, self.time, self.acceleration), dt=dt)
        from fractions import Fraction

        ratio = Fraction(self.dt / dt).limit_denominator(1000)
        if abs(float(ratio) - self.dt / dt) > 1e-9 * self.dt / dt:
            raise ParameterError("dt", "a rational multiple of the record's dt for 'polyphase'", dt)
        acc = scipy.signal.resample_poly(self.acceleration, ratio.numerator, ratio.denominator)
        return replace(self, acceleration=acc[:n_new], dt=dt)


@dataclass(frozen=True)
class GroundKinematics:
    """Ground acceleration, velocity and displacement on the record's grid.

    Attributes
    ----------
    dt : float
        Sample interval [s].
    acceleration, velocity, displacement : numpy.ndarray, shape (N,)
        In m/s², m/s and m. Velocity and displacement are the exact integrals
        of the piecewise-linear acceleration, starting at rest.

    Examples
    --------
    >>> kin = integrate(GroundMotion([1.0, 1.0, 1.0], dt=0.5), baseline="none")
    >>> kin.velocity.tolist(), kin.displacement.tolist()
    ([0.0, 0.5, 1.0], [0.0, 0.125, 0.5])
    """

    dt: float
    acceleration: np.ndarray
    velocity: np.ndarray
    displacement: np.ndarray

    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        return np.arange(self.acceleration.size) * self.dt

    @property
    def duration(self) -> float:
        """(N − 1)·dt [s]."""
        return (self.acceleration.size - 1) * self.dt

    def run_length(self, duration: float | None) -> float:
        """The length [s] of a run over this motion: ``duration``, checked, or the whole record.

        Examples
        --------
        >>> kin = integrate(GroundMotion([0.0, 1.0, 0.0], dt=1.0))
        >>> kin.run_length(None), kin.run_length(1.5)
        (2.0, 1.5)
        >>> kin.run_length(3.0)
        Traceback (most recent call last):
        ...
        stst.errors.ParameterError: duration: expected at most the record's 2 s, got 3.0
        """
        if duration is None:
            return self.duration
        duration = check_positive("duration", duration)
        if duration > self.duration + 1e-9:
            raise ParameterError("duration", f"at most the record's {self.duration:g} s", duration)
        return duration

    def at(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact (a, v, d) of the piecewise-linear acceleration at arbitrary times ``t`` [s].

        Times beyond the record give the ground at rest where it ended.

        Examples
        --------
        >>> kin = integrate(GroundMotion([0.0, 1.0, 1.0], dt=1.0), baseline="none")
        >>> a, v, d = kin.at([0.5])
        >>> float(a[0]), float(v[0]), float(d[0])       # a = t, v = t²/2, d = t³/6
        (0.5, 0.125, 0.020833333333333332)
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = self.acceleration.size
        k = np.clip(np.floor(t / self.dt + 1e-12).astype(int), 0, n - 2)
        tau = np.clip(t - k * self.dt, 0.0, None)
        after = t > (n - 1) * self.dt
        tau = np.where(after, self.dt, tau)
        a0, a1 = self.acceleration[k], self.acceleration[k + 1]
        slope = (a1 - a0) / self.dt
        a = a0 + slope * tau
        v = self.velocity[k] + a0 * tau + slope * tau**2 / 2
        d = self.displacement[k] + self.velocity[k] * tau + a0 * tau**2 / 2 + slope * (tau * tau * tau) / 6
        v_end = self.velocity[-1]
        d_end = self.displacement[-1] + v_end * (t - (n - 1) * self.dt)
        return np.where(after, 0.0, a), np.where(after, v_end, v), np.where(after, d_end, d)


def _integrate_linear(acc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    # Exact integrals of the piecewise-linear interpolant, from rest at t = 0.
    dv = dt / 2 * (acc[:-1] + acc[1:])
    v = np.concatenate([[0.0], np.cumsum(dv)])
    dd = dt * v[:-1] + dt**2 / 6 * (2 * acc[:-1] + acc[1:])
    d = np.concatenate([[0.0], np.cumsum(dd)])
    return v, d


def integrate(motion: GroundMotion, baseline: str = "polynomial", degree: int = 3) -> GroundKinematics:
    """Ground velocity and displacement of ``motion``, with a documented baseline correction.

    Parameters
    ----------
    motion : GroundMotion
    baseline : {'polynomial', 'none'}
        ``'polynomial'``: subtract a_c(t) = Σ_{j=0}^{p} c_j (t/T)^j from the
        acceleration, with the coefficients chosen to minimise Σ_k (d_k − d_c,k)²
        (the displacement drift) subject to the corrected velocity and
        displacement being exactly zero at the last sample T; integration from
        rest makes them zero at t = 0. The returned acceleration is the corrected
        one, so a, v and d stay consistent. ``'none'``: integrate as recorded.
    degree : int
        Polynomial degree p ≥ 1 of the acceleration correction (3 by default).

    Returns
    -------
    GroundKinematics

    Examples
    --------
    >>> import numpy as np
    >>> m = GroundMotion(np.full(101, 0.2), dt=0.01)     # a constant offset: pure drift
    >>> kin = integrate(m)
    >>> bool(np.max(np.abs(kin.displacement)) < 1e-3 * integrate(m, baseline="none").displacement[-1])
    True
    """
    check_choice("baseline", baseline, BASELINES)
    acc = motion.acceleration.copy()
    dt = motion.dt
    v, d = _integrate_linear(acc, dt)
    if baseline == "polynomial":
        if isinstance(degree, bool) or not isinstance(degree, int) or degree < 1:
            raise ParameterError("degree", "an integer >= 1", degree)
        x = motion.time / max(motion.time[-1], dt)
        basis = np.column_stack([x**j for j in range(degree + 1)])
        vb = np.empty_like(basis)
        db = np.empty_like(basis)
        for j in range(basis.shape[1]):
            vb[:, j], db[:, j] = _integrate_linear(basis[:, j], dt)
        # KKT system: minimise |d - db c|² subject to vb[-1] c = v[-1], db[-1] c = d[-1].
        A = np.vstack([vb[-1], db[-1]])
        G = db.T @ db
        size = basis.shape[1]
        kkt = np.block([[2 * G, A.T], [A, np.zeros((2, 2))]])
        rhs = np.concatenate([2 * db.T @ d, [v[-1], d[-1]]])
        coef = np.linalg.lstsq(kkt, rhs, rcond=None)[0][:size]
        acc = acc - basis @ coef
        v = v - vb @ coef
        d = d - db @ coef
        v[-1] = 0.0
        d[-1] = 0.0
    return GroundKinematics(dt=dt, acceleration=acc, velocity=v, displacement=d)


_AT2_NPTS = re.compile(r"NPTS\s*=\s*([0-9]+)", re.IGNORECASE)
_AT2_DT = re.compile(r"DT\s*=\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)", re.IGNORECASE)


def _header_units(header: list[str]) -> str | None:
    text = " ".join(header).upper()
    if re.search(r"UNITS?\s+(ARE|OF)\s*\(?\s*G\b", text):
        return "g"
    if re.search(r"M/S(\*\*2|2|\^2)|M/SEC", text):
        return "m/s2"
    return None


def read_at2(path: str | Path, units: str | None = None) -> GroundMotion:
    """Read a PEER NGA ``.AT2`` acceleration record.

    Four header lines; the fourth holds ``NPTS=`` and ``DT=`` (possibly
    followed by filter data). Units are read from the header (``UNITS OF G`` or
    ``The units are (g)``) unless given; a given unit that contradicts the
    header is refused.

    Parameters
    ----------
    path : str or pathlib.Path
    units : {'g', 'm/s2'}, optional
        Units of the values; required if the header does not state them.

    Returns
    -------
    GroundMotion
        Acceleration converted to m/s².

    Raises
    ------
    ParameterError
        If NPTS disagrees with the number of values, the header lacks NPTS/DT,
        a value is not a number, NaN or Inf, or the units are unknown.

    Examples
    --------
    >>> import tempfile, os
    >>> text = "TITLE\\nEVENT\\nACCELERATION TIME SERIES IN UNITS OF G\\nNPTS= 3, DT= .0100 SEC\\n .1E+00 -.2E+00 .0E+00\\n"
    >>> with tempfile.NamedTemporaryFile("w", suffix=".AT2", delete=False) as f:
    ...     _ = f.write(text)
    >>> m = read_at2(f.name); os.remove(f.name)
    >>> m.npts, m.dt, round(m.pga / G0, 6)
    (3, 0.01, 0.2)
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"motion file not found: {path}")
    lines = path.read_text(errors="replace").splitlines()
    if len(lines) < 4:
        raise ParameterError(
            "path", "an AT2 file with a four-line header", Described(f"{len(lines)} line(s) in {path}")
        )
    header, body = lines[:4], lines[4:]
    npts_match = _AT2_NPTS.search(header[3])
    dt_match = _AT2_DT.search(header[3])
    if npts_match is None or dt_match is None:
        raise ParameterError(
            "path", "an AT2 header whose fourth line holds NPTS= and DT=", Described(repr(header[3][:60]))
        )
    npts = int(npts_match.group(1))
    dt = float(dt_match.group(1))
    stated = _header_units(header)
    if units is None:
        if stated is None:
            raise ParameterError(
                "units", "'g' or 'm/s2' (the header of this file does not state units)", None
            )
        units = stated
    factor = _units_factor(units)
    if stated is not None and stated != units:
        raise ParameterError("units", f"{stated!r} as stated in the header of {path.name}", units)
    values = _parse_numbers(body, path)
    if values.size != npts:
        raise ParameterError(
            "NPTS", f"{npts} values as the header of {path.name} states", Described(f"{values.size} values")
        )
    return GroundMotion(
        check_finite_array("acceleration", values * factor, ndim=1, min_size=2),
        dt,
        name=path.stem,
        source=str(path),
    )


def _parse_numbers(lines: list[str], path: Path) -> np.ndarray:
    tokens = " ".join(lines).split()
    try:
        return np.array([float(tok) for tok in tokens], dtype=float)
    except ValueError as err:
        bad = str(err).split(":")[-1].strip()
        raise ParameterError("path", f"numeric values in {path.name}", Described(f"token {bad}")) from None


def read_text(path: str | Path, units: str, dt: float | None = None) -> GroundMotion:
    """Read a one-column (acceleration) or two-column (time, acceleration) text record.

    Parameters
    ----------
    path : str or pathlib.Path
        Whitespace- or comma-separated values; lines starting with ``#`` are comments.
    units : {'g', 'm/s2'}
        Units of the acceleration column (required: a bare text file cannot state them).
    dt : float, optional
        Sample interval [s]: required for one column; for two columns it is read
        from the (uniform) time column and, if given, must agree with it.

    Returns
    -------
    GroundMotion

    Examples
    --------
    >>> import tempfile, os
    >>> with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
    ...     _ = f.write("0.0 0.0\\n0.02 1.5\\n0.04 -0.5\\n")
    >>> m = read_text(f.name, units="m/s2"); os.remove(f.name)
    >>> m.dt, m.pga
    (0.02, 1.5)
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"motion file not found: {path}")
    factor = _units_factor(units)
    rows = [
        line.replace(",", " ").split()
        for line in path.read_text(errors="replace").splitlines()
        if line.strip() and not line.lstrip().startswith("#")
    ]
    widths = {len(r) for r in rows}
    if not rows or len(widths) != 1 or widths.pop() not in (1, 2):
        raise ParameterError("path", "one or two columns of numbers in every line", Described(str(path)))
    data = _parse_numbers([" ".join(r) for r in rows], path).reshape(len(rows), -1)
    if data.shape[1] == 1:
        if dt is None:
            raise ParameterError("dt", "a sample interval in s for a one-column file", None)
        dt_value = check_positive("dt", dt)
        acc = data[:, 0]
    else:
        time, acc = data[:, 0], data[:, 1]
        steps = np.diff(time)
        dt_value = float(np.mean(steps)) if steps.size else float("nan")
        if steps.size == 0 or not np.all(np.abs(steps - dt_value) <= 1e-6 * dt_value) or dt_value <= 0:
            raise ParameterError("path", "a uniform, increasing time column", Described(str(path)))
        if dt is not None and abs(check_positive("dt", dt) - dt_value) > 1e-6 * dt_value:
            raise ParameterError("dt", f"{dt_value:g} s as in the file's time column", dt)
    return GroundMotion(
        check_finite_array("acceleration", acc * factor, ndim=1, min_size=2),
        dt_value,
        name=path.stem,
        source=str(path),
    )


def load_motion(path: str | Path, units: str | None = None, dt: float | None = None) -> GroundMotion:
    """Read a record, recognising an AT2 file by the ``NPTS=`` in its fourth line.

    Parameters
    ----------
    path : str or pathlib.Path
    units : {'g', 'm/s2'}, optional
        Required for text files; optional for AT2 (read from the header).
    dt : float, optional
        Sample interval for one-column text [s]; must match an AT2 header if given.

    Returns
    -------
    GroundMotion

    Examples
    --------
    >>> import tempfile, os
    >>> with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
    ...     _ = f.write("0.01\\n-0.02\\n")
    >>> load_motion(f.name, units="g", dt=0.01).npts
    2
    >>> os.remove(f.name)
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"motion file not found: {path}")
    with path.open(errors="replace") as handle:
        head = [handle.readline() for _ in range(4)]
    if _AT2_NPTS.search(head[3] if len(head) > 3 else ""):
        motion = read_at2(path, units)
        if dt is not None and abs(check_positive("dt", dt) - motion.dt) > 1e-9:
            raise ParameterError("dt", f"{motion.dt:g} s as in the header of {path.name}", dt)
        return motion
    if units is None:
        raise ParameterError("units", "'g' or 'm/s2' for a text record", None)
    return read_text(path, units, dt)


def sine_motion(
    amplitude: float, frequency: float, duration: float, dt: float, ramp: float = 0.0
) -> GroundMotion:
    """A sine ground acceleration a(t) = A·w(t)·sin(2πft) with an optional cosine ramp w.

    Parameters
    ----------
    amplitude : float
        Acceleration amplitude A [m/s²].
    frequency : float
        f [Hz].
    duration : float
        Length [s].
    dt : float
        Sample interval [s], fine enough to resolve f (dt ≤ 1/(4f)).
    ramp : float
        Length of the raised-cosine ramp at both ends [s] (0 for none).

    Returns
    -------
    GroundMotion

    Examples
    --------
    >>> sine_motion(1.0, 1.0, 1.0, 0.25).acceleration.round(12).tolist()
    [0.0, 1.0, 0.0, -1.0, -0.0]
    """
    amplitude = check_positive("amplitude", amplitude)
    frequency = check_positive("frequency", frequency)
    duration = check_positive("duration", duration)
    dt = check_positive("dt", dt)
    ramp = check_nonnegative("ramp", ramp)
    if dt > 1 / (4 * frequency):
        raise ParameterError("dt", f"dt <= 1/(4 f) = {1 / (4 * frequency):g} s to resolve the sine", dt)
    t = np.arange(int(round(duration / dt)) + 1) * dt
    return GroundMotion(
        amplitude * _window(t, ramp) * np.sin(2 * np.pi * frequency * t),
        dt,
        name=f"sine {frequency:g} Hz",
        source="generated",
    )


def _window(t: np.ndarray, ramp: float) -> np.ndarray:
    if ramp <= 0:
        return np.ones_like(t)
    end = t[-1]
    up = np.clip(t / ramp, 0, 1)
    down = np.clip((end - t) / ramp, 0, 1)
    return 0.25 * (1 - np.cos(np.pi * up)) * (1 - np.cos(np.pi * down))


def sine_sweep_motion(
    amplitude: float, f_start: float, f_end: float, duration: float, dt: float, ramp: float = 0.0
) -> GroundMotion:
    """A linear sine sweep a(t) = A·w(t)·sin(2π(f0 t + (f1 − f0) t²/(2T))).

    Parameters
    ----------
    amplitude : float
        Acceleration amplitude [m/s²].
    f_start, f_end : float
        Start and end frequency [Hz].
    duration : float
        Sweep length T [s].
    dt : float
        Sample interval [s], with dt ≤ 1/(4 max(f0, f1)).
    ramp : float
        Raised-cosine ramp at both ends [s].

    Returns
    -------
    GroundMotion

    Examples
    --------
    >>> m = sine_sweep_motion(0.5, 0.5, 5.0, 10.0, 0.01, ramp=0.5)
    >>> m.npts, round(m.pga, 2)
    (1001, 0.5)
    """
    amplitude = check_positive("amplitude", amplitude)
    f_start = check_positive("f_start", f_start)
    f_end = check_positive("f_end", f_end)
    duration = check_positive("duration", duration)
    dt = check_positive("dt", dt)
    ramp = check_nonnegative("ramp", ramp)
    f_max = max(f_start, f_end)
    if dt > 1 / (4 * f_max):
        raise ParameterError("dt", f"dt <= 1/(4 f_max) = {1 / (4 * f_max):g} s to resolve the sweep", dt)
    t = np.arange(int(round(duration / dt)) + 1) * dt
    phase = 2 * np.pi * (f_start * t + (f_end - f_start) * t**2 / (2 * duration))
    return GroundMotion(
        amplitude * _window(t, ramp) * np.sin(phase),
        dt,
        name=f"sweep {f_start:g}-{f_end:g} Hz",
        source="generated",
    )


def synthetic_motion(
    seed: int = 0,
    pga: float = 0.35,
    duration: float = 30.0,
    dt: float = 0.01,
    omega_g: float = 15.6,
    zeta_g: float = 0.6,
    omega_f: float = 1.5,
    zeta_f: float = 0.6,
    rise: float = 2.0,
    strong: float = 10.0,
    decay: float = 0.25,
) -> GroundMotion:
    """A seeded synthetic earthquake: Kanai–Tajimi–Clough–Penzien filtered noise under an envelope.

    Gaussian white noise passes through the Kanai–Tajimi filter
    (2ζ_gω_g s + ω_g²)/(s² + 2ζ_gω_g s + ω_g²) (firm soil: ω_g = 15.6 rad/s,
    ζ_g = 0.6) and the Clough–Penzien high-pass s²/(s² + 2ζ_fω_f s + ω_f²),
    which removes the low-frequency content that would make the ground drift.
    The Jennings-type envelope rises as (t/t₁)² to ``rise``, holds until
    ``rise + strong`` and decays as exp(−c (t − t₂)). The result is scaled to
    ``pga``.

    Parameters
    ----------
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    pga : float
        Peak ground acceleration [m/s²].
    duration, dt : float
        Length and sample interval [s].
    omega_g, zeta_g : float
        Kanai–Tajimi ground filter frequency [rad/s] and damping.
    omega_f, zeta_f : float
        Clough–Penzien high-pass frequency [rad/s] and damping.
    rise, strong, decay : float
        Envelope rise time [s], strong-motion length [s], decay rate c [1/s].

    Returns
    -------
    GroundMotion

    Examples
    --------
    >>> a = synthetic_motion(seed=1, duration=10.0)
    >>> b = synthetic_motion(seed=1, duration=10.0)
    >>> bool((a.acceleration == b.acceleration).all()), round(a.pga, 3)
    (True, 0.35)
    """
    pga = check_positive("pga", pga)
    duration = check_positive("duration", duration)
    dt = check_positive("dt", dt)
    for name, value in (("omega_g", omega_g), ("zeta_g", zeta_g), ("omega_f", omega_f), ("zeta_f", zeta_f)):
        check_positive(name, value)
    rise = check_positive("rise", rise)
    strong = check_nonnegative("strong", strong)
    decay = check_positive("decay", decay)
    if dt > np.pi / (4 * omega_g):
        raise ParameterError("dt", f"dt <= pi/(4 omega_g) = {np.pi / (4 * omega_g):g} s", dt)
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration / dt)) + 1) * dt
    noise = rng.standard_normal(t.size) / np.sqrt(dt)
    kt = scipy.signal.lti([2 * zeta_g * omega_g, omega_g**2], [1, 2 * zeta_g * omega_g, omega_g**2])
    cp = scipy.signal.lti([1, 0, 0], [1, 2 * zeta_f * omega_f, omega_f**2])
    _, filtered, _ = scipy.signal.lsim(kt, noise, t)
    _, filtered, _ = scipy.signal.lsim(cp, filtered, t)
    t2 = rise + strong
    envelope = np.where(t < rise, (t / rise) ** 2, np.where(t <= t2, 1.0, np.exp(-decay * (t - t2))))
    motion = GroundMotion(
        filtered * envelope, dt, name=f"synthetic (seed {seed})", source=f"synthetic, seed {seed}"
    )
    return motion.scaled_to_pga(pga)


def motion_summary(motion: GroundMotion) -> dict[str, float | int | str]:
    """Key numbers of a record: dt, points, duration, PGA, PGV and PGD.

    PGV and PGD are peaks of the baseline-corrected ground velocity and
    displacement (:func:`integrate` with its defaults), i.e. of the motion a
    table would reproduce.

    Parameters
    ----------
    motion : GroundMotion

    Returns
    -------
    dict
        Keys ``name``, ``dt_s``, ``npts``, ``duration_s``, ``pga_g``,
        ``pga_m_s2``, ``pgv_m_s``, ``pgd_m``.

    Examples
    --------
    >>> s = motion_summary(sine_motion(1.0, 1.0, 4.0, 0.01))
    >>> s["npts"], s["pga_m_s2"]
    (401, 1.0)
    """
    kin = integrate(motion)
    return {
        "name": motion.name,
        "dt_s": motion.dt,
        "npts": motion.npts,
        "duration_s": motion.duration,
        "pga_g": motion.pga / G0,
        "pga_m_s2": motion.pga,
        "pgv_m_s": float(np.max(np.abs(kin.velocity))),
        "pgd_m": float(np.max(np.abs(kin.displacement))),
    }
