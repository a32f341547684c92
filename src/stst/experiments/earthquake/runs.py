"""The runs of the paper's earthquake tests: one STST, one STT, and the delay an STST's command is led by.

Delay compensation: the table lags its command by a few milliseconds (TVCM-VPF,
about 7.7 ms at 2 Hz) or tens (PID), and this frame with its TLD is so lightly
damped (0.31 % and about 0.56 %) that an uncompensated STST drifts far from the
STT. As a laboratory would, each STST is run twice: as in the paper, and with
the command led by the loop's delay at 2 Hz identified from its sine response
(:func:`identified_delay`), extrapolated along the explicit targets
(:class:`~stst.hybrid.HybridTest`'s ``lead_s``; :func:`run_stst`).

The conventional shaking table test (STT) of the whole structure (frame + 24
tanks) runs on the same virtual table (:func:`run_stt`: exact for the linear
tanks, the frame and tank integrated as one ODE for the multimodal ones). The
substructures, table and sensors are those of
:mod:`stst.experiments.earthquake.presets`.

Examples
--------
>>> from stst.motions import integrate, synthetic_motion
>>> ground = integrate(synthetic_motion(seed=0, duration=0.5))
>>> run_stst(ground, lead_s=identified_delay("tvcm-vpf"), dt=1 / 256)["slow"].n_samples
129
"""

from __future__ import annotations

from collections.abc import Callable

from stst.control import discrete_closed_loop, make_controller, sine_response
from stst.errors import check_choice
from stst.experiments.earthquake.presets import (
    CONTROLLER_GAINS,
    PAPER_DT_S,
    TLD_MODELS,
    instrumented_table,
    paper_specimen,
    paper_tank_model,
    paper_whole_structure,
)
from stst.hybrid import HybridTest
from stst.ideal_table import IdealTable
from stst.motions import GroundKinematics
from stst.reference import shaking_table_test, shaking_table_test_ode
from stst.results import Result
from stst.structure import paper_frame
from stst.table import PAPER_FS_HZ, paper_table

__all__ = ["identified_delay", "run_stst", "run_stt"]


def identified_delay(controller: str, frequency_hz: float = 2.0) -> float:
    """Delay [s] of the virtual table under ``controller`` for a sine at ``frequency_hz``.

    From the sampled closed loop (python-control), as a sine test would measure it.

    Examples
    --------
    >>> round(identified_delay("tvcm-vpf") * 1e3, 1)
    7.7
    """
    check_choice("controller", controller, tuple(CONTROLLER_GAINS))
    loop = discrete_closed_loop(paper_table(), make_controller(CONTROLLER_GAINS[controller], PAPER_FS_HZ))
    return float(sine_response(loop, [frequency_hz])[1][0])


def _table(kind: str, profile: str, measurement: str, seed: int):
    if kind == "ideal":
        return IdealTable(PAPER_FS_HZ, "differenced" if profile in ("linear", "hold") else "commanded")
    return instrumented_table(measurement, seed)


def run_stst(
    ground: GroundKinematics,
    controller: str = "tvcm-vpf",
    *,
    dt: float = PAPER_DT_S,
    profile: str = "quadratic",
    table: str = "paper",
    lead_s: float = 0.0,
    tld_damping: float | None = None,
    tld_model: str = "multimodal",
    breaking_damping: float | None = None,
    measurement: str = "laboratory",
    seed: int = 0,
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Result:
    """One STST of the paper's frame and TLD on the virtual table.

    Parameters
    ----------
    ground : GroundKinematics
        Ground motion (baseline-corrected).
    controller : {'pid', 'tvcm-vpf'}
        Controller of the table (ignored for an ideal table).
    dt : float
        Integration step [s].
    profile : {'quadratic', 'linear', 'hold'}
        Command profile (explicit or displacement-only targets).
    table : {'paper', 'ideal'}
        The calibrated virtual table or an ideal one.
    lead_s : float
        Delay compensation [s] (see :class:`~stst.hybrid.HybridTest`).
    tld_damping : float, optional
        Sloshing damping ratio of the tanks (see :func:`~stst.experiments.earthquake.paper_tank_model`).
    tld_model : {'multimodal', 'linear'}
        The tank model (:data:`~stst.experiments.earthquake.TLD_MODELS`).
    breaking_damping : float, optional
        The multimodal tanks' breaking growth (see :func:`~stst.experiments.earthquake.paper_tank_model`).
    measurement : {'laboratory', 'ideal'}
        The sensors of the table and of the measurement table
        (:data:`~stst.experiments.earthquake.MEASUREMENTS`).
    seed : int
        Seed of the sensors' noise.
    duration : float, optional
        Test length [s].
    progress : callable, optional
        ``progress(done, total)``.

    Returns
    -------
    Result

    Examples
    --------
    >>> from stst.motions import integrate, synthetic_motion
    >>> r = run_stst(integrate(synthetic_motion(seed=0, duration=0.5)), dt=1 / 256)
    >>> r.config["controller"], r["slow"].n_samples
    ('tvcm-vpf', 129)
    """
    check_choice("controller", controller, tuple(CONTROLLER_GAINS))
    check_choice("table", table, ("paper", "ideal"))
    ctrl = None if table == "ideal" else make_controller(CONTROLLER_GAINS[controller], PAPER_FS_HZ)
    test = HybridTest(
        paper_frame(),
        paper_specimen(
            damping_ratio=tld_damping,
            tld_model=tld_model,
            breaking_damping=breaking_damping,
            measurement=measurement,
            seed=seed,
        ),
        _table(table, profile, measurement, seed),
        ctrl,
        dt=dt,
        profile=profile,
        lead_s=lead_s,
    )
    result = test.run(ground, duration=duration, progress=progress)
    result.config.update(
        {
            "controller": None if table == "ideal" else controller,
            "table": table,
            "tld_model": tld_model,
            "measurement": measurement,
        }
    )
    return result


def run_stt(
    ground: GroundKinematics,
    controller: str = "tvcm-vpf",
    *,
    tld_damping: float | None = None,
    tld_model: str = "multimodal",
    breaking_damping: float | None = None,
    measurement: str = "laboratory",
    seed: int = 0,
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Result:
    """The conventional shaking table test of the whole structure (frame + 24 tanks) on the virtual table.

    With the linear tanks the whole structure is one linear Structure, advanced
    exactly (:func:`~stst.reference.shaking_table_test`); with the multimodal
    ones the frame and a tank are integrated as one ODE on the table's true
    motion (:func:`~stst.reference.shaking_table_test_ode`: RK4 with a
    convergence check). ``config["stt_reference"]`` says which, with the
    relative change of the roof displacement when the integration is refined
    (0 for the exact linear step).

    Parameters
    ----------
    ground : GroundKinematics
        The ground motion the table reproduces.
    controller : {'pid', 'pid-vff', 'tvcm-vpf'}
        The table's controller.
    tld_damping, tld_model, breaking_damping, measurement, seed, duration, progress
        As for :func:`run_stst`.

    Examples
    --------
    >>> from stst.motions import integrate, synthetic_motion
    >>> r = run_stt(integrate(synthetic_motion(seed=0, duration=1.0)))
    >>> "abs_a_roof" in r["fast"].signals, r.config["stt_reference"]["method"]
    (True, 'RK4')
    """
    check_choice("controller", controller, tuple(CONTROLLER_GAINS))
    check_choice("tld_model", tld_model, TLD_MODELS)
    ctrl = make_controller(CONTROLLER_GAINS[controller], PAPER_FS_HZ)
    table = instrumented_table(measurement, seed)
    tank = paper_tank_model(tld_model, damping_ratio=tld_damping, breaking_damping=breaking_damping)
    if tld_model == "linear":
        result = shaking_table_test(
            paper_whole_structure(damping_ratio=tld_damping),
            table,
            ctrl,
            ground,
            duration=duration,
            progress=progress,
        )
        result.config["stt_reference"] = {
            "method": "exact (linear whole structure, first-order hold)",
            "rel_change_on_refinement": 0.0,
        }
    else:
        result = shaking_table_test_ode(
            paper_frame(), tank, 24, table, ctrl, ground, duration=duration, progress=progress
        )
    result.config.update({"controller": controller, "tld_model": tld_model, "measurement": measurement})
    return result
