"""The tables of the paper's earthquake tests: Table 3 (STST, PID vs TVCM-VPF) and Table 4 (STST vs STT).

Table 3 (:func:`table3`) compares the table's target (the interface's absolute
motion) with its measured response. Table 4 (:func:`table4`) compares the roof
response (relative displacement, absolute acceleration) of the STST with that
of the conventional shaking table test (STT) of the whole structure (frame + 24
tanks) on the same virtual table (:func:`compare_with_stt`); as in the paper,
the STST's ground input is the STT's *measured* table acceleration. Each row is
a :class:`TrackingRow`, its run judged by the table's interlock and against its
reference response (:func:`outcome`, :data:`DIVERGENCE_FACTOR`);
:func:`stt_reference` says how the STTs were integrated. The runs are those of
:mod:`stst.experiments.earthquake.runs`.

Examples
--------
>>> TrackingRow("acceleration", None, None, None, status="diverged").to_dict()["status"]
'diverged'
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from stst import metrics
from stst.errors import check_choice
from stst.experiments.earthquake.presets import (
    COMPENSATIONS,
    CONTROLLER_GAINS,
    PAPER_DT_S,
    TABLE3_PGA_M_S2,
    TABLE4_PGA_M_S2,
    TLD_MODELS,
    paper_whole_structure,
)
from stst.experiments.earthquake.runs import identified_delay, run_stst, run_stt
from stst.motions import GroundKinematics, GroundMotion, integrate
from stst.plots import strong_motion_window
from stst.results import Result

__all__ = [
    "DIVERGENCE_FACTOR",
    "TrackingRow",
    "outcome",
    "compare_with_stt",
    "table3",
    "table4",
    "stt_reference",
]

DIVERGENCE_FACTOR = 10.0
"""A run whose peak response exceeds this multiple of its reference's peak is ``diverged``."""


@dataclass(frozen=True)
class TrackingRow:
    """Amplitude deviation, correlation and NRMSE of one response against its reference, and the run's outcome.

    The metrics are None unless ``status`` is ``"ok"``: a run that the
    interlock aborted, or that diverged from its reference, has no metric to
    quote. ``strong_motion_window_s`` and ``strong_motion_correlation_pct``
    (Table 4's rows) give the correlation over the record's strong motion as well
    (:func:`compare_with_stt`); they appear in :meth:`to_dict` only when set.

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
    strong_motion_window_s: tuple[float, float] | None = None
    strong_motion_correlation_pct: float | None = None

    def to_dict(self) -> dict:
        """As a JSON-ready dict."""
        out = {
            "response": self.response,
            "amplitude_deviation_pct": self.amplitude_deviation_pct,
            "correlation_pct": self.correlation_pct,
            "nrmse_pct": self.nrmse_pct,
            "status": self.status,
            "abort": self.abort,
            "peak_table_displacement_m": self.peak_table_displacement_m,
        }
        if self.strong_motion_window_s is not None:
            out["strong_motion_window_s"] = list(self.strong_motion_window_s)
            out["strong_motion_correlation_pct"] = self.strong_motion_correlation_pct
        return out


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


def compare_with_stt(stt: Result, stst: Result) -> list[TrackingRow]:
    """The roof response of an STST against its STT: displacement and acceleration rows of Table 4.

    The STT's signals (at the table's rate) are taken at the STST's steps; the
    rows are judged by both runs' outcomes (:func:`outcome`). Each row also gives
    the correlation over the strong motion, the significant duration (5–95 % of
    ∫a² dt) of the STT's table acceleration
    (:func:`~stst.plots.strong_motion_window`): the records' quiet tails, where
    the structure rings down freely, are where a slowly unstable loop drifts.

    Parameters
    ----------
    stt, stst : Result
        The reference test (:func:`~stst.experiments.earthquake.run_stt`) and the
        substructure test (:func:`~stst.experiments.earthquake.run_stst`).

    Returns
    -------
    list of TrackingRow
        ``displacement`` then ``acceleration``.

    Examples
    --------
    >>> from stst.motions import integrate, synthetic_motion
    >>> ground = integrate(synthetic_motion(seed=0, duration=0.5))
    >>> rows = compare_with_stt(run_stt(ground, tld_model="linear"), run_stst(ground, tld_model="linear"))
    >>> [r.response for r in rows], rows[0].status
    (['displacement', 'acceleration'], 'ok')
    """
    step = int(round(stst["slow"].dt / stt["fast"].dt))
    ref_d = stt["fast"]["d_roof"][::step]
    ref_a = stt["fast"]["abs_a_roof"][::step]
    n = min(ref_d.size, stst["slow"].n_samples)
    peak, ref_peak = float(np.max(np.abs(stst["slow"]["d_roof"]))), float(np.max(np.abs(ref_d)))
    judged = outcome(stst, peak, ref_peak)
    if stt.summary.get("status", "ok") != "ok":  # no reference to compare with
        judged = outcome(stt, 0.0, 1.0, "STT")
    time = stst["slow"].time[:n]
    table_a = stt["fast"]["table_a"][::step][:n]
    window = (
        strong_motion_window(time, table_a, max_duration=float(time[-1]) + 1.0) if np.any(table_a) else None
    )
    rows = []
    for response, reference, value in (
        ("displacement", ref_d[:n], stst["slow"]["d_roof"][:n]),
        ("acceleration", ref_a[:n], stst["slow"]["abs_a_roof"][:n]),
    ):
        row = _row(response, reference, value, judged)
        if window is not None:
            inside = (time >= window[0]) & (time <= window[1])
            strong = metrics.correlation(reference[inside], value[inside]) if row.status == "ok" else None
            row = replace(row, strong_motion_window_s=window, strong_motion_correlation_pct=strong)
        rows.append(row)
    return rows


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
    tld_models: tuple[str, ...] = TLD_MODELS,
    measurement: str = "laboratory",
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict], dict[str, Result]]:
    """Table 3: STST under El Centro at 0.35 m/s², table target vs measured response, PID and TVCM-VPF.

    Parameters
    ----------
    motion : GroundMotion
        The El Centro record (scaled here to :data:`~stst.experiments.earthquake.TABLE3_PGA_M_S2`).
    tld_models : tuple of str
        Tank models to run (:data:`~stst.experiments.earthquake.TLD_MODELS`; the first
        is the default, the others are sensitivity rows).
    measurement : {'laboratory', 'ideal'}
        The sensors (:data:`~stst.experiments.earthquake.MEASUREMENTS`).
    duration : float, optional
        Length of each run [s]; the record's by default.
    progress : callable, optional
        ``progress(done, total)`` over the integration steps of each run.

    Returns
    -------
    rows : list of dict
        Keys ``tld_model``, ``measurement``, ``controller``, ``compensation``
        (``'none'`` as in the paper, or ``'delay'``), ``lead_ms``, ``response``,
        ``amplitude_deviation_pct``, ``correlation_pct``, ``nrmse_pct`` (None
        unless ``status`` is ``'ok'``), ``status``, ``abort``,
        ``peak_table_displacement_m``, ``delay_ms`` (the response's lag behind
        the target, from the cross-correlation peak). A run is judged by the
        table's interlock and against the exact response of the linear whole
        structure (:func:`outcome`: roof displacement).
    results : dict of str to Result
        The runs, keyed ``'<controller>_<compensation>'`` for the first model and
        ``'<controller>_<compensation>_<model>'`` for the others.

    Examples
    --------
    >>> from stst.motions import synthetic_motion
    >>> rows, runs = table3(synthetic_motion(seed=0, duration=0.3), tld_models=("multimodal",))
    >>> sorted(runs)
    ['pid-vff_delay', 'pid-vff_none', 'pid_delay', 'pid_none', 'tvcm-vpf_delay', 'tvcm-vpf_none']
    """
    for model in tld_models:
        check_choice("tld_models", model, TLD_MODELS)
    ground = integrate(motion.scaled_to_pga(TABLE3_PGA_M_S2))
    reference_peak = _whole_structure_peak(ground, duration)
    rows, results = [], {}
    seed = 0
    for model in tld_models:
        for controller in CONTROLLER_GAINS:
            for compensation in COMPENSATIONS:
                lead = identified_delay(controller) if compensation == "delay" else 0.0
                seed += 2
                result = run_stst(
                    ground,
                    controller,
                    lead_s=lead,
                    tld_model=model,
                    measurement=measurement,
                    seed=seed,
                    duration=duration,
                    progress=progress,
                )
                fast = result["fast"]
                judged = outcome(result, float(np.max(np.abs(result["slow"]["d_roof"]))), reference_peak)
                for response, target, measured in (
                    ("displacement", "target_d", "table_d"),
                    ("acceleration", "target_a", "table_a"),
                ):
                    row = _row(response, fast[target], fast[measured], judged).to_dict()
                    row["delay_ms"] = (
                        1e3 * metrics.delay(fast[target], fast[measured], 1.0 / fast.dt, max_delay_s=0.1)
                        if row["status"] == "ok"
                        else None
                    )
                    rows.append(
                        {
                            "tld_model": model,
                            "measurement": measurement,
                            "controller": controller,
                            "compensation": compensation,
                            "lead_ms": 1e3 * lead,
                            **row,
                        }
                    )
                result.config.update(
                    _describe("table 3", motion, TABLE3_PGA_M_S2, compensation, lead, model, measurement)
                )
                key = f"{controller}_{compensation}"
                results[key if model == tld_models[0] else f"{key}_{model}"] = result
    return rows, results


def _describe(
    test: str, motion: GroundMotion, pga: float, compensation: str, lead: float, model: str, measurement: str
) -> dict:
    tanks = "multimodal (nonlinear)" if model == "multimodal" else "linear"
    return {
        "experiment": test,
        "record": motion.name,
        "record_source": motion.source,
        "pga_m_s2": pga,
        "compensation": compensation,
        "lead_s": lead,
        "structure": "paper frame (paper §4.2.2)",
        "specimen": f"4 {tanks} TLD tanks on the force measurement table, shells subtracted, x 6",
        "stt_structure": f"paper frame + 24 {tanks} TLD tanks" if "STT" in test else None,
        "tld_model": model,
        "measurement": measurement,
    }


def table4(
    motions: dict[str, GroundMotion],
    *,
    controllers: tuple[str, ...] = ("tvcm-vpf", "pid", "pid-vff"),
    tld_models: tuple[str, ...] = TLD_MODELS,
    measurement: str = "laboratory",
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict], dict[str, Result]]:
    """Table 4: STST vs STT of the top floor at 0.70 m/s², for each record and controller.

    For each record and controller the STT runs first; its measured table
    acceleration, baseline-corrected, is the STST's ground input, as in the paper.
    The first tank model runs every controller; the others (sensitivity rows)
    run TVCM-VPF, the paper's controller.

    Parameters
    ----------
    motions : dict of str to GroundMotion
        ``'el_centro'`` and ``'taft'`` (scaled here to :data:`~stst.experiments.earthquake.TABLE4_PGA_M_S2`).
    controllers : tuple of str
        Controllers to run (TVCM-VPF is the paper's; PID is reported beside it).
    tld_models : tuple of str
        Tank models (:data:`~stst.experiments.earthquake.TLD_MODELS`), the default first.
    measurement : {'laboratory', 'ideal'}
        The sensors (:data:`~stst.experiments.earthquake.MEASUREMENTS`).
    duration : float, optional
        Length of each run [s]; the record's by default.
    progress : callable, optional
        ``progress(done, total)`` over each run.

    Returns
    -------
    rows : list of dict
        Keys ``earthquake``, ``tld_model``, ``measurement``, ``controller``,
        ``compensation``, ``lead_ms``, ``response``, ``amplitude_deviation_pct``,
        ``correlation_pct``, ``nrmse_pct`` (None unless ``status`` is ``'ok'``),
        ``status``, ``abort`` and ``peak_table_displacement_m`` (of the STST's
        table). A row is judged by the interlock of the STST's table and of the
        STT's, and against the STT's roof displacement (:func:`outcome`).
    results : dict of str to Result
        Keyed ``'<earthquake>_<controller>_stt'`` and
        ``'<earthquake>_<controller>_<compensation>_stst'`` for the first model,
        with ``_<model>`` before ``_stt`` / ``_stst`` for the others. Each STT's
        ``config["stt_reference"]`` says how it was integrated.

    Examples
    --------
    >>> from stst.motions import synthetic_motion
    >>> rows, runs = table4({"el_centro": synthetic_motion(seed=0, duration=0.3)}, controllers=("tvcm-vpf",),
    ...                     tld_models=("multimodal",))
    >>> len(rows), sorted(runs)[0]
    (4, 'el_centro_tvcm-vpf_delay_stst')
    """
    for model in tld_models:
        check_choice("tld_models", model, TLD_MODELS)
    rows, results = [], {}
    seed = 1000
    for quake, motion in motions.items():
        ground = integrate(motion.scaled_to_pga(TABLE4_PGA_M_S2))
        for model in tld_models:
            tag = "" if model == tld_models[0] else f"_{model}"
            for controller in controllers if model == tld_models[0] else ("tvcm-vpf",):
                seed += 2
                stt = run_stt(
                    ground,
                    controller,
                    tld_model=model,
                    measurement=measurement,
                    seed=seed,
                    duration=duration,
                    progress=progress,
                )
                measured = integrate(
                    GroundMotion(stt["fast"]["table_a"], stt["fast"].dt, name=f"STT table ({quake})")
                )
                stt.config.update(
                    _describe("table 4 (STT)", motion, TABLE4_PGA_M_S2, "none", 0.0, model, measurement)
                )
                results[f"{quake}_{controller}{tag}_stt"] = stt
                for compensation in COMPENSATIONS:
                    lead = identified_delay(controller) if compensation == "delay" else 0.0
                    seed += 2
                    stst = run_stst(
                        measured,
                        controller,
                        lead_s=lead,
                        tld_model=model,
                        measurement=measurement,
                        seed=seed,
                        progress=progress,
                    )
                    for row in compare_with_stt(stt, stst):
                        rows.append(
                            {
                                "earthquake": quake,
                                "tld_model": model,
                                "measurement": measurement,
                                "controller": controller,
                                "compensation": compensation,
                                "lead_ms": 1e3 * lead,
                                **row.to_dict(),
                            }
                        )
                    stst.config.update(
                        _describe(
                            "table 4 (STST)", motion, TABLE4_PGA_M_S2, compensation, lead, model, measurement
                        )
                    )
                    results[f"{quake}_{controller}_{compensation}{tag}_stst"] = stst
    return rows, results


def stt_reference(runs: dict[str, Result]) -> dict:
    """How the STTs among ``runs`` were integrated, and the largest change on refinement.

    Parameters
    ----------
    runs : dict of str to Result
        :func:`table4`'s results (keys ending in ``_stt`` are the STTs).

    Returns
    -------
    dict
        ``method`` (of the default model's STTs), ``substeps``,
        ``rel_change_on_refinement`` (the largest over them) and ``runs``: per STT
        its key, method and change.

    Examples
    --------
    >>> from stst.results import Result
    >>> run = Result({}, config={"tld_model": "linear", "stt_reference": {"method": "exact",
    ...                                                                    "rel_change_on_refinement": 0.0}})
    >>> stt_reference({"taft_tvcm-vpf_stt": run})["rel_change_on_refinement"]
    0.0
    """
    per_run = [
        {"run": key, "tld_model": r.config.get("tld_model"), **r.config["stt_reference"]}
        for key, r in runs.items()
        if key.endswith("_stt")
    ]
    if not per_run:
        return {"method": None, "substeps": None, "rel_change_on_refinement": None, "runs": []}
    default = [r for r in per_run if r["tld_model"] == per_run[0]["tld_model"]]
    changes = [r["rel_change_on_refinement"] for r in default]
    return {
        "method": default[0]["method"],
        "substeps": default[0].get("substeps"),
        "rel_change_on_refinement": None if None in changes else max(changes),
        "runs": per_run,
    }
