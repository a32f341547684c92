"""``stst sweep``: run many variations of one test on Dask and tabulate them (see :mod:`stst.sweep`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from stst.cli._app import (
    app,
    check_output_folder,
    print_json,
    stderr_console,
    stderr_is_terminal,
    stdout_console,
    user_errors,
)


@app.command("sweep")
@user_errors
def sweep_command(
    sweep: Annotated[Path, typer.Argument(help="TOML sweep file (see docs/sweep.md).")],
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Folder of the sweep's files (default: sweep-<file stem>)."),
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler", help="Address of a Dask scheduler (tcp://HOST:PORT); a local cluster if omitted."
        ),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option("--workers", help="Worker processes of the local cluster (default: the CPU count)."),
    ] = None,
    report: Annotated[
        bool,
        typer.Option(
            "--report",
            help="Also write DIR/report.html: the maps, Sobol' indices and the [question]'s answer.",
        ),
    ] = False,
    json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Run every run of SWEEP (a base test and the keys it varies) and write DIR/results.parquet.

    Runs go in batches to Dask workers; each finished batch is saved to
    DIR/runs/, so a sweep started again on the same folder resumes where it
    stopped (on a finished folder it runs nothing: --report redraws the
    report). A run that fails is recorded with its error and the others go on.
    A [question] in SWEEP is answered from the runs' spectral radii.
    """
    from stst.sweep import load_sweep, run_sweep

    spec = load_sweep(sweep)
    out = Path(f"sweep-{sweep.stem}") if out is None else out
    check_output_folder("out", out)
    if scheduler is not None and workers is not None:
        from stst.errors import Described, ParameterError

        raise ParameterError(
            "--workers", "no --workers with --scheduler (the cluster has its own)", Described(str(workers))
        )
    if stderr_is_terminal():
        bar = Progress(
            TextColumn(f"[bold]{escape(sweep.stem)}[/bold]"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=stderr_console(),
            transient=True,
        )
        with bar:
            task = bar.add_task("runs", total=spec.runs)
            outcome = run_sweep(
                spec,
                out,
                scheduler=scheduler,
                workers=workers,
                progress=lambda done, total: bar.update(task, completed=done, total=total),
            )
    else:
        outcome = run_sweep(spec, out, scheduler=scheduler, workers=workers)
    written, answer = None, None
    if report:
        from stst.sweep.report import write_report

        written = write_report(spec, out)
        answer = written["answer"]
    elif spec.question is not None:
        from stst.sweep import read_results
        from stst.sweep.question import answer_question

        answer = answer_question(read_results(out), spec.question)
    if json:
        data = {
            key: outcome[key]
            for key in (
                "runs",
                "statuses",
                "refused",
                "failed",
                "seconds",
                "runs_per_s",
                "scheduler",
                "results",
            )
        }
        if written is not None:
            data["report"] = str(written["report"])
        if answer is not None:
            data["answer"] = answer
        print_json(data)
        return
    rate = "—" if outcome["runs_per_s"] is None else f"{outcome['runs_per_s']:.1f} runs/s"
    ended = ", ".join(f"{count} {status}" for status, count in outcome["statuses"].items())
    stdout_console().print(
        f"[bold]{escape(sweep.name)}[/bold]: {outcome['runs']} runs ({outcome['resumed']} resumed): {ended}; "
        f"in {outcome['seconds']:.1f} s, {rate}, on {escape(outcome['scheduler'])}\n"
        f"wrote {escape(outcome['results'])}"
        + ("" if written is None else f" and {escape(str(written['report']))}")
    )
    if answer is not None:
        stdout_console().print(escape(answer["text"]))
