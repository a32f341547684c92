"""The paper's earthquake tests: Table 3 (STST, PID vs TVCM-VPF) and Table 4 (STST vs STT).

Setup shared by both (paper §4.2–4.4, with the choices we had to make):

* numerical substructure: the paper's 3-storey frame (:func:`~stst.structure.paper_frame`),
  integrated by the explicit CDM at Δt = 1/2048 s, the rate of the paper's
  calculation editor (:data:`PAPER_DT_S`), explicit targets (Eqs. 5–9);
* physical substructure: 4 tanks of the paper's TLD (linear multimodal model,
  :class:`~stst.specimens.LinearTLD`) on the force measurement table, the
  measured shear × 6 fed back (24 tanks). The tank shells are subtracted in the
  measurement (``subtract_shells=True``): the frame's roof mass M_N[2,2] already
  carries the TLD hardware (paper §4.1), so only the water is the specimen;
* table: the calibrated virtual table (:func:`~stst.table.paper_table`) with the
  PID or the TVCM-VPF controller (Table 1 gains);
* records: El Centro 1940 NS (the classic 0.02 s version) and Taft 1952 N21E,
  scaled to the paper's PGA, baseline-corrected (:func:`~stst.motions.integrate`).

Delay compensation: the table lags its command by a few milliseconds (TVCM-VPF,
about 7.7 ms at 2 Hz) or tens (PID), and this frame with its TLD is so lightly
damped (0.31 % and about 0.5 %) that an uncompensated STST drifts far from the
STT. As a laboratory would, each STST is run twice: as in the paper, and with
the command led by the loop's delay at 2 Hz identified from its sine response
(:func:`identified_delay`), extrapolated along the explicit targets
(:class:`~stst.hybrid.HybridTest`'s ``lead_s``).

Table 3 compares the table's target (the interface's absolute motion) with its
measured response. Table 4 compares the roof response (relative displacement,
absolute acceleration) of the STST with that of the conventional shaking table
test (STT) of the whole structure (frame + 24 tanks) on the same virtual table;
as in the paper, the STST's ground input is the STT's *measured* table
acceleration.

Examples
--------
>>> motions = paper_motions(None)
>>> sorted(motions), motions["el_centro"].name
(['el_centro', 'taft'], 'synthetic stand-in for El Centro 1940 NS (seed 1)')
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stst import metrics
from stst.control import (
    PAPER_PID_GAINS,
    PAPER_PID_VFF_GAINS,
    TABLE1_GAINS,
    discrete_closed_loop,
    make_controller,
    sine_response,
)
from stst.errors import ParameterError, check_choice
from stst.hybrid import HybridTest
from stst.ideal_table import IdealTable
from stst.motions import GroundKinematics, GroundMotion, integrate, load_motion, synthetic_motion
from stst.reference import shaking_table_test, structure_with_tld
from stst.results import Result
from stst.specimens import LinearTLD, paper_measurement_table, paper_tank
from stst.structure import Structure, paper_frame
from stst.table import PAPER_FS_HZ, paper_table

__all__ = [
    "PAPER_DT_S",
    "TABLE3_PGA_M_S2",
    "TABLE4_PGA_M_S2",
    "RECORD_FILES",
    "RECORD_NAMES",
    "PAPER_TABLE3",
    "PAPER_TABLE4",
    "CONTROLLER_GAINS",
    "COMPENSATIONS",
    "paper_motions",
    "paper_specimen",
    "paper_whole_structure",
    "identified_delay",
    "run_stst",
    "run_stt",
    "DIVERGENCE_FACTOR",
    "TrackingRow",
    "outcome",
    "table3",
    "table4",
    "TLD_DAMPING_RATIOS",
    "tld_damping_sensitivity",
    "loop_stability",
]

PAPER_DT_S = 1.0 / 2048.0
"""Integration step of the paper's STST: its calculation editor ran at 2048 Hz (§4.2.2)."""

TABLE3_PGA_M_S2 = 0.35
TABLE4_PGA_M_S2 = 0.70

RECORD_FILES = {
    "el_centro": "elcentro_1940_ns_peknold_dt002.AT2",
    "taft": "taft_1952_n21e_RSN15_KERN_TAF021.AT2",
}
"""The records used for each earthquake, looked up by file name in the motions folder."""

RECORD_NAMES = {"el_centro": "El Centro 1940 NS", "taft": "Taft 1952 N21E"}
"""The name of each earthquake as the paper gives it (a synthetic stand-in is named after it)."""

PAPER_TABLE3 = [
    {
        "controller": "pid",
        "response": "displacement",
        "amplitude_deviation_pct": 1.71,
        "correlation_pct": 98.62,
    },
    {
        "controller": "pid",
        "response": "acceleration",
        "amplitude_deviation_pct": 6.47,
        "correlation_pct": 67.73,
    },
    {
        "controller": "tvcm-vpf",
        "response": "displacement",
        "amplitude_deviation_pct": 1.52,
        "correlation_pct": 99.88,
    },
    {
        "controller": "tvcm-vpf",
        "response": "acceleration",
        "amplitude_deviation_pct": 6.61,
        "correlation_pct": 90.22,
    },
]
"""The paper's Table 3 (El Centro, PGA 0.35 m/s², table command vs response)."""

PAPER_TABLE4 = [
    {
        "earthquake": "el_centro",
        "response": "displacement",
        "amplitude_deviation_pct": 4.48,
        "correlation_pct": 97.39,
    },
    {
        "earthquake": "el_centro",
        "response": "acceleration",
        "amplitude_deviation_pct": 11.38,
        "correlation_pct": 66.21,
    },
    {
        "earthquake": "taft",
        "response": "displacement",
        "amplitude_deviation_pct": 12.17,
        "correlation_pct": 92.03,
    },
    {
        "earthquake": "taft",
        "response": "acceleration",
        "amplitude_deviation_pct": 4.82,
        "correlation_pct": 65.47,
    },
]
"""The paper's Table 4 (STST vs STT, top floor, PGA 0.70 m/s², TVCM-VPF)."""

CONTROLLER_GAINS = {"pid": PAPER_PID_GAINS, "pid-vff": PAPER_PID_VFF_GAINS, "tvcm-vpf": TABLE1_GAINS}
"""The gains of each controller in the earthquake tests.

``'pid'`` is the paper's PID as calibrated on the sine tests (48 ms at 2 Hz);
``'pid-vff'`` adds the ideal velocity feedforward 1/Kv of an integrating plant,
the compensation the paper's §4.3 mentions for its PID STST; ``'tvcm-vpf'`` is
Table 1."""

COMPENSATIONS = ("none", "delay")
"""Each STST runs as in the paper (``'none'``) and with the identified delay compensated (``'delay'``)."""


def paper_motions(folder: str | Path | None) -> dict[str, GroundMotion]:
    """The El Centro and Taft records from ``folder`` (else ``$STST_MOTIONS``), else synthetic stand-ins.

    Parameters
    ----------
    folder : str or pathlib.Path or None
        Folder holding the files of :data:`RECORD_FILES`.

    Returns
    -------
    dict of str to GroundMotion
        Keys ``'el_centro'`` and ``'taft'``; a missing file is replaced by a seeded
        synthetic motion named ``'synthetic stand-in for El Centro 1940 NS (seed 1)'``
        whose ``source`` says which file was not found.

    Raises
    ------
    ParameterError
        If ``folder`` is given but is not a folder.

    Examples
    --------
    >>> paper_motions("no/such/folder")
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: motions: expected a folder holding the records, got 'no/such/folder'
    """
    if folder is None and os.environ.get("STST_MOTIONS"):
        folder = os.environ["STST_MOTIONS"]
    if folder is not None and not Path(folder).is_dir():
        raise ParameterError("motions", "a folder holding the records", str(folder))
    motions = {}
    for seed, (key, name) in enumerate(RECORD_FILES.items()):
        path = None if folder is None else Path(folder) / name
        if path is not None and path.is_file():
            motions[key] = load_motion(path)
        else:
            synthetic = synthetic_motion(seed=seed + 1, duration=30.0)
            motions[key] = GroundMotion(
                synthetic.acceleration,
                synthetic.dt,
                name=f"synthetic stand-in for {RECORD_NAMES[key]} (seed {seed + 1})",
                source=f"synthetic (seed {seed + 1}); {name} not found",
            )
    return motions


def _tank_model(n_modes: int, damping_ratio: float | None) -> LinearTLD:
    return LinearTLD(paper_tank(), n_modes=n_modes, damping_ratios=damping_ratio)


def paper_specimen(n_modes: int = 10, damping_ratio: float | None = None):
    """4 linear TLD tanks on the paper's force measurement table, measured shear × 6.

    Parameters
    ----------
    n_modes : int
        Sloshing modes per tank.
    damping_ratio : float, optional
        Damping ratio of every sloshing mode; the laminar boundary-layer value of
        :class:`~stst.specimens.LinearTLD` (about 0.5 %) by default.

    Returns
    -------
    stst.specimens.Scaled

    Examples
    --------
    >>> s = paper_specimen()
    >>> s.factor, round(s.mass, 2)
    (6.0, 69.64)
    """
    return paper_measurement_table(unit=_tank_model(n_modes, damping_ratio), subtract_shells=True)


def paper_whole_structure(n_modes: int = 10, damping_ratio: float | None = None) -> Structure:
    """The whole structure of the STT: the paper's frame with 24 linear TLD tanks on its roof.

    ``damping_ratio`` as in :func:`paper_specimen`.

    Examples
    --------
    >>> paper_whole_structure(n_modes=2).n_dof
    5
    """
    return structure_with_tld(paper_frame(), _tank_model(n_modes, damping_ratio), 24)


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


def _table(kind: str, profile: str):
    if kind == "ideal":
        return IdealTable(PAPER_FS_HZ, "differenced" if profile in ("linear", "hold") else "commanded")
    return paper_table()


def run_stst(
    ground: GroundKinematics,
    controller: str = "tvcm-vpf",
    *,
    dt: float = PAPER_DT_S,
    profile: str = "quadratic",
    table: str = "paper",
    lead_s: float = 0.0,
    tld_damping: float | None = None,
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
        Sloshing damping ratio of the tanks (see :func:`paper_specimen`).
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
        paper_specimen(damping_ratio=tld_damping),
        _table(table, profile),
        ctrl,
        dt=dt,
        profile=profile,
        lead_s=lead_s,
    )
    result = test.run(ground, duration=duration, progress=progress)
    result.config.update({"controller": None if table == "ideal" else controller, "table": table})
    return result


def run_stt(
    ground: GroundKinematics,
    controller: str = "tvcm-vpf",
    *,
    tld_damping: float | None = None,
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Result:
    """The conventional shaking table test of the whole structure on the virtual table.

    ``tld_damping`` as in :func:`paper_specimen`.

    Examples
    --------
    >>> from stst.motions import integrate, synthetic_motion
    >>> r = run_stt(integrate(synthetic_motion(seed=0, duration=1.0)))
    >>> "abs_a_roof" in r["fast"].signals
    True
    """
    check_choice("controller", controller, tuple(CONTROLLER_GAINS))
    ctrl = make_controller(CONTROLLER_GAINS[controller], PAPER_FS_HZ)
    result = shaking_table_test(
        paper_whole_structure(damping_ratio=tld_damping),
        paper_table(),
        ctrl,
        ground,
        duration=duration,
        progress=progress,
    )
    result.config.update({"controller": controller})
    return result


@dataclass(frozen=True)
class TrackingRow:
    """Amplitude deviation, correlation and NRMSE of one response against its reference, and the run's outcome.

    The metrics are None unless ``status`` is ``"ok"``: a run that the
    interlock aborted, or that diverged from its reference, has no metric to
    quote.

    Examples
    --------
    >>> TrackingRow("displacement", 1.0, 99.0, 5.0).to_dict()["correlation_pct"]
    99.0
    """

    response: str
    amplitude_deviation_pct: float | None
    correlation_pct: float | None
    nrmse_pct: float | None
    status: str = "ok"
    abort: dict | None = None
    peak_table_displacement_m: float | None = None

    def to_dict(self) -> dict:
        """As a JSON-ready dict."""
        return {
            "response": self.response,
            "amplitude_deviation_pct": self.amplitude_deviation_pct,
            "correlation_pct": self.correlation_pct,
            "nrmse_pct": self.nrmse_pct,
            "status": self.status,
            "abort": self.abort,
            "peak_table_displacement_m": self.peak_table_displacement_m,
        }


def outcome(run: Result, peak: float, reference_peak: float, label: str = "STST") -> dict:
    """How a run ended, judged against physics: its interlock, then its reference response.

    Parameters
    ----------
    run : Result
        The run (its ``summary`` from the loop: ``status``, ``abort``,
        ``peak_table_displacement_m``).
    peak : float
        Peak of the run's response that is compared [any unit].
    reference_peak : float
        Peak of the same response of the reference (STT or whole structure).
    label : str
        Which run this is, recorded in ``abort["run"]``.

    Returns
    -------
    dict
        ``status`` (``"aborted"`` if the interlock tripped; ``"diverged"`` if
        the loop diverged or the peak exceeds :data:`DIVERGENCE_FACTOR` times
        the reference's; else ``"ok"``), ``abort``, ``peak_table_displacement_m``.

    Examples
    --------
    >>> from stst.results import Result
    >>> run = Result({}, summary={"status": "ok", "abort": None, "peak_table_displacement_m": 0.2})
    >>> outcome(run, 50.0, 1.0)["status"]
    'diverged'
    """
    s = run.summary
    status = s.get("status", "ok")
    if status == "ok" and not peak <= DIVERGENCE_FACTOR * reference_peak:
        status = "diverged"
    abort = None if s.get("abort") is None else {**s["abort"], "run": label}
    return {"status": status, "abort": abort, "peak_table_displacement_m": s.get("peak_table_displacement_m")}


def _row(response: str, reference: np.ndarray, value: np.ndarray, result: dict) -> TrackingRow:
    if result["status"] != "ok":
        return TrackingRow(response, None, None, None, **result)
    return TrackingRow(
        response,
        metrics.amplitude_deviation(reference, value),
        metrics.correlation(reference, value),
        metrics.normalised_rms_error(reference, value),
        **result,
    )


def _whole_structure_peak(ground: GroundKinematics, duration: float | None) -> float:
    """Peak roof displacement of the whole structure (frame + 24 tanks), exact, at Δt = 1/2048 s."""
    from stst.integrators import response

    t = np.arange(int(np.floor(ground.run_length(duration) / PAPER_DT_S + 1e-9)) + 1) * PAPER_DT_S
    whole = paper_whole_structure()
    roof = whole.labels.index("roof")
    return float(np.max(np.abs(response(whole, ground.at(t)[0], PAPER_DT_S, method="exact").d[:, roof])))


def table3(
    motion: GroundMotion,
    *,
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict], dict[str, Result]]:
    """Table 3: STST under El Centro at 0.35 m/s², table target vs measured response, PID and TVCM-VPF.

    Parameters
    ----------
    motion : GroundMotion
        The El Centro record (scaled here to :data:`TABLE3_PGA_M_S2`).
    duration : float, optional
        Length of each run [s]; the record's by default.
    progress : callable, optional
        ``progress(done, total)`` over the integration steps of each run.

    Returns
    -------
    rows : list of dict
        Keys ``controller``, ``compensation`` (``'none'`` as in the paper, or
        ``'delay'``), ``lead_ms``, ``response``, ``amplitude_deviation_pct``,
        ``correlation_pct``, ``nrmse_pct`` (None unless ``status`` is ``'ok'``),
        ``status``, ``abort``, ``peak_table_displacement_m``. A run is judged
        by the table's interlock and against the exact response of the whole
        structure (:func:`outcome`: roof displacement).
    results : dict of str to Result
        The runs, keyed ``'<controller>_<compensation>'``.

    Examples
    --------
    >>> from stst.motions import synthetic_motion
    >>> rows, runs = table3(synthetic_motion(seed=0, duration=0.3))
    >>> sorted(runs)
    ['pid-vff_delay', 'pid-vff_none', 'pid_delay', 'pid_none', 'tvcm-vpf_delay', 'tvcm-vpf_none']
    """
    ground = integrate(motion.scaled_to_pga(TABLE3_PGA_M_S2))
    reference_peak = _whole_structure_peak(ground, duration)
    rows, results = [], {}
    for controller in CONTROLLER_GAINS:
        for compensation in COMPENSATIONS:
            lead = identified_delay(controller) if compensation == "delay" else 0.0
            result = run_stst(ground, controller, lead_s=lead, duration=duration, progress=progress)
            fast = result["fast"]
            judged = outcome(result, float(np.max(np.abs(result["slow"]["d_roof"]))), reference_peak)
            for response, target, measured in (
                ("displacement", "target_d", "table_d"),
                ("acceleration", "target_a", "table_a"),
            ):
                row = _row(response, fast[target], fast[measured], judged).to_dict()
                rows.append(
                    {"controller": controller, "compensation": compensation, "lead_ms": 1e3 * lead, **row}
                )
            result.config.update(_describe("table 3", motion, TABLE3_PGA_M_S2, compensation, lead))
            results[f"{controller}_{compensation}"] = result
    return rows, results


def _describe(test: str, motion: GroundMotion, pga: float, compensation: str, lead: float) -> dict:
    return {
        "experiment": test,
        "record": motion.name,
        "record_source": motion.source,
        "pga_m_s2": pga,
        "compensation": compensation,
        "lead_s": lead,
        "structure": "paper frame (paper §4.2.2)",
        "specimen": "4 linear TLD tanks on the force measurement table, shells subtracted, x 6",
        "stt_structure": "paper frame + 24 linear TLD tanks" if "STT" in test else None,
    }


DIVERGENCE_FACTOR = 10.0
"""A run whose peak response exceeds this multiple of its reference's peak is ``diverged``."""


def _stst_vs_stt(stt: Result, stst: Result) -> list[TrackingRow]:
    step = int(round(stst["slow"].dt / stt["fast"].dt))
    ref_d = stt["fast"]["d_roof"][::step]
    ref_a = stt["fast"]["abs_a_roof"][::step]
    n = min(ref_d.size, stst["slow"].n_samples)
    peak, ref_peak = float(np.max(np.abs(stst["slow"]["d_roof"]))), float(np.max(np.abs(ref_d)))
    judged = outcome(stst, peak, ref_peak)
    if stt.summary.get("status", "ok") != "ok":  # no reference to compare with
        judged = outcome(stt, 0.0, 1.0, "STT")
    return [
        _row("displacement", ref_d[:n], stst["slow"]["d_roof"][:n], judged),
        _row("acceleration", ref_a[:n], stst["slow"]["abs_a_roof"][:n], judged),
    ]


def table4(
    motions: dict[str, GroundMotion],
    *,
    controllers: tuple[str, ...] = ("tvcm-vpf", "pid", "pid-vff"),
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict], dict[str, Result]]:
    """Table 4: STST vs STT of the top floor at 0.70 m/s², for each record and controller.

    For each record and controller the STT runs first; its measured table
    acceleration, baseline-corrected, is the STST's ground input.

    Parameters
    ----------
    motions : dict of str to GroundMotion
        ``'el_centro'`` and ``'taft'`` (scaled here to :data:`TABLE4_PGA_M_S2`).
    controllers : tuple of str
        Controllers to run (TVCM-VPF is the paper's; PID is reported beside it).
    duration : float, optional
        Length of each run [s]; the record's by default.
    progress : callable, optional
        ``progress(done, total)`` over each run.

    Returns
    -------
    rows : list of dict
        Keys ``earthquake``, ``controller``, ``compensation``, ``lead_ms``,
        ``response``, ``amplitude_deviation_pct``, ``correlation_pct``,
        ``nrmse_pct`` (None unless ``status`` is ``'ok'``), ``status``,
        ``abort`` and ``peak_table_displacement_m`` (of the STST's table). A
        row is judged by the interlock of the STST's table and of the STT's,
        and against the STT's roof displacement (:func:`outcome`).
    results : dict of str to Result
        Keyed ``'<earthquake>_<controller>_stt'`` and
        ``'<earthquake>_<controller>_<compensation>_stst'``.

    Examples
    --------
    >>> from stst.motions import synthetic_motion
    >>> rows, runs = table4({"el_centro": synthetic_motion(seed=0, duration=0.3)}, controllers=("tvcm-vpf",))
    >>> len(rows), sorted(runs)[0]
    (4, 'el_centro_tvcm-vpf_delay_stst')
    """
    rows, results = [], {}
    for quake, motion in motions.items():
        ground = integrate(motion.scaled_to_pga(TABLE4_PGA_M_S2))
        for controller in controllers:
            stt = run_stt(ground, controller, duration=duration, progress=progress)
            table_a = stt["fast"]["table_a"]
            measured = integrate(GroundMotion(table_a, stt["fast"].dt, name=f"STT table ({quake})"))
            stt.config.update(_describe("table 4 (STT)", motion, TABLE4_PGA_M_S2, "none", 0.0))
            results[f"{quake}_{controller}_stt"] = stt
            for compensation in COMPENSATIONS:
                lead = identified_delay(controller) if compensation == "delay" else 0.0
                stst = run_stst(measured, controller, lead_s=lead, progress=progress)
                for row in _stst_vs_stt(stt, stst):
                    rows.append(
                        {
                            "earthquake": quake,
                            "controller": controller,
                            "compensation": compensation,
                            "lead_ms": 1e3 * lead,
                            **row.to_dict(),
                        }
                    )
                stst.config.update(_describe("table 4 (STST)", motion, TABLE4_PGA_M_S2, compensation, lead))
                results[f"{quake}_{controller}_{compensation}_stst"] = stst
    return rows, results


TLD_DAMPING_RATIOS = (0.02, 0.05)
"""Sloshing damping ratios of the sensitivity study (the linear model's laminar value is about 0.5 %)."""


def tld_damping_sensitivity(
    motions: dict[str, GroundMotion],
    *,
    damping_ratios: tuple[float, ...] = TLD_DAMPING_RATIOS,
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict]:
    """Table 4 under TVCM-VPF without compensation, with more damping in the tanks.

    At the test amplitudes the linear model's wave exceeds its small-amplitude
    range (it warns), where a real tank dissipates far more than the laminar
    boundary layer; this shows how much the STST-vs-STT agreement depends on it.

    Parameters
    ----------
    motions : dict of str to GroundMotion
        As for :func:`table4`.
    damping_ratios : tuple of float
        Sloshing damping ratios to try.
    duration : float, optional
        Length of each run [s].
    progress : callable, optional
        ``progress(done, total)``.

    Returns
    -------
    list of dict
        Keys ``earthquake``, ``tld_damping_ratio`` and those of :func:`table4`'s
        rows from ``response`` on.

    Examples
    --------
    >>> from stst.motions import synthetic_motion
    >>> rows = tld_damping_sensitivity({"taft": synthetic_motion(seed=2, duration=0.3)}, damping_ratios=(0.05,))
    >>> [(r["earthquake"], r["tld_damping_ratio"], r["response"]) for r in rows]
    [('taft', 0.05, 'displacement'), ('taft', 0.05, 'acceleration')]
    """
    rows = []
    for quake, motion in motions.items():
        ground = integrate(motion.scaled_to_pga(TABLE4_PGA_M_S2))
        for zeta in damping_ratios:
            stt = run_stt(ground, tld_damping=zeta, duration=duration, progress=progress)
            measured = integrate(
                GroundMotion(stt["fast"]["table_a"], stt["fast"].dt, name=f"STT table ({quake})")
            )
            stst = run_stst(measured, tld_damping=zeta, progress=progress)
            for row in _stst_vs_stt(stt, stst):
                rows.append({"earthquake": quake, "tld_damping_ratio": zeta, **row.to_dict()})
    return rows


def loop_stability(damping_ratios: tuple[float | None, ...] = (None, *TLD_DAMPING_RATIOS)) -> list[dict]:
    """Stability of the paper's STST loop (Δt = 1/2048 s) for each table, controller and sloshing damping.

    From the one-step map of :mod:`stst.stability`: spectral radius and the growth
    rate ln(ρ)·fs of the least damped free vibration of the coupled test
    (negative: it decays).

    Parameters
    ----------
    damping_ratios : tuple of float or None
        Sloshing damping ratios (None: the linear model's laminar value).

    Returns
    -------
    list of dict
        Keys ``table`` (``'ideal'`` or the controller), ``compensation``,
        ``tld_damping_ratio``, ``spectral_radius``, ``growth_rate_per_s``, ``stable``.

    Examples
    --------
    >>> rows = loop_stability(damping_ratios=(0.05,))
    >>> [(r["table"], r["stable"]) for r in rows][:2]
    [('ideal', True), ('pid', True)]
    """
    from stst.control import spectral_radius
    from stst.stability import loop_matrix

    rows = []
    for zeta in damping_ratios:
        tank = _tank_model(10, zeta)
        cases = [("ideal", "none", {})]
        for controller in CONTROLLER_GAINS:
            for compensation in COMPENSATIONS:
                lead = identified_delay(controller) if compensation == "delay" else 0.0
                ctrl = make_controller(CONTROLLER_GAINS[controller], PAPER_FS_HZ)
                cases.append(
                    (controller, compensation, {"table": paper_table(), "controller": ctrl, "lead_s": lead})
                )
        for table, compensation, options in cases:
            rho = spectral_radius(loop_matrix(paper_frame(), tank, 24, PAPER_DT_S, **options))
            rows.append(
                {
                    "table": table,
                    "compensation": compensation,
                    "tld_damping_ratio": float(tank.damping_ratios[0]),
                    "spectral_radius": rho,
                    "growth_rate_per_s": float(np.log(rho) * PAPER_FS_HZ),
                    "stable": bool(rho < 1.0),
                }
            )
    return rows
