"""The presets of the paper's earthquake tests: records, substructures, table, sensors, published tables.

What the tests are run on (paper §4.2–4.4, with the choices we had to make):

* numerical substructure: the paper's 3-storey frame (:func:`~stst.structure.paper_frame`),
  integrated by the explicit CDM at Δt = 1/2048 s, the rate of the paper's
  calculation editor (:data:`PAPER_DT_S`), explicit targets (Eqs. 5–9);
* physical substructure: 4 tanks of the paper's TLD on the force measurement
  table, the measured shear × 6 fed back (24 tanks; :func:`paper_specimen`). The
  tank is modelled by default as :class:`~stst.specimens.MultimodalTLD`
  (nonlinear, finite depth, valid at the tests' amplitudes; lid 0.16 m above the
  water), with the linear :class:`~stst.specimens.LinearTLD` beside it as a
  sensitivity row (:data:`TLD_MODELS`). The tank shells are subtracted in the
  measurement (``subtract_shells=True``): the frame's roof mass M_N[2,2] already
  carries the TLD hardware (paper §4.1), so only the water is the specimen;
* measurement: sensor noise and converter quantisation on the table's three
  feedback signals and on the measurement table's accelerometer and shear
  sensors, at the typical levels of :mod:`stst.instrumentation`, seeded
  (:data:`MEASUREMENTS`; ``'ideal'`` switches them off);
* table: the calibrated virtual table (:func:`instrumented_table`, after
  :func:`~stst.table.paper_table`) with the PID or the TVCM-VPF controller
  (:data:`CONTROLLER_GAINS`, Table 1 gains);
* records: El Centro 1940 NS (the classic 0.02 s version) and Taft 1952 N21E
  (:func:`paper_motions`), scaled to the paper's PGA (:data:`TABLE3_PGA_M_S2`,
  :data:`TABLE4_PGA_M_S2`), baseline-corrected (:func:`~stst.motions.integrate`).

The whole structure of the linear STT (frame + 24 linear tanks) is
:func:`paper_whole_structure`; the paper's own results are :data:`PAPER_TABLE3`
and :data:`PAPER_TABLE4`.

Examples
--------
>>> motions = paper_motions(None)
>>> sorted(motions), motions["el_centro"].name
(['el_centro', 'taft'], 'synthetic stand-in for El Centro 1940 NS (seed 1)')
"""

from __future__ import annotations

import os
from pathlib import Path

from stst.control import PAPER_PID_GAINS, PAPER_PID_VFF_GAINS, TABLE1_GAINS
from stst.errors import ParameterError, check_choice
from stst.instrumentation import laboratory_instruments
from stst.motions import GroundMotion, load_motion, synthetic_motion
from stst.reference import structure_with_tld
from stst.specimens import LinearTLD, MultimodalTLD, paper_measurement_table, paper_tank
from stst.structure import Structure, paper_frame
from stst.table import paper_table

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
    "TLD_MODELS",
    "PAPER_LID_CLEARANCE_M",
    "MEASUREMENTS",
    "paper_motions",
    "paper_tank_model",
    "paper_specimen",
    "paper_whole_structure",
    "instrumented_table",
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


TLD_MODELS = ("multimodal", "linear")
"""The tank models of the earthquake tests.

``'multimodal'`` (the default): :class:`~stst.specimens.MultimodalTLD`, the
nonlinear finite-depth modal system valid at the tests' wave amplitudes, with
the lid :data:`PAPER_LID_CLEARANCE_M` above the water; ``'linear'``:
:class:`~stst.specimens.LinearTLD`, the small-amplitude model, kept beside it
as a sensitivity row (it warns at the tests' amplitudes)."""

PAPER_LID_CLEARANCE_M = 0.16
"""Height of the tank's lid above the still water [m]: 0.200 m tank, 0.040 m of water (paper §4.1)."""

MEASUREMENTS = ("laboratory", "ideal")
"""``'laboratory'`` (the default): sensor noise and converter quantisation at the levels of
:mod:`stst.instrumentation`, seeded; ``'ideal'``: every sensor reads the true value."""


def paper_tank_model(
    tld_model: str = "multimodal",
    n_modes: int = 10,
    damping_ratio: float | None = None,
    breaking_damping: float | None = None,
):
    """One tank of the paper's TLD (water only) in the chosen model.

    Parameters
    ----------
    tld_model : {'multimodal', 'linear'}
        See :data:`TLD_MODELS`.
    n_modes : int
        Antisymmetric sloshing modes.
    damping_ratio : float, optional
        Damping ratio of every sloshing mode; laminar boundary layers by default
        (about 0.56 % on mode 1), plus breaking above its onset in the multimodal model.
    breaking_damping : float, optional
        The multimodal model's breaking growth ``c_b`` (its default, 4, if None;
        refused for the linear model, which has no breaking).

    Returns
    -------
    MultimodalTLD or LinearTLD

    Examples
    --------
    >>> type(paper_tank_model()).__name__, paper_tank_model().lid_clearance
    ('MultimodalTLD', 0.16)
    >>> type(paper_tank_model("linear")).__name__
    'LinearTLD'
    """
    check_choice("tld_model", tld_model, TLD_MODELS)
    if tld_model == "linear":
        if breaking_damping is not None:
            raise ParameterError(
                "breaking_damping", "None for the linear tank model (it has no breaking)", breaking_damping
            )
        return LinearTLD(paper_tank(), n_modes=n_modes, damping_ratios=damping_ratio)
    options = {} if breaking_damping is None else {"breaking_damping": breaking_damping}
    return MultimodalTLD(
        paper_tank(),
        n_modes=n_modes,
        damping_ratios=damping_ratio,
        lid_clearance=PAPER_LID_CLEARANCE_M,
        **options,
    )


def paper_specimen(
    n_modes: int = 10,
    damping_ratio: float | None = None,
    *,
    tld_model: str = "multimodal",
    breaking_damping: float | None = None,
    measurement: str = "laboratory",
    seed: int = 0,
):
    """4 TLD tanks on the paper's force measurement table, measured shear × 6.

    Parameters
    ----------
    n_modes, damping_ratio, tld_model, breaking_damping
        As for :func:`paper_tank_model`.
    measurement : {'laboratory', 'ideal'}
        The measurement table's accelerometer and shear sensors (:data:`MEASUREMENTS`).
    seed : int
        Seed of the sensors' noise.

    Returns
    -------
    stst.specimens.Scaled

    Examples
    --------
    >>> s = paper_specimen()
    >>> s.factor, round(s.mass, 2)
    (6.0, 69.64)
    """
    check_choice("measurement", measurement, MEASUREMENTS)
    options = {} if measurement == "ideal" else laboratory_instruments(seed).measurement_table
    return paper_measurement_table(
        unit=paper_tank_model(tld_model, n_modes, damping_ratio, breaking_damping),
        subtract_shells=True,
        **options,
    )


def paper_whole_structure(n_modes: int = 10, damping_ratio: float | None = None) -> Structure:
    """The whole structure of the linear STT: the paper's frame with 24 linear TLD tanks on its roof.

    ``damping_ratio`` as in :func:`paper_tank_model`. The multimodal tanks cannot be
    joined into a linear Structure: :func:`~stst.experiments.earthquake.run_stt`
    integrates them with the frame.

    Examples
    --------
    >>> paper_whole_structure(n_modes=2).n_dof
    5
    """
    return structure_with_tld(paper_frame(), paper_tank_model("linear", n_modes, damping_ratio), 24)


def instrumented_table(measurement: str = "laboratory", seed: int = 0, **options):
    """The paper's virtual table with the chosen sensors.

    Parameters
    ----------
    measurement : {'laboratory', 'ideal'}
        :data:`MEASUREMENTS`: the laboratory sensors of :mod:`stst.instrumentation`
        (seeded with ``seed``), or ideal ones.
    seed : int
        Seed of the sensors' noise.
    **options
        Further options of :func:`~stst.table.paper_table` (e.g. ``valve_time_constant_s``).

    Returns
    -------
    stst.table.ShakingTable

    Examples
    --------
    >>> instrumented_table("ideal").sensors.ideal, instrumented_table().sensors.ideal
    (True, False)
    """
    check_choice("measurement", measurement, MEASUREMENTS)
    if measurement == "laboratory":
        instruments = laboratory_instruments(seed)
        options = {"sensors": instruments.table_sensors, "rng": instruments.table_rng, **options}
    return paper_table(**options)
