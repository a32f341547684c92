"""The paper's earthquake tests: Table 3 (STST, PID vs TVCM-VPF) and Table 4 (STST vs STT).

This package gathers, under one import path, the three parts of the tests:

* :mod:`stst.experiments.earthquake.presets` — what the tests are run on: the
  records, the frame and its TLD, the virtual table and its sensors, the
  controllers' gains, and the paper's published Tables 3 and 4;
* :mod:`stst.experiments.earthquake.runs` — one STST (:func:`run_stst`), one
  STT of the whole structure (:func:`run_stt`), and the identified delay an
  STST's command is led by (:func:`identified_delay`);
* :mod:`stst.experiments.earthquake.tables` — Tables 3 and 4 (:func:`table3`,
  :func:`table4`): each run judged (:func:`outcome`) and compared with its
  reference (:class:`TrackingRow`, :func:`compare_with_stt`).

Every public name of the three is importable from here.

Examples
--------
>>> motions = paper_motions(None)
>>> sorted(motions), motions["el_centro"].name
(['el_centro', 'taft'], 'synthetic stand-in for El Centro 1940 NS (seed 1)')
"""

from __future__ import annotations

from stst.experiments.earthquake.presets import (
    COMPENSATIONS,
    CONTROLLER_GAINS,
    MEASUREMENTS,
    PAPER_DT_S,
    PAPER_LID_CLEARANCE_M,
    PAPER_TABLE3,
    PAPER_TABLE4,
    RECORD_FILES,
    RECORD_NAMES,
    TABLE3_PGA_M_S2,
    TABLE4_PGA_M_S2,
    TLD_MODELS,
    instrumented_table,
    paper_motions,
    paper_specimen,
    paper_tank_model,
    paper_whole_structure,
)
from stst.experiments.earthquake.runs import identified_delay, run_stst, run_stt
from stst.experiments.earthquake.tables import (
    DIVERGENCE_FACTOR,
    TrackingRow,
    compare_with_stt,
    outcome,
    stt_reference,
    table3,
    table4,
)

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
    "identified_delay",
    "run_stst",
    "run_stt",
    "DIVERGENCE_FACTOR",
    "TrackingRow",
    "outcome",
    "table3",
    "compare_with_stt",
    "table4",
    "stt_reference",
]
