"""``stst bench``: how fast the blocks and loops run on this machine."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.progress import BarColumn, Progress, TextColumn
from rich.table import Table

from stst.cli._app import (
    app,
    collect_warnings,
    print_json,
    print_warnings,
    stderr_console,
    stdout_console,
    user_errors,
)


@app.command()
@user_errors
def bench(
    case: Annotated[list[str] | None, typer.Option(help="Case to run (repeatable); all by default.")] = None,
    seconds: Annotated[float, typer.Option(help="Simulated time per case [s].")] = 5.0,
    repeat: Annotated[int, typer.Option(help="Repetitions; the fastest is reported.")] = 3,
    json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Time the CDM, table, specimens and the whole STST/STT loops (samples/s, real-time factor)."""
    from stst.bench import run_benchmarks

    columns = (TextColumn("benchmarks"), BarColumn(), TextColumn("{task.completed}/{task.total}"))
    with collect_warnings() as caught, Progress(*columns, console=stderr_console(), transient=True) as bar:
        task = bar.add_task("bench", total=None)
        rows = run_benchmarks(
            case or None,
            seconds=seconds,
            repeat=repeat,
            progress=lambda done, total: bar.update(task, completed=done, total=total),
        )
    print_warnings(caught)
    if json:
        print_json({"seconds_simulated": seconds, "repeat": repeat, "benchmarks": rows})
        return
    table = Table(title=f"stst bench: {seconds:g} s simulated per case, best of {repeat}")
    for col in ("case", "what", "samples/s", "× real time"):
        table.add_column(col, justify="right" if col != "what" else "left")
    for r in rows:
        table.add_row(
            r["case"], r["description"], f"{r['samples_per_s']:,.0f}", f"{r['real_time_factor']:.1f}"
        )
    stdout_console().print(table)
