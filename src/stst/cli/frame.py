"""``stst frame``: integrate the paper's frame under a record and print the peak responses."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.markup import escape
from rich.table import Table

from stst.cli._app import app, print_json, stdout_console, user_errors
from stst.integrators import INTEGRATION_METHODS, response, stability_limit
from stst.motions import integrate, load_motion, synthetic_motion
from stst.structure import modes, paper_frame


@app.command()
@user_errors
def frame(
    path: Annotated[
        Path | None, typer.Argument(help="Ground-motion record; a seeded synthetic motion if omitted.")
    ] = None,
    units: Annotated[str | None, typer.Option(help="Units of the record: 'g' or 'm/s2'.")] = None,
    record_dt: Annotated[
        float | None, typer.Option("--record-dt", help="Sample interval of a one-column record [s].")
    ] = None,
    pga: Annotated[float | None, typer.Option(help="Scale the record to this PGA [m/s²].")] = None,
    dt: Annotated[float, typer.Option(help="Integration step Δt [s].")] = 1 / 2048,
    method: Annotated[str, typer.Option(help=f"Integrator: {', '.join(INTEGRATION_METHODS)}.")] = "cdm",
    json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Integrate the paper's 3-storey frame (no TLD) under a record by the explicit CDM.

    Prints the modes and the peak relative displacement, absolute acceleration and
    storey drift of each floor, plus the explicit targets of the roof (the table
    command of an STST): peak absolute displacement, velocity and acceleration.
    """
    motion = synthetic_motion(seed=0) if path is None else load_motion(path, units=units, dt=record_dt)
    if pga is not None:
        motion = motion.scaled_to_pga(pga)
    structure = paper_frame()
    motion = motion.resampled(dt) if abs(motion.dt - dt) > 1e-12 else motion
    kin = integrate(motion)
    result = response(structure, kin.acceleration, dt, method=method)
    roof = structure.interface_dof
    drift = np.diff(np.column_stack([np.zeros(result.t.size), result.d]), axis=1)
    floors = [
        {
            "dof": label,
            "peak_displacement_m": float(np.abs(result.d[:, j]).max()),
            "peak_drift_m": float(np.abs(drift[:, j]).max()),
            "peak_absolute_acceleration_m_s2": float(np.abs(result.absolute_acceleration[:, j]).max()),
        }
        for j, label in enumerate(structure.labels)
    ]
    summary = {
        "motion": motion.name,
        "pga_m_s2": motion.pga,
        "dt_s": dt,
        "method": method,
        "stability_limit_s": stability_limit(structure),
        "omega_rad_s": modes(structure).omega,
        "floors": floors,
        "roof_table_targets": {
            "peak_displacement_m": float(np.abs(result.d[:, roof] + kin.displacement).max()),
            "peak_velocity_m_s": float(np.abs(result.v[:, roof] + kin.velocity).max()),
            "peak_acceleration_m_s2": float(np.abs(result.absolute_acceleration[:, roof]).max()),
        },
    }
    if json:
        print_json(summary)
        return
    console = stdout_console()
    omegas = ", ".join(f"{w:.2f}" for w in summary["omega_rad_s"])
    console.print(
        f"paper frame, modes {omegas} rad/s; {escape(motion.name)}, PGA {motion.pga:.3f} m/s², Δt = {dt:g} s"
    )
    table = Table(title="peak responses")
    for column in ("floor", "displacement (mm)", "drift (mm)", "abs. acceleration (m/s²)"):
        table.add_column(column, justify="right")
    for f in floors:
        table.add_row(
            f["dof"],
            f"{1e3 * f['peak_displacement_m']:.3f}",
            f"{1e3 * f['peak_drift_m']:.3f}",
            f"{f['peak_absolute_acceleration_m_s2']:.3f}",
        )
    console.print(table)
    tg = summary["roof_table_targets"]
    console.print(
        f"roof (table) targets: |d| {1e3 * tg['peak_displacement_m']:.2f} mm, "
        f"|v| {tg['peak_velocity_m_s']:.4f} m/s, |a| {tg['peak_acceleration_m_s2']:.3f} m/s²"
    )
