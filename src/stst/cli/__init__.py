"""The ``stst`` command line.

Each sub-command lives in a module of its own and registers on the shared
application of :mod:`stst.cli._app`; importing the modules here registers them.

Examples
--------
>>> from typer.testing import CliRunner
>>> from stst.cli import app
>>> CliRunner().invoke(app, ["--help"]).exit_code
0
"""

from stst.cli._app import app
from stst.cli import motion  # noqa: F401  (registers `stst motion`)
from stst.cli import run  # noqa: F401  (registers `stst run`)
from stst.cli import calibrate, design, paper  # noqa: F401  (registers them)
from stst.cli import tld  # noqa: F401  (registers `stst tld`)
from stst.cli import frame  # noqa: F401  (registers `stst frame`)
from stst.cli import bench  # noqa: F401  (registers `stst bench`)
from stst.cli import stability  # noqa: F401  (registers `stst stability`)
from stst.cli import export  # noqa: F401  (registers `stst export`)
from stst.cli import serve  # noqa: F401  (registers `stst serve`)
from stst.cli import benchmark  # noqa: F401  (registers `stst benchmark`)
from stst.cli import sweep  # noqa: F401  (registers `stst sweep`)
from stst.cli import monitor  # noqa: F401  (registers `stst monitor`)
from stst.cli import key  # noqa: F401  (registers `stst key`)

__all__ = ["app", "main"]


def main() -> None:
    """Run the ``stst`` command line."""
    app()
