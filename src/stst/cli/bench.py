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
    mode: Annotated[
        str | None,
        typer.Argument(
            help="'realtime': the real-time split on loopback (stst serve and a client, Δt = 1/256 and 1/1024 s, "
            "then one run per fault); the blocks and loops by default."
        ),
    ] = None,
    case: Annotated[list[str] | None, typer.Option(help="Case to run (repeatable); all by default.")] = None,
    seconds: Annotated[
        float | None, typer.Option(help="Simulated time per case [s] (5; 60 per run of bench realtime).")
    ] = None,
    repeat: Annotated[int, typer.Option(help="Repetitions; the fastest is reported.")] = 3,
    json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    ns: Annotated[
        bool | None,
        typer.Option(
            "--ns/--no-ns",
            help="Also time the paper's whole STST (compiled vs wall time and vs the Python loop) and the "
            "numerical substructure alone (compiled CDM vs OpenSees, large sparse frames); some 40 s. "
            "On by default when no --case is given.",
        ),
    ] = None,
) -> None:
    """Time the CDM, table, specimens and the whole STST/STT loops (samples/s, real-time factor).

    `stst bench realtime` times the real-time split instead: a table server (stst serve) and a
    client on loopback, the link's round trip and the missed deadlines, then each fault
    (dropped, delayed, corrupted, replayed, out-of-range and wrong-key datagrams).
    """
    if mode is not None:
        _realtime(mode, case, ns, 60.0 if seconds is None else seconds, json)
        return
    from stst.bench import MONITOR_REPEAT, loop_benchmarks, monitor_benchmark, ns_benchmarks, run_benchmarks

    seconds = 5.0 if seconds is None else seconds
    columns = (TextColumn("benchmarks"), BarColumn(), TextColumn("{task.completed}/{task.total}"))
    with collect_warnings() as caught, Progress(*columns, console=stderr_console(), transient=True) as bar:
        task = bar.add_task("bench", total=None)
        rows = run_benchmarks(
            case or None,
            seconds=seconds,
            repeat=repeat,
            progress=lambda done, total: bar.update(task, completed=done, total=total),
        )
        ns_results = loop_results = None
        if ns if ns is not None else not case:
            bar.update(task, description="the paper's STST, 60 s")
            loop_results = loop_benchmarks(repeat=repeat)
            bar.update(task, description="the monitor's cost to the loop")
            loop_results.update(monitor_benchmark(repeat=max(repeat, MONITOR_REPEAT)))
            bar.update(task, description="numerical substructure")
            ns_results = ns_benchmarks(repeat=repeat)
    print_warnings(caught)
    if json:
        extra = {**(loop_results or {}), **(ns_results or {})}
        print_json({"seconds_simulated": seconds, "repeat": repeat, "benchmarks": rows, **extra})
        return
    table = Table(title=f"stst bench: {seconds:g} s simulated per case, best of {repeat}")
    for col in ("case", "what", "samples/s", "× real time"):
        table.add_column(col, justify="right" if col != "what" else "left")
    for r in rows:
        table.add_row(
            r["case"], r["description"], f"{r['samples_per_s']:,.0f}", f"{r['real_time_factor']:.1f}"
        )
    stdout_console().print(table)
    if loop_results is not None:
        stdout_console().print(_loop_table(loop_results))
    if ns_results is not None:
        stdout_console().print(_ns_table(ns_results))


def _show(value: object, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def _loop_table(results: dict) -> Table:
    table = Table(title="the paper's STST, 60 s (TVCM-VPF, 4 linear tanks on the measurement table × 6)")
    table.add_column("measure")
    table.add_column("value", justify="right")
    table.add_column("target", justify="right")

    table.add_row("× real time, compiled loop", _show(results["realtime_factor"], ".0f"), "≥ 1000")
    table.add_row(
        "× real time, shallow-water tank (40 cells)",
        _show(results["realtime_factor_shallow_water"], ".1f"),
        "≥ 200",
    )
    table.add_row("compiled vs Python loop, speed-up", _show(results["speedup_vs_reference"], ".0f"), "")
    table.add_row(
        "compiled vs Python loop, largest difference",
        _show(results["fast_vs_reference_max_rel_diff"], ".1e"),
        "≤ 1e-12",
    )
    if "monitor_overhead_pct" in results:
        table.add_row(
            "Python loop with the live monitor attached, overhead [%]",
            _show(results["monitor_overhead_pct"], ".1f"),
            "≤ 5",
        )
    if results.get("loop_note"):
        table.add_row("note", results["loop_note"], "")
    return table


def _ns_table(results: dict) -> Table:
    table = Table(title="numerical substructure alone (compiled CDM)")
    table.add_column("measure")
    table.add_column("value", justify="right")
    table.add_column("target", justify="right")

    table.add_row(
        "time vs OpenSees CentralDifference (paper frame, El Centro, 1/2048 s)",
        _show(results["ns_time_ratio_vs_opensees"], ".3f"),
        "≤ 0.1",
    )
    table.add_row(
        "max relative roof difference vs OpenSees",
        _show(results["ns_max_rel_diff_vs_opensees"], ".1e"),
        "≤ 1e-8",
    )
    table.add_row(
        f"step of a {results['large_ns_dofs'] or 10_000:,}-DOF sparse frame [µs]",
        _show(results["large_ns_step_us"], ".1f"),
        "",
    )
    table.add_row(
        "largest frame stepping under 1/1024 s [DOFs]",
        _show(results["large_ns_max_realtime_dofs"], ","),
        "≥ 100,000",
    )
    for key in ("ns_note", "large_ns_note"):
        if results.get(key):
            table.add_row("note", results[key], "")
    return table


def _realtime(mode: str, case: list[str] | None, ns: bool | None, seconds: float, json: bool) -> None:
    """``stst bench realtime``: no live progress bar, whose refresh thread would take the client's time."""
    from stst.errors import ParameterError
    from stst.realtime.bench import realtime_benchmarks

    if mode != "realtime":
        raise ParameterError("mode", "'realtime' or none", mode)
    if case or ns is not None:
        raise ParameterError(
            "--case" if case else "--ns", "no --case or --ns with bench realtime", case or ns
        )
    results = realtime_benchmarks(
        seconds, progress=lambda text: typer.echo(f"stst bench realtime: {text}", err=True)
    )
    if json:
        print_json(results)
        return
    runs = Table(
        title=f"stst bench realtime: the paper's STST on loopback, {seconds:g} s per run (strict deadline)"
    )
    for column in (
        "Δt [s]",
        "steps",
        "link round trip p50 / p99 / max [µs]",
        "missed deadlines",
        "server late samples",
    ):
        runs.add_column(column, justify="right")
    for r in results["runs"]:
        rtt = " / ".join(_show(r[f"rtt_{q}_us"], ".0f") for q in ("p50", "p99", "max"))
        runs.add_row(
            f"1/{round(1 / r['dt_s'])}",
            str(r["steps"]),
            rtt,
            str(r["missed_deadlines"]),
            _show(r["server_late_samples"], "d"),
        )
    stdout_console().print(runs)
    faults = Table(title=f"faults (command step bound v_max/fs = {1e3 * results['v_max_over_fs_m']:.4f} mm)")
    for column in ("fault", "injected", "rejected", "largest command step [mm]", "status", "server trip"):
        faults.add_column(column, justify="left" if column in ("fault", "status", "server trip") else "right")
    for kind, f in results["faults"].items():
        step = f["max_command_step_m"]
        faults.add_row(
            kind,
            str(f["injected"]),
            str(f["rejected"]),
            _show(None if step is None else 1e3 * step, ".4f"),
            str(f["status"]),
            str(f["server_trip"] or "—"),
        )
    stdout_console().print(faults)
