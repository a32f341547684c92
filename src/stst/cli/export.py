"""``stst export c``: the configured numerical substructure, its CDM and command profile as portable C99.

Examples
--------
>>> from typer.testing import CliRunner
>>> from stst.cli._app import app
>>> CliRunner().invoke(app, ["export", "c", "--help"]).exit_code
0
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from stst.cli._app import (
    AllowBuilderPath,
    app,
    check_output_folder,
    collect_warnings,
    print_json,
    print_warnings,
    user_errors,
)

export_app = typer.Typer(
    help="Export the numerical substructure for a real-time controller.",
    no_args_is_help=True,
    rich_markup_mode=None,
)
app.add_typer(export_app, name="export")


@export_app.command("c")
@user_errors
def export_c(
    config: Annotated[Path, typer.Argument(help="TOML description of an STST (see docs/config.md).")],
    out: Annotated[Path, typer.Option("--out", help="Folder that stst_ns.h and stst_ns.c are written to.")],
    check: Annotated[
        bool,
        typer.Option(
            "--check",
            help="Also compile the code ($CC, cc, gcc or clang; strict C99 flags) and compare it step by step "
            "with the Python CDM on the config's ground motion and a seeded synthetic interface force.",
        ),
    ] = False,
    json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    allow_builder_path: AllowBuilderPath = False,
) -> None:
    """Write DIR/stst_ns.h and DIR/stst_ns.c: CONFIG's numerical substructure, explicit CDM and profile in C99.

    The C code holds the frame's CDM matrices (every digit) and the command
    profile of test.profile; each step takes the ground acceleration and the
    measured interface force and returns the targets of the step, with the
    arithmetic of the Python step in its order (bitwise equal results when
    compiled with -ffp-contract=off). The ground motion is not part of it.
    Each file is written atomically.

    --check prints max_rel_diff (the largest max|C - Python| / max|Python| over
    every DOF's d, v, a, the targets and the profile at every controller
    sample of the record), step_ns (the median time of one stst_ns_step call,
    timed over C loops of 4096 steps) and the compiler; it exits with 1 if
    max_rel_diff exceeds 1e-12.
    """
    from stst.config import build, load_config
    from stst.export import TOLERANCE, CompileError, check_c, config_c_source, config_record, require_compiler

    check_output_folder("out", out)
    compiler = require_compiler() if check else None
    with collect_warnings() as caught:
        test = build(load_config(config, allow_builder_path=allow_builder_path))
    print_warnings(caught)
    code = config_c_source(test)
    written = code.write(out)
    report: dict = {"files": [str(p) for p in written]}
    result = None
    if check:
        ag, fe = config_record(test)
        try:
            result = check_c(code, ag, fe, compiler=compiler)
        except CompileError as err:
            typer.secho(f"error: {err}", err=True, fg=typer.colors.RED)
            raise typer.Exit(code=1) from None
        report.update(result.to_dict())
    if json:
        print_json(report)
    else:
        for path in written:
            typer.echo(f"wrote {path}")
        if result is not None:
            agreement = "bitwise" if result.max_rel_diff == 0 else f"worst: {result.worst_signal}"
            typer.echo(
                f"C vs Python over {result.steps:,} steps: max_rel_diff {result.max_rel_diff:.3g} "
                f"({agreement}; at most {TOLERANCE:g} passes)"
            )
            typer.echo(f"stst_ns_step: {result.step_ns:.1f} ns a call (median, C loops of 4096 steps)")
            typer.echo(f"compiler: {result.compiler}")
    if result is not None and not result.passed:
        typer.secho(
            f"check failed: max_rel_diff {result.max_rel_diff:.3g} > {TOLERANCE:g} ({result.worst_signal})",
            err=True,
            fg=typer.colors.RED,
        )
        raise typer.Exit(code=1)
