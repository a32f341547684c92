"""Shaking table controllers and their analysis (paper §3).

Blocks (``reset()`` and ``step(reference, measurement) -> u_volts``):

* :class:`PIDController` — discrete PID on the displacement error (:mod:`.pid`);
* :class:`TVCController` — three-variable control, VPF when Kvf < 0 (:mod:`.tvc`).

Analysis (:mod:`.analysis`, built on python-control): continuous closed loop
(Eq. 11), equivalent characteristics (Eqs. 13–18), Routh, the discrete loop as
simulated and its sine response, stability checks. Design (:mod:`.design`):
gains from desired (k0, ω, ξ), feedforward that cancels the slow pole.

The analysis and design functions are imported on first use, so that
stepping a controller does not load python-control (nor matplotlib, which it
imports).

Gains are in laboratory units (V/mm, V/(mm/s), V/(mm/s²)); references and
measurements passed to the blocks are in SI.

Examples
--------
>>> from stst.control import TABLE1_GAINS, TVCController
>>> TVCController(TABLE1_GAINS, fs=2048.0).gains.kvf
-0.02
"""

from stst.control.pid import PAPER_PID_GAINS, PAPER_PID_VFF_GAINS, PIDController, PIDGains
from stst.control.tvc import TABLE1_GAINS, TVCController, TVCGains

__all__ = [
    "PIDGains",
    "PIDController",
    "PAPER_PID_GAINS",
    "PAPER_PID_VFF_GAINS",
    "TVCGains",
    "TVCController",
    "TABLE1_GAINS",
    "EquivalentCharacteristics",
    "RouthReport",
    "plant_tf",
    "closed_loop_tf",
    "equivalent_characteristics",
    "routh",
    "routh_first_column",
    "discrete_closed_loop",
    "sine_response",
    "continuous_sine_response",
    "spectral_radius",
    "check_closed_loop_stability",
    "check_same_rate",
    "open_loop",
    "gain_margin",
    "slow_pole",
    "feedforward_cancelling_slow_pole",
    "gains_for_characteristics",
    "make_controller",
]


_LAZY = {
    "stst.control.analysis": (
        "EquivalentCharacteristics",
        "RouthReport",
        "check_closed_loop_stability",
        "closed_loop_tf",
        "continuous_sine_response",
        "discrete_closed_loop",
        "equivalent_characteristics",
        "gain_margin",
        "open_loop",
        "plant_tf",
        "routh",
        "routh_first_column",
        "sine_response",
        "spectral_radius",
    ),
    "stst.control.design": ("feedforward_cancelling_slow_pole", "gains_for_characteristics", "slow_pole"),
}
_LAZY_NAMES = {name: module for module, names in _LAZY.items() for name in names}


def __getattr__(name: str):
    module = _LAZY_NAMES.get(name)
    if module is None:
        raise AttributeError(f"module 'stst.control' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY_NAMES))


def check_same_rate(table, controller) -> None:
    """Refuse a controller that runs at another rate than the table it drives.

    Always checked, even where an unstable loop is allowed: the loops step both
    once per sample, so a controller designed for another rate would be run at
    the wrong rate without anyone noticing.

    Parameters
    ----------
    table : ShakingTable
        Its ``fs`` is the loop's rate.
    controller : PIDController or TVCController

    Raises
    ------
    ParameterError
        Naming ``controller.fs``, the table's rate and the controller's.

    Examples
    --------
    >>> from stst.table import paper_table
    >>> check_same_rate(paper_table(), TVCController(TABLE1_GAINS, 2048.0))
    >>> check_same_rate(paper_table(), TVCController(TABLE1_GAINS, 1024.0))
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: controller.fs: expected the table's rate 2048 Hz, got 1024.0
    """
    from stst.errors import ParameterError

    if abs(controller.dt - table.dt) > 1e-12 * table.dt:
        raise ParameterError("controller.fs", f"the table's rate {table.fs:g} Hz", controller.fs)


def make_controller(gains, fs: float, *, command_limit_v: float | None = None):
    """The controller block for ``gains`` (PIDGains → PIDController, TVCGains → TVCController).

    Parameters
    ----------
    gains : PIDGains or TVCGains
    fs : float
        Sampling rate [Hz].
    command_limit_v : float or None, optional
        Output saturation [V].

    Returns
    -------
    PIDController or TVCController

    Examples
    --------
    >>> type(make_controller(PAPER_PID_GAINS, 2048.0)).__name__
    'PIDController'
    """
    if isinstance(gains, PIDGains):
        return PIDController(gains, fs, command_limit_v=command_limit_v)
    if isinstance(gains, TVCGains):
        return TVCController(gains, fs, command_limit_v=command_limit_v)
    from stst.errors import ParameterError

    raise ParameterError("gains", "a PIDGains or TVCGains", gains)
