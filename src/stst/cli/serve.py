"""``stst serve`` and ``stst run --realtime``: the two processes of a real-time test (see docs/realtime.md).

Examples
--------
>>> from typer.testing import CliRunner
>>> from stst.cli._app import app
>>> CliRunner().invoke(app, ["serve", "--help"]).exit_code
0
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from stst.cli._app import (
    AllowBuilderPath,
    AllowReadableKey,
    app,
    check_output_file,
    collect_warnings,
    print_json,
    print_warnings,
    save_result,
    stdout_console,
    user_errors,
)
from stst.cli.monitor import MONITOR_PORT, start_page
from stst.errors import Described, ParameterError, check_nonnegative

MONITOR_HOLD_S = 2.0
"""``--monitor-hold-s``'s default: how long the page is still served after the session [s]."""


def _check_new_file(name: str, path: Path | None) -> None:
    if path is not None:
        if path.exists():
            raise ParameterError(
                name, "a path where no file exists (a run log is never overwritten)", str(path)
            )
        check_output_file(name, path)


def _us(value: float | None) -> str:
    return "—" if value is None else f"{1e6 * value:.0f}"


@app.command("serve")
@user_errors
def serve_command(
    config: Annotated[
        Path, typer.Argument(help="TOML description of the STST (the client's file, byte for byte).")
    ],
    key_file: Annotated[
        Path | None,
        typer.Option(
            "--key-file", help="The shared key as hex text (default: the STST_KEY environment variable)."
        ),
    ] = None,
    bind: Annotated[
        str, typer.Option("--bind", help="HOST:PORT to listen on (port 0: any free one, printed on stderr).")
    ] = "127.0.0.1:47100",
    allow_remote: Annotated[
        bool, typer.Option("--allow-remote", help="Allow a --bind address other than loopback.")
    ] = False,
    log: Annotated[
        Path | None, typer.Option("--log", help="A new HDF5 file logging every sample and step (crash-safe).")
    ] = None,
    watchdog_s: Annotated[
        float | None,
        typer.Option(
            "--watchdog-s",
            help="Trip when no valid TARGET comes for this long [s] (default: 0.1 s or 10 steps).",
        ),
    ] = None,
    force_limit_n: Annotated[
        float | None,
        typer.Option(
            "--force-limit-n",
            help="Trip when the measured (fed-back) force exceeds this [N] (default: none).",
        ),
    ] = None,
    json: Annotated[
        bool, typer.Option("--json", help="Print the session's summary as one JSON object.")
    ] = False,
    monitor: Annotated[
        bool,
        typer.Option("--monitor", help="Serve the live monitor page on loopback (docs/realtime.md)."),
    ] = False,
    monitor_port: Annotated[
        int | None,
        typer.Option(
            "--monitor-port",
            help=f"--monitor: the page's loopback port (0: any free one; default {MONITOR_PORT}).",
        ),
    ] = None,
    monitor_hold_s: Annotated[
        float | None,
        typer.Option(
            "--monitor-hold-s",
            help="--monitor: keep serving the page this long after the session ends "
            f"[s] (default {MONITOR_HOLD_S:g}).",
        ),
    ] = None,
    allow_abort: Annotated[
        bool,
        typer.Option(
            "--allow-abort",
            help="--monitor: give the page an abort button (authenticated) that trips the server (OPERATOR).",
        ),
    ] = False,
    allow_builder_path: AllowBuilderPath = False,
    allow_readable_key: AllowReadableKey = False,
) -> None:
    """Run CONFIG's virtual shaking table controller for one real-time session with `stst run --realtime`.

    Waits for a client's HELLO (refused, with the reason, when it runs
    another test), follows its TARGETs at the controller rate in wall-clock
    time and answers each with the measured force. A trip of the interlock
    (the table's envelope, a TARGET beyond it, the watchdog, the client's
    ABORT, Ctrl-C, the monitor page's abort) brings the table to rest along
    the ramp. Exit code 0 when every step ran, 1 after a trip, 2 for a bad
    option.

    With --monitor the live monitor page is served on loopback while the
    session runs (read-only; with --allow-abort it has an abort button, and
    the address printed carries its key).
    """
    from stst.config import build, load_config
    from stst.realtime import load_key
    from stst.realtime.server import TableServer

    if not monitor:
        for name, given in (
            ("--monitor-port", monitor_port),
            ("--monitor-hold-s", monitor_hold_s),
            ("--allow-abort", Described("--allow-abort") if allow_abort else None),
        ):
            if given is not None:
                raise ParameterError(name, "--monitor with it", Described(str(given)))
    hold_s = (
        MONITOR_HOLD_S if monitor_hold_s is None else check_nonnegative("--monitor-hold-s", monitor_hold_s)
    )
    key = load_key(key_file, allow_readable=allow_readable_key)
    _check_new_file("log", log)
    with collect_warnings() as caught:
        test = build(load_config(config, allow_builder_path=allow_builder_path))
        page = None
        if monitor:
            page = start_page(
                test.hybrid.fs,
                getattr(test.hybrid.table, "limits", None),
                MONITOR_PORT if monitor_port is None else monitor_port,
                f"stst serve: {config.name}",
                key,
                allow_abort,
            )
        try:
            server = TableServer(
                test,
                config.read_bytes(),
                key,
                bind=bind,
                allow_remote=allow_remote,
                watchdog_s=watchdog_s,
                force_limit_n=force_limit_n,
                log=log,
            )
        except BaseException:
            if page is not None:
                page.stop()
            raise
        tap = None
        try:
            if page is not None:
                from stst.monitor.server_tap import ServerTap

                tap = ServerTap(page, server)  # the server calls it from now on
                page.on_abort = tap.request_abort
                _announce("stst serve --monitor", page)
            typer.echo(
                f"stst serve: listening on {server.url} ({config.name}: dt {test.hybrid.dt:g} s, "
                f"fs {test.hybrid.fs:g} Hz, {server.steps} steps; Ctrl-C stops)",
                err=True,
            )
            summary = server.serve()
        finally:
            server.close()  # (serve closed it already)
            if page is not None:
                _last_frame(page, tap, server.summary(), hold_s)
    print_warnings(caught)
    ok = summary["status"] == "ok"
    if not ok:
        why = summary["trip"]["description"] if summary["trip"] else summary["status"]
        typer.secho(f"{config.name}: {summary['status']}: {why}", err=True, fg=typer.colors.RED)
    if json:
        print_json(summary)
    else:
        table = Table("session", "value")
        table.add_row("status", summary["status"])
        table.add_row("client", str(summary["client"]))
        table.add_row("steps run", f"{summary['steps_done']} of {summary['steps']}")
        table.add_row("samples commanded", str(summary["samples"]))
        table.add_row("late samples (> 1/fs)", str(summary["late_samples"]))
        table.add_row(
            "sample lateness p50 / p99 / max [µs]",
            " / ".join(_us(summary[f"lateness_{q}_s"]) for q in ("p50", "p99", "max")),
        )
        table.add_row("largest command step \\[mm]", f"{1e3 * summary['max_command_step_m']:.4f}")
        counters = summary["counters"] or {}
        table.add_row(
            "datagrams accepted / rejected",
            f"{counters.get('accepted', 0)} / "
            f"{sum(v for k, v in counters.items() if k not in ('accepted', 'lost'))}",
        )
        for refusal in summary["hellos_refused"]:
            version = f" (protocol version {refusal['version']})" if "version" in refusal else ""
            table.add_row("HELLO refused", escape(f"{refusal['client']}: {refusal['status']}{version}"))
        stdout_console().print(table)
        if log is not None:
            stdout_console().print(f"wrote {escape(str(log))}")
    if not ok:
        raise typer.Exit(code=1)


def _announce(command: str, page) -> None:
    how = "abort enabled: the address holds its key" if page.abort else "read-only"
    typer.echo(f"{command}: {page.operator_url} ({how}; page process {page.pid})", err=True)


def _last_frame(page, tap, outcome, hold_s: float) -> None:
    """Send the run's last frame, let the page show it for ``hold_s`` s, stop serving.

    ``outcome``: what ``tap.finish`` takes, the server's summary (a dict) or the client's Result; None
    when the run never started.
    """
    try:
        if tap is not None and outcome is not None:
            tap.finish(outcome)
            status = outcome["status"] if isinstance(outcome, dict) else outcome.summary["status"]
            if page.wait_shown(tap.cursor, status, timeout_s=2.0):
                time.sleep(hold_s)  # its browsers' next updates carry it
    except KeyboardInterrupt:
        pass
    finally:
        page.stop()


def run_realtime(
    config: Path,
    out: Path,
    formats: tuple[str, ...],
    json: bool,
    controller: str | None,
    key_file: Path | None,
    late_policy: str | None,
    abort_after: int | None,
    grace_s: float | None,
    log: Path | None,
    monitor_port: int | None = None,
    allow_abort: bool = False,
    allow_builder_path: bool = False,
    allow_readable_key: bool = False,
) -> None:
    """The body of ``stst run --realtime`` (the options are ``stst run``'s); ``monitor_port``: with ``--monitor``.

    The monitor page follows the client's :class:`~stst.monitor.client_tap.ClientTap`
    (the table's measurement in every REPLY, at the step rate; the link; the
    late-reply policy), served from a process of its own. With ``allow_abort``
    its abort button makes the client stop with ABORT ``OPERATOR`` (the server
    ramps the table to rest).
    """
    from stst.config import build, load_config
    from stst.realtime import load_key
    from stst.realtime.client import RealtimeClient
    from stst.realtime.link import parse_address

    if controller is None:
        raise ParameterError("--controller", "the server's udp://HOST:PORT with --realtime", None)
    parse_address("controller", controller)  # before a monitor page starts (seconds)
    key = load_key(key_file, allow_readable=allow_readable_key)
    _check_new_file("log", log)
    with collect_warnings() as caught:
        test = build(load_config(config, allow_builder_path=allow_builder_path))
        page = tap = result = None
        if monitor_port is not None:
            from stst.monitor.client_tap import ClientTap

            if test.hybrid is None:
                expected = "an STST (test kind 'stst'; the STT has no monitor yet)"
                raise ParameterError("--monitor", expected, test.config["test"]["kind"])
            title = f"stst monitor: {config.name} (real time against {controller})"
            limits = getattr(test.hybrid.table, "limits", None)
            page = start_page(1.0 / test.hybrid.dt, limits, monitor_port, title, key, allow_abort)
            tap = ClientTap(page, test)
            page.on_abort = tap.request_abort
            _announce("stst run --realtime --monitor", page)
        try:
            client = RealtimeClient(
                test,
                config.read_bytes(),
                key,
                controller,
                late_policy="hold" if late_policy is None else late_policy,
                abort_after=10 if abort_after is None else abort_after,
                grace_s=0.0 if grace_s is None else grace_s,
                log=log,
                monitor=tap,
            )
            result = client.run()
        finally:
            if page is not None:
                _last_frame(page, tap, result, MONITOR_HOLD_S)
    print_warnings(caught)
    written = save_result(result, out, config.stem, formats)
    summary = result.summary
    ok = summary["status"] == "ok"
    if not ok:
        typer.secho(
            f"{config.name}: {summary['status']}: {summary['trip']['description']}",
            err=True,
            fg=typer.colors.RED,
        )
    if json:
        print_json({"summary": summary, "files": [str(p) for p in written]})
    else:
        console = stdout_console()
        console.print(
            f"[bold]{escape(config.name)}[/bold]: real-time STST against {escape(controller)}, "
            f"{summary['steps_done']} of {summary['steps']} steps, late-reply policy {summary['late_reply_policy']}"
        )
        table = Table("timing", "p50", "p99", "max")
        for name, label in (
            ("compute", "compute (wake-up to TARGET) [µs]"),
            ("round_trip", "round trip [µs]"),
            ("link", "link (round trip less the server's samples) [µs]"),
        ):
            table.add_row(label, *(_us(summary[f"{name}_{q}_s"]) for q in ("p50", "p99", "max")))
        console.print(table)
        console.print(
            f"missed deadlines: {summary['missed_deadlines']} (stale replies {summary['stale_replies']})"
        )
        for path in [*written, *([log] if log else [])]:
            console.print(f"wrote {escape(str(path))}")
    if not ok:
        raise typer.Exit(code=1)
