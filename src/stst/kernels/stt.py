"""Run the conventional shaking table test (:func:`stst.reference.shaking_table_test`) on the compiled loop.

The STT has no numerical substructure: the table tracks the ground motion
carrying the whole structure (:class:`~stst.reference.StructureSpecimen`),
whose base shear acts back on the table. :func:`run_stt_compiled` runs it one
second of samples per compiled call, then the interlock's ramp to rest if it
tripped, and hands back the same arrays as the Python loop; seeded sensor noise
is drawn ahead, the same deviates (:func:`~stst.kernels.plan.sensor_plan`).

Examples
--------
>>> from stst.control import TABLE1_GAINS, make_controller
>>> from stst.reference import StructureSpecimen
>>> from stst.structure import paper_frame
>>> from stst.table import paper_table
>>> check_stt_compilable(StructureSpecimen(paper_frame()), paper_table(), make_controller(TABLE1_GAINS, 2048.0))
"""

from __future__ import annotations

import numpy as np

from stst.envelope import LIMIT_NAMES, LIMIT_UNITS, Trip, padded_rows, ramp_to_rest
from stst.kernels import require_numba
from stst.kernels.plan import controller_plan, limits_plan, sensor_plan, table_plan

__all__ = ["check_stt_compilable", "run_stt_compiled"]


def check_stt_compilable(specimen, table, controller) -> None:
    """Raise :class:`~stst.kernels.NoKernel` (or ``FastPathUnavailable``) unless the compiled STT can run.

    Parameters
    ----------
    specimen : StructureSpecimen
    table : ShakingTable
    controller : PIDController or TVCController

    Examples
    --------
    >>> from stst.specimens import RigidMass
    >>> from stst.table import paper_table
    >>> check_stt_compilable(None, paper_table(), RigidMass(1.0))
    Traceback (most recent call last):
    ...
    stst.kernels.NoKernel: the controller RigidMass has no compiled kernel
    """
    require_numba()
    table_plan(table)
    controller_plan(controller)


def run_stt_compiled(specimen, table, controller, arrays: tuple, progress=None):
    """The STT on the compiled loop; arguments and results as ``stst.reference._stt_python``.

    Parameters
    ----------
    specimen : StructureSpecimen
        Reset at the controller rate.
    table : ShakingTable
    controller : PIDController or TVCController
    arrays : tuple of numpy.ndarray
        command (the ground's d, v, a at the samples), measured, true, valve,
        shear, disp, acc.
    progress : callable, optional
        ``progress(done, total)`` after each second of samples.

    Returns
    -------
    arrays, status, trip

    Notes
    -----
    The table's sensor noise is drawn from ``table.rng`` before the run, for
    every planned sample (and for a ramp past the planned end after the trip):
    a run to its end leaves the generator where the Python loop leaves it, one
    that stops early further on. The signals are the same either way.

    Examples
    --------
    Called by :func:`~stst.reference.shaking_table_test` (``engine='auto'``):

    >>> from stst.control import TABLE1_GAINS, make_controller
    >>> from stst.motions import integrate, synthetic_motion
    >>> from stst.reference import shaking_table_test
    >>> from stst.structure import paper_frame
    >>> from stst.table import paper_table
    >>> r = shaking_table_test(paper_frame(), paper_table(), make_controller(TABLE1_GAINS, 2048.0),
    ...                        integrate(synthetic_motion(seed=0, duration=1.0)), engine="compiled")
    >>> r.summary["status"]
    'ok'
    """
    from stst.kernels import loop

    command, measured, true, valve, shear, disp, acc = arrays
    fs = table.fs
    total = command.shape[0]
    tplan = table_plan(table)
    ckind, cparams = controller_plan(controller)
    sensors = sensor_plan(table, None, total)
    ad_t, bd = np.ascontiguousarray(tplan.ad.T), tplan.bd
    form = specimen.structure_form(1.0 / fs)  # the rate it was reset at
    phi_t = np.ascontiguousarray(form.phi.T)
    mk_t, mc_t = (np.ascontiguousarray(m.T) for m in (form.minv_k, form.minv_c))
    infl, row = np.ascontiguousarray(form.influence, dtype=float), form.mass_row
    limits = getattr(table, "limits", None)
    watched, bounds = limits_plan(limits)
    st = np.zeros(loop.STATE_SIZE)
    st[loop.S_SPEC_FIRST] = 1.0
    line = np.zeros(max(1, int(tplan.params[2])))
    x = np.zeros(tplan.ad.shape[0])
    sx = np.zeros(phi_t.shape[0])
    swork = np.zeros_like(sx)
    result = np.zeros(6)
    n = sx.size // 2
    scratch = (np.zeros(n), np.zeros(n), np.zeros(x.size))
    table_args = (ckind, cparams, ad_t, bd, tplan.acceleration_row, tplan.load_gain, tplan.params, line, x)
    g0, g1 = (np.ascontiguousarray(g) for g in (form.g0, form.g1))
    structure_args = (sx, swork, phi_t, g0, g1, mk_t, mc_t, infl, np.ascontiguousarray(row))
    chunk = max(1, round(fs))
    k0, status = 0, loop.STATUS_OK
    while k0 < total and status == loop.STATUS_OK:
        k1 = min(total, k0 + chunk)
        status = loop.run_stt(
            k0, k1, total, command, *table_args, *structure_args, watched, bounds, st,
            sensors.channels, sensors.draws, measured, true, valve, shear, disp, acc, result, scratch,
        )  # fmt: skip
        if progress is not None and status == loop.STATUS_OK:
            progress(k1 - 1, total - 1)
        k0 = k1
    if status == loop.STATUS_OK:
        return arrays, "ok", None
    last = int(result[1])
    if status == loop.STATUS_DIVERGED:
        return tuple(a[: last + 1] for a in arrays), "diverged", None
    name = LIMIT_NAMES[int(result[2])]
    trip = Trip(name, float(result[3]), float(bounds[int(result[2])]), LIMIT_UNITS[name]).at(last / fs)
    ramp = ramp_to_rest(command[last - 1, 0], command[last - 1, 1], limits, fs)
    size = last + ramp[0].size + 1
    command, measured, true, valve, shear, disp, acc = (padded_rows(a, size) for a in arrays)
    draws = sensors.extend(size)
    loop.run_stt_ramp(
        last, *ramp, *table_args, *structure_args, st, sensors.channels, draws,
        command, measured, true, valve, shear, disp, acc, scratch,
    )  # fmt: skip
    command[-1] = command[-2]
    return (command, measured, true, valve, shear, disp, acc), "aborted", trip
