"""Parameter sweeps: many ``stst run`` tests varied over a grid, a list or a distribution, on Dask.

A sweep file (``docs/sweep.md``, :mod:`stst.sweep.spec`) names a base test and
the dotted configuration keys to vary; :func:`run_sweep` runs every run in
batches on a Dask cluster (a local one by default) and writes one row per run
to ``DIR/results.parquet`` (:mod:`stst.sweep.run`). Dask and pyarrow are
imported only when a sweep runs (``pip install 'stst[sweep]'``).

From the table: stability and accuracy maps over two parameters
(:mod:`stst.sweep.maps`), Sobol' indices of a metric from a Saltelli design
(:mod:`stst.sweep.sobol`), the answer to a design question such as the largest
lead stable with 95 % probability (:mod:`stst.sweep.question`) and the HTML
design report with all of them (:mod:`stst.sweep.report`, ``stst sweep --report``).

Examples
--------
>>> spec = sweep_from_dict({"sweep": {"runs": 3, "seed": 7},
...     "base": {"test": {"dt_s": 1 / 256}, "structure": {"preset": "paper-frame"},
...              "specimen": {"model": "rigid-mass", "mass_kg": 5.0}, "table": {"kind": "ideal"},
...              "motion": {"synthetic": True}},
...     "parameters": {"motion.pga_m_s2": {"normal": {"mean": 0.35, "std": 0.05}}}}, check=False)
>>> spec.runs, spec.n_batches, spec.parameters[0].kind
(3, 1, 'normal')
"""

from stst.sweep.maps import accuracy_map_figure, stability_map_figure
from stst.sweep.question import answer_question
from stst.sweep.report import write_report
from stst.sweep.run import read_results, run_batch, run_sweep
from stst.sweep.sobol import sobol_indices, sobol_table
from stst.sweep.spec import (
    METRICS,
    QUESTION_KINDS,
    SAMPLINGS,
    Parameter,
    Question,
    ReportOptions,
    SweepSpec,
    apply_parameters,
    load_sweep,
    sweep_from_dict,
)

__all__ = [
    "METRICS",
    "SAMPLINGS",
    "QUESTION_KINDS",
    "Parameter",
    "ReportOptions",
    "Question",
    "SweepSpec",
    "apply_parameters",
    "load_sweep",
    "sweep_from_dict",
    "run_batch",
    "run_sweep",
    "read_results",
    "stability_map_figure",
    "accuracy_map_figure",
    "sobol_indices",
    "sobol_table",
    "answer_question",
    "write_report",
]
