"""The linear one-step map of a configured test, or why it has none.

:func:`loop_matrix_of` hands a built test's blocks to :func:`stst.stability.loop_matrix`
(the free STST's z_{i+1} = Φ z_i), after checking that the test is one the map describes:
the CDM, an FIR compensation block or none, a linear specimen unit on the table (the linear tank without
amplitude-dependent damping, the NSD tank, a rigid mass, an oscillator on the table: the unit's
declared :class:`~stst.forms.UnitForm`), a structure given by M, C and K. Anything else is refused with the reason, as is a test
outside the map's own scope (its errors are passed on). ``stst sweep`` records the spectral
radius of each run from it.

Examples
--------
>>> from stst.config import build, config_from_dict
>>> test = build(config_from_dict({"test": {"dt_s": 1 / 2048, "duration_s": 0.5},
...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "linear-tld", "units_on_table": 24},
...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}}))
>>> loop_matrix_of(test).shape
(28, 28)
>>> loop_matrix_of(build(config_from_dict({"test": {"dt_s": 1 / 2048, "duration_s": 0.5},
...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "shallow-water-tld"},
...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}})))
Traceback (most recent call last):
...
stst.errors.ParameterError: specimen.model: expected a linear model (the shallow-water tank is nonlinear: no one-step map), got 'shallow-water-tld'
"""

from __future__ import annotations

import numpy as np

from stst.errors import Described, ParameterError

__all__ = ["loop_matrix_of"]


def _refusal(test) -> ParameterError | None:
    config = test.config
    t, spec = config["test"], config["specimen"]
    if test.hybrid is None:
        return ParameterError("test.kind", '"stst" (an STT has no hybrid loop)', t["kind"])
    if t["integrator"] != "cdm":
        return ParameterError("test.integrator", '"cdm" (the one-step map is the CDM\'s)', t["integrator"])
    if t["compensation"] == "ats":
        expected = "an FIR block or none (ATS adapts: not time-invariant, no one-step map)"
        return ParameterError("test.compensation", expected, t["compensation"])
    if spec["model"] == "shallow-water-tld":
        expected = "a linear model (the shallow-water tank is nonlinear: no one-step map)"
        return ParameterError("specimen.model", expected, spec["model"])
    if spec["model"] == "linear-tld" and spec["amplitude_damping"] != 0:
        expected = "0 (amplitude-dependent damping is not linear)"
        return ParameterError("specimen.amplitude_damping", expected, spec["amplitude_damping"])
    if spec["model"] == "oscillator" and spec["attachment"] == "ground":
        expected = '"table" (a grounded oscillator is a force in the table\'s displacement: not in the map)'
        return ParameterError("specimen.attachment", expected, spec["attachment"])
    if config["structure"].get("kind") == "opensees":
        expected = "a structure given by M, C, K (OpenSees steps its own model)"
        return ParameterError("structure.kind", expected, Described("opensees"))
    if config["table"]["kind"] == "ideal":
        if config["table"]["derivatives"] != "commanded":
            expected = '"commanded" (the map\'s ideal table)'
            return ParameterError("table.derivatives", expected, config["table"]["derivatives"])
    return None


def loop_matrix_of(test) -> np.ndarray:
    """Φ of the configured test's free STST (:func:`stst.stability.loop_matrix`).

    Parameters
    ----------
    test : ConfiguredTest
        From :func:`stst.config.build`.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    ParameterError
        Naming the setting the map does not describe, or the map's own refusal.

    Examples
    --------
    >>> from stst.config import build, config_from_dict
    >>> from stst.control import spectral_radius
    >>> test = build(config_from_dict({"test": {"dt_s": 1 / 2048, "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "linear-tld", "units_on_table": 4,
    ...     "force_scale": 6.0, "measurement_table": True}, "table": {"kind": "paper"},
    ...     "controller": {"kind": "tvc"}, "motion": {"synthetic": True}}))
    >>> round(float(spectral_radius(loop_matrix_of(test))), 6)   # the paper's STST at Δt = 1/fs: stable
    0.999972
    """
    from stst.specimens import ForceMeasurementTable, Replicated, Scaled
    from stst.stability import loop_matrix

    refusal = _refusal(test)
    if refusal is not None:
        raise refusal
    config = test.config
    s, count, rigid = test.specimen, 1.0, 0.0
    while isinstance(s, Scaled):
        count, s = count * s.factor, s.specimen
    if isinstance(s, ForceMeasurementTable):
        subtracted = s.m_top_estimate + (s.shell_mass if s.subtract_shells else 0.0)
        rigid = count * (s.sensor_scale * (s.m_top + s.shell_mass) - subtracted)
        count, s = count * s.sensor_scale, s.specimen
    while isinstance(s, Replicated):
        count, s = count * s.n, s.specimen
    servo = config["table"]["kind"] != "ideal"
    return loop_matrix(
        test.frame,
        s,
        count,
        config["test"]["dt_s"],
        table=test.table if servo else None,
        controller=test.controller if servo else None,
        profile=config["test"]["profile"],
        latency_samples=config["test"]["latency_samples"],
        lead_s=config["test"]["lead_s"],
        rigid_mass=rigid,
        fs=None if servo else config["test"]["fs_hz"],
        compensation=test.hybrid.compensation,
    )
