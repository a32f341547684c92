"""The summary of a run: peak interface response and the table's tracking of its reference."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from stst.errors import ParameterError

if TYPE_CHECKING:
    from stst.config.build import ConfiguredTest


def run_summary(test: ConfiguredTest, result) -> dict[str, Any]:
    """The summary of a configured test's run: peak interface response and tracking of the reference.

    Parameters
    ----------
    test : ConfiguredTest
        The test that ran (:func:`~stst.config.build`).
    result : Result
        Its signals, with ``config["run"]`` and the loop's ``summary``
        (``status``, ``abort``, ``peak_table_displacement_m``).

    Returns
    -------
    dict
        ``kind``, ``duration_s``, ``interface`` (the label of the interface
        DOF), its peak displacement [m] and absolute acceleration [m/s²], the
        table's peak acceleration [m/s²], the motion's PGA [m/s²], the loop's
        summary, and the amplitude deviation, correlation and normalised RMS
        error [%] of the table's displacement and acceleration against the
        target (stst) or command (stt): None when the run was not ``ok`` or
        the reference is identically zero.

    Examples
    --------
    >>> from stst.config import config_from_dict
    >>> from stst.config.build import build
    >>> cfg = config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    ...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}})
    >>> test = build(cfg)
    >>> summary = run_summary(test, test.run())
    >>> summary["kind"], summary["status"], round(summary["tracking_d_correlation_pct"], 6)
    ('stst', 'ok', 100.0)
    """
    from stst.metrics import amplitude_deviation, correlation, normalised_rms_error

    label = test.frame.labels[test.frame.interface_dof].replace(" ", "_")
    hybrid = test.hybrid is not None
    slow = result["slow"] if hybrid else result["fast"]
    fast = result["fast"]
    ref = "target" if hybrid else "command"
    summary: dict[str, Any] = {
        "kind": test.config["test"]["kind"],
        "duration_s": result.config["run"]["duration_s"],
        "interface": label,
        "peak_interface_d_m": float(np.max(np.abs(slow[f"d_{label}"]))),
        "peak_interface_abs_a_m_s2": float(np.max(np.abs(slow[f"abs_a_{label}"]))),
        "peak_table_a_m_s2": float(np.max(np.abs(fast["table_a"]))),
        "motion_pga_m_s2": test.motion.pga,
        **result.summary,  # status, abort, peak_table_displacement_m from the loop
    }
    ok = result.summary["status"] == "ok"
    for short, channel in (("d", "d"), ("a", "a")):
        r, y = fast[f"{ref}_{channel}"], fast[f"table_{channel}"]
        try:
            if not ok:  # an aborted or diverged test has no tracking to quote
                raise ParameterError("status", "ok", result.summary["status"])
            summary[f"tracking_{short}_amplitude_deviation_pct"] = amplitude_deviation(r, y)
            summary[f"tracking_{short}_correlation_pct"] = correlation(r, y)
            summary[f"tracking_{short}_nrmse_pct"] = normalised_rms_error(r, y)
        except ParameterError:  # not ok, or a reference that is identically zero: no tracking to measure
            summary[f"tracking_{short}_amplitude_deviation_pct"] = None
            summary[f"tracking_{short}_correlation_pct"] = None
            summary[f"tracking_{short}_nrmse_pct"] = None
    return summary
