"""``stst calibrate``: fit the plant to a sine-test table or to command/response histories.

The command says what the data could not identify (:func:`stst.identify.assess_identifiability`):
a parameter that ended at a bound, parameters a singular or ill-conditioned fit
cannot separate, a relative standard error above 100 %, sine-table rows with NaN.
Such a parameter is shown as "not identifiable (...)" instead of a value, with a
``warning:`` line on stderr giving the reason; ``--json`` has ``identifiable``, ``reason``,
``parameter_checks`` and ``warnings``. Exit status: 0 when at least one
parameter is identified, 1 (and an ``error:`` line on stderr) when none is, 2 for
bad input.

Examples
--------
>>> from typer.testing import CliRunner
>>> from stst.cli._app import app
>>> CliRunner().invoke(app, ["calibrate", "--help"]).exit_code
0
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from stst.cli._app import app, print_json, stdout_console, user_errors
from stst.errors import Described, ParameterError

_CAUSE_LABELS = {
    "bound": "at bound",
    "singular": "singular fit",
    "ill-conditioned": "ill-conditioned",
    "std_error": "std. error > 100 %",
}


def _print_warnings(result) -> None:
    """Each warning of the fit once on stderr, as ``warning: <message>`` (like the other commands).

    When nothing is identified the reasons go into the one ``error:`` line instead.
    """
    skip = set(result.reasons.values()) if result.none_identifiable else set()
    for text in result.warnings:
        if text not in skip:
            typer.secho(f"warning: {text}", err=True, fg=typer.colors.YELLOW)


def _nothing_identified(result) -> None:
    """Print the one-line ``error:`` of a fit that identified nothing and exit 1."""
    typer.secho(
        f"error: no parameter is identifiable from these data: {result.reason}", err=True, fg=typer.colors.RED
    )
    raise typer.Exit(code=1)


@app.command("calibrate")
@user_errors
def calibrate(
    table_file: Annotated[
        Path | None, typer.Option("--table", help="CSV: frequency_hz, amplitude_ratio, delay_ms.")
    ] = None,
    history: Annotated[Path | None, typer.Option("--history", help="CSV: time_s, command, response.")] = None,
    controller: str = typer.Option("pid", help="Controller of the test: 'pid' or 'tvc'."),
    kp: float = typer.Option(None, help="PID Kp [V/mm] (default: paper preset)."),
    fit_kp: bool = typer.Option(False, "--fit-kp", help="Also fit the PID Kp (sine table only)."),
    gains: str = typer.Option("0.2,-0.02,0.00006,0.2,0.0079,0", help="TVC gains Kdf,...,Kar."),
    fs: float = typer.Option(2048.0, help="Controller rate of a sine table [Hz]."),
    units: str = typer.Option("mm", help="Length unit of a history file: 'mm' or 'm'."),
    json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Fit Kv, ω0, ξ0 (start: the paper table) and print parameters and residuals.

    A parameter the data cannot identify (at a bound of the fit, singular or
    ill-conditioned fit, relative standard error > 100 %) is marked "not
    identifiable" with a warning; the exit status is 1 when none is identifiable.
    """
    from stst.control import PAPER_PID_GAINS, PIDGains, TVCGains
    from stst.errors import check_choice
    from stst.identify import (
        SineExperiment,
        SineTestData,
        calibrate_history,
        calibrate_sine,
        read_history_csv,
    )
    from stst.table import PAPER_PLANT

    check_choice("controller", controller, ("pid", "tvc"))
    if (table_file is None) == (history is None):
        raise ParameterError("--table/--history", "exactly one of them", Described("both or neither"))
    if controller == "pid":
        g = PAPER_PID_GAINS if kp is None else PIDGains(kp=kp)
    else:
        g = TVCGains.from_sequence([float(v) for v in gains.split(",")])
    if table_file is not None:
        data = SineTestData.from_csv(table_file)
        result = calibrate_sine([SineExperiment(g, data)], PAPER_PLANT, fs, fit_pid_kp=fit_kp)
    else:
        h = read_history_csv(history, units=units)
        result = calibrate_history(
            h["time_s"],
            h["command"],
            h["response"],
            g,
            PAPER_PLANT,
            command_velocity=h.get("command_velocity"),
            command_acceleration=h.get("command_acceleration"),
        )
    out = result.to_dict()
    _print_warnings(result)
    if json:
        print_json(out)
        if result.none_identifiable:
            _nothing_identified(result)
        return
    con = stdout_console()
    t = Table(title="Fitted parameters")
    for c in ("parameter", "value", "std. error", "pinned mostly by"):
        t.add_column(c, no_wrap=c == "value")
    for k, v in result.parameters.items():
        if result.identifiable.get(k, True):
            value = f"{v:.6g}"
        else:
            value = f"not identifiable ({_CAUSE_LABELS.get(result.causes.get(k), 'see warnings')})"
        se = result.std_errors[k]
        t.add_row(k, value, f"{se:.3g}" if math.isfinite(se) else "-", result.pinned_by[k])
    con.print(t)
    r = Table(title=f"Residuals (rms normalised {result.rms_normalised:.3g})")
    for c in ("controller", "f [Hz]", "quantity", "measured", "model", "(model-measured)/sigma"):
        r.add_column(c)
    for row in result.residuals:
        r.add_row(
            row.controller,
            f"{row.frequency_hz:g}",
            row.quantity,
            f"{row.measured:.5g}",
            f"{row.model:.5g}",
            f"{row.normalised:.3g}",
        )
    con.print(r)
    if result.none_identifiable:
        _nothing_identified(result)
