"""The design report of a sweep: ``DIR/report.html`` with its PNG figures (``stst sweep --report``).

:func:`write_report` reads ``DIR/results.parquet`` and writes, into ``DIR``,
the page and its figures, each atomically (a figure under a temporary name,
renamed when complete; the page last, after checking that every file it links
exists): the sweep's definition (settings, parameters, base test), the runs'
outcomes, the stability map and the accuracy map over the two parameters of
``[report] map`` (:mod:`stst.sweep.maps`), the Sobol' indices of ``[report]
metric`` when ``[report] sobol`` (:mod:`stst.sweep.sobol`) and the answer to
the ``[question]`` (:mod:`stst.sweep.question`).

Examples
--------
>>> FIGURES["stability"], MAP_BINS
('stability_map.png', 20)
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from stst.sweep.spec import SweepSpec

__all__ = ["write_report", "FIGURES", "MAP_BINS"]

MAP_BINS = 20
"""Quantile bins per axis of a map of scattered samples when the sweep varies other parameters too."""

FIGURES = {
    "stability": "stability_map.png",
    "accuracy": "accuracy_map.png",
    "sobol": "sobol_indices.png",
    "question": "question.png",
}
"""The figures' file names in the sweep's folder."""


def _flatten(data: dict, prefix: str = "") -> list[tuple[str, object]]:
    rows = []
    for key, value in data.items():
        if isinstance(value, dict):
            rows += _flatten(value, f"{prefix}{key}.")
        else:
            rows.append((f"{prefix}{key}", value))
    return rows


def _varied(p) -> str:
    if p.kind == "grid":
        return f"{len(p.values)} points, {p.values[0]:g} … {p.values[-1]:g}"
    if p.kind == "list":
        return ", ".join(map(str, p.values))
    names = {"uniform": ("low", "high"), "normal": ("mean", "std"), "lognormal": ("median", "sigma")}[p.kind]
    return ", ".join(f"{n} = {a:g}" for n, a in zip(names, p.args, strict=True))


def _sobol_figure(rows: list[dict], metric: str):
    from stst.plots import import_pyplot

    plt = import_pyplot()
    names = [r["parameter"] for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(max(4.0, 1.4 * len(rows) + 2), 3.8), layout="constrained")
    for shift, key, label in ((-0.18, "S1", "first order S1"), (0.18, "ST", "total ST")):
        ax.bar(
            x + shift,
            [r[key] for r in rows],
            0.36,
            yerr=[r[f"{key}_conf"] for r in rows],
            capsize=3,
            label=f"{label} (95 % interval)",
        )
    ax.set_xticks(x, names, rotation=15)
    ax.set_ylabel(f"Sobol' index of {metric}")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    return fig


def write_report(spec: SweepSpec, out: str | Path, *, results=None) -> dict:
    """Write ``out/report.html`` and its figures for a finished sweep.

    Parameters
    ----------
    spec : SweepSpec
        The sweep (its ``[report]`` and ``[question]`` say what is drawn and asked).
    out : str or pathlib.Path
        The sweep's folder (with ``results.parquet``).
    results : pandas.DataFrame, optional
        The table, if already read.

    Returns
    -------
    dict
        ``report`` (the page's path), ``files`` (every file written, the page
        last) and ``answer`` (:func:`~stst.sweep.question.answer_question`'s, or None).

    Examples
    --------
    >>> import tempfile
    >>> from stst.sweep.spec import sweep_from_dict
    >>> from stst.sweep.run import run_sweep
    >>> spec = sweep_from_dict({"sweep": {"batch_size": 4},
    ...     "base": {"test": {"dt_s": 1 / 256, "duration_s": 0.25}, "structure": {"preset": "paper-frame"},
    ...              "specimen": {"model": "rigid-mass", "mass_kg": 5.0}, "table": {"kind": "ideal"},
    ...              "motion": {"synthetic": True}},
    ...     "parameters": {"specimen.mass_kg": {"list": [4.0, 6.0]}, "motion.pga_m_s2": {"list": [0.2, 0.4]}},
    ...     "report": {"metric": "peak_interface_d_m"}})
    >>> out = tempfile.mkdtemp()
    >>> _ = run_sweep(spec, out, workers=1)
    >>> written = write_report(spec, out)
    >>> [p.name for p in written["files"]]  # a rigid mass on an ideal table: its one-step map, ρ < 1
    ['stability_map.png', 'accuracy_map.png', 'report.html']
    """
    from stst import plots
    from stst.report import Report
    from stst.sweep.maps import OUTCOMES, accuracy_map_figure, metric_values, outcomes, stability_map_figure
    from stst.sweep.question import answer_question, question_figure
    from stst.sweep.run import read_results
    from stst.sweep.sobol import sobol_table

    out = Path(out)
    table = read_results(out) if results is None else results
    files: list[Path] = []
    options = spec.report
    dt_s = spec.base.get("test", {}).get("dt_s")
    name = Path(spec.source).name if spec.source else "a sweep"
    report = Report(f"stst sweep: {name}")

    def figure(fig, key: str, caption: str) -> None:
        files.append(plots.save(fig, out / FIGURES[key]))
        report.figure(FIGURES[key], caption)

    report.heading("The sweep")
    report.paragraph(
        f"{spec.runs} runs of the base test in {spec.base_dir}"
        + (f", from {spec.source}" if spec.source else "")
        + f"; fingerprint {spec.fingerprint}."
    )
    settings = [
        ["runs", spec.runs],
        ["seed", spec.seed],
        ["sampling", spec.sampling],
        ["crossed", str(spec.crossed).lower()],
        ["simulate", str(spec.simulate).lower()],
        ["batch_size", spec.batch_size],
        ["grid points G", spec.grid_size],
        ["samples of the distributions", spec.n_samples if spec.distributions else 0],
    ]
    report.table("[sweep]", ["key", "value"], settings)
    report.table(
        "[parameters]",
        ["key", "varied as", "values"],
        [[p.path, p.kind, _varied(p)] for p in spec.parameters],
    )
    report.table("The base test", ["key", "value"], [[k, json.dumps(v)] for k, v in _flatten(spec.base)])

    report.heading("Outcomes")
    kinds = outcomes(table)
    rho = table["spectral_radius"].to_numpy(dtype=float, na_value=np.nan)
    counts = [[kind, int((kinds == kind).sum())] for kind in OUTCOMES if (kinds == kind).any()]
    counts += [
        ["with a spectral radius", int(np.isfinite(rho).sum())],
        ["stable (ρ < 1)", int((rho < 1).sum())],
    ]
    report.table("Runs by outcome", ["outcome", "runs"], counts)
    report.paragraph(
        "ok: run to the end; aborted: stopped by the interlock; diverged: the loop blew up; refused: the "
        "configuration or the closed-loop check refused the values (a ParameterError); failed: another error; "
        "built: built and its spectral radius computed, not simulated (sweep.simulate = false)."
    )

    if options.map is None:
        report.heading("Maps")
        report.paragraph("No maps: the sweep has fewer than two numeric parameters.", note=True)
    else:
        x, y = options.map
        others = [p.path for p in spec.parameters if p.path not in (x, y) and table[p.path].nunique() > 1]
        bins = MAP_BINS if others else None
        how = (
            "a full grid is contoured; scattered samples take the median of the runs in each of "
            f"{MAP_BINS} quantile bins per axis (the map is a projection over {', '.join(others)})"
            if others
            else "a full grid is contoured, scattered samples are interpolated on their Delaunay triangulation"
        )
        report.heading(f"Stability map: {x} × {y}")
        if np.isfinite(rho).any():
            fig = stability_map_figure(
                table, x, y, dt_s=dt_s, bins=bins, title=f"Stability map ({len(table)} runs)"
            )
            figure(
                fig,
                "stability",
                "Growth rate ln(ρ)/Δt of the loop's least damped free vibration (ρ: spectral radius of the "
                f"one-step map), the boundary ρ = 1 and every run by outcome; {how}.",
            )
        else:
            report.paragraph(
                "No stability map: no run has a spectral radius (it needs a test the linear one-step map "
                "describes: the CDM, an FIR compensation or none, a linear specimen unit; "
                "stst.config.linearised.loop_matrix_of says why not).",
                note=True,
            )
        report.heading(f"Accuracy map: {options.metric}")
        if np.isfinite(metric_values(table, options.metric, dt_s)).any():
            fig = accuracy_map_figure(table, x, y, options.metric, dt_s=dt_s)
            figure(
                fig,
                "accuracy",
                f"{options.metric} over {x} and {y}, the boundary ρ = 1 (dashed) and every run.",
            )
        else:
            why = " (sweep.simulate = false)" if not spec.simulate else ""
            report.paragraph(f"No accuracy map: no run has a value of {options.metric}{why}.", note=True)

    if options.sobol:
        report.heading(f"Sensitivity: Sobol' indices of {options.metric}")
        rows = sobol_table(table, spec, options.metric, dt_s=dt_s)
        report.paragraph(
            f"Saltelli's design, N·(2D + 2) runs per grid point with D = {len(spec.distributions)}: first-order "
            "(Saltelli 2010) and total (Jansen) indices with the half-widths of their 95 % bootstrap intervals; "
            "blocks with a missing value are left out."
        )
        headers = [p.path for p in spec.factors] + ["parameter", "S1", "± S1", "ST", "± ST", "blocks used"]
        report.table(
            f"Sobol' indices of {options.metric}",
            headers,
            [
                [
                    *r["point"].values(),
                    r["parameter"],
                    r["S1"],
                    r["S1_conf"],
                    r["ST"],
                    r["ST_conf"],
                    f"{r['blocks']} of {r['of']}",
                ]
                for r in rows
            ],
        )
        for note in dict.fromkeys(r["note"] for r in rows if r["note"]):
            report.paragraph(f"No Sobol' indices of {options.metric} ({note}).", note=True)
        if spec.grid_size == 1 and rows[0]["S1"] is not None:
            figure(_sobol_figure(rows, options.metric), "sobol", f"Sobol' indices of {options.metric}.")

    answer = None
    if spec.question is not None:
        q = spec.question
        answer = answer_question(table, q)
        report.heading(f"Design question: the {q.kind.replace('_', ' ')} {q.parameter}")
        report.paragraph(answer["text"], note=True)
        report.table(
            f"Stable runs (ρ < 1) per {q.parameter}",
            [q.parameter, "runs", "stable", "refused", "stable [%]", "95 % interval [%]"],
            [
                [
                    f"{c['value']:g}",
                    c["runs"],
                    c["stable"],
                    c["refused"],
                    100 * c["fraction"],
                    f"{100 * c['ci_low']:.1f}–{100 * c['ci_high']:.1f}",
                ]
                for c in answer["candidates"]
            ],
        )
        figure(question_figure(answer), "question", f"Stable fraction per {q.parameter} and the answer.")

    report.files("The sweep's files", ["results.parquet", "sweep.json"], base=out)
    page = out / "report.html"
    report.write(page)
    files.append(page)
    return {"report": page, "files": files, "answer": answer}
