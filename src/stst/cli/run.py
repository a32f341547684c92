"""``stst run``: run the test a TOML file describes and save its result (see :mod:`stst.config`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from stst.cli._app import (
    AllowBuilderPath,
    AllowReadableKey,
    app,
    check_output_folder,
    collect_warnings,
    print_json,
    print_warnings,
    save_result,
    stderr_console,
    stdout_console,
    user_errors,
)
from stst.cli.monitor import MONITOR_PORT, REALTIME_MONITOR_PORT
from stst.errors import Described, ParameterError

FORMATS = ("h5", "csv", "mat")
"""Output formats of ``stst run --format``."""


def parse_formats(text: str) -> tuple[str, ...]:
    """The formats of a comma-separated ``--format`` value, in the order given, without repeats.

    Parameters
    ----------
    text : str
        E.g. ``"h5,csv"``.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> parse_formats("h5, mat,h5")
    ('h5', 'mat')
    >>> parse_formats("h5,xls")
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: --format: expected a comma-separated list of 'h5', 'csv', 'mat', got 'xls'
    """
    chosen: list[str] = []
    for item in (part.strip() for part in text.split(",")):
        if item not in FORMATS:
            raise ParameterError(
                "--format", "a comma-separated list of " + ", ".join(repr(f) for f in FORMATS), item
            )
        if item not in chosen:
            chosen.append(item)
    return tuple(chosen)


def _outcome(summary: dict) -> str:
    """``'aborted at t = 0.293 s: stroke limit (|0.002| m > 0.002 m)'``, or ``'diverged'``."""
    from stst.envelope import Trip

    trip = summary.get("abort")
    return summary["status"] if trip is None else Trip(**trip).describe()


def _pct(value: Any) -> str:
    return "—" if value is None else f"{value:.2f}"


@app.command("run")
@user_errors
def run_command(
    config: Annotated[Path, typer.Argument(help="TOML test description (see docs/config.md).")],
    out: Annotated[Path, typer.Option("--out", help="Folder the result files are written to.")],
    format: Annotated[
        str, typer.Option("--format", help="Comma-separated output formats: h5, csv, mat.")
    ] = "h5",
    json: Annotated[bool, typer.Option("--json", help="Print one JSON object (summary and files).")] = False,
    progress: Annotated[
        bool,
        typer.Option("--progress/--no-progress", help="Show a progress bar on stderr (not with --realtime)."),
    ] = True,
    realtime: Annotated[
        bool,
        typer.Option(
            "--realtime",
            help="Integrate in real time against a table server (stst serve) over UDP; see docs/realtime.md.",
        ),
    ] = False,
    controller: Annotated[
        str | None, typer.Option("--controller", help="The table server of --realtime: udp://HOST:PORT.")
    ] = None,
    key_file: Annotated[
        Path | None,
        typer.Option("--key-file", help="--realtime: the shared key as hex text (default: $STST_KEY)."),
    ] = None,
    late_policy: Annotated[
        str | None,
        typer.Option(
            "--late-policy",
            help="--realtime: the force fed back when a REPLY misses its deadline: hold (default), extrapolate, abort.",
        ),
    ] = None,
    abort_after: Annotated[
        int | None,
        typer.Option(
            "--abort-after", help="--realtime: consecutive misses that abort under hold or extrapolate (10)."
        ),
    ] = None,
    grace_s: Annotated[
        float | None,
        typer.Option("--grace-s", help="--realtime: how long after its step a REPLY still counts [s] (0)."),
    ] = None,
    log: Annotated[
        Path | None,
        typer.Option("--log", help="--realtime: a new HDF5 file logging every step (crash-safe)."),
    ] = None,
    monitor: Annotated[
        bool,
        typer.Option(
            "--monitor", help="Serve the live monitor page on loopback and pace the run (docs/monitor.md)."
        ),
    ] = False,
    monitor_port: Annotated[
        int | None,
        typer.Option(
            "--monitor-port",
            help="--monitor: the page's loopback port (47180; with --realtime 47181, beside stst serve "
            "--monitor's 47180; 0: any free one).",
        ),
    ] = None,
    monitor_speed: Annotated[
        float,
        typer.Option(
            "--monitor-speed", help="--monitor: run at this many times real time (not with --realtime)."
        ),
    ] = 1.0,
    allow_abort: Annotated[
        bool,
        typer.Option(
            "--allow-abort",
            help="--realtime --monitor: an abort button on the page (its address, with the key, on stderr).",
        ),
    ] = False,
    allow_builder_path: AllowBuilderPath = False,
    allow_readable_key: AllowReadableKey = False,
) -> None:
    """Run the test CONFIG describes and write DIR/<config stem>.h5 (and CSV / MAT if asked).

    The whole file is validated (and every object built) before the run
    starts; files are written only when the run has finished, each atomically.
    Prints the peak interface (roof) response and the table's tracking of its
    target (amplitude deviation, correlation, normalised RMS error). A test
    that the table's interlock aborted, or that diverged, is said so on stderr,
    its files are still written, and the exit code is 1.

    With --realtime the numerical substructure is integrated at wall-clock Δt
    against the table server at --controller (stst serve CONFIG), which runs
    the table side; the result holds the slow group and the timing of every
    step (docs/realtime.md). With --monitor too, the page follows the table's
    measurement in every REPLY and the link; with --allow-abort it has an
    abort button (the client sends ABORT, the server ramps the table to rest).
    """
    from stst.config import build, load_config

    formats = parse_formats(format)
    check_output_folder("out", out)
    realtime_options = {
        "--controller": controller,
        "--key-file": key_file,
        "--late-policy": late_policy,
        "--abort-after": abort_after,
        "--grace-s": grace_s,
        "--log": log,
        "--allow-readable-key": Described("--allow-readable-key") if allow_readable_key else None,
    }
    if realtime:
        if allow_abort and not monitor:
            raise ParameterError(
                "--allow-abort", "--monitor with it (the abort is the page's)", Described("no --monitor")
            )
        if monitor:
            if monitor_speed != 1.0:
                expected = "none with --realtime (a real-time run runs at real time)"
                raise ParameterError("--monitor-speed", expected, monitor_speed)
        from stst.cli.serve import run_realtime

        port = (REALTIME_MONITOR_PORT if monitor_port is None else monitor_port) if monitor else None
        run_realtime(
            config,
            out,
            formats,
            json,
            controller,
            key_file,
            late_policy,
            abort_after,
            grace_s,
            log,
            monitor_port=port,
            allow_abort=allow_abort,
            allow_builder_path=allow_builder_path,
            allow_readable_key=allow_readable_key,
        )
        return
    if allow_abort:
        raise ParameterError(
            "--allow-abort",
            "--realtime --monitor (an offline run has no table to stop; Ctrl-C stops it)",
            Described("an offline run"),
        )
    for name, value in realtime_options.items():
        if value is not None:
            raise ParameterError(name, "--realtime with it", Described(str(value)))
    with collect_warnings() as caught:
        test = build(load_config(config, allow_builder_path=allow_builder_path))
        if monitor:
            from stst.cli.monitor import monitored_run

            port = MONITOR_PORT if monitor_port is None else monitor_port
            result = monitored_run(test, port, monitor_speed, config.name)
        elif progress:
            bar = Progress(
                TextColumn(f"[bold]{escape(config.stem)}[/bold]"),
                BarColumn(),
                TextColumn("{task.percentage:>5.1f} %"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=stderr_console(),
                transient=True,
            )
            with bar:
                task = bar.add_task("run", total=None)

                def report(done: int, total: int) -> None:
                    bar.update(task, completed=done, total=total)

                result = test.run(report)
        else:
            result = test.run()
    print_warnings(caught)
    written = save_result(result, out, config.stem, formats)
    summary = result.summary
    if summary["status"] != "ok":
        typer.secho(f"{config.name}: {_outcome(summary)}", err=True, fg=typer.colors.RED)
    if json:
        print_json({"summary": summary, "files": [str(p) for p in written]})
        raise typer.Exit(code=0 if summary["status"] == "ok" else 1)
    console = stdout_console()
    kind = "STST (hybrid)" if summary["kind"] == "stst" else "STT (whole structure)"
    console.print(
        f"[bold]{escape(config.name)}[/bold]: {kind}, {summary['duration_s']:g} s, "
        f"PGA {summary['motion_pga_m_s2']:.3f} m/s²"
    )
    peaks = Table("peak", "value")
    label = escape(summary["interface"])
    peaks.add_row(f"{label} displacement (relative) \\[mm]", f"{1e3 * summary['peak_interface_d_m']:.3f}")
    peaks.add_row(
        f"{label} acceleration (absolute) \\[m/s²]",
        f"{summary['peak_interface_abs_a_m_s2']:.3f}",
    )
    peaks.add_row("table displacement \\[mm]", f"{1e3 * summary['peak_table_displacement_m']:.3f}")
    peaks.add_row("table acceleration \\[m/s²]", f"{summary['peak_table_a_m_s2']:.3f}")
    console.print(peaks)
    tracking = Table("tracking", "amplitude deviation \\[%]", "correlation \\[%]", "NRMSE \\[%]")
    for short, name in (("d", "displacement"), ("a", "acceleration")):
        tracking.add_row(
            name,
            _pct(summary[f"tracking_{short}_amplitude_deviation_pct"]),
            _pct(summary[f"tracking_{short}_correlation_pct"]),
            _pct(summary[f"tracking_{short}_nrmse_pct"]),
        )
    console.print(tracking)
    for path in written:
        console.print(f"wrote {path}")
    if summary["status"] != "ok":
        raise typer.Exit(code=1)
