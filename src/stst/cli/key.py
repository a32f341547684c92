"""``stst key new FILE``: a new shared key for a real-time test, in a file only its owner can read.

Examples
--------
>>> import pathlib, tempfile
>>> from typer.testing import CliRunner
>>> from stst.cli._app import app
>>> path = pathlib.Path(tempfile.mkdtemp()) / "stst.key"
>>> CliRunner().invoke(app, ["key", "new", str(path)]).exit_code, oct(path.stat().st_mode & 0o777)
(0, '0o600')
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from stst.cli._app import app, stderr_console, user_errors

key_app = typer.Typer(
    help="The shared key of a real-time test (stst serve, stst run --realtime).",
    no_args_is_help=True,
)
app.add_typer(key_app, name="key")


@key_app.command("new")
@user_errors
def key_new(
    file: Annotated[
        Path, typer.Argument(help="The key file to create (it must not exist; its folder must).")
    ],
) -> None:
    """Write a new random 32-byte key to FILE as 64 hex digits, readable and writable by its owner only (0600).

    The file appears whole or not at all and is never overwritten. Give the
    same file to both sides with --key-file (or its hex text in the STST_KEY
    environment variable); never put the key in the test configuration, on a
    command line or under version control.
    """
    from stst.realtime import generate_key

    path = generate_key(file)
    stderr_console().print(
        f"wrote a new key to {path} (mode 0600: only its owner can read it)", highlight=False
    )
