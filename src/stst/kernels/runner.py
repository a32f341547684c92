"""Run a :class:`~stst.hybrid.HybridTest` on the compiled loop of :mod:`stst.kernels.loop`.

:func:`check_compilable` says whether every block of a test has a kernel (else
:class:`~stst.kernels.NoKernel` or
:class:`~stst.kernels.FastPathUnavailable` says why); :func:`run_compiled` runs
it one second of integration steps per compiled call (so that progress can be
reported), then the interlock's ramp to rest if it tripped, and hands back the
same arrays as the Python loop. Seeded sensor noise (the table's sensors, the
measurement table's) is drawn ahead of the run from the same generators, in
the Python loop's order (:func:`~stst.kernels.plan.sensor_plan`), so the
signals are the same bits.

Examples
--------
>>> from stst.hybrid import HybridTest
>>> from stst.ideal_table import IdealTable
>>> from stst.specimens import CallableSpecimen
>>> from stst.structure import paper_frame
>>> test = HybridTest(paper_frame(), CallableSpecimen(lambda t, d, v, a: a, mass=1.0), IdealTable(2048.0),
...                   dt=1 / 256, engine="python")
>>> check_compilable(test)
Traceback (most recent call last):
...
stst.kernels.NoKernel: the specimen CallableSpecimen has no compiled kernel (a Python callable)
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse

from stst.envelope import COMMAND_CHECKS, LIMIT_NAMES, LIMIT_UNITS, Trip, padded_rows, ramp_to_rest
from stst.kernels import NoKernel, require_numba
from stst.kernels.plan import (
    compensation_plan,
    controller_plan,
    limits_plan,
    sensor_plan,
    specimen_plan,
    table_plan,
)
from stst.profiles import PROFILES

__all__ = ["OBSERVED_CHUNK_S", "check_compilable", "compiled_refusal", "run_compiled", "ground_at"]


def _plans(test, numba: bool = True):
    if getattr(test.integrator, "integrator_form", None) is None:
        raise NoKernel(f"the integrator {type(test.integrator).__name__} has no compiled kernel")
    weights = compensation_plan(test.compensation)
    if numba:
        require_numba()
    s = test.structure
    if any(scipy.sparse.issparse(x) for x in (s.M, s.C, s.K)):
        raise NoKernel("a sparse numerical substructure has no compiled hybrid loop yet")
    specimen = specimen_plan(test.specimen, 1.0 / test.fs)
    if test.ideal:
        return specimen, None, None, weights
    return specimen, table_plan(test.table), controller_plan(test.controller), weights


def ground_at(ground, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`GroundKinematics.at <stst.motions.GroundKinematics.at>`, compiled, with the same arithmetic.

    Parameters
    ----------
    ground : GroundKinematics
    t : numpy.ndarray
        Times [s].

    Returns
    -------
    a, v, d : numpy.ndarray

    Examples
    --------
    >>> from stst.motions import integrate, synthetic_motion
    >>> g = integrate(synthetic_motion(seed=0, duration=1.0))
    >>> t = np.linspace(0.0, 1.5, 7)
    >>> all(np.array_equal(x, y) for x, y in zip(ground_at(g, t), g.at(t)))
    True
    """
    from stst.kernels import loop

    t = np.ascontiguousarray(t, dtype=float)
    out = np.empty(t.size), np.empty(t.size), np.empty(t.size)
    loop.ground_at(ground.acceleration, ground.velocity, ground.displacement, ground.dt, t, *out)
    return out


def check_compilable(test) -> None:
    """Raise :class:`~stst.kernels.NoKernel` (or ``FastPathUnavailable``) unless the compiled loop can run ``test``.

    Parameters
    ----------
    test : HybridTest

    Examples
    --------
    >>> from stst.hybrid import HybridTest
    >>> from stst.ideal_table import IdealTable
    >>> from stst.specimens import RigidMass
    >>> from stst.structure import paper_frame
    >>> check_compilable(HybridTest(paper_frame(), RigidMass(5.0), IdealTable(2048.0), dt=1 / 256))
    """
    _plans(test)


def compiled_refusal(test) -> str | None:
    """Why the compiled loop cannot run ``test`` whatever is installed (a block without a kernel), or None.

    Unlike :func:`check_compilable` it does not ask for numba: it says what the code
    supports, the same on every machine.

    Examples
    --------
    >>> from stst.hybrid import HybridTest
    >>> from stst.ideal_table import IdealTable
    >>> from stst.specimens import CallableSpecimen, RigidMass
    >>> from stst.structure import paper_frame
    >>> compiled_refusal(HybridTest(paper_frame(), RigidMass(5.0), IdealTable(2048.0), dt=1 / 256)) is None
    True
    >>> compiled_refusal(HybridTest(paper_frame(), CallableSpecimen(lambda t, d, v, a: a, mass=1.0),
    ...     IdealTable(2048.0), dt=1 / 256, engine="python"))
    'the specimen CallableSpecimen has no compiled kernel (a Python callable)'
    """
    try:
        _plans(test, numba=False)
    except NoKernel as refusal:
        return str(refusal)
    return None


OBSERVED_CHUNK_S = 0.05
"""Simulated time per compiled call when the run is observed (else one second)."""


def run_compiled(test, steps: int, signals: tuple, grounds: tuple, progress=None, observer=None):
    """Run ``test`` on the compiled loop; the arguments and results are those of ``HybridTest._run_python``.

    Parameters
    ----------
    test : HybridTest
    steps : int
        Integration steps.
    signals : tuple of numpy.ndarray
        target, command, measured, true, valve, force, response, fed_back (zeros).
    grounds : tuple of numpy.ndarray
        g_a, g_v, g_d (at the samples), c_a, c_v, c_d (led), ag_slow.
    progress : callable, optional
        ``progress(done, total)`` after each second of integration steps.
    observer : callable, optional
        ``observer(done, total, (target, measured, valve, force))`` after each
        :data:`OBSERVED_CHUNK_S` of integration steps (the calls are then that short).

    Returns
    -------
    signals, status, trip, last, i
        The filled (and, after a ramp, extended) arrays; ``'ok'``, ``'aborted'``
        or ``'diverged'``; the Trip or None; the last recorded sample; the last
        integration step.

    Notes
    -----
    The noise of every planned sample is drawn before the run (and that of a
    ramp past the planned end after the trip), so the sensors' generators are
    left after the planned samples: where the Python loop leaves them after a
    run to its end, further on after a run that stops early (the Python loop
    draws only the samples it runs). The signals are the same either way.

    Examples
    --------
    Called by :meth:`HybridTest.run <stst.hybrid.HybridTest.run>` (``engine='auto'``):

    >>> from stst.hybrid import HybridTest
    >>> from stst.ideal_table import IdealTable
    >>> from stst.motions import integrate, synthetic_motion
    >>> from stst.specimens import RigidMass
    >>> from stst.structure import paper_frame
    >>> test = HybridTest(paper_frame(), RigidMass(5.0), IdealTable(2048.0), dt=1 / 256, engine="compiled")
    >>> test.run(integrate(synthetic_motion(seed=0, duration=1.0))).summary["status"]
    'ok'
    """
    from stst.kernels import loop

    spec, tplan, ctrl, weights = _plans(test)
    target, command, measured, true, valve, force, response, fed_back = signals
    g_a, g_v, g_d, c_a, c_v, c_d, ag_slow = grounds
    n, dt, fs = test.n, test.dt, test.fs
    structure, cdm = test.structure, test.integrator
    nd = structure.n_dof
    if tplan is None:
        ad, bd, row_a, load_gain = np.zeros((1, 1)), np.zeros((1, 2)), np.zeros(1), 0.0
        tparams = np.array([math.inf, 0.0, 0.0, math.inf, math.inf])
        ckind, cparams = 1, np.zeros(7)
    else:
        ad, bd, row_a, load_gain, tparams = (
            tplan.ad,
            tplan.bd,
            tplan.acceleration_row,
            tplan.load_gain,
            tplan.params,
        )
        ckind, cparams = ctrl
    sensors = sensor_plan(test.table, test.specimen, target.shape[0])
    differenced = test.ideal and test.table.derivatives == "differenced"
    limits = getattr(test.table, "limits", None)
    watched, bounds = limits_plan(limits)
    st = np.zeros(loop.STATE_SIZE)
    st[loop.S_SPEC_FIRST] = 1.0
    state = (
        np.zeros(nd),  # d_i
        np.zeros(nd),  # d_{i-1}
        np.zeros(max(1, int(tparams[2]))),  # the table's delay line
        np.zeros(ad.shape[0]),  # the table's state
        np.zeros(spec.phi.shape[0]),  # the specimen's state
        np.zeros((max(1, test.latency_samples), 3)),  # commands held by the latency
        np.zeros((3, max(1, weights.size))),  # the compensation's past commands d, v, a (newest first)
    )
    cdm_d, cdm_d_prev, line, x, sx, pending, past = state
    if spec.state0 is not None:
        sx = spec.state0.copy()
    swork = np.zeros_like(sx) if spec.work_size is None else np.zeros(spec.work_size)
    # the kernels take the transposes, so that the products run down contiguous columns
    form = cdm.integrator_form()
    A_inv, B, D = (np.ascontiguousarray(m.T) for m in (form.a_inv, form.b, form.d))
    ad_t = np.ascontiguousarray(ad.T)
    columns = scipy.sparse.csc_array(spec.phi) if spec.phi.size else scipy.sparse.csc_array((0, 0))
    phi_t = (columns.indptr.astype(np.int64), columns.indices.astype(np.int64), columns.data.astype(float))
    M, K = np.asarray(structure.M, dtype=float), np.asarray(structure.K, dtype=float)
    result = np.zeros(7)
    scratch = tuple(np.zeros(size) for size in (3, 3, 3, x.size, nd, nd, nd, nd, nd))
    chunk = max(1, round((1.0 if observer is None else OBSERVED_CHUNK_S) / dt))
    i0 = 0
    status = loop.STATUS_OK
    while i0 <= steps and status == loop.STATUS_OK:
        i1 = min(steps + 1, i0 + chunk)
        status = loop.run_steps(
            i0, i1, steps, n, dt, fs, test.ideal, differenced, PROFILES.index(test.profile),
            test.latency_samples, test.lead_s,
            A_inv, B, D, M, K, form.m_influence, form.interface, structure.interface_dof,
            cdm_d, cdm_d_prev,
            g_a, g_v, g_d, c_a, c_v, c_d, ag_slow,
            ckind, cparams, ad_t, bd, row_a, load_gain, tparams, line, x,
            sx, swork, phi_t, spec.g0, spec.g1, spec.row, spec.params, spec.wall,
            watched, bounds, pending, weights, past, st, sensors.channels, sensors.draws,
            target, command, measured, true, valve, force, response, fed_back, result, scratch,
        )  # fmt: skip
        if status == loop.STATUS_OK and i0 < steps:
            if progress is not None:
                progress(min(i1, steps), steps)
            if observer is not None:
                observer(min(i1, steps), steps, (target, measured, valve, force))
        i0 = i1
    if status == loop.STATUS_ERROR:
        _hand_back(spec, sx, st, 1.0 / test.fs)
    i = int(result[4])
    trip = None
    if status == loop.STATUS_OK:
        last = target.shape[0] - 1
        if not test.ideal:
            target[-1] = target[-2]
            command[-1] = command[-2]
        outcome = "ok"
    else:
        last = int(result[1])
        outcome = "diverged" if status == loop.STATUS_DIVERGED else "aborted"
    if status == loop.STATUS_TRIP:
        trip = _trip(result, bounds, dt).at(last / fs)
        j = int(result[5])
        start = (command[j, 0], command[j, 1]) if j >= 0 else (0.0, 0.0)  # j < 0: nothing given yet
        ramp = ramp_to_rest(*start, limits, fs)
        size = last + ramp[0].size + 1
        target, command, measured, true, valve, force = (
            padded_rows(a, size) for a in (target, command, measured, true, valve, force)
        )
        first = last + 1 if test.ideal else last
        draws = sensors.extend(size)
        loop.run_ramp(
            first, last, *ramp, test.ideal, differenced, fs,
            ckind, cparams, ad_t, bd, row_a, load_gain, tparams, line, x,
            sx, swork, phi_t, spec.g0, spec.g1, spec.row, spec.params, spec.wall, st,
            sensors.channels, draws,
            target, command, measured, true, valve, force, scratch,
        )  # fmt: skip
        last = size - 1
    _hand_back(spec, sx, st, 1.0 / test.fs)
    if st[loop.S_WARN] != 0.0 and spec.warns is not None:
        spec.warns.warn_validity(float(st[loop.S_WARN_VALUE]), stacklevel=4)
    return (target, command, measured, true, valve, force, response, fed_back), outcome, trip, last, i


def _trip(result: np.ndarray, bounds: np.ndarray, dt: float) -> Trip:
    """The :class:`~stst.envelope.Trip` of a compiled run's ``result`` (a limit, or a command check)."""
    index, value = int(result[2]), float(result[3])
    if index < len(LIMIT_NAMES):
        name = LIMIT_NAMES[index]
        return Trip(name, value, float(bounds[index]), LIMIT_UNITS[name])
    q = int(result[6])
    quantity = ("displacement", "velocity", "acceleration")[q]
    check = COMMAND_CHECKS[index - len(LIMIT_NAMES)]
    if check == "target_out_of_range":
        return Trip(check, value, float(bounds[q]), LIMIT_UNITS[LIMIT_NAMES[q]], None, quantity)
    if q == 0:  # the displacement jumped faster than the velocity limit
        return Trip(check, value, float(bounds[1]), "m/s", None, quantity)
    return Trip(check, value, float(bounds[2]), "m/s^2", None, quantity)


def _hand_back(spec, sx: np.ndarray, st: np.ndarray, dt: float) -> None:
    """Hand the run back to the multimodal tank (state, record, warnings), then raise a specimen's refusal.

    As the Python loop, which steps the tank itself: its warnings come before its error.
    """
    from stst.kernels import loop

    if spec.adopter is not None:
        spec.adopter.adopt(dt, sx, float(st[loop.S_SPEC_A_PREV]), stacklevel=5)
    if st[loop.S_ERROR] != 0.0:
        _raise_specimen_error(st, dt, spec.adopter)


def _raise_specimen_error(st: np.ndarray, dt: float, adopter) -> None:
    """Raise the error the specimen's own step raises (ShallowWaterTLD's, or the multimodal ``adopter``'s)."""
    from stst.errors import Described, StabilityError
    from stst.kernels import loop

    if st[loop.S_ERROR] == 3.0:
        raise adopter.divergence(float(st[loop.S_ERROR_VALUE]))
    if st[loop.S_ERROR] == 1.0:
        raise StabilityError("table motion", "a free surface above the tank bottom", Described("a dry cell"))
    courant = float(st[loop.S_ERROR_VALUE])
    raise StabilityError("dt", f"(c + |u|) dt/dx <= 1 during the run (Courant number {courant:.3g})", dt)
