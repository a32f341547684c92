"""``stst stability``: the stability map of the paper's STST loop over latency and sloshing damping."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from stst.cli._app import (
    app,
    check_output_file,
    collect_warnings,
    print_json,
    print_warnings,
    stdout_console,
    user_errors,
)

TABLES = ("ideal", "pid", "pid-vff", "tvcm-vpf")


@app.command()
@user_errors
def stability(
    table: Annotated[str, typer.Option(help=f"Transfer system: {', '.join(TABLES)}.")] = "tvcm-vpf",
    latency: Annotated[list[int] | None, typer.Option(help="Command latency [samples] (repeatable).")] = None,
    damping: Annotated[list[float] | None, typer.Option(help="Sloshing damping ratio (repeatable).")] = None,
    lead: Annotated[float, typer.Option(help="Delay compensation [s] (servo tables).")] = 0.0,
    profile: Annotated[str, typer.Option(help="Targets: quadratic (the paper's) or cubic.")] = "quadratic",
    dt: Annotated[
        float | None,
        typer.Option(
            "--dt-s", help="Integration step [s]: whole samples of 1/2048 s (default 1/2048 s, the paper's)."
        ),
    ] = None,
    png: Annotated[Path | None, typer.Option(help="Also draw the map to this PNG file.")] = None,
    json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Growth rate ln(ρ)/Δt of the least damped free vibration of the paper's STST (Δt = 1/2048 s by default).

    Negative: free vibrations decay and the test can run; positive: it grows.
    Frame of §4.2.2, 24 linear tanks, the calibrated table under the chosen controller.
    """
    from stst.control import make_controller
    from stst.errors import check_choice
    from stst.experiments.earthquake import CONTROLLER_GAINS, PAPER_DT_S
    from stst.specimens import LinearTLD, paper_tank
    from stst.stability import stability_map
    from stst.structure import paper_frame
    from stst.table import PAPER_FS_HZ, paper_table

    check_choice("table", table, TABLES)
    step = PAPER_DT_S if dt is None else dt
    if png is not None:
        check_output_file("png", png)
    latencies = latency or [0, 2, 4, 8, 12, 16]
    ratios = damping or [0.005, 0.01, 0.02, 0.05]
    options = {"profile": profile}
    if table != "ideal":
        options.update(
            table=paper_table(), controller=make_controller(CONTROLLER_GAINS[table], PAPER_FS_HZ), lead_s=lead
        )
    elif lead:
        options["lead_s"] = lead
    with collect_warnings() as caught:
        grid = stability_map(
            paper_frame(),
            lambda z: LinearTLD(paper_tank(), n_modes=5, damping_ratios=z),
            24,
            step,
            latencies,
            ratios,
            **options,
        )
        rate = np.log(grid) / step
        if png is not None:
            from stst.plots import save, stability_figure

            save(stability_figure(latencies, ratios, rate, title=f"STST loop stability, {table}"), png)
    print_warnings(caught)
    if json:
        print_json(
            {
                "table": table,
                "dt_s": step,
                "latency_samples": latencies,
                "damping_ratios": ratios,
                "growth_rate_per_s": rate,
            }
        )
        return
    out = Table(title=f"{table}, Δt = {step:g} s: growth rate of free vibrations (1/s); > 0 is unstable")
    out.add_column("latency (samples)", justify="right")
    for z in ratios:
        out.add_column(f"ζ = {100 * z:g} %", justify="right")
    for L, row in zip(latencies, rate, strict=True):
        out.add_row(str(L), *(f"[red]{r:+.3f}[/red]" if r > 0 else f"{r:+.3f}" for r in row))
    stdout_console().print(out)
