"""``stst design``: closed loop, equivalent characteristics, stability and feedforward of TVC gains.

Examples
--------
>>> from typer.testing import CliRunner
>>> from stst.cli._app import app
>>> CliRunner().invoke(app, ["design", "--json"]).exit_code
0
"""

from __future__ import annotations

import typer
from rich.table import Table

from stst.cli._app import app, print_json, stdout_console, user_errors
from stst.errors import ParameterError


def _floats(name: str, text: str, n: int) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ParameterError(name, f"{n} comma-separated numbers", text) from None
    if len(values) != n:
        raise ParameterError(name, f"{n} comma-separated numbers", text)
    return values


@app.command(
    "design", short_help="Analyse TVC gains on a plant (Routh, poles) or design them from (k0, ω, ξ)."
)
@user_errors
def design(
    gains: str = typer.Option(
        "0.2,-0.02,0.00006,0.2,0.0079,0", help="Kdf,Kvf,Kaf,Kdr,Kvr,Kar in V/mm, V/(mm/s), V/(mm/s²)."
    ),
    plant: str = typer.Option(None, help="Kv,omega0,xi0 in (mm/s)/V, rad/s, - (default: paper table)."),
    target: str = typer.Option(None, help="Design gains for k0,omega,xi instead of analysing --gains."),
    fs: float = typer.Option(2048.0, help="Controller rate [Hz]."),
    json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Analyse TVC gains on a plant (Eqs. 11–18, Routh, poles) or design them from (k0, ω, ξ)."""
    import numpy as np

    from stst.control import (
        TVCController,
        TVCGains,
        closed_loop_tf,
        discrete_closed_loop,
        equivalent_characteristics,
        feedforward_cancelling_slow_pole,
        gains_for_characteristics,
        routh,
        sine_response,
        slow_pole,
        spectral_radius,
    )
    from stst.table import PAPER_PLANT, PlantParameters, ShakingTable

    p = PAPER_PLANT if plant is None else PlantParameters(*_floats("plant", plant, 3))
    if target is not None:
        g = gains_for_characteristics(p, *_floats("target", target, 3))
    else:
        g = TVCGains.from_sequence(_floats("gains", gains, 6))
    eq = equivalent_characteristics(p, g)
    rt = routh(p, g)
    h = closed_loop_tf(p, g)
    loop = discrete_closed_loop(ShakingTable(p, fs), TVCController(g, fs))
    radius = spectral_radius(loop)
    freqs = [0.5, 1.0, 2.0, 4.0]
    ratio, delay = sine_response(loop, freqs)
    ff = feedforward_cancelling_slow_pole(p, g) if rt.stable else None
    out = {
        "plant": p.to_dict(),
        "gains": g.to_dict(),
        "closed_loop": {"num": h.num[0][0].tolist(), "den": h.den[0][0].tolist()},
        "equivalent": {"k0": eq.k0, "omega": eq.omega, "xi": eq.xi},
        "routh": {"conditions": rt.conditions, "stable": rt.stable},
        "poles": [[float(z.real), float(z.imag)] for z in np.asarray(h.poles())],
        "discrete_spectral_radius": radius,
        "stable": bool(rt.stable and radius < 1.0),
        "slow_pole_rad_s": slow_pole(p, g),
        "feedforward_cancelling_slow_pole": None if ff is None else ff.to_dict(),
        "sine_response": [
            {"frequency_hz": f, "amplitude_ratio": float(a), "delay_ms": 1e3 * float(d)}
            for f, a, d in zip(freqs, ratio, delay, strict=True)
        ],
    }
    if json:
        print_json(out)
        return
    con = stdout_console()
    t = Table(title="TVC design")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    for k, v in {**out["gains"], **out["equivalent"]}.items():
        t.add_row(k, f"{v:.6g}")
    for k, v in rt.conditions.items():
        t.add_row(f"Routh {k}", f"{v:.4g}")
    t.add_row("stable (Routh and sampled loop)", str(out["stable"]))
    t.add_row("slow real pole \\[rad/s]", f"{out['slow_pole_rad_s']:.4g}")
    if ff is not None:
        t.add_row("Kvr cancelling it \\[V/(mm/s)]", f"{ff.kvr:.4g}")
    for row in out["sine_response"]:
        t.add_row(
            f"{row['frequency_hz']:g} Hz: ratio | delay \\[ms]",
            f"{row['amplitude_ratio']:.4f} | {row['delay_ms']:.2f}",
        )
    con.print(t)
