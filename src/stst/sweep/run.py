"""Running a sweep on Dask: batches of runs per task, one Parquet file per batch, resumable.

Each task runs a batch of runs (:attr:`SweepSpec.batch_size
<stst.sweep.spec.SweepSpec.batch_size>`) in one worker process, so the compiled
loop is compiled (or loaded from numba's cache) once per worker and the
per-task overhead is spread over the batch. The client writes each finished
batch to ``DIR/runs/batch-XXXXX.parquet`` atomically (a temporary name,
renamed when complete), so a file that exists is a whole batch: a sweep started
again on the same folder skips them. ``DIR/sweep.json`` records the sweep's
fingerprint; a folder of another sweep is refused. When every batch is there,
``DIR/results.parquet`` holds every run exactly once, in run order.

A run whose values the configuration or the closed-loop check refuses (a
:class:`~stst.errors.ParameterError`, :class:`~stst.errors.StabilityError`
among them) is recorded ``status = "refused"`` with the reason in ``error``; a
run that raises anything else ``"failed"``; either way the sweep goes on. A run
the interlock aborts or that diverges is a result (``status`` ``"aborted"`` /
``"diverged"``, ``abort_reason``). With
``sweep.simulate = false`` each test is built (validated) and its spectral
radius computed, but not run: ``status = "built"``, no metrics.

Examples
--------
>>> from stst.sweep.spec import sweep_from_dict
>>> spec = sweep_from_dict({"sweep": {"runs": 2},
...     "base": {"test": {"dt_s": 1 / 256, "duration_s": 0.25}, "structure": {"preset": "paper-frame"},
...              "specimen": {"model": "rigid-mass", "mass_kg": 5.0}, "table": {"kind": "ideal"},
...              "motion": {"synthetic": True}},
...     "parameters": {"specimen.mass_kg": {"list": [5.0, -1.0]}}}, check=False)
>>> rows = run_batch(spec.base, spec.base_dir, list(enumerate(spec.parameters_of(range(2)))))
>>> [(r["run"], r["status"]) for r in rows]
[(0, 'ok'), (1, 'refused')]
>>> rows[1]["error"]
'ParameterError: specimen.mass_kg: expected a number > 0 [kg], got -1.0'
"""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from stst.errors import Described, ParameterError
from stst.sweep.spec import METRICS, OUTCOMES, SweepSpec, apply_parameters

__all__ = ["run_batch", "run_sweep", "read_results", "batch_path"]


_EXTRA = "pip install 'stst[sweep]'"


def _require(module: str):
    """Import ``module`` (dask.distributed, pyarrow), or say which extra installs it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ParameterError(
            "stst sweep", f"{module} installed ({_EXTRA})", Described(f"no module {module!r}")
        ) from None


def _spectral_radius(test) -> float | None:
    """ρ of the test's linear one-step map (:func:`stst.config.linearised.loop_matrix_of`), or None if it has none."""
    from stst.config.linearised import loop_matrix_of
    from stst.control import spectral_radius

    try:
        return float(spectral_radius(loop_matrix_of(test)))
    except (
        ParameterError
    ):  # not a test the map describes, or outside its scope (dt != 1/fs with a servo table)
        return None


def _run_one(base: dict, base_dir: str, k: int, parameters: dict[str, Any], simulate: bool) -> dict[str, Any]:
    from stst.config import build, config_from_dict
    from stst.envelope import Trip

    start = time.perf_counter()
    row: dict[str, Any] = {"run": k, **parameters, "status": "failed", "error": None, "abort_reason": None}
    row.update(dict.fromkeys(METRICS))
    row["spectral_radius"] = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            # validated, then built once (not a second time to check it)
            test = build(config_from_dict(apply_parameters(base, parameters), base_dir, check_build=False))
            row["status"] = "built"
            if simulate:
                summary = test.run().summary
                row.update({name: summary.get(name) for name in METRICS})
                row["status"] = summary["status"]
                if summary["abort"] is not None:
                    row["abort_reason"] = Trip(**summary["abort"]).describe()
            row["spectral_radius"] = _spectral_radius(test)
        except ParameterError as err:  # the values refused, with the reason: a result of the sweep
            row["status"], row["error"] = "refused", f"{type(err).__name__}: {err}"
        except Exception as err:  # noqa: BLE001  (one run's failure is recorded; the sweep goes on)
            row["status"], row["error"] = "failed", f"{type(err).__name__}: {err}"
    row["warnings"] = "; ".join(dict.fromkeys(str(w.message) for w in caught)) or None
    row["seconds"] = time.perf_counter() - start
    return row


def run_batch(
    base: dict, base_dir: str, runs: list[tuple[int, dict[str, Any]]], *, simulate: bool = True
) -> list[dict[str, Any]]:
    """Run a batch in this process: one row per ``(k, parameters)`` (the task of one Dask worker).

    Parameters
    ----------
    base : dict
        The base test (parsed TOML).
    base_dir : str
        Folder a relative ``motion.file`` resolves against.
    runs : list of (int, dict)
        Run index and its ``{dotted path: value}``.
    simulate : bool
        Run each test; if False only build it and compute its spectral radius.

    Returns
    -------
    list of dict
        ``run``, the parameters, ``status`` (``'ok'``, ``'aborted'``,
        ``'diverged'``, ``'refused'``, ``'failed'``, or ``'built'`` when not simulated),
        ``error``, ``abort_reason``, the :data:`METRICS`, ``spectral_radius``
        (None unless the test has a one-step map), ``warnings`` and ``seconds``.

    Examples
    --------
    >>> base = {"test": {"dt_s": 1 / 256, "duration_s": 0.25}, "structure": {"preset": "paper-frame"},
    ...         "specimen": {"model": "rigid-mass", "mass_kg": 5.0}, "table": {"kind": "ideal"},
    ...         "motion": {"synthetic": True}}
    >>> (row,) = run_batch(base, ".", [(4, {"motion.pga_m_s2": 0.5})])
    >>> row["run"], row["status"], round(row["motion_pga_m_s2"], 6), round(row["spectral_radius"], 6)
    (4, 'ok', 0.5, 0.999766)
    >>> run_batch(base, ".", [(0, {})], simulate=False)[0]["status"]
    'built'
    """
    return [_run_one(base, base_dir, k, parameters, simulate) for k, parameters in runs]


def _schema(spec: SweepSpec):
    pa = _require("pyarrow")
    types = {"float64": pa.float64(), "int64": pa.int64(), "bool": pa.bool_(), "string": pa.string()}
    fields = [("run", pa.int64())]
    fields += [(p.path, types[p.arrow_type]) for p in spec.parameters]
    fields += [("status", pa.string()), ("error", pa.string()), ("abort_reason", pa.string())]
    fields += [(name, pa.float64()) for name in (*METRICS, "spectral_radius")]
    fields += [("warnings", pa.string()), ("seconds", pa.float64())]
    return pa.schema(fields)


def batch_path(out: Path, index: int) -> Path:
    """``out/runs/batch-XXXXX.parquet``.

    Examples
    --------
    >>> batch_path(Path("sweep"), 12).as_posix()
    'sweep/runs/batch-00012.parquet'
    """
    return Path(out) / "runs" / f"batch-{index:05d}.parquet"


def _write_atomic(table, path: Path) -> None:
    pq = _require("pyarrow.parquet")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _manifest(spec: SweepSpec, out: Path) -> None:
    """Write ``out/sweep.json``, or refuse a folder that holds another sweep."""
    path = out / "sweep.json"
    mine = {"fingerprint": spec.fingerprint, "runs": spec.runs, "batch_size": spec.batch_size}
    if path.exists():
        theirs = json.loads(path.read_text(encoding="utf-8"))
        if theirs.get("fingerprint") != spec.fingerprint:
            raise ParameterError(
                "--out",
                f"a new folder or one of this sweep (fingerprint {spec.fingerprint})",
                Described(f"a folder of another sweep (fingerprint {theirs.get('fingerprint')})"),
            )
        return
    tmp = out / ".sweep.json.tmp"
    tmp.write_text(json.dumps(mine, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, path)


@contextlib.contextmanager
def _worker_environment() -> Iterator[None]:
    """The local workers' environment: Dask's, without its ``MALLOC_TRIM_THRESHOLD_``.

    Dask starts worker processes with ``MALLOC_TRIM_THRESHOLD_=65536``, which
    also freezes glibc's mmap threshold at its 128 kB default: every run's
    record arrays (a few MB) are then mapped afresh and faulted in page by page,
    about a third of a paper run's cost (100 runs: 568,000 page faults and
    0.64 s of system time, against 330 and 0.01 s with glibc's own dynamic
    thresholds). The thread limits Dask sets (one BLAS thread) are kept.
    """
    import dask

    key = "distributed.nanny.pre-spawn-environ"
    environ = {k: v for k, v in dict(dask.config.get(key, {})).items() if k != "MALLOC_TRIM_THRESHOLD_"}
    with dask.config.set({key: environ}):
        yield


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int | None) -> Iterator[tuple[Any, str]]:
    distributed = _require("dask.distributed")
    if scheduler is not None:
        with distributed.Client(scheduler, timeout="30s") as client:
            yield client, scheduler
        return
    import logging

    n = (os.cpu_count() or 1) if workers is None else workers
    if n < 1:
        raise ParameterError("--workers", "an integer >= 1", n)
    with (
        _worker_environment(),
        distributed.LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        yield client, f"LocalCluster({n} worker process{'' if n == 1 else 'es'})"


def read_results(out: str | Path):
    """``out/results.parquet`` as a :class:`pandas.DataFrame` (one row per run, in run order).

    Examples
    --------
    >>> import tempfile, pyarrow as pa, pyarrow.parquet as pq
    >>> folder = Path(tempfile.mkdtemp())
    >>> pq.write_table(pa.table({"run": [0, 1], "status": ["ok", "failed"]}), folder / "results.parquet")
    >>> read_results(folder)["status"].tolist()
    ['ok', 'failed']
    """
    pq = _require("pyarrow.parquet")
    return pq.read_table(Path(out) / "results.parquet").to_pandas()


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) a sweep on Dask and write ``out/results.parquet``.

    Parameters
    ----------
    spec : SweepSpec
    out : str or pathlib.Path
        The sweep's folder: ``runs/`` (one file per batch), ``sweep.json``, ``results.parquet``.
    scheduler : str, optional
        A Dask scheduler's address (``tcp://host:8786``); a :class:`~dask.distributed.LocalCluster`
        of ``workers`` processes if omitted.
    workers : int, optional
        Worker processes of the local cluster (default: the CPU count).
    progress : callable, optional
        Called as ``progress(done, total)`` in runs, batches already on disk included.

    Returns
    -------
    dict
        ``runs`` (in the table), ``statuses`` (how many runs ended each way, by
        ``status``), ``refused`` (runs whose values were refused), ``failed``
        (runs that raised another error), ``resumed``
        (runs found on disk), ``seconds`` (this call's wall time),
        ``runs_per_s`` (runs computed by this call per second), ``scheduler``
        (where the runs ran: no cluster is started when every batch is on disk)
        and ``results`` (the table's path).

    Examples
    --------
    >>> import tempfile
    >>> from stst.sweep.spec import sweep_from_dict
    >>> spec = sweep_from_dict({"sweep": {"batch_size": 1},
    ...     "base": {"test": {"dt_s": 1 / 256, "duration_s": 0.25}, "structure": {"preset": "paper-frame"},
    ...              "specimen": {"model": "rigid-mass", "mass_kg": 5.0}, "table": {"kind": "ideal"},
    ...              "motion": {"synthetic": True}},
    ...     "parameters": {"specimen.mass_kg": {"list": [4.0, 6.0]}}})
    >>> outcome = run_sweep(spec, tempfile.mkdtemp(), workers=1)
    >>> outcome["runs"], outcome["statuses"], outcome["scheduler"]
    (2, {'ok': 2}, 'LocalCluster(1 worker process)')
    """
    pa = _require("pyarrow")
    pq = _require("pyarrow.parquet")
    out = Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    _manifest(spec, out)
    schema = _schema(spec)
    start = time.perf_counter()
    todo = [b for b in range(spec.n_batches) if not batch_path(out, b).exists()]
    resumed = spec.runs - sum(len(spec.batch(b)) for b in todo)
    done = resumed
    if progress is not None:
        progress(done, spec.runs)
    where = "no cluster (every batch was on disk)"
    if todo:
        with _client(scheduler, workers) as (client, where):
            from dask.distributed import as_completed

            futures = {}
            for b in todo:
                ks = spec.batch(b)
                runs = list(zip(ks, spec.parameters_of(ks), strict=True))
                task = client.submit(
                    run_batch, spec.base, spec.base_dir, runs, simulate=spec.simulate, pure=False
                )
                futures[task] = b
            for future in as_completed(futures):
                rows = future.result()
                _write_atomic(pa.Table.from_pylist(rows, schema=schema), batch_path(out, futures[future]))
                done += len(rows)
                if progress is not None:
                    progress(done, spec.runs)
    table = pa.concat_tables(
        [pq.read_table(batch_path(out, b), schema=schema) for b in range(spec.n_batches)]
    )
    table = table.sort_by("run")
    runs = table.column("run").to_pylist()
    if runs != list(range(spec.runs)):
        raise ParameterError(
            "--out", f"batch files of runs 0 … {spec.runs - 1}, each once", Described(f"'{out / 'runs'}'")
        )
    _write_atomic(table, out / "results.parquet")
    seconds = time.perf_counter() - start
    computed = spec.runs - resumed
    statuses = table.column("status").to_pylist()
    return {
        "runs": spec.runs,
        "statuses": {s: statuses.count(s) for s in dict.fromkeys(sorted(statuses, key=OUTCOMES.index))},
        "refused": statuses.count("refused"),
        "failed": statuses.count("failed"),
        "resumed": resumed,
        "seconds": seconds,
        "runs_per_s": computed / seconds if computed else None,
        "scheduler": where,
        "results": str(out / "results.parquet"),
    }
