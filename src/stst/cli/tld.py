"""``stst tld``: the paper's tank under one TLD model: modes, masses and base-shear response."""

from __future__ import annotations

import warnings
from typing import Annotated

import numpy as np
import typer
from rich.markup import escape
from rich.table import Table

from stst.cli._app import app, print_json, stdout_console, user_errors
from stst.errors import check_choice, check_positive
from stst.specimens import NSDTLD, LinearTLD, ModelValidityWarning, ShallowWaterTLD, paper_tank
from stst.structure import paper_frame

MODELS = ("linear", "shallow-water", "nsd")
PROTOTYPE_TANKS = 24
FREQUENCIES_HZ = np.arange(0.5, 5.0 + 1e-9, 0.25)
MODES_SHOWN = 3


def tld_summary(model: str, amplitude_mm: float) -> dict:
    """Modes, masses and the base-shear frequency response of the paper's tank.

    Parameters
    ----------
    model : {"linear", "shallow-water", "nsd"}
        TLD model.
    amplitude_mm : float
        Table displacement amplitude [mm]; sets ``Λ = A/L`` of the NSD model.

    Returns
    -------
    dict
        The JSON object of ``stst tld --json``.

    Examples
    --------
    >>> s = tld_summary("linear", 2.0)
    >>> round(s["omega1_rad_s"], 2), round(s["modal_mass_fraction_1"], 3)
    (17.4, 0.514)
    """
    check_choice("model", model, MODELS)
    amplitude = check_positive("amplitude", amplitude_mm) * 1e-3
    tank = paper_tank()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ModelValidityWarning)
        if model == "linear":
            tld = LinearTLD(tank)
            omegas, fractions, zeta = tld.omegas, tld.mass_fractions, tld.damping_ratios
        elif model == "shallow-water":
            tld = ShallowWaterTLD(tank)
            omegas, fractions = tld.natural_frequencies(), tld.modal_mass_fractions()
            zeta = np.full(omegas.size, tld.damping_ratio * tld.omega_1) / omegas
        else:
            tld = NSDTLD(tank, amplitude=amplitude)
            omegas = np.array([tld.omega])
            fractions = np.array([tld.effective_mass / tank.water_mass])
            zeta = np.array([tld.damping_ratio])
    ratio = tld.frequency_response(FREQUENCIES_HZ)
    frame_mass = paper_frame().total_mass
    return {
        "model": model,
        "amplitude_mm": amplitude_mm,
        "omega1_rad_s": float(omegas[0]),
        "frequencies_rad_s": omegas[:MODES_SHOWN],
        "modal_mass_fraction_1": float(fractions[0]),
        "modal_mass_fractions": fractions[:MODES_SHOWN],
        "damping_ratios": zeta[:MODES_SHOWN],
        "water_mass_kg": tank.water_mass,
        "prototype_tanks": PROTOTYPE_TANKS,
        "frame_mass_kg": frame_mass,
        "mass_ratio": PROTOTYPE_TANKS * tank.water_mass / frame_mass,
        "frequency_response": [
            {
                "frequency_hz": float(f),
                "force_ratio": float(abs(r)),
                "phase_deg": float(np.degrees(np.angle(r))),
            }
            for f, r in zip(FREQUENCIES_HZ, ratio, strict=True)
        ],
        "warnings": [str(w.message) for w in caught if issubclass(w.category, ModelValidityWarning)],
    }


@app.command()
@user_errors
def tld(
    model: Annotated[str, typer.Option(help=f"TLD model: {', '.join(MODELS)}.")] = "linear",
    amplitude: Annotated[
        float, typer.Option(help="Table displacement amplitude [mm] (sets the NSD model's Λ = A/L).")
    ] = 2.0,
    json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """The paper's tank (L = 90 mm, b = 600 mm, h = 40 mm) under one TLD model.

    Prints the sloshing frequencies, modal mass fractions and damping, the water
    mass, the mass ratio of the prototype's 24 tanks to the paper's frame, and the
    small-amplitude base-shear ratio |F/(m_w a)| at 0.5–5 Hz (linear and
    shallow-water models; the NSD model at the given amplitude).
    """
    summary = tld_summary(model, amplitude)
    if json:
        print_json(summary)
        return
    console = stdout_console()
    console.print(
        f"[bold]TLD model {model}[/bold]: water {summary['water_mass_kg']:.3f} kg per tank, "
        f"{PROTOTYPE_TANKS} tanks = {100 * summary['mass_ratio']:.2f} % of the frame "
        f"({summary['frame_mass_kg']:.1f} kg)"
    )
    modes = Table("mode", "ω \\[rad/s]", "f \\[Hz]", "m_n/m_w", "ζ \\[%]")
    for i, (w, mu, z) in enumerate(
        zip(
            summary["frequencies_rad_s"],
            summary["modal_mass_fractions"],
            summary["damping_ratios"],
            strict=True,
        )
    ):
        modes.add_row(str(i + 1), f"{w:.3f}", f"{w / (2 * np.pi):.3f}", f"{mu:.4f}", f"{100 * z:.3f}")
    console.print(modes)
    response = Table("f \\[Hz]", "|F/(m_w a)|", "phase \\[°]")
    for row in summary["frequency_response"]:
        response.add_row(f"{row['frequency_hz']:.2f}", f"{row['force_ratio']:.4f}", f"{row['phase_deg']:.1f}")
    console.print(response)
    for text in summary["warnings"]:
        console.print(f"[yellow]warning:[/yellow] {escape(text)}")
