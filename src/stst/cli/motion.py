"""``stst motion``: read a ground-motion record and print its key numbers."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from stst.cli._app import app, print_json, stdout_console, user_errors
from stst.motions import load_motion, motion_summary


@app.command()
@user_errors
def motion(
    path: Annotated[Path, typer.Argument(help="AT2 record, or one/two-column text file.")],
    units: Annotated[
        str | None, typer.Option(help="Units of the values: 'g' or 'm/s2' (AT2: read from the header).")
    ] = None,
    dt: Annotated[float | None, typer.Option(help="Sample interval [s] for a one-column text file.")] = None,
    json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Print dt, points, duration, PGA (g and m/s²), PGV and PGD of a record.

    PGV and PGD are those of the baseline-corrected ground motion (starts and
    ends at rest), i.e. what a shaking table reproduces.
    """
    summary = motion_summary(load_motion(path, units=units, dt=dt))
    if json:
        print_json(summary)
        return
    table = Table(title=escape(str(summary["name"])))
    table.add_column("quantity")
    table.add_column("value", justify="right")
    rows = [
        ("dt (s)", f"{summary['dt_s']:g}"),
        ("points", f"{summary['npts']}"),
        ("duration (s)", f"{summary['duration_s']:g}"),
        ("PGA (g)", f"{summary['pga_g']:.4f}"),
        ("PGA (m/s²)", f"{summary['pga_m_s2']:.4f}"),
        ("PGV (m/s)", f"{summary['pgv_m_s']:.4f}"),
        ("PGD (m)", f"{summary['pgd_m']:.4f}"),
    ]
    for name, value in rows:
        table.add_row(name, value)
    stdout_console().print(table)
