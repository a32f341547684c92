"""The Δt study: do explicit targets keep STST accurate as the integration step grows?

The paper leaves this open (end of its §2.2). Here the STST of the paper's frame
and TLD runs at Δt = 1/2048 … 1/64 s with fs = 2048 Hz, once with the paper's
explicit targets (quadratic displacement, linear velocity, constant acceleration
per step, Eqs. 5–9), once with our cubic explicit targets (the acceleration
varies linearly, extrapolated from the last two steps, :mod:`stst.profiles`) and
once with displacement-only targets (d^I_{i+1}, linearly interpolated), on an
ideal table (the targets' own error) and on the
calibrated virtual table with TVCM-VPF and its identified delay compensated along
the targets (what a laboratory would see; see :mod:`stst.experiments.earthquake`). The
reference is the exact solution of the whole structure (frame + 24 linear tanks,
:func:`~stst.reference.structure_with_tld`, matrix exponential at 1/2048 s)
under the same ground motion. The error measure is the normalised RMS error of
the roof's relative displacement and absolute acceleration at the integration
steps.

An ideal table cannot follow displacement-only targets smoothly: the linear
interpolant has a velocity jump at every knot, which it reproduces as an
acceleration pulse one sample after the knot (see :mod:`stst.ideal_table`).

Examples
--------
>>> DT_VALUES_S[0], DT_VALUES_S[-1]
(0.00048828125, 0.015625)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from stst import metrics
from stst.errors import check_choice
from stst.experiments.earthquake import TABLE3_PGA_M_S2, identified_delay, paper_whole_structure, run_stst
from stst.integrators import response
from stst.motions import GroundMotion, integrate
from stst.table import PAPER_FS_HZ

__all__ = ["DT_VALUES_S", "TARGETS", "TABLES", "dt_study"]

DT_VALUES_S = tuple(1.0 / r for r in (2048, 1024, 512, 256, 128, 64))
"""Integration steps of the study [s]."""

TARGETS = {"explicit": "quadratic", "explicit-cubic": "cubic", "displacement": "linear"}
"""Target kinds of the study and the command profile of each: the paper's explicit targets,
ours with a linearly varying acceleration (second-order coupling), and displacement-only."""

TABLES = ("ideal", "tvcm-vpf")
"""Transfer systems of the study: an ideal table, and the virtual table under TVCM-VPF."""


def dt_study(
    motion: GroundMotion,
    *,
    dt_values: tuple[float, ...] = DT_VALUES_S,
    tables: tuple[str, ...] = TABLES,
    duration: float | None = 20.0,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict]:
    """Roof-response error of the STST against the exact whole structure, over Δt and target kind.

    Parameters
    ----------
    motion : GroundMotion
        Ground motion (scaled here to the Table 3 PGA, 0.35 m/s²).
    dt_values : tuple of float
        Integration steps [s], whole multiples of 1/2048 s.
    tables : tuple of str
        Subset of :data:`TABLES`.
    duration : float or None
        Length of each run [s] (the record's if None or longer).
    progress : callable, optional
        ``progress(done, total)`` over the runs.

    Returns
    -------
    list of dict
        Keys ``dt_s``, ``targets`` (``'explicit'``, ``'explicit-cubic'`` or ``'displacement'``),
        ``table``, ``status`` (of the run: ``'ok'``, or ``'aborted'`` by the
        table's interlock), ``roof_displacement_nrmse_pct``,
        ``roof_acceleration_nrmse_pct`` (None unless ``status`` is ``'ok'``).

    Examples
    --------
    >>> from stst.motions import synthetic_motion
    >>> rows = dt_study(synthetic_motion(seed=0, duration=2.0), dt_values=(1 / 256,), tables=("ideal",))
    >>> [(r["targets"], r["table"]) for r in rows]
    [('explicit', 'ideal'), ('explicit-cubic', 'ideal'), ('displacement', 'ideal')]
    """
    for table in tables:
        check_choice("tables", table, TABLES)
    fs = PAPER_FS_HZ
    ground = integrate(motion.scaled_to_pga(TABLE3_PGA_M_S2).resampled(1 / fs))
    record = (ground.acceleration.size - 1) / fs
    length = record if duration is None else min(duration, record)
    n_fast = int(np.floor(length * fs + 1e-9)) + 1
    exact = response(paper_whole_structure(), ground.acceleration[:n_fast], 1 / fs, method="exact")
    ref_d = exact.d[:, 2]
    ref_a = exact.absolute_acceleration[:, 2]
    runs = [(t, k, dt) for t in tables for k in TARGETS for dt in dt_values]
    lead = identified_delay("tvcm-vpf")
    rows = []
    for done, (table, targets, dt) in enumerate(runs, start=1):
        result = run_stst(
            ground,
            "tvcm-vpf",
            dt=dt,
            profile=TARGETS[targets],
            table="ideal" if table == "ideal" else "paper",
            lead_s=0.0 if table == "ideal" else lead,
            duration=length,
        )
        slow = result["slow"]
        step = int(round(dt * fs))
        m = slow.n_samples
        ok = result.summary["status"] == "ok"  # an aborted run has no error to quote
        rows.append(
            {
                "dt_s": dt,
                "targets": targets,
                "table": table,
                "status": result.summary["status"],
                "roof_displacement_nrmse_pct": metrics.normalised_rms_error(ref_d[::step][:m], slow["d_roof"])
                if ok
                else None,
                "roof_acceleration_nrmse_pct": metrics.normalised_rms_error(
                    ref_a[::step][:m], slow["abs_a_roof"]
                )
                if ok
                else None,
            }
        )
        if progress is not None:
            progress(done, len(runs))
    return rows
